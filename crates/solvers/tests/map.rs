//! Tests of the thrust map against independent computations: the ends against `optimize` solved
//! separately (forward) and from other starts (reverse), every point re-evaluated at 4096
//! samples per period, and the power along the map against a brute-force grid of the family.

use finopt_problems::constraints::FEASIBILITY_TOLERANCE;
use finopt_problems::gait::Gait;
use finopt_problems::optimization::{EvaluationRequest, LimitMode, Objective, OptimizationProblem};
use finopt_solvers::map::{MapRange, MapSettings, ThrustMap, map};
use finopt_solvers::optimize::{OptimizeSettings, optimize};
use finopt_solvers::{NoObserver, SolverError};

fn problem(name: &str) -> OptimizationProblem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    finopt_problems::Problem::from_path(&path).expect("problem file").optimization.expect("[optimize]")
}

fn mapped(problem: &OptimizationProblem, points: usize, range: MapRange) -> ThrustMap {
    let settings = MapSettings::new(points, range, OptimizeSettings::builder().build().unwrap()).unwrap();
    map(problem, &settings, &mut NoObserver, &|_, _| {}).expect("map")
}

/// Every point: its thrust and its limits at every instant, re-evaluated from its gait document
/// at 4096 samples per period with the true Coulomb sign.
fn assert_points_hold(problem: &OptimizationProblem, map: &ThrustMap) {
    let (reversible, _) = problem.with_reversible_waves();
    let fine = EvaluationRequest {
        samples_per_period: Some(4096),
        limit_mode: Some(LimitMode::Continuous),
        ..EvaluationRequest::values()
    };
    let scale = map.forward.mean_thrust_n.abs().max(map.reverse.mean_thrust_n.abs());
    for (k, point) in map.points.iter().enumerate() {
        assert!(point.feasible, "point {k} ({} N) not verified: {:?}", point.demand_n, point.status);
        let gait = Gait::from_document(&point.gait).unwrap();
        let x = reversible.variables_of(&gait).unwrap();
        let values = reversible.evaluate(&x, &fine);
        // The band holds at the problem's samples; 4096 samples move a mean by its quadrature error.
        assert!(
            (values.mean_thrust_n - point.demand_n).abs() <= 2e-4 * scale,
            "point {k}: thrust {} at 4096 samples for a demand of {} N",
            values.mean_thrust_n,
            point.demand_n
        );
        let violation = values.constraints.iter().fold(0.0_f64, |w, &c| w.max(c));
        assert!(violation <= 10.0 * FEASIBILITY_TOLERANCE, "point {k}: violation {violation} at 4096 samples");
    }
}

#[test]
fn the_ends_are_the_most_forward_and_reverse_thrust_that_optimize_finds() {
    let problem = problem("two_ray_torque_limited");
    let map = mapped(&problem, 11, MapRange::Full);
    // Forward: the end is optimize's optimum of the problem itself.
    let settings = OptimizeSettings::builder().build().unwrap();
    let forward = optimize(&problem, &settings, &mut NoObserver).unwrap();
    assert!(forward.succeeded());
    let relative = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        relative(map.forward.mean_thrust_n, forward.mean_thrust_n) < 1e-6,
        "{} vs {}",
        map.forward.mean_thrust_n,
        forward.mean_thrust_n
    );
    // Reverse: an independent multi-start solve of −F̄z with the phase free in [−180°, 180°],
    // from the problem's own start (not the mirror the map starts from).
    let (reversible, widened) = problem.with_reversible_waves();
    assert_eq!(widened, [1]);
    let reverse = optimize(&reversible.with_objective(Objective::ReverseThrust), &settings, &mut NoObserver).unwrap();
    assert!(reverse.succeeded());
    assert!(
        relative(map.reverse.mean_thrust_n, reverse.mean_thrust_n) < 1e-6,
        "{} vs {}",
        map.reverse.mean_thrust_n,
        reverse.mean_thrust_n
    );
    // The fin's units are equal, so reverse is the mirror of forward.
    assert!(relative(map.reverse.mean_thrust_n, -map.forward.mean_thrust_n) < 1e-6);
    assert_eq!(map.points.first().unwrap().demand_n, map.reverse.mean_thrust_n);
    assert_eq!(map.points.last().unwrap().demand_n, map.forward.mean_thrust_n);
    assert_eq!(map.points[5].demand_n, 0.0, "the middle of a symmetric range is an exact zero");
    assert!(
        map.points[5].mean_positive_power_w < 1e-9,
        "standing still costs nothing: {}",
        map.points[5].mean_positive_power_w
    );
    assert_points_hold(&problem, &map);
}

