//! Roughness of the estimate against the simulator's truth: for every valid row of a
//! `segments.csv` (`roadmu replay --roughness`), the reference IRI and ISO 8608 class of the
//! true profile under the same wheel over the same time window
//! ([`crate::dynamics::roughness::reference`]), and per corner the length-weighted totals.
//!
//! The truth is `truth.csv` of `roadmu simulate`: `t_s`, and per corner `<c>_distance_m` and
//! `<c>_zeta_m`. A replayed `bus.log` of `roadmu simulate` carries the times 1700000000 s + t
//! ([`crate::shell::sim::LOG_EPOCH_S`]); segment windows beyond the truth's span by
//! exactly that offset are shifted back (and the report says so).

use std::fmt::Write as _;

use crate::dynamics::roughness::iso8608::{FitBand, IsoClass};
use crate::dynamics::roughness::reference::{window_roughness, ProfileTrack, ReferenceError};
use crate::gateway::signal_map::Corner;
use crate::shell::formats::roughness_csv::SegmentRow;
use crate::shell::sim::LOG_EPOCH_S;

/// One truth series per corner: (t, distance, ζ).
#[derive(Debug, Clone)]
pub struct CornerTruth {
    /// The wheel.
    pub corner: Corner,
    /// Times, s.
    pub t_s: Vec<f64>,
    /// Wheel distance, m.
    pub distance_m: Vec<f64>,
    /// True profile ζ, m.
    pub zeta_m: Vec<f64>,
}

/// One valid segment: estimate and truth.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentComparison {
    /// The wheel.
    pub corner: Corner,
    /// Segment number.
    pub sequence: u64,
    /// Odometer at the start (the daemon's), m.
    pub start_m: f64,
    /// Length of true road in the window, m.
    pub length_m: f64,
    /// IRI from ζ̂, m/km.
    pub iri_estimate: f64,
    /// IRI from ζ, m/km.
    pub iri_truth: f64,
    /// Class from ζ̂.
    pub class_estimate: Option<IsoClass>,
    /// Class from ζ.
    pub class_truth: Option<IsoClass>,
}

impl SegmentComparison {
    /// IRI(ζ̂)/IRI(ζ) − 1.
    pub fn relative_error(&self) -> f64 {
        self.iri_estimate / self.iri_truth - 1.0
    }
}

/// The comparison of a whole file.
#[derive(Debug, Clone, Default)]
pub struct RoughnessScore {
    /// Valid segments, in file order.
    pub segments: Vec<SegmentComparison>,
    /// Rows without values (not valid): the wheel and why.
    pub skipped: Vec<(Corner, String)>,
    /// Seconds subtracted from the segment windows (0 or the simulate log epoch).
    pub time_offset_s: f64,
}

/// Compare every valid row with the truth over its window (grid `dx_m`, fit `band`: those of
/// the configuration that produced the rows). Errors name the row.
pub fn compare(
    rows: &[SegmentRow],
    truth: &[CornerTruth],
    dx_m: f64,
    band: FitBand,
) -> Result<RoughnessScore, String> {
    let mut out = RoughnessScore::default();
    let span = truth.iter().find(|c| !c.t_s.is_empty()).map(|c| (c.t_s[0], c.t_s[c.t_s.len() - 1]));
    let Some((first, last)) = span else {
        return Err("the truth has no samples".to_string());
    };
    let epoch = LOG_EPOCH_S as f64;
    let beyond = rows.iter().any(|r| r.end_t_s > last + 1.0);
    let fits =
        rows.iter().all(|r| r.start_t_s - epoch >= first - 1.0 && r.end_t_s - epoch <= last + 1.0);
    if beyond && fits {
        out.time_offset_s = epoch;
    }
    for (i, r) in rows.iter().enumerate() {
        if !r.valid {
            out.skipped.push((r.corner, r.reason.clone()));
            continue;
        }
        let row = i + 2;
        let Some(ct) = truth.iter().find(|c| c.corner == r.corner) else {
            return Err(format!("row {row}: no truth for corner {}", r.corner));
        };
        let (Some(iri), class) = (r.iri_m_per_km, r.class) else {
            return Err(format!("row {row}: valid = 1 but no iri_m_per_km"));
        };
        let track = ProfileTrack { t_s: &ct.t_s, distance_m: &ct.distance_m, height_m: &ct.zeta_m };
        let (t0, t1) = (r.start_t_s - out.time_offset_s, r.end_t_s - out.time_offset_s);
        let w = window_roughness(&track, t0, t1, dx_m, band).map_err(|e: ReferenceError| {
            format!("row {row} ({} segment {}): {e}", r.corner, r.sequence)
        })?;
        out.segments.push(SegmentComparison {
            corner: r.corner,
            sequence: r.sequence,
            start_m: r.start_m,
            length_m: w.length_m,
            iri_estimate: iri,
            iri_truth: w.iri_m_per_km,
            class_estimate: class,
            class_truth: w.class,
        });
    }
    Ok(out)
}

