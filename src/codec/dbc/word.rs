//! Classic-frame fast path: a signal of a payload of at most 8 bytes is one shift and one mask
//! of one 64-bit word.
//!
//! With the payload zero-padded to 8 bytes, `W_le` is those bytes read little endian and `W_be`
//! read big endian. An Intel signal whose least significant bit is DBC bit `b` is
//! `(W_le >> b) & mask`; a Motorola signal whose least significant bit sits `s` bits above the
//! end of byte 7 in big-endian order is `(W_be >> s) & mask`. This is the same value as the
//! work-buffer window read of [`SignalPlan`] (the unit tests compare both over random payloads
//! and layouts), without the 80-byte buffer: the two words live in registers.

use crate::codec::dbc::signal::{Layout, SignalPlan};
use crate::codec::frame::MAX_CLASSIC_LEN;

/// A payload of at most 8 bytes as the two words the fields read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PayloadWord {
    le: u64,
    be: u64,
}

impl PayloadWord {
    /// The payload's bytes, zero-padded to 8 (bytes past the payload must be 0).
    #[inline(always)]
    pub fn new(padded: [u8; MAX_CLASSIC_LEN]) -> Self {
        Self { le: u64::from_le_bytes(padded), be: u64::from_be_bytes(padded) }
    }
}

/// Where one signal's bits are in a [`PayloadWord`] (see the module docs). The default reads
/// nothing (0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WordField {
    mask: u64,
    shift: u8,
    big_endian: bool,
}

impl WordField {
    /// The raw bits (zero-extended), as [`crate::codec::dbc::MessagePlan::raw_values`] gives
    /// them for a payload that holds the signal.
    #[inline(always)]
    pub fn extract(self, w: PayloadWord) -> u64 {
        let word = if self.big_endian { w.be } else { w.le };
        (word >> self.shift) & self.mask
    }
}

impl WordField {
    /// The payload bits the field covers, as bits of the little-endian word (`W_le`).
    pub(crate) fn footprint(self) -> u64 {
        let m = self.mask << self.shift;
        // Bit b of W_be is in byte 7 − b/8: the same bit of W_le after swapping the bytes.
        if self.big_endian {
            m.swap_bytes()
        } else {
            m
        }
    }
}

/// A classic payload being encoded field by field: [`PayloadWord`] the other way round.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct WordBuilder {
    le: u64,
    be: u64,
}

impl WordBuilder {
    /// Put `raw` (masked to the field's width) into the field's bits, which must be 0 so far.
    #[inline(always)]
    pub(crate) fn insert(&mut self, f: WordField, raw: u64) {
        let w = if f.big_endian { &mut self.be } else { &mut self.le };
        *w |= (raw & f.mask) << f.shift;
    }

    /// The 8 payload bytes.
    #[inline(always)]
    pub(crate) fn bytes(self) -> [u8; MAX_CLASSIC_LEN] {
        (self.le | self.be.swap_bytes()).to_le_bytes()
    }
}

/// The fields of every signal of a classic message (≤ 8 bytes) without multiplexing whose
/// signals share no bit, in signal order: then encoding is one shift and OR per signal, the
/// same payload as the work-buffer encode (where a later signal overwrites an earlier one's
/// shared bits; with no shared bits there is nothing to overwrite). None otherwise.
pub(crate) fn disjoint_fields(signals: &[SignalPlan], length: usize) -> Option<Vec<WordField>> {
    if length > MAX_CLASSIC_LEN || signals.iter().any(|s| s.mux.is_some() || s.is_multiplexor) {
        return None;
    }
    let mut used = 0u64;
    let mut fields = Vec::with_capacity(signals.len());
    for s in signals {
        let f = s.word_field()?;
        if used & f.footprint() != 0 {
            return None;
        }
        used |= f.footprint();
        fields.push(f);
    }
    Some(fields)
}

impl SignalPlan {
    /// The signal as a [`WordField`], if it lies within the first 8 payload bytes (None for
    /// signals of longer CAN FD payloads).
    pub fn word_field(&self) -> Option<WordField> {
        if usize::from(self.bytes_needed) > MAX_CLASSIC_LEN {
            return None;
        }
        // Within 8 bytes the window starting at `byte` is the word shifted by whole bytes; the
        // signal's bits never reach past byte 7, so no bit is lost (module docs).
        let (shift, big_endian) = match self.layout {
            Layout::IntelNarrow { byte, shift } => (8 * byte + shift, false),
            Layout::MotorolaNarrow { byte, shift } => (shift.checked_sub(8 * byte)?, true),
            // A wide window needs more than 64 bits from its first byte: not within 8 bytes.
            Layout::IntelWide { .. } | Layout::MotorolaWide { .. } => return None,
        };
        (shift < 64).then_some(WordField { mask: self.mask, shift, big_endian })
    }
}

#[cfg(test)]
mod tests {
    use crate::codec::dbc::Database;

