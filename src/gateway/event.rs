//! The runtime's I/O boundary: a closed set of [`Event`]s, a [`Source`] that produces them and
//! a [`Sink`] that takes output frames (the mini-redis pattern: the loop is generic over both,
//! so the same runtime runs on SocketCAN, on a candump log and on the in-memory bus).
//!
//! Time is carried by the events: a frame's timestamp (kernel receive time on a monotonic basis,
//! the log's time in replay, simulated time in `--sim`) and a tick's time. The runtime never
//! reads a clock of its own.

use std::future::Future;
use std::time::Duration;

use crate::codec::frame::Frame;
use crate::gateway::config::Config;
use crate::gateway::counters::Counters;

/// A received frame and when it was received (on the source's time basis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedFrame {
    /// Receive time.
    pub t: Duration,
    /// The frame.
    pub frame: Frame,
}

/// The CAN controller's error state, as reported by error frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BusState {
    /// Normal operation.
    #[default]
    ErrorActive,
    /// An error counter passed 96.
    ErrorWarning,
    /// An error counter passed 127: the controller no longer sends active error flags.
    ErrorPassive,
    /// Transmit error counter passed 255: the controller left the bus.
    BusOff,
}

impl BusState {
    /// The 2-bit code of the status message's `BusState` signal.
    pub fn code(self) -> u8 {
        match self {
            BusState::ErrorActive => 0,
            BusState::ErrorWarning => 1,
            BusState::ErrorPassive => 2,
            BusState::BusOff => 3,
        }
    }
}

/// Something the bus itself (not a frame on it) reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusEvent {
    /// A CAN error frame was received; the controller's state after it.
    ErrorFrame {
        /// Decoded error description (for the log).
        what: String,
        /// Controller state after the error, when the frame reports one.
        state: Option<BusState>,
        /// The frame says the controller restarted after bus-off.
        restarted: bool,
    },
    /// The interface went down or disappeared (the source keeps trying to reopen it).
    Down {
        /// Why (the OS error).
        reason: String,
    },
    /// The interface is open (again).
    Up,
}

/// Why the runtime stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShutdownReason {
    /// SIGTERM / SIGINT, or a test's injected shutdown.
    Signal,
    /// The source has no more events (end of a log or of a simulation).
    EndOfInput,
}

/// The closed set of events the runtime reacts to.
#[derive(Debug)]
pub enum Event {
    /// An input frame.
    Frame(TimedFrame),
    /// Time advanced to the given instant: check timeouts, send due outputs, feed the watchdog.
    Tick(Duration),
    /// The bus reported something.
    Bus(BusEvent),
    /// SIGHUP: apply the new, already validated configuration, or log why it was refused and
    /// keep the old one.
    Reload(Result<Box<Config>, String>),
    /// Stop.
    Shutdown(ShutdownReason),
}

/// Produces events. `next_event` is cancel-safe: dropping its future loses no event.
pub trait Source {
    /// The next event; `Event::Shutdown(EndOfInput)` once there is nothing more.
    fn next_event(&mut self) -> impl Future<Output = Event>;
}

/// Takes output frames without blocking.
pub trait Sink {
    /// Hand `frame` to the bus. Never blocks: a frame the bus cannot take now is kept for a
    /// bounded number of retries (see [`Sink::flush`]) and then dropped; every outcome is counted
    /// in `counters` (`tx_frames`, `tx_retries`, `tx_dropped`).
    fn send(&mut self, frame: &Frame, counters: &mut Counters);

    /// Retry frames held back by a full queue. Called on every tick.
    fn flush(&mut self, _counters: &mut Counters) {}
}
