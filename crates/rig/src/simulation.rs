//! Simulating a gait on a fin: the clamped inverse dynamics sampled over whole periods (played
//! by [`crate::motion::play_clamped`]), reduced to summary statistics, its CSV rows and the `simulate` summary.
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

use crate::gait_choice::{GaitOrigin, sine_parameters};
use crate::motion::{Player, Sample};
use finopt_model::Fin;
use finopt_problems::Problem;
use finopt_problems::constraints::{InstantPeaks, LocatedPeak, instant_peaks};
use finopt_problems::gait::{Gait, GaitDocument, ShapeSample, sample_phase_rad};
use serde::Serialize;

/// How a gait is sampled: `t_j = j/(M f)`, `j = 0..N·M−1` (N periods of M samples).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampling {
    /// Number of periods N ≥ 1.
    pub periods: usize,
    /// Samples per period M ≥ 1.
    pub samples_per_period: usize,
}

/// Most samples one simulation may take (periods × samples per period).
pub const MAX_SAMPLES: usize = 10_000_000;

impl Sampling {
    /// `periods` periods of `samples_per_period` samples, each ≥ 1, at most [`MAX_SAMPLES`] in
    /// all; the error names the setting.
    pub fn checked(periods: usize, samples_per_period: usize) -> Result<Self, String> {
        if periods < 1 {
            return Err(format!("periods: must be ≥ 1 (got {periods})"));
        }
        if samples_per_period < 1 {
            return Err(format!("samples_per_period: must be ≥ 1 (got {samples_per_period})"));
        }
        match periods.checked_mul(samples_per_period) {
            Some(total) if total <= MAX_SAMPLES => Ok(Self { periods, samples_per_period }),
            _ => Err(format!(
                "periods × samples_per_period: at most {MAX_SAMPLES} samples (got {periods} × {samples_per_period})"
            )),
        }
    }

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

/// Reusable buffers for simulating one fin: the gait's shape and the [`Player`]'s state and
/// output.
///
/// One workspace serves any number of samples and gaits (of any family) on fins of its ray
/// count, so the inner loop never allocates.
#[derive(Clone, Debug)]
pub struct Workspace {
    shape: ShapeSample,
    player: Player,
}

impl Workspace {
    /// Buffers for a fin of `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        // Values only: the parameter derivatives are never asked for here.
        Self { shape: ShapeSample::new(ray_count, 0), player: Player::new(ray_count) }
    }

