//! Exit codes and the marker that distinguishes bad input (exit 2) from runtime failure (exit 1).

use std::fmt;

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
}
