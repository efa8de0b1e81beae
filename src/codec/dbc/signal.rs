//! One signal: its DBC metadata and its compiled bit layout (raw extract / insert).
//!
//! Bit numbering. Intel (`@1`, little endian): the DBC start bit is the least significant bit;
//! bit `b` is bit `b % 8` of byte `b / 8`, and the signal grows towards higher bytes. Motorola
//! (`@0`, big endian): the DBC start bit is the most significant bit in "sawtooth" numbering
//! (bit 7 of byte 0 is 7, bit 0 of byte 0 is 0, bit 7 of byte 1 is 15, …); the signal grows
//! towards lower bit numbers within a byte and then into the next byte. Converted once at load
//! to a sequential big-endian position `8·(start/8) + 7 − start%8`.
//!
//! The hot path works on a zero-padded 80-byte copy of the payload, so a signal whose first
//! byte is `k` can always be read as one unaligned 8- or 16-byte window starting at `k` — no
//! per-bit loops, no bounds checks that depend on the payload.

use std::sync::Arc;

use crate::codec::dbc::error::EncodeError;
use crate::codec::dbc::mux::MuxCondition;

/// Size of the zero-padded work buffer: 64 payload bytes + a 16-byte window from byte 63.
pub(crate) const WORK_LEN: usize = 80;

/// Byte order of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// Little endian, DBC `@1`.
    Intel,
    /// Big endian, DBC `@0`.
    Motorola,
}

/// How the raw bits are interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueType {
    /// Unsigned integer.
    Unsigned,
    /// Two's complement signed integer.
    Signed,
    /// IEEE 754 binary32 (`SIG_VALTYPE_ … : 1`; the signal is 32 bits).
    Float32,
    /// IEEE 754 binary64 (`SIG_VALTYPE_ … : 2`; the signal is 64 bits).
    Float64,
}

/// Where the bits are, compiled for one unaligned window read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Layout {
    /// Intel, fits a 64-bit window: `(le64(buf[byte..]) >> shift) & mask`.
    IntelNarrow { byte: u8, shift: u8 },
    /// Intel, needs a 128-bit window.
    IntelWide { byte: u8, shift: u8 },
    /// Motorola, fits a 64-bit window: `(be64(buf[byte..]) >> shift) & mask`.
    MotorolaNarrow { byte: u8, shift: u8 },
    /// Motorola, needs a 128-bit window.
    MotorolaWide { byte: u8, shift: u8 },
}

/// A bit field that does not fit a 64-byte payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct OutsidePayload {
    /// Bytes the field would need.
    pub bytes_needed: usize,
}

impl Layout {
    /// Compile a DBC start bit, size (1..=64) and byte order. Returns the layout and the number
    /// of payload bytes the signal needs.
    pub(crate) fn compile(
        start_bit: u64,
        size: u8,
        order: ByteOrder,
    ) -> Result<(Self, usize), OutsidePayload> {
        let size_u = u64::from(size);
        match order {
            ByteOrder::Intel => {
                let last = start_bit + size_u - 1;
                let bytes_needed = (last / 8 + 1) as usize;
                if bytes_needed > 64 {
                    return Err(OutsidePayload { bytes_needed });
                }
                let byte = (start_bit / 8) as u8;
                let shift = (start_bit % 8) as u8;
                let layout = if u64::from(shift) + size_u <= 64 {
                    Self::IntelNarrow { byte, shift }
                } else {
                    Self::IntelWide { byte, shift }
                };
                Ok((layout, bytes_needed))
            }
            ByteOrder::Motorola => {
                let msb = 8 * (start_bit / 8) + 7 - start_bit % 8;
                let last = msb + size_u - 1;
                let bytes_needed = (last / 8 + 1) as usize;
                if bytes_needed > 64 {
                    return Err(OutsidePayload { bytes_needed });
                }
                let byte = (msb / 8) as u8;
                let k = msb % 8;
                let layout = if k + size_u <= 64 {
                    Self::MotorolaNarrow { byte, shift: (64 - k - size_u) as u8 }
                } else {
                    Self::MotorolaWide { byte, shift: (128 - k - size_u) as u8 }
                };
                Ok((layout, bytes_needed))
            }
        }
    }
}

