//! Tests of the SQP solver: analytic optima, infeasibility, the torque-limited two-ray fin,
//! failures of the model, budgets, settings and determinism.

use faer::Mat;
use finopt_problems::nlp::{NlpProblem, NlpValues};
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_problems::sparse::SparseRows;
use finopt_solvers::analytic::{self, AnalyticProblem};
use finopt_solvers::solver::sqp::{Sqp, SqpSettings};
use finopt_solvers::{
    HistoryEntry, NoObserver, Observer, RunSettings, Solver, SolverError, SolverStatus, solve_and_verify,
};

/// The main job with the paper's model (no added mass), whose optima are known independently.
fn two_ray() -> OptimizationProblem {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml");
    finopt_problems::Problem::from_path(path)
        .expect("problem file")
        .optimization
        .expect("[optimize]")
        .without_added_mass()
}

fn solve(problem: &dyn NlpProblem) -> finopt_solvers::SolverReport {
    solve_and_verify(&Sqp::default(), problem, problem.start_point(), &RunSettings::default(), &mut NoObserver)
        .expect("solve")
}

/// Settings for the analytic problems: the reported point is the Evaluator's best, the highest
/// objective among the points within `feasibility_tolerance`, so a point 1e-7 outside the disk
/// could beat the optimum; a tight tolerance makes the reported point the optimum itself.
fn tight() -> RunSettings {
    RunSettings { feasibility_tolerance: 1e-11, ..RunSettings::default() }
}

fn solve_tight(problem: &dyn NlpProblem) -> finopt_solvers::SolverReport {
    solve_and_verify(&Sqp::default(), problem, problem.start_point(), &tight(), &mut NoObserver).expect("solve")
}

fn assert_reaches_optimum(problem: &AnalyticProblem) {
    let report = solve_tight(problem);
    assert_eq!(report.status, SolverStatus::Converged, "{}: {report:?}", problem.name);
    for (x, optimum) in report.x.iter().zip(&problem.optimum) {
        assert!((x - optimum).abs() <= 1e-6, "{}: x = {:?}, optimum {:?}", problem.name, report.x, problem.optimum);
    }
    let error = (report.objective - problem.optimum_value).abs();
    assert!(
        error <= 1e-9 * problem.optimum_value.abs().max(1e-3),
        "{}: objective {} vs {}",
        problem.name,
        report.objective,
        problem.optimum_value
    );
    assert!(report.violation <= tight().feasibility_tolerance);
    assert!(report.verification.as_ref().is_some_and(|v| v.feasible));
}

#[test]
fn linear_on_disk_reaches_its_optimum() {
    assert_reaches_optimum(&analytic::linear_on_disk());
}

#[test]
fn rosenbrock_on_disk_reaches_its_optimum() {
    assert_reaches_optimum(&analytic::rosenbrock_on_disk());
}

#[test]
fn quadratic_at_bound_reaches_its_optimum() {
    assert_reaches_optimum(&analytic::quadratic_at_bound());
}

#[test]
fn infeasible_problem_is_reported_infeasible() {
    let problem = analytic::infeasible();
    let report = solve(&problem);
    assert_eq!(report.status, SolverStatus::Infeasible);
    // The least violation within [0, 1] is at x = 1 (c = 1 − x/2 = 0.5).
    assert!((report.x[0] - 1.0).abs() <= 1e-6, "{:?}", report.x);
    assert!((report.violation - 0.5).abs() <= 1e-6);
    assert!(report.history.len() < 100, "stopped early: {} iterations", report.history.len());
}

