//! Limits at every instant: the continuous rows against brute force written here (a dense
//! scan plus golden-section refinement on the full inverse dynamics), finite differences, the
//! Coulomb jump by hand, the sampled rows of before, NaN gaits and the independent optimum of
//! two_ray_torque_limited.

use finopt_model::{FinOutput, FinState};
mod common;

use common::reference::{TWO_RAY_TORQUE_LIMITED_CONTINUOUS, TWO_RAY_TORQUE_LIMITED_SAMPLED};
use finopt_problems::Problem;
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::gait::{Gait, GaitFamily, GaitLayout, Series};
use finopt_problems::nlp::NlpProblem;
use finopt_problems::optimization::{EvaluationRequest, Friction, LimitMode, OptimizationProblem};

fn problem(name: &str) -> Problem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Problem::from_path(path).unwrap()
}

fn load(name: &str) -> OptimizationProblem {
    problem(name).optimization.unwrap()
}

/// A small deterministic generator (64-bit LCG), uniform in [lo, hi).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random gait of `family` on `n` rays at 2 Hz, with amplitudes that approach the limits.
fn random_gait(family: GaitFamily, n: usize, rng: &mut Lcg) -> Gait {
    let layout = GaitLayout::new(family, n);
    let parameters: Vec<f64> = layout
        .parameter_names()
        .iter()
        .map(|name| {
            if name.contains("amplitude") {
                rng.uniform(15.0, 45.0)
            } else if name.contains("phase") {
                rng.uniform(0.0, 120.0)
            } else {
                // Fourier coefficients a_k, b_k: decaying with k.
                let k: f64 = name.rsplit('.').next().unwrap()[1..2].parse().unwrap();
                rng.uniform(-30.0, 30.0) / (k * k)
            }
        })
        .collect();
    Gait::new(layout, parameters, 2.0).unwrap()
}

/// Every per-instant quantity of the gait at time t, by kind: (kind, series, value), from the
/// full inverse dynamics with the true sign.
fn quantities(problem: &OptimizationProblem, gait: &Gait, t: f64) -> Vec<(ConstraintKind, usize, f64)> {
    let n = gait.ray_count();
    let mut scratch = gait.scratch();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
    let mut out = FinOutput::new(n);
    let state = FinState { surge_velocity_m_s: 0.0, angles_rad: &q, rates_rad_s: &qd, accelerations_rad_s2: &qdd };
    problem.fin.inverse_dynamics(&state, &mut out);
    let l = &problem.limits;
    let mut v = Vec::new();
    for i in 0..n {
        if l.torque_nm.is_some() {
            v.push((ConstraintKind::Torque, i, out.torque_nm[i]));
        }
        if l.speed_rad_s.is_some() {
            v.push((ConstraintKind::Speed, i, qd[i]));
        }
        if l.angle_rad.is_some() {
            v.push((ConstraintKind::Angle, i, q[i]));
        }
        if l.separation_rad.is_some() && i + 1 < n {
            v.push((ConstraintKind::Separation, i, q[i] - q[i + 1]));
        }
    }
    v
}

fn limit(problem: &OptimizationProblem, kind: ConstraintKind, series: usize) -> f64 {
    let l = &problem.limits;
    match kind {
        ConstraintKind::Torque => l.torque_nm.as_ref().unwrap()[series],
        ConstraintKind::Speed => l.speed_rad_s.unwrap(),
        ConstraintKind::Angle => l.angle_rad.unwrap(),
        _ => l.separation_rad.unwrap(),
    }
}

