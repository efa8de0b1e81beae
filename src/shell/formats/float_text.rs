//! f64 → text, byte for byte what `format!("{x}")` (Rust's `Display`) prints, about 4× faster,
//! appended to a [`TextBuf`] (fixed-size moves into reserved room, no UTF-8 checks).
//!
//! Display prints the shortest decimal that reads back to the same double, never in exponent
//! form and without a trailing `.0` (`1`, `-0`, `0.000001`, `100000000000000000000`). The
//! shortest digits come from the `zmij` crate (Schubfach); only their layout differs from
//! Display's (`1.0`, `-0.0`, `1e-6`), so this module re-lays them out: the `.0` cut, the
//! exponent form's digits moved and zero-padded (`1.25e-11` → `0.0000000000125`); ±0 is
//! written without zmij. Writing `est.csv` spends most of its time here (zmij itself about
//! half of it): 29 numbers per observer step, 105 M per hour of 4-corner replay.
//! [`push_f64_millis`] skips the digit search for values on a millisecond grid (`t_s`).
//!
//! One difference in the digits themselves: when two shortest candidates are exactly equally
//! near (1690060720831323.25 → `.2` or `.3`), zmij rounds to even and Display rounds up. Such a
//! tie needs the exact binary value to end one decimal digit after the shortest output (a
//! double m·2^e with m odd and e < 0 has exactly −e fractional digits, the last a 5), or an
//! integer beyond 2^53; those values (rare) go through Display.
//!
//! [`push_fixed`] writes `N` digits after the point, byte for byte what `format!("{x:.N$}")`
//! prints (`replay --decimals N`): the value scaled by 10^N and rounded to an integer, whose
//! digits are laid out around the point; values whose scaled product lies too near a
//! half-integer for the product's own rounding error to be ruled out go through `format!`.

use std::fmt::Write as _;

use crate::shell::formats::text_buf::{put_short, TextBuf};

/// Append `x` to `out` exactly as `write!(out, "{x}")` would.
#[inline(always)]
pub fn push_f64(out: &mut TextBuf, x: f64) {
    let a = x.abs();
    // zmij writes fixed notation for decimal exponents −5…15, so for these magnitudes its text
    // is Display's but for the `.0` of whole numbers; the point need not be looked for unless
    // the value could be a tie (below).
    if (1e-5..1e15).contains(&a) {
        let mut buf = zmij::Buffer::new();
        let b = buf.format_finite(x).as_bytes();
        let text = without_point_zero(b);
        // A tie needs exactly −e fractional digits plus one (`may_be_a_tie`), and these values
        // have at most 21 (17 significant digits from 10^-5 down); exact integers below 2^53
        // are never ties.
        if (-22..0).contains(&exact_exponent_normal(x)) && may_be_a_tie(x, frac_digits(text)) {
            let _ = write!(out, "{x}");
            return;
        }
        out.push_bytes(text);
        return;
    }
    if a == 0.0 {
        out.push_bytes(if x.is_sign_negative() { b"-0" } else { b"0" });
        return;
    }
    push_f64_general(out, x);
}

/// [`push_f64`] for values that usually have at most three decimals (`t_s`, sample times on a
/// millisecond grid): those are written from the integer x·1000 without the shortest-digit
/// search, the rest go to [`push_f64`].
///
/// Why that is Display's text: r = round(x·1000) is only a candidate; it is taken when r/1000
/// reads back as x (the division of exact integers is correctly rounded, as parsing is). With
/// x·1000 < 2^52 an ulp of x is below 0.001, so no other decimal with ≤ 3 decimals reads back
/// as x, and every other one that does has more digits: r/1000, its trailing zeros cut, is the
/// shortest, and the only one of its length (no tie to break).
#[inline]
pub fn push_f64_millis(out: &mut TextBuf, x: f64) {
    let y = x * 1000.0;
    if y > 0.0 && y < 4_503_599_627_370_496.0 {
        // 0 < y < 2^52: y + 0.5 truncated is y rounded (half up; a wrong guess fails the check).
        let r = (y + 0.5) as u64;
        if r as f64 / 1000.0 == x {
            let (int, ms) = (r / 1000, (r % 1000) as usize);
            let d = out.room(24);
            let mut at = decimal_digits(int);
            let end = at;
            put_digits(d, &mut at, int, 1);
            debug_assert_eq!(at, 0);
            let len = if ms == 0 {
                end
            } else {
                d[end] = b'.';
                d[end + 1] = b'0' + (ms / 100) as u8;
                d[end + 2..end + 4].copy_from_slice(&DIGIT_PAIRS[ms % 100 * 2..ms % 100 * 2 + 2]);
                // Trailing zeros cut: 0.5, 0.25, 0.125.
                end + 4 - usize::from(ms % 10 == 0) - usize::from(ms % 100 == 0)
            };
            out.advance(len);
            return;
        }
    }
    push_f64(out, x);
}

