//! End-to-end tests of the daemon runtime on the in-memory bus: well-formed traffic from a
//! steady drive goes in through the DBC encode path, estimates come out as E2E-protected output
//! frames, and faults (timeouts, garbage, wrong lengths, unknown IDs, signals) are survived and
//! counted.

use std::cell::Cell;
use std::rc::Rc;
use std::time::Duration;

use roadmu::codec::dbc::MessagePlan;
use roadmu::codec::e2e::E2eChecker;
use roadmu::codec::frame::{CanId, Frame};
use roadmu::dynamics::params::QuarterCarParams;
use roadmu::gateway::config::Config;
use roadmu::gateway::counters::Counters;
use roadmu::gateway::event::{Event, ShutdownReason, Sink, Source, TimedFrame};
use roadmu::gateway::tick_grid::Ticked;
use roadmu::shell::bus::membus::{ChannelSource, IterSource, MemorySink};
use roadmu::shell::config::Files;
use roadmu::shell::runtime::control;
use roadmu::shell::runtime::systemd::Systemd;
use roadmu::shell::runtime::{self, LogHooks};

use crate::common::steady_drive::drive;

/// A sink that remembers when (in event time) each frame was sent.
struct TimedSink {
    now: Rc<Cell<Duration>>,
    sent: Vec<(Duration, Frame)>,
}

impl Sink for TimedSink {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        counters.tx_frames += 1;
        self.sent.push((self.now.get(), *frame));
    }
}

/// A source that publishes the time of the tick it hands out.
struct Clocked<S> {
    inner: S,
    now: Rc<Cell<Duration>>,
}

impl<S: Source> Source for Clocked<S> {
    async fn next_event(&mut self) -> Event {
        let e = self.inner.next_event().await;
        if let Event::Tick(t) = &e {
            self.now.set(*t);
        }
        e
    }
}

struct Run {
    outcome: runtime::Outcome,
    sent: Vec<(Duration, Frame)>,
}

fn run_frames(cfg: Config, frames: Vec<TimedFrame>) -> Run {
    let rt = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
    rt.block_on(async move {
        let now = Rc::new(Cell::new(Duration::ZERO));
        let tick = cfg.bus.tick;
        let mut source = Clocked {
            inner: IterSource::new(Ticked::new(frames.into_iter(), tick)),
            now: now.clone(),
        };
        let mut sink = TimedSink { now, sent: Vec::new() };
        let (_tx, mut rx) = control::channel();
        let outcome = runtime::run(
            &mut source,
            &mut sink,
            cfg,
            &mut rx,
            &mut LogHooks,
            &mut Systemd::disabled(),
        )
        .await;
        Run { outcome, sent: sink.sent }
    })
}

/// Decoded output frames of message `name`: (time, values by signal name lookup).
fn decoded<'a>(
    cfg: &'a Config,
    run: &'a Run,
    name: &str,
) -> (&'a MessagePlan, Vec<(Duration, Vec<f64>)>) {
    let out = cfg.outputs.iter().find(|o| o.plan.name() == name).unwrap();
    let mut check = E2eChecker::new(out.e2e.unwrap(), 1);
    let mut rows = Vec::new();
    for (t, f) in &run.sent {
        if f.id() != out.plan.id() {
            continue;
        }
        assert!(
            check.check(f.data()).is_valid(),
            "{name} at {t:?}: E2E must hold on every output frame"
        );
        let mut v = vec![0.0; out.plan.signal_count()];
        out.plan.decode(f.data(), &mut v).unwrap();
        rows.push((*t, v));
    }
    (&out.plan, rows)
}

fn signal(plan: &MessagePlan, row: &[f64], name: &str) -> f64 {
    row[plan.signal_index(name).unwrap()]
}

