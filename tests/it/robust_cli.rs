//! The binary under ordinary shell habits and hostile input (issue 15): output into a closed
//! pipe, a 64 KiB signal name, a log with every frame sent twice, two corners given one set of
//! signals, SIGTERM right after start.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_roadmu");

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

fn roadmu(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.arg("-q").args(args);
    c
}

fn run_ok(mut cmd: Command) -> String {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{cmd:?}: {}\n{err}", out.status);
    err
}

/// A 3 s drive of scenario 1 simulated into `dir` (bus.log, truth.csv) and replayed (est.csv,
/// bus_out.log).
fn drive(dir: &Path) {
    let d = dir.to_str().unwrap();
    let scenario = repo("config/scenarios/scenario1_throttle.toml");
    run_ok(roadmu(&[
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--out",
        d,
        "--duration",
        "3",
    ]));
    replay(dir, "bus.log", "est.csv", "bus_out.log");
}

/// Replay `dir/log` into `dir/est` and `dir/bus_out`; the summary (stderr).
fn replay(dir: &Path, log: &str, est: &str, bus_out: &str) -> String {
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    run_ok(roadmu(&["replay", &p(log), "--out", &p(est), "--bus-out", &p(bus_out)]))
}

/// `cmd` with stdout a pipe whose reader takes the first line and closes it (`| head -1`):
/// exit status, that line, stderr. The rest of the output may already sit in the pipe when it
/// closes (then no write fails); [`reader_gone`] makes the failure certain.
fn head_1(mut cmd: Command) -> (ExitStatus, String, String) {
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut child = cmd.spawn().unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    (out.status, first, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `cmd` with stdout a pipe whose reader has already closed it: the first write fails with
/// EPIPE whatever the timing. Exit status and stderr.
fn reader_gone(mut cmd: Command) -> (ExitStatus, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = cmd.stdout(writer).stderr(Stdio::piped()).output().unwrap();
    (out.status, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `cmd` with stdout and stderr one pipe whose reader has already closed it (`2>&1 | true`):
/// the exit status (a panic message would go nowhere, its status 101 does not).
fn all_output_gone(mut cmd: Command) -> ExitStatus {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    cmd.stderr(writer.try_clone().unwrap()).stdout(writer).status().unwrap()
}

/// The rule of `roadmu::shell::exit`: a closed pipe ends the command with status 0, quietly.
fn assert_quiet_end(what: &str, status: ExitStatus, stderr: &str) {
    assert_eq!(status.code(), Some(0), "{what}: {status}\n{stderr}");
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    assert!(!stderr.contains("roadmu: error"), "{what}: a closed pipe is no error: {stderr}");
}

#[test]
fn score_run_sim_and_check_config_end_quietly_on_a_closed_pipe() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    drive(dir);
    let (est, truth) = (dir.join("est.csv"), dir.join("truth.csv"));
    let config = repo("config/roadmu.toml");
    let cases: [(&str, Vec<&str>, &str); 3] = [
        ("score", vec!["score", est.to_str().unwrap(), truth.to_str().unwrap()], "corner FL"),
        ("run --sim", vec!["run", "--sim", "--duration", "2"], "simulated 2.00 s"),
        ("check-config", vec!["check-config", config.to_str().unwrap()], ": valid"),
    ];
    for (what, args, first_line) in cases {
        let (status, first, stderr) = head_1(roadmu(&args));
        assert!(first.contains(first_line), "{what}: {first}");
        assert_quiet_end(what, status, &stderr);
        let (status, stderr) = reader_gone(roadmu(&args));
        assert_quiet_end(what, status, &stderr);
        // Without -q: the log lines (tracing) fail on the closed stderr too.
        let mut loud = Command::new(BIN);
        loud.args(&args);
        assert_eq!(all_output_gone(loud).code(), Some(0), "{what} 2>&1");
    }
}

/// A DBC whose message has two signals named by 65 536 repeated letters and one short one.
fn long_names_dbc(dir: &Path) -> PathBuf {
    let (a, b) = ("A".repeat(65_536), "B".repeat(65_536));
    let text = format!(
        "VERSION \"\"\n\nBU_: ECU\n\nBO_ 100 LONG: 8 ECU\n SG_ {a} : 0|8@1+ (1,0) [0|0] \"\" ECU\n \
         SG_ {b} : 8|8@1+ (1,0) [0|0] \"\" ECU\n SG_ Short : 16|8@1+ (1,0) [0|0] \"\" ECU\n"
    );
    let path = dir.join("long.dbc");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn dbc_with_a_64_kib_signal_name_prints_it_and_ends_quietly_on_a_closed_pipe() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let dbc = long_names_dbc(dir);
    let out = roadmu(&["dbc", dbc.to_str().unwrap()]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}: {}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(
        text.contains(&format!("\n  {}  0|8@1+", "A".repeat(65_536))),
        "whole name, then the layout"
    );
    assert!(text.contains("\n  Short  16|8@1+"), "short names align among themselves");
    // Two 64 KiB lines: more than a pipe holds (64 KiB), so here the write after the first
    // line fails for certain.
    assert!(text.len() > 2 * 65_536);
    let (status, first, stderr) = head_1(roadmu(&["dbc", dbc.to_str().unwrap()]));
    assert!(first.ends_with("long.dbc: 1 messages, 3 signals\n"), "{first}");
    assert_quiet_end("dbc | head -1", status, &stderr);
    let (status, stderr) = reader_gone(roadmu(&["dbc", dbc.to_str().unwrap()]));
    assert_quiet_end("dbc", status, &stderr);
    assert_eq!(all_output_gone(roadmu(&["dbc", dbc.to_str().unwrap()])).code(), Some(0));
}

/// A candump line's time in microseconds and the rest of the line.
fn stamp(line: &str) -> (u64, &str) {
    // `(1700000000.123456) vcan0 110#…`
    let (stamp, rest) = line.split_once(')').unwrap();
    let (s, us) = stamp.trim_start_matches('(').split_once('.').unwrap();
    (s.parse::<u64>().unwrap() * 1_000_000 + us.parse::<u64>().unwrap(), rest)
}

/// Every frame of `log` twice, the copy `dt_us` later: right after its original, or with the
/// lines in time order (as a logger writes them).
fn doubled(log: &str, dt_us: u64, time_order: bool) -> String {
    let mut lines: Vec<(u64, usize, String)> = Vec::new();
    for (i, line) in log.lines().enumerate() {
        let (t, rest) = stamp(line);
        lines.push((t, i, line.to_string()));
        let t = t + dt_us;
        lines.push((t, i, format!("({}.{:06}){rest}", t / 1_000_000, t % 1_000_000)));
    }
    if time_order {
        lines.sort_by_key(|(t, i, _)| (*t, *i));
    }
    lines.into_iter().map(|(_, _, l)| l + "\n").collect()
}

fn counter(summary: &str, name: &str) -> u64 {
    let at = summary.find(&format!(" {name}=")).unwrap_or_else(|| panic!("{name}: {summary}"));
    let digits: String =
        summary[at + name.len() + 2..].chars().take_while(char::is_ascii_digit).collect();
    digits.parse().unwrap()
}

#[test]
fn a_log_with_every_frame_sent_twice_gives_the_clean_estimates_and_counts_the_repeats() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    drive(dir);
    let log = std::fs::read_to_string(dir.join("bus.log")).unwrap();
    let frames = log.lines().count() as u64;
    let clean = replay(dir, "bus.log", "clean.csv", "clean_out.log");
    assert_eq!(counter(&clean, "e2e_repeated"), 0);
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    for (dt_us, time_order) in [(0, false), (10, true), (10, false)] {
        let what = format!("copies +{dt_us} us{}", if time_order { " in time order" } else { "" });
        std::fs::write(dir.join("twice.log"), doubled(&log, dt_us, time_order)).unwrap();
        let summary = replay(dir, "twice.log", "twice.csv", "twice_out.log");
        assert!(read("twice.csv") == read("clean.csv"), "{what}: est.csv differs");
        assert_eq!(counter(&summary, "e2e_repeated"), frames, "{what}: {summary}");
        assert_eq!(counter(&summary, "accepted"), counter(&clean, "accepted"), "{summary}");
        assert_eq!(counter(&summary, "e2e_counter"), 0, "{what}: {summary}");
        assert_eq!(counter(&summary, "dropped"), 0, "{what}: {summary}");
        assert!(!summary.contains("ended Invalid"), "{what}: {summary}");
        let (out, clean_out) = (read("twice_out.log"), read("clean_out.log"));
        if dt_us == 0 || time_order {
            assert!(out == clean_out, "{what}: --bus-out differs");
            continue;
        }
        // A copy 10 µs after its original comes before the next message's original at the
        // original time: the gateway's clock (the latest frame time) is then up to 10 µs ahead
        // when a sample completes, and so are the output frames' times; their data are the same.
        assert_eq!(out.lines().count(), clean_out.lines().count(), "{what}");
        for (a, b) in out.lines().zip(clean_out.lines()) {
            let ((ta, ra), (tb, rb)) = (stamp(a), stamp(b));
            assert!(ra == rb && (tb..=tb + dt_us).contains(&ta), "{what}: {a} for {b}");
        }
    }
}

/// The shipped config with the DBC path made absolute, FR's corner table given FL's signals
/// and `shared` as `[inputs] shared_signals`.
fn fr_given_fl(dir: &Path, shared: &str) -> PathBuf {
    let mut text = std::fs::read_to_string(repo("config/roadmu.toml")).unwrap();
    let dbc = repo("dbc/roadmu.dbc");
    text = text.replace("\"../dbc/roadmu.dbc\"", &format!("{:?}", dbc.to_str().unwrap()));
    for q in ["SprungDisp", "SprungVel", "UnsprungVel", "SprungAccel", "UnsprungAccel"] {
        text = text.replacen(&format!("\"{q}_FR\""), &format!("\"{q}_FL\""), 1);
    }
    text = text.replacen("shared_signals = []", &format!("shared_signals = {shared}"), 1);
    let path = dir.join(format!("shared-{}.toml", shared.len()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn check_config_refuses_two_corners_on_one_set_of_signals_unless_the_config_says_so() {
    let tmp = crate::common::scratch();
    let dir = tmp.path();
    let bad = fr_given_fl(dir, "[]");
    let out = roadmu(&["check-config", bad.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("signals.FR.sprung_velocity: DBC signal \"SprungVel_FL\" (message SUSP_FL) already feeds signals.FL.sprung_velocity"),
        "{err}"
    );
    let all = "[\"SprungDisp_FL\", \"SprungVel_FL\", \"UnsprungVel_FL\", \"SprungAccel_FL\", \"UnsprungAccel_FL\"]";
    let meant = fr_given_fl(dir, all);
    let out = roadmu(&["check-config", meant.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// SIGPIPE is ignored in `/proc/<pid>/status`: Rust's runtime has started (every Rust program
/// ignores it right before `main`), so the program's own code runs.
fn runtime_started(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else { return false };
    let ignored = status.lines().find_map(|l| l.strip_prefix("SigIgn:")).unwrap_or("0");
    u64::from_str_radix(ignored.trim(), 16).is_ok_and(|mask| mask & (1 << (13 - 1)) != 0)
}

#[test]
fn sigterm_5_ms_after_start_gives_the_clean_exit_every_time() {
    use nix::sys::signal::{kill, Signal};
    use nix::unistd::Pid;
    let mut late = 0;
    for i in 0..20 {
        let child = roadmu(&["run", "--sim", "--realtime"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let spawned = Instant::now();
        // 5 ms after spawn, but not before the program runs: exec, dynamic loading and waiting
        // for a core on a loaded host come first (`--version` took 2 to 14 ms here at a load
        // of 9 on 2 cores), and no program handles a signal before its first instruction.
        let at = spawned + Duration::from_millis(5);
        while !runtime_started(child.id()) {
            assert!(spawned.elapsed() < Duration::from_secs(10), "run {i}: never started");
            std::thread::sleep(Duration::from_micros(100));
        }
        if Instant::now() > at {
            late += 1;
        }
        std::thread::sleep(at.saturating_duration_since(Instant::now()));
        kill(Pid::from_raw(child.id() as i32), Signal::SIGTERM).unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "run {i}: {}\n{err}", out.status);
        assert!(err.contains("roadmu: stopped (Signal)"), "run {i}: {err}");
    }
    eprintln!("{late} of 20 SIGTERMs went as the runtime started, later than 5 ms after spawn");
}