/// Number of decimal digits of `v` (1 for 0); `v` < 10^17.
#[inline]
fn decimal_digits(v: u64) -> usize {
    // ⌊bits·log10(2)⌋ (1233/4096 ≈ log10 2) is the digit count or one less; v | 1 has v's
    // digit count (10^k − 1 is odd) and at least one.
    let w = v | 1;
    let t = (((64 - w.leading_zeros()) * 1233) >> 12) as usize;
    t + usize::from(w >= POW10_U64[t])
}

/// `b` without a final `.0` (compared byte by byte: the last byte is usually not `0`).
#[inline(always)]
fn without_point_zero(b: &[u8]) -> &[u8] {
    match b {
        [rest @ .., b'.', b'0'] => rest,
        _ => b,
    }
}

/// Digits after the point of fixed-notation text (0 without a point).
#[inline]
fn frac_digits(text: &[u8]) -> usize {
    text.iter().position(|&c| c == b'.').map_or(0, |d| text.len() - d - 1)
}

/// Largest number of decimals [`push_fixed`] takes its fast path for (10^17 < 2^57 is exact).
pub const MAX_FIXED_DECIMALS: usize = 17;

/// Append `x` with `decimals` digits after the point exactly as `write!(out, "{x:.decimals$}")`
/// would (module docs).
#[inline]
pub fn push_fixed(out: &mut TextBuf, x: f64, decimals: usize) {
    const POW10: [f64; MAX_FIXED_DECIMALS + 1] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17,
    ];
    if decimals <= MAX_FIXED_DECIMALS {
        let y = x.abs() * POW10[decimals];
        // y < 2^52: the product's error is at most half an ulp ≤ 2^-53·y, so unless y lies
        // within 2^-50·y of a half-integer, y and the exact product round to the same integer.
        if y < 4_503_599_627_370_496.0 {
            // 0 ≤ y < 2^52: truncation is the floor, exact both ways (and no libm call, which
            // `f64::floor` is without SSE4.1).
            let int = y as u64;
            let frac = y - int as f64;
            let margin = y * (1.0 / 1_125_899_906_842_624.0);
            if (frac - 0.5).abs() > margin {
                let r = int + u64::from(frac > 0.5);
                push_scaled(out, x.is_sign_negative(), r, decimals);
                return;
            }
        }
    }
    let _ = write!(out, "{x:.decimals$}");
}
/// Two ASCII digits of 0..100.
const DIGIT_PAIRS: &[u8; 200] = b"\
0001020304050607080910111213141516171819\
2021222324252627282930313233343536373839\
4041424344454647484950515253545556575859\
6061626364656667686970717273747576777879\
8081828384858687888990919293949596979899";

/// 10^0 … 10^17.
const POW10_U64: [u64; MAX_FIXED_DECIMALS + 1] = {
    let mut p = [1u64; MAX_FIXED_DECIMALS + 1];
    let mut i = 1;
    while i < p.len() {
        p[i] = p[i - 1] * 10;
        i += 1;
    }
    p
};

/// Write `v` right to left ending at `buf[*at]`, two digits at a time, zero-padded to at least
/// `min_digits` (≥ 1).
#[inline]
fn put_digits(buf: &mut [u8], at: &mut usize, mut v: u64, min_digits: usize) {
    let end = *at;
    while v >= 100 {
        let pair = (v % 100) as usize * 2;
        v /= 100;
        *at -= 2;
        buf[*at..*at + 2].copy_from_slice(&DIGIT_PAIRS[pair..pair + 2]);
    }
    if v >= 10 {
        let pair = v as usize * 2;
        *at -= 2;
        buf[*at..*at + 2].copy_from_slice(&DIGIT_PAIRS[pair..pair + 2]);
    } else {
        *at -= 1;
        buf[*at] = b'0' + v as u8;
    }
    while end - *at < min_digits {
        *at -= 1;
        buf[*at] = b'0';
    }
}

