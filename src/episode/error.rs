//! [`EpisodeError`]: what can go wrong reading episode files and datasets.

use std::path::PathBuf;

/// Errors of the episode reader. Every variant that concerns a file names it,
/// and every variant about its content names the byte offset where reading
/// failed (the start of the bad record or chunk).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeError {
    /// The file or directory could not be read.
    #[error("reading {path}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file ends inside a record (or before the MCAP footer).
    #[error(
        "truncated MCAP file {path}: incomplete record at byte offset {offset} (file has {len} bytes)"
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Offset of the first incomplete record.
        offset: u64,
        /// File length.
        len: u64,
    },
    /// The MCAP container is malformed.
    #[error("bad MCAP file {path} at byte offset {offset}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Offset of the bad record or chunk.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// A message does not decode with its schema.
    #[error(
        "bad message on {topic} in {path} (chunk at byte offset {offset}, log time {log_time} ns): {reason}"
    )]
    Message {
        /// The file.
        path: PathBuf,
        /// Offset of the chunk holding the message.
        offset: u64,
        /// Topic.
        topic: String,
        /// Message log time.
        log_time: u64,
        /// What is wrong.
        reason: String,
    },
    /// The file or dataset is of another format version.
    #[error(
        "{path}: episode format version {found}, this reader reads versions {oldest} to {expected}",
        oldest = super::format::OLDEST_READ_VERSION
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// Version found.
        found: u32,
        /// Newest version this reader reads (from `OLDEST_READ_VERSION` up).
        expected: u32,
    },
    /// The dataset index is malformed or refers to something missing.
    #[error("bad dataset index {path}: {reason}")]
    Index {
        /// The index file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A record asked for is not in the file or dataset.
    #[error("record {record} not found in {path}")]
    MissingRecord {
        /// The file or dataset directory.
        path: PathBuf,
        /// Record index.
        record: u64,
    },
    /// An image does not decode.
    #[error("image {topic} of record {record}: {reason}")]
    Image {
        /// Image topic.
        topic: String,
        /// Record index.
        record: u64,
        /// What is wrong.
        reason: String,
    },
    /// An array field has the wrong shape or encoding.
    #[error("array {name}: {reason}")]
    Array {
        /// Array name.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

/// Result of the episode reader.
pub type Result<T> = std::result::Result<T, EpisodeError>;
