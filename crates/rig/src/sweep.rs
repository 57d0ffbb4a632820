//! Sweeps (paper figs. 4-6): the mean thrust and the peak forces and torques of every traveling
//! sine of a grid amplitude × frequency × membrane spacing × phase, each over one period at M
//! samples ([`gait_stats`]), in parallel.

use crate::gait_choice::TravelingSine;
use crate::simulation::{Sampling, Workspace, gait_stats, max_of};
use finopt_model::Fin;
use finopt_problems::gait::Gait;
use finopt_problems::{Problem, ProblemError};
use rayon::prelude::*;

/// Most gaits one sweep may hold.
pub const MAX_GAITS: usize = 10_000_000;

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
}

/// A validated sweep with one fin per spacing, ready to run.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    /// The axes.
    pub grid: SweepGrid,
    /// Samples per period M.
    pub sampling: Sampling,
    fins: Vec<Fin>,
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
}

/// Checks that every value of an axis is finite (and > 0 if `positive`).
fn check_axis(key: &'static str, values: &[f64], positive: bool) -> Result<(), SweepError> {
    for &v in values {
        let check = match positive {
            true => crate::check_positive(v),
            false if v.is_finite() => Ok(()),
            false => Err(format!("must be a finite number (got {v})")),
        };
        check.map_err(|reason| SweepError::Invalid { key, reason })?;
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
        check_axis("amplitude_deg", &amplitudes_deg, false)?;
        check_axis("frequency_hz", &frequencies_hz, true)?;
        check_axis("phase_deg", &settings.phases_deg, false)?;
        if let Some(spacings) = &settings.spacings_m {
            check_axis("spacing_m", spacings, true)?;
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
        let (spacings_m, fins) = match &settings.spacings_m {
            None => (vec![problem.fin.membranes[0].spacing_m], vec![problem.build_fin()?]),
            Some(values) => {
                let fin = |&d: &f64| {
                    let spaced = problem.with_spacing_m(d).and_then(|p| p.build_fin());
                    spaced.map_err(|source| SweepError::Spacing { spacing_m: d, source })
                };
                (values.clone(), values.iter().map(fin).collect::<Result<Vec<_>, _>>()?)
            }
        };
        let template = TravelingSine { amplitude_deg: 0.0, frequency_hz: 1.0, phase_deg: 0.0 }
            .gait(problem.ray_count())
            .map_err(|e| SweepError::Invalid { key: "ray_count", reason: e.to_string() })?;
        let grid = SweepGrid { amplitudes_deg, frequencies_hz, spacings_m, phases_deg: settings.phases_deg.clone() };
        let sampling = Sampling { periods: 1, samples_per_period: settings.samples_per_period };
        Ok(Self { grid, sampling, fins, template })
    }

    /// Runs every gait in parallel, calling `progress` once per finished gait.
    pub fn run(self, progress: &(dyn Fn() + Sync)) -> Sweep {
        let Self { grid, sampling, fins, template } = self;
        let n = template.ray_count();
        let rows = (0..grid.len())
            .into_par_iter()
            .map_init(
                || (Workspace::new(n), template.clone()),
                |(workspace, gait), row| {
                    let (a, f, s, p) = grid.indices(row);
                    let (amplitude_deg, phase_deg) = (grid.amplitudes_deg[a], grid.phases_deg[p]);
                    gait.parameters.copy_from_slice(&[amplitude_deg, phase_deg]);
                    gait.frequency_hz = grid.frequencies_hz[f];
                    let stats = gait_stats(&fins[s], gait, sampling, workspace);
                    progress();
                    SweepRow {
                        amplitude_deg,
                        frequency_hz: gait.frequency_hz,
                        phase_deg,
                        spacing_m: grid.spacings_m[s],
                        mean_thrust_n: stats.mean_thrust_n(),
                        peak_force_n: stats.peak_force_n,
                        peak_hydro_torque_nm: max_of(&stats.peak_hydro_torque_nm),
                        peak_membrane_torque_nm: max_of(&stats.peak_membrane_torque_nm),
                        peak_torque_nm: max_of(&stats.peak_torque_nm),
                    }
                },
            )
            .collect();
        Sweep { grid, sampling, rows }
    }
}

impl Sweep {
    /// The row of the largest finite mean thrust, if any.
    pub fn best(&self) -> Option<&SweepRow> {
        self.rows
            .iter()
            .filter(|r| r.mean_thrust_n.is_finite())
            .max_by(|x, y| x.mean_thrust_n.total_cmp(&y.mean_thrust_n))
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
}
