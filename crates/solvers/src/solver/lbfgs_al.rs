//! L-BFGS inside an augmented Lagrangian (`lbfgs-al`).
//!
//! The problem is: maximize `f(x)` subject to `c_r(x) ≤ 0` for every row `r` and `l ≤ x ≤ u`.
//! The constraints are handled by the Powell–Hestenes–Rockafellar augmented Lagrangian for
//! inequalities; with a multiplier estimate `λ ≥ 0` and a penalty `μ > 0` each outer iteration
//! minimizes over `x` within the bounds
//!
//! ```text
//! L_A(x, λ, μ) = −s f(x) + (1/2μ) Σ_r [ max(0, λ_r + μ ĉ_r(x))² − λ_r² ]
//! ```
//!
//! where `s` scales the objective to unit size (see below) and `ĉ_r` is the constraint row as the
//! subproblem sees it (the smoothed model plus the corrections described below). Its gradient is
//! `−s ∇f + Jᵀ y` with `y_r = max(0, λ_r + μ ĉ_r)`, i.e. the gradient of the ordinary Lagrangian
//! with the multipliers `y`; the first-order update is therefore `λ ← y`, after which the
//! subproblem's final gradient is the Lagrangian's. The penalty grows by
//! [`LbfgsAlSettings::penalty_growth`] whenever the PHR infeasibility–complementarity measure
//! `V = max_r |max(ĉ_r, −λ_r/μ)|` fails to drop by [`LbfgsAlSettings::violation_decrease`]
//! (unless `V` is already below a tenth of the feasibility tolerance: a larger μ would then only
//! make the subproblem stiffer). The multipliers are safeguarded, `λ ≤`
//! [`LbfgsAlSettings::max_multiplier`], and so is the penalty, `μ ≤`
//! [`LbfgsAlSettings::max_penalty`].
//!
//! The objective is scaled by `s = 1/max(1, max_k |∂f/∂x_k| (u_k − l_k))` at the start, so that it
//! changes by O(1) across the box and the penalty and tolerances mean the same on every problem
//! (constraints are already scaled by their limits).
//!
//! The subproblem is solved by argmin's L-BFGS ([`argmin::solver::quasinewton::LBFGS`]) with the
//! Moré–Thuente line search on `Vec<f64>`, with the exact gradients of the differentiable model
//! ([`Evaluator::derivatives`]: for fins, smoothed Coulomb friction). Its gradient tolerance
//! starts at [`LbfgsAlSettings::initial_inner_tolerance`] and shrinks by
//! [`LbfgsAlSettings::inner_tolerance_decrease`] per outer iteration down to a tenth of
//! [`RunSettings::tolerance`].
//!
//! # Bounds: a smooth sine transform
//!
//! L-BFGS is unconstrained, so each free variable is written `x = l + (u − l)(1 + sin z)/2` and
//! the subproblem is solved over `z` (a variable with one finite bound uses `x = l + z²` or
//! `x = u − z²`; a variable with none is its own `z`; variables with `l = u` are fixed and left out).
//! A transform rather than projection because argmin's L-BFGS and line search know nothing of
//! bounds: projecting inside the cost would make the cost flat beyond a bound and break the
//! curvature pairs. The sine transform keeps every trial point inside the bounds (the model is
//! never evaluated outside them) and, unlike a logistic, reaches a bound at a finite `z`: near an
//! active bound with multiplier `ν > 0` the cost behaves like `ν (u − l)/4 · (z − π/2)²`, a
//! non-degenerate minimum in `z`, so L-BFGS converges to an active bound superlinearly instead of
//! creeping towards it. The price is that `dx/dz = 0` at every bound, so a bound the Lagrangian
//! wants to leave is a stationary point in `z` too: a start on a bound is moved inside by
//! `BOUND_INSET` of the range, before each subproblem a variable sitting on a bound whose
//! Lagrangian gradient points inside is moved the same way, and the convergence test uses the
//! projected gradient in `x`. The transform also scales each variable by its range, which suits
//! problems whose variables have different units (degrees and hertz).
//!
//! # Exact values
//!
//! Every outer iterate is evaluated with the exact model ([`Evaluator::values`]); the Evaluator
//! keeps the best of them by exact values, and that is the reported point. For fins the smoothed
//! and the true Coulomb torque differ by up to `k_c` near a reversal; the subproblem uses
//! `ĉ_r(x) = c̃_r(x) + (c_r(x_k) − c̃_r(x_k))` (smoothed rows shifted to match the exact ones at
//! the latest iterate `x_k`), so the method converges to points that are feasible for the exact
//! model, not just for the smoothed one. Every row is further tightened by
//! [`LbfgsAlSettings::constraint_margin`] × [`RunSettings::feasibility_tolerance`], so a converged
//! point is strictly inside the tolerance instead of straddling it.
//!
//! # Evaluations
//!
//! argmin's `CostFunction::cost` and `Gradient::gradient` take `&self`, so the [`Evaluator`] sits
//! in a `RefCell` shared by the argmin problem and the outer loop; every model evaluation goes
//! through it and is counted there. The line search asks for the cost and then the gradient at a
//! point; a small cache of recent points makes that one evaluation of the model. Each
//! subproblem starts from the previous iterate's stored derivatives (L_A depends on λ and μ only
//! through the stored values), so a new outer iteration costs no extra evaluation. The inner
//! solver refuses evaluations once only one is left in [`RunSettings::max_evaluations`], which is
//! kept for the exact check of its result.
//!
//! # Stopping
//!
//! Converged when, at an outer iterate, the exact violation is within
//! [`RunSettings::feasibility_tolerance`], `V` is too, and
//! - the projected gradient of the Lagrangian (in range-scaled variables `t = (x − l)/(u − l)`,
//!   scaled objective), `max_k |clamp(t_k − ∂L/∂t_k, 0, 1) − t_k|`, is at most
//!   [`RunSettings::tolerance`]; or
//! - at the finest inner tolerance, the multipliers moved by at most [`RunSettings::tolerance`] ×
//!   `max(1, ‖λ‖∞)`; or
//! - at the finest inner tolerance, for three outer iterations in a row, the exact objective
//!   changed by at most [`RunSettings::tolerance`] (relative) and the point by at most
//!   `√tolerance` of the largest range. This is the "as far as the arithmetic resolves" stop: with
//!   thousands of constraint rows and a stiff penalty, L-BFGS's cost-based line search cannot
//!   reduce the projected gradient to `1e-8` (on eight_ray_fourier it stalls near `1e-2` while the
//!   objective no longer changes in its tenth digit).
//!
//! Otherwise the solve ends at [`LbfgsAlSettings::max_outer_iterations`] (max-iterations), when
//! the budget is spent, or when the penalty is at its cap and the violation has stopped falling for
//! three outer iterations (an infeasible problem, reported Infeasible by the Evaluator).

