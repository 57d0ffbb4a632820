//! Families never lose to the traveling sine they contain: the optimize driver solves that
//! first and, when the problem's own starts end below it, runs from its optimum lifted exactly,
//! so on every shipped problem
//! whose family contains it the result is at least the traveling sine's optimum (verified at
//! every instant) — here checked against a traveling-sine solve made independently in the test.

use finopt_problems::Problem;
use finopt_problems::gait::{GaitFamily, GaitLayout};
use finopt_problems::optimization::OptimizationProblem;
use finopt_solvers::NoObserver;
use finopt_solvers::optimize::{OptimizeSettings, optimize};

fn load(name: &str) -> OptimizationProblem {
    let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Problem::from_path(path).unwrap().optimization.unwrap()
}

/// The traveling sine of `problem`'s fin and limits, built here: (A, φ0) in [0, 60°] × [0, 180°].
fn traveling_sine(problem: &OptimizationProblem) -> OptimizationProblem {
    let mut small = problem.clone();
    small.layout = GaitLayout { family: GaitFamily::TravelingSine, ..problem.layout.clone() };
    small.variable_names = vec!["amplitude_deg".into(), "phase_deg".into()];
    small.lower = vec![0.0, 0.0];
    small.upper = vec![60.0, 180.0];
    small.start = vec![30.0, 45.0];
    if problem.layout.frequency_is_parameter {
        let k = problem.variable_count() - 1;
        small.variable_names.push("frequency_hz".into());
        small.lower.push(problem.lower[k]);
        small.upper.push(problem.upper[k]);
        small.start.push(problem.start[k]);
    }
    small
}

#[test]
fn no_shipped_family_ends_below_the_traveling_sine_it_contains() {
    for name in ["eight_ray_fourier", "sixteen_ray_wave_shape", "rig_d7_servo", "rig_d9_servo_fourier"] {
        let problem = load(name);
        let settings = OptimizeSettings::builder().starts(1).build().unwrap();
        let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
        assert!(result.verified_feasible(), "{name}");
        let contained = result.contained_start.as_ref().unwrap_or_else(|| panic!("{name}: a contained start"));
        assert!(["traveling-sine", "per-ray-sine"].contains(&contained.family), "{name}: {}", contained.family);
        assert!(result.objective >= contained.objective, "{name}: {} < {}", result.objective, contained.objective);
        // An independent traveling-sine solve (its own bounds, no lifting) is no better.
        let sine = optimize(&traveling_sine(&problem), &settings, &mut NoObserver).unwrap();
        let inside = problem.contained_traveling_sine().unwrap();
        let lifts = (0..2).all(|k| sine.x()[k] >= inside.lower[k] && sine.x()[k] <= inside.upper[k]);
        if sine.verified_feasible() && lifts {
            let tolerance = 1e-6 * sine.objective.abs();
            assert!(
                result.objective >= sine.objective - tolerance,
                "{name}: {} < sine {}",
                result.objective,
                sine.objective
            );
        }
        // Without the contained start the problem's start alone is run.
        let alone = OptimizeSettings::builder().starts(1).contained_start(false).build().unwrap();
        assert!(optimize(&problem, &alone, &mut NoObserver).unwrap().contained_start.is_none());
    }
}

/// The shipped studies' base problem file (the paper fin at 2 Hz, a traveling sine, 2 rays).
fn study_base() -> String {
    let path = format!("{}/../../problems/studies/fin_2hz.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).unwrap()
}

/// `text` (a study base) with the study's Fourier family: K = 2 per ray, coefficients in ±45°.
fn fourier_cell(text: &str) -> String {
    let cell = text
        .replace("family = \"traveling-sine\"", "family = \"fourier\"\nharmonics = 2")
        .replace("amplitude_deg = [0.0, 45.0]\nphase_deg = [0.0, 180.0]", "coefficient_deg = [-45.0, 45.0]");
    assert!(cell.contains("coefficient_deg") && cell.contains("harmonics = 2"));
    cell
}

/// A cell of the shipped study that ended at 5.26 N, below its traveling sine's 12.56 N (16 rays,
/// D = 0.06 m, 0.5 N m, a 2-harmonic Fourier series per ray): now at least the sine.
#[test]
fn the_study_cell_that_lost_to_its_sine_no_longer_does() {
    let cell = fourier_cell(
        &study_base().replace("ray_count = 2", "ray_count = 16").replace("spacing_m = 0.08", "spacing_m = 0.06"),
    );
    let problem = Problem::from_toml_str(&cell, "cell.toml", "cell").unwrap().optimization.unwrap();
    let settings = OptimizeSettings::builder().build().unwrap();
    let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
    let contained = result.contained_start.as_ref().unwrap();
    assert!(contained.objective > 12.0, "the sine reaches {}", contained.objective);
    assert!(result.verified_feasible() && result.objective >= contained.objective, "{} N", result.objective);
}

/// A Fourier series of K harmonics holds the per-ray sine at k f for every k ≤ K. The study cell
/// of 2 rays, D = 0.08 m, 0.5 N m (Fourier K = 2 at 2 Hz) has its best gait there: a per-ray sine
/// at 4 Hz, which 7 of 8 of the problem's own starts miss (they end at 1.138 N, the 2 Hz branch).
/// The result is at least the per-ray sine at 4 Hz solved here independently, from its own problem
/// file (32 samples per period at 4 Hz are the cell's 64 at 2 Hz).
#[test]
fn a_fourier_series_never_loses_to_the_per_ray_sine_at_a_harmonic() {
    let text = study_base();
    let cell = fourier_cell(&text);
    let problem = Problem::from_toml_str(&cell, "cell.toml", "cell").unwrap().optimization.unwrap();
    let settings = OptimizeSettings::builder().build().unwrap();
    let result = optimize(&problem, &settings, &mut NoObserver).unwrap();
    assert!(result.verified_feasible());

    let per_ray = text
        .replace("family = \"traveling-sine\"", "family = \"per-ray-sine\"")
        .replace("frequency_hz = 2.0", "frequency_hz = 4.0")
        .replace("samples_per_period = 64", "samples_per_period = 32")
        .replace("phase_deg = [0.0, 180.0]", "phase_deg = [-360.0, 360.0]");
    assert!(per_ray.contains("frequency_hz = 4.0") && per_ray.contains("[-360.0, 360.0]"));
    let per_ray = Problem::from_toml_str(&per_ray, "per_ray.toml", "per_ray").unwrap().optimization.unwrap();
    let alone = OptimizeSettings::builder().contained_start(false).build().unwrap();
    let sine = optimize(&per_ray, &alone, &mut NoObserver).unwrap();
    assert!(sine.verified_feasible() && sine.objective > 2.0, "per-ray sine at 4 Hz: {} N", sine.objective);
    assert!(
        result.objective >= sine.objective - 1e-6 * sine.objective,
        "Fourier {} N < per-ray sine at 4 Hz {} N",
        result.objective,
        sine.objective
    );
    let contained = result.contained_start.as_ref().unwrap();
    assert_eq!((contained.family, contained.harmonic), ("per-ray-sine", 2));
}
