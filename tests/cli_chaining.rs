//! End to end: outputs chain into the next command (any output's gait, exact family
//! conversion), export refuses what can be mixed up, sweeps judge the limits, and every JSON
//! output carries its provenance.

mod common;
use common::{finopt, finopt_err, finopt_ok, number, path, problem, read_csv, read_json};

#[test]
fn every_output_with_a_gait_feeds_gait_and_start() {
    let dir = tempfile::tempdir().unwrap();
    let d7 = problem("rig_d7");
    let (summary, selfprop) = (path(dir.path(), "s.json"), path(dir.path(), "sp.json"));
    finopt_ok(&["simulate", &d7, "--out", &path(dir.path(), "s.csv"), "--summary", &summary]);
    finopt_ok(&["selfprop", &d7, "--duration-s", "2", "--out", &path(dir.path(), "sp.csv"), "--json", &selfprop]);
    assert!(read_json(&selfprop)["gait"].is_object(), "selfprop writes a gait document");
    for source in [&summary, &selfprop] {
        let text = finopt_ok(&["evaluate", &d7, "--gait", source]);
        assert!(text.contains("A = 30°, f = 1.6 Hz"), "{text}");
        finopt_ok(&["simulate", &d7, "--gait", source, "--out", &path(dir.path(), "again.csv")]);
    }
    // The traveling sine, exactly representable as a per-ray sine and a Fourier series, starts
    // problems of those families; its mean thrust is the same in every family.
    let thrust = number(&read_json(&summary)["mean_thrust_N"]);
    for family in ["rig_d7_servo", "rig_d7_servo_fourier"] {
        let record = path(dir.path(), &format!("{family}.json"));
        finopt_ok(&["evaluate", &problem(family), "--gait", &summary, "--json", &record]);
        let evaluated = number(&read_json(&record)["mean_thrust_N"]);
        assert!((evaluated - thrust).abs() < 1e-3 * thrust, "{family}: {evaluated} vs {thrust}");
        let out = path(dir.path(), &format!("{family}-opt.json"));
        let run = finopt(&["optimize", &problem(family), "--start", &summary, "--starts", "1", "--out", &out]);
        assert!(run.status.code() != Some(2), "{family}: {}", String::from_utf8_lossy(&run.stderr));
        assert!(number(&read_json(&out)["objective"]) >= evaluated - 1e-9, "the optimum is no worse than its start");
    }
    // A Fourier gait with a second harmonic is no per-ray sine: refused, both families named.
    let fourier = read_json(&path(dir.path(), "rig_d7_servo_fourier-opt.json"));
    let gait = common::write_json(dir.path(), "fourier.json", &fourier["gait"]);
    let err =
        finopt_err(&["optimize", &problem("rig_d7_servo"), "--start", &gait, "--out", &path(dir.path(), "x.json")]);
    assert!(err.contains("fourier with 2 rays, K = 3") && err.contains("per-ray-sine"), "{err}");
}

#[test]
fn export_refuses_another_problem_and_an_aliasing_rate_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let result = path(dir.path(), "r.json");
    finopt_ok(&["optimize", &problem("two_ray_torque_limited"), "--out", &result]);
    let out = path(dir.path(), "rig.csv");
    let text = finopt_ok(&["export", &result, "--problem", &problem("two_ray_torque_limited"), "--out", &out]);
    assert!(text.contains("problem file checked"), "{text}");
    let err = finopt_err(&["export", &result, "--problem", &problem("two_ray_paper"), "--out", &path(dir.path(), "a")]);
    assert!(err.contains("computed for another problem file (two_ray_torque_limited)") && err.contains("--force"));
    let forced = path(dir.path(), "forced.csv");
    let text = finopt_ok(&["export", &result, "--problem", &problem("two_ray_paper"), "--out", &forced, "--force"]);
    assert!(text.contains("limits checked: none") && text.contains("differs"), "{text}");
    let err = finopt_err(&[
        "export",
        &result,
        "--problem",
        &problem("two_ray_torque_limited"),
        "--rate-hz",
        "3",
        "--out",
        &path(dir.path(), "b"),
    ]);
    assert!(err.contains("--rate-hz: 3 Hz gives 1.5 rows per period") && err.contains("--force"), "{err}");
    assert!(!dir.path().join("a").exists() && !dir.path().join("b").exists(), "nothing written on refusal");

    // A recorded hash that is short, multi-byte or not a string cannot be checked: refused (no
    // panic on slicing it), unless forced.
    let mut document = read_json(&result);
    for hash in [serde_json::json!("abc"), serde_json::json!("é".repeat(40)), serde_json::json!(42)] {
        document["provenance"]["problem_sha256"] = hash.clone();
        let broken = common::write_json(dir.path(), "broken.json", &document);
        let err = finopt_err(&["export", &broken, "--problem", &problem("two_ray_torque_limited"), "--out", &out]);
        assert!(
            err.contains("provenance.problem_sha256: expected the 64 hex digits") && err.contains("--force"),
            "{hash}: {err}"
        );
        let text = finopt_ok(&[
            "export",
            &broken,
            "--problem",
            &problem("two_ray_torque_limited"),
            "--out",
            &forced,
            "--force",
        ]);
        assert!(text.contains("hash is unreadable"), "{text}");
    }
}