#[cfg(doc)]
use crate::RunSettings;
use crate::check::{self, End::*, within};
use crate::executor::{IterativeSolver, Progress, Started, execute};
use crate::{Evaluator, Observer, SolveStart, Solver, SolverError, SolverReport, SolverStatus};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, State, TerminationReason};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use finopt_problems::nlp::NlpValues;
use std::cell::RefCell;
use std::collections::VecDeque;

/// Fraction of a variable's range by which a start on a bound, or an iterate stuck on a bound it
/// should leave, is moved inside (the sine transform's gradient vanishes on the bounds).
const BOUND_INSET: f64 = 1e-3;

/// Number of recent subproblem evaluations kept, so that argmin asking for the cost and then the
/// gradient at one point costs one model evaluation.
const CACHE_SIZE: usize = 4;

/// The penalty stops growing once the PHR measure `V` is below this fraction of the feasibility
/// tolerance (a larger μ would only make the subproblems stiffer).
const PENALTY_GROWTH_FLOOR: f64 = 0.1;

/// Consecutive feasible outer iterations with an unchanged objective and point after which the
/// solve is taken to have converged as far as the arithmetic resolves.
const STALL_ITERATIONS: usize = 3;

/// Outer iterations without a falling violation, with the penalty at its cap, after which the
/// problem is taken to be infeasible.
const INFEASIBLE_STALL: usize = 3;

/// Settings of [`LbfgsAugmentedLagrangian`].
#[derive(Clone, Debug, PartialEq)]
pub struct LbfgsAlSettings {
    /// Number of curvature pairs L-BFGS keeps. Default 7.
    pub memory: usize,
    /// Most augmented Lagrangian (outer) iterations. Default 60.
    pub max_outer_iterations: usize,
    /// Most L-BFGS iterations per subproblem. Default 1,000.
    pub max_inner_iterations: usize,
    /// Penalty μ of the first subproblem. Default 10.
    pub initial_penalty: f64,
    /// Factor by which μ grows when the violation does not fall enough. Default 10.
    pub penalty_growth: f64,
    /// μ grows when the infeasibility measure is above this fraction of its previous value.
    /// Default 0.25.
    pub violation_decrease: f64,
    /// Largest penalty. Default 1e12.
    pub max_penalty: f64,
    /// Largest multiplier (safeguard of the first-order update). Default 1e12.
    pub max_multiplier: f64,
    /// L-BFGS gradient tolerance (2-norm over the transformed variables, scaled objective) of the
    /// first subproblem. Default 1e-3.
    pub initial_inner_tolerance: f64,
    /// Factor by which the gradient tolerance shrinks per outer iteration, down to a tenth of
    /// [`RunSettings::tolerance`]. Default 0.1.
    pub inner_tolerance_decrease: f64,
    /// Every constraint is tightened by this fraction of [`RunSettings::feasibility_tolerance`].
    /// Default 0.5.
    pub constraint_margin: f64,
}