/// The worst `s·g/limit − 1` of each kind by brute force: 20,000 samples per period, then
/// golden-section refinement of every sampled local maximum of each (series, side).
fn brute_force(problem: &OptimizationProblem, gait: &Gait) -> Vec<(ConstraintKind, f64)> {
    let samples = 20_000;
    let period = 1.0 / gait.frequency_hz;
    let dt = period / samples as f64;
    let grid: Vec<Vec<(ConstraintKind, usize, f64)>> =
        (0..samples).map(|j| quantities(problem, gait, j as f64 * dt)).collect();
    let columns = grid[0].len();
    let mut worst: Vec<(ConstraintKind, f64)> = Vec::new();
    for c in 0..columns {
        let (kind, series, _) = grid[0][c];
        let lim = limit(problem, kind, series);
        for side in [1.0, -1.0] {
            let r = |j: usize| side * grid[j % samples][c].2 / lim - 1.0;
            let at = |t: f64| side * quantities(problem, gait, t)[c].2 / lim - 1.0;
            let mut best = f64::NEG_INFINITY;
            for j in 0..samples {
                let (prev, here, next) = (r(j + samples - 1), r(j), r(j + 1));
                best = best.max(here);
                if here >= prev && here >= next && here > best - 1e-6 {
                    // Golden section on [t_j − dt, t_j + dt].
                    let (mut a, mut b) = ((j as f64 - 1.0) * dt, (j as f64 + 1.0) * dt);
                    let g = 0.5 * (5f64.sqrt() - 1.0);
                    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
                    let (mut f1, mut f2) = (at(x1), at(x2));
                    while b - a > 1e-13 * period {
                        if f1 > f2 {
                            b = x2;
                            (x2, f2) = (x1, f1);
                            x1 = b - g * (b - a);
                            f1 = at(x1);
                        } else {
                            a = x1;
                            (x1, f1) = (x2, f2);
                            x2 = a + g * (b - a);
                            f2 = at(x2);
                        }
                    }
                    best = best.max(f1).max(f2);
                }
            }
            match worst.iter_mut().find(|w| w.0 == kind) {
                Some(w) => w.1 = w.1.max(best),
                None => worst.push((kind, best)),
            }
        }
    }
    worst
}

/// The worst continuous row of each kind.
fn worst_rows(problem: &OptimizationProblem, constraints: &[f64], m: usize) -> Vec<(ConstraintKind, f64)> {
    let info = problem.constraint_info(m);
    let mut worst: Vec<(ConstraintKind, f64)> = Vec::new();
    for (info, &c) in info.iter().zip(constraints) {
        if info.sample.is_none() {
            continue;
        }
        match worst.iter_mut().find(|w| w.0 == info.kind) {
            Some(w) => w.1 = w.1.max(c),
            None => worst.push((info.kind, c)),
        }
    }
    worst
}

#[test]
fn continuous_rows_match_a_brute_force_scan_and_bound_the_samples() {
    let mut rng = Lcg(20261215);
    for name in ["two_ray_torque_limited", "eight_ray_fourier", "sixteen_ray_wave_shape"] {
        let file = problem(name);
        let n = file.ray_count();
        let series = Series { harmonics: 3, offset: false };
        for family in [
            GaitFamily::TravelingSine,
            GaitFamily::PerRaySine,
            GaitFamily::Fourier(series),
            GaitFamily::WaveShape(series),
        ] {
            let gait = random_gait(family, n, &mut rng);
            let problem = file.evaluation_for(&gait).unwrap();
            assert_eq!(problem.limit_mode, LimitMode::Continuous);
            let x = problem.variables_of(&gait).unwrap();
            let m = problem.samples_per_period;
            let continuous = problem.evaluate(&x, &EvaluationRequest::values());
            let sampled = problem.evaluate(
                &x,
                &EvaluationRequest { limit_mode: Some(LimitMode::Sampled), ..EvaluationRequest::values() },
            );
            assert_eq!(continuous.constraints.len(), sampled.constraints.len());
            for (row, (c, s)) in continuous.constraints.iter().zip(&sampled.constraints).enumerate() {
                assert!(c >= s, "{name} {family:?} row {row}: continuous {c} < sampled {s}");
            }
            let reference = brute_force(&problem, &gait);
            let found = worst_rows(&problem, &continuous.constraints, m);
            for (kind, expected) in reference {
                let got = found.iter().find(|w| w.0 == kind).unwrap().1;
                // Compare the peak quantities (1 + c) relative.
                let err = ((got + 1.0) - (expected + 1.0)).abs() / (expected + 1.0).abs();
                assert!(err < 1e-9, "{name} {family:?} {kind:?}: continuous {got} vs brute force {expected} ({err:e})");
            }
        }
    }
}

/// A copy of `problem` with the frequency as its last variable, within [0.5, 3] Hz.
fn with_frequency_variable(problem: &OptimizationProblem) -> OptimizationProblem {
    let mut p = problem.clone();
    p.layout.frequency_is_parameter = true;
    p.variable_names.push("frequency_hz".into());
    p.lower.push(0.5);
    p.upper.push(3.0);
    p.start.push(p.fixed_frequency_hz);
    p
}

