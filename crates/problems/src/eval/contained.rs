//! The traveling sines every other family contains, as problems of their own, and their points
//! lifted exactly into the containing family: a multi-start that includes the lifted optimum of
//! the smaller family never ends below it.
//!
//! `A sin(θ − iφ0)` is, exactly: a per-ray sine with every amplitude A and phases iφ0; a Fourier
//! series with `a1 = −A sin(iφ0)`, `b1 = A cos(iφ0)` and every other coefficient 0; a wave shape
//! with `b1 = A`, every other coefficient 0 and phase φ0 ([`sine_in_family`]). A series of K
//! harmonics also holds the traveling sine at k times the frequency, `A sin(kθ − iφ0)` (k ≤ K):
//! the Fourier coefficients of harmonic k, `a_k = −A sin(iφ0)`, `b_k = A cos(iφ0)`; the wave
//! shape's `b_k = A` with phase φ0/k. A Fourier series holds more: the per-ray sine at harmonic
//! k, `A_i sin(kθ − φ_i)`, is `a_k = −A_i sin φ_i`, `b_k = A_i cos φ_i` on ray i
//! ([`OptimizationProblem::contained_at`] gives it; it contains the traveling sine in turn).
//! A problem at harmonic k runs at frequency k f with M/k samples per (its) period when k divides
//! M, so its samples are the containing problem's. The contained problem's bounds are the points
//! whose lift lies inside the containing problem's bounds.

use crate::gait::{GaitFamily, GaitLayout, fourier, per_ray_sine, wave_shape};
use crate::optimization::OptimizationProblem;
use crate::optimize_file::{SineSeed, sine_in_family};