/// The known optimum of two_ray_torque_limited at 64 samples (problem file): A = 44.8629°,
/// φ0 = 33.4613°, 0.989870 N with the torque limit active.
#[test]
fn two_ray_torque_limited_reaches_the_known_optimum() {
    // The known optimum is the sampled one (limits at the 64 samples).
    let problem = two_ray().with_limit_mode(LimitMode::Sampled);
    let report = solve(&problem);
    assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
    // The angles are known to 4 decimals (half a unit: 5e-5°), the thrust to 6.
    for (x, known) in report.x.iter().zip([44.8629, 33.4613]) {
        assert!((x - known).abs() <= 5e-5 + 1e-6 * known, "x = {:?}", report.x);
    }
    assert!((report.objective - 0.989870).abs() <= 1e-6 * 0.989870, "thrust {}", report.objective);
    assert!(report.violation <= RunSettings::default().feasibility_tolerance);
    // The torque limit is active: the worst row is within the feasibility tolerance of 0.
    let worst = problem.values(&report.x).constraints.iter().fold(f64::NEG_INFINITY, |m, c| m.max(*c));
    assert!(worst > -1e-6, "worst constraint {worst}");
    // Between the 64 samples the torque peaks slightly higher: the check at every instant (peaks
    // located at the problem's 64 samples, and a dense grid) sees a small excess over the limit
    // (about 0.2 % of it), no more.
    let verification = report.verification.expect("verified");
    assert_eq!(verification.samples_per_period, Some(64));
    assert!(verification.violation < 5e-3, "{verification:?}");
    assert!((verification.objective - 0.989870).abs() < 1e-4);
}

#[test]
fn unreachable_thrust_floor_is_reported_infeasible() {
    let mut problem = two_ray();
    // About 1 N is the most thrust within the torque limit: 5 N cannot be met.
    problem.limits.mean_thrust_min_n = Some(5.0);
    let report = solve(&problem);
    assert_eq!(report.status, SolverStatus::Infeasible, "{report:?}");
    assert!(report.violation > 0.5, "violation {}", report.violation);
}

#[test]
fn same_seed_gives_the_same_point_with_one_thread_or_two() {
    let problem = two_ray();
    let settings = RunSettings { seed: 7, ..RunSettings::default() };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| Sqp::default().solve(&problem, &problem.start, &settings, &mut NoObserver).expect("solve"))
    };
    let (a, b, c) = (run(1), run(2), run(1));
    assert_eq!(a.x, b.x);
    assert_eq!(a.x, c.x);
    assert_eq!(a.history, b.history);
}

#[derive(Default)]
struct Recorder(Vec<HistoryEntry>);

impl Observer for Recorder {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        self.0.push(*entry);
    }
}

#[test]
fn observer_sees_every_history_entry() {
    let problem = analytic::rosenbrock_on_disk();
    let mut recorder = Recorder::default();
    let report = Sqp::default().solve(&problem, &problem.start, &RunSettings::default(), &mut recorder).expect("solve");
    assert_eq!(recorder.0, report.history);
    assert!(report.history.iter().enumerate().all(|(k, e)| e.iteration == k));
}

#[test]
fn evaluation_budget_is_respected() {
    let problem = analytic::rosenbrock_on_disk();
    let settings = RunSettings { max_evaluations: 6, ..RunSettings::default() };
    let report = Sqp::default().solve(&problem, &problem.start, &settings, &mut NoObserver).expect("solve");
    assert!(matches!(report.status, SolverStatus::MaxEvaluations | SolverStatus::Infeasible), "{:?}", report.status);
    // The budget is checked before each iteration, which costs at most three evaluations.
    assert!(report.counts.values + report.counts.gradients <= 6 + 3, "{:?}", report.counts);
}

#[test]
fn iteration_limit_is_respected() {
    let problem = analytic::rosenbrock_on_disk();
    let solver = Sqp::new(SqpSettings { max_iterations: 3, ..SqpSettings::default() });
    let report = solver.solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver).expect("solve");
    assert!(matches!(report.status, SolverStatus::MaxIterations | SolverStatus::Infeasible));
    assert_eq!(report.history.len(), 4);
}

