//! The bad-input catalogue: every reproducer of a crash, a NaN with exit 0 or a poor message
//! gives one `error:` line naming the key or flag and exit 2, and leaves no file behind.

use std::path::Path;

mod common;
use common::{finopt, finopt_err, finopt_ok, listing, path, problem};

/// Writes the shipped problem `base` with `from` replaced by `to` as `dir/name`.
fn variant(dir: &Path, name: &str, base: &str, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(problem(base)).unwrap();
    assert!(text.contains(from), "{base} has no `{from}`");
    let file = path(dir, name);
    std::fs::write(&file, text.replacen(from, to, 1)).unwrap();
    file
}

/// Asserts one `error:` line, exit 2, containing every one of `parts`.
fn refused(args: &[&str], parts: &[&str]) {
    let stderr = finopt_err(args);
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(stderr.len() < 600, "short: {} bytes", stderr.len());
    for part in parts {
        assert!(stderr.contains(part), "`{part}` missing in: {stderr}");
    }
}

#[test]
fn sizes_beyond_memory_are_refused_with_the_key_and_the_figure() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = path(d, "o.json");
    for rays in ["18446744073709551615", "100000000000"] {
        let p = variant(d, "rays.toml", "eight_ray_fourier", "ray_count = 8", &format!("ray_count = {rays}"));
        refused(&["check", &p], &["fin.ray_count", "at most 1024 rays"]);
    }
    // A 1,000-ray Fourier problem once needed an 18 GB dense Jacobian; with the sparse one it
    // fits, and is accepted (its optimization is timed in the README's scaling table).
    let p = variant(d, "wide.toml", "eight_ray_fourier", "ray_count = 8", "ray_count = 1000");
    finopt_ok(&["check", &p]);
    for samples in ["1000000000", "18446744073709551615"] {
        let p = variant(
            d,
            "m.toml",
            "eight_ray_fourier",
            "samples_per_period = 64",
            &format!("samples_per_period = {samples}"),
        );
        refused(&["check", &p], &["optimize.samples_per_period", "of memory"]);
    }
    for harmonics in ["1000000000", "100000"] {
        let p = variant(d, "k.toml", "eight_ray_fourier", "harmonics = 3", &format!("harmonics = {harmonics}"));
        refused(&["check", &p], &["optimize.harmonics", "of memory"]);
        refused(&["optimize", &p, "--out", &out], &["optimize.harmonics", "of memory"]);
    }
    let eight = problem("eight_ray_fourier");
    // A ray count beyond a problem file's is refused as such; a harmonic count by the parameters
    // it would imply.
    for (rays, harmonics, key) in [
        ("18446744073709551615", "18446744073709551615", "ray_count: at most 1024 rays"),
        ("1000000000", "3", "ray_count: at most 1024 rays"),
        ("8", "1000000000", "parameters"),
    ] {
        let gait = path(d, "g.json");
        let text = format!(
            r#"{{"family":"fourier","ray_count":{rays},"harmonics":{harmonics},"frequency_hz":2,"parameters":{{}}}}"#
        );
        std::fs::write(&gait, text).unwrap();
        refused(&["evaluate", &eight, "--gait", &gait], &["--gait", key]);
    }
    let efficiency = problem("two_ray_efficiency");
    refused(&["optimize", &efficiency, "--starts", "1000000000000", "--out", &out], &["--starts:", "at most 1000"]);
    let problems = path(Path::new(env!("CARGO_MANIFEST_DIR")), "problems");
    let bench = ["bench", "--problems", problems.as_str(), "--repeats", "18446744073709551615", "--out", out.as_str()];
    refused(&bench, &["--repeats:", "of memory"]);
    let paper = problem("two_ray_paper");
    let csv = path(d, "s.csv");
    let sweep = [
        "sweep",
        paper.as_str(),
        "--phase-deg",
        "0:90:30",
        "--samples-per-period",
        "1000000000",
        "--out",
        csv.as_str(),
    ];
    refused(&sweep, &["--samples-per-period:", "of memory"]);
    let names: Vec<_> = listing(d).iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| n.ends_with(".toml") || n == "g.json"), "no output: {names:?}");
}

