//! Why an estimate is not valid: a small bit set, carried by every estimate and sent on the bus
//! as the status signal (the bits are stable: the daemon and the CSV files use them).

use std::fmt;

/// A set of reasons an estimate is not valid; empty means valid.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Validity(u8);

impl Validity {
    /// No reason: the estimate is valid.
    pub const VALID: Self = Self(0);
    /// The observer has not converged: a residual test (not a timer) failed.
    pub const NOT_CONVERGED: Self = Self(1 << 0);
    /// Vertical load below the configured fraction of static load (includes tire lift-off):
    /// μ = Fx/Fn is meaningless there.
    pub const LOW_LOAD: Self = Self(1 << 1);
    /// Vehicle speed below the configured minimum: wheel-speed resolution dominates Fx and μ.
    pub const LOW_SPEED: Self = Self(1 << 2);
    /// An estimate was clamped to its plausible range.
    pub const SATURATED: Self = Self(1 << 3);
    /// An input was missing or not finite, or the time step was not usable; estimates are held.
    pub const INPUT_FAULT: Self = Self(1 << 4);
    /// Tire lift-off: F̂n is at its floor, the tire is off the road, so the road under it is not
    /// observable; ζ̂ is the conditional mean of the road below the physical upper bound
    /// ẑu − M·g/kr (where the tire would just touch) given its take-off value and the road
    /// travelled since (`observer::lift_off`), until touchdown. Not part of
    /// [`Self::ROAD_MASK`]: a hop lasts milliseconds and that ζ̂ is a fair stand-in for
    /// consumers that integrate ζ̂ over distance (the roughness segments would otherwise break
    /// at every hop on a class-D road); [`Self::road_observed`] excludes it.
    pub const LIFT_OFF: Self = Self(1 << 5);

    /// Every flag with its name, in bit order.
    pub const ALL: [(Self, &'static str); 6] = [
        (Self::NOT_CONVERGED, "not_converged"),
        (Self::LOW_LOAD, "low_load"),
        (Self::LOW_SPEED, "low_speed"),
        (Self::SATURATED, "saturated"),
        (Self::INPUT_FAULT, "input_fault"),
        (Self::LIFT_OFF, "lift_off"),
    ];

    /// Flags that make the road profile ζ̂ (and ẑu) invalid; the load and friction qualifiers
    /// do not concern it, nor does lift-off (see [`Self::LIFT_OFF`]).
    pub const ROAD_MASK: Self = Self(Self::NOT_CONVERGED.0 | Self::INPUT_FAULT.0);

    /// The raw bits.
    pub const fn bits(self) -> u8 {
        self.0
    }

    /// From raw bits; unknown bits are dropped.
    pub const fn from_bits_truncate(bits: u8) -> Self {
        Self(bits & 0x3f)
    }

    /// True when no flag is set: every estimate of the corner (including μ̂) is valid.
    pub const fn is_valid(self) -> bool {
        self.0 == 0
    }

    /// True when ζ̂ is valid (no flag of [`Self::ROAD_MASK`]).
    pub const fn road_valid(self) -> bool {
        self.0 & Self::ROAD_MASK.0 == 0
    }

    /// True when ζ̂ is valid and was observed at this sample: the tire is on the road (no
    /// [`Self::LIFT_OFF`]).
    pub const fn road_observed(self) -> bool {
        self.road_valid() && self.0 & Self::LIFT_OFF.0 == 0
    }

    /// True when every flag of `other` is set.
    pub const fn contains(self, other: Self) -> bool {
        self.0 & other.0 == other.0
    }

    /// Set the flags of `other`.
    pub fn insert(&mut self, other: Self) {
        self.0 |= other.0;
    }

    /// Both sets.
    pub const fn union(self, other: Self) -> Self {
        Self(self.0 | other.0)
    }
}

impl fmt::Display for Validity {
    /// "valid", or the flag names joined by '|'.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_valid() {
            return f.write_str("valid");
        }
        let mut first = true;
        for (flag, name) in Self::ALL {
            if self.contains(flag) {
                if !first {
                    f.write_str("|")?;
                }
                f.write_str(name)?;
                first = false;
            }
        }
        Ok(())
    }
}

impl fmt::Debug for Validity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Validity({self})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_combine_and_print() {
        let mut v = Validity::VALID;
        assert!(v.is_valid() && v.road_valid());
        assert_eq!(v.to_string(), "valid");
        v.insert(Validity::LOW_LOAD);
        assert!(!v.is_valid() && v.road_valid());
        v.insert(Validity::NOT_CONVERGED);
        assert!(!v.road_valid());
        assert_eq!(v.to_string(), "not_converged|low_load");
        assert_eq!(Validity::from_bits_truncate(v.bits()), v);
        assert_eq!(Validity::from_bits_truncate(0xff).bits(), 0x3f);
        let distinct: u8 = Validity::ALL.iter().map(|(f, _)| f.bits()).fold(0, |a, b| {
            assert_eq!(a & b, 0, "flags must be distinct bits");
            a | b
        });
        assert_eq!(distinct, 0x3f);
        // Lift-off: ζ̂ is a hold (valid for integrating consumers) but not observed.
        assert!(Validity::LIFT_OFF.road_valid() && !Validity::LIFT_OFF.road_observed());
        assert!(!Validity::LIFT_OFF.is_valid() && Validity::LOW_LOAD.road_observed());
        assert!(!Validity::NOT_CONVERGED.road_observed());
    }
}
