//! Plausible ranges of the physical values of a problem file: a value outside any physical
//! sense for a robotic fin (a 1e300 m membrane, a 1e308 Hz gait) is refused with its range
//! named, before the model turns it into NaN; a value inside the range but far from what fins
//! have (a membrane spacing of 80 m: millimetres written as metres?) gives a warning.
//!
//! The ranges are wide on purpose: they hold every fin from a centimetre-scale robot to a
//! ship-scale one, in any liquid or gas, and refuse only what no rig can be. Lengths and limits
//! have a smallest value too (10 µm, 1 µN m, ...): a subnormal 1e-320 is positive but turns
//! into an infinite ratio.

use crate::error::compact_number;

/// The plausible range of one value, and where it starts to look like a typo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlausibleRange {
    /// Smallest accepted value.
    pub min: f64,
    /// Whether `min` itself is refused (the value must be > min).
    pub min_exclusive: bool,
    /// Largest accepted value.
    pub max: f64,
    /// Magnitude above which an accepted value gets a warning.
    pub warn_above: f64,
    /// The unit, as written after a number (`m`, `kg`, `Hz`).
    pub unit: &'static str,
}

const fn range(min: f64, min_exclusive: bool, max: f64, warn_above: f64, unit: &'static str) -> PlausibleRange {
    PlausibleRange { min, min_exclusive, max, warn_above, unit }
}

/// Ray mass, kg.
pub const RAY_MASS_KG: PlausibleRange = range(0.0, false, 100.0, 10.0, "kg");
/// Ray length, m.
pub const RAY_LENGTH_M: PlausibleRange = range(1e-5, false, 10.0, 1.0, "m");
/// Ray inertia about its centre of mass, kg m².
pub const RAY_INERTIA_KG_M2: PlausibleRange = range(0.0, false, 100.0, 1.0, "kg m²");
/// Ray viscous friction, N m s/rad.
pub const RAY_VISCOUS_FRICTION: PlausibleRange = range(0.0, false, 1e4, 100.0, "N m s/rad");
/// Ray Coulomb friction, N m.
pub const RAY_COULOMB_FRICTION_NM: PlausibleRange = range(0.0, false, 1e4, 100.0, "N m");
/// Membrane spacing between neighbouring rays, m.
pub const SPACING_M: PlausibleRange = range(1e-5, false, 100.0, 1.0, "m");
/// Membrane heights along the rays, m.
pub const MEMBRANE_HEIGHT_M: PlausibleRange = range(0.0, false, 100.0, 1.0, "m");
/// Membrane stiffness E·ζ, N/m.
pub const STIFFNESS_N_M: PlausibleRange = range(0.0, false, 1e9, 1e6, "N/m");
/// Membrane tension ratio α = D/ℓ.
pub const TENSION_RATIO: PlausibleRange = range(0.0, true, 1e3, 100.0, "");
/// Fluid density, kg/m³ (air 1.2, water 1000, mercury 13 534).
pub const DENSITY_KG_M3: PlausibleRange = range(0.0, false, 2.5e4, 2000.0, "kg/m³");
/// Added-mass coefficient C_a of the membrane's strips (strip theory's flat plate: 1).
pub const ADDED_MASS_COEFFICIENT: PlausibleRange = range(0.0, false, 3.0, 3.0, "");
/// Normal drag coefficient C_n of the membrane, and the body's drag coefficient.
pub const DRAG_COEFFICIENT: PlausibleRange = range(0.0, false, 100.0, 10.0, "");
/// Gravity along the rays' rest direction, m/s² (either sign).
pub const GRAVITY_M_S2: PlausibleRange = range(-100.0, false, 100.0, 30.0, "m/s²");
/// Smooth Coulomb friction width, rad/s.
pub const COULOMB_SMOOTHING_RAD_S: PlausibleRange = range(0.0, false, 1e3, 10.0, "rad/s");
/// Carriage mass, kg.
pub const CARRIAGE_MASS_KG: PlausibleRange = range(0.0, false, 1e4, 1000.0, "kg");
/// Carriage viscous friction, N s/m.
pub const CARRIAGE_VISCOUS_FRICTION: PlausibleRange = range(0.0, false, 1e6, 1e4, "N s/m");
/// Carriage Coulomb friction, N.
pub const CARRIAGE_COULOMB_FRICTION_N: PlausibleRange = range(0.0, false, 1e6, 1e4, "N");
/// Body frontal area, m².
pub const FRONTAL_AREA_M2: PlausibleRange = range(0.0, false, 100.0, 1.0, "m²");
/// Gait frequency, Hz (fins beat at a fraction of a hertz to a few tens).
pub const FREQUENCY_HZ: PlausibleRange = range(1e-3, false, 1e3, 50.0, "Hz");
/// Ray amplitude, degrees (either sign).
pub const AMPLITUDE_DEG: PlausibleRange = range(-180.0, false, 180.0, 180.0, "°");
/// Phase shift between neighbouring rays, degrees (either sign).
pub const PHASE_DEG: PlausibleRange = range(-720.0, false, 720.0, 720.0, "°");

