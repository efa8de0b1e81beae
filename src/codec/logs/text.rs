//! Shared pieces of the text readers (ASC, TRC): line splitting over the bounded input queue,
//! whitespace tokens, exact decimal and hex numbers.

use crate::codec::logs::buf::InBuf;
use crate::codec::logs::{Location, LogError, LogErrorKind, MAX_LINE};

/// The first line of `text` with something other than whitespace, trimmed.
pub(crate) fn first_nonblank_line(text: &[u8]) -> Option<&[u8]> {
    text.split(|&c| c == b'\n').map(trim).find(|l| !l.is_empty())
}

/// `s` without leading and trailing ASCII whitespace.
pub(crate) fn trim(s: &[u8]) -> &[u8] {
    let start = s.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(s.len());
    let end = s.iter().rposition(|c| !c.is_ascii_whitespace()).map_or(start, |e| e + 1);
    &s[start..end.max(start)]
}

/// Digits, optionally a point and more digits (`12`, `0.5`, `1700000000.000100`).
pub(crate) fn is_decimal(s: &[u8]) -> bool {
    parse_decimal(s).is_some()
}

/// An unsigned decimal number read exactly: (integer part, fraction as nanoseconds, number of
/// fraction digits as written). Digits past the ninth are truncated (sub-nanosecond).
pub(crate) fn parse_decimal(s: &[u8]) -> Option<(u64, u32, u8)> {
    let (int, frac) = match s.iter().position(|&c| c == b'.') {
        Some(p) => (&s[..p], Some(&s[p + 1..])),
        None => (s, None),
    };
    if int.is_empty() || int.len() > 19 || !int.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let whole = int.iter().fold(0u64, |a, &d| a * 10 + u64::from(d - b'0'));
    let Some(frac) = frac else {
        return Some((whole, 0, 0));
    };
    if frac.is_empty() || !frac.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let mut nanos = 0u32;
    for i in 0..9 {
        nanos = nanos * 10 + frac.get(i).map_or(0, |&d| u32::from(d - b'0'));
    }
    Some((whole, nanos, frac.len().min(255) as u8))
}

/// A decimal number of milliseconds (`1059.900`) as exact nanoseconds and the fraction digits
/// written; digits past the sixth (below 1 ns) are truncated.
pub(crate) fn parse_millis(s: &[u8]) -> Option<(u128, u8)> {
    let (int, frac) = match s.iter().position(|&c| c == b'.') {
        Some(p) => (&s[..p], &s[p + 1..]),
        None => (s, &[][..]),
    };
    if int.is_empty() || int.len() > 20 || !int.iter().all(u8::is_ascii_digit) {
        return None;
    }
    if s.contains(&b'.') && frac.is_empty() {
        return None;
    }
    if !frac.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let ms = int.iter().fold(0u128, |a, &d| a * 10 + u128::from(d - b'0'));
    let mut sub = 0u128;
    for i in 0..6 {
        sub = sub * 10 + frac.get(i).map_or(0, |&d| u128::from(d - b'0'));
    }
    Some((ms * 1_000_000 + sub, frac.len().min(255) as u8))
}

/// A hex number of at most 8 digits.
pub(crate) fn parse_hex(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 8 {
        return None;
    }
    s.iter().try_fold(0u32, |a, &c| Some(a << 4 | u32::from(hex_digit(c)?)))
}

/// A decimal number that fits u32.
pub(crate) fn parse_dec(s: &[u8]) -> Option<u32> {
    if s.is_empty() || s.len() > 10 || !s.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let v = s.iter().fold(0u64, |a, &d| a * 10 + u64::from(d - b'0'));
    u32::try_from(v).ok()
}

pub(crate) fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Up to `N` whitespace-separated tokens of a line; `count` says how many there were (it may
/// exceed `N`: the extra tokens are not kept).
pub(crate) struct Tokens<'a, const N: usize> {
    pub tok: [&'a [u8]; N],
    pub count: usize,
}

impl<'a, const N: usize> Tokens<'a, N> {
    pub fn new(line: &'a [u8]) -> Self {
        let mut tok: [&[u8]; N] = [&[]; N];
        let mut count = 0;
        let mut i = 0;
        while i < line.len() {
            while i < line.len() && line[i].is_ascii_whitespace() {
                i += 1;
            }
            let s = i;
            while i < line.len() && !line[i].is_ascii_whitespace() {
                i += 1;
            }
            if s < i {
                if count < N {
                    tok[count] = &line[s..i];
                }
                count += 1;
            }
        }
        Self { tok, count }
    }

    /// Token `i`, empty if absent.
    pub fn get(&self, i: usize) -> &'a [u8] {
        if i < self.count.min(N) {
            self.tok[i]
        } else {
            &[]
        }
    }
}