#[test]
fn sweeps_judge_every_gait_against_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "sweep.csv");
    let args = ["--amplitude-deg", "20:60:10", "--phase-deg", "0:180:30", "--out", &out];
    let text = finopt_ok(&[&["sweep", &problem("two_ray_torque_limited")][..], &args].concat());
    assert!(text.contains("gaits keep every limit") && text.contains("best feasible mean thrust"), "{text}");
    let (header, rows) = read_csv(&out);
    let (feasible, margin) = (header.len() - 2, header.len() - 1);
    assert_eq!(&header[feasible..], ["feasible", "worst_margin"]);
    let torque = header.iter().position(|h| h == "peak_torque_Nm").unwrap();
    for row in &rows {
        assert_eq!(row[feasible] == 1.0, row[margin] <= 1e-7, "{row:?}");
        // The sampled peak is never above the located one the margin is taken from.
        assert!(row[torque] / 0.5 - 1.0 <= row[margin] + 1e-12, "{row:?}");
    }
    assert!(rows.iter().any(|r| r[feasible] == 1.0) && rows.iter().any(|r| r[feasible] == 0.0));
    // Without [limits] no such columns.
    let plain = path(dir.path(), "plain.csv");
    finopt_ok(&["sweep", &problem("two_ray_paper"), "--phase-deg", "0:180:60", "--out", &plain]);
    assert!(!read_csv(&plain).0.contains(&"feasible".to_string()));
}

#[test]
fn every_json_output_carries_its_provenance() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("two_ray_torque_limited");
    let runs: [(&str, Vec<String>); 4] = [
        ("optimize", vec!["optimize".into(), p.clone(), "--out".into(), path(dir.path(), "o.json")]),
        (
            "evaluate",
            vec![
                "evaluate".into(),
                p.clone(),
                "--gait".into(),
                path(dir.path(), "o.json"),
                "--json".into(),
                path(dir.path(), "e.json"),
            ],
        ),
        (
            "simulate",
            vec![
                "simulate".into(),
                p.clone(),
                "--out".into(),
                path(dir.path(), "s.csv"),
                "--summary".into(),
                path(dir.path(), "s.json"),
            ],
        ),
        (
            "selfprop",
            vec![
                "selfprop".into(),
                p.clone(),
                "--duration-s".into(),
                "1".into(),
                "--out".into(),
                path(dir.path(), "sp.csv"),
                "--json".into(),
                path(dir.path(), "sp.json"),
            ],
        ),
    ];
    let sha = finopt_problems::provenance::sha256_hex(&std::fs::read(&p).unwrap());
    for (name, args) in runs {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        finopt_ok(&args);
        let json = args.iter().rev().find(|a| a.ends_with(".json")).unwrap();
        let provenance = &read_json(json)["provenance"];
        assert_eq!(provenance["problem_sha256"], sha.as_str(), "{name}");
        assert_eq!(provenance["finopt_version"], env!("CARGO_PKG_VERSION"), "{name}");
        assert_eq!(provenance["command"][1], name, "{name}");
        assert!(provenance["git_commit"].is_string() || provenance["git_commit"].is_null(), "{name}");
    }
}

