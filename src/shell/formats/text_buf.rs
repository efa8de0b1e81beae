//! An append-only byte buffer for text formatted on a hot path (`est.csv` rows): the bytes are
//! written by index into room reserved beforehand and copied with a few fixed-size moves, so
//! appending a number costs no `memcpy` call, no capacity check per byte and no UTF-8 check.
//!
//! The backing `Vec` is kept zero-initialised up to its length (which is the capacity in use):
//! the text is `bytes[..len]`, the rest is room. Everything here is safe code; the writers in
//! [`crate::shell::formats::float_text`] reserve room with [`TextBuf::room`], write into it and commit the
//! bytes written with [`TextBuf::advance`].

use std::fmt;

/// Text being built; see the module docs.
#[derive(Debug, Clone, Default)]
pub struct TextBuf {
    bytes: Vec<u8>,
    len: usize,
}

impl TextBuf {
    /// An empty buffer with room for `capacity` bytes before it grows.
    pub fn with_capacity(capacity: usize) -> Self {
        TextBuf { bytes: vec![0; capacity], len: 0 }
    }

    /// The text written so far.
    #[inline]
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    /// Bytes written so far.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is written.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forget the text, keep the allocation.
    #[inline]
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Drop the text after the first `len` bytes (no-op if shorter).
    #[inline]
    pub fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    /// At least `n` writable bytes after the text (their content is unspecified); commit what is
    /// written there with [`TextBuf::advance`].
    #[inline(always)]
    pub fn room(&mut self, n: usize) -> &mut [u8] {
        if self.bytes.len() - self.len < n {
            self.grow(n);
        }
        &mut self.bytes[self.len..]
    }

    #[cold]
    fn grow(&mut self, n: usize) {
        let want = (self.len + n).max(2 * self.bytes.len()).max(64);
        self.bytes.resize(want, 0);
    }

    /// Make the first `n` bytes of the last [`TextBuf::room`] part of the text.
    #[inline(always)]
    pub fn advance(&mut self, n: usize) {
        debug_assert!(self.len + n <= self.bytes.len());
        self.len += n;
    }

    /// Append one byte.
    #[inline(always)]
    pub fn push(&mut self, b: u8) {
        self.room(1)[0] = b;
        self.len += 1;
    }

    /// Append `s`.
    #[inline(always)]
    pub fn push_bytes(&mut self, s: &[u8]) {
        put_short(self.room(s.len()), s);
        self.len += s.len();
    }

    /// Append a copy of the text's own bytes `from..to` (`to` ≤ [`TextBuf::len`]).
    #[inline]
    pub fn push_own(&mut self, from: usize, to: usize) {
        let n = to - from;
        if n <= 32 {
            // One fixed 32-byte move (memmove semantics, so the windows may overlap); the bytes
            // copied past `n` land in the room and are not committed. The source window ends
            // inside the buffer because the room after the text is ≥ 32 bytes.
            self.room(32);
            let at = self.len;
            self.bytes.copy_within(from..from + 32, at);
        } else {
            self.room(n);
            let at = self.len;
            self.bytes.copy_within(from..to, at);
        }
        self.len += n;
    }
}

impl fmt::Write for TextBuf {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.push_bytes(s.as_bytes());
        Ok(())
    }
}

/// Copy `src` to `dst[..src.len()]`: up to 64 bytes with two overlapping fixed-size moves of
/// 32, 16, 8, 4 or 2 bytes (or one byte) (no `memcpy` call), longer slices with `copy_from_slice`.
#[inline(always)]
pub fn put_short(dst: &mut [u8], src: &[u8]) {
    match src.len() {
        65.. => dst[..src.len()].copy_from_slice(src),
        32.. => put_pair::<32>(dst, src),
        16.. => put_pair::<16>(dst, src),
        8.. => put_pair::<8>(dst, src),
        4.. => put_pair::<4>(dst, src),
        2.. => put_pair::<2>(dst, src),
        1 => dst[0] = src[0],
        0 => {}
    }
}

/// `src` (K ≤ len ≤ 2K bytes) as its first and its last K bytes, which overlap.
#[inline(always)]
fn put_pair<const K: usize>(dst: &mut [u8], src: &[u8]) {
    let n = src.len();
    dst[..K].copy_from_slice(&src[..K]);
    dst[n - K..n].copy_from_slice(&src[n - K..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write as _;

    #[test]
    fn short_copies_of_every_length_are_exact() {
        let src: Vec<u8> = (0..100u8).map(|i| b'!' + i).collect();
        for n in 0..=src.len() {
            let mut dst = vec![b'.'; 120];
            put_short(&mut dst, &src[..n]);
            assert_eq!(&dst[..n], &src[..n], "n = {n}");
            assert!(dst[n..].iter().all(|&b| b == b'.'), "n = {n}: wrote past the end");
        }
    }

    #[test]
    fn appends_grow_and_copies_of_own_text_are_exact() {
        // Starts tiny, so every kind of append crosses a growth.
        let mut t = TextBuf::with_capacity(3);
        let mut want = String::new();
        for i in 0..300 {
            let piece = format!("{i}:{}", "x".repeat(i % 70));
            t.push_bytes(piece.as_bytes());
            want.push_str(&piece);
            let from = want.len() - piece.len();
            let to = want.len();
            t.push(b',');
            want.push(',');
            t.push_own(from, to);
            want.push_str(&want.clone()[from..to]);
            let _ = write!(t, "<{i}>");
            want.push_str(&format!("<{i}>"));
            assert_eq!(t.as_bytes(), want.as_bytes());
        }
        t.truncate(5);
        assert_eq!(t.as_bytes(), &want.as_bytes()[..5]);
        t.clear();
        assert!(t.is_empty());
        t.push_bytes(b"ok");
        assert_eq!((t.as_bytes(), t.len()), (&b"ok"[..], 2));
    }
}
