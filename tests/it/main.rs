//! Integration tests of the core library `vtla`.
//!
//! All integration tests of this crate live in this one test binary (one module a
//! file): a single binary links the heavy dependencies once, which keeps a clean
//! build small and quick to link. Run one module with e.g.
//! `cargo nextest run -p <crate> -E 'test(/^stl_engine::/)'` or `cargo test --test it stl_engine`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod cli_vtla;
mod crate_floors;
mod episode_format;
mod eval_feasible;
mod robot_collision;
mod robot_fk;
mod robot_ik;
mod robot_rapier;
mod robot_urdf;
mod shared;
mod stl_engine;
mod stl_golden;
