//! Sweeps (paper figs. 4-6): the mean thrust and the peak forces and torques of every traveling
//! sine of a grid amplitude × frequency × membrane spacing × phase, each over one period at M
//! samples ([`gait_stats`]), in parallel.
//!
//! When the problem has `[limits]`, each gait is also judged against them at every instant, as
//! the optimizer judges it: the peaks of τ_i (true Coulomb sign), q̇_i, q_i and q_i − q_{i+1}
//! located between the samples ([`instant_peaks`]), each scaled `c = |peak|/limit − 1`, and the
//! period limits `c = 1 − F̄z/F_min`, `c = P̄⁺/P_max − 1`; the row's worst margin is the
//! largest c, and the gait is feasible when it is within the optimizer's tolerance
//! ([`within_tolerance`]).

use crate::gait_choice::TravelingSine;
use crate::simulation::{Sampling, Workspace, gait_stats, max_of};
use finopt_model::Fin;
use finopt_problems::constraints::{InstantPeaks, instant_peaks, within_tolerance};
use finopt_problems::gait::Gait;
use finopt_problems::optimization::Limits;
use finopt_problems::{Problem, ProblemError};
use rayon::prelude::*;

/// Most gaits one sweep may hold (a million two-ray gaits take a few minutes on two cores).
pub const MAX_GAITS: usize = 1_000_000;

/// What to sweep; an axis left `None` takes the problem's value.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSettings {
    /// Amplitudes A, degrees [default: the problem's gait.amplitude_deg].
    pub amplitudes_deg: Option<Vec<f64>>,
    /// Frequencies f, Hz, each > 0 [default: the problem's gait.frequency_hz].
    pub frequencies_hz: Option<Vec<f64>>,
    /// Membrane spacings D, m, each > 0, applied to every membrane [default: the membranes as
    /// they are, shown as the first membrane's spacing].
    pub spacings_m: Option<Vec<f64>>,
    /// Phase shifts φ0, degrees.
    pub phases_deg: Vec<f64>,
    /// Samples per period M ≥ 1.
    pub samples_per_period: usize,
}

/// Why a sweep cannot run. Keys are the settings' names.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// An axis has no values and no default.
    #[error("the problem has no [gait] section, so {key} is required")]
    NoDefault {
        /// `amplitude_deg` or `frequency_hz`.
        key: &'static str,
    },
    /// An axis value is out of range.
    #[error("{key}: {reason}")]
    Invalid {
        /// The axis.
        key: &'static str,
        /// Why.
        reason: String,
    },
    /// The grid is too large.
    #[error(
        "the sweep has {} × {} × {} × {} gaits (amplitudes × frequencies × spacings × phases); at most {MAX_GAITS}",
        counts[0],
        counts[1],
        counts[2],
        counts[3]
    )]
    TooLarge {
        /// Amplitudes, frequencies, spacings and phases.
        counts: [usize; 4],
    },
    /// The fin of one spacing is invalid.
    #[error("spacing_m {spacing_m}: {source}")]
    Spacing {
        /// The spacing, m.
        spacing_m: f64,
        /// The problem's reason.
        source: ProblemError,
    },
    /// The problem's fin is invalid.
    #[error(transparent)]
    Problem(#[from] ProblemError),
}

/// The axes of a sweep, outermost first (rows nest amplitude, frequency, spacing, phase).
#[derive(Clone, Debug, PartialEq)]
pub struct SweepGrid {
    /// Amplitudes A, degrees.
    pub amplitudes_deg: Vec<f64>,
    /// Frequencies f, Hz.
    pub frequencies_hz: Vec<f64>,
    /// The spacing shown for each fin, m.
    pub spacings_m: Vec<f64>,
    /// Phase shifts φ0, degrees.
    pub phases_deg: Vec<f64>,
}

impl SweepGrid {
    /// Number of curves (amplitude × frequency × spacing combinations).
    pub fn curve_count(&self) -> usize {
        self.amplitudes_deg.len() * self.frequencies_hz.len() * self.spacings_m.len()
    }

    /// Number of gaits (rows).
    pub fn len(&self) -> usize {
        self.curve_count() * self.phases_deg.len()
    }

    /// Whether the grid has no gait.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(amplitude, frequency, spacing, phase)` indices of row `row`.
    pub fn indices(&self, row: usize) -> (usize, usize, usize, usize) {
        let p = row % self.phases_deg.len();
        let rest = row / self.phases_deg.len();
        let s = rest % self.spacings_m.len();
        let rest = rest / self.spacings_m.len();
        let f = rest % self.frequencies_hz.len();
        (rest / self.frequencies_hz.len(), f, s, p)
    }
}

