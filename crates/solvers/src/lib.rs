//! finopt-solvers: gait optimizers, the drivers that run them, and the benchmark harness.
//!
//! Every solver implements [`Solver`]: it takes an [`NlpProblem`] (maximize an objective `f(x)`
//! subject to `c(x) ≤ 0` and bounds `l ≤ x ≤ u`; a fin's [`OptimizationProblem`] is one), a start
//! point and [`RunSettings`], and returns a [`SolverReport`]. The solvers are SQP with clarabel QPs
//! ([`solver::sqp`]), L-BFGS in an augmented Lagrangian ([`solver::lbfgs_al`], argmin), Nelder–Mead
//! with an exact penalty ([`solver::nelder_mead`], argmin), particle swarm ([`solver::pso`]) and
//! exhaustive grid search ([`solver::grid`]); [`SolverKind`] names them. [`Solver::solve`] checks the
//! settings and the start once for all of them ([`SolveStart`]); solvers see the problem only
//! through an [`Evaluator`], which counts evaluations, enforces the budget and keeps the best point
//! by the exact (true Coulomb sign) values. Each solver is a state machine
//! ([`executor::IterativeSolver`]: `init`, `next_iter`, `terminate`) run by the one loop of
//! [`executor::execute`], which alone handles the budget, the iteration limit, the history, the
//! observer and the status. Every returned point is then verified by [`verify()`]:
//! for fins, with the true Coulomb sign, every limit at every instant by the located peaks of each
//! limited quantity and independently on a dense grid of [`verify::DENSE_FACTOR`] × the samples.
//!
//! Around the solvers: [`multistart`](mod@multistart) runs one from several seeded starts in
//! parallel (rayon), [`optimize`] is the `finopt optimize` driver (its start-count policy, the
//! limit mode, multi-start, and the result document with the optimum's thrust,
//! power, torques and constraint margins), and [`bench`](mod@bench) benchmarks solvers on problems
//! with a Dolan–Moré performance profile.
//!
//! [`OptimizationProblem`]: finopt_problems::optimization::OptimizationProblem

pub mod analytic;
pub mod bench;
pub(crate) mod check;
pub mod executor;
pub mod kkt;
pub mod map;
pub mod multistart;
pub mod optimize;
pub mod report;
pub mod scaling;
pub mod solver;
pub mod verify;

pub use finopt_problems as problems;
pub use report::{
    EvaluationCounts, HistoryEntry, KktResidual, SolverReport, SolverStatus, Verification, finite_or_null,
};
pub use solver::{SolverKind, UnknownSolver};
pub use verify::{DENSE_FACTOR, FINE_OBJECTIVE_FACTOR, verify};

use finopt_problems::nlp::{NlpProblem, NlpValues, NlpWorkspace};
use std::time::{Duration, Instant};

/// Why a solver could not run at all (as opposed to a run that ends without success, which is a
/// [`SolverStatus`] in the report).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A setting is out of range; names the setting.
    #[error("{setting}: {reason}")]
    InvalidSetting {
        /// The setting's name, e.g. `max_evaluations`.
        setting: String,
        /// Why.
        reason: String,
    },
    /// The solver cannot handle this problem (e.g. grid search on 48 variables).
    #[error("{solver} cannot solve {problem}: {reason}")]
    Unsupported {
        /// The solver.
        solver: String,
        /// The problem.
        problem: String,
        /// Why.
        reason: String,
    },
}

