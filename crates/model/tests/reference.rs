//! Independent correctness tests of the two-ray unit and the N-ray fin.
//!
//! The reference (`common/mod.rs`) integrates the raw drag integrand built from the surface
//! point r(h, w̄) by adaptive Gauss–Kronrod quadrature; it knows nothing of P, its roots, the
//! closed-form h-integrals or their series. Errors are measured relative to the largest magnitude
//! of each output over one period of a traveling-wave gait and over the sampled states.

#![allow(clippy::needless_range_loop)] // index loops read like the formulas they implement

mod common;

use std::f64::consts::TAU;

use common::{
    OUTPUT_NAMES, OUTPUTS, Surface, Tolerance, flatten, gait_state, integrate, integrate_scalar,
    literal_membrane_torque, max_abs, reference_hydrodynamics, reference_hydrodynamics_with, reference_membrane_torque,
    reference_outputs, strip_energy_excess, strip_torque,
};
use finopt_model::{
    CarriageParams, Fin, FinHessian, FinJacobian, FinOutput, FinParams, FinState, FluidParams, MembraneParams,
    OutputWeights, QuadratureSettings, RayParams, SurfaceElement, TravelingWave, TwoRayUnit, UnitState,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Accuracy required of every output of `TwoRayUnit::forces`, relative to its scale.
const ACCURACY: f64 = 1e-9;

/// A unit's membrane and the gait that sets its scales and state ranges.
#[derive(Clone, Debug)]
struct Config {
    name: &'static str,
    membrane: MembraneParams,
    gait: TravelingWave,
}

fn membrane(spacing: f64, h_min: f64, h_max: f64, tension_ratio: f64, poisson_ratio: f64) -> MembraneParams {
    MembraneParams {
        spacing_m: spacing,
        h_min_m: h_min,
        h_max_m: h_max,
        stiffness_n_m: 360.0,
        poisson_ratio,
        tension_ratio,
    }
}

/// Units and gaits of the accuracy test, within the paper's range (A ≤ 45°, so |q1 − q2| ≤ 90°):
/// D = 0.04, 0.08, 0.14; h_min = 0 and > 0; α from 1 to 2; ν from 0 to 0.5. Larger separations
/// need more points per piece (the default chooses them by separation): see
/// `large_separations_are_accurate_with_more_points`.
fn configs() -> Vec<Config> {
    vec![
        Config { name: "paper", membrane: MembraneParams::paper(), gait: TravelingWave::from_degrees(30.0, 1.0, 60.0) },
        Config {
            name: "D=0.04 wide gait",
            membrane: membrane(0.04, 0.0, 0.12, 1.2, 0.3),
            gait: TravelingWave::from_degrees(45.0, 1.6, 90.0),
        },
        Config {
            name: "D=0.14 prototype span",
            membrane: membrane(0.14, 0.034, 0.174, 1.0, 0.0),
            gait: TravelingWave::from_degrees(30.0, 1.6, 45.0),
        },
        Config {
            name: "D=0.08 prototype span alpha=1.5",
            membrane: membrane(0.08, 0.034, 0.174, 1.5, 0.25),
            gait: TravelingWave::from_degrees(40.0, 0.8, 120.0),
        },
        Config {
            name: "D=0.04 short span alpha=2",
            membrane: membrane(0.04, 0.02, 0.10, 2.0, 0.45),
            gait: TravelingWave::from_degrees(20.0, 1.2, 30.0),
        },
        Config {
            name: "D=0.14 A=45 standing wave",
            membrane: membrane(0.14, 0.0, 0.12, 1.1, 0.1),
            gait: TravelingWave::from_degrees(45.0, 1.0, 180.0),
        },
        Config {
            name: "D=0.04 A=45 phi0=180",
            membrane: membrane(0.04, 0.034, 0.174, 1.0, 0.5),
            gait: TravelingWave::from_degrees(45.0, 1.6, 180.0),
        },
    ]
}

/// The paper's fluid (drag only, C_a = 0) with the given surface element: the drag's accuracy
/// suite (the added mass has its own, `tests/added_mass.rs`).
fn fluid(element: SurfaceElement) -> FluidParams {
    FluidParams { surface_element: element, ..FluidParams::paper() }
}

/// [`fluid`] with the added mass of strip theory (C_a = 1): the derivative tests cover drag,
/// membrane and added mass together.
fn added_mass_fluid(element: SurfaceElement) -> FluidParams {
    FluidParams { added_mass_coefficient: 1.0, ..fluid(element) }
}

/// One sampled state with its reference outputs.
struct Case {
    label: String,
    state: UnitState,
    reference: [f64; OUTPUTS],
    /// The hydrodynamic reference again, from 7 initial panels in w̄ instead of 4.
    reference_check: [f64; 6],
}

/// All cases of one configuration and surface element, with the per-output scales.
struct Suite {
    config: Config,
    fluid: FluidParams,
    cases: Vec<Case>,
    scale: [f64; OUTPUTS],
}

fn state(qd0: f64, angles: [f64; 2], rates: [f64; 2]) -> UnitState {
    UnitState { surge_velocity_m_s: qd0, angles_rad: angles, rates_rad_s: rates, ..UnitState::default() }
}

/// A unit state from `[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2]` (the unit's derivative columns).
fn state_from_columns(x: [f64; 7]) -> UnitState {
    UnitState {
        surge_velocity_m_s: x[2],
        angles_rad: [x[0], x[1]],
        rates_rad_s: [x[3], x[4]],
        accelerations_rad_s2: [x[5], x[6]],
        surge_acceleration_m_s2: 0.0,
    }
}

/// Generic random states within the gait's ranges, plus special states: q1 = q2, |q1 − q2| down
/// to 1e-12, q̇1 = −q̇2, a ray at rest, roots of P at w̄ = 0 and 1, a double root inside, and
/// rays at rest while surging.
fn sample_states(config: &Config, rng: &mut ChaCha8Rng) -> Vec<(String, UnitState)> {
    let gait = &config.gait;
    let amplitude = gait.amplitude_rad;
    let rate_max = TAU * gait.frequency_hz * amplitude;
    let spacing = config.membrane.spacing_m;
    let mut out = Vec::new();
    let angle = |rng: &mut ChaCha8Rng| rng.random_range(-amplitude..amplitude);
    let rate = |rng: &mut ChaCha8Rng| rng.random_range(-rate_max..rate_max);
    let surge = |rng: &mut ChaCha8Rng| rng.random_range(-0.4..0.4);
    for k in 0..8 {
        let t = (k as f64 + 0.37) / (8.0 * gait.frequency_hz);
        out.push((format!("gait t={t:.4}"), gait_state(gait, 0, t)));
    }
    for k in 0..14 {
        let qd0 = if k < 10 { surge(rng) } else { 0.0 };
        let s = state(qd0, [angle(rng), angle(rng)], [rate(rng), rate(rng)]);
        out.push((format!("random #{k}"), s));
    }
    for qd0 in [0.0, surge(rng)] {
        let q = angle(rng);
        out.push((format!("q1 = q2, qd0={qd0:.3}"), state(qd0, [q, q], [rate(rng), rate(rng)])));
    }
    for separation in [1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3] {
        let q2 = angle(rng);
        let s = state(surge(rng), [q2 + separation, q2], [rate(rng), rate(rng)]);
        out.push((format!("q12 = {separation:e}"), s));
    }
    for qd0 in [0.0, surge(rng)] {
        let r = rate(rng);
        out.push((format!("qd1 = -qd2, qd0={qd0:.3}"), state(qd0, [angle(rng), angle(rng)], [r, -r])));
    }
    out.push(("qd1 = 0".into(), state(0.0, [angle(rng), angle(rng)], [0.0, rate(rng)])));
    out.push(("qd2 = 0".into(), state(0.0, [angle(rng), angle(rng)], [rate(rng), 0.0])));
    // P(0) = q̇1 − S q̇0/D and P(1) = q̇2 − S q̇0/D: roots exactly at w̄ = 0 and at w̄ = 1.
    {
        let (q1, q2, qd0) = (angle(rng), angle(rng), surge(rng));
        let root_rate = (q1 - q2).sin() * qd0 / spacing;
        out.push(("root at w=0".into(), state(qd0, [q1, q2], [root_rate, rate(rng)])));
        out.push(("root at w=1".into(), state(qd0, [q1, q2], [rate(rng), root_rate])));
    }
    // A double root of P inside (0, 1): P = k (w̄ − r)².
    {
        let separation = 0.6 * amplitude;
        let q2 = 0.5 * angle(rng);
        let q1 = q2 + separation;
        let (sin, cos) = separation.sin_cos();
        let sum = 0.5 * rate_max;
        let k = sum * (1.0 - cos);
        let r = 0.37;
        let qd1 = 0.5 * (cos * sum + 2.0 * k * r);
        let qd0 = spacing * (qd1 - k * r * r) / sin;
        out.push(("double root".into(), state(qd0, [q1, q2], [qd1, sum - qd1])));
    }
    out.push(("rays at rest, surging".into(), state(surge(rng), [angle(rng), angle(rng)], [0.0, 0.0])));
    out.push(("at rest".into(), state(0.0, [angle(rng), angle(rng)], [0.0, 0.0])));
    out
}

/// Per-output scale: largest magnitude over one period of the gait (fast path, 256 samples).
fn gait_scale(unit: &TwoRayUnit, gait: &TravelingWave) -> [f64; OUTPUTS] {
    let mut scale = [0.0; OUTPUTS];
    let samples = 256;
    for k in 0..samples {
        let t = k as f64 / (samples as f64 * gait.frequency_hz);
        max_abs(&mut scale, &flatten(&unit.forces(&gait_state(gait, 0, t))));
    }
    scale
}

fn build_suite(config: &Config, element: SurfaceElement, seed: u64) -> Suite {
    let fluid = fluid(element);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cases: Vec<Case> = sample_states(config, &mut rng)
        .into_iter()
        .map(|(label, state)| {
            let reference = reference_outputs(&config.membrane, &fluid, &state);
            let reference_check = reference_hydrodynamics_with(
                &config.membrane,
                &fluid,
                &state,
                common::OUTER_TOLERANCE,
                common::INNER_TOLERANCE,
                7,
            );
            Case { label, state, reference, reference_check }
        })
        .collect();
    let unit = TwoRayUnit::new(config.membrane, fluid).expect("valid unit");
    let mut scale = gait_scale(&unit, &config.gait);
    for case in &cases {
        max_abs(&mut scale, &case.reference);
    }
    for (s, name) in scale.iter().zip(OUTPUT_NAMES) {
        assert!(*s > 0.0 && s.is_finite(), "{}: scale of {name} is {s}", config.name);
    }
    Suite { config: config.clone(), fluid, cases, scale }
}

fn build_suites() -> Vec<Suite> {
    let mut suites = Vec::new();
    for (k, config) in configs().iter().enumerate() {
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            suites.push(build_suite(config, element, 1000 + k as u64));
        }
    }
    suites
}

