//! CAN identifiers and frames: validated, fixed size, never heap-allocated.
//!
//! A [`CanId`] is either a standard 11-bit identifier (≤ 0x7FF) or an extended 29-bit one
//! (≤ 0x1FFF_FFFF); constructing one out of range is an error value, never a silent mask.
//! A [`Frame`] holds up to 64 data bytes inline (CAN FD), so frames can be copied, queued and
//! decoded without touching the allocator.

use std::fmt;

/// Largest standard (11-bit) identifier.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// Largest extended (29-bit) identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;
/// Largest payload of a CAN FD frame, in bytes.
pub const MAX_DATA_LEN: usize = 64;
/// Largest payload of a classic CAN frame, in bytes.
pub const MAX_CLASSIC_LEN: usize = 8;

/// Bit 31 of [`CanId`]'s packed form marks an extended identifier (the SocketCAN convention).
const EXTENDED_FLAG: u32 = 1 << 31;

/// A CAN identifier known to be in range for its kind.
///
/// Packed into one `u32`: bits 0..29 are the identifier, bit 31 is set for extended ids. Two
/// ids are equal only if both the number and the kind agree (0x100 standard ≠ 0x100 extended).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CanId(u32);

/// An identifier that does not fit its kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum IdError {
    /// A standard identifier above 0x7FF.
    #[error("standard CAN id 0x{0:X} exceeds 11 bits (max 0x7FF)")]
    StandardTooLarge(u64),
    /// An extended identifier above 0x1FFF_FFFF.
    #[error("extended CAN id 0x{0:X} exceeds 29 bits (max 0x1FFFFFFF)")]
    ExtendedTooLarge(u64),
}

impl CanId {
    /// A standard 11-bit identifier, or an error if `id > 0x7FF`.
    pub fn standard(id: u32) -> Result<Self, IdError> {
        if id > MAX_STANDARD_ID {
            return Err(IdError::StandardTooLarge(u64::from(id)));
        }
        Ok(Self(id))
    }

    /// An extended 29-bit identifier, or an error if `id > 0x1FFF_FFFF`.
    pub fn extended(id: u32) -> Result<Self, IdError> {
        if id > MAX_EXTENDED_ID {
            return Err(IdError::ExtendedTooLarge(u64::from(id)));
        }
        Ok(Self(id | EXTENDED_FLAG))
    }

    /// The identifier number without the kind flag.
    pub const fn raw(self) -> u32 {
        self.0 & !EXTENDED_FLAG
    }

    /// True for a 29-bit extended identifier.
    pub const fn is_extended(self) -> bool {
        self.0 & EXTENDED_FLAG != 0
    }

    /// The packed form: the number, with bit 31 set for extended ids (as SocketCAN and the DBC
    /// `BO_` line write it). Round-trips through [`CanId::from_packed`].
    pub const fn packed(self) -> u32 {
        self.0
    }

    /// Inverse of [`CanId::packed`]: bit 31 selects the kind; bits 29 and 30 must be clear.
    pub fn from_packed(packed: u32) -> Result<Self, IdError> {
        if packed & EXTENDED_FLAG != 0 {
            Self::extended(packed & !EXTENDED_FLAG)
        } else {
            Self::standard(packed)
        }
    }
}

impl fmt::Debug for CanId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CanId({self})")
    }
}

/// candump's spelling: three hex digits for standard ids, eight for extended ones.
impl fmt::Display for CanId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_extended() {
            write!(f, "{:08X}", self.raw())
        } else {
            write!(f, "{:03X}", self.raw())
        }
    }
}

/// Frame kind and CAN FD flags.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameFlags {
    /// A CAN FD frame (up to 64 data bytes).
    pub fd: bool,
    /// CAN FD bit-rate switch.
    pub brs: bool,
    /// CAN FD error state indicator.
    pub esi: bool,
    /// A remote transmission request (classic CAN only; no data, `len` is the requested DLC).
    pub rtr: bool,
    /// An error frame (the id holds the SocketCAN error class bits).
    pub error: bool,
}

