//! Integration tests of `vtla-datagen`.
//!
//! All integration tests of this crate live in this one test binary (one module a
//! file): a single binary links the heavy dependencies once, which keeps a clean
//! build small and quick to link. Run one module with e.g.
//! `cargo nextest run -p <crate> -E 'test(/^render_images::/)'` or `cargo test --test it render_images`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod antmaze_astar;
mod antmaze_determinism;
mod antmaze_rollout;
mod antmaze_routes;
mod antmaze_tasks;
mod antmaze_track;
mod cli_output;
mod datagen_cli;
mod dataset_resume;
mod episode_python;
mod episode_rerender;
mod episode_roundtrip;
mod episode_viewer;
mod eval_scorers;
mod panda_solver;
mod panda_tasks;
mod render_images;
mod robot_cli;
mod scene_file;
#[path = "../../../tests/it/shared.rs"]
mod shared;
mod task_list;
