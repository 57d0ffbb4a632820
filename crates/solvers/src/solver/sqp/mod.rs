//! Sequential quadratic programming (Fletcher's Sℓ1QP) with clarabel QPs, a damped-BFGS
//! Hessian and a box trust region.
//!
//! The solver minimizes `F(x) = −f(x)` subject to `c(x) ≤ 0` and `l ≤ x ≤ u`. It works in the
//! scaled variables `y = x / s` with `s = u − l` (1 for an infinite range), so that the trust
//! region `‖d‖∞ ≤ Δ` is a fraction of every variable's range whatever its unit (degrees, Hz).
//!
//! Each iteration at `x` solves the convex QP (in the scaled step `d`)
//!
//! ```text
//! minimize    g·d + ½ dᵀB d + ν Σ_{r elastic} t_r
//! subject to  m_r(d) ≤ t_r   (rows r with c_r > 0: elastic, t_r ≥ 0)
//!             m_r(d) ≤ 0     (the other included rows)
//!             max(−Δ, (l − x)/s) ≤ d ≤ min(Δ, (u − x)/s)
//! m_r(d) = c_r + J_r d + ½ (u_r·d)² / κ_r
//! ```
//!
//! The last term is there only for rows that are a maximum at an instant that moves with `x`
//! ([`NlpValues::peak_curvature`]: a fin's limit rows whose maximum lies between two samples).
//! Moving the instant adds `½ (u·d)²/κ` to such a row, and where the limited quantity is nearly
//! flat around its peak (as at an optimum that holds a torque at its limit) this term dwarfs the
//! row's own curvature: with the linearization alone, steps of a thousandth of the variables'
//! ranges overshoot the limits and the trust region crawls (105 iterations for
//! `eight_ray_fourier`; 29 with the term). Where moving the instant merely shifts the quantity
//! in time, the quantity's own curvature in `x` cancels the term instead: each row's term is
//! therefore weighted by what the last trial step showed of it (the row's change beyond its
//! linearization over the term, within [`PEAK_WEIGHT_MIN`, 1]; `eight_ray_sine` 140 → 56
//! iterations). The constraint `m_r(d) ≤ t` is convex and enters clarabel as a
//! three-dimensional second-order cone (see `Subproblem::solve_rows`).
//!
//! with `g = s ⊙ ∇F`, `J = ∂c/∂x · diag(s)` (smoothed-friction derivatives, exact-value
//! constants `c`; J sparse by rows, as the problem gives it, and the QP's constraint matrix built
//! from its nonzeros only), the damped BFGS approximation `B ≻ 0` of the Lagrangian's Hessian
//! (dense up to [`DENSE_HESSIAN_MAX_VARIABLES`] variables, beyond that the diagonal blocks, one
//! per group of [`NlpProblem::variable_groups`], e.g. per ray of a Fourier fin, of a dense
//! damped-BFGS matrix, so that the QP stays sparse), and only the
//! rows with `c_r > −active_set_threshold` (plus rows once found violated at a trial point). The
//! elastic slacks keep the QP feasible (`d = 0` always is): far from feasibility it becomes the
//! ℓ1 feasibility-restoration step. A step is judged by the exact ℓ1 merit
//! `φ(x) = F(x) + ν Σ_r max(0, c_r(x))` over ALL rows at exact values: the ratio
//! `ρ = (φ(x) − φ(x + s⊙d)) / (φ(x) − q(d))` of actual to predicted reduction accepts the step
//! (`ρ ≥ acceptance_ratio`) and grows or shrinks `Δ`. A rejected step first gets a second-order
//! correction (the QP again with constants `c(x + s⊙d) − J d`) against the Maratos effect.
//!
//! **The exact Hessian.** On a fixed active set of peak rows, the damped BFGS matrix (positive
//! definite, while the Lagrangian's Hessian is indefinite and its peak terms `λ uuᵀ/κ` are also
//! counted by the cones) converges only linearly: 173 iterations for eight_ray_fourier rebuilt
//! with 16 rays. When the run has not converged after [`SqpSettings::exact_hessian_after`]
//! iterations and the problem has an exact Lagrangian Hessian
//! ([`NlpProblem::exact_lagrangian_hessian`]; at most [`EXACT_HESSIAN_MAX_VARIABLES`]
//! variables), it switches: B is `∇²(F + Σ λ_r c_r)` at each iterate with the last QP's
//! multipliers, its eigenvalues below [`EIGENVALUE_FLOOR`] × the largest raised to that floor
//! (the negative curvature dropped; with its sign flipped instead eight_ray_fourier took 28
//! iterations, with the spectrum shifted 157, against 19). The rows are then linearized without cones (the
//! Hessian holds the peaks' movement), a row whose maximum is the sample it shares with the
//! adjacent interval's peak is linearized as that peak and passes its multiplier to it
//! ([`PeakCurvature::shared_samples`]: linearized at the sample it lets the peak move only part
//! of the way there per step), the trust radius gets back at least its initial size, and up to
//! [`EXACT_HESSIAN_CORRECTIONS`] second-order corrections follow each other while the corrected
//! point is still infeasible. From the start, this takes 21 iterations at 16 rays.
//!
//! Rows far from their limits never bind: a row enters a QP only if `c_r > −active_set_threshold`
//! and its linearization can reach 0 within the step box. Of those (up to several hundred for 48
//! variables), each QP is solved by constraint generation: first with the rows active in the last
//! QP and the nearest ones, then again with every left-out row that the step violates (rarely
//! needed), which gives the same step as the QP with all of them, at a fraction of the cost.
//!
//! The penalty ν follows the "steering" rule of Byrd, Nocedal and Waltz: when the QP leaves
//! linearized violation (beyond its own accuracy: `QP_NOISE` × the QP tolerance per row, which
//! the QP cannot remove and ν must not chase), ν grows ×10 until the step removes at least a tenth of the violation an
//! ℓ1 feasibility LP could remove within the same trust region; then ν ≥ (1 + margin)·max λ so
//! that the penalty is exact. When that LP can remove nothing while the point is infeasible, the
//! point is a stationary point of the violation: the problem is (locally) infeasible.
//!
//! The run stops on the KKT test: `‖P(g + Jᵀλ)‖∞` (P projects out the bound multipliers) and
//! `max_r |λ_r c_r|`, both relative to `max(1, ‖g‖∞)`, within [`RunSettings::tolerance`] at a point
//! whose violation is within the smaller of the tolerance and [`RunSettings::feasibility_tolerance`],
//! with λ the QP multipliers (clarabel's duals `z`: it minimizes `½xᵀPx + qᵀx` s.t. `Ax + s = b`,
//! `s ∈ K`, so `Px + q + Aᵀz = 0`). It also stops when Δ falls below `min_trust_radius` or the model
//! promises no decrease at machine precision, or (converged) when two successive feasible
//! iterates raise the best feasible objective by at most 1 % of [`RunSettings::tolerance`]
//! (relative; only with a feasibility tolerance of at least `FEASIBILITY_TOLERANCE`, since a
//! tighter one asks for the KKT point itself);
//! as infeasible when the violation is stationary (see above) or has not dropped by 1 % in
//! `stall_iterations` iterations — iterations whose accepted step raised the objective within
//! 100 × [`RunSettings::feasibility_tolerance`] of the feasible set do not count as stalled.
//! Every judgement of feasibility uses [`RunSettings::feasibility_tolerance`]. A trial step that
//! leaves the feasible set (the max-over-interval rows bend where their argmax moves between a
//! sample and an interior peak) gets a second-order correction even when acceptable, and the
//! corrected step is taken when it is acceptable and less violated. Non-finite model values at a
//! trial point (or a failed QP) shrink Δ by [`SHRINK_FACTOR`]; [`MAX_FAILURES`] in a
//! row end the run with [`SolverStatus::NumericalError`]. The reported point is the
//! [`Evaluator`]'s best by exact values.

