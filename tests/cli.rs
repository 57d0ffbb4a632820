//! End-to-end tests of the `finopt` binary: `simulate` and `sweep` on the shipped problem
//! files, run in temporary directories, and their error handling.

use std::path::Path;

mod common;
use common::{
    assert_keys, assert_untouched, close, column, finopt_err, finopt_ok, listing, path, problem, read_csv, read_json,
    simulate_summary, simulation_header,
};

fn assert_svg(path: &str) {
    let text = std::fs::read_to_string(path).expect("read svg");
    assert!(text.starts_with("<svg"), "{path} does not start with <svg");
    assert!(text.contains(r#"xmlns="http://www.w3.org/2000/svg""#));
    assert!(text.trim_end().ends_with("</svg>"), "{path} is truncated");
    assert_eq!(text.matches("<svg").count(), 1);
    assert!(text.contains("<polyline") && text.contains("<text"), "{path} has no curves or text");
}

/// The shipped two-ray problem without its `[gait]` section.
fn gaitless_problem(dir: &Path) -> String {
    let text = std::fs::read_to_string(problem("two_ray_paper")).unwrap();
    let text = &text[..text.find("[gait]").expect("the paper problem has a [gait]")];
    let file = path(dir, "gaitless.toml");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn simulate_two_rays_writes_csv_summary_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, json, svg) = (path(dir.path(), "s.csv"), path(dir.path(), "s.json"), path(dir.path(), "s.svg"));
    let stdout = finopt_ok(&["simulate", &problem("two_ray_paper"), "--out", &csv, "--summary", &json, "--plot", &svg]);
    assert!(stdout.contains("mean thrust"), "{stdout}");

    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,Fx_N,Fy_N,Fz_N,tau1_Nm,tau2_Nm,tau1_hydro_Nm,tau2_hydro_Nm,\
         tau1_membrane_Nm,tau2_membrane_Nm,tau1_rigid_Nm,tau2_rigid_Nm"
    );
    let (header, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 100, "default: 1 period × 100 samples");
    assert!(rows.iter().all(|r| r.len() == header.len()));
    // t_j = j/(M f) with the problem's f = 2 Hz.
    for (j, row) in rows.iter().enumerate() {
        assert!(close(row[0], j as f64 / 200.0, 1e-15), "t_{j} = {}", row[0]);
    }
    // Total torque = hydro + membrane + rigid, per ray.
    for row in &rows {
        for i in 1..=2 {
            let part = |name: String| row[column(&header, &name)];
            let sum = part(format!("tau{i}_hydro_Nm"))
                + part(format!("tau{i}_membrane_Nm"))
                + part(format!("tau{i}_rigid_Nm"));
            assert!((part(format!("tau{i}_Nm")) - sum).abs() < 1e-14);
        }
    }

    let summary = read_json(&json);
    let keys = "problem amplitude_deg frequency_hz phase_deg periods samples_per_period mean_thrust_N mean_Fx_N \
                mean_Fy_N peak_Fz_N peak_torque_Nm mean_power_W";
    assert_keys(&summary, keys);
    assert_eq!(summary["problem"], "two_ray_paper");
    assert_eq!(summary["amplitude_deg"], 30.0);
    assert_eq!(summary["frequency_hz"], 2.0);
    assert_eq!(summary["phase_deg"], 60.0);
    assert_eq!(summary["periods"], 1);
    assert_eq!(summary["samples_per_period"], 100);

    let fz = column(&header, "Fz_N");
    let mean_fz = rows.iter().map(|r| r[fz]).sum::<f64>() / rows.len() as f64;
    let mean_thrust = summary["mean_thrust_N"].as_f64().unwrap();
    assert!(close(mean_thrust, mean_fz, 1e-12), "{mean_thrust} vs {mean_fz}");
    assert!(mean_thrust > 0.0, "paper: positive mean thrust for 0 < φ0 < 180°");
    let peak_fz = rows.iter().map(|r| r[fz].abs()).fold(0.0, f64::max);
    assert!(close(summary["peak_Fz_N"].as_f64().unwrap(), peak_fz, 1e-15));
    let peaks: Vec<f64> = summary["peak_torque_Nm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(peaks.len(), 2);
    for (i, peak) in peaks.iter().enumerate() {
        let tau = column(&header, &format!("tau{}_Nm", i + 1));
        assert!(close(*peak, rows.iter().map(|r| r[tau].abs()).fold(0.0, f64::max), 1e-15));
    }
    let power = rows
        .iter()
        .map(|r| {
            (1..=2)
                .map(|i| r[column(&header, &format!("tau{i}_Nm"))] * r[column(&header, &format!("qd{i}_rad_s"))])
                .sum::<f64>()
        })
        .sum::<f64>()
        / rows.len() as f64;
    assert!(close(summary["mean_power_W"].as_f64().unwrap(), power, 1e-12));

    assert_svg(&svg);
    assert_eq!(listing(dir.path()).len(), 3, "no temporary files left: {:?}", listing(dir.path()));
}

#[test]
fn simulate_eight_rays_header_and_sampling() {
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "eight.csv");
    let svg = path(dir.path(), "eight.svg");
    finopt_ok(&[
        "simulate",
        &problem("eight_ray"),
        "--periods",
        "2",
        "--samples-per-period",
        "10",
        "--out",
        &csv,
        "--plot",
        &svg,
    ]);
    let expected = simulation_header(8);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().next().unwrap(), expected.join(","));
    assert_eq!(expected.len(), 52);
    let (_, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 20, "2 periods × 10 samples");
    // eight_ray's gait: f = 2 Hz, so t_19 = 19/(10·2).
    assert!(close(rows[19][0], 19.0 / 20.0, 1e-15));
    assert_svg(&svg);
}

