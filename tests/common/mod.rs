//! Helpers shared by the end-to-end CLI tests: run the real binary, find shipped problems.

#![allow(dead_code)] // each test file uses a different subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the real binary with `args`.
pub fn finopt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_finopt")).args(args).output().expect("run finopt")
}

/// Runs the binary and asserts success; returns stdout.
pub fn finopt_ok(args: &[&str]) -> String {
    let out = finopt(args);
    assert!(
        out.status.success(),
        "finopt {args:?} failed ({:?}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("stdout is UTF-8")
}

/// Runs the binary, asserts exit code 2, an `error:` line and no panic; returns stderr.
pub fn finopt_err(args: &[&str]) -> String {
    let out = finopt(args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "finopt {args:?} should exit 2; stderr:\n{stderr}");
    assert!(stderr.starts_with("error:"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.stdout.is_empty(), "nothing on stdout on failure");
    stderr
}

/// A shipped problem file's path.
pub fn problem(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems").join(format!("{name}.toml")).display().to_string()
}

/// A copy in `dir` of a shipped problem file with the paper's model (`added_mass_coefficient =
/// 0`), whose optima are known independently; its path.
pub fn paper_model_problem(dir: &Path, name: &str) -> String {
    let text = std::fs::read_to_string(problem(name)).unwrap();
    assert!(!text.contains("added_mass_coefficient"), "{name} sets C_a already");
    let text = text.replacen("[fluid]", "[fluid]\nadded_mass_coefficient = 0.0", 1);
    assert!(text.contains("added_mass_coefficient"), "{name} has no [fluid] table");
    let out = path(dir, &format!("{name}.toml"));
    std::fs::write(&out, text).unwrap();
    out
}

/// `dir/name` as a string.
pub fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

/// Files in `dir` (including hidden temporaries).
pub fn listing(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
}

/// A CSV file as its header and rows of numbers.
pub fn read_csv(path: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut reader = csv::Reader::from_path(path).expect("open csv");
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(|v| v.parse::<f64>().unwrap_or_else(|_| panic!("bad number {v:?}"))).collect())
        .collect();
    (header, rows)
}

/// A JSON file's value.
pub fn read_json(path: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).expect("valid JSON")
}

/// Writes `value` as JSON to `dir/name`; returns the path.
pub fn write_json(dir: &Path, name: &str, value: &serde_json::Value) -> String {
    let file = path(dir, name);
    std::fs::write(&file, serde_json::to_string_pretty(value).unwrap()).unwrap();
    file
}

/// A JSON number.
pub fn number(value: &serde_json::Value) -> f64 {
    value.as_f64().unwrap_or_else(|| panic!("not a number: {value}"))
}

/// The index of CSV column `name`.
pub fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// Whether `a` and `b` agree within the relative `tolerance`.
pub fn close(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() <= tolerance * a.abs().max(b.abs()).max(1e-300)
}

/// Asserts that a failed command left `dir` as it was.
pub fn assert_untouched(dir: &Path, before: &[PathBuf]) {
    assert_eq!(listing(dir), before, "a failed command must leave no file behind");
}

/// Asserts that the JSON object `value` has every key of the space-separated `keys`.
pub fn assert_keys(value: &serde_json::Value, keys: &str) {
    for key in keys.split_whitespace() {
        assert!(value.get(key).is_some(), "no {key}: {value:#}");
    }
}

/// Runs `finopt simulate PROBLEM EXTRA… --out CSV --summary JSON`, asserting success; returns
/// the summary.
pub fn simulate_summary(problem: &str, extra: &[&str], csv: &str, json: &str) -> serde_json::Value {
    let mut args = vec!["simulate", problem];
    args.extend(extra);
    args.extend(["--out", csv, "--summary", json]);
    finopt_ok(&args);
    read_json(json)
}

/// The expected header of `simulate`'s CSV for `n` rays.
pub fn simulation_header(n: usize) -> Vec<String> {
    let mut expected = vec!["t_s".to_string()];
    expected.extend((1..=n).map(|i| format!("q{i}_rad")));
    expected.extend((1..=n).map(|i| format!("qd{i}_rad_s")));
    expected.extend(["Fx_N", "Fy_N", "Fz_N"].map(String::from));
    for part in ["", "_hydro", "_membrane", "_rigid"] {
        expected.extend((1..=n).map(|i| format!("tau{i}{part}_Nm")));
    }
    expected
}