/// Write the `decimals` digits of `v` < 10^decimals right to left ending at `buf[*at]`, leading
/// zeros included: a loop whose count is the same for every number of a run (so it is
/// predicted), unlike [`put_digits`]'s.
#[inline]
fn put_fraction(buf: &mut [u8; 40], at: &mut usize, mut v: u64, decimals: usize) {
    let mut k = decimals;
    while k >= 2 {
        let pair = (v % 100) as usize * 2;
        v /= 100;
        *at -= 2;
        buf[*at..*at + 2].copy_from_slice(&DIGIT_PAIRS[pair..pair + 2]);
        k -= 2;
    }
    if k == 1 {
        *at -= 1;
        buf[*at] = b'0' + v as u8;
    }
}

/// Append `[-]r / 10^decimals` with exactly `decimals` fractional digits.
#[inline]
fn push_scaled(out: &mut TextBuf, negative: bool, r: u64, decimals: usize) {
    // Right to left: ≤ 17 fraction digits, the point, ≤ 16 integer digits (r < 2^53), sign.
    let mut buf = [0u8; 40];
    let mut at = buf.len();
    if decimals > 0 {
        let p = POW10_U64[decimals];
        put_fraction(&mut buf, &mut at, r % p, decimals);
        at -= 1;
        buf[at] = b'.';
        put_digits(&mut buf, &mut at, r / p, 1);
    } else {
        put_digits(&mut buf, &mut at, r, 1);
    }
    if negative {
        at -= 1;
        buf[at] = b'-';
    }
    out.push_bytes(&buf[at..]);
}

/// [`exact_exponent`] of a normal `x` (implicit bit set, so the significand is not zero).
#[inline(always)]
fn exact_exponent_normal(x: f64) -> i64 {
    let bits = x.to_bits();
    ((bits >> 52) & 0x7ff) as i64 - 1075 + i64::from((bits | (1u64 << 52)).trailing_zeros())
}

/// The exponent of the lowest set bit of finite `x` (x = odd · 2^e); 0 for zero.
#[inline]
fn exact_exponent(x: f64) -> i64 {
    let bits = x.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i64;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mantissa, exp) =
        if biased == 0 { (fraction, -1074) } else { (fraction | (1u64 << 52), biased - 1075) };
    if mantissa == 0 {
        return 0;
    }
    exp + i64::from(mantissa.trailing_zeros())
}

/// The longest text [`push_f64_general`] lays out: a sign, `0.`, 323 zeros and 17 digits (more
/// than the smallest normal and the subnormal doubles need), plus the 15 bytes a zero fill may
/// run past its end.
const GENERAL_ROOM: usize = 1 + 2 + 323 + 17 + 15;

/// [`push_f64`] for the values outside its fast path but zero: non-finite, ≥ 1e15 and below
/// 1e-5, which zmij writes in exponent notation (`[-]d[.ddd]e-N`) and which are laid out here
/// without the exponent; ties (every double beyond 2^53 may be one) go through Display.
#[inline(never)]
fn push_f64_general(out: &mut TextBuf, x: f64) {
    if !x.is_finite() {
        out.push_bytes(if x.is_nan() {
            b"NaN"
        } else if x > 0.0 {
            b"inf"
        } else {
            b"-inf"
        });
        return;
    }
    if x.abs() >= 9_007_199_254_740_992.0 {
        // Beyond 2^53 every double is an integer that may be a tie (`may_be_a_tie`).
        let _ = write!(out, "{x}");
        return;
    }
    let mut buf = zmij::Buffer::new();
    let b = buf.format_finite(x).as_bytes();
    // Below 2^53 zmij's exponent form is that of magnitudes below 1e-5 (it writes fixed
    // notation up to 1e16 > 2^53): `e-` and 1–3 digits at the end.
    let n = b.len();
    let e = match b {
        [.., b'e', b'-', _] => n - 3,
        [.., b'e', b'-', _, _] => n - 4,
        [.., b'e', b'-', _, _, _] => n - 5,
        _ if !b.contains(&b'e') => {
            // Fixed notation (a value just outside the fast path's range rounding into zmij's).
            let text = without_point_zero(b);
            if may_be_a_tie(x, frac_digits(text)) {
                let _ = write!(out, "{x}");
            } else {
                out.push_bytes(text);
            }
            return;
        }
        _ => {
            // A positive exponent below 2^53 (not what zmij writes): Display, to be safe.
            let _ = write!(out, "{x}");
            return;
        }
    };
    let negative = b[0] == b'-';
    let lead = usize::from(negative);
    let exponent = b[e + 2..].iter().fold(0, |v, &c| v * 10 + usize::from(c - b'0'));
    // value = first.rest × 10^−exponent; zmij writes no leading or trailing zero digits.
    let first = b[lead];
    let rest = if e > lead + 1 { &b[lead + 2..e] } else { &[][..] };
    let d = out.room(GENERAL_ROOM);
    let mut at = 0;
    if negative {
        d[0] = b'-';
        at = 1;
    }
    // 0.000ddd: exponent − 1 zeros after the point.
    let zeros = exponent - 1;
    d[at] = b'0';
    d[at + 1] = b'.';
    at += 2;
    fill_zeros(&mut d[at..], zeros);
    at += zeros;
    d[at] = first;
    put_short(&mut d[at + 1..], rest);
    at += 1 + rest.len();
    let frac = zeros + 1 + rest.len();
    if may_be_a_tie(x, frac) {
        let _ = write!(out, "{x}");
    } else {
        out.advance(at);
    }
}

