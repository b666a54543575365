//! [`EpisodeReader`]: one MCAP episode file, walked through its summary
//! (chunk indexes) into [`Episode`]s, and [`FileInfo`], its metadata.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use foxglove::Decode as _;
use mcap::records::{ChunkIndex, Record, op};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};

use super::decoded::{Demonstration, Episode, EpisodeImage};
use super::format::{
    DemoMsg, Domain, FORMAT_VERSION, RecordMsg, RobustnessMsg, TOPIC_DEMO, TOPIC_RECORD,
    TOPIC_ROBUSTNESS, readable_version,
};
use super::{EpisodeError, Result};
use crate::camera::CameraCalibration;

/// MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Name of the MCAP metadata record that describes an episode file.
pub const FILE_METADATA: &str = "vtla.episodes";
/// Largest record the reader accepts (guards allocations on corrupt lengths).
const MAX_RECORD: u64 = 1 << 31;

/// The `vtla.episodes` metadata of a file.
#[derive(Clone, Debug, PartialEq)]
pub struct FileInfo {
    /// Format version.
    pub format_version: u32,
    /// Domain.
    pub domain: Domain,
    /// Records (solved ones, written) in the file, ascending.
    pub records: Vec<u64>,
}

/// One MCAP episode file, read through its summary (chunk indexes): reading a
/// record decompresses only the chunks that overlap its time window.
///
/// Reads are positional (`pread`), so one reader serves concurrent
/// [`EpisodeReader::episode`] calls from many threads without a lock.
#[derive(Debug)]
pub struct EpisodeReader {
    path: PathBuf,
    file: File,
    len: u64,
    summary: mcap::Summary,
    info: FileInfo,
}

pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> EpisodeError + '_ {
    move |source| EpisodeError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Walks the top-level records of a whole file and returns the offset of the
/// first record that is incomplete or unreadable, or `None` if every record
/// through the footer and closing magic is complete.
fn first_bad_record(bytes: &[u8]) -> Option<(u64, bool)> {
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Some((0, bytes.len() < 8));
    }
    let mut pos: usize = 8;
    loop {
        if bytes.len() - pos < 9 {
            return Some((pos as u64, true));
        }
        let opcode = bytes[pos];
        let mut lb = [0u8; 8];
        lb.copy_from_slice(&bytes[pos + 1..pos + 9]);
        let len = u64::from_le_bytes(lb);
        let avail = (bytes.len() - pos - 9) as u64;
        if len > avail {
            return Some((pos as u64, true));
        }
        let end = pos + 9 + len as usize;
        if opcode == op::FOOTER {
            return if bytes.len() - end >= 8 && &bytes[end..end + 8] == MAGIC {
                None
            } else {
                Some((end as u64, true))
            };
        }
        if mcap::parse_record(opcode, &bytes[pos + 9..end]).is_err() {
            return Some((pos as u64, false));
        }
        pos = end;
    }
}

impl EpisodeReader {
    /// Opens `path`: reads its summary and metadata. A truncated or corrupt
    /// file gives [`EpisodeError::Truncated`] / [`EpisodeError::Malformed`]
    /// with the offset of the first bad record.
    pub fn open(path: impl AsRef<Path>) -> Result<EpisodeReader> {
        let path = path.as_ref().to_owned();
        let mut file = File::open(&path).map_err(io_err(&path))?;
        let len = file.metadata().map_err(io_err(&path))?.len();
        let summary = match Self::read_summary(&mut file, len) {
            Ok(Some(s)) => s,
            Ok(None) => {
                return Err(EpisodeError::Malformed {
                    path,
                    offset: 0,
                    reason: "no summary section (not written by vtla-datagen?)".into(),
                });
            }
            Err(e) => return Err(Self::diagnose(&path, &mut file, len, &e.to_string())),
        };
        let mut r = EpisodeReader {
            info: FileInfo {
                format_version: 0,
                domain: Domain::Panda,
                records: Vec::new(),
            },
            path,
            file,
            len,
            summary,
        };
        r.info = r.read_info()?;
        Ok(r)
    }

