//! Criterion benchmarks of the model's hot paths (single thread).
//!
//! Targets: one two-ray unit, all outputs ≤ 1.5 µs; with first derivatives ≤ 6 µs; with the
//! added mass (C_a = 1) ≤ 1.3× the same evaluation without; mean thrust of a two-ray gait at 64
//! samples ≤ 100 µs.

use criterion::{Criterion, criterion_group, criterion_main};
use finopt_model::{
    Fin, FinOutput, FinParams, FinState, FluidParams, MembraneParams, TravelingWave, TwoRayUnit, UnitState,
};
use std::hint::black_box;

/// States along one period of the paper's moderate gait (A = 30°, f = 2 Hz, φ0 = 60°).
fn paper_states(count: usize) -> Vec<UnitState> {
    let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
    (0..count)
        .map(|j| {
            let t = j as f64 / (count as f64 * wave.frequency_hz);
            let (m1, m2) = (wave.ray_motion(0, t), wave.ray_motion(1, t));
            UnitState {
                surge_velocity_m_s: 0.0,
                angles_rad: [m1.angle_rad, m2.angle_rad],
                rates_rad_s: [m1.rate_rad_s, m2.rate_rad_s],
                accelerations_rad_s2: [m1.acceleration_rad_s2, m2.acceleration_rad_s2],
                surge_acceleration_m_s2: 0.0,
            }
        })
        .collect()
}

fn mean_thrust(fin: &Fin, wave: &TravelingWave, samples: usize, out: &mut FinOutput) -> f64 {
    let mut angles = [0.0; 2];
    let mut rates = [0.0; 2];
    let mut accelerations = [0.0; 2];
    let mut sum = 0.0;
    for j in 0..samples {
        let t = j as f64 / (samples as f64 * wave.frequency_hz);
        for ray in 0..2 {
            let m = wave.ray_motion(ray, t);
            angles[ray] = m.angle_rad;
            rates[ray] = m.rate_rad_s;
            accelerations[ray] = m.acceleration_rad_s2;
        }
        let state = FinState {
            surge_velocity_m_s: 0.0,
            angles_rad: &angles,
            rates_rad_s: &rates,
            accelerations_rad_s2: &accelerations,
        };
        fin.inverse_dynamics(&state, out);
        sum += out.force_n[2];
    }
    sum / samples as f64
}

/// The unit's three evaluations without added mass (the paper's model, C_a = 0) and with it
/// (C_a = 1), side by side: `…_added_mass` is the cost with the added mass.
fn unit_benches(c: &mut Criterion) {
    let paper = TwoRayUnit::new(MembraneParams::paper(), FluidParams::paper()).unwrap();
    let with_added_mass =
        TwoRayUnit::new(MembraneParams::paper(), FluidParams { added_mass_coefficient: 1.0, ..FluidParams::paper() })
            .unwrap();
    for (suffix, unit) in [("", &paper), ("_added_mass", &with_added_mass)] {
        unit_bench(c, unit, suffix);
    }
}

fn unit_bench(c: &mut Criterion, unit: &TwoRayUnit, suffix: &str) {
    let states = paper_states(64);
    let count = states.len() as u32;
    let mut per_state = |name: &str, evaluate: &dyn Fn(&UnitState)| {
        let name = format!("{name}{suffix}");
        c.bench_function(&name, |b| {
            b.iter_custom(|iters| {
                let start = std::time::Instant::now();
                for _ in 0..iters {
                    for s in &states {
                        evaluate(black_box(s));
                    }
                }
                start.elapsed() / count
            })
        });
    };
    per_state("unit_forces_per_state", &|s| {
        black_box(unit.forces(s));
    });
    per_state("unit_forces_with_jacobian_per_state", &|s| {
        black_box(unit.forces_with_jacobian(s));
    });
    per_state("unit_forces_with_hessian_per_state", &|s| {
        black_box(unit.forces_with_hessian(s));
    });
}

fn gait_benches(c: &mut Criterion) {
    let fin = Fin::new(FinParams::paper(2)).unwrap();
    let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
    let mut out = FinOutput::new(2);
    c.bench_function("two_ray_mean_thrust_64_samples", |b| {
        b.iter(|| black_box(mean_thrust(&fin, black_box(&wave), 64, &mut out)))
    });
}

criterion_group!(benches, unit_benches, gait_benches);
criterion_main!(benches);
