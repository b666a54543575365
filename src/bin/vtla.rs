//! `vtla`: the core library's command line, free of libtorch and wgpu.
//! `vtla robustness` gives the exact (or smooth) STL robustness of the
//! traces of a signals file, exactly as `vtla-eval robustness` does (both
//! run [`vtla::eval::RobustnessArgs::run`]).

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use vtla::eval::RobustnessArgs;

/// The vtla core tools (no libtorch).
///
/// Example:
///   vtla robustness --formula '(!inB U[0,3] (inA | inC))' --signals tests/data/eval/demo-signals.json
#[derive(Debug, Parser)]
#[command(name = "vtla", version, verbatim_doc_comment)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Robustness(RobustnessArgs),
}

fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Robustness(a) => println!("{}", a.run()?),
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
