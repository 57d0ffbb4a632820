//! End-to-end tests of `finopt optimize` and `finopt bench` on the shipped problem files, run in
//! temporary directories.

use serde_json::Value;
use std::path::Path;

mod common;
#[allow(unused_imports)]
use common::{finopt, finopt_err, finopt_ok, paper_model_problem, path, problem};

fn read_json(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read json")).expect("valid json")
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn optimize_finds_the_known_torque_limited_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "r.json");
    let svg = path(dir.path(), "r.svg");
    // The paper's model (no added mass), whose optimum is known independently.
    let paper_model = paper_model_problem(dir.path(), "two_ray_torque_limited");
    let stdout = finopt_ok(&["optimize", &paper_model, "--out", &out, "--plot", &svg]);
    assert!(stdout.contains("sqp") && stdout.contains("converged") && stdout.contains("amplitude_deg"), "{stdout}");
    assert!(stdout.contains("verified"), "{stdout}");

    let r = read_json(&out);
    for key in [
        "gait",
        "problem",
        "solver",
        "status",
        "objective",
        "objective_unit",
        "mean_thrust_N",
        "mean_power_W",
        "peak_torque_Nm",
        "variables",
        "constraint_margins",
        "verification",
        "statistics",
        "history",
    ] {
        assert!(r.get(key).is_some(), "RESULT.json lacks {key}");
    }
    assert_eq!(r["status"], "converged");
    assert_eq!(r["solver"], "sqp");
    assert_eq!(r["objective_unit"], "N");
    let a = r["variables"]["amplitude_deg"].as_f64().unwrap();
    let phase = r["variables"]["phase_deg"].as_f64().unwrap();
    let thrust = r["mean_thrust_N"].as_f64().unwrap();
    // The optimum with the torque limit at every instant (the default; independent reference:
    // A = 44.8801°, φ0 = 33.1345°, 0.986959 N), checked by the located peaks at the 64 samples.
    assert!((a - 44.8801).abs() < 1e-3, "A = {a}");
    assert!((phase - 33.1345).abs() < 1e-3, "φ0 = {phase}");
    assert!(relative(thrust, 0.986959) < 1e-5, "mean thrust {thrust}");
    assert_eq!(r["constraint_margins"][0]["kind"], "torque");
    assert_eq!(r["verification"]["samples_per_period"], 64);
    assert!(!r["history"].as_array().unwrap().is_empty());
    assert!(r["statistics"]["wall_time_s"].as_f64().is_some());
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.contains("torques"), "an SVG");

    // The result is a gait file.
    let stdout = finopt_ok(&["evaluate", &problem("two_ray_torque_limited"), "--gait", &out]);
    let line = stdout.lines().find(|l| l.starts_with("mean thrust")).expect("mean thrust line");
    let value: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(relative(value, thrust) < 1e-6, "{line}");
    let csv = path(dir.path(), "s.csv");
    finopt_ok(&["simulate", &problem("two_ray_torque_limited"), "--gait", &out, "--out", &csv]);
    assert!(Path::new(&csv).exists());
}

#[test]
fn multistart_is_deterministic_for_a_seed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str| {
        let out = path(dir.path(), name);
        finopt_ok(&["optimize", &problem("two_ray_torque_limited"), "--starts", "3", "--seed", "7", "--out", &out]);
        read_json(&out)
    };
    let (a, b) = (run("a.json"), run("b.json"));
    assert_eq!(a["variables"], b["variables"]);
    assert_eq!(a["multistart"]["starts"], 3);
    assert_eq!(a["multistart"]["runs"].as_array().unwrap().len(), 3);
    assert!(a["multistart"]["success_count"].as_u64().unwrap() >= 1);
}

#[test]
fn other_solvers_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "nm.json");
    let args = ["optimize", &problem("two_ray_torque_limited"), "--solver", "nelder-mead", "--max-evals", "2000"];
    finopt_ok(&[&args[..], &["--out", &out]].concat());
    let r = read_json(&out);
    assert_eq!(r["solver"], "nelder-mead");
    assert!(r["statistics"]["evaluations"].as_u64().unwrap() <= 2000);
}