/// One CAN or CAN FD frame; the payload lives inline.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    id: CanId,
    len: u8,
    data: [u8; MAX_DATA_LEN],
    /// Kind and FD flags.
    pub flags: FrameFlags,
}

/// A payload that does not fit the frame kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// More bytes than the frame kind carries.
    #[error("{len} data bytes exceed the {max}-byte limit of a {kind} frame")]
    TooLong {
        /// Bytes given.
        len: usize,
        /// Limit of the kind.
        max: usize,
        /// "classic CAN" or "CAN FD".
        kind: &'static str,
    },
    /// A CAN FD length that is not one of the valid DLC sizes (0–8, 12, 16, 20, 24, 32, 48, 64).
    #[error("{0} bytes is not a valid CAN FD length (0-8, 12, 16, 20, 24, 32, 48 or 64)")]
    InvalidFdLength(usize),
}

/// True if `len` is a payload size a CAN FD DLC can express.
pub const fn is_valid_fd_len(len: usize) -> bool {
    matches!(len, 0..=8 | 12 | 16 | 20 | 24 | 32 | 48 | 64)
}

impl FrameError {
    /// `len` bytes in a classic frame (more than 8).
    fn classic_too_long(len: u8) -> Self {
        Self::TooLong { len: usize::from(len), max: MAX_CLASSIC_LEN, kind: "classic CAN" }
    }
}

impl Frame {
    /// A classic data frame with up to 8 bytes.
    pub fn new(id: CanId, payload: &[u8]) -> Result<Self, FrameError> {
        Self::with_flags(id, payload, FrameFlags::default())
    }

    /// A CAN FD data frame; `payload.len()` must be a valid FD size.
    pub fn new_fd(id: CanId, payload: &[u8], brs: bool, esi: bool) -> Result<Self, FrameError> {
        let flags = FrameFlags { fd: true, brs, esi, ..FrameFlags::default() };
        Self::with_flags(id, payload, flags)
    }

    /// A remote transmission request for `len` (≤ 8) bytes.
    pub fn new_rtr(id: CanId, len: u8) -> Result<Self, FrameError> {
        if usize::from(len) > MAX_CLASSIC_LEN {
            return Err(FrameError::classic_too_long(len));
        }
        let flags = FrameFlags { rtr: true, ..FrameFlags::default() };
        Ok(Self { id, len, data: [0; MAX_DATA_LEN], flags })
    }

    /// A classic data frame from its first `len` bytes of `padded` (bytes from `len` on are
    /// ignored): a fixed 8-byte copy, for parsers that already hold the payload in one word.
    #[inline]
    pub fn classic_padded(
        id: CanId,
        padded: [u8; MAX_CLASSIC_LEN],
        len: u8,
    ) -> Result<Self, FrameError> {
        if usize::from(len) > MAX_CLASSIC_LEN {
            return Err(FrameError::classic_too_long(len));
        }
        // Bytes past the length are zero, as in every other constructor.
        let keep = u64::MAX.checked_shr(64 - 8 * u32::from(len)).unwrap_or(0);
        let word = u64::from_le_bytes(padded) & keep;
        let mut data = [0u8; MAX_DATA_LEN];
        data[..MAX_CLASSIC_LEN].copy_from_slice(&word.to_le_bytes());
        Ok(Self { id, len, data, flags: FrameFlags::default() })
    }

    /// A frame with explicit flags; the length limit follows `flags.fd`.
    pub fn with_flags(id: CanId, payload: &[u8], flags: FrameFlags) -> Result<Self, FrameError> {
        let (max, kind) =
            if flags.fd { (MAX_DATA_LEN, "CAN FD") } else { (MAX_CLASSIC_LEN, "classic CAN") };
        if payload.len() > max {
            return Err(FrameError::TooLong { len: payload.len(), max, kind });
        }
        if flags.fd && !is_valid_fd_len(payload.len()) {
            return Err(FrameError::InvalidFdLength(payload.len()));
        }
        let mut data = [0u8; MAX_DATA_LEN];
        data[..payload.len()].copy_from_slice(payload);
        // The length fits in u8: it is at most 64, checked above.
        Ok(Self { id, len: payload.len() as u8, data, flags })
    }