/// The totals of one corner over its valid segments.
#[derive(Debug, Clone, PartialEq)]
pub struct CornerTotal {
    /// The wheel.
    pub corner: Corner,
    /// Valid segments.
    pub segments: usize,
    /// Their total true length, m.
    pub length_m: f64,
    /// Length-weighted mean IRI from ζ̂, m/km.
    pub iri_estimate: f64,
    /// Length-weighted mean IRI from ζ, m/km.
    pub iri_truth: f64,
    /// Segments whose class from ζ̂ equals the class from ζ.
    pub classes_equal: usize,
    /// Most frequent class from ζ̂, and from ζ.
    pub class_estimate: Option<IsoClass>,
    /// Most frequent class from ζ.
    pub class_truth: Option<IsoClass>,
}

impl CornerTotal {
    /// IRI(ζ̂)/IRI(ζ) − 1 over the corner's valid segments.
    pub fn relative_error(&self) -> f64 {
        self.iri_estimate / self.iri_truth - 1.0
    }
}

/// The most frequent class (the first of equals in A…H order).
fn mode(classes: impl Iterator<Item = Option<IsoClass>>) -> Option<IsoClass> {
    let mut count = [0usize; 8];
    for c in classes.flatten() {
        count[usize::from(c.index())] += 1;
    }
    let (k, n) = count.iter().enumerate().max_by_key(|(k, n)| (**n, std::cmp::Reverse(*k)))?;
    (*n > 0).then(|| IsoClass::from_index(k as u8)).flatten()
}

/// Per corner, in FL, FR, RL, RR order: the totals over its valid segments.
pub fn totals(score: &RoughnessScore) -> Vec<CornerTotal> {
    Corner::ALL
        .into_iter()
        .filter(|&c| score.segments.iter().any(|s| s.corner == c))
        .map(|c| {
            let segs: Vec<&SegmentComparison> =
                score.segments.iter().filter(|s| s.corner == c).collect();
            let length_m: f64 = segs.iter().map(|s| s.length_m).sum();
            let weighted = |f: fn(&SegmentComparison) -> f64| {
                segs.iter().map(|s| f(s) * s.length_m).sum::<f64>() / length_m
            };
            CornerTotal {
                corner: c,
                segments: segs.len(),
                length_m,
                iri_estimate: weighted(|s| s.iri_estimate),
                iri_truth: weighted(|s| s.iri_truth),
                classes_equal: segs.iter().filter(|s| s.class_estimate == s.class_truth).count(),
                class_estimate: mode(segs.iter().map(|s| s.class_estimate)),
                class_truth: mode(segs.iter().map(|s| s.class_truth)),
            }
        })
        .collect()
}

fn letter(c: Option<IsoClass>) -> char {
    c.map_or('-', IsoClass::letter)
}

