//! Arbitrary bytes as a candump line: parsing never panics; the single-pass byte parser
//! (`parse_line_bytes`) gives exactly what the general text parser (`parse_line`) gives, and an
//! error for non-UTF-8 bytes; a parsed record written back and parsed again is the same record.
#![no_main]

use libfuzzer_sys::fuzz_target;
use roadmu::codec::candump::{parse_line, parse_line_bytes, write_record, LineErrorKind};

fuzz_target!(|data: &[u8]| {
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
