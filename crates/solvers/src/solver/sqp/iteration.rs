//! The SQP iteration as a state machine ([`IterativeSolver`]): [`SqpState`] holds what one
//! iteration leaves to the next, and [`Sqp::next_iter`] is a sequence of named steps: prepare the
//! Hessian, build and solve the QP, steer the penalty, test KKT, try the step, correct it
//! (second order), accept or reject it, update the Hessian and the trust region, and set the
//! stopping tests that [`Sqp::terminate`] reports. The loop itself (budget, history, observer,
//! status) is the executor's ([`crate::executor::execute`]).

use super::*;
use crate::executor::{IterativeSolver, Progress, Started};

/// What one SQP iteration leaves to the next.
pub struct SqpState {
    /// The problem's scaling and bounds.
    scaling: Scaling,
    /// The iteration from which the exact Hessian is used, where the problem has one.
    exact_from: Option<usize>,
    /// Iterations so far.
    iteration: usize,
    /// Whether the exact Hessian is in use.
    exact_mode: bool,
    /// The current iterate.
    current: Iterate,
    /// Each row's weight of its peak-curvature term, learned from the trial steps.
    peak_weights: Vec<f64>,
    /// B.
    hessian: Hessian,
    /// The multipliers of the last QP, for the next exact Hessian.
    last_multipliers: Vec<(usize, f64)>,
    /// Whether the next BFGS update is the first (it scales B).
    first_update: bool,
    /// ν.
    penalty: f64,
    /// Δ.
    radius: f64,
    /// Length of the last QP step (scaled), the guess of the next one's.
    last_step: f64,
    /// Rows with a positive multiplier in the last QP.
    active: Vec<usize>,
    /// Rows once found violated at a trial point stay in the QP.
    forced: Vec<bool>,
    /// Consecutive failures (failed QP, non-finite values).
    failures: usize,
    /// The least violation of the stall test.
    best_violation: f64,
    /// Iterations without a 1 % drop of the violation.
    stalled_iterations: usize,
    /// The objective of the previous iterate.
    previous_objective: f64,
    /// The best objective of a feasible iterate.
    best_feasible_objective: f64,
    /// Feasible iterates in a row that raised the best feasible objective by almost nothing.
    small_changes: usize,
    /// Whether the KKT test ran (the report then carries the residual at its point).
    kkt_tested: bool,
    /// The status the last iteration's stopping tests gave.
    stop: Option<SolverStatus>,
}

/// The QP of an iteration, solved, with what steering and the penalty made of it.
struct SteeredQp {
    /// The solution.
    qp: QpSolution,
    /// The linearized violation left by its step.
    linear: f64,
}

impl SqpState {
    /// The history entry of the current iterate with this step.
    fn progress(&self, step: f64) -> Progress {
        Progress { objective: self.current.objective, violation: violation_max(&self.current.constraints), step }
    }

    /// Whether a row may enter the QP: near active, or once violated at a trial point.
    fn candidate(&self, threshold: f64, r: usize) -> bool {
        self.forced[r] || self.current.constraints[r] > -threshold
    }

    /// One more failure (a failed QP or non-finite values); the status if there were too many.
    fn fail(&mut self) -> Result<(), SolverStatus> {
        self.failures += 1;
        if self.failures > MAX_FAILURES { Err(SolverStatus::NumericalError) } else { Ok(()) }
    }
}