#[inline(always)]
fn le64(buf: &[u8; WORK_LEN], at: u8) -> u64 {
    let i = usize::from(at);
    // `at` ≤ 63 by construction and WORK_LEN = 80, so both windows are in bounds; the array
    // conversion cannot fail and the bounds check folds away.
    u64::from_le_bytes(buf[i..i + 8].try_into().unwrap_or([0; 8]))
}
#[inline(always)]
fn be64(buf: &[u8; WORK_LEN], at: u8) -> u64 {
    let i = usize::from(at);
    u64::from_be_bytes(buf[i..i + 8].try_into().unwrap_or([0; 8]))
}
#[inline(always)]
fn le128(buf: &[u8; WORK_LEN], at: u8) -> u128 {
    let i = usize::from(at);
    u128::from_le_bytes(buf[i..i + 16].try_into().unwrap_or([0; 16]))
}
#[inline(always)]
fn be128(buf: &[u8; WORK_LEN], at: u8) -> u128 {
    let i = usize::from(at);
    u128::from_be_bytes(buf[i..i + 16].try_into().unwrap_or([0; 16]))
}

/// 2^n, exactly `2f64.powi(n)` (a power of two is exact), built from its exponent bits: per
/// encoded signal, `powi` was a third of `physical_to_raw`.
#[inline(always)]
fn pow2(n: i32) -> f64 {
    if (-1022..=1023).contains(&n) {
        f64::from_bits(((n + 1023) as u64) << 52)
    } else {
        2f64.powi(n)
    }
}

/// The low `size` bits of `raw` as a two's complement number.
#[inline(always)]
fn sign_extend(raw: u64, size: u8) -> i64 {
    let s = 64 - u32::from(size);
    ((raw << s) as i64) >> s
}

/// The raw → physical conversion of one signal ([`SignalPlan::conversion`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conversion {
    value_type: ValueType,
    size: u8,
    factor: f64,
    offset: f64,
}

impl Conversion {
    /// Physical value of raw bits: `raw · factor + offset` (raw being the integer, or the IEEE
    /// float the bits spell), the formula cantools uses.
    #[inline(always)]
    pub fn raw_to_physical(self, raw: u64) -> f64 {
        let r = match self.value_type {
            ValueType::Unsigned => raw as f64,
            ValueType::Signed => sign_extend(raw, self.size) as f64,
            ValueType::Float32 => f64::from(f32::from_bits(raw as u32)),
            ValueType::Float64 => f64::from_bits(raw),
        };
        r * self.factor + self.offset
    }
}

/// One signal of a compiled message: metadata plus the hot-path layout.
#[derive(Debug, Clone)]
pub struct SignalPlan {
    pub(crate) name: Arc<str>,
    /// `SystemSignalLongSymbol`, when the DBC gives one.
    pub(crate) long_name: Option<Arc<str>>,
    pub(crate) unit: String,
    pub(crate) start_bit: u16,
    pub(crate) size: u8,
    pub(crate) byte_order: ByteOrder,
    pub(crate) value_type: ValueType,
    pub(crate) factor: f64,
    pub(crate) offset: f64,
    pub(crate) min: f64,
    pub(crate) max: f64,
    /// Value table, sorted by raw value.
    pub(crate) choices: Vec<(i64, String)>,
    pub(crate) comment: Option<String>,
    pub(crate) line: Option<usize>,
    pub(crate) is_multiplexor: bool,
    pub(crate) mux: Option<MuxCondition>,
    // Compiled:
    pub(crate) layout: Layout,
    pub(crate) mask: u64,
    pub(crate) bytes_needed: u8,
}

