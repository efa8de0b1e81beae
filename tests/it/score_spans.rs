//! `roadmu score` refuses what it cannot score instead of printing numbers: estimates outside
//! the truth's time span, and a `--from-s` after the last estimate. Through the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use roadmu::dynamics::observer::{Estimate, Validity};
use roadmu::gateway::signal_map::Corner;
use roadmu::shell::formats::estimates_csv;
use roadmu::shell::formats::text_buf::TextBuf;

const EPOCH: f64 = roadmu::shell::sim::LOG_EPOCH_S as f64;

/// The true signals at `t`: (ζ, Fx, Fn).
fn truth_at(t: f64) -> (f64, f64, f64) {
    let s = (2.0 * std::f64::consts::PI * 2.0 * t).sin();
    (0.03 * s, 1000.0 + 500.0 * s, 3750.0 + 1500.0 * s)
}

/// truth.csv with samples every 1 ms over [t0, t1] (one corner, RL).
fn truth_csv(t0_ms: i64, t1_ms: i64) -> String {
    let mut truth = String::from(
        "t_s,RL_road_m,RL_unsprung_disp_m,RL_tire_force_n,RL_normal_load_n,RL_friction,f3_n_m\n",
    );
    for i in t0_ms..=t1_ms {
        let t = i as f64 * 1e-3;
        let (zeta, fx, fnn) = truth_at(t);
        truth.push_str(&format!("{t},{zeta},{},{fx},{fnn},{},-10\n", 0.9 * zeta, fx / fnn));
    }
    truth
}

/// est.csv equal to the truth plus 1 mm on ζ̂, every 1 ms over [t0, t1], its times + `offset`.
fn est_csv(t0_ms: i64, t1_ms: i64, offset_s: f64) -> Vec<u8> {
    let mut est = TextBuf::default();
    est.push_bytes((estimates_csv::header(&[Corner::RL]) + "\n").as_bytes());
    for i in t0_ms..=t1_ms {
        let t = i as f64 * 1e-3;
        let (zeta, fx, fnn) = truth_at(t);
        let mut e = Estimate::<1> { t_s: t + offset_s, ..Default::default() };
        let c = &mut e.corners[0];
        c.road_m = zeta + 1e-3;
        c.unsprung_disp_m = 0.9 * zeta;
        c.tire_force_n = fx;
        c.normal_load_n = fnn;
        c.friction = fx / fnn;
        c.engine_friction_n_m = -10.0;
        c.validity = Validity::VALID;
        estimates_csv::write_row(&mut est, &e);
    }
    est.as_bytes().to_vec()
}

fn write(dir: &Path, est: &[u8], truth: &str) -> (PathBuf, PathBuf) {
    let (e, t) = (dir.join("est.csv"), dir.join("truth.csv"));
    std::fs::write(&e, est).unwrap();
    std::fs::write(&t, truth).unwrap();
    (e, t)
}

fn score(est: &Path, truth: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .arg("score")
        .args([est, truth])
        .args(extra)
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn estimates_beyond_the_truth_are_an_error_naming_both_spans() {
    let dir = tempfile::tempdir().unwrap();
    // Truth for the first second only, estimates for two.
    let (est, truth) = write(dir.path(), &est_csv(0, 2000, 0.0), &truth_csv(0, 1000));
    let out = score(&est, &truth, &[]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}{stderr}", text(&out.stdout));
    assert!(out.stdout.is_empty(), "nothing scored: {}", text(&out.stdout));
    assert!(stderr.contains("spans 0.000 s to 2.000 s"), "{stderr}");
    assert!(stderr.contains("spans 0.000 s to 1.000 s"), "{stderr}");
    assert!(stderr.contains("one observer step, 0.001000 s"), "{stderr}");
    // Estimates that start before the truth: likewise.
    let (est, truth) = write(dir.path(), &est_csv(0, 1000, 0.0), &truth_csv(500, 1000));
    let out = score(&est, &truth, &[]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
    assert!(text(&out.stderr).contains("spans 0.500 s to 1.000 s"), "{}", text(&out.stderr));
}

#[test]
fn estimates_in_log_time_are_reported_as_read_and_as_shifted() {
    let dir = tempfile::tempdir().unwrap();
    // A replay of a simulate log: epoch + t. The truth covers 0–1 s, the estimates 0–2 s.
    let (est, truth) = write(dir.path(), &est_csv(0, 2000, EPOCH), &truth_csv(0, 1000));
    let out = score(&est, &truth, &[]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("spans 1700000000.000 s to 1700000002.000 s (0.000 s to 2.000 s after"),
        "{stderr}"
    );
    assert!(stderr.contains("spans 0.000 s to 1.000 s"), "{stderr}");
}

#[test]
fn one_observer_step_beyond_each_end_is_scored() {
    let dir = tempfile::tempdir().unwrap();
    // Estimates 1 ms (one step) before and after the truth's 0.1–1 s: still scored.
    let (est, truth) = write(dir.path(), &est_csv(99, 1001, 0.0), &truth_csv(100, 1000));
    let out = score(&est, &truth, &[]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Two steps: refused.
    let (est, truth) = write(dir.path(), &est_csv(100, 1002, 0.0), &truth_csv(100, 1000));
    let out = score(&est, &truth, &[]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
}

#[test]
fn from_s_after_the_last_estimate_is_an_error_naming_the_option_and_the_span() {
    let dir = tempfile::tempdir().unwrap();
    let (est, truth) = write(dir.path(), &est_csv(0, 1000, 0.0), &truth_csv(0, 1000));
    for from in ["1e9", "1.001", "NaN"] {
        let out = score(&est, &truth, &["--from-s", from]);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--from-s {from}: {}", text(&out.stdout));
        assert!(stderr.contains(&format!("--from-s {}", from.parse::<f64>().unwrap())), "{stderr}");
        assert!(stderr.contains("spans 0.000 s to 1.000 s"), "{stderr}");
    }
    // At the last estimate: one sample, scored.
    let out = score(&est, &truth, &["--from-s", "1"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

#[test]
fn a_covered_span_scores_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let (est, truth) = write(dir.path(), &est_csv(0, 1000, EPOCH), &truth_csv(0, 1000));
    let out = score(&est, &truth, &["--from-s", "0.5"]);
    let stdout = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(!stdout.contains("NaN"), "{stdout}");
    let zeta = stdout.lines().find(|l| l.trim_start().starts_with("zeta")).expect(&stdout);
    let rmse: f64 = zeta.split_whitespace().nth(2).unwrap().parse().unwrap();
    // ζ̂ = ζ + 1 mm on every sample; printed to 5 decimals (and the shift's 0.24 µs time
    // rounding moves the interpolated truth by far less).
    assert!((rmse - 0.001).abs() <= 1e-5, "{zeta}");
}