/// Settings every solver shares. [`RunSettings::builder`] checks them when they are built;
/// [`Default`] is valid.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    /// Seed of every random choice. Default 0. The same seed gives the same result, with one
    /// thread or many.
    pub seed: u64,
    /// Budget of point evaluations (values, with or without derivatives). Default 100,000.
    pub max_evaluations: usize,
    /// Budget of wall time. Default: none.
    pub max_time: Option<Duration>,
    /// Convergence tolerance (KKT residual for gradient solvers, simplex or swarm spread for
    /// derivative-free ones), relative. Default 1e-8.
    pub tolerance: f64,
    /// Largest constraint value still called feasible. Default
    /// [`FEASIBILITY_TOLERANCE`](finopt_problems::constraints::FEASIBILITY_TOLERANCE), 1e-7
    /// (constraints are scaled by their limits, so this is 1e-7 of a limit).
    pub feasibility_tolerance: f64,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self {
            seed: 0,
            max_evaluations: 100_000,
            max_time: None,
            tolerance: 1e-8,
            feasibility_tolerance: finopt_problems::constraints::FEASIBILITY_TOLERANCE,
        }
    }
}

impl RunSettings {
    /// A builder starting from the defaults: `RunSettings::builder().seed(3).build()?`.
    pub fn builder() -> RunSettingsBuilder {
        RunSettingsBuilder { settings: Self::default() }
    }

    /// Checks the settings; the error names the setting. [`RunSettings::builder`] calls it, and so
    /// does [`Solver::solve`] (the fields are public, so settings can be written by hand).
    pub fn validate(&self) -> Result<(), SolverError> {
        check::at_least_one("max_evaluations", self.max_evaluations)?;
        check::positive("tolerance", self.tolerance)?;
        check::non_negative("feasibility_tolerance", self.feasibility_tolerance)
    }
}

/// Builds checked [`RunSettings`]; every setting not given keeps its default.
#[derive(Clone, Debug, Default)]
pub struct RunSettingsBuilder {
    settings: RunSettings,
}

impl RunSettingsBuilder {
    /// Sets [`RunSettings::seed`].
    pub fn seed(mut self, seed: u64) -> Self {
        self.settings.seed = seed;
        self
    }

    /// Sets [`RunSettings::max_evaluations`].
    pub fn max_evaluations(mut self, max_evaluations: usize) -> Self {
        self.settings.max_evaluations = max_evaluations;
        self
    }

    /// Sets [`RunSettings::max_time`].
    pub fn max_time(mut self, max_time: impl Into<Option<Duration>>) -> Self {
        self.settings.max_time = max_time.into();
        self
    }

    /// Sets [`RunSettings::tolerance`].
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.settings.tolerance = tolerance;
        self
    }

    /// Sets [`RunSettings::feasibility_tolerance`].
    pub fn feasibility_tolerance(mut self, feasibility_tolerance: f64) -> Self {
        self.settings.feasibility_tolerance = feasibility_tolerance;
        self
    }

    /// The settings, or an error naming the first one out of range.
    pub fn build(self) -> Result<RunSettings, SolverError> {
        self.settings.validate()?;
        Ok(self.settings)
    }
}

/// Receives progress during a solve (the CLI draws a progress bar from it) and may stop it.
pub trait Observer {
    /// Called after each iteration with the latest history entry.
    fn on_iteration(&mut self, entry: &HistoryEntry);

    /// Whether the solve should stop now (checked after each iteration; the solver then ends
    /// with [`SolverStatus::Stopped`] and its best point so far). Default: never.
    fn stop_requested(&self) -> bool {
        false
    }

    /// For a multi-start run, whose starts run in parallel unobserved: called as each start
    /// ends, from any thread, with (starts done, starts in all). Default: none.
    fn starts_progress(&self) -> Option<&(dyn Fn(usize, usize) + Sync)> {
        None
    }

    /// For a multi-start run: an observer of every start's iterations, shared by the threads
    /// that run them, which may also stop them all. Default: none (the starts run unobserved).
    fn starts_observer(&self) -> Option<&dyn StartsObserver> {
        None
    }

    /// A flag that, once set (by a signal handler, another thread), stops the solve as
    /// [`Observer::stop_requested`] does, but seen within an iteration too: between the
    /// evaluations of a batch (a grid level), not only after the iteration. Default: none.
    fn stop_flag(&self) -> Option<StopFlag> {
        None
    }
}

