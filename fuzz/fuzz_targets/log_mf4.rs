//! Arbitrary bytes as an MDF4 file: the random-access reader never panics, never asks for a
//! range it was not asked before without progress (bounded steps), and ends. The first byte
//! picks the shape: the bytes as a whole file, or after a valid identification block.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::logs::mf4::{Mf4Reader, Step, MAX_META_BLOCK, MAX_TRANSPOSED};

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else { return };
    let file = if mode % 2 == 0 {
        rest.to_vec()
    } else {
        let mut f = vec![0u8; 64];
        f[..8].copy_from_slice(b"MDF     ");
        f[8..16].copy_from_slice(b"4.10    ");
        f[28..30].copy_from_slice(&410u16.to_le_bytes());
        f.extend_from_slice(rest);
        f
    };
    let mut r = Mf4Reader::new();
    let mut needs = 0u32;
    loop {
        match r.next_step() {
            Step::Record(_) | Step::Error(_) => {}
            Step::Need { offset, len } => {
                needs += 1;
                assert!(needs < 1_000_000, "no end");
                assert!(len as u64 <= MAX_META_BLOCK.max(2 * MAX_TRANSPOSED), "asked for {len} bytes");
                let a = usize::try_from(offset).unwrap_or(usize::MAX).min(file.len());
                let b = a.saturating_add(len).min(file.len());
                r.provide(offset, &file[a..b]);
            }
            Step::End => break,
        }
    }
});
