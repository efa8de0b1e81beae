//! `roadmu man --out <dir>`: roff man pages generated from the clap definitions.

use std::path::PathBuf;

use anyhow::Context;
use clap::CommandFactory;

use crate::shell::cli::Cli;

/// Arguments of `roadmu man`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory to write roadmu.1 and roadmu-SUBCOMMAND.1 into (created if missing).
    #[arg(long, default_value = "target/man")]
    pub out: PathBuf,
}

/// Write one page for the binary and one per subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let cmd = Cli::command();
    clap_mangen::generate_to(cmd, &args.out)
        .with_context(|| format!("writing man pages into {}", args.out.display()))?;
    println!("{}", args.out.display());
    Ok(())
}
