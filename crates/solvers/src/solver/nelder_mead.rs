//! Nelder–Mead (argmin's [`argmin::solver::neldermead::NelderMead`] on `Vec<f64>`) with an exact
//! penalty, bound projection and restarts.
//!
//! argmin minimizes; the cost of a point x is
//!
//! `φ(x) = −f(P(x)) + μ (v(P(x)) + b(x))`,
//!
//! where `P` projects onto the bounds (the problem is only ever evaluated inside them),
//! `v = max(0, max_r c_r)` is the largest constraint violation (fin constraints are scaled by
//! their limits, so v is a fraction of a limit) and `b(x) = max_d |x_d − P(x)_d| / (u_d − l_d)` is
//! the relative distance outside the bounds (so the simplex does not wander on the flat outside).
//! The max penalty is exact, i.e. a constrained maximizer of f minimizes φ, once
//! `μ > Σ_r λ_r` (the sum of the Lagrange multipliers); `μ = penalty_weight × max(1, |f(x₀)|)`
//! with the start x₀, since a scaled constraint's multiplier is of the order of the objective.
//!
//! A run starts from the simplex `x₀, x₀ ± s (u_d − l_d) e_d` (the sign flipped where the vertex
//! would leave the bounds) and ends when the standard deviation of the vertices' costs falls
//! below `tolerance × max(1, |f(x₀)|)` (argmin's test: the simplex has collapsed), after
//! [`NelderMeadSettings::max_run_iterations`], or when the budget is spent. Then it restarts with
//! a fresh simplex around the best point so far (judged by the [`Evaluator`] with the feasibility
//! rules on exact values). A simplex that collapsed onto a constraint boundary creeps along it
//! only by about its own size, so the restarts cycle through the sizes
//! `s = initial_step × 10^−k`, k = 0 .. [`NelderMeadSettings::restart_scales`] − 1, flipping the
//! orientation after every cycle: some size fits the remaining distance to the optimum. Two
//! cycles of runs in a row that do not improve the best point (a feasible objective by more than
//! `tolerance × max(1, |f(x₀)|)`, the first feasible point, or the violation of an infeasible one
//! by more than `tolerance`) end the solve as converged.
//!
//! Every evaluation goes through the [`Evaluator`] (so counts and the best point are exact); the
//! budget is never exceeded: once it is spent, further costs are `+∞` without evaluating and the
//! solve stops after the current iteration.

use crate::check::{self, End::*, within};
use crate::executor::{IterativeSolver, Progress, Started, execute};
use crate::{BestPoint, Evaluator, Observer, SolveStart, Solver, SolverError, SolverReport, SolverStatus};
use argmin::core::{CostFunction, IterState, Problem, Solver as _, State};
use finopt_problems::nlp::NlpProblem;
use std::cell::RefCell;

/// Settings of [`NelderMead`].
#[derive(Clone, Debug, PartialEq)]
pub struct NelderMeadSettings {
    /// Edge of the initial simplex along each variable, as a fraction of the variable's bound
    /// range (in (0, 1]). Default 0.1.
    pub initial_step: f64,
    /// Number of simplex sizes the restarts cycle through: `initial_step × 10^−k` for
    /// k = 0 .. restart_scales − 1 (≥ 1). Default 5 (down to 10⁻⁵ of the ranges).
    pub restart_scales: usize,
    /// Weight of the exact penalty relative to `max(1, |f(x₀)|)` (> 0). Default 10⁴.
    pub penalty_weight: f64,
    /// Most Nelder–Mead iterations of one run before it restarts (≥ 1). Default 2,000.
    pub max_run_iterations: usize,
    /// Most restarts after the first run (the solve then ends with `max-iterations`). Default 200.
    pub max_restarts: usize,
    /// Reflection coefficient α (> 0). Default 1.
    pub reflection: f64,
    /// Expansion coefficient γ (> 1). Default 2.
    pub expansion: f64,
    /// Contraction coefficient ρ (in (0, 0.5], argmin's range). Default 0.5.
    pub contraction: f64,
    /// Shrink coefficient σ (in (0, 1]). Default 0.5.
    pub shrink: f64,
}

impl Default for NelderMeadSettings {
    fn default() -> Self {
        Self {
            initial_step: 0.1,
            restart_scales: 5,
            penalty_weight: 1e4,
            max_run_iterations: 2000,
            max_restarts: 200,
            reflection: 1.0,
            expansion: 2.0,
            contraction: 0.5,
            shrink: 0.5,
        }
    }
}

impl NelderMeadSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        within("initial_step", self.initial_step, Open(0.0), Closed(1.0))?;
        check::at_least_one("restart_scales", self.restart_scales)?;
        check::positive("penalty_weight", self.penalty_weight)?;
        check::at_least_one("max_run_iterations", self.max_run_iterations)?;
        check::positive("reflection", self.reflection)?;
        check::finite_above("expansion", self.expansion, 1.0)?;
        within("contraction", self.contraction, Open(0.0), Closed(0.5))?;
        within("shrink", self.shrink, Open(0.0), Closed(1.0))
    }
}