#[cfg(doc)]
use super::hessian::DENSE_HESSIAN_MAX_VARIABLES;
use super::hessian::Hessian;
#[cfg(doc)]
use crate::RunSettings;
use crate::check::{self, End::*, within};
use crate::{Evaluator, Observer, SolveStart, Solver, SolverError, SolverReport, SolverStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use finopt_problems::constraints::FEASIBILITY_TOLERANCE;
use finopt_problems::nlp::{NlpProblem, NlpValues, PeakCurvature};
use finopt_problems::sparse::SparseRows;

mod iteration;
pub use iteration::SqpState;

/// Factor of every trust-region shrink: after a step with ρ below
/// [`SqpSettings::shrink_ratio`], a rejected step or non-finite values at the trial point, Δ
/// becomes this × the step's length; after a failed QP, this × Δ.
pub const SHRINK_FACTOR: f64 = 0.25;

/// Above this ratio ρ of actual to predicted merit reduction, with the step at the trust
/// region's boundary, the radius doubles.
pub const EXPAND_RATIO: f64 = 0.75;

/// Consecutive failures (non-finite model values, failed QP) tolerated, each shrinking Δ, before
/// a run ends with [`SolverStatus::NumericalError`].
pub const MAX_FAILURES: usize = 10;

/// Settings of [`Sqp`].
#[derive(Clone, Debug, PartialEq)]
pub struct SqpSettings {
    /// Largest number of iterations (QP solves with their trial points). Default 200.
    pub max_iterations: usize,
    /// Initial trust radius Δ₀ as a fraction of every variable's range (`‖d‖∞ ≤ Δ` in variables
    /// scaled by `u − l`). Default 0.1.
    pub initial_trust_radius: f64,
    /// Largest trust radius, as a fraction of the ranges. Default 1.0.
    pub max_trust_radius: f64,
    /// The run stops (converged at machine precision) when Δ falls below this, relative to the
    /// ranges. Default 1e-12.
    pub min_trust_radius: f64,
    /// Initial ℓ1 penalty ν of the merit function and of the elastic slacks. Default 10.
    pub initial_penalty: f64,
    /// Largest penalty ν. Default 1e8.
    pub max_penalty: f64,
    /// After each QP, ν ≥ (1 + penalty_margin) · max λ_r (exact penalty). Default 0.5.
    pub penalty_margin: f64,
    /// Only constraint rows with `c_r > −active_set_threshold` enter the QP (constraints are scaled
    /// by their limits, so 0.5 keeps the rows within 50 % of their limit); every row is still
    /// checked at the trial point with exact values, and a row found violated there is kept in
    /// the QP from then on. `f64::INFINITY` keeps all rows. Default 0.5.
    pub active_set_threshold: f64,
    /// Powell's damping of the BFGS update: `sᵀy ≥ bfgs_damping · sᵀBs` after damping, in (0, 1).
    /// Default 0.2.
    pub bfgs_damping: f64,
    /// A step is accepted when the ratio ρ of actual to predicted merit reduction is at least this.
    /// Default 1e-4.
    pub acceptance_ratio: f64,
    /// Below this ρ the trust radius shrinks to [`SHRINK_FACTOR`] × the step. In
    /// (acceptance_ratio, [`EXPAND_RATIO`]). Default 0.25.
    pub shrink_ratio: f64,
    /// An infeasible run stops (as infeasible) after this many consecutive iterations without
    /// reducing the violation by 1 %. Default 30.
    pub stall_iterations: usize,
    /// Gap and feasibility tolerance of clarabel's QP solves. Default 1e-10.
    pub qp_tolerance: f64,
    /// After this many iterations with damped BFGS, switch to the problem's exact Lagrangian
    /// Hessian where it has one ([`NlpProblem::exact_lagrangian_hessian`]) and at most
    /// [`EXACT_HESSIAN_MAX_VARIABLES`] variables (module docs); 0 uses it from the start, None
    /// never. Default Some(30).
    pub exact_hessian_after: Option<usize>,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            initial_trust_radius: 0.1,
            max_trust_radius: 1.0,
            min_trust_radius: 1e-12,
            initial_penalty: 10.0,
            max_penalty: 1e8,
            penalty_margin: 0.5,
            active_set_threshold: 0.5,
            bfgs_damping: 0.2,
            acceptance_ratio: 1e-4,
            shrink_ratio: 0.25,
            stall_iterations: 30,
            qp_tolerance: 1e-10,
            exact_hessian_after: Some(30),
        }
    }
}

