//! The truncated Fourier series shared by the `fourier` and `wave-shape` families:
//! `W(θ) = c0 + Σ_{k=1..K} a_k cos kθ + b_k sin kθ` (c0 only with the offset term), its phase
//! derivatives `W' = Σ k(b_k cos kθ − a_k sin kθ)`, `W'' = −Σ k²(a_k cos kθ + b_k sin kθ)`,
//! `W''' = Σ k³(a_k sin kθ − b_k cos kθ)`, and its derivatives with respect to the
//! coefficients (degrees; the series is in radians).

use super::{DEG, ShapeSample};

/// The sizes of one series: K harmonics, with or without the constant term.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Series {
    /// Harmonics K ≥ 1.
    pub harmonics: usize,
    /// Whether the series has the constant term c0 (`offset_deg`).
    pub offset: bool,
}

impl Series {
    /// Number of coefficients: 2K, plus 1 with the offset.
    pub fn coefficient_count(&self) -> usize {
        2 * self.harmonics + usize::from(self.offset)
    }

    /// The coefficients' names, each after `prefix` (`offset_deg`, `a1_deg`, `b1_deg`, …).
    pub fn push_names(&self, prefix: &str, names: &mut Vec<String>) {
        if self.offset {
            names.push(format!("{prefix}offset_deg"));
        }
        for k in 1..=self.harmonics {
            names.push(format!("{prefix}a{k}_deg"));
            names.push(format!("{prefix}b{k}_deg"));
        }
    }

    /// `[W, W', W'']` at `phase` of the coefficients `parameters[first..]`.
    pub fn value(&self, parameters: &[f64], first: usize, phase: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        self.accumulate(parameters, first, phase, |_, _| {}, &mut out);
        out
    }

    /// `[W, W', W'']` at `phase`, written to ray `ray` of `out`; with `derivatives`, also their
    /// derivatives with respect to the coefficients into row `ray` (P = `parameter_count`
    /// columns) of the `d_*` fields.
    #[allow(clippy::too_many_arguments)]
    pub fn write(
        &self,
        parameters: &[f64],
        first: usize,
        phase: f64,
        ray: usize,
        derivatives: bool,
        parameter_count: usize,
        out: &mut ShapeSample,
    ) {
        let row = ray * parameter_count;
        let mut values = [0.0; 3];
        self.accumulate(
            parameters,
            first,
            phase,
            |index, [d_value, d_slope, d_curvature]| {
                if derivatives {
                    out.d_value[row + index] = d_value;
                    out.d_slope[row + index] = d_slope;
                    out.d_curvature[row + index] = d_curvature;
                }
            },
            &mut values,
        );
        [out.value[ray], out.slope[ray], out.curvature[ray]] = values;
    }

    /// Sums the series into `out` and hands each coefficient's `[∂W, ∂W', ∂W'']` to `column`.
    fn accumulate(
        &self,
        parameters: &[f64],
        first: usize,
        phase: f64,
        mut column: impl FnMut(usize, [f64; 3]),
        out: &mut [f64; 3],
    ) {
        let mut index = first;
        if self.offset {
            out[0] += parameters[index] * DEG;
            column(index, [DEG, 0.0, 0.0]);
            index += 1;
        }
        for k in 1..=self.harmonics {
            let kf = k as f64;
            let (sin, cos) = (kf * phase).sin_cos();
            let a = parameters[index] * DEG;
            let b = parameters[index + 1] * DEG;
            out[0] += a * cos + b * sin;
            out[1] += kf * (b * cos - a * sin);
            out[2] -= kf * kf * (a * cos + b * sin);
            column(index, [DEG * cos, -DEG * kf * sin, -DEG * kf * kf * cos]);
            column(index + 1, [DEG * sin, DEG * kf * cos, -DEG * kf * kf * sin]);
            index += 2;
        }
    }

    /// W'''(phase) of the coefficients `parameters[first..]`.
    pub fn third_derivative(&self, parameters: &[f64], first: usize, phase: f64) -> f64 {
        let mut index = first + usize::from(self.offset);
        let mut out = 0.0;
        for k in 1..=self.harmonics {
            let kf = k as f64;
            let (sin, cos) = (kf * phase).sin_cos();
            let a = parameters[index] * DEG;
            let b = parameters[index + 1] * DEG;
            out += kf * kf * kf * (a * sin - b * cos);
            index += 2;
        }
        out
    }
}
