//! The KKT residual of a point, computed there and nowhere else: for the minimization of `−f`
//! with rows `c ≤ 0` and bounds, in variables scaled by their bound widths `s_j` (1 when
//! infinite or zero),
//!
//! - the rows within [`ACTIVE_ROW`] of their limit are the active set A; their multipliers are the
//!   non-negative least-squares solution of `−∇f + J_Aᵀ λ = 0` over the variables off their
//!   bounds (an active-set NNLS: rows whose multiplier comes out negative leave, one at a time);
//! - the stationarity is the largest component of `r = −∇f + J_Aᵀ λ`, projected at a bound (at a
//!   lower bound only `r_j < 0` is a violation, at an upper one only `r_j > 0`);
//! - the complementarity is the largest `|λ_r c_r|`;
//!
//! both relative to `max(1, ‖∇f‖∞)`. Unlike a solver's internal test (multipliers of its last
//! QP, at its last iterate), this is the residual of the reported point itself.

use crate::KktResidual;
use faer::Mat;
use faer::linalg::solvers::Solve;
use finopt_problems::nlp::NlpProblem;

/// Rows with `c ≥ −ACTIVE_ROW` (scaled by their limits) are active.
pub const ACTIVE_ROW: f64 = 1e-6;

/// A variable within `BOUND_REACH × s_j` of a bound is at it.
pub const BOUND_REACH: f64 = 1e-9;

/// The KKT residual of `problem` at `x` (module docs), from one evaluation with derivatives;
/// `iteration` is recorded as given. NaN residuals when the derivatives are not finite.
pub fn kkt_residual_at(problem: &dyn NlpProblem, x: &[f64], iteration: usize) -> KktResidual {
    let nan = KktResidual { stationarity: f64::NAN, complementarity: f64::NAN, iteration, at_result: true };
    let values = problem.derivatives(x);
    let (Some(gradient), Some(jacobian)) = (&values.gradient, &values.jacobian) else { return nan };
    let (lower, upper) = (problem.lower_bounds(), problem.upper_bounds());
    let n = x.len();
    let scale: Vec<f64> = (0..n)
        .map(|j| {
            let width = upper[j] - lower[j];
            if width.is_finite() && width > 0.0 { width } else { 1.0 }
        })
        .collect();
    // The minimization's scaled gradient, and which variables sit on a bound.
    let h: Vec<f64> = (0..n).map(|j| -gradient[j] * scale[j]).collect();
    let at_lower: Vec<bool> = (0..n).map(|j| x[j] - lower[j] <= BOUND_REACH * scale[j]).collect();
    let at_upper: Vec<bool> = (0..n).map(|j| upper[j] - x[j] <= BOUND_REACH * scale[j]).collect();
    let free: Vec<usize> = (0..n).filter(|&j| !at_lower[j] && !at_upper[j]).collect();
    let active: Vec<usize> = (0..values.constraints.len()).filter(|&r| values.constraints[r] >= -ACTIVE_ROW).collect();
    if h.iter().any(|v| !v.is_finite()) {
        return nan;
    }
    // Dense scaled rows of the active set over the free variables.
    let dense_row = |r: usize| {
        let mut row = vec![0.0; n];
        let (columns, entries) = jacobian.row(r);
        for (&c, &v) in columns.iter().zip(entries) {
            row[c] = v * scale[c];
        }
        row
    };
    let rows: Vec<Vec<f64>> = active.iter().map(|&r| dense_row(r)).collect();
    let mut kept: Vec<usize> = (0..active.len()).collect();
    let mut lambda = vec![0.0; active.len()];
    while !kept.is_empty() {
        let k = kept.len();
        // Normal equations (J Jᵀ + δ I) λ = −J h over the free variables.
        let mut normal = Mat::<f64>::zeros(k, k);
        let mut rhs = Mat::<f64>::zeros(k, 1);
        for (a, &ra) in kept.iter().enumerate() {
            rhs[(a, 0)] = -free.iter().map(|&j| rows[ra][j] * h[j]).sum::<f64>();
            for (b, &rb) in kept.iter().enumerate() {
                normal[(a, b)] = free.iter().map(|&j| rows[ra][j] * rows[rb][j]).sum::<f64>();
            }
        }
        let trace: f64 = (0..k).map(|a| normal[(a, a)]).sum();
        for a in 0..k {
            normal[(a, a)] += 1e-12 * trace.max(1e-300);
        }
        let solution = normal.full_piv_lu().solve(&rhs);
        let worst = (0..k).min_by(|&a, &b| solution[(a, 0)].total_cmp(&solution[(b, 0)])).unwrap_or(0);
        if solution[(worst, 0)] < 0.0 {
            kept.remove(worst);
            continue;
        }
        lambda.fill(0.0);
        for (a, &ra) in kept.iter().enumerate() {
            lambda[ra] = solution[(a, 0)];
        }
        break;
    }
    let mut residual = h.clone();
    for (a, row) in rows.iter().enumerate() {
        if lambda[a] != 0.0 {
            for (r, v) in residual.iter_mut().zip(row) {
                *r += lambda[a] * v;
            }
        }
    }
    let stationarity = (0..n).fold(0.0_f64, |worst, j| {
        let r = residual[j];
        let violation = match (at_lower[j], at_upper[j]) {
            (true, true) => 0.0,
            (true, false) => (-r).max(0.0),
            (false, true) => r.max(0.0),
            (false, false) => r.abs(),
        };
        worst.max(violation)
    });
    let complementarity =
        active.iter().zip(&lambda).fold(0.0_f64, |worst, (&r, &l)| worst.max((l * values.constraints[r]).abs()));
    let relative = h.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    KktResidual {
        stationarity: stationarity / relative,
        complementarity: complementarity / relative,
        iteration,
        at_result: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analytic;

    #[test]
    fn the_residual_vanishes_at_known_optima_and_not_elsewhere() {
        // Each analytic problem's optimum is known in closed form; a point a little away is not
        // stationary.
        for problem in [analytic::quadratic_at_bound(), analytic::rosenbrock_on_disk(), analytic::linear_on_disk()] {
            let optimum = problem.optimum.clone();
            let at = kkt_residual_at(&problem, &optimum, 0);
            assert!(at.stationarity < 1e-7 && at.complementarity < 1e-7, "{}: {at:?}", problem.name);
            let mut away = optimum.clone();
            let (l, u) = (problem.lower[0], problem.upper[0]);
            away[0] = (away[0] - 0.05 * (u - l).min(1.0)).clamp(l, u);
            let off = kkt_residual_at(&problem, &away, 0);
            assert!(off.stationarity > 1e-4, "{}: {off:?} at {away:?}", problem.name);
        }
    }
}
