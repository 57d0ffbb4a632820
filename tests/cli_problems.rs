//! End-to-end tests of the optimization-problem commands of the `finopt` binary: `check`,
//! `evaluate` and `simulate --gait`, on the shipped problem files, and their error handling.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};

mod common;
use common::{
    assert_keys, close, column, finopt_err, finopt_ok, listing, number, paper_model_problem, path, problem, read_csv,
    read_json, simulate_summary, simulation_header, write_json,
};

fn problems_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// A traveling-sine gait document.
fn sine_gait(ray_count: usize, amplitude_deg: f64, phase_deg: f64, frequency_hz: f64) -> Value {
    json!({
        "family": "traveling-sine",
        "ray_count": ray_count,
        "frequency_hz": frequency_hz,
        "parameters": { "amplitude_deg": amplitude_deg, "phase_deg": phase_deg }
    })
}

/// A non-sinusoidal 3-harmonic Fourier gait on eight rays at 2 Hz: the traveling sine
/// A = 30°, φ0 = 45° plus small second and third harmonics.
fn fourier_gait() -> Value {
    let mut parameters = serde_json::Map::new();
    for i in 1..=8 {
        let lag = (45.0 * (i - 1) as f64).to_radians();
        for k in 1..=3 {
            let (a, b) = if k == 1 {
                (-30.0 * lag.sin(), 30.0 * lag.cos())
            } else {
                (2.0 * ((i + k) % 3) as f64 - 2.0, 1.5 * ((i * k) % 3) as f64 - 1.5)
            };
            parameters.insert(format!("ray{i}.a{k}_deg"), json!(a));
            parameters.insert(format!("ray{i}.b{k}_deg"), json!(b));
        }
    }
    json!({ "family": "fourier", "ray_count": 8, "frequency_hz": 2.0, "harmonics": 3, "parameters": parameters })
}

/// Variables of every shipped optimization problem.
const VARIABLE_COUNTS: [(&str, usize); 10] = [
    ("two_ray_torque_limited", 2),
    ("two_ray_torque_robust", 2),
    ("two_ray_efficiency", 2),
    ("eight_ray_fourier", 48),
    ("eight_ray_sine", 3),
    ("rig_d7_servo", 4),
    ("rig_d7_servo_fourier", 12),
    ("rig_d9_servo", 4),
    ("rig_d9_servo_fourier", 12),
    ("sixteen_ray_wave_shape", 9),
];

#[test]
fn check_accepts_every_shipped_problem_and_counts_its_variables() {
    let mut seen = 0;
    for entry in std::fs::read_dir(problems_dir()).unwrap() {
        let file = entry.unwrap().path();
        if file.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let name = file.file_stem().unwrap().to_str().unwrap().to_string();
        let stdout = finopt_ok(&["check", file.to_str().unwrap()]);
        assert!(stdout.starts_with(&format!("problem: {name} (")), "{stdout}");
        assert!(stdout.contains("fin: ") && stdout.contains("spacing D = ") && stdout.contains("fluid: ρ = "));
        match VARIABLE_COUNTS.iter().find(|(n, _)| *n == name) {
            Some((_, count)) => {
                assert!(stdout.contains(&format!("\nvariables: {count}\n")), "{name}:\n{stdout}");
                assert!(stdout.contains("objective: maximize"), "{name}:\n{stdout}");
                assert!(stdout.contains("worst constraint margin: "), "{name}:\n{stdout}");
                seen += 1;
            }
            None => {
                assert!(stdout.contains("simulation problem"), "{name} has no [optimize] section:\n{stdout}");
                assert!(!stdout.contains("\nvariables: "), "{name}");
            }
        }
    }
    assert_eq!(seen, VARIABLE_COUNTS.len(), "every optimization problem is shipped");
}