    /// The ray count the buffers were made for.
    pub fn ray_count(&self) -> usize {
        self.player.ray_count()
    }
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
    visit: impl FnMut(Sample<'_>),
) {
    let never = std::sync::atomic::AtomicBool::new(false);
    simulate_clamped_until(fin, gait, sampling, workspace, &never, visit);
}

/// [`simulate_clamped`], stopping before the next sample once `stop` is set; returns whether
/// every sample was played.
pub fn simulate_clamped_until(
    fin: &Fin,
    gait: &Gait,
    sampling: Sampling,
    workspace: &mut Workspace,
    stop: &std::sync::atomic::AtomicBool,
    visit: impl FnMut(Sample<'_>),
) -> bool {
    let n = fin.ray_count();
    assert_eq!(gait.ray_count(), n, "the gait has {} rays, the fin {n}", gait.ray_count());
    assert_eq!(workspace.ray_count(), n, "workspace made for another ray count");
    let omega = std::f64::consts::TAU * gait.frequency_hz;
    let Workspace { shape, player } = workspace;
    let times = (0..sampling.sample_count()).map(|j| sampling.time_s(j, gait.frequency_hz));
    let motion = |j: usize, _t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| {
        gait.layout.shape(&gait.parameters, sampling.phase_rad(j), false, shape);
        for i in 0..n {
            q[i] = shape.value[i];
            qd[i] = omega * shape.slope[i];
            qdd[i] = omega * omega * shape.curvature[i];
        }
    };
    crate::motion::play_clamped_until(fin, player, times, motion, stop, visit)
}

/// The CSV header of a simulation of `n` rays: `t_s`, `q_i`, `q̇_i`, `Fx, Fy, Fz`, then the
/// total, hydrodynamic, membrane and rigid torque of every ray.
pub fn csv_header(n: usize) -> Vec<String> {
    let mut header = vec!["t_s".to_string()];
    header.extend((1..=n).map(|i| format!("q{i}_rad")));
    header.extend((1..=n).map(|i| format!("qd{i}_rad_s")));
    header.extend(["Fx_N", "Fy_N", "Fz_N"].map(String::from));
    for part in ["", "_hydro", "_membrane", "_rigid"] {
        header.extend((1..=n).map(|i| format!("tau{i}{part}_Nm")));
    }
    header
}

/// Replaces `row` by the CSV values of `sample`, in the order of [`csv_header`].
pub fn csv_row(sample: &Sample<'_>, row: &mut Vec<f64>) {
    let out = sample.output;
    row.clear();
    row.push(sample.time_s);
    row.extend_from_slice(sample.angles_rad);
    row.extend_from_slice(sample.rates_rad_s);
    row.extend_from_slice(&out.force_n);
    for part in [&out.torque_nm, &out.hydro_torque_nm, &out.membrane_torque_nm, &out.rigid_torque_nm] {
        row.extend_from_slice(part);
    }
}

/// The first non-finite value of a CSV `row` (of `header`'s columns, time first), as the error
/// every front reports: `the model gives a non-finite Fx_N (NaN) at t = 0.125 s`; None when every
/// value is finite. Nothing non-finite reaches a table or an array.
pub fn non_finite_value(header: &[String], row: &[f64]) -> Option<String> {
    let (k, v) = row.iter().enumerate().find(|(_, v)| !v.is_finite())?;
    let at = row.first().filter(|t| t.is_finite()).map_or(String::new(), |t| format!(" at t = {t} s"));
    Some(format!(
        "the model gives a non-finite {} ({v}){at} for this gait",
        header.get(k).map_or("value", String::as_str)
    ))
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

/// Most samples per period from which [`located_peaks`] locates the peaks.
pub const MAX_LOCATED_SAMPLES_PER_PERIOD: usize = 100_000;

/// The true peaks of `gait` on `fin` over a period, located at every instant (between the
/// samples too) by the continuous rows' machinery ([`instant_peaks`]) from the samples of
/// `sampling` (at most [`MAX_LOCATED_SAMPLES_PER_PERIOD`] per period), on this fin alone (no
/// uncertainty box: a simulation plays one model).
pub fn located_peaks(fin: &Fin, gait: &Gait, sampling: Sampling) -> InstantPeaks {
    instant_peaks(fin, gait, sampling.samples_per_period.clamp(1, MAX_LOCATED_SAMPLES_PER_PERIOD), None)
}

/// The JSON summary of a simulation (`simulate --summary`).
#[derive(Debug, Serialize)]
pub struct SimulationSummary<'a> {
    /// The problem's name.
    pub problem: &'a str,
    /// Rays of the fin.
    pub ray_count: usize,
    /// `file`, `flags`, `optimize.start` or `gait`.
    pub gait_source: &'static str,
    /// The gait family.
    pub family: &'static str,
    /// Traveling sine only: A, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude_deg: Option<f64>,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Traveling sine only: φ0, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_deg: Option<f64>,
    /// Periods N.
    pub periods: usize,
    /// Samples per period M.
    pub samples_per_period: usize,
    /// Samples N·M.
    pub sample_count: usize,
    /// Traveling sine only: Θ = A sqrt(2(1 − cos φ0)), the amplitude of every separation angle
    /// q_i − q_{i+1}, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub separation_amplitude_deg: Option<f64>,
    /// Mean thrust, N.
    #[serde(rename = "mean_thrust_N")]
    pub mean_thrust_n: f64,
    /// Mean Fx, N.
    #[serde(rename = "mean_Fx_N")]
    pub mean_fx_n: f64,
    /// Mean Fy, N.
    #[serde(rename = "mean_Fy_N")]
    pub mean_fy_n: f64,
    /// Mean Fz, N.
    #[serde(rename = "mean_Fz_N")]
    pub mean_fz_n: f64,
    /// Peak |Fx|, N.
    #[serde(rename = "peak_Fx_N")]
    pub peak_fx_n: f64,
    /// Peak |Fy|, N.
    #[serde(rename = "peak_Fy_N")]
    pub peak_fy_n: f64,
    /// Peak |Fz|, N.
    #[serde(rename = "peak_Fz_N")]
    pub peak_fz_n: f64,
    /// Peak |τ_i| per ray, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: &'a [f64],
    /// Peak |τΦ,i| per ray, N m.
    #[serde(rename = "peak_hydro_torque_Nm")]
    pub peak_hydro_torque_nm: &'a [f64],
    /// Peak |τΓ,i| per ray, N m.
    #[serde(rename = "peak_membrane_torque_Nm")]
    pub peak_membrane_torque_nm: &'a [f64],
    /// Peak |τL,i| per ray, N m.
    #[serde(rename = "peak_rigid_torque_Nm")]
    pub peak_rigid_torque_nm: &'a [f64],
    /// Peak |q_i| per ray, degrees.
    pub peak_angle_deg: Vec<f64>,
    /// Peak |q̇_i| per ray, rad/s.
    pub peak_rate_rad_s: &'a [f64],
    /// Peak |q_i − q_{i+1}| per unit, degrees.
    pub peak_separation_deg: Vec<f64>,
    /// The true peak |τ_i| per ray at every instant (located between the samples, Coulomb
    /// jumps' one-sided limits included), N m.
    #[serde(rename = "peak_torque_located_Nm")]
    pub peak_torque_located_nm: Vec<f64>,
    /// Its time within the period per ray, s.
    pub peak_torque_time_s: Vec<f64>,
    /// The true peak |q_i| per ray at every instant, degrees.
    pub peak_angle_located_deg: Vec<f64>,
    /// Its time within the period per ray, s.
    pub peak_angle_time_s: Vec<f64>,
    /// The true peak |q̇_i| per ray at every instant, rad/s.
    pub peak_rate_located_rad_s: Vec<f64>,
    /// Its time within the period per ray, s.
    pub peak_rate_time_s: Vec<f64>,
    /// The true peak |q_i − q_{i+1}| per unit at every instant, degrees.
    pub peak_separation_located_deg: Vec<f64>,
    /// Its time within the period per unit, s.
    pub peak_separation_time_s: Vec<f64>,
    /// Mean power, W.
    #[serde(rename = "mean_power_W")]
    pub mean_power_w: f64,
    /// Mean positive power, W.
    #[serde(rename = "mean_positive_power_W")]
    pub mean_positive_power_w: f64,
    /// The gait as a gait document.
    pub gait: GaitDocument,
}

/// The values of located peaks, each times `scale`, and their times.
fn split(peaks: &[LocatedPeak], scale: f64) -> (Vec<f64>, Vec<f64>) {
    peaks.iter().map(|p| (p.value * scale, p.time_s)).unzip()
}

impl<'a> SimulationSummary<'a> {
    /// The summary of `stats`, the simulation of `gait` (from `origin`) on `problem`'s fin,
    /// with its `located` peaks ([`located_peaks`]).
    pub fn new(
        problem: &'a Problem,
        gait: &Gait,
        origin: &GaitOrigin,
        sampling: Sampling,
        stats: &'a GaitStats,
        located: &InstantPeaks,
    ) -> Self {
        let deg = 180.0 / std::f64::consts::PI;
        let (peak_torque_located_nm, peak_torque_time_s) = split(&located.torque_nm, 1.0);
        let (peak_angle_located_deg, peak_angle_time_s) = split(&located.angle_rad, deg);
        let (peak_rate_located_rad_s, peak_rate_time_s) = split(&located.rate_rad_s, 1.0);
        let (peak_separation_located_deg, peak_separation_time_s) = split(&located.separation_rad, deg);
        let sine = sine_parameters(gait);
        let degrees = |values: &[f64]| values.iter().map(|v| v.to_degrees()).collect::<Vec<f64>>();
        Self {
            problem: &problem.name,
            ray_count: problem.ray_count(),
            gait_source: origin.key(),
            family: gait.layout.family.name(),
            amplitude_deg: sine.map(|(a, _)| a),
            frequency_hz: gait.frequency_hz,
            phase_deg: sine.map(|(_, p)| p),
            periods: sampling.periods,
            samples_per_period: sampling.samples_per_period,
            sample_count: stats.sample_count,
            separation_amplitude_deg: sine.map(|(a, p)| 2.0 * a.abs() * (0.5 * p.to_radians()).sin().abs()),
            mean_thrust_n: stats.mean_thrust_n(),
            mean_fx_n: stats.mean_force_n[0],
            mean_fy_n: stats.mean_force_n[1],
            mean_fz_n: stats.mean_force_n[2],
            peak_fx_n: stats.peak_force_n[0],
            peak_fy_n: stats.peak_force_n[1],
            peak_fz_n: stats.peak_force_n[2],
            peak_torque_nm: &stats.peak_torque_nm,
            peak_hydro_torque_nm: &stats.peak_hydro_torque_nm,
            peak_membrane_torque_nm: &stats.peak_membrane_torque_nm,
            peak_rigid_torque_nm: &stats.peak_rigid_torque_nm,
            peak_angle_deg: degrees(&stats.peak_angle_rad),
            peak_rate_rad_s: &stats.peak_rate_rad_s,
            peak_separation_deg: degrees(&stats.peak_separation_rad),
            peak_torque_located_nm,
            peak_torque_time_s,
            peak_angle_located_deg,
            peak_angle_time_s,
            peak_rate_located_rad_s,
            peak_rate_time_s,
            peak_separation_located_deg,
            peak_separation_time_s,
            mean_power_w: stats.mean_power_w,
            mean_positive_power_w: stats.mean_positive_power_w,
            gait: gait.to_document(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::{FinOutput, FinParams, FinState, TravelingWave};
    use finopt_problems::Problem;
    use finopt_problems::optimization::EvaluationRequest;

    #[test]
    fn non_finite_values_are_named_by_column_and_time() {
        let header: Vec<String> = ["t_s", "q1_rad", "Fx_N"].map(String::from).to_vec();
        assert_eq!(non_finite_value(&header, &[0.5, 0.1, 2.0]), None);
        assert_eq!(
            non_finite_value(&header, &[0.125, 0.1, f64::NAN]).unwrap(),
            "the model gives a non-finite Fx_N (NaN) at t = 0.125 s for this gait"
        );
        assert!(
            non_finite_value(&header, &[f64::INFINITY, 0.1, 1.0])
                .unwrap()
                .starts_with("the model gives a non-finite t_s (inf) for")
        );
    }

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
            fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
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
    fn csv_header_for_two_rays() {
        assert_eq!(
            csv_header(2).join(","),
            "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,Fx_N,Fy_N,Fz_N,tau1_Nm,tau2_Nm,tau1_hydro_Nm,tau2_hydro_Nm,\
             tau1_membrane_Nm,tau2_membrane_Nm,tau1_rigid_Nm,tau2_rigid_Nm"
        );
    }

    /// A brute-force peak of |f| on [0, T): a dense scan, then dense scans ever closer around the
    /// best point (independent of the located peaks' Brent search).
    fn dense_peak(mut f: impl FnMut(f64) -> f64, period: f64) -> (f64, f64) {
        let points = 200_000;
        let (mut best_t, mut best) = (0.0, f64::NEG_INFINITY);
        for k in 0..points {
            let t = period * k as f64 / points as f64;
            let v = f(t).abs();
            if v > best {
                (best_t, best) = (t, v);
            }
        }
        let mut width = period / points as f64;
        for _ in 0..12 {
            let centre = best_t;
            for k in -100..=100 {
                let t = centre + width * f64::from(k) / 100.0;
                let v = f(t).abs();
                if v > best {
                    (best_t, best) = (t, v);
                }
            }
            width /= 50.0;
        }
        (best_t, best)
    }

    #[test]
    fn located_peaks_bound_the_samples_and_match_a_dense_scan() {
        // The paper's model (no added mass), whose sampled optimum is known.
        let problem =
            Problem::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml"))
                .unwrap()
                .without_added_mass();
        let fin = problem.true_sign_fin().unwrap();
        // Just below the sampled optimum (A = 44.8629°, φ0 = 33.4613°) of the problem's 64 samples.
        let gait = Gait::traveling_sine(2, 44.862, 33.4613, 2.0).unwrap();
        let sampling = Sampling { periods: 1, samples_per_period: 64 };
        let stats = gait_stats(&fin, &gait, sampling, &mut Workspace::new(2));
        let located = located_peaks(&fin, &gait, sampling);
        let summary = SimulationSummary::new(&problem, &gait, &GaitOrigin::Flags, sampling, &stats, &located);
        let period = 1.0 / gait.frequency_hz;
        let mut scratch = gait.scratch();
        let (mut q, mut qd, mut qdd) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        let mut out = FinOutput::new(2);
        for i in 0..2 {
            assert!(summary.peak_torque_located_nm[i] >= stats.peak_torque_nm[i], "ray {i}");
            assert!(summary.peak_angle_located_deg[i] >= summary.peak_angle_deg[i], "ray {i}");
            assert!(summary.peak_rate_located_rad_s[i] >= stats.peak_rate_rad_s[i], "ray {i}");
            let (t, peak) = dense_peak(
                |t| {
                    gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
                    fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
                    out.torque_nm[i]
                },
                period,
            );
            approx::assert_relative_eq!(summary.peak_torque_located_nm[i], peak, max_relative = 1e-9);
            // A sine's torque is odd over half a period: its + and − peaks are equal, T/2 apart.
            let apart = (summary.peak_torque_time_s[i] - t).rem_euclid(period / 2.0);
            assert!(apart.min(period / 2.0 - apart) < 1e-4, "ray {i}: {t} {}", summary.peak_torque_time_s[i]);
            let (_, peak) = dense_peak(
                |t| {
                    gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
                    qd[i]
                },
                period,
            );
            approx::assert_relative_eq!(summary.peak_rate_located_rad_s[i], peak, max_relative = 1e-9);
        }
        // Between the 64 samples the torque of the sampled optimum exceeds its 0.5 N m limit.
        let sampled = max_of(&stats.peak_torque_nm);
        let true_peak = max_of(&summary.peak_torque_located_nm);
        assert!(sampled <= 0.5 && true_peak > 0.5 * (1.0 + 1e-4), "{sampled} {true_peak}");
        assert!(summary.peak_separation_located_deg[0] >= summary.peak_separation_deg[0]);
    }

    #[test]
    fn nan_peaks_are_not_hidden() {
        assert!(max_abs(1.0, f64::NAN).is_nan());
        assert!(max_abs(f64::NAN, 2.0).is_nan());
        assert_eq!(max_of(&[1.0, -3.0, 2.0]), 3.0);
    }
}
