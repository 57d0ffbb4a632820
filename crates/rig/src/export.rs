//! Joint tables for servos: a gait sampled at the servo rate, faded in and out, with the
//! predicted torques and thrust, checked against a problem's limits.
//!
//! The commanded motion is `q_i(t) = e(t) g_i(t + t0)` where `g` is the gait (its time runs
//! through the ramps, so its phase is continuous) and `e` an envelope: 0 → 1 over the
//! first `ramp_s` seconds, 1 during `periods` whole periods, 1 → 0 over the last `ramp_s`
//! seconds, each ramp the quintic smoothstep `S(s) = 10s³ − 15s⁴ + 6s⁵` (C²: S, S', S'' are 0
//! at s = 0 and 1, 0, 0 at s = 1). Rates and accelerations are exact:
//! `q̇ = e'g + e ġ`, `q̈ = e''g + 2e'ġ + e g̈`.
//!
//! Near a ramp's join with the steady periods the envelope's rate terms outweigh its amplitude
//! (`1 − e` vanishes faster than `e'` and `e''`), so a ramp that joins at a torque peak pushes the
//! torque a little above the steady peak: an optimum that holds its torque limit exactly would
//! fail the check (by 1.2e-5 of the limit for two_ray_torque_limited's optimum with the added mass
//! and 2.5 s ramps). So the gait's clock starts at `t0` ([`JointTable::gait_time_offset_s`]), a
//! whole number of rows chosen so that both joins fall nearest the phase where the largest ray
//! torque, each ray's relative to its own peak, is least (0 without ramps: the table is the
//! gait).
//!
//! Rows are `t_k = k / rate`:
//! - `ramp_s > 0`: duration `T = 2 ramp_s + periods / f`, rows `k = 0..=K` with
//!   `K = ⌈T·rate⌉` (so `round(T·rate) + 1` rows when `T·rate` is a whole number); the last row
//!   is at `t_K ≥ T` where the envelope is 0, so the table starts and ends with every ray at 0.
//! - `ramp_s = 0`: no envelope, only the steady periods, rows `t_k < periods / f`, i.e.
//!   `k = 0..K` with `K = ⌈periods·rate/f⌉` (exactly `periods·rate/f` rows when that is whole).
//!
//! Torques and thrust are the fin's inverse dynamics with the surge joint clamped.

pub use crate::limits::{Found, LimitViolation, LimitsChecked, check_limits, check_limits_until};
use crate::motion::{Player, RampedGait, play_clamped, play_clamped_until};
use crate::table::check_stop;
pub use crate::table::{
    ExportError, ExportSettings, JointTable, MAX_RAMP_S, MAX_ROWS, MAX_SERVO_RANGE_DEG, MIN_RAMP_S,
    MIN_ROWS_PER_PERIOD, MIN_SERVO_RANGE_DEG, ServoSettings, Units,
};
use finopt_model::Fin;
use finopt_problems::gait::{Gait, GaitDocument};
use finopt_problems::provenance::sha256_hex;
use serde::Serialize;
use std::sync::atomic::AtomicBool;

/// Whether a result was computed for the problem file it is exported with, by the SHA-256 its
/// `provenance` records ([`finopt_problems::provenance`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ProblemMatch {
    /// The recorded hash is the given file's.
    Same,
    /// The result records another problem file.
    Differs {
        /// The recorded SHA-256.
        recorded_sha256: String,
        /// The given file's SHA-256.
        given_sha256: String,
        /// The problem name the result records, if any.
        recorded_problem: Option<String>,
    },
    /// The document records no problem hash (a hand-written gait file, an older output).
    NotRecorded,
    /// The document has a `provenance` whose problem hash cannot be read (not a string of 64
    /// hex digits): it cannot be told to be the given problem's.
    Unreadable {
        /// What is wrong with it.
        reason: String,
    },
}

