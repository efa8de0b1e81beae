//! Arbitrary bytes: format detection never panics, and the bytes read by the reader of the
//! format detected (if any) never panic either.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::logs::{detect, LogFormat, StreamReader};

fuzz_target!(|data: &[u8]| {
    let Ok(format) = detect(data) else { return };
    if let Some(mut r) = StreamReader::new(format) {
        r.push(data);
        r.finish();
        while r.next_record().is_some() {}
    } else {
        assert!(matches!(format, LogFormat::Candump | LogFormat::Mf4));
    }
});
