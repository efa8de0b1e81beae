//! `roadmu completions <shell>`: completion scripts generated from the clap definitions.

/// Arguments of `roadmu completions`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shell to generate for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Print the completion script for `args.shell` of `roadmu` (the clap definition of the whole
/// command line) to stdout (generated into memory first: clap_complete panics on a failed write,
/// such as a closed pipe).
pub fn run(args: Args, roadmu: clap::Command) -> anyhow::Result<()> {
    let mut cmd = roadmu;
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "roadmu", &mut script);
    crate::shell::exit::print(&String::from_utf8_lossy(&script))
}