/// Worst scaled error of one unit over a suite: (error, output index, case label).
fn worst_error(suite: &Suite, unit: &TwoRayUnit) -> (f64, usize, String) {
    let mut worst = (0.0, 0, String::new());
    for case in &suite.cases {
        let fast = flatten(&unit.forces(&case.state));
        for c in 0..OUTPUTS {
            let error = (fast[c] - case.reference[c]).abs() / suite.scale[c];
            assert!(fast[c].is_finite(), "{} / {}: {} is {}", suite.config.name, case.label, OUTPUT_NAMES[c], fast[c]);
            if error > worst.0 || error.is_nan() {
                worst = (error, c, case.label.clone());
            }
        }
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// The reference itself.

#[test]
fn kronrod_rule_is_exact_to_degree_22_and_adaptivity_handles_kinks() {
    for degree in 0..=22 {
        let value = integrate(|x| [x.powi(degree)], 0.0, 1.0, &Tolerance::relative(f64::INFINITY), 1, 1)[0];
        assert!((value - 1.0 / (degree as f64 + 1.0)).abs() < 1e-15, "degree {degree}: {value}");
    }
    // A C¹ kink like the one of v|v| at a root of P, at an awkward place.
    let r = 0.3271;
    let value = integrate_scalar(|x| (x - r) * (x - r).abs() * x.exp(), 0.0, 1.0, 1e-13);
    // ∫ (x−r)|x−r| e^x = [±((x−r)² − 2(x−r) + 2) e^x], split at r.
    let antiderivative = |x: f64| ((x - r).powi(2) - 2.0 * (x - r) + 2.0) * x.exp();
    let exact = (antiderivative(1.0) - antiderivative(r)) - (antiderivative(r) - antiderivative(0.0));
    assert!((value - exact).abs() < 1e-14, "{value} vs {exact}");
}

#[test]
fn reference_derivatives_of_r_match_finite_differences() {
    let surface = Surface { q0: 0.013, angles: [0.41, -0.27], spacing: 0.08 };
    let step = 1e-6;
    for &(h, w) in &[(0.03, 0.2), (0.11, 0.77), (0.06, 0.5)] {
        let central = |f: &dyn Fn(f64) -> [f64; 3]| -> [f64; 3] {
            let (plus, minus) = (f(step), f(-step));
            [0, 1, 2].map(|k| (plus[k] - minus[k]) / (2.0 * step))
        };
        let moved = |dq: [f64; 3]| Surface {
            q0: surface.q0 + dq[0],
            angles: [surface.angles[0] + dq[1], surface.angles[1] + dq[2]],
            spacing: surface.spacing,
        };
        let expected = [
            (surface.r_h(h, w), central(&|e| surface.point(h + e, w))),
            (surface.r_w(h, w), central(&|e| surface.point(h, w + e))),
            (surface.r_q(h, w)[0], central(&|e| moved([e, 0.0, 0.0]).point(h, w))),
            (surface.r_q(h, w)[1], central(&|e| moved([0.0, e, 0.0]).point(h, w))),
            (surface.r_q(h, w)[2], central(&|e| moved([0.0, 0.0, e]).point(h, w))),
        ];
        for (analytic, numeric) in expected {
            for k in 0..3 {
                assert!((analytic[k] - numeric[k]).abs() < 1e-8, "{analytic:?} vs {numeric:?}");
            }
        }
        let strip = surface.strip_length(h);
        let paper = (2.0 * h * h * (1.0 - (surface.angles[0] - surface.angles[1]).cos()) + 0.0064_f64).sqrt();
        assert!((strip - paper).abs() < 1e-15);
    }
}

/// A flat membrane (q1 = q2) turning rigidly, q̇1 = q̇2 = ω, q̇0 = 0: v_n = hω everywhere, so
/// F = −½ρC_n ω² D e_n (h_max³ − h_min³)/3 and τΦ1 = τΦ2 = ¼ρC_n ω² D (h_max⁴ − h_min⁴)/4.
#[test]
fn flat_membrane_turning_rigidly_matches_the_closed_form() {
    let m = membrane(0.08, 0.034, 0.174, 1.3, 0.2);
    for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
        let fluid = fluid(element);
        let (q, omega) = (0.37, -2.1);
        let s = state(0.0, [q, q], [omega, omega]);
        let k = 0.5 * fluid.density_kg_m3 * fluid.drag_coefficient * omega * omega.abs() * m.spacing_m;
        let cubes = (m.h_max_m.powi(3) - m.h_min_m.powi(3)) / 3.0;
        let quartics = (m.h_max_m.powi(4) - m.h_min_m.powi(4)) / 4.0;
        let expected = [k * q.sin() * cubes, -k * q.cos() * cubes, 0.0, 0.0, 0.5 * k * quartics, 0.5 * k * quartics];
        let reference = reference_hydrodynamics(&m, &fluid, &s);
        let fast = flatten(&TwoRayUnit::new(m, fluid).unwrap().forces(&s));
        let scale = expected.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        for c in 0..6 {
            assert!((reference[c] - expected[c]).abs() < 1e-13 * scale, "{element:?} reference {c}: {reference:?}");
            assert!((fast[c] - expected[c]).abs() < 1e-13 * scale, "{element:?} fast {c}: {fast:?} vs {expected:?}");
        }
        assert_eq!(fast[6], 0.0);
        assert_eq!(fast[7], 0.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Requirement 2: accuracy of the fast path against the reference.

#[test]
fn unit_forces_match_the_reference_on_random_and_special_states() {
    let mut failures = Vec::new();
    let mut worst_self: f64 = 0.0;
    for suite in build_suites() {
        for case in &suite.cases {
            for c in 0..6 {
                let spread = (case.reference[c] - case.reference_check[c]).abs() / suite.scale[c];
                worst_self = worst_self.max(spread);
                assert!(
                    spread <= 1e-12,
                    "{}: reference not reproducible for {} at {}: {} vs {} ({spread:e}, scale {})",
                    suite.config.name,
                    OUTPUT_NAMES[c],
                    case.label,
                    case.reference[c],
                    case.reference_check[c],
                    suite.scale[c]
                );
            }
        }
        let unit = TwoRayUnit::new(suite.config.membrane, suite.fluid).unwrap();
        let (error, output, label) = worst_error(&suite, &unit);
        println!(
            "{:<34} {:?}: worst error {error:.2e} ({} at {label}); {} states",
            suite.config.name,
            suite.fluid.surface_element,
            OUTPUT_NAMES[output],
            suite.cases.len()
        );
        if error > ACCURACY || error.is_nan() {
            failures.push(format!(
                "{} {:?}: {} at {label}: {error:e}",
                suite.config.name, suite.fluid.surface_element, OUTPUT_NAMES[output]
            ));
        }
    }
    println!("reference reproducibility (4 vs 7 initial panels): worst {worst_self:.2e}");
    assert!(failures.is_empty(), "outputs off the reference by more than {ACCURACY:e}:\n{}", failures.join("\n"));
}

/// The gait scale is taken from the fast path (256 samples per period). Check it with the
/// reference, so that a wrong fast path cannot hide behind a wrong scale: at the sample where the
/// fast path finds each maximum the reference has the same magnitude, and on every 8th sample the
/// reference stays below the scale.
#[test]
fn gait_scales_agree_with_the_reference() {
    for config in configs() {
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let fluid = fluid(element);
            let unit = TwoRayUnit::new(config.membrane, fluid).unwrap();
            let scale = gait_scale(&unit, &config.gait);
            let samples = 256;
            let time = |k: usize| k as f64 / (samples as f64 * config.gait.frequency_hz);
            let mut argmax = [0usize; OUTPUTS];
            let mut best = [0.0_f64; OUTPUTS];
            for k in 0..samples {
                let fast = flatten(&unit.forces(&gait_state(&config.gait, 0, time(k))));
                for c in 0..OUTPUTS {
                    if fast[c].abs() > best[c] {
                        (best[c], argmax[c]) = (fast[c].abs(), k);
                    }
                }
            }
            // Outputs that vanish by symmetry (Fy of a standing wave) have a scale of rounding noise.
            let groups: [&[usize]; 3] = [&[0, 1, 2, 3], &[4, 5], &[6, 7]];
            let vanishing = |c: usize| {
                let group = groups.iter().find(|g| g.contains(&c)).expect("every output in a group");
                scale[c] < 1e-10 * group.iter().map(|&g| scale[g]).fold(0.0, f64::max)
            };
            for c in (0..OUTPUTS).filter(|&c| !vanishing(c)) {
                let reference =
                    reference_outputs(&config.membrane, &fluid, &gait_state(&config.gait, 0, time(argmax[c])));
                let error = (reference[c].abs() - scale[c]).abs() / scale[c];
                assert!(
                    error <= ACCURACY,
                    "{} {element:?}: scale of {} off by {error:e}",
                    config.name,
                    OUTPUT_NAMES[c]
                );
            }
            for k in (0..samples).step_by(8) {
                let reference = reference_outputs(&config.membrane, &fluid, &gait_state(&config.gait, 0, time(k)));
                for c in (0..OUTPUTS).filter(|&c| !vanishing(c)) {
                    assert!(reference[c].abs() <= scale[c] * (1.0 + ACCURACY), "{}: {}", config.name, OUTPUT_NAMES[c]);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Requirement 3: continuity.

fn unit_and_scale(config: &Config, element: SurfaceElement) -> (TwoRayUnit, FluidParams, [f64; OUTPUTS]) {
    let fluid = fluid(element);
    let unit = TwoRayUnit::new(config.membrane, fluid).unwrap();
    let scale = gait_scale(&unit, &config.gait);
    (unit, fluid, scale)
}

fn assert_close(fast: &[f64; OUTPUTS], reference: &[f64; OUTPUTS], scale: &[f64; OUTPUTS], tol: f64, what: &str) {
    for c in 0..OUTPUTS {
        assert!(fast[c].is_finite(), "{what}: {} is {}", OUTPUT_NAMES[c], fast[c]);
        let error = (fast[c] - reference[c]).abs() / scale[c];
        assert!(error <= tol, "{what}: {} = {} vs {} (error {error:e})", OUTPUT_NAMES[c], fast[c], reference[c]);
    }
}

/// Outputs at q1 = q2 + δ, δ → 0: finite, on the reference, and smooth to second order,
/// `|f(δ) − f(0) − δ f' − δ² f''/2| ≤ 1e-12` of the scale for |δ| ≤ 1e-6 (f', f'' with respect to
/// q1 by central differences of the reference).
#[test]
fn outputs_are_continuous_as_the_separation_vanishes() {
    let configs = configs();
    let mut worst_jump: f64 = 0.0;
    for config in [&configs[0], &configs[4]] {
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let (unit, fluid, scale) = unit_and_scale(config, element);
            for (qd0, rates) in [(0.0, [1.3, -0.7]), (0.2, [0.9, 0.9]), (-0.3, [-1.1, 0.4])] {
                let q2 = 0.2;
                let at = |delta: f64| state(qd0, [q2 + delta, q2], rates);
                let reference_at = |delta: f64| reference_outputs(&config.membrane, &fluid, &at(delta));
                let step = 1e-4;
                let (plus, minus) = (reference_at(step), reference_at(-step));
                let slope: [f64; OUTPUTS] = std::array::from_fn(|c| (plus[c] - minus[c]) / (2.0 * step));
                let reference_zero = reference_at(0.0);
                let wide = 1e-3;
                let (plus, minus) = (reference_at(wide), reference_at(-wide));
                let curvature: [f64; OUTPUTS] =
                    std::array::from_fn(|c| (plus[c] - 2.0 * reference_zero[c] + minus[c]) / (wide * wide));
                let base = flatten(&unit.forces(&at(0.0)));
                assert_close(&base, &reference_zero, &scale, ACCURACY, "q12 = 0");
                for delta in [1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3] {
                    let fast = flatten(&unit.forces(&at(delta)));
                    let what = format!("{} {element:?} q12 = {delta:e}, qd0 = {qd0}", config.name);
                    assert_close(&fast, &reference_at(delta), &scale, ACCURACY, &what);
                    if delta.abs() <= 1e-6 {
                        for c in 0..OUTPUTS {
                            let taylor = delta * slope[c] + 0.5 * delta * delta * curvature[c];
                            let jump = (fast[c] - base[c] - taylor).abs() / scale[c];
                            worst_jump = worst_jump.max(jump);
                            assert!(jump <= 1e-12, "{what}: {} jumps by {jump:e}", OUTPUT_NAMES[c]);
                        }
                    }
                }
            }
        }
    }
    println!("vanishing separation: worst departure from the Taylor expansion {worst_jump:.2e} of the scale");
}

/// Sweeps q12 across the separations where the fast path switches between the series and the
/// closed forms (x = S²h²/a = 0.01 for the h-integrals; κ² = x²p²/D² = 0.25 for the membrane),
/// for x = h_max and x = h_min: outputs stay on the reference and their third differences stay
/// at rounding level (a mismatch between series and closed form would show up as a jump).
#[test]
fn outputs_are_continuous_across_the_series_thresholds() {
    let configs = configs();
    let mut worst_third: f64 = 0.0;
    for config in [&configs[0], &configs[3]] {
        let m = &config.membrane;
        let d = m.spacing_m;
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let (unit, fluid, scale) = unit_and_scale(config, element);
            let mut thresholds = Vec::new();
            for x in [m.h_min_m, m.h_max_m] {
                if x == 0.0 {
                    continue;
                }
                // h-integrals: x = S²h²/a with a ∈ [D²(1+C)/2, D²]; switching at S = 0.1 D/h (w̄ = 0, 1).
                thresholds.push((0.1 * d / x).asin());
                // Membrane strip function: κ² = 4 sin²(q12/2) x²/D² = 0.25 (0.01 in earlier versions).
                for kappa_sq in [0.01_f64, 0.25] {
                    thresholds.push(2.0 * (0.5 * kappa_sq.sqrt() * d / x).asin());
                }
            }
            for &threshold in &thresholds {
                let grid_step = 1e-6;
                let points = 41;
                let sweep = |sign: f64| -> Vec<[f64; OUTPUTS]> {
                    (0..points)
                        .map(|k| {
                            let separation = sign * (threshold + (k as f64 - 20.0) * grid_step);
                            let q2 = -0.1;
                            flatten(&unit.forces(&state(0.05, [q2 + separation, q2], [0.8, -1.9])))
                        })
                        .collect()
                };
                for sign in [1.0, -1.0] {
                    let values = sweep(sign);
                    for k in 1..points - 2 {
                        for c in 0..OUTPUTS {
                            let v = |i: usize| values[i][c];
                            let third = (v(k + 2) - 3.0 * v(k + 1) + 3.0 * v(k) - v(k - 1)).abs() / scale[c];
                            worst_third = worst_third.max(third);
                            assert!(
                                third <= 1e-13,
                                "{} {element:?}: {} third difference {third:e} at q12 = {}",
                                config.name,
                                OUTPUT_NAMES[c],
                                sign * (threshold + (k as f64 - 20.0) * grid_step)
                            );
                        }
                    }
                    for k in [0, 20, 40] {
                        let separation = sign * (threshold + (k as f64 - 20.0) * grid_step);
                        let q2 = -0.1;
                        let s = state(0.05, [q2 + separation, q2], [0.8, -1.9]);
                        let reference = reference_outputs(m, &fluid, &s);
                        assert_close(&values[k], &reference, &scale, ACCURACY, &format!("q12 = {separation}"));
                    }
                }
            }
        }
    }
    println!("series thresholds: worst third difference {worst_third:.2e} of the scale");
}

/// Moves a root of P through w̄ = 0 (P(0) = q̇1 − S q̇0/D) and w̄ = 1 (P(1) = q̇2 − S q̇0/D), and a
/// double root through appearance: outputs stay on the reference and are first-order continuous.
#[test]
fn outputs_are_continuous_as_a_root_of_p_crosses_the_ends() {
    let configs = configs();
    for config in [&configs[0], &configs[1]] {
        let d = config.membrane.spacing_m;
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let (unit, fluid, scale) = unit_and_scale(config, element);
            for (end, (q1, q2, qd0, other)) in [(0, (0.35_f64, -0.1, 0.25, -1.2)), (1, (-0.2, 0.3, -0.3, 1.7))] {
                let root_rate = (q1 - q2).sin() * qd0 / d;
                let at = |eps: f64| {
                    let rates = if end == 0 { [root_rate + eps, other] } else { [other, root_rate + eps] };
                    state(qd0, [q1, q2], rates)
                };
                let reference_at = |eps: f64| reference_outputs(&config.membrane, &fluid, &at(eps));
                let step = 1e-4;
                let (plus, minus) = (reference_at(step), reference_at(-step));
                let slope: [f64; OUTPUTS] = std::array::from_fn(|c| (plus[c] - minus[c]) / (2.0 * step));
                let base = flatten(&unit.forces(&at(0.0)));
                assert_close(&base, &reference_at(0.0), &scale, ACCURACY, "root at the end");
                for eps in [1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3] {
                    let fast = flatten(&unit.forces(&at(eps)));
                    let what = format!("{} {element:?}: root at w = {end}, eps = {eps:e}", config.name);
                    assert_close(&fast, &reference_at(eps), &scale, ACCURACY, &what);
                    if eps.abs() <= 1e-6 {
                        for c in 0..OUTPUTS {
                            let jump = (fast[c] - base[c] - eps * slope[c]).abs() / scale[c];
                            assert!(jump <= 1e-12, "{what}: {} jumps by {jump:e}", OUTPUT_NAMES[c]);
                        }
                    }
                }
            }
            // Double root at w̄ = r: P = k(w̄ − r)² + e; e < 0 splits it into two roots, e > 0 removes it.
            let (separation, q2, sum, r) = (0.3_f64, 0.05, 2.0, 0.6);
            let (sin, cos) = separation.sin_cos();
            let k = sum * (1.0 - cos);
            let qd1 = 0.5 * (cos * sum + 2.0 * k * r);
            let at = |e: f64| state(d * (qd1 - k * r * r - e) / sin, [q2 + separation, q2], [qd1, sum - qd1]);
            let base = flatten(&unit.forces(&at(0.0)));
            for e in [0.0, 1e-12, -1e-12, 1e-8, -1e-8, 1e-4, -1e-4] {
                let fast = flatten(&unit.forces(&at(e)));
                let what = format!("{} {element:?}: double root, e = {e:e}", config.name);
                assert_close(&fast, &reference_outputs(&config.membrane, &fluid, &at(e)), &scale, ACCURACY, &what);
                if e.abs() <= 1e-8 {
                    for c in 0..OUTPUTS {
                        assert!((fast[c] - base[c]).abs() <= 1e-7 * scale[c], "{what}: {}", OUTPUT_NAMES[c]);
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Requirement 4: the membrane torque is the derivative of the strip strain energy (ν = 0).

/// ν = 0: τΓ1 equals `∫ Eζ ε ∂w/∂q12 dx` pointwise to 1e-12 relative, at every separation down
/// to 1e-9 rad, and the Richardson-extrapolated central difference of the strip energy
/// `E = ½Eζℓ ∫ ε² dx` to 1e-9 of the torque scale.
#[test]
fn membrane_torque_is_the_strip_energy_derivative() {
    let mut worst_pointwise = (0.0, String::new());
    let mut worst_fd: f64 = 0.0;
    for &spacing in &[0.04, 0.08, 0.14] {
        for &alpha in &[1.0, 1.05, 1.3, 2.0] {
            for &(h_min, h_max) in &[(0.0, 0.12), (0.02, 0.12), (0.034, 0.174)] {
                let m = membrane(spacing, h_min, h_max, alpha, 0.0);
                let unit = TwoRayUnit::new(m, FluidParams::paper()).unwrap();
                // Scale: the torque at a large gait separation (60°).
                let scale = strip_torque(&m, 60f64.to_radians()).abs();
                for &separation in &[1e-9, -1e-9, 1e-6, 1e-3, 0.02, 0.05, 0.2, 0.6, 1.0, 1.4, -0.05, -0.7, -1.2] {
                    let fast = unit.forces(&state(0.0, [separation, 0.0], [0.0, 0.0])).membrane_torque_nm;
                    assert_eq!(fast[1], -fast[0], "τΓ2 = −τΓ1");
                    let strip = strip_torque(&m, separation);
                    let what = format!("D = {spacing}, α = {alpha}, h ∈ [{h_min}, {h_max}], q12 = {separation}");
                    let relative = (fast[0] - strip).abs() / strip.abs();
                    assert!(relative <= 1e-12, "{what}: {} vs {strip} (relative {relative:e})", fast[0]);
                    if relative > worst_pointwise.0 {
                        worst_pointwise = (relative, what.clone());
                    }
                    // The eq. 6 reference with ν = 0 is the same strip model, written differently.
                    let equation_6 = reference_membrane_torque(&m, separation);
                    assert!((equation_6 - strip).abs() <= 1e-13 * strip.abs(), "{what}: eq. 6 {equation_6} vs {strip}");
                    // Central differences of the energy, Richardson-extrapolated.
                    if separation.abs() >= 1e-3 {
                        let difference = |step: f64| {
                            (strip_energy_excess(&m, separation + step) - strip_energy_excess(&m, separation - step))
                                / (2.0 * step)
                        };
                        let step = 1e-3 * separation.abs().max(0.05);
                        let derivative = (4.0 * difference(0.5 * step) - difference(step)) / 3.0;
                        let fd_error = (fast[0] - derivative).abs() / scale;
                        assert!(fd_error <= 1e-9, "{what}: {} vs dE/dq12 = {derivative} ({fd_error:e})", fast[0]);
                        worst_fd = worst_fd.max(fd_error);
                    }
                }
            }
        }
    }
    println!(
        "membrane vs strip model: worst pointwise relative {:.2e} ({}); vs dE/dq12 {worst_fd:.2e} of the scale",
        worst_pointwise.0, worst_pointwise.1
    );
}

/// With ν ≠ 0 the torque follows eq. 6 (the reference evaluates it without cancellation, with the
/// asinh part as a quadrature): pointwise 1e-12 relative at every separation. The rearranged
/// reference agrees with eq. 6 typed in literally where the literal form keeps its digits. Odd in
/// q12 and zero at q12 = 0.
#[test]
fn membrane_torque_with_poisson_ratio_matches_equation_6() {
    let mut worst: f64 = 0.0;
    for &nu in &[0.1, 0.3, 0.5] {
        for &alpha in &[1.0, 1.4, 2.0] {
            for &(spacing, h_min, h_max) in &[(0.08, 0.034, 0.174), (0.04, 0.0, 0.12), (0.14, 0.02, 0.12)] {
                let m = membrane(spacing, h_min, h_max, alpha, nu);
                let unit = TwoRayUnit::new(m, FluidParams::paper()).unwrap();
                let torque = |q12: f64| unit.forces(&state(0.0, [q12, 0.0], [0.0, 0.0])).membrane_torque_nm[0];
                assert_eq!(torque(0.0), 0.0);
                for &separation in &[1e-9, 1e-6, 1e-4, 0.03, 0.1, 0.3, 0.5, 1.0, 1.3, 1.6] {
                    let what =
                        format!("ν = {nu}, α = {alpha}, D = {spacing}, h ∈ [{h_min}, {h_max}], q12 = {separation}");
                    let reference = reference_membrane_torque(&m, separation);
                    let fast = torque(separation);
                    let relative = (fast - reference).abs() / reference.abs();
                    worst = worst.max(relative);
                    assert!(relative <= 1e-12, "{what}: {fast} vs {reference} ({relative:e})");
                    if separation >= 0.3 {
                        let literal = literal_membrane_torque(&m, separation);
                        assert!((literal - reference).abs() <= 1e-11 * reference.abs(), "{what}: literal {literal}");
                    }
                    assert_eq!(torque(-separation), -fast, "odd in q12");
                }
            }
        }
    }
    println!("membrane vs eq. 6 (ν > 0): worst pointwise relative {worst:.2e}");
}

// ---------------------------------------------------------------------------------------------
// Requirement 5: exact derivatives against central finite differences.

/// A random unit state `[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2]` within a gait's amplitude, peak rate
/// and peak acceleration (`rate_max²/amplitude`).
fn random_unit_state(rng: &mut ChaCha8Rng, amplitude: f64, rate_max: f64) -> [f64; 7] {
    let acceleration_max = rate_max * rate_max / amplitude;
    [
        rng.random_range(-amplitude..amplitude),
        rng.random_range(-amplitude..amplitude),
        rng.random_range(-0.4..0.4),
        rng.random_range(-rate_max..rate_max),
        rng.random_range(-rate_max..rate_max),
        rng.random_range(-acceleration_max..acceleration_max),
        rng.random_range(-acceleration_max..acceleration_max),
    ]
}

/// A step for central differences in column j of a unit state (m/s columns are smaller,
/// accelerations larger).
fn unit_step(x: &[f64; 7], j: usize) -> f64 {
    let typical = match j {
        2 => 0.1,
        5 | 6 => 10.0,
        _ => 1.0,
    };
    1e-6 * x[j].abs().max(typical)
}

#[test]
fn unit_jacobian_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(55);
    let mut worst: f64 = 0.0;
    for config in configs() {
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let unit = TwoRayUnit::new(config.membrane, added_mass_fluid(element)).unwrap();
            let amplitude = config.gait.amplitude_rad;
            let rate_max = TAU * config.gait.frequency_hz * amplitude;
            for _ in 0..6 {
                let x0 = random_unit_state(&mut rng, amplitude, rate_max);
                let to_state = state_from_columns;
                let rows = |forces: &finopt_model::UnitForces| flatten(forces);
                let (forces, jacobian) = unit.forces_with_jacobian(&to_state(x0));
                let (dual_value, plain_value) = (rows(&forces), rows(&unit.forces(&to_state(x0))));
                let largest = plain_value.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                for c in 0..OUTPUTS {
                    assert!(
                        (dual_value[c] - plain_value[c]).abs() <= 1e-14 * largest,
                        "value part of forces_with_jacobian, {}: {} vs {}",
                        OUTPUT_NAMES[c],
                        dual_value[c],
                        plain_value[c]
                    );
                }
                let analytic: Vec<[f64; 7]> = jacobian
                    .force_n
                    .iter()
                    .chain(jacobian.generalized_force.iter())
                    .chain(jacobian.membrane_torque_nm.iter())
                    .copied()
                    .collect();
                let mut numeric = vec![[0.0; 7]; OUTPUTS];
                for j in 0..7 {
                    let step = unit_step(&x0, j);
                    let (mut plus, mut minus) = (x0, x0);
                    plus[j] += step;
                    minus[j] -= step;
                    let (fp, fm) = (rows(&unit.forces(&to_state(plus))), rows(&unit.forces(&to_state(minus))));
                    for c in 0..OUTPUTS {
                        numeric[c][j] = (fp[c] - fm[c]) / (plus[j] - minus[j]);
                    }
                }
                for c in 0..OUTPUTS {
                    let row_scale = numeric[c].iter().chain(&analytic[c]).fold(0.0_f64, |a, v| a.max(v.abs()));
                    for j in 0..7 {
                        let error = (analytic[c][j] - numeric[c][j]).abs() / row_scale.max(1e-300);
                        worst = worst.max(error);
                        assert!(
                            error <= 1e-6,
                            "{} {element:?} at {x0:?}: ∂{}/∂x{j} = {} vs FD {} ({error:e})",
                            config.name,
                            OUTPUT_NAMES[c],
                            analytic[c][j],
                            numeric[c][j]
                        );
                    }
                }
            }
        }
    }
    println!("unit jacobian vs central differences: worst {worst:.2e} of the row scale");
}

/// The second derivatives against central differences of the exact first derivatives (which
/// the test above checks against differences of the values): symmetric, and each entry within
/// 1e-6 of its output's Hessian scale, at random states of every configuration and both surface
/// elements; the value and gradient parts equal `forces_with_jacobian`'s.
#[test]
fn unit_hessian_matches_central_differences_of_the_jacobian() {
    let mut rng = ChaCha8Rng::seed_from_u64(56);
    let mut worst: f64 = 0.0;
    let jacobian_rows = |jacobian: &finopt_model::UnitJacobian| -> Vec<[f64; 7]> {
        jacobian
            .force_n
            .iter()
            .chain(jacobian.generalized_force.iter())
            .chain(jacobian.membrane_torque_nm.iter())
            .copied()
            .collect()
    };
    for config in configs() {
        for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
            let unit = TwoRayUnit::new(config.membrane, added_mass_fluid(element)).unwrap();
            let amplitude = config.gait.amplitude_rad;
            let rate_max = TAU * config.gait.frequency_hz * amplitude;
            for _ in 0..4 {
                let x0 = random_unit_state(&mut rng, amplitude, rate_max);
                let to_state = state_from_columns;
                let (forces, jacobian, hessian) = unit.forces_with_hessian(&to_state(x0));
                let (first_forces, first_jacobian) = unit.forces_with_jacobian(&to_state(x0));
                assert_eq!(flatten(&forces), flatten(&first_forces), "value part");
                let first_rows = jacobian_rows(&first_jacobian);
                for (c, row) in jacobian_rows(&jacobian).iter().enumerate() {
                    for j in 0..7 {
                        let scale = first_rows[c].iter().fold(0.0_f64, |a, v| a.max(v.abs())).max(1e-300);
                        assert!(
                            (row[j] - first_rows[c][j]).abs() <= 1e-13 * scale,
                            "gradient part of {}",
                            OUTPUT_NAMES[c]
                        );
                    }
                }
                let analytic: Vec<[[f64; 7]; 7]> = hessian
                    .force_n
                    .iter()
                    .chain(hessian.generalized_force.iter())
                    .chain(hessian.membrane_torque_nm.iter())
                    .copied()
                    .collect();
                // numeric[c][i][j] = ∂(∂output_c/∂x_i)/∂x_j.
                let mut numeric = vec![[[0.0; 7]; 7]; OUTPUTS];
                for j in 0..7 {
                    let step = unit_step(&x0, j);
                    let (mut plus, mut minus) = (x0, x0);
                    plus[j] += step;
                    minus[j] -= step;
                    let gp = jacobian_rows(&unit.forces_with_jacobian(&to_state(plus)).1);
                    let gm = jacobian_rows(&unit.forces_with_jacobian(&to_state(minus)).1);
                    for c in 0..OUTPUTS {
                        for i in 0..7 {
                            numeric[c][i][j] = (gp[c][i] - gm[c][i]) / (plus[j] - minus[j]);
                        }
                    }
                }
                for c in 0..OUTPUTS {
                    let scale = numeric[c]
                        .iter()
                        .flatten()
                        .chain(analytic[c].iter().flatten())
                        .fold(0.0_f64, |a, v| a.max(v.abs()));
                    for i in 0..7 {
                        for j in 0..7 {
                            assert_eq!(analytic[c][i][j], analytic[c][j][i], "{} Hessian symmetric", OUTPUT_NAMES[c]);
                            let error = (analytic[c][i][j] - numeric[c][i][j]).abs() / scale.max(1e-300);
                            worst = worst.max(error);
                            assert!(
                                error <= 1e-6,
                                "{} {element:?} at {x0:?}: ∂²{}/∂x{i}∂x{j} = {} vs FD {} ({error:e})",
                                config.name,
                                OUTPUT_NAMES[c],
                                analytic[c][i][j],
                                numeric[c][i][j]
                            );
                        }
                    }
                }
            }
        }
    }
    println!("unit Hessian vs central differences of the Jacobian: worst {worst:.2e} of the output's scale");
}

fn four_ray_fin(smoothing: f64, element: SurfaceElement) -> Fin {
    let ray = |k: f64| RayParams {
        mass_kg: 0.01 + 0.002 * k,
        length_m: 0.12 + 0.01 * k,
        inertia_kg_m2: 72e-6 * (1.0 + 0.1 * k),
        viscous_friction_nm_s_rad: 0.02 - 0.003 * k,
        coulomb_friction_nm: 0.001 * (1.0 + k),
    };
    Fin::new(FinParams {
        rays: (0..4).map(|k| ray(k as f64)).collect(),
        membranes: vec![
            membrane(0.06, 0.0, 0.12, 1.0, 0.5),
            membrane(0.08, 0.01, 0.13, 1.2, 0.3),
            membrane(0.11, 0.02, 0.12, 1.5, 0.0),
        ],
        fluid: added_mass_fluid(element),
        carriage: CarriageParams { mass_kg: 2.42, viscous_friction_n_s_m: 0.0, coulomb_friction_n: 0.0 },
        gravity_m_s2: 9.81,
        coulomb_smoothing_rad_s: smoothing,
        quadrature: QuadratureSettings::default(),
    })
    .unwrap()
}

/// Flattened fin output: [Fx, Fy, Fz, τ_0..τ_{n-1}].
fn fin_outputs(fin: &Fin, x: &[f64]) -> Vec<f64> {
    let n = fin.ray_count();
    let (angles, rest) = x.split_at(n);
    let (rates, rest) = rest.split_at(n);
    let (accelerations, surge) = rest.split_at(n);
    let s = FinState {
        surge_velocity_m_s: surge[0],
        angles_rad: angles,
        rates_rad_s: rates,
        accelerations_rad_s2: accelerations,
    };
    let mut out = FinOutput::new(n);
    fin.inverse_dynamics(&s, &mut out);
    out.force_n.iter().chain(&out.torque_nm).copied().collect()
}

/// A random fin state `[angles (rad), rates (rad/s, 0.05–3 in size, either sign), accelerations
/// (rad/s²), surge velocity (m/s)]` for `n` rays.
fn random_fin_state(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    let mut x: Vec<f64> = Vec::new();
    x.extend((0..n).map(|_| rng.random_range(-0.6..0.6)));
    x.extend((0..n).map(|k| {
        let r: f64 = rng.random_range(0.05..3.0);
        if (k + rng.random_range(0..2)) % 2 == 0 { r } else { -r }
    }));
    x.extend((0..n).map(|_| rng.random_range(-30.0..30.0)));
    x.push(rng.random_range(-0.3..0.3));
    x
}

/// A weighted combination's Hessian against central differences of the exact weighted gradient
/// (the Jacobian checked above): symmetric, every entry within 1e-6 of the Hessian's scale, with
/// smooth and true Coulomb friction (rates away from 0), and the weighted value equal to the
/// combination of `inverse_dynamics`'s outputs.
#[test]
fn fin_weighted_hessian_matches_central_differences_of_the_gradient() {
    let n = 4;
    let mut rng = ChaCha8Rng::seed_from_u64(78);
    let mut worst: f64 = 0.0;
    for (smoothing, element) in
        [(0.05, SurfaceElement::Exact), (0.0, SurfaceElement::Exact), (0.3, SurfaceElement::Paper)]
    {
        let fin = four_ray_fin(smoothing, element);
        for _ in 0..4 {
            let x = random_fin_state(&mut rng, n);
            let (angles, rates, accelerations) = (x[..n].to_vec(), x[n..2 * n].to_vec(), x[2 * n..3 * n].to_vec());
            let surge = x[3 * n];
            let torque_weights: Vec<f64> = (0..n).map(|_| rng.random_range(-2.0..2.0)).collect();
            let weights = OutputWeights {
                force_n: [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)],
                torque_nm: &torque_weights,
            };
            // x = [angles, rates, accelerations]; the weighted gradient over x from the exact Jacobian.
            let gradient = |x: &[f64]| -> (f64, Vec<f64>) {
                let s = FinState {
                    surge_velocity_m_s: surge,
                    angles_rad: &x[..n],
                    rates_rad_s: &x[n..2 * n],
                    accelerations_rad_s2: &x[2 * n..],
                };
                let mut out = FinOutput::new(n);
                let mut jac = FinJacobian::new(n);
                fin.inverse_dynamics_with_jacobian(&s, &mut out, &mut jac);
                let value = (0..3).map(|c| weights.force_n[c] * out.force_n[c]).sum::<f64>()
                    + (0..n).map(|i| torque_weights[i] * out.torque_nm[i]).sum::<f64>();
                let mut g = vec![0.0; 3 * n];
                for j in 0..n {
                    for c in 0..3 {
                        g[j] += weights.force_n[c] * jac.force_wrt_angle[c][j];
                        g[n + j] += weights.force_n[c] * jac.force_wrt_rate[c][j];
                        g[2 * n + j] += weights.force_n[c] * jac.force_wrt_acceleration[c][j];
                    }
                    for i in 0..n {
                        g[j] += torque_weights[i] * jac.torque_wrt_angle[i * n + j];
                        g[n + j] += torque_weights[i] * jac.torque_wrt_rate[i * n + j];
                        g[2 * n + j] += torque_weights[i] * jac.torque_wrt_acceleration[i * n + j];
                    }
                }
                (value, g)
            };
            let x0: Vec<f64> = angles.iter().chain(&rates).chain(&accelerations).copied().collect();
            let s = FinState {
                surge_velocity_m_s: surge,
                angles_rad: &angles,
                rates_rad_s: &rates,
                accelerations_rad_s2: &accelerations,
            };
            let mut hessian = FinHessian::new(n);
            let value = fin.weighted_hessian(&s, &weights, &mut hessian);
            let (expected, _) = gradient(&x0);
            // (The combination cancels: compare against the size of its terms.)
            let mut plain = FinOutput::new(n);
            fin.inverse_dynamics(&s, &mut plain);
            let terms = (0..3).map(|c| (weights.force_n[c] * plain.force_n[c]).abs()).sum::<f64>()
                + (0..n).map(|i| (torque_weights[i] * plain.torque_nm[i]).abs()).sum::<f64>();
            assert!((value - expected).abs() <= 1e-14 * terms, "value {value} vs {expected} (terms {terms})");
            let analytic = hessian.to_dense();
            // Linear in the weights, also where units are skipped (only ray 1's torque weighted).
            let only_ray_1: Vec<f64> = (0..n).map(|i| if i == 1 { torque_weights[i] } else { 0.0 }).collect();
            let the_rest: Vec<f64> = (0..n).map(|i| if i == 1 { 0.0 } else { torque_weights[i] }).collect();
            let parts = [
                OutputWeights { force_n: [0.0; 3], torque_nm: &only_ray_1 },
                OutputWeights { force_n: weights.force_n, torque_nm: &the_rest },
            ];
            let mut sum = vec![0.0; 9 * n * n];
            for part in &parts {
                fin.weighted_hessian(&s, part, &mut hessian);
                for (total, entry) in sum.iter_mut().zip(hessian.to_dense()) {
                    *total += entry;
                }
            }
            let largest = analytic.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for (a, b) in sum.iter().zip(&analytic) {
                assert!((a - b).abs() <= 1e-13 * largest, "parts {a} vs whole {b}");
            }
            let size = 3 * n;
            let mut numeric = vec![0.0; size * size];
            for j in 0..size {
                let step = 1e-6 * x0[j].abs().max(if j < 2 * n { 1.0 } else { 10.0 });
                let (mut plus, mut minus) = (x0.clone(), x0.clone());
                plus[j] += step;
                minus[j] -= step;
                let (gp, gm) = (gradient(&plus).1, gradient(&minus).1);
                for i in 0..size {
                    numeric[i * size + j] = (gp[i] - gm[i]) / (plus[j] - minus[j]);
                }
            }
            let scale = numeric.iter().chain(&analytic).fold(0.0_f64, |a, v| a.max(v.abs()));
            for i in 0..size {
                for j in 0..size {
                    assert_eq!(analytic[i * size + j], analytic[j * size + i], "symmetric at ({i}, {j})");
                    let error = (analytic[i * size + j] - numeric[i * size + j]).abs() / scale;
                    worst = worst.max(error);
                    assert!(
                        error <= 1e-6,
                        "ε = {smoothing}, {element:?}: H[{i}][{j}] = {} vs FD {} ({error:e})",
                        analytic[i * size + j],
                        numeric[i * size + j]
                    );
                }
            }
        }
    }
    println!("fin weighted Hessian vs central differences of the gradient: worst {worst:.2e} of its scale");
}

#[test]
fn fin_jacobian_matches_central_differences() {
    let n = 4;
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut worst: f64 = 0.0;
    for (smoothing, element) in
        [(0.05, SurfaceElement::Exact), (0.0, SurfaceElement::Exact), (0.3, SurfaceElement::Paper)]
    {
        let fin = four_ray_fin(smoothing, element);
        for _ in 0..5 {
            // [angles, rates, accelerations, surge velocity]; rates away from 0 when smoothing = 0.
            let mut x = random_fin_state(&mut rng, n);
            // Include a ray with q̇ = 0 once the friction is smooth.
            if smoothing > 0.0 {
                x[n + 1] = 0.0;
            }
            let s = FinState {
                surge_velocity_m_s: x[3 * n],
                angles_rad: &x[..n],
                rates_rad_s: &x[n..2 * n],
                accelerations_rad_s2: &x[2 * n..3 * n],
            };
            let mut out = FinOutput::new(n);
            let mut jac = FinJacobian::new(n);
            fin.inverse_dynamics_with_jacobian(&s, &mut out, &mut jac);
            let mut plain = FinOutput::new(n);
            fin.inverse_dynamics(&s, &mut plain);
            for (a, b) in out.force_n.iter().chain(&out.torque_nm).zip(plain.force_n.iter().chain(&plain.torque_nm)) {
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1e-12), "value part: {a} vs {b}");
            }
            for (name, a, b) in [
                ("hydro", &out.hydro_torque_nm, &plain.hydro_torque_nm),
                ("membrane", &out.membrane_torque_nm, &plain.membrane_torque_nm),
                ("rigid", &out.rigid_torque_nm, &plain.rigid_torque_nm),
            ] {
                for (u, v) in a.iter().zip(b.iter()) {
                    assert!((u - v).abs() <= 1e-14 * v.abs().max(1e-12), "{name} part: {u} vs {v}");
                }
            }
            // Analytic jacobian as a dense (3 + n) × (3n + 1) matrix.
            let columns = 3 * n + 1;
            let mut analytic = vec![vec![0.0; columns]; 3 + n];
            for c in 0..3 {
                for j in 0..n {
                    analytic[c][j] = jac.force_wrt_angle[c][j];
                    analytic[c][n + j] = jac.force_wrt_rate[c][j];
                    analytic[c][2 * n + j] = jac.force_wrt_acceleration[c][j];
                }
                analytic[c][3 * n] = jac.force_wrt_surge_velocity[c];
            }
            for i in 0..n {
                for j in 0..n {
                    analytic[3 + i][j] = jac.torque_wrt_angle[i * n + j];
                    analytic[3 + i][n + j] = jac.torque_wrt_rate[i * n + j];
                    analytic[3 + i][2 * n + j] = jac.torque_wrt_acceleration[i * n + j];
                }
                analytic[3 + i][3 * n] = jac.torque_wrt_surge_velocity[i];
            }
            let mut numeric = vec![vec![0.0; columns]; 3 + n];
            for j in 0..columns {
                let typical = if j < 2 * n {
                    1.0
                } else if j < 3 * n {
                    10.0
                } else {
                    0.1
                };
                let step = 1e-6 * x[j].abs().max(typical);
                let (mut plus, mut minus) = (x.clone(), x.clone());
                plus[j] += step;
                minus[j] -= step;
                let (fp, fm) = (fin_outputs(&fin, &plus), fin_outputs(&fin, &minus));
                for r in 0..3 + n {
                    numeric[r][j] = (fp[r] - fm[r]) / (plus[j] - minus[j]);
                }
            }
            for r in 0..3 + n {
                let row_scale = numeric[r].iter().chain(&analytic[r]).fold(0.0_f64, |a, v| a.max(v.abs()));
                for j in 0..columns {
                    let error = (analytic[r][j] - numeric[r][j]).abs() / row_scale;
                    worst = worst.max(error);
                    assert!(
                        error <= 1e-6,
                        "smoothing {smoothing}, {element:?}: row {r}, column {j}: {} vs FD {} ({error:e})",
                        analytic[r][j],
                        numeric[r][j]
                    );
                }
            }
        }
    }
    println!("fin jacobian vs central differences: worst {worst:.2e} of the row scale");
}

// ---------------------------------------------------------------------------------------------
// Requirement 6: the N-ray fin is the sum of its units plus the rigid part (spec §5, eq. 18).

#[test]
fn fin_outputs_are_the_sum_of_their_units_and_the_rigid_part() {
    let n = 4;
    let mut rng = ChaCha8Rng::seed_from_u64(91);
    for (smoothing, element) in [(0.0, SurfaceElement::Exact), (0.02, SurfaceElement::Paper)] {
        let fin = four_ray_fin(smoothing, element);
        let membranes = [
            membrane(0.06, 0.0, 0.12, 1.0, 0.5),
            membrane(0.08, 0.01, 0.13, 1.2, 0.3),
            membrane(0.11, 0.02, 0.12, 1.5, 0.0),
        ];
        let units: Vec<TwoRayUnit> =
            membranes.iter().map(|m| TwoRayUnit::new(*m, added_mass_fluid(element)).unwrap()).collect();
        for sample in 0..8 {
            let angles: Vec<f64> = (0..n).map(|_| rng.random_range(-0.6..0.6)).collect();
            let mut rates: Vec<f64> = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
            if sample == 0 {
                rates[2] = 0.0; // sgn(0) = 0
            }
            let accelerations: Vec<f64> = (0..n).map(|_| rng.random_range(-30.0..30.0)).collect();
            let surge = if sample % 2 == 0 { 0.0 } else { rng.random_range(-0.3..0.3) };
            let s = FinState {
                surge_velocity_m_s: surge,
                angles_rad: &angles,
                rates_rad_s: &rates,
                accelerations_rad_s2: &accelerations,
            };
            let mut out = FinOutput::new(n);
            fin.inverse_dynamics(&s, &mut out);

            let mut force = [0.0; 3];
            let mut hydro = vec![0.0; n];
            let mut elastic = vec![0.0; n];
            for (k, unit) in units.iter().enumerate() {
                let f = unit.forces(&UnitState {
                    accelerations_rad_s2: [accelerations[k], accelerations[k + 1]],
                    ..state(surge, [angles[k], angles[k + 1]], [rates[k], rates[k + 1]])
                });
                for c in 0..3 {
                    force[c] += f.force_n[c];
                }
                hydro[k] += f.generalized_force[1];
                hydro[k + 1] += f.generalized_force[2];
                elastic[k] += f.membrane_torque_nm[0];
                elastic[k + 1] += f.membrane_torque_nm[1];
            }
            for (i, ray) in fin.rays().iter().enumerate() {
                let inertia = ray.mass_kg * (ray.length_m / 2.0).powi(2) + ray.inertia_kg_m2;
                let gravity = ray.length_m / 2.0 * ray.mass_kg * 9.81;
                let friction = if smoothing > 0.0 {
                    ray.coulomb_friction_nm * (rates[i] / smoothing).tanh()
                } else {
                    ray.coulomb_friction_nm * if rates[i] == 0.0 { 0.0 } else { rates[i].signum() }
                };
                let rigid = inertia * accelerations[i]
                    + ray.viscous_friction_nm_s_rad * rates[i]
                    + friction
                    + gravity * angles[i].sin();
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * (1.0 + b.abs());
                assert!(close(out.rigid_torque_nm[i], rigid), "ray {i}: rigid {} vs {rigid}", out.rigid_torque_nm[i]);
                assert!(close(out.hydro_torque_nm[i], hydro[i]), "ray {i}: hydro");
                assert!(close(out.membrane_torque_nm[i], elastic[i]), "ray {i}: membrane");
                let total = rigid + hydro[i] + elastic[i];
                assert!(close(out.torque_nm[i], total), "ray {i}: total {} vs {total}", out.torque_nm[i]);
            }
            for c in 0..3 {
                assert!((out.force_n[c] - force[c]).abs() <= 1e-15 * (1.0 + force[c].abs()), "force {c}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Requirement 7: accuracy of the quadrature settings.

/// Separations beyond the paper's range (Θ ≈ 97° here; the paper's gaits keep Θ ≤ 2A ≤ 90°):
/// the near-singularity of 1/δ² at complex w̄ = ½ ± i·sqrt(1/(2(1 − C)) − ¼) approaches [0, 1]
/// as 1 − C grows, and a fixed 10 points per piece are no longer enough for a wide unit
/// (D/H ≈ 1.2; about 4e-10 exact, 1.4e-9 paper element). The default quadrature chooses its
/// size from the separation, so every output stays within 1e-9 of the reference here too.
#[test]
fn large_separations_are_accurate_with_more_points() {
    let config = Config {
        name: "D=0.14 A=50 phi0=150",
        membrane: membrane(0.14, 0.0, 0.12, 1.1, 0.1),
        gait: TravelingWave::from_degrees(50.0, 1.0, 150.0),
    };
    let settings = QuadratureSettings::default();
    for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
        let suite = build_suite(&config, element, 4242);
        let unit = TwoRayUnit::with_quadrature(config.membrane, suite.fluid, settings).unwrap();
        let (error, output, label) = worst_error(&suite, &unit);
        println!(
            "{} {element:?} with {settings:?}: worst error {error:.2e} ({} at {label})",
            config.name, OUTPUT_NAMES[output]
        );
        assert!(error <= ACCURACY, "{element:?}: {} at {label}: {error:e}", OUTPUT_NAMES[output]);
    }
}
