//! Helpers shared by the end-to-end CLI tests: run the real binary, find shipped problems.

#![allow(dead_code)] // each test file uses a different subset

use std::path::Path;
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

/// `dir/name` as a string.
pub fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}