    fn read_summary(file: &mut File, len: u64) -> mcap::McapResult<Option<mcap::Summary>> {
        let mut reader = SummaryReader::new_with_options(
            SummaryReaderOptions::default()
                .with_file_size(len)
                .with_record_length_limit(MAX_RECORD as usize),
        );
        while let Some(event) = reader.next_event() {
            match event? {
                SummaryReadEvent::ReadRequest(n) => {
                    let got = file.read(reader.insert(n))?;
                    reader.notify_read(got);
                }
                SummaryReadEvent::SeekRequest(to) => {
                    let at = file.seek(to)?;
                    reader.notify_seeked(at);
                }
            }
        }
        Ok(reader.finish())
    }

    /// Reads the whole file to find where it goes wrong.
    fn diagnose(path: &Path, file: &mut File, len: u64, reason: &str) -> EpisodeError {
        let mut bytes = Vec::new();
        if let Err(e) = file
            .seek(SeekFrom::Start(0))
            .and_then(|_| file.read_to_end(&mut bytes))
        {
            return io_err(path)(e);
        }
        match first_bad_record(&bytes) {
            Some((offset, true)) => EpisodeError::Truncated {
                path: path.to_owned(),
                offset,
                len,
            },
            Some((offset, false)) => EpisodeError::Malformed {
                path: path.to_owned(),
                offset,
                reason: format!("unreadable record ({reason})"),
            },
            None => EpisodeError::Malformed {
                path: path.to_owned(),
                offset: 0,
                reason: format!("bad summary section: {reason}"),
            },
        }
    }

    fn read_at(&self, offset: u64, length: u64) -> Result<Vec<u8>> {
        let bad = |reason: &str| EpisodeError::Malformed {
            path: self.path.clone(),
            offset,
            reason: reason.to_owned(),
        };
        let end = offset
            .checked_add(length)
            .ok_or_else(|| bad("offset overflows"))?;
        if end > self.len {
            return Err(EpisodeError::Truncated {
                path: self.path.clone(),
                offset,
                len: self.len,
            });
        }
        if length > MAX_RECORD {
            return Err(bad("record too large"));
        }
        let mut buf = vec![0u8; length as usize];
        read_exact_at(&self.file, &mut buf, offset).map_err(io_err(&self.path))?;
        Ok(buf)
    }

    /// Reads one top-level record of `opcode` occupying `[offset, offset + length)`.
    fn record_body(&self, offset: u64, length: u64, opcode: u8) -> Result<Vec<u8>> {
        let bad = |reason: String| EpisodeError::Malformed {
            path: self.path.clone(),
            offset,
            reason,
        };
        if length < 9 {
            return Err(bad(format!("record length {length} < 9")));
        }
        let buf = self.read_at(offset, length)?;
        if buf[0] != opcode {
            return Err(bad(format!(
                "opcode {:#04x}, expected {opcode:#04x}",
                buf[0]
            )));
        }
        let mut lb = [0u8; 8];
        lb.copy_from_slice(&buf[1..9]);
        if u64::from_le_bytes(lb) != length - 9 {
            return Err(bad("record length disagrees with the index".into()));
        }
        Ok(buf[9..].to_vec())
    }