/// One gait of a sweep and its statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepRow {
    /// Amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift φ0, degrees.
    pub phase_deg: f64,
    /// Membrane spacing D, m.
    pub spacing_m: f64,
    /// Mean thrust, N.
    pub mean_thrust_n: f64,
    /// Peak `[|Fx|, |Fy|, |Fz|]`, N.
    pub peak_force_n: [f64; 3],
    /// Peak |τΦ| over the rays, N m.
    pub peak_hydro_torque_nm: f64,
    /// Peak |τΓ| over the rays, N m.
    pub peak_membrane_torque_nm: f64,
    /// Peak |τ| over the rays, N m.
    pub peak_torque_nm: f64,
    /// The largest scaled limit value c over every limit, at every instant (≤ 0 satisfied;
    /// None when the problem has no `[limits]`).
    pub worst_margin: Option<f64>,
}

impl SweepRow {
    /// The CSV header, in the order of [`SweepRow::values`].
    pub const CSV_HEADER: [&'static str; 11] = [
        "amplitude_deg",
        "frequency_hz",
        "phase_deg",
        "spacing_m",
        "mean_thrust_N",
        "peak_Fx_N",
        "peak_Fy_N",
        "peak_Fz_N",
        "peak_torque_hydro_Nm",
        "peak_torque_membrane_Nm",
        "peak_torque_Nm",
    ];

    /// The row's values in CSV column order.
    pub fn values(&self) -> [f64; 11] {
        let [fx, fy, fz] = self.peak_force_n;
        [
            self.amplitude_deg,
            self.frequency_hz,
            self.phase_deg,
            self.spacing_m,
            self.mean_thrust_n,
            fx,
            fy,
            fz,
            self.peak_hydro_torque_nm,
            self.peak_membrane_torque_nm,
            self.peak_torque_nm,
        ]
    }

    /// Whether the gait keeps every limit at every instant (None without `[limits]`; a NaN
    /// margin is infeasible).
    pub fn feasible(&self) -> Option<bool> {
        self.worst_margin.map(within_tolerance)
    }
}

/// A validated sweep with one fin per spacing, ready to run.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    /// The axes.
    pub grid: SweepGrid,
    /// Samples per period M.
    pub sampling: Sampling,
    fins: Vec<Fin>,
    /// With `[limits]`: the limits and one fin per spacing with the true Coulomb sign.
    limits: Option<(Limits, Vec<Fin>)>,
    template: Gait,
}

/// A finished sweep: the grid and one row per gait, in row order.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The axes.
    pub grid: SweepGrid,
    /// Samples per period M of every gait.
    pub sampling: Sampling,
    /// One row per gait, nested amplitude, frequency, spacing, phase.
    pub rows: Vec<SweepRow>,
    /// The problem's `[limits]` the rows were judged against (None without them).
    pub limits: Option<Limits>,
}

/// Checks that an axis has values, each inside the plausible range of a problem file's same key
/// ([`finopt_problems::plausible`]).
fn check_axis(
    key: &'static str,
    values: &[f64],
    range: &finopt_problems::plausible::PlausibleRange,
) -> Result<(), SweepError> {
    if values.is_empty() {
        return Err(SweepError::Invalid { key, reason: "must hold at least one value".into() });
    }
    for &v in values {
        range.check(v).map_err(|reason| SweepError::Invalid { key, reason })?;
    }
    Ok(())
}