#[test]
fn the_default_holds_the_limits_at_every_instant_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "r.json");
    let stdout = finopt_ok(&["optimize", &problem("two_ray_torque_limited"), "--out", &out]);
    let verdict = stdout.lines().rev().nth(1).unwrap();
    assert!(
        verdict.starts_with("limits hold at every instant: worst torque 0.5000000 N m (limit 0.5 N m), ray 1, t = "),
        "{stdout}"
    );
    assert!(stdout.contains("dense check") && stdout.contains("4096 samples per period"), "{stdout}");
    assert!(stdout.contains("fine objective"), "{stdout}");
    let r = read_json(&out);
    assert_eq!(r["limits"], "continuous");
    let v = &r["verification"];
    assert_eq!(v["feasible"], true);
    assert!(v["violation"].as_f64().unwrap() <= 1e-7);
    assert!(v["dense_violation"].as_f64().unwrap() <= 1e-7);
    assert!(relative(v["worst_value"].as_f64().unwrap().abs(), 0.5) < 1e-6, "{v}");
    assert_eq!(v["worst_limit"].as_f64().unwrap(), 0.5);
    let change = v["fine_objective_change"].as_f64().unwrap();
    assert!(change.abs() < 1e-5, "{change}");

    // The old `--continuous` alias is gone: an unknown flag, naming what to use.
    let stderr = finopt_err(&["optimize", &problem("two_ray_torque_limited"), "--continuous", "--out", &out]);
    assert!(stderr.contains("--continuous"), "{stderr}");
}

#[test]
fn sampled_limits_give_the_sampled_optimum_and_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "s.json");
    let paper_model = paper_model_problem(dir.path(), "two_ray_torque_limited");
    let run = finopt(&["optimize", &paper_model, "--limits", "sampled", "--out", &out]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(3), "exceeds the limit between samples: {stdout}");
    let r = read_json(&out);
    assert_eq!(r["limits"], "sampled");
    let a = r["variables"]["amplitude_deg"].as_f64().unwrap();
    let phase = r["variables"]["phase_deg"].as_f64().unwrap();
    let thrust = r["mean_thrust_N"].as_f64().unwrap();
    assert!((a - 44.8629).abs() < 1e-3, "A = {a}");
    assert!((phase - 33.4613).abs() < 1e-3, "φ0 = {phase}");
    assert!(relative(thrust, 0.989870) < 1e-5, "mean thrust {thrust}");
    assert_eq!(r["verification"]["feasible"], false);
    let verdict = stdout.lines().rev().nth(1).unwrap();
    assert!(verdict.starts_with("limits enforced only at the 64 samples; between them they do NOT hold: torque exceeds 0.5 N m by 0.00089 N m (0.18 %) at ray 1"), "{stdout}");
    assert!(verdict.contains("dense check at 4096 samples per period"), "{verdict}");
}

#[test]
fn an_infeasible_problem_exits_3_and_still_writes_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(problem("two_ray_torque_limited")).unwrap();
    assert!(text.contains("torque_nm = 0.5\n"));
    let toml = path(dir.path(), "tiny.toml");
    assert!(text.contains("amplitude_deg = [0.0, 60.0]"));
    // (With A = 0 allowed the fin at rest would satisfy any torque limit.)
    let tiny = text
        .replace("torque_nm = 0.5\n", "torque_nm = 0.0001\n")
        .replace("amplitude_deg = [0.0, 60.0]", "amplitude_deg = [10.0, 60.0]");
    std::fs::write(&toml, tiny).unwrap();
    let out = path(dir.path(), "r.json");
    let run = finopt(&["optimize", &toml, "--starts", "1", "--out", &out]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert_eq!(run.status.code(), Some(3), "{stdout}");
    assert!(stdout.contains("limits do NOT hold at every instant: torque exceeds 0.0001 N m by"), "{stdout}");
    let r = read_json(&out);
    assert_eq!(r["status"], "infeasible");
    assert_eq!(r["verification"]["feasible"], false);
}