#[test]
fn simulate_flags_override_the_problem_gait() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, json) = (path(dir.path(), "r.csv"), path(dir.path(), "r.json"));
    let flags = ["--frequency-hz", "1.25", "--phase-deg", "-90", "--periods", "3", "--samples-per-period", "7"];
    let summary = simulate_summary(&problem("rig_d7"), &flags, &csv, &json);
    assert_eq!(summary["problem"], "rig_d7");
    assert_eq!(summary["amplitude_deg"], 30.0, "kept from the problem");
    assert_eq!(summary["frequency_hz"], 1.25);
    assert_eq!(summary["phase_deg"], -90.0);
    assert_eq!(summary["periods"], 3);
    let (header, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 21);
    assert!(close(rows[20][0], 20.0 / (7.0 * 1.25), 1e-15));
    // A wave travelling the other way pushes the other way.
    assert!(summary["mean_thrust_N"].as_f64().unwrap() < 0.0);
    // Amplitude 30° on ray 1 (phase 0 at t = 0).
    let q1 = column(&header, "q1_rad");
    let max_q1 = rows.iter().map(|r| r[q1].abs()).fold(0.0, f64::max);
    assert!(max_q1 <= 30f64.to_radians() + 1e-12);
}

#[test]
fn simulate_without_a_problem_gait_needs_all_three_flags() {
    let dir = tempfile::tempdir().unwrap();
    let file = gaitless_problem(dir.path());
    let csv = path(dir.path(), "g.csv");
    let stderr = finopt_err(&["simulate", &file, "--amplitude-deg", "30", "--out", &csv]);
    assert!(
        stderr.contains("[gait]") && stderr.contains("--frequency-hz") && stderr.contains("--phase-deg"),
        "{stderr}"
    );
    assert!(!Path::new(&csv).exists());
    finopt_ok(&["simulate", &file, "--amplitude-deg", "30", "--frequency-hz", "2", "--phase-deg", "60", "--out", &csv]);
    assert_eq!(read_csv(&csv).1.len(), 100);

    let stderr = finopt_err(&["sweep", &file, "--phase-deg", "0:90:45", "--out", &csv]);
    assert!(stderr.contains("[gait]") && stderr.contains("--amplitude-deg"), "{stderr}");
}