impl IterativeSolver for Sqp {
    type State = SqpState;

    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }

    fn init(&self, evaluator: &mut Evaluator<'_>, x0: Vec<f64>) -> Started<SqpState> {
        let (problem, settings, config) = (evaluator.problem(), evaluator.settings(), &self.settings);
        let n = problem.variable_count();
        let scaling = Scaling::new(problem);
        let exact = evaluator.values(&x0);
        let smooth = evaluator.derivatives(&x0);
        if !(finite(&exact, false) && finite(&smooth, true)) {
            return Started::Ended { status: SolverStatus::NumericalError, progress: None };
        }
        let row_count = exact.constraints.len();
        let exact_from = config
            .exact_hessian_after
            .filter(|_| n <= EXACT_HESSIAN_MAX_VARIABLES && problem.has_exact_lagrangian_hessian())
            .map(|after| after + 1);
        let exact_mode = exact_from == Some(1);
        let current = scaling.iterate(x0, exact, smooth, exact_mode);
        let violation = violation_max(&current.constraints);
        let state = SqpState {
            exact_from,
            iteration: 0,
            exact_mode,
            peak_weights: vec![1.0; row_count],
            hessian: Hessian::identity(n, if exact_mode { None } else { problem.variable_groups() }),
            last_multipliers: Vec::new(),
            first_update: true,
            penalty: config.initial_penalty,
            radius: config.initial_trust_radius,
            last_step: config.initial_trust_radius,
            active: Vec::new(),
            forced: vec![false; row_count],
            failures: 0,
            best_violation: violation,
            stalled_iterations: 0,
            previous_objective: current.objective,
            best_feasible_objective: if violation <= settings.feasibility_tolerance {
                current.objective
            } else {
                f64::NEG_INFINITY
            },
            small_changes: 0,
            kkt_tested: false,
            stop: None,
            current,
            scaling,
        };
        let progress = state.progress(0.0);
        Started::Running { state, progress: Some(progress) }
    }

    fn next_iter(&self, state: &mut SqpState, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus> {
        let (config, settings) = (&self.settings, evaluator.settings());
        state.iteration += 1;
        self.prepare_hessian(state, evaluator)?;
        let (lower, upper) = state.scaling.step_box(&state.current.x, state.radius);
        let current = &state.current;
        let rows = select_rows(
            &current.constraints,
            &current.jacobian,
            &current.curvature,
            |r| state.candidate(config.active_set_threshold, r),
            &lower,
            &upper,
        );
        // The QP's step is expected to be about as long as the last one.
        let guess = state.radius.min(2.0 * state.last_step);
        let mut subproblem = Subproblem {
            hessian: Some(&state.hessian),
            objective: true,
            gradient: &current.gradient,
            jacobian: &current.jacobian,
            curvature: &current.curvature,
            constants: &current.constraints,
            candidates: &rows,
            row_noise: (QP_NOISE * config.qp_tolerance).min(0.1 * settings.feasibility_tolerance),
            lower: &lower,
            upper: &upper,
            fixed: &state.scaling.fixed,
            penalty: state.penalty,
        };
        // Constraint generation starts from the rows active in the last QP and those within
        // reach of a fraction of the expected step.
        let mut initial = subproblem.reachable(WORKING_SET_REACH * guess);
        for &r in &state.active {
            initial[r] = true;
        }
        let Some(qp) = subproblem.solve(initial.clone(), config.qp_tolerance) else {
            state.fail()?;
            state.radius *= SHRINK_FACTOR;
            return Ok(state.progress(0.0));
        };
        let SteeredQp { qp, linear } = self.steer(&mut subproblem, qp, &initial, current, settings)?;
        state.penalty = subproblem.penalty;
        // The KKT test with the QP multipliers.
        let (stationarity, complementarity) = state.scaling.kkt(current, &qp.rows, &qp.multipliers);
        state.kkt_tested = true;
        let violation_now = violation_max(&current.constraints);
        if violation_now <= settings.tolerance.min(settings.feasibility_tolerance)
            && stationarity <= settings.tolerance
            && complementarity <= settings.tolerance
        {
            return Err(SolverStatus::Converged);
        }
        let merit_now = merit(state.penalty, current.objective, &current.constraints);
        let predicted =
            state.penalty * current.violation_sum() - subproblem.quadratic(&qp.step) - state.penalty * linear;
        let step_norm = norm_inf(&qp.step);
        state.last_step = step_norm;
        state.active = active_rows(&qp);
        if predicted.is_nan() || predicted <= 1e-15 * merit_now.abs().max(1e-300) || step_norm == 0.0 {
            // No model decrease is left at machine precision.
            let feasible = violation_now <= settings.feasibility_tolerance;
            return Err(if feasible { SolverStatus::Converged } else { SolverStatus::Infeasible });
        }
        let judge = Judge { scaling: &state.scaling, from: current, penalty: state.penalty, merit_now, predicted };
        let trial = judge.try_step(evaluator, &qp.step);
        learn_peak_weights(&mut state.peak_weights, current, &trial, &qp.step);
        if let Trial::Evaluated { values, .. } = &trial {
            for (r, c) in values.constraints.iter().enumerate() {
                if *c > 0.0 && !state.forced[r] && current.constraints[r] <= -config.active_set_threshold {
                    state.forced[r] = true;
                }
            }
        }
        let correction = Correction { subproblem, qp: &qp, lower: &lower, upper: &upper, step_norm };
        let (trial, taken_step) = match self.second_order_correction(state, &judge, &correction, &trial, evaluator) {
            Some((second, step)) => (second, step),
            None => (trial, qp.step.clone()),
        };
        let accepted = self.accept(state, trial, step_norm, evaluator)?;
        state.last_multipliers =
            qp.rows.iter().zip(&qp.multipliers).filter(|(_, l)| **l != 0.0).map(|(&r, &l)| (r, l)).collect();
        let moved = match accepted {
            Some((next, ratio)) => self.move_to(state, next, ratio, &qp, &taken_step),
            None => 0.0,
        };
        let progress = state.progress(moved);
        state.stop = self.stopping_tests(state, moved, settings);
        Ok(progress)
    }

    fn terminate(&self, state: &mut SqpState) -> Option<SolverStatus> {
        state.stop.take()
    }

    fn finish(&self, state: SqpState, problem: &dyn NlpProblem, report: &mut SolverReport) {
        // The residual of the reported point itself (not of the last QP's iterate).
        if state.kkt_tested {
            report.kkt = Some(crate::kkt::kkt_residual_at(problem, &report.x, report.history.len()));
        }
    }
}

