//! A steady drive on a flat road as input frames, for the daemon's integration tests.

use std::time::Duration;

use roadmu::dynamics::observer::Measurement;
use roadmu::dynamics::params::QuarterCarParams;
use roadmu::gateway::config::Config;
use roadmu::gateway::event::TimedFrame;
use roadmu::gateway::input_encoder::InputEncoder;

/// Vehicle speed of the drive.
pub const SPEED_M_S: f64 = 20.0;

/// A steady drive on a flat road: every force in balance (rolling resistance only).
pub fn steady() -> Measurement<4> {
    let p = QuarterCarParams::default();
    let wheel = SPEED_M_S / p.wheel_radius_m;
    // Fx = Cr·M·g balances rolling resistance; the wheel needs Tw = r·Fx.
    let tw = p.wheel_radius_m * p.rolling_resistance * p.static_load_n();
    let mut m = Measurement::<4> {
        vehicle_speed_m_s: SPEED_M_S,
        engine_speed_rad_s: wheel * p.gear_ratio,
        engine_torque_n_m: 4.0 * tw / p.gear_ratio,
        gear_ratio: p.gear_ratio,
        ..Default::default()
    };
    for c in m.corners.iter_mut() {
        c.wheel_speed_rad_s = wheel;
        c.wheel_torque_n_m = tw;
        c.sprung_accel_m_s2 = 0.0;
        c.unsprung_accel_m_s2 = 0.0;
    }
    m
}

/// Frames of `seconds` of steady driving at 1 kHz; `keep(t_ms, message_name)` filters them.
pub fn drive(cfg: &Config, seconds: f64, keep: impl Fn(u64, &str) -> bool) -> Vec<TimedFrame> {
    let mut enc = InputEncoder::new(cfg);
    let names: Vec<String> = cfg.inputs.iter().map(|m| m.plan.name().to_string()).collect();
    let m = steady();
    let mut out = Vec::new();
    let mut frames = Vec::new();
    for k in 0..(seconds * 1000.0) as u64 {
        frames.clear();
        enc.encode(&m, &mut frames);
        let t = Duration::from_millis(k);
        for (f, name) in frames.iter().zip(&names) {
            if keep(k, name) {
                out.push(TimedFrame { t, frame: *f });
            }
        }
    }
    out
}
