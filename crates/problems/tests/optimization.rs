//! Objectives, constraints and their gradients on the shipped optimization problems.

mod common;

use common::reference::TWO_RAY_TORQUE_LIMITED_SAMPLED;
use finopt_problems::Problem;
use finopt_problems::optimization::{EvaluationRequest, Friction, LimitMode, OptimizationProblem};
use std::path::PathBuf;

fn load(name: &str) -> OptimizationProblem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../problems").join(name);
    Problem::from_path(&path).unwrap().optimization.expect("an [optimize] section")
}

/// The independently computed optimum of two_ray_torque_limited with the limit at the 64
/// samples ([`TWO_RAY_TORQUE_LIMITED_SAMPLED`]), the torque limit active.
#[test]
fn two_ray_torque_limited_matches_the_known_optimum() {
    let problem = load("two_ray_torque_limited.toml").without_added_mass().with_limit_mode(LimitMode::Sampled);
    let eval = problem.evaluate(&TWO_RAY_TORQUE_LIMITED_SAMPLED.variables(), &EvaluationRequest::values());
    let expected = TWO_RAY_TORQUE_LIMITED_SAMPLED.mean_thrust_n;
    assert!((eval.mean_thrust_n - expected).abs() < 2e-6, "mean thrust {}", eval.mean_thrust_n);
    let (_, worst) = eval.worst_constraint().unwrap();
    assert!(worst.abs() < 1e-4, "the torque limit should be active, worst margin {worst}");
    let peak = eval.peak_torque_nm.iter().cloned().fold(0.0, f64::max);
    assert!((peak - 0.5).abs() < 5e-5, "peak torque {peak}");
}

fn check_gradients(problem: &OptimizationProblem, x: &[f64]) {
    let request = EvaluationRequest { samples_per_period: Some(16), ..EvaluationRequest::derivatives() };
    let exact = problem.evaluate(x, &request);
    let gradient = exact.objective_gradient.as_ref().unwrap();
    let values = EvaluationRequest { derivatives: false, ..request };
    common::check_jacobian(problem, x, &exact, &values, |p, h, a, b| {
        let fd = (a.objective - b.objective) / (2.0 * h);
        let tol = 1e-6 * (1.0 + gradient[p].abs()) + 1e-7 * gradient.iter().map(|g| g.abs()).fold(0.0, f64::max);
        assert!(
            (fd - gradient[p]).abs() < tol,
            "{}: objective d/d{}: {} vs fd {}",
            problem.name,
            problem.variable_names[p],
            gradient[p],
            fd
        );
    });
}

/// [`check_gradients`] on one shipped problem of every family, each mapped by `adapt`, at a point
/// off the start so that no parameter is at a symmetric special value.
fn check_every_family(adapt: impl Fn(OptimizationProblem) -> OptimizationProblem) {
    for name in [
        "two_ray_torque_limited.toml",
        "two_ray_efficiency.toml",
        "eight_ray_sine.toml",
        "rig_d7_servo.toml",
        "rig_d9_servo_fourier.toml",
        "sixteen_ray_wave_shape.toml",
    ] {
        let problem = adapt(load(name));
        let x: Vec<f64> = problem
            .start
            .iter()
            .zip(problem.lower.iter().zip(&problem.upper))
            .enumerate()
            .map(|(k, (s, (l, u)))| (s + 0.013 * (k as f64 + 1.0) * (u - l) / 10.0).clamp(*l, *u))
            .collect();
        check_gradients(&problem, &x);
    }
}

/// Every family's exact objective gradient and constraint Jacobian agree with central
/// differences (smoothed friction, where both are differentiable).
#[test]
fn gradients_match_central_differences_on_every_family() {
    check_every_family(|problem| problem);
}

/// With the added mass (C_a = 1) every family's exact gradient and Jacobian agree with central
/// differences too: the accelerations are chained through the gait (the torque couples to the
/// neighbours' accelerations, the thrust to every ray's), and the continuous rows' peaks are
/// located tightly enough for their gradients (Danskin's theorem) to hold.
#[test]
fn gradients_with_added_mass_match_central_differences_on_every_family() {
    check_every_family(|problem| {
        let fluid = finopt_model::FluidParams { added_mass_coefficient: 1.0, ..*problem.fin.fluid() };
        problem.with_fluid(fluid).unwrap()
    });
}

