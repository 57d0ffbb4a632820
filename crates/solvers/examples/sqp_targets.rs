//! Measures the SQP solver on the shipped fin problems (wall time, result, verification).
//!
//! `cargo run --release -p finopt-solvers --example sqp_targets [problem names...]`

use finopt_solvers::solver::sqp::{Sqp, SqpSettings};
use finopt_solvers::{NoObserver, RunSettings, solve_and_verify};
use std::time::Instant;

/// CPU time of this thread so far, s (Linux: /proc/thread-self/schedstat), to measure on a busy
/// machine where wall time includes waiting for a core.
fn thread_cpu_s() -> Option<f64> {
    // The kernel brings the count up to date when the thread is scheduled: yield first.
    std::thread::yield_now();
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn main() {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let names = if names.is_empty() {
        ["two_ray_torque_limited", "eight_ray_fourier"].iter().map(|s| s.to_string()).collect()
    } else {
        names
    };
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems");
    for name in names {
        let problem = match finopt_problems::Problem::from_path(format!("{root}/{name}.toml")) {
            Ok(p) => p.optimization.expect("an [optimize] section"),
            Err(e) => {
                eprintln!("{name}: {e}");
                continue;
            }
        };
        let settings = RunSettings::default();
        // Optional overrides, for experiments: SQP_RADIUS (initial trust radius), SQP_THRESHOLD
        // (active-set threshold).
        let mut sqp = SqpSettings::default();
        let read = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
        if let Some(radius) = read("SQP_RADIUS") {
            sqp.initial_trust_radius = radius;
        }
        if let Some(threshold) = read("SQP_THRESHOLD") {
            sqp.active_set_threshold = threshold;
        }
        let solver = Sqp::new(sqp);
        let start = problem.start.clone();
        // Warm-up (page faults, allocator), then the timed runs.
        let _ = solve_and_verify(&solver, &problem, &start, &settings, &mut NoObserver);
        let runs = 5;
        let mut best = f64::INFINITY;
        let mut best_cpu = f64::INFINITY;
        let mut report = None;
        for _ in 0..runs {
            let t = Instant::now();
            let cpu = thread_cpu_s();
            let r = solve_and_verify(&solver, &problem, &start, &settings, &mut NoObserver).expect("solve");
            best = best.min(t.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (cpu, thread_cpu_s()) {
                best_cpu = best_cpu.min(b - a);
            }
            report = Some(r);
        }
        let r = report.unwrap();
        let v = r.verification.as_ref().unwrap();
        println!(
            "{name}: status {} objective {:.9} violation {:.3e} x {:?}\n  iterations {} values {} gradients {} wall {:.3} ms, cpu {:.3} ms (best of {runs}, incl. verification)\n  verification: objective {:.9} violation {:.3e} feasible {} worst {:?}",
            r.status.name(),
            r.objective,
            r.violation,
            r.x,
            r.history.len() - 1,
            r.counts.values,
            r.counts.gradients,
            best * 1e3,
            best_cpu * 1e3,
            v.objective,
            v.violation,
            v.feasible,
            v.worst_constraint
        );
    }
}
