//! A joint table that follows a thrust demand: a schedule of demanded mean thrusts played as
//! one motion, each demand's gait given by the caller (from a thrust map), the changes between
//! them as C² blends of the two gaits' angle trajectories, all of it checked at every instant.
//!
//! **The demand.** Rows `(t_s, thrust_N)`, times non-decreasing from 0: between two rows of
//! different times the demand ramps linearly, two rows at the same time make a step, equal
//! demands hold. The motion starts at rest and ramps in over `ramp_s` to the first demand's gait
//! (as `export` ramps a gait), and ramps out over `ramp_s` after the last row.
//!
//! **A change** from gait A to gait B over `[s, s + T]` (a step: `T` = the transition time,
//! lengthened until the limits hold; a ramp: its own interval) plays
//! `q = (1 − r) q_A + r q_B` with `r = S((t − s)/T)`, S the quintic smoothstep (S, S', S'' are
//! 0 at 0 and 1, 0, 0 at 1), so every angle is C²:
//! `q̇ = (1 − r) q̇_A + r q̇_B + ṙ (q_B − q_A)`, `q̈ = (1 − r) q̈_A + r q̈_B + 2ṙ (q̇_B − q̇_A) + r̈ (q_B − q_A)`.
//! Each gait runs on its own clock; B's clock is set at the change so that its angles are
//! closest to A's over the change (64 offsets over its period), so the blend does not cancel.
//!
//! **The check.** The whole table, ramps and blends included, goes through the export's check at
//! every instant ([`crate::limits::check_motion_limits`]). A violation inside a step's blend, or
//! the ramp in or out, makes it 1.5 times longer, up to `max_transition_s`; a violation anywhere
//! else (or in a ramp the demand fixes, or a blend that would reach the next change) is refused,
//! naming the change.
//!
//! **Tracking.** The table's `mean_thrust_N` column is the trailing mean of Fz over one period
//! of the gait being played; a change has settled `settle_s` after it starts, from when that
//! mean stays within [`SETTLE_FRACTION`] of the change (`|F_B − F_A|`) around `F_B` until the next
//! change.

use crate::export::{
    Column, ExportError, ExportSettings, JointTable, MAX_ROWS, Units, columns_until, sample_table_until,
};
use crate::limits::{LimitsChecked, check_motion_limits_until};
use crate::motion::Commanded;
use crate::table::check_stop;
use finopt_model::Fin;
use finopt_numerics::smoothstep::smoothstep;
use finopt_problems::gait::{Gait, ShapeSample};
use serde::Serialize;
use std::sync::atomic::AtomicBool;

/// A change has settled once the period-mean thrust stays within this fraction of the change.
pub const SETTLE_FRACTION: f64 = 0.05;

/// Most rows a demand schedule may hold.
pub const MAX_DEMAND_ROWS: usize = 100_000;

/// Each lengthening of a blend multiplies its time by this.
pub const LENGTHENING: f64 = 1.5;

/// Offsets of the next gait's clock tried at a change.
const ALIGNMENT_OFFSETS: usize = 64;

/// One row of a demand schedule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DemandRow {
    /// Time, s.
    pub t_s: f64,
    /// Demanded mean thrust, N.
    #[serde(rename = "thrust_N")]
    pub thrust_n: f64,
}

/// How a schedule is played.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScheduleSettings {
    /// Servo update rate, Hz (> 0).
    pub rate_hz: f64,
    /// Ramp in from rest and out to rest, s (> 0).
    pub ramp_s: f64,
    /// A step's blend time to start from, s (> 0).
    pub transition_s: f64,
    /// The longest a step's blend may be made, s (≥ `transition_s`).
    pub max_transition_s: f64,
}

impl ScheduleSettings {
    /// Checks the settings; errors name the setting.
    pub fn validate(&self) -> Result<(), ExportError> {
        for (key, value) in [("rate_hz", self.rate_hz), ("ramp_s", self.ramp_s), ("transition_s", self.transition_s)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(key, format!("must be a finite number > 0 (got {value})")));
            }
        }
        if !(self.max_transition_s.is_finite() && self.max_transition_s >= self.transition_s) {
            return Err(invalid(
                "max_transition_s",
                format!(
                    "must be a finite number ≥ transition_s = {} (got {})",
                    self.transition_s, self.max_transition_s
                ),
            ));
        }
        Ok(())
    }
}

fn invalid(key: &str, reason: impl Into<String>) -> ExportError {
    ExportError::Invalid { key: key.to_string(), reason: reason.into() }
}

