//! The derivative-free solvers (grid, nelder-mead, pso) on analytic problems with known optima
//! and on the two-ray fin with its known optimum; budgets, determinism and settings.
//!
//! Accuracy: grid is the ground truth on 2-D (x within 1e-6); Nelder–Mead and PSO compare
//! function values only, so at an optimum on a curved constraint boundary (`linear_on_disk`) a
//! point is located only to about the square root of the objective's accuracy (an objective
//! within 1e-6 allows a point 1e-3 off along the boundary); the tolerances below say so.

use approx::assert_relative_eq;
use finopt_problems::nlp::NlpProblem;
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_solvers::analytic::{self, AnalyticProblem};
use finopt_solvers::solver::grid::{GridSearch, GridSettings};
use finopt_solvers::solver::nelder_mead::{NelderMead, NelderMeadSettings};
use finopt_solvers::solver::pso::{ParticleSwarm, ParticleSwarmSettings};
use finopt_solvers::{
    HistoryEntry, NoObserver, Observer, RunSettings, Solver, SolverError, SolverReport, SolverStatus,
};
use std::time::{Duration, Instant};

/// The known optimum of two_ray_torque_limited at 64 samples (the problem file's comment).
const TWO_RAY_AMPLITUDE_DEG: f64 = 44.8629;
const TWO_RAY_PHASE_DEG: f64 = 33.4613;
const TWO_RAY_THRUST_N: f64 = 0.989870;

/// A shipped problem with the paper's model (no added mass), whose optima are known independently.
fn fin(name: &str) -> OptimizationProblem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    finopt_problems::Problem::from_path(path).unwrap().optimization.unwrap().without_added_mass()
}

fn solve(solver: &dyn Solver, problem: &dyn NlpProblem, settings: &RunSettings) -> SolverReport {
    solver.solve(problem, problem.start_point(), settings, &mut NoObserver).unwrap()
}

fn analytic_problems() -> [AnalyticProblem; 3] {
    [analytic::linear_on_disk(), analytic::rosenbrock_on_disk(), analytic::quadratic_at_bound()]
}

/// Largest |x − x*|.
fn distance(x: &[f64], optimum: &[f64]) -> f64 {
    x.iter().zip(optimum).fold(0.0f64, |worst, (a, b)| worst.max((a - b).abs()))
}

/// Checks a report against an analytic optimum: feasible, objective within `f_tol` (a point may
/// be up to the feasibility tolerance outside the constraint, so slightly above the optimum) and
/// the point within `x_tol`.
fn assert_near_optimum(report: &SolverReport, problem: &AnalyticProblem, f_tol: f64, x_tol: f64) {
    let context = format!("{} on {}: {:?}", report.solver, problem.name, report);
    assert!(report.violation <= RunSettings::default().feasibility_tolerance, "{context}");
    assert!((report.objective - problem.optimum_value).abs() <= f_tol, "objective off: {context}");
    assert!(distance(&report.x, &problem.optimum) <= x_tol, "point off: {context}");
    for ((x, lower), upper) in report.x.iter().zip(&problem.lower).zip(&problem.upper) {
        assert!(lower <= x && x <= upper, "outside the bounds: {context}");
    }
}

fn assert_two_ray(report: &SolverReport, thrust_rel: f64, angle_deg: f64) {
    let context = format!("{}: {:?}", report.solver, report);
    assert!(report.violation <= RunSettings::default().feasibility_tolerance, "{context}");
    assert_relative_eq!(report.objective, TWO_RAY_THRUST_N, max_relative = thrust_rel);
    assert!((report.x[0] - TWO_RAY_AMPLITUDE_DEG).abs() <= angle_deg, "amplitude off: {context}");
    assert!((report.x[1] - TWO_RAY_PHASE_DEG).abs() <= angle_deg, "phase off: {context}");
}

/// Counts observer calls.
struct Counter(usize);

impl Observer for Counter {
    fn on_iteration(&mut self, _entry: &HistoryEntry) {
        self.0 += 1;
    }
}

fn solvers() -> [Box<dyn Solver>; 3] {
    [Box::new(GridSearch::default()), Box::new(NelderMead::default()), Box::new(ParticleSwarm::default())]
}

// ---- grid ----

#[test]
fn grid_finds_analytic_optima_tightly() {
    for problem in analytic_problems() {
        let report = solve(&GridSearch::default(), &problem, &RunSettings::default());
        assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
        // The constraint may be violated by up to 1e-7, which moves the disks' optima by < 1e-7.
        assert_near_optimum(&report, &problem, 2e-7, 1e-6);
    }
}

