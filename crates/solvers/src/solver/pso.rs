//! Particle swarm optimization: the standard inertia-weight PSO with Deb's feasibility rules, a
//! ring (or global) neighbourhood and the guaranteed-convergence move for the best particle.
//!
//! argmin's `ParticleSwarm` ranks particles by one scalar cost, uses the global best only and
//! evaluates the swarm inside its own loop, so it can express neither the feasibility rules (a
//! pairwise comparison of (objective, violation)) nor an evaluation budget cut within an
//! iteration; this is the same algorithm (Zambrano-Bigiarini et al. 2013, §II.A, with Clerc's
//! constants) written out, with those additions.
//!
//! Each particle i has a position x_i, a velocity v_i and its best position p_i; l_i is the best
//! p_j of its neighbourhood (i − 1, i, i + 1 on a ring, or the whole swarm) and g the best of all.
//! Per iteration and variable d, with r₁, r₂ ~ U(0, 1):
//!
//! `v_id ← w v_id + c₁ r₁ (p_id − x_id) + c₂ r₂ (l_id − x_id)`, clipped to `±v_max (u_d − l_d)`;
//! `x_id ← x_id + v_id`, projected onto `[l_d, u_d]` (the velocity component is zeroed there: an
//! absorbing wall).
//!
//! The particle whose p is g instead samples around g (GCPSO, van den Bergh and Engelbrecht
//! 2002): `x_d ← g_d + w v_d + ρ (u_d − l_d)(1 − 2 r₁)`, with ρ doubled after more than 15 improvements
//! of g in a row and halved after more than 5 misses in a row, so the swarm does not stall at a
//! point that is not a local optimum.
//!
//! Points are compared by Deb's feasibility rules ([`Evaluator::is_better`]): a feasible point
//! beats an infeasible one, two feasible ones compare by objective, two infeasible ones by
//! violation. Ties keep the incumbent best (in a ring neighbourhood, the lowest index), and a
//! personal best moves to a point that ties with it, so a swarm on a plateau of equal values
//! (objective differences below rounding, near a smooth optimum) still gathers. The swarm first gathers in
//! the feasible set, then climbs the objective, with no penalty weight to tune.
//!
//! Particle 0 starts at the start point, the others uniformly in the bounds, with velocities
//! `(U(l, u) − x)/2` (SPSO 2007). Every random number is drawn in order from one ChaCha8 stream
//! seeded with [`RunSettings::seed`](crate::RunSettings::seed); the swarm is evaluated in parallel with rayon and the
//! results are taken in particle order, so the result does not depend on the number of threads.
//! The solve has converged when the swarm (positions and personal bests) spans at most
//! `tolerance × (u_d − l_d)` in every variable. A swarm closing in on an optimum on a curved
//! constraint boundary creeps along it and often spends the whole budget before it spans that
//! little (it is still improving; a larger `tolerance` ends it sooner). The evaluation budget is
//! never exceeded: the last iteration evaluates only the particles the budget has left.

use crate::check::{self, End::*, within};
use crate::executor::{IterativeSolver, Progress, Started, execute};
use crate::{Evaluator, Observer, SolveStart, Solver, SolverError, SolverReport, SolverStatus};
use finopt_problems::nlp::NlpValues;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// GCPSO doubles the leader's search radius after more than this many successes in a row
/// (van den Bergh and Engelbrecht's s_c).
const SUCCESSES: usize = 15;

/// GCPSO halves the leader's search radius after more than this many failures in a row (f_c).
const FAILURES: usize = 5;

/// The neighbourhood a particle follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// Particles i − 1, i and i + 1 (mod the swarm size): slower to gather, harder to fool.
    Ring,
    /// The whole swarm: the fastest to gather, the most prone to stop early.
    Global,
}

/// Settings of [`ParticleSwarm`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSwarmSettings {
    /// Number of particles (≥ 3). Default `None`: `20 + ⌊2√n⌋` for n variables, e.g. 22 for 2
    /// variables, 23 for 3, 33 for 48 (SPSO 2007's `10 + 2√n` plus 10: with a ring, fewer
    /// particles often stalled short of an optimum on a curved boundary in the tests).
    pub swarm_size: Option<usize>,
    /// Who each particle follows. Default [`Topology::Ring`].
    pub topology: Topology,
    /// Inertia weight w (in [0, 1)). Default `1/(2 ln 2)` ≈ 0.721.
    pub inertia: f64,
    /// Cognitive coefficient c₁, the pull to the particle's own best (≥ 0). Default `0.5 + ln 2`
    /// ≈ 1.193.
    pub cognitive: f64,
    /// Social coefficient c₂, the pull to the neighbourhood's best (≥ 0). Default `0.5 + ln 2` ≈
    /// 1.193.
    pub social: f64,
    /// Largest velocity per iteration, as a fraction of each variable's bound range (> 0).
    /// Default 0.5.
    pub max_velocity: f64,
    /// Most iterations after the initial swarm (≥ 1). Default 10,000.
    pub max_iterations: usize,
    /// Whether the swarm's best particle searches around the best point instead (GCPSO), so the
    /// swarm does not stall at a point that is not a local optimum. Default true.
    pub guaranteed_convergence: bool,
    /// GCPSO's initial search radius ρ, a fraction of each bound range (in (0, 1]). Default 0.1.
    pub search_radius: f64,
}