impl Default for LbfgsAlSettings {
    fn default() -> Self {
        Self {
            memory: 7,
            max_outer_iterations: 60,
            max_inner_iterations: 1000,
            initial_penalty: 10.0,
            penalty_growth: 10.0,
            violation_decrease: 0.25,
            max_penalty: 1e12,
            max_multiplier: 1e12,
            initial_inner_tolerance: 1e-3,
            inner_tolerance_decrease: 0.1,
            constraint_margin: 0.5,
        }
    }
}

impl LbfgsAlSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        check::at_least_one("memory", self.memory)?;
        check::at_least_one("max_outer_iterations", self.max_outer_iterations)?;
        check::at_least_one("max_inner_iterations", self.max_inner_iterations)?;
        check::positive("initial_penalty", self.initial_penalty)?;
        check::finite_above("penalty_growth", self.penalty_growth, 1.0)?;
        within("violation_decrease", self.violation_decrease, Open(0.0), Open(1.0))?;
        check::positive("max_penalty", self.max_penalty)?;
        if self.max_penalty < self.initial_penalty {
            return Err(check::invalid(
                "max_penalty",
                format!("must be ≥ initial_penalty = {} (got {})", self.initial_penalty, self.max_penalty),
            ));
        }
        check::positive("max_multiplier", self.max_multiplier)?;
        check::positive("initial_inner_tolerance", self.initial_inner_tolerance)?;
        within("inner_tolerance_decrease", self.inner_tolerance_decrease, Open(0.0), Closed(1.0))?;
        within("constraint_margin", self.constraint_margin, Closed(0.0), Open(1.0))
    }
}

/// L-BFGS (argmin) inside a PHR augmented Lagrangian, bounds by a sine transform.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LbfgsAugmentedLagrangian {
    /// The settings.
    pub settings: LbfgsAlSettings,
}

impl LbfgsAugmentedLagrangian {
    /// The solver with these settings.
    pub fn new(settings: LbfgsAlSettings) -> Self {
        Self { settings }
    }
}

/// How one free variable is mapped from the unconstrained `z`.
#[derive(Clone, Copy, Debug)]
enum Map {
    /// `x = l + h (1 + sin z)` with `h = (u − l)/2`.
    Sine { lower: f64, half_range: f64 },
    /// `x = l + z²`.
    Lower(f64),
    /// `x = u − z²`.
    Upper(f64),
    /// `x = z`.
    Identity,
}

/// The map from the unconstrained variables `z` of the subproblem to `x` within the bounds.
struct Transform {
    /// `x` with the fixed variables set (the free ones are overwritten).
    template: Vec<f64>,
    /// Free variables: index into `x` and map.
    free: Vec<(usize, Map)>,
    /// Lower bounds.
    lower: Vec<f64>,
    /// Upper bounds.
    upper: Vec<f64>,
}

impl Transform {
    fn new(lower: &[f64], upper: &[f64]) -> Self {
        let mut free = Vec::new();
        for (k, (&l, &u)) in lower.iter().zip(upper).enumerate() {
            let map = match (l.is_finite(), u.is_finite()) {
                // l = u: fixed, not a variable of the subproblem.
                (true, true) if u <= l => continue,
                (true, true) => Map::Sine { lower: l, half_range: 0.5 * (u - l) },
                (true, false) => Map::Lower(l),
                (false, true) => Map::Upper(u),
                (false, false) => Map::Identity,
            };
            free.push((k, map));
        }
        Self { template: lower.to_vec(), free, lower: lower.to_vec(), upper: upper.to_vec() }
    }

    /// `x(z)`, clamped to the bounds against rounding.
    fn to_x(&self, z: &[f64]) -> Vec<f64> {
        let mut x = self.template.clone();
        for (&(k, map), &zk) in self.free.iter().zip(z) {
            let value = match map {
                Map::Sine { lower, half_range } => lower + half_range * (1.0 + zk.sin()),
                Map::Lower(l) => l + zk * zk,
                Map::Upper(u) => u - zk * zk,
                Map::Identity => zk,
            };
            x[k] = value.clamp(self.lower[k], self.upper[k]);
        }
        x
    }