/// A 4-variable problem: maximize `−Σ (x_i − c_i)²` with c = (0.3, 1.2, −0.1, 0.55) on [0, 1]⁴
/// subject to the inactive `Σ x_i / 10 − 1 ≤ 0`: optimum (0.3, 1, 0, 0.55), two bounds active,
/// value −0.05.
fn four_variables() -> AnalyticProblem {
    AnalyticProblem {
        name: "four_variables".into(),
        names: (1..=4).map(|i| format!("x{i}")).collect(),
        lower: vec![0.0; 4],
        upper: vec![1.0; 4],
        start: vec![0.5; 4],
        optimum: vec![0.3, 1.0, 0.0, 0.55],
        optimum_value: -0.05,
        constraint_count: 1,
        function: |x| {
            let c = [0.3, 1.2, -0.1, 0.55];
            let f = -(0..4).map(|i| (x[i] - c[i]).powi(2)).sum::<f64>();
            let g = (0..4).map(|i| -2.0 * (x[i] - c[i])).collect();
            (f, g, vec![x.iter().sum::<f64>() / 10.0 - 1.0], vec![vec![0.1; 4]])
        },
    }
}

#[test]
fn grid_solves_four_variables_within_the_default_budget() {
    let problem = four_variables();
    let report = solve(&GridSearch::default(), &problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
    assert!(report.counts.values <= RunSettings::default().max_evaluations);
    assert_near_optimum(&report, &problem, 1e-12, 1e-7);
}

#[test]
fn grid_matches_the_known_two_ray_optimum() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = fin("two_ray_torque_limited").with_limit_mode(LimitMode::Sampled);
    let report = solve(&GridSearch::default(), &problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
    assert_two_ray(&report, 1e-6, 1e-4);
}

#[test]
fn grid_rejects_more_than_four_variables() {
    let mut problem = analytic::quadratic_at_bound();
    problem.names = (1..=5).map(|i| format!("x{i}")).collect();
    problem.lower = vec![0.0; 5];
    problem.upper = vec![1.0; 5];
    problem.start = vec![0.5; 5];
    let error = GridSearch::default().solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver);
    match error {
        Err(SolverError::Unsupported { solver, reason, .. }) => {
            assert_eq!(solver, "grid");
            assert!(reason.contains("at most 4 variables"), "{reason}");
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn grid_is_the_same_with_one_thread() {
    let problem = fin("two_ray_torque_limited");
    let settings = RunSettings { max_evaluations: 4000, ..RunSettings::default() };
    let many = solve(&GridSearch::default(), &problem, &settings);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let one = pool.install(|| solve(&GridSearch::default(), &problem, &settings));
    assert_eq!(many.x, one.x);
    assert_eq!(many.counts, one.counts);
    assert_eq!(many.history, one.history);
}

#[test]
fn grid_stops_at_the_time_budget() {
    let problem = fin("two_ray_torque_limited");
    let settings = RunSettings { max_time: Some(Duration::from_millis(100)), ..RunSettings::default() };
    let report = solve(&GridSearch::default(), &problem, &settings);
    assert_eq!(report.status, SolverStatus::MaxTime, "{report:?}");
    assert!(report.wall_time_s < 5.0, "{report:?}");
}

/// An observer whose stop flag is set from the start (a Ctrl-C before the first evaluation).
struct Interrupted(finopt_solvers::StopFlag);

impl Observer for Interrupted {
    fn on_iteration(&mut self, _entry: &HistoryEntry) {}

    fn stop_flag(&self) -> Option<finopt_solvers::StopFlag> {
        Some(self.0.clone())
    }
}

#[test]
fn grid_stops_within_its_first_level_when_the_stop_flag_is_set() {
    // The flag is seen between the evaluations of a level, not only after the level (whose
    // 1,681 points an observer's stop_requested would wait for).
    let problem = fin("two_ray_torque_limited");
    let flag = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let report =
        GridSearch::default().solve(&problem, &problem.start, &RunSettings::default(), &mut Interrupted(flag)).unwrap();
    assert_eq!(report.status, SolverStatus::Stopped, "{report:?}");
    assert!(report.counts.values < 100, "{:?}", report.counts);
}

#[test]
fn grid_settings_are_validated() {
    let problem = analytic::linear_on_disk();
    for (settings, name) in [
        (GridSettings { points_per_dimension: Some(2), ..GridSettings::default() }, "points_per_dimension"),
        (GridSettings { points_per_dimension: Some(1000), ..GridSettings::default() }, "points_per_dimension"),
        (GridSettings { zoom_cells: 0, ..GridSettings::default() }, "zoom_cells"),
        (GridSettings { max_levels: 0, ..GridSettings::default() }, "max_levels"),
    ] {
        let result =
            GridSearch::new(settings).solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver);
        assert!(matches!(&result, Err(SolverError::InvalidSetting { setting, .. }) if setting == name), "{result:?}");
    }
}

// ---- Nelder–Mead ----

#[test]
fn nelder_mead_finds_analytic_optima() {
    for problem in analytic_problems() {
        let report = solve(&NelderMead::default(), &problem, &RunSettings::default());
        assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
        assert_near_optimum(&report, &problem, 1e-6, 1e-4);
    }
}

#[test]
fn nelder_mead_finds_analytic_optima_from_other_starts() {
    // Starts across the box (inside the bounds), the optimum located from each.
    for problem in analytic_problems() {
        for k in 0..5 {
            let t = (k as f64 + 0.5) / 5.0;
            let (l, u) = (&problem.lower, &problem.upper);
            let start = vec![l[0] + (u[0] - l[0]) * (1.0 - t), l[1] + (u[1] - l[1]) * t];
            let report =
                NelderMead::default().solve(&problem, &start, &RunSettings::default(), &mut NoObserver).unwrap();
            assert_near_optimum(&report, &problem, 1e-6, 1e-3);
        }
    }
}

#[test]
fn nelder_mead_reaches_the_known_two_ray_optimum() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = fin("two_ray_torque_limited").with_limit_mode(LimitMode::Sampled);
    let report = solve(&NelderMead::default(), &problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
    assert_two_ray(&report, 1e-5, 1e-2);
}

#[test]
fn nelder_mead_settings_are_validated() {
    let problem = analytic::linear_on_disk();
    let default = NelderMeadSettings::default();
    for (settings, name) in [
        (NelderMeadSettings { initial_step: 0.0, ..default.clone() }, "initial_step"),
        (NelderMeadSettings { restart_scales: 0, ..default.clone() }, "restart_scales"),
        (NelderMeadSettings { penalty_weight: f64::NAN, ..default.clone() }, "penalty_weight"),
        (NelderMeadSettings { max_run_iterations: 0, ..default.clone() }, "max_run_iterations"),
        (NelderMeadSettings { expansion: 1.0, ..default.clone() }, "expansion"),
        (NelderMeadSettings { contraction: 0.7, ..default.clone() }, "contraction"),
        (NelderMeadSettings { shrink: 0.0, ..default.clone() }, "shrink"),
        (NelderMeadSettings { reflection: -1.0, ..default }, "reflection"),
    ] {
        let result =
            NelderMead::new(settings).solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver);
        assert!(matches!(&result, Err(SolverError::InvalidSetting { setting, .. }) if setting == name), "{result:?}");
    }
}

// ---- particle swarm ----

#[test]
fn pso_finds_analytic_optima() {
    for seed in 0..3 {
        for problem in analytic_problems() {
            let report = solve(&ParticleSwarm::default(), &problem, &RunSettings { seed, ..RunSettings::default() });
            // On the disk the swarm creeps along the boundary until the budget is spent.
            let x_tol = if problem.name == "linear_on_disk" { 3e-3 } else { 1e-4 };
            assert_near_optimum(&report, &problem, 1e-5, x_tol);
        }
    }
}

#[test]
fn pso_reaches_the_known_two_ray_optimum() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = fin("two_ray_torque_limited").with_limit_mode(LimitMode::Sampled);
    for seed in [0, 1] {
        let settings = RunSettings { seed, max_evaluations: 20_000, ..RunSettings::default() };
        let report = solve(&ParticleSwarm::default(), &problem, &settings);
        assert_two_ray(&report, 1e-5, 1e-2);
    }
}

