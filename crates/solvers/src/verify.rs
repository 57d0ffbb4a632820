//! Verification of a returned point on a finer time grid with the true Coulomb sign.

use crate::report::Verification;
use finopt_problems::optimization::{EvaluationRequest, OptimizationProblem};

/// The fine check samples `VERIFICATION_FACTOR ×` the problem's samples per period.
pub const VERIFICATION_FACTOR: usize = 4;

/// Re-evaluates `x` at `VERIFICATION_FACTOR × M` samples with the true sign and reports whether
/// it is feasible there (within `feasibility_tolerance`) and where it is worst.
pub fn verify(problem: &OptimizationProblem, x: &[f64], feasibility_tolerance: f64) -> Verification {
    let samples = VERIFICATION_FACTOR * problem.samples_per_period;
    let request = EvaluationRequest { samples_per_period: Some(samples), ..EvaluationRequest::values() };
    let evaluation = problem.evaluate(x, &request);
    let violation = evaluation.violation();
    let info = problem.constraint_info(samples);
    let worst = evaluation.worst_constraint().map(|(row, _)| info[row]);
    let period = 1.0 / problem.frequency_hz(x);
    Verification {
        samples_per_period: samples,
        objective: evaluation.objective,
        mean_thrust_n: evaluation.mean_thrust_n,
        violation,
        feasible: violation <= feasibility_tolerance && evaluation.objective.is_finite(),
        worst_constraint: worst.map(|w| w.kind.name().to_string()),
        worst_ray: worst.and_then(|w| w.ray.map(|r| r + 1)),
        worst_time_s: worst.and_then(|w| w.sample.map(|j| j as f64 * period / samples as f64)),
    }
}
