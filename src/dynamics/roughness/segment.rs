//! The online per-corner roughness segmenter: (t, ζ̂, v) samples in, one report per road
//! segment out.
//!
//! Samples are resampled onto distance ([`super::resample`]); every grid point feeds the IRI
//! meter ([`super::iri`]) and the segment buffer. When the buffer holds one segment length of
//! profile, the segment closes: if every grid point in it was driven at or above the minimum
//! speed, the report carries the IRI of the segment and the ISO 8608 class of its Welch PSD
//! ([`super::iso8608`]); otherwise it is reported with [`SegmentValidity::LowSpeed`] and no values.
//! A non-finite sample or a time gap closes the open segment as [`SegmentValidity::Interrupted`]. An
//! estimate flagged invalid does too when [`SegmenterConfig::max_invalid_fraction`] is 0;
//! otherwise it is dropped and the profile bridged (interpolated from the last valid sample to
//! the next, which must come within the gap limit), and a segment whose bridged grid points
//! exceed that fraction of it closes as [`SegmentValidity::Interrupted`]; a
//! sample whose time does not increase or whose speed is implausible is dropped alone (the
//! profile is interpolated across it, and a run of them becomes a gap); [`Segmenter::finish`] closes it as
//! [`SegmentValidity::Incomplete`]. The golden car runs on across valid segments and restarts (a new
//! 11 m lead-in) after any segment that is not valid.
//!
//! All buffers are allocated in [`Segmenter::new`]; [`Segmenter::push`] never allocates, never
//! reads a clock and never panics on input. Every rejected sample is counted in
//! [`SegmenterStats`].

use super::iri::{IriError, IriMeter};
use super::iso8608::{ClassError, ClassEstimator, FitBand, IsoClass};
use super::resample::{DistanceResampler, DistanceSample, Rejection};
use crate::dynamics::spectrum::WelchConfig;

/// Settings of a segmenter (one per corner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmenterConfig {
    /// Length of a reported segment, m (default 100 m).
    pub segment_length_m: f64,
    /// Segments with any grid point driven slower than this are not evaluated, m/s
    /// (default 20 km/h).
    pub min_speed_m_s: f64,
    /// Spacing of the distance grid, m (default 0.05 m; ASTM E1926 wants ≤ 0.25 m).
    pub grid_spacing_m: f64,
    /// A longer pause between samples interrupts the segment, s (default 0.1 s).
    pub max_gap_s: f64,
    /// |v| above this is rejected as implausible, m/s (default 70 m/s = 252 km/h).
    pub max_speed_m_s: f64,
    /// Band of the ISO 8608 fit, cycles/m (default 0.011–2.83, clipped to the resolution).
    pub fit_band: FitBand,
    /// Largest fraction of a segment's grid points that may be bridged over estimates flagged
    /// invalid, 0 ≤ f < 0.5 (default 0.02: 2 m per 100 m; 0 = any invalid estimate
    /// interrupts the segment at once).
    pub max_invalid_fraction: f64,
}

impl Default for SegmenterConfig {
    fn default() -> Self {
        Self {
            segment_length_m: 100.0,
            min_speed_m_s: 20.0 / 3.6,
            grid_spacing_m: 0.05,
            max_gap_s: 0.1,
            max_speed_m_s: 70.0,
            fit_band: FitBand::default(),
            max_invalid_fraction: 0.02,
        }
    }
}

/// Why a segmenter configuration is unusable. Names the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SegmenterError {
    /// A field is out of its range.
    #[error("roughness setting `{field}` = {value}: expected {expected}")]
    Field {
        /// Field name as in [`SegmenterConfig`].
        field: &'static str,
        /// The value given.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The IRI model cannot be built for this spacing.
    #[error(transparent)]
    Iri(#[from] IriError),
    /// The class estimator cannot be built for this segment and spacing.
    #[error(transparent)]
    Class(#[from] ClassError),
}

/// Whether a report's values may be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentValidity {
    /// Full segment at or above the minimum speed: IRI and class are set.
    Valid = 0,
    /// Some of the segment was driven below the minimum speed: no values.
    LowSpeed = 1,
    /// Cut short by a rejected sample or a time gap: no values.
    Interrupted = 2,
    /// Cut short by [`Segmenter::finish`] (end of data): no values.
    Incomplete = 3,
}

/// One road segment's roughness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoughnessReport {
    /// Segments closed by this segmenter before this one.
    pub sequence: u64,
    /// Profile length the segment covers, m (the configured length unless cut short).
    pub length_m: f64,
    /// Time of the sample that closed the segment, s (the caller's clock).
    pub end_time_s: f64,
    /// IRI of the segment, m/km (valid segments only).
    pub iri_m_per_km: Option<f64>,
    /// ISO 8608 class (valid segments only).
    pub class: Option<IsoClass>,
    /// Fitted Gd(n0), m³ (valid segments only).
    pub gd_n0_m3: Option<f64>,
    /// Lowest speed over the segment's grid points, m/s.
    pub min_speed_m_s: f64,
    /// Whether the values may be used.
    pub validity: SegmentValidity,
}

