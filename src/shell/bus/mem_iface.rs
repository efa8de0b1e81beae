//! An in-memory network interface that can vanish and come back, modelled on what the kernel
//! does to a raw CAN socket when its interface is unregistered (`ip link delete vcan0`,
//! net/can/raw.c `raw_notify`): the socket is unbound from the device, its queue and filters
//! are gone, its pending error becomes ENODEV (reported once, to whichever of recv or send
//! comes first), and from then on every send fails with ENXIO and no frame is ever received,
//! even after an interface of the same name is created again (it has a new ifindex).
//!
//! [`MemInterface`] is an [`Opener`] for [`crate::shell::bus::link`], so the integration tests run the
//! daemon's real loss-and-reopen logic against it without a kernel.
//!
//! Time comes from the tokio clock: a frame is queued with the [`Instant`] it was injected at,
//! and its receive stamp tells the link how long it waited, which the link (reading the wall
//! clock) subtracts from its own tokio-clock now. Under a paused clock
//! (`#[tokio::test(start_paused = true)]`) a frame therefore carries its virtual injection time
//! however much real time the test spends. A fixed base (`wall clock at creation + tokio time
//! since`) would not do: the wall clock runs on while a paused clock stands still, so every
//! frame would be aged by the real time spent so far.

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::io;
use std::rc::{Rc, Weak};
use std::time::{Duration, SystemTime};

use tokio::sync::Notify;
use tokio::time::Instant;

use crate::codec::frame::Frame;
use crate::shell::bus::link::{errno, Opener, Port, Received};

/// How far ahead of the wall clock a frame received at the instant it was injected is stamped,
/// so that the link, reading the wall clock after the port, ages it by exactly zero (a stamp
/// ahead of the wall clock counts as age zero): stamped `now`, it would be aged by the real time
/// between the two reads, which a preempted thread stretches to milliseconds, enough to put a
/// frame before its message's previous one. Any lead longer than a preemption will do.
const FRESH_LEAD: Duration = Duration::from_secs(1);

#[derive(Debug)]
struct Kernel {
    /// `None` while the interface does not exist.
    ifindex: Option<u32>,
    next_ifindex: u32,
    sockets: Vec<Weak<SocketState>>,
    /// Frames sent onto the interface: (ifindex it went out on, frame).
    sent: Vec<(u32, Frame)>,
}

#[derive(Debug)]
struct SocketState {
    /// 0 once unbound by the interface's removal.
    ifindex: Cell<u32>,
    /// Received frames and the tokio-clock instant each was injected at.
    queue: RefCell<VecDeque<(Frame, Instant)>>,
    /// The socket's pending error (errno), reported once.
    error: Cell<Option<i32>>,
    wake: Notify,
}

/// A handle on one simulated interface (clones share it).
#[derive(Debug, Clone)]
pub struct MemInterface {
    name: Rc<str>,
    kernel: Rc<RefCell<Kernel>>,
}

/// A socket bound to a [`MemInterface`].
#[derive(Debug)]
pub struct MemPort {
    kernel: Rc<RefCell<Kernel>>,
    state: Rc<SocketState>,
}

impl MemInterface {
    /// An interface `name` that exists (ifindex 1).
    pub fn new(name: &str) -> Self {
        let kernel =
            Kernel { ifindex: Some(1), next_ifindex: 2, sockets: Vec::new(), sent: Vec::new() };
        Self { name: name.into(), kernel: Rc::new(RefCell::new(kernel)) }
    }

    /// The current interface index, `None` while it does not exist.
    pub fn ifindex(&self) -> Option<u32> {
        self.kernel.borrow().ifindex
    }

    /// `ip link delete`: every bound socket is unbound, loses its queue and gets ENODEV as its
    /// pending error; with `wake_readers` the error wakes a waiting reader (as the kernel's
    /// `sk_error_report` does), without it only the next recv or send sees it (what a reader
    /// registered for readability alone experiences).
    pub fn delete(&self, wake_readers: bool) {
        let mut k = self.kernel.borrow_mut();
        let Some(index) = k.ifindex.take() else { return };
        k.sockets.retain(|w| w.strong_count() > 0);
        for s in k.sockets.iter().filter_map(Weak::upgrade) {
            if s.ifindex.get() == index {
                s.ifindex.set(0);
                s.queue.borrow_mut().clear();
                s.error.set(Some(errno::ENODEV));
                if wake_readers {
                    s.wake.notify_one();
                }
            }
        }
    }

    /// `ip link add`: the interface exists again, with a new index.
    pub fn create(&self) {
        let mut k = self.kernel.borrow_mut();
        if k.ifindex.is_none() {
            k.ifindex = Some(k.next_ifindex);
            k.next_ifindex += 1;
        }
    }

