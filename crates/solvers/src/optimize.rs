//! The `finopt optimize` driver: solve a fin problem with one solver, from several starts when
//! that is cheap, with its limits either at every instant or at the samples only, verify the
//! optimum at every instant, and describe it as a result document.
//!
//! The policy, in one place:
//! - **Starts.** [`OptimizeSettings::starts_for`]: the given count, else
//!   [`DEFAULT_LOCAL_STARTS`] for the local solvers (sqp, lbfgs-al) on problems of up to
//!   [`MULTISTART_MAX_VARIABLES`] variables, else 1. More than one start runs [`multistart`](crate::multistart::multistart) from
//!   the start (the problem's, or [`OptimizeSettings::start`]) and seeded others.
//! - **Limits.** [`OptimizeSettings::limit_mode`]: [`LimitMode::Continuous`] (the default) makes
//!   each per-sample row the maximum of its quantity over its sample interval, so the limits hold
//!   at every instant; [`LimitMode::Sampled`] enforces them at the M samples only. The driver
//!   solves `problem.clone().with_limit_mode(mode)`.
//! - **Verification.** Every optimum is checked at every instant ([`crate::verify()`]): by the
//!   located peaks at M and on a dense grid of [`crate::verify::DENSE_FACTOR`] × M samples;
//!   [`OptimizeResult::succeeded`] says whether it was solved and verified feasible.
//! - **Success rate.** A start succeeds when it is feasible at the problem's samples and within
//!   [`SUCCESS_TOLERANCE`] (relative) of the best objective.
//! - **The record.** The optimum is evaluated once more at the problem's samples (mean thrust,
//!   power, peak torques) and the worst row of every constraint kind is reported
//!   ([`worst_by_kind`]).
//!
//! [`OptimizeResult`] serializes (serde_json) to the result file `finopt optimize` writes, which
//! `evaluate` and `simulate` read back as a gait.

use crate::multistart::{MultiStartReport, MultiStartSettings, multistart_with_progress};
use crate::{
    HistoryEntry, Observer, RunSettings, SolverError, SolverKind, SolverStatus, Verification, check, finite_or_null,
    solve_and_verify,
};
use finopt_problems::constraints::{KindReport, MarginRecord, worst_by_kind};
use finopt_problems::gait::{GaitDocument, GaitFamily};
use finopt_problems::optimization::{EvaluationRequest, LimitMode, OptimizationProblem};
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use std::time::Instant;

/// Relative distance to the best objective that still counts a start as a success.
pub const SUCCESS_TOLERANCE: f64 = 1e-4;

/// The evaluation budget of each contained solve beyond the first harmonic ([`optimize`]'s
/// contained start).
pub const CONTAINED_EVALUATIONS: usize = 250;

/// Starts of a local solver (sqp, lbfgs-al) on a small problem when the settings give no count.
pub const DEFAULT_LOCAL_STARTS: usize = 8;

/// Local solvers get [`DEFAULT_LOCAL_STARTS`] starts on problems of up to this many variables.
pub const MULTISTART_MAX_VARIABLES: usize = 12;

/// The most starts one optimization may run (`--starts`, `[run] starts`, Python `starts`).
pub const MAX_STARTS: usize = 1000;

/// How the Coulomb friction of the reported values is modelled (the true sign, not smoothed).
pub const COULOMB_FRICTION: &str = "true-sign";

/// Checked settings of [`optimize`]; made by [`OptimizeSettings::builder`], so they are valid.
#[derive(Clone, Debug, PartialEq)]
pub struct OptimizeSettings {
    solver: SolverKind,
    starts: Option<usize>,
    start: Option<Vec<f64>>,
    limit_mode: LimitMode,
    run: RunSettings,
    contained_start: bool,
    /// Whether the result gets its certificate (the driver's own sub-solves do without).
    certify: bool,
}

impl OptimizeSettings {
    /// A builder: sqp, the default start count, seed 0, the default budget, limits at every
    /// instant.
    pub fn builder() -> OptimizeSettingsBuilder {
        OptimizeSettingsBuilder::default()
    }

    /// The solver.
    pub fn solver(&self) -> SolverKind {
        self.solver
    }

    /// The number of starts asked for (None: [`OptimizeSettings::starts_for`] decides).
    pub fn starts(&self) -> Option<usize> {
        self.starts
    }

    /// The start point asked for (None: the problem's).
    pub fn start(&self) -> Option<&[f64]> {
        self.start.as_deref()
    }

    /// Where the per-instant limits are enforced (default [`LimitMode::Continuous`]).
    pub fn limit_mode(&self) -> LimitMode {
        self.limit_mode
    }

