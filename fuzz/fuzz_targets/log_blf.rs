//! Arbitrary bytes as a BLF file: no panic, the same records in any chunking, and what the
//! reader gives written by BlfWriter reads back the same. The first byte picks the shape:
//! the bytes as a whole file, after a valid file header (top-level objects), or zlib-compressed
//! into one log container (the inner object parser).
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::logs::blf::{BlfReader, BlfWriter};
use roadmu::codec::logs::StreamReader;

#[path = "log_common.rs"]
mod log_common;

fn header() -> Vec<u8> {
    let mut h = vec![0u8; 144];
    h[0..4].copy_from_slice(b"LOGG");
    h[4..8].copy_from_slice(&144u32.to_le_bytes());
    h
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else { return };
    let file = match mode % 3 {
        0 => rest.to_vec(),
        1 => {
            let mut f = header();
            f.extend_from_slice(rest);
            f
        }
        _ => {
            let z = miniz_oxide::deflate::compress_to_vec_zlib(rest, 1);
            let mut f = header();
            let size = 32 + z.len() as u32;
            f.extend_from_slice(b"LOBJ");
            f.extend_from_slice(&16u16.to_le_bytes());
            f.extend_from_slice(&1u16.to_le_bytes());
            f.extend_from_slice(&size.to_le_bytes());
            f.extend_from_slice(&10u32.to_le_bytes());
            f.extend_from_slice(&2u16.to_le_bytes());
            f.extend_from_slice(&[0; 6]);
            f.extend_from_slice(&(rest.len() as u32).to_le_bytes());
            f.extend_from_slice(&[0; 4]);
            f.extend_from_slice(&z);
            f
        }
    };
    let recs = log_common::check_chunking(|| StreamReader::Blf(BlfReader::new()), &file);
    if recs.is_empty() {
        return;
    }
    // 2 KiB containers: several per input, each compressed once (a compressor's set-up dominates).
    let mut w = BlfWriter::with_container_size(2048);
    let mut body = Vec::new();
    for r in &recs {
        w.write(r, &mut body);
    }
    let mut out = w.finish(&mut body).to_vec();
    out.extend_from_slice(&body);
    let back = log_common::read(StreamReader::Blf(BlfReader::new()), &out, &[]);
    assert_eq!(back.len(), recs.len(), "written BLF reads back a different count");
    let t0 = recs[0].timestamp.as_nanos();
    let start = t0 - t0 % 1_000_000;
    // The header's SYSTEMTIME holds years 1970-9999; offsets fit u64 ns.
    let dated = start > 0 && recs[0].timestamp.secs < 253_402_300_800;
    for (b, r) in back.iter().zip(&recs) {
        let b = b.as_ref().expect("written BLF reads back");
        assert_eq!((b.frame, b.channel), (r.frame, r.channel.max(1)));
        let off = r.timestamp.as_nanos().saturating_sub(start);
        if dated && off < u128::from(u64::MAX) {
            assert_eq!(b.timestamp.as_nanos(), start + off);
        }
    }
});
