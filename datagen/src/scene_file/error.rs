//! [`SceneFileError`]: why a scene file (or a `--task` text) was refused.

use std::path::PathBuf;

/// A refused scene file. `Display` names the file first, then where in it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneFileError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Not TOML, or a key of the wrong type or unknown (toml's message names
    /// the line, the column and the key).
    #[error("{path}: {message}")]
    Toml {
        /// The file.
        path: PathBuf,
        /// toml's message.
        message: String,
    },
    /// A value that breaks a rule.
    #[error("{path}: {at}: {value}; allowed: {allowed}")]
    Value {
        /// The file (or `--task` for a task given on the command line).
        path: PathBuf,
        /// Where: `key objects[2].size`, or `task, column 14`.
        at: String,
        /// The value found.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// The task text does not parse.
    #[error("{path}: task: {source}")]
    TaskSyntax {
        /// The file (or `--task`).
        path: PathBuf,
        /// The parser's error, with line, column and a caret.
        source: vtla::stl::ParseError,
    },
    /// A stored record that has no scene-file form (export only).
    #[error("record {record}: {reason}")]
    Export {
        /// Record index.
        record: u64,
        /// What is missing or unexpected.
        reason: String,
    },
}

/// Result of scene-file operations.
pub type Result<T> = std::result::Result<T, SceneFileError>;