#[test]
fn values_outside_physical_sense_are_refused_with_the_range_and_typos_warned() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let huge = variant(d, "huge.toml", "two_ray_efficiency", "spacing_m = 0.08", "spacing_m = 1e300");
    let o = path(d, "o.json");
    for command in [&["check", huge.as_str()][..], &["optimize", huge.as_str(), "--out", o.as_str()]] {
        refused(command, &["membrane.spacing_m: 1e300 is outside the plausible range 0.00001 ≤ x ≤ 100 m"]);
    }
    let torque = variant(d, "t.toml", "two_ray_torque_limited", "torque_nm = 0.5", "torque_nm = 1e300");
    refused(&["check", &torque], &["limits.torque_nm[0]: 1e300 is outside the plausible range"]);
    let gravity = variant(d, "g.toml", "two_ray_paper", "gravity_m_s2 = 9.81", "gravity_m_s2 = nan");
    refused(&["check", &gravity], &["fin.gravity_m_s2:"]);
    // A spacing of 80 m (millimetres as metres?) is accepted with a warning.
    let typo = variant(d, "typo.toml", "two_ray_paper", "spacing_m = 0.08", "spacing_m = 80");
    let out = finopt(&["check", &typo]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.starts_with("warning:") && stderr.contains("membrane.spacing_m: 80 m is unusually large"),
        "{stderr}"
    );

    // Gait frequencies no fin beats at: refused, never a NaN or "inf s" table.
    let paper = problem("two_ray_paper");
    for frequency in ["1e308", "1e-320"] {
        let gait = path(d, "gait.json");
        let text = format!(
            r#"{{"family":"traveling-sine","ray_count":2,"frequency_hz":{frequency},"parameters":{{"amplitude_deg":30,"phase_deg":60}}}}"#
        );
        std::fs::write(&gait, text).unwrap();
        let csv = path(d, "rig.csv");
        refused(
            &["export", &gait, "--problem", &paper, "--out", &csv],
            &["frequency_hz:", "outside the plausible range"],
        );
        assert!(!Path::new(&csv).exists());
    }
}

#[test]
fn flag_errors_are_one_line_naming_the_flag() {
    let p = problem("two_ray_efficiency");
    refused(&["optimize", &p, "--seed", "-1", "--out", "o.json"], &["--seed: must not be negative (got -1)"]);
    // A ranged unsigned flag says the same (not "-1 is not in 0..=4294967295").
    let result = path(Path::new(env!("CARGO_MANIFEST_DIR")), "examples/gaits/per_ray_sine.json");
    let export = ["export", &result, "--problem", &p, "--periods", "-1", "--out", "t.csv"];
    refused(&export, &["--periods: must not be negative (got -1)"]);
    refused(&["optimize", &p, "--seed", "x", "--out", "o.json"], &["--seed"]);
    refused(&["optimize", &p], &["--out"]);
    refused(&["simulate", "--bogus"], &["--bogus"]);
    refused(&["sweep", &p, "--out", "s.csv"], &["--phase-deg"]);
    refused(&["frobnicate"], &["frobnicate"]);
    refused(&["bench", "--repeats"], &["--repeats"]);
    refused(&[], &["a command is required", "optimize"]);
    // A negative value is a value, not an unknown flag.
    let dir = tempfile::tempdir().unwrap();
    let csv = path(dir.path(), "s.csv");
    common::finopt_ok(&["sweep", &problem("two_ray_paper"), "--phase-deg", "-30:30:10", "--out", &csv]);
    assert_eq!(common::read_csv(&csv).1.len(), 7);
}

