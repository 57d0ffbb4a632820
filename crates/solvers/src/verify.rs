//! Verification of a returned point: the problem's fine check. For fins, with the true Coulomb
//! sign: every limit at every instant by the located peaks of each limited quantity at the
//! problem's M samples, independently on a dense grid of [`DENSE_FACTOR`] × M samples, and the
//! objective restated at [`FINE_OBJECTIVE_FACTOR`] × M samples.

use crate::report::Verification;
use finopt_problems::constraints::{ConstraintKind, FEASIBILITY_TOLERANCE};
use finopt_problems::nlp::NlpProblem;

/// The dense grid of the fine check samples `DENSE_FACTOR ×` the problem's samples per period.
pub const DENSE_FACTOR: usize = finopt_problems::optimization::DENSE_CHECK_FACTOR;

/// The fine check restates the objective at `FINE_OBJECTIVE_FACTOR ×` the problem's samples.
pub const FINE_OBJECTIVE_FACTOR: usize = finopt_problems::optimization::FINE_CHECK_FACTOR;

/// The constraint kinds, to name a check's worst one.
const KINDS: [ConstraintKind; 7] = [
    ConstraintKind::Torque,
    ConstraintKind::Speed,
    ConstraintKind::Angle,
    ConstraintKind::Separation,
    ConstraintKind::MeanThrustFloor,
    ConstraintKind::MeanPowerCap,
    ConstraintKind::MeanThrustDemand,
];

/// The kind named `name` (`torque`, ...), if any.
pub fn kind_named(name: &str) -> Option<ConstraintKind> {
    KINDS.into_iter().find(|k| k.name() == name)
}

/// Runs the problem's fine check at `x` and says whether `x` is feasible there: its violation
/// within `feasibility_tolerance` (normally [`FEASIBILITY_TOLERANCE`]) and nothing NaN.
pub fn verify(problem: &dyn NlpProblem, x: &[f64], feasibility_tolerance: f64) -> Verification {
    let check = problem.fine_check(x);
    let any_nan = check.violation.is_nan()
        || check.objective.is_nan()
        || check.continuous_violation.is_some_and(f64::is_nan)
        || check.dense.violation.is_some_and(f64::is_nan);
    let violation = if any_nan { f64::INFINITY } else { check.violation };
    let unit = check.worst_constraint.as_deref().and_then(kind_named).map(ConstraintKind::unit);
    // c = |value| / limit − 1 for every row but the thrust floor's c = 1 − value / limit.
    let floor = check.worst_constraint.as_deref() == Some(ConstraintKind::MeanThrustFloor.name());
    let demand = check.worst_constraint.as_deref() == Some(ConstraintKind::MeanThrustDemand.name());
    let limit = match (check.worst_value, check.worst_margin) {
        _ if demand => None,
        (Some(value), Some(c)) if floor && c < 1.0 => Some(value / (1.0 - c)),
        (Some(value), Some(c)) if !floor && c > -1.0 => Some(value.abs() / (1.0 + c)),
        _ => None,
    };
    Verification {
        samples_per_period: check.samples_per_period,
        objective: check.objective,
        violation,
        feasible: !any_nan && violation <= feasibility_tolerance && check.objective.is_finite(),
        worst_constraint: check.worst_constraint,
        worst_ray: check.worst_ray,
        worst_time_s: check.worst_time_s,
        worst_margin: check.worst_margin,
        worst_value: check.worst_value,
        worst_limit: limit,
        worst_unit: unit,
        peak_violation: check.continuous_violation,
        dense: check.dense,
        fine_samples_per_period: check.fine_samples_per_period,
        fine_objective: check.fine_objective,
        fine_objective_change: check.fine_objective.map(|f| f - check.objective),
    }
}

/// [`verify`] with [`FEASIBILITY_TOLERANCE`].
pub fn verify_default(problem: &dyn NlpProblem, x: &[f64]) -> Verification {
    verify(problem, x, FEASIBILITY_TOLERANCE)
}