/// The exact ℓ1 merit `−f + ν Σ max(0, c_r)`.
fn merit(penalty: f64, objective: f64, constraints: &[f64]) -> f64 {
    -objective + penalty * violation_sum(constraints)
}

/// The rows with a positive multiplier (relative to the largest) in a QP's solution.
fn active_rows(qp: &QpSolution) -> Vec<usize> {
    let largest = qp.multipliers.iter().fold(0.0f64, |m, l| m.max(*l));
    qp.rows.iter().zip(&qp.multipliers).filter(|(_, l)| **l > 1e-9 * largest.max(1.0)).map(|(r, _)| *r).collect()
}

/// Judges trial steps from an iterate by the ratio of actual to predicted merit reduction.
struct Judge<'a> {
    /// The scaling.
    scaling: &'a Scaling,
    /// The iterate the steps start from.
    from: &'a Iterate,
    /// ν.
    penalty: f64,
    /// The merit at `from`.
    merit_now: f64,
    /// The QP's predicted reduction.
    predicted: f64,
}

impl Judge<'_> {
    /// The trial point `x + s ⊙ step` with its exact values (one evaluation) and ratio ρ.
    fn try_step(&self, evaluator: &mut Evaluator<'_>, step: &[f64]) -> Trial {
        let x = self.scaling.moved(&self.from.x, step);
        let values = evaluator.values(&x);
        if !finite(&values, false) {
            return Trial::NotFinite;
        }
        let ratio = (self.merit_now - merit(self.penalty, values.objective, &values.constraints)) / self.predicted;
        Trial::Evaluated { x, values: Box::new(values), ratio }
    }
}

/// What a second-order correction starts from: the QP, its step box and its step's length.
struct Correction<'q, 'a> {
    /// The iteration's QP (its penalty the steered one).
    subproblem: Subproblem<'a>,
    /// Its solution.
    qp: &'q QpSolution,
    /// The step box.
    lower: &'q [f64],
    /// The step box.
    upper: &'q [f64],
    /// ‖d‖∞ of the QP step.
    step_norm: f64,
}

/// The term's weight is what the trial showed of it: the row's change beyond its linearization
/// over the (unweighted) term, within [PEAK_WEIGHT_MIN, 1]. Where moving the instant only shifts
/// the quantity in time (the quantity's own curvature in x then cancels the term) it falls; where
/// the quantity is flat around its peak it stays.
fn learn_peak_weights(weights: &mut [f64], current: &Iterate, trial: &Trial, step: &[f64]) {
    let Trial::Evaluated { values, .. } = trial else { return };
    for (r, weight) in weights.iter_mut().enumerate() {
        if !current.curvature.has(r) {
            continue;
        }
        let unweighted = current.curvature.term(r, step) / *weight;
        if unweighted > PEAK_WEIGHT_SIGNAL {
            let observed =
                (values.constraints[r] - current.constraints[r] - current.jacobian.row_dot(r, step)) / unweighted;
            *weight = observed.clamp(PEAK_WEIGHT_MIN, 1.0);
        }
    }
}