#[test]
fn pso_is_deterministic_with_one_thread_or_many() {
    let problem = fin("two_ray_torque_limited");
    let settings = RunSettings { seed: 7, max_evaluations: 2000, ..RunSettings::default() };
    let first = solve(&ParticleSwarm::default(), &problem, &settings);
    let again = solve(&ParticleSwarm::default(), &problem, &settings);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let one = pool.install(|| solve(&ParticleSwarm::default(), &problem, &settings));
    assert_eq!(first.x, again.x);
    assert_eq!(first.x, one.x);
    assert_eq!(first.history, one.history);
    assert_eq!(first.counts, one.counts);
    // The seed matters.
    let other = solve(&ParticleSwarm::default(), &problem, &RunSettings { seed: 8, ..settings });
    assert_ne!(first.x, other.x);
}

#[test]
fn pso_global_topology_works_too() {
    let settings =
        ParticleSwarmSettings { topology: finopt_solvers::solver::pso::Topology::Global, ..Default::default() };
    let problem = analytic::rosenbrock_on_disk();
    let report = solve(&ParticleSwarm::new(settings), &problem, &RunSettings::default());
    assert_near_optimum(&report, &problem, 1e-5, 1e-3);
}

#[test]
fn pso_settings_are_validated() {
    let problem = analytic::linear_on_disk();
    let default = ParticleSwarmSettings::default();
    for (settings, name) in [
        (ParticleSwarmSettings { swarm_size: Some(2), ..default.clone() }, "swarm_size"),
        (ParticleSwarmSettings { inertia: 1.0, ..default.clone() }, "inertia"),
        (ParticleSwarmSettings { cognitive: -0.1, ..default.clone() }, "cognitive"),
        (ParticleSwarmSettings { social: f64::INFINITY, ..default.clone() }, "social"),
        (ParticleSwarmSettings { max_velocity: 0.0, ..default.clone() }, "max_velocity"),
        (ParticleSwarmSettings { max_iterations: 0, ..default.clone() }, "max_iterations"),
        (ParticleSwarmSettings { search_radius: 2.0, ..default }, "search_radius"),
    ] {
        let result =
            ParticleSwarm::new(settings).solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver);
        assert!(matches!(&result, Err(SolverError::InvalidSetting { setting, .. }) if setting == name), "{result:?}");
    }
}

