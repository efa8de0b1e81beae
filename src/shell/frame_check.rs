//! The stateless half of an input frame's checks: which input message it is, its length, the
//! E2E CRC / counter range / data id ([`E2eSpec::verify`]), and every mapped value decoded,
//! range-checked and converted to SI. A pure function of the frame and the configuration, so
//! replay runs it on its reader thread and hands the engine only the verdicts and values; the
//! daemon runs it inline ([`crate::shell::engine::Engine::on_frame`]). The stateful half (time
//! order, timeouts, the alive-counter sequence, qualifiers, samples) stays in the engine, which
//! applies the verdicts in the order of the checks, so every dropped or rejected frame is
//! counted exactly as if the engine had checked the frame itself.

use crate::codec::e2e::{E2eSpec, E2eStatus};
use crate::codec::frame::{Frame, MAX_STANDARD_ID};
use crate::shell::config::Config;
use crate::shell::signal_map::MappedSignal;

/// Why a frame of a known input fails before its E2E counter sequence is looked at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// RTR, error frame, wrong length, or too short for its E2E profile.
    Length,
    /// E2E CRC mismatch or (P11) another data id.
    Crc,
    /// E2E counter value the profile never sends.
    Counter,
}

/// The verdict on one frame; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Checked {
    /// Index of its input message in `Config::inputs`; `None`: not an input (unknown id).
    pub input: Option<u16>,
    /// A failure before the counter sequence.
    pub fault: Option<Fault>,
    /// The E2E alive counter (messages with E2E, when `fault` is `None`).
    pub counter: Option<u8>,
    /// Every mapped value decoded, in range and finite; then its SI values were appended.
    pub values_ok: bool,
}

#[derive(Debug, Clone)]
struct InputCheck {
    plan: crate::codec::dbc::MessagePlan,
    e2e: Option<E2eSpec>,
    signals: Vec<MappedSignal>,
}

/// Checks frames against a configuration's input messages; see the module docs.
#[derive(Debug, Clone)]
pub struct FrameChecker {
    /// Input index + 1 of every standard (11-bit) ID, 0 for none: one load per frame.
    standard: Vec<u16>,
    /// (packed CAN ID, input index) of the extended IDs, sorted by ID.
    lookup: Vec<(u32, u16)>,
    inputs: Vec<InputCheck>,
    /// Decoded physical values of one message.
    scratch: Vec<f64>,
}

impl FrameChecker {
    /// A checker for `cfg`'s input messages.
    pub fn new(cfg: &Config) -> Self {
        // The configuration holds at most 64 inputs (the engine's sample masks are u64).
        let mut standard = vec![0u16; MAX_STANDARD_ID as usize + 1];
        let mut lookup = Vec::new();
        for (i, m) in cfg.inputs.iter().enumerate() {
            let id = m.plan.id();
            if id.is_extended() {
                lookup.push((id.packed(), i as u16));
            } else {
                standard[id.raw() as usize] = i as u16 + 1;
            }
        }
        lookup.sort_unstable();
        let inputs = cfg
            .inputs
            .iter()
            .map(|m| InputCheck { plan: m.plan.clone(), e2e: m.e2e, signals: m.signals.clone() })
            .collect();
        let width = cfg.inputs.iter().map(|m| m.plan.signal_count()).max().unwrap_or(0);
        Self { standard, lookup, inputs, scratch: vec![0.0; width] }
    }

    /// The input message index of a packed CAN ID.
    #[inline]
    pub fn input_of(&self, packed_id: u32) -> Option<u16> {
        if let Some(&slot) = self.standard.get(packed_id as usize) {
            // A packed standard ID is its number (no kind flag): ≤ 0x7FF.
            return slot.checked_sub(1);
        }
        let pos = self.lookup.binary_search_by_key(&packed_id, |(k, _)| *k).ok()?;
        Some(self.lookup[pos].1)
    }

    /// Check `frame`; when every mapped value is good, append their SI values (in the order
    /// of the input's mapped signals) to `values`.
    pub fn check(&mut self, frame: &Frame, values: &mut Vec<f64>) -> Checked {
        let mut checked = Checked { input: None, fault: None, counter: None, values_ok: false };
        let Some(input) = self.input_of(frame.id().packed()) else { return checked };
        checked.input = Some(input);
        let msg = &self.inputs[usize::from(input)];
        if frame.flags.rtr || frame.flags.error || frame.len() != msg.plan.length() {
            checked.fault = Some(Fault::Length);
            return checked;
        }
        if let Some(spec) = msg.e2e {
            match spec.verify(frame.data()) {
                Ok(c) => checked.counter = Some(c),
                Err(E2eStatus::TooShort) => checked.fault = Some(Fault::Length),
                Err(E2eStatus::WrongCrc | E2eStatus::WrongDataId) => {
                    checked.fault = Some(Fault::Crc)
                }
                Err(_) => checked.fault = Some(Fault::Counter),
            }
            if checked.fault.is_some() {
                return checked;
            }
        }
        if msg.plan.decode(frame.data(), &mut self.scratch).is_err() {
            return checked;
        }
        let start = values.len();
        values.reserve(msg.signals.len());
        for s in &msg.signals {
            match s.convert(self.scratch[s.index]) {
                Some(v) => values.push(v),
                None => {
                    values.truncate(start);
                    return checked;
                }
            }
        }
        checked.values_ok = true;
        checked
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::frame::CanId;

    #[test]
    fn every_input_id_is_found_and_nothing_else() {
        let cfg = Config::builtin().unwrap();
        let checker = FrameChecker::new(&cfg);
        for (i, m) in cfg.inputs.iter().enumerate() {
            let id = m.plan.id();
            assert_eq!(checker.input_of(id.packed()), Some(i as u16), "{id}");
            // The same number of the other kind is another ID.
            let other = if id.is_extended() {
                CanId::standard(id.raw() & 0x7FF).unwrap()
            } else {
                CanId::extended(id.raw()).unwrap()
            };
            if !cfg.inputs.iter().any(|m| m.plan.id() == other) {
                assert_eq!(checker.input_of(other.packed()), None, "{other}");
            }
        }
        assert_eq!(checker.input_of(CanId::standard(0x7FF).unwrap().packed()), None);
        assert_eq!(checker.input_of(CanId::extended(0x1FFF_FFFF).unwrap().packed()), None);
    }
}