#[test]
fn check_prints_every_variable_and_constraint_count() {
    let stdout = finopt_ok(&["check", &problem("eight_ray_fourier")]);
    for i in 1..=8 {
        for k in 1..=3 {
            for c in ["a", "b"] {
                let name = format!("ray{i}.{c}{k}_deg");
                assert_eq!(stdout.matches(&format!(" {name} ")).count(), 1, "{name} listed once:\n{stdout}");
            }
        }
    }
    // Compactly: 48 variables in three columns of 16 (plus the header).
    let table: Vec<&str> = stdout.lines().skip_while(|l| !l.starts_with("variables:")).skip(1).take(17).collect();
    assert!(table.iter().all(|l| l.matches(" | ").count() == 2), "{table:#?}");
    assert!(stdout.contains("fourier") && stdout.contains("K = 3") && stdout.contains("fixed 2 Hz"));
    assert!(stdout.contains("mean-thrust (N)"), "objective and unit:\n{stdout}");
    // 64 samples × (16 torque + 16 angle + 14 separation rows).
    assert!(stdout.contains("constraints: 2944 rows"), "{stdout}");
    let count_line = |kind: &str| stdout.lines().find(|l| l.starts_with(&format!("  {kind} "))).unwrap().to_string();
    assert!(count_line("torque").contains("× 8 rays") && count_line("torque").ends_with(" 1024"), "{stdout}");
    assert!(count_line("angle").ends_with(" 1024"), "{stdout}");
    assert!(count_line("separation").contains("7 ray pairs") && count_line("separation").ends_with(" 896"), "{stdout}");
    assert!(stdout.contains("|τ_i| ≤ 0.5 N m") && stdout.contains("|q_i| ≤ 45°"), "limits:\n{stdout}");

    // A period constraint and the objective's unit of thrust per power.
    let stdout = finopt_ok(&["check", &problem("two_ray_efficiency")]);
    assert!(stdout.contains("thrust-per-power (N/W)") && stdout.contains("mean_thrust_floor"), "{stdout}");
    assert!(stdout.contains("period constraint"), "{stdout}");
    // The start point is the traveling-sine seed A = 40°, φ0 = 45°.
    assert!(stdout.contains("amplitude_deg      0     60     40"), "{stdout}");
}

#[test]
fn evaluate_reproduces_the_known_two_ray_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let gait = write_json(dir.path(), "optimum.json", &sine_gait(2, 44.8629, 33.4613, 2.0));
    let out = path(dir.path(), "eval.json");
    // The paper's model (no added mass), whose optimum is known independently.
    let paper_model = paper_model_problem(dir.path(), "two_ray_torque_limited");
    let stdout = finopt_ok(&["evaluate", &paper_model, "--gait", &gait, "--json", &out]);
    assert!(stdout.contains("added mass Ca = 0\n"), "{stdout}");
    assert!(stdout.contains("mean thrust 0.98987") && stdout.contains("torque"), "{stdout}");
    let result = read_json(&out);
    let thrust = number(&result["mean_thrust_N"]);
    assert!((thrust - 0.989870).abs() < 2e-6, "mean thrust {thrust}");
    assert_eq!(number(&result["objective"]), thrust, "mean-thrust objective");
    assert_eq!(result["samples_per_period"], 64, "the problem's M");
    let constraints = result["constraints"].as_array().unwrap();
    assert_eq!(constraints.len(), 1, "only a torque limit: {constraints:?}");
    let torque = &constraints[0];
    assert_eq!(torque["kind"], "torque");
    let margin = number(&torque["worst_margin"]);
    // Limits hold at every instant by default: the torque of the sampled optimum, exactly 0.5 N m
    // at the 64 samples, exceeds it between them by 0.18 %.
    assert!((margin - 0.00178).abs() < 1e-4, "the torque exceeds the limit between samples: worst margin {margin}");
    assert_eq!(torque["limit"], 0.5);
    assert!(close(number(&torque["value"]).abs(), 0.5 * (1.0 + margin), 1e-12));
    let peak = result["peak_torque_Nm"].as_array().unwrap().iter().map(number).fold(0.0, f64::max);
    assert!((peak - 0.5).abs() < 5e-5, "peak torque {peak}");
    assert_eq!(result["within_bounds"], true);

    // The shipped file has the default added mass (C_a = 1): the water the fin accelerates adds
    // a few per cent to the peak torque, and leaves the mean thrust within 0.1 %.
    let stdout = finopt_ok(&["evaluate", &problem("two_ray_torque_limited"), "--gait", &gait, "--json", &out]);
    assert!(stdout.contains("added mass Ca = 1\n") && stdout.contains("feasible: no"), "{stdout}");
    let with_added_mass = read_json(&out);
    let peak = with_added_mass["peak_torque_Nm"].as_array().unwrap().iter().map(number).fold(0.0, f64::max);
    assert!(peak > 0.5 * 1.03 && peak < 0.5 * 1.06, "peak torque with added mass {peak}");
    let thrust_with = number(&with_added_mass["mean_thrust_N"]);
    assert!((thrust_with / thrust - 1.0).abs() < 1e-3, "mean thrust with added mass {thrust_with}");
}

