//! A line-oriented stream read in large chunks: each call hands out a region of whole lines
//! inside one reused buffer, so callers split and parse lines in place (no copy per line, no
//! allocation per line) and memory stays bounded by the chunk size and the longest line.
//!
//! The buffer keeps `slack` readable bytes after every region, so a caller may read a fixed
//! number of bytes past a short line (fixed-size block copies) without a bounds test per byte.
//! A line longer than the free space makes the buffer grow (doubling); with a line limit, a
//! line longer than the limit is an error instead, after which [`LineChunks::skip_line`] drops
//! that line so reading can go on.

use std::io::{self, Read};

/// Why no region could be handed out.
#[derive(Debug)]
pub enum ChunkError {
    /// The operating system failed the read.
    Io(io::Error),
    /// A line (the one after the regions handed out so far) is longer than the limit.
    LineTooLong,
}

impl From<io::Error> for ChunkError {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// Reads whole lines in chunks; see the module docs.
#[derive(Debug)]
pub struct LineChunks<R> {
    src: R,
    /// `buf[..len - slack]` is the data area; unconsumed bytes are `buf[start..end]`.
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
    chunk: usize,
    slack: usize,
    max_line: Option<usize>,
    /// `buf[start..end]` may hold whole lines already (after [`LineChunks::skip_line`]).
    rescan: bool,
}

impl<R: Read> LineChunks<R> {
    /// Read `src` about `chunk` bytes at a time, with `slack` bytes (of no particular value)
    /// readable after each region; `max_line` limits the length of one line (None: no limit).
    pub fn new(src: R, chunk: usize, slack: usize, max_line: Option<usize>) -> Self {
        Self {
            src,
            buf: vec![0; chunk + slack],
            start: 0,
            end: 0,
            eof: false,
            chunk: chunk.max(2),
            slack,
            max_line,
            rescan: false,
        }
    }

    /// The next region of whole lines, as `start..end` of [`LineChunks::buf`]: every line in
    /// it ends with `\n` except, at the end of the stream, a last line without one. At least
    /// one read happens per call (more only while no line is complete). Ok(None) when the
    /// stream has ended. The region stays valid until the next call.
    pub fn next_region(&mut self) -> Result<Option<std::ops::Range<usize>>, ChunkError> {
        loop {
            if std::mem::take(&mut self.rescan) {
                if let Some(p) = memchr::memrchr(b'\n', &self.buf[self.start..self.end]) {
                    let region = self.start..self.start + p + 1;
                    self.start = region.end;
                    return Ok(Some(region));
                }
            }
            if self.eof {
                if self.start == self.end {
                    return Ok(None);
                }
                let region = self.start..self.end;
                self.start = self.end;
                return Ok(Some(region));
            }
            if self.start > 0 {
                self.buf.copy_within(self.start..self.end, 0);
                self.end -= self.start;
                self.start = 0;
            }
            if self.buf.len() - self.slack - self.end < self.chunk / 2 {
                let grown = self.buf.len() * 2;
                self.buf.resize(grown, 0);
            }
            let cap = self.buf.len() - self.slack;
            let n = match self.src.read(&mut self.buf[self.end..cap]) {
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e.into()),
            };
            if n == 0 {
                self.eof = true;
                continue;
            }
            let searched_from = self.end;
            self.end += n;
            match memchr::memrchr(b'\n', &self.buf[searched_from..self.end]) {
                Some(p) => {
                    let region = self.start..searched_from + p + 1;
                    self.start = region.end;
                    return Ok(Some(region));
                }
                None if self.max_line.is_some_and(|m| self.end - self.start > m) => {
                    return Err(ChunkError::LineTooLong);
                }
                None => {}
            }
        }
    }

