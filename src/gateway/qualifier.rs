//! Input qualifiers: is the latest value of an input message usable?
//!
//! Each mapped input message has one [`InputMonitor`]. Its [`Qualifier`] is
//!
//! * `Init` — no frame seen yet since start (or since a reload);
//! * `Valid` — frames arrive in time and pass the E2E check and the range checks;
//! * `Timeout` — no frame for `timeout` (N × the DBC cycle time, default N = 3);
//! * `Invalid` — the latest frame failed the E2E check (CRC, counter), had the wrong length, or
//!   carried a value outside its range.
//!
//! Leaving `Timeout` or `Invalid` takes `recovery_frames` consecutive good frames, so a flapping
//! input does not toggle the observer on and off. Time is an argument (frame timestamps and tick
//! times from the event loop): this type never reads a clock.

use std::fmt;
use std::time::Duration;

/// Why an input frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InvalidReason {
    /// E2E CRC mismatch.
    Crc,
    /// E2E alive counter repeated or jumped too far.
    Counter,
    /// Frame length differs from the DBC's.
    Length,
    /// A decoded value outside its DBC range or not finite.
    OutOfRange,
}

impl fmt::Display for InvalidReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            InvalidReason::Crc => "E2E CRC mismatch",
            InvalidReason::Counter => "E2E counter error",
            InvalidReason::Length => "wrong frame length",
            InvalidReason::OutOfRange => "value out of range",
        })
    }
}

/// The state of one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qualifier {
    /// Never seen.
    Init,
    /// Usable.
    Valid,
    /// No frame within the timeout.
    Timeout,
    /// The latest frame was rejected.
    Invalid(InvalidReason),
}

impl Qualifier {
    /// The 2-bit code used in the status message: 0 Init, 1 Valid, 2 Timeout, 3 Invalid.
    pub fn code(self) -> u8 {
        match self {
            Qualifier::Init => 0,
            Qualifier::Valid => 1,
            Qualifier::Timeout => 2,
            Qualifier::Invalid(_) => 3,
        }
    }

    /// The worse of two qualifiers (Invalid > Timeout > Init > Valid), for aggregating the inputs
    /// of one corner into one status code.
    pub fn worst(self, other: Qualifier) -> Qualifier {
        let rank = |q: Qualifier| match q {
            Qualifier::Valid => 0,
            Qualifier::Init => 1,
            Qualifier::Timeout => 2,
            Qualifier::Invalid(_) => 3,
        };
        if rank(other) > rank(self) {
            other
        } else {
            self
        }
    }
}

impl fmt::Display for Qualifier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Qualifier::Init => f.write_str("Init"),
            Qualifier::Valid => f.write_str("Valid"),
            Qualifier::Timeout => f.write_str("Timeout"),
            Qualifier::Invalid(r) => write!(f, "Invalid ({r})"),
        }
    }
}

/// A qualifier change, reported so the runtime can log it and count it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// State before.
    pub from: Qualifier,
    /// State after.
    pub to: Qualifier,
}

/// Tracks one input message.
#[derive(Debug, Clone)]
pub struct InputMonitor {
    timeout: Duration,
    recovery_frames: u32,
    state: Qualifier,
    last_good: Option<Duration>,
    good_streak: u32,
    /// A timeout was declared since the last good frame (it is declared once per outage, even
    /// when rejected frames make the state Invalid in between).
    expired: bool,
}

impl InputMonitor {
    /// A monitor in `Init` with the given timeout and recovery streak (≥ 1).
    pub fn new(timeout: Duration, recovery_frames: u32) -> Self {
        Self {
            timeout,
            recovery_frames: recovery_frames.max(1),
            state: Qualifier::Init,
            last_good: None,
            good_streak: 0,
            expired: false,
        }
    }

    /// Current state.
    pub fn state(&self) -> Qualifier {
        self.state
    }