/// Maximize `x + y` on the unit disk, as [`analytic::linear_on_disk`], but the model gives NaN
/// where `x > nan_beyond`.
struct NanBeyond {
    inner: AnalyticProblem,
    nan_beyond: f64,
}

impl NlpProblem for NanBeyond {
    fn name(&self) -> &str {
        "nan_beyond"
    }
    fn variable_names(&self) -> &[String] {
        &self.inner.names
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.inner.lower
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.inner.upper
    }
    fn start_point(&self) -> &[f64] {
        &self.inner.start
    }
    fn constraint_count(&self) -> usize {
        1
    }
    fn values(&self, x: &[f64]) -> NlpValues {
        let mut values = self.inner.values(x);
        if x[0] > self.nan_beyond {
            values.objective = f64::NAN;
        }
        values
    }
    fn derivatives(&self, x: &[f64]) -> NlpValues {
        let mut values = self.inner.derivatives(x);
        if x[0] > self.nan_beyond {
            values.objective = f64::NAN;
            values.jacobian = Some(SparseRows::from_dense(&Mat::from_fn(1, 2, |_, _| f64::NAN)));
        }
        values
    }
}

#[test]
fn nan_from_the_model_shrinks_the_step() {
    // The optimum (0.7071, 0.7071) is inside the finite region: NaN trial points on the way only
    // shrink the trust region.
    let problem = NanBeyond { inner: analytic::linear_on_disk(), nan_beyond: 0.9 };
    let report = solve_tight(&problem);
    assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!((report.x[0] - s).abs() <= 1e-6 && (report.x[1] - s).abs() <= 1e-6, "{:?}", report.x);
}

#[test]
fn nan_everywhere_but_the_start_is_a_numerical_error() {
    // NaN for every x > −0.5 (the start's x): no step can be taken.
    let problem = NanBeyond { inner: analytic::linear_on_disk(), nan_beyond: -0.5 };
    let report = solve(&problem);
    assert_eq!(report.status, SolverStatus::NumericalError, "{report:?}");
    assert_eq!(report.x, vec![-0.5, 0.3]);
}

