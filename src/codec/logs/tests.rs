//! Format detection, and every streaming reader over every prefix and chunking of small files.

use super::*;

#[test]
fn detect_names_each_format_and_what_others_look_like() {
    assert_eq!(detect(b"LOGG\x90\0\0\0"), Ok(LogFormat::Blf));
    assert_eq!(detect(b"MDF     4.10    amdf"), Ok(LogFormat::Mf4));
    assert_eq!(detect(b"UnFinMF 4.10    "), Ok(LogFormat::Mf4));
    assert_eq!(detect(b";$FILEVERSION=2.1\r\n"), Ok(LogFormat::Trc));
    assert_eq!(detect(b";##########\n;  foo\n"), Ok(LogFormat::Trc));
    assert_eq!(detect(b"date Tue Nov 14 22:13:20.000 2023\n"), Ok(LogFormat::Asc));
    assert_eq!(detect(b"\xEF\xBB\xBFbase hex  timestamps absolute\n"), Ok(LogFormat::Asc));
    assert_eq!(detect(b"\n\n(1700000000.000100) vcan0 123#00\n"), Ok(LogFormat::Candump));
    let looks = |b: &[u8]| detect(b).unwrap_err().looks_like;
    assert!(looks(b"\xD4\xC3\xB2\xA1\x02\0\x04\0").contains("PCAP"));
    assert!(looks(b"\x0A\x0D\x0D\x0A").contains("PCAPNG"));
    assert!(looks(b"\x1F\x8B\x08\0").contains("gzip"));
    assert!(looks(b"MDF     3.30    ").contains("MDF 3"));
    assert!(looks(b"\x00\x01\x02\x03garbage").contains("binary data"));
    assert!(looks(b"  vcan0  123   [2]  11 22\n").contains("without -L"));
    assert!(looks(b"t,a,b\n1,2,3\n").contains("CSV"));
    assert!(looks(b"{\"t\":1}\n").contains("JSON"));
    assert!(looks(b"").contains("empty"));
    assert!(looks(b"hello world\n").contains("text"));
    let e = detect(b"\x7FELF").unwrap_err();
    assert!(e.to_string().starts_with("not a supported CAN log format"), "{e}");
}

fn drain(r: &mut StreamReader, n: &mut (usize, usize)) {
    while let Some(x) = r.next_record() {
        match x {
            Ok(_) => n.0 += 1,
            Err(_) => n.1 += 1,
        }
    }
}

/// (records, errors) of `bytes` pushed in `chunk`-byte pieces.
fn count(format: LogFormat, bytes: &[u8], chunk: usize) -> (usize, usize) {
    let mut r = StreamReader::new(format).expect("a stream format");
    let mut n = (0, 0);
    for c in bytes.chunks(chunk) {
        r.push(c);
        drain(&mut r, &mut n);
    }
    r.finish();
    drain(&mut r, &mut n);
    let s = r.stats();
    assert_eq!((s.records as usize, s.errors as usize), n);
    n
}

fn sample_records() -> Vec<LogRecord> {
    use crate::codec::frame::CanId;
    let t = |ns: u128| {
        Timestamp::with_digits((ns / 1_000_000_000) as u64, (ns % 1_000_000_000) as u32, 9)
    };
    let base = 1_700_000_000_000_000_000u128;
    vec![
        LogRecord {
            timestamp: t(base),
            channel: 1,
            frame: Frame::new(CanId::standard(0x123).unwrap(), &[1, 2]).unwrap(),
            direction: Some(Direction::Rx),
            len8_dlc: None,
        },
        LogRecord {
            timestamp: t(base + 1_000_000),
            channel: 2,
            frame: Frame::new_fd(CanId::extended(0x1234).unwrap(), &[3; 16], true, false).unwrap(),
            direction: Some(Direction::Tx),
            len8_dlc: None,
        },
        LogRecord {
            timestamp: t(base + 2_500_000),
            channel: 1,
            frame: Frame::new_rtr(CanId::standard(0x10).unwrap(), 2).unwrap(),
            direction: Some(Direction::Rx),
            len8_dlc: None,
        },
    ]
}

fn written_asc() -> Vec<u8> {
    let recs = sample_records();
    let mut w = asc::AscWriter::new(recs[0].timestamp);
    let mut out = Vec::new();
    w.header(&mut out);
    for r in &recs {
        w.write(r, &mut out);
    }
    w.finish(&mut out);
    out
}

fn written_blf() -> Vec<u8> {
    let mut w = blf::BlfWriter::with_container_size(100);
    let mut body = Vec::new();
    for r in &sample_records() {
        w.write(r, &mut body);
    }
    let mut file = w.finish(&mut body).to_vec();
    file.extend_from_slice(&body);
    file
}

const TRC: &[u8] = b";$FILEVERSION=2.1\r\n;$STARTTIME=45244.9259259259\r\n;$COLUMNS=N,O,T,B,I,d,R,L,D\r\n\
      1        17.535 DT 1     0300 Rx -  2    00 01\r\n      2        18.000 FB 2 18FEF100 Tx -  9    00 01 02 03 04 05 06 07 08 09 0A 0B\r\n";

#[test]
fn any_chunking_gives_the_same_records() {
    let files = [
        (LogFormat::Asc, written_asc()),
        (LogFormat::Blf, written_blf()),
        (LogFormat::Trc, TRC.to_vec()),
    ];
    for (f, bytes) in &files {
        let whole = count(*f, bytes, bytes.len());
        assert_eq!(whole.1, 0, "{f}");
        assert!(whole.0 >= 2, "{f}: {whole:?}");
        for chunk in [1, 2, 7, 64] {
            assert_eq!(count(*f, bytes, chunk), whole, "{f} in {chunk}-byte chunks");
        }
    }
}

#[test]
fn every_prefix_reads_without_panicking() {
    let files = [
        (LogFormat::Asc, written_asc()),
        (LogFormat::Blf, written_blf()),
        (LogFormat::Trc, TRC.to_vec()),
    ];
    for (f, bytes) in &files {
        let whole = count(*f, bytes, bytes.len()).0;
        for cut in 0..bytes.len() {
            let (recs, _) = count(*f, &bytes[..cut], 5);
            assert!(recs <= whole, "{f} cut at {cut}");
        }
    }
}

#[test]
fn garbage_pushed_to_every_reader_is_errors_or_skips() {
    let mut x = 0x9E37_79B9u32;
    let mut junk = vec![0u8; 20_000];
    for b in junk.iter_mut() {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        *b = x as u8;
    }
    for f in [LogFormat::Asc, LogFormat::Blf, LogFormat::Trc] {
        let (recs, _) = count(f, &junk, 333);
        assert_eq!(recs, 0, "{f}");
    }
}
