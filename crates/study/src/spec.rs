//! The study file and its cells.
//!
//! ```toml
//! base = "../two_ray_torque_limited.toml"   # the base problem, relative to the study file
//! [axes]                                    # the cells are the cross product (first axis slowest)
//! "limits.torque_nm" = [0.3, 0.4, 0.5]      # any problem key, as a dotted path
//! "membrane.spacing_m" = [0.06, 0.08]
//! # A value that needs other keys to change with it: `value` goes to the axis key, `with` sets
//! # further keys (each replaced whole).
//! "optimize.family" = ["traveling-sine",
//!     { value = "fourier", with = { "optimize.harmonics" = 2, "optimize.bounds" = { coefficient_deg = [-45.0, 45.0] } } }]
//! [[cells]]                                 # designs off the grid, after the grid's cells
//! "fin.ray_count" = 4
//! [run]
//! solver = "sqp"                            # default sqp
//! starts = 2                                # default: the optimize driver's policy
//! seed = 0                                  # each cell's seed derives from this and its index
//! max_evaluations = 100000                  # per solve
//! limits = "continuous"                     # or "sampled"
//! ```
//!
//! Each cell's overrides are applied to the base problem's TOML document, which then goes
//! through the normal problem loader; [`Study::load`] validates every cell before any work starts
//! and an error names the cell, its axis values and the problem key.

use crate::StudyError;
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_problems::{Problem, ProblemError};
use finopt_solvers::SolverKind;
use finopt_solvers::optimize::OptimizeSettings;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Deserialize;
use std::hash::Hasher;
use std::path::{Path, PathBuf};

/// Where the limits of a study's cells hold, as the study file spells it.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum StudyLimits {
    /// At every instant (the default).
    #[default]
    Continuous,
    /// At the samples only.
    Sampled,
}

impl From<StudyLimits> for LimitMode {
    fn from(limits: StudyLimits) -> Self {
        match limits {
            StudyLimits::Continuous => LimitMode::Continuous,
            StudyLimits::Sampled => LimitMode::Sampled,
        }
    }
}

/// The `[run]` section.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// The solver (default sqp).
    pub solver: Option<String>,
    /// Starts per cell (default: the optimize driver's policy).
    pub starts: Option<usize>,
    /// The study seed (default 0).
    #[serde(default)]
    pub seed: u64,
    /// Evaluation budget per solve.
    pub max_evaluations: Option<usize>,
    /// Where the limits hold (default continuous).
    #[serde(default)]
    pub limits: StudyLimits,
}

/// The study file as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// Name of the study (default: the file stem).
    pub name: Option<String>,
    /// Free text: the design question.
    pub description: Option<String>,
    /// The base problem file, relative to the study file.
    pub base: PathBuf,
    /// Axes: a problem key (dotted path) to its list of values.
    #[serde(default)]
    pub axes: toml::Table,
    /// Cells off the grid: each a table of problem key to value.
    #[serde(default)]
    pub cells: Vec<toml::Table>,
    /// Run settings.
    #[serde(default)]
    pub run: RunSection,
}

/// One value of an axis: the value shown in the table, and the problem keys it sets.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisValue {
    /// The value shown in the table's column (also set at the axis key).
    pub label: toml::Value,
    /// Every (dotted key, value) this value sets: the axis key first, then its `with` keys.
    pub sets: Vec<(String, toml::Value)>,
}

impl AxisValue {
    /// Reads a value of axis `key`: a plain value, or `{ value = …, with = { key = value } }`.
    fn parse(key: &str, value: &toml::Value) -> Result<Self, String> {
        let mut sets = Vec::new();
        let label = match value.as_table() {
            Some(table) if table.contains_key("value") => {
                if let Some(other) = table.keys().find(|k| *k != "value" && *k != "with") {
                    return Err(format!("unknown key {other:?} (expected `value` and `with`)"));
                }
                sets.push((key.to_string(), table["value"].clone()));
                match table.get("with") {
                    None => {}
                    Some(toml::Value::Table(with)) => sets.extend(with.iter().map(|(k, v)| (k.clone(), v.clone()))),
                    Some(_) => return Err("`with` must be a table of problem keys".into()),
                }
                table["value"].clone()
            }
            _ => {
                sets.push((key.to_string(), value.clone()));
                value.clone()
            }
        };
        Ok(Self { label, sets })
    }

    /// `key = value` as the study file spells it.
    fn describe(&self, key: &str) -> String {
        format!("{key} = {}", self.label)
    }
}

