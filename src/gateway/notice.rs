//! What the gateway has to tell an operator: qualifier changes, the observer stopping and
//! starting, a corner's estimates becoming valid or not, the CAN controller's state, the
//! interface going and coming back. The gateway never logs; it queues a [`Notice`] with the
//! event time and the shell drains the queue after every event and writes the log (so the
//! gateway stays pure, and a test can read exactly what would have been logged).

use std::fmt;
use std::time::Duration;

use crate::codec::dbc::EncodeError;
use crate::gateway::config::Config;
use crate::gateway::event::BusState;
use crate::gateway::qualifier::Qualifier;
use crate::gateway::reason::Reasons;
use crate::gateway::signal_map::Corner;

/// How much an operator should care.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// Detail for debugging (every CAN error frame).
    Debug,
    /// Normal operation (an input or corner back to valid, a reload).
    Info,
    /// Degraded: an input lost, a corner's estimates not valid, the observer stopped.
    Warning,
    /// An output could not be sent, the interface is gone.
    Error,
}

/// One thing worth logging, at event time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct Notice {
    /// The event time (frame or tick) that caused it.
    pub t: Duration,
    /// What happened.
    pub kind: NoticeKind,
}

/// What happened.
#[derive(Debug, Clone, PartialEq)]
pub enum NoticeKind {
    /// Input message `input` (an index into [`Config::inputs`]) changed qualifier.
    Input {
        /// Index into [`Config::inputs`].
        input: usize,
        /// Before.
        from: Qualifier,
        /// After.
        to: Qualifier,
    },
    /// The observer stopped: its vehicle-level inputs are not valid.
    ObserverStopped,
    /// The observer was (re-)initialized from the measurements.
    ObserverStarted,
    /// A corner's estimates became valid, or stopped being valid (with why).
    Corner {
        /// Which corner.
        corner: Corner,
        /// The reasons after the change (valid when empty).
        reasons: Reasons,
    },
    /// Output message `output` (an index into [`Config::outputs`]) could not be encoded.
    EncodeFailed {
        /// Index into [`Config::outputs`].
        output: usize,
        /// Why.
        error: EncodeError,
    },
    /// The CAN controller changed error state.
    Controller {
        /// The error frame's description.
        what: String,
        /// Before.
        from: BusState,
        /// After.
        to: BusState,
    },
    /// A CAN error frame that did not change the controller state.
    ErrorFrame {
        /// The error frame's description.
        what: String,
    },
    /// The interface went down; the source reopens it.
    InterfaceDown {
        /// The OS error.
        reason: String,
    },
    /// The interface is back.
    InterfaceUp,
}

impl Notice {
    /// How much an operator should care.
    pub fn severity(&self) -> Severity {
        match &self.kind {
            NoticeKind::Input { to: Qualifier::Valid, .. } => Severity::Info,
            NoticeKind::Input { .. } => Severity::Warning,
            NoticeKind::ObserverStopped => Severity::Warning,
            NoticeKind::ObserverStarted => Severity::Info,
            NoticeKind::Corner { .. } => Severity::Info,
            NoticeKind::EncodeFailed { .. } => Severity::Error,
            NoticeKind::Controller { .. } => Severity::Warning,
            NoticeKind::ErrorFrame { .. } => Severity::Debug,
            NoticeKind::InterfaceDown { .. } => Severity::Error,
            NoticeKind::InterfaceUp => Severity::Info,
        }
    }

    /// The log text, with the names `cfg` gives the indices.
    pub fn display<'a>(&'a self, cfg: &'a Config) -> impl fmt::Display + 'a {
        Shown { notice: self, cfg }
    }
}

struct Shown<'a> {
    notice: &'a Notice,
    cfg: &'a Config,
}

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cfg = self.cfg;
        let input_name = |i: usize| cfg.inputs.get(i).map_or("?", |m| m.plan.name());
        match &self.notice.kind {
            NoticeKind::Input { input, to: Qualifier::Timeout, .. } => {
                let timeout = cfg.inputs.get(*input).map(|m| m.timeout).unwrap_or_default();
                write!(f, "input {}: Timeout (no frame for {timeout:?})", input_name(*input))
            }
            NoticeKind::Input { input, from, to } => {
                write!(f, "input {}: {from} -> {to}", input_name(*input))
            }
            NoticeKind::ObserverStopped => {
                f.write_str("observer stopped: its vehicle-level inputs are not valid")
            }
            NoticeKind::ObserverStarted => {
                f.write_str("observer (re-)initialized from the measurements")
            }
            NoticeKind::Corner { corner, reasons } if reasons.is_valid() => {
                write!(f, "corner {corner}: estimates valid")
            }
            NoticeKind::Corner { corner, reasons } => {
                write!(f, "corner {corner}: estimates not valid: {reasons}")
            }
            NoticeKind::EncodeFailed { output, error } => {
                let name = cfg.outputs.get(*output).map_or("?", |m| m.plan.name());
                write!(f, "cannot encode {name}: {error}")
            }
            NoticeKind::Controller { what, from, to } => {
                write!(f, "CAN controller: {what} (state {from:?} -> {to:?})")
            }
            NoticeKind::ErrorFrame { what } => write!(f, "CAN error frame: {what}"),
            NoticeKind::InterfaceDown { reason } => write!(
                f,
                "interface {} is down ({reason}); reopening with backoff",
                cfg.bus.interface
            ),
            NoticeKind::InterfaceUp => write!(f, "interface {} is back", cfg.bus.interface),
        }
    }
}
