//! The shape shared by the two sine families, `g_i = A sin(θ − lag)`, `g' = A cos(θ − lag)`,
//! `g'' = −A sin(θ − lag)`, and its derivatives with respect to the amplitude and the lag
//! (each family says which parameters they are: [`super::traveling_sine`],
//! [`super::per_ray_sine`]).

use super::{DEG, ShapeSample};

/// Where ray i's amplitude and lag come from: parameter indices and the lag's slope.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineRay {
    /// Index of the amplitude parameter (degrees).
    pub amplitude_index: usize,
    /// Index of the lag parameter (degrees), None when the ray has no lag (per-ray sine, ray 1).
    pub lag_index: Option<usize>,
    /// The lag is `multiplier × parameter` degrees: i for a traveling sine (iφ0), 1 per ray.
    pub lag_multiplier: f64,
}

impl SineRay {
    /// Amplitude and lag, rad.
    pub fn amplitude_and_lag(&self, parameters: &[f64]) -> (f64, f64) {
        let lag = self.lag_index.map_or(0.0, |p| self.lag_multiplier * parameters[p] * DEG);
        (parameters[self.amplitude_index] * DEG, lag)
    }

    /// `[g, g', g'']` of the ray at `phase`, rad.
    pub fn value(&self, parameters: &[f64], phase: f64) -> [f64; 3] {
        let (amplitude, lag) = self.amplitude_and_lag(parameters);
        let (sin, cos) = (phase - lag).sin_cos();
        [amplitude * sin, amplitude * cos, -amplitude * sin]
    }

    /// The ray's shape at `phase` into `out`, with its parameter derivatives when asked
    /// (row `ray` of P = `parameter_count` columns).
    pub fn write(
        &self,
        parameters: &[f64],
        phase: f64,
        ray: usize,
        derivatives: bool,
        parameter_count: usize,
        out: &mut ShapeSample,
    ) {
        let (amplitude, lag) = self.amplitude_and_lag(parameters);
        let (sin, cos) = (phase - lag).sin_cos();
        out.value[ray] = amplitude * sin;
        out.slope[ray] = amplitude * cos;
        out.curvature[ray] = -amplitude * sin;
        if derivatives {
            let row = ray * parameter_count;
            let a = self.amplitude_index;
            out.d_value[row + a] = DEG * sin;
            out.d_slope[row + a] = DEG * cos;
            out.d_curvature[row + a] = -DEG * sin;
            if let Some(p) = self.lag_index {
                // ∂/∂lag of A sin(θ − lag) = −A cos(θ − lag).
                let dlag = self.lag_multiplier * DEG;
                out.d_value[row + p] = -amplitude * cos * dlag;
                out.d_slope[row + p] = amplitude * sin * dlag;
                out.d_curvature[row + p] = amplitude * cos * dlag;
            }
        }
    }
}