    #[test]
    fn word_fields_read_what_the_work_buffer_reads() {
        // Every start bit and size of both byte orders that fits 8 bytes, signed and unsigned,
        // on random payloads of every length that holds the signal.
        let mut body = String::new();
        let mut n = 0;
        for order in [0, 1] {
            for size in 1..=64u32 {
                for start in 0..64u32 {
                    let fits = if order == 1 {
                        start + size <= 64
                    } else {
                        let msb = 8 * (start / 8) + 7 - start % 8;
                        msb + size <= 64
                    };
                    if !fits {
                        continue;
                    }
                    if n % 60 == 0 {
                        body.push_str(&format!("BO_ {} M{}: 8 ECU\n", n / 60 + 1, n / 60));
                    }
                    let sign = if size % 2 == 0 { '-' } else { '+' };
                    body.push_str(&format!(
                        " SG_ S{n} : {start}|{size}@{order}{sign} (1,0) [0|0] \"\" ECU\n"
                    ));
                    n += 1;
                }
            }
        }
        let text = format!("VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n{body}");
        let (db, _) = Database::from_text(&text, "w.dbc").unwrap();
        let mut seed = 3u64;
        let mut checked = 0;
        for m in db.messages() {
            for _ in 0..40 {
                let mut padded = [0u8; 8];
                for b in &mut padded {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    *b = (seed >> 33) as u8;
                }
                for len in 0..=8 {
                    let mut p = padded;
                    p[len..].fill(0);
                    let w = super::PayloadWord::new(p);
                    for (i, s, raw) in m.raw_values(&p[..len]) {
                        let f = s.word_field().unwrap_or_else(|| panic!("{}", s.name()));
                        assert_eq!(f.extract(w), raw, "{} len {len} signal {i}", s.name());
                        checked += 1;
                    }
                }
            }
        }
        // Every layout was compared, most of them many times.
        assert!(n > 4000 && checked > 40 * n, "{n} {checked}");
    }

    #[test]
    fn word_encode_writes_what_the_work_buffer_encode_writes() {
        // Random messages of 1–4 signals of random layout; those whose signals share no bit
        // take the word path, and must give the general path's payload or error.
        let mut seed = 11u64;
        let mut next = |n: u64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) % n
        };
        let mut body = String::new();
        for m in 0..600 {
            let len = 1 + next(8);
            body.push_str(&format!("BO_ {} M{m}: {len} ECU\n", m + 1));
            for k in 0..1 + next(4) {
                let size = 1 + next(16.min(8 * len));
                let (order, start) = if next(2) == 0 {
                    (1, next(8 * len - size + 1))
                } else {
                    // Motorola: the MSB's bit, such that the field ends within the payload.
                    let msb = next(8 * len - size + 1);
                    (0, 8 * (msb / 8) + 7 - msb % 8)
                };
                let sign = if next(2) == 0 { '-' } else { '+' };
                body.push_str(&format!(
                    " SG_ S{m}_{k} : {start}|{size}@{order}{sign} (1,0) [0|0] \"\" ECU\n"
                ));
            }
        }
        let text = format!("VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\n{body}");
        let (db, _) = Database::from_text(&text, "w.dbc").unwrap();
        let (mut fast, mut errors) = (0, 0);
        for m in db.messages() {
            if m.words.is_none() {
                continue;
            }
            let mut general = m.clone();
            general.words = None;
            for _ in 0..50 {
                let values: Vec<f64> = m
                    .signals()
                    .iter()
                    .map(|s| {
                        let (lo, hi) = s.raw_limits();
                        // Now and then one raw step beyond what the bits hold.
                        let span = (hi - lo) as u64 + 3;
                        lo - 1.0 + next(span) as f64
                    })
                    .collect();
                let (mut a, mut b) = ([0xAAu8; 8], [0xAAu8; 8]);
                let (ra, rb) = (
                    m.encode_with(&values, &mut a, super::super::RangeCheck::BitsOnly),
                    general.encode_with(&values, &mut b, super::super::RangeCheck::BitsOnly),
                );
                assert_eq!(ra, rb, "{} {values:?}", m.name());
                assert_eq!(a, b, "{} {values:?}", m.name());
                fast += 1;
                errors += usize::from(ra.is_err());
            }
        }
        // Many messages took the word path, with good and bad values.
        assert!(fast > 5_000 && errors > 500 && errors < fast / 2, "{fast} {errors}");
    }

    #[test]
    fn signals_beyond_byte_8_have_no_word_field() {
        let text = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: ECU\n\nBO_ 1 FD: 64 ECU\n \
                    SG_ A : 56|8@1+ (1,0) [0|0] \"\" ECU\n SG_ B : 60|8@1+ (1,0) [0|0] \"\" ECU\n \
                    SG_ C : 71|8@0+ (1,0) [0|0] \"\" ECU\n SG_ D : 7|64@0+ (1,0) [0|0] \"\" ECU\n";
        let (db, _) = Database::from_text(text, "fd.dbc").unwrap();
        let fields: Vec<bool> =
            db.messages()[0].signals().iter().map(|s| s.word_field().is_some()).collect();
        assert_eq!(fields, [true, false, false, true]);
    }
}
