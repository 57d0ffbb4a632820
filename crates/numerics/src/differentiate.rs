//! Derivatives of uniformly sampled signals by finite differences: central differences inside,
//! second-order one-sided formulas at the ends.
//!
//! `x'_j ≈ (x_{j+1} − x_{j−1}) / 2Δt`, `x'_0 ≈ (−3x_0 + 4x_1 − x_2) / 2Δt`;
//! `x''_j ≈ (x_{j+1} − 2x_j + x_{j−1}) / Δt²`, `x''_0 ≈ (2x_0 − 5x_1 + 4x_2 − x_3) / Δt²`.

/// Derivative of uniformly sampled `x` (interval `dt`): central differences, second-order
/// one-sided at the ends. Needs at least 3 samples.
pub fn derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    let mut d = vec![0.0; n];
    if n < 3 {
        return d;
    }
    d[0] = (-3.0 * x[0] + 4.0 * x[1] - x[2]) / (2.0 * dt);
    for j in 1..n - 1 {
        d[j] = (x[j + 1] - x[j - 1]) / (2.0 * dt);
    }
    d[n - 1] = (3.0 * x[n - 1] - 4.0 * x[n - 2] + x[n - 3]) / (2.0 * dt);
    d
}

/// Second derivative of uniformly sampled `x`: central differences, second-order one-sided at
/// the ends. Needs at least 4 samples.
pub fn second_derivative(x: &[f64], dt: f64) -> Vec<f64> {
    let n = x.len();
    let mut d = vec![0.0; n];
    if n < 4 {
        return d;
    }
    let h2 = dt * dt;
    d[0] = (2.0 * x[0] - 5.0 * x[1] + 4.0 * x[2] - x[3]) / h2;
    for j in 1..n - 1 {
        d[j] = (x[j + 1] - 2.0 * x[j] + x[j - 1]) / h2;
    }
    d[n - 1] = (2.0 * x[n - 1] - 5.0 * x[n - 2] + 4.0 * x[n - 3] - x[n - 4]) / h2;
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadratics_are_differentiated_exactly() {
        // Second-order formulas are exact for quadratics (and the second derivative for cubics
        // inside), so x = 3t² − t + 2 gives x' = 6t − 1 and x'' = 6 everywhere.
        let dt = 0.01;
        let x: Vec<f64> = (0..50)
            .map(|j| {
                let t = j as f64 * dt;
                3.0 * t * t - t + 2.0
            })
            .collect();
        let d = derivative(&x, dt);
        let dd = second_derivative(&x, dt);
        for j in 0..50 {
            let t = j as f64 * dt;
            assert!((d[j] - (6.0 * t - 1.0)).abs() < 1e-9, "x'({t}) = {}", d[j]);
            assert!((dd[j] - 6.0).abs() < 1e-6, "x''({t}) = {}", dd[j]);
        }
    }
}
