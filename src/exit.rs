//! The exit status of every vtla binary (`datagen`, `vtla-train`,
//! `vtla-eval`, ...): one rule, applied by [`exit_status`].
//!
//! | status | meaning |
//! | --- | --- |
//! | 0 | the command did what it was asked |
//! | 1 | the work started and failed: an I/O error while writing, a renderer or libtorch failure, a loss that turned non-finite |
//! | 2 | the input was refused before any work: a bad argument or configuration value, a missing or malformed file, an output directory made by another configuration, a device that is not there |
//!
//! clap's own usage errors exit with 2 as well. An error is a refusal when
//! its chain holds a [`Refusal`] (what a binary wraps its up-front checks in)
//! or when the binary's classifier says so (each binary knows which of its
//! library's error variants are about the input).

use std::process::ExitCode;

/// Exit status of a command whose work failed.
pub const FAILED: u8 = 1;
/// Exit status of a command that refused its input.
pub const REFUSED: u8 = 2;

/// An error that refuses the command's input (exit status [`REFUSED`]).
/// Transparent: the message and the source chain are the wrapped error's.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct Refusal(Box<dyn std::error::Error + Send + Sync + 'static>);

impl Refusal {
    /// `err` (an error or a message) as a refusal, already boxed in the
    /// `anyhow::Error` every binary returns.
    #[allow(clippy::new_ret_no_self)]
    pub fn new(
        err: impl Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
    ) -> anyhow::Error {
        anyhow::Error::new(Refusal(err.into()))
    }
}

/// Whether `err`'s chain holds a [`Refusal`].
pub fn is_refusal(err: &anyhow::Error) -> bool {
    err.chain().any(|e| e.is::<Refusal>())
}

/// The exit status of a command's `result`: prints the error chain once
/// (`error: a: b: c`) and returns [`REFUSED`] when the chain holds a
/// [`Refusal`] or `refused` says so, else [`FAILED`].
pub fn exit_status(
    result: anyhow::Result<()>,
    refused: impl Fn(&anyhow::Error) -> bool,
) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(status_of(&err, refused))
        }
    }
}

/// [`REFUSED`] or [`FAILED`] for `err` (see [`exit_status`]).
pub fn status_of(err: &anyhow::Error, refused: impl Fn(&anyhow::Error) -> bool) -> u8 {
    if is_refusal(err) || refused(err) {
        REFUSED
    } else {
        FAILED
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn a_refusal_anywhere_in_the_chain_is_status_2_and_keeps_the_message() {
        let e = Refusal::new("--k 0: must be >= 1");
        let e = Err::<(), _>(e).context("sampling").unwrap_err();
        assert_eq!(status_of(&e, |_| false), REFUSED);
        assert_eq!(format!("{e:#}"), "sampling: --k 0: must be >= 1");
        let io = std::io::Error::other("disk full");
        let e = Err::<(), _>(io).context("writing out/x").unwrap_err();
        assert_eq!(status_of(&e, |_| false), FAILED);
        assert_eq!(status_of(&e, |_| true), REFUSED);
        // A wrapped error's own source stays in the chain, once.
        let inner = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Refusal::new(inner);
        assert_eq!(e.chain().count(), 1);
        assert_eq!(e.to_string(), "no such file");
    }
}
