//! Criterion benchmarks of problem evaluation (single thread).
//!
//! Targets: eight_ray_fourier at M = 64, objective + all constraints ≤ 1 ms; with the
//! full gradient and Jacobian ≤ 4 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use finopt_problems::Problem;
use finopt_problems::optimization::EvaluationRequest;
use std::hint::black_box;

fn eight_ray_fourier(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/eight_ray_fourier.toml");
    let problem = Problem::from_path(path).unwrap().optimization.unwrap();
    let x = problem.start.clone();
    c.bench_function("eight_ray_fourier_values_64_samples", |b| {
        b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::values())))
    });
    c.bench_function("eight_ray_fourier_gradient_jacobian_64_samples", |b| {
        b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::derivatives())))
    });
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/two_ray_torque_limited.toml");
    let problem = Problem::from_path(path).unwrap().optimization.unwrap();
    let x = problem.start.clone();
    c.bench_function("two_ray_torque_limited_gradient_jacobian_64_samples", |b| {
        b.iter(|| black_box(problem.evaluate(black_box(&x), &EvaluationRequest::derivatives())))
    });
}

criterion_group!(benches, eight_ray_fourier);
criterion_main!(benches);
