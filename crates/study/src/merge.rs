//! Merges the shard files of a study directory into one table in cell order.
//!
//! The table holds no timings, hosts or shard numbers, and every number is printed in its
//! shortest exact form, so it is the same bytes whatever the shard and thread counts.

use crate::journal::{RecordView, complete_lines, parse_record};
use crate::{StudyError, io_error};
use finopt_problems::gait::GaitDocument;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One finished cell of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRow {
    /// The cell index.
    pub cell: usize,
    /// The value of every axis column (null: the base problem's).
    pub axes: Vec<serde_json::Value>,
    /// The optimum's objective (None: not a number).
    pub objective: Option<f64>,
    /// Its mean thrust, N.
    pub mean_thrust_n: Option<f64>,
    /// Its mean mechanical power, W.
    pub mean_power_w: Option<f64>,
    /// Whether it is verified feasible at every instant.
    pub feasible: bool,
    /// The worst scaled margin of each kind of [`StudyTable::margin_kinds`] (≤ 0 holds).
    pub margins: Vec<Option<f64>>,
    /// The certificate's gap: how much more the sampled relaxation reaches from the optimum,
    /// relative (None: no certificate, e.g. limits at the samples).
    pub gap_relative: Option<f64>,
    /// How the best solve ended (`converged`, ...).
    pub status: String,
    /// Starts run.
    pub starts: usize,
    /// Starts that reached the best (feasible, within the success tolerance).
    pub starts_at_best: usize,
    /// The best gait.
    pub gait: GaitDocument,
}

/// The merged study: rows in cell order and the cells missing.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyTable {
    /// The study's name.
    pub study: String,
    /// Cells in the study.
    pub cell_count: usize,
    /// The axis columns, named by their problem keys.
    pub columns: Vec<String>,
    /// The constraint kinds with a margin column, in order of first appearance.
    pub margin_kinds: Vec<String>,
    /// The finished cells, in cell order.
    pub rows: Vec<StudyRow>,
    /// The cells no shard file holds.
    pub missing: Vec<usize>,
}

/// What a study's plot shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum StudyQuantity {
    /// The objective.
    #[default]
    Objective,
    /// The objective per ray (per servo): which fin makes the most of each actuator.
    ObjectivePerRay,
}

impl StudyQuantity {
    /// The quantity of `row` (None: not a number).
    pub fn of(self, row: &StudyRow) -> Option<f64> {
        let objective = row.objective.filter(|v| v.is_finite());
        match self {
            Self::Objective => objective,
            Self::ObjectivePerRay => objective.map(|v| v / row.gait.ray_count as f64),
        }
    }

    /// The quantity as a plot names it.
    pub fn label(self) -> &'static str {
        match self {
            Self::Objective => "objective",
            Self::ObjectivePerRay => "objective per ray",
        }
    }
}

/// A JSON axis value as a table cell: strings bare, numbers in their shortest exact form.
pub fn value_text(value: &serde_json::Value) -> String {
    match value {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => i.to_string(),
            (None, Some(f)) => format!("{f:?}"),
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

/// A number in its shortest exact form (`0.3`, `6.8e-10`); empty for none.
fn number_text(value: Option<f64>) -> String {
    value.map(|v| format!("{v:?}")).unwrap_or_default()
}

impl StudyTable {
    /// The CSV header: the axis keys, then the results.
    pub fn header(&self) -> Vec<String> {
        let results = ["objective", "mean_thrust_N", "mean_power_W", "feasible"].map(String::from);
        let margins = self.margin_kinds.iter().map(|k| format!("worst_{k}_margin"));
        let tail = ["gap_relative", "status", "starts", "starts_at_best"].map(String::from);
        self.columns.iter().cloned().chain(results).chain(margins).chain(tail).collect()
    }

    /// The CSV records, one per row, aligned with [`StudyTable::header`].
    pub fn records(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|row| {
                let axes = row.axes.iter().map(value_text);
                let results = [
                    number_text(row.objective),
                    number_text(row.mean_thrust_n),
                    number_text(row.mean_power_w),
                    row.feasible.to_string(),
                ];
                let margins = row.margins.iter().map(|m| number_text(*m));
                let tail = [
                    number_text(row.gap_relative),
                    row.status.clone(),
                    row.starts.to_string(),
                    row.starts_at_best.to_string(),
                ];
                axes.chain(results).chain(margins).chain(tail).collect()
            })
            .collect()
    }
}

/// The shard files of `dir` (`shard-*.jsonl`), sorted by name.
fn shard_files(dir: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io_error(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(crate::journal::is_journal_name))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(StudyError::Journal { path: dir.to_path_buf(), reason: "holds no shard-*.jsonl files".into() });
    }
    Ok(files)
}

