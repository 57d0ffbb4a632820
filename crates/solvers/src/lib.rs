//! finopt-solvers: gait optimizers (argmin- and clarabel-based), rayon sweeps and the
//! benchmark harness.
//!
//! Every solver implements [`Solver`]: it takes an [`NlpProblem`] (maximize an objective `f(x)`
//! subject to `c(x) ≤ 0` and bounds `l ≤ x ≤ u`; a fin's [`OptimizationProblem`] is one), a start
//! point and [`RunSettings`], and returns a [`SolverReport`]. Solvers see the problem only through
//! an [`Evaluator`], which counts evaluations, enforces the budget and keeps the best point by the
//! exact (true Coulomb sign) values. Every returned point is then verified by [`verify()`]: for fins,
//! re-evaluated at 4 × the samples per period with the true Coulomb sign.
//!
//! [`OptimizationProblem`]: finopt_problems::optimization::OptimizationProblem

pub mod analytic;
pub mod bench;
pub mod continuous;
pub mod multistart;
pub mod report;
pub mod solver;
pub mod verify;

pub use finopt_problems as problems;
pub use report::{EvaluationCounts, HistoryEntry, SolverReport, SolverStatus, Verification};
pub use verify::{VERIFICATION_FACTOR, verify};

use finopt_problems::nlp::{NlpProblem, NlpValues};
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

/// Settings every solver shares.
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
    /// Largest constraint value still called feasible. Default 1e-7 (constraints are scaled by
    /// their limits, so this is 1e-7 of a limit).
    pub feasibility_tolerance: f64,
}

impl Default for RunSettings {
    fn default() -> Self {
        Self { seed: 0, max_evaluations: 100_000, max_time: None, tolerance: 1e-8, feasibility_tolerance: 1e-7 }
    }
}

impl RunSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        let invalid = |setting: &str, reason: String| SolverError::InvalidSetting { setting: setting.into(), reason };
        if self.max_evaluations == 0 {
            return Err(invalid("max_evaluations", "must be ≥ 1".into()));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(invalid("tolerance", format!("must be a finite number > 0 (got {})", self.tolerance)));
        }
        if !(self.feasibility_tolerance.is_finite() && self.feasibility_tolerance >= 0.0) {
            return Err(invalid(
                "feasibility_tolerance",
                format!("must be a finite number ≥ 0 (got {})", self.feasibility_tolerance),
            ));
        }
        Ok(())
    }
}

/// Receives progress during a solve (the CLI draws a progress bar from it).
pub trait Observer {
    /// Called after each iteration with the latest history entry.
    fn on_iteration(&mut self, entry: &HistoryEntry);
}

/// An observer that ignores everything.
pub struct NoObserver;

impl Observer for NoObserver {
    fn on_iteration(&mut self, _entry: &HistoryEntry) {}
}

/// A gait optimizer.
pub trait Solver: Sync {
    /// The solver's name as the CLI spells it (`sqp`, `grid`, ...).
    fn name(&self) -> &'static str;

    /// Maximizes the problem's objective from `start` within the settings' budget. The report's
    /// point is the best one found (feasible first, then least violation); it is not yet
    /// verified (see [`solve_and_verify`]).
    fn solve(
        &self,
        problem: &dyn NlpProblem,
        start: &[f64],
        settings: &RunSettings,
        observer: &mut dyn Observer,
    ) -> Result<SolverReport, SolverError>;
}

/// Validates the settings and the start, runs a solver and verifies its point (for fins at 4 ×
/// the samples per period with the true sign).
pub fn solve_and_verify(
    solver: &dyn Solver,
    problem: &dyn NlpProblem,
    start: &[f64],
    settings: &RunSettings,
    observer: &mut dyn Observer,
) -> Result<SolverReport, SolverError> {
    settings.validate()?;
    if start.len() != problem.variable_count() {
        return Err(SolverError::InvalidSetting {
            setting: "start".into(),
            reason: format!("needs {} values (got {})", problem.variable_count(), start.len()),
        });
    }
    for (k, ((value, lower), upper)) in start.iter().zip(problem.lower_bounds()).zip(problem.upper_bounds()).enumerate()
    {
        if !(value.is_finite() && lower <= value && value <= upper) {
            return Err(SolverError::InvalidSetting {
                setting: "start".into(),
                reason: format!(
                    "{} = {value} is outside its bounds [{lower}, {upper}]",
                    problem.variable_names().get(k).map_or("variable", |s| s.as_str())
                ),
            });
        }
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
        Self { problem, settings, started: Instant::now(), counts: EvaluationCounts::default(), best: None }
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
        let values = self.problem.values(x);
        self.record(x, &values);
        values
    }

    /// Values and derivatives of the differentiable model at `x`, counted as one gradient
    /// evaluation. They do not update the best point (call [`Evaluator::values`] for that, or
    /// [`Evaluator::consider`] with exact values).
    pub fn derivatives(&mut self, x: &[f64]) -> NlpValues {
        self.counts.gradients += 1;
        self.problem.derivatives(x)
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

    /// Whether the evaluation or time budget is spent (the status to report, if so).
    pub fn budget_spent(&self) -> Option<SolverStatus> {
        if self.counts.values + self.counts.gradients >= self.settings.max_evaluations {
            return Some(SolverStatus::MaxEvaluations);
        }
        match self.settings.max_time {
            Some(limit) if self.started.elapsed() >= limit => Some(SolverStatus::MaxTime),
            _ => None,
        }
    }

    /// The best point so far.
    pub fn best(&self) -> Option<&BestPoint> {
        self.best.as_ref()
    }

    /// Builds the report from the best point, the status and the history. A run that ends on
    /// an infeasible best point is reported as [`SolverStatus::Infeasible`] whatever `status` says
    /// (except a numerical error).
    pub fn report(&self, solver: &str, status: SolverStatus, history: Vec<HistoryEntry>) -> SolverReport {
        let (x, objective, violation) = match &self.best {
            Some(best) => (best.x.clone(), best.objective, best.violation),
            None => (self.problem.start_point().to_vec(), f64::NAN, f64::INFINITY),
        };
        let status = if violation > self.settings.feasibility_tolerance && status != SolverStatus::NumericalError {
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