    fn read_info(&self) -> Result<FileInfo> {
        let idx = self
            .summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == FILE_METADATA)
            .ok_or_else(|| EpisodeError::Malformed {
                path: self.path.clone(),
                offset: 0,
                reason: format!("no {FILE_METADATA} metadata record"),
            })?;
        let body = self.record_body(idx.offset, idx.length, op::METADATA)?;
        let bad = |reason: String| EpisodeError::Malformed {
            path: self.path.clone(),
            offset: idx.offset,
            reason,
        };
        let meta = match mcap::parse_record(op::METADATA, &body) {
            Ok(Record::Metadata(m)) => m,
            Ok(_) => return Err(bad("not a metadata record".into())),
            Err(e) => return Err(bad(e.to_string())),
        };
        let get = |k: &str| {
            meta.metadata
                .get(k)
                .cloned()
                .ok_or_else(|| bad(format!("metadata key {k} missing")))
        };
        let format_version: u32 = get("format_version")?
            .parse()
            .map_err(|e| bad(format!("format_version: {e}")))?;
        if !readable_version(format_version) {
            return Err(EpisodeError::Version {
                path: self.path.clone(),
                found: format_version,
                expected: FORMAT_VERSION,
            });
        }
        let domain = match get("domain")?.as_str() {
            "panda" => Domain::Panda,
            "antmaze" => Domain::Antmaze,
            d => return Err(bad(format!("unknown domain {d:?}"))),
        };
        let records_text = get("records")?;
        let records = records_text
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| s.parse::<u64>().map_err(|e| bad(format!("records: {e}"))))
            .collect::<Result<Vec<u64>>>()?;
        Ok(FileInfo {
            format_version,
            domain,
            records,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What the file's metadata says.
    pub fn info(&self) -> &FileInfo {
        &self.info
    }

    /// Record indices in the file.
    pub fn records(&self) -> &[u64] {
        &self.info.records
    }

    /// Reads record `record` (its time window only).
    pub fn episode(&self, record: u64) -> Result<Episode> {
        if !self.info.records.contains(&record) {
            return Err(EpisodeError::MissingRecord {
                path: self.path.clone(),
                record,
            });
        }
        let w = self.info.domain.window_ns();
        let start = record
            .checked_mul(w)
            .ok_or_else(|| EpisodeError::MissingRecord {
                path: self.path.clone(),
                record,
            })?;
        self.read_window(record, start, start.saturating_add(w))
    }

    /// Reads every record of the file, in index order.
    pub fn episodes(&self) -> Result<Vec<Episode>> {
        self.info.records.iter().map(|&r| self.episode(r)).collect()
    }

    fn chunks_overlapping(&self, start: u64, end: u64) -> Vec<ChunkIndex> {
        self.summary
            .chunk_indexes
            .iter()
            .filter(|c| c.message_start_time < end && c.message_end_time >= start)
            .cloned()
            .collect()
    }

    fn read_window(&self, record: u64, start: u64, end: u64) -> Result<Episode> {
        let mut rec: Option<RecordMsg> = None;
        let mut demos: Vec<Demonstration> = Vec::new();
        let mut images: Vec<EpisodeImage> = Vec::new();
        let mut calibrations = BTreeMap::new();
        let mut robustness: Vec<(u32, f64)> = Vec::new();
        for chunk in self.chunks_overlapping(start, end) {
            let offset = chunk.chunk_start_offset;
            let body = self.record_body(offset, chunk.chunk_length, op::CHUNK)?;
            let bad = |reason: String| EpisodeError::Malformed {
                path: self.path.clone(),
                offset,
                reason,
            };
            // The chunk record again with its opcode and length, read by mcap's
            // linear reader with CRC pre-validation and a length limit, so a
            // corrupt chunk is an error before any record inside it is trusted.
            let mut rec_bytes = Vec::with_capacity(body.len() + 9);
            rec_bytes.push(op::CHUNK);
            rec_bytes.extend_from_slice(&(body.len() as u64).to_le_bytes());
            rec_bytes.extend_from_slice(&body);
            let records = chunk_records(&rec_bytes).map_err(|e| bad(e.to_string()))?;
            for r in records {
                let Record::Message { header, data } = r else {
                    continue;
                };
                if header.log_time < start || header.log_time >= end {
                    continue;
                }
                let Some(channel) = self.summary.channels.get(&header.channel_id) else {
                    return Err(bad(format!(
                        "message on unknown channel {}",
                        header.channel_id
                    )));
                };
                let topic = channel.topic.as_str();
                let msg_err = |reason: String| EpisodeError::Message {
                    path: self.path.clone(),
                    offset,
                    topic: topic.to_owned(),
                    log_time: header.log_time,
                    reason,
                };
                if topic == TOPIC_RECORD {
                    let m: RecordMsg =
                        serde_json::from_slice(&data).map_err(|e| msg_err(e.to_string()))?;
                    if !readable_version(m.format_version) {
                        return Err(EpisodeError::Version {
                            path: self.path.clone(),
                            found: m.format_version,
                            expected: FORMAT_VERSION,
                        });
                    }
                    rec = Some(m);
                } else if topic == TOPIC_DEMO {
                    let m: DemoMsg =
                        serde_json::from_slice(&data).map_err(|e| msg_err(e.to_string()))?;
                    demos.push(Demonstration::from_msg(m).map_err(|e| msg_err(e.to_string()))?);
                } else if topic == TOPIC_ROBUSTNESS {
                    let m: RobustnessMsg =
                        serde_json::from_slice(&data).map_err(|e| msg_err(e.to_string()))?;
                    robustness.push((m.t, m.value()));
                } else if let Some(rest) = topic
                    .strip_prefix("/camera/")
                    .or_else(|| topic.strip_prefix("/raster/"))
                {
                    let (view, what) = rest.split_once('/').unwrap_or((rest, ""));
                    if what == "calibration" {
                        let c = foxglove::messages::CameraCalibration::decode(&data[..])
                            .map_err(|e| msg_err(e.to_string()))?;
                        calibrations.insert(view.to_owned(), calibration_from_proto(c));
                    } else {
                        let img = foxglove::messages::CompressedImage::decode(&data[..])
                            .map_err(|e| msg_err(e.to_string()))?;
                        images.push(EpisodeImage {
                            topic: topic.to_owned(),
                            view: view.to_owned(),
                            palette: what.to_owned(),
                            frame_id: img.frame_id,
                            format: img.format,
                            png: img.data.to_vec(),
                        });
                    }
                }
            }
        }
        let record_msg = rec.ok_or_else(|| EpisodeError::MissingRecord {
            path: self.path.clone(),
            record,
        })?;
        demos.sort_by_key(|d| d.demo);
        images.sort_by(|a, b| a.topic.cmp(&b.topic));
        robustness.sort_by_key(|r| r.0);
        Ok(Episode {
            file: self.path.clone(),
            record: record_msg,
            demos,
            images,
            calibrations,
            robustness: robustness.into_iter().map(|r| r.1).collect(),
        })
    }
}

/// Fills `buf` from `file` at `offset` without moving a shared cursor.
#[cfg(unix)]
fn read_exact_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
}

