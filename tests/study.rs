//! `finopt study run` and `finopt study merge` end to end: shards merge to the bytes of one
//! process, cells match `finopt optimize` on the same problem written by hand, a killed shard
//! resumes without loss or duplicates, and bad studies fail with one line naming the cell.

mod common;

use common::{assert_untouched, finopt, finopt_err, finopt_ok, listing, paper_model_problem, path, problem, read_json};
use std::path::Path;
use std::process::{Command, Output};

/// A tiny two-ray study: torque limit × spacing on the grid, and one three-ray Fourier cell; its
/// base is the main job with the paper's model (no added mass), whose optimum is known.
fn write_study(dir: &Path, starts: usize) -> String {
    let base = paper_model_problem(dir, "two_ray_torque_limited");
    let text = format!(
        r#"base = "{base}"
[axes]
"limits.torque_nm" = [0.3, 0.5]
"membrane.spacing_m" = [0.06, 0.08]
[[cells]]
"fin.ray_count" = 3
"optimize.family" = {{ value = "fourier", with = {{ "optimize.harmonics" = 1, "optimize.bounds" = {{ coefficient_deg = [-60.0, 60.0] }} }} }}
[run]
solver = "sqp"
starts = {starts}
seed = 7
"#,
        base = base.replace('\\', "/")
    );
    let file = path(dir, "study.toml");
    std::fs::write(&file, text).unwrap();
    file
}

/// A study file `dir/bad.toml` on the shipped main job with `body` after its `base` line.
fn study_on_main_job(dir: &Path, body: &str) -> String {
    let base = problem("two_ray_torque_limited").replace('\\', "/");
    let file = path(dir, "bad.toml");
    std::fs::write(&file, format!("base = \"{base}\"\n{body}")).unwrap();
    file
}

/// Runs the binary with `RAYON_NUM_THREADS` and further environment variables.
fn finopt_env(args: &[&str], threads: usize, vars: &[(&str, &str)]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_finopt"));
    command.args(args).env("RAYON_NUM_THREADS", threads.to_string());
    for name in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_COUNT", "JOB_COMPLETION_INDEX"] {
        command.env_remove(name);
    }
    command.envs(vars.iter().copied()).output().expect("run finopt")
}

fn assert_ok(out: &Output) -> String {
    assert!(out.status.success(), "failed ({:?}):\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// The lines of a shard file.
fn lines(file: &str) -> Vec<String> {
    std::fs::read_to_string(file).unwrap().lines().map(String::from).collect()
}

#[test]
fn shards_and_threads_merge_to_the_bytes_of_one_process() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 2);
    let (one, three) = (path(dir.path(), "one"), path(dir.path(), "three"));
    let stdout = assert_ok(&finopt_env(&["study", "run", &study, "--out", &one], 1, &[]));
    assert!(stdout.contains("shard 0/1 holds 5 of 5 cells: 0 already done, ran 5"), "{stdout}");
    for shard in ["0/3", "1/3", "2/3"] {
        assert_ok(&finopt_env(&["study", "run", &study, "--out", &three, "--shard", shard], 2, &[]));
    }
    // Cell k is in shard k mod 3.
    let cells = |file: &str| -> Vec<u64> {
        lines(file)
            .iter()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["cell"].as_u64().unwrap())
            .collect()
    };
    let mut held = cells(&path(dir.path(), "three/shard-1.jsonl"));
    held.sort();
    assert_eq!(held, [1, 4], "in the order they finished");

    let (a, b) = (path(dir.path(), "a.csv"), path(dir.path(), "b.csv"));
    let gaits = path(dir.path(), "gaits");
    finopt_ok(&["study", "merge", &one, "--out", &a, "--gaits", &gaits]);
    assert_ok(&finopt_env(&["study", "merge", &three, "--out", &b], 2, &[]));
    let table = std::fs::read_to_string(&a).unwrap();
    assert_eq!(table, std::fs::read_to_string(&b).unwrap(), "byte-identical tables");
    let rows: Vec<Vec<&str>> = table.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0],
        [
            "limits.torque_nm",
            "membrane.spacing_m",
            "fin.ray_count",
            "optimize.family",
            "objective",
            "mean_thrust_N",
            "mean_power_W",
            "feasible",
            "worst_torque_margin",
            "gap_relative",
            "status",
            "starts",
            "starts_at_best"
        ]
    );
    assert_eq!(rows.len(), 6);
    assert_eq!(rows[1][..4], ["0.3", "0.06", "", ""]);
    assert_eq!(rows[5][..4], ["", "", "3", "fourier"]);
    assert!(rows[1..].iter().all(|r| r[7] == "true" && r[11] == "2"), "{table}");

    // The documented optimum of the base problem (limits at every instant): torque 0.5, D = 0.08.
    let objective = |row: &[&str]| row[4].parse::<f64>().unwrap();
    assert!((objective(&rows[4]) - 0.986959).abs() < 1e-5, "{}", rows[4][4]);
    // A more limited servo or a narrower membrane makes less thrust.
    assert!(objective(&rows[1]) < objective(&rows[2]) && objective(&rows[2]) < objective(&rows[4]));
    // The three-ray cell got the Fourier family's start for three rays; its best gait is a file.
    let gait = read_json(&path(dir.path(), "gaits/cell-0004.json"));
    assert_eq!((gait["family"].as_str(), gait["ray_count"].as_u64()), (Some("fourier"), Some(3)));
    assert_eq!(gait["parameters"].as_object().unwrap().len(), 6);
}