impl ProblemMatch {
    /// Compares the problem hash `document` records with the SHA-256 of `problem_file_bytes`.
    pub fn of(document: &serde_json::Value, problem_file_bytes: &[u8]) -> Self {
        // A hand-written gait file records no problem; a result or a map records its problem's
        // name and hash, and one whose hash is missing cannot be checked.
        let unchecked = |what: &str| Self::Unreadable {
            reason: format!("{what}, expected the SHA-256 of the problem file it was computed for"),
        };
        let Some(provenance) = document.get("provenance") else {
            return match document.get("problem") {
                Some(_) => unchecked("it names a problem but has no provenance.problem_sha256"),
                None => Self::NotRecorded,
            };
        };
        let recorded = match provenance.get("problem_sha256") {
            None | Some(serde_json::Value::Null) if provenance.is_object() => {
                return unchecked("provenance.problem_sha256 is missing or null");
            }
            Some(serde_json::Value::String(hash)) => hash.clone(),
            other => {
                let got = other.map_or_else(|| "a provenance that is not an object".to_string(), |v| v.to_string());
                return Self::Unreadable {
                    reason: format!(
                        "provenance.problem_sha256: expected the 64 hex digits of a SHA-256 (got {})",
                        finopt_problems::error::shorten(&got)
                    ),
                };
            }
        };
        if recorded.len() != 64 || !recorded.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Self::Unreadable {
                reason: format!(
                    "provenance.problem_sha256: expected the 64 hex digits of a SHA-256 (got \"{}\")",
                    finopt_problems::error::shorten(&recorded)
                ),
            };
        }
        let given_sha256 = sha256_hex(problem_file_bytes);
        if recorded.eq_ignore_ascii_case(&given_sha256) {
            return Self::Same;
        }
        let recorded_problem = document.get("problem").and_then(|p| p.as_str()).map(str::to_string);
        Self::Differs { recorded_sha256: recorded, given_sha256, recorded_problem }
    }

    /// Refuses a result computed for another problem file, or whose problem hash cannot be
    /// read, unless `force`: the one check every front makes (`gait_name` names the document).
    pub fn check(
        document: &serde_json::Value,
        problem_file_bytes: &[u8],
        gait_name: &str,
        force: bool,
    ) -> Result<Self, ExportError> {
        let found = Self::of(document, problem_file_bytes);
        let refusal = match &found {
            _ if force => None,
            Self::Differs { recorded_sha256, given_sha256, recorded_problem } => Some(format!(
                "{gait_name} was computed for another problem file{} (sha256 {}…, this one {}…); give the problem it \
                 was computed for, or force the export against this one",
                recorded_problem
                    .as_ref()
                    .map(|name| format!(" ({})", finopt_problems::error::shorten(name)))
                    .unwrap_or_default(),
                &recorded_sha256[..12],
                &given_sha256[..12]
            )),
            Self::Unreadable { reason } => Some(format!(
                "{gait_name}: {reason}, so it cannot be checked against the problem file; force the export to skip \
                 the check"
            )),
            Self::Same | Self::NotRecorded => None,
        };
        match refusal {
            Some(reason) => Err(ExportError::OtherProblem(reason)),
            None => Ok(found),
        }
    }

    /// For the console: `problem checked: the result's` / `problem not checked: …`.
    pub fn text(&self) -> &'static str {
        match self {
            Self::Same => "problem file checked: the one the result was computed for",
            Self::Differs { .. } => "problem file differs from the one the result was computed for (--force)",
            Self::NotRecorded => "problem file not checked: the gait file records none",
            Self::Unreadable { .. } => "problem file not checked: the gait file's problem hash is unreadable (--force)",
        }
    }
}

/// A finished export: the joint table, every instant of its motion checked against the
/// problem's limits, and its columns in the asked units.
#[derive(Clone, Debug)]
pub struct Export {
    /// The table (radians, the predicted torques and thrust).
    pub table: JointTable,
    /// What was checked and how.
    pub checked: LimitsChecked,
    /// The columns, named with their units.
    pub columns: Vec<(String, Column)>,
}

impl Export {
    /// The JSON document of the export (problem, gait, settings, columns, limits checked).
    pub fn document(&self, problem: &str, gait: &Gait, units: &Units) -> ExportDocument {
        document(problem, gait, &self.table, units, &self.columns, &self.checked)
    }
}

/// Exports `gait` for the rig of `problem`: checks the settings, builds the table with the true
/// Coulomb sign, checks every instant against the limits (servo commands too), and lays out
/// the columns. Refuses a gait of another ray count than the fin's.
pub fn export_gait(
    problem: &finopt_problems::Problem,
    gait: &Gait,
    settings: ExportSettings,
    units: &Units,
) -> Result<Export, ExportError> {
    export_gait_until(problem, gait, settings, units, &AtomicBool::new(false))
}

/// [`export_gait`], stopping with [`ExportError::Interrupted`] soon after `stop` is set (by
/// another thread or a signal handler): it is looked at every few thousand rows of each step
/// (sampling, the limit checks, the columns).
pub fn export_gait_until(
    problem: &finopt_problems::Problem,
    gait: &Gait,
    settings: ExportSettings,
    units: &Units,
    stop: &AtomicBool,
) -> Result<Export, ExportError> {
    if gait.ray_count() != problem.ray_count() {
        return Err(ExportError::Mismatch(format!(
            "the gait has {} rays, the fin of problem {} has {}",
            gait.ray_count(),
            problem.name,
            problem.ray_count()
        )));
    }
    settings.validate()?;
    if !settings.allow_coarse_rate {
        settings.check_rate(gait)?;
    }
    if let Units::Servo(servo) = units {
        servo.validate(problem.ray_count())?;
    }
    let fin = problem.true_sign_fin().map_err(|e| ExportError::Mismatch(e.to_string()))?;
    let table = build_table_until(&fin, gait, settings, stop)?;
    let checked = check_limits_until(&fin, gait, &table, &problem.limits, units, stop)?;
    let columns = columns_until(&table, units, stop)?;
    check_finite(&columns, stop)?;
    Ok(Export { table, checked, columns })
}

