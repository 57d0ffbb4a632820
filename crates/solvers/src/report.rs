//! What a solve returns: status, best point, counts, history and verification.

use serde::{Serialize, Serializer};

/// Serializes a number, or `null` where it is NaN or infinite (JSON has no such numbers); for
/// `#[serde(serialize_with = "finite_or_null")]`.
pub fn finite_or_null<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() { serializer.serialize_f64(*value) } else { serializer.serialize_none() }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverStatus {
    /// The convergence test passed (KKT residual, simplex size, swarm spread, or grid resolution)
    /// at a feasible point.
    Converged,
    /// The iteration limit of the solver's settings was reached.
    MaxIterations,
    /// The iteration limit was reached at a point verified feasible at every instant whose
    /// objective changed by less than [`STALL_RELATIVE_CHANGE`] over the last
    /// [`STALL_ITERATIONS`] iterations (set by the optimize driver, with the certificate's gap).
    Stalled,
    /// The evaluation budget ([`crate::RunSettings::max_evaluations`]) was spent.
    MaxEvaluations,
    /// The time budget ([`crate::RunSettings::max_time`]) was spent.
    MaxTime,
    /// No feasible point was found: the best point violates a constraint.
    Infeasible,
    /// The solver hit a numerical failure (NaN, a failed subproblem) it could not recover from.
    NumericalError,
    /// The observer asked the solve to stop ([`crate::Observer::stop_requested`]).
    Stopped,
}

impl SolverStatus {
    /// The status as printed (`converged`, `max-evaluations`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::Converged => "converged",
            Self::MaxIterations => "max-iterations",
            Self::Stalled => "stalled",
            Self::MaxEvaluations => "max-evaluations",
            Self::MaxTime => "max-time",
            Self::Infeasible => "infeasible",
            Self::NumericalError => "numerical-error",
            Self::Stopped => "stopped",
        }
    }
}

/// Iterations over which a stalled solve's objective moved less than [`STALL_RELATIVE_CHANGE`].
pub const STALL_ITERATIONS: usize = 10;

/// Largest relative change of the objective over [`STALL_ITERATIONS`] iterations of a stalled solve.
pub const STALL_RELATIVE_CHANGE: f64 = 1e-7;

/// Whether a solve's `history` ends in [`STALL_ITERATIONS`] iterations whose objective moved by
/// less than [`STALL_RELATIVE_CHANGE`] relative to the last.
pub fn stalled(history: &[HistoryEntry]) -> bool {
    if history.len() < STALL_ITERATIONS {
        return false;
    }
    let last = &history[history.len() - STALL_ITERATIONS..];
    let reference = last[last.len() - 1].objective;
    let scale = reference.abs().max(f64::MIN_POSITIVE);
    last.iter().all(|h| h.objective.is_finite() && (h.objective - reference).abs() <= STALL_RELATIVE_CHANGE * scale)
}

/// Numbers of evaluations a solve made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EvaluationCounts {
    /// Evaluations of objective and constraints without derivatives.
    pub values: usize,
    /// Evaluations with the objective gradient and the constraint Jacobian.
    pub gradients: usize,
}

impl EvaluationCounts {
    /// Every evaluation, values and gradients.
    pub fn total(self) -> usize {
        self.values + self.gradients
    }
}

/// One iteration of a solve, for convergence plots.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HistoryEntry {
    /// Iteration number, from 0.
    pub iteration: usize,
    /// Objective of the iterate (or the best point, for population solvers).
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// Largest constraint violation of that point, `max(0, max c)`.
    #[serde(serialize_with = "finite_or_null")]
    pub violation: f64,
    /// Length of the step taken (∞-norm in variable units; 0 when not applicable).
    #[serde(serialize_with = "finite_or_null")]
    pub step: f64,
    /// Evaluations so far (values + gradients).
    pub evaluations: usize,
}

