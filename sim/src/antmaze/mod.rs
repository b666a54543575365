//! The simulated AntMaze world: the maze map and the rapier3d ant that walks it.
//!
//! Principal types and data flow of one rollout:
//!
//! ```text
//! Maze (maze.rs: the 9 x 12 map, 4 m cells, wall colliders)
//!   -> Follower (follower.rs: waypoints -> heading, speed)
//!   -> Gait (gait.rs: CPG -> joint targets -> PD -> 8 actions in [-1, 1])
//!   -> Ant (ant.rs: rapier3d multibody, 0.01 s contacts, 0.05 s control, 29-number obs)
//!   => Rollout (rollout.rs: observations, actions, falls, stuck, wall contacts)
//! ```
//!
//! Both sides run this world: the dataset generator (`vtla-datagen`) records
//! its demonstrations with [`Rollout::run`], and evaluation (`vtla-learn`)
//! executes a candidate in the same ant: [`track_path`] (track.rs, the
//! executed verdict) drives it along a candidate's xy path on the path's
//! timing; [`execute_actions`] replays a candidate's actions and
//! [`follow_path`] follows its path's shape alone (execute.rs).
//! Task sampling, A* routes and calibration stay in `vtla_datagen::antmaze`.
//!
//! [`Maze`] holds the map and the frame (4 m cells, `x = 4(col+0.5) - 24`,
//! `y = 18 - 4(row+0.5)` for the large maze). rapier runs single-threaded in
//! `f64`, so the same calls give the same bits on any thread count.
//!
//! ```
//! use vtla_sim::antmaze::{Ant, Maze};
//! let maze = Maze::large();
//! assert_eq!(maze.cell_centre((1, 1)), [-18.0, 12.0]);
//! let ant = Ant::new(Some(&maze), [-18.0, 12.0]);
//! assert_eq!(ant.observation()[..2], [-18.0, 12.0]);
//! ```
pub mod ant;
pub mod error;
pub mod execute;
pub mod follower;
pub mod gait;
pub mod maze;
pub mod rollout;
pub mod track;

pub use ant::{ACT_DIM, Ant, OBS_DIM, upright};
pub use error::{AntMazeError, Result};
pub use execute::{Execution, execute_actions, follow_path};
pub use follower::{Follower, FollowerParams};
pub use gait::{Gait, GaitParams};
pub use maze::{Cell, Maze};
pub use rollout::{HORIZON, Rollout};
pub use track::{TrackParams, Tracked, track_path, wall_crossing};
