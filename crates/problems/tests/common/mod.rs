//! Shared test helpers: central differences of a problem's evaluation, and the optima computed
//! independently of finopt ([`reference`]).

pub mod reference;

use finopt_problems::optimization::{Evaluation, EvaluationRequest, OptimizationProblem};

/// Compares the constraint Jacobian of `exact` (an evaluation of `problem` at `x` with
/// derivatives) with central differences of the values at `values` (`h = 1e-5 (1 + |x_p|)`),
/// to 1e-6 of the Jacobian's largest entry; hands each variable's two evaluations and step to
/// `also` for further checks (the objective, say).
pub fn check_jacobian(
    problem: &OptimizationProblem,
    x: &[f64],
    exact: &Evaluation,
    values: &EvaluationRequest,
    mut also: impl FnMut(usize, f64, &Evaluation, &Evaluation),
) {
    let jacobian = exact.jacobian.as_ref().expect("derivatives were requested");
    let scale = jacobian.max_abs().max(1e-12);
    for p in 0..x.len() {
        let h = 1e-5 * (1.0 + x[p].abs());
        let (mut up, mut down) = (x.to_vec(), x.to_vec());
        up[p] += h;
        down[p] -= h;
        let (a, b) = (problem.evaluate(&up, values), problem.evaluate(&down, values));
        also(p, h, &a, &b);
        for r in 0..a.constraints.len() {
            let fd = (a.constraints[r] - b.constraints[r]) / (2.0 * h);
            let g = jacobian.get(r, p);
            assert!(
                (fd - g).abs() < 1e-6 * scale + 1e-6 * g.abs(),
                "{}: row {r} d/d{}: {g} vs fd {fd}",
                problem.name,
                problem.variable_names[p]
            );
        }
    }
}
