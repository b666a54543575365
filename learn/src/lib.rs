//! `vtla-learn`: the Vision-TL-Action model, its baselines, training and
//! sampling, on libtorch (through `tch`).
//!
//! Data flow: datagen episodes (`vtla::episode::Dataset`) are decoded once
//! into a [`data::EpisodeTensors`]; [`train::train`] fits a
//! [`model::FlowModel`] (configured by [`config::RunConfig`]) and writes
//! checkpoints (safetensors + JSON config header) into a run directory;
//! [`Policy`] loads a checkpoint and samples candidate trajectories;
//! [`eval`] runs the Success@K protocol, interventions and the grounding
//! audit on them (`vtla-eval`).
//!
//! Principal types: [`config::RunConfig`], [`model::FlowModel`],
//! [`data::EpisodeTensors`], [`Policy`], [`train::TrainOptions`].
//!
//! Only this crate links libtorch: the core library and `vtla-datagen`
//! build without it.

pub mod allocator;
pub mod cli;
pub mod config;
pub mod data;
mod device;
mod error;
pub mod eval;
pub mod model;
pub mod plot;
mod policy;
pub mod tensor_io;
pub mod train;

pub use device::{CudaState, DeviceChoice, DeviceError, cuda_state};
pub use error::{LearnError, Result};
pub use policy::{Draws, EpisodeInput, Policy, integrate_controls, mix, with_torch_seed};

/// Git revision this crate was built from (`unknown` outside a checkout).
pub const GIT_REVISION: &str = env!("VTLA_GIT_REVISION");

/// Logging of the crate's binaries: to standard error, colour only on a
/// terminal, level from `RUST_LOG` or `default` (e.g. `"info"`).
pub fn init_logging(default: &str) {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| default.into()),
        )
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .init();
}
