//! The `segments.csv` layout: one row per corner-segment, written by `roadmu replay
//! --roughness`, read by `roadmu score --roughness`.
//!
//! ```text
//! corner,sequence,start_t_s,end_t_s,start_m,length_m,iri_m_per_km,iso_class,gd_n0_m3,valid,reason
//! FL,3,1700000016.204,1700000021.101,300.02,100.00,4.512,B,1.71e-5,1,Valid
//! RR,4,1700000021.101,1700000023.000,400.05,41.30,,,,0,Incomplete
//! ```
//!
//! `start_t_s`/`end_t_s`: the time window the car spent on the segment (the log's clock);
//! `start_m`: the daemon's odometer (measured speed integrated) at its start; `length_m`: the
//! profile length it covers. `iri_m_per_km`, `iso_class` and `gd_n0_m3` are empty unless
//! `valid` = 1; `reason` is the validity's name as in the DBC's `RoughValidity_<corner>` value
//! table (Valid, LowSpeed, Interrupted, Incomplete).

use std::fmt::Write as _;

use crate::dynamics::roughness::iso8608::IsoClass;
use crate::dynamics::roughness::segment::SegmentValidity;
use crate::gateway::roughness_monitor::SegmentRecord;
use crate::gateway::signal_map::Corner;
use crate::shell::formats::csv_text;

/// The header line (without newline).
pub const HEADER: &str = "corner,sequence,start_t_s,end_t_s,start_m,length_m,iri_m_per_km,iso_class,gd_n0_m3,valid,reason";

/// The validity's name (the DBC value table's).
pub fn validity_name(v: SegmentValidity) -> &'static str {
    match v {
        SegmentValidity::Valid => "Valid",
        SegmentValidity::LowSpeed => "LowSpeed",
        SegmentValidity::Interrupted => "Interrupted",
        SegmentValidity::Incomplete => "Incomplete",
    }
}

/// Append one row (with newline) to `out`.
pub fn write_row(out: &mut String, s: &SegmentRecord) {
    let r = &s.report;
    let valid = r.validity == SegmentValidity::Valid;
    let _ = write!(
        out,
        "{},{},{:.6},{:.6},{:.3},{:.3},",
        s.corner, r.sequence, s.start_t_s, r.end_time_s, s.start_m, r.length_m
    );
    if let (true, Some(iri)) = (valid, r.iri_m_per_km) {
        let _ = write!(out, "{iri:.4}");
    }
    out.push(',');
    if let (true, Some(c)) = (valid, r.class) {
        out.push(c.letter());
    }
    out.push(',');
    if let (true, Some(g)) = (valid, r.gd_n0_m3) {
        let _ = write!(out, "{g:.4e}");
    }
    let _ = writeln!(out, ",{},{}", u8::from(valid), validity_name(r.validity));
}

/// One parsed row.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentRow {
    /// The wheel.
    pub corner: Corner,
    /// Segment number of that corner.
    pub sequence: u64,
    /// Window start, s.
    pub start_t_s: f64,
    /// Window end, s.
    pub end_t_s: f64,
    /// Odometer at the start, m.
    pub start_m: f64,
    /// Profile length, m.
    pub length_m: f64,
    /// IRI, m/km (valid rows).
    pub iri_m_per_km: Option<f64>,
    /// ISO 8608 class (valid rows).
    pub class: Option<IsoClass>,
    /// Whether IRI and class may be used.
    pub valid: bool,
    /// The validity's name.
    pub reason: String,
}

/// A malformed `segments.csv`: the 1-based line and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {message}")]
pub struct SegmentsCsvError {
    /// 1-based line number.
    pub line: u64,
    /// What was wrong and what was expected.
    pub message: String,
}