    /// The settings of every solve (seed, budget, tolerances).
    pub fn run(&self) -> &RunSettings {
        &self.run
    }

    /// Whether a problem whose family contains the traveling sine first solves that, and runs
    /// from its optimum, lifted exactly, when the problem's own starts end below it (default yes).
    pub fn contained_start(&self) -> bool {
        self.contained_start
    }

    /// The settings of one solve from `start` (one start, no contained start, no certificate):
    /// a warm-started solve of a map's point.
    pub fn single_start_from(&self, start: Vec<f64>) -> Result<Self, SolverError> {
        let settings = Self { starts: Some(1), contained_start: false, certify: false, ..self.clone() };
        settings.with_start(start)
    }

    /// The same settings without the certificate's relaxation solve (a map's ends).
    pub(crate) fn without_certificate(self) -> Self {
        Self { certify: false, ..self }
    }

    /// The same settings starting from `start` (checked: every value finite).
    pub fn with_start(mut self, start: Vec<f64>) -> Result<Self, SolverError> {
        check_finite_start(&start)?;
        self.start = Some(start);
        Ok(self)
    }

    /// Starts for `problem`: the count asked for, else [`DEFAULT_LOCAL_STARTS`] when the solver
    /// is a local one and the problem has at most [`MULTISTART_MAX_VARIABLES`] variables, else 1.
    pub fn starts_for(&self, problem: &OptimizationProblem) -> usize {
        let small = problem.variable_count() <= MULTISTART_MAX_VARIABLES;
        self.starts.unwrap_or(if self.solver.is_local() && small { DEFAULT_LOCAL_STARTS } else { 1 })
    }
}

/// Refuses a start with a value that is not a finite number.
fn check_finite_start(start: &[f64]) -> Result<(), SolverError> {
    match start.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(check::invalid("start", format!("value {} is {} (must be finite)", k + 1, start[k]))),
        None => Ok(()),
    }
}

/// Builds [`OptimizeSettings`]; [`OptimizeSettingsBuilder::build`] refuses settings out of range
/// and names the setting (`starts`, `max_evaluations`, `start`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OptimizeSettingsBuilder {
    solver: Option<SolverKind>,
    starts: Option<usize>,
    seed: u64,
    max_evaluations: Option<usize>,
    start: Option<Vec<f64>>,
    limit_mode: LimitMode,
    no_contained_start: bool,
}

impl OptimizeSettingsBuilder {
    /// The solver (default sqp).
    pub fn solver(mut self, solver: SolverKind) -> Self {
        self.solver = Some(solver);
        self
    }

    /// The number of starts, ≥ 1 (None: [`OptimizeSettings::starts_for`] decides).
    pub fn starts(mut self, starts: impl Into<Option<usize>>) -> Self {
        self.starts = starts.into();
        self
    }

    /// The seed of every random choice (default 0).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The budget of point evaluations per solve, ≥ 1 (None: [`RunSettings`]' default).
    pub fn max_evaluations(mut self, max_evaluations: impl Into<Option<usize>>) -> Self {
        self.max_evaluations = max_evaluations.into();
        self
    }

    /// The start point (None: the problem's).
    pub fn start(mut self, start: impl Into<Option<Vec<f64>>>) -> Self {
        self.start = start.into();
        self
    }

    /// Where the per-instant limits are enforced (default [`LimitMode::Continuous`]: at every
    /// instant).
    pub fn limit_mode(mut self, limit_mode: LimitMode) -> Self {
        self.limit_mode = limit_mode;
        self
    }

    /// Whether to start also from the lifted optimum of the traveling sine the family contains
    /// (default true; [`OptimizeSettings::contained_start`]).
    pub fn contained_start(mut self, contained_start: bool) -> Self {
        self.no_contained_start = !contained_start;
        self
    }

    /// The settings, or an error naming the first one out of range (`starts` at most
    /// [`MAX_STARTS`]).
    pub fn build(self) -> Result<OptimizeSettings, SolverError> {
        if let Some(starts) = self.starts {
            check::at_least_one("starts", starts)?;
            if starts > MAX_STARTS {
                return Err(check::invalid(
                    "starts",
                    format!("at most {MAX_STARTS} (got {starts}; each start is a whole local solve)"),
                ));
            }
        }
        let mut run = RunSettings::builder().seed(self.seed);
        if let Some(max_evaluations) = self.max_evaluations {
            run = run.max_evaluations(max_evaluations);
        }
        let run = run.build()?;
        if let Some(start) = &self.start {
            check_finite_start(start)?;
        }
        Ok(OptimizeSettings {
            solver: self.solver.unwrap_or(SolverKind::Sqp),
            starts: self.starts,
            start: self.start,
            limit_mode: self.limit_mode,
            run,
            contained_start: !self.no_contained_start,
            certify: true,
        })
    }
}

