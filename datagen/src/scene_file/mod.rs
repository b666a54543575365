//! Scene files: a user's own scene and STL task as TOML (`docs/scene-file.md`).
//!
//! - [`SceneFile`] (`file.rs`): the TOML document as written (Panda
//!   `[[objects]]`, AntMaze `[[regions]]` by maze cell and `start_cell`,
//!   optional `q0` / `start`, optional `task`), read with
//!   [`SceneFile::load`], written with [`SceneFile::to_toml`], and made from
//!   a stored record with [`SceneFile::from_episode`] (the starting point a
//!   user edits, and the round trip the tests check).
//! - [`SceneFile::check`] (`check.rs`): every rule before any work, the
//!   generator's own where it has one (object sizes and placement ranges of
//!   [`crate::panda::SceneConfig`], its gap and arm rules
//!   [`crate::panda::object_gap`] / [`crate::panda::clears_arm`], free maze
//!   cells, the start noise of [`crate::antmaze::generate::START_NOISE`]),
//!   giving a [`Scene`]: objects, formula, predicate table and task graph.
//! - [`write_scene_episode`] (`episode.rs`): a checked scene as a one-record
//!   episode file written by the dataset's own episode writers (family
//!   [`USER_FAMILY`]), with [`SceneDemos`] as its demonstrations
//!   ([`SceneDemos::start_state`]: the start state only, what a model reads).
//! - [`SceneFileError`] (`error.rs`): each refusal names the file, the key
//!   (or the column of the task text), the value and what is allowed.
//!
//! ```no_run
//! use vtla_datagen::scene_file::{Limits, SceneFile};
//! let path = std::path::Path::new("assets/scenes/panda.toml");
//! let file = SceneFile::load(path)?;
//! let scene = file.check(path, None, &Limits::of(file.domain))?;
//! println!("{} objects, task {}", scene.objects.len(), scene.formula);
//! # Ok::<(), vtla_datagen::scene_file::SceneFileError>(())
//! ```

mod check;
mod episode;
mod error;
mod file;

pub use check::{Limits, Scene};
pub use episode::{SceneDemos, USER_FAMILY, USER_FAMILY_CODE, write_scene_episode};
pub use error::{Result, SceneFileError};
pub use file::{ObjectEntry, RegionEntry, SceneFile};