/// The continuous Jacobian (smoothed friction) against central differences of the continuous
/// values; returns how many rows have their maximum between samples.
fn check_continuous_gradients(problem: &OptimizationProblem, x: &[f64], m: usize) -> usize {
    let request = EvaluationRequest { samples_per_period: Some(m), ..EvaluationRequest::derivatives() };
    let exact = problem.evaluate(x, &request);
    let values = EvaluationRequest { derivatives: false, ..request };
    common::check_jacobian(problem, x, &exact, &values, |_, _, _, _| {});
    // Rows whose worst instant is not a sample time.
    let period = 1.0 / problem.frequency_hz(x);
    let times = exact.peak_times_s.as_ref().unwrap();
    times
        .iter()
        .filter(|t| t.is_finite())
        .filter(|t| {
            let k = *t / period * m as f64;
            (k - k.round()).abs() > 1e-6
        })
        .count()
}

#[test]
fn continuous_gradients_match_central_differences() {
    let two = load("two_ray_torque_limited");
    let interior = check_continuous_gradients(&two, &[44.0, 35.0], 16);
    assert!(interior > 0, "some torque peaks lie between samples");
    let two_f = with_frequency_variable(&two);
    assert!(check_continuous_gradients(&two_f, &[44.0, 35.0, 1.7], 16) > 0);
    let mut eight = with_frequency_variable(&load("eight_ray_fourier"));
    eight.limits.speed_rad_s = Some(7.0);
    let x: Vec<f64> = eight
        .start
        .iter()
        .enumerate()
        .map(|(k, s)| if k + 1 == eight.start.len() { 2.2 } else { s + 0.3 * ((k * 7 % 11) as f64 - 5.0) })
        .collect();
    assert!(check_continuous_gradients(&eight, &x, 16) > 0);
    // The sine families' closed forms (angle, speed, separation) and a frequency variable.
    let gait = random_gait(GaitFamily::PerRaySine, 8, &mut Lcg(3));
    let mut per_ray = problem("eight_ray_fourier").evaluation_for(&gait).unwrap();
    per_ray.limits.speed_rad_s = Some(7.0);
    let sine = with_frequency_variable(&per_ray);
    let mut x = gait.parameters.clone();
    x.push(1.9);
    assert!(check_continuous_gradients(&sine, &x, 16) > 0);
}

/// Sampled rows are today's: at phase θ_j = 2πj/M the limited quantity g over its limit,
/// `±g/limit − 1`, in the order torque, speed, angle, separation (per series +, −), then the
/// mean-thrust floor and power cap.
#[test]
fn sampled_mode_reproduces_the_sample_rows() {
    for name in ["eight_ray_fourier", "two_ray_efficiency", "sixteen_ray_wave_shape"] {
        let mut problem = load(name).with_limit_mode(LimitMode::Sampled);
        problem.limits.speed_rad_s = Some(9.0);
        problem.limits.mean_power_max_w = Some(3.0);
        let x: Vec<f64> = problem.start.iter().enumerate().map(|(k, s)| s + 0.7 * (k % 3) as f64).collect();
        let m = problem.samples_per_period;
        let n = problem.ray_count();
        let evaluation = problem.evaluate(&x, &EvaluationRequest::values());
        assert!(evaluation.peak_times_s.is_none());
        let omega = std::f64::consts::TAU * problem.frequency_hz(&x);
        let mut shape = finopt_problems::gait::ShapeSample::new(n, x.len());
        let mut expected = Vec::new();
        let (mut thrust, mut positive_power) = (0.0, 0.0);
        let l = problem.limits.clone();
        for j in 0..m {
            problem.layout.shape(&x, finopt_problems::gait::sample_phase_rad(j, m), false, &mut shape);
            let q = shape.value.clone();
            let qd: Vec<f64> = shape.slope.iter().map(|s| omega * s).collect();
            let qdd: Vec<f64> = shape.curvature.iter().map(|c| omega * omega * c).collect();
            let mut out = FinOutput::new(n);
            let state =
                FinState { surge_velocity_m_s: 0.0, angles_rad: &q, rates_rad_s: &qd, accelerations_rad_s2: &qdd };
            problem.fin.inverse_dynamics(&state, &mut out);
            thrust += out.force_n[2];
            positive_power += (0..n).map(|i| (out.torque_nm[i] * qd[i]).max(0.0)).sum::<f64>();
            let mut pair = |v: f64, lim: f64| {
                expected.push(v / lim - 1.0);
                expected.push(-v / lim - 1.0);
            };
            if let Some(t) = &l.torque_nm {
                (0..n).for_each(|i| pair(out.torque_nm[i], t[i]));
            }
            (0..n).for_each(|i| pair(qd[i], l.speed_rad_s.unwrap()));
            if let Some(a) = l.angle_rad {
                (0..n).for_each(|i| pair(q[i], a));
            }
            if let Some(s) = l.separation_rad {
                (0..n - 1).for_each(|i| pair(q[i] - q[i + 1], s));
            }
        }
        let inv_m = 1.0 / m as f64;
        if let Some(floor) = l.mean_thrust_min_n {
            expected.push(1.0 - thrust * inv_m / floor);
        }
        expected.push((positive_power * inv_m) / 3.0 - 1.0);
        assert_eq!(evaluation.constraints.len(), expected.len(), "{name}");
        for (r, (a, b)) in evaluation.constraints.iter().zip(&expected).enumerate() {
            if r + 1 == expected.len() {
                assert!((a - b).abs() < 1e-12, "{name} power row {a} vs {b}");
            } else {
                assert_eq!(a.to_bits(), b.to_bits(), "{name} row {r}: {a} vs {b}");
            }
        }
    }
}

