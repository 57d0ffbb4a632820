//! Traveling-wave kinematics of N rays (eqs. 1-3).
//!
//! `q_i(t) = A sin(2πft − (i−1)φ0)`, so `q̇_i = 2πfA cos(·)` and `q̈_i = −(2πf)² q_i`.
//! Rays are indexed from 0 here: ray `k` lags ray 0 by `k φ0`.

use std::f64::consts::TAU;

/// Angle, rate and acceleration of one ray at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayMotion {
    /// Ray angle q_i, rad.
    pub angle_rad: f64,
    /// Ray angular rate q̇_i, rad/s.
    pub rate_rad_s: f64,
    /// Ray angular acceleration q̈_i, rad/s².
    pub acceleration_rad_s2: f64,
}

/// A sinusoidal wave traveling along the fin (eq. 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelingWave {
    /// Ray amplitude A, rad.
    pub amplitude_rad: f64,
    /// Undulation frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase lag φ0 between neighbouring rays, rad (positive: the wave travels from ray 0 on).
    pub phase_shift_rad: f64,
}

impl TravelingWave {
    /// Builds a wave from an amplitude and a phase shift in degrees and a frequency in Hz.
    pub fn from_degrees(amplitude_deg: f64, frequency_hz: f64, phase_shift_deg: f64) -> Self {
        Self { amplitude_rad: amplitude_deg.to_radians(), frequency_hz, phase_shift_rad: phase_shift_deg.to_radians() }
    }

    /// Motion of ray `ray_index` (0-based) at time `time_s`.
    pub fn ray_motion(&self, ray_index: usize, time_s: f64) -> RayMotion {
        let omega = TAU * self.frequency_hz;
        let phase = omega * time_s - ray_index as f64 * self.phase_shift_rad;
        let (sin, cos) = phase.sin_cos();
        RayMotion {
            angle_rad: self.amplitude_rad * sin,
            rate_rad_s: omega * self.amplitude_rad * cos,
            acceleration_rad_s2: -omega * omega * self.amplitude_rad * sin,
        }
    }

    /// Number of waves along a fin of `ray_count` rays, `w_n = |φ0|(N−1)/2π`.
    pub fn waves_along_fin(&self, ray_count: usize) -> f64 {
        self.phase_shift_rad.abs() * ray_count.saturating_sub(1) as f64 / TAU
    }

    /// Amplitude Θ of the separation angle `q_i − q_{i+1}`, `Θ = A sqrt(2(1 − cos φ0))`, rad.
    pub fn separation_amplitude_rad(&self) -> f64 {
        // 2(1 − cos φ) = 4 sin²(φ/2): exact for small φ0.
        2.0 * self.amplitude_rad.abs() * (0.5 * self.phase_shift_rad).sin().abs()
    }

    /// Separation angle `q_i − q_{i+1}` between ray `ray_index` and the next one at `time_s`,
    /// from the closed form `Θ sgn(φ0) cos(2πft + φ0/2 − iφ0)` (eq. 3, i = ray_index + 1).
    pub fn separation_rad(&self, ray_index: usize, time_s: f64) -> f64 {
        let phi = self.phase_shift_rad;
        let i = (ray_index + 1) as f64;
        let theta = self.separation_amplitude_rad() * self.amplitude_rad.signum();
        theta * phi.signum() * (TAU * self.frequency_hz * time_s + 0.5 * phi - i * phi).cos()
    }

    /// Period of the wave, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.frequency_hz
    }
}