/// A stop flag shared with the thread or signal handler that sets it ([`Observer::stop_flag`]).
pub type StopFlag = std::sync::Arc<std::sync::atomic::AtomicBool>;

/// Observes the parallel starts of a multi-start run: each start's iterations, tagged with its
/// index, from the thread that runs it; a stop request ends every start.
pub trait StartsObserver: Sync {
    /// Called after each iteration of start `start` with its latest history entry.
    fn on_iteration(&self, start: usize, entry: &HistoryEntry);

    /// Whether every start should stop now. Default: never.
    fn stop_requested(&self) -> bool {
        false
    }

    /// [`Observer::stop_flag`] of every start. Default: none.
    fn stop_flag(&self) -> Option<StopFlag> {
        None
    }
}

/// One start's [`Observer`] of a [`StartsObserver`].
pub(crate) struct StartObserver<'a> {
    /// The start's index.
    pub start: usize,
    /// The shared observer.
    pub shared: &'a dyn StartsObserver,
}

impl Observer for StartObserver<'_> {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        self.shared.on_iteration(self.start, entry);
    }

    fn stop_requested(&self) -> bool {
        self.shared.stop_requested()
    }

    fn stop_flag(&self) -> Option<StopFlag> {
        self.shared.stop_flag()
    }
}

/// Forwards iterations to the caller's observer and records a stop request where the
/// [`Evaluator`]'s budget check sees it.
struct StopWatch<'o> {
    inner: &'o mut dyn Observer,
    stop: std::rc::Rc<std::cell::Cell<bool>>,
}

impl Observer for StopWatch<'_> {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        self.inner.on_iteration(entry);
        if self.inner.stop_requested() {
            self.stop.set(true);
        }
    }

    fn stop_flag(&self) -> Option<StopFlag> {
        self.inner.stop_flag()
    }
}

/// An observer that ignores everything.
pub struct NoObserver;

impl Observer for NoObserver {
    fn on_iteration(&mut self, _entry: &HistoryEntry) {}
}

/// A gait optimizer.
///
/// Implementors provide [`Solver::check_settings`] and [`Solver::run`]; [`Solver::solve`] does
/// what every solver needs first, once: it checks the solver's settings and the run settings,
/// checks the start's length, projects it onto the bounds and starts the [`Evaluator`].
pub trait Solver: Sync {
    /// The solver's name as the CLI spells it (`sqp`, `grid`, ...).
    fn name(&self) -> &'static str;

    /// Checks the solver's own settings; the error names the setting.
    fn check_settings(&self) -> Result<(), SolverError>;

    /// Whether the solver can take `problem` at all (e.g. a grid search's dimension), checked
    /// before any work, so that a study refuses a cell it could not run before its first cell;
    /// the reason otherwise. Default: every problem.
    fn supports(&self, problem: &dyn NlpProblem) -> Result<(), String> {
        let _ = problem;
        Ok(())
    }

    /// Runs the solver from a checked start (see [`Solver::solve`]).
    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError>;

    /// Maximizes the problem's objective from `start` within the settings' budget. The report's
    /// point is the best one found (feasible first, then least violation); it is not yet
    /// verified (see [`solve_and_verify`]).
    fn solve(
        &self,
        problem: &dyn NlpProblem,
        start: &[f64],
        settings: &RunSettings,
        observer: &mut dyn Observer,
    ) -> Result<SolverReport, SolverError> {
        self.check_settings()?;
        let mut start = SolveStart::new(self.name(), problem, start, settings)?;
        start.evaluator.stop_flag = observer.stop_flag();
        let mut watch = StopWatch { inner: observer, stop: start.evaluator.stop.clone() };
        self.run(start, &mut watch)
    }
}