/// Counters of everything the segmenter did not use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SegmenterStats {
    /// Samples offered to [`Segmenter::push`].
    pub samples: u64,
    /// Dropped: t, ζ̂ or v not finite.
    pub non_finite: u64,
    /// Dropped: the estimator flagged ζ̂ invalid.
    pub invalid_estimates: u64,
    /// Dropped: t not after the previous sample.
    pub time_not_increasing: u64,
    /// Dropped: |v| above the maximum.
    pub implausible_speed: u64,
    /// Time gaps that restarted the distance grid.
    pub gaps: u64,
    /// Segments closed, by validity: valid, low speed, interrupted, incomplete.
    pub segments: [u64; 4],
}

/// The per-corner online segmenter.
#[derive(Debug, Clone)]
pub struct Segmenter {
    resampler: DistanceResampler,
    open: OpenSegment,
}

/// Everything but the resampler: the open segment and what evaluates it.
#[derive(Debug, Clone)]
struct OpenSegment {
    config: SegmenterConfig,
    iri: IriMeter,
    class: ClassEstimator,
    /// Grid points of the open segment (capacity: one segment, never exceeded).
    buffer: Vec<f64>,
    /// Grid points per full segment.
    points: usize,
    min_speed_m_s: f64,
    sequence: u64,
    stats: SegmenterStats,
    /// Estimates flagged invalid were dropped since the last accepted sample: the grid points
    /// the next one emits are bridged.
    bridging: bool,
    /// Bridged grid points in the open segment.
    bridged: usize,
}

