//! A full replay of a 60 s 4-corner drive at 1 kHz inputs (`cargo bench --bench replay`): the
//! candump log (840 000 frames, 39 MB, built in memory from the plant simulator beforehand) is
//! read, parsed, run through the engine and written as est.csv into memory — everything
//! `roadmu replay` does except the file system. The target is one hour in ≤ 2 s, i.e.
//! ≤ 33 ms for this minute.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use roadmu::shell::cmd::replay;
use roadmu::shell::config::Config;
use roadmu::shell::frame_check::FrameChecker;
use roadmu::shell::log_reader::LogReader;
use roadmu::shell::sim::{self, load_scenario, SimSpec};

fn bench(c: &mut Criterion) {
    let cfg = Config::builtin().expect("built-in config");
    let sc = load_scenario(Some("motorway_class_a")).expect("built-in scenario");
    let mut spec = SimSpec::from_scenario(&sc, &cfg, true).expect("scenario");
    spec.duration_s = 60.0;
    let log = sim::candump_log(&spec, &cfg, 1_700_000_000).expect("plant");
    let frames = log.iter().filter(|&&b| b == b'\n').count() as u64;
    let mut est = Vec::with_capacity(40 << 20);
    let mut g = c.benchmark_group("replay");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.throughput(Throughput::Elements(frames));
    g.bench_function("60 s drive, 4 corners, 1 kHz (840 k frames)", |b| {
        b.iter(|| {
            est.clear();
            let s = replay::replay(&log[..], log.len() as u64, cfg.clone(), &mut est, None, None)
                .expect("replay");
            assert_eq!(s.frames, frames);
        })
    });
    // The reader thread's stage alone: parse every line and check (decode, E2E, convert)
    // every frame, as replay's reader does.
    let mut values = Vec::with_capacity(1 << 20);
    g.bench_function("read + check stage (840 k frames)", |b| {
        b.iter(|| {
            let mut reader = LogReader::new(&log[..]);
            let mut checker = FrameChecker::new(&cfg);
            let mut n = 0u64;
            loop {
                values.clear();
                let more = reader
                    .next_frames(|_, frame| {
                        let checked = checker.check(frame, &mut values);
                        n += u64::from(checked.values_ok);
                    })
                    .expect("log");
                if !more {
                    break;
                }
            }
            assert_eq!(n, frames);
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