/// The verification of a returned point with the true Coulomb sign, reported twice for fins: the
/// located peaks of every limited quantity at the problem's M samples (the limits at every
/// instant), and independently a dense grid of [`crate::verify::DENSE_FACTOR`] × M samples. For
/// other problems only `samples_per_period` … `worst_time_s` are set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// Samples per period of the peak check (the problem's M), for sampled problems.
    pub samples_per_period: Option<usize>,
    /// The objective at the problem's samples, true Coulomb sign.
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// The largest violation: the worse of the located peaks and the dense grid (0 when feasible;
    /// infinite, serialized as null, when a value is NaN).
    #[serde(serialize_with = "finite_or_null")]
    pub violation: f64,
    /// Whether `violation` is within [`finopt_problems::constraints::FEASIBILITY_TOLERANCE`] (false
    /// on any NaN).
    pub feasible: bool,
    /// The worst constraint of the peak check (`torque`, `speed`, ...), if there are constraints.
    pub worst_constraint: Option<String>,
    /// Its ray (1-based; a separation's first ray), if it concerns a ray.
    pub worst_ray: Option<usize>,
    /// The time of its located peak within the period, s, if it is a per-instant one.
    pub worst_time_s: Option<f64>,
    /// Its scaled value c (≤ 0 holds).
    pub worst_margin: Option<f64>,
    /// The limited quantity at that peak (signed), in `worst_unit`.
    pub worst_value: Option<f64>,
    /// The limit there, in `worst_unit`.
    pub worst_limit: Option<f64>,
    /// The unit of `worst_value` and `worst_limit` (`N m`, `rad/s`, `deg`, `N`, `W`).
    pub worst_unit: Option<&'static str>,
    /// The violation of the located peaks alone.
    pub peak_violation: Option<f64>,
    /// The independent check on a dense grid (`dense_samples_per_period`, `dense_violation`,
    /// `dense_worst_constraint`, `dense_worst_ray`, `dense_worst_time_s`).
    #[serde(flatten)]
    pub dense: finopt_problems::nlp::DenseCheck,
    /// Samples per period of `fine_objective` ([`crate::verify::FINE_OBJECTIVE_FACTOR`] × M).
    pub fine_samples_per_period: Option<usize>,
    /// The objective at `fine_samples_per_period` samples.
    pub fine_objective: Option<f64>,
    /// `fine_objective − objective`: how much the objective moves on the finer grid.
    pub fine_objective_change: Option<f64>,
}

/// The result of a solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolverReport {
    /// The solver's name.
    pub solver: String,
    /// The problem's name.
    pub problem: String,
    /// How the solve ended.
    pub status: SolverStatus,
    /// The best point.
    pub x: Vec<f64>,
    /// Its objective at the problem's samples per period, true Coulomb sign.
    #[serde(serialize_with = "finite_or_null")]
    pub objective: f64,
    /// Its largest constraint violation there.
    #[serde(serialize_with = "finite_or_null")]
    pub violation: f64,
    /// Evaluations made.
    pub counts: EvaluationCounts,
    /// Wall time of the solve, s.
    pub wall_time_s: f64,
    /// Iteration history.
    pub history: Vec<HistoryEntry>,
    /// The check of the point at every instant (set by [`crate::solve_and_verify`]).
    pub verification: Option<Verification>,
    /// The KKT residual at the last iterate where the solver computed it (SQP: with that
    /// iteration's QP multipliers); None for solvers without one.
    pub kkt: Option<KktResidual>,
}

/// The KKT residual at the reported point, with the non-negative least-squares multipliers of
/// its active rows ([`crate::kkt`]), both relative to the objective's gradient scale:
/// stationarity `‖P(−g + Jᵀλ)‖∞` (P projects out the bounds' multipliers) and complementarity
/// `max_r λ_r |c_r|`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct KktResidual {
    /// Stationarity.
    #[serde(serialize_with = "finite_or_null")]
    pub stationarity: f64,
    /// Complementarity.
    #[serde(serialize_with = "finite_or_null")]
    pub complementarity: f64,
    /// The iterations the solve ran.
    pub iteration: usize,
    /// Whether it is the residual of the reported point ([`crate::kkt::kkt_residual_at`]: always).
    pub at_result: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(objectives: &[f64]) -> Vec<HistoryEntry> {
        objectives
            .iter()
            .enumerate()
            .map(|(iteration, &objective)| HistoryEntry {
                iteration,
                objective,
                violation: 0.0,
                step: 0.0,
                evaluations: iteration,
            })
            .collect()
    }

    #[test]
    fn a_solve_stalls_when_its_objective_stops_moving() {
        let flat: Vec<f64> = (0..12).map(|k| 31.4790 * (1.0 + 1e-9 * k as f64)).collect();
        assert!(stalled(&history(&flat)));
        let mut rising = flat.clone();
        rising[5] = 31.4790 * (1.0 - 2e-7);
        assert!(!stalled(&history(&rising)), "moved by 2e-7 within the last 10");
        assert!(!stalled(&history(&flat[..9])), "fewer than 10 iterations");
        let mut nan = flat;
        nan[11] = f64::NAN;
        assert!(!stalled(&history(&nan)));
        assert_eq!(SolverStatus::Stalled.name(), "stalled");
    }
}