/// Reads every shard file of `dir` into one table in cell order (a trailing partial line, from
/// a shard still running or killed, is ignored).
pub fn merge_dir(dir: &Path) -> Result<StudyTable, StudyError> {
    let mut records: BTreeMap<usize, RecordView> = BTreeMap::new();
    let mut study: Option<(String, usize, Vec<String>)> = None;
    // The first line's study version, with where it was read: every line must share it.
    let mut version: Option<(String, String, String)> = None;
    for path in shard_files(dir)? {
        super::journal::check_regular(&path, false)?;
        let bytes = std::fs::read(&path).map_err(io_error(&path))?;
        let refuse = |reason: String| StudyError::Journal { path: path.clone(), reason };
        for (k, line) in complete_lines(&bytes).0.into_iter().enumerate() {
            let record = parse_record(&path, k + 1, line)?;
            let columns: Vec<String> = record.axes.keys().cloned().collect();
            let this = (record.study.clone(), record.cell_count, columns);
            match &study {
                None => study = Some(this),
                Some(first) if *first != this => {
                    return Err(refuse(format!(
                        "line {}: cell {} is of another study ({} of {} cells, not {} of {})",
                        k + 1,
                        record.cell,
                        this.0,
                        this.1,
                        first.0,
                        first.1
                    )));
                }
                Some(_) => {}
            }
            let here = format!(
                "{} line {}",
                path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                k + 1
            );
            match &version {
                None => version = Some((record.study_fingerprint.clone(), record.run_settings.clone(), here)),
                Some((fingerprint, run_settings, first)) if *fingerprint != record.study_fingerprint => {
                    let what = if *run_settings != record.run_settings {
                        format!(
                            "the run settings differ: `{}` at {first}, `{}` here",
                            run_settings, record.run_settings
                        )
                    } else {
                        format!(
                            "the cells differ from those of {first} (an axis value, a [[cells]] entry or the base problem changed)"
                        )
                    };
                    return Err(refuse(format!(
                        "line {}: cell {} was run in another version of the study than {first} ({what}); merging would \
                         mix them",
                        k + 1,
                        record.cell
                    )));
                }
                Some(_) => {}
            }
            match records.get(&record.cell) {
                Some(held) if held.problem_hash != record.problem_hash => {
                    return Err(refuse(format!(
                        "cell {} is also held with another problem (the study changed between runs)",
                        record.cell
                    )));
                }
                Some(_) => {}
                None => {
                    records.insert(record.cell, record);
                }
            }
        }
    }
    let Some((name, cell_count, columns)) = study else {
        return Err(StudyError::Journal { path: dir.to_path_buf(), reason: "the shard files hold no records".into() });
    };
    let mut margin_kinds: Vec<String> = Vec::new();
    for record in records.values() {
        for margin in &record.result.constraint_margins {
            if !margin_kinds.contains(&margin.kind) {
                margin_kinds.push(margin.kind.clone());
            }
        }
    }
    let rows = records
        .into_values()
        .map(|record| {
            let r = record.result;
            let margins = margin_kinds
                .iter()
                .map(|kind| r.constraint_margins.iter().find(|m| &m.kind == kind).and_then(|m| m.worst_margin))
                .collect();
            let feasible = r.verification.as_ref().is_some_and(|v| v.feasible);
            let (starts, starts_at_best) = r.multistart.map_or((1, 1), |m| (m.starts, m.success_count));
            StudyRow {
                cell: record.cell,
                axes: record.axes.into_iter().map(|(_, v)| v).collect(),
                objective: r.objective,
                mean_thrust_n: r.mean_thrust_n,
                mean_power_w: r.mean_power_w,
                feasible,
                margins,
                gap_relative: r.certificate.and_then(|c| c.gap_relative),
                status: r.status,
                starts,
                starts_at_best,
                gait: r.gait,
            }
        })
        .collect::<Vec<_>>();
    let held: std::collections::HashSet<usize> = rows.iter().map(|r| r.cell).collect();
    // A corrupted cell_count (1e18) must not become a list of 1e18 cells: estimate it first.
    let missing_count = cell_count.saturating_sub(held.len());
    finopt_problems::memory::check_fits(
        8.0 * missing_count as f64,
        &format!("the list of {missing_count} missing cells"),
    )
    .map_err(|reason| StudyError::Journal {
        path: dir.to_path_buf(),
        reason: format!("cell_count {cell_count} of the records: {reason}"),
    })?;
    let missing = (0..cell_count).filter(|k| !held.contains(k)).collect();
    Ok(StudyTable { study: name, cell_count, columns, margin_kinds, rows, missing })
}
