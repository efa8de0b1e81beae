//! The road under an airborne tire: the causal conditional mean of ζ during a lift-off.
//!
//! While the tire is off the road (F̂n at its floor) ζ is not observable, but two things are
//! known at time t (data up to t only):
//! - the road at take-off, ζ0 (the last contact estimate), and how far the road has moved
//!   under the wheel since, s − s0 = ∫|v| dt;
//! - the tire has not touched down yet: ζ ≤ b = ẑu + (F̂n − M·g)/kr at every sample since
//!   take-off (b is the accelerometer-mode contact estimate itself, which in the air, F̂n ≈ 0,
//!   is the physical bound ẑu − M·g/kr).
//!
//! An ISO 8608 road of slope exponent −2 is, along the distance, a Brownian motion: increments
//! over a distance Δ have the variance q·Δ with q = 2π²·n0²·Gd(n0) (the one-sided slope PSD
//! (2π·n0)²·Gd(n0), halved: two-sided). Holding ζ0 ignores the second piece of knowledge: a
//! Brownian path conditioned to stay below a barrier it started on drifts away from it (a
//! Brownian meander's mean grows like √(π·q·Δ/2)), so the hold (or the bound) is biased
//! upward. The estimate here is the assumed-density filter of that conditional law: a Gaussian
//! N(m, P) of ζ, started at (ζ0, 0); per sample the prediction P += q·|v|·h, then the
//! constraint ζ ≤ b by moment matching of the Gaussian truncated above at b:
//!
//! ```text
//! α = (b − m)/√P,  λ = φ(α)/Φ(α)  (inverse Mills ratio)
//! m ← m − √P·λ,    P ← P·(1 − α·λ − λ²)
//! ```
//!
//! On scenario 1 (accelerometer mode, seeds 2015, 1–3) a grid filter of the same model (the
//! exact Bayesian recursion on 750 cells) scored within 0.03 percentage points of this, and a
//! second state for the road slope (the tire envelope smooths the road below ~0.1 m) gained
//! nothing measurable: the one-state filter is kept.
//!
//! q is estimated online from the contact estimates (the road's roughness is not configured):
//! the squared increment of ζ̂ over every [`DIFFUSION_SPAN_M`] of road in contact, divided by
//! the distance, averaged (a running mean over the first samples, then exponentially over
//! about [`DIFFUSION_MEMORY`] increments). Until the first increment the ISO class-D
//! geometric mean ([`DIFFUSION_PRIOR_M2_PER_M`]) stands in. Increments spanning a lift-off are
//! not used (their end is an estimate, not a contact value).
//!
//! No allocation, no panics (every input finite is the caller's invariant; a non-finite one
//! only makes the estimate non-finite until the next contact).

use std::f64::consts::PI;

/// Distance over which a contact increment of ζ̂ is taken for q, m: well above the tire
/// envelope (~0.1 m, which smooths shorter increments) and the sensor-noise floor (0.2 mm of
/// ζ̂ noise adds 2·(0.2 mm)²/0.5 m = 1.6e-7 m²/m, < 0.1 % of class D's q).
pub const DIFFUSION_SPAN_M: f64 = 0.5;

/// Number of increments the exponential average of q remembers (50 m of road at the span):
/// the squared increment of a Brownian motion scatters by √2 of its mean, so 100 of them
/// give q to about 14 %.
pub const DIFFUSION_MEMORY: f64 = 100.0;

/// q of the ISO 8608 class-D geometric mean, m²/m: 2π²·n0²·Gd(n0) with n0 = 0.1 cycles/m and
/// Gd(n0) = 1024e-6 m³. Used only before the first contact increment.
pub const DIFFUSION_PRIOR_M2_PER_M: f64 = 2.0 * PI * PI * 0.01 * 1024e-6;

