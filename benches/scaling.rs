//! Criterion benchmarks of how the cost grows with the ray count (Fourier K = 3 per ray,
//! M = 64, eight_ray_fourier's fin rebuilt with N rays): one evaluation with derivatives and the
//! exact Lagrangian Hessian (the objective's, at the start) at 8 to 64 rays, and the SQP solve
//! from the problem's start (one start) at 8 and 16 rays.
//!
//! Target: the cost of an evaluation grows as N (the sparse Jacobian), so 64 rays cost about
//! 8 × what 8 rays cost.

use criterion::{Criterion, criterion_group, criterion_main};
use finopt_problems::optimization::EvaluationRequest;
use finopt_solvers::scaling::problem_with_rays;
use finopt_solvers::solver::sqp::Sqp;
use finopt_solvers::{NoObserver, RunSettings, Solver};
use std::hint::black_box;

const BASE: &str = include_str!("../problems/eight_ray_fourier.toml");

fn scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("fourier_derivatives_64_samples");
    for rays in [8, 16, 32, 64] {
        let problem = problem_with_rays(BASE, "eight_ray_fourier.toml", rays).unwrap();
        let x = problem.start.clone();
        group.bench_function(format!("{rays}_rays"), |b| {
            b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::derivatives())))
        });
    }
    group.finish();
    let mut group = c.benchmark_group("fourier_lagrangian_hessian_64_samples");
    for rays in [8, 16, 32, 64] {
        let problem = problem_with_rays(BASE, "eight_ray_fourier.toml", rays).unwrap();
        let x = problem.start.clone();
        group.bench_function(format!("{rays}_rays"), |b| {
            b.iter(|| black_box(problem.lagrangian_hessian(black_box(&x), -1.0, &[]).unwrap()))
        });
    }
    group.finish();
    let mut group = c.benchmark_group("fourier_sqp_solve");
    group.sample_size(10);
    for rays in [8, 16] {
        let problem = problem_with_rays(BASE, "eight_ray_fourier.toml", rays).unwrap();
        let settings = RunSettings::default();
        group.bench_function(format!("{rays}_rays"), |b| {
            b.iter(|| black_box(Sqp::default().solve(&problem, &problem.start, &settings, &mut NoObserver).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, scaling);
criterion_main!(benches);
