//! `run --config`: the daemon on SocketCAN. Opens the configured interface with kernel filters
//! for the mapped input IDs, tells systemd READY=1 once the DBC is loaded and the socket is
//! open, feeds the watchdog from the event loop, reloads the config on SIGHUP (keeping the old
//! one if the new one is invalid) and exits cleanly on SIGTERM/SIGINT with a summary.

use std::path::PathBuf;

use anyhow::Context;

use crate::gateway::config::Config;
use crate::shell::bus::socketcan::{self, BusOptions};
use crate::shell::runtime::control;
use crate::shell::runtime::systemd::Systemd;
use crate::shell::runtime::{self, LogHooks, Outcome};

/// The bus options a configuration asks for.
pub fn bus_options(cfg: &Config) -> BusOptions {
    BusOptions {
        interface: cfg.bus.interface.clone(),
        input_ids: cfg.input_ids(),
        fd: cfg.needs_fd,
        tick: cfg.bus.tick,
        backoff_initial: cfg.bus.backoff_initial,
        backoff_max: cfg.bus.backoff_max,
        tx_attempts: cfg.bus.tx_attempts,
    }
}

/// Run the daemon on `cfg` (read from `path`, which SIGHUP reads again; `interface` overrides
/// the file's on every reload too) until a signal stops it; print the summary.
pub fn run_daemon(cfg: Config, path: PathBuf, interface: Option<String>) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let outcome = rt.block_on(daemon(cfg, path, interface))?;
    print_summary(&outcome);
    Ok(())
}

async fn daemon(cfg: Config, path: PathBuf, interface: Option<String>) -> anyhow::Result<Outcome> {
    let opts = bus_options(&cfg);
    let (mut source, mut sink) = socketcan::open(opts)
        .with_context(|| format!("opening SocketCAN interface {}", cfg.bus.interface))?;
    let (tx, mut rx) = control::channel();
    control::spawn_signal_forwarder(tx, move || {
        let mut c = crate::shell::config::from_file(&path)?;
        if let Some(i) = &interface {
            c.bus.interface = i.clone();
        }
        Ok(c)
    })
    .context("installing signal handlers")?;
    let mut systemd = Systemd::from_env();
    let status = format!(
        "running on {}: {} inputs, {} outputs, observer {:.0} Hz",
        cfg.bus.interface,
        cfg.inputs.len(),
        cfg.outputs.len(),
        1.0 / cfg.observer.nominal_step_s
    );
    tracing::info!("{status} (config {})", cfg.source);
    systemd.ready(&status);
    if let Some(w) = systemd.watchdog_interval() {
        tracing::info!("systemd watchdog: pinging every {w:?}");
    }
    Ok(runtime::run(&mut source, &mut sink, cfg, &mut rx, &mut LogHooks, &mut systemd).await)
}

/// The end-of-run summary on stderr: why it stopped, counters, inputs not valid at the end.
///
/// Written with one `write` call: stderr is unbuffered, and formatting straight into it costs a
/// system call per fragment (about a hundred here, a third of a second under QEMU TCG, all of it
/// between SIGTERM and the exit).
pub fn print_summary(outcome: &Outcome) {
    crate::shell::exit::eprint(&summary(outcome));
}

/// The text of [`print_summary`].
pub fn summary(outcome: &Outcome) -> String {
    use std::fmt::Write as _;
    let e = &outcome.gateway;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "roadmu: stopped ({:?}) at t = {:.3} s",
        outcome.reason,
        outcome.last_t.as_secs_f64()
    );
    let _ = writeln!(s, "roadmu: {}", e.counters());
    for (name, q) in e.input_qualifiers() {
        if q != crate::gateway::qualifier::Qualifier::Valid {
            let _ = writeln!(s, "roadmu: input {name}: {q}");
        }
    }
    s
}