/// Refuses a column value that is not a finite number (nothing non-finite ever reaches a rig,
/// whatever the problem's limits), looking at `stop` between columns.
pub(crate) fn check_finite(columns: &[(String, Column)], stop: &AtomicBool) -> Result<(), ExportError> {
    for (name, column) in columns {
        check_stop(stop)?;
        if let Column::Real(values) = column
            && let Some(k) = values.iter().position(|v| !v.is_finite())
        {
            return Err(ExportError::NotFinite { row: k + 1, column: name.clone(), value: values[k] });
        }
    }
    Ok(())
}

/// Samples `gait` at the servo rate with the ramps and the fin's clamped inverse dynamics.
///
/// `fin` should use the true Coulomb sign (no smoothing).
pub fn build_table(fin: &Fin, gait: &Gait, settings: ExportSettings) -> Result<JointTable, ExportError> {
    build_table_until(fin, gait, settings, &AtomicBool::new(false))
}

/// [`build_table`], stopping with [`ExportError::Interrupted`] before the next row once `stop`
/// is set.
pub fn build_table_until(
    fin: &Fin,
    gait: &Gait,
    settings: ExportSettings,
    stop: &AtomicBool,
) -> Result<JointTable, ExportError> {
    settings.validate()?;
    let n = gait.ray_count();
    if n != fin.ray_count() {
        return Err(ExportError::Mismatch(format!("the gait has {n} rays, the problem's fin {}", fin.ray_count())));
    }
    let ramp = settings.ramp_s;
    let steady = f64::from(settings.periods) / gait.frequency_hz;
    let duration = 2.0 * ramp + steady;
    let exact = duration * settings.rate_hz;
    // A product that overflows (a rate of 1e307 Hz, a ramp of 1e308 s) is too many rows too, not
    // a NaN that would round to one row.
    if !(exact.is_finite() && exact <= MAX_ROWS) {
        return Err(ExportError::TooManyRows { rows: exact });
    }
    let steps = (exact - 1e-9 * exact.max(1.0)).ceil().max(0.0);
    let rows = if ramp > 0.0 { steps + 1.0 } else { steps.max(1.0) };
    if rows > MAX_ROWS {
        return Err(ExportError::TooManyRows { rows });
    }
    let rows = rows as usize;
    // A whole number of rows, so that the rows keep the gait phases they have without the offset
    // (at 128 Hz for a 2 Hz gait, say, the 64 samples' phases).
    let offset = if ramp > 0.0 {
        (quiet_join_offset_s(fin, gait, ramp) * settings.rate_hz).round() / settings.rate_hz
    } else {
        0.0
    };
    let mut ramped = RampedGait::new(gait, ramp, duration).with_gait_time_offset(offset);
    let mut table = sample_table_until(fin, &mut ramped, rows, settings, duration, stop)?;
    table.steady_s = [ramp, ramp + steady];
    table.gait_time_offset_s = offset;
    Ok(table)
}

/// The joint table of `commanded` on `fin` at `rows` rows `t_k = k / rate_hz`, its duration
/// `duration_s` (steady window: the whole table; no gait time offset).
pub fn sample_table(
    fin: &Fin,
    commanded: &mut dyn crate::motion::Commanded,
    rows: usize,
    settings: ExportSettings,
    duration_s: f64,
) -> JointTable {
    sample_table_until(fin, commanded, rows, settings, duration_s, &AtomicBool::new(false)).expect("never stopped")
}

/// [`sample_table`], stopping with [`ExportError::Interrupted`] before the next row once `stop`
/// is set.
pub fn sample_table_until(
    fin: &Fin,
    commanded: &mut dyn crate::motion::Commanded,
    rows: usize,
    settings: ExportSettings,
    duration_s: f64,
    stop: &AtomicBool,
) -> Result<JointTable, ExportError> {
    let n = fin.ray_count();
    let column = || vec![Vec::with_capacity(rows); n];
    let mut table = JointTable {
        settings,
        duration_s,
        steady_s: [0.0, duration_s],
        time_s: Vec::with_capacity(rows),
        angles_rad: column(),
        rates_rad_s: column(),
        accelerations_rad_s2: column(),
        torques_nm: column(),
        thrust_n: Vec::with_capacity(rows),
        gait_time_offset_s: 0.0,
    };
    let times = (0..rows).map(|k| k as f64 / settings.rate_hz);
    let done = play_clamped_until(
        fin,
        &mut Player::new(n),
        times,
        |_, t, q, qd, qdd| commanded.motion_at(t, q, qd, qdd),
        stop,
        |sample| {
            table.time_s.push(sample.time_s);
            for i in 0..n {
                // `+ 0.0` turns the −0 of a zero envelope times a negative gait into 0.
                table.angles_rad[i].push(sample.angles_rad[i] + 0.0);
                table.rates_rad_s[i].push(sample.rates_rad_s[i] + 0.0);
                table.accelerations_rad_s2[i].push(sample.accelerations_rad_s2[i] + 0.0);
                table.torques_nm[i].push(sample.output.torque_nm[i] + 0.0);
            }
            table.thrust_n.push(sample.output.force_n[2] + 0.0);
        },
    );
    if done { Ok(table) } else { Err(ExportError::Interrupted) }
}

/// Phases per period scanned for the quietest join.
const JOIN_PHASES: usize = 256;

