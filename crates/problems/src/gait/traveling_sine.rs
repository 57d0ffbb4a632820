//! `traveling-sine` (eq. 1): `g_i = A sin(θ − iφ0)`; parameters `amplitude_deg`, `phase_deg`.

use super::sine::SineRay;

/// Number of parameters: A and φ0.
pub const PARAMETER_COUNT: usize = 2;

/// The parameters' names.
pub fn push_names(names: &mut Vec<String>) {
    names.push("amplitude_deg".into());
    names.push("phase_deg".into());
}

/// Ray `ray`'s sine: amplitude A (parameter 0), lag iφ0 (parameter 1).
pub fn ray(ray: usize) -> SineRay {
    SineRay { amplitude_index: 0, lag_index: Some(1), lag_multiplier: ray as f64 }
}