#[test]
fn optimize_errors_exit_2_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "r.json");
    let err = finopt_err(&["optimize", &problem("two_ray_torque_limited"), "--solver", "magic", "--out", &out]);
    assert!(err.contains("--solver") && err.contains("sqp"), "{err}");

    // A gait of another family that no traveling sine plays (unequal amplitudes) as the start.
    let gait = path(dir.path(), "g.json");
    std::fs::write(
        &gait,
        r#"{"family": "per-ray-sine", "ray_count": 2, "frequency_hz": 2,
            "parameters": {"ray1.amplitude_deg": 30, "ray2.amplitude_deg": 25, "ray2.phase_deg": 60}}"#,
    )
    .unwrap();
    let err = finopt_err(&["optimize", &problem("two_ray_torque_limited"), "--start", &gait, "--out", &out]);
    assert!(err.contains("--start") && err.contains("per-ray-sine") && err.contains("traveling-sine"), "{err}");

    let err = finopt_err(&["optimize", &problem("two_ray_paper"), "--out", &out]);
    assert!(err.contains("[optimize]"), "{err}");
    assert!(!Path::new(&out).exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "only the gait file");
}

#[test]
fn optimize_starts_from_a_gait_file() {
    let dir = tempfile::tempdir().unwrap();
    let gait = path(dir.path(), "g.json");
    std::fs::write(
        &gait,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2,
            "parameters": {"amplitude_deg": 40, "phase_deg": 40}}"#,
    )
    .unwrap();
    let out = path(dir.path(), "r.json");
    let paper_model = paper_model_problem(dir.path(), "two_ray_torque_limited");
    finopt_ok(&["optimize", &paper_model, "--start", &gait, "--out", &out]);
    let thrust = read_json(&out)["mean_thrust_N"].as_f64().unwrap();
    // The paper model's optimum with the torque limit at every instant (the default).
    assert!(relative(thrust, 0.986959) < 1e-5, "{thrust}");

    // Outside the bounds (A ≤ 60°).
    std::fs::write(
        &gait,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2,
            "parameters": {"amplitude_deg": 70, "phase_deg": 40}}"#,
    )
    .unwrap();
    let err = finopt_err(&["optimize", &problem("two_ray_torque_limited"), "--start", &gait, "--out", &out]);
    assert!(err.contains("--start") && err.contains("amplitude_deg"), "{err}");
}

#[test]
fn bench_writes_json_markdown_and_profile() {
    let dir = tempfile::tempdir().unwrap();
    let problems = dir.path().join("problems");
    std::fs::create_dir(&problems).unwrap();
    std::fs::copy(problem("two_ray_torque_limited"), problems.join("two_ray_torque_limited.toml")).unwrap();
    // A problem without [optimize] is skipped.
    std::fs::copy(problem("two_ray_paper"), problems.join("two_ray_paper.toml")).unwrap();
    let (out, md, svg) = (path(dir.path(), "b.json"), path(dir.path(), "b.md"), path(dir.path(), "p.svg"));
    let problems = problems.display().to_string();
    let stdout = finopt_ok(&[
        "bench",
        "--problems",
        &problems,
        "--solvers",
        "sqp,nelder-mead",
        "--repeats",
        "1",
        "--max-evals",
        "3000",
        "--out",
        &out,
        "--markdown",
        &md,
        "--plot",
        &svg,
    ]);
    assert!(stdout.contains("sqp") && stdout.contains("nelder-mead"), "{stdout}");
    let b = read_json(&out);
    assert_eq!(b["summaries"].as_array().unwrap().len(), 2);
    assert_eq!(b["runs"].as_array().unwrap().len(), 2);
    assert_eq!(b["profile"]["solvers"].as_array().unwrap().len(), 2);
    let markdown = std::fs::read_to_string(&md).unwrap();
    assert!(markdown.contains("| two_ray_torque_limited | sqp |"), "{markdown}");
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));

    let err = finopt_err(&["bench", "--problems", &problems, "--solvers", "sqp,magic", "--out", &out]);
    assert!(err.contains("--solvers"), "{err}");
}

