//! Where the console report goes: standard output; standard error once an output is written to
//! standard output (`--out -`, `--json -`), so the data stays clean; nowhere with `--quiet`.
//! Errors and warnings always go to standard error.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);
static STDOUT_TAKEN: AtomicBool = AtomicBool::new(false);

/// `--quiet`: no report at all.
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// An output goes to standard output: the report moves to standard error.
pub fn take_stdout() {
    STDOUT_TAKEN.store(true, Ordering::Relaxed);
}

/// Writes one report line where the report goes.
pub fn line(text: std::fmt::Arguments<'_>) {
    if QUIET.load(Ordering::Relaxed) {
        return;
    }
    // A closed pipe (`| head`) is not an error of the command.
    let _ = if STDOUT_TAKEN.load(Ordering::Relaxed) {
        writeln!(std::io::stderr().lock(), "{text}")
    } else {
        writeln!(std::io::stdout().lock(), "{text}")
    };
}

/// `report!("…", args)`: one line of the console report ([`line()`]).
#[macro_export]
macro_rules! report {
    ($($arg:tt)*) => {
        $crate::report::line(format_args!($($arg)*))
    };
}