/// A contained problem's shape variables: names, bounds and start.
struct Variables {
    names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    start: Vec<f64>,
}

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
        self.contained_traveling_sine_at(1)
    }

    /// The highest harmonic whose traveling sine the family holds (K of a Fourier or wave-shape
    /// series, 1 for a per-ray sine, 0 for a traveling sine).
    pub fn contained_harmonics(&self) -> usize {
        match self.layout.family {
            GaitFamily::TravelingSine => 0,
            GaitFamily::PerRaySine => 1,
            GaitFamily::Fourier(series) | GaitFamily::WaveShape(series) => series.harmonics,
        }
    }

    /// The largest family at `harmonic` (k ≥ 1) this one contains, as a problem of its own: for a
    /// Fourier series the per-ray sine at k f ([`OptimizationProblem::contained_per_ray_sine_at`]),
    /// otherwise the traveling sine at k f; its points lift with
    /// [`OptimizationProblem::lift_contained_at`].
    pub fn contained_at(&self, harmonic: usize) -> Option<Self> {
        match self.layout.family {
            GaitFamily::Fourier(_) => self.contained_per_ray_sine_at(harmonic),
            _ => self.contained_traveling_sine_at(harmonic),
        }
    }

    /// The point of this problem that plays `x` of [`OptimizationProblem::contained_at`]
    /// `harmonic` exactly.
    pub fn lift_contained_at(&self, harmonic: usize, x: &[f64]) -> Vec<f64> {
        match self.layout.family {
            GaitFamily::Fourier(_) => self.lift_per_ray_sine_at(harmonic, x),
            _ => self.lift_traveling_sine_at(harmonic, x),
        }
    }

    /// For a Fourier series, the per-ray sine `A_i sin(kθ − φ_i)` at `harmonic` k as a problem of
    /// its own (frequency k f, M/k samples when k divides M), amplitudes bounded so the lift is
    /// inside this problem's bounds, phases within ±180° N (every traveling sine's lags); None for
    /// another family, k outside 1..=K, or coefficients of other harmonics that cannot be 0.
    pub fn contained_per_ray_sine_at(&self, harmonic: usize) -> Option<Self> {
        let GaitFamily::Fourier(series) = self.layout.family else { return None };
        if harmonic == 0 || harmonic > series.harmonics {
            return None;
        }
        let n = self.ray_count();
        let (lower, upper) = (&self.lower, &self.upper);
        let mut amplitude_upper = vec![0.0; n];
        for (i, top) in amplitude_upper.iter_mut().enumerate() {
            let first = fourier::first_coefficient(&series, i);
            let sine = first + usize::from(series.offset) + 2 * (harmonic - 1);
            for k in first..first + series.coefficient_count() {
                if k == sine || k == sine + 1 {
                    continue;
                }
                if !(lower[k] <= 0.0 && upper[k] >= 0.0) {
                    return None;
                }
            }
            *top = (-lower[sine]).min(upper[sine]).min(-lower[sine + 1]).min(upper[sine + 1]);
            if top.is_nan() || *top <= 0.0 {
                return None;
            }
        }
        let layout = GaitLayout { family: GaitFamily::PerRaySine, ..self.layout.clone() };
        let mut variable_names = Vec::new();
        per_ray_sine::push_names(n, &mut variable_names);
        let reach = 180.0 * n as f64;
        let mut lower = vec![0.0; n];
        lower.extend(vec![-reach; n - 1]);
        let mut upper = amplitude_upper.clone();
        upper.extend(vec![reach; n - 1]);
        let mut start: Vec<f64> = amplitude_upper.iter().map(|&top| 30.0_f64.min(top)).collect();
        start.extend((1..n).map(|i| 45.0 * i as f64));
        Some(self.at_harmonic(harmonic, layout, Variables { names: variable_names, lower, upper, start }))
    }

    /// The problem of a contained family at `harmonic` k: this one's fin, limits and objective,
    /// `variables` (with the frequency, scaled by k, appended when it is a variable), frequency
    /// k f and M/k samples per period when k divides M (the same instants), M otherwise.
    fn at_harmonic(&self, harmonic: usize, layout: GaitLayout, variables: Variables) -> Self {
        let Variables { names: mut variable_names, mut lower, mut upper, mut start } = variables;
        let k_f = harmonic as f64;
        if self.layout.frequency_is_parameter {
            let k = self.variable_count() - 1;
            variable_names.push(self.variable_names[k].clone());
            lower.push(k_f * self.lower[k]);
            upper.push(k_f * self.upper[k]);
            start.push(k_f * self.start[k]);
        }
        let m = self.samples_per_period;
        let family = layout.family.name();
        let at = if harmonic == 1 { String::new() } else { format!(" at {harmonic} × f") };
        Self {
            name: format!("{} ({family}{at})", self.name),
            layout,
            fixed_frequency_hz: k_f * self.fixed_frequency_hz,
            samples_per_period: if m.is_multiple_of(harmonic) { m / harmonic } else { m },
            variable_names,
            lower,
            upper,
            start,
            ..self.clone()
        }
    }

    /// The point of this (Fourier) problem that plays the per-ray sine `x` (A_1..A_N,
    /// φ_2..φ_N[, k f]) of [`OptimizationProblem::contained_per_ray_sine_at`] `harmonic` exactly
    /// (clamped into the bounds against rounding).
    ///
    /// Panics if this problem's family is not a Fourier series.
    pub fn lift_per_ray_sine_at(&self, harmonic: usize, x: &[f64]) -> Vec<f64> {
        let GaitFamily::Fourier(series) = self.layout.family else {
            panic!("lift_per_ray_sine_at: {} is not a Fourier problem", self.name)
        };
        let n = self.ray_count();
        let mut lifted = vec![0.0; self.variable_count()];
        for i in 0..n {
            let sine = fourier::first_coefficient(&series, i) + usize::from(series.offset) + 2 * (harmonic - 1);
            let lag = if i == 0 { 0.0 } else { x[n + i - 1].to_radians() };
            lifted[sine] = -x[i] * lag.sin();
            lifted[sine + 1] = x[i] * lag.cos();
        }
        if self.layout.frequency_is_parameter {
            let k = self.variable_count() - 1;
            lifted[k] = x[2 * n - 1] / harmonic as f64;
        }
        for (k, v) in lifted.iter_mut().enumerate() {
            *v = v.clamp(self.lower[k], self.upper[k]);
        }
        lifted
    }

    /// The traveling sine at `harmonic` (k ≥ 1) times the frequency as a problem of its own (the
    /// module's doc), whose every point lifts inside this problem's bounds
    /// ([`OptimizationProblem::lift_traveling_sine_at`]); None when the family holds no such sine
    /// ([`OptimizationProblem::contained_harmonics`]) or none with A > 0 inside the bounds.
    pub fn contained_traveling_sine_at(&self, harmonic: usize) -> Option<Self> {
        if harmonic == 0 || harmonic > self.contained_harmonics() {
            return None;
        }
        let h = harmonic - 1;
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
                    let sine = first + usize::from(series.offset) + 2 * h;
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
                let b = usize::from(series.offset) + 2 * h + 1;
                for k in 0..series.coefficient_count() {
                    if k == b {
                        amplitude = intersect(amplitude, bounds(k));
                    } else if !holds_zero(k) {
                        return None;
                    }
                }
                let (lo, hi) = bounds(wave_shape::phase_index(&series));
                phase = intersect(phase, (lo * harmonic as f64, hi * harmonic as f64));
            }
        }
        amplitude.0 = amplitude.0.max(0.0);
        if !(amplitude.1 > amplitude.0 && amplitude.1 > 0.0 && phase.1 >= phase.0) {
            return None;
        }
        let layout = GaitLayout { family: GaitFamily::TravelingSine, ..self.layout.clone() };
        let variables = Variables {
            names: vec!["amplitude_deg".to_string(), "phase_deg".to_string()],
            lower: vec![amplitude.0, phase.0],
            upper: vec![amplitude.1, phase.1],
            start: vec![30.0_f64.clamp(amplitude.0, amplitude.1), 45.0_f64.clamp(phase.0, phase.1)],
        };
        Some(self.at_harmonic(harmonic, layout, variables))
    }

    /// The point of this problem that plays the traveling sine `x` (A, φ0[, f]) of
    /// [`OptimizationProblem::contained_traveling_sine`] exactly (clamped into the bounds against
    /// rounding).
    pub fn lift_traveling_sine(&self, x: &[f64]) -> Vec<f64> {
        self.lift_traveling_sine_at(1, x)
    }

    /// The point of this problem that plays the traveling sine `x` (A, φ0[, k f]) of
    /// [`OptimizationProblem::contained_traveling_sine_at`] `harmonic` exactly (clamped into the
    /// bounds against rounding).
    pub fn lift_traveling_sine_at(&self, harmonic: usize, x: &[f64]) -> Vec<f64> {
        let shape_layout = GaitLayout { frequency_is_parameter: false, ..self.layout.clone() };
        let seed = SineSeed { amplitude_deg: x[0], phase_deg: x[1] };
        let mut lifted = sine_in_family(&shape_layout, seed);
        let k_f = harmonic.max(1) as f64;
        if harmonic > 1 {
            // The first harmonic's entries move to harmonic k's (the wave shape's phase to φ0/k).
            let h = harmonic - 1;
            match self.layout.family {
                GaitFamily::Fourier(series) => {
                    for i in 0..self.ray_count() {
                        let first = fourier::first_coefficient(&series, i) + usize::from(series.offset);
                        lifted.swap(first, first + 2 * h);
                        lifted.swap(first + 1, first + 2 * h + 1);
                    }
                }
                GaitFamily::WaveShape(series) => {
                    let first = usize::from(series.offset);
                    lifted.swap(first + 1, first + 2 * h + 1);
                    lifted[wave_shape::phase_index(&series)] = x[1] / k_f;
                }
                GaitFamily::TravelingSine | GaitFamily::PerRaySine => {}
            }
        }
        if self.layout.frequency_is_parameter {
            lifted.push(x[2] / k_f);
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

    /// The traveling sine at harmonic k (k f, M/k samples) lifted into a series plays the same
    /// motion: the lifted point's angles are the sine's, checked against the
    /// formula `A sin(2π k f t − iφ0)` directly, and the objective and worst row are the sine
    /// problem's.
    #[test]
    fn a_lifted_harmonic_sine_plays_the_same_motion() {
        for name in ["eight_ray_fourier", "sixteen_ray_wave_shape"] {
            let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            let big = Problem::from_path(path).unwrap().optimization.unwrap();
            assert!(big.contained_harmonics() >= 2, "{name}");
            assert!(big.contained_traveling_sine_at(big.contained_harmonics() + 1).is_none());
            for k in 2..=big.contained_harmonics() {
                let small = big.contained_traveling_sine_at(k).unwrap();
                assert_eq!(small.fixed_frequency_hz, k as f64 * big.fixed_frequency_hz);
                let x = [0.4 * small.upper[0], small.lower[1] + 0.3 * (small.upper[1] - small.lower[1])];
                let lifted = big.lift_traveling_sine_at(k, &x);
                for (j, v) in lifted.iter().enumerate() {
                    assert!(*v >= big.lower[j] && *v <= big.upper[j], "{name}: {} = {v}", big.variable_names[j]);
                }
                let gait = big.gait(&lifted);
                let f = big.fixed_frequency_hz;
                let n = big.ray_count();
                let (mut scratch, mut q, mut rates, mut accelerations) =
                    (gait.scratch(), vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                for t in [0.0, 0.0123, 0.2, 0.377] {
                    gait.motion_at(t, &mut scratch, &mut q, &mut rates, &mut accelerations);
                    for (i, qi) in q.iter().enumerate() {
                        let theta = 2.0 * std::f64::consts::PI * k as f64 * f * t;
                        let want = x[0].to_radians() * (theta - (i as f64 * x[1]).to_radians()).sin();
                        assert!((qi - want).abs() < 1e-12, "{name} k = {k}, ray {i}, t = {t}: {qi} vs {want}");
                    }
                }
                let (a, b) = (
                    small.evaluate(&x, &EvaluationRequest::values()),
                    big.evaluate(&lifted, &EvaluationRequest::values()),
                );
                assert!((a.objective - b.objective).abs() < 1e-9 * a.objective.abs().max(1.0), "{name} k = {k}");
                let worst = |c: &[f64]| c.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                assert!((worst(&a.constraints) - worst(&b.constraints)).abs() < 1e-9, "{name} k = {k}");
            }
        }
    }

    /// The per-ray sine at harmonic k lifted into a Fourier series plays `A_i sin(2π k f t − φ_i)`
    /// (checked against the formula), inside the bounds, with the sine problem's objective.
    #[test]
    fn a_lifted_per_ray_sine_plays_the_same_motion() {
        let path = format!("{}/../../problems/eight_ray_fourier.toml", env!("CARGO_MANIFEST_DIR"));
        let big = Problem::from_path(path).unwrap().optimization.unwrap();
        let n = big.ray_count();
        let path = format!("{}/../../problems/sixteen_ray_wave_shape.toml", env!("CARGO_MANIFEST_DIR"));
        let wave = Problem::from_path(path).unwrap().optimization.unwrap();
        assert!(wave.contained_per_ray_sine_at(1).is_none(), "a wave shape holds no per-ray sine");
        for k in 1..=big.contained_harmonics() {
            let small = big.contained_at(k).unwrap();
            assert_eq!(small.layout.family, crate::gait::GaitFamily::PerRaySine);
            assert_eq!(small.variable_count(), 2 * n - 1);
            let x: Vec<f64> = (0..n)
                .map(|i| small.upper[i] * (0.2 + 0.07 * i as f64))
                .chain((1..n).map(|i| 37.0 * i as f64 - 100.0))
                .collect();
            let lifted = big.lift_contained_at(k, &x);
            for (j, v) in lifted.iter().enumerate() {
                assert!(*v >= big.lower[j] && *v <= big.upper[j], "{} = {v}", big.variable_names[j]);
            }
            let gait = big.gait(&lifted);
            let (mut scratch, mut q, mut rates, mut accelerations) =
                (gait.scratch(), vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for t in [0.0, 0.031, 0.25] {
                gait.motion_at(t, &mut scratch, &mut q, &mut rates, &mut accelerations);
                for (i, qi) in q.iter().enumerate() {
                    let theta = 2.0 * std::f64::consts::PI * k as f64 * big.fixed_frequency_hz * t;
                    let lag = if i == 0 { 0.0 } else { x[n + i - 1].to_radians() };
                    let want = x[i].to_radians() * (theta - lag).sin();
                    assert!((qi - want).abs() < 1e-12, "k = {k}, ray {i}, t = {t}: {qi} vs {want}");
                }
            }
            let (a, b) =
                (small.evaluate(&x, &EvaluationRequest::values()), big.evaluate(&lifted, &EvaluationRequest::values()));
            assert!((a.objective - b.objective).abs() < 1e-9 * a.objective.abs().max(1.0), "k = {k}");
        }
    }
}