    /// After [`ChunkError::LineTooLong`]: drop that line, up to and including its `\n` (or to
    /// the end of the stream), reading on as far as needed without growing the buffer; the
    /// next region starts at the line after it. Returns the bytes dropped.
    pub fn skip_line(&mut self) -> io::Result<u64> {
        let mut dropped = 0u64;
        loop {
            if let Some(p) = memchr::memchr(b'\n', &self.buf[self.start..self.end]) {
                dropped += (p + 1) as u64;
                self.start += p + 1;
                self.rescan = true;
                return Ok(dropped);
            }
            dropped += (self.end - self.start) as u64;
            self.start = 0;
            self.end = 0;
            if self.eof {
                return Ok(dropped);
            }
            let cap = self.buf.len() - self.slack;
            match self.src.read(&mut self.buf[..cap]) {
                Ok(0) => self.eof = true,
                Ok(n) => self.end = n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// The buffer the regions index; at least `slack` bytes follow every region.
    pub fn buf(&self) -> &[u8] {
        &self.buf
    }
}

/// The lines of a region as `(start, end)` offsets into `buf` (without the `\n`); a last piece
/// without `\n` counts as a line when it is not empty.
pub fn lines(
    buf: &[u8],
    region: std::ops::Range<usize>,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    let base = region.start;
    let bytes = &buf[region];
    let mut from = 0;
    let mut newlines = memchr::memchr_iter(b'\n', bytes);
    std::iter::from_fn(move || match newlines.next() {
        Some(nl) => {
            let line = (base + from, base + nl);
            from = nl + 1;
            Some(line)
        }
        None if from < bytes.len() => {
            let line = (base + from, base + bytes.len());
            from = bytes.len();
            Some(line)
        }
        None => None,
    })
}

/// A `Read` that hands out at most `step` bytes per call, to cut lines at every offset.
#[cfg(test)]
#[derive(Debug)]
pub(crate) struct Trickle<'a> {
    pub(crate) data: &'a [u8],
    pub(crate) step: usize,
}

#[cfg(test)]
impl Read for Trickle<'_> {
    fn read(&mut self, out: &mut [u8]) -> io::Result<usize> {
        let n = self.step.min(out.len()).min(self.data.len());
        out[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_lines(
        data: &[u8],
        step: usize,
        chunk: usize,
        max: Option<usize>,
    ) -> Result<Vec<Vec<u8>>, String> {
        let mut r = LineChunks::new(Trickle { data, step }, chunk, 8, max);
        let mut out = Vec::new();
        loop {
            match r.next_region() {
                Ok(Some(region)) => {
                    assert!(r.buf().len() >= region.end + 8, "slack after the region");
                    for (a, b) in lines(r.buf(), region) {
                        out.push(r.buf()[a..b].to_vec());
                    }
                }
                Ok(None) => return Ok(out),
                Err(ChunkError::LineTooLong) => return Err("too long".into()),
                Err(ChunkError::Io(e)) => return Err(e.to_string()),
            }
        }
    }

    #[test]
    fn every_cut_gives_the_same_lines() {
        let text = b"a\n\nbcd\r\nlonger line here\nlast without newline";
        let want: Vec<Vec<u8>> = text.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
        for step in [1, 2, 3, 7, 64] {
            for chunk in [2, 3, 5, 16, 1024] {
                assert_eq!(all_lines(text, step, chunk, None).unwrap(), want, "{step} {chunk}");
            }
        }
        let mut ends_in_newline = text.to_vec();
        ends_in_newline.push(b'\n');
        assert_eq!(all_lines(&ends_in_newline, 3, 4, None).unwrap(), want);
        assert_eq!(all_lines(b"", 3, 4, None).unwrap(), Vec::<Vec<u8>>::new());
    }

    #[test]
    fn lines_grow_the_buffer_or_hit_the_limit() {
        let long = [vec![b'x'; 10_000], b"\nshort\n".to_vec()].concat();
        let got = all_lines(&long, 100, 64, None).unwrap();
        assert_eq!(got, [vec![b'x'; 10_000], b"short".to_vec()]);
        assert_eq!(all_lines(&long, 100, 64, Some(5_000)), Err("too long".into()));
        assert_eq!(all_lines(&long, 100, 64, Some(10_000)).unwrap(), got);
    }

    /// Every line, with each line over `max` bytes skipped and counted as `b"<skipped N>"`.
    fn lines_skipping(data: &[u8], step: usize, chunk: usize, max: usize) -> Vec<Vec<u8>> {
        let mut r = LineChunks::new(Trickle { data, step }, chunk, 8, Some(max));
        let mut out = Vec::new();
        loop {
            match r.next_region() {
                Ok(Some(region)) => {
                    for (a, b) in lines(r.buf(), region) {
                        out.push(r.buf()[a..b].to_vec());
                    }
                }
                Ok(None) => return out,
                Err(ChunkError::LineTooLong) => {
                    let n = r.skip_line().unwrap();
                    out.push(format!("<skipped {n}>").into_bytes());
                }
                Err(ChunkError::Io(e)) => panic!("{e}"),
            }
        }
    }

    #[test]
    fn a_skipped_long_line_keeps_the_lines_around_it() {
        let mut data = b"first\nsecond\n".to_vec();
        data.extend_from_slice(&[0u8; 300]);
        data.extend_from_slice(b"\nthird\nfourth\n");
        data.extend_from_slice(&[b'x'; 100]);
        data.extend_from_slice(b"\nfifth\n");
        data.extend_from_slice(&[0u8; 500]);
        let want: Vec<Vec<u8>> = [
            &b"first"[..],
            b"second",
            b"<skipped 301>",
            b"third",
            b"fourth",
            b"<skipped 101>",
            b"fifth",
            b"<skipped 500>",
        ]
        .iter()
        .map(|l| l.to_vec())
        .collect();
        // Reads of at most 13 bytes: every long line (≥ 100 bytes) has a read without its end
        // after 50 of its bytes, where the limit is checked (a longer line that ends inside
        // one read is handed out whole, for the caller to reject).
        for step in [1, 3, 7, 13] {
            for chunk in [64, 128, 1024] {
                assert_eq!(lines_skipping(&data, step, chunk, 50), want, "{step} {chunk}");
            }
        }
    }
}
