//! `finopt calibrate` end to end on the shipped CFD data: the calibrated problem chains into
//! `check` and `optimize`, disagreeing sources and bad data write nothing.

mod common;

use common::{assert_untouched, finopt, finopt_err, finopt_ok, listing, path, read_json};
use std::path::Path;

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cfd").join(name).display().to_string()
}

#[test]
fn calibrating_on_the_openfoam_run_writes_a_problem_that_chains() {
    let dir = tempfile::tempdir().unwrap();
    let (out, json, svg) = (path(dir.path(), "cal.toml"), path(dir.path(), "cal.json"), path(dir.path(), "cal.svg"));
    let stdout = finopt_ok(&[
        "calibrate",
        &data("cfd_openfoam_phi0.toml"),
        &data("openfoam_two_ray_phi0.csv"),
        "--out",
        &out,
        "--json",
        &json,
        "--plot",
        &svg,
    ]);
    assert!(stdout.contains("fluid.drag_coefficient") && stdout.contains("95 % interval"), "{stdout}");
    assert!(stdout.contains("Fx_heave_N") && stdout.contains("(scanned)"), "{stdout}");
    let report = read_json(&json);
    for key in ["problem", "coefficients", "equations", "degrees_of_freedom", "datasets", "disagreements", "provenance"]
    {
        assert!(report.get(key).is_some(), "report lacks {key}");
    }
    let heave = &report["datasets"][0]["series"][0];
    assert_eq!(heave["column"], "Fx_heave_N");
    assert!(heave["after"]["nrmse_percent"].as_f64().unwrap() <= 13.0, "{heave}");
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    // The calibrated file reads as a problem with the fitted values.
    let c_n = report["coefficients"][0]["value"].as_f64().unwrap();
    let stdout = finopt_ok(&["check", &out]);
    assert!(stdout.contains(&format!("Cn = {}", finopt_numerics::display::num(c_n))), "{stdout}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("# 95 % intervals of the calibration"), "{text}");
}

#[test]
fn disagreeing_sources_and_bad_data_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "cal.toml");
    let json = path(dir.path(), "cal.json");
    let before = listing(dir.path());
    let run = finopt(&[
        "calibrate",
        &data("cfd_openfoam_phi0.toml"),
        &data("openfoam_two_ray_phi0.csv"),
        &data("comsol_two_ray_mean_thrust.csv"),
        "--out",
        &out,
        "--json",
        &json,
    ]);
    assert_eq!(run.status.code(), Some(2));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stdout.contains("disagreement: drag_coefficient"), "{stdout}");
    assert!(stderr.starts_with("error: the datasets disagree") && stderr.contains("nothing written"), "{stderr}");
    assert_untouched(dir.path(), &before);

    let bad = path(dir.path(), "bad.csv");
    std::fs::write(&bad, "time_s,Fx_heave_N\n0,1\n0.1,2\n0.2,x\n").unwrap();
    let err = finopt_err(&["calibrate", &data("cfd_openfoam_phi0.toml"), &bad, "--out", &out]);
    assert!(err.contains("bad.csv: line 4, column `Fx_heave_N`: `x` is not a number"), "{err}");
    let err = finopt_err(&["calibrate", &data("cfd_openfoam_phi0.toml"), &bad, "--fit", "drag", "--out", &out]);
    assert!(err.contains("--fit: unknown coefficient `drag`"), "{err}");
    assert!(!Path::new(&out).exists());
}