/// Nelder–Mead with an exact penalty, bound projection and restarts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NelderMead {
    /// The settings.
    pub settings: NelderMeadSettings,
}

impl NelderMead {
    /// Nelder–Mead with these settings.
    pub fn new(settings: NelderMeadSettings) -> Self {
        Self { settings }
    }
}

/// The penalized cost φ that argmin minimizes, evaluating through the shared [`Evaluator`].
struct PenaltyCost<'r, 'e, 'a> {
    evaluator: &'r RefCell<&'e mut Evaluator<'a>>,
    /// The penalty weight μ (objective units per unit of violation).
    weight: f64,
}

impl PenaltyCost<'_, '_, '_> {
    /// φ at x, or +∞ once the budget is spent (then x is not evaluated).
    fn phi(&self, x: &[f64]) -> f64 {
        let mut evaluator = self.evaluator.borrow_mut();
        let problem = evaluator.problem();
        let mut inside = x.to_vec();
        crate::clamp_to_bounds(problem, &mut inside);
        let mut outside = 0.0f64;
        for (k, (a, b)) in x.iter().zip(&inside).enumerate() {
            let range = problem.upper_bounds()[k] - problem.lower_bounds()[k];
            let range = if range.is_finite() && range > 0.0 { range } else { 1.0 };
            outside = outside.max((a - b).abs() / range);
        }
        // The best point is already known (the start, or a restart's centre): no evaluation.
        let (objective, violation) = match evaluator.best() {
            Some(best) if best.x == inside => (best.objective, best.violation),
            _ => {
                if evaluator.budget_spent().is_some() {
                    return f64::INFINITY;
                }
                let values = evaluator.values(&inside);
                (values.objective, values.violation())
            }
        };
        let phi = -objective + self.weight * (violation + outside);
        if phi.is_nan() { f64::INFINITY } else { phi }
    }
}

impl CostFunction for PenaltyCost<'_, '_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.phi(x))
    }
}

/// argmin's Nelder–Mead.
type Simplex = argmin::solver::neldermead::NelderMead<Vec<f64>, f64>;

/// One Nelder–Mead run (between restarts).
struct Run {
    /// argmin's solver.
    solver: Simplex,
    /// argmin's state.
    state: IterState<Vec<f64>, (), (), (), (), f64>,
    /// The simplex's best vertex after the last step.
    previous: Option<Vec<f64>>,
    /// Steps so far.
    iterations: usize,
    /// The best point when the run started.
    before: Option<BestPoint>,
}

/// The restarts' state.
pub struct NelderMeadState {
    /// The start.
    x0: Vec<f64>,
    /// The penalty weight μ.
    weight: f64,
    /// The objective change that counts as an improvement (tolerance × scale).
    improvement: f64,
    /// The runs started so far.
    runs: usize,
    /// Runs in a row without improvement.
    stalls: usize,
    /// The run in progress.
    run: Option<Run>,
}

impl NelderMead {
    /// Starts the next run from a simplex around the best point so far, or None if argmin
    /// refuses it (a numerical error).
    fn start_run(&self, state: &NelderMeadState, evaluator: &mut Evaluator<'_>) -> Option<Run> {
        let s = &self.settings;
        let before = evaluator.best().cloned();
        let center = before.as_ref().map_or_else(|| state.x0.clone(), |b| b.x.clone());
        // Sizes initial_step × 10^−k, k = 0 .. restart_scales − 1, in turn; the orientation
        // flips with every cycle.
        let cycle = s.restart_scales;
        let sign = if (state.runs / cycle).is_multiple_of(2) { 1.0 } else { -1.0 };
        let size = s.initial_step * 0.1f64.powi((state.runs % cycle) as i32);
        let vertices = simplex(evaluator.problem(), &center, size, sign);
        let sd_tolerance = state.improvement;
        let mut solver = Simplex::new(vertices)
            .with_sd_tolerance(sd_tolerance)
            .and_then(|nm| nm.with_alpha(s.reflection))
            .and_then(|nm| nm.with_gamma(s.expansion))
            .and_then(|nm| nm.with_rho(s.contraction))
            .and_then(|nm| nm.with_sigma(s.shrink))
            .ok()?;
        let cell = RefCell::new(evaluator);
        let mut problem = Problem::new(PenaltyCost { evaluator: &cell, weight: state.weight });
        let (run_state, _) = solver.init(&mut problem, IterState::new()).ok()?;
        let previous = run_state.get_param().cloned();
        Some(Run { solver, state: run_state, previous, iterations: 0, before })
    }