#[test]
fn messages_name_the_key_and_stay_short() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let paper = problem("two_ray_paper");
    let gait = |text: &str| {
        let file = path(d, "gait.json");
        std::fs::write(&file, text).unwrap();
        file
    };
    let typed = gait(r#"{"family":"traveling-sine","ray_count":"2","frequency_hz":2,"parameters":{}}"#);
    refused(&["evaluate", &paper, "--gait", &typed], &["ray_count: invalid type"]);
    let twice = gait(
        r#"{"family":"traveling-sine","ray_count":2,"frequency_hz":2,"frequency_hz":3,"parameters":{"amplitude_deg":30,"phase_deg":60}}"#,
    );
    refused(&["evaluate", &paper, "--gait", &twice], &["frequency_hz: appears twice"]);
    let long =
        gait(&format!(r#"{{"family":"{}","ray_count":2,"frequency_hz":2,"parameters":{{}}}}"#, "x".repeat(10_000_000)));
    refused(&["evaluate", &paper, "--gait", &long], &["family:"]);

    let text = std::fs::read_to_string(&paper).unwrap();
    let table = path(d, "table.toml");
    std::fs::write(&table, format!("{text}\n[fin]\nray_count = 3\n")).unwrap();
    refused(&["check", &table], &["duplicate key `fin`"]);
    let utf8 = path(d, "utf8.toml");
    let mut bytes = b"[fin]\nray_count = 2\xff\n".to_vec();
    bytes.extend_from_slice(text.as_bytes());
    std::fs::write(&utf8, bytes).unwrap();
    refused(&["check", &utf8], &["line 2, column 14: invalid UTF-8 at byte 19"]);
    let big = variant(d, "big.toml", "two_ray_paper", "gravity_m_s2 = 9.81", "gravity_m_s2 = 1e300");
    refused(&["check", &big], &["fin.gravity_m_s2: 1e300 is outside"]);
    let string = variant(
        d,
        "s.toml",
        "two_ray_paper",
        "surface_element = \"exact\"",
        &format!("surface_element = \"{}\"", "y".repeat(10_000_000)),
    );
    refused(&["check", &string], &["fluid.surface_element", "message cut"]);
}

/// A clean 1 kHz log of two rays (1 Hz sine, 2 s) with the given thrust column.
fn log(dir: &Path, name: &str, angle: impl Fn(usize, f64) -> f64, thrust: impl Fn(usize) -> f64) -> String {
    let mut text = String::from("t_s,q1_rad,q2_rad,Fz_N\n");
    for j in 0..2000 {
        let t = j as f64 / 1000.0;
        text.push_str(&format!("{t},{},{},{}\n", angle(j, t), angle(j, t - 0.1), thrust(j)));
    }
    let file = path(dir, name);
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn replay_refuses_degenerate_fits_and_absurd_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = problem("two_ray_paper");
    let out = path(d, "pred.csv");
    let sine = |_: usize, t: f64| 0.5 * (std::f64::consts::TAU * t).sin();
    let spike = log(d, "spike.csv", sine, |j| if j == 1000 { 1e308 } else { 0.1 });
    refused(
        &["replay", &spike, "--problem", &p, "--out", &out],
        &["line 1002, column `Fz_N`", "beyond any fin's thrust"],
    );
    let turns = log(d, "turns.csv", |_, _| 1e6, |_| 0.1);
    refused(&["replay", &turns, "--problem", &p, "--out", &out], &["column `q1_rad`", "beyond a full turn"]);
    let zero = log(d, "zero.csv", sine, |_| 0.0);
    refused(&["replay", &zero, "--problem", &p, "--out", &out], &["R² is undefined"]);
    let good = log(d, "good.csv", sine, |j| 0.2 + 0.01 * (j as f64).sin());
    refused(&["replay", &good, "--problem", &p, "--cutoff-hz", "1e-20", "--out", &out], &["--cutoff-hz:", "Hz"]);
    // A log sampled too finely for its rate to be a number names its column, not a flag.
    let fine = path(d, "fine.csv");
    let rows: String = (0..200).map(|j| format!("{},0,0\n", j as f64 * 1e-310)).collect();
    std::fs::write(&fine, format!("t_s,q1_rad,q2_rad\n{rows}")).unwrap();
    let stderr = finopt_err(&["replay", &fine, "--problem", &p, "--out", &out]);
    assert!(stderr.contains("column `t_s`") && !stderr.contains("--sample-rate"), "{stderr}");
    assert!(!Path::new(&out).exists());
}

#[test]
fn replay_reads_a_byte_order_mark_and_wide_headers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = problem("two_ray_paper");
    let out = path(d, "pred.csv");
    let rows: String = (0..2000)
        .map(|j| {
            let t = j as f64 / 1000.0;
            format!(
                "{t},{},{}\n",
                0.3 * (std::f64::consts::TAU * t).sin(),
                0.3 * (std::f64::consts::TAU * t - 1.0).sin()
            )
        })
        .collect();
    let bom = path(d, "bom.csv");
    std::fs::write(&bom, format!("\u{feff}t_s,q1_rad,q2_rad\n{rows}")).unwrap();
    let stdout = common::finopt_ok(&["replay", &bom, "--problem", &p, "--out", &out]);
    assert!(stdout.contains("replayed 2000 samples"), "{stdout}");
    // 100,000 columns: the duplicate check is linear (it was quadratic: 12.7 s).
    let wide = path(d, "wide.csv");
    let extra: String = (0..100_000).map(|k| format!(",x{k}")).collect();
    std::fs::write(&wide, format!("t_s,q1_rad,q2_rad{extra},x7\n")).unwrap();
    refused(&["replay", &wide, "--problem", &p, "--out", &out], &["column `x7` appears twice"]);
}

/// The second catalogue's messages: a number just outside its range printed once compacted, not
/// `1e0e2`; one prefix per message; values starting with a hyphen reach their flag's check; a
/// gait file's absurd amplitude is refused by its plausible range; `init --name` escapes quotes.
#[test]
fn messages_of_the_second_catalogue_are_readable() {
    let dir = tempfile::tempdir().unwrap();
    let drag = variant(
        dir.path(),
        "drag.toml",
        "two_ray_paper",
        "drag_coefficient = 2.8",
        "drag_coefficient = 100.00000000000001",
    );
    refused(&["check", &drag], &["fluid.drag_coefficient: 1.0000000000000001e2 is outside the plausible range"]);
    let err = finopt_err(&["check", &drag]);
    assert!(!err.contains("e0e"), "{err}");
    refused(
        &["study", "run", &problem("two_ray_paper"), "--out", &path(dir.path(), "s"), "--shard", "-1/2"],
        &["--shard"],
    );
    let gait = path(dir.path(), "huge.json");
    std::fs::write(
        &gait,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 1.0, "parameters": {"amplitude_deg": 1e6, "phase_deg": 30}}"#,
    )
    .unwrap();
    refused(
        &["selfprop", &problem("rig_d7"), "--gait", &gait, "--out", &path(dir.path(), "sp.csv")],
        &["parameters.amplitude_deg", "plausible range"],
    );
    refused(
        &["evaluate", &problem("two_ray_torque_limited"), "--gait", &gait],
        &["parameters.amplitude_deg", "plausible range"],
    );
    let out = path(dir.path(), "named.toml");
    refused(&["init", "--name", "my fin\nerror: forged", "--out", &out], &["--name: must not hold control characters"]);
    finopt_ok(&["init", "--name", "my \"fin\" \\ one", "--out", &out]);
    finopt_ok(&["check", &out]);
    assert_eq!(listing(dir.path()).len(), 3, "the two inputs and the init output only");
}