/// Checks a demand schedule: at least one row, finite values, times from 0 and non-decreasing,
/// at most two rows at one time, at most [`MAX_DEMAND_ROWS`] rows. Errors name `schedule` and
/// the row (1-based, the header not counted).
pub fn check_demand(rows: &[DemandRow]) -> Result<(), ExportError> {
    if rows.is_empty() {
        return Err(invalid("schedule", "has no rows (expected t_s,thrust_N rows from t_s = 0)"));
    }
    if rows.len() > MAX_DEMAND_ROWS {
        return Err(invalid("schedule", format!("has {} rows, more than {MAX_DEMAND_ROWS}", rows.len())));
    }
    for (k, row) in rows.iter().enumerate() {
        if !(row.t_s.is_finite() && row.thrust_n.is_finite()) {
            return Err(invalid("schedule", format!("row {}: t_s and thrust_N must be finite numbers", k + 1)));
        }
        if k == 0 && row.t_s != 0.0 {
            return Err(invalid("schedule", format!("row 1: the schedule starts at t_s = 0 (got {})", row.t_s)));
        }
        if k > 0 && row.t_s < rows[k - 1].t_s {
            return Err(invalid(
                "schedule",
                format!(
                    "row {}: t_s = {} is before the row above ({}): times must not decrease",
                    k + 1,
                    row.t_s,
                    rows[k - 1].t_s
                ),
            ));
        }
        if k > 1 && row.t_s == rows[k - 1].t_s && row.t_s == rows[k - 2].t_s {
            return Err(invalid("schedule", format!("row {}: three rows at t_s = {} (a step is two)", k + 1, row.t_s)));
        }
    }
    Ok(())
}

/// Reads a demand schedule from CSV text with the columns `t_s` and `thrust_N` (others are
/// ignored) and checks it ([`check_demand`]); errors name `schedule` and the line.
pub fn read_demand_csv(text: &str) -> Result<Vec<DemandRow>, ExportError> {
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| invalid("schedule", e.to_string()))?.clone();
    let column = |name: &str| {
        header.iter().position(|h| h == name).ok_or_else(|| {
            invalid(
                "schedule",
                format!(
                    "has no `{name}` column (expected the header t_s,thrust_N; got {})",
                    header.iter().collect::<Vec<_>>().join(",")
                ),
            )
        })
    };
    let (t, f) = (column("t_s")?, column("thrust_N")?);
    let mut rows = Vec::new();
    for (k, record) in reader.records().enumerate() {
        if k >= MAX_DEMAND_ROWS {
            return Err(invalid("schedule", format!("has more than {MAX_DEMAND_ROWS} rows")));
        }
        let record = record.map_err(|e| invalid("schedule", format!("row {}: {e}", k + 1)))?;
        let number = |i: usize, name: &str| {
            let cell = record.get(i).unwrap_or("");
            cell.parse::<f64>()
                .map_err(|_| invalid("schedule", format!("row {}: {name} = {cell:?} is not a number", k + 1)))
        };
        rows.push(DemandRow { t_s: number(t, "t_s")?, thrust_n: number(f, "thrust_N")? });
    }
    check_demand(&rows)?;
    Ok(rows)
}

/// A change between two demands.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Transition {
    /// `step`, `ramp`, `ramp-in` (from rest) or `ramp-out` (to rest).
    pub kind: &'static str,
    /// Its start, s.
    pub start_s: f64,
    /// Its blend time as played, s.
    pub duration_s: f64,
    /// The demand before, N (0 at rest).
    #[serde(rename = "from_N")]
    pub from_n: f64,
    /// The demand after, N.
    #[serde(rename = "to_N")]
    pub to_n: f64,
    /// Whether its blend was made longer than asked for the limits to hold.
    pub lengthened: bool,
    /// From its start, when the period-mean thrust stays within [`SETTLE_FRACTION`] of the change
    /// around the new demand until the next change, s (None: it does not before then).
    pub settle_s: Option<f64>,
    /// The new demand's gait index among the levels (None: rest).
    #[serde(skip)]
    to_level: Option<usize>,
    /// The old demand's gait index (None: rest).
    #[serde(skip)]
    from_level: Option<usize>,
}

/// One demanded level and its gait.
#[derive(Clone, Debug, PartialEq)]
pub struct Level {
    /// The demand, N.
    pub demand_n: f64,
    /// Its gait.
    pub gait: Gait,
}

/// The motion of a schedule: levels on their clocks, and the changes between them.
#[derive(Clone, Debug)]
struct ScheduledMotion<'a> {
    levels: &'a [Level],
    clocks: Vec<f64>,
    transitions: Vec<Transition>,
    scratch: Vec<ShapeSample>,
    buffers: [Vec<f64>; 6],
}

impl<'a> ScheduledMotion<'a> {
    fn new(levels: &'a [Level], clocks: Vec<f64>, transitions: Vec<Transition>) -> Self {
        let n = levels.first().map_or(0, |l| l.gait.ray_count());
        Self {
            levels,
            clocks,
            transitions,
            scratch: levels.iter().map(|l| l.gait.scratch()).collect(),
            buffers: std::array::from_fn(|_| vec![0.0; n]),
        }
    }

    /// Level `level`'s `q, q̇, q̈` at `t` into the buffers `first..first + 3` (zero at rest).
    fn level_at(&mut self, level: Option<usize>, t: f64, first: usize) {
        let [a, b, c, d, e, f] = &mut self.buffers;
        let (q, qd, qdd) = if first == 0 { (a, b, c) } else { (d, e, f) };
        match level {
            Some(k) => self.levels[k].gait.motion_at(t + self.clocks[k], &mut self.scratch[k], q, qd, qdd),
            None => {
                q.fill(0.0);
                qd.fill(0.0);
                qdd.fill(0.0);
            }
        }
    }
}

