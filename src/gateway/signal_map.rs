//! The signal map: which decoded DBC signal feeds which observer input, and how its value is
//! converted to SI. Built once by the config validation; used per frame by the runtime.
//!
//! Inputs come in two kinds: per corner ([`CornerInput`]: suspension motion, wheel speed and
//! torque, actuator force) and per vehicle ([`VehicleInput`]: speed over ground and the shared
//! engine channel), which feed all four corners.

use std::fmt;

use crate::gateway::units::{Dimension, Linear};

/// A wheel position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Corner {
    /// Front left.
    FL,
    /// Front right.
    FR,
    /// Rear left.
    RL,
    /// Rear right.
    RR,
}

impl Corner {
    /// All four, in index order.
    pub const ALL: [Corner; 4] = [Corner::FL, Corner::FR, Corner::RL, Corner::RR];

    /// 0..4, the index into per-corner arrays.
    pub fn index(self) -> usize {
        self as usize
    }

    /// "FL", "FR", "RL", "RR".
    pub fn name(self) -> &'static str {
        match self {
            Corner::FL => "FL",
            Corner::FR => "FR",
            Corner::RL => "RL",
            Corner::RR => "RR",
        }
    }

    /// Parse "FL" etc.
    pub fn from_name(s: &str) -> Option<Corner> {
        Corner::ALL.into_iter().find(|c| c.name() == s)
    }

    /// Front axle?
    pub fn is_front(self) -> bool {
        matches!(self, Corner::FL | Corner::FR)
    }
}

impl fmt::Display for Corner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An observer input of one corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CornerInput {
    /// zs, m.
    SprungDisplacement,
    /// żs, m/s.
    SprungVelocity,
    /// żu, m/s.
    UnsprungVelocity,
    /// z̈s, m/s².
    SprungAcceleration,
    /// z̈u, m/s².
    UnsprungAcceleration,
    /// ωr, rad/s.
    WheelSpeed,
    /// Tw, N·m.
    WheelTorque,
    /// Fa, N.
    ActuatorForce,
}

impl CornerInput {
    /// All, in slot order.
    pub const ALL: [CornerInput; 8] = [
        CornerInput::SprungDisplacement,
        CornerInput::SprungVelocity,
        CornerInput::UnsprungVelocity,
        CornerInput::SprungAcceleration,
        CornerInput::UnsprungAcceleration,
        CornerInput::WheelSpeed,
        CornerInput::WheelTorque,
        CornerInput::ActuatorForce,
    ];

    /// Index into a corner's value array.
    pub fn slot(self) -> usize {
        self as usize
    }

    /// The config key (`signals.<corner>.<key>`).
    pub fn key(self) -> &'static str {
        match self {
            CornerInput::SprungDisplacement => "sprung_displacement",
            CornerInput::SprungVelocity => "sprung_velocity",
            CornerInput::UnsprungVelocity => "unsprung_velocity",
            CornerInput::SprungAcceleration => "sprung_acceleration",
            CornerInput::UnsprungAcceleration => "unsprung_acceleration",
            CornerInput::WheelSpeed => "wheel_speed",
            CornerInput::WheelTorque => "wheel_torque",
            CornerInput::ActuatorForce => "actuator_force",
        }
    }

    /// What it measures.
    pub fn dimension(self) -> Dimension {
        match self {
            CornerInput::SprungDisplacement => Dimension::Length,
            CornerInput::SprungVelocity | CornerInput::UnsprungVelocity => Dimension::Velocity,
            CornerInput::SprungAcceleration | CornerInput::UnsprungAcceleration => {
                Dimension::Acceleration
            }
            CornerInput::WheelSpeed => Dimension::AngularVelocity,
            CornerInput::WheelTorque => Dimension::Torque,
            CornerInput::ActuatorForce => Dimension::Force,
        }
    }
}

/// A vehicle-level input shared by all corners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VehicleInput {
    /// v, m/s.
    VehicleSpeed,
    /// ωe, rad/s.
    EngineSpeed,
    /// Te, N·m.
    EngineTorque,
    /// N, 1.
    GearRatio,
}

impl VehicleInput {
    /// All, in slot order.
    pub const ALL: [VehicleInput; 4] = [
        VehicleInput::VehicleSpeed,
        VehicleInput::EngineSpeed,
        VehicleInput::EngineTorque,
        VehicleInput::GearRatio,
    ];

    /// Index into the vehicle value array.
    pub fn slot(self) -> usize {
        self as usize
    }