impl Default for ParticleSwarmSettings {
    fn default() -> Self {
        let ln2 = std::f64::consts::LN_2;
        Self {
            swarm_size: None,
            topology: Topology::Ring,
            inertia: 1.0 / (2.0 * ln2),
            cognitive: 0.5 + ln2,
            social: 0.5 + ln2,
            max_velocity: 0.5,
            max_iterations: 10_000,
            guaranteed_convergence: true,
            search_radius: 0.1,
        }
    }
}

impl ParticleSwarmSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        if let Some(size) = self.swarm_size.filter(|&size| size < 3) {
            return Err(check::invalid("swarm_size", format!("must be ≥ 3 (got {size})")));
        }
        within("inertia", self.inertia, Closed(0.0), Open(1.0))?;
        check::non_negative("cognitive", self.cognitive)?;
        check::non_negative("social", self.social)?;
        check::positive("max_velocity", self.max_velocity)?;
        check::at_least_one("max_iterations", self.max_iterations)?;
        within("search_radius", self.search_radius, Open(0.0), Closed(1.0))
    }

    /// The swarm size for `n` variables (the setting, or its default `20 + ⌊2√n⌋`).
    pub fn size_for(&self, n: usize) -> usize {
        self.swarm_size.unwrap_or(20 + (2.0 * (n as f64).sqrt()).floor() as usize)
    }
}

/// Particle swarm optimization with Deb's feasibility rules.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleSwarm {
    /// The settings.
    pub settings: ParticleSwarmSettings,
}

impl ParticleSwarm {
    /// Particle swarm with these settings.
    pub fn new(settings: ParticleSwarmSettings) -> Self {
        Self { settings }
    }
}

/// (objective, violation) of exact values; NaN makes a point worse than any other.
fn score(values: &NlpValues) -> (f64, f64) {
    let (objective, violation) = (values.objective, values.violation());
    if objective.is_finite() && violation.is_finite() {
        (objective, violation)
    } else {
        (f64::NEG_INFINITY, f64::INFINITY)
    }
}

/// Evaluates `points` in parallel and offers them to the evaluator in order; returns their scores.
fn evaluate(evaluator: &mut Evaluator<'_>, points: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let problem = evaluator.problem();
    let values: Vec<NlpValues> = points.par_iter().map(|x| problem.values(x)).collect();
    points
        .iter()
        .zip(&values)
        .map(|(x, v)| {
            evaluator.consider(x, v);
            score(v)
        })
        .collect()
}

impl Solver for ParticleSwarm {
    fn name(&self) -> &'static str {
        "pso"
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        self.settings.validate()
    }

    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
        start.require_variables()?;
        start.finite_ranges("the swarm is spread over the bounds, which must be finite")?;
        Ok(execute(self, start, observer))
    }
}

/// The swarm between iterations.
pub struct SwarmState {
    /// Each variable's bound range.
    range: Vec<f64>,
    /// The random stream.
    rng: ChaCha8Rng,
    /// Positions x_i.
    position: Vec<Vec<f64>>,
    /// Velocities v_i.
    velocity: Vec<Vec<f64>>,
    /// Personal bests p_i.
    best_position: Vec<Vec<f64>>,
    /// Their scores.
    best_score: Vec<(f64, f64)>,
    /// The index of g.
    global: usize,
    /// GCPSO's search radius ρ.
    radius: f64,
    /// GCPSO's improvements of g in a row.
    successes: usize,
    /// GCPSO's misses in a row.
    failures: usize,
    /// The convergence tolerance (of the spread, relative to the ranges).
    tolerance: f64,
}

impl SwarmState {
    /// The history entry: the best point so far and the largest velocity component.
    fn progress(&self, evaluator: &Evaluator<'_>) -> Progress {
        let (objective, violation) = evaluator.best().map_or((f64::NAN, f64::INFINITY), |b| (b.objective, b.violation));
        let step = self.velocity.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        Progress { objective, violation, step }
    }
}

/// Evaluations the budget has left.
fn budget_left(evaluator: &Evaluator<'_>) -> usize {
    let counts = evaluator.counts();
    evaluator.settings().max_evaluations.saturating_sub(counts.values + counts.gradients)
}

impl IterativeSolver for ParticleSwarm {
    type State = SwarmState;

    fn max_iterations(&self) -> usize {
        self.settings.max_iterations
    }