/// Actuator torque limit, N m.
pub const TORQUE_LIMIT_NM: PlausibleRange = range(1e-6, false, 1e5, 1e3, "N m");
/// Ray speed limit, rad/s.
pub const SPEED_LIMIT_RAD_S: PlausibleRange = range(1e-6, false, 1e4, 100.0, "rad/s");
/// Ray angle limit, degrees.
pub const ANGLE_LIMIT_DEG: PlausibleRange = range(1e-3, false, 360.0, 180.0, "°");
/// Separation limit between neighbouring rays, degrees.
pub const SEPARATION_LIMIT_DEG: PlausibleRange = range(1e-3, false, 720.0, 360.0, "°");
/// Mean thrust floor, N.
pub const THRUST_FLOOR_N: PlausibleRange = range(1e-9, false, 1e7, 1e4, "N");
/// Mean positive power cap, W.
pub const POWER_CAP_W: PlausibleRange = range(1e-9, false, 1e9, 1e5, "W");

impl PlausibleRange {
    /// The range as written in a message: `0 < x ≤ 100 m`.
    pub fn describe(&self) -> String {
        let lower = if self.min_exclusive { "<" } else { "≤" };
        let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
        format!("{} {lower} x ≤ {}{unit}", compact_number(self.min), compact_number(self.max))
    }

    /// Whether `value` is inside the range (NaN never is).
    pub fn contains(&self, value: f64) -> bool {
        let above_min = if self.min_exclusive { value > self.min } else { value >= self.min };
        above_min && value <= self.max
    }

    /// Checks `value`: `Err(reason)` outside the range, `Ok(Some(warning))` when it is accepted
    /// but larger in magnitude than fins have, `Ok(None)` otherwise.
    pub fn check(&self, value: f64) -> Result<Option<String>, String> {
        if !self.contains(value) {
            return Err(format!("{} is outside the plausible range {}", compact_number(value), self.describe()));
        }
        if value.abs() > self.warn_above {
            let unit = if self.unit.is_empty() { String::new() } else { format!(" {}", self.unit) };
            return Ok(Some(format!(
                "{}{unit} is unusually large (fins have ≤ {}{unit}): a unit typo?",
                compact_number(value),
                compact_number(self.warn_above)
            )));
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_refuse_outside_warn_when_large_and_name_the_range() {
        assert_eq!(SPACING_M.check(0.08), Ok(None));
        assert!(SPACING_M.check(80.0).unwrap().unwrap().contains("unusually large"));
        let reason = SPACING_M.check(1e300).unwrap_err();
        assert_eq!(reason, "1e300 is outside the plausible range 0.00001 ≤ x ≤ 100 m");
        assert!(SPACING_M.check(1e-320).is_err() && TORQUE_LIMIT_NM.check(1e-320).is_err());
        assert!(SPACING_M.check(0.0).is_err() && SPACING_M.check(f64::NAN).is_err());
        assert!(RAY_MASS_KG.check(0.0).is_ok());
        assert!(FREQUENCY_HZ.check(1e308).is_err() && FREQUENCY_HZ.check(1e-320).is_err());
        assert!(GRAVITY_M_S2.check(-9.81).unwrap().is_none());
        assert!(TORQUE_LIMIT_NM.check(0.5).unwrap().is_none() && TORQUE_LIMIT_NM.check(1e300).is_err());
        assert!(ANGLE_LIMIT_DEG.check(0.0).is_err() && ANGLE_LIMIT_DEG.check(400.0).is_err());
    }
}
