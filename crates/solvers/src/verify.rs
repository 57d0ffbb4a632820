//! Verification of a returned point: the problem's fine check (for fins, 4 × the samples per
//! period with the true Coulomb sign).

use crate::report::Verification;
use finopt_problems::nlp::NlpProblem;

/// The fine check of fins samples `VERIFICATION_FACTOR ×` the problem's samples per period.
pub const VERIFICATION_FACTOR: usize = finopt_problems::optimization::FINE_CHECK_FACTOR;

/// Runs the problem's fine check at `x` and says whether `x` is feasible there (violation within
/// `feasibility_tolerance`) and where it is worst.
pub fn verify(problem: &dyn NlpProblem, x: &[f64], feasibility_tolerance: f64) -> Verification {
    let check = problem.fine_check(x);
    Verification {
        samples_per_period: check.samples_per_period,
        objective: check.objective,
        violation: check.violation,
        feasible: check.violation <= feasibility_tolerance && check.objective.is_finite(),
        worst_constraint: check.worst_constraint,
        worst_ray: check.worst_ray,
        worst_time_s: check.worst_time_s,
    }
}
