//! The daemon survives its interface being deleted and re-created (`ip link delete vcan0`, then
//! `ip link add`), in-process: the runtime runs on the real loss-and-reopen logic
//! (`shell::bus::link`) over an in-memory interface that behaves as the kernel does to a raw CAN
//! socket whose device is unregistered (`shell::bus::mem_iface`). Steady-drive frames go in at 1 kHz
//! in virtual time (tokio's paused clock: the 2.8 s drive takes no 2.8 s of waiting); the interface
//! vanishes for 300 ms and comes back with a new ifindex.

use std::time::Duration;

use roadmu::gateway::event::{Event, ShutdownReason};
use roadmu::shell::bus::link::{self, LinkOptions};
use roadmu::shell::bus::mem_iface::MemInterface;
use roadmu::shell::runtime::control;
use roadmu::shell::runtime::systemd::Systemd;
use roadmu::shell::runtime::{self, LogHooks, Outcome};

use crate::common::steady_drive;

const DELETE_AT_MS: u64 = 1000;
const GONE_MS: u64 = 300;
const END_MS: u64 = 2800;

struct Run {
    outcome: Outcome,
    /// Output frames sent on the interface before it was deleted / on the re-created one.
    sent_before: usize,
    sent_after: usize,
    /// InterfaceLosses in the last ROADMU_COUNTERS frame.
    losses_on_bus: f64,
}

/// Drive, delete the interface at 1.0 s (waking a waiting reader with the error or not),
/// re-create it 300 ms later, drive on to 2.8 s, then stop by an injected signal.
async fn run_with_loss(wake_readers: bool) -> Run {
    let cfg = roadmu::shell::config::builtin().unwrap();
    let opts = LinkOptions {
        tick: cfg.bus.tick,
        backoff_initial: Duration::from_millis(50),
        backoff_max: Duration::from_secs(2),
        tx_attempts: cfg.bus.tx_attempts,
    };
    let frames = steady_drive::drive(&cfg, END_MS as f64 / 1e3, |_, _| true);
    let iface = MemInterface::new("vcan0");
    let counters = cfg.outputs.iter().find(|o| o.plan.name() == "ROADMU_COUNTERS").unwrap();
    let plan = counters.plan.clone();
    let (mut source, mut sink) = link::open(iface.clone(), opts).unwrap();
    let (ctl, mut rx) = control::channel();
    let (mut hooks, mut systemd) = (LogHooks, Systemd::disabled());
    let daemon = runtime::run(&mut source, &mut sink, cfg, &mut rx, &mut hooks, &mut systemd);
    let driver = async {
        let start = tokio::time::Instant::now();
        let mut marks = (0, 0);
        let mut next = frames.iter().peekable();
        for k in 0..END_MS {
            tokio::time::sleep_until(start + Duration::from_millis(k)).await;
            if k == DELETE_AT_MS {
                marks.0 = iface.sent().len();
                iface.delete(wake_readers);
            }
            if k == DELETE_AT_MS + GONE_MS {
                iface.create();
            }
            while let Some(f) = next.next_if(|f| f.t <= Duration::from_millis(k)) {
                // While the interface is gone the frames go nowhere, as on a real bus.
                iface.inject(f.frame);
            }
        }
        ctl.send(Event::Shutdown(ShutdownReason::Signal)).unwrap();
        marks.1 = iface.sent().iter().filter(|(ifindex, _)| *ifindex != 1).count();
        marks
    };
    let (outcome, (sent_before, sent_after)) = tokio::join!(daemon, driver);
    let sent = iface.sent();
    let (_, last) = sent.iter().rfind(|(_, f)| f.id() == plan.id()).unwrap();
    let mut values = vec![0.0; plan.signal_count()];
    plan.decode(last.data(), &mut values).unwrap();
    let losses_on_bus = values[plan.signal_index("InterfaceLosses").unwrap()];
    Run { outcome, sent_before, sent_after, losses_on_bus }
}

fn check(run: &Run) {
    let c = run.outcome.gateway.counters();
    assert_eq!(run.outcome.reason, ShutdownReason::Signal);
    assert!(run.sent_before > 0, "outputs before the interface went away");
    assert_eq!(c.interface_down, 1, "the loss is detected and reported once: {c}");
    assert_eq!(c.reopened, 1, "reopened once the interface is back: {c}");
    assert!(run.sent_after > 0, "outputs on the re-created interface: {c}");
    assert_eq!(run.losses_on_bus, 1.0, "InterfaceLosses in ROADMU_COUNTERS");
    // In virtual time nothing deschedules the driver: the 300 ms gap is the only timeout.
    assert_eq!(
        c.timeouts, 14,
        "each of the 14 inputs times out once, while the interface is gone: {c}"
    );
    assert_eq!(c.frames_dropped(), 0, "every frame carries its injection time: {c}");
    // Frames of the first second (14 messages at 1 kHz) plus frames after the reopen.
    assert!(c.frames_accepted > 14 * DELETE_AT_MS, "inputs accepted after the reopen: {c}");
    for (k, r) in run.outcome.gateway.reasons().iter().enumerate() {
        assert!(r.is_valid(), "corner {k} valid again at the end: {r}");
    }
}

#[tokio::test(start_paused = true)]
async fn read_path_detects_a_deleted_interface_and_reopens_the_new_one() {
    check(&run_with_loss(true).await);
}

#[tokio::test(start_paused = true)]
async fn send_path_alone_detects_a_deleted_interface_and_reopens_the_new_one() {
    // The reader is not woken by the error (as a socket registered for readability alone is
    // not, and as when a send consumes the pending error first): ENXIO on send must suffice.
    check(&run_with_loss(false).await);
}
