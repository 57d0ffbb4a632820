//! Exhaustive grid search with zoom refinement: the ground truth for problems of up to four
//! variables.
//!
//! Level 0 evaluates a uniform grid of `m` points per variable over the bounds (spacing
//! `h_d = (u_d − l_d)/(m − 1)`). Every next level evaluates a new `m`-point grid over the window
//! `[x*_d − w h_d, x*_d + w h_d] ∩ [l_d, u_d]` around the best point x* so far (feasible first, then
//! least violation, by exact values), with `w` = [`GridSettings::zoom_cells`]; its spacing is
//! `2 w h_d/(m − 1)`, so each level shrinks the cells by `(m − 1)/(2w)` (20 × for 41 points). The
//! search has converged when every cell is at most `tolerance × (u_d − l_d)`.
//!
//! Where the best point lies on a constraint boundary, the best grid point alone is a poor guide:
//! the feasible grid points nearest the boundary lie up to a cell inside it, which costs the
//! objective about `|∇f| h`, while along the boundary the objective changes only quadratically,
//! so the best grid point may lie `~√h` away from the optimum, outside the next window. So after
//! the grid, every grid edge between a feasible and an infeasible neighbour whose infeasible end
//! has a higher objective than the best feasible point (so the boundary between them might too)
//! is bisected, all such edges at once, to full floating-point precision (dropping an edge once
//! its infeasible end falls below the best): the level's candidates then include the boundary
//! points on the grid lines, spaced about a cell apart along the boundary, and the best of them
//! lies within a cell of the optimum. The window covers every cell touching x*, so the optimum
//! is kept as long as the grid resolves the objective and the constraints (pick more points, or
//! a wider window, when it does not). And when x* lies within a cell of the window's edge (one
//! that is not a bound), the optimum may lie beyond it: the next level then moves the window to
//! be centred on x* at the same resolution instead of zooming in (this happens where the optimum
//! sits on a bound and a constraint at once, as on eight_ray_sine).
//!
//! Points are evaluated in parallel with rayon ([`NlpProblem::values`], exact model) and offered
//! to the [`Evaluator`] in grid order, so counts and the best point do not depend on the number
//! of threads. The evaluation budget is never exceeded: the last batch is cut to what is left.
//! The start point is not used.

use crate::check;
use crate::executor::{IterativeSolver, Progress, Started, execute};
use crate::{Evaluator, Observer, SolveStart, Solver, SolverError, SolverReport, SolverStatus};
#[cfg(doc)]
use finopt_problems::nlp::NlpProblem;
use rayon::prelude::*;

/// The most variables grid search accepts.
pub const MAX_VARIABLES: usize = 4;

/// Points evaluated between two checks of the time budget.
const BATCH: usize = 1024;

/// Settings of [`GridSearch`].
#[derive(Clone, Debug, PartialEq)]
pub struct GridSettings {
    /// Points per variable on every level, including both ends of the window (≥ 3; odd keeps
    /// the best point on the next grid). Default `None`: 41 for 1–2 variables, 17 for 3, 9 for 4
    /// (1,681, 4,913 and 6,561 points per level).
    pub points_per_dimension: Option<usize>,
    /// Half-width of the zoom window, in cells of the previous level (≥ 1). Default 1.
    pub zoom_cells: usize,
    /// Most levels, the uniform level 0 included (≥ 1). Default 60.
    pub max_levels: usize,
    /// Most grid edges straddling the feasible boundary that are bisected per level (those whose
    /// infeasible end has the highest objective first; 0 turns boundary location off). Default
    /// 256.
    pub boundary_edges: usize,
}

impl Default for GridSettings {
    fn default() -> Self {
        Self { points_per_dimension: None, zoom_cells: 1, max_levels: 60, boundary_edges: 256 }
    }
}

impl GridSettings {
    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        if let Some(m) = self.points_per_dimension {
            if m < 3 {
                return Err(check::invalid("points_per_dimension", format!("must be ≥ 3 (got {m})")));
            }
            if m.checked_pow(MAX_VARIABLES as u32).is_none_or(|total| total > 100_000_000) {
                return Err(check::invalid(
                    "points_per_dimension",
                    format!("{m}^{MAX_VARIABLES} points per level is more than 10^8"),
                ));
            }
        }
        check::at_least_one("zoom_cells", self.zoom_cells)?;
        check::at_least_one("max_levels", self.max_levels)
    }

    /// Points per variable for `n` variables (the setting, or its default for `n`).
    pub fn points_for(&self, n: usize) -> usize {
        self.points_per_dimension.unwrap_or(match n {
            0..=2 => 41,
            3 => 17,
            _ => 9,
        })
    }
}

/// Exhaustive grid search with zoom refinement, for up to [`MAX_VARIABLES`] variables.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GridSearch {
    /// The settings.
    pub settings: GridSettings,
}

impl GridSearch {
    /// Grid search with these settings.
    pub fn new(settings: GridSettings) -> Self {
        Self { settings }
    }
}

