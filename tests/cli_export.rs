//! End-to-end tests of `finopt export`, run in temporary directories.

use serde_json::Value;
use std::path::Path;

mod common;
use common::{finopt_err, finopt_ok, paper_model_problem, path, problem};

fn sine_gait(dir: &Path, amplitude_deg: f64) -> String {
    let gait = path(dir, &format!("gait_{amplitude_deg}.json"));
    let text = format!(
        r#"{{ "family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
             "parameters": {{ "amplitude_deg": {amplitude_deg}, "phase_deg": 60.0 }} }}"#
    );
    std::fs::write(&gait, text).unwrap();
    gait
}

/// The arguments `export GAIT --problem PROBLEM EXTRA… --out OUT`.
fn export_args<'a>(gait: &'a str, problem: &'a str, extra: &[&'a str], out: &'a str) -> Vec<&'a str> {
    let mut args = vec!["export", gait, "--problem", problem];
    args.extend(extra);
    args.extend(["--out", out]);
    args
}

fn parse_rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect()
}

#[test]
fn exports_a_low_amplitude_sine_as_csv() {
    let dir = tempfile::tempdir().unwrap();
    let gait = sine_gait(dir.path(), 10.0);
    let out = path(dir.path(), "table.csv");
    let p = problem("two_ray_torque_limited");
    let steady_flags = ["--rate-hz", "50", "--periods", "2", "--ramp-s"];
    let stdout = finopt_ok(&export_args(&gait, &p, &[&steady_flags[..], &["0.5"]].concat(), &out));
    assert!(stdout.contains("exported 101 rows"), "{stdout}");
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,tau1_Nm,tau2_Nm,Fz_N");
    let rows = parse_rows(&csv);
    // Duration 2 · 0.5 s + 2 periods / 2 Hz = 2 s at 50 Hz: round(2 · 50) + 1 rows.
    assert_eq!(rows.len(), 101);
    let (first, last) = (&rows[0], &rows[100]);
    assert_eq!(first[0], 0.0);
    assert_eq!(last[0], 2.0);
    for column in 1..=4 {
        assert_eq!(first[column], 0.0, "first row column {column}");
        assert_eq!(last[column], 0.0, "last row column {column}");
    }
    // Mid-export the amplitude is reached.
    let peak = rows.iter().map(|r| r[1].abs()).fold(0.0, f64::max);
    assert!((peak - 10.0_f64.to_radians()).abs() < 1e-3, "{peak}");

    // No ramps: exactly periods · rate / f rows from t = 0.
    let out0 = path(dir.path(), "steady.csv");
    finopt_ok(&export_args(&gait, &p, &[&steady_flags[..], &["0"]].concat(), &out0));
    let steady = parse_rows(&std::fs::read_to_string(&out0).unwrap());
    assert_eq!(steady.len(), 50);
    assert_eq!(steady[0][0], 0.0);
    assert!((steady[0][2] - (-(60.0_f64.to_radians())).sin() * 10.0_f64.to_radians()).abs() < 1e-12);

    // JSON with metadata.
    let json = path(dir.path(), "table.json");
    finopt_ok(&export_args(&gait, &p, &["--format", "json", "--units", "deg"], &json));
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["problem"], "two_ray_torque_limited");
    assert_eq!(doc["gait"]["family"], "traveling-sine");
    assert_eq!(
        (doc["rate_hz"].as_f64(), doc["periods"].as_u64(), doc["ramp_s"].as_f64()),
        (Some(100.0), Some(10), Some(2.5))
    );
    assert_eq!(doc["units"], "deg");
    assert_eq!(doc["rows"], 1001);
    assert!(doc["mean_thrust_N"].as_f64().unwrap() > 0.0);
    assert_eq!(doc["peak_torque_Nm"].as_array().unwrap().len(), 2);
    assert_eq!(doc["columns"]["q1_deg"].as_array().unwrap().len(), 1001);
    assert_eq!(doc["columns"]["t_s"][1000].as_f64(), Some(10.0));
}

#[test]
fn servo_units_write_integer_counts() {
    let dir = tempfile::tempdir().unwrap();
    let gait = sine_gait(dir.path(), 10.0);
    let out = path(dir.path(), "servo.csv");
    let p = problem("two_ray_torque_limited");
    let servo = ["--units", "servo", "--servo-direction", "1,-1", "--periods", "1", "--ramp-s", "0.5"];
    finopt_ok(&export_args(&gait, &p, &servo, &out));
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "t_s,q1_counts,q2_counts,qd1_deg_s,qd2_deg_s,tau1_Nm,tau2_Nm,Fz_N");
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        for c in &cells[1..3] {
            let v: i64 = c.parse().unwrap_or_else(|_| panic!("not an integer count: {c}"));
            // ±10° ↔ ±32 counts around 512.
            assert!((480..=544).contains(&v), "{v}");
        }
    }
    assert!(csv.lines().nth(1).unwrap().starts_with("0,512,512,"));

    let err = finopt_err(&export_args(&gait, &p, &["--units", "servo", "--servo-direction", "1,2"], &out));
    assert!(err.contains("--servo-direction"), "{err}");
    let err = finopt_err(&export_args(&gait, &p, &["--units", "servo", "--servo-centre", "1010"], &out));
    assert!(err.contains("servo") && err.contains("ray 1"), "{err}");
    assert!(err.contains("; check --servo-centre, --servo-counts and --servo-range-deg"), "{err}");
}

