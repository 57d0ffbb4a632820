//! finopt-study: design studies, one optimization per cell of a cross product of problem-file overrides,
//! sharded over processes (a Slurm job array, a Kubernetes indexed job, or `--shard I/N`),
//! resumable, and merged into one table in cell order.
//!
//! - [`spec`]: the study file (`STUDY.toml`: a base problem, `[axes]`, `[[cells]]`, `[run]`),
//!   its cells, each validated through the normal problem loader before any work starts, each
//!   with a seed derived from the study seed and its index only, and a hash of its problem.
//! - [`shard`]: which cells a process runs (cell k belongs to shard k mod N), from the command
//!   line or the environment (`SLURM_ARRAY_TASK_ID`, `JOB_COMPLETION_INDEX`).
//! - [`journal`]: the shard's JSONL file, one whole line per finished cell (a single `write_all`
//!   with `O_APPEND`, then fsync); on resume a trailing partial line is truncated away and the
//!   cells already present are skipped.
//! - [`run`]: runs a shard's remaining cells in parallel and appends each as it finishes.
//! - [`merge`]: reads every shard's file and builds the table (no timings, so it is the same
//!   bytes whatever the shard and thread counts), the list of missing cells and the best gaits.

pub mod journal;
pub mod merge;
pub mod run;
pub mod shard;
pub mod spec;

pub use journal::is_journal_name;
pub use merge::{StudyQuantity, StudyTable, merge_dir};
pub use run::{CellDone, ShardSummary, check_study_dir, run_shard};
pub use shard::{Shard, ShardSource};
pub use spec::{AxisValue, Cell, Study};

use std::path::PathBuf;

/// Why a study could not be loaded, run or merged.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A file or directory could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's reason.
        reason: std::io::Error,
    },
    /// The study file is not valid (syntax, schema, or a value out of range); names the key.
    #[error("{origin}: {key}: {reason}")]
    Invalid {
        /// The study file.
        origin: String,
        /// The key, e.g. `axes."fin.ray_count"` or `run.starts`.
        key: String,
        /// Why.
        reason: String,
    },
    /// A cell's problem is not valid: names the cell, its axis values and the problem key.
    #[error("{origin}: cell {cell} ({values}): {reason}")]
    Cell {
        /// The study file.
        origin: String,
        /// The cell index.
        cell: usize,
        /// The axis (or axes) behind the error, `key = value`.
        values: String,
        /// The problem loader's error (it names the key).
        reason: String,
    },
    /// The shard is not valid (`--shard`, or the environment).
    #[error("{source_name}: {reason}")]
    Shard {
        /// Where the shard came from (`--shard`, `SLURM_ARRAY_TASK_ID`, ...).
        source_name: String,
        /// Why.
        reason: String,
    },
    /// A shard file does not belong to this study, or is damaged.
    #[error("{path}: {reason}")]
    Journal {
        /// The shard file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The optimization of a cell could not run.
    #[error("cell {cell}: {source}")]
    Solver {
        /// The cell index.
        cell: usize,
        /// The solver's error.
        source: finopt_solvers::SolverError,
    },
}

/// An [`StudyError::Io`] for `path`.
pub(crate) fn io_error(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |reason| StudyError::Io { path: path.to_path_buf(), reason }
}
