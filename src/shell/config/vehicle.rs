//! `[vehicle]`: the physical parameters of each corner, validated into
//! [`QuarterCarParams`].
//!
//! Keys are the field names of `QuarterCarParams` (units in the names); one set serves all four
//! corners (the four-corner observer shares it). Unset keys keep the documented defaults of
//! `QuarterCarParams::default()`. Ranges are physical plausibility, checked before the observer's
//! own validation so that every bad key is reported at once with the range it must lie in.

use crate::dynamics::params::QuarterCarParams;

use super::error::{ConfigError, Errors};

/// One parameter: its key, where it lives in the struct, and the range it must lie in.
struct Param {
    key: &'static str,
    field: fn(&mut QuarterCarParams) -> &mut f64,
    /// Open lower bound.
    min_exclusive: f64,
    /// Closed upper bound.
    max: f64,
    /// What the range means, for the error message.
    expected: &'static str,
}

const fn param(
    key: &'static str,
    field: fn(&mut QuarterCarParams) -> &mut f64,
    min_exclusive: f64,
    max: f64,
    expected: &'static str,
) -> Param {
    Param { key, field, min_exclusive, max, expected }
}

/// Ranges are physical plausibility for road vehicles (a corner of a city car to a truck axle).
const PARAMS: &[Param] = &[
    param("sprung_mass_kg", |p| &mut p.sprung_mass_kg, 0.0, 10_000.0, "a mass in (0, 10000] kg"),
    param("unsprung_mass_kg", |p| &mut p.unsprung_mass_kg, 0.0, 2_000.0, "a mass in (0, 2000] kg"),
    param(
        "spring_stiffness_n_per_m",
        |p| &mut p.spring_stiffness_n_per_m,
        0.0,
        1e7,
        "a stiffness in (0, 1e7] N/m",
    ),
    param(
        "spring_cubic_n_per_m3",
        |p| &mut p.spring_cubic_n_per_m3,
        -1.0,
        1e10,
        "a cubic coefficient in [0, 1e10] N/m^3",
    ),
    param(
        "damping_n_s_per_m",
        |p| &mut p.damping_n_s_per_m,
        0.0,
        1e6,
        "a damping in (0, 1e6] N.s/m",
    ),
    param(
        "damping_sqrt_n_per_sqrt_m_s",
        |p| &mut p.damping_sqrt_n_per_sqrt_m_s,
        -1.0,
        1e6,
        "a root-damper coefficient in [0, 1e6] N/(m/s)^0.5",
    ),
    param(
        "tire_stiffness_n_per_m",
        |p| &mut p.tire_stiffness_n_per_m,
        0.0,
        1e8,
        "a stiffness in (0, 1e8] N/m",
    ),
    param("wheel_radius_m", |p| &mut p.wheel_radius_m, 0.05, 2.0, "a radius in (0.05, 2] m"),
    param(
        "wheel_inertia_kg_m2",
        |p| &mut p.wheel_inertia_kg_m2,
        0.0,
        500.0,
        "an inertia in (0, 500] kg.m^2",
    ),
    param(
        "rolling_resistance",
        |p| &mut p.rolling_resistance,
        -1e-12,
        0.1,
        "a coefficient in [0, 0.1]",
    ),
    param(
        "engine_inertia_kg_m2",
        |p| &mut p.engine_inertia_kg_m2,
        0.0,
        100.0,
        "an inertia in (0, 100] kg.m^2",
    ),
    param("gear_ratio", |p| &mut p.gear_ratio, 0.0, 100.0, "a ratio in (0, 100]"),
    param("gravity_m_s2", |p| &mut p.gravity_m_s2, 9.0, 10.5, "an acceleration in (9, 10.5] m/s^2"),
];

/// The parameters from `[vehicle]`; every bad key is recorded in `errors`.
pub fn validate(table: &toml::Table, errors: &mut Errors) -> QuarterCarParams {
    let mut params = QuarterCarParams::default();
    for (key, value) in table {
        let field = format!("vehicle.{key}");
        let Some(p) = PARAMS.iter().find(|p| p.key == key) else {
            let known: Vec<&str> = PARAMS.iter().map(|p| p.key).collect();
            errors.push(ConfigError::field(
                &field,
                format!("unknown key; expected one of {}", known.join(", ")),
            ));
            continue;
        };
        let number = match value {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            other => {
                errors.push(ConfigError::field(
                    &field,
                    format!("expected {}, found a {}", p.expected, other.type_str()),
                ));
                continue;
            }
        };
        if !(number.is_finite() && number > p.min_exclusive && number <= p.max) {
            errors.push(ConfigError::field(
                &field,
                format!("expected {}, found {}", p.expected, super::report::Num(number)),
            ));
            continue;
        }
        *(p.field)(&mut params) = number;
    }
    params
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> toml::Table {
        s.parse().unwrap()
    }

    #[test]
    fn defaults_and_overrides() {
        let mut errors = Errors::default();
        let p = validate(&parse("sprung_mass_kg = 400\nwheel_radius_m = 0.34\n"), &mut errors);
        assert!(errors.is_empty(), "{errors:?}");
        assert_eq!(p.sprung_mass_kg, 400.0);
        assert_eq!(p.wheel_radius_m, 0.34);
        assert_eq!(p.tire_stiffness_n_per_m, QuarterCarParams::default().tire_stiffness_n_per_m);
    }

    #[test]
    fn errors_name_the_dotted_field_and_the_expectation() {
        let mut errors = Errors::default();
        validate(
            &parse("sprung_mass_kg = -1\nwheel_radius = 0.3\ngear_ratio = \"4\"\n"),
            &mut errors,
        );
        let text = errors.to_string();
        assert!(
            text.contains("vehicle.sprung_mass_kg: expected a mass in (0, 10000] kg, found -1"),
            "{text}"
        );
        assert!(text.contains("vehicle.wheel_radius: unknown key; expected one of"), "{text}");
        assert!(
            text.contains("vehicle.gear_ratio: expected a ratio in (0, 100], found a string"),
            "{text}"
        );
    }
}