/// One cell of a study: its axis values, its seed and its hash (its problem, validated when
/// the study was loaded, is rebuilt when the cell runs: [`Study::problem_of`], so a large study
/// does not hold every cell's problem in memory).
#[derive(Clone, Debug)]
pub struct Cell {
    /// The cell's index, in study order.
    pub index: usize,
    /// The value of every column ([`Study::columns`]); None: the base problem's.
    pub values: Vec<Option<AxisValue>>,
    /// The cell's seed: from the study seed and the index only.
    pub seed: u64,
    /// A hash of the cell's problem document and run settings (16 hex digits).
    pub problem_hash: String,
}

/// A loaded study: every cell validated.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// The study's name.
    pub name: String,
    /// The base problem file.
    pub base_path: PathBuf,
    /// The columns: the axis keys, then the keys of `[[cells]]` not among them.
    pub columns: Vec<String>,
    /// The cells, in order: the grid, then `[[cells]]`.
    pub cells: Vec<Cell>,
    /// The solver.
    pub solver: SolverKind,
    /// Starts per cell.
    pub starts: Option<usize>,
    /// The study seed.
    pub seed: u64,
    /// The evaluation budget per solve.
    pub max_evaluations: Option<usize>,
    /// Where the limits hold.
    pub limit_mode: LimitMode,
    /// The run settings as every journal line records them (solver, starts, budget, limits, seed).
    pub run_settings: String,
    /// A hash of the whole study (every cell's problem and the run settings, 16 hex digits):
    /// every journal line records it, and resume and merge refuse lines of another version.
    pub fingerprint: String,
    /// The base problem's document, that each cell's values are set into.
    base_doc: toml::Table,
}

/// The seed of cell `index` of a study seeded `study_seed`: ChaCha8 stream `index`.
pub fn cell_seed(study_seed: u64, index: usize) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(study_seed);
    rng.set_stream(index as u64);
    rng.next_u64()
}

/// Sets the dotted `key` of `doc` to `value`, creating missing tables.
fn set_key(doc: &mut toml::Table, key: &str, value: toml::Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err("not a dotted key".into());
    }
    let mut table = doc;
    for (depth, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = table.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = entry
            .as_table_mut()
            .ok_or_else(|| format!("{} is not a table in the base problem", parts[..=depth].join(".")))?;
    }
    table.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

/// Whether two dotted keys set the same value: equal, or one a table holding the other
/// (`limits` and `limits.torque_nm`).
fn keys_collide(a: &str, b: &str) -> bool {
    a == b
        || b.strip_prefix(a).is_some_and(|rest| rest.starts_with('.'))
        || a.strip_prefix(b).is_some_and(|rest| rest.starts_with('.'))
}

/// The first pair of colliding keys among `sets` (each tagged with where it comes from), named.
fn collision(sets: &[(&str, String)]) -> Option<String> {
    for (i, (a, from_a)) in sets.iter().enumerate() {
        for (b, from_b) in &sets[i + 1..] {
            if keys_collide(a, b) {
                return Some(format!(
                    "`{a}` ({from_a}) and `{b}` ({from_b}) set the same value: a cell would run with one of them \
                     while the table shows the other; set each key once"
                ));
            }
        }
    }
    None
}

/// Memory a study's cell takes while the study is loaded (its values and hash; its problem is
/// built, validated and dropped, and rebuilt when it runs), bytes, for `columns` columns.
fn cell_bytes(columns: usize) -> f64 {
    512.0 * columns as f64 + 256.0
}

/// The error builder of a study file's key.
type Invalid<'a> = &'a dyn Fn(&str, String) -> StudyError;

