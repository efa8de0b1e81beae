//! Why an estimate is not valid, as sent in `RoadmuReason_<corner>` and written in the logs.
//!
//! The low byte is the observer's own [`Validity`] bits unchanged (bit 0 not converged, 1 low
//! load, 2 low speed, 3 saturated, 4 input fault, 5 tire lift-off); the high byte adds what
//! only the daemon knows, the input qualifiers: bit 8 an input never seen (Init), bit 9 an
//! input timed out, bit 10 an input invalid (E2E, length, range), bit 11 the observer
//! re-initializing after its inputs came back. 0 means valid. The assignment is part of the bus interface (documented in
//! the DBC comment of the signal) and never changes meaning.

use std::fmt;

use crate::dynamics::observer::Validity;

/// The observer's validity plus the daemon's input qualifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Reasons {
    /// From the estimate.
    pub observer: Validity,
    /// `INPUT_*` / `INITIALIZING` bits (high byte).
    pub inputs: u8,
}

impl Reasons {
    /// An input of the corner was never received (bit 8).
    pub const INPUT_INIT: u8 = 1 << 0;
    /// An input timed out (bit 9).
    pub const INPUT_TIMEOUT: u8 = 1 << 1;
    /// An input is invalid: E2E, length or range (bit 10).
    pub const INPUT_INVALID: u8 = 1 << 2;
    /// The observer is re-initializing after its inputs came back (bit 11).
    pub const INITIALIZING: u8 = 1 << 3;

    const INPUT_NAMES: [(u8, &'static str); 4] = [
        (Self::INPUT_INIT, "input_init"),
        (Self::INPUT_TIMEOUT, "input_timeout"),
        (Self::INPUT_INVALID, "input_invalid"),
        (Self::INITIALIZING, "initializing"),
    ];

    /// The 16-bit value on the bus.
    pub fn bits(self) -> u16 {
        u16::from(self.observer.bits()) | u16::from(self.inputs) << 8
    }

    /// No reason at all: every estimate of the corner is valid.
    pub fn is_valid(self) -> bool {
        self.inputs == 0 && self.observer.is_valid()
    }

    /// ζ̂ and ẑu are valid (the load, speed and friction qualifiers do not concern them).
    pub fn road_valid(self) -> bool {
        self.inputs == 0 && self.observer.road_valid()
    }
}

impl fmt::Display for Reasons {
    /// "valid", or the reason names joined by '|'.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_valid() {
            return f.write_str("valid");
        }
        let names = Self::INPUT_NAMES.iter().filter(|(b, _)| self.inputs & b != 0).map(|(_, n)| *n);
        let mut parts: Vec<String> = names.map(String::from).collect();
        if !self.observer.is_valid() {
            parts.push(self.observer.to_string());
        }
        f.write_str(&parts.join("|"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_and_display() {
        assert_eq!(Reasons::default().to_string(), "valid");
        let r = Reasons { observer: Validity::NOT_CONVERGED, inputs: Reasons::INPUT_TIMEOUT };
        assert_eq!(r.bits(), 0x0201);
        assert_eq!(r.to_string(), "input_timeout|not_converged");
        assert!(!r.is_valid() && !r.road_valid());
        let low_load = Reasons { observer: Validity::LOW_LOAD, inputs: 0 };
        assert!(!low_load.is_valid() && low_load.road_valid());
    }
}
