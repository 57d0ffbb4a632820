//! Least squares for one scale factor through the origin: `y ≈ c·x`,
//! `c = Σ yx / Σ x²`, with the coefficient of determination `R² = 1 − SS_res / SS_tot` and the
//! root-mean-square residual.

/// The fitted scale and how well it explains the data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleFit {
    /// The scale c = Σ y x / Σ x².
    pub scale: f64,
    /// `1 − SS_res / SS_tot` of `y` (NaN when `y` is constant).
    pub r_squared: f64,
    /// Root-mean-square residual `sqrt(SS_res / n)`, in the unit of `y`.
    pub rmse: f64,
    /// Mean of `y`.
    pub mean_observed: f64,
    /// Mean of `c·x`.
    pub mean_fitted: f64,
}

/// Least-squares fit of `observed ≈ c·basis` over the common length; `None` when it is empty or
/// the basis is zero (or not finite) throughout.
pub fn fit_scale(observed: &[f64], basis: &[f64]) -> Option<ScaleFit> {
    let n = observed.len().min(basis.len());
    if n == 0 {
        return None;
    }
    let (yx, xx) = (0..n).fold((0.0, 0.0), |(yx, xx), j| (yx + observed[j] * basis[j], xx + basis[j] * basis[j]));
    if xx <= 0.0 || !xx.is_finite() {
        return None;
    }
    let c = yx / xx;
    let mean_y = observed[..n].iter().sum::<f64>() / n as f64;
    let mean_fitted = basis[..n].iter().sum::<f64>() / n as f64 * c;
    let ss_res: f64 = (0..n).map(|j| (observed[j] - c * basis[j]).powi(2)).sum();
    let ss_tot: f64 = observed[..n].iter().map(|y| (y - mean_y).powi(2)).sum();
    let r_squared = if ss_tot > 0.0 { 1.0 - ss_res / ss_tot } else { f64::NAN };
    Some(ScaleFit { scale: c, r_squared, rmse: (ss_res / n as f64).sqrt(), mean_observed: mean_y, mean_fitted })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_scale_is_recovered_and_noise_lowers_r_squared() {
        let x: Vec<f64> = (0..100).map(|j| (j as f64 * 0.1).sin()).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.5 * v).collect();
        let fit = fit_scale(&y, &x).unwrap();
        assert!((fit.scale - 2.5).abs() < 1e-14);
        assert!((fit.r_squared - 1.0).abs() < 1e-14 && fit.rmse < 1e-14);
        // Residuals orthogonal to x leave the scale alone and lower R².
        let noisy: Vec<f64> = y.iter().zip(&x).map(|(y, x)| y + 0.3 * (1.0 - 2.0 * x * x)).collect();
        let fit = fit_scale(&noisy, &x).unwrap();
        assert!(fit.r_squared < 0.99);
        assert!(fit_scale(&y, &[0.0; 100]).is_none());
        assert!(fit_scale(&[], &[]).is_none());
    }
}
