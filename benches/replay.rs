//! A full replay of a 60 s 4-corner drive at 1 kHz inputs (`cargo bench --bench replay`): the
//! candump log (840 000 frames, 39 MB, built in memory from the plant simulator beforehand) is
//! read, parsed, run through the engine and written as est.csv into memory — everything
//! `roadmu replay` does except the file system. The target is one hour in ≤ 2 s, i.e.
//! ≤ 33 ms for this minute.
//!
//! `replay/read + check stage` is the reader thread's work alone (parse every line, check and
//! decode every frame). `estimates_csv/write_row` is the est.csv writer thread's work alone: the rows of a 10 s drive
//! (its own replay's est.csv, read back: the doubles are exactly the replay's) formatted into a
//! reused buffer, per row, in the default shortest and the `--decimals 6` layouts; beside them
//! the same rows through the `csv` crate's `Writer` (byte-identical output), to measure
//! whether the hand-written writer is still worth keeping.

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use roadmu::dynamics::observer::Estimate;
use roadmu::gateway::config::Config;
use roadmu::gateway::frame_check::FrameChecker;
use roadmu::shell::formats::estimates_csv::{self, Numbers};
use roadmu::shell::formats::float_text;
use roadmu::shell::formats::log_reader::LogReader;
use roadmu::shell::formats::text_buf::TextBuf;
use roadmu::shell::runtime::replay;
use roadmu::shell::sim::{self, load_scenario, SimSpec};

/// The built-in config and the candump log of a simulated motorway drive of `seconds`.
fn drive(seconds: f64) -> (Config, Vec<u8>) {
    let cfg = roadmu::shell::config::builtin().expect("built-in config");
    let sc = load_scenario(Some("motorway_class_a")).expect("built-in scenario");
    let mut spec = SimSpec::from_scenario(&sc, &cfg, true).expect("scenario");
    spec.duration_s = seconds;
    let log = sim::candump_log(&spec, &cfg, 1_700_000_000).expect("plant");
    (cfg, log)
}

fn bench(c: &mut Criterion) {
    let (cfg, log) = drive(60.0);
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

fn write_row(c: &mut Criterion) {
    let (cfg, log) = drive(10.0);
    let mut csv = Vec::new();
    replay::replay(&log[..], log.len() as u64, cfg, &mut csv, None, None).expect("replay");
    let table = estimates_csv::parse(std::str::from_utf8(&csv).expect("UTF-8")).expect("est.csv");
    let rows: Vec<Estimate<4>> = table
        .t_s
        .iter()
        .zip(&table.rows)
        .map(|(&t_s, r)| Estimate { t_s, corners: [r[0], r[1], r[2], r[3]], ..Default::default() })
        .collect();
    let mut out = TextBuf::default();
    let mut g = c.benchmark_group("estimates_csv");
    g.throughput(Throughput::Elements(rows.len() as u64));
    for (name, numbers) in
        [("write_row", Numbers::Shortest), ("write_row --decimals 6", Numbers::Fixed(6))]
    {
        g.bench_function(name, |b| {
            b.iter(|| {
                // The writer thread's batches: 1024 rows into a cleared buffer.
                for batch in rows.chunks(1024) {
                    out.clear();
                    for e in batch {
                        estimates_csv::write_row_with(&mut out, e, numbers);
                    }
                    std::hint::black_box(&out);
                }
            })
        });
    }
    // The same rows through the `csv` crate's writer, byte-identical output (checked): every
    // number as Display writes it into a reused String, or as the fast writer's float_text
    // writes it (then only the record machinery differs).
    let fast = {
        let mut all = TextBuf::default();
        rows.iter().for_each(|e| estimates_csv::write_row(&mut all, e));
        all.as_bytes().to_vec()
    };
    // One csv::Writer per 1024-row batch over a reused Vec (the Writer cannot hand its Vec
    // back for clearing): one 8 KiB buffer allocation per batch, nothing per row.
    let mut buf: Vec<u8> = Vec::with_capacity(1 << 20);
    let mut cell = String::new();
    let mut by_display = |wtr: &mut csv::Writer<&mut Vec<u8>>, e: &Estimate<4>| {
        use std::fmt::Write as _;
        let mut field = |wtr: &mut csv::Writer<&mut Vec<u8>>, x: &dyn std::fmt::Display| {
            cell.clear();
            let _ = write!(cell, "{x}");
            wtr.write_field(&cell).expect("in memory");
        };
        field(wtr, &e.t_s);
        for c in &e.corners {
            for x in estimates_csv::corner_values(c) {
                field(wtr, &x);
            }
            field(wtr, &c.validity.bits());
        }
        wtr.write_record(None::<&[u8]>).expect("in memory");
    };
    let mut digits = TextBuf::default();
    let mut by_float_text = |wtr: &mut csv::Writer<&mut Vec<u8>>, e: &Estimate<4>| {
        let mut field = |wtr: &mut csv::Writer<&mut Vec<u8>>, push: &dyn Fn(&mut TextBuf)| {
            digits.clear();
            push(&mut digits);
            wtr.write_field(digits.as_bytes()).expect("in memory");
        };
        field(wtr, &|o| float_text::push_f64_millis(o, e.t_s));
        for c in &e.corners {
            for x in estimates_csv::corner_values(c) {
                field(wtr, &|o| float_text::push_f64(o, x));
            }
            let v = c.validity.bits();
            field(wtr, &|o| {
                if v >= 100 {
                    o.push(b'0' + v / 100);
                }
                if v >= 10 {
                    o.push(b'0' + v / 10 % 10);
                }
                o.push(b'0' + v % 10);
            });
        }
        wtr.write_record(None::<&[u8]>).expect("in memory");
    };
    type Row<'a> = dyn FnMut(&mut csv::Writer<&mut Vec<u8>>, &Estimate<4>) + 'a;
    // `rows` through a csv::Writer on `buf`, cleared first.
    let write_all = |buf: &mut Vec<u8>, rows: &[Estimate<4>], row: &mut Row<'_>| {
        buf.clear();
        let mut wtr = csv::Writer::from_writer(buf);
        rows.iter().for_each(|e| row(&mut wtr, e));
        wtr.flush().expect("in memory");
    };
    let variants: [(&str, &mut Row<'_>); 2] = [
        ("csv::Writer, Display", &mut by_display),
        ("csv::Writer, float_text", &mut by_float_text),
    ];
    for (name, row) in variants {
        write_all(&mut buf, &rows, row);
        assert!(buf == fast, "{name}: output differs from write_row");
        g.bench_function(name, |b| {
            b.iter(|| {
                for batch in rows.chunks(1024) {
                    write_all(&mut buf, batch, row);
                    std::hint::black_box(&buf);
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, write_row);
criterion_main!(benches);