#[test]
fn bench_scaling_rebuilds_the_fin_with_each_ray_count() {
    let dir = tempfile::tempdir().unwrap();
    let (out, md, svg) = (path(dir.path(), "s.json"), path(dir.path(), "s.md"), path(dir.path(), "s.svg"));
    let base = problem("eight_ray_fourier");
    let stdout =
        finopt_ok(&["bench", "--scaling", &base, "--rays", "2,3", "--out", &out, "--markdown", &md, "--plot", &svg]);
    assert!(stdout.contains("2 rays") && stdout.contains("3 rays"), "{stdout}");
    let s = read_json(&out);
    let rows = s["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (row, n) in rows.iter().zip([2u64, 3]) {
        assert_eq!(row["rays"], n);
        // K = 3 without offset: six coefficients per ray.
        assert_eq!(row["variables"], 6 * n);
        // Per sample two sides of n torques, n angles and n − 1 separations; M = 64.
        assert_eq!(row["constraint_rows"], 64 * 2 * (3 * n - 1));
        let nonzeros = row["jacobian_nonzeros"].as_u64().unwrap();
        assert!(nonzeros > 0 && nonzeros <= row["jacobian_dense_entries"].as_u64().unwrap());
        assert!(row["objective"].as_f64().unwrap() > 0.0);
    }
    assert!(std::fs::read_to_string(&md).unwrap().contains("| rays | variables |"));
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));

    let err = finopt_err(&["bench", "--scaling", &base, "--rays", "1", "--out", &out]);
    assert!(err.contains("--rays"), "{err}");
    assert_eq!(s["limits"], "continuous");

    // With the limits at the samples only: the same sizes, solved to a point that holds them.
    let sampled = path(dir.path(), "sampled.json");
    finopt_ok(&["bench", "--scaling", &base, "--rays", "2,3", "--limits", "sampled", "--out", &sampled]);
    let t = read_json(&sampled);
    assert_eq!(t["limits"], "sampled");
    for (row, continuous) in t["rows"].as_array().unwrap().iter().zip(rows) {
        assert_eq!(row["limits"], "sampled");
        assert_eq!(row["constraint_rows"], continuous["constraint_rows"]);
        assert_eq!(row["status"], "converged", "{row}");
        assert!(row["violation"].as_f64().unwrap() <= 1e-6 && row["objective"].as_f64().unwrap() > 0.0, "{row}");
    }
    // --limits belongs to --scaling.
    let err = finopt_err(&["bench", "--problems", &base, "--solvers", "sqp", "--limits", "sampled", "--out", &out]);
    assert!(err.contains("--scaling"), "{err}");
}