/// What every solve starts from: the problem, the checked settings, the start projected onto the
/// bounds and a fresh [`Evaluator`]. Made by [`Solver::solve`] only.
pub struct SolveStart<'a> {
    /// The solver's name.
    pub solver: &'static str,
    /// The problem.
    pub problem: &'a dyn NlpProblem,
    /// The run settings (checked).
    pub settings: &'a RunSettings,
    /// The start, of the problem's length and projected onto its bounds.
    pub x0: Vec<f64>,
    /// The evaluator, its clock and counters just started.
    pub evaluator: Evaluator<'a>,
}

impl<'a> SolveStart<'a> {
    /// Checks the run settings and the start's length, projects the start onto the bounds.
    fn new(
        solver: &'static str,
        problem: &'a dyn NlpProblem,
        start: &[f64],
        settings: &'a RunSettings,
    ) -> Result<Self, SolverError> {
        settings.validate()?;
        check_start_length(problem, start)?;
        let mut x0 = start.to_vec();
        clamp_to_bounds(problem, &mut x0);
        Ok(Self { solver, problem, settings, x0, evaluator: Evaluator::new(problem, settings) })
    }

    /// The error saying that this solver cannot take this problem, and why.
    pub fn unsupported(&self, reason: impl Into<String>) -> SolverError {
        SolverError::Unsupported {
            solver: self.solver.into(),
            problem: self.problem.name().into(),
            reason: reason.into(),
        }
    }

    /// The width of every variable's bounds, or the error that this solver needs finite bounds
    /// (`need` says why, e.g. `grid search needs finite bounds`).
    pub fn finite_ranges(&self, need: &str) -> Result<Vec<f64>, SolverError> {
        finite_bound_ranges(self.problem).map_err(|reason| self.unsupported(format!("{need}; {reason}")))
    }

    /// Refuses a problem without variables (for solvers that spread points over the box).
    pub fn require_variables(&self) -> Result<(), SolverError> {
        if self.problem.variable_count() == 0 { Err(self.unsupported("the problem has no variables")) } else { Ok(()) }
    }
}

/// Refuses a start of another length than the problem's variables.
fn check_start_length(problem: &dyn NlpProblem, start: &[f64]) -> Result<(), SolverError> {
    if start.len() == problem.variable_count() {
        Ok(())
    } else {
        Err(check::invalid("start", format!("needs {} values (got {})", problem.variable_count(), start.len())))
    }
}

/// The index of the first value of `x` that is not finite or lies outside its bounds, if any.
pub fn first_out_of_bounds(problem: &dyn NlpProblem, x: &[f64]) -> Option<usize> {
    let bounds = problem.lower_bounds().iter().zip(problem.upper_bounds());
    x.iter().zip(bounds).position(|(value, (lower, upper))| !(value.is_finite() && lower <= value && value <= upper))
}

/// Checks that the start lies inside the bounds (not only that [`Solver::solve`] can project it
/// there), runs a solver and verifies its point ([`verify()`]: for fins, at every instant with the
/// true sign).
pub fn solve_and_verify(
    solver: &dyn Solver,
    problem: &dyn NlpProblem,
    start: &[f64],
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> Result<SolverReport, SolverError> {
    if let Some(k) = first_out_of_bounds(problem, start) {
        let (value, lower, upper) = (start[k], problem.lower_bounds()[k], problem.upper_bounds()[k]);
        return Err(check::invalid(
            "start",
            format!(
                "{} = {value} is outside its bounds [{lower}, {upper}]",
                problem.variable_names().get(k).map_or("variable", |s| s.as_str())
            ),
        ));
    }
    let mut report = solver.solve(problem, start, settings, observer)?;
    report.verification = Some(verify(problem, &report.x, settings.feasibility_tolerance));
    Ok(report)
}

/// The problem as solvers see it: counted evaluations, the budget, and the best point so far.
///
/// Objective values here are to be MAXIMIZED, as in the problem; `c ≤ 0` is feasible. The best
/// point is judged by exact values only ([`NlpProblem::values`]).
pub struct Evaluator<'a> {
    problem: &'a dyn NlpProblem,
    settings: &'a RunSettings,
    started: Instant,
    counts: EvaluationCounts,
    best: Option<BestPoint>,
    /// Set when the observer asked the solve to stop.
    stop: std::rc::Rc<std::cell::Cell<bool>>,
    /// The observer's [`Observer::stop_flag`], looked at by [`Evaluator::budget_spent`].
    stop_flag: Option<StopFlag>,
    /// The problem's scratch for this solve's evaluations.
    workspace: NlpWorkspace,
}

