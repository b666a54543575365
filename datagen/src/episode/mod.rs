//! MCAP episode writing and the dataset driver (format: `docs/episode-format.md`,
//! reader: [`vtla::episode`]).
//!
//! Principal types and data flow:
//!
//! ```text
//! DatasetConfig (dataset.toml) + Shard ──> dataset::generate
//!    per file k of the shard (skipped when episodes-k.mcap exists):
//!      records in parallel (panda::generate_record / antmaze::generate_record)
//!      ──> PandaEpisodes / AntEpisodes (render once-created renderer, build messages)
//!      ──> EpisodeWriter (.episodes-k.mcap.tmp, create_new) ──> sidecar episodes-k.json
//!      ──> EpisodeWriter::finish (metadata, summary, fsync, publish without overwrite)
//!    all files present ──> build_index: index.json + summary.json
//! ```
//!
//! - [`EpisodeWriter`]: builder-made, `#[must_use]`, explicit `finish()`;
//!   zstd chunks (single-threaded, so bytes do not depend on the machine),
//!   channels registered in a fixed order, log times from the simulation clock.
//! - [`PandaEpisodes`], [`AntEpisodes`]: the per-domain message builders.
//! - [`DatasetConfig`], [`Shard`] (`config.rs`), [`generate`] (the driver,
//!   `dataset.rs`), [`build_index`] and the sidecars (`index.rs`).

mod antmaze;
mod check;
mod config;
mod config_check;
mod dataset;
mod error;
mod fox;
mod index;
mod panda;
mod writer;

pub use crate::panda::panda_aps;
pub use antmaze::AntEpisodes;
pub use check::check_episode_file;
pub use config::{
    AntSettings, DatasetConfig, GENERATOR_REVISION, PaletteChoice, Shard, read_config,
};
pub use dataset::{Progress, RunReport, generate, prepare};
pub use error::{EpisodeWriteError, Result};
pub use index::{FileIndex, FileTiming, TallyEntry, build_index, file_name};
pub use panda::{GRIDS, PandaEpisodes, STEP_NS, StageTimes, serde_name};
pub use writer::{CHUNK_SIZE, EpisodeWriter, EpisodeWriterBuilder, publish, write_file};