#[test]
fn no_gait_of_a_fine_grid_pushes_as_hard_for_less_power() {
    // A brute-force grid of the traveling sine (A every 1°, φ0 every 2°, the wave both ways),
    // each gait judged at every instant like the map's points. For each demand F_d > 0, every
    // feasible grid gait with a thrust in [F_d, F_d + 5 % of the range] costs at least the map's
    // power there (the least power for thrust ≥ F_d is the map's P̄⁺(F_d), which rises with F_d).
    let problem = problem("two_ray_torque_limited");
    let map = mapped(&problem, 9, MapRange::Fraction(0.1, 0.9));
    assert_points_hold(&problem, &map);
    let (reversible, _) = problem.with_reversible_waves();
    let request = EvaluationRequest { parallel: true, ..EvaluationRequest::values() };
    let mut grid = Vec::new();
    for a in 0..=60 {
        for p in -90..=90 {
            let x = [f64::from(a), 2.0 * f64::from(p)];
            let values = reversible.evaluate(&x, &request);
            if values.constraints.iter().all(|&c| c <= FEASIBILITY_TOLERANCE) {
                grid.push((values.mean_thrust_n, values.mean_positive_power_w));
            }
        }
    }
    let window = 0.05 * map.forward.mean_thrust_n;
    let mut compared = 0;
    for point in &map.points {
        let cheapest = grid
            .iter()
            .filter(|(thrust, _)| (point.demand_n..=point.demand_n + window).contains(thrust))
            .map(|(_, power)| *power)
            .fold(f64::INFINITY, f64::min);
        if cheapest.is_finite() {
            compared += 1;
            assert!(
                point.mean_positive_power_w <= cheapest * (1.0 + 1e-9),
                "at {} N the map spends {} W, a grid gait {} W",
                point.demand_n,
                point.mean_positive_power_w,
                cheapest
            );
        }
    }
    assert_eq!(compared, map.points.len(), "every point has grid gaits to compare with");
}

#[test]
fn a_fourier_map_holds_its_points_and_mirrors_itself() {
    let problem = problem("rig_d7_servo_fourier");
    let map = mapped(&problem, 7, MapRange::Full);
    assert_points_hold(&problem, &map);
    // Equal units: the power at −F_d is the power at F_d (the mirrored gaits), within what two
    // separate local solves agree to.
    let n = map.points.len();
    for k in 0..n / 2 {
        let (a, b) = (&map.points[k], &map.points[n - 1 - k]);
        assert!((a.demand_n + b.demand_n).abs() < 1e-6 * b.demand_n.abs());
        let (pa, pb) = (a.mean_positive_power_w, b.mean_positive_power_w);
        assert!((pa - pb).abs() <= 1e-3 * pa.max(pb), "P̄⁺ {pa} at {} N, {pb} at {} N", a.demand_n, b.demand_n);
    }
    let forward_only = mapped(&problem, 3, MapRange::Fraction(0.0, 1.0));
    assert_eq!(forward_only.points.iter().map(|p| p.demand_n).collect::<Vec<_>>()[0], 0.0);
    assert_eq!(forward_only.points[2].demand_n, forward_only.forward.mean_thrust_n);
}