impl SqpSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        let invalid = |setting: &str, reason: String| Err(check::invalid(setting, reason));
        check::at_least_one("max_iterations", self.max_iterations)?;
        check::positive("initial_trust_radius", self.initial_trust_radius)?;
        if !(self.max_trust_radius.is_finite() && self.max_trust_radius >= self.initial_trust_radius) {
            return invalid(
                "max_trust_radius",
                format!("must be finite and ≥ initial_trust_radius (got {})", self.max_trust_radius),
            );
        }
        if !(self.min_trust_radius.is_finite()
            && self.min_trust_radius >= 0.0
            && self.min_trust_radius < self.initial_trust_radius)
        {
            return invalid(
                "min_trust_radius",
                format!("must be ≥ 0 and < initial_trust_radius (got {})", self.min_trust_radius),
            );
        }
        check::positive("initial_penalty", self.initial_penalty)?;
        if !(self.max_penalty.is_finite() && self.max_penalty >= self.initial_penalty) {
            return invalid("max_penalty", format!("must be finite and ≥ initial_penalty (got {})", self.max_penalty));
        }
        check::non_negative("penalty_margin", self.penalty_margin)?;
        if self.active_set_threshold.is_nan() || self.active_set_threshold <= 0.0 {
            return invalid(
                "active_set_threshold",
                format!("must be > 0 (∞ keeps every row; got {})", self.active_set_threshold),
            );
        }
        within("bfgs_damping", self.bfgs_damping, Open(0.0), Open(1.0))?;
        if !(self.acceptance_ratio > 0.0 && self.acceptance_ratio < self.shrink_ratio) {
            return invalid(
                "acceptance_ratio",
                format!("must be in (0, shrink_ratio) (got {})", self.acceptance_ratio),
            );
        }
        if self.shrink_ratio.is_nan() || self.shrink_ratio >= EXPAND_RATIO {
            return invalid(
                "shrink_ratio",
                format!("needs acceptance_ratio < shrink_ratio < {EXPAND_RATIO} (got {})", self.shrink_ratio),
            );
        }
        check::at_least_one("stall_iterations", self.stall_iterations)?;
        within("qp_tolerance", self.qp_tolerance, Open(0.0), Open(0.01))
    }
}

/// Sequential quadratic programming with clarabel QPs: Sℓ1QP with a box trust region scaled by
/// the variable ranges, damped BFGS, elastic feasibility restoration and second-order corrections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sqp {
    /// The settings.
    pub settings: SqpSettings,
}

impl Sqp {
    /// An SQP solver with these settings.
    pub fn new(settings: SqpSettings) -> Self {
        Self { settings }
    }
}

/// An iterate: exact values and smoothed derivatives, in scaled variables.
struct Iterate {
    /// The point, in variable units.
    x: Vec<f64>,
    /// Exact objective f (maximized).
    objective: f64,
    /// Exact constraint rows.
    constraints: Vec<f64>,
    /// `s ⊙ ∇F = −s ⊙ ∇f` of the smoothed model.
    gradient: Vec<f64>,
    /// `∂c/∂x · diag(s)` of the smoothed model (sparse by rows).
    jacobian: SparseRows,
    /// The rows' peak curvature (smoothed model, scaled variables).
    curvature: Curvature,
    /// `(row, peak row)` of the rows linearized as their adjacent peak (exact-Hessian mode).
    shared_samples: Vec<(usize, usize)>,
}

/// The second-order term `½ (u_r·d)² / κ_r` of the rows that are a maximum at a moving instant
/// ([`finopt_problems::nlp::PeakCurvature`]), in scaled variables (`u = s ⊙ ∂²g/∂x∂θ`).
struct Curvature {
    /// κ_r of each row (0: the row has no such term).
    kappa: Vec<f64>,
    /// `u_r / √κ_r`, one row per constraint row (empty without a term).
    directions: SparseRows,
}

impl Curvature {
    /// No term for any of `rows` rows, `columns` variables.
    fn none(rows: usize, columns: usize) -> Self {
        let mut directions = SparseRows::with_capacity(columns, rows, 0);
        for _ in 0..rows {
            directions.push_row(&[], &[]);
        }
        Self { kappa: vec![0.0; rows], directions }
    }

    /// The terms of `peaks` for `rows` rows, scaled by `scale` (the variables' ranges).
    fn of(peaks: Option<&PeakCurvature>, rows: usize, scale: &[f64]) -> Self {
        let Some(peaks) = peaks else { return Self::none(rows, scale.len()) };
        let mut kappa = vec![0.0; rows];
        let mut directions = SparseRows::with_capacity(scale.len(), rows, peaks.directions.stored_count());
        let mut next = 0;
        for (k, &row) in peaks.rows.iter().enumerate() {
            if row >= rows || row < next {
                continue;
            }
            while next < row {
                directions.push_row(&[], &[]);
                next += 1;
            }
            let (columns, values) = peaks.directions.row(k);
            let root = peaks.kappa[k].sqrt();
            let scaled: Vec<f64> = columns.iter().zip(values).map(|(&j, v)| v * scale[j] / root).collect();
            kappa[row] = peaks.kappa[k];
            directions.push_row(columns, &scaled);
            next += 1;
        }
        while next < rows {
            directions.push_row(&[], &[]);
            next += 1;
        }
        Self { kappa, directions }
    }

    /// Whether row r has a term.
    fn has(&self, r: usize) -> bool {
        self.kappa[r] > 0.0
    }

    /// `½ (u_r·d)² / κ_r`.
    fn term(&self, r: usize, step: &[f64]) -> f64 {
        if !self.has(r) {
            return 0.0;
        }
        let v = self.directions.row_dot(r, step);
        0.5 * v * v
    }

    /// The largest term of row r over the box `lower ≤ d ≤ upper`.
    fn bound(&self, r: usize, lower: &[f64], upper: &[f64]) -> f64 {
        if !self.has(r) {
            return 0.0;
        }
        let (columns, values) = self.directions.row(r);
        let reach: f64 = columns.iter().zip(values).map(|(&j, v)| v.abs() * lower[j].abs().max(upper[j].abs())).sum();
        0.5 * reach * reach
    }
}