impl Solver for GridSearch {
    fn name(&self) -> &'static str {
        "grid"
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        self.settings.validate()
    }

    fn supports(&self, problem: &dyn finopt_problems::nlp::NlpProblem) -> Result<(), String> {
        let n = problem.variable_count();
        if n > MAX_VARIABLES {
            let m = self.settings.points_for(n);
            return Err(format!(
                "grid search needs m^n evaluations per level ({m}^{n} here) and handles at most \
                 {MAX_VARIABLES} variables (got {n}); use nelder-mead, pso or a gradient solver"
            ));
        }
        Ok(())
    }

    fn run(&self, start: SolveStart<'_>, observer: &mut dyn Observer) -> Result<SolverReport, SolverError> {
        start.require_variables()?;
        self.supports(start.problem).map_err(|reason| start.unsupported(reason))?;
        start.finite_ranges("grid search needs finite bounds")?;
        Ok(execute(self, start, observer))
    }
}

/// The search between levels.
pub struct GridState {
    /// Each variable's bound range.
    range: Vec<f64>,
    /// The window of the next level.
    low: Vec<f64>,
    /// The window of the next level.
    high: Vec<f64>,
    /// The grid spacing of the last level (none before the first).
    spacing: Option<Vec<f64>>,
    /// The status the last level ended with (its budget spent, or converged).
    stop: Option<SolverStatus>,
}

impl IterativeSolver for GridSearch {
    type State = GridState;

    fn max_iterations(&self) -> usize {
        self.settings.max_levels
    }

    fn init(&self, evaluator: &mut Evaluator<'_>, _x0: Vec<f64>) -> Started<GridState> {
        let problem = evaluator.problem();
        // Checked by `run`.
        let Ok(range) = crate::finite_bound_ranges(problem) else {
            return Started::Ended { status: SolverStatus::NumericalError, progress: None };
        };
        let (low, high) = (problem.lower_bounds().to_vec(), problem.upper_bounds().to_vec());
        Started::Running { state: GridState { range, low, high, spacing: None, stop: None }, progress: None }
    }

    fn terminate(&self, state: &mut GridState) -> Option<SolverStatus> {
        state.stop.take()
    }

    fn next_iter(&self, state: &mut GridState, evaluator: &mut Evaluator<'_>) -> Result<Progress, SolverStatus> {
        if let Some(spacing) = &state.spacing {
            self.zoom(state, spacing.clone(), evaluator);
        }
        let (spacing, stopped) = self.evaluate_level(evaluator, &state.low, &state.high);
        let Some(best) = evaluator.best() else {
            // Stopped before a value, or every value so far was NaN or infinite: nothing to zoom on.
            return Err(stopped.filter(|s| *s == SolverStatus::Stopped).unwrap_or(SolverStatus::NumericalError));
        };
        let cell = spacing.iter().fold(0.0f64, |worst, h| worst.max(*h));
        let progress = Progress { objective: best.objective, violation: best.violation, step: cell };
        let tolerance = evaluator.settings().tolerance;
        let converged = (0..spacing.len()).all(|k| spacing[k] <= tolerance * state.range[k]);
        state.stop = stopped.or(converged.then_some(SolverStatus::Converged));
        state.spacing = Some(spacing);
        Ok(progress)
    }
}