/// Values named by the problem's variables; serializes as a JSON object in variable order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Variables {
    /// The names.
    pub names: Vec<String>,
    /// The values, one per name.
    pub values: Vec<f64>,
}

impl Variables {
    /// `x` named by the problem's variables.
    pub fn of(problem: &OptimizationProblem, x: &[f64]) -> Self {
        Self { names: problem.variable_names.clone(), values: x.to_vec() }
    }
}

impl Serialize for Variables {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.names.len()))?;
        for (name, value) in self.names.iter().zip(&self.values) {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

/// Counts and times of the optimum's solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    /// Evaluations without derivatives.
    pub value_evaluations: usize,
    /// Evaluations with derivatives.
    pub gradient_evaluations: usize,
    /// Both.
    pub evaluations: usize,
    /// Iterations (history entries).
    pub iterations: usize,
    /// Wall time of the solve, s.
    pub wall_time_s: f64,
    /// Wall time of everything ([`optimize`] sets its own; a caller may set a longer one).
    pub total_wall_time_s: f64,
    /// The seed.
    pub seed: u64,
    /// The budget of every solve.
    pub max_evaluations: usize,
}

/// One start of the multi-start run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartRecord {
    /// Index of the start (0 = the given start).
    pub start_index: usize,
    /// The start point.
    pub start: Variables,
    /// How its solve ended.
    pub status: SolverStatus,
    /// Its objective.
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// Its violation.
    #[serde(serialize_with = "finite_or_null")]
    pub violation: f64,
    /// Whether its point passed the fine check.
    pub verified_feasible: Option<bool>,
    /// Its evaluations.
    pub evaluations: usize,
    /// Its wall time, s.
    pub wall_time_s: f64,
}

/// The multi-start run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MultiStartRecord {
    /// Number of starts.
    pub starts: usize,
    /// Index of the best.
    pub best_index: usize,
    /// Starts within [`SUCCESS_TOLERANCE`] of the best objective, feasible at the problem's samples.
    pub success_count: usize,
    /// [`SUCCESS_TOLERANCE`].
    pub success_tolerance: f64,
    /// Wall time of the whole run, s.
    pub wall_time_s: f64,
    /// Every start.
    pub runs: Vec<StartRecord>,
}

impl MultiStartRecord {
    /// The record of a multi-start run on `problem`.
    pub fn new(problem: &OptimizationProblem, multi: &MultiStartReport, run: &RunSettings) -> Self {
        let best = multi.best();
        let target = best.objective - SUCCESS_TOLERANCE * best.objective.abs().max(1e-12);
        let rate = multi.success_rate(target, run.feasibility_tolerance);
        let runs = multi
            .outcomes
            .iter()
            .map(|o| StartRecord {
                start_index: o.start_index,
                start: Variables::of(problem, &o.start),
                status: o.report.status,
                objective: o.report.objective,
                violation: o.report.violation,
                verified_feasible: o.report.verification.as_ref().map(|v| v.feasible),
                evaluations: o.report.counts.total(),
                wall_time_s: o.report.wall_time_s,
            })
            .collect();
        Self {
            starts: multi.outcomes.len(),
            best_index: multi.best_index,
            success_count: (rate * multi.outcomes.len() as f64).round() as usize,
            success_tolerance: SUCCESS_TOLERANCE,
            wall_time_s: multi.wall_time_s,
            runs,
        }
    }
}

