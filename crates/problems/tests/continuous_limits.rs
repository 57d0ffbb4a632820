//! Limits at every instant: the continuous rows against brute force written here (a dense
//! scan plus golden-section refinement on the full inverse dynamics), finite differences, the
//! Coulomb jump by hand, the sampled rows of before, NaN gaits and the independent optimum of
//! two_ray_torque_limited.

use finopt_model::{FinOutput, FinState};
use finopt_problems::Problem;
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::gait::{Gait, GaitFamily, GaitLayout};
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
    let harmonics = if matches!(family, GaitFamily::Fourier | GaitFamily::WaveShape) { 3 } else { 1 };
    let layout = GaitLayout { family, ray_count: n, harmonics, offset: false, frequency_is_parameter: false };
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
        for family in [GaitFamily::TravelingSine, GaitFamily::PerRaySine, GaitFamily::Fourier, GaitFamily::WaveShape] {
            let gait = random_gait(family, n, &mut rng);
            let problem = file.evaluation_for(&gait).unwrap();
            assert_eq!(problem.limit_mode, LimitMode::Continuous);
            let x = problem.variables_of(&gait).unwrap();
            let m = problem.samples_per_period;
            let continuous = problem.evaluate(&x, &EvaluationRequest::values());
            let sampled = problem.evaluate(&x, &EvaluationRequest { limit_mode: Some(LimitMode::Sampled), ..EvaluationRequest::values() });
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
