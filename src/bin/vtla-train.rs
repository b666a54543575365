//! `vtla-train`: trains the Vision-TL-Action model and its baselines from
//! datagen episodes. The model, its configuration and the training loop are
//! not written yet (see ARCHITECTURE.md); this binary only reports that.

use std::process::ExitCode;

use clap::Parser;

/// Train Vision-TL-Action models from datagen episodes (not available yet).
#[derive(Debug, Parser)]
#[command(name = "vtla-train", version, about)]
struct Args {}

fn main() -> ExitCode {
    let _args = Args::parse();
    eprintln!(
        "error: training is not implemented yet; this release covers the STL engine and data generation"
    );
    ExitCode::from(2)
}
