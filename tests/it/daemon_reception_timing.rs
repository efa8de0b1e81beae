//! The daemon runtime under live reception timing, in process: frames of a simulated drive reach
//! the event loop late and in bursts, with ticks of the loop's own clock in between, as on a
//! loaded host (seen on vcan under QEMU). The estimates must be those of the evenly timed run of
//! the same frames (`replay` order: ticks on the frames' own time grid).

use std::cell::{Cell, RefCell};
use std::rc::Rc;
use std::time::Duration;

use roadmu::codec::frame::{CanId, Frame};
use roadmu::dynamics::observer::Estimate;
use roadmu::gateway::config::Config;
use roadmu::gateway::counters::Counters;
use roadmu::gateway::event::{Event, Sink, Source, TimedFrame};
use roadmu::gateway::machine::Tap;
use roadmu::gateway::reason::Reasons;
use roadmu::gateway::tick_grid::Ticked;
use roadmu::shell::bus::membus::{IterSource, MemorySink};
use roadmu::shell::runtime::control;
use roadmu::shell::runtime::systemd::Systemd;
use roadmu::shell::runtime::{self, Hooks, LogHooks};
use roadmu::shell::sim::{load_scenario, SimFrames, SimSpec, TruthQueue};

const ACCEL_FL: u32 = 0x120;

/// `seconds` of the default scenario as input frames (1 kHz, the builtin DBC).
fn sim_drive(cfg: &Config, seconds: f64) -> Vec<TimedFrame> {
    let sc = load_scenario(None).unwrap();
    let mut spec = SimSpec::from_scenario(&sc, cfg, true).unwrap();
    spec.duration_s = seconds;
    let truth: TruthQueue = Rc::new(RefCell::new(Default::default()));
    SimFrames::new(&spec, cfg, truth).unwrap().collect()
}

/// Corrupt the CRC (byte 0, E2E P01) of the ACCEL_FL frames in `[from, from + n)` ms.
fn corrupt_crc(frames: &mut [TimedFrame], from_ms: u64, n: u64) {
    let id = CanId::standard(ACCEL_FL).unwrap();
    let window = Duration::from_millis(from_ms)..Duration::from_millis(from_ms + n);
    for f in frames.iter_mut().filter(|f| f.frame.id() == id && window.contains(&f.t)) {
        let mut data = [0u8; 8];
        data.copy_from_slice(f.frame.data());
        data[0] ^= 0xFF;
        f.frame = Frame::new(id, &data).unwrap();
    }
}

/// The live loop's view: it wakes every `wake` and then sees its tick (its own clock, `W`)
/// before the frames the kernel received since its last wake-up, stamped up to `wake` earlier —
/// the worst order tokio's fair select of socket and ticker can pick.
fn late_wakeups(frames: &[TimedFrame], wake: Duration) -> Vec<Event> {
    let mut events = Vec::new();
    let mut w = wake;
    let mut i = 0;
    while i < frames.len() {
        events.push(Event::Tick(w));
        while i < frames.len() && frames[i].t <= w {
            events.push(Event::Frame(frames[i]));
            i += 1;
        }
        w += wake;
    }
    events.push(Event::Tick(w));
    events
}

/// Every observer step: its time, the estimate and the reasons.
#[derive(Default)]
struct Steps(Vec<(Duration, Estimate<4>, [Reasons; 4])>);

impl Tap for Steps {
    fn estimate(&mut self, t: Duration, estimate: &Estimate<4>, reasons: &[Reasons; 4]) {
        self.0.push((t, *estimate, *reasons));
    }
}

impl Hooks for Steps {}

struct Run {
    steps: Vec<(Duration, Estimate<4>, [Reasons; 4])>,
    counters: Counters,
}

/// The daemon runtime on `source` and `sink` until the source ends.
fn run_on(
    cfg: &Config,
    source: &mut impl Source,
    sink: &mut impl Sink,
    hooks: &mut impl Hooks,
) -> runtime::Outcome {
    let rt = tokio::runtime::Builder::new_current_thread().enable_time().build().unwrap();
    let (_tx, mut rx) = control::channel();
    rt.block_on(runtime::run(source, sink, cfg.clone(), &mut rx, hooks, &mut Systemd::disabled()))
}