impl SignalPlan {
    /// Signal name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The full name: `SystemSignalLongSymbol` (Vector CANdb++ keeps names longer than 32
    /// characters there and truncates the `SG_` name), else the name.
    pub fn long_name(&self) -> &str {
        self.long_name.as_deref().unwrap_or(&self.name)
    }
    /// Unit string (may be empty).
    pub fn unit(&self) -> &str {
        &self.unit
    }
    /// DBC start bit (Intel: LSB; Motorola: MSB in sawtooth numbering).
    pub fn start_bit(&self) -> u16 {
        self.start_bit
    }
    /// Width in bits, 1..=64.
    pub fn size(&self) -> u8 {
        self.size
    }
    /// Byte order.
    pub fn byte_order(&self) -> ByteOrder {
        self.byte_order
    }
    /// Raw interpretation.
    pub fn value_type(&self) -> ValueType {
        self.value_type
    }
    /// True for two's complement signals.
    pub fn is_signed(&self) -> bool {
        self.value_type == ValueType::Signed
    }
    /// True for IEEE float signals.
    pub fn is_float(&self) -> bool {
        matches!(self.value_type, ValueType::Float32 | ValueType::Float64)
    }
    /// Scale: physical = raw · factor + offset.
    pub fn factor(&self) -> f64 {
        self.factor
    }
    /// Offset: physical = raw · factor + offset.
    pub fn offset(&self) -> f64 {
        self.offset
    }
    /// DBC minimum (physical).
    pub fn min(&self) -> f64 {
        self.min
    }
    /// DBC maximum (physical).
    pub fn max(&self) -> f64 {
        self.max
    }
    /// True if the DBC gives a usable range: `[0|0]` means "none", as DBC editors write it,
    /// and an inverted range (`min > max`) is ignored too.
    pub fn has_range(&self) -> bool {
        !(self.min == 0.0 && self.max == 0.0) && self.min <= self.max
    }
    /// Value table (`VAL_`), sorted by raw value.
    pub fn choices(&self) -> &[(i64, String)] {
        &self.choices
    }
    /// The value-table name of a raw value, if any.
    pub fn choice(&self, raw: i64) -> Option<&str> {
        self.choices
            .binary_search_by_key(&raw, |(k, _)| *k)
            .ok()
            .map(|i| self.choices[i].1.as_str())
    }
    /// The raw value of a value-table name, if any.
    pub fn choice_raw(&self, name: &str) -> Option<i64> {
        self.choices.iter().find(|(_, n)| n == name).map(|(k, _)| *k)
    }
    /// Comment (`CM_ SG_`), if any.
    pub fn comment(&self) -> Option<&str> {
        self.comment.as_deref()
    }
    /// 1-based DBC line of the `SG_` definition, if located.
    pub fn line(&self) -> Option<usize> {
        self.line
    }
    /// True if other signals' presence depends on this one's value.
    pub fn is_multiplexor(&self) -> bool {
        self.is_multiplexor
    }
    /// The condition under which this signal is present (None: always, given enough bytes).
    pub fn multiplexed_by(&self) -> Option<&MuxCondition> {
        self.mux.as_ref()
    }
    /// True for integer signals with factor 1 and offset 0: physical value = raw integer, which
    /// a double holds exactly only up to 2^53 — print and parse such values as integers.
    pub fn is_identity_integer(&self) -> bool {
        matches!(self.value_type, ValueType::Unsigned | ValueType::Signed)
            && self.factor == 1.0
            && self.offset == 0.0
    }

    /// Raw bits for an exact integer value of an identity integer signal (see
    /// [`SignalPlan::is_identity_integer`]); an error if it does not fit the bits.
    pub fn integer_to_raw(&self, value: i128) -> Result<u64, EncodeError> {
        let bits = u32::from(self.size);
        let (lo, hi) = match self.value_type {
            ValueType::Signed => (-(1i128 << (bits - 1)), (1i128 << (bits - 1)) - 1),
            _ => (0, (1i128 << bits) - 1),
        };
        if value < lo || value > hi {
            return Err(EncodeError::NotRepresentable {
                signal: self.name.clone(),
                value: value as f64,
                raw: value as f64,
                bits: self.size,
                signed: self.is_signed(),
                raw_min: lo as f64,
                raw_max: hi as f64,
            });
        }
        Ok(value as u64 & self.mask)
    }

    /// Payload bytes needed for this signal to be present.
    pub fn bytes_needed(&self) -> usize {
        usize::from(self.bytes_needed)
    }