    /// The config key (`signals.<key>`).
    pub fn key(self) -> &'static str {
        match self {
            VehicleInput::VehicleSpeed => "vehicle_speed",
            VehicleInput::EngineSpeed => "engine_speed",
            VehicleInput::EngineTorque => "engine_torque",
            VehicleInput::GearRatio => "gear_ratio",
        }
    }

    /// What it measures.
    pub fn dimension(self) -> Dimension {
        match self {
            VehicleInput::VehicleSpeed => Dimension::Velocity,
            VehicleInput::EngineSpeed => Dimension::AngularVelocity,
            VehicleInput::EngineTorque => Dimension::Torque,
            VehicleInput::GearRatio => Dimension::Dimensionless,
        }
    }
}

/// Where a decoded value goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Target {
    /// An input of one corner.
    Corner(Corner, CornerInput),
    /// A vehicle-level input.
    Vehicle(VehicleInput),
}

impl Target {
    /// The dotted config path of this input.
    pub fn path(self) -> String {
        match self {
            Target::Corner(c, i) => format!("signals.{c}.{}", i.key()),
            Target::Vehicle(v) => format!("signals.{}", v.key()),
        }
    }

    /// The corners this input feeds, as a bit mask (bit i = `Corner::ALL[i]`).
    pub fn corner_mask(self) -> u8 {
        match self {
            Target::Corner(c, _) => 1 << c.index(),
            Target::Vehicle(_) => 0b1111,
        }
    }
}

/// One mapped signal of an input message.
#[derive(Debug, Clone, PartialEq)]
pub struct MappedSignal {
    /// Index of the signal in the message plan's decode output.
    pub index: usize,
    /// DBC signal name (for logs).
    pub name: String,
    /// Where the value goes.
    pub target: Target,
    /// DBC physical value → SI.
    pub to_si: Linear,
    /// The DBC's physical range [min, max], when it declares one; values outside are rejected.
    pub range: Option<(f64, f64)>,
}

impl MappedSignal {
    /// The SI value of a decoded physical value, or `None` if it is outside the DBC range or not
    /// finite (rejected: the caller counts it).
    #[inline]
    pub fn convert(&self, physical: f64) -> Option<f64> {
        self.si().convert(physical)
    }

    /// The range check and SI conversion alone, a small copy for per-frame loops.
    pub fn si(&self) -> SiConversion {
        SiConversion { to_si: self.to_si, range: self.range }
    }
}

/// A mapped signal's range check and conversion to SI ([`MappedSignal::si`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiConversion {
    to_si: Linear,
    range: Option<(f64, f64)>,
}

impl SiConversion {
    /// [`MappedSignal::convert`].
    #[inline(always)]
    pub fn convert(self, physical: f64) -> Option<f64> {
        if !physical.is_finite() {
            return None;
        }
        if let Some((lo, hi)) = self.range {
            // Half a raw step of slack would be nicer, but DBC ranges are inclusive physical
            // values; decoded values are exact multiples of the factor, so compare directly.
            if physical < lo || physical > hi {
                return None;
            }
        }
        let si = self.to_si.apply(physical);
        si.is_finite().then_some(si)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_and_keys_are_distinct() {
        for (i, c) in CornerInput::ALL.iter().enumerate() {
            assert_eq!(c.slot(), i);
        }
        for (i, v) in VehicleInput::ALL.iter().enumerate() {
            assert_eq!(v.slot(), i);
        }
        assert_eq!(
            Target::Corner(Corner::RL, CornerInput::WheelSpeed).path(),
            "signals.RL.wheel_speed"
        );
        assert_eq!(Target::Vehicle(VehicleInput::GearRatio).corner_mask(), 0b1111);
        assert_eq!(Target::Corner(Corner::RR, CornerInput::WheelTorque).corner_mask(), 0b1000);
    }

    #[test]
    fn convert_rejects_out_of_range_and_non_finite() {
        let s = MappedSignal {
            index: 0,
            name: "VehicleSpeed".into(),
            target: Target::Vehicle(VehicleInput::VehicleSpeed),
            to_si: Linear { factor: 1000.0 / 3600.0, offset: 0.0 },
            range: Some((0.0, 300.0)),
        };
        // km/h → m/s: exact rational conversion, round-off only.
        assert!((s.convert(72.0).unwrap() - 20.0).abs() < 1e-12);
        assert_eq!(s.convert(300.5), None);
        assert_eq!(s.convert(-0.1), None);
        assert_eq!(s.convert(f64::NAN), None);
    }
}