/// A NaN parameter makes the continuous rows NaN and the point infeasible everywhere it is
/// judged.
#[test]
fn nan_gaits_are_never_feasible() {
    for name in ["two_ray_torque_limited", "eight_ray_fourier"] {
        let problem = load(name);
        let mut x = problem.start.clone();
        x[1] = f64::NAN;
        let evaluation = problem.evaluate(&x, &EvaluationRequest::values());
        assert!(evaluation.constraints.iter().any(|c| c.is_nan()));
        assert!(!evaluation.violation().is_finite());
        assert!(!NlpProblem::values(&problem, &x).violation().is_finite());
        let derivatives = problem.evaluate(&x, &EvaluationRequest::derivatives());
        assert!(!derivatives.violation().is_finite());
        let check = problem.fine_check(&x);
        let feasible = check.violation <= 1e-6;
        assert!(!feasible, "{name}: fine check violation {}", check.violation);
    }
}

/// The independent optimum of two_ray_torque_limited with the limit at every instant:
/// A = 44.8801°, φ0 = 33.1345°, mean thrust 0.986959 N (64-sample mean), peak |τ| = 0.5 N m
/// (bisection on A, golden section on φ0, Brent search over t, outside finopt).
#[test]
fn two_ray_torque_limited_has_the_continuous_optimum() {
    let problem = load("two_ray_torque_limited").without_added_mass();
    let x = TWO_RAY_TORQUE_LIMITED_CONTINUOUS.variables();
    let evaluation = problem.evaluate(&x, &EvaluationRequest::values());
    let expected = TWO_RAY_TORQUE_LIMITED_CONTINUOUS.mean_thrust_n;
    assert!(((evaluation.mean_thrust_n - expected) / expected).abs() < 1e-5, "{}", evaluation.mean_thrust_n);
    let (_, worst) = evaluation.worst_constraint().unwrap();
    assert!(worst.abs() < 1e-4, "peak torque margin {worst}");
    let check = problem.fine_check(&x);
    assert_eq!(check.worst_constraint.as_deref(), Some("torque"));
    assert!((check.worst_value.unwrap().abs() - 0.5).abs() < 5e-5, "{check:?}");
    assert!(check.dense.violation.unwrap() <= check.continuous_violation.unwrap() + 1e-9, "{check:?}");
    assert_eq!(check.dense.samples_per_period, Some(64 * 64));
    assert!((check.fine_objective.unwrap() - check.objective).abs() < 1e-3);
    // The sampled optimum of before violates between samples by about 0.18 %.
    let sampled_optimum = problem.evaluate(&TWO_RAY_TORQUE_LIMITED_SAMPLED.variables(), &EvaluationRequest::values());
    let (_, worst) = sampled_optimum.worst_constraint().unwrap();
    assert!((worst - 0.0018).abs() < 3e-4, "sampled optimum margin {worst}");
}

