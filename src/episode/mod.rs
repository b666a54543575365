//! Episode files: the reader API that training and evaluation use.
//!
//! A dataset directory holds MCAP episode files (`episodes-NNNNN.mcap`, 256
//! records each by default), their per-file index sidecars
//! (`episodes-NNNNN.json`), the merged [`DatasetIndex`] (`index.json`:
//! record -> file, time window, formula id, family, split), `dataset.toml`
//! (the resolved generation config) and `summary.json`. The format is
//! versioned ([`FORMAT_VERSION`]; the readers also read every version from
//! [`OLDEST_READ_VERSION`]) and described in `docs/episode-format.md`.
//!
//! Principal types:
//! - [`Dataset`]: opens a directory, reads `index.json`, random access by
//!   entry or record index ([`Dataset::get`], [`Dataset::record`]), the
//!   entries of a [`Split`] ([`Dataset::split`]).
//! - [`Split`]: `train` / `val`, a record's side of the split by formula
//!   ([`Split::of`]).
//! - [`EpisodeReader`]: one MCAP file, read through its summary; reading a
//!   record decompresses only the chunks of its time window.
//! - [`Episode`]: one record: [`RecordMsg`] (task text and JSON, family,
//!   formula id, split, objects, predicates, graph features, views with
//!   calibrations, token indices per view and grid), [`EpisodeImage`]s (PNG
//!   bytes, [`EpisodeImage::decode`]), decoded `CameraCalibration`s, the
//!   [`Demonstration`]s as arrays and the per-step robustness of demo 0.
//! - [`format`](mod@format): topics, schemas, message types and the array codec shared
//!   with the writer in `vtla_datagen::episode`.
//!
//! Errors ([`EpisodeError`]) name the file and the byte offset of the bad
//! record or chunk; bad or truncated input never panics.
//!
//! ```no_run
//! use vtla::episode::Dataset;
//! let ds = Dataset::open("data/panda")?;
//! for k in 0..ds.len() {
//!     let ep = ds.get(k)?;
//!     let q = ep.demos[0].q()?; // 65 x 7
//!     let img = ep.image("custom", "unique").map(|i| i.decode(ep.index()));
//!     println!("{} {} {}", ep.record.formula, q.len(), img.is_some());
//! }
//! # Ok::<(), vtla::episode::EpisodeError>(())
//! ```
//!
//! Limitations: the reader reads files written by `vtla-datagen` (format
//! versions 2 and 3, chunked, with a summary section); it does not read arbitrary
//! MCAP files or the Foxglove-only topics (`/scene`, `/robot`, `/tf`, `/vtla/task`).

mod dataset;
mod decoded;
mod error;
pub mod format;
mod reader;

pub use dataset::{Dataset, INDEX_FILE};
pub use decoded::{Array, Demonstration, Episode, EpisodeImage};
pub use error::{EpisodeError, Result};
pub use format::{
    DatasetIndex, DemoMsg, Domain, FORMAT_VERSION, IndexEntry, NdArray, OLDEST_READ_VERSION,
    RecordMsg, Split, UnknownSplit, formula_id, readable_version, split_of,
};
pub use reader::{EpisodeReader, FILE_METADATA, FileInfo};