#[test]
fn a_cell_is_the_optimum_of_its_problem_written_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 1);
    let out = path(dir.path(), "out");
    finopt_ok(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    // Cell 0: torque 0.3 N m, D = 0.06 m, written into the base file's text.
    let text = std::fs::read_to_string(path(dir.path(), "two_ray_torque_limited.toml")).unwrap();
    let text = text.replace("torque_nm = 0.5", "torque_nm = 0.3").replace("spacing_m = 0.08", "spacing_m = 0.06");
    let edited = path(dir.path(), "edited.toml");
    std::fs::write(&edited, text).unwrap();
    let result = path(dir.path(), "result.json");
    finopt_ok(&["optimize", &edited, "--starts", "1", "--out", &result]);
    let expected = read_json(&result);
    let records: Vec<serde_json::Value> =
        lines(&path(dir.path(), "out/shard-0.jsonl")).iter().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(records.len(), 2, "cells 0 and 4");
    let record = records.iter().find(|r| r["cell"] == 0).expect("cell 0");
    assert_eq!(record["axes"]["limits.torque_nm"], 0.3);
    for key in ["objective", "mean_thrust_N", "mean_power_W", "variables", "constraint_margins", "verification"] {
        assert_eq!(record["result"][key], expected[key], "{key}");
    }
    assert!(record["provenance"]["hostname"].is_string() && record["provenance"]["optimize_wall_time_s"].is_number());
}

#[test]
fn a_killed_shard_resumes_without_loss_or_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 1);
    let out = path(dir.path(), "out");
    let file = path(dir.path(), "out/shard-0.jsonl");
    finopt_ok(&["study", "run", &study, "--out", &out]);
    let whole = lines(&file);
    let full = path(dir.path(), "full.csv");
    finopt_ok(&["study", "merge", &out, "--out", &full]);
    // Killed while writing its third cell: two whole lines and part of a third.
    let cut = format!("{}\n{}\n{}", whole[0], whole[1], &whole[2][..whole[2].len() / 2]);
    std::fs::write(&file, cut).unwrap();
    let partial = path(dir.path(), "partial.csv");
    let merged = finopt(&["study", "merge", &out, "--out", &partial]);
    assert_eq!(merged.status.code(), Some(4));
    let stderr = String::from_utf8_lossy(&merged.stderr);
    assert!(stderr.starts_with("error: 3 of 5 cells missing: "), "{stderr}");

    let stdout = finopt_ok(&["study", "run", &study, "--out", &out]);
    assert!(stdout.contains("2 already done, ran 3"), "{stdout}");
    let resumed = lines(&file);
    let mut cells: Vec<u64> = resumed
        .iter()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).expect("whole lines")["cell"].as_u64().unwrap())
        .collect();
    cells.sort();
    assert_eq!(cells, [0, 1, 2, 3, 4], "no cell lost or twice");
    let again = path(dir.path(), "again.csv");
    finopt_ok(&["study", "merge", &out, "--out", &again]);
    assert_eq!(std::fs::read(&again).unwrap(), std::fs::read(&full).unwrap());
    let stdout = finopt_ok(&["study", "run", &study, "--out", &out]);
    assert!(stdout.contains("5 already done, ran 0"), "{stdout}");

    // A changed study is refused rather than mixed into the old results.
    let changed = write_study(dir.path(), 2);
    let err = finopt_err(&["study", "run", &changed, "--out", &out]);
    // The first line the file holds is refused (cells finish, and are written, in any order).
    assert!(err.contains("shard-0.jsonl: cell ") && err.contains(" was run in another version of the study"), "{err}");
}