#[test]
fn sweep_rows_are_the_product_of_the_axes_in_nested_order() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, svg) = (path(dir.path(), "sw.csv"), path(dir.path(), "sw.svg"));
    finopt_ok(&[
        "sweep",
        &problem("two_ray_paper"),
        "--phase-deg",
        "0:180:30",
        "--amplitude-deg",
        "20,30",
        "--frequency-hz",
        "1:2:0.5",
        "--spacing-m",
        "0.06,0.08",
        "--samples-per-period",
        "16",
        "--out",
        &csv,
        "--plot",
        &svg,
    ]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(
        text.lines().next().unwrap(),
        "amplitude_deg,frequency_hz,phase_deg,spacing_m,mean_thrust_N,peak_Fx_N,peak_Fy_N,peak_Fz_N,\
         peak_torque_hydro_Nm,peak_torque_membrane_Nm,peak_torque_Nm"
    );
    let (_, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 2 * 3 * 2 * 7);
    let mut expected = Vec::new();
    for a in [20.0, 30.0] {
        for f in [1.0, 1.5, 2.0] {
            for d in [0.06, 0.08] {
                for p in [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 180.0] {
                    expected.push([a, f, p, d]);
                }
            }
        }
    }
    let keys: Vec<[f64; 4]> = rows.iter().map(|r| [r[0], r[1], r[2], r[3]]).collect();
    assert_eq!(keys, expected);
    for row in &rows {
        assert!(row.iter().all(|v| v.is_finite()));
        if row[2] == 0.0 {
            assert_eq!(row[4], 0.0, "φ0 = 0: no separation, no thrust");
        }
        if (1.0..180.0).contains(&row[2]) {
            assert!(row[4] > 0.0, "positive mean thrust for 0 < φ0 < 180°");
        }
    }
    // Mean thrust grows with frequency (quadratically, paper §IV).
    let at = |a: f64, f: f64, d: f64, p: f64| rows.iter().find(|r| r[..4] == [a, f, p, d]).unwrap()[4];
    assert!(close(at(30.0, 2.0, 0.08, 60.0), 4.0 * at(30.0, 1.0, 0.08, 60.0), 1e-9));
    assert_svg(&svg);
}

#[test]
fn sweep_mean_thrust_equals_simulate_at_the_same_gait() {
    let dir = tempfile::tempdir().unwrap();
    for (name, args) in [
        ("two_ray_paper", ["--amplitude-deg", "35", "--frequency-hz", "1.5", "--phase-deg", "75"]),
        ("rig_d7", ["--amplitude-deg", "30", "--frequency-hz", "1.6", "--phase-deg", "60"]),
        ("eight_ray", ["--amplitude-deg", "25", "--frequency-hz", "2", "--phase-deg", "45"]),
    ] {
        let (csv, json, sweep_csv) =
            (path(dir.path(), "s.csv"), path(dir.path(), "s.json"), path(dir.path(), "sw.csv"));
        let file = problem(name);
        let mut simulate = vec!["simulate", &file, "--samples-per-period", "64", "--out", &csv, "--summary", &json];
        simulate.extend(args);
        finopt_ok(&simulate);
        let summary = read_json(&json);

        // The sweep spans the simulated phase among others; its default spacing is the problem's.
        let phase: f64 = args[5].parse().unwrap();
        let phases = format!("{}:{}:{}", phase - 30.0, phase + 30.0, 15.0);
        finopt_ok(&[
            "sweep",
            &file,
            "--amplitude-deg",
            args[1],
            "--frequency-hz",
            args[3],
            "--phase-deg",
            &phases,
            "--out",
            &sweep_csv,
        ]);
        let (_, rows) = read_csv(&sweep_csv);
        assert_eq!(rows.len(), 5);
        let row = rows.iter().find(|r| r[2] == phase).expect("the simulated phase is swept");
        let thrust = summary["mean_thrust_N"].as_f64().unwrap();
        assert!(close(row[4], thrust, 1e-12), "{name}: sweep {} vs simulate {thrust}", row[4]);
        assert!(close(row[7], summary["peak_Fz_N"].as_f64().unwrap(), 1e-12), "{name}: peak Fz");
        let peak_torque =
            summary["peak_torque_Nm"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).fold(0.0, f64::max);
        assert!(close(row[10], peak_torque, 1e-12), "{name}: peak torque");
    }
}