/// The main job as shipped has the default added mass (C_a = 1). Its optimum holds 0.5 N m at
/// every instant (a dense scan of the exported table, outside the optimizer, agrees) and gives
/// up thrust to the paper model's optimum, which exceeds the limit with added mass.
#[test]
fn the_main_job_with_added_mass_holds_its_limit_at_every_instant() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "r.json");
    let stdout = finopt_ok(&["optimize", &problem("two_ray_torque_limited"), "--out", &out]);
    assert!(stdout.contains("converged") && stdout.contains("verified"), "{stdout}");
    let r = read_json(&out);
    assert_eq!(r["status"], "converged");
    assert_eq!(r["verification"]["feasible"], true);
    let thrust = r["mean_thrust_N"].as_f64().unwrap();
    assert!(thrust < 0.986959 * 0.95 && thrust > 0.986959 * 0.85, "mean thrust {thrust}");
    assert_eq!(r["verification"]["worst_constraint"], "torque");
    let peak = r["verification"]["worst_value"].as_f64().unwrap().abs();
    assert!((peak - 0.5).abs() < 1e-6, "the torque limit is active at every instant: peak {peak}");
    // A 2 kHz table of the optimum (no ramps): every row within the limit, the largest at it.
    let table = path(dir.path(), "table.csv");
    finopt_ok(&[
        "export",
        &out,
        "--problem",
        &problem("two_ray_torque_limited"),
        "--rate-hz",
        "2000",
        "--ramp-s",
        "0",
        "--out",
        &table,
    ]);
    let (header, rows) = common::read_csv(&table);
    let columns: Vec<usize> = ["tau1_Nm", "tau2_Nm"].iter().map(|c| common::column(&header, c)).collect();
    let row_peak = rows.iter().flat_map(|r| columns.iter().map(|&c| r[c].abs())).fold(0.0, f64::max);
    assert!(row_peak <= 0.5 * (1.0 + 1e-7) && row_peak > 0.5 * (1.0 - 1e-4), "{row_peak}");
    // The paper model's optimum (A = 44.8801°, φ0 = 33.1345°) is over the limit with added mass.
    let gait = path(dir.path(), "paper_optimum.json");
    std::fs::write(
        &gait,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2,
            "parameters": {"amplitude_deg": 44.88001462760133, "phase_deg": 33.13466190777471}}"#,
    )
    .unwrap();
    let stdout = finopt_ok(&["evaluate", &problem("two_ray_torque_limited"), "--gait", &gait]);
    assert!(stdout.contains("added mass Ca = 1\n") && stdout.contains("feasible: no"), "{stdout}");
}

/// The robust main job: its optimum holds 0.5 N m at every corner of the ±10 % box (each corner
/// evaluated here as a plain problem file with that corner's coefficients and no box), gives up
/// thrust against the main job, exports, and the main job's optimum is refused by its export.
#[test]
fn the_robust_main_job_holds_every_corner_and_refuses_the_nominal_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "robust.json");
    let stdout = finopt_ok(&["optimize", &problem("two_ray_torque_robust"), "--out", &out]);
    assert!(stdout.contains("torque limits hold for every C_n ∈ [2.52, 3.08], C_a ∈ [0.9, 1.1]"), "{stdout}");
    let r = read_json(&out);
    assert_eq!((r["status"].as_str(), r["verification"]["feasible"].as_bool()), (Some("converged"), Some(true)));
    let thrust = r["mean_thrust_N"].as_f64().unwrap();
    assert!(thrust > 0.75 && thrust < 0.915431 * 0.9, "robustness gives up thrust: {thrust}");
    let torque = &r["constraint_margins"][0];
    assert_eq!(torque["kind"], "torque");
    assert!(torque["at_coefficients"]["drag_coefficient"].is_number(), "{torque}");
    // Every corner as a plain problem: feasible, and the worst corner at its limit.
    let text = std::fs::read_to_string(problem("two_ray_torque_robust")).unwrap();
    let plain = text.split("\n[uncertainty]").next().unwrap().to_string();
    let gait = common::write_json(dir.path(), "gait.json", &r["gait"]);
    let mut worst: f64 = -1.0;
    for v in 0..16 {
        let pick = |k: usize, lo: &str, hi: &str| if v >> k & 1 == 1 { hi.to_string() } else { lo.to_string() };
        let corner = plain
            .replace("drag_coefficient = 2.8", &format!("drag_coefficient = {}", pick(0, "2.52", "3.08")))
            .replace("added_mass_coefficient = 1.0", &format!("added_mass_coefficient = {}", pick(1, "0.9", "1.1")))
            .replace(
                "viscous_friction_nm_s_rad = 0.02",
                &format!("viscous_friction_nm_s_rad = {}", pick(2, "0.018", "0.022")),
            )
            .replace("coulomb_friction_nm = 0.001", &format!("coulomb_friction_nm = {}", pick(3, "0.0009", "0.0011")));
        let file = path(dir.path(), &format!("corner{v}.toml"));
        std::fs::write(&file, corner).unwrap();
        let json = path(dir.path(), &format!("corner{v}.json"));
        let stdout = finopt_ok(&["evaluate", &file, "--gait", &gait, "--samples-per-period", "512", "--json", &json]);
        assert!(stdout.contains("feasible: yes"), "corner {v}: {stdout}");
        worst = worst.max(read_json(&json)["constraints"][0]["worst_margin"].as_f64().unwrap());
    }
    assert!(worst.abs() < 1e-6, "the worst corner is at the limit: c = {worst}");
    let table = path(dir.path(), "table.csv");
    let robust = problem("two_ray_torque_robust");
    let stdout =
        finopt_ok(&["export", &out, "--problem", &robust, "--rate-hz", "1000", "--ramp-s", "0", "--out", &table]);
    assert!(stdout.contains("(torques for every C_n ∈ [2.52, 3.08]"), "{stdout}");
    // The main job's optimum: refused at a corner, nothing written.
    let nominal = path(dir.path(), "nominal.json");
    std::fs::write(
        &nominal,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2,
            "parameters": {"amplitude_deg": 43.1746, "phase_deg": 35.2117}}"#,
    )
    .unwrap();
    let refused = path(dir.path(), "refused.csv");
    let err = finopt_err(&["export", &nominal, "--problem", &robust, "--ramp-s", "0", "--out", &refused]);
    assert!(err.contains("exceeds the torque limit") && err.contains("([uncertainty])"), "{err}");
    assert!(!Path::new(&refused).exists());
}