/// Parse a whole `segments.csv` (header required).
pub fn parse(text: &str) -> Result<Vec<SegmentRow>, SegmentsCsvError> {
    let err = |line: u64, message: String| SegmentsCsvError { line, message };
    let csv_err = |e: csv_text::Error| err(e.line, e.message);
    let mut records = csv_text::Records::new(text, false);
    let mut f = csv::StringRecord::new();
    let header = records.next(&mut f).map_err(csv_err)?;
    if header.is_none() || !f.iter().eq(HEADER.split(',')) {
        return Err(err(header.unwrap_or(1), format!("expected the header `{HEADER}`")));
    }
    let fields = HEADER.split(',').count();
    let mut rows = Vec::new();
    while let Some(n) = records.next(&mut f).map_err(csv_err)? {
        if f.len() != fields {
            return Err(err(
                n,
                format!("{} fields, expected {fields} (as in the header)", f.len()),
            ));
        }
        let num = |k: usize, name: &str| -> Result<f64, SegmentsCsvError> {
            f[k].parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(n, format!("{name} \"{}\": expected a number", &f[k])))
        };
        let opt = |k: usize, name: &str| -> Result<Option<f64>, SegmentsCsvError> {
            if f[k].is_empty() {
                Ok(None)
            } else {
                num(k, name).map(Some)
            }
        };
        let corner = Corner::from_name(&f[0]).ok_or_else(|| {
            err(
                n,
                format!(
                    "corner \"{}\": expected one of {}",
                    &f[0],
                    Corner::ALL.map(Corner::name).join(", ")
                ),
            )
        })?;
        let sequence = f[1]
            .parse::<u64>()
            .map_err(|_| err(n, format!("sequence \"{}\": expected a whole number", &f[1])))?;
        let class = match &f[7] {
            "" => None,
            s => {
                let c = s.chars().next().filter(|_| s.len() == 1).and_then(IsoClass::from_letter);
                Some(c.ok_or_else(|| err(n, format!("iso_class \"{s}\": expected A to H")))?)
            }
        };
        let valid = match &f[9] {
            "1" => true,
            "0" => false,
            s => return Err(err(n, format!("valid \"{s}\": expected 0 or 1"))),
        };
        rows.push(SegmentRow {
            corner,
            sequence,
            start_t_s: num(2, "start_t_s")?,
            end_t_s: num(3, "end_t_s")?,
            start_m: num(4, "start_m")?,
            length_m: num(5, "length_m")?,
            iri_m_per_km: opt(6, "iri_m_per_km")?,
            class,
            valid,
            reason: f[10].to_string(),
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::roughness::segment::RoughnessReport;

    fn record(validity: SegmentValidity) -> SegmentRecord {
        SegmentRecord {
            corner: Corner::RL,
            start_t_s: 12.5,
            start_m: 200.25,
            report: RoughnessReport {
                sequence: 2,
                length_m: 100.0,
                end_time_s: 17.0,
                iri_m_per_km: Some(4.25),
                class: Some(IsoClass::B),
                gd_n0_m3: Some(1.5e-5),
                min_speed_m_s: 20.0,
                validity,
            },
        }
    }

    #[test]
    fn rows_round_trip_and_invalid_rows_carry_no_values() {
        let mut text = format!("{HEADER}\n");
        write_row(&mut text, &record(SegmentValidity::Valid));
        write_row(&mut text, &record(SegmentValidity::LowSpeed));
        let rows = parse(&text).unwrap();
        assert_eq!(rows.len(), 2);
        let (a, b) = (&rows[0], &rows[1]);
        assert_eq!((a.corner, a.sequence, a.valid), (Corner::RL, 2, true));
        assert_eq!((a.iri_m_per_km, a.class), (Some(4.25), Some(IsoClass::B)));
        assert_eq!((a.start_t_s, a.end_t_s, a.start_m, a.length_m), (12.5, 17.0, 200.25, 100.0));
        assert_eq!((b.iri_m_per_km, b.class, b.valid), (None, None, false));
        assert_eq!(b.reason, "LowSpeed");
    }

    #[test]
    fn malformed_rows_name_the_line_and_field() {
        let e = parse("x\n").unwrap_err();
        assert!(e.to_string().starts_with("line 1: expected the header"), "{e}");
        let bad = format!("{HEADER}\nFL,1,0,1,0,100,,Q,,0,LowSpeed\n");
        assert!(parse(&bad).unwrap_err().to_string().contains("line 2: iso_class \"Q\""));
        let bad = format!("{HEADER}\nFL,1,0,1,0\n");
        assert!(parse(&bad).unwrap_err().to_string().contains("5 fields, expected 11"));
        let bad = format!("{HEADER}\n\nfl,1,0,1,0,100,,,,0,LowSpeed\n");
        assert_eq!(
            parse(&bad).unwrap_err().to_string(),
            "line 3: corner \"fl\": expected one of FL, FR, RL, RR"
        );
    }
}
