//! AUTOSAR E2E profiles 1, 2, 5 and 11: where the CRC and the alive counter live, how the CRC
//! is computed, and `protect` (the sender side).
//!
//! Layouts (offset 0, as `dbc/roadmu.dbc` places the signals):
//!
//! | profile | CRC | counter | counter range | CRC over |
//! |---|---|---|---|---|
//! | P01 (data id mode BOTH) | byte 0 (bits 0..7) | bits 8..11 | 0..=14 | id low, id high, bytes 1.. — CRC8 0x1D, init 0x00, no xorout |
//! | P11 (data id mode NIBBLE) | byte 0 | bits 8..11; bits 12..15 = data id bits 8..11 | 0..=14 | id low, 0x00, bytes 1.. — same CRC as P01 |
//! | P02 | byte 0 | bits 8..11 | 0..=15 | bytes 1.., then the data id — CRC8H2F |
//! | P05 | bytes 0..1, little endian | byte 2 | 0..=255 | bytes 2.., id low, id high — CRC16 CCITT-FALSE |
//!
//! P02's data id list has one entry per counter value; a DBC message gives one `E2EDataID`,
//! so every entry is that id (its low 8 bits must be the whole id).

use crate::codec::e2e::crc::{crc16_ccitt_update, crc8_j1850_update, crc8h2f_update};

/// An AUTOSAR E2E profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Profile {
    /// Profile 1, data id mode BOTH.
    P01,
    /// Profile 2.
    P02,
    /// Profile 5.
    P05,
    /// Profile 11, data id mode NIBBLE.
    P11,
}

impl Profile {
    /// The DBC enum spelling (`"P01"`, …).
    pub const fn name(self) -> &'static str {
        match self {
            Self::P01 => "P01",
            Self::P02 => "P02",
            Self::P05 => "P05",
            Self::P11 => "P11",
        }
    }

    /// Parse the DBC enum spelling; `"None"` is not a profile (returns `None`).
    pub fn from_name(s: &str) -> Option<Self> {
        match s {
            "P01" => Some(Self::P01),
            "P02" => Some(Self::P02),
            "P05" => Some(Self::P05),
            "P11" => Some(Self::P11),
            _ => None,
        }
    }

    /// Number of distinct counter values (the counter counts modulo this).
    pub const fn counter_modulus(self) -> u16 {
        match self {
            Self::P01 | Self::P11 => 15,
            Self::P02 => 16,
            Self::P05 => 256,
        }
    }

    /// Smallest payload, in bytes, that holds the CRC and the counter.
    pub const fn min_len(self) -> usize {
        match self {
            Self::P01 | Self::P11 | Self::P02 => 2,
            Self::P05 => 3,
        }
    }

    /// Largest data id the profile can carry.
    pub const fn max_data_id(self) -> u16 {
        match self {
            Self::P01 | Self::P05 => u16::MAX,
            Self::P11 => 0x0FFF,
            Self::P02 => 0x00FF,
        }
    }
}

/// The E2E protection of one message: profile and data id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct E2eSpec {
    /// The profile.
    pub profile: Profile,
    /// The data id (`E2EDataID`).
    pub data_id: u16,
}

/// A spec or payload that cannot carry the protection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum E2eError {
    /// The data id has more bits than the profile carries.
    #[error("data id {data_id} exceeds the {max} that E2E profile {profile} can carry")]
    DataIdTooLarge {
        /// Profile name.
        profile: &'static str,
        /// Given id.
        data_id: u16,
        /// Largest id.
        max: u16,
    },
    /// The payload is too short for the CRC and counter.
    #[error("{len}-byte payload is shorter than the {min} bytes E2E profile {profile} needs")]
    TooShort {
        /// Profile name.
        profile: &'static str,
        /// Payload length.
        len: usize,
        /// Needed length.
        min: usize,
    },
}

impl E2eSpec {
    /// A spec, validated: the data id must fit the profile.
    pub fn new(profile: Profile, data_id: u16) -> Result<Self, E2eError> {
        if data_id > profile.max_data_id() {
            return Err(E2eError::DataIdTooLarge {
                profile: profile.name(),
                data_id,
                max: profile.max_data_id(),
            });
        }
        Ok(Self { profile, data_id })
    }

    /// Error unless a payload of `len` bytes can carry this protection.
    pub fn check_len(&self, len: usize) -> Result<(), E2eError> {
        let min = self.profile.min_len();
        if len < min {
            return Err(E2eError::TooShort { profile: self.profile.name(), len, min });
        }
        Ok(())
    }

    /// The CRC the payload should carry (computed over everything but the CRC field).
    /// `data` must be at least [`Profile::min_len`] bytes (checked by the callers).
    pub(crate) fn compute_crc(&self, data: &[u8]) -> u16 {
        let [id_lo, id_hi] = self.data_id.to_le_bytes();
        match self.profile {
            Profile::P01 => {
                u16::from(crc8_j1850_update(crc8_j1850_update(0x00, &[id_lo, id_hi]), &data[1..]))
            }
            Profile::P11 => {
                u16::from(crc8_j1850_update(crc8_j1850_update(0x00, &[id_lo, 0x00]), &data[1..]))
            }
            Profile::P02 => {
                u16::from(crc8h2f_update(crc8h2f_update(0xFF, &data[1..]), &[id_lo]) ^ 0xFF)
            }
            Profile::P05 => {
                crc16_ccitt_update(crc16_ccitt_update(0xFFFF, &data[2..]), &[id_lo, id_hi])
            }
        }
    }