#[test]
fn invalid_settings_are_named() {
    let problem = analytic::linear_on_disk();
    let cases: Vec<(&str, SqpSettings)> = vec![
        ("max_iterations", SqpSettings { max_iterations: 0, ..SqpSettings::default() }),
        ("initial_trust_radius", SqpSettings { initial_trust_radius: f64::NAN, ..SqpSettings::default() }),
        ("max_trust_radius", SqpSettings { max_trust_radius: 0.01, ..SqpSettings::default() }),
        ("min_trust_radius", SqpSettings { min_trust_radius: -1.0, ..SqpSettings::default() }),
        ("initial_penalty", SqpSettings { initial_penalty: 0.0, ..SqpSettings::default() }),
        ("max_penalty", SqpSettings { max_penalty: 1.0, ..SqpSettings::default() }),
        ("penalty_margin", SqpSettings { penalty_margin: -0.1, ..SqpSettings::default() }),
        ("active_set_threshold", SqpSettings { active_set_threshold: 0.0, ..SqpSettings::default() }),
        ("bfgs_damping", SqpSettings { bfgs_damping: 1.0, ..SqpSettings::default() }),
        ("acceptance_ratio", SqpSettings { acceptance_ratio: 0.5, ..SqpSettings::default() }),
        ("shrink_ratio", SqpSettings { shrink_ratio: 0.9, ..SqpSettings::default() }),
        ("stall_iterations", SqpSettings { stall_iterations: 0, ..SqpSettings::default() }),
        ("qp_tolerance", SqpSettings { qp_tolerance: 0.0, ..SqpSettings::default() }),
    ];
    for (name, settings) in cases {
        let error = Sqp::new(settings).solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver);
        match error {
            Err(SolverError::InvalidSetting { setting, .. }) => assert_eq!(setting, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    assert!(SqpSettings::default().validate().is_ok());
}

#[test]
fn all_rows_in_the_qp_give_the_same_optimum() {
    // active_set_threshold = ∞ keeps every row: the answer must not depend on dropping rows.
    let problem = two_ray().with_limit_mode(LimitMode::Sampled);
    let solver = Sqp::new(SqpSettings { active_set_threshold: f64::INFINITY, ..SqpSettings::default() });
    let report = solver.solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver).expect("solve");
    assert_eq!(report.status, SolverStatus::Converged);
    for (x, known) in report.x.iter().zip([44.8629, 33.4613]) {
        assert!((x - known).abs() <= 5e-5 + 1e-6 * known, "x = {:?}", report.x);
    }
}

/// eight_ray_fourier from its start (the traveling sine 30°/45°): non-sinusoidal gaits reach at
/// least 7.20 N within the limits at 64 samples (problem file); the best traveling sine gives
/// about 5.86 N.
#[test]
fn eight_ray_fourier_reaches_the_target_thrust() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/eight_ray_fourier.toml");
    // The target is within the limits at the 64 samples.
    let problem = finopt_problems::Problem::from_path(path)
        .expect("problem file")
        .optimization
        .expect("[optimize]")
        .with_limit_mode(LimitMode::Sampled);
    let settings = RunSettings::default();
    let report =
        solve_and_verify(&Sqp::default(), &problem, &problem.start, &settings, &mut NoObserver).expect("solve");
    assert_eq!(report.status, SolverStatus::Converged, "{:?} after {} iterations", report.status, report.history.len());
    assert!(report.objective >= 7.20, "mean thrust {}", report.objective);
    // Feasible at the problem's 64 samples, by the exact values (independently re-evaluated).
    let exact = problem.values(&report.x);
    assert!(exact.violation() <= settings.feasibility_tolerance, "violation {}", exact.violation());
    assert_eq!(exact.objective, report.objective);
    // The same run again gives the same point.
    let again = Sqp::default().solve(&problem, &problem.start, &settings, &mut NoObserver).expect("solve");
    assert_eq!(again.x, report.x);
}

/// An observer that asks to stop after its first iteration.
struct StopAfterFirst(usize);

impl finopt_solvers::Observer for StopAfterFirst {
    fn on_iteration(&mut self, _entry: &finopt_solvers::HistoryEntry) {
        self.0 += 1;
    }
    fn stop_requested(&self) -> bool {
        self.0 >= 1
    }
}

#[test]
fn an_observer_can_stop_the_solve() {
    let problem = two_ray();
    let mut observer = StopAfterFirst(0);
    let settings = finopt_solvers::RunSettings::default();
    let report =
        finopt_solvers::SolverKind::Sqp.solver().solve(&problem, &problem.start, &settings, &mut observer).unwrap();
    assert_eq!(report.status, finopt_solvers::SolverStatus::Stopped);
    assert_eq!(observer.0, 1, "no iteration after the stop");
    assert_eq!(report.history.len(), 1);
}

fn eight_ray_fourier() -> OptimizationProblem {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/eight_ray_fourier.toml");
    finopt_problems::Problem::from_path(path).expect("problem file").optimization.expect("[optimize]")
}

fn with_exact_hessian_after(after: Option<usize>) -> Sqp {
    Sqp::new(SqpSettings { exact_hessian_after: after, ..SqpSettings::default() })
}

