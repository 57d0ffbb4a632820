//! The interface solvers use: a bounded, constrained maximization problem with exact
//! derivatives, independent of fins (so solvers can be tested on analytic problems too).
//!
//! Maximize `f(x)` subject to `c(x) ≤ 0` (every row) and `lower ≤ x ≤ upper`.

pub mod sparse;

use crate::sparse::SparseRows;

/// Values (and optionally derivatives) at one point.
#[derive(Clone, Debug, PartialEq)]
pub struct NlpValues {
    /// The objective f(x), to maximize.
    pub objective: f64,
    /// Constraint rows c(x), feasible when ≤ 0.
    pub constraints: Vec<f64>,
    /// ∇f(x), with derivatives.
    pub gradient: Option<Vec<f64>>,
    /// ∂c/∂x (rows: constraints, columns: variables; sparse by rows), with derivatives.
    pub jacobian: Option<SparseRows>,
    /// With derivatives, the curvature of the rows that are a maximum at a moving instant (None
    /// when no row is).
    pub peak_curvature: Option<PeakCurvature>,
}

/// The second-order part of rows that are a maximum over an instant: a row
/// `c(x) = max_θ g(θ, x)` whose maximum is at an interior θ* moves its instant with `x`, which
/// adds `½ (u·Δx)² / κ` to the row's change (`u = ∂²g/∂x∂θ`, `κ = −∂²g/∂θ² > 0`, at θ*; from
/// maximizing the quadratic model of g over θ): large where g is nearly flat in θ, however smooth
/// g is in x. A solver may add it to its model of the row (it is convex).
#[derive(Clone, Debug, PartialEq)]
pub struct PeakCurvature {
    /// The rows concerned, ascending.
    pub rows: Vec<usize>,
    /// κ of each (positive).
    pub kappa: Vec<f64>,
    /// u of each, one sparse row per entry (over the row's Jacobian columns).
    pub directions: SparseRows,
    /// Rows whose maximum is the sample they share with the adjacent interval's interior peak,
    /// each with that peak's row: `(row, peak row)`, ascending. Such a row is the peak's own
    /// quantity a fraction of a sample away; linearized at the sample it lets the peak move only
    /// part of the way to it per step, so a solver may linearize it as the peak.
    pub shared_samples: Vec<(usize, usize)>,
}

impl NlpValues {
    /// Largest violation `max(0, max_r c_r)` (0 without constraints; infinite if a row is
    /// NaN, so a NaN point is never feasible).
    pub fn violation(&self) -> f64 {
        if self.constraints.iter().any(|c| c.is_nan()) {
            return f64::INFINITY;
        }
        self.constraints.iter().fold(0.0f64, |worst, c| worst.max(*c))
    }
}

/// A point checked with the exact (non-smoothed) model and, for fins, at every instant.
///
/// For fins: the limits at every instant by the located peaks at the problem's M (the
/// `worst_*` fields), and independently on a dense grid of samples (the `dense_*` fields);
/// `violation` is the worse of the two.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FineCheck {
    /// Samples per period of the check (the peak finder's M), for sampled problems.
    pub samples_per_period: Option<usize>,
    /// The objective there (for fins: the M-sample mean).
    pub objective: f64,
    /// The largest violation there (the worse of the located peaks and the dense grid).
    pub violation: f64,
    /// The worst constraint's kind (`torque`, ...), if any.
    pub worst_constraint: Option<String>,
    /// The worst constraint's ray (1-based), if it concerns a ray.
    pub worst_ray: Option<usize>,
    /// The worst constraint's time within the period (its located peak), s, if sampled.
    pub worst_time_s: Option<f64>,
    /// The worst constraint's scaled value c (≤ 0 holds), if any.
    pub worst_margin: Option<f64>,
    /// The limited quantity at the worst located peak, in the kind's unit (signed).
    pub worst_value: Option<f64>,
    /// The violation of the located peaks alone.
    pub continuous_violation: Option<f64>,
    /// The independent check on a dense grid.
    pub dense: DenseCheck,
    /// Samples per period at which `fine_objective` is taken.
    pub fine_samples_per_period: Option<usize>,
    /// The objective at `fine_samples_per_period` samples.
    pub fine_objective: Option<f64>,
}

