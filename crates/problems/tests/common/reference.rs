//! Optima of shipped problems computed independently of finopt, for tests and examples to check
//! against (written once here; every test takes them from this module).
//!
//! Both were computed by a separate implementation of the same model (Python, semi-analytic
//! quadrature, the true Coulomb sign): bisection on the amplitude A at the torque limit and
//! golden section on the phase shift φ0; for limits at every instant the peak torque over t was
//! found by a 256-sample scan and a Brent search to 1e-12 s. The values are rounded as given
//! (degrees to 4 decimals, thrust to 6 digits).

// Test data: each test crate uses some of it.
#![allow(dead_code)]

/// An optimum of a traveling-sine problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineOptimum {
    /// Amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Phase shift φ0, degrees.
    pub phase_deg: f64,
    /// Mean thrust over the problem's 64 samples, N.
    pub mean_thrust_n: f64,
}

impl SineOptimum {
    /// `[A, φ0]`, the problem's variables.
    pub fn variables(&self) -> [f64; 2] {
        [self.amplitude_deg, self.phase_deg]
    }
}

/// `problems/two_ray_torque_limited.toml` with the torque limit (0.5 N m) held at the 64
/// samples only.
pub const TWO_RAY_TORQUE_LIMITED_SAMPLED: SineOptimum =
    SineOptimum { amplitude_deg: 44.8629, phase_deg: 33.4613, mean_thrust_n: 0.989870 };

/// `problems/two_ray_torque_limited.toml` with the torque limit held at every instant (peak
/// torque exactly 0.5 N m).
pub const TWO_RAY_TORQUE_LIMITED_CONTINUOUS: SineOptimum =
    SineOptimum { amplitude_deg: 44.8801, phase_deg: 33.1345, mean_thrust_n: 0.986959 };