impl Commanded for ScheduledMotion<'_> {
    fn motion_at(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        // The last change started by t decides: inside its blend, the blend; after it, its level.
        let k = self.transitions.partition_point(|c| c.start_s <= t).saturating_sub(1);
        let change = &self.transitions[k];
        let (from, to, start, duration) = (change.from_level, change.to_level, change.start_s, change.duration_s);
        let [r, dr, ddr] = smoothstep((t - start) / duration);
        let (dr, ddr) = (dr / duration, ddr / (duration * duration));
        self.level_at(to, t, 3);
        if r >= 1.0 {
            q.copy_from_slice(&self.buffers[3]);
            qd.copy_from_slice(&self.buffers[4]);
            qdd.copy_from_slice(&self.buffers[5]);
            return;
        }
        self.level_at(from, t, 0);
        let [qa, va, aa, qb, vb, ab] = &self.buffers;
        for i in 0..q.len() {
            q[i] = (1.0 - r) * qa[i] + r * qb[i];
            qd[i] = (1.0 - r) * va[i] + r * vb[i] + dr * (qb[i] - qa[i]);
            qdd[i] = (1.0 - r) * aa[i] + r * ab[i] + 2.0 * dr * (vb[i] - va[i]) + ddr * (qb[i] - qa[i]);
        }
    }
}

/// The demand at `t` (linear between rows, the later row of a step from its time on; 0 after the
/// last row's ramp out starts).
pub fn demand_at(rows: &[DemandRow], t: f64) -> f64 {
    let last = rows[rows.len() - 1];
    if t > last.t_s {
        return 0.0;
    }
    let k = rows.partition_point(|r| r.t_s <= t);
    if k == 0 {
        return rows[0].thrust_n;
    }
    let a = rows[k - 1];
    match rows.get(k) {
        Some(b) if b.t_s > a.t_s => a.thrust_n + (b.thrust_n - a.thrust_n) * (t - a.t_s) / (b.t_s - a.t_s),
        _ => a.thrust_n,
    }
}

/// A played schedule: the table with its two extra columns, the changes as played, the levels.
#[derive(Clone, Debug)]
pub struct ScheduleExport {
    /// The table (radians, the predicted torques and thrust).
    pub table: JointTable,
    /// The columns in export units, then `demand_N` and `mean_thrust_N`.
    pub columns: Vec<(String, Column)>,
    /// Every change as played, in time.
    pub transitions: Vec<Transition>,
    /// What was checked.
    pub checked: LimitsChecked,
    /// The levels (one per distinct demand the schedule holds or ramps between).
    pub levels: Vec<Level>,
    /// The headroom the levels' gaits keep below every limit (one of [`GAIT_HEADROOMS`]).
    pub headroom: f64,
}

/// The JSON document of a played schedule (`finopt export --schedule --format json`).
#[derive(Clone, Debug, Serialize)]
pub struct ScheduleDocument {
    /// The problem's name.
    pub problem: String,
    /// Servo rate, Hz.
    pub rate_hz: f64,
    /// Ramp in and out, s.
    pub ramp_s: f64,
    /// A step's blend time asked for, s.
    pub transition_s: f64,
    /// The longest blend allowed, s.
    pub max_transition_s: f64,
    /// The headroom every level's gait keeps below every limit (a fraction of it).
    pub gait_headroom: f64,
    /// Total duration, s.
    pub duration_s: f64,
    /// `rad`, `deg` or `servo`.
    pub units: String,
    /// The servo encoding, for `servo` units.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub servo: Option<crate::export::ServoDocument>,
    /// Number of rows.
    pub rows: usize,
    /// The demand as given.
    pub demand: Vec<DemandRow>,
    /// Each demanded level and its gait.
    pub levels: Vec<LevelDocument>,
    /// Every change as played.
    pub transitions: Vec<Transition>,
    /// Predicted peak |τ_i| per ray over every row, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: Vec<f64>,
    /// Which limits were checked, and how.
    pub limits_checked: LimitsChecked,
    /// Column name → values, in the CSV's order.
    pub columns: serde_json::Map<String, serde_json::Value>,
}

/// A level in the JSON document.
#[derive(Clone, Debug, Serialize)]
pub struct LevelDocument {
    /// The demand, N.
    #[serde(rename = "demand_N")]
    pub demand_n: f64,
    /// Its gait.
    pub gait: finopt_problems::gait::GaitDocument,
}

