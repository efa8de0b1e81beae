//! Road roughness end to end, as a user gets it: `roadmu simulate` (plant with sensor noise →
//! DBC frames in bus.log, truth.csv) → `roadmu replay --roughness` (the daemon's runtime and
//! its per-corner segmenters, i.e. what ROADMU_ROUGH_* carries) → the segments compared with
//! the true profile over the same time windows (`roadmu score --roughness`).
//!
//! The full table over all scenarios: `bash scripts/roughness_table.sh`.

use std::path::{Path, PathBuf};

use roadmu::shell::cmd::{replay, score, simulate};
use roadmu::shell::roughness_csv;
use roadmu::shell::roughness_score::totals;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Simulate and replay `scenario`; (segments.csv, truth.csv).
fn replayed(scenario: &str, dir: &Path) -> (PathBuf, PathBuf) {
    let _ = std::fs::remove_dir_all(dir);
    simulate::run(simulate::Args {
        scenario: root().join("config/scenarios").join(scenario),
        out: dir.to_path_buf(),
        seed: None,
        noise: true,
        dbc: None,
        duration: None,
        iface: "vcan0".to_string(),
    })
    .expect("simulate");
    let segments = dir.join("segments.csv");
    replay::run(replay::Args {
        log: dir.join("bus.log"),
        config: None,
        out: dir.join("est.csv"),
        bus_out: None,
        roughness: Some(segments.clone()),
    })
    .expect("replay");
    (segments, dir.join("truth.csv"))
}

#[test]
fn replayed_iri_is_within_ten_percent_of_the_truth_on_the_paper_scenarios() {
    let base = std::env::temp_dir().join(format!("roadmu-roughness-{}", std::process::id()));
    // (scenario, valid segments per corner at least): scenario 1 drives 250 m in 20 s,
    // scenario 2 about 530 m in 30 s; the first segment starts once the observer converged.
    for (scenario, min_segments) in
        [("scenario1_throttle.toml", 2), ("scenario2_speed_dry_to_snow.toml", 5)]
    {
        let (segments, truth) = replayed(scenario, &base.join(scenario));
        let rows = roughness_csv::parse(&std::fs::read_to_string(&segments).unwrap()).unwrap();
        // Every corner reports, and the last (open) segment of each is written as Incomplete.
        for c in ["FL", "FR", "RL", "RR"] {
            let last = rows.iter().rev().find(|r| r.corner == c).expect("rows for every corner");
            assert_eq!(last.reason, "Incomplete", "{scenario} {c}");
        }
        let s = score::roughness_against_truth(&segments, &truth, None).unwrap();
        for seg in &s.segments {
            let e = seg.relative_error();
            // The acceptance bound for IRI(ζ̂) against IRI(ζ) on the paper's scenarios
            // (ζ̂'s noise raises the IRI: +1 % to +6.3 % per segment measured).
            assert!(e.abs() < 0.10, "{scenario}: {seg:?}");
            assert_eq!(seg.class_estimate, seg.class_truth, "{scenario}: {seg:?}");
        }
        let t = totals(&s);
        assert_eq!(t.len(), 4, "{scenario}: {t:?}");
        for c in &t {
            assert!(c.segments >= min_segments, "{scenario}: {c:?}");
            // The truth side sees the scenarios' class D road: the class's geometric mean is
            // IRI ≈ 17.4 m/km (issue 9's vector); a corner's mean over a few random 100 m
            // segments scatters around it (16.5–18.2 m/km measured), the bound is ±30 %.
            assert!((12.0..25.0).contains(&c.iri_truth), "{scenario}: {c:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&base);
}
