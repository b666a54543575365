//! What the crate's binaries (`vtla-train`, `vtla-eval`) share: progress
//! bars that also report when standard error is not a terminal
//! ([`Progress`]), the device choice with its reason ([`resolve_device`]),
//! and the exit status rule ([`exit_status`]).
//!
//! # Exit status
//!
//! The workspace's one rule ([`vtla::exit`]): 0 done, 1 the work failed, 2
//! the input was refused. Here a refusal is a [`Refusal`] (what the binaries
//! wrap their own checks in) or a [`LearnError`] about an input (`Config`,
//! `Dataset`, `Run`, `Evaluation`, `Checkpoint`, `Episode`: a dataset, run,
//! checkpoint or evaluation directory that is missing, malformed or
//! inconsistent with the command); libtorch, I/O and non-finite losses are
//! failures.

use std::io::IsTerminal;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tch::Device;

pub use vtla::exit::Refusal;

use crate::{DeviceChoice, LearnError};

/// Seconds between two heartbeat lines of a [`Progress`] when standard error
/// is not a terminal (a log file, CI, `nohup`).
pub const HEARTBEAT: Duration = Duration::from_secs(30);

/// A progress bar on standard error: drawn at 4 Hz on a terminal; elsewhere a
/// plain line at the start and then (`label: pos/len (pct%), elapsed, eta`)
/// every [`HEARTBEAT`], so a long run is never silent in a log.
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
    label: String,
    terminal: bool,
    last_line: Instant,
    every: Duration,
}

impl Progress {
    /// A bar of `total` steps. `template` is an indicatif template for the
    /// terminal (`{msg}`, `{bar:30}`, `{pos}`, `{len}`, ...); `label` starts
    /// the heartbeat lines.
    pub fn new(total: u64, label: &str, template: &str) -> Progress {
        Progress::with_heartbeat(total, label, template, HEARTBEAT)
    }

    /// [`Progress::new`] with another heartbeat interval.
    pub fn with_heartbeat(total: u64, label: &str, template: &str, every: Duration) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let target = if terminal {
            ProgressDrawTarget::stderr_with_hz(4)
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        if !terminal {
            eprintln!("{label}: 0/{total}");
        }
        Progress {
            bar,
            label: label.to_owned(),
            terminal,
            last_line: Instant::now(),
            every,
        }
    }

    /// Moves the bar to `pos`; off a terminal, prints a heartbeat line when
    /// [`HEARTBEAT`] has passed since the last one.
    pub fn set_position(&mut self, pos: u64) {
        self.bar.set_position(pos);
        if !self.terminal && self.last_line.elapsed() >= self.every {
            self.last_line = Instant::now();
            eprintln!("{}", self.heartbeat_line());
        }
    }

    /// Advances the bar by `delta` (see [`Progress::set_position`]).
    pub fn inc(&mut self, delta: u64) {
        self.set_position(self.bar.position() + delta);
    }

    /// The message shown beside the bar (and at the end of heartbeat lines).
    pub fn set_message(&self, msg: String) {
        self.bar.set_message(msg);
    }

    /// Prints a line above the bar (or plainly, off a terminal).
    pub fn println(&self, line: &str) {
        if self.terminal {
            self.bar.println(line);
        } else {
            eprintln!("{line}");
        }
    }

    /// Runs `f` with the bar hidden (for a log line that must not tear it).
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Removes the bar from the terminal.
    pub fn finish(self) {
        self.bar.finish_and_clear();
    }

    /// `label: pos/len (pct%), elapsed 12 s, eta 30 s[, message]`.
    pub fn heartbeat_line(&self) -> String {
        let pos = self.bar.position();
        let len = self.bar.length().unwrap_or(0);
        let pct = if len == 0 {
            100.0
        } else {
            100.0 * pos as f64 / len as f64
        };
        let msg = self.bar.message();
        let tail = if msg.is_empty() {
            String::new()
        } else {
            format!(", {msg}")
        };
        format!(
            "{}: {pos}/{len} ({pct:.0}%), elapsed {:.0} s, eta {:.0} s{tail}",
            self.label,
            self.bar.elapsed().as_secs_f64(),
            self.bar.eta().as_secs_f64(),
        )
    }
}

/// `choice` as a libtorch device ([`DeviceChoice::resolve`] logs what
/// `auto` chose and why); a missing GPU is a [`Refusal`].
pub fn resolve_device(choice: DeviceChoice) -> anyhow::Result<Device> {
    choice.resolve().map_err(Refusal::new)
}

/// Whether `err` is a refusal of the input (module docs): a [`Refusal`] or a
/// [`LearnError`] about an input anywhere in its chain.
pub fn is_refusal(err: &anyhow::Error) -> bool {
    vtla::exit::is_refusal(err)
        || err.chain().any(|e| {
            e.downcast_ref::<LearnError>()
                .is_some_and(LearnError::is_refusal)
        })
}

/// The exit status of a command's result ([`vtla::exit`]'s rule with
/// [`is_refusal`]): prints the error chain once and returns 1 or 2.
pub fn exit_status(result: anyhow::Result<()>) -> ExitCode {
    vtla::exit::exit_status(result, is_refusal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn refusals_anywhere_in_the_chain_exit_with_2() {
        let refused: anyhow::Result<()> =
            Err(Refusal::new("--k 0: must be >= 1")).context("sampling");
        assert!(is_refusal(refused.as_ref().unwrap_err()));
        let config: anyhow::Result<()> = Err(anyhow::Error::new(LearnError::Config {
            origin: "run.toml".into(),
            reason: "lr: -1 is not > 0".into(),
        }))
        .context("resolving the configuration");
        assert!(is_refusal(config.as_ref().unwrap_err()));
        let failed: anyhow::Result<()> = Err(anyhow::Error::new(LearnError::Io {
            path: "runs/x/checkpoints/step-8.safetensors".into(),
            source: std::io::Error::other("disk full"),
        }))
        .context("writing a checkpoint");
        assert!(!is_refusal(failed.as_ref().unwrap_err()));
        assert_eq!(exit_status(refused), ExitCode::from(2));
        assert_eq!(exit_status(failed), ExitCode::from(1));
        assert_eq!(exit_status(Ok(())), ExitCode::SUCCESS);
    }

    #[test]
    fn heartbeat_lines_give_position_share_and_message() {
        let mut p = Progress::with_heartbeat(8, "training", "{bar}", Duration::from_secs(3600));
        p.set_position(2);
        p.set_message("flow 0.5".into());
        let line = p.heartbeat_line();
        assert!(line.starts_with("training: 2/8 (25%), elapsed "), "{line}");
        assert!(line.ends_with(", flow 0.5"), "{line}");
    }
}