impl SweepPlan {
    /// Checks the axes, fills the defaults from the problem's `[gait]` and builds one fin per
    /// spacing.
    pub fn new(problem: &Problem, settings: &SweepSettings) -> Result<Self, SweepError> {
        let wave = TravelingSine::of_problem(problem);
        let axis = |given: &Option<Vec<f64>>, key, default: fn(TravelingSine) -> f64| match given {
            Some(values) => Ok(values.clone()),
            None => wave.map(|w| vec![default(w)]).ok_or(SweepError::NoDefault { key }),
        };
        let amplitudes_deg = axis(&settings.amplitudes_deg, "amplitude_deg", |w| w.amplitude_deg)?;
        let frequencies_hz = axis(&settings.frequencies_hz, "frequency_hz", |w| w.frequency_hz)?;
        use finopt_problems::plausible::{AMPLITUDE_DEG, FREQUENCY_HZ, PHASE_DEG, SPACING_M};
        check_axis("amplitude_deg", &amplitudes_deg, &AMPLITUDE_DEG)?;
        check_axis("frequency_hz", &frequencies_hz, &FREQUENCY_HZ)?;
        check_axis("phase_deg", &settings.phases_deg, &PHASE_DEG)?;
        if let Some(spacings) = &settings.spacings_m {
            check_axis("spacing_m", spacings, &SPACING_M)?;
        }
        let counts = [
            amplitudes_deg.len(),
            frequencies_hz.len(),
            settings.spacings_m.as_ref().map_or(1, Vec::len),
            settings.phases_deg.len(),
        ];
        // One period's samples of every ray, a few columns each, per worker thread.
        let samples = settings.samples_per_period;
        if samples == 0 {
            return Err(SweepError::Invalid { key: "samples_per_period", reason: "must be ≥ 1 (got 0)".into() });
        }
        let threads = rayon::current_num_threads() as f64;
        let bytes = 8.0 * samples as f64 * (16.0 * problem.ray_count() as f64 + 16.0) * threads;
        finopt_problems::memory::check_fits(bytes, &format!("a period of {samples} samples"))
            .map_err(|reason| SweepError::Invalid { key: "samples_per_period", reason })?;
        match counts.iter().try_fold(1usize, |acc, &n| acc.checked_mul(n)) {
            Some(total) if total <= MAX_GAITS => {}
            _ => return Err(SweepError::TooLarge { counts }),
        }
        let spaced: Vec<(f64, Problem)> = match &settings.spacings_m {
            None => vec![(problem.fin.membranes[0].spacing_m, problem.clone())],
            Some(values) => values
                .iter()
                .map(|&d| {
                    let spaced = problem.with_spacing_m(d);
                    spaced.map(|p| (d, p)).map_err(|source| SweepError::Spacing { spacing_m: d, source })
                })
                .collect::<Result<_, _>>()?,
        };
        let fins_of = |build: fn(&Problem) -> Result<Fin, ProblemError>| {
            let fin =
                |(d, p): &(f64, Problem)| build(p).map_err(|source| SweepError::Spacing { spacing_m: *d, source });
            spaced.iter().map(fin).collect::<Result<Vec<_>, _>>()
        };
        let spacings_m = spaced.iter().map(|(d, _)| *d).collect();
        let fins = fins_of(Problem::build_fin)?;
        let limits = if problem.limits == Limits::default() {
            None
        } else {
            Some((problem.limits.clone(), fins_of(Problem::true_sign_fin)?))
        };
        let template = TravelingSine { amplitude_deg: 0.0, frequency_hz: 1.0, phase_deg: 0.0 }
            .gait(problem.ray_count())
            .map_err(|e| SweepError::Invalid { key: "ray_count", reason: e.to_string() })?;
        let grid = SweepGrid { amplitudes_deg, frequencies_hz, spacings_m, phases_deg: settings.phases_deg.clone() };
        let sampling = Sampling { periods: 1, samples_per_period: settings.samples_per_period };
        Ok(Self { grid, sampling, fins, limits, template })
    }

    /// Runs every gait in parallel, calling `progress` once per finished gait.
    pub fn run(self, progress: &(dyn Fn() + Sync)) -> Sweep {
        let never = std::sync::atomic::AtomicBool::new(false);
        self.run_until(progress, &never).expect("never stopped")
    }

    /// [`SweepPlan::run`], starting no further gait once `stop` is set (by another thread or a
    /// signal handler): None when it was.
    pub fn run_until(self, progress: &(dyn Fn() + Sync), stop: &std::sync::atomic::AtomicBool) -> Option<Sweep> {
        let Self { grid, sampling, fins, limits, template } = self;
        let n = template.ray_count();
        let rows = (0..grid.len())
            .into_par_iter()
            .map_init(
                || (Workspace::new(n), template.clone()),
                |(workspace, gait), row| {
                    if stop.load(std::sync::atomic::Ordering::Relaxed) {
                        return None;
                    }
                    let (a, f, s, p) = grid.indices(row);
                    let (amplitude_deg, phase_deg) = (grid.amplitudes_deg[a], grid.phases_deg[p]);
                    gait.parameters.copy_from_slice(&[amplitude_deg, phase_deg]);
                    gait.frequency_hz = grid.frequencies_hz[f];
                    let stats = gait_stats(&fins[s], gait, sampling, workspace);
                    let worst_margin = limits.as_ref().map(|(limits, true_sign_fins)| {
                        let peaks = instant_peaks(
                            &true_sign_fins[s],
                            gait,
                            sampling.samples_per_period,
                            limits.uncertainty.as_ref(),
                        );
                        worst_margin(limits, &peaks, stats.mean_thrust_n(), stats.mean_positive_power_w)
                    });
                    progress();
                    Some(SweepRow {
                        amplitude_deg,
                        frequency_hz: gait.frequency_hz,
                        phase_deg,
                        spacing_m: grid.spacings_m[s],
                        mean_thrust_n: stats.mean_thrust_n(),
                        peak_force_n: stats.peak_force_n,
                        peak_hydro_torque_nm: max_of(&stats.peak_hydro_torque_nm),
                        peak_membrane_torque_nm: max_of(&stats.peak_membrane_torque_nm),
                        peak_torque_nm: max_of(&stats.peak_torque_nm),
                        worst_margin,
                    })
                },
            )
            .collect::<Vec<Option<SweepRow>>>();
        // A gait skipped after the stop leaves a None: the sweep is not whole.
        let rows = rows.into_iter().collect::<Option<Vec<SweepRow>>>()?;
        Some(Sweep { grid, sampling, rows, limits: limits.map(|(limits, _)| limits) })
    }
}