#[test]
fn evaluate_json_holds_every_key_with_units() {
    let dir = tempfile::tempdir().unwrap();
    let gait_value = fourier_gait();
    let gait = write_json(dir.path(), "fourier.json", &gait_value);
    let out = path(dir.path(), "eval.json");
    let stdout = finopt_ok(&["evaluate", &problem("eight_ray_fourier"), "--gait", &gait, "--json", &out]);
    assert!(stdout.contains("Fourier K = 3") && stdout.contains("feasible: "), "{stdout}");
    let result = read_json(&out);
    let keys = "problem objective objective_unit mean_thrust_N mean_power_W mean_positive_power_W peak_torque_Nm \
                feasible constraints samples_per_period gait";
    assert_keys(&result, keys);
    assert_eq!(result["objective_unit"], "N");
    assert_eq!(result["peak_torque_Nm"].as_array().unwrap().len(), 8);
    assert!(number(&result["mean_positive_power_W"]) >= number(&result["mean_power_W"]));
    assert_eq!(result["gait"], gait_value, "the gait document as read");
    let kinds: Vec<&str> =
        result["constraints"].as_array().unwrap().iter().map(|c| c["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["torque", "angle", "separation"]);
    let mut all_satisfied = true;
    for c in result["constraints"].as_array().unwrap() {
        let ray = c["ray"].as_u64().unwrap();
        assert!((1..=8).contains(&ray), "1-based ray: {c}");
        let t = number(&c["time_s"]);
        assert!((0.0..0.5).contains(&t), "within the 2 Hz period: {c}");
        assert!(c["side"] == 1 || c["side"] == -1, "{c}");
        let unit = c["limit_unit"].as_str().unwrap();
        assert_eq!(unit, if c["kind"] == "torque" { "N m" } else { "deg" });
        assert!(number(&c["limit"]) > 0.0);
        let margin = number(&c["worst_margin"]);
        assert_eq!(c["satisfied"], margin <= 0.0);
        all_satisfied &= margin <= 0.0;
    }
    assert_eq!(result["feasible"], all_satisfied);
    // The angle limit is 45°: the largest ray angle (near 30° + harmonics) sets its margin.
    let angle = &result["constraints"][1];
    assert!(close(number(&angle["value"]).abs(), 45.0 * (1.0 + number(&angle["worst_margin"])), 1e-12));

    // More samples, more rows; the sampling is reported.
    finopt_ok(&[
        "evaluate",
        &problem("eight_ray_fourier"),
        "--gait",
        &gait,
        "--samples-per-period",
        "128",
        "--json",
        &out,
    ]);
    let fine = read_json(&out);
    assert_eq!(fine["samples_per_period"], 128);
    assert_eq!(fine["constraints"][0]["rows"], 2 * 8 * 128);
}

#[test]
fn evaluate_every_family_and_simulation_problems() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "eval.json");
    let per_ray = json!({
        "family": "per-ray-sine", "ray_count": 2, "frequency_hz": 1.2,
        "parameters": { "ray1.amplitude_deg": 30.0, "ray2.amplitude_deg": 25.0, "ray2.phase_deg": 60.0 }
    });
    let mut shape = serde_json::Map::new();
    for k in 1..=4 {
        shape.insert(format!("shape.a{k}_deg"), json!(if k == 3 { 3.0 } else { 0.0 }));
        shape.insert(format!("shape.b{k}_deg"), json!(if k == 1 { 30.0 } else { 0.0 }));
    }
    shape.insert("phase_deg".into(), json!(22.5));
    let wave_shape =
        json!({ "family": "wave-shape", "ray_count": 16, "frequency_hz": 2.0, "harmonics": 4, "parameters": shape });
    for (name, gait) in [
        ("rig_d7_servo", per_ray),
        ("sixteen_ray_wave_shape", wave_shape),
        // A traveling sine evaluated on a Fourier problem: carried over exactly, so a point of it.
        ("eight_ray_fourier", sine_gait(8, 30.0, 45.0, 2.0)),
    ] {
        let file = write_json(dir.path(), "g.json", &gait);
        finopt_ok(&["evaluate", &problem(name), "--gait", &file, "--json", &out]);
        let result = read_json(&out);
        assert!(number(&result["mean_thrust_N"]) > 0.0, "{name}: {result:#}");
        assert_eq!(result["gait"], gait);
        assert_eq!(result["within_bounds"], true, "{name}");
    }
    // A simulation problem: mean thrust at 64 samples, no constraints, feasible.
    let file = write_json(dir.path(), "g.json", &sine_gait(2, 30.0, 60.0, 2.0));
    let stdout = finopt_ok(&["evaluate", &problem("two_ray_paper"), "--gait", &file, "--json", &out]);
    assert!(stdout.contains("constraints: none"), "{stdout}");
    let result = read_json(&out);
    assert_eq!(result["objective_name"], "mean-thrust");
    assert_eq!(result["constraints"], json!([]));
    assert_eq!(result["feasible"], true);
    assert_eq!(result["samples_per_period"], 64);
    assert!(result["within_bounds"].is_null());
}