#[test]
fn steady_drive_gives_valid_estimates_on_the_bus() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let frames = drive(&cfg, 1.5, |_, _| true);
    let n_frames = frames.len() as u64;
    let run = run_frames(cfg.clone(), frames);
    let c = run.outcome.gateway.counters();
    assert_eq!(c.frames_accepted, n_frames);
    assert_eq!(c.frames_dropped() + c.values_rejected, 0);
    assert_eq!(c.observer_steps, 1500, "one step per 1 kHz sample");
    assert_eq!(run.outcome.reason, ShutdownReason::EndOfInput);
    let p = QuarterCarParams::default();
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_FRICTION_RR");
    // 1.5 s at a 10 ms cycle, plus the frame sent at the very first tick.
    assert!((150..=152).contains(&rows.len()), "{} frames", rows.len());
    let (_, last) = rows.last().unwrap();
    assert_eq!(signal(plan, last, "FrictionValid_RR"), 1.0, "valid after 1.5 s of steady input");
    // μ = Cr on a flat road; 0.002 covers wheel-speed quantization (0.01 rad/s) in F̂x.
    assert!((signal(plan, last, "Mu_RR") - p.rolling_resistance).abs() < 0.002, "{last:?}");
    // Fn = M·g on a flat road; 1 % covers the observer's residual transient and quantization.
    assert!((signal(plan, last, "Fn_RR") / p.static_load_n() - 1.0).abs() < 0.01, "{last:?}");
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_STATUS");
    let (_, last) = rows.last().unwrap();
    for q in ["InputQualifier_FL", "InputQualifier_FR", "InputQualifier_RL", "InputQualifier_RR"] {
        assert_eq!(signal(plan, last, q), 1.0, "{q} Valid");
    }
    // The first status frame goes out right after the first observer step (outputs follow
    // the steps, issue 8), and the first frame of every input made it Valid.
    let first = &rows[0].1;
    assert_eq!(signal(plan, first, "InputQualifier_FL"), 1.0, "Valid from the first frame");
}

#[test]
fn input_timeout_invalidates_within_three_cycles_and_recovers() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    // SUSP_FL stops for 0.5 s at t = 1.0 s.
    let frames = drive(&cfg, 2.5, |k, name| !(name == "SUSP_FL" && (1000..1500).contains(&k)));
    let run = run_frames(cfg.clone(), frames);
    assert_eq!(run.outcome.gateway.counters().timeouts, 1);
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_FRICTION_FL");
    let stop = Duration::from_millis(1000);
    let first_invalid = rows
        .iter()
        .find(|(t, v)| *t >= stop && signal(plan, v, "FrictionValid_FL") == 0.0)
        .map(|(t, _)| *t)
        .expect("FL goes invalid");
    // Three output cycles of 10 ms after the last frame (the timeout itself is 3 ms).
    assert!(first_invalid <= stop + Duration::from_millis(30), "invalid only at {first_invalid:?}");
    let (road_plan, road) = decoded(&cfg, &run, "ROADMU_ROAD_FL");
    let during = road.iter().find(|(t, _)| *t >= Duration::from_millis(1200)).unwrap();
    let reason = signal(road_plan, &during.1, "RoadmuReason_FL") as u16;
    assert_ne!(reason & (1 << 9), 0, "the timeout reason bit is on the bus: {reason:#x}");
    // The other corners are not affected.
    let (fr_plan, fr) = decoded(&cfg, &run, "ROADMU_FRICTION_FR");
    assert!(fr.iter().filter(|(t, _)| *t >= Duration::from_millis(900)).all(|(_, v)| signal(
        fr_plan,
        v,
        "FrictionValid_FR"
    ) == 1.0));
    // Recovery: valid again before the end, and it stays valid.
    let back = rows
        .iter()
        .filter(|(t, _)| *t >= Duration::from_millis(1500))
        .find(|(_, v)| signal(plan, v, "FrictionValid_FL") == 1.0)
        .map(|(t, _)| *t)
        .expect("FL valid again");
    assert!(back <= Duration::from_millis(2000), "recovered only at {back:?}");
    assert!(rows.iter().filter(|(t, _)| *t > back).all(|(_, v)| signal(
        plan,
        v,
        "FrictionValid_FL"
    ) == 1.0));
}

