//! The bounded input queue of the streaming readers: pushed chunks in, consumed from the front.
//!
//! Holds what was pushed and not yet consumed. The readers consume every complete record
//! before asking for more, so between two pushes it holds at most one partial record (whose
//! size each reader bounds) plus the new chunk. The storage is reused: consumed bytes are
//! dropped by moving the rest to the front when that is cheap (less than half is left), so a
//! long file does not make it grow.

/// A byte queue with the file offset of its first byte.
#[derive(Debug, Default)]
pub(crate) struct InBuf {
    data: Vec<u8>,
    start: usize,
    /// File offset of `data[start]`.
    offset: u64,
    /// No more bytes will be pushed.
    pub eof: bool,
}

impl InBuf {
    pub fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start >= self.data.len() / 2 {
            self.data.drain(..self.start);
            self.start = 0;
        }
        self.data.extend_from_slice(bytes);
    }

    /// The unconsumed bytes.
    #[inline]
    pub fn avail(&self) -> &[u8] {
        &self.data[self.start..]
    }

    /// Drop `n` bytes from the front (at most what is there).
    #[inline]
    pub fn consume(&mut self, n: usize) {
        let n = n.min(self.data.len() - self.start);
        self.start += n;
        self.offset += n as u64;
        if self.start == self.data.len() {
            self.data.clear();
            self.start = 0;
        }
    }

    /// File offset of the first unconsumed byte.
    #[inline]
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Number of unconsumed bytes.
    #[inline]
    pub fn len(&self) -> usize {
        self.data.len() - self.start
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consumed_bytes_are_reclaimed_and_offsets_advance() {
        let mut b = InBuf::default();
        b.push(b"hello world");
        b.consume(6);
        assert_eq!(b.avail(), b"world");
        assert_eq!(b.offset(), 6);
        b.push(b"!");
        // More than half was consumed: the rest moved to the front.
        assert_eq!(b.data.len(), 6);
        assert_eq!(b.avail(), b"world!");
        b.consume(100);
        assert_eq!(b.len(), 0);
        assert_eq!(b.offset(), 12);
    }
}