#[test]
fn a_gait_over_the_torque_limit_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let gait = sine_gait(dir.path(), 60.0);
    let out = path(dir.path(), "table.csv");
    let err = finopt_err(&export_args(&gait, &problem("two_ray_torque_limited"), &[], &out));
    assert!(err.contains("torque limit") && err.contains("ray ") && err.contains("t = "), "{err}");
    assert!(err.contains("> 0.5000"), "{err}");
    assert!(err.contains("exceeds the torque limit (limits.torque_nm) at t = ") && err.contains("|τ| = "), "{err}");
    assert!(!Path::new(&out).exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "only the gait file: {err}");
}

#[test]
fn bad_flags_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let gait = sine_gait(dir.path(), 10.0);
    let out = path(dir.path(), "t.csv");
    let p = problem("two_ray_torque_limited");
    for (flag, value) in [
        ("--rate-hz", "0"),
        ("--rate-hz", "NaN"),
        ("--periods", "0"),
        ("--ramp-s", "-1"),
        // Products that overflow: too many rows, not one all-zero row.
        ("--rate-hz", "2e307"),
        ("--ramp-s", "1e308"),
        ("--format", "xml"),
        ("--units", "furlongs"),
    ] {
        let err = finopt_err(&export_args(&gait, &p, &[flag, value], &out));
        assert!(err.contains(flag), "{flag} {value}: {err}");
        assert!(err.len() < 200, "readable numbers: {err}");
    }
    let err = finopt_err(&export_args(&gait, &problem("eight_ray"), &[], &out));
    assert!(err.contains("2 rays"), "{err}");
    assert!(!Path::new(&out).exists());
}

/// A traveling-sine gait file of two rays at 2 Hz.
fn sine(dir: &Path, name: &str, amplitude_deg: f64, phase_deg: f64) -> String {
    let gait = path(dir, name);
    let text = format!(
        r#"{{ "family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
             "parameters": {{ "amplitude_deg": {amplitude_deg}, "phase_deg": {phase_deg} }} }}"#
    );
    std::fs::write(&gait, text).unwrap();
    gait
}

/// `two_ray_torque_limited` with its `[limits]` replaced by `limits`.
fn with_limits(dir: &Path, name: &str, limits: &str) -> String {
    with_limits_of(&problem("two_ray_torque_limited"), dir, name, limits)
}

