//! Independent tests of the added mass (strip theory): the unit's fast path (separation-only
//! moments, tensor Gauss–Legendre) against an adaptive quadrature of the raw integrand built
//! from the surface point `r(h, w̄)` alone (`common::reference_added_mass`), and against closed
//! forms of a flat plate.

#![allow(clippy::needless_range_loop)] // index loops read like the formulas they implement

mod common;

use common::reference_added_mass;
use finopt_model::{
    Fin, FinOutput, FinParams, FinState, FluidParams, MembraneParams, SurfaceElement, TravelingWave, TwoRayUnit,
    UnitForces, UnitState,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_4, TAU};

/// Accuracy required of every added-mass output, relative to its largest magnitude over the
/// sampled states, for separations up to 90° (beyond, up to 120°, twice that: the nearest
/// singularity of 1/δ approaches the membrane as the separation grows).
const ACCURACY: f64 = 1e-9;

const NAMES: [&str; 6] = ["Fx", "Fy", "Fz", "Phi0", "tau1", "tau2"];

fn membrane(spacing: f64, h_min: f64, h_max: f64) -> MembraneParams {
    MembraneParams { spacing_m: spacing, h_min_m: h_min, h_max_m: h_max, ..MembraneParams::paper() }
}

fn fluid(element: SurfaceElement, added_mass_coefficient: f64) -> FluidParams {
    FluidParams { surface_element: element, added_mass_coefficient, ..FluidParams::paper() }
}

/// The added mass's part of a unit's outputs: `[Fx, Fy, Fz, Φ0, τΦ1, τΦ2]` with C_a = 1 minus
/// the same without added mass.
fn added_part(membrane: MembraneParams, element: SurfaceElement, state: &UnitState) -> [f64; 6] {
    let flat = |f: UnitForces| {
        [
            f.force_n[0],
            f.force_n[1],
            f.force_n[2],
            f.generalized_force[0],
            f.generalized_force[1],
            f.generalized_force[2],
        ]
    };
    let with = flat(TwoRayUnit::new(membrane, fluid(element, 1.0)).unwrap().forces(state));
    let without = flat(TwoRayUnit::new(membrane, fluid(element, 0.0)).unwrap().forces(state));
    std::array::from_fn(|c| with[c] - without[c])
}

/// Random states with a separation up to `max_separation` (rad), rates and accelerations of a
/// 2 Hz, 45° gait, a surging carriage; plus q1 = q2 and separations down to 1e-9.
fn states(rng: &mut ChaCha8Rng, max_separation: f64) -> Vec<UnitState> {
    let rate = TAU * 2.0 * 0.8;
    let acceleration = TAU * 2.0 * rate;
    let mut out = Vec::new();
    for k in 0..24 {
        let q2 = rng.random_range(-0.8..0.8);
        let separation = match k {
            0 => 0.0,
            1 => 1e-9,
            2 => -1e-6,
            3 => max_separation,
            _ => rng.random_range(-max_separation..max_separation),
        };
        out.push(UnitState {
            surge_velocity_m_s: rng.random_range(-0.3..0.3),
            angles_rad: [q2 + separation, q2],
            rates_rad_s: [rng.random_range(-rate..rate), rng.random_range(-rate..rate)],
            accelerations_rad_s2: [
                rng.random_range(-acceleration..acceleration),
                rng.random_range(-acceleration..acceleration),
            ],
            surge_acceleration_m_s2: if k % 3 == 0 { 0.0 } else { rng.random_range(-2.0..2.0) },
        });
    }
    out
}