/// The result of [`optimize`]: the result file's document (serde_json writes it), and beside it
/// the optimum's point and constraint reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OptimizeResult {
    /// The optimal gait.
    pub gait: GaitDocument,
    /// The problem's name.
    pub problem: String,
    /// The problem file ([`optimize`] leaves it empty; the caller knows the path).
    pub problem_file: String,
    /// The solver.
    pub solver: SolverKind,
    /// Where the per-instant limits were enforced: `continuous` (at every instant) or `sampled`.
    pub limits: &'static str,
    /// How the optimum's solve ended.
    pub status: SolverStatus,
    /// What is maximized (`mean-thrust`, ...).
    pub objective_name: &'static str,
    /// The optimum's objective at the problem's samples, true Coulomb sign.
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// The objective's unit.
    pub objective_unit: &'static str,
    /// The optimum's largest violation there.
    #[serde(serialize_with = "finite_or_null")]
    pub violation: f64,
    /// Mean thrust F̄z, N.
    #[serde(rename = "mean_thrust_N", serialize_with = "finite_or_null")]
    pub mean_thrust_n: f64,
    /// Mean mechanical power, W.
    #[serde(rename = "mean_power_W", serialize_with = "finite_or_null")]
    pub mean_power_w: f64,
    /// Mean positive mechanical power, W.
    #[serde(rename = "mean_positive_power_W", serialize_with = "finite_or_null")]
    pub mean_positive_power_w: f64,
    /// Peak |τ| per ray, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: Vec<f64>,
    /// The optimum's variables.
    pub variables: Variables,
    /// Samples per period M of the problem.
    pub samples_per_period: usize,
    /// [`COULOMB_FRICTION`].
    pub coulomb_friction: &'static str,
    /// The worst row of every constraint kind at the optimum.
    pub constraint_margins: Vec<MarginRecord>,
    /// The optimum's check at every instant (located peaks at M and a dense grid).
    pub verification: Option<Verification>,
    /// Counts and times.
    pub statistics: Statistics,
    /// The optimum's solve history.
    pub history: Vec<HistoryEntry>,
    /// The multi-start run, if there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multistart: Option<MultiStartRecord>,
    /// The KKT residual at the result, where the solver computed it there (SQP).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kkt_residual: Option<crate::KktResidual>,
    /// How far the result can be from what gaits near it reach (limits at every instant only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certificate: Option<Certificate>,
    /// The contained family's optimum the multi-start also started from, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contained_start: Option<ContainedStart>,
    /// The constraint reports behind `constraint_margins` (not serialized).
    #[serde(skip)]
    pub margins: Vec<KindReport>,
}

/// A certificate of a result with limits at every instant: the sampled-limit problem relaxes the
/// every-instant one (its rows are a subset), so its optimum solved from the result is an upper
/// estimate of what any every-instant gait near there reaches; the gap says how much more that
/// could be.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// `sampled-relaxation`.
    pub method: &'static str,
    /// The relaxation's samples per period ([`relaxation_samples_per_period`]): every sample
    /// instant is an instant where the limits hold, so the problem at any samples relaxes the
    /// every-instant one; more samples, a tighter relaxation.
    pub relaxation_samples_per_period: usize,
    /// The result's objective by the relaxation's quadrature (its samples), what the gap compares.
    #[serde(serialize_with = "finite_or_null")]
    pub objective_at_relaxation_samples: f64,
    /// The relaxation's objective, solved by the same solver from the result (one start).
    #[serde(serialize_with = "finite_or_null")]
    pub relaxation_objective: f64,
    /// The relaxation solve's status.
    pub relaxation_status: &'static str,
    /// `(relaxation − objective)/|objective|`, at least 0: the most the result can be short of a
    /// nearby optimum.
    #[serde(serialize_with = "finite_or_null")]
    pub gap_relative: f64,
    /// The relaxation solve's wall time, s.
    pub wall_time_s: f64,
}

/// The best optimum of the smaller families the problem's family contains (the traveling or
/// per-ray sine at each harmonic it holds): the result is never below it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContainedStart {
    /// The smaller family (`traveling-sine`, `per-ray-sine`).
    pub family: &'static str,
    /// The harmonic k whose sine it is (the sine at k times the frequency; 1: the frequency's).
    pub harmonic: usize,
    /// Its optimum's objective, verified at every instant.
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// Whether the runs from the problem's starts ended below it (or infeasible), so that a run
    /// from it, lifted exactly, was made.
    pub ran: bool,
    /// Whether that run gave the result.
    pub won: bool,
}

