//! `roadmu completions <shell>`: completion scripts generated from the clap definitions.

use clap::CommandFactory;

use crate::shell::cli::Cli;

/// Arguments of `roadmu completions`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shell to generate for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Print the completion script for `args.shell` to stdout.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cmd = Cli::command();
    clap_complete::generate(args.shell, &mut cmd, "roadmu", &mut std::io::stdout());
    Ok(())
}