/// The largest scaled value c of every limit of `limits` for a gait with these peaks and means
/// (≤ 0 satisfied; NaN peaks give NaN, never feasible).
fn worst_margin(limits: &Limits, peaks: &InstantPeaks, mean_thrust_n: f64, mean_positive_power_w: f64) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    let mut take = |c: f64| worst = if c.is_nan() || worst.is_nan() { f64::NAN } else { worst.max(c) };
    if let Some(torque) = &limits.torque_nm {
        peaks.torque_nm.iter().zip(torque).for_each(|(peak, limit)| take(peak.value / limit - 1.0));
    }
    let per_instant = [
        (limits.speed_rad_s, &peaks.rate_rad_s),
        (limits.angle_rad, &peaks.angle_rad),
        (limits.separation_rad, &peaks.separation_rad),
    ];
    for (limit, peaks) in per_instant {
        if let Some(limit) = limit {
            peaks.iter().for_each(|peak| take(peak.value / limit - 1.0));
        }
    }
    if let Some(floor) = limits.mean_thrust_min_n {
        take(1.0 - mean_thrust_n / floor);
    }
    if let Some(cap) = limits.mean_power_max_w {
        take(mean_positive_power_w / cap - 1.0);
    }
    worst
}

impl Sweep {
    /// Whether the rows were judged against the problem's `[limits]`.
    pub fn limited(&self) -> bool {
        self.limits.is_some()
    }

    /// The row of the largest finite mean thrust, if any.
    pub fn best(&self) -> Option<&SweepRow> {
        self.best_of(|_| true)
    }

    /// The row of the largest finite mean thrust among the gaits that keep every limit (None
    /// when none does or the problem has no `[limits]`).
    pub fn best_feasible(&self) -> Option<&SweepRow> {
        self.best_of(|row| row.feasible() == Some(true))
    }

    fn best_of(&self, keep: impl Fn(&SweepRow) -> bool) -> Option<&SweepRow> {
        self.rows
            .iter()
            .filter(|r| r.mean_thrust_n.is_finite() && keep(r))
            .max_by(|x, y| x.mean_thrust_n.total_cmp(&y.mean_thrust_n))
    }

    /// Rows that keep every limit (0 without `[limits]`).
    pub fn feasible_count(&self) -> usize {
        self.rows.iter().filter(|r| r.feasible() == Some(true)).count()
    }

    /// The CSV header: [`SweepRow::CSV_HEADER`], then `feasible` (1 or 0) and `worst_margin`
    /// (the largest scaled limit value c, ≤ 0 satisfied) when the rows were judged.
    pub fn csv_header(&self) -> Vec<String> {
        let mut header: Vec<String> = SweepRow::CSV_HEADER.iter().map(|h| h.to_string()).collect();
        if self.limited() {
            header.extend(["feasible".to_string(), "worst_margin".to_string()]);
        }
        header
    }