#[test]
fn shards_come_from_slurm_and_missing_cells_are_listed() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 1);
    let out = path(dir.path(), "out");
    let slurm = [("SLURM_ARRAY_TASK_ID", "2"), ("SLURM_ARRAY_TASK_MIN", "1"), ("SLURM_ARRAY_TASK_COUNT", "2")];
    let stdout = assert_ok(&finopt_env(&["study", "run", &study, "--out", &out], 1, &slurm));
    assert!(stdout.contains("shard 1/2 holds 2 of 5 cells"), "{stdout}");
    let table = path(dir.path(), "t.csv");
    let merged = finopt(&["study", "merge", &out, "--out", &table]);
    assert_eq!(merged.status.code(), Some(4));
    assert_eq!(String::from_utf8_lossy(&merged.stderr), "error: 3 of 5 cells missing: 0, 2, 4\n");
    assert_eq!(std::fs::read_to_string(&table).unwrap().lines().count(), 3, "the header and the cells present");
    let k8s = [("JOB_COMPLETION_INDEX", "0")];
    let out_k8s = finopt_env(&["study", "run", &study, "--out", &out], 1, &k8s);
    assert_eq!(out_k8s.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out_k8s.stderr).contains("JOB_COMPLETION_INDEX: set, but the shard count"));
}

#[test]
fn bad_studies_fail_with_one_line_naming_the_cell_and_axis() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "out");
    let study = |body: &str| study_on_main_job(dir.path(), body);
    let err = finopt_err(&[
        "study",
        "run",
        &study("[axes]\n\"limits.torque_nm\" = [0.5]\n\"fin.ray_count\" = [2, 1]\n"),
        "--out",
        &out,
    ]);
    assert!(err.contains(": cell 1 (fin.ray_count = 1): "), "{err}");
    assert!(err.contains("fin.ray_count: a fin needs at least 2 rays (got 1)") && err.lines().count() == 1, "{err}");
    assert!(!Path::new(&out).exists(), "nothing runs before every cell is valid");
    let err = finopt_err(&["study", "run", &study("[axes]\n\"limits.torque_nm\" = [0.5, -1.0]\n"), "--out", &out]);
    assert!(err.contains("cell 1 (limits.torque_nm = -1.0): ") && err.contains("limits.torque_nm"), "{err}");
    let err = finopt_err(&["study", "run", &study("[axes]\n\"membrane.spacing\" = [0.5]\n"), "--out", &out]);
    assert!(err.contains("cell 0 (membrane.spacing = 0.5)") && err.contains("spacing"), "{err}");
    let err = finopt_err(&["study", "run", &study("[axes]\n\"fin.ray_count\" = 2\n"), "--out", &out]);
    assert!(err.contains("axes.\"fin.ray_count\": must be a list of values"), "{err}");
    let err = finopt_err(&["study", "run", &study("[run]\nstarts = 0\n"), "--out", &out]);
    assert!(err.contains("run.starts"), "{err}");
    let err = finopt_err(&[
        "study",
        "run",
        &study("[axes]\n\"fin.ray_count\" = [2]\n[run]\nsolver = \"magic\"\n"),
        "--out",
        &out,
    ]);
    assert!(err.contains("run.solver: unknown solver \"magic\""), "{err}");
    let good = study("[axes]\n\"fin.ray_count\" = [2]\n");
    let err = finopt_err(&["study", "run", &good, "--out", &out, "--shard", "3/3"]);
    assert_eq!(err, "error: --shard: shard 3 of 3: the index must be < 3\n");
    let err = finopt_err(&["study", "merge", &path(dir.path(), "nowhere"), "--out", &path(dir.path(), "t.csv")]);
    assert!(err.contains("nowhere"), "{err}");
}

