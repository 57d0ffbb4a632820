//! `per-ray-sine`: `g_i = A_i sin(θ − φ_i)`, `φ_1 = 0`; parameters `ray1.amplitude_deg` …
//! `rayN.amplitude_deg`, then `ray2.phase_deg` … `rayN.phase_deg`.

use super::sine::SineRay;

/// Number of parameters: N amplitudes and N − 1 phases.
pub fn parameter_count(ray_count: usize) -> usize {
    2 * ray_count - 1
}

/// The parameters' names.
pub fn push_names(ray_count: usize, names: &mut Vec<String>) {
    names.extend((1..=ray_count).map(|i| format!("ray{i}.amplitude_deg")));
    names.extend((2..=ray_count).map(|i| format!("ray{i}.phase_deg")));
}

/// Ray `ray`'s sine (0-based): its amplitude, and its phase after the first ray.
pub fn ray(ray_count: usize, ray: usize) -> SineRay {
    SineRay { amplitude_index: ray, lag_index: (ray > 0).then(|| ray_count + ray - 1), lag_multiplier: 1.0 }
}
