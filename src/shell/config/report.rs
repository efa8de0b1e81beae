//! The report of `roadmu check-config <file>`: exactly the validation the daemon runs at start, then a summary
//! of what the file configures and the observer design report (eq. 23–24). Exit 2 with every
//! problem listed (file, dotted key, what was expected) when the file is not valid.

use crate::gateway::config::Config;

/// What a valid configuration sets up, as printed by check-config.
pub fn summary(cfg: &Config) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "{}: valid", cfg.source);
    let _ = writeln!(
        s,
        "bus: {} (CAN{}), tick {:?}, reopen backoff {:?}..{:?}, {} send attempts",
        cfg.bus.interface,
        if cfg.needs_fd { " FD" } else { "" },
        cfg.bus.tick,
        cfg.bus.backoff_initial,
        cfg.bus.backoff_max,
        cfg.bus.tx_attempts
    );
    let _ =
        writeln!(s, "inputs: {} messages (kernel filter on exactly these IDs)", cfg.inputs.len());
    for m in &cfg.inputs {
        let names: Vec<&str> = m.signals.iter().map(|x| x.name.as_str()).collect();
        let _ = writeln!(
            s,
            "  {:>8} {:<22} cycle {:?}, timeout {:?}, E2E {}: {}",
            m.plan.id().to_string(),
            m.plan.name(),
            m.cycle,
            m.timeout,
            m.e2e.map_or("none".to_string(), |e| format!("{} id {}", e.profile.name(), e.data_id)),
            names.join(", ")
        );
    }
    let _ = writeln!(s, "outputs: {} messages", cfg.outputs.len());
    for o in &cfg.outputs {
        let q: Vec<String> = o.fields.iter().map(|f| f.quantity.to_string()).collect();
        let _ = writeln!(
            s,
            "  {:>8} {:<22} every {:?}, E2E {}: {}",
            o.plan.id().to_string(),
            o.plan.name(),
            o.cycle,
            o.e2e.map_or("none".to_string(), |e| format!("{} id {}", e.profile.name(), e.data_id)),
            q.join(", ")
        );
    }
    let o = &cfg.observer;
    let _ = writeln!(
        s,
        "observer: {:.0} Hz, mode {:?}, {:?} super-twisting, {:?} hold, re-init after {} s gap, tire damping {} N·s/m",
        1.0 / o.nominal_step_s,
        o.mode,
        o.discretization,
        o.hold,
        o.max_gap_s,
        o.tire_damping_n_s_per_m
    );
    let _ = writeln!(s, "{}", cfg.design);
    match &cfg.roughness {
        Some(seg) => {
            let r = seg.config();
            let (lo, hi) = seg.fit_band();
            let _ = writeln!(
                s,
                "roughness: {} m segments per corner (IRI ASTM E1926, ISO 8608 class fitted over \
                 {lo:.3}-{hi:.2} cycles/m), skipped below {:.1} km/h, {} m grid, interrupted by a \
                 gap over {} s or more than {:.1} % bridged over invalid road estimates, speeds \
                 over {:.0} km/h dropped",
                r.segment_length_m,
                r.min_speed_m_s * 3.6,
                r.grid_spacing_m,
                r.max_gap_s,
                100.0 * r.max_invalid_fraction,
                r.max_speed_m_s * 3.6
            );
        }
        None => {
            let _ = writeln!(s, "roughness: disabled");
        }
    }
    for w in &cfg.warnings {
        let _ = writeln!(s, "warning: {w}");
    }
    s
}