/// The exact Lagrangian Hessian (from the first iteration) and damped BFGS (throughout) reach
/// the same optimum of eight_ray_fourier with its limits at every instant, the exact one in fewer
/// iterations (19 against 27 when written).
#[test]
fn exact_hessian_reaches_the_bfgs_optimum_in_fewer_iterations() {
    let problem = eight_ray_fourier();
    let settings = RunSettings::default();
    let run = |solver: Sqp| {
        solve_and_verify(&solver, &problem, problem.start_point(), &settings, &mut NoObserver).expect("solve")
    };
    let exact = run(with_exact_hessian_after(Some(0)));
    let bfgs = run(with_exact_hessian_after(None));
    for report in [&exact, &bfgs] {
        assert_eq!(report.status, SolverStatus::Converged, "{report:?}");
        assert!(report.verification.as_ref().is_some_and(|v| v.feasible), "{:?}", report.verification);
    }
    assert!(
        (exact.objective - bfgs.objective).abs() <= 1e-6 * bfgs.objective,
        "exact {} N, BFGS {} N",
        exact.objective,
        bfgs.objective
    );
    assert!(exact.history.len() < bfgs.history.len(), "{} vs {} iterations", exact.history.len(), bfgs.history.len());
}

#[test]
fn exact_hessian_runs_give_the_same_numbers_on_one_thread_or_two() {
    let problem = eight_ray_fourier();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
        pool.install(|| {
            with_exact_hessian_after(Some(0))
                .solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver)
                .expect("solve")
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.x, two.x);
    assert_eq!(one.history, two.history);
}

/// `[optimize.sqp]` in a problem file: its iteration cap and exact-Hessian switch reach the
/// solver `optimize` runs; out-of-range values and unknown keys are refused naming the key.
#[test]
fn the_problem_files_sqp_settings_reach_the_solver() {
    use finopt_solvers::optimize::{OptimizeSettings, optimize};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/eight_ray_fourier.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let with = |sqp: &str| text.replace("[optimize.bounds]", &format!("[optimize.sqp]\n{sqp}\n\n[optimize.bounds]"));
    let load = |text: &str| finopt_problems::Problem::from_toml_str(text, "p.toml", "p");
    let problem = load(&with("max_iterations = 3\nexact_hessian_after = 0")).unwrap().optimization.unwrap();
    assert_eq!(problem.solver_options.sqp_max_iterations, Some(3));
    assert_eq!(problem.solver_options.sqp_exact_hessian_after, Some(0));
    let settings = OptimizeSettings::builder().starts(1).contained_start(false).build().unwrap();
    let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
    // The start's entry and three iterations (the default runs 50 on this problem).
    assert_eq!(result.history.len(), 4, "{:?}", result.history);
    assert!(matches!(result.status, SolverStatus::MaxIterations | SolverStatus::Infeasible), "{:?}", result.status);
    let defaults = load(&text).unwrap().optimization.unwrap();
    assert_eq!(defaults.solver_options, Default::default());
    for (sqp, key) in [
        ("max_iterations = 0", "optimize.sqp.max_iterations"),
        ("max_iterations = 1000000", "optimize.sqp.max_iterations"),
        ("exact_hessian_after = 200000", "optimize.sqp.exact_hessian_after"),
        ("tolerance = 1e-9", "tolerance"),
    ] {
        let error = load(&with(sqp)).unwrap_err().to_string();
        assert!(error.contains(key), "{sqp}: {error}");
    }
}

#[test]
fn the_kkt_residual_is_that_of_the_reported_point() {
    // At an optimum on a bound (quadratic_at_bound) and on a curved row (rosenbrock_on_disk)
    // the residual of the reported point is small; it is recomputed there, not the last QP's.
    // (The reported point is the best within the 1e-7 feasibility tolerance: on the disk it lies
    // just outside, which moves the residual to a few 1e-6; at the bound it is exact.)
    for (problem, bound) in [(analytic::quadratic_at_bound(), 1e-9), (analytic::rosenbrock_on_disk(), 1e-5)] {
        let report = solve(&problem);
        assert_eq!(report.status, SolverStatus::Converged, "{}", problem.name);
        let kkt = report.kkt.expect("sqp reports its KKT residual");
        assert!(kkt.at_result);
        assert!(kkt.stationarity < bound && kkt.complementarity < bound, "{}: {kkt:?}", problem.name);
        assert_eq!(kkt, finopt_solvers::kkt::kkt_residual_at(&problem, &report.x, report.history.len()));
    }
}
