//! Sample times on the sender's clock.
//!
//! Production ECUs sample on the sender's clock: the sender samples every cycle and numbers its
//! messages with an E2E alive counter, while frames reach the receiver late and in bursts (a
//! loaded gateway, a host that deschedules the receiving loop). So the observer's time between
//! two samples is a whole number `n` of nominal steps `h`, and `n` is read off the alive
//! counters, not off receive timestamps.
//!
//! * [`AliveCount`] — one message's counter, extended to an unbounded cycle number: `+d` per
//!   frame, `d = (counter − previous) mod M` while the sequence is unbroken (the E2E check
//!   passed it as in sequence); after a break (rejected frames, a timeout) the multiple of the
//!   counter range `M` is the one nearest the receive-time gap.
//! * [`StepClock`] — the observer time of each sample: `t₀ + g·h` for the sample's sender cycle
//!   `g`, given by the counters when one is known; otherwise from the receive timestamps,
//!   snapped to whole steps when within 25 % of one (messages without counters), and kept as
//!   measured (re-anchored) when not.

use std::time::Duration;

/// Snap a frame-time step to k nominal steps when within this fraction of a step.
const SNAP_FRACTION: f64 = 0.25;

/// One message's alive counter as an unbounded cycle number (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AliveCount {
    /// Cycle number of the last accepted frame (arbitrary origin).
    pub cycle: u64,
    counter: u8,
    t: Duration,
    unbroken: bool,
}

impl AliveCount {
    /// The first accepted frame of a sequence.
    pub fn start(counter: u8, t: Duration) -> Self {
        Self { cycle: 0, counter, t, unbroken: true }
    }

    /// Frames were rejected or timed out since the last accepted one: the next counter step is
    /// not trusted alone.
    pub fn break_sequence(&mut self) {
        self.unbroken = false;
    }

    /// The next accepted frame, with `counter` (of a range of `modulus` values) at receive time
    /// `t`; `cycle_s` is the message's nominal cycle.
    #[inline(always)]
    pub fn advance(&mut self, counter: u8, modulus: u16, t: Duration, cycle_s: f64) {
        let m = u64::from(modulus.max(1));
        let (c, p) = (u64::from(counter), u64::from(self.counter));
        // Counters in range (E2E rejects the others) need no division (two were 3 % of a
        // replay's engine thread).
        let d0 = if c < m && p < m {
            if c >= p {
                c - p
            } else {
                c + m - p
            }
        } else {
            (c + m - p % m) % m
        };
        let d = if self.unbroken && d0 > 0 { d0 } else { self.bridged(d0, m, t, cycle_s) };
        self.cycle += d;
        self.counter = counter;
        self.t = t;
        self.unbroken = true;
    }

    /// The cycles since the last frame after a break (or a repeated counter): the nearest
    /// d ≡ d0 (mod m), d ≥ 1, to the receive-time gap. Rare, so kept out of line.
    #[cold]
    #[inline(never)]
    fn bridged(&self, d0: u64, m: u64, t: Duration, cycle_s: f64) -> u64 {
        let gap = t.saturating_sub(self.t).as_secs_f64() / cycle_s.max(f64::MIN_POSITIVE);
        let n = ((gap - d0 as f64) / m as f64).round().max(0.0) as u64;
        let d = d0 + n * m;
        if d == 0 {
            m
        } else {
            d
        }
    }
}

/// Maps samples to observer times on the nominal grid (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct StepClock {
    nominal_s: f64,
    /// Last raw sample time.
    last_raw: Option<Duration>,
    /// Observer time of the anchor, and whole steps since it.
    anchor_s: f64,
    steps: u64,
    /// Sender cycle of the last sample: never decreases, also across resets and re-anchoring.
    cycle: u64,
}

impl StepClock {
    /// A clock for nominal step `nominal_s`.
    pub fn new(nominal_s: f64) -> Self {
        Self { nominal_s, last_raw: None, anchor_s: 0.0, steps: 0, cycle: 0 }
    }

    /// Start over (observer re-initialized): the next sample is a new anchor.
    pub fn reset(&mut self) {
        self.last_raw = None;
    }

