//! Arbitrary bytes as an ASC file: no panic, the same records in any chunking, and every
//! record written by AscWriter reads back as the same frame.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::logs::asc::{AscReader, AscTime, AscWriter};
use roadmu::codec::logs::StreamReader;

#[path = "log_common.rs"]
mod log_common;

fuzz_target!(|data: &[u8]| {
    let recs = log_common::check_chunking(|| StreamReader::Asc(AscReader::with_time(AscTime::Relative)), data);
    // Absolute times (the header date path) in one push.
    let _ = log_common::read(StreamReader::Asc(AscReader::new()), data, &[]);
    let Some(first) = recs.first() else { return };
    let mut w = AscWriter::new(first.timestamp);
    let mut out = Vec::new();
    w.header(&mut out);
    for r in &recs {
        w.write(r, &mut out);
    }
    w.finish(&mut out);
    let back = log_common::read(StreamReader::Asc(AscReader::new()), &out, &[]);
    assert_eq!(back.len(), recs.len(), "written ASC reads back a different count");
    // Times read back exactly as written when the start's date is one the header can hold.
    let start = first.timestamp.as_nanos() - first.timestamp.as_nanos() % 1_000_000;
    let dated = first.timestamp.secs < 253_402_300_800;
    for (b, r) in back.iter().zip(&recs) {
        let b = b.as_ref().expect("written ASC reads back");
        if !r.frame.flags.error {
            assert_eq!(b.frame, r.frame);
            assert_eq!(b.channel, r.channel.max(1));
        }
        if dated {
            assert_eq!(b.timestamp.as_nanos(), r.timestamp.as_nanos().max(start));
        }
    }
});
