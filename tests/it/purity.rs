//! Layering test: the core (`src/dynamics`) and codec (`src/codec`) layers must stay pure.
//!
//! They may not import tokio, socketcan, `std::fs`, `std::net`, `std::process`, nor read clocks
//! (`SystemTime`, `Instant`): time arrives as an argument. `dynamics` may not import `codec` or
//! `shell`, and `codec` may not import `shell` (imports point inward only).

use std::path::{Path, PathBuf};

/// A forbidden use found in a source file.
#[derive(Debug, PartialEq)]
struct Violation {
    file: String,
    line: usize,
    what: &'static str,
}

/// Remove `//` comments (including doc comments) and string literals' contents, so that
/// prose such as "no std::fs here" does not count as a use.
fn code_only(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            if c == '\\' {
                chars.next();
            } else if c == '"' {
                in_str = false;
                out.push('"');
            }
            continue;
        }
        if c == '/' && chars.peek() == Some(&'/') {
            break;
        }
        if c == '"' {
            in_str = true;
        }
        out.push(c);
    }
    out
}

fn contains_word(hay: &str, word: &str) -> bool {
    let bytes = hay.as_bytes();
    let is_ident = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut start = 0;
    while let Some(pos) = hay[start..].find(word) {
        let i = start + pos;
        let j = i + word.len();
        let before_ok = i == 0 || !is_ident(bytes[i - 1]);
        let after_ok = j >= bytes.len() || !is_ident(bytes[j]);
        if before_ok && after_ok {
            return true;
        }
        start = j;
    }
    false
}

/// A named rule: does this line of code contain the forbidden use?
type Rule = (&'static str, Box<dyn Fn(&str) -> bool>);

/// Scan one file's text; `layer` is "dynamics" or "codec".
fn scan(file: &str, text: &str, layer: &str) -> Vec<Violation> {
    let mut found = Vec::new();
    // Joined text catches `use std::{\n fs,\n ...}` split over lines.
    let code: Vec<String> = text.lines().map(code_only).collect();
    let squashed: String = code.join(" ").split_whitespace().collect::<Vec<_>>().join(" ");
    let mut rules: Vec<Rule> = vec![
        ("tokio", Box::new(|l| contains_word(l, "tokio"))),
        ("socketcan", Box::new(|l| contains_word(l, "socketcan"))),
        ("std::fs", Box::new(|l| l.replace(' ', "").contains("std::fs"))),
        ("std::net", Box::new(|l| l.replace(' ', "").contains("std::net"))),
        ("std::process", Box::new(|l| l.replace(' ', "").contains("std::process"))),
        ("SystemTime", Box::new(|l| contains_word(l, "SystemTime"))),
        ("Instant", Box::new(|l| contains_word(l, "Instant"))),
        ("crate::shell", Box::new(|l| l.replace(' ', "").contains("crate::shell"))),
    ];
    if layer == "dynamics" {
        rules.push(("crate::codec", Box::new(|l| l.replace(' ', "").contains("crate::codec"))));
    }
    for (n, l) in code.iter().enumerate() {
        for (what, rule) in &rules {
            if rule(l) {
                found.push(Violation { file: file.to_string(), line: n + 1, what });
            }
        }
    }
    // Grouped imports: `use std::{fs, io}` or `use std::{net::UdpSocket, ...}`.
    let mut rest = squashed.as_str();
    while let Some(pos) = rest.find("std::{") {
        let group = &rest[pos + 6..];
        let end = group.find('}').unwrap_or(group.len());
        let inner = &group[..end];
        for (word, what) in [("fs", "std::fs"), ("net", "std::net"), ("process", "std::process")] {
            if contains_word(inner, word) {
                found.push(Violation { file: file.to_string(), line: 0, what });
            }
        }
        rest = &group[end..];
    }
    found
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.expect("readable directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn core_and_codec_layers_are_pure() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut violations = Vec::new();
    let mut scanned = 0;
    for layer in ["dynamics", "codec"] {
        let mut files = Vec::new();
        rust_files(&root.join(layer), &mut files);
        assert!(!files.is_empty(), "no sources under src/{layer}");
        for f in files {
            let text = std::fs::read_to_string(&f).expect("readable source");
            violations.extend(scan(&f.display().to_string(), &text, layer));
            scanned += 1;
        }
    }
    assert!(scanned >= 2);
    assert!(violations.is_empty(), "impure imports in pure layers: {violations:#?}");
}

#[test]
fn scanner_catches_each_forbidden_import() {
    let cases = [
        ("use tokio::time::sleep;", "tokio"),
        ("use socketcan::CanSocket;", "socketcan"),
        ("let t = std::fs::read(p);", "std::fs"),
        ("use std::net::UdpSocket;", "std::net"),
        ("std::process::exit(1);", "std::process"),
        ("let now = std::time::SystemTime::now();", "SystemTime"),
        ("use std::time::Instant;", "Instant"),
        ("use crate::shell::config;", "crate::shell"),
    ];
    for (code, what) in cases {
        let v = scan("x.rs", code, "codec");
        assert!(v.iter().any(|v| v.what == what), "{code:?} not caught as {what}: {v:?}");
    }
    let grouped = scan("x.rs", "use std::{\n    io,\n    fs,\n};", "dynamics");
    assert!(grouped.iter().any(|v| v.what == "std::fs"), "{grouped:?}");
    let dyn_codec = scan("x.rs", "use crate::codec::Frame;", "dynamics");
    assert_eq!(dyn_codec.len(), 1);
}

#[test]
fn scanner_ignores_prose_and_lookalikes() {
    let clean = "//! core never touches std::fs or tokio\n\
                 let msg = \"no Instant here\";\n\
                 let instant_rate = 1.0; // Instant in a comment\n\
                 use std::time::Duration;\n\
                 use std::{fmt, io};";
    assert_eq!(scan("x.rs", clean, "dynamics"), vec![]);
}