#[test]
fn sweep_defaults_keep_differing_membranes_and_show_the_first_spacing() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(problem("two_ray_paper")).unwrap();
    let membrane = "spacing_m = {D}\nh_min_m = 0.0\nh_max_m = 0.12\nstiffness_n_m = 360.0\n\
                    poisson_ratio = 0.5\ntension_ratio = 1.0\n";
    let start = text.find("[membrane]").unwrap();
    let end = text.find("[fluid]").unwrap();
    let membranes = format!(
        "[[membranes]]\n{}\n[[membranes]]\n{}\n",
        membrane.replace("{D}", "0.07"),
        membrane.replace("{D}", "0.09")
    );
    let text = format!("{}{}{}", &text[..start], membranes, &text[end..]).replace("ray_count = 2", "ray_count = 3");
    let file = path(dir.path(), "three.toml");
    std::fs::write(&file, text).unwrap();
    let csv = path(dir.path(), "sw.csv");
    finopt_ok(&["sweep", &file, "--phase-deg", "30,60", "--out", &csv]);
    let (_, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r[3] == 0.07 && r[0] == 30.0 && r[1] == 2.0), "{rows:?}");
    // With --spacing-m, every membrane gets the value.
    finopt_ok(&["sweep", &file, "--phase-deg", "30,60", "--spacing-m", "0.07", "--out", &csv]);
    let (_, uniform) = read_csv(&csv);
    assert!(uniform.iter().all(|r| r[3] == 0.07));
    assert_ne!(rows[0][4], uniform[0][4], "the second membrane changed");
}

/// Asserts that a failed command left `dir` exactly as it was.
#[test]
fn bad_problem_files_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "out.csv");
    let text = std::fs::read_to_string(problem("two_ray_paper")).unwrap();

    let unknown = path(dir.path(), "unknown.toml");
    std::fs::write(&unknown, text.replace("h_min_m = 0.0", "h_min_m = 0.0\nheight_m = 0.1")).unwrap();
    let negative = path(dir.path(), "negative.toml");
    std::fs::write(&negative, text.replace("spacing_m = 0.08", "spacing_m = -1")).unwrap();
    let before = listing(dir.path());

    for command in ["simulate", "sweep"] {
        let extra: &[&str] = if command == "sweep" { &["--phase-deg", "0:90:10"] } else { &[] };
        let run = |file: &str| {
            let mut args = vec![command, file, "--out", &csv];
            args.extend(extra);
            finopt_err(&args)
        };
        let missing = path(dir.path(), "missing.toml");
        let stderr = run(&missing);
        assert!(stderr.contains("cannot read") && stderr.contains("missing.toml"), "{stderr}");
        assert_eq!(stderr.matches("No such file").count(), 1, "cause printed once: {stderr}");

        let stderr = run(&unknown);
        assert!(stderr.contains("height_m") && stderr.contains("unknown field"), "{stderr}");

        let stderr = run(&negative);
        assert!(stderr.contains("membrane.spacing_m") && stderr.contains("must be > 0"), "{stderr}");
        assert!(stderr.contains("-1"), "{stderr}");
        assert_untouched(dir.path(), &before);
    }
}