    fn init(&self, evaluator: &mut Evaluator<'_>, x0: Vec<f64>) -> Started<SwarmState> {
        let (problem, settings) = (evaluator.problem(), evaluator.settings());
        // Checked by `run`.
        let Ok(range) = crate::finite_bound_ranges(problem) else {
            return Started::Ended { status: SolverStatus::NumericalError, progress: None };
        };
        let n = problem.variable_count();
        let lower = problem.lower_bounds();
        let size = self.settings.size_for(n);
        let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
        // Initial swarm: the start, then uniform points; velocities (U(l, u) − x)/2.
        let mut position: Vec<Vec<f64>> = Vec::with_capacity(size);
        position.push(x0);
        for _ in 1..size {
            position.push((0..n).map(|d| lower[d] + range[d] * rng.random::<f64>()).collect());
        }
        let velocity: Vec<Vec<f64>> = position
            .iter()
            .map(|x| (0..n).map(|d| (lower[d] + range[d] * rng.random::<f64>() - x[d]) / 2.0).collect())
            .collect();
        let first = size.min(budget_left(evaluator));
        let mut scores = evaluate(evaluator, &position[..first]);
        scores.resize(size, (f64::NEG_INFINITY, f64::INFINITY));
        let mut global = 0;
        for i in 1..size {
            if evaluator.is_better(scores[i], scores[global]) {
                global = i;
            }
        }
        let state = SwarmState {
            range,
            rng,
            best_position: position.clone(),
            position,
            velocity,
            best_score: scores,
            global,
            radius: self.settings.search_radius,
            successes: 0,
            failures: 0,
            tolerance: settings.tolerance,
        };
        let progress = state.progress(evaluator);
        Started::Running { state, progress: Some(progress) }
    }

    fn terminate(&self, state: &mut SwarmState) -> Option<SolverStatus> {
        // Converged: the swarm (positions and personal bests) spans at most tolerance × range.
        let spread = (0..state.range.len()).all(|d| {
            let (low, high) = state
                .position
                .iter()
                .chain(&state.best_position)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x[d]), b.max(x[d])));
            high - low <= state.tolerance * state.range[d]
        });
        spread.then_some(SolverStatus::Converged)
    }

    fn next_iter(&self, state: &mut SwarmState, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus> {
        let s = &self.settings;
        let problem = evaluator.problem();
        let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
        let (size, n) = (state.position.len(), state.range.len());
        let global = state.global;
        // Move every particle (serially, so the random stream is in a fixed order).
        let g = state.best_position[global].clone();
        let leader = if s.guaranteed_convergence { Some(global) } else { None };
        let neighbour: Vec<usize> = (0..size)
            .map(|i| {
                if s.topology == Topology::Global {
                    return global;
                }
                let mut members = [(i + size - 1) % size, i, (i + 1) % size];
                members.sort_unstable();
                let mut l = members[0];
                for j in members {
                    if evaluator.is_better(state.best_score[j], state.best_score[l]) {
                        l = j;
                    }
                }
                l
            })
            .collect();
        for i in 0..size {
            for d in 0..n {
                let (r1, r2) = (state.rng.random::<f64>(), state.rng.random::<f64>());
                let limit = s.max_velocity * state.range[d];
                let x = state.position[i][d];
                let v = if leader == Some(i) {
                    // GCPSO: the leader samples around g, `x ← g + w v + ρ (1 − 2 r)`.
                    g[d] - x + s.inertia * state.velocity[i][d] + state.radius * state.range[d] * (1.0 - 2.0 * r1)
                } else {
                    s.inertia * state.velocity[i][d]
                        + s.cognitive * r1 * (state.best_position[i][d] - x)
                        + s.social * r2 * (state.best_position[neighbour[i]][d] - x)
                };
                let v = v.clamp(-limit, limit);
                let moved = x + v;
                let inside = moved.clamp(lower[d], upper[d]);
                state.position[i][d] = inside;
                state.velocity[i][d] = if inside == moved { v } else { 0.0 };
            }
        }
        let count = size.min(budget_left(evaluator));
        let scores = evaluate(evaluator, &state.position[..count]);
        let best_before = state.best_score[global];
        for (i, score) in scores.into_iter().enumerate() {
            if !evaluator.is_better(state.best_score[i], score) {
                state.best_score[i] = score;
                state.best_position[i] = state.position[i].clone();
            }
        }
        for i in 0..size {
            if evaluator.is_better(state.best_score[i], state.best_score[state.global]) {
                state.global = i;
            }
        }
        // The leader's search radius: doubled after SUCCESSES improvements of g in a row,
        // halved after FAILURES misses in a row; the counts restart with a new leader.
        if leader.is_some() {
            if state.global != global {
                (state.successes, state.failures) = (0, 0);
            } else if evaluator.is_better(state.best_score[state.global], best_before) {
                (state.successes, state.failures) = (state.successes + 1, 0);
            } else {
                (state.successes, state.failures) = (0, state.failures + 1);
            }
            if state.successes > SUCCESSES {
                state.radius = (2.0 * state.radius).min(1.0);
            } else if state.failures > FAILURES {
                state.radius *= 0.5;
            }
        }
        Ok(state.progress(evaluator))
    }
}
