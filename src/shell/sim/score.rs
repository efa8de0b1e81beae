//! `roadmu score <est.csv> <truth.csv> [--plot out.png]`: accuracy of the estimates against the
//! simulator's truth, per corner: RMSE, 99th-percentile error and convergence time of ζ̂, ẑu,
//! F̂x, F̂n, μ̂ (only where the true Fn > 0.25·static load) and f̂3, and the static-load baseline
//! F̂x/((ms+mu)·g) for μ.
//!
//! The truth file is a CSV with a header row: the columns `roadmu simulate` writes to truth.csv.
//! Its time column is `t_s` (or `t`, `time_s`); per corner the columns are found as
//! `<corner>_<name>` or `<name>_<corner>` (or `<name>` alone when there is one corner), with
//! these names, first match wins (the first is the plant's):
//! ζ: zeta_m, road_m, zeta; zu: zu_m, unsprung_disp_m, zu; Fx: fx_n, tire_force_n, fx;
//! Fn: fn_n, normal_load_n, fn; μ: mu, friction. f3 is vehicle-wide: `f3_n_m` (or `f3`), also
//! accepted with a corner prefix. (The plant's `engine_friction_n_m` is Tfric alone, not
//! f3 = Tfric − ΔT, so it is not an alias.)
//! Header cells may carry a unit in brackets (`zeta [m]`), which is ignored.
//!
//! Times: est.csv of a replayed `roadmu simulate` log carries the log's clock (1700000000 s +
//! t, [`crate::shell::sim::LOG_EPOCH_S`]) and is shifted back to the truth's. The estimates
//! must then lie within the truth's time span, one observer step (the median spacing of the
//! est.csv rows) allowed at each end, and `--from-s` must leave at least one estimate;
//! otherwise score exits 2 naming the spans, rather than scoring estimates against a truth
//! held beyond its end.
//!
//! `--roughness segments.csv` (from `roadmu replay --roughness`) also compares every valid road
//! segment's IRI and ISO 8608 class with those of the true profile under the same wheel over
//! the same time window (truth columns `<corner>_distance_m`, `<corner>_zeta_m`), per segment
//! and per corner ([`crate::shell::sim::roughness_score`]).

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context};

use crate::dynamics::score::{score_corner, CornerScore, Quantity, TruthSeries};
use crate::gateway::signal_map::Corner;
use crate::shell::exit::bad_input;
use crate::shell::formats::csv_text;
use crate::shell::formats::estimates_csv::{self, EstimatesTable};
use crate::shell::formats::roughness_csv;
use crate::shell::sim::roughness_score::{self, CornerTruth, RoughnessScore};

/// What `roadmu score` asks for (its arguments, without the command line).
#[derive(Debug, Clone)]
pub struct Request {
    /// Estimates written by `roadmu replay` (est.csv layout).
    pub estimates: PathBuf,
    /// Truth written by `roadmu simulate` (truth.csv).
    pub truth: PathBuf,
    /// Draw estimate against truth (ζ, Fx, Fn, μ) of the first scored corner into a PNG.
    pub plot: Option<PathBuf>,
    /// Static load M·g per corner, N. Default: the mean of the true Fn (which equals M·g
    /// because the road and the suspension deflections average out).
    pub static_load_n: Option<f64>,
    /// Score only samples at or after this time, s.
    pub from_s: f64,
    /// Road segments written by `roadmu replay --roughness`: compare their IRI and class with
    /// the truth's over the same windows.
    pub roughness: Option<PathBuf>,
    /// With --roughness: the configuration the segments were made with (its [roughness] grid
    /// and fit band; default: the built-in config).
    pub config: Option<PathBuf>,
}

const TIME_NAMES: [&str; 3] = ["t_s", "t", "time_s"];
const NAMES: [(&str, &[&str]); 6] = [
    ("road", &["zeta_m", "road_m", "zeta"]),
    ("zu", &["zu_m", "unsprung_disp_m", "zu"]),
    ("fx", &["fx_n", "tire_force_n", "fx"]),
    ("fn", &["fn_n", "normal_load_n", "fn"]),
    ("mu", &["mu", "friction"]),
    ("f3", &["f3_n_m", "f3"]),
];
/// Quantities that are one per vehicle: their bare name is accepted with any number of corners.
const VEHICLE_WIDE: [&str; 1] = ["f3"];

