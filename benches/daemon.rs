//! The daemon's cost per 1 kHz sample at four corners: 14 input frames (decode, E2E check,
//! qualifiers, range checks, sample assembly, one four-corner observer step) plus one tick
//! (timeouts, due outputs encoded with counter and CRC). At 1 kHz, ns per sample / 10⁴ is the
//! percentage of one core the daemon core needs.
//!
//!     cargo bench --bench daemon

use std::time::Duration;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use roadmu::codec::frame::Frame;
use roadmu::gateway::input_encoder::InputEncoder;
use roadmu::gateway::machine::{Gateway, NoTap};
use roadmu::shell::bus::membus::MemorySink;
use roadmu::shell::sim::{load_scenario, SimFrames, SimSpec, TruthQueue};

fn bench(c: &mut Criterion) {
    let cfg = roadmu::shell::config::builtin().expect("built-in config");
    // Two seconds of scenario 1 with sensor noise: realistic values, E2E counters running.
    let sc = load_scenario(None).expect("built-in scenario");
    let mut spec = SimSpec::from_scenario(&sc, &cfg, true).expect("scenario");
    spec.duration_s = 2.0;
    let truth = TruthQueue::default();
    let frames: Vec<(Duration, Frame)> =
        SimFrames::new(&spec, &cfg, truth).expect("plant").map(|f| (f.t, f.frame)).collect();
    let per_sample = InputEncoder::new(&cfg).len();
    let mut samples: Vec<&[(Duration, Frame)]> = frames.chunks(per_sample).collect();
    // A whole number of P01 counter periods (15), so the alive counters run on across a wrap.
    samples.truncate(samples.len() / 15 * 15);
    let mut engine = Gateway::new(cfg.clone());
    let mut sink = MemorySink::new();
    let mut i = 0usize;
    // Time keeps increasing across iterations (each pass over the log is shifted by its length)
    // so qualifiers never time out and E2E counters wrap as on a live bus.
    let span = Duration::from_millis(samples.len() as u64);
    let mut offset = Duration::ZERO;
    c.bench_function("daemon: one 1 kHz sample, 4 corners (14 frames + tick)", |b| {
        b.iter(|| {
            let s = samples[i];
            for (t, f) in s {
                engine.on_frame(*t + offset, black_box(f), &mut sink, &mut NoTap);
            }
            engine.on_tick(s[0].0 + offset + Duration::from_micros(500), &mut sink, &mut NoTap);
            sink.sent.clear();
            i += 1;
            if i == samples.len() {
                i = 0;
                offset += span;
            }
        })
    });
    assert_eq!(engine.counters().frames_dropped(), 0, "the bench must measure the good path");
}

criterion_group!(benches, bench);
criterion_main!(benches);