    /// The raw bits (zero-extended) from a zero-padded work buffer.
    #[inline(always)]
    pub(crate) fn extract(&self, buf: &[u8; WORK_LEN]) -> u64 {
        let v = match self.layout {
            Layout::IntelNarrow { byte, shift } => le64(buf, byte) >> shift,
            Layout::IntelWide { byte, shift } => (le128(buf, byte) >> shift) as u64,
            Layout::MotorolaNarrow { byte, shift } => be64(buf, byte) >> shift,
            Layout::MotorolaWide { byte, shift } => (be128(buf, byte) >> shift) as u64,
        };
        v & self.mask
    }

    /// Write raw bits (already masked to the width) into the work buffer, other bits kept.
    #[inline]
    pub(crate) fn insert(&self, buf: &mut [u8; WORK_LEN], raw: u64) {
        let raw = raw & self.mask;
        match self.layout {
            Layout::IntelNarrow { byte, shift } | Layout::IntelWide { byte, shift } => {
                let i = usize::from(byte);
                let w = le128(buf, byte);
                let m = u128::from(self.mask) << shift;
                let w = (w & !m) | (u128::from(raw) << shift);
                buf[i..i + 16].copy_from_slice(&w.to_le_bytes());
            }
            Layout::MotorolaNarrow { byte, shift } | Layout::MotorolaWide { byte, shift } => {
                let i = usize::from(byte);
                let shift = match self.layout {
                    Layout::MotorolaNarrow { .. } => u32::from(shift) + 64,
                    _ => u32::from(shift),
                };
                let w = be128(buf, byte);
                let m = u128::from(self.mask) << shift;
                let w = (w & !m) | (u128::from(raw) << shift);
                buf[i..i + 16].copy_from_slice(&w.to_be_bytes());
            }
        }
    }

    /// Raw bits as a signed integer (sign-extended for signed signals; as is otherwise).
    #[inline(always)]
    pub fn raw_as_i64(&self, raw: u64) -> i64 {
        match self.value_type {
            ValueType::Signed => sign_extend(raw, self.size),
            _ => raw as i64,
        }
    }

    /// Physical value of raw bits: `raw · factor + offset` (raw being the integer, or the IEEE
    /// float the bits spell), the formula cantools uses.
    #[inline(always)]
    pub fn raw_to_physical(&self, raw: u64) -> f64 {
        self.conversion().raw_to_physical(raw)
    }

    /// The raw → physical conversion alone, a small copy for tight loops.
    #[inline(always)]
    pub fn conversion(&self) -> Conversion {
        Conversion {
            value_type: self.value_type,
            size: self.size,
            factor: self.factor,
            offset: self.offset,
        }
    }

    /// Smallest and largest raw integer the bits can hold.
    pub fn raw_limits(&self) -> (f64, f64) {
        let bits = i32::from(self.size);
        match self.value_type {
            ValueType::Signed => (-pow2(bits - 1), pow2(bits - 1) - 1.0),
            _ => (0.0, pow2(bits) - 1.0),
        }
    }

