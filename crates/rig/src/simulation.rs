//! Simulating a gait on a fin: the clamped inverse dynamics sampled over whole periods, reduced
//! to summary statistics, and the gait a problem file implies.
//!
//! Any gait family ([`Gait`]) can be simulated. Sample j of N periods of M samples is taken at
//! the time `t_j = j/(M f)` and the phase `θ_j = 2π (j mod M)/M` — the same phases as
//! [`OptimizationProblem::evaluate`](finopt_problems::optimization::OptimizationProblem::evaluate), so a
//! one-period simulation at M samples and an evaluation at M samples see the same states.
//!
//! ```
//! use finopt_problems::gait::Gait;
//! use finopt_rig::simulation::{Sampling, Workspace, gait_stats};
//! use finopt_model::{Fin, FinParams};
//!
//! let fin = Fin::new(FinParams::paper(2)).unwrap();
//! let gait = Gait::traveling_sine(2, 30.0, 60.0, 2.0).unwrap();
//! let sampling = Sampling { periods: 1, samples_per_period: 64 };
//! let stats = gait_stats(&fin, &gait, sampling, &mut Workspace::new(2));
//! assert!(stats.mean_thrust_n() > 0.0);
//! ```

use finopt_model::{Fin, FinOutput, FinState};
use finopt_problems::gait::{Gait, ShapeSample, sample_phase_rad};

/// How a gait is sampled: `t_j = j/(M f)`, `j = 0..N·M−1` (N periods of M samples).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampling {
    /// Number of periods N ≥ 1.
    pub periods: usize,
    /// Samples per period M ≥ 1.
    pub samples_per_period: usize,
}

impl Sampling {
    /// Total number of samples N·M.
    pub fn sample_count(&self) -> usize {
        self.periods * self.samples_per_period
    }

    /// Time of sample `j` for a gait of frequency `frequency_hz`, s.
    pub fn time_s(&self, j: usize, frequency_hz: f64) -> f64 {
        j as f64 / (self.samples_per_period as f64 * frequency_hz)
    }

    /// Phase of sample `j`, `θ_j = 2π (j mod M)/M`, rad (every period repeats exactly).
    pub fn phase_rad(&self, j: usize) -> f64 {
        sample_phase_rad(j % self.samples_per_period, self.samples_per_period)
    }
}

/// Reusable buffers for simulating one fin: the gait's shape, the state slices and the model's
/// output.
///
/// One workspace serves any number of samples and gaits (of any family) on fins of its ray
/// count, so the inner loop never allocates.
#[derive(Clone, Debug)]
pub struct Workspace {
    shape: ShapeSample,
    angles_rad: Vec<f64>,
    rates_rad_s: Vec<f64>,
    accelerations_rad_s2: Vec<f64>,
    output: FinOutput,
}

impl Workspace {
    /// Buffers for a fin of `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        Self {
            // Values only: the parameter derivatives are never asked for here.
            shape: ShapeSample::new(ray_count, 0),
            angles_rad: vec![0.0; ray_count],
            rates_rad_s: vec![0.0; ray_count],
            accelerations_rad_s2: vec![0.0; ray_count],
            output: FinOutput::new(ray_count),
        }
    }

    /// The ray count the buffers were made for.
    pub fn ray_count(&self) -> usize {
        self.angles_rad.len()
    }
}

/// One evaluated sample, borrowed from the [`Workspace`].
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Sample index j.
    pub index: usize,
    /// Time t_j, s.
    pub time_s: f64,
    /// Ray angles q_i, rad.
    pub angles_rad: &'a [f64],
    /// Ray rates q̇_i, rad/s.
    pub rates_rad_s: &'a [f64],
    /// Ray accelerations q̈_i, rad/s².
    pub accelerations_rad_s2: &'a [f64],
    /// Forces and torque parts.
    pub output: &'a FinOutput,
}

