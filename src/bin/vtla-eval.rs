//! `vtla-eval`: score trajectories against STL tasks.
//!
//! `vtla-eval robustness --formula TEXT --signals FILE.json [--all-times]`
//! prints the exact robustness of each trace. Success@K and the evaluation
//! protocol arrive with the trainer.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use vtla::eval::{SignalsFile, robustness_json};
use vtla::stl::{Formula, Monitor, SmoothMonitor, SmoothWorkspace};

/// Evaluate trajectories against Signal Temporal Logic tasks.
#[derive(Debug, Parser)]
#[command(name = "vtla-eval", version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Robustness of each trace of a signals file under one formula.
    ///
    /// Prints `{"robustness": [rho_0, ...]}`: the exact robustness at t = 0 of
    /// each trace (with --all-times, one array per trace). A trace satisfies
    /// the formula when its value is > 0. Infinities are written "inf"/"-inf".
    ///
    /// Example:
    ///   vtla-eval robustness --formula '(F[0,50] inA & G[0,63] !inO)' --signals sig.json
    #[command(verbatim_doc_comment)]
    Robustness {
        /// The formula, e.g. `(!inB U[5,40] (inA | inC))`: F[a,b], G[a,b], U[a,b]
        /// (integer steps), `!`, `&`, `|`, parentheses, true, false, predicate names.
        #[arg(long)]
        formula: String,
        /// JSON file `{"traces": [{"<predicate>": [h(0), h(1), ...], ...}, ...]}`
        /// with one value per step (numbers, or "inf"/"-inf"); all signals of all
        /// traces the same length.
        #[arg(long, value_name = "FILE.json")]
        signals: PathBuf,
        /// Print the robustness at every step instead of only t = 0.
        #[arg(long)]
        all_times: bool,
        /// Print the smooth (log-sum-exp) robustness with this temperature
        /// instead of the exact one (the reference uses 500 for Panda, 5000 for
        /// AntMaze).
        #[arg(long, value_name = "TAU")]
        smooth: Option<f64>,
    },
}

fn robustness(
    formula: &str,
    signals: &PathBuf,
    all_times: bool,
    smooth: Option<f64>,
) -> Result<()> {
    let formula: Formula = formula.parse().context("invalid --formula")?;
    let text = std::fs::read_to_string(signals)
        .with_context(|| format!("cannot read signals file {}", signals.display()))?;
    let file = SignalsFile::from_json(&text)
        .with_context(|| format!("invalid signals file {}", signals.display()))?;
    let names = formula.predicates();
    file.check_predicates(&names).with_context(|| {
        format!(
            "signals file {} does not fit the formula",
            signals.display()
        )
    })?;
    let results: Vec<Vec<f64>> = match smooth {
        None => {
            let monitor = Monitor::<f64>::new(&formula);
            let traces = file
                .traces
                .iter()
                .map(|t| monitor.trace_from_columns(t))
                .collect::<Result<Vec<_>, _>>()?;
            if all_times {
                monitor.robustness_trace_batch(&traces)
            } else {
                monitor
                    .robustness_batch(&traces)
                    .into_iter()
                    .map(|r| vec![r])
                    .collect()
            }
        }
        Some(tau) => {
            anyhow::ensure!(
                tau > 0.0 && tau.is_finite(),
                "--smooth needs a positive temperature, got {tau}"
            );
            let monitor = SmoothMonitor::<f64>::new(&formula, tau);
            let mut ws = SmoothWorkspace::default();
            file.traces
                .iter()
                .map(|t| {
                    let trace = monitor.trace_from_columns(t)?;
                    Ok(if all_times {
                        monitor.robustness_trace(&trace)
                    } else {
                        vec![monitor.robustness(&mut ws, &trace)]
                    })
                })
                .collect::<Result<_, vtla::stl::StlError>>()?
        }
    };
    println!("{}", robustness_json(&results, all_times));
    Ok(())
}

fn run(args: Args) -> Result<()> {
    match args.command {
        Command::Robustness {
            formula,
            signals,
            all_times,
            smooth,
        } => robustness(&formula, &signals, all_times, smooth),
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
