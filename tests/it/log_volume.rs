//! The log of a rough-road drive stays readable (issue 15, item 7): corner validity flapping on
//! low-load dips is held back and summarised, not written a line per change.

use std::process::Command;

#[test]
fn a_60_s_rough_road_drive_writes_a_few_dozen_lines() {
    let out = Command::new(env!("CARGO_BIN_EXE_roadmu"))
        .args(["run", "--sim", "--scenario", "rough_class_e", "--duration", "60"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> =
        stderr.lines().filter(|l| l.contains("INFO") || l.contains("WARN")).collect();
    // Before the notice filter this drive wrote ~700 lines (12 a second); "a few dozen" is the
    // issue's bound: 6 status lines, the start-up and the end take about 15.
    assert!(lines.len() <= 36, "{} log lines:\n{}", lines.len(), lines.join("\n"));
    // The flapping is not hidden: the status lines count it.
    assert!(lines.iter().any(|l| l.contains("validity flaps under 2 s")), "{stderr}");
    // All inputs becoming valid at start is one line.
    let valid_lines = lines.iter().filter(|l| l.contains("Init -> Valid")).count();
    assert_eq!(valid_lines, 1, "{stderr}");
}
