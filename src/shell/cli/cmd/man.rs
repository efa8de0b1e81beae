//! `roadmu man --out <dir>`: roff man pages generated from the clap definitions.

use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `roadmu man`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory to write roadmu.1 and roadmu-SUBCOMMAND.1 into (created if missing).
    #[arg(long, default_value = "target/man")]
    pub out: PathBuf,
}

/// Write one page (from `roadmu`, the clap definition of the whole command line) for the binary and one per subcommand.
pub fn run(args: Args, roadmu: clap::Command) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let cmd = roadmu;
    clap_mangen::generate_to(cmd, &args.out)
        .with_context(|| format!("writing man pages into {}", args.out.display()))?;
    crate::shell::exit::print(&format!("{}\n", args.out.display()))
}
