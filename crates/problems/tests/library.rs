//! Every shipped problem file parses, validates and builds a fin.

use finopt_problems::Problem;
use std::path::PathBuf;

fn problems_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../problems")
}

#[test]
fn every_shipped_problem_loads() {
    let mut count = 0;
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) == Some("toml") {
            let problem = Problem::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            problem.build_fin().unwrap();
            count += 1;
        }
    }
    assert!(count >= 4, "expected the shipped problem library, found {count} files");
}

#[test]
fn two_ray_paper_is_the_papers_simulation_fin() {
    let problem = Problem::from_path(problems_dir().join("two_ray_paper.toml")).unwrap();
    assert_eq!(problem.fin, finopt_model::FinParams::paper(2));
}

#[test]
fn rig_files_use_the_corrected_membrane_stiffness() {
    for (file, spacing) in [("rig_d7.toml", 0.07), ("rig_d9.toml", 0.09)] {
        let problem = Problem::from_path(problems_dir().join(file)).unwrap();
        let membrane = problem.fin.membranes[0];
        // E = 1.3 MPa (not GPa) times ζ = 0.275 mm.
        assert!((membrane.stiffness_n_m - 1.3e6 * 0.275e-3).abs() < 1e-9);
        assert!((membrane.spacing_m - spacing).abs() < 1e-12);
        assert_eq!((membrane.h_min_m, membrane.h_max_m), (0.034, 0.174));
        assert_eq!(problem.fin.carriage.mass_kg, 2.42);
    }
}

#[test]
fn eight_ray_chains_the_paper_unit() {
    let problem = Problem::from_path(problems_dir().join("eight_ray.toml")).unwrap();
    assert_eq!(problem.fin, finopt_model::FinParams::paper(8));
}