/// A tiny amplitude makes Coulomb friction dominate: ray 1 barely moves (0.001°) while ray 2
/// (0.5°, 197° behind) drives its membrane torque, which still rises where ray 1 reverses. So
/// the supremum of ray 1's |τ| is the one-sided limit at the reversal, `|τ without Coulomb| +
/// k_c`, which no instant attains.
#[test]
fn coulomb_jump_peaks_at_the_rate_reversal() {
    let file = problem("two_ray_torque_limited");
    let f = 0.5;
    let layout = GaitLayout::new(GaitFamily::PerRaySine, 2);
    let gait = Gait::new(layout, vec![0.001, 0.5, 197.0], f).unwrap();
    let problem = file.evaluation_for(&gait).unwrap();
    let evaluation = problem.evaluate(&gait.parameters, &EvaluationRequest::values());
    let info = problem.constraint_info(problem.samples_per_period);
    let kc = problem.fin.rays()[0].coulomb_friction_nm;
    let (n, ray, period, limit) = (2, 0, 1.0 / f, 0.5);
    let (row, worst) = info
        .iter()
        .zip(&evaluation.constraints)
        .enumerate()
        .filter(|(_, (i, _))| i.ray == Some(ray))
        .map(|(r, (_, c))| (r, *c))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    // By hand: the reversals of q̇_1 (bisection on the gait), and τ_1 there with q̇_1 = 0.
    let motion = |t: f64| {
        let mut scratch = gait.scratch();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
        (q, qd, qdd)
    };
    let torque = |(q, qd, qdd): (Vec<f64>, Vec<f64>, Vec<f64>)| {
        let mut out = FinOutput::new(n);
        let state = FinState { surge_velocity_m_s: 0.0, angles_rad: &q, rates_rad_s: &qd, accelerations_rad_s2: &qdd };
        problem.fin.inverse_dynamics(&state, &mut out);
        out.torque_nm[ray]
    };
    let rate = |t: f64| motion(t).1[ray];
    let (mut hand, mut reversals) = (f64::NEG_INFINITY, Vec::new());
    let steps = 1000;
    for k in 0..steps {
        let (mut a, mut b) = (k as f64 * period / steps as f64, (k + 1) as f64 * period / steps as f64);
        if rate(a) * rate(b) > 0.0 {
            continue;
        }
        for _ in 0..100 {
            let mid = 0.5 * (a + b);
            if rate(mid) * rate(a) > 0.0 { a = mid } else { b = mid }
        }
        let (q, mut qd, qdd) = motion(0.5 * (a + b));
        qd[ray] = 0.0;
        hand = hand.max((torque((q, qd, qdd)).abs() + kc) / limit - 1.0);
        reversals.push(0.5 * (a + b));
    }
    assert!((worst - hand).abs() < 1e-12 * (1.0 + hand), "continuous {worst} vs one-sided limit {hand}");
    let peak_time = evaluation.peak_times_s.as_ref().unwrap()[row];
    assert!(
        reversals.iter().any(|t| (peak_time - t).abs() < 1e-9 * period),
        "peak at {peak_time} s, reversals at {reversals:?} s"
    );
    // No instant attains it, but instants next to the reversal come close.
    let dense = (0..20_000)
        .map(|j| {
            let t = (j as f64 + 0.5) * period / 20_000.0;
            torque(motion(t)).abs() / limit - 1.0
        })
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(dense < hand && dense > hand - 1e-8, "dense {dense} vs {hand}");
    // The smoothed evaluation (derivatives) has no jump: its peak is below the true one.
    let smoothed = problem
        .evaluate(&gait.parameters, &EvaluationRequest { friction: Friction::Smoothed, ..EvaluationRequest::values() });
    assert!(smoothed.constraints[row] < worst);
}