impl ScheduleExport {
    /// The JSON document of this export of `demand` for `problem` with `settings` in `units`.
    pub fn document(
        &self,
        problem: &str,
        demand: &[DemandRow],
        settings: &ScheduleSettings,
        units: &Units,
    ) -> ScheduleDocument {
        ScheduleDocument {
            problem: problem.to_string(),
            rate_hz: settings.rate_hz,
            ramp_s: settings.ramp_s,
            transition_s: settings.transition_s,
            max_transition_s: settings.max_transition_s,
            gait_headroom: self.headroom,
            duration_s: self.table.duration_s,
            units: units.name().to_string(),
            servo: crate::export::ServoDocument::of(units),
            rows: self.table.time_s.len(),
            demand: demand.to_vec(),
            levels: self
                .levels
                .iter()
                .map(|l| LevelDocument { demand_n: l.demand_n, gait: l.gait.to_document() })
                .collect(),
            transitions: self.transitions.clone(),
            peak_torque_nm: self.table.peak_torque_nm(),
            limits_checked: self.checked.clone(),
            columns: crate::export::columns_json(&self.columns),
        }
    }
}

/// The levels of a schedule: the demands its rows name, in order of first appearance (with their
/// indices per row), each gait from `gait_for` (its error, the reason a demand has no gait, is
/// reported under `schedule`).
fn levels_of(
    rows: &[DemandRow],
    gait_for: &mut dyn FnMut(f64) -> Result<Gait, String>,
    stop: &AtomicBool,
) -> Result<(Vec<Level>, Vec<usize>), ExportError> {
    let mut levels: Vec<Level> = Vec::new();
    let mut of_row = Vec::with_capacity(rows.len());
    for row in rows {
        let index = match levels.iter().position(|l| l.demand_n == row.thrust_n) {
            Some(k) => k,
            None => {
                check_stop(stop)?;
                let gait = gait_for(row.thrust_n);
                // A solve the stop cut short is not the reason the demand has no gait.
                check_stop(stop)?;
                levels.push(Level { demand_n: row.thrust_n, gait: gait.map_err(|why| invalid("schedule", why))? });
                levels.len() - 1
            }
        };
        of_row.push(index);
    }
    Ok((levels, of_row))
}

