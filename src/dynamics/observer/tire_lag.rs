//! The road profile from the effective road of a damped tire: τ·ζ̇ + ζ = ζe.
//!
//! With tire damping ct the tire force is kr·(ζe − zu) − ct·żu with ζe = ζ + τ·ζ̇, τ = ct/kr
//! (`crate::dynamics::model`, module docs). What the road channel (or, in accelerometer mode,
//! the force balance) delivers is ζe; ζ follows by the first-order lag 1/(τ·s + 1). The lag is
//! discretized exactly for an input that is linear between samples (first-order hold, as for
//! the known inputs): with a = exp(−h/τ) and the slope s = (ζe,k − ζe,k−1)/h,
//!
//! ```text
//! ζk = a·(ζk−1 − ζe,k−1 + τ·s) + ζe,k − τ·s
//! ```
//!
//! (the particular solution of a ramp input is the ramp delayed by τ). Unconditionally stable
//! (0 < a < 1) at any step; at τ = 0 it is the identity. a is cached per step size, so a fixed
//! sample rate costs no exp() per step. No allocation, no panics.

/// The lag state of one corner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TireLag {
    /// τ = ct/kr, s (0: identity).
    tau_s: f64,
    /// ζe at the previous sample, m.
    prev_input_m: f64,
    /// ζ at the previous sample, m.
    prev_output_m: f64,
    /// The step `decay` was computed for, s.
    h_cached: f64,
    /// exp(−h/τ) for `h_cached`.
    decay: f64,
}

impl TireLag {
    /// A lag with time constant `tau_s` ≥ 0, s (0 passes the input through).
    pub fn new(tau_s: f64) -> Self {
        Self { tau_s, prev_input_m: 0.0, prev_output_m: 0.0, h_cached: f64::NAN, decay: 0.0 }
    }

    /// Start from rest at the effective road `input_m` (ζ = ζe, ζ̇ = 0); returns ζ.
    pub fn reset(&mut self, input_m: f64) -> f64 {
        self.prev_input_m = input_m;
        self.prev_output_m = input_m;
        input_m
    }

    /// The previous output ζ, m.
    pub fn output_m(&self) -> f64 {
        self.prev_output_m
    }

    /// Advance by `h_s` > 0 to the new effective road `input_m`; returns ζ.
    pub fn step(&mut self, h_s: f64, input_m: f64) -> f64 {
        if self.tau_s <= 0.0 {
            return self.reset(input_m);
        }
        if h_s != self.h_cached {
            self.h_cached = h_s;
            self.decay = (-h_s / self.tau_s).exp();
        }
        let lag = self.tau_s * (input_m - self.prev_input_m) / h_s;
        let out = self.decay * (self.prev_output_m - self.prev_input_m + lag) + input_m - lag;
        self.prev_input_m = input_m;
        self.prev_output_m = out;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn zero_time_constant_is_the_identity() {
        let mut lag = TireLag::new(0.0);
        lag.reset(0.3);
        for (k, x) in [0.1, -0.2, 0.05].into_iter().enumerate() {
            assert_eq!(lag.step(1e-3 * (k + 1) as f64, x), x);
        }
    }

    #[test]
    fn recovers_the_road_from_its_effective_road() {
        // ζ = a road-like sum of sines up to 30 Hz; ζe = ζ + τ·ζ̇ with τ = 100/210000 s (the
        // plant's tire). Sampled at 1 kHz (h ≈ 2τ), the lag must give ζ back.
        let tau = 100.0 / 210_000.0;
        let parts = [(0.02, 1.3), (0.005, 7.0), (0.001, 30.0)];
        let zeta = |t: f64| parts.iter().map(|(a, f)| a * (2.0 * PI * f * t).sin()).sum::<f64>();
        let rate = |t: f64| {
            parts.iter().map(|(a, f)| a * 2.0 * PI * f * (2.0 * PI * f * t).cos()).sum::<f64>()
        };
        let mut lag = TireLag::new(tau);
        let h = 1e-3;
        lag.reset(zeta(0.0) + tau * rate(0.0));
        let (mut worst_raw, mut worst): (f64, f64) = (0.0, 0.0);
        for k in 1..3000 {
            let t = k as f64 * h;
            let input = zeta(t) + tau * rate(t);
            let out = lag.step(h, input);
            if t > 0.05 {
                worst_raw = worst_raw.max((input - zeta(t)).abs());
                worst = worst.max((out - zeta(t)).abs());
            }
        }
        // The uncorrected ζe is off by τ·ζ̇ (≈ 0.16 mm peak here); the lag's residue is the
        // first-order hold's curvature error, h²·ζ̈/8-order: demand 20× less.
        assert!(worst_raw > 1e-4, "the test must see the damping term: {worst_raw}");
        assert!(worst < worst_raw / 20.0, "lag error {worst} vs uncorrected {worst_raw}");
    }

    #[test]
    fn a_ramp_comes_out_delayed_by_tau_and_exact() {
        // ζ = c·t gives ζe = c·(t + τ); the exact discretization returns c·t at every sample
        // once started consistently (the initial error decays by exp(−h/τ) per step).
        let (tau, c, h) = (5e-4, 0.7, 1e-3);
        let mut lag = TireLag::new(tau);
        lag.reset(c * tau);
        let mut out = 0.0;
        for k in 1..50 {
            out = lag.step(h, c * (k as f64 * h + tau));
        }
        // Round-off of a few dozen operations on values ≈ 0.03.
        assert!((out - c * 49.0 * h).abs() < 1e-12, "{out}");
    }
}
