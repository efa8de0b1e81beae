//! f64 → text, byte for byte what `format!("{x}")` (Rust's `Display`) prints, about 4× faster.
//!
//! Display prints the shortest decimal that reads back to the same double, never in exponent
//! form and without a trailing `.0` (`1`, `-0`, `0.000001`, `100000000000000000000`). The
//! shortest digits come from the `zmij` crate (Schubfach); only their layout differs from
//! Display's (`1.0`, `-0.0`, `1e-6`), so this module re-lays them out. Writing `est.csv` spends
//! most of its time here: 29 numbers per observer step, 105 M per hour of 4-corner replay.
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

/// Append `x` to `out` exactly as `write!(out, "{x}")` would.
#[inline]
pub fn push_f64(out: &mut String, x: f64) {
    let a = x.abs();
    // zmij writes fixed notation for decimal exponents −5…15, so for these magnitudes (and
    // zero) its text is Display's but for the `.0` of whole numbers; the point need not be
    // looked for unless the value could be a tie (below).
    if (1e-5..1e15).contains(&a) || a == 0.0 {
        let mut buf = zmij::Buffer::new();
        let s = buf.format_finite(x);
        let b = s.as_bytes();
        let text = match b {
            [.., b'.', b'0'] => &s[..s.len() - 2],
            _ => s,
        };
        // A tie needs exactly −e fractional digits plus one (`may_be_a_tie`), and these values
        // have at most 21 (17 significant digits from 10^-5 down); exact integers below 2^53
        // are never ties.
        if (-22..0).contains(&exact_exponent(x)) {
            let frac_digits =
                text.bytes().position(|c| c == b'.').map_or(0, |d| text.len() - d - 1);
            if may_be_a_tie(x, frac_digits) {
                use std::fmt::Write as _;
                let _ = write!(out, "{x}");
                return;
            }
        }
        out.push_str(text);
        return;
    }
    push_f64_general(out, x);
}

/// Largest number of decimals [`push_fixed`] takes its fast path for (10^17 < 2^57 is exact).
pub const MAX_FIXED_DECIMALS: usize = 17;