#[test]
fn simulate_a_fourier_gait_matches_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let gait = write_json(dir.path(), "fourier.json", &fourier_gait());
    let (csv, summary, svg, eval) =
        (path(dir.path(), "f.csv"), path(dir.path(), "f.json"), path(dir.path(), "f.svg"), path(dir.path(), "e.json"));
    let file = problem("eight_ray_fourier");
    for m in ["64", "37"] {
        let stdout = finopt_ok(&[
            "simulate",
            &file,
            "--gait",
            &gait,
            "--samples-per-period",
            m,
            "--out",
            &csv,
            "--summary",
            &summary,
            "--plot",
            &svg,
        ]);
        assert!(stdout.contains("Fourier K = 3"), "{stdout}");
        finopt_ok(&["evaluate", &file, "--gait", &gait, "--samples-per-period", m, "--json", &eval]);

        let (header, rows) = read_csv(&csv);
        let expected = simulation_header(8);
        assert_eq!(header, expected);
        assert_eq!(rows.len().to_string(), m);

        // Same model, independent paths: the CSV's mean Fz is evaluate's mean thrust.
        let fz = column(&header, "Fz_N");
        let mean_fz = rows.iter().map(|r| r[fz]).sum::<f64>() / rows.len() as f64;
        let evaluation = read_json(&eval);
        let thrust = number(&evaluation["mean_thrust_N"]);
        assert!(close(mean_fz, thrust, 1e-12), "M = {m}: CSV {mean_fz} vs evaluate {thrust}");
        let peaks: Vec<f64> = (1..=8)
            .map(|i| {
                let c = column(&header, &format!("tau{i}_Nm"));
                rows.iter().map(|r| r[c].abs()).fold(0.0, f64::max)
            })
            .collect();
        for (i, peak) in evaluation["peak_torque_Nm"].as_array().unwrap().iter().enumerate() {
            assert!(close(number(peak), peaks[i], 1e-12), "ray {}: peak torque", i + 1);
        }

        let s = read_json(&summary);
        assert_eq!(s["gait_source"], "file");
        assert_eq!(s["family"], "fourier");
        assert_eq!(s["gait"], fourier_gait(), "the summary holds the gait document");
        assert!(s.get("amplitude_deg").is_none() && s.get("phase_deg").is_none(), "not a traveling sine");
        assert!(close(number(&s["mean_thrust_N"]), thrust, 1e-12));
        assert!(close(number(&s["mean_positive_power_W"]), number(&evaluation["mean_positive_power_W"]), 1e-12));
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    }

    // evaluate's JSON (like an optimizer's result) holds the gait under `gait`: simulate reads it.
    let again = path(dir.path(), "again.json");
    finopt_ok(&["simulate", &file, "--gait", &eval, "--samples-per-period", "37", "--out", &csv, "--summary", &again]);
    assert_eq!(read_json(&again)["mean_thrust_N"], read_json(&summary)["mean_thrust_N"]);
}

