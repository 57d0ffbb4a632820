//! Exhaustive grid search with refinement (not implemented yet).

use crate::{Observer, RunSettings, Solver, SolverError, SolverReport};
use finopt_problems::nlp::NlpProblem;

/// Exhaustive grid search with refinement (not implemented yet).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridSearch {}

impl Solver for GridSearch {
    fn name(&self) -> &'static str {
        "grid"
    }

    fn solve(
        &self,
        problem: &dyn NlpProblem,
        _start: &[f64],
        _settings: &RunSettings,
        _observer: &mut dyn Observer,
    ) -> Result<SolverReport, SolverError> {
        Err(SolverError::Unsupported {
            solver: self.name().into(),
            problem: problem.name().into(),
            reason: "not implemented yet".into(),
        })
    }
}