/// φ(α)/Φ(α) of the standard normal (the inverse Mills ratio of a truncation above at α).
///
/// With Φ(α) = erfc(−α/√2)/2 this is √(2/π)/erfcx(−α/√2), erfcx(x) = exp(x²)·erfc(x): the
/// scaled form stays finite where Φ underflows (α ≪ 0, λ → −α). erfcx is the Chebyshev fit of
/// Numerical Recipes (erfcc, fractional error < 1.2e-7 for x ≥ 0) without its exp(−x²)
/// factor; for x < 0, erfcx(x) = 2·exp(x²) − erfcx(−x). Beyond α = 8, λ < 6e-15: 0.
pub fn inverse_mills_ratio(alpha: f64) -> f64 {
    if alpha > 8.0 {
        return 0.0;
    }
    let x = -alpha / std::f64::consts::SQRT_2;
    let scaled = |z: f64| {
        let t = 1.0 / (1.0 + 0.5 * z);
        let poly = -1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77))))))));
        t * poly.exp()
    };
    let erfcx = if x >= 0.0 { scaled(x) } else { 2.0 * (x * x).exp() - scaled(-x) };
    (2.0 / PI).sqrt() / erfcx
}

/// The lift-off road estimate of one corner (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftOffRoad {
    /// q̂: the road's diffusion rate along the distance, m²/m.
    diffusion_m2_per_m: f64,
    /// Number of increments averaged into q̂ so far (capped at the memory).
    increments: f64,
    /// ζ̂ at the start of the current contact increment, m (NaN: none yet).
    anchor_m: f64,
    /// Road travelled since the anchor, m.
    since_anchor_m: f64,
    /// In the air: the mean m of ζ, m (NaN while in contact).
    mean_m: f64,
    /// In the air: the variance P of ζ, m².
    variance_m2: f64,
}

impl Default for LiftOffRoad {
    fn default() -> Self {
        Self::new()
    }
}

impl LiftOffRoad {
    /// In contact, with the class-D prior for q.
    pub fn new() -> Self {
        Self {
            diffusion_m2_per_m: DIFFUSION_PRIOR_M2_PER_M,
            increments: 0.0,
            anchor_m: f64::NAN,
            since_anchor_m: 0.0,
            mean_m: f64::NAN,
            variance_m2: 0.0,
        }
    }

    /// q̂, m²/m.
    pub fn diffusion_m2_per_m(&self) -> f64 {
        self.diffusion_m2_per_m
    }

    /// True between the first airborne sample and the next contact.
    pub fn airborne(&self) -> bool {
        !self.mean_m.is_nan()
    }

    /// Forget the current increment and any lift-off (the observer re-initialises); q̂ stays.
    pub fn restart(&mut self) {
        self.anchor_m = f64::NAN;
        self.mean_m = f64::NAN;
    }

    /// A contact sample: the road estimate `road_m` after `distance_m` of road since the last
    /// sample. Ends a lift-off and updates q̂.
    pub fn contact(&mut self, distance_m: f64, road_m: f64) {
        if self.airborne() {
            // Touchdown: start a fresh increment here (the last one ended in the air).
            self.mean_m = f64::NAN;
            self.anchor_m = f64::NAN;
        }
        if self.anchor_m.is_nan() {
            self.anchor_m = road_m;
            self.since_anchor_m = 0.0;
            return;
        }
        self.since_anchor_m += distance_m;
        if self.since_anchor_m >= DIFFUSION_SPAN_M {
            let d = road_m - self.anchor_m;
            let sample = d * d / self.since_anchor_m;
            self.increments = (self.increments + 1.0).min(DIFFUSION_MEMORY);
            self.diffusion_m2_per_m += (sample - self.diffusion_m2_per_m) / self.increments;
            self.anchor_m = road_m;
            self.since_anchor_m = 0.0;
        }
    }