impl Segmenter {
    /// Validate `config` and allocate every buffer.
    pub fn new(config: SegmenterConfig) -> Result<Self, SegmenterError> {
        let c = config;
        check(
            "grid_spacing_m",
            c.grid_spacing_m,
            c.grid_spacing_m > 0.0 && c.grid_spacing_m <= 0.25,
            "0 < dx <= 0.25 m (ASTM E1926)",
        )?;
        check("max_gap_s", c.max_gap_s, c.max_gap_s > 0.0 && c.max_gap_s <= 1.0, "0 < gap <= 1 s")?;
        check(
            "max_speed_m_s",
            c.max_speed_m_s,
            c.max_speed_m_s > 0.0 && c.max_speed_m_s <= 150.0,
            "0 < v_max <= 150 m/s",
        )?;
        check(
            "min_speed_m_s",
            c.min_speed_m_s,
            c.min_speed_m_s >= 0.0 && c.min_speed_m_s < c.max_speed_m_s,
            "0 <= v_min < max_speed_m_s",
        )?;
        check(
            "max_invalid_fraction",
            c.max_invalid_fraction,
            (0.0..0.5).contains(&c.max_invalid_fraction),
            "0 <= fraction < 0.5",
        )?;
        // One push advances at most v_max·gap; a segment must be longer so that a push closes
        // at most one segment, and long enough to resolve n0 = 0.1 cycles/m in its spectrum.
        let step_m = c.max_speed_m_s * c.max_gap_s;
        check(
            "segment_length_m",
            c.segment_length_m,
            c.segment_length_m >= 20.0_f64.max(2.0 * step_m) && c.segment_length_m <= 10_000.0,
            "20 m (and 2·max_speed·max_gap) <= length <= 10 km",
        )?;
        let points = (c.segment_length_m / c.grid_spacing_m).round() as usize;
        let welch = WelchConfig::hann(welch_segment_len(points));
        Ok(Self {
            resampler: DistanceResampler::new(c.grid_spacing_m, c.max_gap_s, c.max_speed_m_s),
            open: OpenSegment {
                config,
                iri: IriMeter::new(c.grid_spacing_m)?,
                class: ClassEstimator::new(welch, c.grid_spacing_m, c.fit_band)?,
                buffer: Vec::with_capacity(points),
                points,
                min_speed_m_s: f64::INFINITY,
                sequence: 0,
                stats: SegmenterStats::default(),
                bridging: false,
                bridged: 0,
            },
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &SegmenterConfig {
        &self.open.config
    }

    /// Counters so far.
    pub fn stats(&self) -> &SegmenterStats {
        &self.open.stats
    }

    /// The ISO 8608 fit band actually used, cycles/m.
    pub fn fit_band(&self) -> (f64, f64) {
        self.open.class.band()
    }

    /// Feed one sample: time t (s), estimated profile height ζ̂ (m), vehicle speed v (m/s), and
    /// whether the estimator vouches for ζ̂ (the observer's `Validity::road_valid()`; pass
    /// `true` for a measured or simulated profile). An invalid estimate interrupts the open
    /// segment like a NaN does. Returns the report of a segment this sample closed, if any (at
    /// most one: the configuration guarantees a segment is longer than one step).
    pub fn push(
        &mut self,
        t_s: f64,
        height_m: f64,
        speed_m_s: f64,
        road_valid: bool,
    ) -> Option<RoughnessReport> {
        self.open.stats.samples += 1;
        if !road_valid {
            self.open.stats.invalid_estimates += 1;
            if self.open.config.max_invalid_fraction > 0.0 && self.resampler.last_time_s().is_some()
            {
                // Bridged: the next accepted sample interpolates across it (or, after more than
                // the gap limit, interrupts as a gap).
                self.open.bridging = true;
                return None;
            }
            let t_end = self.resampler.last_time_s().unwrap_or(t_s);
            self.resampler.reset();
            return self.open.interrupt(t_end);
        }
        let mut closed = None;
        let result = self.feed(t_s, height_m, speed_m_s, &mut closed);
        let Err(reason) = result else {
            self.open.bridging = false;
            return closed;
        };
        let stats = &mut self.open.stats;
        match reason {
            Rejection::NonFinite => stats.non_finite += 1,
            Rejection::Gap => stats.gaps += 1,
            // Dropped alone: the profile is interpolated across it (a run of them becomes a gap).
            Rejection::TimeNotIncreasing => {
                stats.time_not_increasing += 1;
                return closed;
            }
            Rejection::ImplausibleSpeed => {
                stats.implausible_speed += 1;
                return closed;
            }
        }
        // A non-finite estimate or a gap breaks the profile: close the open segment, start over.
        self.open.bridging = false;
        let t_end = self.resampler.last_time_s().unwrap_or(t_s);
        self.resampler.reset();
        let report = self.open.interrupt(t_end);
        if reason == Rejection::Gap {
            // The sample itself is good: it starts the new grid (cannot be rejected again,
            // and as a first point it cannot close a segment).
            let _ = self.feed(t_s, height_m, speed_m_s, &mut closed);
        }
        report
    }

    /// End of data: close the open segment (if it holds any profile) as incomplete.
    pub fn finish(&mut self, t_s: f64) -> Option<RoughnessReport> {
        self.resampler.reset();
        self.open.bridging = false;
        let report = (!self.open.buffer.is_empty())
            .then(|| self.open.close(t_s, SegmentValidity::Incomplete));
        self.open.iri.restart();
        report
    }

    fn feed(
        &mut self,
        t_s: f64,
        height_m: f64,
        speed_m_s: f64,
        closed: &mut Option<RoughnessReport>,
    ) -> Result<(), Rejection> {
        let open = &mut self.open;
        self.resampler.push(t_s, height_m, speed_m_s, |p| {
            if let Some(r) = open.point(p, t_s) {
                *closed = Some(r);
            }
        })
    }
}

/// A field check for [`Segmenter::new`].
fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), SegmenterError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(SegmenterError::Field { field, value, expected })
    }
}

/// The largest power of two ≤ points/3 (at least three half-overlapped Welch segments), ≥ 64.
pub(super) fn welch_segment_len(points: usize) -> usize {
    let target = (points / 3).max(64);
    1usize << (usize::BITS - 1 - target.leading_zeros())
}

impl OpenSegment {
    /// Add one grid point; close the segment when it is full.
    fn point(&mut self, p: DistanceSample, t_s: f64) -> Option<RoughnessReport> {
        self.buffer.push(p.height_m);
        self.iri.push(p.height_m);
        self.bridged += usize::from(self.bridging);
        self.min_speed_m_s = self.min_speed_m_s.min(p.speed_m_s);
        if self.buffer.len() < self.points {
            return None;
        }
        let validity = if self.min_speed_m_s < self.config.min_speed_m_s {
            SegmentValidity::LowSpeed
        } else if self.bridged as f64 > self.config.max_invalid_fraction * self.points as f64 {
            SegmentValidity::Interrupted
        } else {
            SegmentValidity::Valid
        };
        Some(self.close(t_s, validity))
    }