/// The axes' columns and values, in file order; a key set by two axes (or by an axis value's
/// `with`, or by a parent table) is refused, since the table would show values not used.
fn axes_of(file_axes: &toml::Table, invalid: Invalid) -> Result<(Vec<String>, Vec<Vec<AxisValue>>), StudyError> {
    let mut columns = Vec::new();
    let mut axes = Vec::new();
    for (key, values) in file_axes {
        let axis_key = format!("axes.\"{key}\"");
        let values = values.as_array().ok_or_else(|| invalid(&axis_key, "must be a list of values".into()))?;
        if values.is_empty() {
            return Err(invalid(&axis_key, "has no values".into()));
        }
        let values = values
            .iter()
            .enumerate()
            .map(|(k, v)| AxisValue::parse(key, v).map_err(|r| invalid(&format!("{axis_key}[{k}]"), r)))
            .collect::<Result<Vec<_>, _>>()?;
        columns.push(key.clone());
        axes.push(values);
    }
    // Keys set by two axes (or an axis value's `with` setting an axis key, or a parent table)
    // would make the table show values that were not used.
    let mut axis_sets: Vec<(&str, String)> = Vec::new();
    for (key, values) in columns.iter().zip(&axes) {
        let mut keys: Vec<&str> = Vec::new();
        for value in values {
            let own: Vec<(&str, String)> =
                value.sets.iter().map(|(k, _)| (k.as_str(), format!("axis \"{key}\" = {}", value.label))).collect();
            if let Some(reason) = collision(&own) {
                return Err(invalid(&format!("axes.\"{key}\""), reason));
            }
            for (k, _) in &value.sets {
                if !keys.contains(&k.as_str()) {
                    keys.push(k);
                }
            }
        }
        axis_sets.extend(keys.into_iter().map(|k| (k, format!("axis \"{key}\""))));
    }
    if let Some(reason) = collision(&axis_sets) {
        return Err(invalid("axes", reason));
    }
    Ok((columns, axes))
}

/// The cells: the grid of the axes (first axis slowest), then the `[[cells]]` (their new keys
/// added to `columns`), within [`MAX_CELLS`] and memory; a `[[cells]]` row setting one value
/// twice is refused.
fn cell_rows(
    axes: &[Vec<AxisValue>],
    file_cells: &[toml::Table],
    columns: &mut Vec<String>,
    invalid: Invalid,
) -> Result<Vec<Vec<Option<AxisValue>>>, StudyError> {
    let grid_cells = axes.iter().fold(1.0_f64, |n, values| n * values.len() as f64) + file_cells.len() as f64;
    if grid_cells > MAX_CELLS as f64 {
        return Err(invalid(
            "axes",
            format!(
                "a study of {} cells; at most {MAX_CELLS} (each cell is a whole optimization: split the study)",
                finopt_problems::error::compact_number(grid_cells)
            ),
        ));
    }
    finopt_problems::memory::check_fits(
        grid_cells * cell_bytes(columns.len() + file_cells.len().min(64)),
        &format!("a study of {} cells", finopt_problems::error::compact_number(grid_cells)),
    )
    .map_err(|reason| invalid("axes", reason))?;
    let mut rows: Vec<Vec<Option<AxisValue>>> = if axes.is_empty() {
        Vec::new()
    } else {
        grid(axes).into_iter().map(|cell| cell.into_iter().map(Some).collect()).collect()
    };
    for (c, table) in file_cells.iter().enumerate() {
        let mut row = vec![None; columns.len()];
        for (key, value) in table {
            let value = AxisValue::parse(key, value).map_err(|r| invalid(&format!("cells[{c}].\"{key}\""), r))?;
            match columns.iter().position(|k| k == key) {
                Some(i) => row[i] = Some(value),
                None => {
                    columns.push(key.clone());
                    rows.iter_mut().for_each(|r| r.push(None));
                    row.push(Some(value));
                }
            }
        }
        let sets: Vec<(&str, String)> = row
            .iter()
            .zip(columns.iter())
            .filter_map(|(v, key)| v.as_ref().map(|v| (v, key)))
            .flat_map(|(v, key)| v.sets.iter().map(move |(k, _)| (k.as_str(), format!("\"{key}\" = {}", v.label))))
            .collect();
        if let Some(reason) = collision(&sets) {
            return Err(invalid(&format!("cells[{c}]"), reason));
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(invalid("axes", "the study has no cells (give [axes] or [[cells]])".into()));
    }

    Ok(rows)
}

/// The most cells one study may have (axes' product plus `[[cells]]`).
pub const MAX_CELLS: usize = 100_000;

/// The cross product of the axes' values, first axis slowest.
fn grid(axes: &[Vec<AxisValue>]) -> Vec<Vec<AxisValue>> {
    axes.iter().fold(vec![Vec::new()], |cells, values| {
        cells.iter().flat_map(|cell| values.iter().map(move |v| [cell.clone(), vec![v.clone()]].concat())).collect()
    })
}

/// What building a cell's problem needs: the study's origin and columns, the base problem.
struct CellContext<'a> {
    origin: &'a str,
    columns: &'a [String],
    base_doc: &'a toml::Table,
    base_path: &'a Path,
}