    /// An airborne sample: `distance_m` of road since the last sample, the contact bound
    /// `bound_m` (ζ ≤ b), and the take-off road `take_off_m` (used on the first airborne
    /// sample only). Returns the conditional mean of ζ.
    pub fn airborne_step(&mut self, distance_m: f64, bound_m: f64, take_off_m: f64) -> f64 {
        if !self.airborne() {
            self.mean_m = take_off_m;
            self.variance_m2 = 0.0;
        }
        self.variance_m2 += self.diffusion_m2_per_m * distance_m.abs();
        let sd = self.variance_m2.sqrt();
        if sd == 0.0 {
            // No road has passed (or q̂ = 0): only the bound is news.
            self.mean_m = self.mean_m.min(bound_m);
            return self.mean_m;
        }
        let alpha = (bound_m - self.mean_m) / sd;
        let lambda = inverse_mills_ratio(alpha);
        // Truncated above at b: the mean stays below b, the variance shrinks (never grows;
        // the clamp only guards the cancellation in 1 − αλ − λ² for α ≪ 0).
        self.mean_m = (self.mean_m - sd * lambda).min(bound_m);
        self.variance_m2 *= (1.0 - alpha * lambda - lambda * lambda).clamp(0.0, 1.0);
        self.mean_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_mills_ratio_matches_the_normal_distribution() {
        // Reference: φ(α)/(erfc(−α/√2)/2) in double precision (Python's math.erfc).
        for (alpha, want) in [
            (0.0, 0.797_884_560_802_865_4),
            (1.0, 0.287_599_970_939_178_4),
            (-1.0, 1.525_135_276_160_981),
            (3.0, 0.004_437_839_042_125_664),
            (-3.0, 3.283_098_654_930_434),
            (-6.0, 6.158_482_604_544_581),
            (-10.0, 10.098_093_233_962_423),
        ] {
            let got = inverse_mills_ratio(alpha);
            // The erfc fit's fractional error is below 1.2e-7.
            assert!(((got - want) / want).abs() < 2e-7, "α {alpha}: {got} vs {want}");
        }
        assert_eq!(inverse_mills_ratio(9.0), 0.0);
        assert!(inverse_mills_ratio(-1e6).is_finite());
    }

    #[test]
    fn the_prior_is_class_d() {
        // 2π²·0.01·1024e-6 = 2.0213e-4 m²/m (the NOTES' class-D road: σ ≈ 14 mm per √m).
        assert!((DIFFUSION_PRIOR_M2_PER_M - 2.0213e-4).abs() < 1e-8);
    }

    #[test]
    fn diffusion_is_learned_from_contact_increments() {
        // A straight ramp of slope c sampled every 0.125 m (exact in binary): every 0.5 m
        // increment is c·0.5, so q̂ = (c·0.5)²/0.5 from the first increment on.
        let mut r = LiftOffRoad::new();
        let c = 0.04;
        for k in 0..400 {
            r.contact(0.125, c * 0.125 * k as f64);
        }
        let want = c * c * 0.5;
        // Round-off of the ramp values only.
        assert!((r.diffusion_m2_per_m() / want - 1.0).abs() < 1e-9, "{}", r.diffusion_m2_per_m());
        // A lift-off in between does not enter q̂ (its increment ends on an estimate).
        let before = r.diffusion_m2_per_m();
        r.airborne_step(0.125, -1.0, 0.0);
        r.contact(0.125, 0.0);
        for k in 1..=4 {
            r.contact(0.125, c * 0.125 * k as f64);
        }
        assert!((r.diffusion_m2_per_m() / before - 1.0).abs() < 1e-9);
    }

    #[test]
    fn airborne_estimate_starts_at_take_off_and_stays_below_the_bound() {
        let mut r = LiftOffRoad::new();
        r.contact(0.0, 0.010);
        // At rest in the air (no road passes): the take-off value, clipped by the bound.
        assert_eq!(r.airborne_step(0.0, 0.02, 0.010), 0.010);
        assert_eq!(r.airborne_step(0.0, 0.005, 0.010), 0.005);
        r.contact(0.0, 0.0);
        // Moving, bound fixed at the take-off value: the mean of a Brownian motion from the
        // barrier, kept below it, is −√(π·q·Δ/2) (the Brownian meander's mean).
        let q = r.diffusion_m2_per_m();
        let mut e = 0.0;
        let steps = 400;
        for _ in 0..steps {
            e = r.airborne_step(0.001, 0.0, 0.0);
            assert!(e <= 0.0);
        }
        let meander = -(PI * q * 0.4 / 2.0).sqrt();
        // Moment matching per step approximates the exact law (measured 2.2 % off): 5 %.
        assert!((e / meander - 1.0).abs() < 0.05, "{e} vs meander {meander}");
        assert!(r.airborne());
        r.contact(0.001, -0.01);
        assert!(!r.airborne());
    }
}
