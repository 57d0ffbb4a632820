//! Criterion benchmarks of problem evaluation (single thread).
//!
//! Targets: eight_ray_fourier at M = 64, objective + all constraints ≤ 1 ms; with the
//! full gradient and Jacobian ≤ 4 ms; with the added mass (C_a = 1, `…_added_mass`) each
//! evaluation ≤ 1.3× the same without.

use criterion::{Criterion, criterion_group, criterion_main};
use finopt_model::FluidParams;
use finopt_problems::Problem;
use finopt_problems::optimization::{EvaluationRequest, OptimizationProblem};
use std::hint::black_box;

/// The shipped problem `name`, and the same with the added mass of strip theory (C_a = 1).
fn problem_pair(name: &str) -> [(OptimizationProblem, &'static str); 2] {
    let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let problem = Problem::from_path(path).unwrap().optimization.unwrap();
    let fluid = FluidParams { added_mass_coefficient: 1.0, ..*problem.fin.fluid() };
    let with_added_mass = problem.with_fluid(fluid).unwrap();
    [(problem, ""), (with_added_mass, "_added_mass")]
}

fn eight_ray_fourier(c: &mut Criterion) {
    for (problem, suffix) in problem_pair("eight_ray_fourier") {
        let x = problem.start.clone();
        c.bench_function(&format!("eight_ray_fourier_values_64_samples{suffix}"), |b| {
            b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::values())))
        });
        c.bench_function(&format!("eight_ray_fourier_gradient_jacobian_64_samples{suffix}"), |b| {
            b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::derivatives())))
        });
    }
    for (problem, suffix) in problem_pair("two_ray_torque_limited") {
        let x = problem.start.clone();
        c.bench_function(&format!("two_ray_torque_limited_gradient_jacobian_64_samples{suffix}"), |b| {
            b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::derivatives())))
        });
    }
}

/// One evaluation with a workspace made for it (`evaluate`) against the same in a workspace made
/// once and reused (`evaluate_in`, as a solve does), side by side.
fn workspace_reuse(c: &mut Criterion) {
    for name in ["two_ray_torque_limited", "eight_ray_fourier"] {
        let [(problem, _), _] = problem_pair(name);
        let x = problem.start.clone();
        for (request, kind) in
            [(EvaluationRequest::values(), "values"), (EvaluationRequest::derivatives(), "derivatives")]
        {
            let mut group = c.benchmark_group(format!("{name}_{kind}_64_samples"));
            group
                .bench_function("fresh_workspace", |b| b.iter(|| black_box(problem.evaluate(black_box(&x), &request))));
            let mut workspace = problem.workspace_for(&request);
            group.bench_function("reused_workspace", |b| {
                b.iter(|| black_box(problem.evaluate_in(black_box(&x), &request, &mut workspace)))
            });
            group.finish();
        }
    }
}

criterion_group!(benches, eight_ray_fourier, workspace_reuse);
criterion_main!(benches);
