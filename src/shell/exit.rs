//! Exit codes, the marker that distinguishes bad input (exit 2) from runtime failure (exit 1),
//! and the one rule for output into a closed pipe.
//!
//! # A closed pipe ends the command quietly, with status 0
//!
//! `roadmu score … | head -1`: once the reader has what it wants and closes the pipe, the next
//! write fails with `EPIPE`. Every command then stops at once, prints nothing more and exits
//! **0**, as `roadmu decode` and `roadmu dbc` always did, rather than 141 (the status of a
//! SIGPIPE death, what `cat` gives): the reader chose to stop reading, which is no failure of
//! roadmu, and a script under `set -o pipefail` must not fail on `roadmu … | head`. SIGPIPE stays
//! ignored (Rust's default, and systemd's `IgnoreSIGPIPE=yes`) rather than restored, so the
//! daemon can never be killed by a signal because its log reader went away; it sees `EPIPE`
//! and this rule applies. The rule lives in one place, [`exit_code`]: any error whose cause
//! chain holds an [`std::io::Error`] of kind `BrokenPipe` is this quiet end. Writes to stdout
//! go through [`print`] (or return their `io::Error` with context), never through `print!`,
//! which panics on `EPIPE` (exit 101).

use std::fmt;
use std::io::{self, Write as _};
use std::process::ExitCode;

use anyhow::Context as _;

/// Exit code for a runtime failure (a bus that cannot be opened, a write that failed, …).
pub const RUNTIME_FAILURE: u8 = 1;
/// Exit code for bad usage or bad input (arguments, config, DBC, logs).
pub const BAD_INPUT: u8 = 2;

/// Wraps an error caused by the user's input, so that the CLI exits with [`BAD_INPUT`].
///
/// Create with [`bad_input`]; context added with anyhow keeps the marker reachable.
#[derive(Debug)]
pub struct BadInput(pub anyhow::Error);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for BadInput {}

/// Mark an error as caused by bad input.
pub fn bad_input(e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(BadInput(e.into()))
}

/// The exit code for an error returned by a subcommand.
pub fn code_for(e: &anyhow::Error) -> u8 {
    if e.chain().any(|c| c.is::<BadInput>()) {
        BAD_INPUT
    } else {
        RUNTIME_FAILURE
    }
}

/// True when `e` is the end of output into a closed pipe (see the module docs).
pub fn is_closed_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<io::Error>().is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// The exit status of a subcommand's outcome, printing its error on stderr: 0 on success and
/// on a closed pipe (quietly), else [`code_for`] after `roadmu: error: …`.
pub fn exit_code(outcome: anyhow::Result<()>) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_closed_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprint(&format!("roadmu: error: {e:#}\n"));
            ExitCode::from(code_for(&e))
        }
    }
}

/// Write `text` to stdout in one call. A closed pipe is returned as its `io::Error` (the quiet
/// end of [`exit_code`]); unlike `print!`, this never panics.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes()).and_then(|()| out.flush()).context("writing to stdout")
}

/// Write `text` to stderr in one call, ignoring a failure: stderr is where failures would be
/// reported, so one there has nowhere to go (`eprint!` panics on a closed stderr).
pub fn eprint(text: &str) {
    let _ = io::stderr().lock().write_all(text.as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn bad_input_survives_context() {
        let e = Err::<(), _>(bad_input(anyhow::anyhow!("field x: expected a number")))
            .context("config.toml")
            .unwrap_err();
        assert_eq!(code_for(&e), BAD_INPUT);
        assert_eq!(code_for(&anyhow::anyhow!("socket closed")), RUNTIME_FAILURE);
    }

    #[test]
    fn a_closed_pipe_under_context_is_the_quiet_end_and_other_io_errors_are_not() {
        let pipe = Err::<(), _>(io::Error::from(io::ErrorKind::BrokenPipe))
            .context("writing to stdout")
            .context("score")
            .unwrap_err();
        assert!(is_closed_pipe(&pipe));
        assert_eq!(exit_code(Err(pipe)), ExitCode::SUCCESS);
        let full = Err::<(), _>(io::Error::from(io::ErrorKind::StorageFull))
            .context("writing to stdout")
            .unwrap_err();
        assert!(!is_closed_pipe(&full));
        assert!(!is_closed_pipe(&anyhow::anyhow!("broken pipe")), "only the io::Error kind counts");
    }
}
