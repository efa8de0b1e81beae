//! Bounded retry of output frames the bus could not take (ENOBUFS, a full queue).
//!
//! A frame that cannot be sent is kept and retried on the next flush, at most `attempts` times
//! in all; then it is dropped. A newer frame with the same ID replaces a held one (the old one is
//! stale: a receiver wants the latest estimate, not a late one). So at most one frame per output
//! ID is ever held, and never more than [`MAX_PENDING`]. Every outcome is counted. Never blocks.

use crate::codec::frame::Frame;
use crate::gateway::counters::Counters;

/// Hard cap on held frames (well above the number of output messages).
pub const MAX_PENDING: usize = 64;

/// What one non-blocking send attempt did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrySend {
    /// The bus took the frame.
    Sent,
    /// The bus is full for now (ENOBUFS / EAGAIN): worth retrying.
    Full,
    /// The bus refused it for another reason (interface down, …): not retried.
    Failed(String),
}

/// Frames held for retry.
#[derive(Debug)]
pub struct TxQueue {
    attempts: u32,
    pending: Vec<(Frame, u32)>,
    last_error: Option<String>,
}

impl TxQueue {
    /// A queue that tries each frame at most `attempts` (≥ 1) times.
    pub fn new(attempts: u32) -> Self {
        Self { attempts: attempts.max(1), pending: Vec::new(), last_error: None }
    }

    /// Frames currently held.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The most recent hard send error, taken (for logging once).
    pub fn take_error(&mut self) -> Option<String> {
        self.last_error.take()
    }

    /// Send `frame` after retrying the held ones; hold it if the bus is full.
    pub fn send(
        &mut self,
        frame: &Frame,
        counters: &mut Counters,
        mut try_send: impl FnMut(&Frame) -> TrySend,
    ) {
        self.flush(counters, &mut try_send);
        if let Some(pos) = self.pending.iter().position(|(f, _)| f.id() == frame.id()) {
            self.pending.remove(pos);
            counters.tx_dropped += 1;
        }
        if !self.pending.is_empty() {
            // Keep the bus order: something is still held, so this one waits behind it.
            self.hold(*frame, self.attempts, counters);
            return;
        }
        match try_send(frame) {
            TrySend::Sent => counters.tx_frames += 1,
            TrySend::Full => self.hold(*frame, self.attempts - 1, counters),
            TrySend::Failed(e) => {
                counters.tx_dropped += 1;
                self.last_error = Some(e);
            }
        }
    }

    fn hold(&mut self, frame: Frame, attempts_left: u32, counters: &mut Counters) {
        if attempts_left == 0 || self.pending.len() >= MAX_PENDING {
            counters.tx_dropped += 1;
        } else {
            self.pending.push((frame, attempts_left));
        }
    }

    /// Retry held frames in order; stop at the first that is still refused.
    pub fn flush(&mut self, counters: &mut Counters, mut try_send: impl FnMut(&Frame) -> TrySend) {
        while let Some((frame, left)) = self.pending.first_mut() {
            counters.tx_retries += 1;
            match try_send(frame) {
                TrySend::Sent => {
                    counters.tx_frames += 1;
                    self.pending.remove(0);
                }
                TrySend::Full => {
                    *left -= 1;
                    if *left == 0 {
                        self.pending.remove(0);
                        counters.tx_dropped += 1;
                        continue;
                    }
                    return;
                }
                TrySend::Failed(e) => {
                    self.pending.remove(0);
                    counters.tx_dropped += 1;
                    self.last_error = Some(e);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::frame::CanId;

    fn frame(id: u32, byte: u8) -> Frame {
        Frame::new(CanId::standard(id).unwrap(), &[byte]).unwrap()
    }

    #[test]
    fn full_bus_retries_then_drops() {
        let mut q = TxQueue::new(3);
        let mut c = Counters::default();
        q.send(&frame(0x300, 1), &mut c, |_| TrySend::Full);
        assert_eq!((q.pending(), c.tx_frames, c.tx_dropped), (1, 0, 0));
        q.flush(&mut c, |_| TrySend::Full);
        assert_eq!(q.pending(), 1, "second attempt failed, one left");
        q.flush(&mut c, |_| TrySend::Full);
        assert_eq!((q.pending(), c.tx_dropped, c.tx_retries), (0, 1, 2));
    }

    #[test]
    fn newer_frame_replaces_a_stale_one_and_order_is_kept() {
        let mut q = TxQueue::new(5);
        let mut c = Counters::default();
        q.send(&frame(0x300, 1), &mut c, |_| TrySend::Full);
        q.send(&frame(0x301, 1), &mut c, |_| TrySend::Full);
        q.send(&frame(0x300, 2), &mut c, |_| TrySend::Full);
        assert_eq!((q.pending(), c.tx_dropped), (2, 1), "stale 0x300 replaced");
        let mut sent = Vec::new();
        q.flush(&mut c, |f| {
            sent.push((f.id().raw(), f.data()[0]));
            TrySend::Sent
        });
        assert_eq!(sent, vec![(0x301, 1), (0x300, 2)]);
        assert_eq!(c.tx_frames, 2);
    }

    #[test]
    fn hard_failure_is_dropped_and_reported() {
        let mut q = TxQueue::new(3);
        let mut c = Counters::default();
        q.send(&frame(0x300, 1), &mut c, |_| TrySend::Failed("ENETDOWN".into()));
        assert_eq!((q.pending(), c.tx_dropped), (0, 1));
        assert_eq!(q.take_error().as_deref(), Some("ENETDOWN"));
    }
}
