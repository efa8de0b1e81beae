//! MDF4 files built by hand from the block layout in the module docs.

use super::*;

/// Appends blocks at 8-byte aligned addresses.
struct Mdf {
    out: Vec<u8>,
}

fn u64s(v: &[u64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Mdf {
    /// ID block and a placeholder HD at 64.
    fn new() -> Self {
        let mut out = vec![0u8; 64];
        out[..8].copy_from_slice(b"MDF     ");
        out[8..16].copy_from_slice(b"4.10    ");
        out[28..30].copy_from_slice(&410u16.to_le_bytes());
        let mut m = Self { out };
        let hd = m.block(b"##HD", &[0; 6], &[0; 32]);
        assert_eq!(hd, 64);
        m
    }

    fn block(&mut self, id: &[u8; 4], links: &[u64], data: &[u8]) -> u64 {
        while !self.out.len().is_multiple_of(8) {
            self.out.push(0);
        }
        let addr = self.out.len() as u64;
        let len = 24 + 8 * links.len() + data.len();
        self.out.extend_from_slice(id);
        self.out.extend_from_slice(&[0; 4]);
        self.out.extend_from_slice(&(len as u64).to_le_bytes());
        self.out.extend_from_slice(&(links.len() as u64).to_le_bytes());
        self.out.extend_from_slice(&u64s(links));
        self.out.extend_from_slice(data);
        addr
    }

    fn tx(&mut self, s: &str) -> u64 {
        let mut d = s.as_bytes().to_vec();
        d.push(0);
        self.block(b"##TX", &[], &d)
    }

    /// A CN: (type, data type, bit offset, byte offset, bits), next, composition, data link, cc.
    #[allow(clippy::too_many_arguments)]
    fn cn(
        &mut self,
        name: &str,
        cn_type: u8,
        dtype: u8,
        bit_off: u8,
        byte_off: u32,
        bits: u32,
        next: u64,
        comp: u64,
        data: u64,
        cc: u64,
    ) -> u64 {
        let tx = self.tx(name);
        let mut d = vec![cn_type, if cn_type == 2 { 1 } else { 0 }, dtype, bit_off];
        d.extend_from_slice(&byte_off.to_le_bytes());
        d.extend_from_slice(&bits.to_le_bytes());
        d.extend_from_slice(&[0; 4 + 4 + 1 + 1 + 2]);
        d.extend_from_slice(&[0; 48]);
        self.block(b"##CN", &[next, comp, tx, 0, cc, data, 0, 0], &d)
    }

    fn cg(&mut self, next: u64, first_cn: u64, record_id: u64, flags: u16, data_bytes: u32) -> u64 {
        let mut d = Vec::new();
        d.extend_from_slice(&record_id.to_le_bytes());
        d.extend_from_slice(&0u64.to_le_bytes());
        d.extend_from_slice(&flags.to_le_bytes());
        d.extend_from_slice(&[0; 6]);
        d.extend_from_slice(&data_bytes.to_le_bytes());
        d.extend_from_slice(&0u32.to_le_bytes());
        self.block(b"##CG", &[next, first_cn, 0, 0, 0, 0], &d)
    }

    fn dg(&mut self, next: u64, cg: u64, data: u64, rec_id: u8) -> u64 {
        self.block(b"##DG", &[next, cg, data, 0], &[rec_id, 0, 0, 0, 0, 0, 0, 0])
    }

    fn finish(mut self, first_dg: u64, start_ns: u64) -> Vec<u8> {
        let links_at = 64 + 24;
        self.out[links_at..links_at + 8].copy_from_slice(&first_dg.to_le_bytes());
        let data_at = 64 + 24 + 48;
        self.out[data_at..data_at + 8].copy_from_slice(&start_ns.to_le_bytes());
        self.out
    }
}

/// The python-can / asammdf layout of a CAN_DataFrame record (84 bytes).
fn data_frame_channels(m: &mut Mdf) -> u64 {
    let members: [(&str, u8, u32, u32); 10] = [
        ("BusChannel", 0, 8, 8),
        ("ID", 0, 9, 32),
        ("IDE", 0, 13, 8),
        ("DLC", 0, 14, 8),
        ("DataLength", 0, 15, 8),
        ("DataBytes", 10, 16, 512),
        ("Dir", 0, 80, 8),
        ("EDL", 0, 81, 8),
        ("BRS", 0, 82, 8),
        ("ESI", 0, 83, 8),
    ];
    let mut next = 0;
    for &(name, dtype, off, bits) in members.iter().rev() {
        next = m.cn(&format!("CAN_DataFrame.{name}"), 0, dtype, 0, off, bits, next, 0, 0, 0);
    }
    let frame = m.cn("CAN_DataFrame", 0, 10, 0, 8, 608, 0, next, 0, 0);
    m.cn("t", 2, 4, 0, 0, 64, frame, 0, 0, 0)
}

struct Rec {
    t: f64,
    bus: u8,
    id: u32,
    ide: u8,
    dlc: u8,
    data: Vec<u8>,
    dir: u8,
    edl: u8,
    brs: u8,
}

fn record(r: &Rec) -> Vec<u8> {
    let mut b = vec![0u8; 84];
    b[..8].copy_from_slice(&r.t.to_le_bytes());
    b[8] = r.bus;
    b[9..13].copy_from_slice(&r.id.to_le_bytes());
    b[13] = r.ide;
    b[14] = r.dlc;
    b[15] = r.data.len() as u8;
    b[16..16 + r.data.len()].copy_from_slice(&r.data);
    b[80] = r.dir;
    b[81] = r.edl;
    b[82] = r.brs;
    b
}

fn sample() -> Vec<Rec> {
    vec![
        Rec {
            t: 0.000_1,
            bus: 1,
            id: 0x123,
            ide: 0,
            dlc: 2,
            data: vec![0x11, 0x22],
            dir: 0,
            edl: 0,
            brs: 0,
        },
        Rec {
            t: 0.000_3,
            bus: 2,
            id: 0x01AB_CDEF,
            ide: 1,
            dlc: 9,
            data: (0..12).collect(),
            dir: 1,
            edl: 1,
            brs: 1,
        },
        Rec { t: 1.5, bus: 1, id: 0x7FF, ide: 0, dlc: 8, data: vec![9; 8], dir: 0, edl: 0, brs: 0 },
    ]
}

const START: u64 = 1_700_000_000_000_000_000;

fn run(file: &[u8]) -> (Vec<LogRecord>, Vec<LogError>) {
    let mut r = Mf4Reader::new();
    let (mut recs, mut errs) = (Vec::new(), Vec::new());
    for _ in 0..1_000_000 {
        match r.next_step() {
            Step::Record(x) => recs.push(x),
            Step::Error(e) => errs.push(e),
            Step::Need { offset, len } => {
                let a = usize::try_from(offset).unwrap_or(usize::MAX).min(file.len());
                let b = a.saturating_add(len).min(file.len());
                r.provide(offset, &file[a..b]);
            }
            Step::End => return (recs, errs),
        }
    }
    panic!("the reader made no progress");
}

fn check_sample(recs: &[LogRecord]) {
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[0].timestamp.as_nanos(), u128::from(START) + 100_000);
    assert_eq!(recs[0].frame, Frame::new(CanId::standard(0x123).unwrap(), &[0x11, 0x22]).unwrap());
    assert_eq!((recs[0].channel, recs[0].direction), (1, Some(Direction::Rx)));
    let fd = &recs[1];
    // 0.0003 as f64 is 0.000299999999999999973…: the nearest ns is 300 000.
    assert_eq!(fd.timestamp.as_nanos(), u128::from(START) + 300_000);
    assert!(fd.frame.flags.fd && fd.frame.flags.brs && !fd.frame.flags.esi);
    assert_eq!(fd.frame.id(), CanId::extended(0x01AB_CDEF).unwrap());
    assert_eq!(fd.frame.data(), &(0..12).collect::<Vec<u8>>()[..]);
    assert_eq!((fd.channel, fd.direction), (2, Some(Direction::Tx)));
    assert_eq!(recs[2].timestamp.as_nanos(), u128::from(START) + 1_500_000_000);
}

/// A sorted file whose one data group's data is given by `data_block` (which writes blocks
/// holding `payload` and returns the root address).
fn sorted_file(data_block: impl FnOnce(&mut Mdf, &[u8]) -> u64) -> Vec<u8> {
    let mut m = Mdf::new();
    let payload: Vec<u8> = sample().iter().flat_map(record).collect();
    let data = data_block(&mut m, &payload);
    let cn = data_frame_channels(&mut m);
    let cg = m.cg(0, cn, 0, 0b110, 84);
    let dg = m.dg(0, cg, data, 0);
    m.finish(dg, START)
}

fn dz(m: &mut Mdf, payload: &[u8], transposed: bool) -> u64 {
    let cols = 84usize;
    let mut body = payload.to_vec();
    if transposed {
        let lines = payload.len() / cols;
        for i in 0..lines {
            for j in 0..cols {
                body[j * lines + i] = payload[i * cols + j];
            }
        }
    }
    let z = miniz_oxide::deflate::compress_to_vec_zlib(&body, 6);
    let mut d = b"DT".to_vec();
    d.push(u8::from(transposed));
    d.push(0);
    d.extend_from_slice(&(if transposed { cols as u32 } else { 0 }).to_le_bytes());
    d.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    d.extend_from_slice(&(z.len() as u64).to_le_bytes());
    d.extend_from_slice(&z);
    m.block(b"##DZ", &[], &d)
}

#[test]
fn sorted_dt_dz_transposed_and_lists() {
    let files = [
        sorted_file(|m, p| m.block(b"##DT", &[], p)),
        sorted_file(|m, p| dz(m, p, false)),
        sorted_file(|m, p| dz(m, p, true)),
        // A DL of two DTs; the second record is split across them.
        sorted_file(|m, p| {
            let a = m.block(b"##DT", &[], &p[..100]);
            let b = m.block(b"##DT", &[], &p[100..]);
            let mut d = vec![0u8; 8];
            d[4..8].copy_from_slice(&2u32.to_le_bytes());
            d.extend_from_slice(&u64s(&[0, 100]));
            let dl = m.block(b"##DL", &[0, a, b], &d);
            m.block(b"##HL", &[dl], &[0; 8])
        }),
    ];
    for (i, f) in files.iter().enumerate() {
        let (recs, errs) = run(f);
        assert!(errs.is_empty(), "file {i}: {errs:?}");
        check_sample(&recs);
    }
}

/// CANedge-style unsorted data: a 1-byte record id, integer µs time through a linear
/// conversion, bit-packed members, DataBytes as VLSD in a VLSD channel group.
fn unsorted_file() -> Vec<u8> {
    let mut m = Mdf::new();
    let mut data = Vec::new();
    let frames: [(u64, u32, bool, &[u8]); 3] = [
        (100, 0x100, false, &[1, 2, 3]),
        (250, 0x1FFF_FFFF, true, &[4; 8]),
        (251, 0x7, false, &[]),
    ];
    let mut vlsd_off = 0u64;
    for &(us, id, ext, payload) in &frames {
        // The VLSD record first (record id 2), then the frame (record id 1).
        data.push(2);
        data.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        data.extend_from_slice(payload);
        let mut r = vec![0u8; 23];
        r[..8].copy_from_slice(&us.to_le_bytes());
        r[8] = 1;
        let word = id | (u32::from(ext) << 29) | (1 << 30);
        r[9..13].copy_from_slice(&word.to_le_bytes());
        r[13] = payload.len() as u8;
        r[14] = payload.len() as u8;
        r[15..23].copy_from_slice(&vlsd_off.to_le_bytes());
        vlsd_off += 4 + payload.len() as u64;
        data.push(1);
        data.extend_from_slice(&r);
    }
    let dt = m.block(b"##DT", &[], &data);
    let mut cc = vec![1u8, 0, 0, 0, 0, 0, 2, 0];
    cc.extend_from_slice(&[0; 16]);
    cc.extend_from_slice(&0f64.to_le_bytes());
    cc.extend_from_slice(&1e-6f64.to_le_bytes());
    let cc = m.block(b"##CC", &[0, 0, 0, 0], &cc);
    let vlsd_cg = m.cg(0, 0, 2, 1, 0);
    // Members: ID bits 0-28 of byte 9, IDE bit 29, Dir bit 30; DLC and DataLength bytes.
    let bytes = m.cn("CAN_DataFrame.DataBytes", 1, 10, 0, 15, 64, 0, 0, vlsd_cg, 0);
    let dlen = m.cn("CAN_DataFrame.DataLength", 0, 0, 0, 14, 8, bytes, 0, 0, 0);
    let dlc = m.cn("CAN_DataFrame.DLC", 0, 0, 0, 13, 4, dlen, 0, 0, 0);
    let dir = m.cn("CAN_DataFrame.Dir", 0, 0, 6, 12, 1, dlc, 0, 0, 0);
    let ide = m.cn("CAN_DataFrame.IDE", 0, 0, 5, 12, 1, dir, 0, 0, 0);
    let id = m.cn("CAN_DataFrame.ID", 0, 0, 0, 9, 29, ide, 0, 0, 0);
    let bus = m.cn("CAN_DataFrame.BusChannel", 0, 0, 0, 8, 8, id, 0, 0, 0);
    let frame = m.cn("CAN_DataFrame", 0, 10, 0, 8, 120, 0, bus, 0, 0);
    let t = m.cn("Timestamp", 2, 0, 0, 0, 64, frame, 0, 0, cc);
    let cg = m.cg(vlsd_cg, t, 1, 0b10, 23);
    let dg = m.dg(0, cg, dt, 1);
    m.finish(dg, START)
}

#[test]
fn unsorted_with_vlsd_channel_group() {
    let (recs, errs) = run(&unsorted_file());
    assert!(errs.is_empty(), "{errs:?}");
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[0].timestamp.as_nanos(), u128::from(START) + 100_000);
    assert_eq!(recs[0].frame, Frame::new(CanId::standard(0x100).unwrap(), &[1, 2, 3]).unwrap());
    assert_eq!(recs[0].direction, Some(Direction::Tx));
    assert_eq!(recs[1].frame, Frame::new(CanId::extended(0x1FFF_FFFF).unwrap(), &[4; 8]).unwrap());
    assert_eq!(recs[2].timestamp.as_nanos(), u128::from(START) + 251_000);
    assert!(recs[2].frame.is_empty());
}

