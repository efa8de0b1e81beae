//! A candump log read as a stream: frames in batches from any `Read`, through a fixed buffer,
//! so memory stays bounded whatever the log's size (an hour of 4-corner driving at 1 kHz is
//! 2.3 GB of text). Lines are parsed as bytes by [`crate::codec::candump::parse_line_bytes`]
//! (a line that is not UTF-8 is a malformed line); blank lines are skipped as in
//! [`crate::codec::candump::records`], and line numbers count every line. An error is raised
//! after the frames of the lines before it were delivered. Memory: the buffer
//! ([`READ_CHUNK_BYTES`], more only for a line longer than that) and one batch.

use std::io::{self, Read};
use std::time::Duration;

use crate::codec::candump::{self, LineError, TimestampCache};
use crate::codec::frame::Frame;
use crate::gateway::event::TimedFrame;
use crate::shell::formats::line_chunks::{lines, ChunkError, LineChunks};

/// Bytes read per fill (through [`LineChunks`]; the buffer grows only for a longer line, up to
/// [`MAX_LINE_BYTES`]);
/// one fill is one batch of about 11 000 frames.
pub const READ_CHUNK_BYTES: usize = 1 << 19;
/// Longest line accepted, bytes: a candump line of a 64-byte CAN FD frame is under 200.
pub const MAX_LINE_BYTES: usize = 1 << 16;

/// Why a log could not be read to its end.
#[derive(Debug, thiserror::Error)]
pub enum LogReadError {
    /// The operating system failed the read.
    #[error("read failed: {0}")]
    Io(#[from] io::Error),
    /// A malformed line.
    #[error(transparent)]
    Line(#[from] LineError),
    /// A line longer than [`MAX_LINE_BYTES`].
    #[error("line {line}: longer than {MAX_LINE_BYTES} bytes (expected a candump -L log line)")]
    TooLong {
        /// 1-based line number.
        line: usize,
    },
}

/// Reads frames from a candump log; see the module docs.
#[derive(Debug)]
pub struct LogReader<R> {
    chunks: LineChunks<R>,
    /// Lines consumed so far.
    line_no: usize,
    /// Bytes of the log consumed (parsed) so far.
    consumed: u64,
    /// The last timestamp read (the frames of one sample share it).
    timestamps: TimestampCache,
}

impl<R: Read> LogReader<R> {
    /// A reader over `src`.
    pub fn new(src: R) -> Self {
        Self {
            chunks: LineChunks::new(src, READ_CHUNK_BYTES, 0, Some(MAX_LINE_BYTES)),
            line_no: 0,
            consumed: 0,
            timestamps: TimestampCache::default(),
        }
    }

    /// Bytes of the log parsed so far (for a progress bar).
    pub fn bytes_consumed(&self) -> u64 {
        self.consumed
    }

    /// Clear `out` and parse the next frames into it: every complete line of one buffer fill.
    /// `Ok(false)` when the log has ended (`out` may still hold its last frames); an error
    /// ends the log, after the frames before the bad line, which `out` holds.
    pub fn next_batch(&mut self, out: &mut Vec<TimedFrame>) -> Result<bool, LogReadError> {
        out.clear();
        self.next_frames(|t, frame| out.push(TimedFrame { t, frame: *frame }))
    }

    /// [`LogReader::next_batch`] without the batch: each frame of the next buffer fill (at
    /// least one, unless the log has ended) goes to `each` with its time, straight from the
    /// parsed line (replay checks it there, so the frame is never copied).
    pub fn next_frames(
        &mut self,
        mut each: impl FnMut(Duration, &Frame),
    ) -> Result<bool, LogReadError> {
        loop {
            let region = match self.chunks.next_region() {
                Ok(Some(region)) => region,
                Ok(None) => return Ok(false),
                Err(ChunkError::Io(e)) => return Err(e.into()),
                Err(ChunkError::LineTooLong) => {
                    return Err(LogReadError::TooLong { line: self.line_no + 1 });
                }
            };
            self.consumed += region.len() as u64;
            let buf = self.chunks.buf();
            let mut delivered = false;
            for (from, to) in lines(buf, region) {
                self.line_no += 1;
                let line = &buf[from..to];
                // The common shape straight to a frame (no record returned through memory).
                if let Some(c) = candump::scan_classic_cached(line, &mut self.timestamps) {
                    if let Ok(frame) = Frame::classic_padded(c.id, c.data, c.len) {
                        each(Duration::new(c.timestamp.secs, c.timestamp.nanos), &frame);
                        delivered = true;
                        continue;
                    }
                }
                if let Some(rec) = candump::parse_line_bytes(line, self.line_no)? {
                    each(Duration::new(rec.timestamp.secs, rec.timestamp.nanos), &rec.frame);
                    delivered = true;
                }
            }
            if delivered {
                return Ok(true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shell::formats::line_chunks::Trickle;

    fn read_all(data: &[u8], step: usize) -> (Vec<TimedFrame>, Option<String>) {
        let mut r = LogReader::new(Trickle { data, step });
        let (mut all, mut buf) = (Vec::new(), Vec::new());
        loop {
            let more = r.next_batch(&mut buf);
            all.extend_from_slice(&buf);
            match more {
                Ok(true) => {}
                Ok(false) => return (all, None),
                Err(e) => return (all, Some(e.to_string())),
            }
        }
    }

    const LOG: &str = "(1.000001) vcan0 110#0102\n\n(1.000002) vcan0 111#03\r\n  \n\
                       (2.5) can1 12345678#DEADBEEF R\n(3.000000) vcan0 112#";

    #[test]
    fn same_frames_as_whole_text_parsing_at_any_cut() {
        let want: Vec<TimedFrame> = candump::records(LOG)
            .map(|r| {
                let r = r.unwrap();
                TimedFrame { t: Duration::new(r.timestamp.secs, r.timestamp.nanos), frame: r.frame }
            })
            .collect();
        assert_eq!(want.len(), 4);
        for step in [1, 2, 3, 7, 64, 1 << 20] {
            let (got, err) = read_all(LOG.as_bytes(), step);
            assert_eq!(err, None, "step {step}");
            assert_eq!(got, want, "step {step}");
        }
    }

    #[test]
    fn errors_name_the_line_after_the_frames_before_it() {
        let bad = format!("{LOG}\n(4.0) vcan0 110#ZZ\n(5.0) vcan0 110#00\n");
        let (got, err) = read_all(bad.as_bytes(), 5);
        assert_eq!(got.len(), 4);
        let want = candump::records(&bad).find_map(|r| r.err()).unwrap().to_string();
        assert_eq!(err.as_deref(), Some(want.as_str()));
        assert!(want.starts_with("line 7:"), "{want}");
        let mut bytes = LOG.as_bytes().to_vec();
        bytes.extend_from_slice(b"\n(4.0) vcan0 110#00 \xff\n");
        for step in [1, 3, 1 << 20] {
            let (got, err) = read_all(&bytes, step);
            assert_eq!(got.len(), 4, "step {step}");
            assert_eq!(err.as_deref(), Some("line 7: the line is not UTF-8 text"), "step {step}");
        }
        let long = vec![b'x'; MAX_LINE_BYTES + 10];
        let (_, err) = read_all(&long, 1 << 20);
        assert!(err.unwrap().starts_with("line 1: longer than"));
    }
}
