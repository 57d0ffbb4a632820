//! `wave-shape`: one shared non-sinusoidal shape traveling along the fin,
//! `g_i = W(θ − iφ0)` with `W` a truncated Fourier series; parameters the shape's coefficients
//! (`shape.offset_deg`, `shape.a1_deg`, `shape.b1_deg`, …) and `phase_deg`. The phase shift's
//! derivative is `∂g_i/∂φ0 = −i W'(θ − iφ0)` (and so on for g', g'' with W'', W''').

use super::DEG;
use super::series::Series;

/// Number of parameters: the shape's coefficients and φ0.
pub fn parameter_count(series: &Series) -> usize {
    series.coefficient_count() + 1
}

/// The parameters' names.
pub fn push_names(series: &Series, names: &mut Vec<String>) {
    series.push_names("shape.", names);
    names.push("phase_deg".into());
}

/// Index of φ0 (after the coefficients).
pub fn phase_index(series: &Series) -> usize {
    series.coefficient_count()
}

/// Ray `ray`'s lag iφ0, rad.
pub fn lag(series: &Series, parameters: &[f64], ray: usize) -> f64 {
    ray as f64 * (parameters[phase_index(series)] * DEG)
}
