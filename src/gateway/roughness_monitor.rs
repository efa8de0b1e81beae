//! The daemon's road-roughness meter: one [`Segmenter`] per corner, fed once per observer step
//! with the corner's ζ̂, whether the road estimate is valid (the observer's road validity and
//! the corner's input qualifiers, [`Reasons::road_valid`]) and the measured vehicle speed.
//! Holds the last closed segment of every corner: that is what the `ROADMU_ROUGH_<corner>`
//! outputs carry ([`RoughnessMonitor::value`]) until the next one closes.
//!
//! Also keeps an odometer (the trapezoidal integral of the measured speed, paused over time
//! gaps) so every segment can be placed on the drive: [`SegmentRecord::start_m`], and the
//! time window [`SegmentRecord::start_t_s`]..`report.end_time_s` the car spent on it.
//!
//! Never allocates in [`RoughnessMonitor::step`] (the segmenters' buffers are sized in
//! [`RoughnessMonitor::new`], at start and on reload), never reads a clock (time is the observer's
//! sample time), never reports a value as valid that the segmenter did not report as valid.

use crate::dynamics::observer::Estimate;
use crate::dynamics::roughness::segment::{
    RoughnessReport, SegmentValidity, Segmenter, SegmenterStats,
};
use crate::gateway::output_map::RoughQuantity;
use crate::gateway::reason::Reasons;
use crate::gateway::signal_map::Corner;

/// One closed segment of one corner, placed on the drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentRecord {
    /// Under which wheel.
    pub corner: Corner,
    /// Time of the sample the segment started at, s (observer time).
    pub start_t_s: f64,
    /// Odometer at that sample, m (measured speed integrated since the daemon started).
    pub start_m: f64,
    /// What the segmenter reported (its `end_time_s` ends the window).
    pub report: RoughnessReport,
}

impl SegmentRecord {
    /// Why the segment has no values, in words ("" when valid).
    pub fn reason(&self) -> &'static str {
        match self.report.validity {
            SegmentValidity::Valid => "",
            SegmentValidity::LowSpeed => "driven below the minimum speed",
            SegmentValidity::Interrupted => "road estimate invalid, non-finite or a time gap",
            SegmentValidity::Incomplete => "end of data before the segment was complete",
        }
    }
}

#[derive(Debug, Clone)]
struct CornerMeter {
    segmenter: Segmenter,
    /// (time, odometer) of the sample the open segment started at.
    start: Option<(f64, f64)>,
    last: Option<SegmentRecord>,
}

/// The four corners' segmenters and their last segments. See the module docs.
#[derive(Debug, Clone)]
pub struct RoughnessMonitor {
    /// Empty when roughness is disabled.
    corners: Vec<CornerMeter>,
    odometer_m: f64,
    /// (time, speed) of the previous step.
    prev: Option<(f64, f64)>,
    max_gap_s: f64,
}

impl RoughnessMonitor {
    /// Four corners configured like the validated prototype (`None`: disabled, every step is
    /// a no-op). Each corner's segmenter is built afresh with `Segmenter::new` (a clone would
    /// hold buffers with no spare capacity, and allocate when a segment first fills them).
    pub fn new(prototype: Option<&Segmenter>) -> Self {
        let corners = prototype.map_or_else(Vec::new, |p| {
            Corner::ALL
                .iter()
                .map(|_| CornerMeter {
                    // The configuration was validated by building `p`, so this succeeds; the
                    // clone is only a fallback that never runs.
                    segmenter: Segmenter::new(*p.config()).unwrap_or_else(|_| p.clone()),
                    start: None,
                    last: None,
                })
                .collect()
        });
        let max_gap_s = prototype.map_or(0.0, |p| p.config().max_gap_s);
        Self { corners, odometer_m: 0.0, prev: None, max_gap_s }
    }

    /// Whether roughness is computed at all.
    pub fn enabled(&self) -> bool {
        !self.corners.is_empty()
    }

    /// Distance driven so far by the odometer, m.
    pub fn odometer_m(&self) -> f64 {
        self.odometer_m
    }

