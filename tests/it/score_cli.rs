//! `roadmu score`: end to end through the binary on files written here.

use std::path::PathBuf;
use std::process::Command;

use roadmu::dynamics::observer::{Estimate, Validity};
use roadmu::gateway::signal_map::Corner;
use roadmu::shell::formats::estimates_csv;
use roadmu::shell::formats::text_buf::TextBuf;

use crate::common::scratch;

/// Truth: ζ = 0.03·sin, Fx = 1000 + 500·sin, Fn = 3750 + 1500·sin; the estimate is truth plus a
/// known error (ζ +1 mm, Fx +20 N) after 0.1 s and way off before.
fn write_files(dir: &std::path::Path) -> (PathBuf, PathBuf) {
    let mut truth = String::from("t_s,RL_road_m,RL_unsprung_disp_m,RL_tire_force_n,RL_normal_load_n,RL_friction,f3_n_m,surface\n");
    let mut est = TextBuf::default();
    est.push_bytes((estimates_csv::header(&[Corner::RL]) + "\n").as_bytes());
    for i in 0..2000 {
        let t = i as f64 * 1e-3;
        let s = (2.0 * std::f64::consts::PI * 2.0 * t).sin();
        let (zeta, fx, fnn) = (0.03 * s, 1000.0 + 500.0 * s, 3750.0 + 1500.0 * s);
        truth.push_str(&format!(
            "{t},{zeta},{},{fx},{fnn},{},{},dry\n",
            0.9 * zeta,
            fx / fnn,
            -10.0
        ));
        let off = if t < 0.1 { 10.0 } else { 1.0 };
        let mut e = Estimate::<1> { t_s: t, ..Default::default() };
        let c = &mut e.corners[0];
        c.road_m = zeta + off * 1e-3;
        c.unsprung_disp_m = 0.9 * zeta;
        c.tire_force_n = fx + off * 20.0;
        c.normal_load_n = fnn;
        c.friction = c.tire_force_n / fnn;
        c.engine_friction_n_m = -10.0;
        c.validity = Validity::VALID;
        estimates_csv::write_row(&mut est, &e);
    }
    let (ep, tp) = (dir.join("est.csv"), dir.join("truth.csv"));
    std::fs::write(&ep, est.as_bytes()).unwrap();
    std::fs::write(&tp, truth).unwrap();
    (ep, tp)
}

#[test]
fn score_prints_rmse_and_convergence_and_plots() {
    let dir = scratch();
    let (est, truth) = write_files(dir.path());
    let png = dir.path().join("plot.png");
    let out = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .args([
            "score",
            est.to_str().unwrap(),
            truth.to_str().unwrap(),
            "--plot",
            png.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    let zeta = stdout.lines().find(|l| l.trim_start().starts_with("zeta")).expect(&stdout);
    let fields: Vec<&str> = zeta.split_whitespace().collect();
    // RMSE = sqrt(0.05·(10 mm)² + 0.95·(1 mm)²) = 2.44 mm (0.1 s of 2 s at 10 mm); printed to 5 decimals.
    let rmse: f64 = fields[2].parse().unwrap();
    assert!((rmse - 0.00244).abs() < 1e-5, "{zeta}");
    // Converged once the 10 mm error stops: 0.1 s, to within one 50 ms window.
    assert!(zeta.contains("0.100 s") || zeta.contains("0.150 s"), "{zeta}");
    assert!(stdout.contains("baseline mu"), "{stdout}");
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
}

#[test]
fn score_rejects_bad_input_with_exit_code_2_and_the_line() {
    let dir = scratch();
    let (est, truth) = write_files(dir.path());
    let text = std::fs::read_to_string(&est).unwrap();
    let broken: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i == 5 { "1,2,3\n".to_string() } else { format!("{l}\n") })
        .collect();
    std::fs::write(&est, broken).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .args(["score", est.to_str().unwrap(), truth.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("est.csv:6: 3 fields, expected 8"), "{stderr}");
}

#[test]
fn score_reads_the_truth_csv_that_simulate_writes() {
    // The plant's actual truth.csv (4 corners, FL_zeta_m …, vehicle-wide f3_n_m), 0.3 s.
    let dir = scratch();
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/scenarios/scenario1_throttle.toml");
    let status = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .args(["simulate", "--scenario", scenario.to_str().unwrap(), "--out"])
        .arg(dir.path())
        .args(["--duration", "0.3"])
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let truth_path = dir.path().join("truth.csv");
    let text = std::fs::read_to_string(&truth_path).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| names.iter().position(|x| *x == n).unwrap_or_else(|| panic!("no {n}"));
    // An estimate equal to the truth except ζ̂ off by 1 mm on every corner.
    let corners = ["FL", "FR", "RL", "RR"];
    let mut est = TextBuf::default();
    est.push_bytes((estimates_csv::header(&Corner::ALL) + "\n").as_bytes());
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        let mut e = Estimate::<4> { t_s: v[col("t_s")], ..Default::default() };
        for (c, name) in e.corners.iter_mut().zip(corners) {
            let g = |q: &str| v[col(&format!("{name}_{q}"))];
            c.road_m = g("zeta_m") + 1e-3;
            c.unsprung_disp_m = g("zu_m");
            c.tire_force_n = g("fx_n");
            c.normal_load_n = g("fn_n");
            c.friction = g("mu");
            c.engine_friction_n_m = v[col("f3_n_m")];
            c.validity = Validity::VALID;
        }
        estimates_csv::write_row(&mut est, &e);
    }
    let est_path = dir.path().join("est.csv");
    std::fs::write(&est_path, est.as_bytes()).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .arg("score")
        .args([&est_path, &truth_path])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    for name in corners {
        assert!(stdout.contains(name), "corner {name} missing:\n{stdout}");
    }
    // ζ̂ RMSE is the 1 mm offset (printed in the report's unit, m or mm).
    assert!(stdout.contains("0.001") || stdout.contains("1.000"), "{stdout}");
}
