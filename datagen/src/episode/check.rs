//! [`check_episode_file`]: is an existing `episodes-NNNNN.mcap` intact?
//!
//! One linear pass with the `mcap` crate's reader: both magics, every record
//! framing, the data section CRC (every byte up to the data end record), the
//! CRC of every chunk (decompressed), the summary section CRC (summary,
//! summary offsets and footer) and nothing after the end magic; then the
//! summary is read back through the footer's offsets. `datagen index` and a
//! rerun call it for every existing file.

use std::io::Read;
use std::path::Path;

use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::error::{EpisodeWriteError, Result, io};

fn damaged(path: &Path, reason: String) -> EpisodeWriteError {
    EpisodeWriteError::Damaged {
        path: path.to_owned(),
        reason,
    }
}

/// Checks the episode file at `path` (see the module docs); a damaged file
/// is an [`EpisodeWriteError::Damaged`] naming it, what is wrong and about
/// where.
pub fn check_episode_file(path: &Path) -> Result<()> {
    let bytes = std::fs::read(path).map_err(io(path))?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true)
            .with_record_length_limit(bytes.len()),
    );
    let mut input = bytes.as_slice();
    let mut fed = 0usize;
    let mut footer = false;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let written = input
                    .read(reader.insert(n))
                    .map_err(|e| damaged(path, e.to_string()))?;
                fed += written;
                reader.notify_read(written);
            }
            Ok(LinearReadEvent::Record { opcode, .. }) => {
                footer |= opcode == mcap::records::op::FOOTER;
            }
            Err(e) => {
                return Err(damaged(path, format!("{e} (within the first {fed} bytes)")));
            }
        }
    }
    if !footer {
        return Err(damaged(path, "no footer record".to_owned()));
    }
    match mcap::read::Summary::read(&bytes) {
        Ok(Some(_)) => Ok(()),
        Ok(None) => Err(damaged(path, "no summary section".to_owned())),
        Err(e) => Err(damaged(path, format!("summary section: {e}"))),
    }
}