/// The certificate of a result at every instant: the relaxation at 8 M samples solved from it.
/// On the paper's model both ends are known independently: the optimum at every instant
/// (0.986959 N) and at the 64 samples (0.989870 N, a looser relaxation than 512 samples, whose
/// instants include those 64). The relaxation lies between them, and since the most a row rises
/// between samples falls as the square of their spacing, its gap is at most about (0.989870 −
/// 0.986959)/64 of the objective (0.0046 %), and not zero.
#[test]
fn every_result_carries_the_gap_to_its_sampled_relaxation() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "r.json");
    let paper_model = paper_model_problem(dir.path(), "two_ray_torque_limited");
    let stdout = finopt_ok(&["optimize", &paper_model, "--out", &out]);
    assert!(stdout.contains("certificate     the relaxation at 512 samples per period reaches 0.98"), "{stdout}");
    let r = read_json(&out);
    let c = &r["certificate"];
    assert_eq!(c["method"], "sampled-relaxation");
    assert_eq!(c["relaxation_samples_per_period"], 512);
    let relaxation = c["relaxation_objective"].as_f64().unwrap();
    assert!(relaxation > 0.986959 && relaxation < 0.989870, "relaxation {relaxation}");
    let objective = r["objective"].as_f64().unwrap();
    assert!((objective - 0.986959).abs() < 1e-6, "objective {objective}");
    let at_samples = c["objective_at_relaxation_samples"].as_f64().unwrap();
    assert!((at_samples - objective).abs() < 1e-6 * objective, "{at_samples}");
    let gap = c["gap_relative"].as_f64().unwrap();
    assert!((gap - (relaxation - at_samples) / at_samples).abs() < 1e-12, "{gap}");
    let expected = (0.989870 - 0.986959) / 0.986959 / 64.0;
    assert!(gap > 0.0 && gap < 1.5 * expected, "gap {gap}, at most about {expected} expected");
    // At the samples the problem is its own relaxation: no certificate.
    let sampled = path(dir.path(), "s.json");
    finopt(&["optimize", &paper_model, "--limits", "sampled", "--out", &sampled]);
    assert!(read_json(&sampled).get("certificate").is_none());
}