/// Input files larger than any finopt file are refused before they are read (a 65 MiB result
/// or problem file, sparse here), and a gait that does no work has no thrust per power.
#[test]
fn huge_input_files_and_undefined_objectives_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["huge.json", "huge.toml"] {
        let file = path(dir.path(), name);
        std::fs::File::create(&file).unwrap().set_len(65 << 20).unwrap();
        let args: Vec<&str> =
            if name.ends_with(".json") { vec!["evaluate", "PROBLEM", "--gait", &file] } else { vec!["check", &file] };
        let main = problem("two_ray_torque_limited");
        let args: Vec<&str> = args.iter().map(|a| if *a == "PROBLEM" { main.as_str() } else { a }).collect();
        refused(&args, &[name, "68157440 bytes, more than any finopt problem, gait or result file (at most 64 MiB)"]);
    }
    let still = path(dir.path(), "still.json");
    std::fs::write(
        &still,
        r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 2, "parameters": {"amplitude_deg": 0, "phase_deg": 40}}"#,
    )
    .unwrap();
    let json = path(dir.path(), "still_report.json");
    refused(
        &["evaluate", &problem("two_ray_efficiency"), "--gait", &still, "--json", &json],
        &["gait: thrust per power is undefined for this gait: it does no positive work"],
    );
    assert!(!Path::new(&json).exists());
}

