//! Torque limits over an uncertainty box: the rows of every vertex against the same problem
//! played on each vertex's fin alone (built here from the file's coefficients), against a brute
//! force scan of the raw inverse dynamics at every vertex, finite differences of the Jacobian,
//! and the `[uncertainty]` section's bad input.

mod common;

use finopt_model::{Coefficient, FinOutput, FinParams, FinState};
use finopt_problems::Problem;
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::optimization::{EvaluationRequest, OptimizationProblem};

fn path(name: &str) -> String {
    format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn robust() -> Problem {
    Problem::from_path(path("two_ray_torque_robust")).unwrap()
}

/// The ±10 % corners of the shipped box, written out here (not read from the box).
fn corners() -> Vec<[f64; 4]> {
    let mut out = Vec::new();
    for v in 0..16 {
        let pick = |k: usize, lo: f64, hi: f64| if v >> k & 1 == 1 { hi } else { lo };
        out.push([pick(0, 2.52, 3.08), pick(1, 0.9, 1.1), pick(2, 0.018, 0.022), pick(3, 0.0009, 0.0011)]);
    }
    out
}

/// The problem with the fin at one corner and no box.
fn at_corner(problem: &OptimizationProblem, corner: [f64; 4]) -> OptimizationProblem {
    let set = |fin: &finopt_model::Fin| {
        fin.with_coefficients(&[
            (Coefficient::Drag, corner[0]),
            (Coefficient::AddedMass, corner[1]),
            (Coefficient::ViscousFriction, corner[2]),
            (Coefficient::CoulombFriction, corner[3]),
        ])
        .unwrap()
    };
    let mut out = problem.clone();
    out.fin = set(&problem.fin);
    out.smoothed_fin = set(&problem.smoothed_fin);
    out.limits.uncertainty = None;
    out
}

#[test]
fn the_shipped_box_reads_as_written() {
    let problem = robust();
    let b = problem.limits.uncertainty.as_ref().expect("[uncertainty]");
    assert_eq!(b.vertex_count(), 16);
    let o = problem.optimization.as_ref().unwrap();
    assert_eq!(o.limits.uncertainty.as_ref(), Some(b));
    let m = o.samples_per_period;
    // 16 torque blocks of 2 rays × 2 sides.
    assert_eq!(o.constraint_count(m), 16 * 4 * m);
}

#[test]
fn every_vertex_block_is_that_corners_problem() {
    let o = robust().optimization.unwrap();
    let m = o.samples_per_period;
    for (x, request) in
        [(vec![41.0, 37.0], EvaluationRequest::values()), (vec![35.0, 70.0], EvaluationRequest::derivatives())]
    {
        let boxed = o.evaluate(&x, &request);
        let info = o.constraint_info(m);
        for (v, corner) in corners().into_iter().enumerate() {
            let plain = at_corner(&o, corner).evaluate(&x, &request);
            let rows: Vec<usize> = (0..info.len()).filter(|&r| info[r].vertex == Some(v)).collect();
            assert_eq!(rows.len(), plain.constraints.len(), "vertex {v}");
            for (k, &r) in rows.iter().enumerate() {
                let (a, b) = (boxed.constraints[r], plain.constraints[k]);
                assert!((a - b).abs() < 1e-11, "vertex {v} row {k}: {a} vs {b}");
                if let (Some(ja), Some(jb)) = (&boxed.jacobian, &plain.jacobian) {
                    let (ga, gb) = (ja.row(r).1, jb.row(k).1);
                    for (p, q) in ga.iter().zip(gb) {
                        assert!((p - q).abs() < 1e-9 * (1.0 + q.abs()), "vertex {v} row {k}: {ga:?} vs {gb:?}");
                    }
                }
            }
        }
        // The objective is the nominal fin's: the problem without the box has it too.
        let mut nominal = o.clone();
        nominal.limits.uncertainty = None;
        assert_eq!(boxed.objective, nominal.evaluate(&x, &request).objective);
    }
}

/// The largest |τ_i|/τ_max − 1 over the period and every corner, by a dense scan of the raw
/// inverse dynamics (20,000 samples per period) refined by golden section at every local
/// maximum.
fn brute_force_worst_torque(problem: &OptimizationProblem, x: &[f64]) -> f64 {
    let gait = problem.gait(x);
    let n = gait.ray_count();
    let limit = problem.limits.torque_nm.as_ref().unwrap()[0];
    let period = 1.0 / gait.frequency_hz;
    let mut worst = f64::NEG_INFINITY;
    for corner in corners() {
        let mut params = FinParams::paper(n);
        params.fluid.drag_coefficient = corner[0];
        params.fluid.added_mass_coefficient = corner[1];
        for ray in &mut params.rays {
            ray.viscous_friction_nm_s_rad = corner[2];
            ray.coulomb_friction_nm = corner[3];
        }
        let fin = finopt_model::Fin::new(params).unwrap();
        let mut scratch = gait.scratch();
        let mut torque = |t: f64, ray: usize| {
            let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
            let mut out = FinOutput::new(n);
            fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
            out.torque_nm[ray].abs()
        };
        let samples = 20_000;
        let dt = period / samples as f64;
        for ray in 0..n {
            let grid: Vec<f64> = (0..samples).map(|j| torque(j as f64 * dt, ray)).collect();
            for j in 0..samples {
                let (prev, here, next) = (grid[(j + samples - 1) % samples], grid[j], grid[(j + 1) % samples]);
                worst = worst.max(here / limit - 1.0);
                if here >= prev && here >= next {
                    let (mut a, mut b) = ((j as f64 - 1.0) * dt, (j as f64 + 1.0) * dt);
                    let g = 0.5 * (5f64.sqrt() - 1.0);
                    while b - a > 1e-13 * period {
                        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
                        if torque(x1, ray) > torque(x2, ray) { b = x2 } else { a = x1 }
                    }
                    worst = worst.max(torque(0.5 * (a + b), ray) / limit - 1.0);
                }
            }
        }
    }
    worst
}

#[test]
fn the_boxed_rows_hold_the_worst_corner_at_every_instant() {
    let o = robust().optimization.unwrap();
    for x in [[40.5878, 37.3417], [43.1746, 35.2117]] {
        let evaluation = o.evaluate(&x, &EvaluationRequest::values());
        let (row, worst) = evaluation.worst_constraint().unwrap();
        assert_eq!(o.constraint_info(o.samples_per_period)[row].kind, ConstraintKind::Torque);
        let expected = brute_force_worst_torque(&o, &x);
        assert!(((worst + 1.0) - (expected + 1.0)).abs() < 1e-9, "{x:?}: rows {worst} vs brute force {expected}");
    }
}

#[test]
fn the_boxed_jacobian_matches_central_differences() {
    let o = robust().optimization.unwrap();
    let x = [42.0, 36.0];
    let request = EvaluationRequest { samples_per_period: Some(16), ..EvaluationRequest::derivatives() };
    let exact = o.evaluate(&x, &request);
    common::check_jacobian(&o, &x, &exact, &EvaluationRequest { derivatives: false, ..request }, |_, _, _, _| {});
}

#[test]
fn bad_boxes_are_refused_naming_the_key() {
    let text = std::fs::read_to_string(path("two_ray_torque_robust")).unwrap();
    let err = |from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        Problem::from_toml_str(&text.replace(from, to), "robust.toml", "robust").unwrap_err().to_string()
    };
    let e = err("drag_coefficient = [2.52, 3.08]", "drag_coefficient = [2.9, 3.08]");
    assert_eq!(
        e,
        "robust.toml: uncertainty.drag_coefficient: [2.9, 3.08] must contain the model's value 2.8 \
         (fluid.drag_coefficient)"
    );
    let e = err("drag_coefficient = [2.52, 3.08]", "drag_coefficient = [3.08, 2.52]");
    assert!(e.contains("uncertainty.drag_coefficient: low must not exceed high"), "{e}");
    let e = err("drag_coefficient = [2.52, 3.08]", "drag_coefficient = [nan, 3.08]");
    assert!(e.contains("uncertainty.drag_coefficient") && e.contains("finite"), "{e}");
    let e = err("drag_coefficient = [2.52, 3.08]", "drag_coefficient = [2.52, 1e9]");
    assert!(e.contains("uncertainty.drag_coefficient: 1000000000 is outside the plausible range"), "{e}");
    let e = err("coulomb_friction_nm = [0.0009, 0.0011]", "coulomb_friction_nm = [-0.001, 0.0011]");
    assert!(e.contains("uncertainty.coulomb_friction_nm") && e.contains("≥ 0"), "{e}");
    let e = err("added_mass_coefficient = [0.9, 1.1]", "added_mass_coefficient = [0.9, 3.5]");
    assert!(e.contains("uncertainty.added_mass_coefficient"), "{e}");
    let e = err("added_mass_coefficient = [0.9, 1.1]", "added_mass = [0.9, 1.1]");
    assert!(e.contains("added_mass"), "{e}");
    let e = err("drag_coefficient = [2.52, 3.08]", "drag_coefficient = [2.52]");
    assert!(e.contains("drag_coefficient"), "{e}");
    // Without a torque limit the box has no effect: said as a warning.
    let text = text.replace("[limits]\ntorque_nm = 0.5", "[limits]\nangle_deg = 60.0");
    let problem = Problem::from_toml_str(&text, "robust.toml", "robust").unwrap();
    assert_eq!(problem.warnings.len(), 1);
    assert!(problem.warnings[0].contains("no limits.torque_nm: the box has no effect"), "{:?}", problem.warnings);
    let o = problem.optimization.unwrap();
    assert_eq!(o.constraint_count(64), 2 * 2 * 64);
}