/// The peak curvature of the rows whose maximum lies between samples, against central second
/// differences of the continuous values: for a quantity linear in the variables (angle, speed,
/// separation of a Fourier gait), a row `max_θ g(θ, x)` changes along d by exactly
/// `J·d + ½ (u·d)²/κ` to second order, so its second difference is `(u·d)²/κ`.
#[test]
fn peak_curvature_is_the_second_derivative_of_linear_rows() {
    let mut eight = load("eight_ray_fourier");
    eight.limits.speed_rad_s = Some(7.0);
    let x: Vec<f64> = eight.start.iter().enumerate().map(|(k, s)| s + 0.3 * ((k * 7 % 11) as f64 - 5.0)).collect();
    let m = 16;
    let request = EvaluationRequest { samples_per_period: Some(m), ..EvaluationRequest::derivatives() };
    let at_x = eight.evaluate(&x, &request);
    let curvature = at_x.peak_curvature.as_ref().expect("continuous rows with derivatives give curvature");
    let info = eight.constraint_info(m);
    let values = EvaluationRequest { derivatives: false, ..request };
    let mut rng = Lcg(11);
    let mut checked = 0;
    for trial in 0..4 {
        let d: Vec<f64> = x.iter().map(|_| rng.uniform(-1.0, 1.0)).collect();
        let step = 1e-3;
        let moved = |sign: f64| -> Vec<f64> { x.iter().zip(&d).map(|(v, dv)| v + sign * step * dv).collect() };
        let ahead = eight.evaluate(&moved(1.0), &values).constraints;
        let behind = eight.evaluate(&moved(-1.0), &values).constraints;
        for (k, &row) in curvature.rows.iter().enumerate() {
            if info[row].kind == ConstraintKind::Torque {
                continue;
            }
            let (columns, direction) = curvature.directions.row(k);
            let ud: f64 = columns.iter().zip(direction).map(|(&j, u)| u * d[j]).sum();
            let expected = ud * ud / curvature.kappa[k];
            let second = (ahead[row] - 2.0 * at_x.constraints[row] + behind[row]) / (step * step);
            let scale = expected.abs().max(1e-4);
            assert!(
                (second - expected).abs() <= 1e-3 * scale,
                "trial {trial}, row {row} ({:?}): second difference {second:e}, (u·d)²/κ {expected:e}",
                info[row].kind
            );
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} rows checked");
}

#[test]
fn shared_sample_rows_are_listed_next_to_their_peaks() {
    // At eight_ray_fourier's start each torque and separation peak lies between two samples, and
    // the rows of the intervals on either side have their maximum at the sample they share with
    // the peak's interval.
    let eight = load("eight_ray_fourier");
    let x = eight.start.clone();
    let m = eight.samples_per_period;
    let at_x = eight.evaluate(&x, &EvaluationRequest::derivatives());
    let curvature = at_x.peak_curvature.as_ref().expect("curvature with derivatives");
    let times = at_x.peak_times_s.as_ref().expect("continuous rows have times");
    let info = eight.constraint_info(m);
    let per_sample = info.iter().filter(|i| i.sample == Some(0)).count();
    let interval_s = 1.0 / (m as f64 * eight.frequency_hz(&x));
    let period_s = m as f64 * interval_s;
    let same_instant = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(period_s);
        d.min(period_s - d) <= 1e-12
    };
    let shared = &curvature.shared_samples;
    assert!(shared.len() >= 8, "only {} shared-sample rows", shared.len());
    assert!(shared.windows(2).all(|w| w[0].0 < w[1].0), "ascending by row");
    for &(row, peak) in shared {
        let (a, b) = (&info[row], &info[peak]);
        assert_eq!((a.kind, a.ray, a.side), (b.kind, b.ray, b.side), "row {row} and peak {peak}: one quantity");
        assert!(curvature.rows.binary_search(&peak).is_ok(), "peak row {peak} is an interior peak");
        let (j, p) = (a.sample.unwrap(), b.sample.unwrap());
        // Adjacent intervals; the boundary between them is the shared sample.
        let boundary = if (j + 1) % m == p {
            p
        } else {
            assert_eq!((p + 1) % m, j, "row {row} (interval {j}) next to peak {peak} (interval {p})");
            j
        };
        assert!(same_instant(times[row], boundary as f64 * interval_s), "row {row}: its maximum is the shared sample");
        assert!(at_x.constraints[peak] >= at_x.constraints[row], "the peak is at least as high");
        let inside = (times[peak] - p as f64 * interval_s).rem_euclid(period_s);
        assert!(inside > 0.0 && inside < interval_s, "peak {peak} inside its interval {p}");
    }
    // Every such row is listed: for each interior peak, a neighbour interval's row of the same
    // quantity whose maximum is the shared boundary and not above the peak.
    let mut expected = Vec::new();
    for &peak in &curvature.rows {
        let p = info[peak].sample.unwrap();
        for (neighbour, boundary) in [((p + m - 1) % m, p), ((p + 1) % m, (p + 1) % m)] {
            let row = peak - p * per_sample + neighbour * per_sample;
            if same_instant(times[row], boundary as f64 * interval_s) && at_x.constraints[row] <= at_x.constraints[peak]
            {
                expected.push((row, peak));
            }
        }
    }
    expected.sort_unstable();
    assert_eq!(shared, &expected);
}