#[test]
fn simulate_of_an_optimization_problem_without_flags_uses_its_start_point() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, json) = (path(dir.path(), "s.csv"), path(dir.path(), "s.json"));
    // two_ray_efficiency: [gait] is A = 30°, φ0 = 60°; the [optimize] start is A = 40°, φ0 = 45°.
    let stdout = finopt_ok(&["simulate", &problem("two_ray_efficiency"), "--out", &csv, "--summary", &json]);
    assert!(stdout.contains("A = 40°") && stdout.contains("[optimize] start"), "{stdout}");
    let s = read_json(&json);
    assert_eq!(s["gait_source"], "optimize.start");
    assert_eq!(
        (s["amplitude_deg"].clone(), s["phase_deg"].clone(), s["frequency_hz"].clone()),
        (json!(40.0), json!(45.0), json!(2.0))
    );
    assert_eq!(s["gait"], sine_gait(2, 40.0, 45.0, 2.0));
    // The flags still take the traveling wave from the problem's [gait] for the unset ones.
    let s = simulate_summary(&problem("two_ray_efficiency"), &["--phase-deg", "90"], &csv, &json);
    assert_eq!(
        (s["gait_source"].clone(), s["amplitude_deg"].clone(), s["phase_deg"].clone()),
        (json!("flags"), json!(30.0), json!(90.0))
    );

    // eight_ray_fourier has no [gait]: its start is the Fourier form of A = 30°, φ0 = 45°.
    let s = simulate_summary(&problem("eight_ray_fourier"), &["--samples-per-period", "16"], &csv, &json);
    assert_eq!(s["family"], "fourier");
    assert_eq!(s["gait_source"], "optimize.start");
    let (header, rows) = read_csv(&csv);
    for (j, row) in rows.iter().enumerate() {
        let t = row[0];
        assert!(close(t, j as f64 / 32.0, 1e-15));
        for i in 0..8 {
            let expected = 30f64.to_radians() * (std::f64::consts::TAU * 2.0 * t - i as f64 * 45f64.to_radians()).sin();
            let q = row[column(&header, &format!("q{}_rad", i + 1))];
            assert!((q - expected).abs() < 1e-12, "ray {} at t = {t}: {q} vs {expected}", i + 1);
        }
    }
}

#[test]
fn simulate_gait_sources_conflict_or_must_exist() {
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "s.csv");
    let gait = write_json(dir.path(), "g.json", &sine_gait(2, 30.0, 60.0, 2.0));
    let before = listing(dir.path());
    for flag in ["--amplitude-deg", "--frequency-hz", "--phase-deg"] {
        let stderr = finopt_err(&["simulate", &problem("two_ray_paper"), "--gait", &gait, flag, "1", "--out", &csv]);
        assert!(
            stderr.contains("--gait") && stderr.contains(flag) && stderr.contains("cannot be used with"),
            "{stderr}"
        );
    }
    assert_eq!(listing(dir.path()), before, "no output file");
    // Neither [optimize] nor [gait] nor any flag.
    let text = std::fs::read_to_string(problem("two_ray_paper")).unwrap();
    let gaitless = path(dir.path(), "gaitless.toml");
    std::fs::write(&gaitless, &text[..text.find("[gait]").unwrap()]).unwrap();
    let before_gaitless = listing(dir.path());
    let stderr = finopt_err(&["simulate", &gaitless, "--out", &csv]);
    assert!(stderr.contains("--gait") && stderr.contains("[optimize]") && stderr.contains("[gait]"), "{stderr}");
    assert_eq!(listing(dir.path()), before_gaitless, "no output file");
    // A gait file makes the gaitless problem simulable.
    finopt_ok(&["simulate", &gaitless, "--gait", &gait, "--out", &csv]);
}

/// Replaces `from` by `to` in a shipped problem and writes it to `dir/bad.toml`.
fn edited_problem(dir: &Path, name: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(problem(name)).unwrap();
    assert!(text.contains(from), "{name} has no {from:?}");
    let file = path(dir, "bad.toml");
    std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
    file
}

