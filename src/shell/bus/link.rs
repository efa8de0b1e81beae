//! Surviving the loss of the interface: the [`Source`] and [`Sink`] of any bus whose endpoint is
//! opened by interface name ([`Opener`]) and can vanish under the daemon (`ip link delete`,
//! a USB adapter unplugged, `ip link set down`).
//!
//! The loss is detected on both paths:
//! * read: a [`Port::recv`] error that [`is_link_error`] classifies (ENODEV, ENXIO, ENETDOWN,
//!   EBADF), or [`MAX_READ_ERRORS`] other read errors in a row;
//! * write: a send failing with such an error. The kernel reports an unregistered device once
//!   (the socket's pending error, which a send may consume before the reader sees it) and then
//!   ENXIO on every send, so the sink marks the link lost and the source acts on it at its next
//!   wake-up (at most one tick later).
//!
//! On loss the source reports [`BusEvent::Down`] (the engine counts and logs it), drops the port
//! (closing the socket), and reopens *by name* — the interface index changes when an interface
//! is re-created — after `backoff_initial`, doubling up to `backoff_max` while it fails; the
//! port's `open` re-applies filters and socket options. [`BusEvent::Up`] is reported when a
//! reopen succeeds. Ticks go on the whole time, so input timeouts, output cycles and the
//! watchdog never stop; output frames while the link is down are dropped and counted.
//!
//! The source and the sink share the port through an `Rc`: the runtime is single-threaded and
//! never holds it across an await of the other half.

use std::cell::RefCell;
use std::future::Future;
use std::io;
use std::rc::Rc;
use std::time::{Duration, SystemTime};

use tokio::time::{Instant, MissedTickBehavior};

use crate::codec::frame::Frame;
use crate::gateway::counters::Counters;
use crate::gateway::event::{BusEvent, Event, Sink, Source, TimedFrame};
use crate::shell::bus::tx_queue::{TrySend, TxQueue};

/// Read errors in a row (none of them a link error) after which the port is treated as lost and
/// reopened: a socket that fails every read is as good as gone.
pub const MAX_READ_ERRORS: u32 = 8;

/// What one receive produced.
#[derive(Debug)]
pub enum Received {
    /// A data frame and its receive time (realtime clock, as the kernel stamps it).
    Frame(Frame, SystemTime),
    /// Something the bus reported (an error frame).
    Bus(BusEvent),
    /// Nothing usable (a remote frame, a frame that cannot be represented): ignored.
    Nothing,
}

/// An open endpoint on one interface (a socket).
pub trait Port {
    /// The next received item. Must also complete with the socket's pending error (the
    /// interface went away) when no frame will ever come.
    fn recv(&self) -> impl Future<Output = io::Result<Received>>;
    /// Send without blocking: `WouldBlock` or ENOBUFS when the queue is full.
    fn try_send(&self, frame: &Frame) -> io::Result<()>;
}

/// Opens [`Port`]s on a named interface, applying filters and options every time.
pub trait Opener {
    /// The port it opens.
    type Port: Port;
    /// The interface name (for logs).
    fn name(&self) -> &str;
    /// Open (or reopen) the interface by name.
    fn open(&self) -> io::Result<Self::Port>;
}

/// Timing of the link.
#[derive(Debug, Clone, Copy)]
pub struct LinkOptions {
    /// Tick period.
    pub tick: Duration,
    /// First reopen delay.
    pub backoff_initial: Duration,
    /// Longest reopen delay.
    pub backoff_max: Duration,
    /// Send attempts per frame on a full queue.
    pub tx_attempts: u32,
}

/// errno values (Linux) this module and its ports classify.
pub mod errno {
    /// No such device or address (send on a socket whose interface is gone).
    pub const ENXIO: i32 = 6;
    /// Bad file descriptor.
    pub const EBADF: i32 = 9;
    /// No such device (the interface was unregistered).
    pub const ENODEV: i32 = 19;
    /// Network is down (`ip link set down`).
    pub const ENETDOWN: i32 = 100;
    /// No buffer space (transmit queue full).
    pub const ENOBUFS: i32 = 105;
}

/// Is this read/write error the interface going away (as opposed to a transient condition)?
pub fn is_link_error(e: &io::Error) -> bool {
    matches!(
        e.raw_os_error(),
        Some(errno::ENETDOWN) | Some(errno::ENODEV) | Some(errno::ENXIO) | Some(errno::EBADF)
    )
}

struct Shared<P> {
    port: Option<Rc<P>>,
    /// Set by the sink when a send found the link gone; taken by the source.
    lost: Option<String>,
}

impl<P> std::fmt::Debug for Shared<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shared")
            .field("open", &self.port.is_some())
            .field("lost", &self.lost)
            .finish()
    }
}

/// The receiving half; owns the reopen logic.
#[derive(Debug)]
pub struct LinkSource<O: Opener> {
    opener: O,
    opts: LinkOptions,
    shared: Rc<RefCell<Shared<O::Port>>>,
    epoch: Instant,
    ticker: tokio::time::Interval,
    backoff: Duration,
    reopen_at: Option<Instant>,
    read_errors: u32,
}

/// The sending half.
#[derive(Debug)]
pub struct LinkSink<P> {
    shared: Rc<RefCell<Shared<P>>>,
    tx: TxQueue,
    warned: bool,
}

