//! `datagen`: command-line front end of [`vtla_datagen`].

use std::io::IsTerminal as _;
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
        // No colour codes into files and pipes.
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    match args.command {
        Some(Command::Render(a)) => render_cmd::run(a),
        Some(Command::Index(a)) => generate_cmd::run_index(a),
        Some(Command::Robot(a)) => robot_cmd::run(a),
        Some(Command::Tasks(a)) => tasks_cmd::run(a),
        None => generate_cmd::run(args.generate),
    }
}

/// Mesa's drivers print `error: XDG_RUNTIME_DIR is invalid or not set in
/// the environment.` when the variable does not name a directory; a headless
/// run (batch job, container) often has none. Points it at a private
/// temporary directory (mode 0700, removed at exit) instead. Must run before
/// any thread starts.
fn private_runtime_dir() -> Option<tempfile::TempDir> {
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .is_some_and(|d| !d.is_empty() && std::path::Path::new(&d).is_dir());
    if valid {
        return None;
    }
    let dir = tempfile::Builder::new()
        .prefix("datagen-runtime-")
        .tempdir()
        .ok()?;
    // SAFETY: called first thing in `main`, before any other thread exists,
    // so nothing reads the environment concurrently.
    #[allow(unsafe_code)]
    unsafe {
        std::env::set_var("XDG_RUNTIME_DIR", dir.path());
    }
    Some(dir)
}

/// Whether `err` is a failure of the work (exit 1: I/O, MCAP, encoding or
/// rendering while generating) rather than a refusal of the input (exit 2:
/// every other error, e.g. a bad argument, config value, URDF or damaged
/// file); see [`vtla::exit`].
fn failed_at_work(err: &anyhow::Error) -> bool {
    use vtla_datagen::episode::EpisodeWriteError as E;
    err.chain().any(|e| {
        matches!(
            e.downcast_ref::<E>(),
            Some(E::Io { .. } | E::Mcap { .. } | E::Encode { .. } | E::Render(_))
        ) || e.is::<vtla_sim::render::RenderError>()
    })
}

fn main() -> ExitCode {
    let _runtime_dir = private_runtime_dir();
    let args = Args::parse();
    vtla::exit::exit_status(run(args), |e| !failed_at_work(e))
}