    /// Whether the run ended without improving the best point enough.
    fn stalled(&self, run: &Run, evaluator: &Evaluator<'_>, improvement: f64) -> bool {
        let settings = evaluator.settings();
        let feasible = |violation: f64| violation <= settings.feasibility_tolerance;
        let improved = match (&run.before, evaluator.best()) {
            (None, Some(_)) => true,
            (Some(old), Some(new)) => match (feasible(old.violation), feasible(new.violation)) {
                (true, true) => new.objective > old.objective + improvement,
                (false, true) => true,
                (false, false) => new.violation < old.violation - settings.tolerance,
                (true, false) => false,
            },
            _ => false,
        };
        !improved
    }
}

/// The simplex `x₀, x₀ + sign·δ_d e_d` with `δ_d = step × (u_d − l_d)` (or `step × max(1, |x₀_d|)`
/// for an unbounded variable), each edge flipped when it would leave the bounds.
fn simplex(problem: &dyn NlpProblem, center: &[f64], step: f64, sign: f64) -> Vec<Vec<f64>> {
    let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
    let mut vertices = vec![center.to_vec()];
    for d in 0..center.len() {
        let range = upper[d] - lower[d];
        let delta = if range.is_finite() { step * range } else { step * center[d].abs().max(1.0) };
        let mut vertex = center.to_vec();
        let forward = center[d] + sign * delta;
        vertex[d] = if forward >= lower[d] && forward <= upper[d] { forward } else { center[d] - sign * delta };
        vertices.push(vertex);
    }
    vertices
}

impl Solver for NelderMead {
    fn name(&self) -> &'static str {
        "nelder-mead"
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        self.settings.validate()
    }

    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
        start.require_variables()?;
        Ok(execute(self, start, observer))
    }
}

impl IterativeSolver for NelderMead {
    type State = NelderMeadState;

    /// The runs and restarts bound the iterations.
    fn max_iterations(&self) -> usize {
        usize::MAX
    }

    fn init(&self, evaluator: &mut Evaluator<'_>, x0: Vec<f64>) -> Started<NelderMeadState> {
        let settings = evaluator.settings();
        let start_objective = evaluator.values(&x0).objective;
        let scale = if start_objective.is_finite() { start_objective.abs().max(1.0) } else { 1.0 };
        let state = NelderMeadState {
            x0,
            weight: self.settings.penalty_weight * scale,
            improvement: settings.tolerance * scale,
            runs: 0,
            stalls: 0,
            run: None,
        };
        Started::Running { state, progress: None }
    }

    /// One Nelder–Mead step, after as many restarts as it takes to get one: a run ends when
    /// argmin says so or after `max_run_iterations` steps; the solve converges when
    /// 2 × `restart_scales` runs in a row improve nothing, and ends after `max_restarts`.
    fn next_iter(&self, state: &mut NelderMeadState, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus> {
        loop {
            if state.run.is_none() {
                if state.runs > self.settings.max_restarts {
                    return Err(SolverStatus::MaxIterations);
                }
                state.run = Some(self.start_run(state, evaluator).ok_or(SolverStatus::NumericalError)?);
                state.runs += 1;
            }
            let run = state.run.as_mut().expect("a run was just started");
            let ended = run.iterations == self.settings.max_run_iterations
                || argmin::core::Solver::<PenaltyCost, _>::terminate(&mut run.solver, &run.state).terminated();
            if !ended {
                if let Some(spent) = evaluator.budget_spent() {
                    return Err(spent);
                }
                let cell = RefCell::new(&mut *evaluator);
                let mut problem = Problem::new(PenaltyCost { evaluator: &cell, weight: state.weight });
                let current = std::mem::replace(&mut run.state, IterState::new());
                let (next, _) =
                    run.solver.next_iter(&mut problem, current).map_err(|_| SolverStatus::NumericalError)?;
                run.state = next;
                run.iterations += 1;
                // The step is the move of the simplex's best vertex.
                let best_vertex = run.state.get_param().cloned();
                let step = match (&run.previous, &best_vertex) {
                    (Some(a), Some(b)) => a.iter().zip(b).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())),
                    _ => 0.0,
                };
                run.previous = best_vertex;
                let (objective, violation) =
                    evaluator.best().map_or((f64::NAN, f64::INFINITY), |b| (b.objective, b.violation));
                return Ok(Progress { objective, violation, step });
            }
            if let Some(spent) = evaluator.budget_spent() {
                return Err(spent);
            }
            let run = state.run.take().expect("the run in progress");
            state.stalls = if self.stalled(&run, evaluator, state.improvement) { state.stalls + 1 } else { 0 };
            if state.stalls >= 2 * self.settings.restart_scales {
                return Err(SolverStatus::Converged);
            }
        }
    }
}