#[test]
fn inputs_that_are_not_regular_files_or_carry_hostile_values_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = path(d, "o.json");
    // A FIFO would block a reader forever, /dev/zero never ends: both refused before reading.
    let fifo = path(d, "p.toml");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    refused(&["check", &fifo], &["p.toml", "not a regular file"]);
    refused(&["check", "/dev/zero"], &["/dev/zero", "not a regular file"]);
    let torque = problem("two_ray_torque_limited");
    refused(&["evaluate", &torque, "--gait", &fifo], &["not a regular file"]);
    // Names: a 65,536-character name once panicked the report's table; a newline could forge a line.
    let long_name = format!("name = \"{}\"", "x".repeat(70_000));
    let long = variant(d, "long.toml", "two_ray_torque_limited", "name = \"two_ray_torque_limited\"", &long_name);
    refused(&["check", &long], &["name: at most 200 characters"]);
    let forged = variant(d, "nl.toml", "two_ray_torque_limited", "name = \"", "name = \"a\\nerror: forged ");
    refused(&["check", &forged], &["name: must not hold control characters"]);
    // Subnormal limits and lengths turned into infinite ratios.
    let tiny = variant(d, "tiny.toml", "two_ray_torque_limited", "torque_nm = 0.5", "torque_nm = 1e-320");
    refused(&["check", &tiny], &["limits.torque_nm", "plausible range 0.000001 ≤ x"]);
    // Pairs take exactly two numbers; a frequency table no unknown key.
    let triple =
        variant(d, "triple.toml", "two_ray_torque_limited", "amplitude_deg = [", "amplitude_deg = [10.0, 50.0, 60.0, ");
    refused(&["check", &triple], &["optimize.bounds", "exactly two numbers"]);
    let sine = problem("eight_ray_sine");
    let text = std::fs::read_to_string(&sine).unwrap();
    let step = path(d, "step.toml");
    let re = text.replacen("upper = 3.0", "upper = 3.0, step = 0.5", 1);
    assert_ne!(re, text, "eight_ray_sine has a frequency table");
    std::fs::write(&step, re).unwrap();
    refused(&["check", &step], &["unknown field `step`"]);
    // A trailing slash on a second output once left the first written.
    let plot = format!("{}/x.svg/", d.display());
    refused(&["optimize", &torque, "--out", &out, "--plot", &plot], &["--plot", "ends with a path separator"]);
    assert!(!Path::new(&out).exists(), "nothing written");
    // Sweep flags hold the problem file's plausible ranges.
    let csv = path(d, "s.csv");
    refused(
        &["sweep", &torque, "--phase-deg", "0", "--amplitude-deg", "1e6", "--out", &csv],
        &["--amplitude-deg", "plausible"],
    );
    refused(
        &["sweep", &torque, "--phase-deg", "0", "--spacing-m", "1000", "--out", &csv],
        &["--spacing-m", "plausible"],
    );
    let names: Vec<_> = listing(d).iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert!(names.iter().all(|n| n.ends_with(".toml")), "no output: {names:?}");
}

#[test]
fn exports_refuse_servo_ranges_that_never_move_ramps_too_short_and_unchecked_hashes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let torque = problem("two_ray_torque_limited");
    let result = path(d, "r.json");
    finopt_ok(&["optimize", &torque, "--out", &result, "--max-evals", "400"]);
    let csv = path(d, "t.csv");
    let export = |extra: &[&str]| {
        let mut args = vec!["export", result.as_str(), "--problem", torque.as_str(), "--out", csv.as_str()];
        args.extend_from_slice(extra);
        args.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |extra: &[&str], parts: &[&str]| {
        let args = export(extra);
        refused(&args.iter().map(String::as_str).collect::<Vec<_>>(), parts);
    };
    run(&["--units", "servo", "--servo-range-deg", "1e9"], &["--servo-range-deg", "3600"]);
    run(&["--ramp-s", "1e-300"], &["--ramp-s", "1e-300"]);
    // A result whose problem hash is null, or that names a problem without any provenance.
    let mut document = common::read_json(&result);
    document["provenance"]["problem_sha256"] = serde_json::Value::Null;
    std::fs::write(&result, document.to_string()).unwrap();
    run(&[], &["problem_sha256 is missing or null"]);
    document.as_object_mut().unwrap().remove("provenance");
    std::fs::write(&result, document.to_string()).unwrap();
    run(&[], &["no provenance.problem_sha256"]);
    assert!(!Path::new(&csv).exists(), "nothing written");
}

#[test]
fn a_merge_output_named_like_a_journal_of_the_study_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().display().to_string();
    let out = path(dir.path(), "shard-9.jsonl");
    refused(&["study", "merge", &study, "--out", &out], &["--out", "named like a shard journal"]);
    assert!(listing(dir.path()).is_empty(), "nothing written");
}