/// The independent check of a point on a dense grid of samples (serialized with `dense_` keys).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DenseCheck {
    /// Samples per period of the dense grid.
    #[serde(rename = "dense_samples_per_period")]
    pub samples_per_period: Option<usize>,
    /// The largest violation of the per-instant limits on the dense grid.
    #[serde(rename = "dense_violation")]
    pub violation: Option<f64>,
    /// The dense grid's worst constraint kind.
    #[serde(rename = "dense_worst_constraint")]
    pub worst_constraint: Option<String>,
    /// The dense grid's worst ray (1-based).
    #[serde(rename = "dense_worst_ray")]
    pub worst_ray: Option<usize>,
    /// The dense grid's worst sample time, s.
    #[serde(rename = "dense_worst_time_s")]
    pub worst_time_s: Option<f64>,
}

/// Scratch a problem keeps between the evaluations of one solve (Crocoddyl's `createData`):
/// made once by [`NlpProblem::create_workspace`] and handed back to [`NlpProblem::values_in`] and
/// [`NlpProblem::derivatives_in`] at every evaluation. Empty for problems without scratch.
#[derive(Default)]
pub struct NlpWorkspace(Option<Box<dyn std::any::Any + Send>>);

impl NlpWorkspace {
    /// A workspace holding `scratch`.
    pub fn new<T: std::any::Any + Send>(scratch: T) -> Self {
        Self(Some(Box::new(scratch)))
    }

    /// The scratch, if it is a `T`.
    pub fn get_mut<T: std::any::Any>(&mut self) -> Option<&mut T> {
        self.0.as_mut().and_then(|scratch| scratch.downcast_mut())
    }
}

impl std::fmt::Debug for NlpWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "NlpWorkspace(..)" } else { "NlpWorkspace(empty)" })
    }
}

/// A constrained maximization problem as solvers see it.
pub trait NlpProblem: Sync {
    /// The problem's name.
    fn name(&self) -> &str;
    /// Names of the variables, with units.
    fn variable_names(&self) -> &[String];
    /// Lower bounds.
    fn lower_bounds(&self) -> &[f64];
    /// Upper bounds.
    fn upper_bounds(&self) -> &[f64];
    /// The problem's own starting point (inside the bounds).
    fn start_point(&self) -> &[f64];
    /// Number of constraint rows.
    fn constraint_count(&self) -> usize;
    /// Values with the exact model (for fins: the true Coulomb sign).
    fn values(&self, x: &[f64]) -> NlpValues;
    /// Values, gradient and Jacobian with the differentiable model (for fins: smoothed
    /// Coulomb friction). Solvers that use derivatives must judge points by [`NlpProblem::values`].
    fn derivatives(&self, x: &[f64]) -> NlpValues;
    /// The scratch of one solve's evaluations (default: none).
    fn create_workspace(&self) -> NlpWorkspace {
        NlpWorkspace::default()
    }
    /// [`NlpProblem::values`] with the solve's scratch (default: without it).
    fn values_in(&self, x: &[f64], workspace: &mut NlpWorkspace) -> NlpValues {
        let _ = workspace;
        self.values(x)
    }
    /// [`NlpProblem::derivatives`] with the solve's scratch (default: without it).
    fn derivatives_in(&self, x: &[f64], workspace: &mut NlpWorkspace) -> NlpValues {
        let _ = workspace;
        self.derivatives(x)
    }
    /// Whether [`NlpProblem::exact_lagrangian_hessian`] gives a Hessian (false by default).
    fn has_exact_lagrangian_hessian(&self) -> bool {
        false
    }
    /// The exact Hessian `∇²(w f + Σ_r λ_r c_r)` at `x` for the objective's weight `w` and
    /// `multipliers` `(row, λ_r)`, dense and row-major over the variables, with the derivatives'
    /// model; None where the problem has none (the default).
    fn exact_lagrangian_hessian(
        &self,
        _x: &[f64],
        _objective_weight: f64,
        _multipliers: &[(usize, f64)],
    ) -> Option<Vec<f64>> {
        None
    }
    /// The check a returned point must pass (for fins: the true sign and the limits at every
    /// instant, by the located peaks and on a dense grid).
    fn fine_check(&self, x: &[f64]) -> FineCheck {
        let values = self.values(x);
        FineCheck {
            samples_per_period: None,
            objective: values.objective,
            violation: values.violation(),
            worst_constraint: None,
            worst_ray: None,
            worst_time_s: None,
            ..FineCheck::default()
        }
    }
    /// Groups of variables whose cross-curvature may be left out of a quasi-Newton Hessian
    /// (a partition of the variables, each ascending; for fins: each ray's coefficients), or
    /// None when every variable couples to every other.
    fn variable_groups(&self) -> Option<Vec<Vec<usize>>> {
        None
    }
    /// Number of variables.
    fn variable_count(&self) -> usize {
        self.lower_bounds().len()
    }
}
