//! A shard's JSONL file: one complete line per finished cell.
//!
//! Each record is serialized to one string ending in `\n` and written with a single
//! `write_all` on a file opened with `O_APPEND`, then fsync'd, so a line is in the file whole or
//! not at all (a process killed mid-write leaves at most a trailing partial line). On open, a
//! trailing partial line is truncated away and the cells already present are read back.

use crate::StudyError;
use crate::shard::Shard;
use finopt_problems::gait::GaitDocument;
use serde::Deserialize;
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The parts of a record the table needs.
#[derive(Clone, Debug, Deserialize)]
pub(crate) struct RecordView {
    pub(crate) cell: usize,
    pub(crate) problem_hash: String,
    #[serde(default)]
    pub(crate) study_fingerprint: String,
    #[serde(default)]
    pub(crate) run_settings: String,
    pub(crate) cell_count: usize,
    pub(crate) study: String,
    pub(crate) axes: serde_json::Map<String, serde_json::Value>,
    pub(crate) result: ResultView,
}

#[derive(Clone, Debug, Deserialize)]
pub(crate) struct ResultView {
    pub(crate) gait: GaitDocument,
    pub(crate) status: String,
    pub(crate) objective: Option<f64>,
    #[serde(rename = "mean_thrust_N")]
    pub(crate) mean_thrust_n: Option<f64>,
    #[serde(rename = "mean_power_W")]
    pub(crate) mean_power_w: Option<f64>,
    pub(crate) constraint_margins: Vec<MarginView>,
    pub(crate) verification: Option<FeasibleView>,
    pub(crate) multistart: Option<MultiStartView>,
    #[serde(default)]
    pub(crate) certificate: Option<CertificateView>,
}

#[derive(Clone, Debug, Deserialize)]
pub(crate) struct CertificateView {
    pub(crate) gap_relative: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
pub(crate) struct MarginView {
    pub(crate) kind: String,
    pub(crate) worst_margin: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
pub(crate) struct FeasibleView {
    pub(crate) feasible: bool,
}

#[derive(Clone, Debug, Deserialize)]
pub(crate) struct MultiStartView {
    pub(crate) starts: usize,
    pub(crate) success_count: usize,
}

/// Parses line `number` of `path` as a whole study record (the one reading `study run` and
/// `study merge` share: a line one accepts, the other does), its cell within its cell count.
pub(crate) fn parse_record(path: &Path, number: usize, line: &[u8]) -> Result<RecordView, StudyError> {
    let record: RecordView = parse_line(path, number, line)?;
    if record.cell >= record.cell_count {
        return Err(StudyError::Journal {
            path: path.to_path_buf(),
            reason: format!("line {number}: cell {} of {} cells", record.cell, record.cell_count),
        });
    }
    Ok(record)
}

/// What identifies a record: its cell and the hash of the cell's problem.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
pub struct RecordKey {
    /// The cell index.
    pub cell: usize,
    /// [`super::Cell::problem_hash`] of the cell when it ran.
    pub problem_hash: String,
    /// [`super::Study::fingerprint`] of the study it ran in (empty in lines of older versions).
    #[serde(default)]
    pub study_fingerprint: String,
    /// [`super::Study::run_settings`] it ran with (empty in lines of older versions).
    #[serde(default)]
    pub run_settings: String,
}

/// Whether a file name is a shard journal's (`shard-*.jsonl`): the files `study merge` reads.
pub fn is_journal_name(name: &str) -> bool {
    name.starts_with("shard-") && name.ends_with(".jsonl")
}

/// The file of shard `shard` in `dir`: `DIR/shard-I.jsonl`.
pub fn shard_path(dir: &Path, shard: Shard) -> PathBuf {
    dir.join(format!("shard-{}.jsonl", shard.index))
}

/// The complete lines of `bytes` (each without its `\n`), and the length of a trailing partial
/// line (0 when `bytes` ends in `\n`).
pub fn complete_lines(bytes: &[u8]) -> (Vec<&[u8]>, usize) {
    let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |k| k + 1);
    let lines = bytes[..whole].split(|&b| b == b'\n').filter(|l| !l.is_empty()).collect();
    (lines, bytes.len() - whole)
}

/// Parses a complete line of `path` as `T`, or names the line.
pub fn parse_line<'a, T: Deserialize<'a>>(path: &Path, number: usize, line: &'a [u8]) -> Result<T, StudyError> {
    serde_json::from_slice(line).map_err(|e| StudyError::Journal {
        path: path.to_path_buf(),
        reason: format!("line {number} is not a study record: {e}"),
    })
}

/// Refuses a journal path that exists but is not a regular file the tool may append to: a
/// symlink (appending would write through it), a FIFO or device (reading it would block), a
/// directory, or a read-only file (root could write it anyway). The one check every study
/// command makes before it opens a journal.
pub fn check_regular(path: &Path, appending: bool) -> Result<(), StudyError> {
    let refuse = |reason: String| StudyError::Journal { path: path.to_path_buf(), reason };
    let metadata = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(reason) => return Err(StudyError::Io { path: path.to_path_buf(), reason }),
    };
    let kind = metadata.file_type();
    if kind.is_symlink() {
        return Err(refuse("is a symbolic link, not a regular file: refusing to read or append through it".into()));
    }
    if !kind.is_file() {
        let what = if kind.is_dir() { "a directory" } else { "not a regular file (a FIFO, socket or device?)" };
        return Err(refuse(format!("is {what}: a journal must be a regular file")));
    }
    if appending && metadata.permissions().readonly() {
        return Err(refuse("is read-only: refusing to append to it (make it writable or use another --out)".into()));
    }
    Ok(())
}

