//! Integration tests of `vtla-plan`.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

// The learning crate's tiny datasets and models (one definition for both
// crates' tests).
#[path = "../../../learn/tests/it/fixture.rs"]
#[allow(dead_code)]
mod fixture;

mod cli_plan;