fn run(cfg: &Config, events: impl Iterator<Item = Event>) -> Run {
    let mut steps = Steps::default();
    let outcome = run_on(cfg, &mut IterSource::new(events), &mut MemorySink::new(), &mut steps);
    Run { steps: steps.0, counters: outcome.gateway.counters().clone() }
}

fn replay(cfg: &Config, frames: &[TimedFrame]) -> Run {
    run(cfg, Ticked::new(frames.iter().copied(), cfg.bus.tick))
}

/// Share of the steps after `from` in which corner FL (index 0) is valid.
fn fl_valid_share(r: &Run, from: Duration) -> f64 {
    let late: Vec<_> = r.steps.iter().filter(|(t, _, _)| *t >= from).collect();
    late.iter().filter(|(_, _, reasons)| reasons[0].is_valid()).count() as f64 / late.len() as f64
}

#[test]
fn ticks_ahead_of_queued_frames_time_nothing_out() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let mut frames = sim_drive(&cfg, 2.0);
    // Case 3 of the vcan suite: 10 ACCEL_FL frames with a bad CRC; the 11 ms without a good
    // one is a real timeout (3 ms), from which FL recovers after `recovery_frames`.
    corrupt_crc(&mut frames, 1000, 10);
    let even = replay(&cfg, &frames);
    // The loop wakes every 5 ms, later than the 3 ms timeout, so the tick it sees first is
    // 5 ms ahead of the oldest queued frame; every frame still arrived in time at the kernel.
    let live = run(&cfg, late_wakeups(&frames, Duration::from_millis(5)).into_iter());
    assert_eq!(even.counters.timeouts, 1, "{}", even.counters);
    assert_eq!(live.counters.timeouts, even.counters.timeouts, "{}", live.counters);
    assert_eq!(live.counters.observer_inits, 1, "{}", live.counters);
    assert_eq!(live.counters.e2e_crc, 10);
    // Same frames in the same order: the same samples, so the same estimates exactly.
    assert_eq!(live.steps.len(), even.steps.len());
    for (l, e) in live.steps.iter().zip(&even.steps) {
        assert_eq!(l.0, e.0);
        assert_eq!(l.1, e.1, "estimate at {:?}", l.0);
    }
    let after = Duration::from_millis(1500);
    let (share_live, share_even) = (fl_valid_share(&live, after), fl_valid_share(&even, after));
    assert_eq!(share_live, share_even);
    // The drive's own dynamics leave FL invalid (low load, saturation) in a few steps at most.
    assert!(share_live >= 0.9, "FL valid in {share_live:.3} of the steps after the fault");
}

/// The frames the sender sent during each burst (20–50 ms long, drawn from `seed`) reach the
/// loop together at the burst's end, in sending order, stamped 1 µs apart on arrival; the
/// loop's tick at that time comes first.
fn bursts(frames: &[TimedFrame], seed: u64) -> Vec<Event> {
    let mut rng = seed;
    let mut next_len_ms = || {
        // 64-bit LCG (Knuth's MMIX constants): deterministic, no dependency.
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        20 + (rng >> 33) % 31
    };
    let mut events = Vec::new();
    let mut i = 0;
    let mut end = Duration::ZERO;
    while i < frames.len() {
        end += Duration::from_millis(next_len_ms());
        events.push(Event::Tick(end));
        let mut arrival = end;
        while i < frames.len() && frames[i].t < end {
            events.push(Event::Frame(TimedFrame { t: arrival, frame: frames[i].frame }));
            arrival += Duration::from_micros(1);
            i += 1;
        }
    }
    events.push(Event::Tick(end + Duration::from_millis(1)));
    events
}

