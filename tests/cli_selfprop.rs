//! `finopt selfprop`: self-propulsion of the rig_d7 prototype fin with the surge joint free.

use std::path::Path;

mod common;
use common::{assert_keys, finopt, problem};

fn rig_d7() -> String {
    problem("rig_d7")
}

fn gait_flags() -> [&'static str; 8] {
    ["--amplitude-deg", "30", "--frequency-hz", "1.6", "--phase-deg", "60", "--duration-s", "20"]
}

fn run_ok(extra: &[&str], dir: &Path) -> (Vec<Vec<f64>>, String, serde_json::Value) {
    let csv = dir.join("run.csv").display().to_string();
    let json = dir.join("summary.json").display().to_string();
    let svg = dir.join("run.svg").display().to_string();
    let problem = rig_d7();
    let mut args = vec!["selfprop", problem.as_str()];
    args.extend(gait_flags());
    args.extend(extra);
    args.extend(["--out", &csv, "--json", &json, "--plot", &svg]);
    let output = finopt(&args);
    assert!(output.status.success(), "stderr: {}", String::from_utf8_lossy(&output.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    let summary = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    (rows, header, summary)
}

#[test]
fn rig_d7_self_propels_forward() {
    let dir = tempfile::tempdir().unwrap();
    let (rows, header, summary) = run_ok(&[], dir.path());
    assert_eq!(header, "t_s,q0_m,qd0_m_s,Fz_N,resistance_N");
    assert_eq!(rows.first().unwrap()[..3], [0.0, 0.0, 0.0]);
    assert_eq!(rows.last().unwrap()[0], 20.0);
    assert_keys(&summary, "steady_speed_m_s time_to_95_s mean_thrust_N distance_m");
    for key in ["steady_speed_m_s", "time_to_95_s", "mean_thrust_N", "distance_m"] {
        assert!(summary[key].is_f64(), "{key}: {summary}");
    }
    // No rail friction and no body drag: the fin's own drag limits the speed below the wave
    // speed f λ = 1.6 Hz × 0.07 m × 360°/60° = 0.672 m/s.
    let speed = summary["steady_speed_m_s"].as_f64().unwrap();
    assert!(speed > 0.3 && speed < 0.672, "{summary}");
    let distance = summary["distance_m"].as_f64().unwrap();
    assert_eq!(distance, rows.last().unwrap()[1]);

    // With a body drag ½ρ C_d A v|v| (C_d = 1, A = 0.01 m²) the speed is the paper's order (≈ 0.3 m/s)
    // and the mean thrust balances the mean resistance.
    let (_, _, summary) = run_ok(&["--body-drag-coefficient", "1", "--body-area-m2", "0.01"], dir.path());
    let speed = summary["steady_speed_m_s"].as_f64().unwrap();
    assert!(speed > 0.1 && speed < 0.5, "{summary}");
    assert_eq!(summary["steady_converged"], true);
    let thrust = summary["mean_thrust_N"].as_f64().unwrap();
    let resistance = summary["mean_resistance_N"].as_f64().unwrap();
    assert!((thrust - resistance).abs() < 1e-3 * thrust, "{summary}");
}

#[test]
fn bad_flags_exit_2_naming_the_flag_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv").display().to_string();
    let problem = rig_d7();
    for (flag, value) in [("--duration-s", "-1"), ("--output-interval-s", "0"), ("--frequency-hz", "0")] {
        let output = finopt(&["selfprop", &problem, flag, value, "--out", &csv]);
        assert_eq!(output.status.code(), Some(2), "{flag}");
        assert!(
            String::from_utf8_lossy(&output.stderr).contains(flag),
            "{flag}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let output =
        finopt(&["selfprop", &problem, "--body-drag-coefficient", "-1", "--body-area-m2", "0.01", "--out", &csv]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--body-drag-coefficient"));
    assert!(!Path::new(&csv).exists());
}

#[test]
fn quiet_prints_nothing_and_the_report_says_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("q.csv").display().to_string();
    let problem = rig_d7();
    let mut args = vec!["selfprop", problem.as_str()];
    args.extend(["--amplitude-deg", "30", "--frequency-hz", "1.6", "--phase-deg", "60", "--duration-s", "2"]);
    args.extend(["--out", &csv]);
    let loud = finopt(&args);
    assert!(String::from_utf8_lossy(&loud.stdout).contains(&format!("wrote {csv}")));
    args.push("--quiet");
    let quiet = finopt(&args);
    assert!(quiet.status.success() && quiet.stdout.is_empty(), "{}", String::from_utf8_lossy(&quiet.stdout));
}
