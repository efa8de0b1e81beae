//! The in-memory bus: sources and a sink that never touch the kernel. Used by the integration
//! tests, by `run --sim` (the plant simulator feeds it) and by `replay` (a candump log feeds it).
//!
//! * [`ChannelSource`] — events pushed through a tokio channel (tests inject frames, ticks and
//!   faults); the end of the channel is the end of input.
//! * [`IterSource`] — events pulled from an iterator (simulation, log), optionally paced to real
//!   time; [`Ticked`] inserts a tick at every tick period of the frames' own time, so a replay is
//!   deterministic and independent of the machine's speed.
//! * [`MemorySink`] — collects output frames, optionally with a bounded queue that fills up like
//!   a kernel transmit queue, to exercise the ENOBUFS path.
//! * [`NullSink`] — takes every frame and keeps none (`run --sim`, which scores the estimates
//!   through its tap: keeping ~800 frames/s would grow by ~60 kB per simulated second).

use std::collections::VecDeque;
use std::time::Duration;

use tokio::sync::mpsc;

use crate::codec::frame::Frame;
use crate::gateway::counters::Counters;
use crate::gateway::event::{Event, ShutdownReason, Sink, Source};
use crate::shell::bus::tx_queue::{TrySend, TxQueue};

/// Events pushed by a test (or any producer) through a channel.
#[derive(Debug)]
pub struct ChannelSource {
    rx: mpsc::UnboundedReceiver<Event>,
}

impl ChannelSource {
    /// A source and the sender that feeds it.
    pub fn new() -> (mpsc::UnboundedSender<Event>, Self) {
        let (tx, rx) = mpsc::unbounded_channel();
        (tx, Self { rx })
    }
}

impl Source for ChannelSource {
    async fn next_event(&mut self) -> Event {
        self.rx.recv().await.unwrap_or(Event::Shutdown(ShutdownReason::EndOfInput))
    }
}

/// Pace events to real time: the event at source time `t` is released at `start + (t − t0)`.
#[derive(Debug, Clone, Copy)]
struct Pacing {
    start: tokio::time::Instant,
    t0: Option<Duration>,
    /// Source time already released: events at or before it go out without a timer.
    released: Duration,
}

/// Events pulled from an iterator.
#[derive(Debug)]
pub struct IterSource<I> {
    events: I,
    pacing: Option<Pacing>,
    /// The event taken from the iterator but not yet returned (keeps `next_event` cancel-safe
    /// while it waits for its release time).
    pending: Option<Event>,
}

impl<I: Iterator<Item = Event>> IterSource<I> {
    /// As fast as the consumer takes them.
    pub fn new(events: I) -> Self {
        Self { events, pacing: None, pending: None }
    }

    /// Released at the rate of their own timestamps (a simulation "live").
    pub fn realtime(events: I) -> Self {
        let pacing =
            Some(Pacing { start: tokio::time::Instant::now(), t0: None, released: Duration::ZERO });
        Self { events, pacing, pending: None }
    }
}

fn event_time(e: &Event) -> Option<Duration> {
    match e {
        Event::Frame(f) => Some(f.t),
        Event::Tick(t) => Some(*t),
        _ => None,
    }
}

impl<I: Iterator<Item = Event>> Source for IterSource<I> {
    async fn next_event(&mut self) -> Event {
        if self.pending.is_none() {
            self.pending = self.events.next();
        }
        if let (Some(p), Some(t)) =
            (self.pacing.as_mut(), self.pending.as_ref().and_then(event_time))
        {
            let t0 = *p.t0.get_or_insert(t);
            let due = t.saturating_sub(t0);
            if due > p.released {
                tokio::time::sleep_until(p.start + due).await;
                p.released = due;
            }
        }
        self.pending.take().unwrap_or(Event::Shutdown(ShutdownReason::EndOfInput))
    }
}

/// Collects output frames in memory.
#[derive(Debug)]
pub struct MemorySink {
    /// Every frame the "bus" took, in order.
    pub sent: Vec<Frame>,
    capacity: Option<usize>,
    queue: VecDeque<Frame>,
    tx: TxQueue,
}

impl MemorySink {
    /// A bus that takes everything.
    pub fn new() -> Self {
        Self { sent: Vec::new(), capacity: None, queue: VecDeque::new(), tx: TxQueue::new(1) }
    }

    /// A bus whose transmit queue holds `capacity` frames until [`MemorySink::drain`] empties it;
    /// a frame that does not fit is retried up to `attempts` times in all, like ENOBUFS.
    pub fn bounded(capacity: usize, attempts: u32) -> Self {
        Self {
            sent: Vec::new(),
            capacity: Some(capacity),
            queue: VecDeque::new(),
            tx: TxQueue::new(attempts),
        }
    }

    /// The "controller" transmits everything queued.
    pub fn drain(&mut self) {
        self.sent.extend(self.queue.drain(..));
    }

    fn try_send(
        queue: &mut VecDeque<Frame>,
        sent: &mut Vec<Frame>,
        capacity: Option<usize>,
        f: &Frame,
    ) -> TrySend {
        match capacity {
            None => {
                sent.push(*f);
                TrySend::Sent
            }
            Some(c) if queue.len() < c => {
                queue.push_back(*f);
                TrySend::Sent
            }
            Some(_) => TrySend::Full,
        }
    }
}

impl Default for MemorySink {
    fn default() -> Self {
        Self::new()
    }
}

impl Sink for MemorySink {
    fn send(&mut self, frame: &Frame, counters: &mut Counters) {
        let (queue, sent, cap) = (&mut self.queue, &mut self.sent, self.capacity);
        self.tx.send(frame, counters, |f| Self::try_send(queue, sent, cap, f));
    }

    fn flush(&mut self, counters: &mut Counters) {
        let (queue, sent, cap) = (&mut self.queue, &mut self.sent, self.capacity);
        self.tx.flush(counters, |f| Self::try_send(queue, sent, cap, f));
    }
}

/// A bus that takes every frame and keeps none; `tx_frames` counts them.
#[derive(Debug, Default)]
pub struct NullSink;

impl Sink for NullSink {
    fn send(&mut self, _frame: &Frame, counters: &mut Counters) {
        counters.tx_frames += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::frame::CanId;

    #[test]
    fn bounded_sink_fills_retries_and_drops() {
        let mut sink = MemorySink::bounded(1, 2);
        let mut c = Counters::default();
        let f = |id| Frame::new(CanId::standard(id).unwrap(), &[1]).unwrap();
        sink.send(&f(0x300), &mut c);
        sink.send(&f(0x301), &mut c);
        assert_eq!((c.tx_frames, c.tx_dropped), (1, 0), "second frame held");
        sink.flush(&mut c);
        assert_eq!(c.tx_dropped, 1, "two attempts in all, then dropped");
        sink.drain();
        sink.send(&f(0x302), &mut c);
        assert_eq!(sink.sent.len(), 1);
        assert_eq!(c.tx_frames, 2);
    }
}
