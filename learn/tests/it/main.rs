//! Integration tests of the learning crate (one test binary).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod cli_eval;
mod evaluation;
mod faults;
mod fidelity;
mod fixture;
mod hand_values;
mod linking;
mod model;
mod training;
mod user_found;