/// The constants `c(x + d) − J d − curvature term` of a second-order correction after the step
/// `d` reached `trial_constraints`.
fn corrected_constants(current: &Iterate, trial_constraints: &[f64], step: &[f64]) -> Vec<f64> {
    (0..trial_constraints.len())
        .map(|r| trial_constraints[r] - current.jacobian.row_dot(r, step) - current.curvature.term(r, step))
        .collect()
}

impl Sqp {
    /// At the switch iteration: the rows without their cones, shared samples as their peaks, B
    /// reset, the trust radius given back its initial size. In exact mode: B is the positive part
    /// of the exact Lagrangian Hessian with the last QP's multipliers.
    fn prepare_hessian(&self, state: &mut SqpState, evaluator: &mut Evaluator<'_>) -> Result<(), SolverStatus> {
        let problem = evaluator.problem();
        if !state.exact_mode && state.exact_from == Some(state.iteration) {
            let exact = evaluator.values(&state.current.x);
            let smooth = evaluator.derivatives(&state.current.x);
            if !(finite(&exact, false) && finite(&smooth, true)) {
                return Err(SolverStatus::NumericalError);
            }
            state.current = state.scaling.iterate(state.current.x.clone(), exact, smooth, true);
            state.hessian = Hessian::identity(problem.variable_count(), None);
            state.exact_mode = true;
            // BFGS's slow tail has shrunk the radius; Newton steps need their room back.
            state.radius = state.radius.max(self.settings.initial_trust_radius);
        }
        if state.exact_mode {
            let multipliers = peak_multipliers(&state.last_multipliers, &state.current.shared_samples);
            let dense = problem.exact_lagrangian_hessian(&state.current.x, -1.0, &multipliers);
            let positive = dense.and_then(|dense| positive_part(&dense, &state.scaling.scale));
            state.hessian.set_dense(&positive.ok_or(SolverStatus::NumericalError)?);
        }
        Ok(())
    }

    /// Steering: with violation left in the linearization, raise ν until the step removes a
    /// tenth of what the ℓ1 feasibility LP could remove within the same trust region; then the
    /// exact penalty, ν above the multipliers of the hard rows. Infeasible when the LP can remove
    /// nothing from an infeasible point.
    fn steer(
        &self,
        subproblem: &mut Subproblem<'_>,
        mut qp: QpSolution,
        initial: &[bool],
        current: &Iterate,
        settings: &crate::RunSettings,
    ) -> Result<SteeredQp, SolverStatus> {
        let config = &self.settings;
        let violation_now = current.violation_sum();
        let mut linear = subproblem.linear_violation(&qp.step);
        // (The LP is needed only when the step leaves more than 90 % of the violation: otherwise
        // it removes at least a tenth of it, and so of anything achievable.)
        // (A violation within the QP's own accuracy, QP_NOISE per row, is left alone: the
        // QP cannot remove it, and raising ν against it only spoils the model.)
        let noise = subproblem.row_noise * qp.rows.len().max(1) as f64;
        if violation_now > noise && linear > 0.9 * violation_now {
            let feasibility = Subproblem { hessian: None, objective: false, penalty: 1.0, ..*subproblem };
            let achievable = match feasibility.solve(initial.to_vec(), config.qp_tolerance) {
                Some(lp) => (violation_now - feasibility.linear_violation(&lp.step)).max(0.0),
                None => violation_now - linear,
            };
            if achievable <= 1e-10 * violation_now
                && violation_max(&current.constraints) > settings.feasibility_tolerance
            {
                return Err(SolverStatus::Infeasible);
            }
            while violation_now - linear < 0.1 * achievable && subproblem.penalty < config.max_penalty {
                subproblem.penalty = (subproblem.penalty * 10.0).min(config.max_penalty);
                match subproblem.solve(initial.to_vec(), config.qp_tolerance) {
                    Some(next) => qp = next,
                    None => break,
                }
                linear = subproblem.linear_violation(&qp.step);
            }
        }
        // Exact penalty: ν above the multipliers of the hard rows (an elastic row's multiplier
        // is at most ν already, and equals it while its slack is positive).
        let largest_multiplier = qp
            .rows
            .iter()
            .zip(&qp.multipliers)
            .filter(|(r, _)| current.constraints[**r] <= 0.0)
            .fold(0.0f64, |m, (_, l)| m.max(*l));
        subproblem.penalty =
            subproblem.penalty.max(((1.0 + config.penalty_margin) * largest_multiplier).min(config.max_penalty));
        Ok(SteeredQp { qp, linear })
    }

