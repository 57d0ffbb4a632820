//! The traveling sine every other family contains, as a problem of its own, and its points
//! lifted exactly into the containing family: a multi-start that includes the lifted optimum of
//! the smaller family never ends below it.
//!
//! `A sin(θ − iφ0)` is, exactly: a per-ray sine with every amplitude A and phases iφ0; a Fourier
//! series with `a1 = −A sin(iφ0)`, `b1 = A cos(iφ0)` and every other coefficient 0; a wave shape
//! with `b1 = A`, every other coefficient 0 and phase φ0 ([`sine_in_family`]). The contained
//! problem's bounds are the (A, φ0) whose lift lies inside the containing problem's bounds.

use crate::gait::{GaitFamily, GaitLayout, fourier, wave_shape};
use crate::optimization::OptimizationProblem;
use crate::optimize_file::{SineSeed, sine_in_family};

/// Interval arithmetic on `[low, high]` ranges (empty when low > high).
fn intersect(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.max(b.0), a.1.min(b.1))
}

impl OptimizationProblem {
    /// The traveling-sine problem (A, φ0, and f when it is a variable) with this problem's fin,
    /// limits, objective, M and limit mode, whose every point lifts inside this problem's bounds
    /// ([`OptimizationProblem::lift_traveling_sine`]); None for a traveling-sine problem, or when
    /// no traveling sine with A > 0 lies inside the bounds.
    pub fn contained_traveling_sine(&self) -> Option<Self> {
        let n = self.ray_count();
        let (lower, upper) = (&self.lower, &self.upper);
        let bounds = |k: usize| (lower[k], upper[k]);
        let holds_zero = |k: usize| lower[k] <= 0.0 && upper[k] >= 0.0;
        let mut amplitude = (0.0, 180.0);
        let mut phase = (0.0, 180.0);
        match self.layout.family {
            GaitFamily::TravelingSine => return None,
            GaitFamily::PerRaySine => {
                for i in 0..n {
                    amplitude = intersect(amplitude, bounds(i));
                    if i > 0 {
                        let (lo, hi) = bounds(n + i - 1);
                        phase = intersect(phase, (lo / i as f64, hi / i as f64));
                    }
                }
            }
            GaitFamily::Fourier(series) => {
                for i in 0..n {
                    let first = fourier::first_coefficient(&series, i);
                    let sine = first + usize::from(series.offset);
                    for k in first..first + series.coefficient_count() {
                        if k == sine || k == sine + 1 {
                            // ±A sin(iφ0), A cos(iφ0) reach ±A.
                            amplitude = intersect(amplitude, (0.0, (-lower[k]).min(upper[k])));
                        } else if !holds_zero(k) {
                            return None;
                        }
                    }
                }
            }
            GaitFamily::WaveShape(series) => {
                let b1 = usize::from(series.offset) + 1;
                for k in 0..series.coefficient_count() {
                    if k == b1 {
                        amplitude = intersect(amplitude, bounds(k));
                    } else if !holds_zero(k) {
                        return None;
                    }
                }
                phase = intersect(phase, bounds(wave_shape::phase_index(&series)));
            }
        }
        amplitude.0 = amplitude.0.max(0.0);
        if !(amplitude.1 > amplitude.0 && amplitude.1 > 0.0 && phase.1 >= phase.0) {
            return None;
        }
        let layout = GaitLayout { family: GaitFamily::TravelingSine, ..self.layout.clone() };
        let mut variable_names = vec!["amplitude_deg".to_string(), "phase_deg".to_string()];
        let mut lower = vec![amplitude.0, phase.0];
        let mut upper = vec![amplitude.1, phase.1];
        let mut start = vec![30.0_f64.clamp(amplitude.0, amplitude.1), 45.0_f64.clamp(phase.0, phase.1)];
        if self.layout.frequency_is_parameter {
            let k = self.variable_count() - 1;
            variable_names.push(self.variable_names[k].clone());
            lower.push(self.lower[k]);
            upper.push(self.upper[k]);
            start.push(self.start[k]);
        }
        Some(Self {
            name: format!("{} (traveling sine)", self.name),
            layout,
            variable_names,
            lower,
            upper,
            start,
            ..self.clone()
        })
    }

    /// The point of this problem that plays the traveling sine `x` (A, φ0[, f]) of
    /// [`OptimizationProblem::contained_traveling_sine`] exactly (clamped into the bounds against
    /// rounding).
    pub fn lift_traveling_sine(&self, x: &[f64]) -> Vec<f64> {
        let shape_layout = GaitLayout { frequency_is_parameter: false, ..self.layout.clone() };
        let mut lifted = sine_in_family(&shape_layout, SineSeed { amplitude_deg: x[0], phase_deg: x[1] });
        if self.layout.frequency_is_parameter {
            lifted.push(x[2]);
        }
        for (k, v) in lifted.iter_mut().enumerate() {
            *v = v.clamp(self.lower[k], self.upper[k]);
        }
        lifted
    }
}

#[cfg(test)]
mod tests {
    use crate::Problem;
    use crate::optimization::EvaluationRequest;

    #[test]
    fn a_lifted_traveling_sine_plays_the_same_motion_inside_the_bounds() {
        for name in ["eight_ray_fourier", "sixteen_ray_wave_shape", "rig_d7_servo", "rig_d9_servo_fourier"] {
            let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            let big = Problem::from_path(path).unwrap().optimization.unwrap();
            let small = big.contained_traveling_sine().unwrap_or_else(|| panic!("{name} contains a sine"));
            let mut x = small.start.clone();
            x[0] = 0.5 * (small.lower[0] + small.upper[0]);
            x[1] = small.lower[1] + 0.3 * (small.upper[1] - small.lower[1]);
            let lifted = big.lift_traveling_sine(&x);
            for (k, v) in lifted.iter().enumerate() {
                assert!(*v >= big.lower[k] && *v <= big.upper[k], "{name}: {} = {v}", big.variable_names[k]);
            }
            // The same motion: the same objective and rows to rounding.
            let (a, b) =
                (small.evaluate(&x, &EvaluationRequest::values()), big.evaluate(&lifted, &EvaluationRequest::values()));
            assert!((a.objective - b.objective).abs() < 1e-12 * a.objective.abs().max(1.0), "{name}");
            assert_eq!(a.constraints.len(), b.constraints.len());
            for (p, q) in a.constraints.iter().zip(&b.constraints) {
                assert!((p - q).abs() < 1e-9, "{name}: {p} vs {q}");
            }
        }
        let path = format!("{}/../../problems/two_ray_torque_limited.toml", env!("CARGO_MANIFEST_DIR"));
        assert!(Problem::from_path(path).unwrap().optimization.unwrap().contained_traveling_sine().is_none());
    }
}
