//! `roadmu completions <shell>`: completion scripts generated from the clap definitions.

/// Arguments of `roadmu completions`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shell to generate for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Print the completion script for `args.shell` of `roadmu` (the clap definition of the whole
/// command line) to stdout.
pub fn run(args: Args, roadmu: clap::Command) -> anyhow::Result<()> {
    let mut cmd = roadmu;
    clap_complete::generate(args.shell, &mut cmd, "roadmu", &mut std::io::stdout());
    Ok(())
}