#[test]
fn bad_problem_files_exit_2_naming_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, out) = (path(dir.path(), "out.csv"), path(dir.path(), "out.json"));
    let fourier = write_json(dir.path(), "fourier.json", &fourier_gait());
    let sine = write_json(dir.path(), "sine.json", &sine_gait(2, 30.0, 60.0, 2.0));
    let cases = [
        ("eight_ray_fourier", "family = \"fourier\"", "family = \"square\"", ["optimize.family", "square"]),
        ("eight_ray_fourier", "harmonics = 3", "harmonics = 0", ["optimize.harmonics", "≥ 1"]),
        (
            "eight_ray_fourier",
            "coefficient_deg = [-45.0, 45.0]",
            "coefficient_deg = []",
            ["optimize.bounds.coefficient_deg", "exactly two numbers"],
        ),
        (
            "two_ray_torque_limited",
            "amplitude_deg = [0.0, 60.0]",
            "amplitude_deg = [60.0, 0.0]",
            ["optimize.bounds.amplitude_deg", "lower 60 > upper 0"],
        ),
        (
            "two_ray_torque_limited",
            "traveling_sine = { amplitude_deg = 30.0",
            "traveling_sine = { amplitude_deg = 70.0",
            ["optimize.start", "amplitude_deg = 70 is outside its bounds [0, 60]"],
        ),
        ("two_ray_torque_limited", "torque_nm = 0.5", "torque_nm = 0", ["limits.torque_nm", "> 0 (got 0)"]),
        ("eight_ray_fourier", "torque_nm = 0.5", "torque_nm = -0.5", ["limits.torque_nm", "> 0 (got -0.5)"]),
    ];
    for (name, from, to, expected) in cases {
        let file = edited_problem(dir.path(), name, from, to);
        let gait = if name.starts_with("eight") { &fourier } else { &sine };
        let before = listing(dir.path());
        for args in [
            vec!["check", file.as_str()],
            vec!["evaluate", file.as_str(), "--gait", gait, "--json", &out],
            vec!["simulate", file.as_str(), "--out", &csv, "--summary", &out],
            vec!["simulate", file.as_str(), "--gait", gait, "--out", &csv],
        ] {
            let stderr = finopt_err(&args);
            assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
            assert!(stderr.contains("bad.toml: "), "{stderr}");
            for text in expected {
                assert!(stderr.contains(text), "{args:?} ({from} → {to}): {stderr}");
            }
            assert_eq!(listing(dir.path()), before, "no output file after {args:?}");
        }
    }
}