/// The best optimum of the smaller families `problem`'s family contains, lifted into `problem`,
/// with its family, objective and harmonic; None when the family contains none, or no solve is
/// verified feasible. At each harmonic k the family holds: the traveling sine at k f
/// ([`OptimizationProblem::contained_traveling_sine_at`]; multi-start at k = 1, from the
/// problem's start otherwise), and in a Fourier series the per-ray sine at k f
/// ([`OptimizationProblem::contained_per_ray_sine_at`]), one run from that sine's optimum.
fn contained_optimum(
    problem: &OptimizationProblem,
    settings: &OptimizeSettings,
    stop: Option<&dyn crate::StartsObserver>,
) -> Option<ContainedOptimum> {
    // Beyond the first harmonic each solve gets at most CONTAINED_EVALUATIONS evaluations: its
    // best verified point is a lower bound all the same, and an answer at k f rarely wins.
    let small_settings = |starts, harmonic: usize| {
        let mut run = settings.run.clone();
        if harmonic > 1 {
            run.max_evaluations = run.max_evaluations.min(CONTAINED_EVALUATIONS);
        }
        OptimizeSettings { starts, start: None, contained_start: false, certify: false, run, ..settings.clone() }
    };
    let solved = |small: &OptimizationProblem, settings: &OptimizeSettings| -> Result<Option<OptimizeResult>, ()> {
        match optimize(small, settings, &mut StopOnly { starts: stop }) {
            Ok(r) if r.status == SolverStatus::Stopped => Err(()),
            Ok(r) => Ok(r.succeeded().then_some(r)),
            Err(_) => Ok(None),
        }
    };
    let mut best: Option<ContainedOptimum> = None;
    let mut offer = |candidate: ContainedOptimum| {
        if best.as_ref().is_none_or(|b| candidate.objective > b.objective) {
            best = Some(candidate);
        }
    };
    for harmonic in 1..=problem.contained_harmonics() {
        let Some(sine) = problem.contained_traveling_sine_at(harmonic) else { continue };
        let Ok(sine_result) = solved(&sine, &small_settings(if harmonic == 1 { None } else { Some(1) }, harmonic))
        else {
            break;
        };
        let Some(sine_result) = sine_result else { continue };
        let family = GaitFamily::TravelingSine.name();
        let lifted = problem.lift_traveling_sine_at(harmonic, sine_result.x());
        offer(ContainedOptimum { lifted, family, objective: sine_result.objective, harmonic });
        let Some(per_ray) = problem.contained_per_ray_sine_at(harmonic) else { continue };
        let from = per_ray.lift_traveling_sine(sine_result.x());
        let per_ray_settings = OptimizeSettings { start: Some(from), ..small_settings(Some(1), harmonic) };
        let Ok(per_ray_result) = solved(&per_ray, &per_ray_settings) else { break };
        if let Some(r) = per_ray_result {
            let lifted = problem.lift_per_ray_sine_at(harmonic, r.x());
            offer(ContainedOptimum { lifted, family: GaitFamily::PerRaySine.name(), objective: r.objective, harmonic });
        }
    }
    best
}

/// A contained family's optimum, lifted.
struct ContainedOptimum {
    lifted: Vec<f64>,
    family: &'static str,
    objective: f64,
    harmonic: usize,
}

/// The stop requests of a caller's observer, without its iteration records: what the driver's
/// own solves (the contained family, the certificate, a run from the contained optimum) see, so
/// that a stop or Ctrl-C ends them too within an iteration.
pub(crate) struct StopOnly<'a> {
    pub(crate) starts: Option<&'a dyn crate::StartsObserver>,
}

impl Observer for StopOnly<'_> {
    fn on_iteration(&mut self, _entry: &crate::HistoryEntry) {}

    fn stop_requested(&self) -> bool {
        self.starts.is_some_and(|s| s.stop_requested())
    }

    fn starts_observer(&self) -> Option<&dyn crate::StartsObserver> {
        Some(self)
    }

    fn stop_flag(&self) -> Option<crate::StopFlag> {
        self.starts.and_then(|s| s.stop_flag())
    }
}

impl crate::StartsObserver for StopOnly<'_> {
    fn on_iteration(&self, _start: usize, _entry: &crate::HistoryEntry) {}

    fn stop_requested(&self) -> bool {
        self.starts.is_some_and(|s| s.stop_requested())
    }

    fn stop_flag(&self) -> Option<crate::StopFlag> {
        self.starts.and_then(|s| s.stop_flag())
    }
}

/// How many times M the certificate's relaxation samples (its gap shrinks as 1/factor²: the
/// most a row can rise between samples falls with the square of their spacing).
pub const RELAXATION_SAMPLE_FACTOR: usize = 8;

/// The most ray-samples (rays × samples per period) the certificate's relaxation holds: a larger
/// fin's relaxation samples fewer times M (at least M).
pub const RELAXATION_RAY_SAMPLES: usize = 1 << 16;

/// The certificate's samples per period for `problem`: [`RELAXATION_SAMPLE_FACTOR`] × M, halved
/// while the ray-samples exceed [`RELAXATION_RAY_SAMPLES`], at least M.
pub fn relaxation_samples_per_period(problem: &OptimizationProblem) -> usize {
    let m = problem.samples_per_period;
    let mut factor = RELAXATION_SAMPLE_FACTOR;
    while factor > 1 && problem.ray_count() * m * factor > RELAXATION_RAY_SAMPLES {
        factor /= 2;
    }
    m * factor
}