/// Line splitting over the input queue, bounded by [`MAX_LINE`].
#[derive(Debug, Default)]
pub(crate) struct Lines {
    pub buf: InBuf,
    /// Number of the line last returned (1-based).
    pub line_no: u64,
    /// Inside a line longer than MAX_LINE (already reported): drop bytes up to its newline.
    discarding: bool,
}

/// A complete line in `buf.avail()`: its content is `[..content]`, `consume` bytes with its
/// newline.
pub(crate) struct LineSpan {
    pub content: usize,
    pub consume: usize,
}

impl Lines {
    /// The next complete line, an error for an overlong one, or None when more input is needed
    /// (or the input has ended).
    pub fn next_line(&mut self) -> Option<Result<LineSpan, LogError>> {
        loop {
            let avail = self.buf.avail();
            match avail.iter().position(|&c| c == b'\n') {
                Some(nl) => {
                    if self.discarding {
                        self.discarding = false;
                        self.buf.consume(nl + 1);
                        continue;
                    }
                    self.line_no += 1;
                    if nl > MAX_LINE {
                        self.buf.consume(nl + 1);
                        return Some(Err(self.too_long()));
                    }
                    let content = if nl > 0 && avail[nl - 1] == b'\r' { nl - 1 } else { nl };
                    return Some(Ok(LineSpan { content, consume: nl + 1 }));
                }
                None if self.discarding => {
                    let n = avail.len();
                    self.buf.consume(n);
                    return None;
                }
                None if avail.len() > MAX_LINE => {
                    self.line_no += 1;
                    self.discarding = true;
                    let n = avail.len();
                    self.buf.consume(n);
                    return Some(Err(self.too_long()));
                }
                None if self.buf.eof && !avail.is_empty() => {
                    // The last line, without a newline.
                    self.line_no += 1;
                    let n = avail.len();
                    let content = if avail[n - 1] == b'\r' { n - 1 } else { n };
                    return Some(Ok(LineSpan { content, consume: n }));
                }
                None => return None,
            }
        }
    }

    fn too_long(&self) -> LogError {
        LogError::new(
            Location::Line(self.line_no),
            LogErrorKind::TooLarge {
                what: "a text line",
                size: MAX_LINE as u64 + 1,
                max: MAX_LINE as u64,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_exact() {
        assert_eq!(parse_decimal(b"1700000000.000100"), Some((1_700_000_000, 100_000, 6)));
        assert_eq!(parse_decimal(b"0.123456789"), Some((0, 123_456_789, 9)));
        assert_eq!(parse_decimal(b"3"), Some((3, 0, 0)));
        assert_eq!(parse_decimal(b"1.1234567891"), Some((1, 123_456_789, 10)));
        for bad in [&b""[..], b".5", b"5.", b"1.2.3", b"-1.0", b"1e3", b"12345678901234567890"] {
            assert_eq!(parse_decimal(bad), None, "{bad:?}");
        }
        assert_eq!(parse_millis(b"1059.900"), Some((1_059_900_000, 3)));
        assert_eq!(parse_millis(b"1841"), Some((1_841_000_000, 0)));
        assert_eq!(parse_millis(b"0.0000019"), Some((1, 7)));
        assert_eq!(parse_millis(b"1."), None);
        assert_eq!(parse_hex(b"1FFFFFFF"), Some(0x1FFF_FFFF));
        assert_eq!(parse_hex(b"123456789"), None);
        assert_eq!(parse_dec(b"4294967296"), None);
    }

    #[test]
    fn lines_are_bounded() {
        let mut l = Lines::default();
        l.buf.push(b"ab\r\ncd");
        let s = l.next_line().unwrap().unwrap();
        assert_eq!(&l.buf.avail()[..s.content], b"ab");
        l.buf.consume(s.consume);
        assert!(l.next_line().is_none());
        l.buf.push(&vec![b'x'; MAX_LINE]);
        assert!(matches!(l.next_line(), Some(Err(e)) if e.at == Location::Line(2)));
        l.buf.push(b"yyy\nok\n");
        let s = l.next_line().unwrap().unwrap();
        assert_eq!(&l.buf.avail()[..s.content], b"ok");
        assert_eq!(l.line_no, 3);
    }
}
