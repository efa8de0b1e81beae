//! `roadmu check-config <file>`: validate as the daemon does and print the report
//! ([`crate::shell::config::report`]); exit 2 listing every problem when the file is not valid.

use std::path::PathBuf;

use crate::shell::config::report::summary;
use crate::shell::exit::bad_input;

/// Arguments of `roadmu check-config`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration file (TOML) to check.
    pub file: PathBuf,
}

/// Validate and report.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = crate::shell::config::from_file(&args.file).map_err(bad_input)?;
    crate::shell::exit::print(&summary(&cfg))
}
