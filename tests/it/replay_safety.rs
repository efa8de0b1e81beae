//! `roadmu replay` never destroys data and does not throw a log away for one bad line (issue
//! 15, items 1 and 2): through the binary, on a log `roadmu simulate` wrote.
//!
//! * An output that is the input (directly, through a symlink, through a hard link) or another
//!   output is refused with exit 2 naming both paths; the input's bytes stay as they were.
//! * A replay that fails (a strict-mode bad line, an output that cannot be written or created)
//!   leaves every pre-existing output byte-identical and no temporary file behind.
//! * A log cut mid-line, or with garbage lines in it, replays with exit 0: the malformed lines
//!   are skipped, counted and named, and the rows are the clean replay's where the frames are.
//! * `roadmu simulate` failing midway leaves its old truth.csv too.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::OnceLock;

fn roadmu(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .current_dir(dir)
        .arg("-q")
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The bus.log of a 2 s simulated drive (scenario 1), simulated once for all tests.
fn log() -> &'static [u8] {
    static LOG: OnceLock<Vec<u8>> = OnceLock::new();
    LOG.get_or_init(|| {
        let tmp = crate::common::scratch();
        let dir = tmp.path();
        let scenario =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/scenario1_throttle.toml");
        let sim = dir.join("sim");
        let out = roadmu(
            dir,
            &[
                "simulate",
                "--scenario",
                scenario.to_str().unwrap(),
                "--out",
                sim.to_str().unwrap(),
                "--duration",
                "2",
            ],
        );
        assert!(out.status.success(), "{}", stderr(&out));
        std::fs::read(sim.join("bus.log")).unwrap()
    })
}

