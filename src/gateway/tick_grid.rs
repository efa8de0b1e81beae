//! Ticks on the frames' own time grid: `Tick(t)` events inserted before the first frame at or
//! after each grid point `t0 + k·period`, and one after the last frame. Replay, `run --sim` and
//! the tests tick this way, so a log gives the same outputs however fast it is read.

use std::time::Duration;

use crate::gateway::event::{Event, TimedFrame};

/// The tick grid of [`Ticked`]: ticks at `t0 + k·period` of the frames' own time (`t0` the
/// first frame's), each before the first frame at or after it, and one after the last frame.
#[derive(Debug, Clone)]
pub struct TickGrid {
    period: Duration,
    /// `None` until the first frame.
    next_tick: Option<Duration>,
    /// The latest frame time (meaningful once `next_tick` is set).
    last_t: Duration,
}

impl TickGrid {
    /// Ticks every `period` (> 0) of frame time.
    pub fn new(period: Duration) -> Self {
        Self {
            period: period.max(Duration::from_micros(1)),
            next_tick: None,
            last_t: Duration::ZERO,
        }
    }

    /// The next tick due before a frame at `t`, if any; call until `None`, then deliver the
    /// frame.
    #[inline]
    pub fn due_before(&mut self, t: Duration) -> Option<Duration> {
        let next_tick = *self.next_tick.get_or_insert(t);
        if t >= next_tick {
            self.next_tick = Some(next_tick + self.period);
            return Some(next_tick);
        }
        if t > self.last_t {
            self.last_t = t;
        }
        None
    }

    /// The latest frame time so far (`None` before the first frame).
    pub fn last_frame(&self) -> Option<Duration> {
        self.next_tick.map(|_| self.last_t)
    }

    /// The tick after the last frame (so the outputs of the final cycle go out).
    pub fn last(&self) -> Option<Duration> {
        self.last_frame().map(|t| t + self.period)
    }
}

/// Inserts `Tick(t)` events on the grid `t0 + k·period` of the frames' own time, before the first
/// frame at or after each grid point, and one final tick after the last frame ([`TickGrid`]).
#[derive(Debug)]
pub struct Ticked<I> {
    frames: I,
    grid: TickGrid,
    held: Option<TimedFrame>,
    done: bool,
}

impl<I: Iterator<Item = TimedFrame>> Ticked<I> {
    /// Ticks every `period` (> 0) of frame time.
    pub fn new(frames: I, period: Duration) -> Self {
        Self { frames, grid: TickGrid::new(period), held: None, done: false }
    }
}

impl<I: Iterator<Item = TimedFrame>> Iterator for Ticked<I> {
    type Item = Event;

    fn next(&mut self) -> Option<Event> {
        if self.done {
            return None;
        }
        let frame = match self.held.take() {
            Some(f) => Some(f),
            None => self.frames.next(),
        };
        let Some(frame) = frame else {
            self.done = true;
            return self.grid.last().map(Event::Tick);
        };
        if let Some(tick) = self.grid.due_before(frame.t) {
            self.held = Some(frame);
            return Some(Event::Tick(tick));
        }
        Some(Event::Frame(frame))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::frame::{CanId, Frame};

    fn tf(ms: u64) -> TimedFrame {
        let frame = Frame::new(CanId::standard(0x110).unwrap(), &[0; 8]).unwrap();
        TimedFrame { t: Duration::from_millis(ms), frame }
    }

    #[test]
    fn ticks_are_inserted_on_the_frame_time_grid() {
        let frames = vec![tf(0), tf(0), tf(1), tf(3)];
        let kinds: Vec<String> = Ticked::new(frames.into_iter(), Duration::from_millis(1))
            .map(|e| match e {
                Event::Tick(t) => format!("T{}", t.as_millis()),
                Event::Frame(f) => format!("F{}", f.t.as_millis()),
                other => format!("{other:?}"),
            })
            .collect();
        assert_eq!(kinds, ["T0", "F0", "F0", "T1", "F1", "T2", "T3", "F3", "T4"]);
    }
}
