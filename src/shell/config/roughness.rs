//! `[roughness]`: the per-corner road-roughness segmenters (IRI, ISO 8608 class per segment),
//! validated into the core's [`SegmenterConfig`] and built once: the engine clones the
//! prototype [`Segmenter`], so its buffers are sized here and never at run time.
//!
//! Speeds are written in km/h (as road engineers quote them) and converted to the core's m/s;
//! every other key has the core field's unit. An error names the key in this table.

use serde::Deserialize;

use crate::dynamics::roughness::iso8608::FitBand;
use crate::dynamics::roughness::segment::{Segmenter, SegmenterConfig, SegmenterError};

use super::error::{ConfigError, Errors};

/// km/h → m/s.
const KMH: f64 = 1.0 / 3.6;

/// `[roughness]` as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawRoughness {
    /// Compute roughness at all (default true).
    pub enabled: Option<bool>,
    /// Length of a reported segment, m.
    pub segment_length_m: Option<f64>,
    /// Segments with any part driven slower are not evaluated, km/h.
    pub min_speed_km_h: Option<f64>,
    /// Spacing of the distance grid, m.
    pub resample_spacing_m: Option<f64>,
    /// A longer pause between observer steps interrupts the segment, s.
    pub max_gap_s: Option<f64>,
    /// Faster is rejected as implausible, km/h.
    pub max_speed_km_h: Option<f64>,
    /// Band of the ISO 8608 fit, cycles/m: [low, high].
    pub fit_band_cycles_per_m: Option<[f64; 2]>,
    /// Largest fraction of a segment bridged over invalid road estimates.
    pub max_invalid_fraction: Option<f64>,
}

/// The config key of a core field.
fn key(core_field: &str) -> &'static str {
    match core_field {
        "segment_length_m" => "roughness.segment_length_m",
        "min_speed_m_s" => "roughness.min_speed_km_h",
        "grid_spacing_m" => "roughness.resample_spacing_m",
        "max_gap_s" => "roughness.max_gap_s",
        "max_speed_m_s" => "roughness.max_speed_km_h",
        "max_invalid_fraction" => "roughness.max_invalid_fraction",
        _ => "roughness",
    }
}

/// Validate `[roughness]` and build the prototype segmenter (`None`: disabled, or invalid
/// with the problems in `errors`).
pub fn validate(raw: &RawRoughness, errors: &mut Errors) -> Option<Segmenter> {
    if raw.enabled == Some(false) {
        return None;
    }
    let d = SegmenterConfig::default();
    let mut ok = true;
    let mut speed = |field: &str, v: Option<f64>, default_m_s: f64| match v {
        None => default_m_s,
        Some(x) if x.is_finite() && (0.0..=540.0).contains(&x) => x * KMH,
        Some(x) => {
            errors.push(ConfigError::field(
                field,
                format!("expected a speed in [0, 540] km/h, found {}", super::report::Num(x)),
            ));
            ok = false;
            default_m_s
        }
    };
    let min_speed_m_s = speed("roughness.min_speed_km_h", raw.min_speed_km_h, d.min_speed_m_s);
    let max_speed_m_s = speed("roughness.max_speed_km_h", raw.max_speed_km_h, d.max_speed_m_s);
    let fit_band = match raw.fit_band_cycles_per_m {
        None => d.fit_band,
        Some([lo, hi]) if lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi => {
            FitBand { lo_cycles_per_m: lo, hi_cycles_per_m: hi }
        }
        Some([lo, hi]) => {
            errors.push(ConfigError::field(
                "roughness.fit_band_cycles_per_m",
                format!(
                    "expected [low, high] with 0 < low < high cycles/m, found [{}, {}]",
                    super::report::Num(lo),
                    super::report::Num(hi)
                ),
            ));
            return None;
        }
    };
    if !ok {
        return None;
    }
    let config = SegmenterConfig {
        segment_length_m: raw.segment_length_m.unwrap_or(d.segment_length_m),
        min_speed_m_s,
        grid_spacing_m: raw.resample_spacing_m.unwrap_or(d.grid_spacing_m),
        max_gap_s: raw.max_gap_s.unwrap_or(d.max_gap_s),
        max_speed_m_s,
        fit_band,
        max_invalid_fraction: raw.max_invalid_fraction.unwrap_or(d.max_invalid_fraction),
    };
    match Segmenter::new(config) {
        Ok(s) => Some(s),
        Err(e) => {
            let field = match &e {
                SegmenterError::Field { field, .. } => key(field),
                SegmenterError::Iri(_) => "roughness.resample_spacing_m",
                SegmenterError::Class(_) => "roughness.fit_band_cycles_per_m",
            };
            errors.push(ConfigError::field(field, e.to_string()));
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(s: &str) -> RawRoughness {
        toml::from_str(s).unwrap()
    }

    /// The shipped `config/roadmu.toml` spells out every roughness key; it must say what the
    /// core defaults say (the accuracy tests run the core defaults).
    #[test]
    fn shipped_config_matches_the_core_defaults() {
        let text = crate::shell::config::BUILTIN_CONFIG;
        let table: toml::Table = toml::from_str(text).expect("config/roadmu.toml parses");
        let section = table.get("roughness").expect("config/roadmu.toml has [roughness]").clone();
        let shipped: RawRoughness = section.try_into().expect("[roughness] parses");
        assert_eq!(shipped.enabled, Some(true));
        let mut errors = Errors::default();
        let s = validate(&shipped, &mut errors).expect("valid");
        assert!(errors.is_empty(), "{errors}");
        let (got, want) = (*s.config(), SegmenterConfig::default());
        // km/h → m/s of the same decimal numbers: round-off only.
        assert!((got.min_speed_m_s - want.min_speed_m_s).abs() < 1e-12);
        assert!((got.max_speed_m_s - want.max_speed_m_s).abs() < 1e-12);
        let exact = SegmenterConfig {
            min_speed_m_s: want.min_speed_m_s,
            max_speed_m_s: want.max_speed_m_s,
            ..got
        };
        assert_eq!(exact, want);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("segment_length_m = 5.0", "roughness.segment_length_m: roughness setting"),
            ("resample_spacing_m = 0.5", "roughness.resample_spacing_m:"),
            ("min_speed_km_h = -1.0", "roughness.min_speed_km_h: expected a speed"),
            ("max_gap_s = 0.0", "roughness.max_gap_s:"),
            ("fit_band_cycles_per_m = [2.0, 1.0]", "roughness.fit_band_cycles_per_m: expected"),
            ("min_speed_km_h = 300.0", "roughness.min_speed_km_h:"),
            ("max_invalid_fraction = 1.0", "roughness.max_invalid_fraction:"),
        ];
        for (text, want) in cases {
            let mut errors = Errors::default();
            assert!(validate(&raw(text), &mut errors).is_none(), "{text}");
            let e = errors.to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        let mut errors = Errors::default();
        assert!(validate(&raw("enabled = false\nsegment_length_m = 5.0"), &mut errors).is_none());
        assert!(errors.is_empty(), "a disabled table is not checked");
    }
}
