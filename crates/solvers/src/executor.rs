//! The one loop every solver runs in (argmin's `Executor`): a solver is a state machine with
//! [`IterativeSolver::init`], [`IterativeSolver::next_iter`] and [`IterativeSolver::terminate`],
//! and [`execute`] owns what is the same for all of them: the budget (evaluations, time, a stop
//! the observer asked for), the iteration limit, the history, the observer's calls and the status.
//!
//! The loop, after `init`:
//!
//! ```text
//! loop {
//!     terminate(state)        → the solver's own stop (converged, stalled, ...)
//!     evaluator.budget_spent() → max-evaluations, max-time, stopped
//!     iterations done = max   → max-iterations
//!     next_iter(state)        → Ok(progress): recorded as the next history entry, observed
//!                               Err(status): the solve ends now, nothing recorded
//! }
//! ```
//!
//! History entries are numbered in order from 0; `init` may record the start as entry 0.

use crate::{Evaluator, HistoryEntry, Observer, SolveStart, Solver, SolverReport, SolverStatus};
use finopt_problems::nlp::NlpProblem;

/// What an iteration leaves for the history: the objective and largest violation the solver
/// reports at this point and the length of its step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// The objective (maximized).
    pub objective: f64,
    /// The largest constraint violation.
    pub violation: f64,
    /// The step's length (the solver says in which measure).
    pub step: f64,
}

/// How a solver's start went.
pub enum Started<S> {
    /// Iterations follow from `state`; `progress`, if any, is recorded as entry 0.
    Running {
        /// The solver's state.
        state: S,
        /// The start's entry.
        progress: Option<Progress>,
    },
    /// The solve ends at once with `status` (after recording `progress` as entry 0, if any).
    Ended {
        /// The status.
        status: SolverStatus,
        /// The start's entry.
        progress: Option<Progress>,
    },
}

/// A solver as a state machine, run by [`execute`] (its [`Solver::run`] is `execute(self, ...)`).
pub trait IterativeSolver: Solver {
    /// Everything the solver carries from one iteration to the next.
    type State;

    /// The largest number of [`IterativeSolver::next_iter`] calls.
    fn max_iterations(&self) -> usize;

    /// The state at the start point `x0` (in the bounds).
    fn init(&self, evaluator: &mut Evaluator<'_>, x0: Vec<f64>) -> Started<Self::State>;

    /// One iteration: its progress, or the status the solve ends with now.
    fn next_iter(&self, state: &mut Self::State, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus>;

    /// Checked before every iteration (after the start and after each recorded one): the status
    /// the solver's own stopping rules end the solve with, if they do. Default: none.
    fn terminate(&self, state: &mut Self::State) -> Option<SolverStatus> {
        let _ = state;
        None
    }

    /// Completes the report after the loop (e.g. with a KKT residual). Default: nothing.
    fn finish(&self, state: Self::State, problem: &dyn NlpProblem, report: &mut SolverReport) {
        let _ = (state, problem, report);
    }
}

/// Runs `solver` from `start` to its end: the one loop, the one place where the budget, the
/// iteration limit, the history, the observer and the status are handled.
pub fn execute<S: IterativeSolver>(solver: &S, start: SolveStart<'_>, observer: &mut dyn Observer) -> SolverReport {
    let SolveStart { problem, x0, mut evaluator, .. } = start;
    let mut history = Vec::new();
    let mut record = |progress: Progress, evaluator: &Evaluator<'_>, history: &mut Vec<HistoryEntry>| {
        let counts = evaluator.counts();
        let entry = HistoryEntry {
            iteration: history.len(),
            objective: progress.objective,
            violation: progress.violation,
            step: progress.step,
            evaluations: counts.values + counts.gradients,
        };
        observer.on_iteration(&entry);
        history.push(entry);
    };
    let mut state = match solver.init(&mut evaluator, x0) {
        Started::Ended { status, progress } => {
            if let Some(progress) = progress {
                record(progress, &evaluator, &mut history);
            }
            return evaluator.report(solver.name(), status, history);
        }
        Started::Running { state, progress } => {
            if let Some(progress) = progress {
                record(progress, &evaluator, &mut history);
            }
            state
        }
    };
    let mut iterations = 0;
    let status = loop {
        if let Some(status) = solver.terminate(&mut state) {
            break status;
        }
        if let Some(spent) = evaluator.budget_spent() {
            break spent;
        }
        if iterations == solver.max_iterations() {
            break SolverStatus::MaxIterations;
        }
        iterations += 1;
        match solver.next_iter(&mut state, &mut evaluator) {
            Ok(progress) => record(progress, &evaluator, &mut history),
            Err(status) => break status,
        }
    };
    let mut report = evaluator.report(solver.name(), status, history);
    solver.finish(state, problem, &mut report);
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoObserver, RunSettings, SolverError};