/// An open shard file, appended to by any thread.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    writing: Mutex<()>,
}

impl Journal {
    /// Opens (creating) the file at `path`, truncates away a trailing partial line and returns
    /// the keys of the records it holds.
    pub fn open(path: &Path) -> Result<(Self, Vec<RecordKey>), StudyError> {
        let io = |reason| StudyError::Io { path: path.to_path_buf(), reason };
        check_regular(path, true)?;
        let mut file = OpenOptions::new().read(true).append(true).create(true).open(path).map_err(io)?;
        // One process per shard file: a second `study run` on the same shard and directory
        // would run every cell again and interleave its lines.
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(StudyError::Journal {
                    path: path.to_path_buf(),
                    reason: "is locked by another process running this shard (wait for it, or use another --out)"
                        .into(),
                });
            }
            Err(std::fs::TryLockError::Error(reason)) => return Err(io(reason)),
        }
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io)?;
        let (lines, partial) = complete_lines(&bytes);
        let keys = lines
            .iter()
            .enumerate()
            .map(|(k, line)| {
                parse_record(path, k + 1, line).map(|r| RecordKey {
                    cell: r.cell,
                    problem_hash: r.problem_hash,
                    study_fingerprint: r.study_fingerprint,
                    run_settings: r.run_settings,
                })
            })
            .collect::<Result<Vec<RecordKey>, _>>()?;
        if partial > 0 {
            file.set_len((bytes.len() - partial) as u64).map_err(io)?;
            file.sync_all().map_err(io)?;
        }
        Ok((Self { path: path.to_path_buf(), file, writing: Mutex::new(()) }, keys))
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record: `line` must end in `\n` and hold no other; one `write_all` under a
    /// lock, so lines never interleave ([`Journal::sync`] makes it durable).
    pub fn append(&self, line: &str) -> Result<(), StudyError> {
        debug_assert!(line.ends_with('\n') && line.matches('\n').count() == 1);
        let _writing = self.writing.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        (&self.file).write_all(line.as_bytes()).map_err(|reason| StudyError::Io { path: self.path.clone(), reason })
    }

    /// Flushes the lines appended so far to the disk (fsync).
    pub fn sync(&self) -> Result<(), StudyError> {
        self.file.sync_data().map_err(|reason| StudyError::Io { path: self.path.clone(), reason })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_lines_are_split_off() {
        assert_eq!(complete_lines(b""), (vec![], 0));
        assert_eq!(complete_lines(b"a\nb\n"), (vec![&b"a"[..], b"b"], 0));
        assert_eq!(complete_lines(b"a\nb\nc"), (vec![&b"a"[..], b"b"], 1));
        assert_eq!(complete_lines(b"abc"), (vec![], 3));
    }

    /// A whole record of cell `cell` with problem hash `hash`, as `study run` writes them.
    fn record(cell: usize, hash: &str, cell_count: i64) -> String {
        let gait = r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 1.0, "parameters": {"amplitude_deg": 30.0, "phase_deg": 30.0}}"#;
        format!(
            "{{\"cell\":{cell},\"problem_hash\":\"{hash}\",\"cell_count\":{cell_count},\"study\":\"s\",\"axes\":{{}},\
             \"result\":{{\"gait\":{gait},\"status\":\"converged\",\"objective\":1.0,\"mean_thrust_N\":1.0,\
             \"mean_power_W\":1.0,\"constraint_margins\":[],\"verification\":null,\"multistart\":null}}}}\n"
        )
    }

    #[test]
    fn a_trailing_partial_line_is_truncated_on_open() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shard-0.jsonl");
        let whole = record(0, "ab", 2);
        std::fs::write(&path, format!("{whole}{{\"cell\":1,\"prob")).unwrap();
        let (journal, keys) = Journal::open(&path).unwrap();
        let key = RecordKey {
            cell: 0,
            problem_hash: "ab".into(),
            study_fingerprint: String::new(),
            run_settings: String::new(),
        };
        assert_eq!(keys, [key]);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), whole);
        journal.append(&record(1, "cd", 2)).unwrap();
        journal.sync().unwrap();
        drop(journal);
        let (_, keys) = Journal::open(&path).unwrap();
        assert_eq!(keys.iter().map(|k| k.cell).collect::<Vec<_>>(), [0, 1]);
        std::fs::write(&path, "not json\n").unwrap();
        let err = Journal::open(&path).unwrap_err().to_string();
        assert!(err.contains("line 1 is not a study record"), "{err}");
    }

    #[test]
    fn a_record_merge_would_refuse_is_refused_on_resume_too() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shard-0.jsonl");
        let broken = [
            record(0, "ab", -1),
            record(3, "ab", 2),
            record(0, "ab", 2).replace("\"objective\":1.0", "\"objective\":\"NaN\""),
            record(0, "ab", 2).replace("\"result\"", "\"outcome\""),
        ];
        for line in broken {
            std::fs::write(&path, &line).unwrap();
            let err = Journal::open(&path).unwrap_err().to_string();
            assert!(err.contains("line 1"), "{line}: {err}");
        }
    }
}