impl Iterate {
    /// Sum of the exact violations `Σ_r max(0, c_r)`.
    fn violation_sum(&self) -> f64 {
        violation_sum(&self.constraints)
    }
}

/// `Σ_r max(0, c_r)`.
fn violation_sum(constraints: &[f64]) -> f64 {
    constraints.iter().map(|c| c.max(0.0)).sum()
}

/// `max(0, max_r c_r)`.
fn violation_max(constraints: &[f64]) -> f64 {
    constraints.iter().fold(0.0f64, |worst, c| worst.max(*c))
}

/// Whether the values are all finite (with derivatives when `derivatives`).
fn finite(values: &NlpValues, derivatives: bool) -> bool {
    let base = values.objective.is_finite() && values.constraints.iter().all(|c| c.is_finite());
    if !derivatives {
        return base;
    }
    let gradient = values.gradient.as_ref().is_some_and(|g| g.iter().all(|v| v.is_finite()));
    let jacobian = values.jacobian.as_ref().is_some_and(SparseRows::all_finite);
    base && gradient && jacobian
}

/// One QP (or, with `hessian: None` and `objective: false`, the ℓ1 feasibility LP).
struct Subproblem<'a> {
    /// B; None for an LP.
    hessian: Option<&'a Hessian>,
    /// Whether `g·d` enters the objective.
    objective: bool,
    /// g.
    gradient: &'a [f64],
    /// J (all rows; only the candidates are used).
    jacobian: &'a SparseRows,
    /// The rows' peak-curvature terms (second-order cones in the QP).
    curvature: &'a Curvature,
    /// The constant of each row (c, or for a correction c(x + d) − J d), all rows.
    constants: &'a [f64],
    /// The rows that may bind in the QP (the others are satisfied by every step in the box).
    candidates: &'a [usize],
    /// Lower bound of d (fixed variables have lower = upper = 0).
    lower: &'a [f64],
    /// Upper bound of d.
    upper: &'a [f64],
    /// Which variables are fixed (l = u).
    fixed: &'a [bool],
    /// ν.
    penalty: f64,
    /// How far a QP solution may leave a row by the QP's accuracy (QP_NOISE × its tolerance, at
    /// most a tenth of the feasibility tolerance).
    row_noise: f64,
}

/// A QP's solution.
struct QpSolution {
    /// The scaled step.
    step: Vec<f64>,
    /// The rows of the last QP solved (the others are satisfied at the step).
    rows: Vec<usize>,
    /// Multiplier of each of those rows.
    multipliers: Vec<f64>,
}

