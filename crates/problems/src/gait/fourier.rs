//! `fourier`: a truncated series per ray, `g_i = c_i0 + Σ_k a_ik cos kθ + b_ik sin kθ`, k = 1..K;
//! parameters per ray (`rayI.offset_deg` with the offset term), then `rayI.a1_deg, rayI.b1_deg,
//! …, rayI.aK_deg, rayI.bK_deg`.

use super::series::Series;

/// Number of parameters: one series per ray.
pub fn parameter_count(series: &Series, ray_count: usize) -> usize {
    ray_count * series.coefficient_count()
}

/// The parameters' names.
pub fn push_names(series: &Series, ray_count: usize, names: &mut Vec<String>) {
    for i in 1..=ray_count {
        series.push_names(&format!("ray{i}."), names);
    }
}

/// Index of ray `ray`'s first coefficient.
pub fn first_coefficient(series: &Series, ray: usize) -> usize {
    ray * series.coefficient_count()
}