/// Every output, both surface elements, membranes from narrow to wide (D/h_max 0.33 to 1.2,
/// h_min = 0 and > 0), separations up to 60°, 90° and 120°: within [`ACCURACY`] of the reference,
/// relative to the output's largest magnitude over the states.
#[test]
fn added_mass_matches_the_adaptive_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(2512);
    let mut worst: f64 = 0.0;
    for membrane in
        [membrane(0.08, 0.0, 0.12), membrane(0.09, 0.034, 0.174), membrane(0.04, 0.02, 0.12), membrane(0.14, 0.0, 0.12)]
    {
        for max_separation_deg in [60.0_f64, 90.0, 120.0] {
            for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
                let cases: Vec<([f64; 6], [f64; 6])> = states(&mut rng, max_separation_deg.to_radians())
                    .iter()
                    .map(|state| {
                        let fast = added_part(membrane, element, state);
                        let reference = reference_added_mass(&membrane, &fluid(element, 1.0), state, 1e-12);
                        (fast, reference)
                    })
                    .collect();
                let mut scale = [0.0_f64; 6];
                for (_, reference) in &cases {
                    for c in 0..6 {
                        scale[c] = scale[c].max(reference[c].abs());
                    }
                }
                let mut local: f64 = 0.0;
                for (fast, reference) in &cases {
                    for c in 0..6 {
                        local = local.max((fast[c] - reference[c]).abs() / scale[c]);
                    }
                }
                println!(
                    "D = {} m, h_max = {} m, up to {max_separation_deg}°, {element:?}: {local:.1e}",
                    membrane.spacing_m, membrane.h_max_m
                );
                let accuracy = if max_separation_deg <= 90.0 { ACCURACY } else { 2.0 * ACCURACY };
                for (k, (fast, reference)) in cases.iter().enumerate() {
                    for c in 0..6 {
                        let error = (fast[c] - reference[c]).abs() / scale[c];
                        worst = worst.max(error);
                        assert!(
                            error <= accuracy,
                            "D = {} m, h = [{}, {}] m, up to {max_separation_deg}°, {element:?}, state {k}: {} = {} vs {} ({error:.1e})",
                            membrane.spacing_m,
                            membrane.h_min_m,
                            membrane.h_max_m,
                            NAMES[c],
                            fast[c],
                            reference[c]
                        );
                    }
                }
            }
        }
    }
    println!("added mass vs the adaptive reference: worst {worst:.2e} of the output's scale");
}

/// A flat membrane (q1 = q2 = q) accelerating as a whole (q̈1 = q̈2 = α), any rates: every strip
/// of chord D at radius h has strip theory's added mass `C_a ρ π D²/4` per unit length, so
/// `τ1 = τ2 = C_a ρ (π/4) D² α (h_max³ − h_min³)/6` and
/// `[Fx, Fy] = C_a ρ (π/4) D² α (h_max² − h_min²)/2 · [sin q, −cos q]`, Fz = 0.
#[test]
fn flat_plate_has_strip_theory_added_inertia() {
    for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
        for (membrane, q, alpha, rate) in
            [(membrane(0.08, 0.0, 0.12), 0.3, 25.0, 4.0), (membrane(0.09, 0.034, 0.174), -0.7, -12.0, -1.5)]
        {
            let state = UnitState {
                angles_rad: [q, q],
                rates_rad_s: [rate, rate],
                accelerations_rad_s2: [alpha, alpha],
                ..UnitState::default()
            };
            let got = added_part(membrane, element, &state);
            let k = 1022.0 * FRAC_PI_4 * membrane.spacing_m.powi(2) * alpha;
            let lever = (membrane.h_max_m.powi(2) - membrane.h_min_m.powi(2)) / 2.0;
            let inertia = (membrane.h_max_m.powi(3) - membrane.h_min_m.powi(3)) / 6.0;
            let expected = [k * lever * q.sin(), -k * lever * q.cos(), 0.0, 0.0, k * inertia, k * inertia];
            for c in 0..6 {
                assert!(
                    (got[c] - expected[c]).abs() <= 1e-13 * (k * lever).abs(),
                    "{element:?}: {} = {} vs {}",
                    NAMES[c],
                    got[c],
                    expected[c]
                );
            }
        }
    }
}

/// J1 by its power series (|x| ≤ 1 here: 20 terms are exact to rounding).
fn bessel_j1(x: f64) -> f64 {
    let mut term = x / 2.0;
    let mut sum = term;
    for k in 1..20 {
        term *= -(x * x / 4.0) / (k as f64 * (k as f64 + 1.0));
        sum += term;
    }
    sum
}