/// `1/√2`, the scaling of a rotated second-order cone's rows.
const ROOT_HALF: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How a QP's rows are laid out in clarabel's `A x + s = b`: row blocks [fixed d_j = 0 (zero
/// cone)] [linear constraint rows] [t ≥ 0] [d ≤ upper] [−d ≤ −lower] [three rows per curved
/// constraint row (second-order cones)]; columns d then one slack t per elastic row.
#[derive(Clone, Debug)]
struct QpLayout {
    /// Number of elastic rows (constant > 0), each with a slack.
    elastic: usize,
    /// The slack column of each of the QP's rows (by position), if elastic.
    slack_of: Vec<Option<usize>>,
    /// Positions of the rows held as cones.
    curved: Vec<usize>,
    /// Positions of the rows held linear.
    linear: Vec<usize>,
    /// The free (not fixed) variables.
    free: Vec<usize>,
    /// First linear row (= the number of fixed variables).
    row_start: usize,
    /// First slack row.
    slack_start: usize,
    /// First upper-bound row.
    upper_start: usize,
    /// First lower-bound row.
    lower_start: usize,
    /// First cone row.
    cone_start: usize,
    /// Rows in all.
    total_rows: usize,
}

impl QpLayout {
    /// The layout of `subproblem` over `rows`, with the curved rows as cones if `cones`.
    fn new(subproblem: &Subproblem<'_>, rows: &[usize], cones: bool) -> Self {
        let n = subproblem.gradient.len();
        let elastic_rows: Vec<usize> = (0..rows.len()).filter(|&k| subproblem.constants[rows[k]] > 0.0).collect();
        let mut slack_of = vec![None; rows.len()];
        for (i, &k) in elastic_rows.iter().enumerate() {
            slack_of[k] = Some(n + i);
        }
        let is_cone = |k: &usize| cones && subproblem.curvature.has(rows[*k]);
        let curved: Vec<usize> = (0..rows.len()).filter(is_cone).collect();
        let linear: Vec<usize> = (0..rows.len()).filter(|k| !is_cone(k)).collect();
        let free: Vec<usize> = (0..n).filter(|&j| !subproblem.fixed[j]).collect();
        let row_start = n - free.len();
        let slack_start = row_start + linear.len();
        let upper_start = slack_start + elastic_rows.len();
        let lower_start = upper_start + free.len();
        let cone_start = lower_start + free.len();
        let total_rows = cone_start + 3 * curved.len();
        Self {
            elastic: elastic_rows.len(),
            slack_of,
            curved,
            linear,
            free,
            row_start,
            slack_start,
            upper_start,
            lower_start,
            cone_start,
            total_rows,
        }
    }
}

/// Constraint generation starts with the rows whose linearization can reach 0 within this
/// fraction of the expected step (with the rows active in the last QP): the rows that bind at the
/// step are mostly among those, and the few others are added when the step violates them.
const WORKING_SET_REACH: f64 = 0.1;

/// The smallest weight of a row's peak-curvature term.
const PEAK_WEIGHT_MIN: f64 = 0.01;

/// A trial's peak-curvature term below this tells nothing of its weight (rounding).
const PEAK_WEIGHT_SIGNAL: f64 = 1e-10;

/// Multiple of the QP tolerance, per row, within which the QP's rows count as satisfied.
const QP_NOISE: f64 = 10.0;

/// Rounds of constraint generation before the QP is solved with every candidate row.
const GENERATION_ROUNDS: usize = 8;

impl Subproblem<'_> {
    /// Marks the candidate rows whose linearization can reach 0 within `‖d‖∞ ≤ radius` (and the
    /// step box).
    fn reachable(&self, radius: f64) -> Vec<bool> {
        let lower: Vec<f64> = self.lower.iter().map(|l| l.max(-radius)).collect();
        let upper: Vec<f64> = self.upper.iter().map(|u| u.min(radius)).collect();
        let mut mark = vec![false; self.constants.len()];
        for r in select_rows(
            self.constants,
            self.jacobian,
            self.curvature,
            |r| self.candidates.binary_search(&r).is_ok(),
            &lower,
            &upper,
        ) {
            mark[r] = true;
        }
        mark
    }

    /// Solves the QP by constraint generation: first with the `working` rows, then, while the step
    /// violates the linearization of a left-out candidate row, again with those rows added.
    /// Leaving rows out relaxes the QP, so a step that satisfies every left-out row solves the
    /// whole QP. None when clarabel fails.
    fn solve(&self, mut working: Vec<bool>, tolerance: f64) -> Option<QpSolution> {
        for _ in 0..GENERATION_ROUNDS {
            let rows: Vec<usize> = self.candidates.iter().copied().filter(|&r| working[r]).collect();
            let qp = self.solve_rows(&rows, tolerance)?;
            let mut missed = false;
            for &r in self.candidates {
                if !working[r] && self.row_model(r, &qp.step) > 1e-12 {
                    working[r] = true;
                    missed = true;
                }
            }
            if !missed {
                return Some(qp);
            }
        }
        self.solve_rows(self.candidates, tolerance)
    }

    /// Solves the QP with only these rows, with clarabel; None when clarabel fails.
    ///
    /// A row with a peak-curvature term, `c + J d + ½ v² ≤ t` with `v = (u/√κ)·d` (t the elastic
    /// slack, 0 for a hard row), is the second-order cone
    /// `‖(v, (w − 1)/√2)‖ ≤ (w + 1)/√2` with `w = t − c − J d`, whose multiplier is
    /// `(z₁ + z₃)/√2` of the cone's duals.
    /// When clarabel fails with the cones, the QP is solved again with the rows linearized (the
    /// step is then judged by the same model).
    fn solve_rows(&self, rows: &[usize], tolerance: f64) -> Option<QpSolution> {
        let solved = self.solve_rows_with(rows, tolerance, true);
        if solved.is_none() && rows.iter().any(|&r| self.curvature.has(r)) {
            return self.solve_rows_with(rows, tolerance, false);
        }
        solved
    }

    /// [`Subproblem::solve_rows`], with the curved rows as cones when `cones`, else linearized.
    fn solve_rows_with(&self, rows: &[usize], tolerance: f64, cones: bool) -> Option<QpSolution> {
        let layout = QpLayout::new(self, rows, cones);
        let (n, e) = (self.gradient.len(), layout.elastic);
        let a = self.constraint_matrix(rows, &layout);
        let b = self.constraint_constants(rows, &layout);
        // P: the upper triangle of B (zero columns for the slacks).
        let upper = self.hessian.map_or(0, Hessian::upper_count);
        let mut p_colptr = Vec::with_capacity(n + e + 1);
        let mut p_rowval = Vec::with_capacity(upper);
        let mut p_nzval = Vec::with_capacity(upper);
        p_colptr.push(0);
        for j in 0..n {
            if let Some(hessian) = self.hessian {
                hessian.upper_column(j, |i, value| {
                    p_rowval.push(i);
                    p_nzval.push(value);
                });
            }
            p_colptr.push(p_rowval.len());
        }
        for _ in 0..e {
            p_colptr.push(p_rowval.len());
        }
        let p = CscMatrix::new(n + e, n + e, p_colptr, p_rowval, p_nzval);
        let mut q = vec![0.0; n + e];
        if self.objective {
            q[..n].copy_from_slice(self.gradient);
        }
        for value in &mut q[n..] {
            *value = self.penalty;
        }
        let nf = layout.row_start;
        let mut cones = Vec::with_capacity(2 + layout.curved.len());
        if nf > 0 {
            cones.push(SupportedConeT::ZeroConeT(nf));
        }
        if layout.cone_start > nf {
            cones.push(SupportedConeT::NonnegativeConeT(layout.cone_start - nf));
        }
        for _ in &layout.curved {
            cones.push(SupportedConeT::SecondOrderConeT(3));
        }
        let settings = DefaultSettings {
            verbose: false,
            tol_gap_abs: tolerance,
            tol_gap_rel: tolerance,
            tol_feas: tolerance,
            presolve_enable: false,
            // Iterative refinement of the KKT solves (a product with the KKT matrix and another
            // triangular solve per refinement step) took about 40 % of the QP time at 8 to 32 rays
            // of eight_ray_fourier, without changing which QPs solve or the optima reached.
            iterative_refinement_enable: false,
            max_threads: 1,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        solver.solve();
        use clarabel::solver::SolverStatus as Qp;
        if !matches!(solver.solution.status, Qp::Solved | Qp::AlmostSolved) {
            return None;
        }
        self.solution_of(&solver.solution, rows, &layout)
    }

    /// The step (clipped into its box) and the rows' multipliers of clarabel's solution.
    fn solution_of(
        &self,
        solution: &clarabel::solver::DefaultSolution<f64>,
        rows: &[usize],
        layout: &QpLayout,
    ) -> Option<QpSolution> {
        let n = self.gradient.len();
        let mut step = solution.x[..n].to_vec();
        // Interior-point solutions sit within the tolerance of the box: clip them into it.
        for j in 0..n {
            step[j] = if self.fixed[j] { 0.0 } else { step[j].clamp(self.lower[j], self.upper[j]) };
        }
        if step.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut multipliers = vec![0.0; rows.len()];
        for (position, &k) in layout.linear.iter().enumerate() {
            multipliers[k] = solution.z[layout.row_start + position].max(0.0);
        }
        for (position, &k) in layout.curved.iter().enumerate() {
            let first = layout.cone_start + 3 * position;
            multipliers[k] = (ROOT_HALF * (solution.z[first] + solution.z[first + 2])).max(0.0);
        }
        Some(QpSolution { step, rows: rows.to_vec(), multipliers })
    }

    /// The constraint matrix A of the QP (`A x + s = b`, columns d then the slacks t), built by
    /// column from the rows' nonzeros.
    fn constraint_matrix(&self, rows: &[usize], layout: &QpLayout) -> CscMatrix<f64> {
        let n = self.gradient.len();
        let QpLayout { elastic: e, row_start, slack_start, upper_start, lower_start, cone_start, .. } = *layout;
        // The entries by column (rows ascending within each column).
        let mut by_column: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n + e];
        for (position, j) in (0..n).filter(|&j| self.fixed[j]).enumerate() {
            by_column[j].push((position, 1.0));
        }
        for (position, &k) in layout.linear.iter().enumerate() {
            let (columns, values) = self.jacobian.row(rows[k]);
            for (&j, &value) in columns.iter().zip(values) {
                if value != 0.0 {
                    by_column[j].push((row_start + position, value));
                }
            }
            if let Some(t) = layout.slack_of[k] {
                by_column[t].push((row_start + position, -1.0));
            }
        }
        for (i, column) in (n..n + e).enumerate() {
            by_column[column].push((slack_start + i, -1.0));
        }
        for (i, &j) in layout.free.iter().enumerate() {
            by_column[j].push((upper_start + i, 1.0));
            by_column[j].push((lower_start + i, -1.0));
        }
        for (position, &k) in layout.curved.iter().enumerate() {
            let first = cone_start + 3 * position;
            let (columns, values) = self.jacobian.row(rows[k]);
            for (&j, &value) in columns.iter().zip(values) {
                by_column[j].push((first, ROOT_HALF * value));
                by_column[j].push((first + 2, ROOT_HALF * value));
            }
            let (columns, values) = self.curvature.directions.row(rows[k]);
            for (&j, &value) in columns.iter().zip(values) {
                by_column[j].push((first + 1, -value));
            }
            if let Some(t) = layout.slack_of[k] {
                by_column[t].push((first, -ROOT_HALF));
                by_column[t].push((first + 2, -ROOT_HALF));
            }
        }
        let stored: usize = by_column.iter().map(Vec::len).sum();
        let mut colptr = Vec::with_capacity(n + e + 1);
        let mut rowval = Vec::with_capacity(stored);
        let mut nzval = Vec::with_capacity(stored);
        colptr.push(0);
        for column in &mut by_column {
            // (A cone's middle row, from u, comes after its other two, from J.)
            column.sort_unstable_by_key(|entry| entry.0);
            debug_assert!(column.windows(2).all(|pair| pair[0].0 < pair[1].0));
            for &(row, value) in column.iter() {
                rowval.push(row);
                nzval.push(value);
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(layout.total_rows, n + e, colptr, rowval, nzval)
    }

    /// The QP's constants b (`A x + s = b`).
    fn constraint_constants(&self, rows: &[usize], layout: &QpLayout) -> Vec<f64> {
        let mut b = vec![0.0; layout.total_rows];
        for (position, &k) in layout.linear.iter().enumerate() {
            b[layout.row_start + position] = -self.constants[rows[k]];
        }
        for (i, &j) in layout.free.iter().enumerate() {
            b[layout.upper_start + i] = self.upper[j];
            b[layout.lower_start + i] = -self.lower[j];
        }
        for (position, &k) in layout.curved.iter().enumerate() {
            let first = layout.cone_start + 3 * position;
            let constant = self.constants[rows[k]];
            b[first] = ROOT_HALF * (1.0 - constant);
            b[first + 2] = ROOT_HALF * (-1.0 - constant);
        }
        b
    }

    /// The model's violation `Σ_r max(0, m_r(d))` over the rows (a row that holds at d = 0 counts
    /// only beyond the QP's accuracy, [`Subproblem::row_noise`]).
    fn linear_violation(&self, step: &[f64]) -> f64 {
        self.candidates
            .iter()
            .map(|&r| {
                let floor = if self.constants[r] > 0.0 { 0.0 } else { self.row_noise };
                (self.row_model(r, step) - floor).max(0.0)
            })
            .sum()
    }

    /// Row r's model `constant_r + J_r d + ½ (u_r·d)² / κ_r`.
    fn row_model(&self, r: usize, step: &[f64]) -> f64 {
        self.constants[r] + self.jacobian.row_dot(r, step) + self.curvature.term(r, step)
    }

    /// `g·d + ½ dᵀBd`.
    fn quadratic(&self, step: &[f64]) -> f64 {
        let mut value = dot(self.gradient, step);
        if let Some(hessian) = self.hessian {
            value += 0.5 * hessian.quadratic_form(step);
        }
        value
    }
}

/// The QP's rows: the `candidate` rows (near active, or once violated) whose linearization
/// `constant_r + J_r d` can reach 0 within the step box `lower ≤ d ≤ upper`. The others can never
/// bind in the QP, so leaving them out changes nothing but the QP's size.
fn select_rows(
    constants: &[f64],
    jacobian: &SparseRows,
    curvature: &Curvature,
    candidate: impl Fn(usize) -> bool,
    lower: &[f64],
    upper: &[f64],
) -> Vec<usize> {
    (0..constants.len())
        .filter(|&r| {
            if !candidate(r) {
                return false;
            }
            let (columns, values) = jacobian.row(r);
            let reach: f64 = columns.iter().zip(values).map(|(&j, &v)| (v * upper[j]).max(v * lower[j])).sum();
            constants[r] + reach + curvature.bound(r, lower, upper) > 0.0
        })
        .collect()
}

/// Up to this many variables the SQP uses the problem's exact Lagrangian Hessian where it has one
/// (a dense n × n matrix, its eigendecomposition every iteration and a dense block in the QP).
pub const EXACT_HESSIAN_MAX_VARIABLES: usize = 128;

/// Second-order corrections per iteration with the exact Hessian.
pub const EXACT_HESSIAN_CORRECTIONS: usize = 3;

/// Eigenvalues of the exact Hessian below this fraction of the largest |eigenvalue| are raised
/// to it.
pub const EIGENVALUE_FLOOR: f64 = 1e-8;

/// The multipliers for the exact Hessian: a row linearized as its adjacent peak passes its
/// multiplier to the peak's row (its model's curvature is the peak's).
fn peak_multipliers(multipliers: &[(usize, f64)], shared_samples: &[(usize, usize)]) -> Vec<(usize, f64)> {
    multipliers
        .iter()
        .map(|&(row, lambda)| match shared_samples.binary_search_by_key(&row, |pair| pair.0) {
            Ok(k) => (shared_samples[k].1, lambda),
            Err(_) => (row, lambda),
        })
        .collect()
}

/// `S H S` (S = diag(scale), H dense row-major) with its eigenvalues below
/// [`EIGENVALUE_FLOOR`] × the largest |eigenvalue| raised to that floor: the positive definite
/// matrix closest to it with the same eigenvectors (its negative curvature dropped; the trust
/// region bounds the steps there). None if H is not finite or the eigensolver fails.
fn positive_part(hessian: &[f64], scale: &[f64]) -> Option<Vec<f64>> {
    let n = scale.len();
    if hessian.len() != n * n || hessian.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let scaled = faer::Mat::from_fn(n, n, |i, j| 0.5 * (hessian[i * n + j] + hessian[j * n + i]) * scale[i] * scale[j]);
    let eigen = scaled.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let values = eigen.S().column_vector();
    let largest = (0..n).fold(0.0f64, |m, k| m.max(values[k].abs()));
    let floor = EIGENVALUE_FLOOR * largest.max(f64::MIN_POSITIVE);
    let vectors = eigen.U();
    let weighted = faer::Mat::from_fn(n, n, |i, k| vectors[(i, k)] * values[k].max(floor));
    let product = &weighted * vectors.transpose();
    let out: Vec<f64> = (0..n * n).map(|k| product[(k / n, k % n)]).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// `a · b`.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `∞`-norm.
fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// `g + Jᵀλ` over the given rows: the scaled gradient of the Lagrangian of the minimization.
fn lagrangian_gradient(iterate: &Iterate, rows: &[usize], multipliers: &[f64]) -> Vec<f64> {
    let mut out = iterate.gradient.clone();
    for (&r, &lambda) in rows.iter().zip(multipliers) {
        if lambda != 0.0 {
            iterate.jacobian.add_row_to(r, lambda, &mut out);
        }
    }
    out
}

/// Where the problem's scaling and bounds live during a solve.
struct Scaling {
    /// `s_j`: the range `u − l`, or 1 when infinite or zero.
    scale: Vec<f64>,
    /// Lower bounds.
    lower: Vec<f64>,
    /// Upper bounds.
    upper: Vec<f64>,
    /// `l_j = u_j`.
    fixed: Vec<bool>,
}

impl Scaling {
    fn new(problem: &dyn NlpProblem) -> Self {
        let lower = problem.lower_bounds().to_vec();
        let upper = problem.upper_bounds().to_vec();
        let scale = lower
            .iter()
            .zip(&upper)
            .map(|(l, u)| {
                let range = u - l;
                if range.is_finite() && range > 0.0 { range } else { 1.0 }
            })
            .collect();
        let fixed = lower.iter().zip(&upper).map(|(l, u)| l == u).collect();
        Self { scale, lower, upper, fixed }
    }

    /// `x + s ⊙ d`, clamped to the bounds.
    fn moved(&self, x: &[f64], step: &[f64]) -> Vec<f64> {
        (0..x.len()).map(|j| (x[j] + self.scale[j] * step[j]).clamp(self.lower[j], self.upper[j])).collect()
    }

    /// The box of the scaled step at `x`: bounds ∩ trust region.
    fn step_box(&self, x: &[f64], radius: f64) -> (Vec<f64>, Vec<f64>) {
        let n = x.len();
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        for j in 0..n {
            if self.fixed[j] {
                continue;
            }
            lo[j] = ((self.lower[j] - x[j]) / self.scale[j]).max(-radius).min(0.0);
            hi[j] = ((self.upper[j] - x[j]) / self.scale[j]).min(radius).max(0.0);
        }
        (lo, hi)
    }

    /// The iterate from exact values and derivatives at `x`. With `exact_hessian` the rows keep
    /// no peak-curvature term (the Hessian holds it) and a row whose maximum is a sample shared
    /// with the adjacent interval's peak is linearized as that peak.
    fn iterate(&self, x: Vec<f64>, exact: NlpValues, smooth: NlpValues, exact_hessian: bool) -> Iterate {
        let n = x.len();
        let gradient: Vec<f64> =
            smooth.gradient.unwrap_or_default().iter().zip(&self.scale).map(|(g, s)| -g * s).collect();
        let mut jacobian = smooth.jacobian.unwrap_or_else(|| {
            let mut empty = SparseRows::with_capacity(n, exact.constraints.len(), 0);
            for _ in 0..exact.constraints.len() {
                empty.push_row(&[], &[]);
            }
            empty
        });
        jacobian.scale_columns(&self.scale);
        let rows = exact.constraints.len();
        let (curvature, shared_samples) = if exact_hessian {
            let shared = smooth.peak_curvature.map(|peaks| peaks.shared_samples).unwrap_or_default();
            for &(row, peak) in &shared {
                // The same series: the same columns.
                let peak_values = jacobian.row(peak).1.to_vec();
                jacobian.row_values_mut(row).copy_from_slice(&peak_values);
            }
            (Curvature::none(rows, n), shared)
        } else {
            (Curvature::of(smooth.peak_curvature.as_ref(), rows, &self.scale), Vec::new())
        };
        Iterate {
            x,
            objective: exact.objective,
            constraints: exact.constraints,
            gradient,
            jacobian,
            curvature,
            shared_samples,
        }
    }

    /// KKT residuals at the iterate with these multipliers: (stationarity, complementarity),
    /// relative to `max(1, ‖g‖∞)`.
    fn kkt(&self, iterate: &Iterate, rows: &[usize], multipliers: &[f64]) -> (f64, f64) {
        let residual = lagrangian_gradient(iterate, rows, multipliers);
        let mut stationarity = 0.0f64;
        for (j, r) in residual.iter().enumerate() {
            let at_lower = iterate.x[j] - self.lower[j] <= 1e-12 * self.scale[j];
            let at_upper = self.upper[j] - iterate.x[j] <= 1e-12 * self.scale[j];
            // Minimizing: at a lower bound a positive ∂L is balanced by the bound's multiplier.
            let violation = if self.fixed[j] || (at_lower && at_upper) {
                0.0
            } else if at_lower {
                (-r).max(0.0)
            } else if at_upper {
                r.max(0.0)
            } else {
                r.abs()
            };
            stationarity = stationarity.max(violation);
        }
        let complementarity =
            rows.iter().zip(multipliers).fold(0.0f64, |m, (&r, &l)| m.max((l * iterate.constraints[r]).abs()));
        let scale = norm_inf(&iterate.gradient).max(1.0);
        (stationarity / scale, complementarity / scale)
    }
}

/// Outcome of one trial point.
enum Trial {
    /// Exact values at the trial point were not finite.
    NotFinite,
    /// The trial point and its values, with the ratio ρ.
    Evaluated { x: Vec<f64>, values: Box<NlpValues>, ratio: f64 },
}

impl Solver for Sqp {
    fn name(&self) -> &'static str {
        "sqp"
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        self.settings.validate()
    }

    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
        Ok(crate::executor::execute(self, start, observer))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The QP of one variable d with the objective −d + ½d² and one row with a peak-curvature
    /// term `c + j d + ½ (u d)²/κ` (u = 2, κ = 4: the term is ½d²), solved with clarabel, against
    /// the solution by hand.
    fn solve_one(constant: f64, slope: f64, penalty: f64) -> QpSolution {
        let hessian = Hessian::identity(1, None);
        let mut jacobian = SparseRows::with_capacity(1, 1, 1);
        jacobian.push_row(&[0], &[slope]);
        let mut directions = SparseRows::with_capacity(1, 1, 1);
        directions.push_row(&[0], &[2.0]);
        let peaks = PeakCurvature { rows: vec![0], kappa: vec![4.0], directions, shared_samples: Vec::new() };
        let curvature = Curvature::of(Some(&peaks), 1, &[1.0]);
        let subproblem = Subproblem {
            hessian: Some(&hessian),
            objective: true,
            gradient: &[-1.0],
            jacobian: &jacobian,
            curvature: &curvature,
            constants: &[constant],
            candidates: &[0],
            lower: &[-10.0],
            upper: &[10.0],
            fixed: &[false],
            penalty,
            row_noise: 0.0,
        };
        assert!((subproblem.row_model(0, &[0.3]) - (constant + slope * 0.3 + 0.045)).abs() < 1e-15);
        subproblem.solve_rows(&[0], 1e-10).expect("clarabel solves the QP")
    }

    #[test]
    fn positive_part_keeps_the_eigenvectors_and_raises_negative_eigenvalues_to_the_floor() {
        // S H S = Q diag(4, −1, 0) Qᵀ with Q a rotation about (1, 1, 1) and S = diag(1, 2, 0.5).
        let (c, s) = (0.6f64, 0.8f64);
        let third: f64 = 1.0 / 3.0;
        let k = third.sqrt();
        let axis = [k, k, k];
        // Rodrigues: Q = c I + s [a]× + (1 − c) a aᵀ.
        let cross = [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]];
        let q: Vec<[f64; 3]> = (0..3)
            .map(|i| {
                let mut row = [0.0; 3];
                for (j, entry) in row.iter_mut().enumerate() {
                    *entry = if i == j { c } else { 0.0 } + s * cross[i][j] + (1.0 - c) * axis[i] * axis[j];
                }
                row
            })
            .collect();
        let with = |eigenvalues: [f64; 3]| -> Vec<f64> {
            (0..9).map(|e| (0..3).map(|m| q[e / 3][m] * eigenvalues[m] * q[e % 3][m]).sum()).collect()
        };
        let scale = [1.0, 2.0, 0.5];
        let scaled = with([4.0, -1.0, 0.0]);
        let hessian: Vec<f64> = (0..9).map(|e| scaled[e] / (scale[e / 3] * scale[e % 3])).collect();
        let positive = positive_part(&hessian, &scale).expect("finite");
        let floor = EIGENVALUE_FLOOR * 4.0;
        let expected = with([4.0, floor, floor]);
        for (got, want) in positive.iter().zip(&expected) {
            assert!((got - want).abs() <= 1e-12, "{positive:?} vs {expected:?}");
        }
        assert!(positive_part(&[f64::NAN; 9], &scale).is_none());
    }

    #[test]
    fn a_shared_sample_row_passes_its_multiplier_to_its_peak() {
        let shared = [(3, 10), (7, 10), (12, 20)];
        let mapped = peak_multipliers(&[(3, 0.5), (5, 1.0), (7, 0.25), (20, 2.0)], &shared);
        assert_eq!(mapped, vec![(10, 0.5), (5, 1.0), (10, 0.25), (20, 2.0)]);
    }

    #[test]
    fn a_curved_row_is_held_as_its_quadratic_model() {
        // −1/8 + ½d² ≤ 0 cuts the minimizer d = 1 to d = ½; −1 + d + λ d = 0 gives λ = 1.
        let qp = solve_one(-0.125, 0.0, 10.0);
        assert!((qp.step[0] - 0.5).abs() < 1e-7, "{:?}", qp.step);
        assert!((qp.multipliers[0] - 1.0).abs() < 1e-6, "{:?}", qp.multipliers);
        // −1/8 + d/4 + ½d² = 0 at d = (−1/2 + √(5/4))/2; −1 + d + λ(1/4 + d) = 0.
        let qp = solve_one(-0.125, 0.25, 10.0);
        let d = (-0.5 + 1.25f64.sqrt()) / 2.0;
        assert!((qp.step[0] - d).abs() < 1e-7, "{:?} vs {d}", qp.step);
        assert!((qp.multipliers[0] - (1.0 - d) / (0.25 + d)).abs() < 1e-6, "{:?}", qp.multipliers);
        // Violated at d = 0 (c = ½): elastic, −d + ½d² + ν(½ + ½d²) is least at d = 1/(1 + ν),
        // and the row's multiplier is ν.
        // (There the step is fixed by the objective alone, which the interior point meets to
        // its 1e-10 gap: the step to about its square root.)
        let qp = solve_one(0.5, 0.0, 10.0);
        assert!((qp.step[0] - 1.0 / 11.0).abs() < 1e-5, "{:?}", qp.step);
        assert!((qp.multipliers[0] - 10.0).abs() < 1e-5, "{:?}", qp.multipliers);
    }
}