/// Fills `buf` from `file` at `offset` without moving a shared cursor.
#[cfg(windows)]
fn read_exact_at(file: &File, mut buf: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    use std::os::windows::fs::FileExt;
    while !buf.is_empty() {
        match file.seek_read(buf, offset)? {
            0 => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            n => {
                buf = &mut buf[n..];
                offset += n as u64;
            }
        }
    }
    Ok(())
}

/// Parses the records inside one top-level chunk record (`bytes` = opcode,
/// length, body), validating the chunk CRC before yielding anything.
fn chunk_records(bytes: &[u8]) -> mcap::McapResult<Vec<Record<'static>>> {
    use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let opts = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_prevalidate_chunk_crcs(true)
        .with_record_length_limit(MAX_RECORD as usize);
    let mut reader = LinearReader::new_with_options(opts);
    let mut rest = bytes;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { data, opcode } => {
                out.push(mcap::parse_record(opcode, data)?.into_owned());
            }
        }
    }
    Ok(out)
}

fn calibration_from_proto(c: foxglove::messages::CameraCalibration) -> CameraCalibration {
    let arr = |v: &[f64], out: &mut [f64]| {
        for (o, x) in out.iter_mut().zip(v) {
            *o = *x;
        }
    };
    let mut k = [0.0; 9];
    let mut r = [0.0; 9];
    let mut p = [0.0; 12];
    arr(&c.k, &mut k);
    arr(&c.r, &mut r);
    arr(&c.p, &mut p);
    CameraCalibration {
        frame_id: c.frame_id,
        width: c.width,
        height: c.height,
        distortion_model: c.distortion_model,
        D: c.d,
        K: k,
        R: r,
        P: p,
    }
}
