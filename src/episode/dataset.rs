//! [`Dataset`]: a dataset directory, `index.json` plus the episode files it
//! names, read through one shared [`EpisodeReader`] per file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use super::format::{DatasetIndex, FORMAT_VERSION, IndexEntry, Split, readable_version};
use super::reader::io_err;
use super::{Episode, EpisodeError, EpisodeReader, Result};

/// A dataset directory: `index.json` plus the episode files it names.
///
/// Each episode file is opened once, on first use, and then shared: random
/// access from many threads ([`Dataset::get`]) neither reopens files nor
/// waits on a lock.
#[derive(Debug)]
pub struct Dataset {
    dir: PathBuf,
    index: DatasetIndex,
    /// File name -> its slot in `readers`.
    files: BTreeMap<String, usize>,
    readers: Vec<OnceLock<Arc<EpisodeReader>>>,
}

/// Name of the merged dataset index.
pub const INDEX_FILE: &str = "index.json";

impl Dataset {
    /// Opens `dir` and reads `dir/index.json`.
    pub fn open(dir: impl AsRef<Path>) -> Result<Dataset> {
        let dir = dir.as_ref().to_owned();
        let path = dir.join(INDEX_FILE);
        let text = std::fs::read(&path).map_err(io_err(&path))?;
        let index: DatasetIndex =
            serde_json::from_slice(&text).map_err(|e| EpisodeError::Index {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        if !readable_version(index.format_version) {
            return Err(EpisodeError::Version {
                path,
                found: index.format_version,
                expected: FORMAT_VERSION,
            });
        }
        for e in &index.entries {
            if e.file.contains("..") || Path::new(&e.file).is_absolute() {
                return Err(EpisodeError::Index {
                    path,
                    reason: format!("file name {:?} leaves the dataset directory", e.file),
                });
            }
        }
        let mut files = BTreeMap::new();
        for name in index
            .files
            .iter()
            .chain(index.entries.iter().map(|e| &e.file))
        {
            let next = files.len();
            files.entry(name.clone()).or_insert(next);
        }
        let readers = (0..files.len()).map(|_| OnceLock::new()).collect();
        Ok(Dataset {
            dir,
            index,
            files,
            readers,
        })
    }

    /// The index.
    pub fn index(&self) -> &DatasetIndex {
        &self.index
    }

    /// Index entries (solved records), in record order.
    pub fn entries(&self) -> &[IndexEntry] {
        &self.index.entries
    }

    /// Number of records with demonstrations.
    pub fn len(&self) -> usize {
        self.index.entries.len()
    }

    /// True when no record has a demonstration.
    pub fn is_empty(&self) -> bool {
        self.index.entries.is_empty()
    }

    /// Entries of one split.
    pub fn split(&self, split: Split) -> impl Iterator<Item = &IndexEntry> + '_ {
        self.index
            .entries
            .iter()
            .filter(move |e| e.split == split.as_str())
    }

    /// The reader of one of the dataset's files, opened on first use and
    /// shared afterwards. A file the index does not name is opened afresh.
    pub fn reader(&self, file: &str) -> Result<Arc<EpisodeReader>> {
        let path = self.dir.join(file);
        let Some(slot) = self.files.get(file).and_then(|&k| self.readers.get(k)) else {
            return Ok(Arc::new(EpisodeReader::open(&path)?));
        };
        if let Some(r) = slot.get() {
            return Ok(r.clone());
        }
        // Two threads may both open the file the first time; one result is kept.
        let r = Arc::new(EpisodeReader::open(&path)?);
        Ok(slot.get_or_init(|| r).clone())
    }

    /// The `k`-th entry's episode (random access: reads only its chunks).
    pub fn get(&self, k: usize) -> Result<Episode> {
        let e = self
            .index
            .entries
            .get(k)
            .ok_or_else(|| EpisodeError::MissingRecord {
                path: self.dir.clone(),
                record: k as u64,
            })?;
        self.reader(&e.file)?.episode(e.record)
    }

    /// The episode of record index `record`.
    pub fn record(&self, record: u64) -> Result<Episode> {
        let k = self
            .index
            .entries
            .binary_search_by_key(&record, |e| e.record)
            .map_err(|_| EpisodeError::MissingRecord {
                path: self.dir.clone(),
                record,
            })?;
        self.get(k)
    }
}
