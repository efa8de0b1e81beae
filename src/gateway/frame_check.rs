//! The stateless half of an input frame's checks: which input message it is, its length, the
//! E2E CRC / counter range / data id ([`E2eSpec::verify`]), and every mapped value decoded,
//! range-checked and converted to SI. A pure function of the frame and the configuration, so
//! replay runs it on its reader thread and hands the gateway only the verdicts and values; the
//! daemon runs it inline ([`crate::gateway::machine::Gateway::on_frame`]). The stateful half (time
//! order, timeouts, the alive-counter sequence, qualifiers, samples) stays in the gateway, which
//! applies the verdicts in the order of the checks, so every dropped or rejected frame is
//! counted exactly as if the gateway had checked the frame itself.

use crate::codec::dbc::{Conversion, PayloadWord, WordField};
use crate::codec::e2e::{E2eStatus, FixedLenVerifier};
use crate::codec::frame::{Frame, MAX_CLASSIC_LEN, MAX_STANDARD_ID};
use crate::gateway::config::Config;
use crate::gateway::signal_map::{MappedSignal, SiConversion};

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
    /// The E2E check for the message's length ([`FixedLenVerifier`]).
    e2e: Option<FixedLenVerifier>,
    signals: Vec<MappedSignal>,
    /// The mapped signals as fields of the payload word, in `signals` order, when the message
    /// is classic (≤ 8 bytes) and none of them is multiplexed: then every payload of the
    /// message's length holds them all, and decoding them alone is the general path's result.
    words: Option<Vec<WordSignal>>,
}

/// A mapped signal of a classic message, compiled: bits, raw → physical, range and SI.
#[derive(Debug, Clone, Copy)]
struct WordSignal {
    field: WordField,
    conversion: Conversion,
    si: SiConversion,
}

impl InputCheck {
    fn new(m: &crate::gateway::config::InputMessage) -> Self {
        let len = m.plan.length();
        let words = (len <= MAX_CLASSIC_LEN)
            .then(|| {
                m.signals
                    .iter()
                    .map(|s| {
                        let p = &m.plan.signals()[s.index];
                        let field = p.word_field().filter(|_| p.multiplexed_by().is_none())?;
                        Some(WordSignal { field, conversion: p.conversion(), si: s.si() })
                    })
                    .collect::<Option<Vec<_>>>()
            })
            .flatten();
        Self {
            plan: m.plan.clone(),
            e2e: m.e2e.map(|spec| FixedLenVerifier::new(spec, len)),
            signals: m.signals.clone(),
            words,
        }
    }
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
        // The configuration holds at most 64 inputs (the gateway's sample masks are u64).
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
        let inputs = cfg.inputs.iter().map(InputCheck::new).collect();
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
        checked.values_ok = if let Some(words) = &msg.words {
            let w = PayloadWord::new(frame.padded_classic());
            push_all(
                values,
                words
                    .iter()
                    .map(|s| s.si.convert(s.conversion.raw_to_physical(s.field.extract(w)))),
            )
        } else {
            if msg.plan.decode(frame.data(), &mut self.scratch).is_err() {
                return checked;
            }
            let scratch = &self.scratch;
            push_all(values, msg.signals.iter().map(|s| s.convert(scratch[s.index])))
        };
        checked
    }
}

/// Append every converted value to `values`, or none of them if one was rejected (`None`);
/// true when all were appended.
#[inline(always)]
fn push_all(values: &mut Vec<f64>, converted: impl ExactSizeIterator<Item = Option<f64>>) -> bool {
    let start = values.len();
    values.reserve(converted.len());
    for v in converted {
        match v {
            Some(v) => values.push(v),
            None => {
                values.truncate(start);
                return false;
            }
        }
    }
    true
}

#[cfg(all(test, feature = "daemon"))]
mod tests {
    use super::*;
    use crate::codec::frame::CanId;

    #[test]
    fn word_fields_check_what_the_general_decode_checks() {
        let cfg = crate::shell::config::builtin().unwrap();
        let fast = FrameChecker::new(&cfg);
        assert!(fast.inputs.iter().all(|m| m.words.is_some()), "the built-in inputs are classic");
        let mut general = fast.clone();
        for m in &mut general.inputs {
            m.words = None;
        }
        let (mut a, mut b) = (fast, general);
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let (mut va, mut vb) = (Vec::new(), Vec::new());
        let mut decoded = 0;
        for (i, m) in cfg.inputs.iter().enumerate() {
            for k in 0..500u16 {
                let mut data = vec![0u8; m.plan.length()];
                for byte in &mut data {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    *byte = (seed >> 24) as u8;
                }
                // Mostly protected (so the values are decoded), some left with a random CRC.
                if let (Some(spec), true) = (m.e2e, k % 8 != 0) {
                    spec.protect(k, &mut data).unwrap();
                }
                let frame = Frame::new(m.plan.id(), &data).unwrap();
                va.clear();
                vb.clear();
                let (ca, cb) = (a.check(&frame, &mut va), b.check(&frame, &mut vb));
                assert_eq!(ca, cb, "input {i} payload {data:02X?}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&va), bits(&vb), "input {i} payload {data:02X?}");
                decoded += usize::from(ca.values_ok);
            }
        }
        // Most frames reached the values (the protected ones, unless a value was out of range).
        assert!(decoded > cfg.inputs.len() * 300, "{decoded}");
    }

    #[test]
    fn every_input_id_is_found_and_nothing_else() {
        let cfg = crate::shell::config::builtin().unwrap();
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