    /// The profile broke: close what is open (if anything) and restart the golden car.
    fn interrupt(&mut self, t_s: f64) -> Option<RoughnessReport> {
        let report =
            (!self.buffer.is_empty()).then(|| self.close(t_s, SegmentValidity::Interrupted));
        self.iri.restart();
        report
    }

    /// Close the open segment with `validity`, evaluating it only if valid. The golden car
    /// runs on after a valid segment and restarts after any other.
    fn close(&mut self, t_s: f64, validity: SegmentValidity) -> RoughnessReport {
        let mut report = RoughnessReport {
            sequence: self.sequence,
            length_m: self.buffer.len() as f64 * self.config.grid_spacing_m,
            end_time_s: t_s,
            iri_m_per_km: None,
            class: None,
            gd_n0_m3: None,
            min_speed_m_s: self.min_speed_m_s,
            validity,
        };
        if validity == SegmentValidity::Valid {
            report.iri_m_per_km = self.iri.take();
            if let Ok(e) = self.class.estimate(&self.buffer) {
                report.gd_n0_m3 = Some(e.gd_n0_m3);
                report.class = e.class;
            }
            let finite = report.iri_m_per_km.is_some_and(f64::is_finite);
            if !finite || report.class.is_none() {
                // Unreachable with finite input (the resampler rejects non-finite samples);
                // kept so a value is never broadcast as valid without being one.
                report.validity = SegmentValidity::Interrupted;
            }
        }
        if report.validity != SegmentValidity::Valid {
            self.iri.restart();
        }
        self.stats.segments[report.validity as usize] += 1;
        self.sequence += 1;
        self.min_speed_m_s = f64::INFINITY;
        self.bridged = 0;
        self.buffer.clear();
        report
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::roughness::iri::sinusoid_iri;
    use crate::dynamics::roughness::synthetic::waviness2_profile;
    use std::f64::consts::PI;

    /// Drive a profile given as a function of distance with speed v(t), sampled at `rate_hz`.
    fn drive(
        seg: &mut Segmenter,
        profile: impl Fn(f64) -> f64,
        speed: impl Fn(f64) -> f64,
        rate_hz: f64,
        duration_s: f64,
    ) -> Vec<RoughnessReport> {
        let h = 1.0 / rate_hz;
        let (mut s, mut v_prev) = (0.0, speed(0.0));
        let mut out = Vec::new();
        for i in 0..=(duration_s * rate_hz) as usize {
            let t = i as f64 * h;
            let v = speed(t);
            if i > 0 {
                s += 0.5 * (v_prev + v) * h;
            }
            v_prev = v;
            out.extend(seg.push(t, profile(s), v, true));
        }
        out
    }

    #[test]
    fn sinusoid_segments_report_the_sinusoid_iri() {
        let mut seg = Segmenter::new(SegmenterConfig::default()).unwrap();
        let (amp, wavelength) = (0.01, 5.0);
        let reports = drive(
            &mut seg,
            |s| amp * (2.0 * PI * s / wavelength).sin(),
            |_| 80.0 / 3.6,
            100.0,
            27.5,
        );
        // 27.5 s at 22.2 m/s = 611 m: six full segments.
        assert_eq!(reports.len(), 6);
        let expected = sinusoid_iri(amp, wavelength);
        for (i, r) in reports.iter().enumerate() {
            assert_eq!(r.validity, SegmentValidity::Valid);
            assert_eq!(r.sequence, i as u64);
            // 2000 grid points of 0.05 m.
            assert!((r.length_m - 100.0).abs() < 1e-9);
            let iri = r.iri_m_per_km.unwrap();
            // Linear interpolation of 0.22 m time samples attenuates a 5 m wave by ~0.3 %;
            // the first segment also holds the lead-in transient.
            assert!((iri / expected - 1.0).abs() < 0.02, "segment {i}: {iri} vs {expected}");
        }
        assert_eq!(seg.stats().segments, [6, 0, 0, 0]);
        let last = seg.finish(27.5).unwrap();
        assert_eq!(last.validity, SegmentValidity::Incomplete);
        assert!(last.iri_m_per_km.is_none() && last.length_m < 100.0);
    }

    #[test]
    fn class_is_recovered_segment_by_segment() {
        let dx = 0.01;
        for (i, class) in IsoClass::ALL.iter().take(5).enumerate() {
            let road =
                waviness2_profile(class.geometric_mean_m3(), (0.011, 2.83), dx, 16, 60 + i as u64);
            let at = |s: f64| {
                let j = ((s / dx) as usize).min(road.len() - 2);
                let f = s / dx - j as f64;
                road[j] + f * (road[j + 1] - road[j])
            };
            let mut seg = Segmenter::new(SegmenterConfig::default()).unwrap();
            // 60 km/h for 36 s = 600 m at 1 kHz.
            let reports = drive(&mut seg, at, |_| 60.0 / 3.6, 1000.0, 36.5);
            assert_eq!(reports.len(), 6);
            for r in &reports {
                assert_eq!(r.class, Some(*class), "{r:?}");
            }
        }
    }

    #[test]
    fn low_speed_segments_are_skipped_and_the_rest_evaluated() {
        let mut seg = Segmenter::new(SegmenterConfig::default()).unwrap();
        // 50 km/h, then 15 km/h from t = 10 s to 40 s (125 m), then 50 km/h again.
        let speed = |t: f64| if (10.0..40.0).contains(&t) { 15.0 / 3.6 } else { 50.0 / 3.6 };
        let reports = drive(&mut seg, |s| 0.01 * (2.0 * PI * s / 10.0).sin(), speed, 200.0, 70.0);
        let kinds: Vec<SegmentValidity> = reports.iter().map(|r| r.validity).collect();
        // Distance: 0–139 m fast, 139–264 m slow, then fast to 681 m.
        assert_eq!(
            kinds,
            [
                SegmentValidity::Valid,
                SegmentValidity::LowSpeed,
                SegmentValidity::LowSpeed,
                SegmentValidity::Valid,
                SegmentValidity::Valid,
                SegmentValidity::Valid
            ]
        );
        for r in &reports {
            assert_eq!(r.iri_m_per_km.is_some(), r.validity == SegmentValidity::Valid);
            assert_eq!(r.class.is_some(), r.validity == SegmentValidity::Valid);
        }
        let expected = sinusoid_iri(0.01, 10.0);
        for r in reports.iter().filter(|r| r.validity == SegmentValidity::Valid) {
            // As in the constant-speed test; the restarted car has a fresh lead-in.
            assert!((r.iri_m_per_km.unwrap() / expected - 1.0).abs() < 0.02, "{r:?}");
        }
    }

    #[test]
    fn bad_samples_and_gaps_interrupt_and_are_counted() {
        // No bridging: an invalid estimate interrupts at once.
        let config = SegmenterConfig { max_invalid_fraction: 0.0, ..Default::default() };
        let mut seg = Segmenter::new(config).unwrap();
        let v = 20.0;
        let mut t = 0.0;
        let mut reports = Vec::new();
        let step = |seg: &mut Segmenter, t: f64, z: f64, v: f64, ok: bool| seg.push(t, z, v, ok);
        for _ in 0..200 {
            reports.extend(step(&mut seg, t, 0.001, v, true));
            t += 0.01;
        }
        // 39.8 m in: a NaN height interrupts.
        reports.extend(step(&mut seg, t, f64::NAN, v, true));
        for _ in 0..100 {
            t += 0.01;
            reports.extend(step(&mut seg, t, 0.001, v, true));
        }
        // A 0.5 s gap interrupts; the sample after it starts the new grid.
        t += 0.5;
        reports.extend(step(&mut seg, t, 0.001, v, true));
        // Time going backwards and an absurd speed are dropped alone.
        reports.extend(step(&mut seg, t - 0.2, 0.001, v, true));
        reports.extend(step(&mut seg, t + 0.005, 0.001, 500.0, true));
        for _ in 0..10 {
            t += 0.01;
            reports.extend(step(&mut seg, t, 0.001, v, true));
        }
        // The estimator flags ζ̂ invalid: the open segment (10 steps of 0.2 m) is interrupted.
        reports.extend(step(&mut seg, t + 0.01, 0.001, v, false));
        assert_eq!(reports.len(), 3, "{reports:?}");
        assert!(reports.iter().all(|r| r.validity == SegmentValidity::Interrupted));
        // Grid points 0..=796 (0.05 m) before the NaN; 99 steps of 0.2 m after it.
        assert!((reports[0].length_m - 39.85).abs() < 1e-9, "{}", reports[0].length_m);
        assert!((reports[1].length_m - 19.8).abs() < 1e-9, "{}", reports[1].length_m);
        // The third segment kept growing across the dropped samples: 2.0 m is 40 or 41 grid
        // points (the end lands on the grid up to round-off).
        assert!((reports[2].length_m - 2.025).abs() < 0.026, "{}", reports[2].length_m);
        let st = *seg.stats();
        assert_eq!((st.samples, st.non_finite, st.invalid_estimates, st.gaps), (315, 1, 1, 1));
        assert_eq!((st.time_not_increasing, st.implausible_speed), (1, 1));
        assert_eq!(st.segments, [0, 0, 3, 0]);
        assert_eq!(seg.finish(t), None);
        reports.extend(step(&mut seg, t + 0.02, 0.001, v, true));
        assert_eq!(seg.finish(t + 0.02).map(|r| r.validity), Some(SegmentValidity::Incomplete));
    }

    #[test]
    fn short_invalid_runs_are_bridged_and_too_many_interrupt() {
        let run = |invalid: &dyn Fn(usize) -> bool| {
            let mut seg = Segmenter::new(SegmenterConfig::default()).unwrap();
            let (h, v) = (1e-3, 20.0);
            let mut out = Vec::new();
            for i in 0..=5_200 {
                let t = i as f64 * h;
                let z = 0.01 * (2.0 * PI * v * t / 10.0).sin();
                out.extend(seg.push(t, z, v, !invalid(i)));
            }
            (out, *seg.stats())
        };
        let expected = sinusoid_iri(0.01, 10.0);
        // One 20 ms run (0.4 m, 8 of 2000 grid points) in each segment: bridged, still valid.
        let (out, st) = run(&|i| i % 5000 >= 2500 && i % 5000 < 2520);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(out[0].validity, SegmentValidity::Valid);
        // 0.4 m of a 10 m wave interpolated linearly: the IRI moves by well under 1 %.
        assert!((out[0].iri_m_per_km.unwrap() / expected - 1.0).abs() < 0.02, "{out:?}");
        assert_eq!(st.invalid_estimates, 20);
        // Six 50 ms runs (6 m, 300 grid points > 2 % of 2000): interrupted at the segment's end.
        let (out, _) = run(&|i| (500..3500).contains(&i) && i % 500 < 50);
        assert_eq!(out[0].validity, SegmentValidity::Interrupted, "{out:?}");
        assert!((out[0].length_m - 100.0).abs() < 1e-9 && out[0].iri_m_per_km.is_none());
        // A 200 ms run is longer than the gap limit: the next valid sample interrupts.
        let (out, st) = run(&|i| (1000..1200).contains(&i));
        assert_eq!(out[0].validity, SegmentValidity::Interrupted, "{out:?}");
        assert!((out[0].length_m - 20.0).abs() < 0.05, "{out:?}");
        assert_eq!(st.gaps, 1);
    }

    #[test]
    fn configuration_errors_name_the_field() {
        let bad = [
            ("grid_spacing_m", SegmenterConfig { grid_spacing_m: 0.5, ..Default::default() }),
            ("segment_length_m", SegmenterConfig { segment_length_m: 5.0, ..Default::default() }),
            ("min_speed_m_s", SegmenterConfig { min_speed_m_s: f64::NAN, ..Default::default() }),
            ("max_gap_s", SegmenterConfig { max_gap_s: 0.0, ..Default::default() }),
            ("max_speed_m_s", SegmenterConfig { max_speed_m_s: -1.0, ..Default::default() }),
            (
                "max_invalid_fraction",
                SegmenterConfig { max_invalid_fraction: 0.7, ..Default::default() },
            ),
        ];
        for (name, c) in bad {
            match Segmenter::new(c) {
                Err(SegmenterError::Field { field, .. }) => assert_eq!(field, name),
                other => panic!("{name}: {other:?}"),
            }
        }
        let e = Segmenter::new(bad[1].1).unwrap_err().to_string();
        assert!(e.contains("segment_length_m") && e.contains("20 m"), "{e}");
    }

    #[test]
    fn welch_length_is_a_power_of_two_with_three_segments() {
        assert_eq!(welch_segment_len(2000), 512);
        assert_eq!(welch_segment_len(4000), 1024);
        assert_eq!(welch_segment_len(100), 64);
    }
}