/// The certificate of `x` (objective `objective`) on `problem` (limits at every instant): the
/// relaxation at [`relaxation_samples_per_period`] solved from `x` by `solver`; None when the
/// relaxation solve fails or is stopped.
pub fn certificate(
    solver: &dyn crate::Solver,
    problem: &OptimizationProblem,
    x: &[f64],
    objective: f64,
    run: &crate::RunSettings,
    stop: &mut dyn Observer,
) -> Option<Certificate> {
    let started = Instant::now();
    let mut relaxation = problem.clone().with_limit_mode(LimitMode::Sampled);
    relaxation.samples_per_period = relaxation_samples_per_period(problem);
    // Both objectives by the same quadrature: the result's at the relaxation's samples.
    let objective = if relaxation.samples_per_period == problem.samples_per_period {
        objective
    } else {
        relaxation.evaluate(x, &EvaluationRequest { parallel: true, ..EvaluationRequest::values() }).objective
    };
    let report = solver.solve(&relaxation, x, run, stop).ok()?;
    if report.status == SolverStatus::Stopped {
        return None;
    }
    let best = if report.objective.is_finite() && report.violation <= run.feasibility_tolerance {
        report.objective.max(objective)
    } else {
        objective
    };
    Some(Certificate {
        method: "sampled-relaxation",
        relaxation_samples_per_period: relaxation.samples_per_period,
        objective_at_relaxation_samples: objective,
        relaxation_objective: best,
        relaxation_status: report.status.name(),
        gap_relative: ((best - objective) / objective.abs().max(f64::MIN_POSITIVE)).max(0.0),
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

impl OptimizeResult {
    /// The optimum's point.
    pub fn x(&self) -> &[f64] {
        &self.variables.values
    }

    /// Whether the limits hold at every instant: the verification passed (violation within
    /// [`finopt_problems::constraints::FEASIBILITY_TOLERANCE`], nothing NaN).
    pub fn verified_feasible(&self) -> bool {
        self.verification.as_ref().is_some_and(|v| v.feasible)
    }

    /// Whether the solve succeeded: it ended neither infeasible nor on a numerical error, the
    /// objective is finite, and the optimum is verified feasible (`finopt optimize` exits 0 only
    /// then, else 3).
    pub fn succeeded(&self) -> bool {
        !matches!(self.status, SolverStatus::Infeasible | SolverStatus::NumericalError)
            && self.objective.is_finite()
            && self.verified_feasible()
    }
}

/// Solves `problem` with the settings' limit mode (multi-start when asked or cheap) and describes
/// the optimum. `observer` sees a single-start solve; a multi-start run's parallel starts go to
/// its [`Observer::starts_observer`] (and [`Observer::starts_progress`]).
pub fn optimize(
    problem: &OptimizationProblem,
    settings: &OptimizeSettings,
    observer: &mut dyn Observer,
) -> Result<OptimizeResult, SolverError> {
    let started = Instant::now();
    let problem = &problem.clone().with_limit_mode(settings.limit_mode);
    let solver = settings.solver.solver_with(&problem.solver_options);
    let run = &settings.run;
    let x0 = settings.start.clone().unwrap_or_else(|| problem.start.clone());
    let starts = settings.starts_for(problem);
    // A family that contains the traveling sine never ends below it: that optimum is solved
    // first, and when the runs end below it, a run from it lifted exactly (which reports the
    // best point it evaluated) decides.
    let contained =
        if settings.contained_start { contained_optimum(problem, settings, observer.starts_observer()) } else { None };

    let multi = if starts > 1 {
        let ms = MultiStartSettings { starts, ..MultiStartSettings::default() };
        let finished = observer.starts_progress().unwrap_or(&|_, _| {});
        Some(multistart_with_progress(solver.as_ref(), problem, &x0, run, &ms, finished, observer.starts_observer())?)
    } else {
        None
    };
    let from = multi.as_ref().map_or(x0, |m| m.best().x.clone());
    let report = if let Some(multi) = &multi {
        multi.best().clone()
    } else {
        solve_and_verify(solver.as_ref(), problem, &from, run, observer)?
    };

    let mut report = report;
    let mut contained_start = None;
    let stopped = report.status == SolverStatus::Stopped;
    if let Some(ContainedOptimum { lifted, family, objective, harmonic }) = contained {
        // Its objective as this problem computes it at the lifted point (the same motion: equal
        // but for rounding), so that "never below" is exact.
        let here = problem.evaluate(&lifted, &EvaluationRequest::values()).objective;
        let objective = if here.is_finite() { here } else { objective };
        let verified = report.verification.as_ref().is_some_and(|v| v.feasible);
        let below = !stopped && (!verified || report.objective.is_nan() || report.objective < objective);
        let mut won = false;
        if below {
            let mut stop = StopOnly { starts: observer.starts_observer() };
            let from_sine = solve_and_verify(solver.as_ref(), problem, &lifted, run, &mut stop)?;
            if from_sine.verification.as_ref().is_some_and(|v| v.feasible)
                && (!verified || from_sine.objective > report.objective)
            {
                report = from_sine;
                won = true;
            }
        }
        contained_start = Some(ContainedStart { family, harmonic, objective, ran: below, won });
    }
    // At the iteration cap a verified point whose objective stopped moving has stalled, not run out.
    if report.status == SolverStatus::MaxIterations
        && report.verification.as_ref().is_some_and(|v| v.feasible)
        && crate::report::stalled(&report.history)
    {
        report.status = SolverStatus::Stalled;
    }
    let certificate =
        (settings.certify && settings.limit_mode == LimitMode::Continuous && report.objective.is_finite() && !stopped)
            .then(|| {
                let mut stop = StopOnly { starts: observer.starts_observer() };
                certificate(solver.as_ref(), problem, &report.x, report.objective, run, &mut stop)
            })
            .flatten();
    let x = &report.x;
    let m = problem.samples_per_period;
    let evaluation = problem.evaluate(x, &EvaluationRequest { parallel: true, ..EvaluationRequest::values() });
    let margins = worst_by_kind(problem, x, &evaluation, m);
    Ok(OptimizeResult {
        gait: problem.gait(x).to_document(),
        problem: problem.name.clone(),
        problem_file: String::new(),
        solver: settings.solver,
        limits: settings.limit_mode.name(),
        status: report.status,
        objective_name: problem.objective.name(),
        objective: report.objective,
        objective_unit: problem.objective.unit(),
        violation: report.violation,
        mean_thrust_n: evaluation.mean_thrust_n,
        mean_power_w: evaluation.mean_power_w,
        mean_positive_power_w: evaluation.mean_positive_power_w,
        peak_torque_nm: evaluation.peak_torque_nm,
        variables: Variables::of(problem, x),
        samples_per_period: m,
        coulomb_friction: COULOMB_FRICTION,
        constraint_margins: margins.iter().map(|r| MarginRecord::new(r, problem.limits.uncertainty.as_ref())).collect(),
        verification: report.verification.clone(),
        kkt_residual: report.kkt,
        statistics: Statistics {
            value_evaluations: report.counts.values,
            gradient_evaluations: report.counts.gradients,
            evaluations: report.counts.total(),
            iterations: report.history.len(),
            wall_time_s: report.wall_time_s,
            total_wall_time_s: started.elapsed().as_secs_f64(),
            seed: run.seed,
            max_evaluations: run.max_evaluations,
        },
        history: report.history,
        multistart: multi.as_ref().map(|multi| MultiStartRecord::new(problem, multi, run)),
        certificate,
        contained_start,
        margins,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NoObserver;

    /// The keys of the result file, in order, without the optional sections.
    const KEYS: [&str; 21] = [
        "gait",
        "problem",
        "problem_file",
        "solver",
        "limits",
        "status",
        "objective_name",
        "objective",
        "objective_unit",
        "violation",
        "mean_thrust_N",
        "mean_power_W",
        "mean_positive_power_W",
        "peak_torque_Nm",
        "variables",
        "samples_per_period",
        "coulomb_friction",
        "constraint_margins",
        "verification",
        "statistics",
        "history",
    ];

    /// The main job with the paper's model (no added mass), whose optimum is known independently.
    fn two_ray() -> OptimizationProblem {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml");
        finopt_problems::Problem::from_path(path).unwrap().optimization.unwrap().without_added_mass()
    }

    fn keys(value: &serde_json::Value) -> Vec<&str> {
        value.as_object().expect("an object").keys().map(String::as_str).collect()
    }

    #[test]
    fn the_document_has_the_result_file_keys_in_order() {
        let problem = two_ray();
        let settings = OptimizeSettings::builder().build().unwrap();
        assert_eq!(settings.starts_for(&problem), DEFAULT_LOCAL_STARTS, "sqp on 2 variables");
        let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
        let json = serde_json::to_value(&result).unwrap();
        assert_eq!(keys(&json), [&KEYS[..], &["multistart", "kkt_residual", "certificate"]].concat());
        assert_eq!(json["solver"], "sqp");
        assert_eq!(json["limits"], "continuous");
        assert_eq!(json["status"], "converged");
        assert_eq!(json["coulomb_friction"], "true-sign");
        assert_eq!(keys(&json["variables"]), ["amplitude_deg", "phase_deg"]);
        assert_eq!(json["constraint_margins"][0]["kind"], "torque");
        assert_eq!(json["multistart"]["starts"], DEFAULT_LOCAL_STARTS);
        let statistics = ["value_evaluations", "gradient_evaluations", "evaluations", "iterations"];
        let statistics = [&statistics[..], &["wall_time_s", "total_wall_time_s", "seed", "max_evaluations"]].concat();
        assert_eq!(keys(&json["statistics"]), statistics);
        assert_eq!(
            keys(&json["verification"]),
            [
                "samples_per_period",
                "objective",
                "violation",
                "feasible",
                "worst_constraint",
                "worst_ray",
                "worst_time_s",
                "worst_margin",
                "worst_value",
                "worst_limit",
                "worst_unit",
                "peak_violation",
                "dense_samples_per_period",
                "dense_violation",
                "dense_worst_constraint",
                "dense_worst_ray",
                "dense_worst_time_s",
                "fine_samples_per_period",
                "fine_objective",
                "fine_objective_change"
            ]
        );
        assert!(result.succeeded());
        assert_eq!(json["verification"]["dense_samples_per_period"], 64 * 64);
        assert_eq!(json["verification"]["worst_unit"], "N m");
        assert!((result.objective - 0.986959).abs() < 1e-6, "{}", result.objective);
        assert_eq!(keys(&json["history"][0]), ["iteration", "objective", "violation", "step", "evaluations"]);

        // Limits at the samples only: the sampled optimum, which exceeds the torque limit
        // between samples (0.18 %), so it is not verified.
        let settings = OptimizeSettings::builder().starts(1).limit_mode(LimitMode::Sampled).build().unwrap();
        assert_eq!(settings.limit_mode(), LimitMode::Sampled);
        let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
        let json = serde_json::to_value(&result).unwrap();
        assert_eq!(keys(&json), [&KEYS[..], &["kkt_residual"]].concat());
        assert_eq!(json["limits"], "sampled");
        assert!((result.objective - 0.989870).abs() < 1e-6, "{}", result.objective);
        let v = result.verification.as_ref().unwrap();
        assert!(!v.feasible && !result.succeeded());
        assert!((0.0017..0.0019).contains(&v.violation), "{}", v.violation);
        assert!(v.dense.violation.unwrap() > 0.0017);
    }

    #[test]
    fn invalid_settings_are_refused_by_name() {
        let named = |builder: OptimizeSettingsBuilder| match builder.build() {
            Err(SolverError::InvalidSetting { setting, .. }) => setting,
            other => panic!("expected an invalid setting, got {other:?}"),
        };
        assert_eq!(named(OptimizeSettings::builder().starts(0)), "starts");
        assert_eq!(named(OptimizeSettings::builder().max_evaluations(0)), "max_evaluations");
        assert_eq!(named(OptimizeSettings::builder().start(vec![1.0, f64::NAN])), "start");
        // starts is checked first, as the CLI reports it.
        assert_eq!(named(OptimizeSettings::builder().starts(0).max_evaluations(0)), "starts");
        let settings = OptimizeSettings::builder().build().unwrap();
        assert!(matches!(settings.with_start(vec![f64::INFINITY]), Err(SolverError::InvalidSetting { .. })));
        let settings =
            OptimizeSettings::builder().solver(SolverKind::Pso).starts(3).max_evaluations(5).build().unwrap();
        assert_eq!(
            (settings.solver(), settings.starts(), settings.run().max_evaluations),
            (SolverKind::Pso, Some(3), 5)
        );
        assert_eq!(settings.starts_for(&two_ray()), 3);
        let nelder_mead = OptimizeSettings::builder().solver(SolverKind::NelderMead).build().unwrap();
        assert_eq!(nelder_mead.starts_for(&two_ray()), 1, "a global method gets one start");
    }

    #[test]
    fn non_finite_numbers_serialize_as_null() {
        let entry =
            HistoryEntry { iteration: 0, objective: f64::NAN, violation: f64::INFINITY, step: 0.5, evaluations: 1 };
        let json = serde_json::to_string(&entry).unwrap();
        assert_eq!(json, r#"{"iteration":0,"objective":null,"violation":null,"step":0.5,"evaluations":1}"#);
    }
}
