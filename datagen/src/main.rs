//! `datagen`: command-line front end of [`vtla_datagen`].

use std::process::ExitCode;

use clap::Parser;

/// Generate vtla datasets (robot summaries for now; scenes and episodes follow).
#[derive(Debug, Parser)]
#[command(name = "datagen", version, about)]
struct Args {}

fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("datagen has no subcommands yet")
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