    /// Second-order correction: re-solve with the constants c(x + d) − J d, which accounts for
    /// the constraints' curvature along d. Tried for a rejected step, and for an acceptable one
    /// that leaves the feasible set (beyond the feasibility tolerance) which the current point is
    /// in: the max-over-interval rows bend (their argmax moves), and without the correction the
    /// iterates drift just outside. With the exact Hessian, corrections repeat while the
    /// corrected point is still infeasible (each from the last one's constants). The corrected
    /// trial and its step, when it replaces the first.
    fn second_order_correction(
        &self,
        state: &SqpState,
        judge: &Judge<'_>,
        correction: &Correction<'_, '_>,
        trial: &Trial,
        evaluator: &mut Evaluator<'_>,
    ) -> Option<(Trial, Vec<f64>)> {
        let (config, settings, current) = (&self.settings, evaluator.settings(), &state.current);
        let Trial::Evaluated { values, ratio, .. } = trial else { return None };
        let Correction { subproblem, qp, lower, upper, step_norm } = correction;
        let trial_violation = violation_max(&values.constraints);
        let leaves_feasible = trial_violation > settings.feasibility_tolerance
            && violation_max(&current.constraints) <= settings.feasibility_tolerance;
        if !((*ratio < config.acceptance_ratio
            || (leaves_feasible && settings.feasibility_tolerance >= FEASIBILITY_TOLERANCE))
            && violation_sum(&values.constraints) > 0.0
            && evaluator.budget_spent().is_none())
        {
            return None;
        }
        let candidate = |r: usize| state.candidate(config.active_set_threshold, r);
        let select =
            |constants: &[f64]| select_rows(constants, &current.jacobian, &current.curvature, candidate, lower, upper);
        let mut corrected = corrected_constants(current, &values.constraints, &qp.step);
        let mut rows_now = select(&corrected);
        let mut initial = Subproblem { constants: &corrected, candidates: &rows_now, ..*subproblem }
            .reachable(WORKING_SET_REACH * step_norm);
        for (k, &r) in qp.rows.iter().enumerate() {
            initial[r] |= qp.multipliers[k] > 0.0;
        }
        for (r, c) in values.constraints.iter().enumerate() {
            initial[r] |= *c > 0.0;
        }
        let rounds = if state.exact_mode { EXACT_HESSIAN_CORRECTIONS } else { 1 };
        let mut replacement = None;
        for _ in 0..rounds {
            let problem = Subproblem { constants: &corrected, candidates: &rows_now, ..*subproblem };
            let Some(soc) = problem.solve(initial.clone(), config.qp_tolerance) else { break };
            let second = judge.try_step(evaluator, &soc.step);
            let Trial::Evaluated { ratio: soc_ratio, values: soc_values, .. } = &second else { break };
            let soc_violation = violation_max(&soc_values.constraints);
            let next = (soc_violation > settings.feasibility_tolerance)
                .then(|| corrected_constants(current, &soc_values.constraints, &soc.step));
            for (r, c) in soc_values.constraints.iter().enumerate() {
                initial[r] |= *c > 0.0;
            }
            if *soc_ratio >= config.acceptance_ratio
                && (*ratio < config.acceptance_ratio || soc_violation < trial_violation)
            {
                replacement = Some((second, soc.step));
            }
            match next {
                Some(next) if evaluator.budget_spent().is_none() => {
                    rows_now = select(&next);
                    corrected = next;
                }
                _ => break,
            }
        }
        replacement
    }

    /// Accepts an acceptable trial (ρ ≥ acceptance_ratio) with its derivatives, as the next
    /// iterate and its ratio; otherwise shrinks the trust region. Too many failures in a row end
    /// the run.
    fn accept(
        &self,
        state: &mut SqpState,
        trial: Trial,
        step_norm: f64,
        evaluator: &mut Evaluator<'_>,
    ) -> Result<Option<(Iterate, f64)>, SolverStatus> {
        match trial {
            Trial::Evaluated { x, values, ratio } if ratio >= self.settings.acceptance_ratio => {
                let smooth = evaluator.derivatives(&x);
                if finite(&smooth, true) {
                    state.failures = 0;
                    return Ok(Some((state.scaling.iterate(x, *values, smooth, state.exact_mode), ratio)));
                }
                state.fail()?;
            }
            Trial::Evaluated { .. } => {}
            Trial::NotFinite => state.fail()?,
        }
        state.radius = SHRINK_FACTOR * step_norm;
        Ok(None)
    }

