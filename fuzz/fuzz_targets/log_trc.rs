//! Arbitrary bytes as a TRC file: no panic, the same records in any chunking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::logs::trc::TrcReader;
use roadmu::codec::logs::StreamReader;

#[path = "log_common.rs"]
mod log_common;

fuzz_target!(|data: &[u8]| {
    let _ = log_common::check_chunking(|| StreamReader::Trc(TrcReader::new()), data);
});