/// The clock offset of `next` that brings its angles closest to `current`'s (on its clock) over
/// `[start, start + duration]`.
fn aligned_clock(current: Option<(&Gait, f64)>, next: &Gait, start: f64, duration: f64) -> f64 {
    let Some((current, clock)) = current else { return 0.0 };
    let n = next.ray_count();
    let (mut sa, mut sb) = (current.scratch(), next.scratch());
    let (mut qa, mut qb, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let times: Vec<f64> = (0..32).map(|j| start + duration * j as f64 / 31.0).collect();
    let reference: Vec<Vec<f64>> = times
        .iter()
        .map(|&t| {
            current.motion_at(t + clock, &mut sa, &mut qa, &mut v, &mut a);
            qa.clone()
        })
        .collect();
    let period = 1.0 / next.frequency_hz;
    let misfit = |offset: f64, sb: &mut ShapeSample, qb: &mut Vec<f64>, v: &mut Vec<f64>, a: &mut Vec<f64>| {
        times.iter().zip(&reference).fold(0.0, |sum, (&t, want)| {
            next.motion_at(t + offset, sb, qb, v, a);
            sum + want.iter().zip(qb.iter()).map(|(x, y)| (x - y) * (x - y)).sum::<f64>()
        })
    };
    (0..ALIGNMENT_OFFSETS)
        .map(|k| k as f64 * period / ALIGNMENT_OFFSETS as f64)
        .map(|offset| (offset, misfit(offset, &mut sb, &mut qb, &mut v, &mut a)))
        .fold((0.0, f64::INFINITY), |best, this| if this.1 < best.1 { this } else { best })
        .0
}

/// The changes of a schedule, in time: the ramp in, the demand's steps and ramps, the ramp out
/// (`of_row`: each row's level).
fn changes_of(rows: &[DemandRow], of_row: &[usize], settings: &ScheduleSettings) -> Vec<Transition> {
    let mut changes = vec![Transition {
        kind: "ramp-in",
        start_s: 0.0,
        duration_s: settings.ramp_s,
        from_n: 0.0,
        to_n: rows[0].thrust_n,
        lengthened: false,
        settle_s: None,
        from_level: None,
        to_level: Some(of_row[0]),
    }];
    for k in 1..rows.len() {
        let (a, b) = (rows[k - 1], rows[k]);
        if a.thrust_n == b.thrust_n {
            continue;
        }
        let (kind, duration) = if b.t_s == a.t_s { ("step", settings.transition_s) } else { ("ramp", b.t_s - a.t_s) };
        changes.push(Transition {
            kind,
            start_s: a.t_s,
            duration_s: duration,
            from_n: a.thrust_n,
            to_n: b.thrust_n,
            lengthened: false,
            settle_s: None,
            from_level: Some(of_row[k - 1]),
            to_level: Some(of_row[k]),
        });
    }
    let last = rows[rows.len() - 1];
    changes.push(Transition {
        kind: "ramp-out",
        start_s: last.t_s,
        duration_s: settings.ramp_s,
        from_n: last.thrust_n,
        to_n: 0.0,
        lengthened: false,
        settle_s: None,
        from_level: Some(of_row[rows.len() - 1]),
        to_level: None,
    });
    changes
}

/// The headrooms a schedule's gaits keep below every per-instant limit (fractions of it), tried
/// in turn: entering a gait that holds a limit exactly overshoots it by a little that falls as
/// 1/T³ with the blend time T, and a blend between two gaits that both hold a limit can need
/// more torque mid-blend than either, at any T (eight_ray_fourier 2 → 6 N: 0.16 %). When a
/// change breaks a limit at the longest blend, the levels' gaits are solved again with the
/// next headroom.
pub const GAIT_HEADROOMS: [f64; 5] = [1e-4, 1e-3, 1e-2, 3e-2, 1e-1];

/// Plays `rows` on `fin` within `limits` (see the module docs): each demand's gait from
/// `gait_for(demand, headroom)` (the gait that meets the demand with every limit `headroom`
/// tighter), the table at `settings.rate_hz` in `units`, checked at every instant, with the
/// blends of steps lengthened as needed, and the gaits given the next of [`GAIT_HEADROOMS`]
/// while a change still breaks a limit.
pub fn export_schedule(
    fin: &Fin,
    limits: &finopt_problems::optimization::Limits,
    rows: &[DemandRow],
    gait_for: &mut dyn FnMut(f64, f64) -> Result<Gait, String>,
    settings: ScheduleSettings,
    units: &Units,
) -> Result<ScheduleExport, ExportError> {
    export_schedule_until(fin, limits, rows, gait_for, settings, units, &AtomicBool::new(false))
}

/// [`export_schedule`], stopping with [`ExportError::Interrupted`] soon after `stop` is set (it
/// is looked at after each gait `gait_for` gives, which should watch it too, and every few
/// thousand rows of each table played and checked).
pub fn export_schedule_until(
    fin: &Fin,
    limits: &finopt_problems::optimization::Limits,
    rows: &[DemandRow],
    gait_for: &mut dyn FnMut(f64, f64) -> Result<Gait, String>,
    settings: ScheduleSettings,
    units: &Units,
    stop: &AtomicBool,
) -> Result<ScheduleExport, ExportError> {
    settings.validate()?;
    check_demand(rows)?;
    let mut refusal = None;
    for headroom in GAIT_HEADROOMS {
        let mut gait_at = |demand| gait_for(demand, headroom);
        match play_schedule(fin, limits, rows, &mut gait_at, settings, units, stop) {
            Err(ExportError::BlendBreaksLimit(reason)) => refusal = Some(reason),
            played => return played.map(|export| ScheduleExport { headroom, ..export }),
        }
    }
    Err(ExportError::BlendBreaksLimit(format!(
        "{} (with the gaits {} % below every limit too)",
        refusal.unwrap_or_default(),
        100.0 * GAIT_HEADROOMS[GAIT_HEADROOMS.len() - 1]
    )))
}

/// [`export_schedule`] with one headroom's gaits: a change that breaks a limit at its longest
/// blend is [`ExportError::BlendBreaksLimit`].
#[allow(clippy::too_many_arguments)] // the export's inputs and its stop flag
fn play_schedule(
    fin: &Fin,
    limits: &finopt_problems::optimization::Limits,
    rows: &[DemandRow],
    gait_for: &mut dyn FnMut(f64) -> Result<Gait, String>,
    settings: ScheduleSettings,
    units: &Units,
    stop: &AtomicBool,
) -> Result<ScheduleExport, ExportError> {
    let (levels, of_row) = levels_of(rows, gait_for, stop)?;
    let fastest = levels.iter().map(|l| l.gait.frequency_hz).fold(0.0, f64::max);
    if settings.rate_hz < crate::export::MIN_ROWS_PER_PERIOD * fastest {
        return Err(ExportError::CoarseRate { rate_hz: settings.rate_hz, frequency_hz: fastest });
    }
    let mut changes = changes_of(rows, &of_row, &settings);
    let export_settings =
        ExportSettings { rate_hz: settings.rate_hz, periods: 1, ramp_s: settings.ramp_s, allow_coarse_rate: true };
    let describe =
        |c: &Transition| format!("the {} from {} N to {} N at t = {} s", c.kind, c.from_n, c.to_n, c.start_s);
    // Why the last change made longer was (the refusal says it when it can grow no more).
    let mut lengthened_for: Option<String> = None;
    loop {
        // Every change must end before the next begins.
        for pair in changes.windows(2) {
            if pair[0].start_s + pair[0].duration_s > pair[1].start_s + 1e-12 {
                let why = match (&lengthened_for, pair[0].lengthened) {
                    (Some(violation), true) => format!(" (made longer because {violation})"),
                    _ => String::new(),
                };
                let reason = format!(
                    "{} needs {} s{why} but {} starts {} s after it: give the demand more time between changes",
                    describe(&pair[0]),
                    pair[0].duration_s,
                    describe(&pair[1]),
                    pair[1].start_s - pair[0].start_s
                );
                // Made longer for a limit: gaits with more headroom may need less.
                return Err(match pair[0].lengthened {
                    true => ExportError::BlendBreaksLimit(reason),
                    false => invalid("schedule", reason),
                });
            }
        }
        // The table ends with the ramp out (which may have been lengthened).
        let end = &changes[changes.len() - 1];
        let duration = end.start_s + end.duration_s;
        let exact = duration * settings.rate_hz;
        if !(exact.is_finite() && exact < MAX_ROWS) {
            return Err(ExportError::TooManyRows { rows: exact });
        }
        let row_count = exact.floor() as usize + 1;
        // The clocks: each level's set at the change that first brings it in.
        let mut clocks = vec![0.0; levels.len()];
        let mut clocked = vec![false; levels.len()];
        for change in &changes {
            if let Some(to) = change.to_level
                && !clocked[to]
            {
                let current = change.from_level.map(|k| (&levels[k].gait, clocks[k]));
                clocks[to] = match current {
                    None => crate::export::quiet_join_offset_s(fin, &levels[to].gait, change.duration_s),
                    Some(_) => aligned_clock(current, &levels[to].gait, change.start_s, change.duration_s),
                };
                clocked[to] = true;
            }
        }
        let motion =
            || -> Box<dyn Commanded + '_> { Box::new(ScheduledMotion::new(&levels, clocks.clone(), changes.clone())) };
        let table = sample_table_until(fin, motion().as_mut(), row_count, export_settings, duration, stop)?;
        let checked = check_motion_limits_until(fin, &motion, &table, limits, units, stop);
        match checked {
            Ok(checked) => {
                let mean = trailing_mean(&table, &changes, &levels);
                settle(&mut changes, &table.time_s, &mean, stop)?;
                let mut columns = columns_until(&table, units, stop)?;
                columns.push((
                    "demand_N".into(),
                    Column::Real(table.time_s.iter().map(|&t| demand_at(rows, t)).collect()),
                ));
                columns.push(("mean_thrust_N".into(), Column::Real(mean)));
                crate::export::check_finite(&columns, stop)?;
                let headroom = 0.0;
                return Ok(ScheduleExport { table, columns, transitions: changes, checked, levels, headroom });
            }
            Err(ExportError::Limit(violation)) => {
                let inside = changes.iter().position(|c| {
                    violation.time_s >= c.start_s - 1e-9 && violation.time_s <= c.start_s + c.duration_s + 1e-9
                });
                match inside {
                    Some(k) if changes[k].kind != "ramp" && changes[k].duration_s < settings.max_transition_s => {
                        changes[k].duration_s = (changes[k].duration_s * LENGTHENING).min(settings.max_transition_s);
                        changes[k].lengthened = true;
                        lengthened_for = Some(violation.to_string());
                    }
                    Some(k) => {
                        let why = match changes[k].kind {
                            "ramp" => "in the time the demand gives it (make the ramp longer)".to_string(),
                            _ => format!(
                                "even over {} s (max_transition_s)",
                                settings.max_transition_s.max(changes[k].duration_s)
                            ),
                        };
                        let reason = format!("{} breaks a limit {why}: {violation}", describe(&changes[k]));
                        return Err(ExportError::BlendBreaksLimit(reason));
                    }
                    None => return Err(ExportError::Limit(violation)),
                }
            }
            Err(other) => return Err(other),
        }
    }
}

/// The trailing mean of the table's Fz over one period of the gait being played (the new gait's
/// during a change; at rest, the last gait's), over the rows available at the start.
fn trailing_mean(table: &JointTable, changes: &[Transition], levels: &[Level]) -> Vec<f64> {
    let mut prefix = Vec::with_capacity(table.thrust_n.len() + 1);
    prefix.push(0.0);
    for f in &table.thrust_n {
        prefix.push(prefix[prefix.len() - 1] + f);
    }
    let rate = table.settings.rate_hz;
    table
        .time_s
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let c = changes.partition_point(|c| c.start_s <= t).saturating_sub(1);
            let level = changes[c].to_level.or(changes[c].from_level);
            let period = level.map_or(1.0, |l| 1.0 / levels[l].gait.frequency_hz);
            let window = ((period * rate).round() as usize).clamp(1, k + 1);
            (prefix[k + 1] - prefix[k + 1 - window]) / window as f64
        })
        .collect()
}