    /// The identifier.
    pub const fn id(&self) -> CanId {
        self.id
    }

    /// Payload length in bytes (for RTR frames: the requested length).
    pub const fn len(&self) -> usize {
        self.len as usize
    }

    /// True if the frame carries no data bytes.
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The payload (empty for RTR frames).
    pub fn data(&self) -> &[u8] {
        if self.flags.rtr {
            &[]
        } else {
            &self.data[..usize::from(self.len)]
        }
    }

    /// The first 8 payload bytes, zero past the length (a classic payload, padded).
    #[inline]
    pub fn padded_classic(&self) -> [u8; MAX_CLASSIC_LEN] {
        let mut w = [0u8; MAX_CLASSIC_LEN];
        w.copy_from_slice(&self.data[..MAX_CLASSIC_LEN]);
        w
    }

    /// Mutable payload, e.g. to apply E2E protection in place.
    pub fn data_mut(&mut self) -> &mut [u8] {
        if self.flags.rtr {
            &mut []
        } else {
            &mut self.data[..usize::from(self.len)]
        }
    }
}

impl fmt::Debug for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Frame({} [{}]", self.id, self.len)?;
        for b in self.data() {
            write!(f, " {b:02X}")?;
        }
        write!(f, " {:?})", self.flags)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_ranges_are_enforced() {
        assert!(CanId::standard(0x7FF).is_ok());
        assert_eq!(CanId::standard(0x800), Err(IdError::StandardTooLarge(0x800)));
        assert!(CanId::extended(0x1FFF_FFFF).is_ok());
        assert_eq!(CanId::extended(0x2000_0000), Err(IdError::ExtendedTooLarge(0x2000_0000)));
    }

    #[test]
    fn standard_and_extended_with_same_number_differ() {
        let s = CanId::standard(0x100).unwrap();
        let e = CanId::extended(0x100).unwrap();
        assert_ne!(s, e);
        assert_eq!(s.raw(), e.raw());
        assert_eq!(CanId::from_packed(e.packed()), Ok(e));
        assert_eq!(CanId::from_packed(s.packed()), Ok(s));
        assert_eq!(s.to_string(), "100");
        assert_eq!(e.to_string(), "00000100");
    }

    #[test]
    fn classic_padded_is_new_on_the_first_len_bytes() {
        let id = CanId::standard(0x123).unwrap();
        let padded = [1, 2, 3, 4, 5, 6, 7, 8];
        for len in 0..=8u8 {
            let want = Frame::new(id, &padded[..usize::from(len)]).unwrap();
            assert_eq!(Frame::classic_padded(id, padded, len), Ok(want), "len {len}");
        }
        assert!(Frame::classic_padded(id, padded, 9).is_err());
    }

    #[test]
    fn frame_lengths_follow_the_kind() {
        let id = CanId::standard(1).unwrap();
        assert!(Frame::new(id, &[0; 8]).is_ok());
        assert!(matches!(Frame::new(id, &[0; 9]), Err(FrameError::TooLong { .. })));
        assert!(Frame::new_fd(id, &[0; 64], true, false).is_ok());
        assert_eq!(Frame::new_fd(id, &[0; 9], false, false), Err(FrameError::InvalidFdLength(9)));
        let rtr = Frame::new_rtr(id, 4).unwrap();
        assert_eq!(rtr.len(), 4);
        assert!(rtr.data().is_empty());
    }

    #[test]
    fn frame_is_copy_and_fixed_size() {
        // The frame must stay a plain value: 64 data bytes, id, len and flags.
        assert!(std::mem::size_of::<Frame>() <= 80);
        let f = Frame::new(CanId::standard(5).unwrap(), &[1, 2, 3]).unwrap();
        let g = f;
        assert_eq!(f.data(), g.data());
    }
}
