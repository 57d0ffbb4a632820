//! File safety under faults: signals remove our temporaries, a killed run's temporary is removed
//! by the next run, only writable regular files are replaced (keeping their mode), and no
//! output may replace an input.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

mod common;
use common::{finopt_err, finopt_ok, listing, path, problem};

/// Our temporaries in `dir` (hidden `.NAME.finopt-PID.XXXXXX.tmp` files).
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    listing(dir).into_iter().filter(|p| p.to_string_lossy().ends_with(".tmp")).collect()
}

/// Starts a sweep that runs for minutes, writing `dir/sweep.csv`.
fn long_sweep(dir: &Path) -> Child {
    let out = path(dir, "sweep.csv");
    Command::new(env!("CARGO_BIN_EXE_finopt"))
        .args(["sweep", &problem("two_ray_paper"), "--phase-deg", "0:180:0.02", "--amplitude-deg", "1:60:1"])
        .args(["--samples-per-period", "4000", "--out", &out])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start finopt")
}

/// Waits until the child has staged its output, then sends `signal` (a `kill` name).
fn signal_when_staged(child: &mut Child, dir: &Path, signal: &str) {
    while temporaries(dir).is_empty() {
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before it was signalled");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let status = Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
}

#[test]
fn sigint_and_sigterm_remove_the_temporary_and_exit_130_and_143() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let mut child = long_sweep(dir.path());
        signal_when_staged(&mut child, dir.path(), signal);
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}");
        assert!(listing(dir.path()).is_empty(), "SIG{signal} left {:?}", listing(dir.path()));
    }
}

#[test]
fn a_killed_runs_temporary_is_removed_by_the_next_run() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = long_sweep(dir.path());
    signal_when_staged(&mut child, dir.path(), "KILL");
    child.wait().unwrap();
    let left = temporaries(dir.path());
    assert_eq!(left.len(), 1, "SIGKILL cannot be handled: its temporary stays until the next run");
    // A temporary of a live process of another name is not ours to remove.
    let foreign = path(dir.path(), ".notes.txt.tmp");
    std::fs::write(&foreign, "keep").unwrap();
    finopt_ok(&["simulate", &problem("two_ray_paper"), "--out", &path(dir.path(), "sim.csv")]);
    let names: Vec<String> =
        listing(dir.path()).iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, [".notes.txt.tmp", "sim.csv"]);
}

#[test]
fn only_writable_regular_files_are_replaced_and_they_keep_their_mode() {
    use std::os::unix::fs::{FileTypeExt, PermissionsExt};
    let dir = tempfile::tempdir().unwrap();
    let p = problem("two_ray_paper");
    let simulate = |out: &str| finopt_err(&["simulate", &p, "--out", out]);

    // /dev/null stays a device (as root a rename would have replaced it with a file).
    let stderr = simulate("/dev/null");
    assert!(stderr.contains("--out: /dev/null is a device; finopt replaces only regular files"), "{stderr}");
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());

    let fifo = path(dir.path(), "fifo.csv");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    assert!(simulate(&fifo).contains("is a FIFO"));
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());

    let target = path(dir.path(), "target.csv");
    std::fs::write(&target, "mine").unwrap();
    let link = path(dir.path(), "link.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    assert!(simulate(&link).contains("is a symbolic link"));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "mine");

    let read_only = path(dir.path(), "read_only.csv");
    std::fs::write(&read_only, "keep").unwrap();
    std::fs::set_permissions(&read_only, std::fs::Permissions::from_mode(0o444)).unwrap();
    assert!(simulate(&read_only).contains("is read-only"));
    assert_eq!(std::fs::read_to_string(&read_only).unwrap(), "keep");
    assert_eq!(std::fs::metadata(&read_only).unwrap().permissions().mode() & 0o777, 0o444);

    let private = path(dir.path(), "private.csv");
    std::fs::write(&private, "old").unwrap();
    std::fs::set_permissions(&private, std::fs::Permissions::from_mode(0o600)).unwrap();
    finopt_ok(&["simulate", &p, "--out", &private]);
    assert!(std::fs::read_to_string(&private).unwrap().starts_with("t_s,"));
    assert_eq!(std::fs::metadata(&private).unwrap().permissions().mode() & 0o777, 0o600);
    assert!(temporaries(dir.path()).is_empty());
}

#[test]
fn an_output_that_is_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = path(dir.path(), "p.toml");
    std::fs::copy(problem("two_ray_paper"), &p).unwrap();
    let before = std::fs::read(&p).unwrap();
    let stderr = finopt_err(&["simulate", &p, "--out", &p]);
    assert!(stderr.contains("--out:") && stderr.contains("is one of the command's inputs"), "{stderr}");
    // Another spelling of the same file, and a hard link to it.
    let spelled = format!("{}/./p.toml", dir.path().display());
    assert!(finopt_err(&["simulate", &p, "--plot", &spelled, "--out", &path(dir.path(), "a.csv")]).contains("--plot:"));
    let hard = path(dir.path(), "hard.toml");
    std::fs::hard_link(&p, &hard).unwrap();
    let stderr = finopt_err(&["simulate", &p, "--summary", &hard, "--out", &path(dir.path(), "a.csv")]);
    assert!(stderr.contains("--summary:") && stderr.contains("inputs"), "{stderr}");
    assert_eq!(std::fs::read(&p).unwrap(), before, "the problem file is untouched");
    assert_eq!(listing(dir.path()).len(), 2, "no output, no temporary");
    assert_eq!(std::fs::read(&hard).unwrap(), before);
}