#[test]
fn bursty_reception_gives_the_estimates_of_even_reception() {
    let mut cfg = roadmu::shell::config::builtin().unwrap();
    for m in cfg.inputs.iter_mut() {
        // Bursts of up to 50 ms are reception delays here, not a lost sender: a timeout longer
        // than them (the daemon's default 3 cycles would flag every burst, rightly).
        m.timeout = Duration::from_millis(100);
    }
    let frames = sim_drive(&cfg, 2.0);
    let even = replay(&cfg, &frames);
    let live = run(&cfg, bursts(&frames, 7).into_iter());
    assert_eq!(live.counters.timeouts, 0, "{}", live.counters);
    assert_eq!(live.counters.observer_inits, 1, "{}", live.counters);
    assert_eq!(live.steps.len(), even.steps.len(), "one step per sender cycle");
    let mut worst = 0.0f64;
    for (k, (l, e)) in live.steps.iter().zip(&even.steps).enumerate() {
        for c in 0..4 {
            let (a, b) = (&l.1.corners[c], &e.1.corners[c]);
            assert_eq!(a.validity, b.validity, "step {k} corner {c}");
            for (x, y) in
                [(a.friction, b.friction), (a.road_m, b.road_m), (a.tire_force_n, b.tire_force_n)]
            {
                let rel = (x - y).abs() / y.abs().max(1.0);
                worst = worst.max(rel);
                // Round-off: observer times t0 + k·h from a different t0 (the first burst's
                // arrival instead of 0) differ in the last bits only.
                assert!(rel <= 1e-9, "step {k} corner {c}: {x} vs {y}");
            }
        }
        assert_eq!(l.2, e.2, "reasons at step {k}");
    }
    eprintln!("largest relative difference burst vs even: {worst:.2e}");
}

/// What the event loop is handling: a tick or a frame, and its time.
type Current = Rc<Cell<(bool, Duration)>>;

/// A source that publishes the event it hands out.
struct Watched<S> {
    inner: S,
    current: Current,
}

impl<S: Source> Source for Watched<S> {
    async fn next_event(&mut self) -> Event {
        let e = self.inner.next_event().await;
        match &e {
            Event::Tick(t) => self.current.set((true, *t)),
            Event::Frame(f) => self.current.set((false, f.t)),
            _ => {}
        }
        e
    }
}

/// A sink that remembers during which event each frame was sent.
struct WatchedSink {
    current: Current,
    sent: Vec<((bool, Duration), Frame)>,
}

impl Sink for WatchedSink {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        counters.tx_frames += 1;
        self.sent.push((self.current.get(), *frame));
    }
}

#[test]
fn outputs_follow_the_completing_input_frame_without_waiting_for_a_tick() {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let frames = sim_drive(&cfg, 0.5);
    // The frame of each sample that completes it: the last one of its time.
    let completing: Vec<Duration> = frames
        .windows(2)
        .filter(|w| w[0].t != w[1].t)
        .map(|w| w[0].t)
        .chain(frames.last().map(|f| f.t))
        .collect();
    let current: Current = Rc::new(Cell::new((false, Duration::ZERO)));
    let ticked = Ticked::new(frames.iter().copied(), cfg.bus.tick);
    let mut source = Watched { inner: IterSource::new(ticked), current: current.clone() };
    let mut sink = WatchedSink { current, sent: Vec::new() };
    run_on(&cfg, &mut source, &mut sink, &mut LogHooks);
    let sent = sink.sent;
    let fl = cfg.outputs.iter().find(|o| o.plan.name() == "ROADMU_FRICTION_FL").unwrap();
    let times: Vec<Duration> = sent
        .iter()
        .filter(|(_, f)| f.id() == fl.plan.id())
        .map(|((tick, t), _)| {
            assert!(!tick, "ROADMU_FRICTION_FL sent on the tick at {t:?}, not after a step");
            assert!(completing.contains(t), "sent at {t:?}, not on a sample's last frame");
            *t
        })
        .collect();
    // Still at its cycle time (10 ms): 0.5 s of drive, the first one at the first sample.
    assert_eq!(times.len(), 51, "{times:?}");
    assert!(times.windows(2).all(|w| w[1] - w[0] == fl.cycle), "{times:?}");
}
