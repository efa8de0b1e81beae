//! A zlib (RFC 1950) stream inflater over slices: miniz_oxide's streaming state, reset per
//! stream (a BLF log container, an MDF4 DZ block), never given more output room than the
//! caller's bounded buffer.

use miniz_oxide::inflate::stream::{inflate, InflateState};
use miniz_oxide::{DataFormat, MZError, MZFlush, MZStatus};

/// Progress of one [`Inflater::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Progress {
    pub consumed: usize,
    pub written: usize,
    /// The zlib stream has ended (its checksum was verified).
    pub done: bool,
}

/// Corrupt data: what was decoded before it (`written` bytes of the output) and what is wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Corrupt {
    pub written: usize,
    pub msg: &'static str,
}

pub(crate) struct Inflater {
    state: Box<InflateState>,
}

impl std::fmt::Debug for Inflater {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Inflater")
    }
}

impl Default for Inflater {
    fn default() -> Self {
        Self { state: InflateState::new_boxed(DataFormat::Zlib) }
    }
}

impl Inflater {
    /// Start a new zlib stream.
    pub fn reset(&mut self) {
        self.state.reset(DataFormat::Zlib);
    }

    /// Inflate what `input` allows into `out`. `Err` names the corruption (and keeps the
    /// count of good bytes written before it, so that a caller can use them whatever the
    /// input's chunking was).
    pub fn step(&mut self, input: &[u8], out: &mut [u8]) -> Result<Progress, Corrupt> {
        if out.is_empty() {
            return Ok(Progress { consumed: 0, written: 0, done: false });
        }
        let r = inflate(&mut self.state, input, out, MZFlush::None);
        match r.status {
            Ok(MZStatus::StreamEnd) => {
                Ok(Progress { consumed: r.bytes_consumed, written: r.bytes_written, done: true })
            }
            Ok(_) => {
                Ok(Progress { consumed: r.bytes_consumed, written: r.bytes_written, done: false })
            }
            // No progress possible: more input is needed (not corruption).
            Err(MZError::Buf) => {
                Ok(Progress { consumed: r.bytes_consumed, written: r.bytes_written, done: false })
            }
            Err(MZError::Data) => {
                Err(Corrupt { written: r.bytes_written, msg: "invalid deflate data or checksum" })
            }
            Err(_) => {
                Err(Corrupt { written: r.bytes_written, msg: "the zlib stream cannot continue" })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inflates_in_small_pieces_and_detects_corruption() {
        let plain: Vec<u8> = (0..5000u32).map(|i| (i * 7 % 251) as u8).collect();
        let z = miniz_oxide::deflate::compress_to_vec_zlib(&plain, 6);
        let mut inf = Inflater::default();
        let (mut got, mut pos) = (Vec::new(), 0);
        let mut out = [0u8; 37];
        loop {
            let end = (pos + 11).min(z.len());
            let p = inf.step(&z[pos..end], &mut out).unwrap();
            pos += p.consumed;
            got.extend_from_slice(&out[..p.written]);
            if p.done {
                break;
            }
        }
        assert_eq!(got, plain);
        let mut bad = z.clone();
        let n = bad.len();
        bad[n - 1] ^= 0xFF; // the Adler-32 checksum
        inf.reset();
        let mut big = vec![0u8; 10_000];
        let r = inf.step(&bad, &mut big);
        assert!(r.is_err(), "{r:?}");
    }
}