/// The OpenFOAM case's flapping plate (φ0 = 0: q1 = q2 = A sin ωt, D = 0.09 m, h ∈ [0.034, 0.174]
/// m, ρ = 1000 kg/m³): the drag's mean heave vanishes by symmetry, and the added mass's is
/// `C_a ρ (π/4) D² (h_max² − h_min²)/2 · mean(q̈ sin q) = −C_a ρ (π/4) D² (h_max² − h_min²)/2 · ω² A
/// J1(A)` (mean(sin θ sin(A sin θ)) = J1(A)): about −0.48 N per unit C_a at A = 30°, f = 1 Hz.
#[test]
fn flapping_plate_mean_heave_matches_the_bessel_closed_form() {
    let membrane = membrane(0.09, 0.034, 0.174);
    let (amplitude_deg, frequency) = (30.0_f64, 1.0);
    let amplitude = amplitude_deg.to_radians();
    let omega = TAU * frequency;
    let mut params = FinParams::paper(2);
    params.membranes = vec![membrane];
    params.fluid = FluidParams { density_kg_m3: 1000.0, drag_coefficient: 2.7, ..fluid(SurfaceElement::Exact, 1.0) };
    let fin = Fin::new(params).unwrap();
    let wave = TravelingWave::from_degrees(amplitude_deg, frequency, 0.0);
    let samples = 256;
    let mut out = FinOutput::new(2);
    let mut mean_heave = 0.0;
    for j in 0..samples {
        let t = j as f64 / (samples as f64 * frequency);
        let m: Vec<_> = (0..2).map(|i| wave.ray_motion(i, t)).collect();
        let angles = [m[0].angle_rad, m[1].angle_rad];
        let rates = [m[0].rate_rad_s, m[1].rate_rad_s];
        let accelerations = [m[0].acceleration_rad_s2, m[1].acceleration_rad_s2];
        fin.inverse_dynamics(&FinState::clamped(&angles, &rates, &accelerations), &mut out);
        mean_heave += out.force_n[0] / samples as f64;
    }
    let expected =
        -1000.0 * FRAC_PI_4 * membrane.spacing_m.powi(2) * (membrane.h_max_m.powi(2) - membrane.h_min_m.powi(2)) / 2.0
            * omega
            * omega
            * amplitude
            * bessel_j1(amplitude);
    println!("flapping plate mean heave: {mean_heave:.6} N (closed form {expected:.6} N)");
    assert!((mean_heave - expected).abs() <= 1e-9 * expected.abs(), "{mean_heave} vs {expected}");
    assert!((-0.49..-0.47).contains(&expected), "the issue's estimate, about −0.48 N: {expected}");
}

/// The surge acceleration enters Fz as `−m_a q̈0` with [`TwoRayUnit::surge_added_mass_kg`], and the
/// reference (which integrates q̈0 like every other acceleration) agrees with m_a.
#[test]
fn surge_added_mass_is_the_surge_force_per_surge_acceleration() {
    let membrane = membrane(0.09, 0.034, 0.174);
    for element in [SurfaceElement::Exact, SurfaceElement::Paper] {
        let unit = TwoRayUnit::new(membrane, fluid(element, 1.0)).unwrap();
        for separation in [0.0, 0.2, -0.9, 1.4] {
            let still = UnitState { angles_rad: [0.1 + separation, 0.1], ..UnitState::default() };
            let surging = UnitState { surge_acceleration_m_s2: 1.0, ..still };
            let reference = reference_added_mass(&membrane, &fluid(element, 1.0), &surging, 1e-13)[2];
            let mass = unit.surge_added_mass_kg(separation);
            let difference = unit.forces(&surging).force_n[2] - unit.forces(&still).force_n[2];
            assert!(
                (difference + mass).abs() <= 1e-12 * mass.max(1e-6),
                "{element:?}, {separation}: {difference} vs −{mass}"
            );
            assert!(
                (reference + mass).abs() <= 1e-10 * mass.max(1e-6),
                "{element:?}, {separation}: reference {reference} vs −{mass}"
            );
            assert!(mass >= 0.0);
        }
    }
}