    /// One observer step at time `t_s` with vehicle speed `speed_m_s`; `on_segment` gets every
    /// segment this step closed.
    pub fn step(
        &mut self,
        t_s: f64,
        speed_m_s: f64,
        estimate: &Estimate<4>,
        reasons: &[Reasons; 4],
        mut on_segment: impl FnMut(&SegmentRecord),
    ) {
        if !self.enabled() {
            return;
        }
        if let Some((t0, v0)) = self.prev {
            let dt = t_s - t0;
            if dt > 0.0 && dt <= self.max_gap_s && speed_m_s.is_finite() && v0.is_finite() {
                self.odometer_m += 0.5 * (v0.max(0.0) + speed_m_s.max(0.0)) * dt;
            }
        }
        self.prev = Some((t_s, speed_m_s));
        for (k, m) in self.corners.iter_mut().enumerate() {
            let height = estimate.corners[k].road_m;
            let ok = reasons[k].road_valid();
            let accepted = ok && t_s.is_finite() && height.is_finite() && speed_m_s.is_finite();
            let here = accepted.then_some((t_s, self.odometer_m));
            match m.segmenter.push(t_s, height, speed_m_s, ok) {
                Some(report) => {
                    let (start_t_s, start_m) = m.start.unwrap_or((report.end_time_s, 0.0));
                    let record =
                        SegmentRecord { corner: Corner::ALL[k], start_t_s, start_m, report };
                    m.last = Some(record);
                    on_segment(&record);
                    // This sample (if used) is the first of the next segment.
                    m.start = here;
                }
                None if m.start.is_none() => m.start = here,
                None => {}
            }
        }
    }

    /// End of data at `t_s`: close every open segment as incomplete.
    pub fn finish(&mut self, t_s: f64, mut on_segment: impl FnMut(&SegmentRecord)) {
        for (k, m) in self.corners.iter_mut().enumerate() {
            if let Some(report) = m.segmenter.finish(t_s) {
                let (start_t_s, start_m) = m.start.unwrap_or((t_s, self.odometer_m));
                let record = SegmentRecord { corner: Corner::ALL[k], start_t_s, start_m, report };
                m.last = Some(record);
                on_segment(&record);
            }
            m.start = None;
        }
        self.prev = None;
    }

    /// The last closed segment of corner `c`.
    pub fn last(&self, c: Corner) -> Option<&SegmentRecord> {
        self.corners.get(c.index()).and_then(|m| m.last.as_ref())
    }

    /// The segmenter's counters of corner `c`.
    pub fn stats(&self, c: Corner) -> Option<&SegmenterStats> {
        self.corners.get(c.index()).map(|m| m.segmenter.stats())
    }

