//! `roadmu dbc <file>`: a DBC's messages and signals ([`crate::shell::formats::dbc_summary`]).

use std::path::PathBuf;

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
    crate::shell::exit::print(&summary(&db))
}