#[test]
fn bad_gait_files_exit_2_naming_the_key_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, out) = (path(dir.path(), "out.csv"), path(dir.path(), "out.json"));
    let mut fourier = fourier_gait();
    let mut missing = fourier.clone();
    missing["parameters"].as_object_mut().unwrap().remove("ray3.b2_deg");
    let mut unknown = sine_gait(2, 30.0, 60.0, 2.0);
    unknown["parameters"]["phase_shift_deg"] = json!(1.0);
    let mut negative = sine_gait(2, 30.0, 60.0, 2.0);
    negative["frequency_hz"] = json!(-1.0);
    let cases: Vec<(&str, Value, Vec<&str>)> = vec![
        (
            "two_ray_paper",
            json!({"family": "square", "ray_count": 2, "frequency_hz": 1, "parameters": {}}),
            vec!["family", "square", "traveling-sine"],
        ),
        (
            "eight_ray_fourier",
            {
                fourier["harmonics"] = json!(0);
                fourier.clone()
            },
            vec!["harmonics", "≥ 1"],
        ),
        ("two_ray_paper", sine_gait(8, 30.0, 60.0, 2.0), vec!["ray_count", "8 rays", "has 2"]),
        ("eight_ray_fourier", sine_gait(2, 30.0, 60.0, 2.0), vec!["ray_count", "2 rays", "has 8"]),
        (
            "two_ray_paper",
            json!({"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2, "parameters": {"amplitude_deg": 30}}),
            vec!["parameters.phase_deg", "missing"],
        ),
        ("eight_ray_fourier", missing, vec!["parameters.ray3.b2_deg", "missing"]),
        ("two_ray_paper", unknown, vec!["parameters.phase_shift_deg", "unknown parameter"]),
        ("two_ray_paper", negative, vec!["frequency_hz", "> 0"]),
        ("two_ray_paper", json!({"gait": {"ray_count": 2}}), vec!["family"]),
    ];
    for (name, gait, expected) in cases {
        let file = write_json(dir.path(), "bad.json", &gait);
        let before = listing(dir.path());
        for args in [
            vec!["evaluate", &problem(name), "--gait", &file, "--json", &out],
            vec!["simulate", &problem(name), "--gait", &file, "--out", &csv, "--summary", &out],
        ] {
            let stderr = finopt_err(&args);
            assert!(stderr.contains("--gait") && stderr.contains("bad.json"), "{stderr}");
            for text in &expected {
                assert!(stderr.contains(text), "{gait}: {stderr}");
            }
            assert_eq!(listing(dir.path()), before, "no output file after {args:?}");
        }
    }
    let stderr = finopt_err(&["evaluate", &problem("two_ray_paper"), "--gait", &path(dir.path(), "none.json")]);
    assert!(stderr.contains("--gait: cannot read"), "{stderr}");
    let file = write_json(dir.path(), "ok.json", &sine_gait(2, 30.0, 60.0, 2.0));
    let stderr = finopt_err(&["evaluate", &problem("two_ray_paper"), "--gait", &file, "--samples-per-period", "0"]);
    assert!(stderr.contains("--samples-per-period"), "{stderr}");
    assert!(finopt_err(&["evaluate", &problem("two_ray_paper")]).contains("--gait"), "required");
}

#[test]
fn limits_apply_to_simulation_problems_too() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(problem("two_ray_paper")).unwrap();
    let file = path(dir.path(), "limited.toml");
    std::fs::write(&file, format!("{text}\n[limits]\ntorque_nm = [0.3, 0.4]\nspeed_rad_s = 5.0\n")).unwrap();
    let stdout = finopt_ok(&["check", &file]);
    assert!(stdout.contains("limits: |τ_i| ≤ [0.3, 0.4] N m, |q̇_i| ≤ 5 rad/s"), "{stdout}");
    assert!(stdout.contains("simulation problem"), "{stdout}");

    let gait = write_json(dir.path(), "g.json", &sine_gait(2, 30.0, 60.0, 2.0));
    let out = path(dir.path(), "e.json");
    finopt_ok(&["evaluate", &file, "--gait", &gait, "--samples-per-period", "32", "--json", &out]);
    let result = read_json(&out);
    let constraints = result["constraints"].as_array().unwrap();
    let kinds: Vec<&str> = constraints.iter().map(|c| c["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["torque", "speed"]);
    assert_eq!(constraints[0]["rows"], 2 * 2 * 32);
    // Each ray has its own torque limit; the worst row reports its ray's.
    let ray = constraints[0]["ray"].as_u64().unwrap();
    assert_eq!(number(&constraints[0]["limit"]), [0.3, 0.4][ray as usize - 1]);
    // q̇ = 2πf A: 4π · 30° = 6.58 rad/s > 5 rad/s.
    let speed = &constraints[1];
    assert_eq!(speed["satisfied"], false);
    assert!(close(number(&speed["value"]).abs(), 4.0 * std::f64::consts::PI * 30f64.to_radians(), 1e-9), "{speed}");
    assert_eq!(result["feasible"], false);
}

/// Every gait example in the README is a valid gait file that `evaluate` accepts.
#[test]
fn readme_gait_examples_evaluate() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut families = Vec::new();
    for block in readme.split("```json\n").skip(1) {
        let text = &block[..block.find("```").unwrap()];
        let value: Value = serde_json::from_str(text).unwrap_or_else(|e| panic!("README JSON {text}: {e}"));
        let Some(family) = value.get("family").and_then(Value::as_str) else { continue };
        let name = match value["ray_count"].as_u64() {
            Some(2) => "two_ray_paper",
            Some(8) => "eight_ray",
            Some(16) => "sixteen_ray_wave_shape",
            other => panic!("README example with {other:?} rays"),
        };
        let file = write_json(dir.path(), "g.json", &value);
        finopt_ok(&["evaluate", &problem(name), "--gait", &file]);
        families.push(family.to_string());
    }
    families.sort();
    families.dedup();
    assert_eq!(families, ["fourier", "per-ray-sine", "traveling-sine", "wave-shape"], "one example per family");
}

#[test]
fn help_documents_the_new_commands() {
    let help = finopt_ok(&["--help"]);
    for command in ["check", "evaluate", "simulate", "sweep"] {
        assert!(help.contains(command), "{help}");
    }
    let help = finopt_ok(&["evaluate", "--help"]);
    for text in ["--gait", "GAIT.json", "--samples-per-period", "--json", "N m", "(s)"] {
        assert!(help.contains(text), "evaluate --help lacks {text}:\n{help}");
    }
    let help = finopt_ok(&["simulate", "--help"]);
    assert!(help.contains("--gait") && help.contains("fourier") && help.contains("optimize.start"), "{help}");
}
