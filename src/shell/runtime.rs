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
use crate::shell::frame_check::{Checked, FrameChecker};
use crate::shell::io::{BusEvent, Event, ShutdownReason, Sink, Source};
use crate::shell::membus::TickGrid;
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

/// The loop's state between events: the same dispatch for the async loop ([`run`]) and the
/// blocking ones ([`run_blocking`], [`CheckedRun`]).
#[derive(Debug)]
struct Dispatch {
    engine: Engine,
    status_interval: Duration,
    next_status: Option<Duration>,
    last_t: Duration,
}

impl Dispatch {
    fn new(config: Config) -> Self {
        let status_interval = config.status_interval;
        Self {
            engine: Engine::new(config),
            status_interval,
            next_status: None,
            last_t: Duration::ZERO,
        }
    }

    /// Move one event into the engine; `Some` when it ends the run.
    fn handle<K: Sink, H: Hooks>(
        &mut self,
        event: Event,
        sink: &mut K,
        hooks: &mut H,
        systemd: &mut Systemd,
    ) -> Option<ShutdownReason> {
        let engine = &mut self.engine;
        match event {
            Event::Frame(f) => {
                self.last_t = self.last_t.max(f.t);
                engine.on_frame(f.t, &f.frame, sink, hooks);
            }
            Event::Tick(t) => {
                self.last_t = self.last_t.max(t);
                engine.on_tick(t, sink, hooks);
                systemd.tick(t);
                hooks.tick(t, engine);
                let due = *self.next_status.get_or_insert(t + self.status_interval);
                if t >= due {
                    self.next_status = Some(t + self.status_interval);
                    let line = engine.status_line();
                    tracing::info!("{line}");
                    systemd.status(&line);
                    hooks.status(t, engine);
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
                return Some(r);
            }
        }
        None
    }

    fn finish(self, reason: ShutdownReason, systemd: &mut Systemd) -> Outcome {
        systemd.stopping();
        Outcome { engine: self.engine, reason, last_t: self.last_t }
    }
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
    let mut dispatch = Dispatch::new(config);
    let reason = loop {
        let event = tokio::select! {
            biased;
            Some(ev) = control.recv() => ev,
            ev = source.next_event() => ev,
        };
        if let Some(r) = dispatch.handle(event, sink, hooks, systemd) {
            break r;
        }
    };
    dispatch.finish(reason, systemd)
}

/// The same loop over events that are all at hand (a log, a simulation), without an async
/// runtime and without control events: it ends at the end of `events` (`EndOfInput`) or at a
/// `Shutdown` event among them. Replay uses it; per event it skips the two polls of the async
/// loop, which at 50 M events per hour of 4-corner driving at 1 kHz are a measurable share.
pub fn run_blocking<I: Iterator<Item = Event>, K: Sink, H: Hooks>(
    events: I,
    sink: &mut K,
    config: Config,
    hooks: &mut H,
    systemd: &mut Systemd,
) -> Outcome {
    let mut dispatch = Dispatch::new(config);
    for event in events {
        if let Some(r) = dispatch.handle(event, sink, hooks, systemd) {
            return dispatch.finish(r, systemd);
        }
    }
    dispatch.finish(ShutdownReason::EndOfInput, systemd)
}

/// [`run_blocking`] over a log's [`Ticked`](crate::shell::membus::Ticked) frames, fed one at a
/// time, already checked by [`CheckedRun::frame_checker`] (on another thread: replay's reader);
/// the engine gets the verdicts and values only ([`Engine::on_checked`]). The same events in the
/// same order as `run_blocking(Ticked::new(frames, tick), …)`, so the same outcome.
#[derive(Debug)]
pub struct CheckedRun {
    dispatch: Dispatch,
    grid: TickGrid,
}

impl CheckedRun {
    /// A fresh engine for `config`, ticks every `config.bus.tick` of frame time.
    pub fn new(config: Config) -> Self {
        let grid = TickGrid::new(config.bus.tick);
        Self { dispatch: Dispatch::new(config), grid }
    }

    /// The checker whose verdicts [`CheckedRun::frame`] takes.
    pub fn frame_checker(&self) -> FrameChecker {
        self.dispatch.engine.frame_checker()
    }

    /// The ticks due before a frame at `t`, then the frame (its verdict and SI values).
    #[inline]
    pub fn frame<K: Sink, H: Hooks>(
        &mut self,
        t: Duration,
        checked: &Checked,
        values: &[f64],
        sink: &mut K,
        hooks: &mut H,
        systemd: &mut Systemd,
    ) {
        while let Some(tick) = self.grid.due_before(t) {
            // A tick never ends the run.
            let _ = self.dispatch.handle(Event::Tick(tick), sink, hooks, systemd);
        }
        // `dispatch.last_t` takes the frames' latest time from the grid at the end.
        self.dispatch.engine.on_checked(t, checked, values, sink, hooks);
    }

    /// The engine so far.
    pub fn engine(&self) -> &Engine {
        &self.dispatch.engine
    }

    /// The final tick after the last frame, and the end (`EndOfInput`).
    pub fn finish<K: Sink, H: Hooks>(
        mut self,
        sink: &mut K,
        hooks: &mut H,
        systemd: &mut Systemd,
    ) -> Outcome {
        if let Some(t) = self.grid.last_frame() {
            self.dispatch.last_t = self.dispatch.last_t.max(t);
        }
        if let Some(tick) = self.grid.last() {
            let _ = self.dispatch.handle(Event::Tick(tick), sink, hooks, systemd);
        }
        self.dispatch.finish(ShutdownReason::EndOfInput, systemd)
    }
}