    /// A solver that walks x₀ toward 0 by halves, one evaluation per step, and says it has
    /// converged after `converge_after` steps; `fail_at` ends the solve with a numerical error.
    struct Halving {
        converge_after: usize,
        fail_at: Option<usize>,
        max_iterations: usize,
    }

    impl Solver for Halving {
        fn name(&self) -> &'static str {
            "halving"
        }

        fn check_settings(&self) -> Result<(), SolverError> {
            Ok(())
        }

        fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
            Ok(execute(self, start, observer))
        }
    }

    impl IterativeSolver for Halving {
        type State = (Vec<f64>, usize);

        fn max_iterations(&self) -> usize {
            self.max_iterations
        }

        fn init(&self, evaluator: &mut Evaluator<'_>, x0: Vec<f64>) -> Started<Self::State> {
            let values = evaluator.values(&x0);
            let progress = Progress { objective: values.objective, violation: values.violation(), step: 0.0 };
            Started::Running { state: (x0, 0), progress: Some(progress) }
        }

        fn next_iter(&self, state: &mut Self::State, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus> {
            state.1 += 1;
            if self.fail_at == Some(state.1) {
                return Err(SolverStatus::NumericalError);
            }
            let step = state.0.iter().fold(0.0f64, |m, v| m.max(0.5 * v.abs()));
            state.0.iter_mut().for_each(|v| *v *= 0.5);
            let values = evaluator.values(&state.0);
            Ok(Progress { objective: values.objective, violation: values.violation(), step })
        }

        fn terminate(&self, state: &mut Self::State) -> Option<SolverStatus> {
            (state.1 >= self.converge_after).then_some(SolverStatus::Converged)
        }
    }

    /// Status, the entries' iteration numbers and evaluation counts of one solve.
    fn solve(solver: &Halving, max_evaluations: usize) -> (SolverStatus, Vec<usize>, Vec<usize>) {
        let problem = crate::analytic::quadratic_at_bound();
        let settings = RunSettings::builder().max_evaluations(max_evaluations).build().unwrap();
        let start = problem.start_point().to_vec();
        let report = solver.solve(&problem, &start, &settings, &mut NoObserver).unwrap();
        let iterations = report.history.iter().map(|e| e.iteration).collect();
        let evaluations = report.history.iter().map(|e| e.evaluations).collect();
        (report.status, iterations, evaluations)
    }

    #[test]
    fn the_executor_numbers_entries_and_applies_the_stops_in_their_order() {
        let converging = Halving { converge_after: 3, fail_at: None, max_iterations: 10 };
        assert_eq!(solve(&converging, 100), (SolverStatus::Converged, vec![0, 1, 2, 3], vec![1, 2, 3, 4]));
        // The solver's own stop comes before the budget, the budget before the iteration limit.
        assert_eq!(solve(&converging, 4).0, SolverStatus::Converged);
        assert_eq!(solve(&converging, 3), (SolverStatus::MaxEvaluations, vec![0, 1, 2], vec![1, 2, 3]));
        let limited = Halving { converge_after: 99, fail_at: None, max_iterations: 2 };
        assert_eq!(solve(&limited, 100), (SolverStatus::MaxIterations, vec![0, 1, 2], vec![1, 2, 3]));
        assert_eq!(solve(&limited, 3).0, SolverStatus::MaxEvaluations);
        // An iteration that fails ends the solve without an entry.
        let failing = Halving { converge_after: 99, fail_at: Some(2), max_iterations: 10 };
        assert_eq!(solve(&failing, 100), (SolverStatus::NumericalError, vec![0, 1], vec![1, 2]));
    }
}
