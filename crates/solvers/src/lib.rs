//! finopt-solvers: gait optimizers (argmin- and clarabel-based), rayon sweeps and the
//! benchmark harness.
//!
//! Every solver implements [`Solver`]: it takes an [`OptimizationProblem`] (maximize an objective
//! `f(x)` subject to `c(x) ≤ 0` and bounds `l ≤ x ≤ u`), a start point and [`RunSettings`], and
//! returns a [`SolverReport`]. Solvers see the problem only through an [`Evaluator`], which counts
//! evaluations and enforces the budget. Every returned point is then verified by
//! [`verify`]: re-evaluated at 4 × the samples per period with the true Coulomb sign.

pub mod report;
pub mod verify;

pub use finopt_problems as problems;
pub use report::{EvaluationCounts, HistoryEntry, SolverReport, SolverStatus, Verification};
pub use verify::{VERIFICATION_FACTOR, verify};

use finopt_problems::optimization::{Evaluation, EvaluationRequest, Friction, OptimizationProblem};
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
        problem: &OptimizationProblem,
        start: &[f64],
        settings: &RunSettings,
        observer: &mut dyn Observer,
    ) -> Result<SolverReport, SolverError>;
}

/// Runs a solver and verifies its point at 4 × the samples per period with the true sign.
pub fn solve_and_verify(
    solver: &dyn Solver,
    problem: &OptimizationProblem,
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
    let mut report = solver.solve(problem, start, settings, observer)?;
    report.verification = Some(verify(problem, &report.x, settings.feasibility_tolerance));
    Ok(report)
}

/// The problem as solvers see it: counted evaluations, the budget, and the best point so far.
///
/// Objective values here are to be MAXIMIZED, as in the problem; `c ≤ 0` is feasible.
pub struct Evaluator<'a> {
    problem: &'a OptimizationProblem,
    settings: &'a RunSettings,
    started: Instant,
    counts: EvaluationCounts,
    best: Option<(Vec<f64>, f64, f64)>,
}

impl<'a> Evaluator<'a> {
    /// Starts the clock and the counters.
    pub fn new(problem: &'a OptimizationProblem, settings: &'a RunSettings) -> Self {
        Self { problem, settings, started: Instant::now(), counts: EvaluationCounts::default(), best: None }
    }

    /// The problem.
    pub fn problem(&self) -> &'a OptimizationProblem {
        self.problem
    }

    /// The settings.
    pub fn settings(&self) -> &'a RunSettings {
        self.settings
    }

    /// Values at `x` (true Coulomb sign), counted as one evaluation.
    pub fn values(&mut self, x: &[f64]) -> Evaluation {
        self.counts.values += 1;
        let evaluation = self.problem.evaluate(x, &EvaluationRequest::values());
        self.record(x, &evaluation);
        evaluation
    }

    /// Values and derivatives at `x` with the smoothed Coulomb friction, counted as one
    /// gradient evaluation. The best point is tracked with the true-sign values, so a
    /// true-sign evaluation is made as well (and counted).
    pub fn derivatives(&mut self, x: &[f64]) -> Evaluation {
        self.counts.gradients += 1;
        let evaluation = self.problem.evaluate(x, &EvaluationRequest::derivatives());
        self.record_with_friction(x, &evaluation, Friction::Smoothed);
        evaluation
    }

    fn record_with_friction(&mut self, x: &[f64], evaluation: &Evaluation, friction: Friction) {
        match friction {
            Friction::True => self.record(x, evaluation),
            Friction::Smoothed => {
                // Smoothed friction changes torques by at most k_c: only the true-sign values
                // may decide the best point.
                let true_values = self.problem.evaluate(x, &EvaluationRequest::values());
                self.counts.values += 1;
                self.record(x, &true_values);
            }
        }
    }

    fn record(&mut self, x: &[f64], evaluation: &Evaluation) {
        let violation = evaluation.violation();
        let objective = evaluation.objective;
        if !objective.is_finite() {
            return;
        }
        let tolerance = self.settings.feasibility_tolerance;
        let better = match &self.best {
            None => true,
            Some((_, best_objective, best_violation)) => {
                let (feasible, best_feasible) = (violation <= tolerance, *best_violation <= tolerance);
                match (feasible, best_feasible) {
                    (true, false) => true,
                    (false, true) => false,
                    (true, true) => objective > *best_objective,
                    (false, false) => violation < *best_violation,
                }
            }
        };
        if better {
            self.best = Some((x.to_vec(), objective, violation));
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

    /// The best point so far: `(x, objective, violation)` (feasible first, then least violation).
    pub fn best(&self) -> Option<&(Vec<f64>, f64, f64)> {
        self.best.as_ref()
    }

    /// Builds the report from the best point, the status and the history.
    pub fn report(&self, solver: &str, status: SolverStatus, history: Vec<HistoryEntry>) -> SolverReport {
        let (x, objective, violation) = match &self.best {
            Some((x, objective, violation)) => (x.clone(), *objective, *violation),
            None => (self.problem.start.clone(), f64::NAN, f64::INFINITY),
        };
        let status = if status == SolverStatus::Converged && violation > self.settings.feasibility_tolerance {
            SolverStatus::Infeasible
        } else {
            status
        };
        SolverReport {
            solver: solver.to_string(),
            problem: self.problem.name.clone(),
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

/// Projects `x` onto the bounds.
pub fn clamp_to_bounds(problem: &OptimizationProblem, x: &mut [f64]) {
    for ((value, lower), upper) in x.iter_mut().zip(&problem.lower).zip(&problem.upper) {
        *value = value.clamp(*lower, *upper);
    }
}
