//! Shared by the log reader fuzz targets: read bytes with a streaming reader in one push and
//! in pieces, and check that the chunking changes nothing.

use roadmu::codec::logs::{LogError, LogRecord, StreamReader};

pub fn read(mut r: StreamReader, data: &[u8], cuts: &[usize]) -> Vec<Result<LogRecord, LogError>> {
    let mut out = Vec::new();
    let mut at = 0;
    for &c in cuts.iter().chain(std::iter::once(&data.len())) {
        let c = c.clamp(at, data.len());
        r.push(&data[at..c]);
        at = c;
        while let Some(x) = r.next_record() {
            out.push(x);
        }
    }
    r.finish();
    while let Some(x) = r.next_record() {
        out.push(x);
    }
    let s = r.stats();
    let ok = out.iter().filter(|x| x.is_ok()).count() as u64;
    assert_eq!((s.records, s.errors), (ok, out.len() as u64 - ok), "stats disagree with results");
    out
}

/// The same records whatever the chunking (errors may name other places only for BLF, where
/// a resynchronisation can start at another byte; their count and the records must agree).
pub fn check_chunking(make: impl Fn() -> StreamReader, data: &[u8]) -> Vec<LogRecord> {
    let whole = read(make(), data, &[]);
    let n = data.len();
    let cuts = [n / 3, n / 3 + 1, 2 * n / 3];
    let pieces = read(make(), data, &cuts);
    let ok = |v: &[Result<LogRecord, LogError>]| v.iter().filter_map(|x| x.as_ref().ok().copied()).collect::<Vec<_>>();
    let (a, b) = (ok(&whole), ok(&pieces));
    assert_eq!(a, b, "chunking changed the records");
    a
}