/// Runs the inverse dynamics with the surge joint clamped (q̇0 = 0) at every sample of
/// `sampling` and hands each sample to `visit`, in time order.
///
/// Panics if the gait, the fin and the workspace do not share one ray count (check
/// [`Gait::ray_count`] against [`Fin::ray_count`] first).
pub fn simulate_clamped(
    fin: &Fin,
    gait: &Gait,
    sampling: Sampling,
    workspace: &mut Workspace,
    mut visit: impl FnMut(Sample<'_>),
) {
    let n = fin.ray_count();
    assert_eq!(gait.ray_count(), n, "the gait has {} rays, the fin {n}", gait.ray_count());
    assert_eq!(workspace.ray_count(), n, "workspace made for another ray count");
    let omega = std::f64::consts::TAU * gait.frequency_hz;
    let Workspace { shape, angles_rad, rates_rad_s, accelerations_rad_s2, output } = workspace;
    for j in 0..sampling.sample_count() {
        let t = sampling.time_s(j, gait.frequency_hz);
        gait.layout.shape(&gait.parameters, sampling.phase_rad(j), false, shape);
        for i in 0..n {
            angles_rad[i] = shape.value[i];
            rates_rad_s[i] = omega * shape.slope[i];
            accelerations_rad_s2[i] = omega * omega * shape.curvature[i];
        }
        let state = FinState { surge_velocity_m_s: 0.0, angles_rad, rates_rad_s, accelerations_rad_s2 };
        fin.inverse_dynamics(&state, output);
        visit(Sample { index: j, time_s: t, angles_rad, rates_rad_s, accelerations_rad_s2, output });
    }
}

/// Means and peaks of the clamped inverse dynamics over a set of samples.
///
/// Peaks are maxima of absolute values. Means are plain sample means, which for samples
/// spread evenly over whole periods is the rectangle (= trapezoidal, periodic) rule.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitStats {
    /// Number of samples reduced.
    pub sample_count: usize,
    /// Mean `[Fx, Fy, Fz]`, N; the mean thrust is `mean_force_n[2]`.
    pub mean_force_n: [f64; 3],
    /// Peak `[|Fx|, |Fy|, |Fz|]`, N.
    pub peak_force_n: [f64; 3],
    /// Peak |τ_i| per ray, N m.
    pub peak_torque_nm: Vec<f64>,
    /// Peak |τΦ,i| per ray, N m.
    pub peak_hydro_torque_nm: Vec<f64>,
    /// Peak |τΓ,i| per ray, N m.
    pub peak_membrane_torque_nm: Vec<f64>,
    /// Peak |τL,i| per ray, N m.
    pub peak_rigid_torque_nm: Vec<f64>,
    /// Peak |q_i| per ray, rad.
    pub peak_angle_rad: Vec<f64>,
    /// Peak |q̇_i| per ray, rad/s.
    pub peak_rate_rad_s: Vec<f64>,
    /// Peak |q_i − q_{i+1}| per membrane unit (N − 1 entries), rad.
    pub peak_separation_rad: Vec<f64>,
    /// Mean actuator power `Σ_i τ_i q̇_i`, W.
    pub mean_power_w: f64,
    /// Mean positive actuator power `Σ_i max(τ_i q̇_i, 0)` (servos recover no energy), W.
    pub mean_positive_power_w: f64,
}

impl GaitStats {
    /// Mean thrust (mean Fz), N.
    pub fn mean_thrust_n(&self) -> f64 {
        self.mean_force_n[2]
    }
}

/// Accumulates [`GaitStats`] sample by sample.
#[derive(Clone, Debug)]
pub struct StatsAccumulator {
    count: usize,
    force_sum: [f64; 3],
    power_sum: f64,
    positive_power_sum: f64,
    stats: GaitStats,
}