    /// `dx_k/dz_k` for each free variable.
    fn dx_dz(&self, z: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .zip(z)
            .map(|(&(_, map), &zk)| match map {
                Map::Sine { half_range, .. } => half_range * zk.cos(),
                Map::Lower(_) => 2.0 * zk,
                Map::Upper(_) => -2.0 * zk,
                Map::Identity => 1.0,
            })
            .collect()
    }

    /// A `z` with `x(z) ≈ x`, moved off the bounds (where `dx/dz = 0`) by [`BOUND_INSET`].
    fn to_z(&self, x: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .map(|&(k, map)| match map {
                Map::Sine { lower, half_range } => {
                    let s =
                        ((x[k] - lower) / half_range - 1.0).clamp(-1.0 + 2.0 * BOUND_INSET, 1.0 - 2.0 * BOUND_INSET);
                    s.asin()
                }
                Map::Lower(l) => (x[k] - l).max(BOUND_INSET).sqrt(),
                Map::Upper(u) => (u - x[k]).max(BOUND_INSET).sqrt(),
                Map::Identity => x[k],
            })
            .collect()
    }

    /// Moves the variables that sit on a bound (within [`BOUND_INSET`]/100 of the range) while
    /// the Lagrangian's gradient `gradient_x` points inside by more than `tolerance` (in
    /// range-scaled units) to [`BOUND_INSET`] of the range inside. Says whether any moved.
    fn leave_bounds(&self, z: &mut [f64], gradient_x: &[f64], tolerance: f64) -> bool {
        let near = 0.01 * BOUND_INSET;
        let mut moved = false;
        for ((&(_, map), zk), &g) in self.free.iter().zip(z.iter_mut()).zip(gradient_x) {
            // Minimizing, the step −∂L/∂x points inside at a lower bound when ∂L/∂x < 0 and at an
            // upper bound when ∂L/∂x > 0.
            let target = match map {
                Map::Sine { half_range, .. } => {
                    // t = (1 + sin z)/2 ∈ [0, 1], ∂L/∂t = 2h ∂L/∂x.
                    let t = 0.5 * (1.0 + zk.sin());
                    let scaled = g * 2.0 * half_range;
                    if t <= near && scaled < -tolerance {
                        Some((2.0 * BOUND_INSET - 1.0).asin())
                    } else if t >= 1.0 - near && scaled > tolerance {
                        Some((1.0 - 2.0 * BOUND_INSET).asin())
                    } else {
                        None
                    }
                }
                Map::Lower(_) => (*zk * *zk <= near && g < -tolerance).then(|| BOUND_INSET.sqrt()),
                Map::Upper(_) => (*zk * *zk <= near && g > tolerance).then(|| BOUND_INSET.sqrt()),
                Map::Identity => None,
            };
            if let Some(target) = target {
                *zk = target;
                moved = true;
            }
        }
        moved
    }

    /// Range of each free variable, for scaling (1 for a half-bounded or free one).
    fn ranges(&self) -> Vec<f64> {
        self.free
            .iter()
            .map(|&(_, map)| match map {
                Map::Sine { half_range, .. } => 2.0 * half_range,
                _ => 1.0,
            })
            .collect()
    }
}

/// What stays fixed during one subproblem: multipliers, penalty, shifts, scales.
struct Subproblem<'d> {
    transform: &'d Transform,
    /// Multiplier estimates λ (safeguarded).
    multipliers: &'d [f64],
    /// Penalty μ.
    penalty: f64,
    /// Per-row additions to the smoothed constraints (exact shift + margin).
    shift: &'d [f64],
    /// Objective scale s.
    objective_scale: f64,
}

/// A point of the subproblem: the augmented Lagrangian and its gradients there.
#[derive(Clone)]
struct InnerPoint {
    /// The unconstrained variables.
    z: Vec<f64>,
    /// L_A.
    cost: f64,
    /// Size of the terms of L_A, `s|f| + (1/2μ) Σ (y_r² + λ_r²)`, the scale of its rounding.
    magnitude: f64,
    /// ∇_z L_A.
    gradient_z: Vec<f64>,
    /// ∇_x L_A over the free variables (= ∇_x of the Lagrangian with the updated multipliers).
    gradient_x: Vec<f64>,
    /// The smoothed model's values at x(z).
    values: NlpValues,
}