/// The names in `dir`.
fn names(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// The three outputs [`replay_all`] writes.
const OUTPUTS: [&str; 3] = ["est.csv", "bus_out.log", "segments.csv"];

/// Replay `log_bytes` as `dir/v.log` into [`OUTPUTS`]; the output and the three files'
/// contents (None: not there).
fn replay_all(dir: &Path, log_bytes: &[u8], extra: &[&str]) -> (Output, [Option<Vec<u8>>; 3]) {
    replay_to(dir, log_bytes, OUTPUTS, extra)
}

/// [`replay_all`] with `--out`, `--bus-out` and `--roughness` given; the contents are still
/// [`OUTPUTS`]' in `dir`.
fn replay_to(
    dir: &Path,
    log_bytes: &[u8],
    [est, bus, rough]: [&str; 3],
    extra: &[&str],
) -> (Output, [Option<Vec<u8>>; 3]) {
    std::fs::write(dir.join("v.log"), log_bytes).unwrap();
    let mut args = vec!["replay", "v.log", "--out", est, "--bus-out", bus, "--roughness", rough];
    args.extend_from_slice(extra);
    let out = roadmu(dir, &args);
    (out, OUTPUTS.map(|f| std::fs::read(dir.join(f)).ok()))
}

/// [`replay_all`], which must succeed: its stderr and the files.
fn replay_ok(dir: &Path, log_bytes: &[u8]) -> (String, [Option<Vec<u8>>; 3]) {
    let (out, files) = replay_all(dir, log_bytes, &[]);
    let e = stderr(&out);
    assert!(out.status.success(), "{e}");
    (e, files)
}

#[test]
fn an_output_that_is_the_input_is_refused_and_the_input_is_kept() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let log = log();
    std::fs::write(dir.join("v.log"), log).unwrap();
    std::os::unix::fs::symlink("v.log", dir.join("sym.log")).unwrap();
    std::fs::hard_link(dir.join("v.log"), dir.join("hard.log")).unwrap();
    let before = names(dir);
    for flag in ["--out", "--bus-out", "--roughness"] {
        for target in ["v.log", "sym.log", "hard.log", "./v.log"] {
            let mut args = vec!["replay", "v.log"];
            if flag != "--out" {
                args.extend_from_slice(&["--out", "est.csv"]);
            }
            args.extend_from_slice(&[flag, target]);
            let out = roadmu(dir, &args);
            let e = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{flag} {target}: {e}");
            assert!(
                e.contains(&format!("{flag} {target} is the same file as the input log v.log")),
                "{flag} {target}: {e}"
            );
            assert_eq!(std::fs::read(dir.join("v.log")).unwrap(), log, "{flag} {target}");
            assert_eq!(names(dir), before, "{flag} {target}: nothing written");
        }
    }
    // The input given through a link, the output by its own name.
    let out = roadmu(dir, &["replay", "sym.log", "--out", "est.csv", "--bus-out", "hard.log"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--bus-out hard.log is the same file as the input log sym.log"));
    // Two outputs to one file, one of them not there yet.
    let out = roadmu(dir, &["replay", "v.log", "--out", "a.csv", "--bus-out", "./a.csv"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--bus-out ./a.csv is the same file as --out a.csv"));
    assert_eq!(std::fs::read(dir.join("v.log")).unwrap(), log);
    assert_eq!(names(dir), before);
}

#[test]
fn a_failed_replay_leaves_the_old_outputs_and_no_temporary_file() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let old: [&[u8]; 3] = [b"old est.csv\n", b"old bus_out.log\n", b"old segments.csv\n"];
    let put_old = || {
        for (f, b) in OUTPUTS.iter().zip(old) {
            std::fs::write(dir.join(f), b).unwrap();
        }
    };
    let all = set(&["v.log", "est.csv", "bus_out.log", "segments.csv"]);
    // A bad line near the end, in strict mode: exit 2 naming the line, after most rows were
    // computed.
    let mut bad = log().to_vec();
    let lines = bad.iter().filter(|&&b| b == b'\n').count();
    bad.extend_from_slice(b"(1700000001.999999) vcan0 110#ZZ\n");
    put_old();
    let (out, files) = replay_all(dir, &bad, &["--strict"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains(&format!("v.log: line {}: ", lines + 1)), "{}", stderr(&out));
    assert_eq!(files, old.map(|b| Some(b.to_vec())));
    assert_eq!(names(dir), all);
    // An output that fails at its write (a full disk): the others are not replaced either.
    put_old();
    let (out, files) = replay_to(dir, log(), ["est.csv", "/dev/full", "segments.csv"], &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("writing /dev/full"), "{}", stderr(&out));
    assert_eq!(files, old.map(|b| Some(b.to_vec())));
    assert_eq!(names(dir), all);
    // An output whose directory does not exist.
    put_old();
    let (out, files) =
        replay_to(dir, log(), ["est.csv", "bus_out.log", "no-such-dir/segments.csv"], &[]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("no-such-dir/segments.csv"), "{}", stderr(&out));
    assert_eq!(files, old.map(|b| Some(b.to_vec())));
    assert_eq!(names(dir), all);
    // And the same replay, succeeding, replaces all three and leaves nothing else.
    let (out, files) = replay_all(dir, log(), &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    for (f, o) in files.iter().zip(old) {
        assert_ne!(f.as_deref(), Some(o));
    }
    assert_eq!(names(dir), all);
}

/// est.csv's data rows (the header dropped) with their `t_s` as text.
fn rows(est: &[u8]) -> Vec<(&str, &str)> {
    let text = std::str::from_utf8(est).unwrap();
    text.lines().skip(1).map(|l| (l.split(',').next().unwrap(), l)).collect()
}

/// The `(seconds)` of the line starting at `from` in `log`, as est.csv writes `t_s`.
fn time_at(log: &[u8], from: usize) -> f64 {
    let line = &log[from..];
    let close = line.iter().position(|&b| b == b')').unwrap();
    std::str::from_utf8(&line[1..close]).unwrap().parse().unwrap()
}

/// The lines of a candump log stamped before `t`.
fn lines_before(log: &[u8], t: f64) -> Vec<&[u8]> {
    line_starts(log)
        .into_iter()
        .take_while(|&from| time_at(log, from) < t)
        .map(|from| &log[from..from + log[from..].iter().position(|&b| b == b'\n').unwrap()])
        .collect()
}

/// The byte offsets where the log's lines start.
fn line_starts(log: &[u8]) -> Vec<usize> {
    std::iter::once(0)
        .chain(log.iter().enumerate().filter(|(_, &b)| b == b'\n').map(|(i, _)| i + 1))
        .filter(|&i| i < log.len())
        .collect()
}

/// How many of `rows` are stamped before `t`.
fn rows_before(rows: &[(&str, &str)], t: f64) -> usize {
    rows.iter().take_while(|(t_s, _)| t_s.parse::<f64>().unwrap() < t).count()
}

/// The summary's count of malformed lines.
fn skipped_count(stderr: &str) -> u64 {
    let line = stderr.lines().find(|l| l.contains(" malformed lines skipped, ")).unwrap();
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "malformed").unwrap();
    words[at - 1].parse().unwrap()
}

#[test]
fn a_log_cut_mid_line_gives_every_row_before_the_cut() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let log = log();
    let (clean, clean_files) = replay_ok(dir, log);
    assert_eq!(skipped_count(&clean), 0);
    let clean_est = clean_files[0].clone().unwrap();
    let clean_rows = rows(&clean_est);
    assert!(clean_rows.len() > 1900, "{} rows in 2 s at 1 kHz", clean_rows.len());
    let starts = line_starts(log);
    for fraction in [0.1, 0.37, 0.5, 0.83, 0.999] {
        let k = (starts.len() as f64 * fraction) as usize;
        let (from, to) = (starts[k], starts[k + 1] - 1);
        // Inside the timestamp, inside the interface name, one hex digit short of the line.
        for cut in [from + 5, from + 22, to - 1] {
            let what = format!("cut at byte {cut} (line {})", k + 1);
            let (e, files) = replay_ok(dir, &log[..cut]);
            assert_eq!(skipped_count(&e), 1, "{what}: {e}");
            assert!(e.contains(&format!("replay: v.log:{}: skipped: ", k + 1)), "{what}: {e}");
            let est = files[0].clone().unwrap();
            let got = rows(&est);
            // Every row before the cut line's time is the clean replay's; the rows at that
            // time are where the two logs differ.
            let t_cut = time_at(log, from);
            let before = rows_before(&clean_rows, t_cut);
            assert!(got.len() >= before, "{what}: {} rows", got.len());
            assert!(got.len() <= before + 1, "{what}: {} rows", got.len());
            assert!(got[..before] == clean_rows[..before], "{what}");
            // The output frames stamped before it too.
            let bus = files[1].clone().unwrap();
            let clean_bus = clean_files[1].as_ref().unwrap();
            assert_eq!(lines_before(&bus, t_cut), lines_before(clean_bus, t_cut), "{what}");
            assert!(!lines_before(&bus, t_cut).is_empty(), "{what}");
        }
    }
    // Strict: a cut is an error naming the line, and the outputs there stay as they were.
    let (_, clean_files) = replay_ok(dir, log);
    let k = starts.len() / 2;
    let (out, files) = replay_all(dir, &log[..starts[k] + 5], &["--strict"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains(&format!("v.log: line {}: ", k + 1)), "{}", stderr(&out));
    assert!(files == clean_files, "the clean replay's outputs are kept");
    assert_eq!(names(dir), set(&["v.log", "est.csv", "bus_out.log", "segments.csv"]));
}

#[test]
fn garbage_lines_in_a_log_are_skipped_named_and_change_no_row() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let log = log();
    let (_, clean_files) = replay_ok(dir, log);
    let starts = line_starts(log);
    let garbage: [&[u8]; 6] = [
        b"garbage\n",
        b"(1700000000.5\n",
        b"\xff\xfe binary \x00\n",
        b"(1700000000.500000) vcan0 110#0G\n",
        b"   \t (1700000000.500000)\n",
        b"(1700000000.500000) vcan0\n",
    ];
    let mut dirty = Vec::new();
    let mut bad_lines = Vec::new();
    let mut next = 0;
    // 12 garbage lines spread over the log, and a run of NULs longer than a line may be.
    for (i, at) in (1..=12).map(|i| (i, starts[starts.len() * i / 14])) {
        dirty.extend_from_slice(&log[next..at]);
        bad_lines.push(dirty.iter().filter(|&&b| b == b'\n').count() + 1);
        dirty.extend_from_slice(garbage[i % garbage.len()]);
        next = at;
    }
    dirty.extend_from_slice(&log[next..starts[starts.len() * 13 / 14]]);
    dirty.extend_from_slice(&vec![0u8; 100_000]);
    dirty.push(b'\n');
    dirty.extend_from_slice(&log[starts[starts.len() * 13 / 14]..]);
    let (e, files) = replay_ok(dir, &dirty);
    assert_eq!(skipped_count(&e), 13, "{e}");
    for line in &bad_lines[..10] {
        assert!(e.contains(&format!("replay: v.log:{line}: skipped: ")), "line {line}: {e}");
    }
    assert!(!e.contains(&format!("v.log:{}:", bad_lines[10])), "only ten named: {e}");
    assert!(e.contains("v.log: 3 more malformed lines skipped"), "{e}");
    assert!(files == clean_files, "the same frames give the same outputs");
    // The same log in strict mode stops at the first garbage line.
    let (out, files) = replay_all(dir, &dirty, &["--strict"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains(&format!("v.log: line {}: ", bad_lines[0])));
    assert!(files == clean_files, "the outputs are kept");
}

#[test]
fn a_log_cut_and_written_on_loses_only_the_cut_lines() {
    // A logger that lost power mid-line and appended after restarting: the partial line runs
    // into the next one (both lost); every later line is whole.
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let log = log();
    let (_, clean_files) = replay_ok(dir, log);
    let clean_est = clean_files[0].clone().unwrap();
    let clean_rows = rows(&clean_est);
    let starts = line_starts(log);
    let k = starts.len() / 3;
    let mut rejoined = log[..starts[k] + 30].to_vec();
    rejoined.extend_from_slice(&log[starts[k + 1]..]);
    let (e, files) = replay_ok(dir, &rejoined);
    assert_eq!(skipped_count(&e), 1, "{e}");
    assert!(e.contains(&format!("replay: v.log:{}: skipped: ", k + 1)), "{e}");
    let est = files[0].clone().unwrap();
    let got = rows(&est);
    let before = rows_before(&clean_rows, time_at(log, starts[k]));
    assert!(before > 500, "{before} rows before the cut");
    assert!(got[..before] == clean_rows[..before], "the rows before the cut");
    // Every sample after the damaged one still gives its row, at the clean replay's times.
    let times = |r: &[(&str, &str)]| r.iter().map(|(t, _)| t.to_string()).collect::<Vec<_>>();
    assert_eq!(times(&got), times(&clean_rows));
}

#[test]
fn a_failed_simulate_leaves_the_old_files_and_no_temporary_file() {
    // bus.log leads to a full disk: the write fails midway and truth.csv, written beside it,
    // must stay as it was.
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    std::fs::write(dir.join("truth.csv"), b"old truth\n").unwrap();
    std::os::unix::fs::symlink("/dev/full", dir.join("bus.log")).unwrap();
    let scenario =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios/scenario1_throttle.toml");
    let args =
        ["simulate", "--scenario", scenario.to_str().unwrap(), "--out", ".", "--duration", "2"];
    let out = roadmu(dir, &args);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("No space left on device"), "{}", stderr(&out));
    assert_eq!(std::fs::read(dir.join("truth.csv")).unwrap(), b"old truth\n");
    assert_eq!(names(dir), set(&["truth.csv", "bus.log"]));
    // Succeeding, it replaces truth.csv.
    std::fs::remove_file(dir.join("bus.log")).unwrap();
    let out = roadmu(dir, &args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(std::fs::read(dir.join("truth.csv")).unwrap().starts_with(b"t_s,"));
    assert_eq!(names(dir), set(&["truth.csv", "bus.log"]));
}

#[test]
fn ctrl_c_during_a_replay_leaves_the_old_output_and_no_temporary_file() {
    use std::io::Write;
    use std::time::{Duration, Instant};
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    std::fs::write(dir.join("est.csv"), b"old est.csv\n").unwrap();
    // The log from a FIFO whose writer stalls halfway: the replay waits in a read, its
    // temporary est.csv open, when Ctrl-C comes.
    let fifo = dir.join("v.log");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let child = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .current_dir(dir)
        .args(["-q", "replay", "v.log", "--out", "est.csv"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut writer = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
    writer.write_all(&log()[..log().len() / 2]).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while names(dir).len() < 3 {
        assert!(Instant::now() < deadline, "no temporary file: {:?}", names(dir));
        std::thread::sleep(Duration::from_millis(10));
    }
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    drop(writer);
    assert_eq!(out.status.code(), Some(130), "128 + SIGINT: {}", stderr(&out));
    assert!(stderr(&out).contains("stopped by signal 2"), "{}", stderr(&out));
    assert_eq!(std::fs::read(dir.join("est.csv")).unwrap(), b"old est.csv\n");
    assert_eq!(names(dir), set(&["v.log", "est.csv"]));
}