/// Append `x` with `decimals` digits after the point exactly as `write!(out, "{x:.decimals$}")`
/// would (module docs).
#[inline]
pub fn push_fixed(out: &mut String, x: f64, decimals: usize) {
    const POW10: [f64; MAX_FIXED_DECIMALS + 1] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17,
    ];
    if decimals <= MAX_FIXED_DECIMALS {
        let y = x.abs() * POW10[decimals];
        // y < 2^52: the product's error is at most half an ulp ≤ 2^-53·y, so unless y lies
        // within 2^-50·y of a half-integer, y and the exact product round to the same integer.
        if y < 4_503_599_627_370_496.0 {
            let floor = y.floor();
            let margin = y * (1.0 / 1_125_899_906_842_624.0);
            if (y - floor - 0.5).abs() > margin {
                let r = if y - floor > 0.5 { floor + 1.0 } else { floor };
                // r < 2^52 + 1: exact in u64.
                push_scaled(out, x.is_sign_negative(), r as u64, decimals);
                return;
            }
        }
    }
    use std::fmt::Write as _;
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
fn put_digits(buf: &mut [u8; 40], at: &mut usize, mut v: u64, min_digits: usize) {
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

/// Append `[-]r / 10^decimals` with exactly `decimals` fractional digits.
#[inline]
fn push_scaled(out: &mut String, negative: bool, r: u64, decimals: usize) {
    // Right to left: ≤ 17 fraction digits, the point, ≤ 16 integer digits (r < 2^53), sign.
    let mut buf = [0u8; 40];
    let mut at = buf.len();
    if decimals > 0 {
        let p = POW10_U64[decimals];
        put_digits(&mut buf, &mut at, r % p, decimals);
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
    out.push_str(ascii(&buf[at..]));
}

/// Bytes written above as ASCII digits, point and sign, as a `str`.
#[allow(unsafe_code)]
#[inline]
fn ascii(b: &[u8]) -> &str {
    debug_assert!(b.is_ascii());
    // SAFETY: push_scaled writes only b'0'..=b'9', b'.' and b'-' there, and ASCII is UTF-8.
    unsafe { std::str::from_utf8_unchecked(b) }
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

/// [`push_f64`] for every value: non-finite, exponent notation re-laid out, ties.
fn push_f64_general(out: &mut String, x: f64) {
    if !x.is_finite() {
        out.push_str(if x.is_nan() {
            "NaN"
        } else if x > 0.0 {
            "inf"
        } else {
            "-inf"
        });
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x);
    let b = s.as_bytes();
    // One pass over the ≤ 24 bytes: where the point and the exponent are.
    let (mut dot, mut exp) = (None, None);
    for (i, &c) in b.iter().enumerate() {
        if c == b'.' {
            dot = Some(i);
        } else if c == b'e' {
            exp = Some(i);
            break;
        }
    }
    let start = out.len();
    let frac_digits = match exp {
        // Fixed notation: only the `.0` of whole numbers differs from Display.
        None if b.len() >= 2 && b[b.len() - 2] == b'.' && b[b.len() - 1] == b'0' => {
            out.push_str(&s[..s.len() - 2]);
            0
        }
        None => {
            out.push_str(s);
            dot.map_or(0, |d| b.len() - d - 1)
        }
        Some(e) => push_expanded(out, b, e),
    };
    if may_be_a_tie(x, frac_digits) {
        out.truncate(start);
        use std::fmt::Write as _;
        let _ = write!(out, "{x}");
    }
}

/// Lay out `[-]d[.ddd]e±N` (the exponent at `b[e]`) without an exponent; returns the number of
/// fractional digits written.
fn push_expanded(out: &mut String, b: &[u8], e: usize) -> usize {
    let (negative, mantissa) = match b[0] {
        b'-' => (true, &b[1..e]),
        _ => (false, &b[..e]),
    };
    let mut exponent: i64 = 0;
    let mut exp_negative = false;
    for &c in &b[e + 1..] {
        match c {
            b'-' => exp_negative = true,
            b'0'..=b'9' => exponent = exponent * 10 + i64::from(c - b'0'),
            _ => {}
        }
    }
    if exp_negative {
        exponent = -exponent;
    }
    // value = 0.D × 10^point, D the significant digits without leading or trailing zeros.
    let mut digits = [0u8; 32];
    let (mut n, mut int_len, mut seen_dot) = (0usize, 0i64, false);
    for &c in mantissa {
        if c == b'.' {
            seen_dot = true;
        } else if n < digits.len() && (n > 0 || c != b'0') {
            digits[n] = c;
            n += 1;
            if !seen_dot {
                int_len += 1;
            }
        } else if n == 0 && seen_dot {
            // A leading zero after the point shifts the point left.
            int_len -= 1;
        }
    }
    while n > 0 && digits[n - 1] == b'0' {
        n -= 1;
    }
    if negative {
        out.push('-');
    }
    if n == 0 {
        out.push('0');
        return 0;
    }
    let point = int_len + exponent;
    let digits = &digits[..n];
    // ASCII digits: always UTF-8.
    let digits = std::str::from_utf8(digits).unwrap_or_default();
    let len = n as i64;
    if point <= 0 {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-point) as usize));
        out.push_str(digits);
        (len - point) as usize
    } else if point >= len {
        out.push_str(digits);
        out.extend(std::iter::repeat_n('0', (point - len) as usize));
        0
    } else {
        out.push_str(&digits[..point as usize]);
        out.push('.');
        out.push_str(&digits[point as usize..]);
        (len - point) as usize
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
    use std::fmt::Write as _;

    fn same(x: f64) {
        let mut ours = String::new();
        push_f64(&mut ours, x);
        let mut std = String::new();
        let _ = write!(std, "{x}");
        assert_eq!(ours, std, "bits {:#018x}", x.to_bits());
    }

    fn same_fixed(x: f64, decimals: usize) {
        let mut ours = String::new();
        push_fixed(&mut ours, x, decimals);
        assert_eq!(ours, format!("{x:.decimals$}"), "bits {:#018x}, {decimals}", x.to_bits());
    }

    #[test]
    fn fixed_identical_to_format_with_precision() {
        let special = [0.0, -0.0, 0.5, 1.5, 2.5, -0.5, 0.125, 0.375, 1e-7, -1e-7, 0.999_999_5];
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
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
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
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
            let edge = if next() % 2 == 0 { 1e-5 } else { 1e15 };
            same(edge * (1.0 + (u - 0.5) * 1e-12));
            same(f64::from_bits(edge.to_bits().wrapping_add(next() % 64).wrapping_sub(32)));
        }
    }
}
