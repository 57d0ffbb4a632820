//! End-to-end tests of `finopt replay`, run in temporary directories.

use finopt_problems::Problem;
use finopt_rig::replay::{AngleUnit, SyntheticRun, synthetic_run};
use serde_json::Value;
use std::path::Path;

mod common;
use common::{finopt_err, finopt_ok, path, problem};

const TRUE_DRAG: f64 = 2.8;

/// A synthetic 1 kHz log of the rig_d7 fin (C_n = 2.8, CPG-like 2.5 s start-up, noisy angles in
/// degrees and noisy thrust), written to `dir/name`.
fn synthetic_log(dir: &Path, name: &str) -> String {
    let fin = Problem::from_path(problem("rig_d7")).unwrap().fin;
    let settings = SyntheticRun {
        frequency_hz: 1.6,
        duration_s: 7.5,
        drag_coefficient: TRUE_DRAG,
        seed: 42,
        ..SyntheticRun::default()
    };
    let run = synthetic_run(&fin, &settings).unwrap();
    let file = path(dir, name);
    std::fs::write(&file, run.to_csv(AngleUnit::Deg)).unwrap();
    file
}

#[test]
fn replays_a_synthetic_log_and_recovers_the_drag_coefficient() {
    let dir = tempfile::tempdir().unwrap();
    let log = synthetic_log(dir.path(), "log.csv");
    let (out, json, svg) = (path(dir.path(), "pred.csv"), path(dir.path(), "fit.json"), path(dir.path(), "fit.svg"));
    let stdout = finopt_ok(&[
        "replay",
        &log,
        "--problem",
        &problem("rig_d7"),
        "--cutoff-hz",
        "10",
        "--order",
        "4",
        "--out",
        &out,
        "--json",
        &json,
        "--plot",
        &svg,
    ]);
    assert!(stdout.contains("C_n = "), "{stdout}");

    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,Fz_measured_N,Fz_predicted_N,tau1_Nm,tau2_Nm"
    );
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 7501);
    assert!(rows.iter().all(|r| r.len() == 9 && r.iter().all(|v| v.is_finite())));

    let fit: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let drag = fit["drag_coefficient"].as_f64().unwrap();
    assert!((drag - TRUE_DRAG).abs() / TRUE_DRAG < 0.02, "fitted C_n = {drag}, truth {TRUE_DRAG}");
    for key in ["r_squared", "rmse_N", "mean_thrust_measured_N", "mean_thrust_predicted_N", "cutoff_hz"] {
        assert!(fit[key].as_f64().is_some_and(f64::is_finite), "{key}: {}", fit[key]);
    }
    assert!(fit["r_squared"].as_f64().unwrap() > 0.9, "{fit}");
    assert_eq!(fit["order"].as_u64(), Some(4));
    assert_eq!(fit["samples"].as_u64(), Some(7501));
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("predicted"), "{}", &plot[..plot.len().min(200)]);
}

#[test]
fn bad_logs_exit_2_naming_the_line_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "pred.csv");
    let json = path(dir.path(), "fit.json");
    let p = problem("rig_d7");

    // Non-monotonic time on line 5 of an otherwise good log.
    let log = synthetic_log(dir.path(), "log.csv");
    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines.swap(3, 4); // lines 4 and 5 of the file
    let bad = path(dir.path(), "bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let stderr = finopt_err(&["replay", &bad, "--problem", &p, "--out", &out, "--json", &json]);
    assert!(stderr.contains("bad.csv: line 5, column `t_s`: time is not increasing"), "{stderr}");

    // NaN, cutoff at Nyquist, too few samples, missing column.
    let nan = path(dir.path(), "nan.csv");
    std::fs::write(&nan, "t_s,q1_deg,q2_deg,Fz_N\n0,0,0,0\n0.001,1,NaN,0\n").unwrap();
    let stderr = finopt_err(&["replay", &nan, "--problem", &p, "--out", &out]);
    assert!(stderr.contains("nan.csv: line 3, column `q2_deg`: NaN"), "{stderr}");
    let stderr = finopt_err(&["replay", &log, "--problem", &p, "--cutoff-hz", "500", "--out", &out]);
    assert!(stderr.contains("--cutoff-hz: 500 Hz must be below the Nyquist frequency"), "{stderr}");
    let short = path(dir.path(), "short.csv");
    std::fs::write(&short, text.lines().take(40).collect::<Vec<_>>().join("\n")).unwrap();
    let stderr = finopt_err(&["replay", &short, "--problem", &p, "--out", &out]);
    assert!(stderr.contains("too few samples: 39") && stderr.contains("needs at least 101"), "{stderr}");
    let missing = path(dir.path(), "missing.csv");
    std::fs::write(&missing, "time,q1_deg,q2_deg\n0,0,0\n").unwrap();
    let stderr = finopt_err(&["replay", &missing, "--problem", &p, "--out", &out]);
    assert!(stderr.contains("missing.csv: line 1 (header): missing column `t_s`"), "{stderr}");

    let mut left: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    left.sort();
    assert_eq!(left, ["bad.csv", "log.csv", "missing.csv", "nan.csv", "short.csv"], "no output, no temporary file");
}

#[test]
fn the_shipped_log_replays_to_its_files_drag_coefficient() {
    let dir = tempfile::tempdir().unwrap();
    let log = path(Path::new(env!("CARGO_MANIFEST_DIR")), "examples/rig_log.csv");
    let (out, json) = (path(dir.path(), "pred.csv"), path(dir.path(), "fit.json"));
    let stdout = finopt_ok(&["replay", &log, "--problem", &problem("rig_d7"), "--out", &out, "--json", &json]);
    assert!(stdout.trim_end().ends_with(&format!("wrote {out}, {json}")), "{stdout}");
    let fit: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let drag = fit["drag_coefficient"].as_f64().unwrap();
    // The log is an export of rig_d7 (C_n = 2.8) with noise: the fit finds it through the noise.
    assert!((drag - TRUE_DRAG).abs() / TRUE_DRAG < 0.01, "fitted C_n = {drag}, the file's {TRUE_DRAG}");
    assert!(fit["r_squared"].as_f64().unwrap() > 0.99, "{fit}");
}
