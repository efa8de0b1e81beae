//! The event loop: `run(source, sink, config, control)` moves each event of the closed set
//! (frame, tick, bus, reload, shutdown) into the [`Engine`] and hands its output frames to the
//! sink. It is the same loop for SocketCAN (`run --config`), the in-memory bus fed by the plant
//! simulator (`run --sim`), a candump log (`replay`) and the integration tests.
//!
//! The loop never reads a clock (time comes with the events), never blocks inside the engine,
//! and serves control events (signals) before bus events, so SIGTERM is handled at the next
//! wake-up even under a frame flood.

use std::time::Duration;

use crate::shell::config::Config;
use crate::shell::control::ControlReceiver;
use crate::shell::engine::{Engine, Tap};
use crate::shell::io::{BusEvent, Event, ShutdownReason, Sink, Source};
use crate::shell::systemd::Systemd;

/// What a caller observes besides the estimates: periodic status and every tick.
pub trait Hooks: Tap {
    /// Every `log.status_interval_s` of event time.
    fn status(&mut self, _t: Duration, _engine: &Engine) {}
    /// Every tick (live terminal line, progress bar).
    fn tick(&mut self, _t: Duration, _engine: &Engine) {}
}

/// Hooks that only log (the daemon).
#[derive(Debug, Default)]
pub struct LogHooks;

impl Tap for LogHooks {
    fn estimate(
        &mut self,
        _: Duration,
        _: &crate::dynamics::observer::Estimate<4>,
        _: &[crate::shell::reason::Reasons; 4],
    ) {
    }
}

impl Hooks for LogHooks {}

/// How a run ended.
#[derive(Debug)]
pub struct Outcome {
    /// The engine at the end (counters, last estimate).
    pub engine: Engine,
    /// Why it stopped.
    pub reason: ShutdownReason,
    /// Time of the last event.
    pub last_t: Duration,
}

/// Run until shutdown. See the module docs.
pub async fn run<S: Source, K: Sink, H: Hooks>(
    source: &mut S,
    sink: &mut K,
    config: Config,
    control: &mut ControlReceiver,
    hooks: &mut H,
    systemd: &mut Systemd,
) -> Outcome {
    let status_interval = config.status_interval;
    let mut engine = Engine::new(config);
    let mut next_status: Option<Duration> = None;
    let mut last_t = Duration::ZERO;
    let reason = loop {
        let event = tokio::select! {
            biased;
            Some(ev) = control.recv() => ev,
            ev = source.next_event() => ev,
        };
        match event {
            Event::Frame(f) => {
                last_t = last_t.max(f.t);
                engine.on_frame(f.t, &f.frame, sink, hooks);
            }
            Event::Tick(t) => {
                last_t = last_t.max(t);
                engine.on_tick(t, sink, hooks);
                systemd.tick(t);
                hooks.tick(t, &engine);
                let due = *next_status.get_or_insert(t + status_interval);
                if t >= due {
                    next_status = Some(t + status_interval);
                    let line = engine.status_line();
                    tracing::info!("{line}");
                    systemd.status(&line);
                    hooks.status(t, &engine);
                }
            }
            Event::Bus(b) => {
                engine.on_bus(&b);
                match &b {
                    BusEvent::Down { reason } => {
                        systemd.status(&format!("bus interface lost ({reason}); reopening"))
                    }
                    BusEvent::Up => systemd.status("bus interface reopened"),
                    BusEvent::ErrorFrame { .. } => {}
                }
            }
            Event::Reload(Ok(cfg)) => {
                systemd.reloading();
                let source = cfg.source.clone();
                engine.reload(*cfg);
                tracing::info!("configuration reloaded from {source}");
                systemd.ready("reloaded");
            }
            Event::Reload(Err(e)) => {
                engine.counters_mut().reloads_failed += 1;
                tracing::error!("reload refused, keeping the running configuration: {e}");
                systemd
                    .status("reload refused (see the log); running on the previous configuration");
            }
            Event::Shutdown(r) => {
                tracing::info!("stopping ({r:?})");
                break r;
            }
        }
    };
    systemd.stopping();
    Outcome { engine, reason, last_t }
}