impl Subproblem<'_> {
    /// L_A and its gradients from the model's values and derivatives at `x(z)`.
    fn point(&self, z: &[f64], values: NlpValues) -> Option<InnerPoint> {
        let gradient = values.gradient.as_ref()?;
        let jacobian = values.jacobian.as_ref()?;
        let mu = self.penalty;
        // y_r = max(0, λ_r + μ ĉ_r); L_A = −s f + (1/2μ) Σ (y_r² − λ_r²).
        let mut penalty_sum = 0.0;
        let mut penalty_magnitude = 0.0;
        let mut active = Vec::new();
        for (r, (&c, (&lambda, &shift))) in
            values.constraints.iter().zip(self.multipliers.iter().zip(self.shift)).enumerate()
        {
            let y = (lambda + mu * (c + shift)).max(0.0);
            penalty_sum += y * y - lambda * lambda;
            penalty_magnitude += y * y + lambda * lambda;
            if y > 0.0 {
                active.push((r, y));
            }
        }
        let cost = -self.objective_scale * values.objective + penalty_sum / (2.0 * mu);
        let magnitude = (self.objective_scale * values.objective).abs() + penalty_magnitude / (2.0 * mu);
        // ∇_x L_A = −s ∇f + Jᵀ y, over the free variables only.
        let mut penalty_part = vec![0.0; gradient.len()];
        for &(r, y) in &active {
            jacobian.add_row_to(r, y, &mut penalty_part);
        }
        let gradient_x: Vec<f64> =
            self.transform.free.iter().map(|&(k, _)| -self.objective_scale * gradient[k] + penalty_part[k]).collect();
        let gradient_z: Vec<f64> = gradient_x.iter().zip(self.transform.dx_dz(z)).map(|(g, d)| g * d).collect();
        let finite = cost.is_finite() && gradient_z.iter().all(|g| g.is_finite());
        finite.then(|| InnerPoint { z: z.to_vec(), cost, magnitude, gradient_z, gradient_x, values })
    }
}

/// Mutable state the argmin problem shares with the outer loop.
struct Shared<'e, 'a> {
    evaluator: &'e mut Evaluator<'a>,
    /// Recent points (z, cost, ∇_z).
    cache: VecDeque<(Vec<f64>, f64, Vec<f64>)>,
    /// The lowest-cost point of the current subproblem.
    best: Option<InnerPoint>,
    /// Evaluations (values + gradients) the subproblem may use in total; one is kept for the
    /// exact check of its result.
    evaluation_limit: usize,
}

/// The subproblem as argmin sees it (argmin's `cost` and `gradient` take `&self`, so the
/// Evaluator sits in a `RefCell`).
struct ArgminProblem<'s, 'd, 'e, 'a> {
    subproblem: &'s Subproblem<'d>,
    shared: &'s RefCell<Shared<'e, 'a>>,
}

impl ArgminProblem<'_, '_, '_, '_> {
    /// L_A and ∇_z L_A at z: from the cache, or one counted evaluation of the model.
    fn evaluate(&self, z: &[f64]) -> Result<(f64, Vec<f64>), ArgminError> {
        let mut shared = self.shared.borrow_mut();
        if let Some((_, cost, gradient)) = shared.cache.iter().find(|(cached, _, _)| cached.as_slice() == z) {
            return Ok((*cost, gradient.clone()));
        }
        let counts = shared.evaluator.counts();
        if counts.values + counts.gradients >= shared.evaluation_limit || shared.evaluator.budget_spent().is_some() {
            return Err(ArgminError::msg("lbfgs-al: budget spent"));
        }
        let x = self.subproblem.transform.to_x(z);
        let values = shared.evaluator.derivatives(&x);
        let point = self.subproblem.point(z, values).ok_or_else(|| ArgminError::msg("lbfgs-al: non-finite values"))?;
        let result = (point.cost, point.gradient_z.clone());
        if shared.cache.len() == CACHE_SIZE {
            shared.cache.pop_front();
        }
        shared.cache.push_back((z.to_vec(), point.cost, point.gradient_z.clone()));
        if shared.best.as_ref().is_none_or(|best| point.cost < best.cost) {
            shared.best = Some(point);
        }
        Ok(result)
    }
}

impl CostFunction for ArgminProblem<'_, '_, '_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, z: &Self::Param) -> Result<f64, ArgminError> {
        self.evaluate(z).map(|(cost, _)| cost)
    }
}

impl Gradient for ArgminProblem<'_, '_, '_, '_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, z: &Self::Param) -> Result<Vec<f64>, ArgminError> {
        self.evaluate(z).map(|(_, gradient)| gradient)
    }
}