impl CellContext<'_> {
    /// The error of cell `index`, naming its values (those that set `culprit`, if given).
    fn error(&self, index: usize, values: &[Option<AxisValue>], culprit: Option<&str>, reason: String) -> StudyError {
        let named: Vec<String> = self
            .columns
            .iter()
            .zip(values)
            .filter_map(|(key, v)| v.as_ref().map(|v| (key, v)))
            .filter(|(_, v)| culprit.is_none_or(|c| v.sets.iter().any(|(k, _)| c.starts_with(k.as_str()))))
            .map(|(key, v)| v.describe(key))
            .collect();
        StudyError::Cell { origin: self.origin.to_string(), cell: index, values: named.join(", "), reason }
    }

    /// The validated problem of the cell with `values`, and the problem text it was read from.
    fn build(&self, index: usize, values: &[Option<AxisValue>]) -> Result<(OptimizationProblem, String), StudyError> {
        let mut doc = self.base_doc.clone();
        for (key, value) in values.iter().flatten().flat_map(|v| &v.sets) {
            set_key(&mut doc, key, value.clone())
                .map_err(|r| self.error(index, values, Some(key), format!("{key}: {r}")))?;
        }
        let cell_text = toml::to_string(&doc).map_err(|e| self.error(index, values, None, e.to_string()))?;
        let base_stem = self.base_path.file_stem().and_then(|s| s.to_str()).unwrap_or("problem");
        let problem =
            Problem::from_toml_str(&cell_text, &self.base_path.display().to_string(), base_stem).map_err(|e| {
                let key = match &e {
                    ProblemError::Parse { key, .. } => key.clone(),
                    ProblemError::Invalid { key, .. } => Some(key.clone()),
                    ProblemError::Io { .. } => None,
                };
                let culprit = key
                    .filter(|k| values.iter().flatten().flat_map(|v| &v.sets).any(|(s, _)| k.starts_with(s.as_str())));
                self.error(index, values, culprit.as_deref(), e.to_string())
            })?;
        let problem = problem.optimization.ok_or_else(|| {
            let reason = format!("{}: the problem has no [optimize] section", self.base_path.display());
            self.error(index, values, None, reason)
        })?;
        Ok((problem, cell_text))
    }
}

impl Study {
    /// Reads a study file, builds its cells and validates every cell's problem.
    pub fn load(path: &Path) -> Result<Self, StudyError> {
        let origin = path.display().to_string();
        let text = finopt_problems::error::read_text(path).map_err(|e| match e {
            ProblemError::Io { path, reason } => StudyError::Io { path, reason },
            other => StudyError::Invalid { origin: origin.clone(), key: "file".into(), reason: other.to_string() },
        })?;
        let invalid =
            |key: &str, reason: String| StudyError::Invalid { origin: origin.clone(), key: key.into(), reason };
        let file: StudyFile = finopt_problems::parse_toml(&text, &origin).map_err(|e| match e {
            ProblemError::Parse { key, line, column, reason, .. } => {
                invalid(&key.unwrap_or_else(|| format!("line {line}, column {column}")), reason)
            }
            other => invalid("", other.to_string()),
        })?;
        let base_path = path.parent().unwrap_or(Path::new("")).join(&file.base);
        let base_text = finopt_problems::error::read_text(&base_path).map_err(|e| invalid("base", e.to_string()))?;
        let base_doc: toml::Table = base_text
            .parse()
            .map_err(|e: toml::de::Error| invalid("base", format!("{}: {}", base_path.display(), e.message())))?;

        let solver = match &file.run.solver {
            None => SolverKind::Sqp,
            Some(name) => {
                name.parse().map_err(|e: finopt_solvers::UnknownSolver| invalid("run.solver", e.to_string()))?
            }
        };
        let settings = OptimizeSettings::builder()
            .solver(solver)
            .starts(file.run.starts)
            .max_evaluations(file.run.max_evaluations)
            .build();
        if let Err(finopt_solvers::SolverError::InvalidSetting { setting, reason }) = settings {
            return Err(invalid(&format!("run.{setting}"), reason));
        }

        let (mut columns, axes) = axes_of(&file.axes, &invalid)?;
        let rows = cell_rows(&axes, &file.cells, &mut columns, &invalid)?;

        let limit_mode = LimitMode::from(file.run.limits);
        let run_text = format!("{solver} {:?} {:?} {limit_mode:?}", file.run.starts, file.run.max_evaluations);
        let context = CellContext { origin: &origin, columns: &columns, base_doc: &base_doc, base_path: &base_path };
        // Every cell is built and validated (its solver too) before the first runs, in parallel;
        // only its values, seed and hash are kept.
        let solver_impl = solver.solver();
        let cells = rows
            .into_par_iter()
            .enumerate()
            .map(|(index, values)| {
                let seed = cell_seed(file.run.seed, index);
                let (problem, cell_text) = context.build(index, &values)?;
                if let Err(reason) = solver_impl.supports(&problem) {
                    return Err(context.error(index, &values, None, format!("run.solver {solver}: {reason}")));
                }
                let mut hasher = fnv::FnvHasher::default();
                hasher.write(cell_text.as_bytes());
                hasher.write(run_text.as_bytes());
                hasher.write_u64(seed);
                Ok(Cell { index, values, seed, problem_hash: format!("{:016x}", hasher.finish()) })
            })
            .collect::<Result<Vec<_>, StudyError>>()?;
        let name =
            file.name.unwrap_or_else(|| path.file_stem().and_then(|s| s.to_str()).unwrap_or("study").to_string());
        let run_settings = format!("{run_text}, seed {}", file.run.seed);
        let mut hasher = fnv::FnvHasher::default();
        for cell in &cells {
            hasher.write(cell.problem_hash.as_bytes());
        }
        hasher.write(run_settings.as_bytes());
        let fingerprint = format!("{:016x}", hasher.finish());
        Ok(Self {
            path: path.to_path_buf(),
            name,
            base_path,
            columns,
            cells,
            solver,
            starts: file.run.starts,
            seed: file.run.seed,
            max_evaluations: file.run.max_evaluations,
            limit_mode,
            run_settings,
            fingerprint,
            base_doc,
        })
    }