    /// Sender cycle of the last sample.
    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// Observer time of the sample received at `raw` whose sender cycle is `counted`, if the
    /// alive counters tell (it is used only when after the previous sample's).
    pub fn observer_time(&mut self, raw: Duration, counted: Option<u64>) -> f64 {
        let counted = counted.filter(|&g| g > self.cycle);
        let t = match self.last_raw {
            None => {
                self.anchor_s = raw.as_secs_f64();
                self.steps = 0;
                self.cycle = counted.unwrap_or(self.cycle + 1);
                self.anchor_s
            }
            Some(prev) => {
                let dt = raw.as_secs_f64() - prev.as_secs_f64();
                let k = (dt / self.nominal_s).round();
                if let Some(g) = counted {
                    self.steps += g - self.cycle;
                    self.cycle = g;
                    self.anchor_s + self.steps as f64 * self.nominal_s
                } else if k >= 1.0
                    && (dt - k * self.nominal_s).abs() <= SNAP_FRACTION * self.nominal_s
                {
                    // k is a small positive whole number here (dt is finite).
                    self.steps += k as u64;
                    self.cycle += k as u64;
                    self.anchor_s + self.steps as f64 * self.nominal_s
                } else {
                    let now = self.anchor_s + self.steps as f64 * self.nominal_s;
                    self.anchor_s = now + dt;
                    self.steps = 0;
                    self.cycle += k.max(1.0) as u64;
                    self.anchor_s
                }
            }
        };
        self.last_raw = Some(raw);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn us(x: u64) -> Duration {
        Duration::from_micros(x)
    }

    #[test]
    fn step_clock_snaps_jitter_and_keeps_gaps() {
        let mut c = StepClock::new(1e-3);
        assert_eq!(c.observer_time(us(10_000), None), 0.010);
        // 1.2 ms and 0.8 ms are within 25 % of one step: snapped.
        assert_eq!(c.observer_time(us(11_200), None), 0.010 + 1e-3);
        assert_eq!(c.observer_time(us(12_000), None), 0.010 + 2e-3);
        // A lost frame: 2 ms, snapped to two steps.
        assert_eq!(c.observer_time(us(14_050), None), 0.010 + 4e-3);
        // 1.5 ms is not near a whole number of steps: kept as measured, re-anchored.
        let t = c.observer_time(us(15_550), None);
        // Sum of a few decimal fractions: round-off only.
        assert!((t - (0.014 + 1.5e-3)).abs() < 1e-12, "{t}");
        assert!((c.observer_time(us(16_550), None) - (0.0155 + 1e-3)).abs() < 1e-12);
    }

    #[test]
    fn counted_cycles_override_bursty_receive_times() {
        let mut c = StepClock::new(1e-3);
        assert_eq!(c.observer_time(us(10_000), Some(5)), 0.010);
        // A burst: three samples received within 30 µs, 20 ms late; the counters say 1, 1, 2.
        assert_eq!(c.observer_time(us(30_000), Some(6)), 0.010 + 1e-3);
        assert_eq!(c.observer_time(us(30_010), Some(7)), 0.010 + 2e-3);
        assert_eq!(c.observer_time(us(30_030), Some(9)), 0.010 + 4e-3);
        assert_eq!(c.cycle(), 9);
        // A counted cycle not after the last one is not believed: timestamps decide.
        let t = c.observer_time(us(31_030), Some(9));
        assert_eq!(c.cycle(), 10);
        assert_eq!(t, 0.010 + 5e-3);
    }

    #[test]
    fn alive_count_extends_the_counter_and_bridges_breaks_by_time() {
        let ms = Duration::from_millis;
        let mut a = AliveCount::start(13, ms(0));
        a.advance(14, 15, ms(1), 1e-3);
        a.advance(0, 15, ms(2), 1e-3);
        // One frame lost (E2E tolerates it): counter +2.
        a.advance(2, 15, ms(4), 1e-3);
        assert_eq!(a.cycle, 4);
        // A burst does not fool an unbroken sequence: +1 although 40 ms passed.
        a.advance(3, 15, ms(44), 1e-3);
        assert_eq!(a.cycle, 5);
        // Broken (rejected frames): 33 ms later the counter says +3 (mod 15): 33 = 3 + 2·15.
        a.break_sequence();
        a.advance(6, 15, ms(77), 1e-3);
        assert_eq!(a.cycle, 38);
        // Broken, same counter value: a whole counter range later, at least.
        a.break_sequence();
        a.advance(6, 15, ms(78), 1e-3);
        assert_eq!(a.cycle, 53);
    }
}
