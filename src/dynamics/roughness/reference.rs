//! The roughness of a stretch of a *known* profile: what the estimator's segment should have
//! reported. Used to score the online segmenter against the simulator's truth (`roadmu score
//! --roughness`, the `run --sim` summary).
//!
//! The truth is a time series (t, s, ζ) with the travelled distance s of the wheel itself, so
//! no speed has to be integrated. A segment is identified by the time window [t0, t1] the
//! estimator spent on it (the car is on the same stretch of road at the same time, whatever
//! its speed sensor says). The profile between s(t0) and s(t1) is resampled on the
//! estimator's grid spacing; the golden car is warmed up over up to [`WARM_UP_M`] of the
//! profile before s(t0) (as the online meter runs on across consecutive valid segments), with
//! the usual 11 m lead-in initialization at the start of the warm-up.
//!
//! Allocates its resampled profile (it is an offline evaluation, not a step); never panics on
//! input: a window the series does not cover, or a profile too short, is an error value.

use super::iri::{IriError, IriMeter, LEAD_IN_M};
use super::iso8608::{ClassEstimator, FitBand, IsoClass};
use super::segment::welch_segment_len;
use crate::dynamics::spectrum::WelchConfig;

/// Profile before the window the golden car is run over before it is measured, m: the 11 m
/// lead-in plus 30 m (its slowest mode decays by e over about 7 m at 80 km/h).
pub const WARM_UP_M: f64 = LEAD_IN_M + 30.0;

/// Window ends this close outside the track's span are taken as its ends, s: the estimator's
/// sample times are sums of steps and differ from the truth's by round-off.
const TIME_SLACK_S: f64 = 1e-6;

/// A known profile as a time series: equal-length slices, `t_s` increasing, `distance_m`
/// non-decreasing (the wheel's travelled distance), `height_m` the profile under the wheel.
#[derive(Debug, Clone, Copy)]
pub struct ProfileTrack<'a> {
    /// Sample times, s.
    pub t_s: &'a [f64],
    /// Distance travelled by the wheel, m.
    pub distance_m: &'a [f64],
    /// Profile height ζ, m.
    pub height_m: &'a [f64],
}

/// The reference roughness of one window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowRoughness {
    /// Distance at the window's start, m (the track's distance scale).
    pub start_m: f64,
    /// Length of road in the window, m.
    pub length_m: f64,
    /// IRI over the window, m/km.
    pub iri_m_per_km: f64,
    /// Fitted Gd(n0), m³.
    pub gd_n0_m3: f64,
    /// ISO 8608 class (`None` if Gd(n0) is beyond class H).
    pub class: Option<IsoClass>,
}

/// Why a window has no reference value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// The slices differ in length, or a value is not finite.
    #[error("profile track: {0}")]
    Track(&'static str),
    /// The window is not inside the track's time span.
    #[error("window [{t0_s}, {t1_s}] s is outside the track's time span [{first_s}, {last_s}] s")]
    Outside {
        /// Window start, s.
        t0_s: f64,
        /// Window end, s.
        t1_s: f64,
        /// First track time, s.
        first_s: f64,
        /// Last track time, s.
        last_s: f64,
    },
    /// Too little road in the window for an IRI and a PSD.
    #[error("window covers {length_m:.2} m of road: too short for IRI and ISO 8608 class")]
    TooShort {
        /// Road length in the window, m.
        length_m: f64,
    },
    /// The golden car cannot be built for the spacing.
    #[error(transparent)]
    Iri(#[from] IriError),
}

impl ProfileTrack<'_> {
    fn check(&self) -> Result<(), ReferenceError> {
        let n = self.t_s.len();
        if self.distance_m.len() != n || self.height_m.len() != n {
            return Err(ReferenceError::Track("time, distance and height differ in length"));
        }
        if n < 2 {
            return Err(ReferenceError::Track("fewer than two samples"));
        }
        Ok(())
    }

    /// Linear interpolation of `y` at time `t` (inside the span).
    fn at_time(&self, y: &[f64], t: f64) -> f64 {
        let i = self.t_s.partition_point(|&x| x <= t).clamp(1, self.t_s.len() - 1);
        let (t0, t1) = (self.t_s[i - 1], self.t_s[i]);
        let f = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 1.0 };
        y[i - 1] + f * (y[i] - y[i - 1])
    }

    /// Heights on the grid s0 + j·dx for s0 + j·dx ≤ s1, interpolated in distance.
    fn resample(&self, s0: f64, s1: f64, dx: f64) -> Result<Vec<f64>, ReferenceError> {
        let (d, h) = (self.distance_m, self.height_m);
        let mut out = Vec::with_capacity(((s1 - s0) / dx) as usize + 2);
        // First sample with distance ≥ s0 (distance is non-decreasing).
        let mut i = d.partition_point(|&x| x < s0).max(1);
        let mut j = 0usize;
        loop {
            let s = s0 + j as f64 * dx;
            if s > s1 {
                break;
            }
            while i < d.len() - 1 && d[i] < s {
                i += 1;
            }
            let (a, b) = (d[i - 1], d[i]);
            let f = if b > a { ((s - a) / (b - a)).clamp(0.0, 1.0) } else { 1.0 };
            let z = h[i - 1] + f * (h[i] - h[i - 1]);
            if !z.is_finite() {
                return Err(ReferenceError::Track("non-finite height"));
            }
            out.push(z);
            j += 1;
        }
        Ok(out)
    }
}