/// Write `n` ASCII zeros at the start of `d`, 16 at a time (up to 15 more may be written).
#[inline]
fn fill_zeros(d: &mut [u8], n: usize) {
    let mut k = 0;
    while k < n {
        d[k..k + 16].copy_from_slice(b"0000000000000000");
        k += 16;
    }
}

/// True when `x` (finite) could lie exactly halfway between two decimals of `frac_digits`
/// fractional digits (module docs).
fn may_be_a_tie(x: f64, frac_digits: usize) -> bool {
    if x == 0.0 {
        return false;
    }
    let exact_exp = exact_exponent(x);
    if exact_exp >= 0 {
        x.abs() >= 9_007_199_254_740_992.0
    } else {
        -exact_exp == frac_digits as i64 + 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed-seed xorshift64 stream, so a failure reproduces.
    fn xorshift(mut s: u64) -> impl FnMut() -> u64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        }
    }

    /// What `write` appends after a prefix (which it must leave alone) is `want`; a failure
    /// names `x`'s bits and `what`.
    fn appends(write: impl FnOnce(&mut TextBuf), want: &str, x: f64, what: &str) {
        let mut ours = TextBuf::with_capacity(8);
        ours.push_bytes(b"p,");
        write(&mut ours);
        let want = format!("p,{want}");
        let got = std::str::from_utf8(ours.as_bytes());
        assert_eq!(got, Ok(want.as_str()), "bits {:#018x} {what}", x.to_bits());
    }

    fn same(x: f64) {
        appends(|o| push_f64(o, x), &format!("{x}"), x, "shortest");
    }

    fn same_fixed(x: f64, d: usize) {
        appends(|o| push_fixed(o, x, d), &format!("{x:.d$}"), x, &format!("{d} decimals"));
    }

    #[test]
    fn exponent_ranges_subnormals_boundaries_and_ties_identical_to_display() {
        let mut next = xorshift(0x6a09_e667_f3bc_c909u64);
        same(0.0);
        same(-0.0);
        // Every power of two (subnormal ones included) and its neighbours.
        for e in -1074i32..=1023 {
            let p = f64::from_bits(if e < -1022 {
                1u64 << (e + 1074)
            } else {
                ((e + 1023) as u64) << 52
            });
            for x in [p, -p, f64::from_bits(p.to_bits() + 1), f64::from_bits(p.to_bits() - 1)] {
                same(x);
            }
        }
        // 400 ulps either side of the fast path's edges, 2^52 (half-integers end), 2^53 (the
        // first integers that may be ties) and the powers of ten around them.
        for edge in
            [1e-6, 1e-5, 1e-4, 1e14, 1e15, 1e16, 4_503_599_627_370_496.0, 9_007_199_254_740_992.0]
        {
            for k in 0..=800u64 {
                let x = f64::from_bits(f64::to_bits(edge) - 400 + k);
                same(x);
                same(-x);
            }
        }
        for _ in 0..100_000 {
            let r = next();
            let mantissa = r & ((1u64 << 52) - 1);
            let sign = r & (1u64 << 63);
            // Subnormals, the laid-out small (< 1e-5: biased exponent < 1006) and large
            // (≥ 1e15: ≥ 1072) magnitudes.
            let small = 1 + next() % 1005;
            let large = 1072 + next() % 975;
            for biased in [0, small, large] {
                same(f64::from_bits(sign | (biased << 52) | mantissa));
            }
            // Few significant bits, so exact ties of the shortest output occur: k·2^m small
            // and beyond 2^53 (the ties zmij rounds to even and Display up).
            let k = (next() >> 40) as f64;
            same(k * 2f64.powi(-((next() % 80) as i32) - 17));
            same(k * 2f64.powi(30 + (next() % 60) as i32));
        }
    }

    #[test]
    fn decimal_digits_at_every_power_of_ten() {
        assert_eq!(decimal_digits(0), 1);
        for (k, &p) in POW10_U64.iter().enumerate().skip(1) {
            assert_eq!((decimal_digits(p - 1), decimal_digits(p)), (k, k + 1), "10^{k}");
        }
    }

    #[test]
    fn millis_identical_to_display() {
        let check = |x: f64| appends(|o| push_f64_millis(o, x), &format!("{x}"), x, "millis");
        let mut next = xorshift(0xbb67_ae85_84ca_a73bu64);
        for x in [0.0, -0.0, 0.001, 0.5, 1.0, 9.999, 10.0, 4_503_599_627_370.495, f64::NAN, -1.0] {
            check(x);
        }
        for _ in 0..100_000 {
            // Sample times as replay makes them (Duration::as_secs_f64 of ms and µs grids).
            let ms = next() % 4_000_000_000_000;
            check(std::time::Duration::from_millis(ms).as_secs_f64());
            check(std::time::Duration::from_micros(next() % 4_000_000_000_000_000).as_secs_f64());
            // Near the grid and the 2^52 limit, and anything.
            let t = ms as f64 / 1000.0;
            check(f64::from_bits(t.to_bits() + next() % 3));
            check(f64::from_bits(4_503_599_627_370.496f64.to_bits() - 2 + next() % 4));
            check(f64::from_bits(next()));
            check((next() % 100_000) as f64 / 8.0);
        }
    }

    #[test]
    fn fixed_identical_to_format_with_precision() {
        let special = [0.0, -0.0, 0.5, 1.5, 2.5, -0.5, 0.125, 0.375, 1e-7, -1e-7, 0.999_999_5];
        let mut next = xorshift(0x2545_f491_4f6c_dd1du64);
        for d in 0..=MAX_FIXED_DECIMALS + 2 {
            for x in special.into_iter().chain([f64::NAN, f64::INFINITY, f64::MAX, 1e300]) {
                same_fixed(x, d);
            }
            for _ in 0..20_000 {
                let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
                same_fixed((u - 0.5) * 0.2, d);
                same_fixed(u * 8000.0, d);
                same_fixed(1_700_000_000.0 + (u * 3.6e6).round() / 1000.0, d);
                same_fixed(f64::from_bits(next()), d);
                // Exact halves and near-halves at this precision: k / 2^m.
                let k = (next() >> 44) as f64;
                same_fixed(k / 2f64.powi((next() % 24) as i32), d);
                same_fixed((k + 0.5) / 10f64.powi(d as i32), d);
            }
        }
    }

    #[test]
    fn identical_to_display_on_special_edge_and_random_values() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            123.0,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e23,
            1.5e-7,
            1e-5,
            1e-6,
            1e-7,
            1.234e33,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            1_700_000_000.001,
            3751.043625,
            0.007220000000000001,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for x in special {
            same(x);
        }
        for e in -330..=310 {
            same(10f64.powi(e));
            same(-1.5 * 10f64.powi(e));
        }
        // Random bit patterns (every exponent and mantissa) and values of the est.csv ranges;
        // a fixed xorshift seed, so a failure reproduces.
        let mut next = xorshift(0x9e37_79b9_7f4a_7c15u64);
        for _ in 0..200_000 {
            same(f64::from_bits(next()));
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            same((u - 0.5) * 0.2);
            same(u * 8000.0);
            same(1_700_000_000.0 + (u * 3.6e6).round() / 1000.0);
            // Few binary digits (k / 2^m: exact ties of the shortest output are possible) and
            // the edges of the fast path's magnitudes (1e-5, 1e15).
            let k = (next() >> 40) as f64;
            let m = (next() % 40) as i32;
            same(k / 2f64.powi(m));
            same(-k * 2f64.powi(-(m + 17)));
            let edge = if next().is_multiple_of(2) { 1e-5 } else { 1e15 };
            same(edge * (1.0 + (u - 0.5) * 1e-12));
            same(f64::from_bits(edge.to_bits().wrapping_add(next() % 64).wrapping_sub(32)));
        }
    }
}
