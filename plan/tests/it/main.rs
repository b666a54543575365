//! Integration tests of `vtla-plan`.

// The learning crate's tiny datasets and models (one definition for both
// crates' tests).
#[path = "../../../learn/tests/it/fixture.rs"]
#[allow(dead_code)]
mod fixture;

mod cli_plan;