    /// The problem of `cell` (validated when the study was loaded), rebuilt from the base
    /// problem and the cell's values.
    pub fn problem_of(&self, cell: &Cell) -> Result<OptimizationProblem, StudyError> {
        let origin = self.path.display().to_string();
        let context = CellContext {
            origin: &origin,
            columns: &self.columns,
            base_doc: &self.base_doc,
            base_path: &self.base_path,
        };
        context.build(cell.index, &cell.values).map(|(problem, _)| problem)
    }

    /// The optimize settings of `cell` (its own seed; checked when the study was loaded).
    pub fn settings_for(&self, cell: &Cell) -> Result<OptimizeSettings, finopt_solvers::SolverError> {
        OptimizeSettings::builder()
            .solver(self.solver)
            .starts(self.starts)
            .seed(cell.seed)
            .max_evaluations(self.max_evaluations)
            .limit_mode(self.limit_mode)
            .build()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_the_cross_product_first_axis_slowest() {
        let values = |key: &str, v: &[i64]| -> Vec<AxisValue> {
            v.iter().map(|&x| AxisValue::parse(key, &toml::Value::Integer(x)).unwrap()).collect()
        };
        let cells = grid(&[values("a", &[1, 2]), values("b", &[10, 20, 30])]);
        let labels: Vec<(i64, i64)> =
            cells.iter().map(|c| (c[0].label.as_integer().unwrap(), c[1].label.as_integer().unwrap())).collect();
        assert_eq!(labels, [(1, 10), (1, 20), (1, 30), (2, 10), (2, 20), (2, 30)]);
    }

    #[test]
    fn keys_are_set_in_nested_tables() {
        let mut doc: toml::Table = "[limits]\ntorque_nm = 0.5\n[fin]\nray_count = 2\n".parse().unwrap();
        set_key(&mut doc, "limits.torque_nm", toml::Value::Float(0.3)).unwrap();
        set_key(&mut doc, "optimize.bounds.phase_deg", toml::Value::Integer(1)).unwrap();
        assert_eq!(doc["limits"]["torque_nm"].as_float(), Some(0.3));
        assert_eq!(doc["optimize"]["bounds"]["phase_deg"].as_integer(), Some(1));
        let err = set_key(&mut doc, "fin.ray_count.x", toml::Value::Integer(1)).unwrap_err();
        assert_eq!(err, "fin.ray_count is not a table in the base problem");
        assert!(set_key(&mut doc, "a..b", toml::Value::Integer(1)).is_err());
    }

    #[test]
    fn cell_seeds_differ_by_cell_and_study_seed_only() {
        assert_eq!(cell_seed(0, 5), cell_seed(0, 5));
        let seeds: std::collections::HashSet<u64> = (0..100).map(|k| cell_seed(0, k)).collect();
        assert_eq!(seeds.len(), 100);
        assert_ne!(cell_seed(0, 1), cell_seed(1, 1));
    }
}