/// A CSV with a header: column names (units in brackets stripped) and numeric rows.
struct Csv {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

fn clean(name: &str) -> String {
    let base = name.split('[').next().unwrap_or(name).trim();
    base.to_ascii_lowercase()
}

/// Read truth.csv (lines starting with `#` are comments).
fn read_truth(path: &Path) -> anyhow::Result<Csv> {
    let text = read(path)?;
    let mut records = csv_text::Records::new(&text, true);
    let mut rec = csv::StringRecord::new();
    let failed =
        |e: csv_text::Error| bad_input(anyhow!("{}:{}: {}", path.display(), e.line, e.message));
    if records.next(&mut rec).map_err(failed)?.is_none() {
        return Err(bad_input(anyhow!("{}: empty file, expected a header row", path.display())));
    }
    let names: Vec<String> = rec.iter().map(clean).collect();
    let mut columns = vec![Vec::new(); names.len()];
    while let Some(line) = records.next(&mut rec).map_err(failed)? {
        if rec.len() != names.len() {
            return Err(bad_input(anyhow!(
                "{}:{line}: {} fields, expected {} (as in the header)",
                path.display(),
                rec.len(),
                names.len()
            )));
        }
        for (column, f) in columns.iter_mut().zip(&rec) {
            // Non-numeric cells (e.g. a surface name) become NaN; only the used columns matter.
            column.push(f.parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    Ok(Csv { names, columns })
}

impl Csv {
    fn find(&self, candidates: &[String]) -> Option<&[f64]> {
        candidates
            .iter()
            .find_map(|c| self.names.iter().position(|n| n == c))
            .map(|k| self.columns[k].as_slice())
    }

    /// The time column.
    fn time(&self, path: &Path) -> anyhow::Result<&[f64]> {
        self.find(&TIME_NAMES.map(String::from)).ok_or_else(|| {
            bad_input(anyhow!("{}: no time column (t_s, t or time_s)", path.display()))
        })
    }
}

fn truth_for(csv: &Csv, corner: Corner, single: bool, path: &Path) -> anyhow::Result<TruthSeries> {
    let time = csv.time(path)?;
    let c = corner.name().to_ascii_lowercase();
    let mut series: Vec<Vec<f64>> = Vec::new();
    for (what, names) in NAMES {
        let mut candidates: Vec<String> = Vec::new();
        for n in names.iter() {
            candidates.push(format!("{c}_{n}"));
            candidates.push(format!("{n}_{c}"));
        }
        if single || VEHICLE_WIDE.contains(&what) {
            candidates.extend(names.iter().map(|n| n.to_string()));
        }
        let col = csv.find(&candidates).ok_or_else(|| {
            bad_input(anyhow!(
                "{}: no truth column for {what} of corner {corner} (looked for {})",
                path.display(),
                candidates.join(", ")
            ))
        })?;
        series.push(col.to_vec());
    }
    let mut it = series.into_iter();
    let mut next = || it.next().unwrap_or_default();
    Ok(TruthSeries {
        t_s: time.to_vec(),
        road_m: next(),
        unsprung_disp_m: next(),
        tire_force_n: next(),
        normal_load_n: next(),
        friction: next(),
        engine_friction_n_m: next(),
    })
}

fn read(path: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))
}

/// The per-corner (t, distance, ζ) truth series for `corners`.
fn corner_truths(csv: &Csv, corners: &[Corner], path: &Path) -> anyhow::Result<Vec<CornerTruth>> {
    let time = csv.time(path)?;
    corners
        .iter()
        .map(|&c| {
            let col = |name: &str| {
                let n = format!("{}_{name}", c.name().to_ascii_lowercase());
                csv.find(std::slice::from_ref(&n)).map(<[f64]>::to_vec).ok_or_else(|| {
                    bad_input(anyhow!(
                        "{}: no column {c}_{name} (roadmu simulate's truth.csv has it)",
                        path.display()
                    ))
                })
            };
            Ok(CornerTruth {
                corner: c,
                t_s: time.to_vec(),
                distance_m: col("distance_m")?,
                zeta_m: col("zeta_m")?,
            })
        })
        .collect()
}

/// Compare the road segments of `segments` (segments.csv) with the truth of `truth`
/// (truth.csv), with the [roughness] grid and fit band of `config` (default: built in).
pub fn roughness_against_truth(
    segments: &Path,
    truth: &Path,
    config: Option<&Path>,
) -> anyhow::Result<RoughnessScore> {
    let truth_csv = read_truth(truth)?;
    roughness_score_of(segments, truth, &truth_csv, config)
}

fn roughness_score_of(
    segments: &Path,
    truth: &Path,
    truth_csv: &Csv,
    config: Option<&Path>,
) -> anyhow::Result<RoughnessScore> {
    let cfg = crate::shell::config::load(config).map_err(bad_input)?;
    let seg = cfg.roughness.as_ref().ok_or_else(|| {
        bad_input(anyhow!("--config: [roughness] is disabled there, so it made no segments"))
    })?;
    let rows = roughness_csv::parse(&read(segments)?)
        .map_err(|e| bad_input(anyhow!("{}:{}: {}", segments.display(), e.line, e.message)))?;
    let corners: Vec<Corner> =
        Corner::ALL.into_iter().filter(|&c| rows.iter().any(|r| r.corner == c)).collect();
    let truths = corner_truths(truth_csv, &corners, truth)?;
    let c = seg.config();
    roughness_score::compare(&rows, &truths, c.grid_spacing_m, c.fit_band)
        .map_err(|e| bad_input(anyhow!("{}: {e}", segments.display())))
}

/// The time spans of the estimates (after any epoch shift) and of the truth, and the
/// estimates' observer step (the median spacing of their rows).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Spans {
    estimates: (f64, f64),
    truth: Option<(f64, f64)>,
    step_s: f64,
}

/// The smallest and largest finite value.
fn span(t: &[f64]) -> Option<(f64, f64)> {
    t.iter().copied().filter(|x| x.is_finite()).fold(None, |s, x| match s {
        None => Some((x, x)),
        Some((a, b)) => Some((a.min(x), b.max(x))),
    })
}

impl Spans {
    fn of(t_est: &[f64], t_truth: &[f64]) -> Self {
        let mut steps: Vec<f64> = t_est.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        let step_s = if steps.is_empty() {
            0.0
        } else {
            let mid = steps.len() / 2;
            *steps.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        Self {
            estimates: span(t_est).unwrap_or((f64::NAN, f64::NAN)),
            truth: span(t_truth),
            step_s,
        }
    }

    /// The estimates' span as read and, when shifted by `epoch_s`, as scored.
    fn estimates_text(&self, epoch_s: f64) -> String {
        let (a, b) = self.estimates;
        if epoch_s == 0.0 {
            format!("{a:.3} s to {b:.3} s")
        } else {
            format!(
                "{:.3} s to {:.3} s ({a:.3} s to {b:.3} s after the simulate log's epoch \
                 {epoch_s} s is taken off)",
                a + epoch_s,
                b + epoch_s
            )
        }
    }

    /// The estimates must lie within the truth's span, one observer step allowed at each end:
    /// the estimate ticks and the truth's samples need not be in phase, so the first and
    /// last tick may fall up to one step outside the truth; the truth is held for them (less
    /// than a step's change, like the interpolation between samples). Further out the held
    /// truth would be scored as if it were measured.
    fn check(&self, estimates: &Path, truth: &Path, epoch_s: f64) -> anyhow::Result<()> {
        let Some((t0, t1)) = self.truth else {
            return Err(bad_input(anyhow!("{}: no numeric time in the truth", truth.display())));
        };
        let (e0, e1) = self.estimates;
        // And 1 µs for rounding: shifted by the epoch, a time is off by up to an ulp of
        // 1.7e9 s (0.24 µs); step and span are differences of such times.
        let slack = self.step_s + 1e-6;
        if e0 >= t0 - slack && e1 <= t1 + slack {
            return Ok(());
        }
        Err(bad_input(anyhow!(
            "{} spans {}, but the truth {} spans {t0:.3} s to {t1:.3} s: the estimates must lie \
             within the truth's span (one observer step, {:.6} s, allowed at each end)",
            estimates.display(),
            self.estimates_text(epoch_s),
            truth.display(),
            self.step_s
        )))
    }
}

/// Score and print; optionally plot.
pub fn score(args: Request) -> anyhow::Result<()> {
    let est_text = read(&args.estimates)?;
    let mut est: EstimatesTable = estimates_csv::parse(&est_text).map_err(|e| {
        bad_input(anyhow!("{}:{}: {}", args.estimates.display(), e.line, e.message))
    })?;
    if est.t_s.is_empty() {
        return Err(bad_input(anyhow!("{}: no estimate rows", args.estimates.display())));
    }
    let truth_csv = read_truth(&args.truth)?;
    if let Some(l) = args.static_load_n {
        if !(l.is_finite() && l > 0.0) {
            return Err(bad_input(anyhow!(
                "--static-load-n {l}: expected a positive number of newtons"
            )));
        }
    }
    // A replay of `roadmu simulate`'s bus.log carries its times (epoch + t): shift them back.
    let t_truth = truth_csv.time(&args.truth)?;
    let epoch = crate::shell::sim::LOG_EPOCH_S as f64;
    let last = t_truth.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let shifted = est.t_s.first().is_some_and(|&t| t > last + 1.0 && t - epoch <= last + 1.0);
    if shifted {
        crate::shell::exit::eprint(&format!(
            "score: est.csv times are the simulate log's (epoch {epoch} s): shifted to the truth's\n"
        ));
        est.t_s.iter_mut().for_each(|t| *t -= epoch);
    }
    let spans = Spans::of(&est.t_s, t_truth);
    spans.check(&args.estimates, &args.truth, if shifted { epoch } else { 0.0 })?;
    if !est.t_s.iter().any(|&t| t >= args.from_s) {
        return Err(bad_input(anyhow!(
            "--from-s {}: no estimate at or after it; {} spans {}",
            args.from_s,
            args.estimates.display(),
            spans.estimates_text(if shifted { epoch } else { 0.0 })
        )));
    }
    if let Some(seg) = &args.roughness {
        let score = roughness_score_of(seg, &args.truth, &truth_csv, args.config.as_deref())?;
        crate::shell::exit::print(&roughness_score::format(&score))?;
    }
    let single = est.corners.len() == 1;
    let mut first: Option<(
        Corner,
        TruthSeries,
        Vec<f64>,
        Vec<crate::dynamics::observer::CornerEstimate>,
    )> = None;
    for (k, &corner) in est.corners.iter().enumerate() {
        let truth = truth_for(&truth_csv, corner, single, &args.truth)?;
        let static_load = args.static_load_n.unwrap_or_else(|| {
            let v: Vec<f64> =
                truth.normal_load_n.iter().copied().filter(|x| x.is_finite()).collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        });
        let series: Vec<_> = est.rows.iter().map(|r| r[k]).collect();
        let score = score_corner(&est.t_s, &series, &truth, static_load, args.from_s);
        crate::shell::exit::print(&format_score(corner.name(), &score))?;
        if first.is_none() {
            first = Some((corner, truth, est.t_s.clone(), series));
        }
    }
    if let (Some(png), Some((corner, truth, t, series))) = (&args.plot, first) {
        crate::shell::formats::plot::estimate_vs_truth(png, corner.name(), &t, &series, &truth)
            .with_context(|| format!("writing {}", png.display()))?;
        crate::shell::exit::eprint(&format!("plot written to {}\n", png.display()));
    }
    Ok(())
}

fn fmt_conv(c: Option<f64>) -> String {
    match c {
        Some(s) => format!("{s:.3} s"),
        None => "never".to_string(),
    }
}

/// The report of one corner (plain text, one quantity per line).
pub fn format_score(corner: &str, s: &CornerScore) -> String {
    let mut out = format!(
        "corner {corner} (static load {:.0} N; mu scored on {:.1} % of samples where true Fn > 0.25 static)\n",
        s.static_load_n,
        100.0 * s.friction_scored_fraction
    );
    out.push_str(&format!(
        "  {:<10} {:>12} {:>12} {:>9} {:>12} {:>12}\n",
        "quantity", "RMSE", "p99 |err|", "RMSE/ref", "converged", "band"
    ));
    for q in &s.quantities {
        let rel = if q.quantity == Quantity::Friction {
            String::from("-")
        } else {
            format!("{:.1} %", 100.0 * q.stats.rmse / q.scale)
        };
        out.push_str(&format!(
            "  {:<10} {:>12.5} {:>12.5} {:>9} {:>12} {:>12.5}\n",
            q.quantity.label(),
            q.stats.rmse,
            q.stats.p99_abs,
            rel,
            fmt_conv(q.stats.convergence_s),
            q.band
        ));
    }
    let mu = s.get(Quantity::Friction).stats.rmse;
    out.push_str(&format!(
        "  baseline mu = Fx_hat/(M g): RMSE {:.5}, p99 {:.5}; estimator/baseline RMSE ratio {:.2}\n",
        s.baseline_friction.rmse,
        s.baseline_friction.p99_abs,
        mu / s.baseline_friction.rmse
    ));
    out.push_str("  (RMSE/ref: zeta and zu relative to their RMS, Fx and f3 to their range, Fn to static load)\n");
    out
}