/// The printed report: one line per valid segment, then per corner the totals.
pub fn format(score: &RoughnessScore) -> String {
    let mut s = String::new();
    if score.time_offset_s != 0.0 {
        let _ = writeln!(
            s,
            "roughness: segment times are the simulate log's (epoch {} s): shifted to the truth's",
            score.time_offset_s
        );
    }
    let _ = writeln!(
        s,
        "roughness per valid segment: corner  seq  start_m  length_m  IRI(zeta_hat)  IRI(zeta) m/km  error %  class est/true"
    );
    for c in &score.segments {
        let _ = writeln!(
            s,
            "  {:<6} {:>4} {:>8.1} {:>9.1} {:>14.3} {:>15.3} {:>+8.1}  {}/{}",
            c.corner.name(),
            c.sequence,
            c.start_m,
            c.length_m,
            c.iri_estimate,
            c.iri_truth,
            100.0 * c.relative_error(),
            letter(c.class_estimate),
            letter(c.class_truth)
        );
    }
    for t in totals(score) {
        let skipped = score.skipped.iter().filter(|(c, _)| *c == t.corner).count();
        let _ = writeln!(
            s,
            "roughness corner {}: {} valid segments ({:.0} m, {skipped} without values): IRI {:.3} vs {:.3} m/km ({:+.1} %), class {}/{} (equal in {} of {})",
            t.corner,
            t.segments,
            t.length_m,
            t.iri_estimate,
            t.iri_truth,
            100.0 * t.relative_error(),
            letter(t.class_estimate),
            letter(t.class_truth),
            t.classes_equal,
            t.segments
        );
    }
    for (corner, why) in score.skipped.iter().filter(|(_, w)| w.starts_with("truth")) {
        let _ = writeln!(s, "roughness corner {corner}: a valid segment not scored: {why}");
    }
    if score.segments.is_empty() {
        let _ = writeln!(s, "roughness: no valid segment ({} without values)", score.skipped.len());
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth(corner: Corner, offset_m: f64) -> CornerTruth {
        let mut c = CornerTruth { corner, t_s: vec![], distance_m: vec![], zeta_m: vec![] };
        for i in 0..=20_000 {
            let t = i as f64 * 1e-3;
            let s = 20.0 * t + offset_m;
            c.t_s.push(t);
            c.distance_m.push(s);
            c.zeta_m.push(0.01 * (2.0 * std::f64::consts::PI * s / 10.0).sin());
        }
        c
    }

    fn row(corner: Corner, t0: f64, t1: f64, iri: f64, valid: bool) -> SegmentRow {
        SegmentRow {
            corner,
            sequence: 0,
            start_t_s: t0,
            end_t_s: t1,
            start_m: 0.0,
            length_m: 100.0,
            iri_m_per_km: valid.then_some(iri),
            class: valid.then_some(IsoClass::C),
            valid,
            reason: if valid { "Valid" } else { "LowSpeed" }.to_string(),
        }
    }

    #[test]
    fn windows_are_scored_against_the_truth_and_epoch_times_shifted() {
        let expected = crate::dynamics::roughness::iri::sinusoid_iri(0.01, 10.0);
        let truths = [truth(Corner::FL, 0.0), truth(Corner::FR, 3.0)];
        let e = LOG_EPOCH_S as f64;
        let rows = [
            row(Corner::FL, e + 5.0, e + 10.0, expected * 1.05, true),
            row(Corner::FR, e + 5.0, e + 10.0, expected, true),
            row(Corner::FR, e + 10.0, e + 11.0, 0.0, false),
        ];
        let s = compare(&rows, &truths, 0.05, FitBand::default()).unwrap();
        assert_eq!(s.time_offset_s, e);
        assert_eq!(s.segments.len(), 2);
        assert_eq!(s.skipped, [(Corner::FR, "LowSpeed".to_string())]);
        // A warmed-up golden car on a pure sinusoid: within the core's 1 % of the analytic IRI.
        assert!((s.segments[0].relative_error() - 0.05).abs() < 0.011, "{:?}", s.segments[0]);
        assert!((s.segments[0].length_m - 100.0).abs() < 1e-6);
        let t = totals(&s);
        assert_eq!(t.len(), 2);
        let text = format(&s);
        assert!(text.contains("roughness corner FL: 1 valid segments"), "{text}");
        let bad = [row(Corner::RL, 5.0, 10.0, 1.0, true)];
        assert!(compare(&bad, &truths, 0.05, FitBand::default())
            .unwrap_err()
            .contains("no truth for corner RL"));
    }
}