/// Journals must be regular files the tool may append to: a FIFO (which would hang), a symlink
/// (appended through) and a read-only file are refused by run and merge; a corrupted
/// `cell_count` is refused by its memory estimate instead of aborting.
#[test]
fn a_study_directory_under_a_file_is_refused_before_the_cells_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let file = path(dir.path(), "a_file");
    std::fs::write(&file, "x").unwrap();
    // An invalid cell too: the directory is refused first (before seconds of cell checks).
    let study = study_on_main_job(dir.path(), "[axes]\n\"fin.ray_count\" = [2, 1]\n");
    let before = listing(dir.path());
    for out in [format!("{file}/study"), file.clone()] {
        let err = finopt_err(&["study", "run", &study, "--out", &out]);
        let one_line = err.lines().count() == 1;
        assert!(
            err.starts_with("error: --out: ") && err.to_lowercase().contains("not a directory") && one_line,
            "{err}"
        );
    }
    assert_untouched(dir.path(), &before);
}

#[test]
fn journals_that_are_not_plain_writable_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 1);
    let out = path(dir.path(), "out");
    std::fs::create_dir(&out).unwrap();
    let journal = path(dir.path(), "out/shard-0.jsonl");
    assert!(Command::new("mkfifo").arg(&journal).status().unwrap().success());
    let err = finopt_err(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    assert!(err.contains("shard-0.jsonl") && err.contains("not a regular file"), "{err}");
    let err = finopt_err(&["study", "merge", &out, "--out", &path(dir.path(), "t.csv")]);
    assert!(err.contains("not a regular file"), "{err}");
    std::fs::remove_file(&journal).unwrap();

    let elsewhere = path(dir.path(), "elsewhere.jsonl");
    std::fs::write(&elsewhere, "").unwrap();
    std::os::unix::fs::symlink(&elsewhere, &journal).unwrap();
    let err = finopt_err(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read(&elsewhere).unwrap(), b"", "nothing written through the link");
    std::fs::remove_file(&journal).unwrap();

    finopt_ok(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    let text = std::fs::read_to_string(&journal).unwrap();
    let mut permissions = std::fs::metadata(&journal).unwrap().permissions();
    permissions.set_readonly(true);
    std::fs::set_permissions(&journal, permissions.clone()).unwrap();
    let err = finopt_err(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    assert!(err.contains("read-only"), "{err}");
    #[allow(clippy::permissions_set_readonly_false)]
    permissions.set_readonly(false);
    std::fs::set_permissions(&journal, permissions).unwrap();

    let corrupted = text.replace("\"cell_count\":5", "\"cell_count\":1000000000000000000");
    assert_ne!(corrupted, text);
    std::fs::write(&journal, corrupted).unwrap();
    let err = finopt_err(&["study", "merge", &out, "--out", &path(dir.path(), "t.csv")]);
    assert!(err.contains("cell_count 1e18") && err.contains("memory"), "{err}");
    assert!(!Path::new(&path(dir.path(), "t.csv")).exists());
}

/// Overrides that set the same value twice are refused, naming both keys: the table would show
/// one value while the cell ran with the other.
#[test]
fn colliding_overrides_are_refused_naming_both_keys() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "out");
    let study = |body: &str| study_on_main_job(dir.path(), body);
    // An axis value's `with` sets another axis's key.
    let two_axes = "[axes]\n\"limits.torque_nm\" = [0.3, 0.5]\n\"membrane.spacing_m\" = [{ value = 0.06, with = { \"limits.torque_nm\" = 0.9 } }]\n";
    let err = finopt_err(&["study", "run", &study(two_axes), "--out", &out]);
    assert!(err.contains("`limits.torque_nm`") && err.contains("set the same value"), "{err}");
    // Its own key.
    let own = "[axes]\n\"limits.torque_nm\" = [{ value = 0.3, with = { \"limits.torque_nm\" = 0.9 } }]\n";
    let err = finopt_err(&["study", "run", &study(own), "--out", &out]);
    assert!(err.contains("axes.\"limits.torque_nm\"") && err.contains("set the same value"), "{err}");
    // A parent table replacing the axis's key.
    let parent = "[axes]\n\"limits.torque_nm\" = [0.3]\n\"fin.ray_count\" = [{ value = 2, with = { \"limits\" = { speed_rad_s = 50.0 } } }]\n";
    let err = finopt_err(&["study", "run", &study(parent), "--out", &out]);
    assert!(err.contains("`limits.torque_nm`") && err.contains("`limits`"), "{err}");
    // In a [[cells]] row.
    let cell = "[[cells]]\n\"limits\" = { torque_nm = 0.9 }\n\"limits.torque_nm\" = 0.3\n";
    let err = finopt_err(&["study", "run", &study(cell), "--out", &out]);
    assert!(err.contains("cells[0]") && err.contains("set the same value"), "{err}");
    // A grid too large to hold is refused by its memory estimate before it is built.
    let values: Vec<String> = (0..1000).map(|k| format!("{}", 0.1 + k as f64 * 1e-4)).collect();
    let list = values.join(", ");
    let huge = format!(
        "[axes]\n\"limits.torque_nm\" = [{list}]\n\"membrane.spacing_m\" = [{list}]\n\"ray.mass_kg\" = [{list}]\n"
    );
    let err = finopt_err(&["study", "run", &study(&huge), "--out", &out]);
    assert!(err.contains("a study of 1000000000 cells") && err.contains("at most 100000"), "{err}");
    assert!(!Path::new(&out).exists());
}

