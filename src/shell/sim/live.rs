//! `run --sim`: the daemon's runtime on the in-memory bus, fed by the plant simulator through
//! the same DBC encode path ([`crate::shell::sim`]); no hardware, no vcan, no files (the default
//! config and DBC are built in). A live one-line status on a terminal, and at the end a table of
//! estimate against truth per corner.

use std::cell::RefCell;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Duration;

use anyhow::Context;

use crate::dynamics::observer::Estimate;
use crate::gateway::machine::{Gateway, Tap};
use crate::gateway::reason::Reasons;
use crate::gateway::roughness_monitor::SegmentRecord;
use crate::gateway::signal_map::Corner;
use crate::gateway::tick_grid::Ticked;
use crate::shell::bus::membus::{IterSource, NullSink};
use crate::shell::exit::{self, bad_input};
use crate::shell::runtime::control;
use crate::shell::runtime::daemon::print_summary;
use crate::shell::runtime::systemd::Systemd;
use crate::shell::runtime::{self, Hooks};
use crate::shell::sim::{load_scenario, SimFrames, SimSpec, TruthQueue, TruthScore};

/// What `run --sim` asks for.
#[derive(Debug, Clone)]
pub struct Request {
    /// Configuration file; `None`: the built-in one.
    pub config: Option<PathBuf>,
    /// A scenario file or a name in config/scenarios; `None`: the built-in scenario 1.
    pub scenario: Option<String>,
    /// Sensor noise on even if the scenario has it off.
    pub noise: bool,
    /// Pace the simulation to real time.
    pub realtime: bool,
    /// Simulated seconds; `None`: the scenario's length.
    pub duration: Option<f64>,
    /// Seed of road, losses and sensor noise; `None`: the scenario's.
    pub seed: Option<u64>,
}

/// The live line, the truth score and the status log of a simulated run.
struct SimHooks {
    score: TruthScore,
    live: bool,
    next_live: Duration,
}

impl Tap for SimHooks {
    fn estimate(&mut self, t: Duration, estimate: &Estimate<4>, reasons: &[Reasons; 4]) {
        self.score.estimate(t, estimate, reasons);
    }

    fn roughness(&mut self, segment: &SegmentRecord) {
        self.score.roughness(segment);
    }
}

impl Hooks for SimHooks {
    fn tick(&mut self, t: Duration, gateway: &Gateway) {
        if !self.live || t < self.next_live {
            return;
        }
        self.next_live = t + Duration::from_millis(100);
        let mut line = format!("t={:6.2}s", t.as_secs_f64());
        if let Some(truth) = &self.score.last_truth {
            line.push_str(&format!(" v={:5.2}m/s", truth.v_m_s));
            for c in Corner::ALL {
                let e = &gateway.estimate().corners[c.index()];
                let ok = if gateway.reasons()[c.index()].is_valid() { ' ' } else { '!' };
                line.push_str(&format!(
                    " {c} mu={:+.3}({:+.3}){ok}",
                    e.friction,
                    truth.corners[c.index()].mu
                ));
            }
        }
        exit::eprint(&format!("\r{line}  "));
    }
}

/// Simulate, print the summary and the score table.
pub fn run_sim(args: Request) -> anyhow::Result<()> {
    let cfg = crate::shell::config::load(args.config.as_deref()).map_err(bad_input)?;
    let scenario = load_scenario(args.scenario.as_deref()).map_err(bad_input)?;
    let mut spec = SimSpec::from_scenario(&scenario, &cfg, args.noise).map_err(bad_input)?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
            return Err(bad_input(anyhow::anyhow!(
                "--duration {d}: expected seconds in (0, 3600]"
            )));
        }
        spec.duration_s = d;
    }
    if let Some(seed) = args.seed {
        spec.seed = seed;
    }
    let truth: TruthQueue = Rc::new(RefCell::new(Default::default()));
    let frames = SimFrames::new(&spec, &cfg, truth.clone())
        .map_err(|e| bad_input(anyhow::anyhow!("plant: {e}")))?;
    let static_load = cfg.observer.params.static_load_n();
    let mut hooks = SimHooks {
        score: TruthScore::new(truth, static_load).with_roughness(cfg.roughness.as_ref()),
        live: std::io::stderr().is_terminal(),
        next_live: Duration::ZERO,
    };
    exit::eprint(&format!(
        "roadmu: simulating {} ({} input messages at {:.0} Hz through {}){}\n",
        spec.name,
        cfg.inputs.len(),
        1.0 / cfg.observer.nominal_step_s,
        cfg.source,
        if args.realtime { ", real time" } else { "" }
    ));
    let tick = cfg.bus.tick;
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let started = std::time::Instant::now();
    let (outcome, sent) = rt.block_on(async {
        let events = Ticked::new(frames, tick);
        let mut source =
            if args.realtime { IterSource::realtime(events) } else { IterSource::new(events) };
        let mut sink = NullSink;
        let (tx, mut rx) = control::channel();
        // Ctrl-C ends a long (real-time) simulation cleanly, with the summary.
        control::spawn_signal_forwarder(tx, || Err(anyhow::anyhow!("no reload in --sim")))
            .context("installing signal handlers")?;
        let out = runtime::run(
            &mut source,
            &mut sink,
            cfg,
            &mut rx,
            &mut hooks,
            &mut Systemd::disabled(),
        )
        .await;
        let sent = out.gateway.counters().tx_frames;
        anyhow::Ok((out, sent))
    })?;
    let wall = started.elapsed();
    if hooks.live {
        exit::eprint("\n");
    }
    print_summary(&outcome);
    exit::print(&format!(
        "simulated {:.2} s in {:.2} s wall ({:.0}x real time); {} output frames sent\n{}\n",
        outcome.last_t.as_secs_f64(),
        wall.as_secs_f64(),
        outcome.last_t.as_secs_f64() / wall.as_secs_f64().max(1e-9),
        sent,
        score_table(&hooks.score)
    ))
}

/// Estimate against truth per corner, as printed at the end of `run --sim`.
pub fn score_table(score: &TruthScore) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "corner  valid   zeta RMSE (of RMS)      Fx RMSE    mu RMSE  static-load mu RMSE"
    );
    for c in Corner::ALL {
        let k = &score.corners[c.index()];
        let valid = if k.steps == 0 { 0.0 } else { 100.0 * k.valid as f64 / k.steps as f64 };
        let _ = writeln!(
            s,
            "{c:<6} {valid:5.1}%   {:7.2} mm ({:5.1} %)  {:7.1} N   {:7.4}   {:7.4}",
            1e3 * k.zeta.rmse(),
            100.0 * k.zeta.rmse() / k.zeta.truth_rms(),
            k.fx.rmse(),
            k.mu.rmse(),
            k.mu_static.rmse()
        );
    }
    s.push_str("(zeta where the road estimate is valid; Fx and mu where all estimates are valid and, for mu, the true load exceeds 0.25 M g)");
    if let Some(r) = &score.roughness {
        s.push('\n');
        s.push_str(crate::shell::sim::roughness_score::format(&r.score).trim_end());
    }
    s
}