    /// The timeout this monitor applies.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    fn set(&mut self, to: Qualifier) -> Option<Transition> {
        let from = self.state;
        self.state = to;
        (from != to).then_some(Transition { from, to })
    }

    /// A frame at `t` passed every check.
    pub fn good_frame(&mut self, t: Duration) -> Option<Transition> {
        self.last_good = Some(t);
        self.expired = false;
        self.good_streak = self.good_streak.saturating_add(1);
        match self.state {
            // The first frame ever is trusted at once: there is nothing to recover from.
            Qualifier::Init | Qualifier::Valid => self.set(Qualifier::Valid),
            Qualifier::Timeout | Qualifier::Invalid(_)
                if self.good_streak >= self.recovery_frames =>
            {
                self.set(Qualifier::Valid)
            }
            _ => None,
        }
    }

    /// [`InputMonitor::good_frame`] when the input is `Valid` (the steady state), which then
    /// changes nothing but the time and the streak: true if it was taken; false (and nothing
    /// done) otherwise, and the caller takes `good_frame`. `Valid` has a last good frame and no
    /// declared outage, so the frame neither gives it a deadline nor makes a transition.
    #[inline(always)]
    pub fn steady_good_frame(&mut self, t: Duration) -> bool {
        if self.state != Qualifier::Valid {
            return false;
        }
        debug_assert!(!self.expired && self.last_good.is_some());
        self.last_good = Some(t);
        self.good_streak = self.good_streak.saturating_add(1);
        true
    }

    /// A frame at `t` was rejected for `reason`.
    pub fn bad_frame(&mut self, _t: Duration, reason: InvalidReason) -> Option<Transition> {
        self.good_streak = 0;
        self.set(Qualifier::Invalid(reason))
    }

    /// The receive time after which [`InputMonitor::check`] would declare a timeout (`check(now)`
    /// times out exactly when `now > deadline`); `None` when it cannot (never seen, or this
    /// outage already declared).
    pub fn deadline(&self) -> Option<Duration> {
        if self.expired {
            return None;
        }
        self.last_good?.checked_add(self.timeout)
    }

    /// True when [`InputMonitor::deadline`] is `None` because of the state (never seen, or this
    /// outage declared), so a good frame gives it one; otherwise a good frame at or after the
    /// last one can only move the deadline later.
    #[inline]
    pub fn lacks_deadline(&self) -> bool {
        self.expired || self.last_good.is_none()
    }

    /// Time advanced to `now` (a tick or any frame): declare a timeout if the last good frame is
    /// older than the timeout, once per outage. An input that never arrived stays `Init` (it is
    /// reported as such).
    pub fn check(&mut self, now: Duration) -> Option<Transition> {
        let last = self.last_good?;
        if self.expired {
            return None;
        }
        if now.saturating_sub(last) > self.timeout {
            self.expired = true;
            self.good_streak = 0;
            return self.set(Qualifier::Timeout);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(x: u64) -> Duration {
        Duration::from_millis(x)
    }

    #[test]
    fn init_valid_timeout_recovery() {
        let mut m = InputMonitor::new(ms(3), 2);
        assert_eq!(m.state(), Qualifier::Init);
        assert_eq!(m.deadline(), None, "never seen: no deadline");
        assert_eq!(m.check(ms(100)), None, "never seen stays Init");
        assert_eq!(m.good_frame(ms(0)).unwrap().to, Qualifier::Valid);
        assert_eq!(m.deadline(), Some(ms(3)));
        assert_eq!(m.check(ms(3)), None, "exactly at the timeout is still valid");
        let tr = m.check(ms(4)).unwrap();
        assert_eq!((tr.from, tr.to), (Qualifier::Valid, Qualifier::Timeout));
        assert_eq!(m.deadline(), None, "this outage is declared");
        assert_eq!(m.check(ms(5)), None, "a timeout is reported once");
        assert_eq!(m.good_frame(ms(10)), None, "one good frame is not enough");
        assert_eq!(m.state(), Qualifier::Timeout);
        assert_eq!(m.good_frame(ms(11)).unwrap().to, Qualifier::Valid);
    }

    #[test]
    fn lacks_deadline_exactly_when_a_good_frame_would_give_one() {
        let mut m = InputMonitor::new(ms(3), 2);
        assert!(m.lacks_deadline(), "never seen");
        m.good_frame(ms(0));
        assert!(!m.lacks_deadline());
        m.bad_frame(ms(1), InvalidReason::Crc);
        assert!(!m.lacks_deadline(), "a rejected frame keeps the deadline");
        assert_eq!(m.deadline(), Some(ms(3)));
        m.check(ms(4));
        assert!(m.lacks_deadline(), "outage declared");
        assert_eq!(m.deadline(), None);
        m.good_frame(ms(10));
        assert!(!m.lacks_deadline());
        assert_eq!(m.deadline(), Some(ms(13)));
    }

    #[test]
    fn bad_frame_invalidates_and_resets_the_streak() {
        let mut m = InputMonitor::new(ms(3), 2);
        m.good_frame(ms(0));
        assert_eq!(
            m.bad_frame(ms(1), InvalidReason::Crc).unwrap().to,
            Qualifier::Invalid(InvalidReason::Crc)
        );
        m.good_frame(ms(2));
        m.bad_frame(ms(3), InvalidReason::Counter);
        m.good_frame(ms(4));
        assert!(matches!(m.state(), Qualifier::Invalid(InvalidReason::Counter)));
        m.good_frame(ms(5));
        assert_eq!(m.state(), Qualifier::Valid);
    }

    #[test]
    fn a_timeout_is_declared_once_per_outage_even_between_rejected_frames() {
        let mut m = InputMonitor::new(ms(3), 2);
        m.good_frame(ms(0));
        m.bad_frame(ms(1), InvalidReason::Crc);
        assert_eq!(m.check(ms(4)).unwrap().to, Qualifier::Timeout);
        m.bad_frame(ms(5), InvalidReason::Crc);
        assert_eq!(m.check(ms(6)), None, "the same outage");
        assert!(matches!(m.state(), Qualifier::Invalid(InvalidReason::Crc)));
        m.good_frame(ms(7));
        m.good_frame(ms(8));
        assert_eq!(m.state(), Qualifier::Valid);
        assert_eq!(m.check(ms(12)).unwrap().to, Qualifier::Timeout, "a new outage");
    }

    #[test]
    fn steady_good_frame_is_good_frame_when_valid_and_declines_otherwise() {
        let mut m = InputMonitor::new(ms(3), 2);
        assert!(!m.steady_good_frame(ms(0)), "Init takes the full path");
        m.good_frame(ms(0));
        let mut full = m.clone();
        assert!(m.steady_good_frame(ms(2)));
        assert_eq!(full.good_frame(ms(2)), None);
        assert_eq!((m.deadline(), m.state()), (full.deadline(), full.state()));
        assert_eq!(m.good_streak, full.good_streak);
        m.bad_frame(ms(3), InvalidReason::Crc);
        assert!(!m.steady_good_frame(ms(4)), "Invalid takes the full path");
        assert_eq!(m.deadline(), Some(ms(5)), "declined: nothing changed");
        m.check(ms(9));
        assert!(!m.steady_good_frame(ms(10)), "Timeout takes the full path");
    }

    #[test]
    fn worst_orders_invalid_timeout_init_valid() {
        let inv = Qualifier::Invalid(InvalidReason::Length);
        assert_eq!(Qualifier::Valid.worst(Qualifier::Init), Qualifier::Init);
        assert_eq!(Qualifier::Timeout.worst(Qualifier::Init), Qualifier::Timeout);
        assert_eq!(Qualifier::Timeout.worst(inv), inv);
        assert_eq!(inv.worst(Qualifier::Valid), inv);
        assert_eq!(
            [Qualifier::Init, Qualifier::Valid, Qualifier::Timeout, inv].map(Qualifier::code),
            [0, 1, 2, 3]
        );
    }
}