/// Each change's settling time from the trailing mean (looking at `stop` at each change).
fn settle(changes: &mut [Transition], times: &[f64], mean: &[f64], stop: &AtomicBool) -> Result<(), ExportError> {
    let ends: Vec<f64> = changes.iter().skip(1).map(|c| c.start_s).chain([f64::INFINITY]).collect();
    for (change, end) in changes.iter_mut().zip(ends) {
        check_stop(stop)?;
        let tolerance = SETTLE_FRACTION * (change.to_n - change.from_n).abs().max(1e-12);
        let window: Vec<usize> = (0..times.len()).filter(|&k| times[k] >= change.start_s && times[k] < end).collect();
        // The first row from which every later row of the window is within the tolerance.
        let mut settled = None;
        for &k in window.iter().rev() {
            if (mean[k] - change.to_n).abs() <= tolerance {
                settled = Some(k);
            } else {
                break;
            }
        }
        change.settle_s = settled.map(|k| times[k] - change.start_s);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::FinParams;
    use finopt_problems::optimization::Limits;

    fn fin() -> Fin {
        Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..FinParams::paper(2) }).unwrap()
    }

    fn rows(pairs: &[(f64, f64)]) -> Vec<DemandRow> {
        pairs.iter().map(|&(t_s, thrust_n)| DemandRow { t_s, thrust_n }).collect()
    }

    /// Gaits of growing amplitude (the demand in N picks 20° + 20° per N), at 2 and 2.5 Hz.
    fn gait_for(demand: f64) -> Result<Gait, String> {
        let frequency = if demand > 0.5 { 2.5 } else { 2.0 };
        Ok(Gait::traveling_sine(2, 20.0 + 20.0 * demand.abs(), 60.0_f64.copysign(demand), frequency).unwrap())
    }

    fn settings() -> ScheduleSettings {
        ScheduleSettings { rate_hz: 200.0, ramp_s: 1.0, transition_s: 0.4, max_transition_s: 4.0 }
    }

    #[test]
    fn the_played_motion_is_c2_and_its_rates_are_the_derivatives_of_its_angles() {
        let demand = rows(&[(0.0, 0.2), (2.0, 0.2), (2.0, 0.8), (4.0, 0.8), (5.0, -0.4), (7.0, -0.4)]);
        let export =
            export_schedule(&fin(), &Limits::default(), &demand, &mut |d, _| gait_for(d), settings(), &Units::Rad)
                .unwrap();
        let levels = export.levels.clone();
        let mut motion = ScheduledMotion::new(&levels, export_clocks(&export), export.transitions.clone());
        let n = 2;
        let (mut q, mut v, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut at = |t: f64| {
            motion.motion_at(t, &mut q, &mut v, &mut a);
            (q.clone(), v.clone(), a.clone())
        };
        // Continuity of q, q̇, q̈ across every start and end of a change.
        let h = 1e-7;
        for change in &export.transitions {
            for join in [change.start_s, change.start_s + change.duration_s] {
                let (left, right) = (at(join - h), at(join + h));
                for i in 0..n {
                    assert!((left.0[i] - right.0[i]).abs() < 1e-5, "q{i} jumps at {join}");
                    assert!((left.1[i] - right.1[i]).abs() < 1e-4, "q̇{i} jumps at {join}");
                    assert!((left.2[i] - right.2[i]).abs() < 1e-2, "q̈{i} jumps at {join}");
                }
            }
        }
        // Inside blends and holds, q̇ and q̈ are the central differences of q and q̇.
        let h = 1e-5;
        for t in [0.37, 2.13, 2.29, 3.1, 4.4, 4.77, 6.2, 7.5] {
            let (now, plus, minus) = (at(t), at(t + h), at(t - h));
            for i in 0..n {
                assert!(((plus.0[i] - minus.0[i]) / (2.0 * h) - now.1[i]).abs() < 1e-5, "q̇{i} at {t}");
                assert!(((plus.1[i] - minus.1[i]) / (2.0 * h) - now.2[i]).abs() < 1e-3, "q̈{i} at {t}");
            }
        }
        // The table starts and ends at rest, and its columns end with the demand and the mean.
        let names: Vec<&str> = export.columns.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(&names[names.len() - 2..], ["demand_N", "mean_thrust_N"]);
        assert!(export.table.angles_rad.iter().all(|q| q[0] == 0.0 && q.last().unwrap().abs() < 1e-12));
    }

    /// The clocks the export played its levels on (recomputed the way it sets them).
    fn export_clocks(export: &ScheduleExport) -> Vec<f64> {
        let levels = &export.levels;
        let mut clocks = vec![0.0; levels.len()];
        let mut clocked = vec![false; levels.len()];
        for change in &export.transitions {
            if let Some(to) = change.to_level
                && !clocked[to]
            {
                let current = change.from_level.map(|k| (&levels[k].gait, clocks[k]));
                clocks[to] = match current {
                    None => crate::export::quiet_join_offset_s(&fin(), &levels[to].gait, change.duration_s),
                    Some(_) => aligned_clock(current, &levels[to].gait, change.start_s, change.duration_s),
                };
                clocked[to] = true;
            }
        }
        clocks
    }

    #[test]
    fn a_step_that_breaks_a_limit_is_blended_longer_until_it_holds() {
        // A torque limit the steady gaits hold with some margin but a 0.01 s blend does not.
        let demand = rows(&[(0.0, 0.2), (2.0, 0.2), (2.0, 0.8), (8.0, 0.8)]);
        let steady_peak = |d: f64| {
            let settings = ExportSettings { rate_hz: 200.0, periods: 4, ramp_s: 0.0, allow_coarse_rate: false };
            crate::export::build_table(&fin(), &gait_for(d).unwrap(), settings).unwrap().peak_torque_nm()
        };
        let peak: Vec<f64> = (0..2).map(|i| steady_peak(0.2)[i].max(steady_peak(0.8)[i]) * 1.02).collect();
        let limits = Limits { torque_nm: Some(peak), ..Limits::default() };
        let quick = ScheduleSettings { transition_s: 0.01, ..settings() };
        match export_schedule(&fin(), &limits, &demand, &mut |d, _| gait_for(d), quick, &Units::Rad) {
            Ok(export) => {
                let step = &export.transitions[1];
                assert_eq!(step.kind, "step");
                assert!(step.lengthened && step.duration_s > 0.01, "{step:?}");
            }
            Err(e) => panic!("the blend should have been lengthened: {e}"),
        }
        // With no room to lengthen, the refusal names the change (after every headroom).
        let cramped = ScheduleSettings { transition_s: 0.01, max_transition_s: 0.01, ..settings() };
        let error =
            export_schedule(&fin(), &limits, &demand, &mut |d, _| gait_for(d), cramped, &Units::Rad).unwrap_err();
        assert!(error.to_string().contains("the step from 0.2 N to 0.8 N at t = 2 s breaks a limit"), "{error}");
        assert!(error.to_string().contains("with the gaits 10 % below every limit too"), "{error}");
        // (That gaits with more headroom let a step hold that the first ones cannot is checked
        // end to end on eight_ray_fourier, tests/cli_map.rs.)
    }

    #[test]
    fn a_schedule_whose_stop_is_set_is_interrupted_and_one_never_set_is_the_plain_one() {
        let demand = rows(&[(0.0, 0.2), (2.0, 0.2), (2.0, 0.8), (4.0, 0.8)]);
        let limits = Limits { torque_nm: Some(vec![10.0, 10.0]), ..Limits::default() };
        let play = |stop: &AtomicBool, gait_for: &mut dyn FnMut(f64, f64) -> Result<Gait, String>| {
            export_schedule_until(&fin(), &limits, &demand, gait_for, settings(), &Units::Rad, stop)
        };
        let set = AtomicBool::new(true);
        assert_eq!(play(&set, &mut |d, _| gait_for(d)).unwrap_err(), ExportError::Interrupted);
        // A stop set while a gait is solved (its solve cut short) interrupts, not refuses.
        let during = AtomicBool::new(false);
        let mut stopping = |_: f64, _: f64| {
            during.store(true, std::sync::atomic::Ordering::Relaxed);
            Err("stopped".to_string())
        };
        assert_eq!(play(&during, &mut stopping).unwrap_err(), ExportError::Interrupted);
        let never = AtomicBool::new(false);
        let until = play(&never, &mut |d, _| gait_for(d)).unwrap();
        let plain =
            export_schedule(&fin(), &limits, &demand, &mut |d, _| gait_for(d), settings(), &Units::Rad).unwrap();
        assert_eq!(until.table, plain.table);
        assert_eq!(until.columns, plain.columns);
        assert_eq!(until.transitions, plain.transitions);
        assert_eq!((until.checked, until.headroom), (plain.checked, plain.headroom));
    }

    #[test]
    fn bad_schedules_are_refused_by_row() {
        for (pairs, expected) in [
            (vec![], "has no rows"),
            (vec![(1.0, 0.2)], "row 1: the schedule starts at t_s = 0"),
            (vec![(0.0, 0.2), (2.0, 0.3), (1.0, 0.3)], "row 3: t_s = 1 is before the row above"),
            (vec![(0.0, 0.2), (1.0, f64::NAN)], "row 2: t_s and thrust_N must be finite numbers"),
            (vec![(0.0, 0.2), (1.0, 0.3), (1.0, 0.4), (1.0, 0.5)], "row 4: three rows at t_s = 1"),
        ] {
            let error = check_demand(&rows(&pairs)).unwrap_err().to_string();
            assert!(error.contains(expected), "{error}");
        }
        assert!(read_demand_csv("time,F\n0,1\n").unwrap_err().to_string().contains("no `t_s` column"));
        assert!(read_demand_csv("t_s,thrust_N\n0,abc\n").unwrap_err().to_string().contains("\"abc\" is not a number"));
        let parsed = read_demand_csv("t_s,thrust_N\n# a comment\n0,0.5\n2,0.5\n").unwrap();
        assert_eq!(parsed, rows(&[(0.0, 0.5), (2.0, 0.5)]));
        // Too little time between changes for a blend.
        let demand = rows(&[(0.0, 0.2), (2.0, 0.2), (2.0, 0.8), (2.1, 0.3)]);
        let error =
            export_schedule(&fin(), &Limits::default(), &demand, &mut |d, _| gait_for(d), settings(), &Units::Rad)
                .unwrap_err();
        assert!(error.to_string().contains("give the demand more time between changes"), "{error}");
    }

    #[test]
    fn the_demand_ramps_between_rows_and_steps_at_a_repeated_time() {
        let demand = rows(&[(0.0, 1.0), (2.0, 3.0), (2.0, 5.0), (4.0, 5.0)]);
        assert_eq!(demand_at(&demand, 1.0), 2.0);
        assert_eq!(demand_at(&demand, 2.0), 5.0);
        assert_eq!(demand_at(&demand, 3.0), 5.0);
        assert_eq!(demand_at(&demand, 4.5), 0.0, "at rest after the schedule");
    }
}
