//! `vtla-datagen`: the dataset generator.
//!
//! Turns a seed and a record count into episodes: scene sampling, STL task
//! sampling, expert trajectories, rendering and MCAP writing live here as
//! submodules. The `datagen` binary in `main.rs` is a thin command-line front
//! end over this library.
//!
//! - [`panda`]: tabletop scenes, the four STL task families
//!   ([`panda::PandaTask`]) and the verified expert solver
//!   ([`panda::PandaSolver`]).
//! - [`summary`]: `summary.json` of a dataset, shared by both domains.
//! - [`antmaze`]: AntMaze tasks: A* planner, four task families with
//!   calibrated formulas verified on rollouts of the simulated ant.
//! - [`episode`]: MCAP episode writer, dataset driver (sharding, resume,
//!   index); read back with [`vtla::episode`].
//! - [`scene_file`]: a user's own scene and task as TOML, checked by the
//!   generator's own rules, and a stored record written as one.
//! - [`task_list`]: the sampled scene and task of every record, as
//!   `datagen tasks` lists them (no solving, simulating or rendering).
//! - [`seed`]: per-record RNGs, the determinism contract ([`seed::record_rng`]).
//!
//! The worlds themselves (the rapier ant, its gait and follower, and the
//! headless wgpu renderer of the camera views and rasters) live in the
//! simulation crate [`vtla_sim`], which the learning side uses too;
//! [`antmaze`] re-exports the world's modules beside its task code.

pub mod antmaze;
pub mod episode;
pub mod panda;
pub mod scene_file;
pub mod seed;
pub mod summary;
pub mod task_list;
