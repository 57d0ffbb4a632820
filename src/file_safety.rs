//! File safety of the outputs ([`crate::output`] stages and commits them):
//! - SIGINT and SIGTERM remove every temporary of the run and exit 130 / 143
//!   ([`remove_temporaries_on_signals`]);
//! - a temporary is named `.NAME.finopt-PID.XXXXXX.tmp`; one left by a run that was killed
//!   outright (SIGKILL, power loss) is removed by the next run that writes into that directory,
//!   once no process of that PID is alive ([`remove_stale_temporaries`]);
//! - only a regular file is replaced: a symbolic link, FIFO, device or socket is refused, and so
//!   is a read-only file (its mode says "keep"); a replaced file keeps its mode
//!   ([`check_target`]);
//! - an output that is one of the command's inputs ([`note_inputs`]) is refused.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Temporaries of this run not yet renamed onto their targets (removed on SIGINT / SIGTERM).
pub(crate) static STAGED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The command's input files, which no output may replace.
static INPUTS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Locks `mutex`, even one poisoned by a panicking thread (the lists stay usable).
pub(crate) fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Installs the SIGINT / SIGTERM handler: it removes this run's temporaries and exits with
/// 128 + the signal number (130, 143), the shell's convention.
pub fn remove_temporaries_on_signals() -> Result<()> {
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
            .context("cannot install the SIGINT/SIGTERM handler")?;
        std::thread::spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until exit: no temporary is renamed or created after this point.
                let staged = lock(&STAGED);
                for temp in staged.iter() {
                    let _ = std::fs::remove_file(temp);
                }
                std::process::exit(128 + signal);
            }
        });
    }
    Ok(())
}

/// Records the command's input files: an output naming one of them is refused.
pub fn note_inputs<'a>(paths: impl IntoIterator<Item = &'a Path>) {
    lock(&INPUTS).extend(paths.into_iter().map(Path::to_path_buf));
}

/// Whether `a` and `b` are the same existing file (same device and inode on Unix).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(a), Ok(b)) => {
            use std::os::unix::fs::MetadataExt;
            (a.dev(), a.ino()) == (b.dev(), b.ino())
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => a.canonicalize().ok() == b.canonicalize().ok(),
        _ => false,
    }
}

/// What kind of non-regular file `meta` is, for a message.
fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let kind = meta.file_type();
    if kind.is_symlink() {
        return "a symbolic link";
    }
    if kind.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_char_device() || kind.is_block_device() {
            return "a device";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

/// Checks that `path` may be replaced: absent, or a writable regular file that is not an input;
/// returns the permissions of an existing file (kept by the replacement).
pub(crate) fn check_target(flag: &str, path: &Path) -> Result<Option<std::fs::Permissions>> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => bail!("{flag}: cannot inspect {}: {e}", path.display()),
    };
    if !meta.is_file() {
        bail!("{flag}: {} is {}; finopt replaces only regular files", path.display(), file_kind(&meta));
    }
    if meta.permissions().readonly() {
        bail!("{flag}: {} is read-only; finopt does not replace a read-only file", path.display());
    }
    if let Some(input) = lock(&INPUTS).iter().find(|input| same_file(input, path)) {
        bail!("{flag}: {} is one of the command's inputs ({}); choose another output", path.display(), input.display());
    }
    Ok(Some(meta.permissions()))
}

/// The marker in our temporaries' names: `.NAME.finopt-PID.XXXXXX.tmp`.
pub(crate) const TEMP_MARK: &str = ".finopt-";

/// The PID in one of our temporaries' names, if `name` is one.
fn temp_owner(name: &str) -> Option<u32> {
    let head = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (head, _random) = head.rsplit_once('.')?;
    let (_stem, pid) = head.rsplit_once(TEMP_MARK)?;
    pid.parse().ok()
}

/// Removes temporaries of our naming in `dir` whose process is gone (left by a killed run).
/// Only where `/proc` tells which processes are alive; errors are ignored (best effort).
pub(crate) fn remove_stale_temporaries(dir: &Path) {
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_owner) else { continue };
        let alive = pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists();
        let regular = entry.file_type().is_ok_and(|t| t.is_file());
        if !alive && regular {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn our_temporaries_are_recognized_by_name_and_stale_ones_removed() {
        assert_eq!(temp_owner(".a.csv.finopt-123.AbC9xz.tmp"), Some(123));
        assert_eq!(temp_owner(".a.finopt-.csv.finopt-7.x.tmp"), Some(7));
        assert_eq!(temp_owner(".a.csv.AbC9xz.tmp"), None);
        assert_eq!(temp_owner("a.csv.finopt-123.x.tmp"), None);
        assert_eq!(temp_owner(".a.csv.finopt-123.x.txt"), None);
        let dir = tempfile::tempdir().unwrap();
        // PID 0 is never a process of ours (the kernel's scheduler has no /proc entry).
        let stale = dir.path().join(".a.csv.finopt-0.XYZabc.tmp");
        let live = dir.path().join(format!(".a.csv.finopt-{}.XYZabc.tmp", std::process::id()));
        let other = dir.path().join(".a.csv.XYZabc.tmp");
        for file in [&stale, &live, &other] {
            std::fs::write(file, "x").unwrap();
        }
        remove_stale_temporaries(dir.path());
        assert!(!stale.exists() && live.exists() && other.exists());
    }
}