/// ‖v‖₂.
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// Minimizes the subproblem from `start` (whose values are known) with L-BFGS, restarting it
/// (fresh memory) after a line-search failure while it still makes progress. Returns the best
/// point found.
fn solve_subproblem(
    subproblem: &Subproblem<'_>,
    shared: &RefCell<Shared<'_, '_>>,
    start: InnerPoint,
    memory: usize,
    max_iterations: usize,
    tolerance: f64,
) -> InnerPoint {
    {
        let mut state = shared.borrow_mut();
        state.cache.clear();
        state.cache.push_back((start.z.clone(), start.cost, start.gradient_z.clone()));
        state.best = Some(start);
    }
    let mut iterations_left = max_iterations as u64;
    loop {
        let (z, cost, magnitude, gradient) = {
            let state = shared.borrow();
            let best = state.best.as_ref().expect("the subproblem has a start point");
            (best.z.clone(), best.cost, best.magnitude, best.gradient_z.clone())
        };
        if norm(&gradient) <= tolerance || iterations_left == 0 {
            break;
        }
        let lbfgs: LBFGS<_, Vec<f64>, Vec<f64>, f64> = LBFGS::new(MoreThuenteLineSearch::new(), memory);
        // Tolerances: the gradient one is ours; the cost-change one (|Δ L_A| below 100 roundings of
        // its terms) only stops a run that the arithmetic no longer resolves.
        let lbfgs = lbfgs
            .with_tolerance_grad(tolerance)
            .and_then(|s| s.with_tolerance_cost(100.0 * f64::EPSILON * magnitude))
            .expect("tolerances are ≥ 0");
        // The cost is not configured: LBFGS::init sets it again, which would make the previous and
        // the current cost equal and stop the run at once; init takes it from the cache instead.
        let result = Executor::new(ArgminProblem { subproblem, shared }, lbfgs)
            .configure(|state| state.param(z).gradient(gradient).max_iters(iterations_left))
            .ctrlc(false)
            .run();
        let (iterations, line_search_failed) = match &result {
            Ok(run) => (
                run.state.get_iter(),
                matches!(run.state.get_termination_reason(), Some(TerminationReason::SolverExit(_))),
            ),
            // An error from the problem (the budget) ends the subproblem.
            Err(_) => break,
        };
        iterations_left = iterations_left.saturating_sub(iterations.max(1));
        let improved = shared.borrow().best.as_ref().is_some_and(|best| best.cost < cost);
        if !(line_search_failed && improved) {
            break;
        }
    }
    shared.borrow_mut().best.take().expect("the subproblem has a start point")
}

impl Solver for LbfgsAugmentedLagrangian {
    fn name(&self) -> &'static str {
        "lbfgs-al"
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        self.settings.validate()
    }

    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
        Ok(execute(self, start, observer))
    }
}

/// The outer (multiplier) iteration's state.
pub struct AugmentedLagrangianState {
    /// The bound transform x(z).
    transform: Transform,
    /// The iterate in z.
    z: Vec<f64>,
    /// The iterate in x.
    x: Vec<f64>,
    /// The free variables' ranges.
    ranges: Vec<f64>,
    /// The largest range.
    range_scale: f64,
    /// The objective's scale s.
    objective_scale: f64,
    /// The constraint shifts (exact − smoothed values, plus the margin).
    shift: Vec<f64>,
    /// λ.
    multipliers: Vec<f64>,
    /// μ.
    penalty: f64,
    /// The smoothed values (with derivatives) at the iterate.
    values: NlpValues,
    /// The PHR measure V of the previous iteration.
    previous_measure: f64,
    /// The inner solves' gradient tolerance.
    inner_tolerance: f64,
    /// The least violation so far (the infeasibility test).
    best_violation: f64,
    /// Iterations at the penalty cap without a lower violation.
    stalled: usize,
    /// Feasible iterations in a row that changed nothing (at the finest inner tolerance).
    unchanged_iterations: usize,
    /// The previous iterate's exact objective.
    previous_objective: f64,
    /// The status the last iteration's tests gave.
    stop: Option<SolverStatus>,
}

/// The constraint shifts: each row's exact minus smoothed value (0 where either is not finite)
/// plus `margin`.
fn shifts(exact: &NlpValues, smoothed: &NlpValues, margin: f64) -> Vec<f64> {
    (0..exact.constraints.len())
        .map(|r| {
            let correction = if exact.constraints[r].is_finite() && smoothed.constraints[r].is_finite() {
                exact.constraints[r] - smoothed.constraints[r]
            } else {
                0.0
            };
            correction + margin
        })
        .collect()
}

impl IterativeSolver for LbfgsAugmentedLagrangian {
    type State = AugmentedLagrangianState;

    fn max_iterations(&self) -> usize {
        self.settings.max_outer_iterations
    }