    /// Another node sends `frame`: every socket bound to the interface receives it, at the
    /// tokio clock's now. Returns how many sockets got it (0 while the interface does not exist).
    pub fn inject(&self, frame: Frame) -> usize {
        let k = self.kernel.borrow();
        let Some(index) = k.ifindex else { return 0 };
        let now = Instant::now();
        let mut n = 0;
        for s in k.sockets.iter().filter_map(Weak::upgrade) {
            if s.ifindex.get() == index {
                s.queue.borrow_mut().push_back((frame, now));
                s.wake.notify_one();
                n += 1;
            }
        }
        n
    }

    /// Every frame sent onto the interface so far, with the ifindex it went out on.
    pub fn sent(&self) -> Vec<(u32, Frame)> {
        self.kernel.borrow().sent.clone()
    }
}

impl Opener for MemInterface {
    type Port = MemPort;

    fn name(&self) -> &str {
        &self.name
    }

    fn open(&self) -> io::Result<MemPort> {
        let mut k = self.kernel.borrow_mut();
        let Some(index) = k.ifindex else {
            return Err(io::Error::from_raw_os_error(errno::ENODEV));
        };
        let state = Rc::new(SocketState {
            ifindex: Cell::new(index),
            queue: RefCell::new(VecDeque::new()),
            error: Cell::new(None),
            wake: Notify::new(),
        });
        k.sockets.push(Rc::downgrade(&state));
        Ok(MemPort { kernel: self.kernel.clone(), state })
    }
}

/// The receive stamp of a frame injected at `at` (see the module doc and [`FRESH_LEAD`]).
fn stamp(at: Instant) -> SystemTime {
    let waited = Instant::now().saturating_duration_since(at);
    let now = SystemTime::now();
    if waited.is_zero() {
        now + FRESH_LEAD
    } else {
        now.checked_sub(waited).unwrap_or(now)
    }
}

impl Port for MemPort {
    async fn recv(&self) -> io::Result<Received> {
        loop {
            if let Some(e) = self.state.error.take() {
                return Err(io::Error::from_raw_os_error(e));
            }
            if let Some((f, at)) = self.state.queue.borrow_mut().pop_front() {
                return Ok(Received::Frame(f, stamp(at)));
            }
            self.state.wake.notified().await;
        }
    }

    fn try_send(&self, frame: &Frame) -> io::Result<()> {
        // The pending error is reported by the first call that looks (sock_alloc_send_skb).
        if let Some(e) = self.state.error.take() {
            return Err(io::Error::from_raw_os_error(e));
        }
        let index = self.state.ifindex.get();
        let mut k = self.kernel.borrow_mut();
        if index == 0 || k.ifindex != Some(index) {
            return Err(io::Error::from_raw_os_error(errno::ENXIO));
        }
        k.sent.push((index, *frame));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::frame::CanId;
    use crate::gateway::event::{Event, Source};
    use crate::shell::bus::link::{self, LinkOptions};

    /// The next frame's time, skipping ticks.
    async fn next_frame_time(source: &mut impl Source) -> Duration {
        loop {
            if let Event::Frame(f) = source.next_event().await {
                return f.t;
            }
        }
    }

    #[tokio::test(start_paused = true)]
    async fn frames_carry_their_virtual_injection_time() {
        let iface = MemInterface::new("vcan0");
        let opts = LinkOptions {
            tick: Duration::from_millis(10),
            backoff_initial: Duration::from_millis(50),
            backoff_max: Duration::from_secs(1),
            tx_attempts: 1,
        };
        let (mut source, _sink) = link::open(iface.clone(), opts).unwrap();
        let frame = Frame::new(CanId::standard(0x100).unwrap(), &[1]).unwrap();
        // Real time runs on while the paused clock stands still (a test computing): the real
        // 50 ms are more than the virtual 20 ms, so wall-clock time would age the frame.
        std::thread::sleep(Duration::from_millis(50));
        tokio::time::sleep(Duration::from_millis(20)).await;
        assert_eq!(iface.inject(frame), 1);
        assert_eq!(next_frame_time(&mut source).await, Duration::from_millis(20));
        // A frame that waited in the queue keeps its injection time, not its receive time.
        assert_eq!(iface.inject(frame), 1);
        tokio::time::sleep(Duration::from_millis(50)).await;
        let t = next_frame_time(&mut source).await;
        // The link ages it with the wall clock, read again after the port's read: a few ns
        // early, more only if the thread is preempted between the two reads.
        assert!(t <= Duration::from_millis(20) && t > Duration::from_millis(10), "{t:?}");
    }
}