#[test]
fn init_writes_a_problem_that_check_and_optimize_accept() {
    let dir = tempfile::tempdir().unwrap();
    for (fin, family) in [("paper", "traveling-sine"), ("rig-d9", "per-ray-sine"), ("eight-ray", "fourier")] {
        let file = path(dir.path(), &format!("{fin}-{family}.toml"));
        let text = finopt_ok(&["init", "--fin", fin, "--family", family, "--out", &file]);
        assert!(text.contains("wrote") && text.contains("finopt check"), "{text}");
        let report = finopt_ok(&["check", &file]);
        assert!(report.contains(family), "{report}");
        let err = finopt_err(&["init", "--fin", fin, "--out", &file]);
        assert!(err.contains("exists"), "{err}");
    }
    let file = path(dir.path(), "paper-traveling-sine.toml");
    let out = path(dir.path(), "r.json");
    finopt_ok(&["optimize", &file, "--out", &out]);
    assert!(number(&read_json(&out)["objective"]) > 0.0);
    let err = finopt_err(&["init", "--fin", "dolphin", "--out", &path(dir.path(), "x.toml")]);
    assert!(err.contains("--fin") && err.contains("rig-d7"), "{err}");
}

#[test]
fn the_shipped_example_gaits_evaluate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/gaits");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let file = entry.unwrap().path().display().to_string();
        let gait = finopt_problems::gait::Gait::from_json_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let fin = if gait.ray_count() == 2 { "two_ray_paper" } else { "eight_ray" };
        let text = finopt_ok(&["evaluate", &problem(fin), "--gait", &file]);
        assert!(text.contains("objective (mean-thrust, maximized)"), "{file}: {text}");
        count += 1;
    }
    assert!(count >= 4, "the README's four gait files are shipped");
}

#[test]
fn outputs_to_standard_output_and_quiet_runs() {
    let dir = tempfile::tempdir().unwrap();
    // `--out -`: the CSV on standard output, the report moved to standard error.
    let run = finopt(&["sweep", &problem("two_ray_paper"), "--phase-deg", "0:180:60", "--out", "-"]);
    assert!(run.status.success());
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(stdout.starts_with("amplitude_deg,frequency_hz,phase_deg"), "{stdout}");
    assert_eq!(stdout.lines().count(), 5, "header and four gaits only: {stdout}");
    assert!(String::from_utf8_lossy(&run.stderr).contains("wrote standard output"));
    // A result document on standard output parses as one JSON document.
    let run = finopt(&["--quiet", "optimize", &problem("two_ray_torque_limited"), "--out", "-"]);
    assert!(run.status.success() && run.stderr.is_empty(), "{}", String::from_utf8_lossy(&run.stderr));
    let document: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(number(&document["objective"]) > 0.9);
    // `--quiet`: the files, and nothing on the console.
    let out = path(dir.path(), "s.csv");
    let run = finopt(&["simulate", &problem("two_ray_paper"), "--out", &out, "-q"]);
    assert!(run.status.success() && run.stdout.is_empty() && run.stderr.is_empty());
    assert!(std::path::Path::new(&out).exists());
    // Two outputs cannot both be standard output.
    let err = finopt_err(&["simulate", &problem("two_ray_paper"), "--out", "-", "--summary", "-"]);
    assert!(err.contains("name the same file"), "{err}");
}

#[test]
fn replay_reads_an_exported_servo_table_back() {
    let dir = tempfile::tempdir().unwrap();
    let d7 = problem("rig_d7");
    let summary = path(dir.path(), "s.json");
    finopt_ok(&["simulate", &d7, "--out", &path(dir.path(), "s.csv"), "--summary", &summary]);
    let table = path(dir.path(), "servo.csv");
    let servo = ["--servo-direction", "1,-1", "--servo-centre", "500"];
    finopt_ok(
        &[&["export", &summary, "--problem", &d7, "--units", "servo", "--rate-hz", "200", "--out", &table][..], &servo]
            .concat(),
    );
    assert!(std::fs::read_to_string(&table).unwrap().starts_with("t_s,q1_counts,q2_counts"));
    // The table's predicted thrust as the "measured" one: the fit gives back the problem's
    // C_n = 2.8 up to the counts' rounding, read with the same encoding.
    let fit = path(dir.path(), "fit.json");
    finopt_ok(
        &[&["replay", &table, "--problem", &d7, "--out", &path(dir.path(), "r.csv"), "--json", &fit][..], &servo]
            .concat(),
    );
    let drag = number(&read_json(&fit)["drag_coefficient"]);
    assert!((drag - 2.8).abs() < 0.03, "C_n = {drag}");
    // Without the table's encoding the angles are wrong (ray 2 mirrored): no fit is plausible.
    let err = finopt_err(&["replay", &table, "--problem", &d7, "--out", &path(dir.path(), "r2.csv")]);
    assert!(err.contains("cannot fit the drag coefficient"), "{err}");
}
