//! Integration tests of the learning crate (one test binary).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod cli_eval;
mod cli_plan;
mod evaluation;
mod fixture;
mod model;
mod training;
