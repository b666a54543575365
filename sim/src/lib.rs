//! `vtla-sim`: the worlds of vtla, run.
//!
//! What both the dataset generator (`vtla-datagen`) and the learning side
//! (`vtla-learn`) need to *run* a scene rather than to sample or learn it:
//!
//! - [`antmaze`]: the AntMaze map ([`antmaze::Maze`]) and the rapier3d ant
//!   ([`antmaze::Ant`]) with its gait ([`antmaze::Gait`]), waypoint follower
//!   ([`antmaze::Follower`]), rollouts ([`antmaze::Rollout`]) and the
//!   execution of a candidate ([`antmaze::execute_actions`],
//!   [`antmaze::follow_path`]).
//! - [`render`]: the headless wgpu renderer ([`render::Renderer`]), the Panda
//!   camera views ([`render::PandaRenderer`]), the AntMaze rasters
//!   ([`render::MazeRaster`]), contact sheets, and a stored episode's views
//!   drawn again in any palette ([`render::EpisodeViews`]).
//!
//! Data comes from the core crate `vtla` (scene objects, cameras, palettes,
//! the robot model, episodes) and goes to datagen's episode writer (images,
//! demonstrations) and to evaluation (re-rendered views, executed paths).
//! This crate never depends on `vtla-datagen` or on libtorch; a test of the
//! workspace checks the dependency floors.

pub mod antmaze;
pub mod render;
