//! `roadmu run`: the daemon (`--config`, [`crate::shell::runtime::daemon`]) or the built-in
//! simulation (`--sim`, [`crate::shell::sim::live`]).

use std::path::PathBuf;

use crate::shell::exit::bad_input;

/// Arguments of `roadmu run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Configuration file (TOML); see config/roadmu.toml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Use this SocketCAN interface instead of the config's [bus] interface.
    #[arg(long, conflicts_with = "sim")]
    pub interface: Option<String>,
    /// Run the built-in simulation on the in-memory bus instead of SocketCAN.
    #[arg(long)]
    pub sim: bool,
    /// With --sim: a plant scenario, a file or a name in config/scenarios (default: the built-in
    /// scenario 1, open-loop acceleration on a class D road).
    #[arg(long, requires = "sim")]
    pub scenario: Option<String>,
    /// With --sim: sensor noise on even if the scenario has it off.
    #[arg(long, requires = "sim")]
    pub noise: bool,
    /// With --sim: pace the simulation to real time (for watching, and for CPU measurements).
    #[arg(long, requires = "sim")]
    pub realtime: bool,
    /// With --sim: simulated seconds (default: the scenario's length).
    #[arg(long, requires = "sim")]
    pub duration: Option<f64>,
    /// With --sim: seed of road, losses and sensor noise.
    #[arg(long, requires = "sim")]
    pub seed: Option<u64>,
}

/// Run until a signal stops it.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.sim {
        return crate::shell::sim::live::run_sim(crate::shell::sim::live::Request {
            config: args.config,
            scenario: args.scenario,
            noise: args.noise,
            realtime: args.realtime,
            duration: args.duration,
            seed: args.seed,
        });
    }
    let Some(path) = args.config.clone() else {
        return Err(bad_input(anyhow::anyhow!(
            "expected --config <file> (the daemon on SocketCAN) or --sim (the built-in simulation)"
        )));
    };
    let mut cfg = crate::shell::config::from_file(&path).map_err(bad_input)?;
    if let Some(i) = &args.interface {
        cfg.bus.interface = i.clone();
    }
    for w in &cfg.warnings {
        tracing::warn!("{w}");
    }
    crate::shell::runtime::daemon::run_daemon(cfg, path, args.interface)
}
