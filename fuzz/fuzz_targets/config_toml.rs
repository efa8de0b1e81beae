//! Configuration loading with arbitrary text: never panics; an invalid file gives errors that
//! each name a key (or the whole file); a valid one builds a gateway that takes a tick. Seeded
//! with the shipped configs, whose keys the fuzzer then mutates.
#![no_main]

use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use roadmu::gateway::counters::Counters;
use roadmu::gateway::event::Sink;
use roadmu::gateway::machine::{Gateway, NoTap};
use roadmu::shell::config::{validate, Files};

struct Null;

impl Sink for Null {
    fn send(&mut self, _: &roadmu::codec::frame::Frame, c: &mut Counters) {
        c.tx_frames += 1;
    }
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match validate(text, "fuzz.toml", &Files::Builtin) {
        Ok(cfg) => {
            let mut gw = Gateway::new(cfg);
            gw.on_tick(Duration::from_secs(1), &mut Null, &mut NoTap);
        }
        Err(e) => {
            let report = e.to_string();
            assert!(report.contains("fuzz.toml"), "the error names the file: {report}");
        }
    }
});