#[test]
fn merge_refuses_to_write_over_a_journal() {
    let dir = tempfile::tempdir().unwrap();
    let study = write_study(dir.path(), 1);
    let out = path(dir.path(), "out");
    finopt_ok(&["study", "run", &study, "--out", &out, "--shard", "0/4"]);
    let journal = path(dir.path(), "out/shard-0.jsonl");
    let before = std::fs::read(&journal).unwrap();
    let err = finopt_err(&["study", "merge", &out, "--out", &journal]);
    assert!(err.contains("--out") && err.contains("named like a shard journal"), "{err}");
    assert_eq!(std::fs::read(&journal).unwrap(), before, "the journal is untouched");
}

/// Shards run from different versions of the study (here `run.starts` changed) are refused by
/// merge, saying what changed; a solver that cannot take a cell is refused before the first cell.
#[test]
fn versions_are_not_mixed_and_solvers_are_checked_first() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "out");
    let one = write_study(dir.path(), 1);
    finopt_ok(&["study", "run", &one, "--out", &out, "--shard", "0/2"]);
    let two = write_study(dir.path(), 2);
    finopt_ok(&["study", "run", &two, "--out", &out, "--shard", "1/2"]);
    let err = finopt_err(&["study", "merge", &out, "--out", &path(dir.path(), "t.csv")]);
    assert!(err.contains("another version of the study") && err.contains("run settings differ"), "{err}");
    assert!(err.contains("Some(1)") && err.contains("Some(2)"), "{err}");
    // Resuming shard 0 with the edited study is refused, saying what changed.
    let err = finopt_err(&["study", "run", &two, "--out", &out, "--shard", "0/2"]);
    assert!(err.contains("the run settings changed"), "{err}");

    let text = std::fs::read_to_string(&two).unwrap().replace("solver = \"sqp\"", "solver = \"grid\"");
    std::fs::write(&two, text).unwrap();
    let fresh = path(dir.path(), "fresh");
    let err = finopt_err(&["study", "run", &two, "--out", &fresh]);
    assert!(err.contains("cell 4") && err.contains("run.solver grid: grid search needs"), "{err}");
    assert!(!Path::new(&fresh).exists(), "nothing ran");
}