    /// Physical value to raw bits: `(value − offset) / factor`, rounded to nearest (ties to
    /// even, as cantools); an error rather than a wrap if it does not fit. With
    /// `check_range`, values outside the DBC `[min|max]` (by more than 1e-6 of a raw step,
    /// cantools' tolerance) are errors too.
    pub fn physical_to_raw(&self, value: f64, check_range: bool) -> Result<u64, EncodeError> {
        if check_range && self.has_range() {
            let tol = self.factor.abs() * 1e-6;
            if !(value >= self.min - tol && value <= self.max + tol) {
                return Err(EncodeError::OutOfRange {
                    signal: self.name.clone(),
                    value,
                    min: self.min,
                    max: self.max,
                });
            }
        }
        let scaled = if self.factor == 1.0 && self.offset == 0.0 {
            value
        } else {
            (value - self.offset) / self.factor
        };
        match self.value_type {
            ValueType::Float32 => return Ok(u64::from((scaled as f32).to_bits())),
            ValueType::Float64 => return Ok(scaled.to_bits()),
            ValueType::Unsigned | ValueType::Signed => {}
        }
        if !scaled.is_finite() {
            return Err(EncodeError::NotFinite { signal: self.name.clone(), value });
        }
        let raw = scaled.round_ties_even();
        let (lo, hi) = self.raw_limits();
        // hi + 1 is an exact power of two; comparing against it avoids the rounding of hi itself
        // for 64-bit signals (2^64 − 1 is not a double).
        if raw < lo || raw >= hi + 1.0 {
            return Err(EncodeError::NotRepresentable {
                signal: self.name.clone(),
                value,
                raw,
                bits: self.size,
                signed: self.is_signed(),
                raw_min: lo,
                raw_max: hi,
            });
        }
        Ok(if raw < 0.0 { (raw as i64) as u64 & self.mask } else { raw as u64 })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A bare signal for layout tests.
    pub(crate) fn sig(start: u64, size: u8, order: ByteOrder, vt: ValueType) -> SignalPlan {
        let (layout, bytes_needed) = Layout::compile(start, size, order).unwrap();
        SignalPlan {
            name: Arc::from("s"),
            long_name: None,
            unit: String::new(),
            start_bit: start as u16,
            size,
            byte_order: order,
            value_type: vt,
            factor: 1.0,
            offset: 0.0,
            min: 0.0,
            max: 0.0,
            choices: Vec::new(),
            comment: None,
            line: None,
            is_multiplexor: false,
            mux: None,
            layout,
            mask: if size == 64 { u64::MAX } else { (1u64 << size) - 1 },
            bytes_needed: bytes_needed as u8,
        }
    }

    #[test]
    fn pow2_is_powi_bit_for_bit() {
        for n in -1100..=1100 {
            assert_eq!(pow2(n).to_bits(), 2f64.powi(n).to_bits(), "2^{n}");
        }
    }

    fn buf(data: &[u8]) -> [u8; WORK_LEN] {
        let mut b = [0u8; WORK_LEN];
        b[..data.len()].copy_from_slice(data);
        b
    }

    /// Bit-by-bit reference extraction following the DBC definition directly.
    fn reference(data: &[u8; WORK_LEN], start: u64, size: u8, order: ByteOrder) -> u64 {
        let mut v = 0u64;
        match order {
            ByteOrder::Intel => {
                for i in 0..u64::from(size) {
                    let b = start + i;
                    let bit = (data[(b / 8) as usize] >> (b % 8)) & 1;
                    v |= u64::from(bit) << i;
                }
            }
            ByteOrder::Motorola => {
                // Walk the sawtooth from the MSB: bit index decreases within a byte, then jumps
                // to bit 7 of the next byte.
                let mut b = start;
                for _ in 0..size {
                    let bit = (data[(b / 8) as usize] >> (b % 8)) & 1;
                    v = (v << 1) | u64::from(bit);
                    b = if b.is_multiple_of(8) { b + 15 } else { b - 1 };
                }
            }
        }
        v
    }

    fn lcg(state: &mut u64) -> u64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *state >> 11
    }

    #[test]
    fn intel_and_motorola_match_the_bitwise_definition_for_all_widths() {
        let mut s = 1u64;
        for size in 1..=64u8 {
            for order in [ByteOrder::Intel, ByteOrder::Motorola] {
                for _ in 0..40 {
                    // Random start bit that keeps the field inside 64 bytes.
                    let start = loop {
                        let st = lcg(&mut s) % 512;
                        if Layout::compile(st, size, order).is_ok() {
                            break st;
                        }
                    };
                    let mut data = [0u8; 64];
                    data.iter_mut().for_each(|b| *b = lcg(&mut s) as u8);
                    let b = buf(&data);
                    let p = sig(start, size, order, ValueType::Unsigned);
                    let want = reference(&b, start, size, order);
                    assert_eq!(p.extract(&b), want, "{order:?} start {start} size {size}");
                    // Insert into a different payload and read back; other bits untouched.
                    let mut other = buf(&[0xA5; 64]);
                    p.insert(&mut other, want);
                    assert_eq!(p.extract(&other), want);
                    let mut cleared = other;
                    p.insert(&mut cleared, 0);
                    let mut expect_rest = buf(&[0xA5; 64]);
                    p.insert(&mut expect_rest, 0);
                    assert_eq!(cleared, expect_rest);
                }
            }
        }
    }

