//! Codec hot-path benchmarks: decode per frame and per signal, encode with E2E CRC, lookup.
//!
//!     cargo bench --bench codec
//!
//! Throughput is reported per signal (elements), so "time per element" is ns per signal.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use roadmu::codec::candump;
use roadmu::codec::dbc::Database;
use roadmu::codec::frame::CanId;

/// A 64-byte CAN FD message with 32 mixed signals (Intel/Motorola, signed, scaled, a float).
const FD_DBC: &str = r#"VERSION ""
BS_:
BU_: ECU
BO_ 2147484160 FD64: 64 ECU
 SG_ S00 : 0|16@1+ (0.01,0) [0|0] "" ECU
 SG_ S01 : 16|16@1- (0.001,-5) [0|0] "" ECU
 SG_ S02 : 39|16@0+ (0.1,0) [0|0] "" ECU
 SG_ S03 : 55|12@0- (1,0) [0|0] "" ECU
 SG_ S04 : 64|32@1- (1,0) [0|0] "" ECU
 SG_ S05 : 96|8@1+ (1,0) [0|0] "" ECU
 SG_ S06 : 104|4@1+ (1,0) [0|0] "" ECU
 SG_ S07 : 108|4@1+ (1,0) [0|0] "" ECU
 SG_ S08 : 119|24@0+ (0.5,10) [0|0] "" ECU
 SG_ S09 : 136|20@1- (0.25,0) [0|0] "" ECU
 SG_ S10 : 156|4@1+ (1,0) [0|0] "" ECU
 SG_ S11 : 160|32@1- (1,0) [0|0] "" ECU
 SG_ S12 : 192|64@1+ (1,0) [0|0] "" ECU
 SG_ S13 : 256|1@1+ (1,0) [0|0] "" ECU
 SG_ S14 : 257|7@1+ (1,0) [0|0] "" ECU
 SG_ S15 : 271|16@0- (0.01,0) [0|0] "" ECU
 SG_ S16 : 280|16@1+ (0.01,0) [0|0] "" ECU
 SG_ S17 : 296|16@1+ (0.01,0) [0|0] "" ECU
 SG_ S18 : 312|8@1- (1,0) [0|0] "" ECU
 SG_ S19 : 327|8@0+ (1,0) [0|0] "" ECU
 SG_ S20 : 328|16@1+ (0.1,-100) [0|0] "" ECU
 SG_ S21 : 344|16@1+ (0.1,-100) [0|0] "" ECU
 SG_ S22 : 360|16@1- (0.1,0) [0|0] "" ECU
 SG_ S23 : 376|8@1+ (1,0) [0|0] "" ECU
 SG_ S24 : 391|16@0+ (1,0) [0|0] "" ECU
 SG_ S25 : 400|16@1+ (1,0) [0|0] "" ECU
 SG_ S26 : 416|16@1+ (1,0) [0|0] "" ECU
 SG_ S27 : 432|16@1+ (1,0) [0|0] "" ECU
 SG_ S28 : 448|8@1+ (1,0) [0|0] "" ECU
 SG_ S29 : 456|8@1+ (1,0) [0|0] "" ECU
 SG_ S30 : 464|16@1+ (1,0) [0|0] "" ECU
 SG_ S31 : 480|32@1+ (1,0) [0|0] "" ECU
SIG_VALTYPE_ 2147484160 S31 : 1;
"#;

fn payload(n: usize) -> Vec<u8> {
    (0..n).map(|i| (i as u8).wrapping_mul(37).wrapping_add(11)).collect()
}

fn bench_decode(c: &mut Criterion) {
    let (db, _) = Database::from_text(include_str!("../dbc/roadmu.dbc"), "roadmu.dbc").unwrap();
    let mut g = c.benchmark_group("decode");
    for name in ["SUSP_FL", "WHEEL_TORQUES_FRONT"] {
        let plan = db.message_by_name(name).unwrap();
        let data = payload(8);
        let mut out = vec![0.0; plan.signal_count()];
        g.throughput(Throughput::Elements(plan.signal_count() as u64));
        g.bench_function(format!("{name} ({} signals)", plan.signal_count()), |b| {
            b.iter(|| plan.decode(black_box(&data), black_box(&mut out)).unwrap())
        });
    }
    let (fd, _) = Database::from_text(FD_DBC, "fd.dbc").unwrap();
    let plan = fd.message_by_name("FD64").unwrap();
    let data = payload(64);
    let mut out = vec![0.0; plan.signal_count()];
    g.throughput(Throughput::Elements(plan.signal_count() as u64));
    g.bench_function("FD64 (32 signals, 64 bytes)", |b| {
        b.iter(|| plan.decode(black_box(&data), black_box(&mut out)).unwrap())
    });
    // Raw values without an output slice (what `roadmu decode` iterates).
    let plan = db.message_by_name("SUSP_FL").unwrap();
    let data = payload(8);
    g.throughput(Throughput::Elements(plan.signal_count() as u64));
    g.bench_function("raw_values SUSP_FL", |b| {
        b.iter(|| plan.raw_values(black_box(&data)).fold(0u64, |acc, (_, _, r)| acc ^ r))
    });
    // Lookup by id plus decode: what a receiver does per frame.
    let id = CanId::standard(0x110).unwrap();
    let data = payload(8);
    let mut out = vec![0.0; 8];
    g.throughput(Throughput::Elements(5));
    g.bench_function("lookup + SUSP_FL", |b| {
        b.iter(|| {
            let plan = db.message_by_id(black_box(id)).unwrap();
            plan.decode(black_box(&data), &mut out).unwrap()
        })
    });
    g.finish();
}

fn bench_encode(c: &mut Criterion) {
    let (db, _) = Database::from_text(include_str!("../dbc/roadmu.dbc"), "roadmu.dbc").unwrap();
    let plan = db.message_by_name("SUSP_FL").unwrap();
    let spec = plan.e2e().unwrap();
    let values = [0.0, 0.0, 0.1234, -1.5, 2.25];
    let mut out = [0u8; 8];
    let mut g = c.benchmark_group("encode");
    g.throughput(Throughput::Elements(plan.signal_count() as u64));
    g.bench_function("SUSP_FL (5 signals)", |b| {
        b.iter(|| plan.encode(black_box(&values), black_box(&mut out)).unwrap())
    });
    let mut counter = 0u16;
    g.bench_function("SUSP_FL + E2E P01 protect", |b| {
        b.iter(|| {
            plan.encode(black_box(&values), &mut out).unwrap();
            counter = counter.wrapping_add(1);
            spec.protect(counter, black_box(&mut out)).unwrap();
        })
    });
    g.finish();
}

fn bench_candump(c: &mut Criterion) {
    let line = "(1436509052.249713) vcan0 110#2A366C2BBA0F1E2D";
    let mut g = c.benchmark_group("candump");
    g.throughput(Throughput::Elements(1));
    g.bench_function("parse_line", |b| b.iter(|| candump::parse_line(black_box(line), 1).unwrap()));
    g.bench_function("parse_line_bytes", |b| {
        b.iter(|| candump::parse_line_bytes(black_box(line.as_bytes()), 1).unwrap())
    });
    let rec = candump::parse_line(line, 1).unwrap().unwrap();
    let mut out = Vec::with_capacity(128);
    g.bench_function("write_record", |b| {
        b.iter(|| {
            out.clear();
            candump::write_record(black_box(&rec), &mut out);
        })
    });
    g.finish();
}

criterion_group!(benches, bench_decode, bench_encode, bench_candump);
criterion_main!(benches);
