//! The receiver side of E2E: CRC check and alive-counter evaluation, with a typed status.

use crate::codec::e2e::profile::{E2eError, E2eSpec};

/// The outcome of checking one received payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum E2eStatus {
    /// CRC valid, counter advanced by exactly one.
    Ok,
    /// CRC valid, first payload seen (no previous counter to compare with).
    Initial,
    /// CRC valid, counter advanced by 2..=max_delta: `lost` payloads were missed.
    OkSomeLost {
        /// Payloads missed since the previous one.
        lost: u8,
    },
    /// CRC valid, same counter as before: the previous payload sent again (AUTOSAR's
    /// `REPEATED`). Not used and not a fault: see [`E2eStatus::is_fault`].
    Repeated,
    /// CRC valid, counter jumped by more than max_delta: the sequence is broken.
    WrongSequence {
        /// Counter difference (modulo the profile's range).
        delta: u16,
    },
    /// CRC mismatch: the payload is corrupt or from another data id.
    WrongCrc,
    /// P11: the data id nibble in the payload is not ours.
    WrongDataId,
    /// P01/P11: counter value 15, which these profiles never send.
    InvalidCounter,
    /// Payload shorter than the profile needs.
    TooShort,
}

impl E2eStatus {
    /// True if the payload may be used (`Ok`, `Initial`, `OkSomeLost`).
    pub const fn is_valid(self) -> bool {
        matches!(self, Self::Ok | Self::Initial | Self::OkSomeLost { .. })
    }

    /// True if the payload counts against the channel (its error state, the input's
    /// qualifier): every status that is neither valid nor `Repeated`. Per AUTOSAR E2E a
    /// repeated counter is a repeated frame, the same data sent again (a gateway forwarding
    /// twice, a retransmission): the receiver discards it, counts it and keeps the state it
    /// had, as the E2E state machine counts `REPEATED` neither as OK nor as an error.
    pub const fn is_fault(self) -> bool {
        !self.is_valid() && !matches!(self, Self::Repeated)
    }
}

/// Per-message receiver state: the last accepted counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct E2eChecker {
    spec: E2eSpec,
    max_delta: u16,
    last: Option<u8>,
}

impl E2eChecker {
    /// A checker that accepts counter jumps of up to `max_delta` (≥ 1; 1 tolerates no loss).
    pub fn new(spec: E2eSpec, max_delta: u16) -> Self {
        Self { spec, max_delta: max_delta.max(1), last: None }
    }

    /// The spec being checked.
    pub const fn spec(&self) -> E2eSpec {
        self.spec
    }

    /// Forget the last counter (e.g. after a timeout); the next valid payload is `Initial`.
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Check one payload. Any payload with a valid CRC resynchronises the counter, so a
    /// `WrongSequence` is reported once, not for every following frame. The same as
    /// [`E2eSpec::verify`] and then [`E2eChecker::accept_counter`].
    pub fn check(&mut self, data: &[u8]) -> E2eStatus {
        match self.spec.verify(data) {
            Ok(counter) => self.accept_counter(counter),
            Err(status) => status,
        }
    }

    /// The stateful half of [`E2eChecker::check`]: the counter of a payload that
    /// [`E2eSpec::verify`] passed, against the previous one (which it replaces).
    pub fn accept_counter(&mut self, counter: u8) -> E2eStatus {
        let modulus = self.spec.profile.counter_modulus();
        let previous = self.last.replace(counter);
        let Some(prev) = previous else {
            return E2eStatus::Initial;
        };
        let (c, p) = (u16::from(counter), u16::from(prev));
        // Counters that `verify` passed are below the modulus: then the difference needs no
        // division (a u16 `%` was a fifth of the replay engine's per-frame dispatch).
        let delta = if c < modulus && p < modulus {
            let d = c + modulus - p;
            if d >= modulus {
                d - modulus
            } else {
                d
            }
        } else {
            (c + modulus - p) % modulus
        };
        match delta {
            0 => E2eStatus::Repeated,
            1 => E2eStatus::Ok,
            // delta ≤ max_delta < modulus ≤ 256, so delta - 1 fits in u8.
            d if d <= self.max_delta => E2eStatus::OkSomeLost { lost: (d - 1) as u8 },
            d => E2eStatus::WrongSequence { delta: d },
        }
    }
}

impl E2eSpec {
    /// The stateless half of [`E2eChecker::check`] (length, CRC, counter range, P11 data id):
    /// the payload's counter, or why the payload fails whatever came before it. A pure
    /// function of the payload, so it can run on another thread than the counter sequence.
    pub fn verify(&self, data: &[u8]) -> Result<u8, E2eStatus> {
        self.verify_with(data, |d| self.compute_crc(d))
    }