    #[test]
    fn motorola_sawtooth_known_layout() {
        // Motorola start bit 7, 16 bits: byte 0 is the MSB, byte 1 the LSB.
        let p = sig(7, 16, ByteOrder::Motorola, ValueType::Unsigned);
        assert_eq!(p.extract(&buf(&[0x12, 0x34])), 0x1234);
        assert_eq!(p.bytes_needed(), 2);
        // Motorola start bit 11, 12 bits: low nibble of byte 1 then byte 2.
        let p = sig(11, 12, ByteOrder::Motorola, ValueType::Unsigned);
        assert_eq!(p.extract(&buf(&[0x00, 0xAB, 0xCD])), 0xBCD);
        // Intel start bit 4, 12 bits: high nibble of byte 0 and byte 1.
        let p = sig(4, 12, ByteOrder::Intel, ValueType::Unsigned);
        assert_eq!(p.extract(&buf(&[0xA0, 0xBC])), 0xBCA);
    }

    #[test]
    fn signed_values_sign_extend() {
        let mut p = sig(0, 12, ByteOrder::Intel, ValueType::Signed);
        assert_eq!(p.raw_to_physical(0xFFF), -1.0);
        assert_eq!(p.raw_to_physical(0x800), -2048.0);
        assert_eq!(p.raw_to_physical(0x7FF), 2047.0);
        p.factor = 0.5;
        p.offset = 10.0;
        assert_eq!(p.raw_to_physical(0xFFE), 9.0);
        assert_eq!(p.physical_to_raw(9.0, false).unwrap(), 0xFFE);
        let p64 = sig(0, 64, ByteOrder::Intel, ValueType::Signed);
        assert_eq!(p64.raw_to_physical(u64::MAX), -1.0);
        assert_eq!(p64.physical_to_raw(-1.0, false).unwrap(), u64::MAX);
    }

    #[test]
    fn floats_reinterpret_the_bits() {
        let p = sig(0, 32, ByteOrder::Intel, ValueType::Float32);
        let raw = u64::from(1.5f32.to_bits());
        assert_eq!(p.raw_to_physical(raw), 1.5);
        assert_eq!(p.physical_to_raw(1.5, false).unwrap(), raw);
        let p = sig(7, 64, ByteOrder::Motorola, ValueType::Float64);
        let b = buf(&(-2.25f64).to_be_bytes());
        assert_eq!(p.raw_to_physical(p.extract(&b)), -2.25);
    }

    #[test]
    fn encode_rounds_to_nearest_and_refuses_to_wrap() {
        let mut p = sig(0, 8, ByteOrder::Intel, ValueType::Unsigned);
        p.factor = 0.1;
        assert_eq!(p.physical_to_raw(1.04, false).unwrap(), 10);
        assert_eq!(p.physical_to_raw(1.06, false).unwrap(), 11);
        assert!(matches!(
            p.physical_to_raw(25.6, false),
            Err(EncodeError::NotRepresentable { .. })
        ));
        assert!(matches!(
            p.physical_to_raw(-0.1, false),
            Err(EncodeError::NotRepresentable { .. })
        ));
        assert!(matches!(p.physical_to_raw(f64::NAN, false), Err(EncodeError::NotFinite { .. })));
        p.min = 0.0;
        p.max = 10.0;
        assert!(matches!(p.physical_to_raw(10.5, true), Err(EncodeError::OutOfRange { .. })));
        assert_eq!(p.physical_to_raw(10.5, false).unwrap(), 105);
        let p64 = sig(0, 64, ByteOrder::Intel, ValueType::Unsigned);
        assert!(p64.physical_to_raw(18446744073709551616.0, false).is_err());
        assert_eq!(p64.physical_to_raw(9007199254740992.0, false).unwrap(), 1 << 53);
    }

    #[test]
    fn fields_outside_64_bytes_are_rejected() {
        assert_eq!(
            Layout::compile(505, 8, ByteOrder::Intel),
            Err(OutsidePayload { bytes_needed: 65 })
        );
        assert!(Layout::compile(504, 8, ByteOrder::Intel).is_ok());
        // Motorola start 511 is bit 7 of byte 63: 8 bits fit; from bit 0 of byte 63 only 1.
        assert!(Layout::compile(511, 8, ByteOrder::Motorola).is_ok());
        assert!(Layout::compile(504, 1, ByteOrder::Motorola).is_ok());
        assert!(Layout::compile(504, 2, ByteOrder::Motorola).is_err());
    }
}