    fn init(&self, evaluator: &mut Evaluator<'_>, clamped: Vec<f64>) -> Started<AugmentedLagrangianState> {
        let (problem, settings, s) = (evaluator.problem(), evaluator.settings(), &self.settings);
        let transform = Transform::new(problem.lower_bounds(), problem.upper_bounds());
        let z = transform.to_z(&clamped);
        // x(z(start)): the start up to rounding, or moved off a bound it sat on.
        let x = transform.to_x(&z);
        let rows = problem.constraint_count();
        // The start: exact values (for the best point and the shifts) and derivatives (for the
        // objective scale and the first subproblem's start).
        let exact = evaluator.values(&x);
        let smoothed = evaluator.derivatives(&x);
        let finite_start = exact.objective.is_finite()
            && exact.constraints.iter().all(|c| c.is_finite())
            && smoothed.objective.is_finite()
            && smoothed.gradient.as_ref().is_some_and(|g| g.iter().all(|v| v.is_finite()));
        let progress = Some(Progress { objective: exact.objective, violation: exact.violation(), step: 0.0 });
        if !finite_start || smoothed.jacobian.is_none() || smoothed.constraints.len() != rows {
            return Started::Ended { status: SolverStatus::NumericalError, progress };
        }
        if transform.free.is_empty() {
            // Every variable is fixed: the start is the only point.
            return Started::Ended { status: SolverStatus::Converged, progress };
        }
        let ranges = transform.ranges();
        let range_scale = ranges.iter().fold(0.0f64, |m, r| m.max(*r));
        // s = 1/max(1, ‖∇f ∘ range‖∞): the objective changes by O(1) over the box at most.
        let objective_scale = {
            let gradient = smoothed.gradient.as_ref().map_or(&[][..], |g| g.as_slice());
            let largest =
                transform.free.iter().zip(&ranges).fold(0.0f64, |m, (&(k, _), r)| m.max((gradient[k] * r).abs()));
            1.0 / largest.max(1.0)
        };
        let state = AugmentedLagrangianState {
            shift: shifts(&exact, &smoothed, s.constraint_margin * settings.feasibility_tolerance),
            multipliers: vec![0.0; rows],
            penalty: s.initial_penalty,
            values: smoothed,
            previous_measure: f64::INFINITY,
            inner_tolerance: s.initial_inner_tolerance,
            best_violation: exact.violation(),
            stalled: 0,
            unchanged_iterations: 0,
            previous_objective: exact.objective,
            stop: None,
            transform,
            z,
            x,
            ranges,
            range_scale,
            objective_scale,
        };
        Started::Running { state, progress }
    }

    fn terminate(&self, state: &mut AugmentedLagrangianState) -> Option<SolverStatus> {
        state.stop.take()
    }