/// The problem file `source` with its `[limits]` replaced by `limits`.
fn with_limits_of(source: &str, dir: &Path, name: &str, limits: &str) -> String {
    let text = std::fs::read_to_string(source).unwrap();
    let text = text.replace("[limits]\ntorque_nm = 0.5", &format!("[limits]\n{limits}"));
    assert!(text.contains(limits));
    let file = path(dir, name);
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn a_torque_peak_between_rows_is_refused_and_the_continuous_optimum_exports() {
    let dir = tempfile::tempdir().unwrap();
    // The paper's model (no added mass), whose optima are known.
    let p = paper_model_problem(dir.path(), "two_ray_torque_limited");
    // The sampled optimum (A = 44.8629°, φ0 = 33.4613°, 64 samples) holds 0.5 N m at its samples
    // only to 3.6e-7 and at 100 Hz rows not at all (0.50072 N m); just below it (A = 44.862°) at
    // 128 Hz, whose rows are the 64 samples' phases, every row holds 0.5 N m …
    let sampled = sine(dir.path(), "sampled.json", 44.862, 33.4613);
    let rate = ["--rate-hz", "128"];
    let loose = with_limits_of(&p, dir.path(), "loose.toml", "torque_nm = 0.6");
    let out = path(dir.path(), "loose.csv");
    finopt_ok(&export_args(&sampled, &loose, &rate, &out));
    let rows = parse_rows(&std::fs::read_to_string(&out).unwrap());
    let row_peak = rows.iter().map(|r| r[5].abs().max(r[6].abs())).fold(0.0, f64::max);
    assert!(row_peak <= 0.5 * (1.0 + 1e-7), "{row_peak}");
    // … but between them the torque exceeds it: refused, nothing written.
    let out = path(dir.path(), "sampled.csv");
    let err = finopt_err(&export_args(&sampled, &p, &rate, &out));
    assert!(err.contains("exceeds the torque limit (limits.torque_nm)") && err.contains("(between rows)"), "{err}");
    assert!(err.contains(" N m (by 0.000") && err.contains(" %)") && !err.contains("by 0.0000 N m,"), "{err}");
    assert!(!Path::new(&out).exists());
    // The continuous optimum (A = 44.8801°, φ0 = 33.1345°; full digits: rounded to four decimals
    // it exceeds 0.5 N m by 1.7e-6) holds at every instant.
    let continuous = sine(dir.path(), "continuous.json", 44.88001462760133, 33.13466190777471);
    let out = path(dir.path(), "continuous.json.out");
    let stdout = finopt_ok(&export_args(&continuous, &p, &["--format", "json", "--rate-hz", "128"], &out));
    assert!(stdout.contains("limits checked at every instant: torque"), "{stdout}");
    let document: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(document["limits_checked"]["kinds"], serde_json::json!(["torque"]));
    assert_eq!(document["limits_checked"]["how"], "every-instant");
}

#[test]
fn servo_counts_are_checked_after_rounding() {
    let dir = tempfile::tempdir().unwrap();
    let p = with_limits(dir.path(), "angle.toml", "angle_deg = 44.9");
    let gait = sine(dir.path(), "gait.json", 44.85, 60.0);
    let out = path(dir.path(), "table.csv");
    let stdout = finopt_ok(&export_args(&gait, &p, &[], &out));
    assert!(stdout.contains("limits checked at every instant: angle"), "{stdout}");
    // At 200 Hz the rays' crests are rows: round(512 ± 44.85 · 1024/320) = 656 or 368 counts
    // command (656 − 512) · 320/1024 = 45° (or −45°).
    let servo = path(dir.path(), "servo.csv");
    let err = finopt_err(&export_args(&gait, &p, &["--units", "servo", "--rate-hz", "200"], &servo));
    assert!(
        err.contains("servo command exceeds the angle limit")
            && (err.contains("656 counts") || err.contains("368 counts")),
        "{err}"
    );
    assert!(err.contains("45.0000 deg > 44.9000 deg"), "{err}");
    assert!(!Path::new(&servo).exists());
    let none = with_limits(dir.path(), "none.toml", "");
    let stdout = finopt_ok(&export_args(&gait, &none, &["--units", "servo"], &servo));
    assert!(stdout.contains("limits checked: none (the problem has no [limits])"), "{stdout}");
}

#[test]
fn evaluate_calls_a_tiny_positive_margin_feasible() {
    let dir = tempfile::tempdir().unwrap();
    let p = with_limits(dir.path(), "angle.toml", "angle_deg = 30.0");
    for (amplitude, feasible) in [(30.0 * (1.0 + 5e-8), true), (30.0 * (1.0 + 1e-6), false)] {
        let gait = sine(dir.path(), &format!("gait_{feasible}.json"), amplitude, 60.0);
        let json = path(dir.path(), &format!("evaluation_{feasible}.json"));
        let stdout = finopt_ok(&["evaluate", &p, "--gait", &gait, "--json", &json]);
        assert!(stdout.contains("limits at every instant"), "{stdout}");
        assert!(stdout.contains(if feasible { "feasible: yes" } else { "feasible: no" }), "{stdout}");
        let record: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(record["feasible"], feasible);
        assert_eq!(record["limit_mode"], "continuous");
        let angle = &record["constraints"][0];
        assert_eq!((angle["kind"].as_str(), angle["satisfied"].as_bool()), (Some("angle"), Some(feasible)));
        let c = angle["worst_margin"].as_f64().unwrap();
        assert!(c > 0.0 && (c - (amplitude / 30.0 - 1.0)).abs() < 1e-12, "{c}");
        assert!((angle["value"].as_f64().unwrap().abs() - amplitude).abs() < 1e-9);
    }
}

/// With the added mass the ramps' rate terms weigh more: the C_a = 1 optimum of
/// two_ray_torque_limited (its torque limit active at every instant), ramped in to join the steady
/// periods at a torque peak, would exceed 0.5 N m by 1.2e-5 relative at the end of the ramp-in.
/// The export starts the gait's clock so that the joins fall where the torques are least: it
/// exports, every instant checked, and says where the gait's clock starts.
#[test]
fn a_torque_limited_optimum_with_added_mass_exports_with_its_ramps() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(problem("two_ray_torque_limited"))
        .unwrap()
        .replace("[fluid]\n", "[fluid]\nadded_mass_coefficient = 1.0\n");
    assert!(text.contains("added_mass_coefficient = 1.0"));
    let p = path(dir.path(), "added_mass.toml");
    std::fs::write(&p, text).unwrap();
    // The optimum at C_a = 1, full digits (finopt optimize on this file).
    let gait = sine(dir.path(), "optimum.json", 43.174575532203946, 35.2117022490293);
    let out = path(dir.path(), "table.json");
    let stdout = finopt_ok(&export_args(&gait, &p, &["--format", "json"], &out));
    assert!(stdout.contains("limits checked at every instant: torque"), "{stdout}");
    let document: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let offset = document["gait_time_offset_s"].as_f64().unwrap();
    assert!((0.0..0.5).contains(&offset), "{offset}");
}
