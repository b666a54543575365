//! [`LearnError`]: what the learning crate reports.

use std::path::PathBuf;

/// Errors of model building, data loading, training and sampling.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A configuration value is out of range or unparsable.
    #[error("config {origin}: {reason}")]
    Config {
        /// File or source of the value.
        origin: String,
        /// What is wrong.
        reason: String,
    },
    /// Reading episodes failed.
    #[error(transparent)]
    Episode(#[from] vtla::episode::EpisodeError),
    /// The dataset cannot be used for training.
    #[error("dataset {path}: {reason}")]
    Dataset {
        /// Dataset directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A run directory is inconsistent with the command.
    #[error("run {path}: {reason}")]
    Run {
        /// Run directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An evaluation directory (`vtla-eval success --out`, the input of
    /// `compare` and `report`) is inconsistent with the command or unreadable.
    #[error("evaluation {path}: {reason}")]
    Evaluation {
        /// Evaluation directory.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint is unreadable or does not match the model.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// Checkpoint file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The loss became NaN or infinite.
    #[error(
        "non-finite loss at step {step} (stage {stage}): flow {flow}, grounding {grounding}; \
         the run stopped; last good checkpoint: {checkpoint}"
    )]
    NonFinite {
        /// Optimiser step.
        step: u64,
        /// Stage name.
        stage: String,
        /// Flow loss.
        flow: f64,
        /// Grounding loss.
        grounding: f64,
        /// The last checkpoint with finite weights (or why there is none).
        checkpoint: String,
    },
    /// The weights became NaN or infinite (found before a checkpoint write).
    #[error(
        "non-finite weights after step {step} (stage {stage}), not saved; the run stopped; \
         last good checkpoint: {checkpoint}"
    )]
    NonFiniteWeights {
        /// Optimiser steps done.
        step: u64,
        /// Stage name.
        stage: String,
        /// The last checkpoint with finite weights (or why there is none).
        checkpoint: String,
    },
    /// An evaluation-time intervention could not be applied to an episode
    /// (the record's graph, a missing renderer, re-rendering).
    #[error(transparent)]
    Intervention(#[from] crate::eval::intervention::InterventionError),
    /// The dataset cannot supply the task set asked for.
    #[error(transparent)]
    TaskSet(#[from] crate::eval::TaskSetError),
    /// Two evaluations cannot be paired.
    #[error(transparent)]
    Compare(#[from] crate::eval::CompareError),
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
    /// File-system error.
    #[error("cannot access {path}")]
    Io {
        /// Path involved.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
}

/// The [`LearnError::Io`] of an operation on `path`, for `map_err`.
impl LearnError {
    /// Whether the error is about an input (a configuration, dataset, run,
    /// evaluation directory, checkpoint or episode file) rather than failed
    /// work: binaries exit 2 for it (`vtla::exit`).
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            LearnError::Config { .. }
                | LearnError::Dataset { .. }
                | LearnError::Run { .. }
                | LearnError::Evaluation { .. }
                | LearnError::Checkpoint { .. }
                | LearnError::Episode(_)
                | LearnError::Intervention(_)
                | LearnError::TaskSet(_)
                | LearnError::Compare(_)
        )
    }
}

pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> LearnError + '_ {
    move |source| LearnError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Result with [`LearnError`].
pub type Result<T> = std::result::Result<T, LearnError>;