#[test]
fn eight_ray_fourier_gradients_match_central_differences() {
    let problem = load("eight_ray_fourier.toml");
    assert_eq!(problem.variable_count(), 48);
    let x: Vec<f64> = problem.start.iter().enumerate().map(|(k, s)| s + 0.3 * ((k * 7 % 11) as f64 - 5.0)).collect();
    check_gradients(&problem, &x);
}

/// Parallel and serial evaluation give identical numbers.
#[test]
fn parallel_evaluation_is_identical() {
    let problem = load("eight_ray_fourier.toml");
    let serial = problem.evaluate(&problem.start, &EvaluationRequest::derivatives());
    let parallel =
        problem.evaluate(&problem.start, &EvaluationRequest { parallel: true, ..EvaluationRequest::derivatives() });
    assert_eq!(serial.objective, parallel.objective);
    assert_eq!(serial.constraints, parallel.constraints);
    assert_eq!(serial.objective_gradient, parallel.objective_gradient);
    assert!(serial.jacobian.unwrap() == parallel.jacobian.unwrap());
}

/// The true-sign and smoothed evaluations differ only through the Coulomb term.
#[test]
fn smoothing_changes_only_friction() {
    let problem = load("two_ray_torque_limited.toml");
    let x = [40.0, 40.0];
    let true_sign = problem.evaluate(&x, &EvaluationRequest::values());
    let smoothed =
        problem.evaluate(&x, &EvaluationRequest { friction: Friction::Smoothed, ..EvaluationRequest::values() });
    assert_eq!(true_sign.mean_thrust_n, smoothed.mean_thrust_n);
    let kc = problem.fin.rays()[0].coulomb_friction_nm;
    for (a, b) in true_sign.peak_torque_nm.iter().zip(&smoothed.peak_torque_nm) {
        assert!((a - b).abs() <= kc + 1e-12);
    }
}

/// A 20-ray Fourier fin with the frequency as a variable, a speed limit and both period rows:
/// big enough that its samples run in parallel, and its Jacobian stored sparse. Every entry
/// (stored or not) matches central differences, and the stored ones are far fewer than the dense
/// matrix's (a torque row touches three rays' 6 coefficients and the frequency: 19 of 121).
#[test]
fn sparse_jacobian_of_a_large_fourier_fin_matches_central_differences() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../problems/eight_ray_fourier.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text
        .replace("ray_count = 8", "ray_count = 20")
        .replace("frequency_hz = 2.0", "frequency_hz = { lower = 1.0, upper = 3.0, start = 2.0 }")
        .replace(
            "separation_deg = 60.0",
            "separation_deg = 60.0\nspeed_rad_s = 20.0\nmean_thrust_min_n = 1.0\nmean_power_max_w = 50.0",
        );
    let problem = Problem::from_toml_str(&text, "twenty_rays.toml", "twenty_rays").unwrap().optimization.unwrap();
    assert_eq!(problem.variable_count(), 121);
    // Off-grid offsets: with integer multiples of one step, the rays whose start phase is a whole
    // turn have q̇ = 0 exactly at t = 3T/4, a kink of the positive power (max(τ q̇, 0)).
    let x: Vec<f64> = problem.start.iter().enumerate().map(|(k, s)| s + 0.2 * ((k * 7 % 11) as f64 - 5.3)).collect();
    let request = EvaluationRequest::derivatives();
    let exact = problem.evaluate(&x, &request);
    let jacobian = exact.jacobian.as_ref().unwrap();
    let rows = exact.constraints.len();
    assert_eq!(jacobian.row_count(), rows);
    // Per sample: 20 torque, speed and angle series and 19 separations, two sides each; then two
    // dense period rows.
    let widths = 2 * (20 * 19 + 20 * 7 + 20 * 7 + 19 * 13) - 2 * (2 * 6);
    assert_eq!(jacobian.stored_count(), 64 * widths + 2 * 121);
    let values = EvaluationRequest { derivatives: false, ..request };
    let gradient = exact.objective_gradient.as_ref().unwrap();
    common::check_jacobian(&problem, &x, &exact, &values, |p, h, a, b| {
        let fd = (a.objective - b.objective) / (2.0 * h);
        assert!(
            (fd - gradient[p]).abs() < 1e-6 * (1.0 + gradient[p].abs()),
            "objective d/dx{p}: {} vs {fd}",
            gradient[p]
        );
    });
}
