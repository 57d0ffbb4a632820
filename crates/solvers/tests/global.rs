//! Multi-start and continuous feasibility on the shipped problems.

use finopt_problems::Problem;
use finopt_problems::optimization::LimitMode;
use finopt_solvers::RunSettings;
use finopt_solvers::multistart::{MultiStartSettings, multistart, start_point};
use finopt_solvers::solver::sqp::Sqp;

/// A shipped problem with the paper's model (no added mass), whose optima are known independently.
fn load(name: &str) -> finopt_problems::optimization::OptimizationProblem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Problem::from_path(path).unwrap().optimization.unwrap().without_added_mass()
}

/// Starts depend only on (seed, index) and stay within the bounds.
#[test]
fn starts_are_seeded_and_bounded() {
    let problem = load("eight_ray_fourier");
    let settings = MultiStartSettings::default();
    let a = start_point(&problem, &problem.start, &settings, 7, 3);
    let b = start_point(&problem, &problem.start, &settings, 7, 3);
    let c = start_point(&problem, &problem.start, &settings, 8, 3);
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(start_point(&problem, &problem.start, &settings, 7, 0), problem.start);
    for (k, v) in a.iter().enumerate() {
        assert!(problem.lower[k] <= *v && *v <= problem.upper[k]);
    }
}

/// Multi-start keeps the best sampled-feasible run, the same with one thread or many.
#[test]
fn multistart_is_deterministic_and_keeps_the_best() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = load("two_ray_torque_limited").with_limit_mode(LimitMode::Sampled);
    let run = RunSettings::default();
    let settings = MultiStartSettings { starts: 4, ..Default::default() };
    let many = multistart(&Sqp::default(), &problem, &problem.start, &run, &settings).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| multistart(&Sqp::default(), &problem, &problem.start, &run, &settings).unwrap());
    assert_eq!(many.best().x, one.best().x);
    let best = many.best().objective;
    for outcome in &many.outcomes {
        if outcome.report.violation <= run.feasibility_tolerance {
            assert!(outcome.report.objective <= best);
        }
    }
    // The known optimum: 0.989870 N.
    assert!((best - 0.989870).abs() < 1e-5, "best {best}");
    assert!(many.success_rate(0.9898, run.feasibility_tolerance) > 0.0);
}
