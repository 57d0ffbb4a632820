//! Nelder–Mead with an exact penalty (not implemented yet).

use crate::{Observer, RunSettings, Solver, SolverError, SolverReport};
use finopt_problems::nlp::NlpProblem;

/// Nelder–Mead with an exact penalty (not implemented yet).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NelderMead {}

impl Solver for NelderMead {
    fn name(&self) -> &'static str {
        "nelder-mead"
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