/// The gait time offset `t0` that puts the ramps' joins (at `ramp_s` and whole periods later) at
/// the phase where `max_i |τ_i|/max_t |τ_i|` is least over one period of the gait (scanned at
/// [`JOIN_PHASES`] phases).
pub(crate) fn quiet_join_offset_s(fin: &Fin, gait: &Gait, ramp_s: f64) -> f64 {
    let n = gait.ray_count();
    let period = 1.0 / gait.frequency_hz;
    let mut torques = vec![vec![0.0; n]; JOIN_PHASES];
    let times = (0..JOIN_PHASES).map(|j| j as f64 * period / JOIN_PHASES as f64);
    let mut scratch = gait.scratch();
    play_clamped(
        fin,
        &mut Player::new(n),
        times,
        |_, t, q, qd, qdd| gait.motion_at(t, &mut scratch, q, qd, qdd),
        |sample| {
            for i in 0..n {
                torques[sample.index][i] = sample.output.torque_nm[i].abs();
            }
        },
    );
    let peaks: Vec<f64> = (0..n).map(|i| torques.iter().map(|row| row[i]).fold(0.0, f64::max)).collect();
    let load =
        |row: &Vec<f64>| row.iter().zip(&peaks).map(|(t, p)| if *p > 0.0 { t / p } else { 0.0 }).fold(0.0, f64::max);
    let quietest = (0..JOIN_PHASES).min_by(|a, b| load(&torques[*a]).total_cmp(&load(&torques[*b]))).unwrap_or(0);
    // The gait's time at the join t = ramp_s is the quietest phase's.
    let join = quietest as f64 * period / JOIN_PHASES as f64;
    (join - ramp_s).rem_euclid(period)
}

/// A table column in export units.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Column {
    /// Real numbers.
    Real(Vec<f64>),
    /// Integer servo counts.
    Counts(Vec<i64>),
}

impl Column {
    fn cell(&self, k: usize) -> String {
        match self {
            Self::Real(v) => number(v[k]),
            Self::Counts(v) => format!("{}", v[k]),
        }
    }
}

/// The table's columns in export units, with their names:
/// `t_s, q1_<a>..qN_<a>, qd1_<r>..qdN_<r>, tau1_Nm..tauN_Nm, Fz_N` where `<a>` is `rad`, `deg`
/// or `counts` and `<r>` is `rad_s` or `deg_s` (`deg_s` for servos). Servo counts out of range
/// are an error.
pub fn columns(table: &JointTable, units: &Units) -> Result<Vec<(String, Column)>, ExportError> {
    columns_until(table, units, &AtomicBool::new(false))
}

/// [`columns`], stopping with [`ExportError::Interrupted`] between columns once `stop` is set.
pub fn columns_until(
    table: &JointTable,
    units: &Units,
    stop: &AtomicBool,
) -> Result<Vec<(String, Column)>, ExportError> {
    let n = table.ray_count();
    if let Units::Servo(servo) = units {
        servo.validate(n)?;
    }
    let (angle_unit, rate_unit) = match units {
        Units::Rad => ("rad", "rad_s"),
        Units::Deg => ("deg", "deg_s"),
        Units::Servo(_) => ("counts", "deg_s"),
    };
    let rate_scale = if matches!(units, Units::Rad) { 1.0 } else { 180.0 / std::f64::consts::PI };
    let mut out = Vec::with_capacity(3 * n + 2);
    out.push(("t_s".to_string(), Column::Real(table.time_s.clone())));
    for i in 0..n {
        check_stop(stop)?;
        let q = &table.angles_rad[i];
        let column = match units {
            Units::Rad => Column::Real(q.clone()),
            Units::Deg => Column::Real(q.iter().map(|v| v.to_degrees()).collect()),
            Units::Servo(servo) => Column::Counts(
                q.iter().zip(&table.time_s).map(|(&v, &t)| servo.counts_at(i, v, t)).collect::<Result<_, _>>()?,
            ),
        };
        out.push((format!("q{}_{angle_unit}", i + 1), column));
    }
    for i in 0..n {
        check_stop(stop)?;
        let column = Column::Real(table.rates_rad_s[i].iter().map(|v| v * rate_scale).collect());
        out.push((format!("qd{}_{rate_unit}", i + 1), column));
    }
    for i in 0..n {
        out.push((format!("tau{}_Nm", i + 1), Column::Real(table.torques_nm[i].clone())));
    }
    out.push(("Fz_N".to_string(), Column::Real(table.thrust_n.clone())));
    Ok(out)
}

