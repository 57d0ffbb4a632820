//! Sequential quadratic programming with clarabel QPs (not implemented yet).

use crate::{Observer, RunSettings, Solver, SolverError, SolverReport};
use finopt_problems::nlp::NlpProblem;

/// Sequential quadratic programming with clarabel QPs (not implemented yet).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sqp {}

impl Solver for Sqp {
    fn name(&self) -> &'static str {
        "sqp"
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