/// The reference IRI and class of the road driven over in [t0, t1], on a grid of `dx_m`
/// (the estimator's spacing) with the ISO 8608 fit over `band`.
pub fn window_roughness(
    track: &ProfileTrack<'_>,
    t0_s: f64,
    t1_s: f64,
    dx_m: f64,
    band: FitBand,
) -> Result<WindowRoughness, ReferenceError> {
    track.check()?;
    let (first, last) = (track.t_s[0], track.t_s[track.t_s.len() - 1]);
    let inside = |t: f64| t.is_finite() && t >= first - TIME_SLACK_S && t <= last + TIME_SLACK_S;
    if !(inside(t0_s) && inside(t1_s) && t1_s > t0_s) {
        return Err(ReferenceError::Outside { t0_s, t1_s, first_s: first, last_s: last });
    }
    let (t0_s, t1_s) = (t0_s.clamp(first, last), t1_s.clamp(first, last));
    let s0 = track.at_time(track.distance_m, t0_s);
    let s1 = track.at_time(track.distance_m, t1_s);
    if !(s0.is_finite() && s1.is_finite()) {
        return Err(ReferenceError::Track("non-finite distance"));
    }
    let d0 = track.distance_m[0];
    // Whole grid steps of warm-up that the track covers, so the window starts on the grid.
    let warm_steps = ((s0 - d0).min(WARM_UP_M) / dx_m).floor().max(0.0);
    let start = s0 - warm_steps * dx_m;
    let grid = track.resample(start, s1, dx_m)?;
    let warm = (warm_steps as usize).min(grid.len());
    let segment = &grid[warm..];
    let mut meter = IriMeter::new(dx_m)?;
    for &z in &grid[..warm] {
        meter.push(z);
    }
    // Discard the warm-up's mean; the state runs on into the window.
    let _ = meter.take();
    for &z in segment {
        meter.push(z);
    }
    let length_m = s1 - s0;
    let too_short = ReferenceError::TooShort { length_m };
    let iri = meter.take().ok_or(too_short.clone())?;
    let welch = WelchConfig::hann(welch_segment_len(segment.len()));
    let mut classes = ClassEstimator::new(welch, dx_m, band).map_err(|_| too_short.clone())?;
    let e = classes.estimate(segment).map_err(|_| too_short)?;
    Ok(WindowRoughness {
        start_m: s0,
        length_m,
        iri_m_per_km: iri,
        gd_n0_m3: e.gd_n0_m3,
        class: e.class,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::roughness::iri::sinusoid_iri;
    use std::f64::consts::PI;

    /// A sinusoid driven at a speed that changes: (t, s, ζ) at `rate_hz`.
    fn track(seconds: f64, rate_hz: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (mut t, mut s, mut z) = (Vec::new(), Vec::new(), Vec::new());
        let mut dist = 0.0;
        for i in 0..=(seconds * rate_hz) as usize {
            let time = i as f64 / rate_hz;
            let v = 15.0 + 5.0 * (0.2 * time).sin();
            if i > 0 {
                dist += v / rate_hz;
            }
            t.push(time);
            s.push(dist);
            z.push(0.01 * (2.0 * PI * dist / 5.0).sin());
        }
        (t, s, z)
    }

    #[test]
    fn a_window_of_a_sinusoid_has_the_sinusoid_iri() {
        let (t, s, z) = track(30.0, 1000.0);
        let tr = ProfileTrack { t_s: &t, distance_m: &s, height_m: &z };
        let w = window_roughness(&tr, 10.0, 16.0, 0.05, FitBand::default()).unwrap();
        let expected = sinusoid_iri(0.01, 5.0);
        // Warmed-up golden car over a pure sinusoid: only the discretization of a 5 m wave on
        // a 0.05 m grid and the window's partial periods remain (the core tests bound the
        // sinusoid IRI itself at 1 %).
        assert!((w.iri_m_per_km / expected - 1.0).abs() < 0.01, "{w:?} vs {expected}");
        // The window's road length is the distance the wheel covered in it.
        let (a, b) = (s[10_000], s[16_000]);
        assert!((w.length_m - (b - a)).abs() < 1e-9 && (w.start_m - a).abs() < 1e-9);
    }

    #[test]
    fn windows_outside_or_too_short_are_errors() {
        let (t, s, z) = track(5.0, 100.0);
        let tr = ProfileTrack { t_s: &t, distance_m: &s, height_m: &z };
        let band = FitBand::default();
        assert!(matches!(
            window_roughness(&tr, 4.0, 6.0, 0.05, band),
            Err(ReferenceError::Outside { .. })
        ));
        assert!(matches!(
            window_roughness(&tr, 1.0, 1.01, 0.05, band),
            Err(ReferenceError::TooShort { .. })
        ));
        // An end past the span by round-off is the span's end.
        assert!(window_roughness(&tr, 1.0, 5.0 + 1e-12, 0.05, band).is_ok());
        let short = ProfileTrack { t_s: &t[..3], ..tr };
        assert!(matches!(
            window_roughness(&short, 0.0, 0.01, 0.05, band),
            Err(ReferenceError::Track(_))
        ));
    }
}