impl StatsAccumulator {
    /// An empty accumulator for `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        let zeros = vec![0.0; ray_count];
        Self {
            count: 0,
            force_sum: [0.0; 3],
            power_sum: 0.0,
            positive_power_sum: 0.0,
            stats: GaitStats {
                sample_count: 0,
                mean_force_n: [0.0; 3],
                peak_force_n: [0.0; 3],
                peak_torque_nm: zeros.clone(),
                peak_hydro_torque_nm: zeros.clone(),
                peak_membrane_torque_nm: zeros.clone(),
                peak_rigid_torque_nm: zeros.clone(),
                peak_angle_rad: zeros.clone(),
                peak_rate_rad_s: zeros,
                peak_separation_rad: vec![0.0; ray_count.saturating_sub(1)],
                mean_power_w: 0.0,
                mean_positive_power_w: 0.0,
            },
        }
    }

    /// Adds one sample.
    pub fn push(&mut self, sample: &Sample<'_>) {
        let out = sample.output;
        self.count += 1;
        for c in 0..3 {
            self.force_sum[c] += out.force_n[c];
            self.stats.peak_force_n[c] = max_abs(self.stats.peak_force_n[c], out.force_n[c]);
        }
        let mut power = 0.0;
        let mut positive_power = 0.0;
        for (torque, rate) in out.torque_nm.iter().zip(sample.rates_rad_s) {
            let p = torque * rate;
            power += p;
            if p > 0.0 {
                positive_power += p;
            }
        }
        self.power_sum += power;
        self.positive_power_sum += positive_power;
        let s = &mut self.stats;
        update_peaks(&mut s.peak_torque_nm, &out.torque_nm);
        update_peaks(&mut s.peak_hydro_torque_nm, &out.hydro_torque_nm);
        update_peaks(&mut s.peak_membrane_torque_nm, &out.membrane_torque_nm);
        update_peaks(&mut s.peak_rigid_torque_nm, &out.rigid_torque_nm);
        update_peaks(&mut s.peak_angle_rad, sample.angles_rad);
        update_peaks(&mut s.peak_rate_rad_s, sample.rates_rad_s);
        for (peak, pair) in s.peak_separation_rad.iter_mut().zip(sample.angles_rad.windows(2)) {
            *peak = max_abs(*peak, pair[0] - pair[1]);
        }
    }

    /// The statistics of every sample pushed so far (all zero when none was).
    pub fn finish(mut self) -> GaitStats {
        let n = self.count.max(1) as f64;
        self.stats.sample_count = self.count;
        self.stats.mean_force_n = self.force_sum.map(|sum| sum / n);
        self.stats.mean_power_w = self.power_sum / n;
        self.stats.mean_positive_power_w = self.positive_power_sum / n;
        self.stats
    }
}

/// Keeps the larger of `peak` and `|value|`; a NaN value makes the peak NaN (never hidden).
fn max_abs(peak: f64, value: f64) -> f64 {
    let value = value.abs();
    if value > peak || value.is_nan() { value } else { peak }
}

fn update_peaks(peaks: &mut [f64], values: &[f64]) {
    for (peak, value) in peaks.iter_mut().zip(values) {
        *peak = max_abs(*peak, *value);
    }
}

/// Statistics of one gait over `sampling` (what a sweep computes per gait; a simulation that
/// also writes its time series gets the same numbers through [`StatsAccumulator`]).
pub fn gait_stats(fin: &Fin, gait: &Gait, sampling: Sampling, workspace: &mut Workspace) -> GaitStats {
    let mut accumulator = StatsAccumulator::new(fin.ray_count());
    simulate_clamped(fin, gait, sampling, workspace, |sample| accumulator.push(&sample));
    accumulator.finish()
}

