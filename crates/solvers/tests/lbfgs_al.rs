//! The `lbfgs-al` solver (L-BFGS inside an augmented Lagrangian) on analytic problems with known
//! optima and on the fin problem with a known optimum.

use finopt_problems::Problem;
use finopt_problems::nlp::NlpProblem;
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_solvers::analytic::{self, AnalyticProblem};
use finopt_solvers::solver::lbfgs_al::{LbfgsAlSettings, LbfgsAugmentedLagrangian};
use finopt_solvers::{HistoryEntry, NoObserver, Observer, RunSettings, SolverError, SolverStatus, solve_and_verify};
use std::path::PathBuf;

/// A shipped problem with the paper's model (no added mass), whose optima are known independently.
fn load(name: &str) -> OptimizationProblem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../problems").join(name);
    Problem::from_path(&path).unwrap().optimization.expect("an [optimize] section").without_added_mass()
}

fn solve(problem: &dyn NlpProblem, settings: &RunSettings) -> finopt_solvers::SolverReport {
    let solver = LbfgsAugmentedLagrangian::default();
    solve_and_verify(&solver, problem, problem.start_point(), settings, &mut NoObserver).unwrap()
}

/// Solves an analytic problem and checks the point and the value against the known optimum.
fn check_analytic(problem: &AnalyticProblem, tolerance: f64) {
    let report = solve(problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged, "{}: {report:?}", problem.name);
    assert!(report.violation <= 1e-7, "{}: violation {}", problem.name, report.violation);
    for (k, (x, expected)) in report.x.iter().zip(&problem.optimum).enumerate() {
        assert!((x - expected).abs() <= tolerance, "{}: x{} = {x}, expected {expected}", problem.name, k + 1);
    }
    let value_error = (report.objective - problem.optimum_value).abs();
    assert!(
        value_error <= tolerance * problem.optimum_value.abs().max(1.0),
        "{}: objective {}, expected {}",
        problem.name,
        report.objective,
        problem.optimum_value
    );
    assert!(report.verification.as_ref().unwrap().feasible);
}

#[test]
fn linear_on_disk_reaches_the_optimum() {
    check_analytic(&analytic::linear_on_disk(), 1e-6);
}

#[test]
fn quadratic_at_bound_reaches_the_optimum() {
    check_analytic(&analytic::quadratic_at_bound(), 1e-6);
}

#[test]
fn rosenbrock_on_disk_reaches_the_optimum() {
    check_analytic(&analytic::rosenbrock_on_disk(), 1e-6);
}

#[test]
fn infeasible_problem_is_reported_infeasible() {
    let problem = analytic::infeasible();
    let report = solve(&problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Infeasible);
    // The least violation within [0, 1] is at x = 1: 1 − 1/2 = 0.5.
    assert!((report.x[0] - 1.0).abs() < 1e-6, "x = {}", report.x[0]);
    assert!((report.violation - 0.5).abs() < 1e-6, "violation {}", report.violation);
    assert!(!report.verification.unwrap().feasible);
}

#[test]
fn start_on_a_bound_still_reaches_the_optimum() {
    // The sine transform's gradient vanishes on the bounds; a start there must still move.
    let problem = AnalyticProblem { start: vec![0.0, 1.0], ..analytic::quadratic_at_bound() };
    check_analytic(&problem, 1e-6);
}

#[test]
fn fixed_variables_stay_fixed() {
    // Fix y = 0.25 in linear_on_disk: maximize x + 0.25 within x² ≤ 1 − 1/16.
    let problem = AnalyticProblem {
        lower: vec![-2.0, 0.25],
        upper: vec![2.0, 0.25],
        start: vec![0.0, 0.25],
        ..analytic::linear_on_disk()
    };
    let report = solve(&problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged);
    assert_eq!(report.x[1], 0.25);
    assert!((report.x[0] - (1.0f64 - 0.0625).sqrt()).abs() < 1e-6, "x = {}", report.x[0]);
}

/// Counts the observer calls and checks that the history matches.
struct Counter(Vec<HistoryEntry>);

impl Observer for Counter {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        self.0.push(*entry);
    }
}

#[test]
fn evaluations_are_counted_and_the_budget_is_respected() {
    let problem = analytic::rosenbrock_on_disk();
    for budget in [5, 17, 40] {
        let settings = RunSettings { max_evaluations: budget, ..RunSettings::default() };
        let mut observer = Counter(Vec::new());
        let report = solve_and_verify(
            &LbfgsAugmentedLagrangian::default(),
            &problem,
            problem.start_point(),
            &settings,
            &mut observer,
        )
        .unwrap();
        let used = report.counts.values + report.counts.gradients;
        assert!(used <= budget, "budget {budget}, used {used}");
        assert!(report.counts.values >= 1 && report.counts.gradients >= 1);
        assert!(
            matches!(report.status, SolverStatus::MaxEvaluations | SolverStatus::Infeasible),
            "{:?}",
            report.status
        );
        assert_eq!(observer.0, report.history);
    }
    // Unlimited: the history's last count is what the report counts.
    let report = solve(&problem, &RunSettings::default());
    let used = report.counts.values + report.counts.gradients;
    assert_eq!(report.history.last().unwrap().evaluations, used);
}