    /// Moves to the accepted iterate: the BFGS update of the Lagrangian's Hessian (damped BFGS
    /// mode), the trust region by ρ, the learned peak weights applied to the new rows. Returns
    /// the move's largest change of a variable.
    fn move_to(&self, state: &mut SqpState, next: Iterate, ratio: f64, qp: &QpSolution, taken_step: &[f64]) -> f64 {
        let config = &self.settings;
        let n = next.x.len();
        if !state.exact_mode {
            // BFGS on the Lagrangian with the new multipliers: y = ∇L(x⁺, λ) − ∇L(x, λ).
            let s: Vec<f64> = (0..n).map(|j| (next.x[j] - state.current.x[j]) / state.scaling.scale[j]).collect();
            let new_gradient = lagrangian_gradient(&next, &qp.rows, &qp.multipliers);
            let old_gradient = lagrangian_gradient(&state.current, &qp.rows, &qp.multipliers);
            let y: Vec<f64> = new_gradient.iter().zip(&old_gradient).map(|(a, b)| a - b).collect();
            state.hessian.update(&s, &y, config.bfgs_damping, state.first_update);
            state.first_update = false;
        }
        let taken = norm_inf(taken_step);
        if ratio < config.shrink_ratio {
            state.radius = SHRINK_FACTOR * taken;
        } else if ratio > EXPAND_RATIO && taken >= 0.99 * state.radius {
            state.radius = (2.0 * state.radius).min(config.max_trust_radius);
        }
        let moved = (0..n).fold(0.0f64, |m, j| m.max((next.x[j] - state.current.x[j]).abs()));
        state.current = next;
        for (r, weight) in state.peak_weights.iter().enumerate() {
            if state.current.curvature.has(r) && *weight != 1.0 {
                let root = weight.sqrt();
                state.current.curvature.directions.row_values_mut(r).iter_mut().for_each(|v| *v *= root);
            }
        }
        moved
    }

    /// The stopping tests after an iteration that moved by `moved`: converged when two feasible
    /// iterates in a row raise the best feasible objective by almost nothing, infeasible when the
    /// violation stalls, and the trust region's floor.
    fn stopping_tests(&self, state: &mut SqpState, moved: f64, settings: &crate::RunSettings) -> Option<SolverStatus> {
        let feasible_now = |violation: f64| violation <= settings.feasibility_tolerance;
        let current = &state.current;
        let violation = violation_max(&current.constraints);
        // Progress on the objective near the feasible set (an accepted step that raised it, at
        // a violation within 100 × the tolerance) is not a stall.
        let rising = moved > 0.0
            && violation <= 100.0 * settings.feasibility_tolerance
            && current.objective > state.previous_objective;
        if feasible_now(violation) && current.objective > state.best_feasible_objective {
            // A relative objective change below 1 % of the tolerance between feasible iterates
            // (twice in a row): converged.
            let change = (current.objective - state.best_feasible_objective) / current.objective.abs().max(1e-300);
            state.best_feasible_objective = current.objective;
            state.small_changes = if change <= 0.01 * settings.tolerance { state.small_changes + 1 } else { 0 };
            if state.small_changes >= 2 && settings.feasibility_tolerance >= FEASIBILITY_TOLERANCE {
                return Some(SolverStatus::Converged);
            }
        }
        state.previous_objective = current.objective;
        if violation > settings.feasibility_tolerance && !rising {
            if violation < 0.99 * state.best_violation {
                state.best_violation = violation;
                state.stalled_iterations = 0;
            } else {
                state.stalled_iterations += 1;
                if state.stalled_iterations >= self.settings.stall_iterations {
                    return Some(SolverStatus::Infeasible);
                }
            }
        } else {
            state.best_violation = violation;
            state.stalled_iterations = 0;
        }
        if state.radius < self.settings.min_trust_radius {
            return Some(if feasible_now(violation) { SolverStatus::Converged } else { SolverStatus::Infeasible });
        }
        None
    }
}
