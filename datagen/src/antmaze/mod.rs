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
//! The world itself (the maze map, the rapier ant, gait, follower, rollouts
//! and the execution of a candidate for evaluation) lives in
//! [`vtla_sim::antmaze`]; its modules are re-exported here under their own
//! names, so `antmaze::ant`, `antmaze::Maze` etc. read as before.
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
pub mod astar;
pub mod calibrate;
pub mod generate;
pub mod record;
pub mod tasks;

pub use vtla_sim::antmaze::{ant, error, follower, gait, maze, rollout};

pub use ant::{ACT_DIM, Ant, OBS_DIM, upright};
pub use astar::{SearchMode, plan};
pub use error::{AntMazeError, Result};
pub use follower::{Follower, FollowerParams};
pub use gait::{Gait, GaitParams};
pub use generate::{AntOutcome, Failure, GenerateConfig, generate_record, summarize};
pub use maze::{Cell, Maze};
pub use record::{AntRecord, Demonstration};
pub use rollout::{HORIZON, Rollout};
pub use tasks::{Family, Structure, TaskPlan};
