//! Continuous feasibility: limits hold on the sampled grid only, but a rig plays the motion
//! continuously. After a solve, the point is checked at 4 × the samples; while that check fails,
//! the per-sample limits are tightened by the violation found (plus a small margin) and the
//! problem re-solved from the last point, until the fine check passes.
//!
//! Constraints are scaled by their limits, so a fine-grid violation v means some quantity exceeds
//! its limit by the fraction v between samples; dividing the limits by `(1 + v)(1 + margin)`
//! pulls the sampled optimum back by about that much.

use crate::report::SolverReport;
use crate::{Observer, RunSettings, Solver, SolverError, finite_or_null, solve_and_verify, verify};
use finopt_problems::optimization::OptimizationProblem;
use serde::Serialize;

/// Settings of the continuous-feasibility loop.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuousSettings {
    /// Most re-solves after the first. Default 6.
    pub max_rounds: usize,
    /// Extra relative tightening per round, beyond the violation found. Default 1e-4.
    pub margin: f64,
}

impl Default for ContinuousSettings {
    fn default() -> Self {
        Self { max_rounds: 6, margin: 1e-4 }
    }
}

/// One round of the loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContinuousRound {
    /// Factor applied to the per-sample limits (1 = the problem's own).
    pub limit_factor: f64,
    /// Objective at the problem's samples (true sign, own limits).
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// Violation of the fine check against the problem's own limits.
    #[serde(serialize_with = "finite_or_null")]
    pub fine_violation: f64,
}

/// The result of the loop.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContinuousReport {
    /// The first solve: the optimum on the sampled grid.
    pub sampled: SolverReport,
    /// The final solve: feasible on the fine grid (if `fine_feasible`). Its `verification` is
    /// against the problem's own limits.
    pub fine: SolverReport,
    /// Whether the final point passes the fine check.
    pub fine_feasible: bool,
    /// Every round.
    pub rounds: Vec<ContinuousRound>,
}

/// Solves, then tightens and re-solves until the fine check passes (or the rounds run out).
pub fn solve_continuous(
    solver: &dyn Solver,
    problem: &OptimizationProblem,
    start: &[f64],
    run: &RunSettings,
    settings: &ContinuousSettings,
    observer: &mut dyn Observer,
) -> Result<ContinuousReport, SolverError> {
    let sampled = solve_and_verify(solver, problem, start, run, observer)?;
    let tolerance = run.feasibility_tolerance;
    let fine_of = |report: &SolverReport| report.verification.as_ref().map_or(f64::INFINITY, |v| v.violation);
    let mut rounds =
        vec![ContinuousRound { limit_factor: 1.0, objective: sampled.objective, fine_violation: fine_of(&sampled) }];
    let mut current = sampled.clone();
    let mut factor = 1.0;
    // Only a point feasible on its own (sampled) grid is worth tightening around.
    while fine_of(&current) > tolerance && current.violation <= tolerance && rounds.len() <= settings.max_rounds {
        factor /= (1.0 + fine_of(&current)) * (1.0 + settings.margin);
        let tightened = problem.with_scaled_limits(factor);
        let mut next = solve_and_verify(solver, &tightened, &current.x, run, observer)?;
        // Judge against the problem's own limits and samples.
        next.verification = Some(verify(problem, &next.x, tolerance));
        let own = finopt_problems::nlp::NlpProblem::values(problem, &next.x);
        next.objective = own.objective;
        next.violation = own.violation();
        rounds.push(ContinuousRound {
            limit_factor: factor,
            objective: next.objective,
            fine_violation: fine_of(&next),
        });
        current = next;
    }
    let fine_feasible = fine_of(&current) <= tolerance;
    Ok(ContinuousReport { sampled, fine: current, fine_feasible, rounds })
}