// ---- all three ----

#[test]
fn infeasible_problems_are_reported_infeasible() {
    let problem = analytic::infeasible();
    for solver in solvers() {
        let report = solve(solver.as_ref(), &problem, &RunSettings::default());
        assert_eq!(report.status, SolverStatus::Infeasible, "{report:?}");
        // The least violation is at x = 1 (violation 1/2).
        assert!((report.x[0] - 1.0).abs() < 1e-6, "{report:?}");
        assert_relative_eq!(report.violation, 0.5, max_relative = 1e-6);
    }
}

#[test]
fn evaluation_budgets_are_respected_exactly() {
    // No solver overshoots: the last batch (grid, swarm) is cut, the simplex gets +∞ costs.
    let problem = fin("two_ray_torque_limited");
    for budget in [1, 37, 250] {
        for solver in solvers() {
            let settings = RunSettings { max_evaluations: budget, ..RunSettings::default() };
            let report = solve(solver.as_ref(), &problem, &settings);
            assert_eq!(report.status, SolverStatus::MaxEvaluations, "{report:?}");
            assert_eq!(report.counts.gradients, 0);
            assert_eq!(report.counts.values, budget, "{report:?}");
        }
    }
}

#[test]
fn every_iteration_is_observed_and_recorded() {
    let problem = analytic::rosenbrock_on_disk();
    for solver in solvers() {
        let mut counter = Counter(0);
        let settings = RunSettings { max_evaluations: 3000, ..RunSettings::default() };
        let report = solver.solve(&problem, &problem.start, &settings, &mut counter).unwrap();
        assert!(!report.history.is_empty());
        assert_eq!(counter.0, report.history.len(), "{}", solver.name());
        for (k, entry) in report.history.iter().enumerate() {
            assert_eq!(entry.iteration, k);
            assert!(entry.evaluations <= report.counts.values);
        }
        assert!(report.history.windows(2).all(|w| w[0].evaluations <= w[1].evaluations));
    }
}

#[test]
fn run_settings_are_validated() {
    let problem = analytic::linear_on_disk();
    for solver in solvers() {
        let settings = RunSettings { tolerance: 0.0, ..RunSettings::default() };
        let result = solver.solve(&problem, &problem.start, &settings, &mut NoObserver);
        assert!(matches!(&result, Err(SolverError::InvalidSetting { setting, .. }) if setting == "tolerance"));
    }
}

/// Wall times on two_ray_torque_limited and eight_ray_sine with the default settings; run with
/// `cargo test --release -p finopt-solvers --test derivative_free -- --ignored --nocapture`.
#[test]
#[ignore = "timing report, slow in debug builds"]
fn timings() {
    for name in ["two_ray_torque_limited", "eight_ray_sine"] {
        let problem = fin(name);
        for solver in solvers() {
            let started = Instant::now();
            let report = solve(solver.as_ref(), &problem, &RunSettings::default());
            println!(
                "{name:24} {:12} {:>8.2} s  {:16} f = {:.9}  violation = {:.1e}  evaluations = {:6}  x = {:?}",
                solver.name(),
                started.elapsed().as_secs_f64(),
                report.status.name(),
                report.objective,
                report.violation,
                report.counts.values,
                report.x
            );
        }
    }
}