#[test]
fn bad_arguments_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "out.csv");
    let svg = path(dir.path(), "out.svg");
    let paper = problem("two_ray_paper");
    let before = listing(dir.path());
    let sweep = |extra: &[&str]| {
        let mut args = vec!["sweep", paper.as_str(), "--out", &csv, "--plot", &svg];
        args.extend(extra);
        finopt_err(&args)
    };
    let simulate = |extra: &[&str]| {
        let mut args = vec!["simulate", paper.as_str(), "--out", &csv, "--plot", &svg];
        args.extend(extra);
        finopt_err(&args)
    };

    assert!(sweep(&["--phase-deg", "0:180:0"]).contains("error: --phase-deg: step must be > 0"));
    assert!(sweep(&["--phase-deg", "0:180:-5"]).contains("--phase-deg: step must be > 0"));
    assert!(sweep(&["--phase-deg", "0:180"]).contains("--phase-deg: a range is START:STOP:STEP"));
    assert!(sweep(&["--phase-deg", "0:x:1"]).contains("--phase-deg: 'x' is not a number"));
    assert!(sweep(&["--phase-deg", "90:0:1"]).contains("--phase-deg: start must be ≤ stop"));
    assert!(sweep(&["--phase-deg", "0:nan:1"]).contains("--phase-deg"));
    assert!(sweep(&["--phase-deg", "0:1e12:1"]).contains("--phase-deg"));
    assert!(sweep(&["--phase-deg", "0:90:1", "--amplitude-deg", "10,,20"]).contains("--amplitude-deg"));
    assert!(sweep(&["--phase-deg", "0:90:1", "--frequency-hz", "1,0"]).contains("--frequency-hz: must be > 0"));
    assert!(sweep(&["--phase-deg", "0:90:1", "--frequency-hz", "inf"]).contains("--frequency-hz"));
    assert!(sweep(&["--phase-deg", "0:90:1", "--spacing-m", "-0.05"]).contains("--spacing-m: must be > 0 (got -0.05)"));
    assert!(
        sweep(&["--phase-deg", "0:90:1", "--spacing-m", "0:0.1:0.05"]).contains("--spacing-m: must be > 0 (got 0)")
    );
    let stderr = sweep(&["--phase-deg", "0:180:0.001", "--amplitude-deg", "1:100:0.01"]);
    assert!(stderr.contains("gaits") && stderr.contains("at most"), "{stderr}");
    assert!(sweep(&["--phase-deg", "0:90:1", "--samples-per-period", "0"]).contains("--samples-per-period"));
    assert!(sweep(&[]).contains("--phase-deg"), "required flag");

    assert!(simulate(&["--frequency-hz", "0"]).contains("--frequency-hz: must be a finite number > 0"));
    assert!(simulate(&["--frequency-hz", "-2"]).contains("--frequency-hz"));
    assert!(simulate(&["--frequency-hz", "NaN"]).contains("--frequency-hz"));
    assert!(simulate(&["--frequency-hz", "inf"]).contains("--frequency-hz"));
    assert!(simulate(&["--amplitude-deg", "nan"]).contains("--amplitude-deg"));
    assert!(simulate(&["--phase-deg", "inf"]).contains("--phase-deg"));
    assert!(simulate(&["--samples-per-period", "0"]).contains("--samples-per-period"));
    assert!(simulate(&["--samples-per-period", "-3"]).contains("--samples-per-period"));
    assert!(simulate(&["--periods", "0"]).contains("--periods"));
    assert!(simulate(&["--periods", "100000", "--samples-per-period", "1000"]).contains("at most"));
    assert_untouched(dir.path(), &before);

    // Two outputs on one file.
    let stderr = finopt_err(&["simulate", &paper, "--out", &csv, "--summary", &csv]);
    assert!(stderr.contains("--out") && stderr.contains("--summary") && stderr.contains("same file"), "{stderr}");
    assert_untouched(dir.path(), &before);
}

#[test]
fn no_output_appears_when_any_output_fails() {
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "out.csv");
    let json = path(dir.path(), "out.json");
    let unwritable = path(dir.path(), "no/such/dir/out.svg");
    let before = listing(dir.path());
    let stderr =
        finopt_err(&["simulate", &problem("two_ray_paper"), "--out", &csv, "--summary", &json, "--plot", &unwritable]);
    assert!(stderr.contains("--plot") && stderr.contains("does not exist"), "{stderr}");
    assert_untouched(dir.path(), &before);
    let stderr = finopt_err(&[
        "sweep",
        &problem("two_ray_paper"),
        "--phase-deg",
        "0:90:45",
        "--out",
        &csv,
        "--plot",
        &unwritable,
    ]);
    assert!(stderr.contains("--plot"), "{stderr}");
    assert_untouched(dir.path(), &before);

    // An existing output is replaced only on success, and kept on failure.
    std::fs::write(&csv, "old\n").unwrap();
    finopt_err(&["simulate", &problem("two_ray_paper"), "--frequency-hz", "0", "--out", &csv]);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "old\n");
    finopt_ok(&["simulate", &problem("two_ray_paper"), "--out", &csv]);
    assert!(std::fs::read_to_string(&csv).unwrap().starts_with("t_s,"));
}

#[test]
fn help_documents_every_flag_with_units_and_defaults() {
    let help = finopt_ok(&["simulate", "--help"]);
    for text in ["--amplitude-deg", "degrees", "--frequency-hz", "Hz", "--phase-deg", "--periods", "[default: 1]"] {
        assert!(help.contains(text), "simulate --help lacks {text}:\n{help}");
    }
    assert!(help.contains("--samples-per-period") && help.contains("[default: 100]"));
    assert!(help.contains("--out") && help.contains("--summary") && help.contains("--plot"));
    let help = finopt_ok(&["sweep", "--help"]);
    for text in
        ["--phase-deg", "START:STOP:STEP", "--amplitude-deg", "--frequency-hz", "--spacing-m", " m,", "[default: 64]"]
    {
        assert!(help.contains(text), "sweep --help lacks {text}:\n{help}");
    }
}