#[test]
fn several_data_groups_are_merged_by_time() {
    let mut m = Mdf::new();
    let s = sample();
    let a: Vec<u8> = [&s[0], &s[2]].iter().flat_map(|r| record(r)).collect();
    let b: Vec<u8> = record(&s[1]);
    let da = m.block(b"##DT", &[], &a);
    let db = m.block(b"##DT", &[], &b);
    let cn_a = data_frame_channels(&mut m);
    let cn_b = data_frame_channels(&mut m);
    let cg_a = m.cg(0, cn_a, 0, 0b110, 84);
    let cg_b = m.cg(0, cn_b, 0, 0b110, 84);
    let dg_b = m.dg(0, cg_b, db, 0);
    let dg_a = m.dg(dg_b, cg_a, da, 0);
    let (recs, errs) = run(&m.finish(dg_a, START));
    assert!(errs.is_empty(), "{errs:?}");
    check_sample(&recs);
}

#[test]
fn truncation_and_corruption_never_panic() {
    let files = [
        sorted_file(|m, p| dz(m, p, true)),
        unsorted_file(),
        sorted_file(|m, p| m.block(b"##DT", &[], p)),
    ];
    for f in &files {
        for cut in 0..f.len() {
            let (recs, errs) = run(&f[..cut]);
            assert!(recs.len() <= 3);
            assert!(!errs.is_empty(), "cut at {cut} of {}: no error", f.len());
        }
        let mut x = 0x1234_5678u32;
        for _ in 0..2000 {
            let mut g = f.clone();
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let i = x as usize % g.len();
            g[i] ^= (x >> 24) as u8 | 1;
            let _ = run(&g);
        }
    }
}

#[test]
fn link_cycles_are_errors() {
    let mut m = Mdf::new();
    // A DG whose next link points to itself.
    let at = m.out.len().next_multiple_of(8) as u64;
    let dg = m.dg(at, 0, 0, 0);
    assert_eq!(dg, at);
    let (recs, errs) = run(&m.finish(dg, START));
    assert!(recs.is_empty());
    assert_eq!(errs.len(), 1);
    assert!(errs[0].to_string().contains("linked twice"), "{}", errs[0]);
}

#[test]
fn not_an_mdf_file() {
    let (_, errs) = run(b"MDF     3.30    ");
    assert_eq!(errs.len(), 1);
    let mut f = vec![0u8; 64];
    f[..8].copy_from_slice(b"MDF     ");
    f[28..30].copy_from_slice(&330u16.to_le_bytes());
    let (_, errs) = run(&f);
    assert!(matches!(errs[0].kind, LogErrorKind::Unsupported(_)));
}
