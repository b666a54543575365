//! AntMaze domain: a physically simulated MuJoCo-style ant in the 9 x 12 maze.
//!
//! Principal types and data flow, per record:
//!
//! ```text
//! TaskPlan::sample (tasks.rs: family, regions, A* route via astar::plan)
//!   -> Follower (follower.rs: jittered cell centres -> heading, speed)
//!   -> Gait (gait.rs: CPG -> joint targets -> PD -> 8 actions in [-1, 1])
//!   -> Ant (ant.rs: rapier3d multibody, 0.01 s contacts, 0.05 s control, 29-number obs)
//!   => Rollout (rollout.rs: 513 observations, 512 actions)
//!   -> calibrate (calibrate.rs: F intervals from entry/exit times; exact robustness > 0
//!      by the core scorer vtla::eval::antmaze_robustness)
//!   -> AntRecord (record.rs: the task and its Demonstrations) ; generate.rs: one record
//!      (generate_record -> AntOutcome, Failure) and its Summary; the dataset
//!      driver (crate::episode) runs records in parallel and writes MCAP
//! ```
//!
//! For evaluation, [`execute_actions`] replays a candidate's actions and
//! [`follow_path`] tracks a candidate's xy path with the same follower and
//! gait, both in the same ant from an episode's start state (execute.rs);
//! [`track_path`] executes a candidate's xy path closed loop with a
//! time-indexed tracker and [`wall_crossing`] finds a path through a wall
//! cell (track.rs).
//!
//! [`Maze`] holds the map and the frame (4 m cells, `x = 4(col+0.5) - 24`,
//! `y = 18 - 4(row+0.5)` for the large maze). Every random choice of record `i`
//! comes from [`crate::seed::record_rng`]`(seed, i)`; rapier runs single-threaded,
//! so records are reproducible and independent of the thread count.
//!
//! ```
//! use vtla_datagen::antmaze::{Maze, SearchMode, plan};
//! use rand::SeedableRng;
//! let maze = Maze::large();
//! assert_eq!(maze.cell_centre((1, 1)), [-18.0, 12.0]);
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let path = plan(&maze, (1, 1), (1, 4), &[], &SearchMode::default(), &mut rng).unwrap();
//! assert_eq!(path, vec![(1, 1), (1, 2), (1, 3), (1, 4)]);
//! ```
pub mod ant;
pub mod astar;
pub mod calibrate;
pub mod error;
pub mod execute;
pub mod follower;
pub mod gait;
pub mod generate;
pub mod maze;
pub mod record;
pub mod rollout;
pub mod tasks;
pub mod track;

pub use ant::{ACT_DIM, Ant, OBS_DIM};
pub use astar::{SearchMode, plan};
pub use error::{AntMazeError, Result};
pub use execute::{Execution, execute_actions, follow_path, upright};
pub use follower::{Follower, FollowerParams};
pub use gait::{Gait, GaitParams};
pub use generate::{AntOutcome, Failure, GenerateConfig, generate_record, summarize};
pub use maze::{Cell, Maze};
pub use record::{AntRecord, Demonstration};
pub use rollout::{HORIZON, Rollout};
pub use tasks::{Family, Structure, TaskPlan};
pub use track::{TrackParams, Tracked, track_path, wall_crossing};
