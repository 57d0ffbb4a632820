//! Multi-start: one local solver from several seeded starting points, in parallel.
//!
//! Start 0 is the given start. The others are drawn from a ChaCha generator seeded with
//! `(seed, start index)`, so each start depends only on its index: the same seed gives the same
//! starts and the same result with one thread or many. For problems of up to
//! [`UNIFORM_START_MAX_VARIABLES`] variables the starts are uniform in the bounds; for larger ones
//! (Fourier gaits), a uniform draw in a 48-dimensional box is almost never near feasible, so the
//! starts perturb the given start by a uniform amount of ±`spread` × the bound range.

use crate::report::SolverReport;
use crate::{NoObserver, RunSettings, Solver, SolverError, check, solve_and_verify};
use finopt_problems::nlp::NlpProblem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Problems with at most this many variables draw their starts uniformly in the bounds.
pub const UNIFORM_START_MAX_VARIABLES: usize = 4;

/// Settings of a multi-start run.
#[derive(Clone, Debug, PartialEq)]
pub struct MultiStartSettings {
    /// Number of starts K (the given start included). Default 8.
    pub starts: usize,
    /// Perturbation of the given start, as a fraction of each bound range, for problems with
    /// more than [`UNIFORM_START_MAX_VARIABLES`] variables. Default 0.1.
    pub spread: f64,
}

impl Default for MultiStartSettings {
    fn default() -> Self {
        Self { starts: 8, spread: 0.1 }
    }
}

impl MultiStartSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        check::at_least_one("starts", self.starts)?;
        check::non_negative("spread", self.spread)
    }
}

/// One start of a multi-start run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartOutcome {
    /// Index of the start (0 = the given start).
    pub start_index: usize,
    /// The start point.
    pub start: Vec<f64>,
    /// The solver's verified report from there.
    pub report: SolverReport,
}

/// The result of a multi-start run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MultiStartReport {
    /// Index into `outcomes` of the best verified run.
    pub best_index: usize,
    /// Every run, in start order.
    pub outcomes: Vec<StartOutcome>,
    /// Wall time of the whole run, s.
    pub wall_time_s: f64,
}

impl MultiStartReport {
    /// The best run's report.
    pub fn best(&self) -> &SolverReport {
        &self.outcomes[self.best_index].report
    }

    /// Fraction of starts whose objective reaches `target` at a point feasible (within
    /// `feasibility_tolerance`) at the problem's own sampling.
    pub fn success_rate(&self, target: f64, feasibility_tolerance: f64) -> f64 {
        let hits = self
            .outcomes
            .iter()
            .filter(|o| o.report.violation <= feasibility_tolerance && o.report.objective >= target)
            .count();
        hits as f64 / self.outcomes.len() as f64
    }
}

/// The objective of a report whose verification passed, else None.
pub fn verified_objective(report: &SolverReport) -> Option<f64> {
    match &report.verification {
        Some(v) if v.feasible => Some(report.objective),
        _ => None,
    }
}

/// The `index`-th start point (0 = `start`).
pub fn start_point(
    problem: &dyn NlpProblem,
    start: &[f64],
    settings: &MultiStartSettings,
    seed: u64,
    index: usize,
) -> Vec<f64> {
    if index == 0 {
        return start.to_vec();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
    let uniform = problem.variable_count() <= UNIFORM_START_MAX_VARIABLES;
    (0..problem.variable_count())
        .map(|k| {
            let (l, u) = (lower[k], upper[k]);
            if l == u {
                return l;
            }
            let unit: f64 = rng.random();
            if uniform {
                l + (u - l) * unit
            } else {
                (start[k] + (2.0 * unit - 1.0) * settings.spread * (u - l)).clamp(l, u)
            }
        })
        .collect()
}

/// Runs `solver` from `settings.starts` starts in parallel and keeps the best result: feasible at
/// the problem's own sampling first (violation ≤ `run.feasibility_tolerance`), then the higher
/// objective; among infeasible ones the least violation. Every run's verification at every instant is
/// kept in its report. Each run gets the full `run` budget and seed `run.seed + index`.
pub fn multistart(
    solver: &dyn Solver,
    problem: &dyn NlpProblem,
    start: &[f64],
    run: &RunSettings,
    settings: &MultiStartSettings,
) -> Result<MultiStartReport, SolverError> {
    multistart_with_progress(solver, problem, start, run, settings, &|_, _| {}, None)
}

/// [`multistart`], calling `finished(starts done, starts in all)` as each start ends (from the
/// thread that ran it; the results do not depend on the order), and `observer` (if any) with
/// every start's iterations; a stop it requests ends every start.
pub fn multistart_with_progress(
    solver: &dyn Solver,
    problem: &dyn NlpProblem,
    start: &[f64],
    run: &RunSettings,
    settings: &MultiStartSettings,
    finished: &(dyn Fn(usize, usize) + Sync),
    observer: Option<&dyn crate::StartsObserver>,
) -> Result<MultiStartReport, SolverError> {
    settings.validate()?;
    let started = std::time::Instant::now();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Result<StartOutcome, SolverError>> = (0..settings.starts)
        .into_par_iter()
        .map(|index| {
            let point = start_point(problem, start, settings, run.seed, index);
            let run = RunSettings { seed: run.seed.wrapping_add(index as u64), ..run.clone() };
            let report = match observer {
                Some(shared) => {
                    solve_and_verify(solver, problem, &point, &run, &mut crate::StartObserver { start: index, shared })?
                }
                None => solve_and_verify(solver, problem, &point, &run, &mut NoObserver)?,
            };
            finished(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, settings.starts);
            Ok(StartOutcome { start_index: index, start: point, report })
        })
        .collect();
    let outcomes = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    let rank = |o: &StartOutcome| {
        let feasible = o.report.violation <= run.feasibility_tolerance && o.report.objective.is_finite();
        (feasible, if feasible { o.report.objective } else { -o.report.violation })
    };
    let mut best_index = 0;
    for (k, outcome) in outcomes.iter().enumerate().skip(1) {
        let (a, b) = (rank(outcome), rank(&outcomes[best_index]));
        if (a.0 && !b.0) || (a.0 == b.0 && a.1 > b.1) {
            best_index = k;
        }
    }
    Ok(MultiStartReport { best_index, outcomes, wall_time_s: started.elapsed().as_secs_f64() })
}