    /// The CRC the payload carries.
    pub(crate) fn read_crc(&self, data: &[u8]) -> u16 {
        match self.profile {
            Profile::P05 => u16::from_le_bytes([data[0], data[1]]),
            _ => u16::from(data[0]),
        }
    }

    /// The alive counter the payload carries.
    pub fn read_counter(&self, data: &[u8]) -> Result<u8, E2eError> {
        self.check_len(data.len())?;
        Ok(match self.profile {
            Profile::P05 => data[2],
            _ => data[1] & 0x0F,
        })
    }

    /// The alive counter after `counter`, kept within the profile's range (0 after the last
    /// value; [`crate::codec::e2e::E2eSender`] counts with it). A plain `u16` that wraps at 65 536 would repeat a
    /// value at the wrap for the 15-value profiles 1 and 11 (65 535 and 0 are both 0 mod 15),
    /// which every receiver flags as a stale frame.
    pub const fn next_counter(&self, counter: u16) -> u16 {
        (counter % self.profile.counter_modulus() + 1) % self.profile.counter_modulus()
    }

    /// Write the counter (taken modulo the profile's range) and, for P11, the data id nibble;
    /// then the CRC. The rest of the payload must already hold the encoded signals.
    pub fn protect(&self, counter: u16, data: &mut [u8]) -> Result<(), E2eError> {
        self.check_len(data.len())?;
        // The modulus is at most 256, so the remainder fits in u8.
        let c = (counter % self.profile.counter_modulus()) as u8;
        match self.profile {
            Profile::P01 | Profile::P02 => data[1] = (data[1] & 0xF0) | c,
            Profile::P11 => data[1] = ((self.data_id >> 8) as u8 & 0x0F) << 4 | c,
            Profile::P05 => data[2] = c,
        }
        let crc = self.compute_crc(data);
        match self.profile {
            Profile::P05 => data[..2].copy_from_slice(&crc.to_le_bytes()),
            // The 8-bit profiles' CRC fits in one byte.
            _ => data[0] = crc as u8,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile2_check_vector() {
        // Issue 5: payload 00 51 22 with data id 5 → CRC 173.
        let spec = E2eSpec::new(Profile::P02, 5).unwrap();
        assert_eq!(spec.compute_crc(&[0x00, 0x51, 0x22]), 173);
    }

    #[test]
    fn profile5_check_vector() {
        // Issue 5: payload 00 00 11 22 with data id 321 → CRC 0x2FA9.
        let spec = E2eSpec::new(Profile::P05, 321).unwrap();
        assert_eq!(spec.compute_crc(&[0x00, 0x00, 0x11, 0x22]), 0x2FA9);
    }

    #[test]
    fn profile1_crc_is_plain_crc_over_id_and_data() {
        // P01 BOTH equals the effective CRC (0x1D, init 0, no xorout) over id lo, id hi, data.
        let spec = E2eSpec::new(Profile::P01, 0x0123).unwrap();
        let data = [0u8, 0x05, 0x10, 0x20];
        let expect = crc8_j1850_update(0, &[0x23, 0x01, 0x05, 0x10, 0x20]);
        assert_eq!(spec.compute_crc(&data), u16::from(expect));
    }

    #[test]
    fn protect_writes_counter_nibble_and_crc() {
        let spec = E2eSpec::new(Profile::P11, 0x0110).unwrap();
        let mut d = [0u8, 0, 0xAA, 0xBB, 0, 0, 0, 0];
        spec.protect(16, &mut d).unwrap();
        assert_eq!(d[1], 0x11, "counter 16 mod 15 = 1, data id nibble 1");
        assert_eq!(u16::from(d[0]), spec.compute_crc(&d));
        let p01 = E2eSpec::new(Profile::P01, 272).unwrap();
        let mut d = [0u8, 0xF0, 1, 2];
        p01.protect(14, &mut d).unwrap();
        assert_eq!(d[1], 0xFE, "P01 keeps the high nibble of byte 1");
        let p05 = E2eSpec::new(Profile::P05, 321).unwrap();
        let mut d = [0u8, 0, 0, 0x22];
        p05.protect(0x111, &mut d).unwrap();
        assert_eq!(d[2], 0x11);
        assert_eq!(u16::from_le_bytes([d[0], d[1]]), p05.compute_crc(&d));
    }

    #[test]
    fn invalid_specs_and_short_payloads_are_errors() {
        assert!(matches!(E2eSpec::new(Profile::P02, 256), Err(E2eError::DataIdTooLarge { .. })));
        assert!(matches!(E2eSpec::new(Profile::P11, 0x1000), Err(E2eError::DataIdTooLarge { .. })));
        let spec = E2eSpec::new(Profile::P05, 1).unwrap();
        assert!(matches!(spec.protect(0, &mut [0u8; 2]), Err(E2eError::TooShort { .. })));
    }
}
