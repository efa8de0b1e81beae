//! Arbitrary bytes as a candump line: parsing never panics; the single-pass byte parser
//! (`parse_line_bytes`) gives exactly what the general text parser (`parse_line`) gives, and an
//! error for non-UTF-8 bytes; a parsed record written back and parsed again is the same record;
//! the timestamp cache of consecutive lines changes no line's scan.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::candump::{
    parse_line, parse_line_bytes, scan_classic, scan_classic_cached, write_record, LineErrorKind,
    TimestampCache,
};

fuzz_target!(|data: &[u8]| {
    let mut cache = TimestampCache::default();
    for line in data.split(|&b| b == b'\n').take(4) {
        assert_eq!(
            scan_classic_cached(line, &mut cache),
            scan_classic(line),
            "cached scan differs"
        );
    }
    let fast = parse_line_bytes(data, 1);
    let Ok(text) = std::str::from_utf8(data) else {
        assert_eq!(fast.unwrap_err().kind, LineErrorKind::NotUtf8);
        return;
    };
    // The byte parser ignores one trailing '\r'; the text parser treats it as whitespace.
    assert_eq!(fast, parse_line(text, 1), "byte and text parsers disagree");
    let Ok(Some(rec)) = fast else { return };
    let mut out = Vec::new();
    write_record(&rec, &mut out);
    let again = std::str::from_utf8(&out).expect("writer emits ASCII and the iface it was given");
    let back = parse_line(again.trim_end_matches('\n'), 1)
        .expect("written line parses")
        .expect("written line is not blank");
    assert_eq!(back, rec);
    assert_eq!(parse_line_bytes(again.trim_end_matches('\n').as_bytes(), 1), Ok(Some(rec)));
});