#[test]
fn garbage_wrong_length_and_unknown_ids_are_counted_never_fatal() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let mut frames = drive(&cfg, 1.5, |_, _| true);
    let susp_fl = CanId::standard(0x110).unwrap();
    let mut injected = Vec::new();
    let mut x: u32 = 12345;
    let mut rand = || {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        x
    };
    let (mut n_unknown, mut n_len, mut n_garbage) = (0, 0, 0);
    for k in 0..300u64 {
        let t = Duration::from_millis(500 + k * 3);
        let bytes: [u8; 8] = std::array::from_fn(|_| rand() as u8);
        match k % 3 {
            0 => {
                injected.push(TimedFrame {
                    t,
                    frame: Frame::new(CanId::standard(0x555).unwrap(), &bytes).unwrap(),
                });
                n_unknown += 1;
            }
            1 => {
                injected.push(TimedFrame { t, frame: Frame::new(susp_fl, &bytes[..5]).unwrap() });
                n_len += 1;
            }
            _ => {
                injected.push(TimedFrame { t, frame: Frame::new(susp_fl, &bytes).unwrap() });
                n_garbage += 1;
            }
        }
    }
    frames.extend(injected);
    frames.sort_by_key(|f| f.t);
    let total = frames.len() as u64;
    let run = run_frames(cfg.clone(), frames);
    let c = run.outcome.gateway.counters();
    // Every frame is either used or counted in exactly one drop/reject counter.
    assert_eq!(c.frames_accepted + c.frames_dropped() + c.values_rejected, total, "{c:?}");
    assert_eq!(c.unknown_id, n_unknown);
    assert_eq!(c.wrong_length, n_len);
    // A random payload fails the CRC (255 in 256), or by chance passes it and then fails the
    // counter or range check. One that passes the CRC resynchronizes the alive counter, so the
    // next genuine frame of that message is rejected too (at most one per such garbage frame).
    let rejected = c.e2e_crc + c.e2e_counter + c.values_rejected;
    assert!(rejected >= n_garbage && rejected <= n_garbage + (n_garbage - c.e2e_crc), "{c:?}");
    // Other corners are never affected; FL recovers once the garbage stops (t > 1.4 s).
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_FRICTION_RR");
    assert!(rows.iter().filter(|(t, _)| *t > Duration::from_millis(400)).all(|(_, v)| signal(
        plan,
        v,
        "FrictionValid_RR"
    ) == 1.0));
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_FRICTION_FL");
    assert_eq!(signal(plan, &rows.last().unwrap().1, "FrictionValid_FL"), 1.0);
    let (plan, rows) = decoded(&cfg, &run, "ROADMU_STATUS");
    let last = &rows.last().unwrap().1;
    assert_eq!(signal(plan, last, "FramesDropped"), c.frames_dropped() as f64);
}

#[test]
fn bad_config_error_names_the_file_and_field() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    std::fs::write(dir.join("roadmu.dbc"), roadmu::shell::config::BUILTIN_DBC).unwrap();
    let text = roadmu::shell::config::BUILTIN_CONFIG
        .replace("../dbc/roadmu.dbc", "roadmu.dbc")
        .replace("engine_torque = \"EngineTorque\"", "engine_torque = \"EngineTorq\"");
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let e = roadmu::shell::config::from_file(&path).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains(&path.display().to_string()), "{e}");
    assert!(e.contains("signals.engine_torque: signal \"EngineTorq\" not found"), "{e}");
    let ok = roadmu::shell::config::BUILTIN_CONFIG.replace("../dbc/roadmu.dbc", "roadmu.dbc");
    let good =
        roadmu::shell::config::validate(&ok, "good.toml", &Files::Disk { base: dir.to_path_buf() });
    assert!(good.is_ok(), "{:?}", good.err().map(|e| e.to_string()));
}

/// On tokio's paused clock: the signal's 20 ms pass only once the daemon has taken every queued
/// event and waits (in real time, a slow machine could still be busy with them).
#[tokio::test(start_paused = true)]
async fn injected_shutdown_stops_a_running_daemon() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let (events, mut source) = ChannelSource::new();
    let (ctl, mut rx) = control::channel();
    let frames = drive(&cfg, 0.2, |_, _| true);
    for f in frames {
        events.send(Event::Frame(f)).unwrap();
    }
    events.send(Event::Tick(Duration::from_millis(200))).unwrap();
    // The source stays open (a live bus): only the injected signal ends the run.
    tokio::spawn(async move {
        tokio::time::sleep(Duration::from_millis(20)).await;
        ctl.send(Event::Shutdown(ShutdownReason::Signal)).unwrap();
        // Keep the event sender alive until after the shutdown.
        tokio::time::sleep(Duration::from_millis(50)).await;
        drop(events);
    });
    let mut sink = MemorySink::new();
    let outcome =
        runtime::run(&mut source, &mut sink, cfg, &mut rx, &mut LogHooks, &mut Systemd::disabled())
            .await;
    assert_eq!(outcome.reason, ShutdownReason::Signal);
    assert_eq!(outcome.gateway.counters().observer_steps, 200);
}

#[test]
fn reload_keeps_running_and_counts() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let rt = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
    let outcome = rt.block_on(async move {
        let (events, mut source) = ChannelSource::new();
        let (ctl, mut rx) = control::channel();
        ctl.send(Event::Reload(Err("observer.rate_hz: expected a rate".into()))).unwrap();
        ctl.send(Event::Reload(Ok(Box::new(cfg.clone())))).unwrap();
        for f in drive(&cfg, 0.1, |_, _| true) {
            events.send(Event::Frame(f)).unwrap();
        }
        drop(events);
        let mut sink = MemorySink::new();
        runtime::run(&mut source, &mut sink, cfg, &mut rx, &mut LogHooks, &mut Systemd::disabled())
            .await
    });
    let c = outcome.gateway.counters();
    assert_eq!((c.reloads, c.reloads_failed), (1, 1));
    assert_eq!(c.observer_steps, 100, "the reload happened before the frames; all were used");
}
