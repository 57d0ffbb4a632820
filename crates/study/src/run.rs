//! Runs a shard: the cells it holds that its file does not, in parallel, each appended to the
//! file as it finishes. The workers hand each record's line to a writing thread, which appends
//! it (one `write_all`) and fsyncs (once per batch of lines that came while it synced), so the
//! solvers never wait for the disk; the run returns only once every line is written and synced.
//! A process killed loses at most the lines still queued: those cells run again on resume.

use crate::journal::{Journal, shard_path};
use crate::shard::{Shard, ShardSource};
use crate::spec::{Cell, Study};
use crate::{StudyError, io_error};
use finopt_solvers::NoObserver;
use finopt_solvers::optimize::{OptimizeResult, optimize};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// A cell just finished, for a progress display.
#[derive(Clone, Debug, PartialEq)]
pub struct CellDone {
    /// The cell index.
    pub cell: usize,
    /// Cells of the shard done so far (those already in the file included).
    pub done: usize,
    /// Cells in the shard.
    pub total: usize,
}

/// What a shard run did.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardSummary {
    /// The shard.
    pub shard: Shard,
    /// Its file.
    pub path: PathBuf,
    /// Cells the shard holds.
    pub cells: usize,
    /// Cells already in the file (skipped).
    pub skipped: usize,
    /// Cells run now.
    pub ran: usize,
    /// Cells run now whose optimum was not solved and verified feasible.
    pub not_verified: usize,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// Sum over the cells run of the optimize driver's wall time, s.
    pub optimize_time_s: f64,
    /// Sum over the cells run of the time to make and serialize their records, s.
    pub record_time_s: f64,
    /// Sum over the cells run of the time to hand their lines to the writing thread, s.
    pub append_time_s: f64,
}

/// Where and when a record was made (timings and hosts live here only, never in the table).
#[derive(Clone, Debug, Serialize)]
struct Provenance {
    finopt_version: &'static str,
    study_file: String,
    base_file: String,
    shard: String,
    shard_source: &'static str,
    hostname: String,
    slurm_job_id: Option<String>,
    rayon_threads: usize,
    finished_unix_s: f64,
    optimize_wall_time_s: f64,
}

/// One line of a shard file.
#[derive(Serialize)]
struct CellRecord<'a> {
    cell: usize,
    problem_hash: &'a str,
    study_fingerprint: &'a str,
    run_settings: &'a str,
    cell_count: usize,
    study: &'a str,
    axes: serde_json::Map<String, serde_json::Value>,
    seed: u64,
    result: &'a OptimizeResult,
    provenance: Provenance,
}

/// The host's name (the kernel's), or `unknown`.
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The axis values of `cell` by column, as JSON (null: the base problem's).
pub(crate) fn axes_json(study: &Study, cell: &Cell) -> serde_json::Map<String, serde_json::Value> {
    study
        .columns
        .iter()
        .zip(&cell.values)
        .map(|(key, v)| {
            let value = v.as_ref().and_then(|v| serde_json::to_value(&v.label).ok()).unwrap_or_default();
            (key.clone(), value)
        })
        .collect()
}

/// Checks the records already in a shard file against the study: each one of this shard's cells,
/// with the same problem.
fn check_existing(
    study: &Study,
    shard: Shard,
    journal: &Journal,
    keys: &[super::journal::RecordKey],
) -> Result<HashSet<usize>, StudyError> {
    let refuse = |reason: String| StudyError::Journal { path: journal.path().to_path_buf(), reason };
    let mut done = HashSet::new();
    for key in keys {
        if key.study_fingerprint != study.fingerprint {
            let what = if key.run_settings != study.run_settings {
                format!("the run settings changed: `{}` then, `{}` now", key.run_settings, study.run_settings)
            } else {
                "the cells changed (an axis value, a [[cells]] entry or the base problem)".to_string()
            };
            return Err(refuse(format!(
                "cell {} was run in another version of the study ({what}); resuming would mix them: use a new --out \
                 directory",
                key.cell
            )));
        }
        let Some(cell) = study.cells.get(key.cell) else {
            return Err(refuse(format!(
                "holds cell {}, but the study has {} cells (the study changed; use a new --out directory)",
                key.cell,
                study.cells.len()
            )));
        };
        if !shard.holds(key.cell) {
            return Err(refuse(format!(
                "holds cell {}, which is not in shard {shard} (was it run with another shard count? use a new --out directory)",
                key.cell
            )));
        }
        if key.problem_hash != cell.problem_hash {
            return Err(refuse(format!(
                "cell {} was run with another problem or run settings (the study changed; use a new --out directory)",
                key.cell
            )));
        }
        done.insert(key.cell);
    }
    Ok(done)
}

/// Checks, before a study is loaded (which validates every cell, seconds for a large study),
/// that `dir` can be the study directory: it is a directory, or its nearest existing ancestor
/// is one (so [`run_shard`] can create it). Nothing is created.
pub fn check_study_dir(dir: &Path) -> Result<(), StudyError> {
    let not_a_directory = |path: &Path| StudyError::Io {
        path: path.to_path_buf(),
        reason: std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory"),
    };
    let mut at = dir;
    loop {
        match std::fs::metadata(at) {
            Ok(meta) if meta.is_dir() => return Ok(()),
            Ok(_) => return Err(not_a_directory(at)),
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io_error(at)(e)),
            Err(_) => match at.parent() {
                Some(parent) if !parent.as_os_str().is_empty() => at = parent,
                _ => return Ok(()),
            },
        }
    }
}

