//! Generic computations on a fin and a gait: sampling the clamped inverse dynamics over whole
//! periods and reducing it to summary statistics.
//!
//! These are not CLI concerns; they live here until finopt-problems (or finopt-solvers) grows
//! an equivalent API, at which point the CLI should call that instead.

use finopt_model::{Fin, FinOutput, FinState, TravelingWave};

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

    /// Time of sample `j` for a wave of frequency `frequency_hz`, s.
    pub fn time_s(&self, j: usize, frequency_hz: f64) -> f64 {
        j as f64 / (self.samples_per_period as f64 * frequency_hz)
    }
}

/// Reusable buffers for evaluating one fin: the state slices and the model's output.
///
/// One workspace serves any number of samples and gaits, so the inner loop never allocates.
#[derive(Clone, Debug)]
pub struct Workspace {
    angles_rad: Vec<f64>,
    rates_rad_s: Vec<f64>,
    accelerations_rad_s2: Vec<f64>,
    output: FinOutput,
}

impl Workspace {
    /// Buffers for a fin of `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        Self {
            angles_rad: vec![0.0; ray_count],
            rates_rad_s: vec![0.0; ray_count],
            accelerations_rad_s2: vec![0.0; ray_count],
            output: FinOutput::new(ray_count),
        }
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
    /// Forces and torque parts.
    pub output: &'a FinOutput,
}

/// Runs the inverse dynamics with the surge joint clamped (q̇0 = 0) at every sample of
/// `sampling` and hands each sample to `visit`, in time order.
///
/// Panics if `workspace` was made for another ray count.
pub fn simulate_clamped(
    fin: &Fin,
    wave: &TravelingWave,
    sampling: Sampling,
    workspace: &mut Workspace,
    mut visit: impl FnMut(Sample<'_>),
) {
    let n = fin.ray_count();
    assert_eq!(workspace.angles_rad.len(), n, "workspace made for another ray count");
    let Workspace { angles_rad, rates_rad_s, accelerations_rad_s2, output } = workspace;
    for j in 0..sampling.sample_count() {
        let t = sampling.time_s(j, wave.frequency_hz);
        for i in 0..n {
            let motion = wave.ray_motion(i, t);
            angles_rad[i] = motion.angle_rad;
            rates_rad_s[i] = motion.rate_rad_s;
            accelerations_rad_s2[i] = motion.acceleration_rad_s2;
        }
        let state = FinState { surge_velocity_m_s: 0.0, angles_rad, rates_rad_s, accelerations_rad_s2 };
        fin.inverse_dynamics(&state, output);
        visit(Sample { index: j, time_s: t, angles_rad, rates_rad_s, output });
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
    /// Mean actuator power `Σ_i τ_i q̇_i`, W.
    pub mean_power_w: f64,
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
    stats: GaitStats,
}

impl StatsAccumulator {
    /// An empty accumulator for `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        Self {
            count: 0,
            force_sum: [0.0; 3],
            power_sum: 0.0,
            stats: GaitStats {
                sample_count: 0,
                mean_force_n: [0.0; 3],
                peak_force_n: [0.0; 3],
                peak_torque_nm: vec![0.0; ray_count],
                peak_hydro_torque_nm: vec![0.0; ray_count],
                peak_membrane_torque_nm: vec![0.0; ray_count],
                peak_rigid_torque_nm: vec![0.0; ray_count],
                mean_power_w: 0.0,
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
        for (torque, rate) in out.torque_nm.iter().zip(sample.rates_rad_s) {
            power += torque * rate;
        }
        self.power_sum += power;
        let s = &mut self.stats;
        update_peaks(&mut s.peak_torque_nm, &out.torque_nm);
        update_peaks(&mut s.peak_hydro_torque_nm, &out.hydro_torque_nm);
        update_peaks(&mut s.peak_membrane_torque_nm, &out.membrane_torque_nm);
        update_peaks(&mut s.peak_rigid_torque_nm, &out.rigid_torque_nm);
    }

    /// The statistics of every sample pushed so far (all zero when none was).
    pub fn finish(mut self) -> GaitStats {
        let n = self.count.max(1) as f64;
        self.stats.sample_count = self.count;
        self.stats.mean_force_n = self.force_sum.map(|sum| sum / n);
        self.stats.mean_power_w = self.power_sum / n;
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

/// Statistics of one gait over `sampling` (used by `sweep` with one period; `simulate` computes
/// the same numbers through [`StatsAccumulator`] while it writes its time series).
pub fn gait_stats(fin: &Fin, wave: &TravelingWave, sampling: Sampling, workspace: &mut Workspace) -> GaitStats {
    let mut accumulator = StatsAccumulator::new(fin.ray_count());
    simulate_clamped(fin, wave, sampling, workspace, |sample| accumulator.push(&sample));
    accumulator.finish()
}

/// Largest entry of a slice of non-negative peaks (NaN propagates), 0 for an empty slice.
pub fn max_of(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |peak, &v| max_abs(peak, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::FinParams;

    #[test]
    fn stats_match_a_direct_computation() {
        let fin = Fin::new(FinParams::paper(3)).unwrap();
        let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
        let sampling = Sampling { periods: 2, samples_per_period: 16 };
        let mut workspace = Workspace::new(3);
        let stats = gait_stats(&fin, &wave, sampling, &mut workspace);
        assert_eq!(stats.sample_count, 32);

        let mut out = FinOutput::new(3);
        let (mut fz_sum, mut peak_fx, mut peak_t2, mut power) = (0.0, 0.0f64, 0.0f64, 0.0);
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
            power += out.torque_nm.iter().zip(&qd).map(|(a, b)| a * b).sum::<f64>();
        }
        approx::assert_relative_eq!(stats.mean_thrust_n(), fz_sum / 32.0, max_relative = 1e-14);
        approx::assert_relative_eq!(stats.peak_force_n[0], peak_fx, max_relative = 1e-14);
        approx::assert_relative_eq!(stats.peak_torque_nm[1], peak_t2, max_relative = 1e-14);
        approx::assert_relative_eq!(stats.mean_power_w, power / 32.0, max_relative = 1e-12);
        assert!(stats.mean_thrust_n() > 0.0);
    }

    #[test]
    fn nan_peaks_are_not_hidden() {
        assert!(max_abs(1.0, f64::NAN).is_nan());
        assert!(max_abs(f64::NAN, 2.0).is_nan());
        assert_eq!(max_of(&[1.0, -3.0, 2.0]), 3.0);
    }
}
