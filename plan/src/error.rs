//! [`PlanError`]: why planning failed or refused its input.

use std::path::PathBuf;

/// Why [`crate::plan`] or [`crate::write_outputs`] failed.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The model, the scorer or a checkpoint (the learning crate's error).
    #[error(transparent)]
    Learn(#[from] vtla_learn::LearnError),
    /// The scene file was refused.
    #[error(transparent)]
    Scene(#[from] vtla_datagen::scene_file::SceneFileError),
    /// An episode file could not be written.
    #[error(transparent)]
    Write(#[from] vtla_datagen::episode::EpisodeWriteError),
    /// The scene's episode could not be read back.
    #[error(transparent)]
    Episode(#[from] vtla::episode::EpisodeError),
    /// A libtorch operation failed.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// The run's configuration does not fit the scene.
    #[error("{path}: {reason}")]
    Run {
        /// The run directory or checkpoint.
        path: PathBuf,
        /// What does not fit.
        reason: String,
    },
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An output could not be serialised.
    #[error("{path}: {source}")]
    Json {
        /// The output file.
        path: PathBuf,
        /// The serialisation error.
        source: serde_json::Error,
    },
}

/// The crate's result.
pub type Result<T> = std::result::Result<T, PlanError>;

impl PlanError {
    /// Whether the error refuses the input (a scene file rule, a run that
    /// does not fit, a learning-crate input error) rather than failed work.
    pub fn is_refusal(&self) -> bool {
        match self {
            PlanError::Scene(_) | PlanError::Run { .. } => true,
            PlanError::Learn(e) => e.is_refusal(),
            _ => false,
        }
    }
}