/// Runs the cells of `shard` not yet in `DIR/shard-I.jsonl` (creating `dir`), in parallel,
/// appending each as it finishes; `on_done` sees every finished cell.
pub fn run_shard(
    study: &Study,
    shard: Shard,
    source: ShardSource,
    dir: &Path,
    on_done: &(dyn Fn(&CellDone) + Sync),
) -> Result<ShardSummary, StudyError> {
    let started = Instant::now();
    std::fs::create_dir_all(dir).map_err(io_error(dir))?;
    let path = shard_path(dir, shard);
    let (journal, keys) = Journal::open(&path)?;
    let done = check_existing(study, shard, &journal, &keys)?;
    let mine: Vec<&Cell> = study.cells.iter().filter(|c| shard.holds(c.index)).collect();
    let pending: Vec<&Cell> = mine.iter().copied().filter(|c| !done.contains(&c.index)).collect();
    let finished = AtomicUsize::new(mine.len() - pending.len());
    let (host, slurm_job_id) = (hostname(), std::env::var("SLURM_JOB_ID").ok());
    let (times, written) = std::thread::scope(|scope| {
        let (to_write, lines) = std::sync::mpsc::channel::<String>();
        let journal = &journal;
        let writer = scope.spawn(move || -> Result<(), StudyError> {
            while let Ok(line) = lines.recv() {
                journal.append(&line)?;
                while let Ok(line) = lines.try_recv() {
                    journal.append(&line)?;
                }
                journal.sync()?;
            }
            Ok(())
        });
        let times = pending
            .par_iter()
            .map(|cell| {
                let cell_started = Instant::now();
                let settings =
                    study.settings_for(cell).map_err(|source| StudyError::Solver { cell: cell.index, source })?;
                let problem = study.problem_of(cell)?;
                let mut result = optimize(&problem, &settings, &mut NoObserver)
                    .map_err(|source| StudyError::Solver { cell: cell.index, source })?;
                let optimize_time_s = cell_started.elapsed().as_secs_f64();
                result.problem_file = study.base_path.display().to_string();
                let record = CellRecord {
                    cell: cell.index,
                    problem_hash: &cell.problem_hash,
                    study_fingerprint: &study.fingerprint,
                    run_settings: &study.run_settings,
                    cell_count: study.cells.len(),
                    study: &study.name,
                    axes: axes_json(study, cell),
                    seed: cell.seed,
                    result: &result,
                    provenance: Provenance {
                        finopt_version: env!("CARGO_PKG_VERSION"),
                        study_file: study.path.display().to_string(),
                        base_file: study.base_path.display().to_string(),
                        shard: shard.to_string(),
                        shard_source: source.name(),
                        hostname: host.clone(),
                        slurm_job_id: slurm_job_id.clone(),
                        rayon_threads: rayon::current_num_threads(),
                        finished_unix_s: SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64()),
                        optimize_wall_time_s: optimize_time_s,
                    },
                };
                let mut line = serde_json::to_string(&record).map_err(|e| StudyError::Journal {
                    path: path.clone(),
                    reason: format!("cell {}: cannot serialize its record: {e}", cell.index),
                })?;
                line.push('\n');
                let record_time_s = cell_started.elapsed().as_secs_f64() - optimize_time_s;
                let append_started = Instant::now();
                to_write.send(line).map_err(|_| StudyError::Journal {
                    path: path.clone(),
                    reason: "the writing thread stopped".into(),
                })?;
                let append_time_s = append_started.elapsed().as_secs_f64();
                let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
                on_done(&CellDone { cell: cell.index, done, total: mine.len() });
                Ok((optimize_time_s, record_time_s, append_time_s, !result.succeeded()))
            })
            .collect::<Result<Vec<_>, StudyError>>();
        drop(to_write);
        let written = writer.join().unwrap_or_else(|_| {
            Err(StudyError::Journal { path: path.clone(), reason: "the writing thread failed".into() })
        });
        (times, written)
    });
    // The writer's error first: a worker only sees that it stopped.
    written?;
    let times = times?;
    Ok(ShardSummary {
        shard,
        path,
        cells: mine.len(),
        skipped: mine.len() - pending.len(),
        ran: pending.len(),
        not_verified: times.iter().filter(|t| t.3).count(),
        wall_time_s: started.elapsed().as_secs_f64(),
        optimize_time_s: times.iter().map(|t| t.0).sum(),
        record_time_s: times.iter().map(|t| t.1).sum(),
        append_time_s: times.iter().map(|t| t.2).sum(),
    })
}
