//! `datagen`: command-line front end of [`vtla_datagen`].

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod generate_cmd;
mod render_cmd;
mod robot_cmd;
mod tasks_cmd;

/// Generate vtla datasets: MCAP episodes, dataset index and summary.
#[derive(Debug, Parser)]
#[command(
    name = "datagen",
    version,
    about,
    args_conflicts_with_subcommands = true
)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// Without a subcommand: generate a dataset (`--domain panda --records N --out DIR`).
    #[command(flatten)]
    generate: generate_cmd::GenerateArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render one record's views into a contact sheet PNG.
    Render(render_cmd::RenderArgs),
    /// Merge the per-file indexes of a (sharded) dataset into index.json and summary.json.
    Index(generate_cmd::IndexArgs),
    /// Load a URDF and print its summary, or forward kinematics as JSON.
    Robot(robot_cmd::RobotArgs),
    /// List the sampled scene and task of every record as JSON lines (no solving or rendering).
    Tasks(tasks_cmd::TasksArgs),
}

fn run(args: Args) -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    match args.command {
        Some(Command::Render(a)) => render_cmd::run(a),
        Some(Command::Index(a)) => generate_cmd::run_index(a),
        Some(Command::Robot(a)) => robot_cmd::run(a),
        Some(Command::Tasks(a)) => tasks_cmd::run(a),
        None => generate_cmd::run(args.generate),
    }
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