/// The best point an [`Evaluator`] has seen.
#[derive(Clone, Debug, PartialEq)]
pub struct BestPoint {
    /// The point.
    pub x: Vec<f64>,
    /// Its exact objective.
    pub objective: f64,
    /// Its exact largest violation.
    pub violation: f64,
}

impl<'a> Evaluator<'a> {
    /// Starts the clock and the counters.
    pub fn new(problem: &'a dyn NlpProblem, settings: &'a RunSettings) -> Self {
        Self {
            problem,
            settings,
            started: Instant::now(),
            counts: EvaluationCounts::default(),
            best: None,
            stop: Default::default(),
            stop_flag: None,
            workspace: problem.create_workspace(),
        }
    }

    /// The problem.
    pub fn problem(&self) -> &'a dyn NlpProblem {
        self.problem
    }

    /// The settings.
    pub fn settings(&self) -> &'a RunSettings {
        self.settings
    }

    /// Exact values at `x`, counted as one evaluation; updates the best point.
    pub fn values(&mut self, x: &[f64]) -> NlpValues {
        self.counts.values += 1;
        let values = self.problem.values_in(x, &mut self.workspace);
        self.record(x, &values);
        values
    }

    /// Values and derivatives of the differentiable model at `x`, counted as one gradient
    /// evaluation. They do not update the best point (call [`Evaluator::values`] for that, or
    /// [`Evaluator::consider`] with exact values).
    pub fn derivatives(&mut self, x: &[f64]) -> NlpValues {
        self.counts.gradients += 1;
        self.problem.derivatives_in(x, &mut self.workspace)
    }

    /// Offers exact values computed elsewhere (e.g. in parallel) for the best point, and counts
    /// them as one evaluation.
    pub fn consider(&mut self, x: &[f64], values: &NlpValues) {
        self.counts.values += 1;
        self.record(x, values);
    }

    /// Whether `a` (objective, violation) is better than `b` under the feasibility rules:
    /// feasible beats infeasible; between feasible, higher objective; between infeasible, lower
    /// violation.
    pub fn is_better(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let tolerance = self.settings.feasibility_tolerance;
        let (a_feasible, b_feasible) = (a.1 <= tolerance, b.1 <= tolerance);
        match (a_feasible, b_feasible) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => a.0 > b.0,
            (false, false) => a.1 < b.1,
        }
    }

    fn record(&mut self, x: &[f64], values: &NlpValues) {
        let violation = values.violation();
        let objective = values.objective;
        if !objective.is_finite() || !violation.is_finite() {
            return;
        }
        let better = match &self.best {
            None => true,
            Some(best) => self.is_better((objective, violation), (best.objective, best.violation)),
        };
        if better {
            self.best = Some(BestPoint { x: x.to_vec(), objective, violation });
        }
    }

    /// Evaluations so far.
    pub fn counts(&self) -> EvaluationCounts {
        self.counts
    }

    /// Wall time since the evaluator was made.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// Whether the evaluation or time budget is spent, or the observer asked to stop (the status
    /// to report, if so).
    pub fn budget_spent(&self) -> Option<SolverStatus> {
        if self.stop.get() || self.stop_flag_set() {
            return Some(SolverStatus::Stopped);
        }
        if self.counts.values + self.counts.gradients >= self.settings.max_evaluations {
            return Some(SolverStatus::MaxEvaluations);
        }
        match self.settings.max_time {
            Some(limit) if self.started.elapsed() >= limit => Some(SolverStatus::MaxTime),
            _ => None,
        }
    }

    /// Whether the observer's [`Observer::stop_flag`] is set (cheap: one atomic load; solvers
    /// that evaluate batches look at it between the batch's evaluations).
    pub fn stop_flag_set(&self) -> bool {
        finopt_numerics::stop_requested(self.stop_flag())
    }

    /// The observer's [`Observer::stop_flag`], for evaluations on other threads.
    pub fn stop_flag(&self) -> Option<&std::sync::atomic::AtomicBool> {
        self.stop_flag.as_deref()
    }

    /// The best point so far.
    pub fn best(&self) -> Option<&BestPoint> {
        self.best.as_ref()
    }

    /// Builds the report from the best point, the status and the history. A run that ends on
    /// an infeasible best point is reported as [`SolverStatus::Infeasible`] whatever `status` says
    /// (except a numerical error or a stop the observer asked for).
    pub fn report(&self, solver: &str, status: SolverStatus, history: Vec<HistoryEntry>) -> SolverReport {
        let (x, objective, violation) = match &self.best {
            Some(best) => (best.x.clone(), best.objective, best.violation),
            None => (self.problem.start_point().to_vec(), f64::NAN, f64::INFINITY),
        };
        let status = if violation > self.settings.feasibility_tolerance
            && !matches!(status, SolverStatus::NumericalError | SolverStatus::Stopped)
        {
            SolverStatus::Infeasible
        } else {
            status
        };
        SolverReport {
            solver: solver.to_string(),
            problem: self.problem.name().to_string(),
            status,
            x,
            objective,
            violation,
            counts: self.counts,
            wall_time_s: self.started.elapsed().as_secs_f64(),
            history,
            verification: None,
            kkt: None,
        }
    }
}

