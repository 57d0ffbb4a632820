//! Criterion benchmarks of continuous limits against sampled ones (single thread): a value
//! evaluation and a derivative evaluation of two_ray_torque_limited and eight_ray_fourier at
//! M = 64, each in both limit modes. Target: continuous ≤ 2 × sampled.
//!
//! `cargo bench -p finopt-problems --bench peaks` prints the times; the ratio is their quotient.

use criterion::{Criterion, criterion_group, criterion_main};
use finopt_problems::Problem;
use finopt_problems::optimization::{EvaluationRequest, LimitMode};
use std::hint::black_box;

fn limits(c: &mut Criterion) {
    for name in ["two_ray_torque_limited", "eight_ray_fourier"] {
        let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let problem = Problem::from_path(path).unwrap().optimization.unwrap();
        // A point off the start, where limits are near active.
        let x: Vec<f64> =
            problem.start.iter().enumerate().map(|(k, s)| s + 0.3 * ((k * 7 % 11) as f64 - 5.0)).collect();
        for mode in [LimitMode::Sampled, LimitMode::Continuous] {
            let values = EvaluationRequest { limit_mode: Some(mode), ..EvaluationRequest::values() };
            c.bench_function(&format!("{name}_values_{}", mode.name()), |b| {
                b.iter(|| black_box(problem.evaluate(black_box(&x), &values)))
            });
            let derivatives = EvaluationRequest { limit_mode: Some(mode), ..EvaluationRequest::derivatives() };
            c.bench_function(&format!("{name}_derivatives_{}", mode.name()), |b| {
                b.iter(|| black_box(problem.evaluate(black_box(&x), &derivatives)))
            });
        }
    }
}

criterion_group!(benches, limits);
criterion_main!(benches);