/// Largest entry of a slice of non-negative peaks (NaN propagates), 0 for an empty slice.
pub fn max_of(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |peak, &v| max_abs(peak, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::{FinParams, TravelingWave};
    use finopt_problems::Problem;
    use finopt_problems::optimization::EvaluationRequest;

    #[test]
    fn stats_match_a_direct_computation() {
        let fin = Fin::new(FinParams::paper(3)).unwrap();
        let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
        let gait = Gait::from_traveling_wave(3, &wave);
        assert_eq!(gait.parameters, vec![30.0, 60.0]);
        let sampling = Sampling { periods: 2, samples_per_period: 16 };
        let mut workspace = Workspace::new(3);
        let stats = gait_stats(&fin, &gait, sampling, &mut workspace);
        assert_eq!(stats.sample_count, 32);

        let mut out = FinOutput::new(3);
        let (mut fz_sum, mut peak_fx, mut peak_t2, mut power, mut positive) = (0.0, 0.0f64, 0.0f64, 0.0, 0.0);
        let (mut peak_q3, mut peak_sep) = (0.0f64, 0.0f64);
        for j in 0..32 {
            let t = j as f64 / (16.0 * 2.0);
            let motion: Vec<_> = (0..3).map(|i| wave.ray_motion(i, t)).collect();
            let q: Vec<f64> = motion.iter().map(|m| m.angle_rad).collect();
            let qd: Vec<f64> = motion.iter().map(|m| m.rate_rad_s).collect();
            let qdd: Vec<f64> = motion.iter().map(|m| m.acceleration_rad_s2).collect();
            let state =
                FinState { surge_velocity_m_s: 0.0, angles_rad: &q, rates_rad_s: &qd, accelerations_rad_s2: &qdd };
            fin.inverse_dynamics(&state, &mut out);
            fz_sum += out.force_n[2];
            peak_fx = peak_fx.max(out.force_n[0].abs());
            peak_t2 = peak_t2.max(out.torque_nm[1].abs());
            let p: Vec<f64> = out.torque_nm.iter().zip(&qd).map(|(a, b)| a * b).collect();
            power += p.iter().sum::<f64>();
            positive += p.iter().map(|v| v.max(0.0)).sum::<f64>();
            peak_q3 = peak_q3.max(q[2].abs());
            peak_sep = peak_sep.max((q[1] - q[2]).abs());
        }
        approx::assert_relative_eq!(stats.mean_thrust_n(), fz_sum / 32.0, max_relative = 1e-12);
        approx::assert_relative_eq!(stats.peak_force_n[0], peak_fx, max_relative = 1e-12);
        approx::assert_relative_eq!(stats.peak_torque_nm[1], peak_t2, max_relative = 1e-12);
        approx::assert_relative_eq!(stats.mean_power_w, power / 32.0, max_relative = 1e-10);
        approx::assert_relative_eq!(stats.mean_positive_power_w, positive / 32.0, max_relative = 1e-10);
        approx::assert_relative_eq!(stats.peak_angle_rad[2], peak_q3, max_relative = 1e-12);
        approx::assert_relative_eq!(stats.peak_separation_rad[1], peak_sep, max_relative = 1e-12);
        assert_eq!(stats.peak_separation_rad.len(), 2);
        assert!(stats.mean_thrust_n() > 0.0);
    }

    #[test]
    fn one_period_matches_the_optimization_evaluation_of_any_family() {
        let problem =
            Problem::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/eight_ray_fourier.toml")).unwrap();
        let optimization = problem.optimization.as_ref().unwrap();
        // Off the traveling-sine start so that the gait is truly non-sinusoidal.
        let x: Vec<f64> = optimization.start.iter().enumerate().map(|(k, s)| s + ((k * 5 % 7) as f64 - 3.0)).collect();
        let gait = optimization.gait(&x);
        let evaluation = optimization.evaluate(&x, &EvaluationRequest::values());
        let sampling = Sampling { periods: 1, samples_per_period: optimization.samples_per_period };
        let stats = gait_stats(&optimization.fin, &gait, sampling, &mut Workspace::new(8));
        approx::assert_relative_eq!(stats.mean_thrust_n(), evaluation.mean_thrust_n, max_relative = 1e-12);
        approx::assert_relative_eq!(stats.mean_power_w, evaluation.mean_power_w, max_relative = 1e-12);
        approx::assert_relative_eq!(
            stats.mean_positive_power_w,
            evaluation.mean_positive_power_w,
            max_relative = 1e-12
        );
        for (a, b) in stats.peak_torque_nm.iter().zip(&evaluation.peak_torque_nm) {
            approx::assert_relative_eq!(a, b, max_relative = 1e-12);
        }
    }

    #[test]
    fn nan_peaks_are_not_hidden() {
        assert!(max_abs(1.0, f64::NAN).is_nan());
        assert!(max_abs(f64::NAN, 2.0).is_nan());
        assert_eq!(max_of(&[1.0, -3.0, 2.0]), 3.0);
    }
}