/// The width `upper − lower` of every variable's bounds, or a reason naming the first variable
/// whose bounds are not finite (solvers that spread points over the box need finite bounds).
pub fn finite_bound_ranges(problem: &dyn NlpProblem) -> Result<Vec<f64>, String> {
    let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
    (0..problem.variable_count())
        .map(|k| {
            if lower[k].is_finite() && upper[k].is_finite() && lower[k] <= upper[k] {
                Ok(upper[k] - lower[k])
            } else {
                Err(format!(
                    "{} has [{}, {}]",
                    problem.variable_names().get(k).map_or("a variable", |s| s.as_str()),
                    lower[k],
                    upper[k]
                ))
            }
        })
        .collect()
}

/// Projects `x` onto the problem's bounds.
pub fn clamp_to_bounds(problem: &dyn NlpProblem, x: &mut [f64]) {
    for ((value, lower), upper) in x.iter_mut().zip(problem.lower_bounds()).zip(problem.upper_bounds()) {
        *value = value.clamp(*lower, *upper);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_settings_are_checked_when_built() {
        assert_eq!(RunSettings::builder().build(), Ok(RunSettings::default()));
        let built = RunSettings::builder().seed(3).max_evaluations(50).max_time(Duration::from_secs(1)).build();
        assert_eq!(built.map(|s| (s.seed, s.max_evaluations, s.max_time)), Ok((3, 50, Some(Duration::from_secs(1)))));
        for (builder, name) in [
            (RunSettings::builder().max_evaluations(0), "max_evaluations"),
            (RunSettings::builder().tolerance(0.0), "tolerance"),
            (RunSettings::builder().feasibility_tolerance(f64::NAN), "feasibility_tolerance"),
        ] {
            assert!(matches!(builder.build(), Err(SolverError::InvalidSetting { setting, .. }) if setting == name));
        }
    }
}