    /// [`E2eSpec::verify`] with the CRC the payload should carry computed by `crc` (called
    /// only on payloads long enough for the profile).
    #[inline(always)]
    pub(crate) fn verify_with(
        &self,
        data: &[u8],
        crc: impl FnOnce(&[u8]) -> u16,
    ) -> Result<u8, E2eStatus> {
        let counter = match self.read_counter(data) {
            Ok(c) => c,
            Err(E2eError::TooShort { .. } | E2eError::DataIdTooLarge { .. }) => {
                return Err(E2eStatus::TooShort)
            }
        };
        if self.read_crc(data) != crc(data) {
            return Err(E2eStatus::WrongCrc);
        }
        if u16::from(counter) >= self.profile.counter_modulus() {
            return Err(E2eStatus::InvalidCounter);
        }
        if self.profile == super::Profile::P11
            && u16::from(data[1] >> 4) != (self.data_id >> 8) & 0x0F
        {
            return Err(E2eStatus::WrongDataId);
        }
        Ok(counter)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::e2e::Profile;

    fn frame(spec: &E2eSpec, counter: u16) -> [u8; 8] {
        let mut d = [0u8, 0, 1, 2, 3, 4, 5, 6];
        spec.protect(counter, &mut d).unwrap();
        d
    }

    #[test]
    fn counter_sequence_statuses_for_every_profile() {
        for profile in [Profile::P01, Profile::P02, Profile::P05, Profile::P11] {
            let spec = E2eSpec::new(profile, 0x42).unwrap();
            let m = profile.counter_modulus();
            let mut rx = E2eChecker::new(spec, 3);
            assert_eq!(rx.check(&frame(&spec, m - 1)), E2eStatus::Initial, "{profile:?}");
            assert_eq!(rx.check(&frame(&spec, 0)), E2eStatus::Ok, "wrap {profile:?}");
            assert_eq!(rx.check(&frame(&spec, 0)), E2eStatus::Repeated);
            assert_eq!(rx.check(&frame(&spec, 3)), E2eStatus::OkSomeLost { lost: 2 });
            assert_eq!(rx.check(&frame(&spec, 8)), E2eStatus::WrongSequence { delta: 5 });
            assert_eq!(rx.check(&frame(&spec, 9)), E2eStatus::Ok, "resynchronised");
            let mut bad = frame(&spec, 10);
            bad[5] ^= 0x01;
            assert_eq!(rx.check(&bad), E2eStatus::WrongCrc);
            assert_eq!(rx.check(&frame(&spec, 10)), E2eStatus::Ok, "bad CRC left state alone");
            assert_eq!(rx.check(&[0u8]), E2eStatus::TooShort);
        }
    }

    #[test]
    fn repeated_is_neither_valid_nor_a_fault_and_the_sequence_goes_on_after_it() {
        let spec = E2eSpec::new(Profile::P01, 0x42).unwrap();
        let mut rx = E2eChecker::new(spec, 1);
        assert_eq!(rx.check(&frame(&spec, 4)), E2eStatus::Initial);
        for _ in 0..3 {
            let s = rx.check(&frame(&spec, 4));
            assert_eq!(s, E2eStatus::Repeated);
            assert!(!s.is_valid() && !s.is_fault(), "discarded, not held against the channel");
        }
        // The next sender cycle is one step on, not lost frames (max_delta 1 tolerates none).
        assert_eq!(rx.check(&frame(&spec, 5)), E2eStatus::Ok);
        let faults = [
            E2eStatus::WrongSequence { delta: 5 },
            E2eStatus::WrongCrc,
            E2eStatus::WrongDataId,
            E2eStatus::InvalidCounter,
            E2eStatus::TooShort,
        ];
        assert!(faults.iter().all(|s| s.is_fault() && !s.is_valid()));
        let valid = [E2eStatus::Ok, E2eStatus::Initial, E2eStatus::OkSomeLost { lost: 1 }];
        assert!(valid.iter().all(|s| s.is_valid() && !s.is_fault()));
    }

    #[test]
    fn counter_delta_matches_the_modulo_form_for_every_pair_and_profile() {
        for profile in [Profile::P01, Profile::P02, Profile::P05, Profile::P11] {
            let spec = E2eSpec::new(profile, 0x42).unwrap();
            let m = profile.counter_modulus();
            // Every pair in range, and the out-of-range counters a caller may pass unverified
            // (only those the `%` form itself does not overflow on: c + m >= p).
            for prev in 0..=255u16 {
                for c in 0..=255u16 {
                    if c + m < prev {
                        continue;
                    }
                    let mut rx = E2eChecker::new(spec, 3);
                    rx.accept_counter(prev as u8);
                    let expected = match (c + m - prev) % m {
                        0 => E2eStatus::Repeated,
                        1 => E2eStatus::Ok,
                        d if d <= 3 => E2eStatus::OkSomeLost { lost: (d - 1) as u8 },
                        d => E2eStatus::WrongSequence { delta: d },
                    };
                    assert_eq!(rx.accept_counter(c as u8), expected, "{profile:?} {prev} -> {c}");
                }
            }
        }
    }

    #[test]
    fn wrong_data_id_fails_the_crc() {
        let tx = E2eSpec::new(Profile::P01, 100).unwrap();
        let mut rx = E2eChecker::new(E2eSpec::new(Profile::P01, 101).unwrap(), 1);
        assert_eq!(rx.check(&frame(&tx, 0)), E2eStatus::WrongCrc);
    }

    #[test]
    fn p01_counter_15_is_invalid_and_p11_nibble_is_checked() {
        let spec = E2eSpec::new(Profile::P01, 7).unwrap();
        let mut d = [0u8, 0x0F, 0, 0];
        d[0] = spec.compute_crc(&d) as u8;
        assert_eq!(E2eChecker::new(spec, 1).check(&d), E2eStatus::InvalidCounter);
        let p11 = E2eSpec::new(Profile::P11, 0x207).unwrap();
        let mut d = frame(&p11, 1);
        d[1] = (d[1] & 0x0F) | 0x30;
        d[0] = p11.compute_crc(&d) as u8;
        assert_eq!(E2eChecker::new(p11, 1).check(&d), E2eStatus::WrongDataId);
    }
}