#[test]
fn bad_settings_are_refused_by_name() {
    let optimize = || OptimizeSettings::builder().build().unwrap();
    let named = |points: usize, range: MapRange| match MapSettings::new(points, range, optimize()) {
        Err(SolverError::InvalidSetting { setting, .. }) => setting,
        other => panic!("expected a refusal, got {other:?}"),
    };
    assert_eq!(named(1, MapRange::Full), "points");
    assert_eq!(named(100_000, MapRange::Full), "points");
    assert_eq!(named(5, MapRange::ThrustN(2.0, 1.0)), "thrust_n");
    assert_eq!(named(5, MapRange::ThrustN(f64::NAN, 1.0)), "thrust_n");
    assert_eq!(named(5, MapRange::Fraction(-2.0, 1.0)), "thrust_fraction");
    let sampled = OptimizeSettings::builder().limit_mode(LimitMode::Sampled).build().unwrap();
    assert!(MapSettings::new(5, MapRange::Full, sampled).is_err(), "a map holds its limits at every instant");
    // A range beyond what the fin can push is refused once the ends are known.
    let settings = MapSettings::new(3, MapRange::ThrustN(0.0, 5.0), optimize()).unwrap();
    match map(&problem("two_ray_torque_limited"), &settings, &mut NoObserver, &|_, _| {}) {
        Err(SolverError::InvalidSetting { setting, reason }) => {
            assert_eq!(setting, "thrust_n");
            assert!(reason.contains("outside what the fin can push"), "{reason}");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
}

#[test]
fn a_peak_torque_map_needs_no_less_torque_than_it_says() {
    use finopt_solvers::map::MapCost;
    let problem = problem("two_ray_torque_limited");
    let settings = MapSettings::new(5, MapRange::Fraction(0.25, 1.0), OptimizeSettings::builder().build().unwrap())
        .unwrap()
        .with_cost(MapCost::PeakTorque);
    let peak = map(&problem, &settings, &mut NoObserver, &|_, _| {}).unwrap();
    assert_eq!(peak.minimize, "peak-torque");
    let power = mapped(&problem, 5, MapRange::Fraction(0.25, 1.0));
    assert_points_hold(&problem, &peak);
    let (reversible, _) = problem.with_reversible_waves();
    for (p, q) in peak.points.iter().zip(&power.points).take(4) {
        let scale = p.torque_scale.expect("a peak-torque point says its torque scale");
        let most = |s: f64| p.peak_torque_nm.iter().fold(0.0_f64, |m, t| m.max(*t)) <= s * 0.5 * (1.0 + 1e-6);
        assert!(most(scale), "{}: peak {:?} above {scale} of the limit", p.demand_n, p.peak_torque_nm);
        // The least-power gait at the same demand needs at least this peak.
        let q_peak = q.peak_torque_nm.iter().fold(0.0_f64, |m, t| m.max(*t));
        let p_peak = p.peak_torque_nm.iter().fold(0.0_f64, |m, t| m.max(*t));
        // (the bisection's last step is 2⁻¹² of the 0.5 N m limit.)
        let step = 0.5 * 2f64.powi(-12);
        assert!(p_peak <= q_peak + step, "{} N: {p_peak} vs the least-power gait's {q_peak}", p.demand_n);
        // An independent multi-start solve within 98 % of that torque falls short of the demand.
        let tighter = reversible.with_torque_scaled(0.98 * scale);
        let best = optimize(&tighter, &OptimizeSettings::builder().build().unwrap(), &mut NoObserver).unwrap();
        assert!(
            best.mean_thrust_n < p.demand_n,
            "{} N reached at 98 % of the torque: {}",
            p.demand_n,
            best.mean_thrust_n
        );
    }
    // No torque limit, nothing to scale.
    let mut free = problem.clone();
    free.limits.torque_nm = None;
    free.limits.angle_rad = Some(1.0);
    match map(&free, &settings, &mut NoObserver, &|_, _| {}) {
        Err(SolverError::InvalidSetting { setting, .. }) => assert_eq!(setting, "minimize"),
        other => panic!("expected a refusal, got {other:?}"),
    }
}
