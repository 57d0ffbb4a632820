//! The KKT residual of a point, computed there and nowhere else: for the minimization of `−f`
//! with rows `c ≤ 0` and bounds, in variables scaled by their bound widths `s_j` (1 when
//! infinite or zero),
//!
//! - the rows within [`ACTIVE_ROW`] of their limit are the active set A; their multipliers are the
//!   non-negative least-squares solution of `−∇f + J_Aᵀ λ = 0` over the variables off their
//!   bounds (Lawson–Hanson: at most as many rows carry a multiplier as there are free
//!   variables, so the cost is linear in the rows);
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
    // Dense scaled rows of the active set; the multipliers solve the NNLS
    // min ½‖h_F + Σ_r λ_r a_r,F‖² over λ ≥ 0 on the free variables F (Lawson–Hanson).
    let dense_row = |r: usize| {
        let mut row = vec![0.0; n];
        let (columns, entries) = jacobian.row(r);
        for (&c, &v) in columns.iter().zip(entries) {
            row[c] = v * scale[c];
        }
        row
    };
    let rows: Vec<Vec<f64>> = active.iter().map(|&r| dense_row(r)).collect();
    let lambda = nnls(&rows, &h, &free);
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

/// Lawson–Hanson NNLS: `λ ≥ 0` minimizing `½‖b + Σ_r λ_r a_r‖²` over the columns `free` (`a_r`
/// the rows, `b` the vector). The passive set grows by the largest positive gradient
/// component and never holds more rows than there are free variables; the work per iteration
/// is one pass over the rows and a solve of the passive set's normal equations.
fn nnls(rows: &[Vec<f64>], b: &[f64], free: &[usize]) -> Vec<f64> {
    let k = rows.len();
    let mut lambda = vec![0.0; k];
    let mut passive: Vec<usize> = Vec::new();
    let residual_of = |lambda: &[f64]| {
        let mut r: Vec<f64> = free.iter().map(|&j| b[j]).collect();
        for (a, &l) in rows.iter().zip(lambda) {
            if l != 0.0 {
                for (ri, &j) in r.iter_mut().zip(free) {
                    *ri += l * a[j];
                }
            }
        }
        r
    };
    let dot = |a: &[f64], r: &[f64]| free.iter().zip(r).map(|(&j, ri)| a[j] * ri).sum::<f64>();
    let scale = rows.iter().map(|a| free.iter().map(|&j| a[j] * a[j]).sum::<f64>().sqrt()).fold(0.0, f64::max);
    let tolerance = 1e-12 * scale.max(1e-300) * b.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
    // The least-squares λ on a passive set (the others 0).
    let solve = |passive: &[usize]| {
        let p = passive.len();
        let mut normal = Mat::<f64>::zeros(p, p);
        let mut rhs = Mat::<f64>::zeros(p, 1);
        for (x, &rx) in passive.iter().enumerate() {
            rhs[(x, 0)] = -free.iter().map(|&j| rows[rx][j] * b[j]).sum::<f64>();
            for (y, &ry) in passive.iter().enumerate() {
                normal[(x, y)] = free.iter().map(|&j| rows[rx][j] * rows[ry][j]).sum::<f64>();
            }
        }
        let trace: f64 = (0..p).map(|x| normal[(x, x)]).sum();
        for x in 0..p {
            normal[(x, x)] += 1e-12 * trace.max(1e-300);
        }
        let solution = normal.full_piv_lu().solve(&rhs);
        (0..p).map(|x| solution[(x, 0)]).collect::<Vec<f64>>()
    };
    for _ in 0..3 * (free.len() + 1) {
        if passive.len() >= free.len().max(1) {
            break;
        }
        let r = residual_of(&lambda);
        // The descent direction of each row not in the passive set: −a_r·r.
        let entering = (0..k).filter(|q| !passive.contains(q)).map(|q| (q, -dot(&rows[q], &r))).fold(
            None,
            |best: Option<(usize, f64)>, this| match best {
                Some(b) if b.1 >= this.1 => Some(b),
                _ => Some(this),
            },
        );
        match entering {
            Some((q, w)) if w > tolerance => passive.push(q),
            _ => break,
        }
        loop {
            let z = solve(&passive);
            if z.iter().all(|&v| v > 0.0) {
                for (&q, &v) in passive.iter().zip(&z) {
                    lambda[q] = v;
                }
                break;
            }
            // Step from λ toward z as far as λ stays ≥ 0; the rows that reach 0 leave.
            let alpha = passive
                .iter()
                .zip(&z)
                .filter(|(_, v)| **v <= 0.0)
                .map(|(&q, &v)| lambda[q] / (lambda[q] - v))
                .fold(1.0_f64, f64::min);
            for (&q, &v) in passive.iter().zip(&z) {
                lambda[q] += alpha * (v - lambda[q]);
            }
            passive.retain(|&q| lambda[q] > 1e-300);
            for q in 0..k {
                if !passive.contains(&q) {
                    lambda[q] = 0.0;
                }
            }
            if passive.is_empty() {
                break;
            }
        }
    }
    lambda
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