    /// Row `row`'s values in the order of [`Sweep::csv_header`].
    pub fn csv_row(&self, row: &SweepRow) -> Vec<f64> {
        let mut values = row.values().to_vec();
        if let Some(margin) = row.worst_margin {
            values.extend([f64::from(u8::from(within_tolerance(margin))), margin]);
        }
        values
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::GaitStats;

    fn problem() -> Problem {
        Problem::from_path(concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_paper.toml")).unwrap()
    }

    #[test]
    fn rows_nest_amplitude_frequency_spacing_phase() {
        let grid = SweepGrid {
            amplitudes_deg: vec![10.0, 20.0],
            frequencies_hz: vec![1.0, 2.0, 3.0],
            spacings_m: vec![0.05, 0.08],
            phases_deg: vec![0.0, 90.0, 180.0],
        };
        assert_eq!(grid.indices(0), (0, 0, 0, 0));
        assert_eq!(grid.indices(1), (0, 0, 0, 1));
        assert_eq!(grid.indices(3), (0, 0, 1, 0));
        assert_eq!(grid.indices(6), (0, 1, 0, 0));
        assert_eq!(grid.indices(18), (1, 0, 0, 0));
        assert_eq!(grid.indices(35), (1, 2, 1, 2));
        assert_eq!(grid.len(), 36);
    }

    #[test]
    fn each_row_is_the_gaits_statistics() {
        let problem = problem();
        let settings = SweepSettings {
            amplitudes_deg: Some(vec![15.0, 30.0]),
            frequencies_hz: None,
            spacings_m: Some(vec![0.05, 0.08]),
            phases_deg: vec![0.0, 60.0, 120.0],
            samples_per_period: 16,
        };
        let count = std::sync::atomic::AtomicUsize::new(0);
        let sweep = SweepPlan::new(&problem, &settings)
            .unwrap()
            .run(&|| _ = count.fetch_add(1, std::sync::atomic::Ordering::Relaxed));
        assert_eq!((sweep.rows.len(), count.into_inner()), (12, 12));
        let row = sweep.rows[7];
        assert_eq!((row.amplitude_deg, row.frequency_hz, row.spacing_m, row.phase_deg), (30.0, 2.0, 0.05, 60.0));
        let fin = problem.with_spacing_m(0.05).unwrap().build_fin().unwrap();
        let gait = Gait::traveling_sine(2, 30.0, 60.0, 2.0).unwrap();
        let stats: GaitStats = gait_stats(&fin, &gait, sweep.sampling, &mut Workspace::new(2));
        assert_eq!(row.mean_thrust_n, stats.mean_thrust_n());
        assert_eq!(row.peak_torque_nm, max_of(&stats.peak_torque_nm));
        assert_eq!(
            sweep.best().unwrap().mean_thrust_n,
            sweep.rows.iter().map(|r| r.mean_thrust_n).fold(f64::MIN, f64::max)
        );

        let mut gaitless = problem.clone();
        gaitless.gait = None;
        let err = SweepPlan::new(&gaitless, &settings).unwrap_err();
        assert_eq!(err.to_string(), "the problem has no [gait] section, so frequency_hz is required");
        let huge = SweepSettings { phases_deg: vec![0.0; MAX_GAITS], ..settings };
        assert!(matches!(SweepPlan::new(&problem, &huge), Err(SweepError::TooLarge { counts: [2, 1, 2, _] })));
    }
    #[test]
    fn the_feasible_column_agrees_with_a_dense_sampled_evaluation() {
        use finopt_problems::optimization::{EvaluationRequest, LimitMode};
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml");
        let problem = Problem::from_path(path).unwrap();
        let settings = SweepSettings {
            amplitudes_deg: Some(vec![30.0, 44.0, 46.0, 55.0]),
            frequencies_hz: None,
            spacings_m: None,
            phases_deg: vec![20.0, 33.0, 60.0],
            samples_per_period: 32,
        };
        let sweep = SweepPlan::new(&problem, &settings).unwrap().run(&|| {});
        assert!(sweep.limited());
        assert_eq!(sweep.csv_header().last().map(String::as_str), Some("worst_margin"));
        let (mut feasible, mut infeasible) = (0, 0);
        for row in &sweep.rows {
            // Independently: the optimizer's sampled rows on a grid 128 times finer than the
            // sweep's (no peak location), whose worst value approaches the located one from below.
            let gait = Gait::traveling_sine(2, row.amplitude_deg, row.phase_deg, row.frequency_hz).unwrap();
            let dense = problem.evaluation_for(&gait).unwrap().with_limit_mode(LimitMode::Sampled);
            let request = EvaluationRequest { samples_per_period: Some(4096), ..EvaluationRequest::values() };
            let evaluation = dense.evaluate(&dense.start, &request);
            let dense_worst = evaluation.constraints.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let located = row.worst_margin.unwrap();
            assert!(located >= dense_worst - 1e-12 && located - dense_worst < 1e-5, "{row:?}: {dense_worst}");
            match row.feasible().unwrap() {
                true => feasible += 1,
                false => infeasible += 1,
            }
        }
        assert!(feasible > 0 && infeasible > 0, "the grid straddles the torque limit: {feasible} / {infeasible}");
        let best = sweep.best_feasible().unwrap();
        assert!(best.worst_margin.unwrap() <= 1e-7 && best.mean_thrust_n < sweep.best().unwrap().mean_thrust_n);
    }
}
