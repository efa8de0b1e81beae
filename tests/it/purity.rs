//! Layering test: the core (`src/dynamics`), codec (`src/codec`) and gateway (`src/gateway`)
//! layers must stay pure, and the shell's folders import each other in one direction only.
//!
//! The pure layers may not import tokio, socketcan, `std::fs`, `std::net`, `std::process`, nor
//! read clocks (`SystemTime`, `Instant`): time arrives as an argument. The gateway also never
//! logs (`tracing`) nor starts threads. Imports point inward only: `dynamics` imports neither
//! `codec`, `gateway` nor `shell`; `codec` imports neither `gateway` nor `shell`; `gateway`
//! imports no `shell`. Test modules (from a `#[cfg(test)]` or `#[cfg(all(test, …))]` line at
//! the start of a line to the end of the file, and `tests.rs` files) are not layer code: they
//! may load the built-in config through the shell.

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

/// The text before the file's test module (see the module docs).
fn layer_code(text: &str) -> &str {
    let mut at = 0;
    for line in text.split_inclusive('\n') {
        if line.starts_with("#[cfg(test)]") || line.starts_with("#[cfg(all(test") {
            return &text[..at];
        }
        at += line.len();
    }
    text
}

/// Scan one file's text; `layer` is "dynamics", "codec" or "gateway".
fn scan(file: &str, text: &str, layer: &str) -> Vec<Violation> {
    let text = layer_code(text);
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
    if layer != "gateway" {
        rules.push(("crate::gateway", Box::new(|l| l.replace(' ', "").contains("crate::gateway"))));
    }
    if layer == "gateway" {
        rules.push(("tracing", Box::new(|l| contains_word(l, "tracing"))));
        rules.push(("std::thread", Box::new(|l| l.replace(' ', "").contains("std::thread"))));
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
fn core_codec_and_gateway_layers_are_pure() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut violations = Vec::new();
    let mut scanned = 0;
    for layer in ["dynamics", "codec", "gateway"] {
        let mut files = Vec::new();
        rust_files(&root.join(layer), &mut files);
        assert!(!files.is_empty(), "no sources under src/{layer}");
        for f in files {
            if f.file_name().is_some_and(|n| n == "tests.rs") {
                continue;
            }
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
        ("use crate::gateway::Gateway;", "crate::gateway"),
    ];
    for (code, what) in cases {
        let v = scan("x.rs", code, "codec");
        assert!(v.iter().any(|v| v.what == what), "{code:?} not caught as {what}: {v:?}");
    }
    for (code, what) in [
        ("tracing::info!(\"x\");", "tracing"),
        ("std::thread::spawn(f);", "std::thread"),
        ("use crate::shell::exit;", "crate::shell"),
        ("let t = std::time::Instant::now();", "Instant"),
    ] {
        let v = scan("x.rs", code, "gateway");
        assert!(v.iter().any(|v| v.what == what), "{code:?} not caught as {what}: {v:?}");
    }
    let tests_after =
        "use crate::codec::Frame;\n#[cfg(test)]\nmod tests { use crate::shell::config; }";
    assert_eq!(scan("x.rs", tests_after, "gateway"), vec![], "a test module may use the shell");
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

/// The shell's folders and the ones each may import (besides itself): `cli` on top, then `sim`,
/// then `runtime`, then the leaves; `exit` is shared.
const SHELL_ORDER: [(&str, &[&str]); 7] = [
    ("cli", &["sim", "runtime", "bus", "config", "formats", "exit"]),
    ("sim", &["runtime", "bus", "config", "formats", "exit"]),
    ("runtime", &["bus", "config", "formats", "exit"]),
    ("bus", &[]),
    ("config", &["exit"]),
    ("formats", &["exit"]),
    ("exit", &[]),
];

/// The `crate::shell::<folder>` names a file's layer code imports.
fn shell_imports(text: &str) -> Vec<String> {
    let code: String = layer_code(text).lines().map(code_only).collect::<Vec<_>>().join(" ");
    let code = code.replace(' ', "");
    let mut out = Vec::new();
    let mut rest = code.as_str();
    while let Some(pos) = rest.find("crate::shell::") {
        let tail = &rest[pos + 14..];
        let end =
            tail.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(tail.len());
        out.push(tail[..end].to_string());
        rest = &tail[end..];
    }
    out
}

#[test]
fn shell_folders_import_in_one_direction() {
    let shell = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/shell");
    let mut wrong = Vec::new();
    let mut scanned = 0;
    for (folder, allowed) in SHELL_ORDER {
        let mut files = Vec::new();
        let dir = shell.join(folder);
        if dir.is_dir() {
            rust_files(&dir, &mut files);
        } else {
            files.push(shell.join(format!("{folder}.rs")));
        }
        for f in files {
            let text =
                std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            scanned += 1;
            for name in shell_imports(&text) {
                if name != folder && !allowed.contains(&name.as_str()) {
                    wrong.push(format!("{}: crate::shell::{name} (a {folder} file)", f.display()));
                }
            }
        }
    }
    assert!(scanned > 30, "only {scanned} shell files found");
    assert!(wrong.is_empty(), "imports against the shell's folder order:\n{}", wrong.join("\n"));
}

#[test]
fn shell_import_scanner_finds_folder_names() {
    let text = "use crate::shell::runtime::replay;\nlet c = crate::shell::config::builtin();\n// crate::shell::cli in prose\n#[cfg(test)]\nuse crate::shell::sim;";
    assert_eq!(shell_imports(text), ["runtime", "config"]);
}