/// A number in its shortest exact form: `0` for ±0, exponent notation below 1e-4 or from
/// 1e16 in magnitude (`1.25e-7`), plain decimals otherwise (`0.01`, `-3.5`).
pub fn number(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else if v.is_finite() && (v.abs() < 1e-4 || v.abs() >= 1e16) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The columns as CSV text (header line, then one line per row; numbers in their shortest
/// exact form, counts as integers).
pub fn to_csv(columns: &[(String, Column)]) -> String {
    let rows = columns.first().map_or(0, |(_, c)| match c {
        Column::Real(v) => v.len(),
        Column::Counts(v) => v.len(),
    });
    let header: Vec<String> = columns.iter().map(|(name, _)| name.clone()).collect();
    crate::csv_text(&header, (0..rows).map(|k| columns.iter().map(move |(_, c)| c.cell(k))))
}

/// The JSON export: metadata and the columns as arrays.
#[derive(Clone, Debug, Serialize)]
pub struct ExportDocument {
    /// The problem's name.
    pub problem: String,
    /// The gait.
    pub gait: GaitDocument,
    /// Servo rate, Hz.
    pub rate_hz: f64,
    /// Steady periods.
    pub periods: u32,
    /// Ramp length, s.
    pub ramp_s: f64,
    /// The gait's time at the table's t = 0, s (the rows follow `e(t) g(t + t0)`).
    pub gait_time_offset_s: f64,
    /// Total duration, s.
    pub duration_s: f64,
    /// `rad`, `deg` or `servo`.
    pub units: String,
    /// The servo encoding, for `servo` units.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoDocument>,
    /// Number of rows.
    pub rows: usize,
    /// Predicted mean thrust over the steady periods' rows, N.
    #[serde(rename = "mean_thrust_N")]
    pub mean_thrust_n: f64,
    /// Predicted peak |τ_i| per ray over every row, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: Vec<f64>,
    /// Which limits were checked, and how.
    pub limits_checked: LimitsChecked,
    /// Column name → values, in the CSV's order.
    pub columns: serde_json::Map<String, serde_json::Value>,
}

/// The servo encoding in the JSON export.
#[derive(Clone, Debug, Serialize)]
pub struct ServoDocument {
    /// Counts over the range.
    pub counts: u32,
    /// Range, degrees.
    pub range_deg: f64,
    /// Count at q = 0.
    pub centre: f64,
    /// ±1 per ray.
    pub direction: Vec<i32>,
}

impl ServoDocument {
    /// The encoding of servo `units` (None for rad and deg).
    pub fn of(units: &Units) -> Option<Self> {
        match units {
            Units::Servo(s) => Some(Self {
                counts: s.counts,
                range_deg: s.range_deg,
                centre: s.centre,
                direction: s.direction.clone(),
            }),
            _ => None,
        }
    }
}

/// The columns as a JSON object, in their order.
pub fn columns_json(columns: &[(String, Column)]) -> serde_json::Map<String, serde_json::Value> {
    let mut map = serde_json::Map::new();
    for (name, column) in columns {
        map.insert(name.clone(), serde_json::to_value(column).unwrap_or(serde_json::Value::Null));
    }
    map
}

/// Builds the JSON export document (`checked`: what [`check_limits`] checked).
pub fn document(
    problem: &str,
    gait: &Gait,
    table: &JointTable,
    units: &Units,
    columns: &[(String, Column)],
    checked: &LimitsChecked,
) -> ExportDocument {
    ExportDocument {
        problem: problem.to_string(),
        gait: gait.to_document(),
        rate_hz: table.settings.rate_hz,
        periods: table.settings.periods,
        ramp_s: table.settings.ramp_s,
        gait_time_offset_s: table.gait_time_offset_s,
        duration_s: table.duration_s,
        units: units.name().to_string(),
        servo: ServoDocument::of(units),
        rows: table.time_s.len(),
        mean_thrust_n: table.mean_steady_thrust_n(),
        peak_torque_nm: table.peak_torque_nm(),
        limits_checked: checked.clone(),
        columns: columns_json(columns),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::{FinOutput, FinParams, FinState};
    use finopt_problems::constraints::ConstraintKind;
    use finopt_problems::optimization::Limits;

    fn fin(n: usize) -> Fin {
        Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..FinParams::paper(n) }).unwrap()
    }

    fn settings(rate_hz: f64, periods: u32, ramp_s: f64) -> ExportSettings {
        ExportSettings { rate_hz, periods, ramp_s, allow_coarse_rate: false }
    }

    #[test]
    fn a_table_that_is_not_a_number_is_refused_whatever_the_limits() {
        // A membrane spacing beyond any plausible one (the loader refuses it; set here behind
        // its back) makes the torques NaN; the paper's problem has no limits to catch them.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_paper.toml");
        let mut problem = finopt_problems::Problem::from_path(path).unwrap();
        problem.fin.membranes[0].spacing_m = 1e300;
        let gait = Gait::traveling_sine(2, 30.0, 60.0, 2.0).unwrap();
        let error = export_gait(&problem, &gait, settings(100.0, 1, 0.0), &Units::Rad).unwrap_err();
        assert!(matches!(error, ExportError::NotFinite { .. }), "{error}");
        assert!(error.to_string().contains("not a finite number; nothing was written"), "{error}");
    }

    /// two_ray_torque_limited (a torque limit, so the limit check runs) and a gait within it.
    fn limited_problem_and_gait() -> (finopt_problems::Problem, Gait) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml");
        let problem = finopt_problems::Problem::from_path(path).unwrap();
        (problem, Gait::traveling_sine(2, 30.0, 40.0, 2.0).unwrap())
    }

    #[test]
    fn an_export_whose_stop_is_set_is_interrupted() {
        let (problem, gait) = limited_problem_and_gait();
        let stop = AtomicBool::new(true);
        for units in [Units::Rad, Units::Servo(ServoSettings::drs_0201(2))] {
            let error = export_gait_until(&problem, &gait, settings(100.0, 2, 0.5), &units, &stop).unwrap_err();
            assert_eq!(error, ExportError::Interrupted);
        }
        let fin = problem.true_sign_fin().unwrap();
        assert_eq!(build_table_until(&fin, &gait, settings(100.0, 2, 0.5), &stop), Err(ExportError::Interrupted));
        let table = build_table(&fin, &gait, settings(100.0, 2, 0.5)).unwrap();
        assert_eq!(columns_until(&table, &Units::Deg, &stop), Err(ExportError::Interrupted));
        let limits = &problem.limits;
        let checked = check_limits_until(&fin, &gait, &table, limits, &Units::Rad, &stop);
        assert_eq!(checked, Err(ExportError::Interrupted));
        // Bad settings are still told first.
        let error = export_gait_until(&problem, &gait, settings(0.0, 2, 0.5), &Units::Rad, &stop).unwrap_err();
        assert!(matches!(error, ExportError::Invalid { .. }), "{error}");
    }

    #[test]
    fn an_export_whose_stop_is_never_set_is_the_plain_one() {
        let (problem, gait) = limited_problem_and_gait();
        let stop = AtomicBool::new(false);
        let servo = Units::Servo(ServoSettings::drs_0201(2));
        for (units, ramp_s) in [(Units::Rad, 0.5), (Units::Deg, 0.0), (servo, 1.0)] {
            let plain = export_gait(&problem, &gait, settings(250.0, 3, ramp_s), &units).unwrap();
            let until = export_gait_until(&problem, &gait, settings(250.0, 3, ramp_s), &units, &stop).unwrap();
            assert_eq!(plain.table, until.table);
            assert_eq!(plain.checked, until.checked);
            assert_eq!(plain.columns, until.columns);
            assert_eq!(to_csv(&plain.columns), to_csv(&until.columns));
        }
        // A violation is the same violation.
        let loud = Gait::traveling_sine(2, 60.0, 40.0, 2.0).unwrap();
        let plain = export_gait(&problem, &loud, settings(250.0, 3, 0.5), &Units::Rad).unwrap_err();
        let until = export_gait_until(&problem, &loud, settings(250.0, 3, 0.5), &Units::Rad, &stop).unwrap_err();
        assert!(matches!(plain, ExportError::Limit(_)), "{plain}");
        assert_eq!(plain, until);
    }

    #[test]
    fn an_export_stopped_from_another_thread_ends_early() {
        // 400,000 rows (a second or more of work), stopped after 20 ms.
        let (problem, gait) = limited_problem_and_gait();
        let stop = AtomicBool::new(false);
        let result = std::thread::scope(|scope| {
            scope.spawn(|| {
                std::thread::sleep(std::time::Duration::from_millis(20));
                stop.store(true, std::sync::atomic::Ordering::Relaxed);
            });
            export_gait_until(&problem, &gait, settings(20_000.0, 40, 0.0), &Units::Rad, &stop)
        });
        assert_eq!(result.unwrap_err(), ExportError::Interrupted);
    }

    #[test]
    fn table_starts_and_ends_at_zero_and_its_derivatives_are_exact() {
        let fin = fin(3);
        let gait = Gait::traveling_sine(3, 20.0, 45.0, 1.7).unwrap();
        let rate = 2000.0;
        let table = build_table(&fin, &gait, settings(rate, 2, 0.5)).unwrap();
        let duration = 1.0 + 2.0 / 1.7;
        assert_eq!(table.time_s.len(), (duration * rate).ceil() as usize + 1);
        let last = table.time_s.len() - 1;
        assert!(table.time_s[last] >= duration - 1e-12);
        for i in 0..3 {
            for column in [&table.angles_rad[i], &table.rates_rad_s[i], &table.accelerations_rad_s2[i]] {
                assert_eq!(column[0], 0.0);
                assert_eq!(column[last], 0.0);
            }
            let dt = 1.0 / rate;
            for k in 1..last {
                let (q, qd) = (&table.angles_rad[i], &table.rates_rad_s[i]);
                let fd = (q[k + 1] - q[k - 1]) / (2.0 * dt);
                assert!((fd - qd[k]).abs() < 2e-4 * (1.0 + qd[k].abs()), "q̇ ray {i} row {k}: {fd} vs {}", qd[k]);
                let fdd = (qd[k + 1] - qd[k - 1]) / (2.0 * dt);
                let qdd = table.accelerations_rad_s2[i][k];
                assert!((fdd - qdd).abs() < 2e-3 * (1.0 + qdd.abs()), "q̈ ray {i} row {k}: {fdd} vs {qdd}");
                let fdd2 = (q[k + 1] - 2.0 * q[k] + q[k - 1]) / (dt * dt);
                assert!((fdd2 - qdd).abs() < 1e-2 * (1.0 + qdd.abs()), "q̈ from q, ray {i} row {k}");
            }
        }
        let mean = table.mean_steady_thrust_n();
        assert!(mean.is_finite() && mean > 0.0, "{mean}");
    }

    #[test]
    fn without_ramps_the_table_is_the_gait() {
        let fin = fin(2);
        let gait = Gait::traveling_sine(2, 30.0, 60.0, 2.0).unwrap();
        let table = build_table(&fin, &gait, settings(100.0, 3, 0.0)).unwrap();
        assert_eq!(table.time_s.len(), 150, "periods · rate / f rows");
        assert_eq!(table.time_s[0], 0.0);
        let mut scratch = gait.scratch();
        let (mut q, mut qd, mut qdd) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        let mut out = FinOutput::new(2);
        for k in [0, 1, 37, 149] {
            let t = k as f64 / 100.0;
            assert_eq!(table.time_s[k], t);
            gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
            fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
            for i in 0..2 {
                assert_eq!(table.angles_rad[i][k], q[i]);
                assert_eq!(table.rates_rad_s[i][k], qd[i]);
                assert_eq!(table.accelerations_rad_s2[i][k], qdd[i]);
                assert_eq!(table.torques_nm[i][k], out.torque_nm[i]);
            }
            assert_eq!(table.thrust_n[k], out.force_n[2]);
        }
    }

    #[test]
    fn bad_settings_name_the_setting() {
        let fin = fin(2);
        let gait = Gait::traveling_sine(2, 30.0, 60.0, 2.0).unwrap();
        let key = |s| match build_table(&fin, &gait, s).unwrap_err() {
            ExportError::Invalid { key, .. } => key,
            ExportError::TooManyRows { .. } => "rate_hz".to_string(),
            other => panic!("{other}"),
        };
        assert_eq!(key(settings(0.0, 1, 1.0)), "rate_hz");
        assert_eq!(key(settings(f64::NAN, 1, 1.0)), "rate_hz");
        assert_eq!(key(settings(100.0, 0, 1.0)), "periods");
        assert_eq!(key(settings(100.0, 1, -1.0)), "ramp_s");
        assert_eq!(key(settings(100.0, 1, f64::NAN)), "ramp_s");
        assert!(matches!(build_table(&fin, &gait, settings(1e12, 1, 1.0)), Err(ExportError::TooManyRows { .. })));
        let three = Gait::traveling_sine(3, 30.0, 60.0, 2.0).unwrap();
        let err = build_table(&fin, &three, settings(100.0, 1, 1.0)).unwrap_err();
        assert!(err.to_string().contains("3 rays"), "{err}");
    }

    #[test]
    fn servo_counts_follow_the_formula() {
        let mut servo = ServoSettings::drs_0201(2);
        servo.direction = vec![1, -1];
        let q = 10.0_f64.to_radians();
        // 512 ± 10 · 1024/320 = 512 ± 32.
        assert_eq!(servo.counts_at(0, q, 0.0).unwrap(), 544);
        assert_eq!(servo.counts_at(1, q, 0.0).unwrap(), 480);
        assert_eq!(servo.counts_at(0, 0.0, 0.0).unwrap(), 512);
        assert_eq!(servo.counts_at(0, 1.0_f64.to_radians(), 0.0).unwrap(), 515, "round(515.2)");
        // 160° → 512 + 512 = 1024: out of range.
        let err = servo.counts_at(0, 160.0_f64.to_radians(), 1.25).unwrap_err();
        let ExportError::ServoRange { ray, time_s, value, limit } = err else { panic!("{err}") };
        assert_eq!((ray, time_s, value, limit), (1, 1.25, 1024.0, 1023.0));
        assert!(err.to_string().contains("ray 1") && err.to_string().contains("1.25"), "{err}");
        assert!(servo.counts_at(1, 160.0_f64.to_radians(), 0.0).is_ok(), "direction −1: 0 is in range");
        assert!(servo.counts_at(1, -160.0_f64.to_radians(), 0.0).is_err());
        servo.direction = vec![1, 2];
        assert!(matches!(servo.validate(2), Err(ExportError::Invalid { key, .. }) if key == "servo_direction"));
        assert!(matches!(servo.validate(3), Err(ExportError::Invalid { key, .. }) if key == "servo_direction"));
    }

    #[test]
    fn headers_per_unit() {
        let fin = fin(2);
        let gait = Gait::traveling_sine(2, 10.0, 60.0, 2.0).unwrap();
        let table = build_table(&fin, &gait, settings(50.0, 1, 0.2)).unwrap();
        let header = |units| {
            let csv = to_csv(&columns(&table, &units).unwrap());
            csv.lines().next().unwrap().to_string()
        };
        assert_eq!(header(Units::Rad), "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,tau1_Nm,tau2_Nm,Fz_N");
        assert_eq!(header(Units::Deg), "t_s,q1_deg,q2_deg,qd1_deg_s,qd2_deg_s,tau1_Nm,tau2_Nm,Fz_N");
        let servo = Units::Servo(ServoSettings::drs_0201(2));
        assert_eq!(header(servo.clone()), "t_s,q1_counts,q2_counts,qd1_deg_s,qd2_deg_s,tau1_Nm,tau2_Nm,Fz_N");
        let csv = to_csv(&columns(&table, &servo).unwrap());
        let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        assert_eq!((first[0], first[1], first[2]), ("0", "512", "512"));
        assert!(first.iter().all(|c| *c == "0" || c.parse::<i64>().is_ok()), "no -0: {first:?}");
        assert_eq!(
            (number(-0.0), number(0.01), number(-3.5), number(1.25e-7)),
            ("0".into(), "0.01".into(), "-3.5".into(), "1.25e-7".into())
        );
        for v in [1.0 / 3.0, -2.5e-20, 12345.678, 6.02e23] {
            assert_eq!(number(v).parse::<f64>().unwrap(), v);
        }
    }

    #[test]
    fn limit_messages_name_the_key_symbol_unit_and_excess() {
        let text = |kind, limit, found| {
            LimitViolation { kind, ray: 2, time_s: 0.125, value: 1.5, limit, found, at_coefficients: None }.to_string()
        };
        assert_eq!(
            text(ConstraintKind::Angle, 1.0, Found::Row),
            "ray 2 exceeds the angle limit (limits.angle_deg) at t = 0.1250 s: |q| = 1.5000 deg > 1.0000 deg (by 0.5000 \
             deg, 50.0 %)"
        );
        assert_eq!(
            text(ConstraintKind::Separation, 1.0, Found::Row),
            "rays 2 and 3 exceed the separation limit (limits.separation_deg) at t = 0.1250 s: |q2 − q3| = 1.5000 deg > \
             1.0000 deg (by 0.5000 deg, 50.0 %)"
        );
        assert_eq!(
            text(ConstraintKind::Speed, 1.25, Found::Row),
            "ray 2 exceeds the speed limit (limits.speed_rad_s) at t = 0.1250 s: |q̇| = 1.5000 rad/s > 1.2500 rad/s (by \
             0.2500 rad/s, 20.0 %)"
        );
        // A small excess shows with its digits, not as 0.0000.
        let small = LimitViolation {
            kind: ConstraintKind::Torque,
            ray: 1,
            time_s: 2.73456,
            value: 0.500089,
            limit: 0.5,
            found: Found::BetweenRows,
            at_coefficients: None,
        };
        assert_eq!(
            small.to_string(),
            "ray 1 exceeds the torque limit (limits.torque_nm) at t = 2.7346 s (between rows): |τ| = 0.500089 N m > \
             0.500000 N m (by 0.000089 N m, 0.018 %)"
        );
        let servo = ExportError::ServoRange { ray: 1, time_s: 1.25, value: 1024.0, limit: 1023.0 };
        assert_eq!(
            servo.to_string(),
            "ray 1 leaves the servo's position range at t = 1.2500 s: 1024 counts outside [0, 1023] counts (by 1 counts)"
        );
    }

    #[test]
    fn a_limit_violation_at_a_row_names_ray_time_and_excess() {
        let fin = fin(2);
        let gait = Gait::traveling_sine(2, 40.0, 60.0, 2.0).unwrap();
        let table = build_table(&fin, &gait, settings(100.0, 2, 0.5)).unwrap();
        let check = |limits: &Limits| check_limits(&fin, &gait, &table, limits, &Units::Rad);
        let limits = Limits { angle_rad: Some(30.0_f64.to_radians()), ..Limits::default() };
        let err = check(&limits).unwrap_err();
        let ExportError::Limit(v) = &err else { panic!("{err}") };
        assert_eq!(v.kind, ConstraintKind::Angle);
        assert!(v.value > 30.0 && (v.limit - 30.0).abs() < 1e-9 && v.unit() == "deg", "{v:?}");
        assert!(v.time_s > 0.0 && v.time_s < table.duration_s);
        // No row before it exceeds, and the motion rises through the limit before the next row.
        let k = table.time_s.iter().position(|&t| t >= v.time_s).unwrap();
        for j in 0..k {
            assert!(table.angles_rad.iter().all(|c| c[j].abs() <= 30.0_f64.to_radians() * (1.0 + 1e-7)));
        }
        let text = err.to_string();
        assert!(text.contains(&format!("ray {}", v.ray)) && text.contains("angle") && text.contains("by "), "{text}");

        let peak = table.peak_torque_nm();
        let limits = Limits { torque_nm: Some(vec![peak[0] * 0.9, 10.0]), ..Limits::default() };
        let err = check(&limits).unwrap_err();
        let ExportError::Limit(v) = &err else { panic!("{err}") };
        assert_eq!((v.kind, v.ray, v.unit()), (ConstraintKind::Torque, 1, "N m"));
        assert!(err.to_string().contains("N m"), "{err}");
        let limits = Limits { torque_nm: Some(vec![peak[0] * 1.01, peak[1] * 1.01]), ..Limits::default() };
        let checked = check(&limits).unwrap();
        assert_eq!(checked.text(), "limits checked at every instant: torque");
        assert_eq!(check(&Limits::default()).unwrap().text(), "limits checked: none (the problem has no [limits])");
    }
}