    fn next_iter(
        &self,
        state: &mut AugmentedLagrangianState,
        evaluator: &mut Evaluator<'_>,
    ) -> Result<Progress, SolverStatus> {
        let (settings, s) = (evaluator.settings(), &self.settings);
        let shared = RefCell::new(Shared {
            evaluator,
            cache: VecDeque::new(),
            best: None,
            evaluation_limit: settings.max_evaluations.saturating_sub(1),
        });
        let transform = &state.transform;
        let subproblem = Subproblem {
            transform,
            multipliers: &state.multipliers,
            penalty: state.penalty,
            shift: &state.shift,
            objective_scale: state.objective_scale,
        };
        let mut start_point = subproblem.point(&state.z, state.values.clone()).ok_or(SolverStatus::NumericalError)?;
        // A variable sitting on a bound that the Lagrangian wants to leave would stay there
        // (dx/dz = 0 on the bounds): move it inside by BOUND_INSET of its range.
        if transform.leave_bounds(&mut state.z, &start_point.gradient_x, settings.tolerance) {
            let x_moved = transform.to_x(&state.z);
            let moved = {
                let mut shared = shared.borrow_mut();
                let counts = shared.evaluator.counts();
                (counts.values + counts.gradients + 2 < settings.max_evaluations)
                    .then(|| shared.evaluator.derivatives(&x_moved))
            };
            let moved = moved.ok_or(SolverStatus::MaxEvaluations)?;
            start_point = subproblem.point(&state.z, moved).ok_or(SolverStatus::NumericalError)?;
        }
        let result = solve_subproblem(
            &subproblem,
            &shared,
            start_point,
            s.memory,
            s.max_inner_iterations,
            state.inner_tolerance,
        );
        let evaluator = shared.into_inner().evaluator;

        // The exact check of the new iterate (one evaluation was kept for it).
        let x_new = transform.to_x(&result.z);
        let counts = evaluator.counts();
        if counts.values + counts.gradients >= settings.max_evaluations {
            return Err(SolverStatus::MaxEvaluations);
        }
        let exact = evaluator.values(&x_new);
        let step = state.x.iter().zip(&x_new).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let stationarity = transform.projected_gradient(&x_new, &result.gradient_x, &state.ranges);
        let (measure, multiplier_change, largest_multiplier) = state.update_multipliers(&result, s.max_multiplier);
        let violation = exact.violation();
        let progress = Progress { objective: exact.objective, violation, step };

        let feasible = violation <= settings.feasibility_tolerance && measure <= settings.feasibility_tolerance;
        // Stationary: the projected gradient is within the tolerance, or the multipliers no longer
        // move (relative to the tolerance) at the finest inner tolerance. Or stalled: for
        // STALL_ITERATIONS feasible outer iterations at the finest inner tolerance, the
        // objective changed by at most the tolerance (relative) and the point by at most
        // √tolerance of the range: the subproblems no longer resolve any progress.
        let tolerance_floor = 0.1 * settings.tolerance;
        let finest = state.inner_tolerance <= tolerance_floor;
        let unchanged = finest
            && step <= settings.tolerance.sqrt() * state.range_scale
            && (exact.objective - state.previous_objective).abs()
                <= settings.tolerance * exact.objective.abs().max(1.0);
        state.unchanged_iterations = if feasible && unchanged { state.unchanged_iterations + 1 } else { 0 };
        state.previous_objective = exact.objective;
        let stationary = stationarity <= settings.tolerance
            || (finest && multiplier_change <= settings.tolerance * largest_multiplier.max(1.0));
        if feasible && (stationary || state.unchanged_iterations >= STALL_ITERATIONS) && exact.objective.is_finite() {
            state.stop = Some(SolverStatus::Converged);
            return Ok(progress);
        }
        // An infeasible problem: the penalty is at its cap and the violation no longer falls
        // (reported as the iteration limit; the report calls an infeasible best point infeasible).
        if violation < state.best_violation * (1.0 - 1e-6) {
            state.best_violation = violation;
            state.stalled = 0;
        } else if state.penalty >= s.max_penalty && violation > settings.feasibility_tolerance {
            state.stalled += 1;
            if state.stalled >= INFEASIBLE_STALL {
                state.stop = Some(SolverStatus::MaxIterations);
                return Ok(progress);
            }
        }
        // The penalty grows when V did not fall enough, unless V is already far within the
        // feasibility tolerance (then only the stationarity is left to reach).
        if measure > s.violation_decrease * state.previous_measure
            && measure > (PENALTY_GROWTH_FLOOR * settings.feasibility_tolerance).max(f64::EPSILON)
        {
            state.penalty = (state.penalty * s.penalty_growth).min(s.max_penalty);
        }
        state.previous_measure = measure;
        state.inner_tolerance = (state.inner_tolerance * s.inner_tolerance_decrease).max(tolerance_floor);
        state.shift = shifts(&exact, &result.values, s.constraint_margin * settings.feasibility_tolerance);
        state.z = result.z;
        state.x = x_new;
        state.values = result.values;
        Ok(progress)
    }
}

impl AugmentedLagrangianState {
    /// The PHR measure V = max_r |max(ĉ_r, −λ_r/μ)| at the subproblem's result and the
    /// first-order update λ ← max(0, λ + μ ĉ) (capped): (V, the largest change of a multiplier,
    /// the largest multiplier).
    fn update_multipliers(&mut self, result: &InnerPoint, max_multiplier: f64) -> (f64, f64, f64) {
        let (mut measure, mut change, mut largest) = (0.0f64, 0.0f64, 0.0f64);
        for r in 0..self.multipliers.len() {
            let c = result.values.constraints[r] + self.shift[r];
            measure = measure.max(c.max(-self.multipliers[r] / self.penalty).abs());
            let updated = (self.multipliers[r] + self.penalty * c).clamp(0.0, max_multiplier);
            change = change.max((updated - self.multipliers[r]).abs());
            largest = largest.max(updated);
            self.multipliers[r] = updated;
        }
        (measure, change, largest)
    }
}

impl Transform {
    /// The projected gradient of the Lagrangian in t = (x − l)/(u − l): max |clamp(t − ∂L/∂t) − t|
    /// over the free variables.
    fn projected_gradient(&self, x: &[f64], gradient_x: &[f64], ranges: &[f64]) -> f64 {
        self.free.iter().zip(gradient_x).zip(ranges).fold(0.0f64, |m, ((&(k, map), g), range)| {
            let scaled = g * range;
            let value = match map {
                Map::Sine { .. } => {
                    let t = (x[k] - self.lower[k]) / range;
                    ((t - scaled).clamp(0.0, 1.0) - t).abs()
                }
                Map::Lower(l) => (x[k] - (x[k] - scaled).max(l)).abs(),
                Map::Upper(u) => (x[k] - (x[k] - scaled).min(u)).abs(),
                Map::Identity => scaled.abs(),
            };
            m.max(value)
        })
    }
}
