//! [`EpisodeWriteError`]: failures of the episode writer and the dataset driver.

use std::path::PathBuf;

/// Errors of episode writing and dataset generation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EpisodeWriteError {
    /// File system error on `path`.
    #[error("{path}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library failed.
    #[error("writing MCAP {path}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("encoding a message for {topic}: {reason}")]
    Encode {
        /// Topic.
        topic: String,
        /// The cause.
        reason: String,
    },
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] vtla_sim::render::RenderError),
    /// Robot model failure (FK, URDF).
    #[error(transparent)]
    Robot(#[from] vtla::robot::RobotError),
    /// Task graph failure.
    #[error(transparent)]
    Stl(#[from] vtla::stl::StlError),
    /// Camera model failure.
    #[error(transparent)]
    Camera(#[from] vtla::camera::CameraError),
    /// The output already exists (never overwritten).
    #[error("refusing to overwrite existing output {0}")]
    Exists(PathBuf),
    /// The directory holds a dataset made with another configuration.
    #[error(
        "{path} holds a dataset with a different configuration ({diff}); use another --out DIR or the same flags"
    )]
    ConfigMismatch {
        /// `dataset.toml` of the directory.
        path: PathBuf,
        /// First differing line.
        diff: String,
    },
    /// Bad configuration.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A configuration value out of its allowed range.
    #[error("invalid configuration: {key} = {value}: allowed {allowed}")]
    ConfigValue {
        /// The key, dotted as in the TOML file (`panda.scene.float_probability`).
        key: String,
        /// The value given.
        value: String,
        /// The allowed range or values.
        allowed: String,
    },
    /// The dataset is incomplete (some files missing) when building the index.
    #[error(
        "{dir}: {missing} of {files} episode files are missing (first: {first}); run the remaining shards first"
    )]
    Incomplete {
        /// Dataset directory.
        dir: PathBuf,
        /// Missing file count.
        missing: usize,
        /// Planned file count.
        files: usize,
        /// First missing file.
        first: String,
    },
    /// An existing episode file is damaged (truncated, bit-flipped, ...).
    #[error("{path}: damaged episode file: {reason}")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong, and about where.
        reason: String,
    },
    /// Reading back an existing file failed.
    #[error(transparent)]
    Read(#[from] vtla::episode::EpisodeError),
}

/// Result of the episode writer.
pub type Result<T> = std::result::Result<T, EpisodeWriteError>;

/// `map_err` helper for io errors on `path`.
pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> EpisodeWriteError + '_ {
    move |source| EpisodeWriteError::Io {
        path: path.to_owned(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message and its causes as `anyhow`'s `{:#}` prints them.
    fn chain(e: &dyn std::error::Error) -> String {
        let mut s = e.to_string();
        let mut cur = e.source();
        while let Some(c) = cur {
            s += &format!(": {c}");
            cur = c.source();
        }
        s
    }

    #[test]
    fn regress_os_error_printed_once() {
        let os = || std::io::Error::from_raw_os_error(17);
        let errors = [
            EpisodeWriteError::Io {
                path: PathBuf::from("out/.episodes-00000.mcap.tmp"),
                source: os(),
            },
            EpisodeWriteError::Mcap {
                path: PathBuf::from("out/episodes-00000.mcap"),
                source: mcap::McapError::Io(os()),
            },
            EpisodeWriteError::Read(vtla::episode::EpisodeError::Io {
                path: PathBuf::from("out/index.json"),
                source: os(),
            }),
        ];
        let text = os().to_string();
        for e in &errors {
            let c = chain(e);
            assert_eq!(c.matches(&text).count(), 1, "{c}");
            assert!(c.contains("out/"), "{c}");
        }
    }
}
