//! `roadmu dbc <file>`: a DBC's messages and signals ([`crate::shell::formats::dbc_summary`]).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::Context;

use crate::shell::config::load_dbc_file as load_dbc;
use crate::shell::formats::dbc_summary::summary;

/// Arguments of `roadmu dbc`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The DBC file.
    pub file: PathBuf,
}

/// Print the summary.
pub fn run(args: Args) -> anyhow::Result<()> {
    let db = load_dbc(&args.file)?;
    let text = summary(&db);
    match std::io::stdout().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("writing to stdout"),
    }
}
