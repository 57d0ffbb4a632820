//! Gaits as the user sees them (degrees) and as the model takes them (radians).
//!
//! A problem file's `[gait]` reaches the CLI only as a [`TravelingWave`] in radians, and
//! `deg → rad → deg` is not exact in floating point (30° comes back as 29.999999999999996°).
//! So every angle keeps both: the radians the model is fed (exactly what the problem crate or
//! `f64::to_radians` of the user's value gave) and the degrees shown in outputs.

use finopt_model::TravelingWave;
use serde::Serialize;

/// An angle with its exact model value in radians and its displayed value in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Angle {
    /// Shown in outputs, degrees.
    pub deg: f64,
    /// Fed to the model, radians.
    pub rad: f64,
}

impl Angle {
    /// An angle the user gave in degrees.
    pub fn from_deg(deg: f64) -> Self {
        Self { deg, rad: deg.to_radians() }
    }

    /// An angle known in radians; its degrees are snapped to 1e-9° when that is within rounding.
    pub fn from_rad(rad: f64) -> Self {
        Self { deg: snap(rad.to_degrees()), rad }
    }
}

/// Rounds `x` to 9 decimals when that changes it by no more than floating-point noise.
fn snap(x: f64) -> f64 {
    let rounded = (x * 1e9).round() / 1e9;
    if (rounded - x).abs() <= 1e-12 * x.abs().max(1.0) { rounded } else { x }
}

/// A traveling wave `q_i = A sin(2πft − (i−1)φ0)` with its angles in both units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// Ray amplitude A.
    pub amplitude: Angle,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift between neighbouring rays φ0.
    pub phase: Angle,
}

impl Gait {
    /// The problem crate's wave, shown in degrees.
    pub fn from_wave(wave: &TravelingWave) -> Self {
        Self {
            amplitude: Angle::from_rad(wave.amplitude_rad),
            frequency_hz: wave.frequency_hz,
            phase: Angle::from_rad(wave.phase_shift_rad),
        }
    }

    /// The wave the model evaluates.
    pub fn wave(&self) -> TravelingWave {
        TravelingWave {
            amplitude_rad: self.amplitude.rad,
            frequency_hz: self.frequency_hz,
            phase_shift_rad: self.phase.rad,
        }
    }

    /// The degrees-and-hertz form written to summaries.
    pub fn record(&self) -> GaitRecord {
        GaitRecord { amplitude_deg: self.amplitude.deg, frequency_hz: self.frequency_hz, phase_deg: self.phase.deg }
    }
}

/// A gait as written to JSON.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GaitRecord {
    /// Ray amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift φ0, degrees.
    pub phase_deg: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problem_degrees_round_trip_for_display_and_keep_exact_radians() {
        let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
        let gait = Gait::from_wave(&wave);
        assert_eq!(gait.amplitude.deg, 30.0);
        assert_eq!(gait.phase.deg, 60.0);
        assert_eq!(gait.wave(), wave);
        // The displayed value, given back on the command line, is the same model input.
        assert_eq!(Angle::from_deg(gait.amplitude.deg).rad, wave.amplitude_rad);
        assert_eq!(snap(0.1234567891234), 0.1234567891234);
    }
}