impl GridSearch {
    /// Evaluates the level's grid over the window `[low, high]` and bisects its boundary edges:
    /// the grid's spacing, and the budget's status if it ran out before the level was done.
    fn evaluate_level(
        &self,
        evaluator: &mut Evaluator<'_>,
        low: &[f64],
        high: &[f64],
    ) -> (Vec<f64>, Option<SolverStatus>) {
        let settings = evaluator.settings();
        let n = low.len();
        let m = self.settings.points_for(n);
        let per_level = m.pow(n as u32);
        let feasible = |score: (f64, f64)| score.1 <= settings.feasibility_tolerance;
        let spacing: Vec<f64> = (0..n).map(|k| (high[k] - low[k]) / (m - 1) as f64).collect();
        // The grid point with multi-index (i_1, ..., i_n), the last variable fastest; the
        // far end is set exactly so windows at a bound include the bound.
        let point = |index: usize| -> Vec<f64> {
            let mut x = vec![0.0; n];
            let mut rest = index;
            for k in (0..n).rev() {
                let i = rest % m;
                rest /= m;
                x[k] = if i == m - 1 { high[k] } else { low[k] + i as f64 * spacing[k] };
            }
            x
        };
        // The budget spent before the level is done, if it is.
        let mut stopped = None;
        let mut scores = Vec::with_capacity(per_level);
        while scores.len() < per_level {
            let end = per_level.min(scores.len() + BATCH);
            let points: Vec<Vec<f64>> = (scores.len()..end).map(point).collect();
            let done = evaluate(evaluator, &points);
            let cut = done.len() < points.len();
            scores.extend(done);
            stopped = evaluator.budget_spent().filter(|_| cut || scores.len() < per_level);
            if stopped.is_some() {
                break;
            }
        }

        // Locate the feasible boundary on the grid lines: bisect every edge between a
        // feasible and an infeasible neighbour whose infeasible end beats the best feasible
        // objective (so the boundary point between them may too), best first.
        let mut edges = Vec::new();
        if self.settings.boundary_edges > 0 && stopped.is_none() {
            let best_feasible = evaluator.best().filter(|b| b.violation <= settings.feasibility_tolerance);
            if let Some(best) = best_feasible {
                let mut stride = 1;
                for k in (0..n).rev() {
                    for index in 0..per_level {
                        if (index / stride) % m == m - 1 {
                            continue;
                        }
                        let (a, b) = (scores[index], scores[index + stride]);
                        let (inside, outside) = match (feasible(a), feasible(b)) {
                            (true, false) => (index, index + stride),
                            (false, true) => (index + stride, index),
                            _ => continue,
                        };
                        if scores[outside].0 > best.objective {
                            edges.push(Edge {
                                axis: k,
                                inside: point(inside),
                                outside: point(outside),
                                potential: scores[outside].0,
                            });
                        }
                    }
                    stride *= m;
                }
            }
            // Highest potential first; the sort is stable, so ties keep grid order.
            edges.sort_by(|a, b| b.potential.total_cmp(&a.potential));
            edges.truncate(self.settings.boundary_edges);
        }
        while !edges.is_empty() {
            let best_objective = evaluator.best().map_or(f64::NEG_INFINITY, |b| b.objective);
            // To full precision: the feasible end's objective must resolve the objective's
            // (quadratic) change along the boundary between neighbouring edges.
            let middle = |e: &Edge| 0.5 * (e.inside[e.axis] + e.outside[e.axis]);
            edges.retain(|e| {
                let mid = middle(e);
                e.potential > best_objective && mid != e.inside[e.axis] && mid != e.outside[e.axis]
            });
            let midpoints: Vec<Vec<f64>> = edges
                .iter()
                .map(|e| {
                    let mut x = e.inside.clone();
                    x[e.axis] = middle(e);
                    x
                })
                .collect();
            let done = evaluate(evaluator, &midpoints);
            let cut = done.len() < midpoints.len();
            for ((edge, x), score) in edges.iter_mut().zip(midpoints).zip(done) {
                if feasible(score) {
                    edge.inside = x;
                } else {
                    edge.outside = x;
                    edge.potential = if score.0.is_nan() { edge.potential } else { score.0 };
                }
            }
            stopped = evaluator.budget_spent().filter(|_| cut || !edges.is_empty());
            if stopped.is_some() {
                break;
            }
        }

        (spacing, stopped)
    }

    /// Moves the window to the best point: a best point within a cell of the window's edge
    /// (where that is not a bound) may have the optimum beyond the edge, so the window moves
    /// there at the same resolution; otherwise it zooms in to `zoom_cells` cells either side.
    fn zoom(&self, state: &mut GridState, spacing: Vec<f64>, evaluator: &Evaluator<'_>) {
        let problem = evaluator.problem();
        let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
        let Some(best) = evaluator.best() else { return };
        let (low, high) = (&mut state.low, &mut state.high);
        let n = low.len();
        let m = self.settings.points_for(n);
        let at_edge = (0..n).any(|k| {
            (low[k] > lower[k] && best.x[k] - low[k] < spacing[k])
                || (high[k] < upper[k] && high[k] - best.x[k] < spacing[k])
        });
        let half = if at_edge { 0.5 * (m - 1) as f64 } else { self.settings.zoom_cells as f64 };
        for k in 0..n {
            low[k] = (best.x[k] - half * spacing[k]).max(lower[k]);
            high[k] = (best.x[k] + half * spacing[k]).min(upper[k]);
        }
    }
}

/// A grid edge along `axis` between a feasible and an infeasible point, narrowed by bisection.
struct Edge {
    axis: usize,
    inside: Vec<f64>,
    outside: Vec<f64>,
    /// The objective at the infeasible end: what a boundary point between the ends may reach.
    potential: f64,
}

/// Evaluates as many of `points` as the evaluation budget allows, in parallel, and offers them to
/// the evaluator in order; returns their (objective, violation), NaN-safe.
fn evaluate(evaluator: &mut Evaluator<'_>, points: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let counts = evaluator.counts();
    let left = evaluator.settings().max_evaluations.saturating_sub(counts.values + counts.gradients);
    let points = &points[..points.len().min(left)];
    let problem = evaluator.problem();
    // A stop flag set during the batch ends it at the points evaluated before (a cut batch).
    let stop = evaluator.stop_flag();
    let stopped = || finopt_numerics::stop_requested(stop);
    let values: Vec<_> = points.par_iter().map(|x| (!stopped()).then(|| problem.values(x))).collect();
    let values: Vec<_> = values.into_iter().map_while(|v| v).collect();
    let points = &points[..values.len()];
    points
        .iter()
        .zip(&values)
        .map(|(x, v)| {
            evaluator.consider(x, v);
            let violation = v.violation();
            if v.objective.is_finite() && violation.is_finite() {
                (v.objective, violation)
            } else {
                (f64::NAN, f64::INFINITY)
            }
        })
        .collect()
}