#[test]
fn the_time_budget_is_respected() {
    // No time at all: the start is evaluated, the inner solver refuses to go on, and the one
    // evaluation kept for the exact check is the only other.
    let problem = analytic::linear_on_disk();
    let settings = RunSettings { max_time: Some(std::time::Duration::ZERO), ..RunSettings::default() };
    let report = solve(&problem, &settings);
    assert_eq!(report.status, SolverStatus::MaxTime);
    assert!(report.counts.values + report.counts.gradients <= 3, "{:?}", report.counts);
    // The start, up to the rounding of the sine transform's round trip.
    for (x, start) in report.x.iter().zip(&problem.start) {
        assert!((x - start).abs() < 1e-12, "{:?}", report.x);
    }
}

#[test]
fn invalid_settings_name_the_setting() {
    let problem = analytic::linear_on_disk();
    let cases: Vec<(LbfgsAlSettings, &str)> = vec![
        (LbfgsAlSettings { memory: 0, ..Default::default() }, "memory"),
        (LbfgsAlSettings { max_outer_iterations: 0, ..Default::default() }, "max_outer_iterations"),
        (LbfgsAlSettings { max_inner_iterations: 0, ..Default::default() }, "max_inner_iterations"),
        (LbfgsAlSettings { initial_penalty: -1.0, ..Default::default() }, "initial_penalty"),
        (LbfgsAlSettings { penalty_growth: 1.0, ..Default::default() }, "penalty_growth"),
        (LbfgsAlSettings { violation_decrease: 1.5, ..Default::default() }, "violation_decrease"),
        (LbfgsAlSettings { max_penalty: 1.0, ..Default::default() }, "max_penalty"),
        (LbfgsAlSettings { max_multiplier: f64::NAN, ..Default::default() }, "max_multiplier"),
        (LbfgsAlSettings { initial_inner_tolerance: 0.0, ..Default::default() }, "initial_inner_tolerance"),
        (LbfgsAlSettings { inner_tolerance_decrease: 0.0, ..Default::default() }, "inner_tolerance_decrease"),
        (LbfgsAlSettings { constraint_margin: 1.0, ..Default::default() }, "constraint_margin"),
    ];
    for (settings, name) in cases {
        let solver = LbfgsAugmentedLagrangian::new(settings);
        let error =
            solve_and_verify(&solver, &problem, problem.start_point(), &RunSettings::default(), &mut NoObserver)
                .unwrap_err();
        assert!(matches!(&error, SolverError::InvalidSetting { setting, .. } if setting == name), "{error:?}");
    }
    assert!(LbfgsAlSettings::default().validate().is_ok());
}

/// The known optimum of two_ray_torque_limited: A = 44.8629°, φ0 = 33.4613°, 0.989870 N.
#[test]
fn two_ray_torque_limited_reaches_the_known_thrust() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = load("two_ray_torque_limited.toml").with_limit_mode(LimitMode::Sampled);
    let report = solve(&problem, &RunSettings::default());
    assert_eq!(report.status, SolverStatus::Converged);
    assert!(report.violation <= 1e-7, "violation {}", report.violation);
    assert!(
        ((report.objective - 0.989870) / 0.989870).abs() <= 1e-5,
        "mean thrust {} at {:?} ({:?})",
        report.objective,
        report.x,
        report.status
    );
    assert!((report.x[0] - 44.8629).abs() < 5e-4, "A = {}", report.x[0]);
    assert!((report.x[1] - 33.4613).abs() < 5e-4, "φ0 = {}", report.x[1]);
}

#[test]
fn same_input_gives_the_same_point() {
    let problem = load("two_ray_torque_limited.toml");
    let settings = RunSettings { max_evaluations: 400, ..RunSettings::default() };
    let a = solve(&problem, &settings);
    let b = solve(&problem, &settings);
    assert_eq!(a.x, b.x);
    assert_eq!(a.counts, b.counts);
    let rosenbrock = analytic::rosenbrock_on_disk();
    assert_eq!(solve(&rosenbrock, &RunSettings::default()).x, solve(&rosenbrock, &RunSettings::default()).x);
}

/// Measurement on eight_ray_fourier from its start (slow: run with
/// `cargo test --release -p finopt-solvers --test lbfgs_al -- --ignored --nocapture`): the
/// optimum with the limits at every instant (the problem's continuous rows). The verified point
/// must at least beat the best traveling sine within the same limits (about 5.86 N).
#[test]
#[ignore]
fn eight_ray_fourier_measurement() {
    let problem = load("eight_ray_fourier.toml");
    let solver = LbfgsAugmentedLagrangian::default();
    let run = RunSettings::default();
    let r = solve_and_verify(&solver, &problem, &problem.start, &run, &mut NoObserver).unwrap();
    let verification = r.verification.as_ref().unwrap();
    println!(
        "eight_ray_fourier: {:?}, thrust {:.6} N, violation {:.2e}; check: violation {:.2e}, feasible {}; {} values + {} gradients, {:.1} s",
        r.status,
        r.objective,
        r.violation,
        verification.violation,
        verification.feasible,
        r.counts.values,
        r.counts.gradients,
        r.wall_time_s
    );
    assert!(verification.feasible);
    assert!(r.objective > 5.86, "thrust {}", r.objective);
}