    /// One line per corner: segments by validity and the samples the segmenter did not use.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        for c in Corner::ALL {
            let Some(st) = self.stats(c) else { continue };
            let [valid, low, interrupted, incomplete] = st.segments;
            out.push_str(&format!(
                "roughness {c}: segments valid={valid} low_speed={low} interrupted={interrupted} \
                 incomplete={incomplete}; samples={} invalid_estimates={} non_finite={} gaps={} \
                 time_not_increasing={} implausible_speed={}\n",
                st.samples,
                st.invalid_estimates,
                st.non_finite,
                st.gaps,
                st.time_not_increasing,
                st.implausible_speed
            ));
        }
        out
    }

    /// The output value of `q` for corner `c` (SI: IRI as a slope in m/m, length in m). Before
    /// the first segment closes: validity 3 (Incomplete), everything else 0.
    pub fn value(&self, c: Corner, q: RoughQuantity) -> f64 {
        let Some(r) = self.last(c).map(|s| &s.report) else {
            return match q {
                RoughQuantity::Validity => SegmentValidity::Incomplete as u8 as f64,
                _ => 0.0,
            };
        };
        let valid = r.validity == SegmentValidity::Valid;
        match q {
            RoughQuantity::Iri => r.iri_m_per_km.filter(|_| valid).map_or(0.0, |x| x / 1000.0),
            RoughQuantity::IsoClass => {
                r.class.filter(|_| valid).map_or(0.0, |k| f64::from(k.index()))
            }
            RoughQuantity::Length => r.length_m,
            RoughQuantity::Validity => r.validity as u8 as f64,
            RoughQuantity::Sequence => r.sequence as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::observer::Validity as ObsValidity;
    use crate::dynamics::roughness::iri::sinusoid_iri;
    use crate::dynamics::roughness::segment::SegmenterConfig;

    fn valid() -> [Reasons; 4] {
        [Reasons { observer: ObsValidity::VALID, inputs: 0 }; 4]
    }

    #[test]
    fn segments_are_placed_on_the_drive_and_become_output_values() {
        let proto = Segmenter::new(SegmenterConfig::default()).unwrap();
        let mut m = RoughnessMonitor::new(Some(&proto));
        assert_eq!(m.value(Corner::FL, RoughQuantity::Validity), 3.0);
        let (v, h) = (20.0, 1e-3);
        let mut est = Estimate::<4>::default();
        let mut records = Vec::new();
        let mut reasons = valid();
        for i in 0..=12_000 {
            let t = i as f64 * h;
            let s = v * t;
            for c in &mut est.corners {
                c.road_m = 0.01 * (2.0 * std::f64::consts::PI * s / 5.0).sin();
            }
            // RR's estimate is invalid for 0.2 s from 3 s (60 m): longer than the 0.1 s the
            // segmenter bridges, so its segment is interrupted.
            let out = (3000..3200).contains(&i);
            reasons[3].inputs = if out { Reasons::INPUT_TIMEOUT } else { 0 };
            m.step(t, v, &est, &reasons, |r| records.push(*r));
        }
        // 240 m: two full segments per corner, and RR's first one interrupted at 60 m, its
        // second from 64 m.
        let fl: Vec<_> = records.iter().filter(|r| r.corner == Corner::FL).collect();
        assert_eq!(fl.len(), 2);
        // Consecutive segments: the second starts where the first ended (one grid step).
        assert!((fl[0].start_m - 0.0).abs() < 1e-9 && (fl[1].start_m - 100.0).abs() < 0.05);
        assert!((fl[1].start_t_s - fl[0].report.end_time_s).abs() < 1e-12);
        assert!((m.odometer_m() - 240.0).abs() < 1e-6);
        let rr: Vec<_> = records.iter().filter(|r| r.corner == Corner::RR).collect();
        assert_eq!(rr[0].report.validity, SegmentValidity::Interrupted);
        assert!(!rr[0].reason().is_empty());
        assert!((rr[0].report.length_m - 60.0).abs() < 0.05, "{:?}", rr[0]);
        // The segment after the invalid run starts at the first valid sample (3.2 s, 64 m).
        assert!((rr[1].start_m - 64.0).abs() < 1e-6, "{:?}", rr[1]);
        let iri = m.value(Corner::FL, RoughQuantity::Iri) * 1000.0;
        // The sinusoid's IRI; the tolerance is the segmenter's own (interpolation, lead-in).
        assert!((iri / sinusoid_iri(0.01, 5.0) - 1.0).abs() < 0.02, "{iri}");
        assert_eq!(m.value(Corner::FL, RoughQuantity::Validity), 0.0);
        assert_eq!(m.value(Corner::FL, RoughQuantity::Sequence), 1.0);
        let mut tail = Vec::new();
        m.finish(12.0, |r| tail.push(*r));
        let summary = m.summary();
        assert!(
            summary.contains("roughness RR: segments valid=1 low_speed=0 interrupted=1"),
            "{summary}"
        );
        assert!(summary.contains("invalid_estimates=200"), "{summary}");
        assert!(tail.iter().all(|r| r.report.validity == SegmentValidity::Incomplete));
        assert_eq!(tail.len(), 4);
        assert_eq!(m.value(Corner::FL, RoughQuantity::Iri), 0.0, "no value when not valid");
    }

    #[test]
    fn disabled_monitor_does_nothing() {
        let mut m = RoughnessMonitor::new(None);
        let mut n = 0;
        m.step(0.0, 20.0, &Estimate::default(), &valid(), |_| n += 1);
        m.step(0.001, 20.0, &Estimate::default(), &valid(), |_| n += 1);
        assert!(!m.enabled() && n == 0 && m.odometer_m() == 0.0);
        assert_eq!(m.value(Corner::RL, RoughQuantity::Validity), 3.0);
    }
}
