//! The stateless E2E check ([`E2eSpec::verify`]) of payloads of one known length — every frame
//! of a DBC message has the DBC's length — with the CRC computed by superposition instead of
//! byte after byte.
//!
//! Without init value and xorout, a CRC register update is linear over GF(2) in (register,
//! byte), and a zero byte leaves a zero register at zero. So the CRC of a payload `d` of fixed
//! length is
//!
//! ```text
//! crc(d) = crc(0…0) ⊕ ⨁_j D_k(j)[d_j]
//! ```
//!
//! where `crc(0…0)` is the profile's CRC of the all-zero payload (the init value, the data id
//! and the xorout are all in it) and `D_k[b]` is the register after byte `b` and `k − 1` zero
//! bytes from a zero register; `k(j)` counts the CRC'd bytes from `d_j` to the end of the
//! stream (profiles 2 and 5 append the data id after the payload). The table lookups do not
//! wait on each other, where the byte-serial CRC waits on every previous byte.

use crate::codec::e2e::crc::{CCITT_BY_DISTANCE, H2F_BY_DISTANCE, J1850_BY_DISTANCE, MAX_DISTANCE};
use crate::codec::e2e::{E2eSpec, E2eStatus, Profile};
use crate::codec::frame::MAX_DATA_LEN;

/// [`E2eSpec::verify`] for payloads of one length; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FixedLenVerifier {
    spec: E2eSpec,
    len: usize,
    /// The CRC of the all-zero payload of `len` bytes; `None` when the superposition does not
    /// apply (too short for the profile, or CRC'd bytes beyond the distance tables).
    zero_crc: Option<u16>,
}

impl FixedLenVerifier {
    /// A verifier for payloads of `len` bytes protected by `spec`.
    pub fn new(spec: E2eSpec, len: usize) -> Self {
        let (first, trailing) = Self::crc_span(spec.profile);
        let fits = len >= spec.profile.min_len() && len - first + trailing <= MAX_DISTANCE;
        let zero_crc = fits.then(|| spec.compute_crc(&[0u8; MAX_DATA_LEN][..len]));
        Self { spec, len, zero_crc }
    }

    /// The first payload byte under the CRC, and the data id bytes CRC'd after the payload.
    const fn crc_span(profile: Profile) -> (usize, usize) {
        match profile {
            Profile::P01 | Profile::P11 => (1, 0),
            Profile::P02 => (1, 1),
            Profile::P05 => (2, 2),
        }
    }

    /// Exactly [`E2eSpec::verify`]`(data)`, for a payload of any length (other lengths than
    /// the verifier's take the byte-serial CRC).
    #[inline]
    pub fn verify(&self, data: &[u8]) -> Result<u8, E2eStatus> {
        match self.zero_crc {
            Some(zero) if data.len() == self.len => {
                self.spec.verify_with(data, |d| self.superposed_crc(zero, d))
            }
            _ => self.spec.verify(data),
        }
    }

    /// The CRC of `d` (`self.len` bytes) by superposition.
    #[inline(always)]
    fn superposed_crc(&self, zero: u16, d: &[u8]) -> u16 {
        let (first, trailing) = Self::crc_span(self.spec.profile);
        let end = d.len() + trailing;
        let bytes = d.iter().enumerate().skip(first);
        match self.spec.profile {
            Profile::P01 | Profile::P11 => bytes.fold(zero, |acc, (j, &b)| {
                acc ^ u16::from(J1850_BY_DISTANCE[end - j - 1][usize::from(b)])
            }),
            Profile::P02 => bytes.fold(zero, |acc, (j, &b)| {
                acc ^ u16::from(H2F_BY_DISTANCE[end - j - 1][usize::from(b)])
            }),
            Profile::P05 => bytes
                .fold(zero, |acc, (j, &b)| acc ^ CCITT_BY_DISTANCE[end - j - 1][usize::from(b)]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift64*), so the test needs no dependency.
    fn bytes(state: &mut u64, out: &mut [u8]) {
        for b in out {
            *state ^= *state >> 12;
            *state ^= *state << 25;
            *state ^= *state >> 27;
            *b = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 56) as u8;
        }
    }

    #[test]
    fn same_verdict_as_the_byte_serial_check_for_every_profile_and_length() {
        let mut state = 0x9E37_79B9_7F4A_7C15;
        for profile in [Profile::P01, Profile::P02, Profile::P05, Profile::P11] {
            let spec = E2eSpec::new(profile, 0x0A5).unwrap();
            for len in 0..=12 {
                let v = FixedLenVerifier::new(spec, len);
                let mut d = vec![0u8; len];
                for i in 0..400u16 {
                    bytes(&mut state, &mut d);
                    // Half of them protected, so valid CRCs (and their counters) are compared
                    // as well as mismatches.
                    if i % 2 == 0 && len >= profile.min_len() {
                        spec.protect(i / 2, &mut d).unwrap();
                    }
                    assert_eq!(v.verify(&d), spec.verify(&d), "{profile:?} len {len} {d:02X?}");
                    // Another length than the verifier's falls back to the serial CRC.
                    assert_eq!(v.verify(&d[..len / 2]), spec.verify(&d[..len / 2]));
                }
                if len >= profile.min_len() {
                    spec.protect(3, &mut d).unwrap();
                    assert!(v.verify(&d).is_ok(), "{profile:?} len {len}");
                }
            }
        }
    }

    #[test]
    fn superposition_covers_every_classic_length() {
        for profile in [Profile::P01, Profile::P02, Profile::P05, Profile::P11] {
            let spec = E2eSpec::new(profile, 0x42).unwrap();
            for len in profile.min_len()..=8 {
                assert!(FixedLenVerifier::new(spec, len).zero_crc.is_some(), "{profile:?} {len}");
            }
            assert!(FixedLenVerifier::new(spec, 64).zero_crc.is_none());
        }
    }
}