/// Open the link. Fails (so the daemon exits before READY=1) only if the interface cannot be
/// opened at start: later losses are survived.
pub fn open<O: Opener>(
    opener: O,
    opts: LinkOptions,
) -> io::Result<(LinkSource<O>, LinkSink<O::Port>)> {
    let port = Rc::new(opener.open()?);
    let shared = Rc::new(RefCell::new(Shared { port: Some(port), lost: None }));
    let mut ticker = tokio::time::interval(opts.tick);
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let sink =
        LinkSink { shared: shared.clone(), tx: TxQueue::new(opts.tx_attempts), warned: false };
    let source = LinkSource {
        opener,
        backoff: opts.backoff_initial,
        opts,
        shared,
        epoch: Instant::now(),
        ticker,
        reopen_at: None,
        read_errors: 0,
    };
    Ok((source, sink))
}

impl<O: Opener> LinkSource<O> {
    /// Monotonic time since the link was opened (the run's time basis).
    fn now(&self) -> Duration {
        Instant::now().saturating_duration_since(self.epoch)
    }

    /// Move a realtime receive stamp onto the monotonic basis as `mono_now − (real_now − stamp)`:
    /// a clock step between two frames does not change their difference.
    fn to_monotonic(&self, stamp: SystemTime) -> Duration {
        let age = SystemTime::now().duration_since(stamp).unwrap_or(Duration::ZERO);
        self.now().saturating_sub(age)
    }

    /// Close the port and schedule the first reopen.
    fn lost(&mut self, reason: String) -> Event {
        let mut shared = self.shared.borrow_mut();
        shared.port = None;
        shared.lost = None;
        drop(shared);
        self.read_errors = 0;
        self.backoff = self.opts.backoff_initial;
        self.reopen_at = Some(Instant::now() + self.backoff);
        Event::Bus(BusEvent::Down { reason })
    }

    fn try_reopen(&mut self) -> Option<Event> {
        match self.opener.open() {
            Ok(p) => {
                self.shared.borrow_mut().port = Some(Rc::new(p));
                self.reopen_at = None;
                self.backoff = self.opts.backoff_initial;
                Some(Event::Bus(BusEvent::Up))
            }
            Err(e) => {
                self.backoff = (self.backoff * 2).min(self.opts.backoff_max);
                self.reopen_at = Some(Instant::now() + self.backoff);
                tracing::debug!(
                    "reopen {} failed: {e}; next try in {:?}",
                    self.opener.name(),
                    self.backoff
                );
                None
            }
        }
    }
}

impl<O: Opener> Source for LinkSource<O> {
    async fn next_event(&mut self) -> Event {
        loop {
            let lost = self.shared.borrow_mut().lost.take();
            if let Some(reason) = lost {
                return self.lost(reason);
            }
            let current = self.shared.borrow().port.clone();
            let Some(port) = current else {
                let at = self.reopen_at.unwrap_or_else(Instant::now);
                tokio::select! {
                    _ = tokio::time::sleep_until(at) => match self.try_reopen() {
                        Some(up) => return up,
                        None => continue,
                    },
                    _ = self.ticker.tick() => return Event::Tick(self.now()),
                }
            };
            tokio::select! {
                r = port.recv() => match r {
                    Ok(Received::Frame(frame, stamp)) => {
                        self.read_errors = 0;
                        return Event::Frame(TimedFrame { t: self.to_monotonic(stamp), frame });
                    }
                    Ok(Received::Bus(b)) => {
                        self.read_errors = 0;
                        return Event::Bus(b);
                    }
                    Ok(Received::Nothing) => self.read_errors = 0,
                    Err(e) if is_link_error(&e) => return self.lost(e.to_string()),
                    Err(e) => {
                        self.read_errors += 1;
                        tracing::warn!("read on {}: {e}", self.opener.name());
                        if self.read_errors >= MAX_READ_ERRORS {
                            return self.lost(format!("{MAX_READ_ERRORS} read errors in a row, the last: {e}"));
                        }
                    }
                },
                _ = self.ticker.tick() => return Event::Tick(self.now()),
            }
        }
    }
}

impl<P: Port> LinkSink<P> {
    fn attempt(shared: &RefCell<Shared<P>>, f: &Frame) -> TrySend {
        let port = shared.borrow().port.clone();
        let Some(port) = port else { return TrySend::Failed("interface down".into()) };
        match port.try_send(f) {
            Ok(()) => TrySend::Sent,
            Err(e) if e.raw_os_error() == Some(errno::ENOBUFS) => TrySend::Full,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => TrySend::Full,
            Err(e) if is_link_error(&e) => {
                let mut s = shared.borrow_mut();
                // Close at once, so the next frames fail without a syscall; the source reports
                // the loss and reopens.
                s.port = None;
                s.lost.get_or_insert_with(|| format!("send: {e}"));
                TrySend::Failed(e.to_string())
            }
            Err(e) => TrySend::Failed(e.to_string()),
        }
    }

    /// Log a failed send once per run of failures.
    fn report(&mut self) {
        if let Some(e) = self.tx.take_error() {
            if !self.warned {
                tracing::warn!("output frames dropped: {e}");
                self.warned = true;
            }
        } else {
            self.warned = false;
        }
    }
}

impl<P: Port> Sink for LinkSink<P> {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        let shared = &self.shared;
        self.tx.send(frame, counters, |f| Self::attempt(shared, f));
        self.report();
    }

    fn flush(&mut self, counters: &mut Counters) {
        let shared = &self.shared;
        self.tx.flush(counters, |f| Self::attempt(shared, f));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn link_errors_are_recognized() {
        for e in [errno::ENETDOWN, errno::ENODEV, errno::ENXIO, errno::EBADF] {
            assert!(is_link_error(&io::Error::from_raw_os_error(e)), "errno {e}");
        }
        assert!(!is_link_error(&io::Error::from_raw_os_error(errno::ENOBUFS)));
        assert!(!is_link_error(&io::Error::from(io::ErrorKind::WouldBlock)));
    }
}
