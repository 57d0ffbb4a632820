//! Replaying a measured run through the model (paper Section V-B): parse a logged run (time,
//! ray angles, optionally measured thrust and current), low-pass it with a zero-phase
//! Butterworth filter, differentiate the angles, run the inverse dynamics with the surge joint
//! clamped on the measured motion, and fit the drag coefficient C_n to the measured thrust.
//!
//! - Log format: a CSV with a header line naming the columns, in any order: `t_s`, one angle
//!   column per ray `q1_rad..qN_rad` (or `q1_deg..qN_deg`), optionally `Fz_N` (measured thrust)
//!   and `current_A`. Other columns are ignored; blank lines and lines starting with `#` are
//!   skipped. Line numbers in errors count every line of the file, the header is line 1.
//! - Filter: a digital Butterworth low-pass of order K designed by the bilinear transform with
//!   pre-warped cutoff, as cascaded second-order sections (one first-order section for odd K),
//!   applied forward and backward ([`Butterworth::filtfilt`]): zero phase, gain |H(f)|², i.e.
//!   1/2 at the cutoff. The signal is padded at both ends by its odd reflection
//!   ([`Butterworth::pad_len`] samples), and each pass starts from the steady state of its first
//!   sample, so there are no edge transients.
//! - Derivatives: central differences of the filtered angles (second-order one-sided at the
//!   ends), on the mean sampling interval.
//! - Fit: the drag force is linear in C_n (eq. 11), so with `p(t)` the predicted drag thrust at
//!   C_n = 1, `a(t)` the added mass's thrust at the fin's C_a (from the filtered accelerations)
//!   and `m(t)` the filtered measured thrust, the least-squares `C_n = Σ (m − a) p / Σ p²`. The
//!   drag's torques scale by C_n too; the added mass's, membrane and rigid torques do not depend
//!   on it.

use crate::gait_choice::TravelingSine;
use crate::motion::{Player, RampedGait, play_clamped};
use finopt_model::{Fin, FinParams};
use finopt_numerics::{Butterworth, FilterError, derivative, fit_scale, second_derivative};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// Why a log could not be replayed. Messages name the line and column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The log has no header line.
    #[error("the log is empty (expected a header line `t_s,q1_rad,...`)")]
    Empty,
    /// A required column is missing, duplicated or inconsistent.
    #[error("line 1 (header): {reason}")]
    Header {
        /// What is wrong with the header.
        reason: String,
    },
    /// A field is missing, not a number or not finite.
    #[error("line {line}, column `{column}`: {reason}")]
    Field {
        /// 1-based line of the file.
        line: usize,
        /// The column's name.
        column: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// A row has the wrong number of fields.
    #[error("line {line}: {found} fields, the header has {expected}")]
    FieldCount {
        /// 1-based line of the file.
        line: usize,
        /// Fields on the line.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// Time does not increase strictly.
    #[error(
        "line {line}, column `t_s`: time is not increasing ({time_s} s after {previous_s} s on line {previous_line})"
    )]
    NonMonotonicTime {
        /// 1-based line of the offending sample.
        line: usize,
        /// Its time, s.
        time_s: f64,
        /// 1-based line of the sample before it.
        previous_line: usize,
        /// The time before, s.
        previous_s: f64,
    },
    /// The sampling interval varies by more than the tolerance.
    #[error(
        "line {line}, column `t_s`: non-uniform sampling: interval {interval_s} s from line {previous_line}, the mean \
         interval is {mean_interval_s} s (tolerance ±{tolerance_percent}%); resample the log uniformly"
    )]
    NonUniformSampling {
        /// 1-based line of the sample ending the interval.
        line: usize,
        /// 1-based line of the sample starting it.
        previous_line: usize,
        /// The interval, s.
        interval_s: f64,
        /// The mean interval, s.
        mean_interval_s: f64,
        /// The tolerance, percent of the mean interval.
        tolerance_percent: f64,
    },
    /// A replay setting is invalid.
    #[error("{key}: {reason}")]
    Settings {
        /// The setting, e.g. `sampling_tolerance`.
        key: String,
        /// Why it was rejected.
        reason: String,
    },
    /// The filter cannot be designed or applied (cutoff ≥ Nyquist, too few samples, ...).
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// The log's ray count differs from the fin's.
    #[error("line 1 (header): the log has {} (q1..q{log}), the fin has {fin}", if *log == 1 { "1 ray".to_string() } else { format!("{log} rays") })]
    RayCount {
        /// Rays in the log.
        log: usize,
        /// Rays of the fin.
        fin: usize,
    },
    /// The model rejected the fin.
    #[error("fin: {0}")]
    Model(String),
    /// The thrust cannot be fitted (the predicted thrust is zero throughout).
    #[error("cannot fit the drag coefficient: the predicted thrust is zero at every sample (no ray motion?)")]
    Degenerate,
    /// The fit exists but says nothing physical (R² undefined, C_n outside its plausible range).
    #[error("cannot fit the drag coefficient: {reason}")]
    Implausible {
        /// Why the fit was refused.
        reason: String,
    },
    /// A logged value is outside any physical sense.
    #[error("line {line}, column `{column}`: {reason}")]
    ImplausibleValue {
        /// 1-based line of the value.
        line: usize,
        /// The column's name.
        column: String,
        /// Why it was refused, with the plausible range.
        reason: String,
    },
}

/// Unit of the angle columns of a log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AngleUnit {
    /// `q{i}_rad`.
    Rad,
    /// `q{i}_deg`.
    Deg,
}

/// Unit of a log's angle columns as read: [`AngleUnit`]s, or servo counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LogUnit {
    Rad,
    Deg,
    Counts,
}

/// A measured (or synthetic) run, as read from a log; angles in radians.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeasuredRun {
    /// Sample times, s, strictly increasing and uniform within the tolerance.
    pub time_s: Vec<f64>,
    /// Ray angles, rad: `angles_rad[i][j]` is ray i at sample j.
    pub angles_rad: Vec<Vec<f64>>,
    /// Measured thrust Fz per sample, N, if logged.
    pub thrust_n: Option<Vec<f64>>,
    /// Measured current per sample, A, if logged (carried along, not used by the model).
    pub current_a: Option<Vec<f64>>,
    /// 1-based file line of each sample (for error messages).
    pub lines: Vec<usize>,
}

impl MeasuredRun {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.angles_rad.len()
    }

    /// Mean sampling interval, s (0 with fewer than 2 samples).
    pub fn mean_interval_s(&self) -> f64 {
        let n = self.len();
        if n < 2 { 0.0 } else { (self.time_s[n - 1] - self.time_s[0]) / (n - 1) as f64 }
    }

    /// The run as a log CSV (`t_s,q1_<unit>..,Fz_N,current_A`), numbers in shortest exact form.
    pub fn to_csv(&self, unit: AngleUnit) -> String {
        let suffix = match unit {
            AngleUnit::Rad => "rad",
            AngleUnit::Deg => "deg",
        };
        let mut header = vec!["t_s".to_string()];
        header.extend((1..=self.ray_count()).map(|i| format!("q{i}_{suffix}")));
        if self.thrust_n.is_some() {
            header.push("Fz_N".to_string());
        }
        if self.current_a.is_some() {
            header.push("current_A".to_string());
        }
        let rows = (0..self.len()).map(|j| {
            let angles = self
                .angles_rad
                .iter()
                .map(move |ray| if unit == AngleUnit::Deg { ray[j].to_degrees() } else { ray[j] });
            let extra = [&self.thrust_n, &self.current_a].into_iter().flatten().map(move |column| column[j]);
            std::iter::once(self.time_s[j]).chain(angles).chain(extra).map(|v| v.to_string())
        });
        crate::csv_text(&header, rows)
    }
}

/// The largest ray angle a log may hold, rad: a full turn (a fin ray swings well within ±90°).
pub const MAX_RAY_ANGLE_RAD: f64 = std::f64::consts::TAU;

/// The largest thrust a log may hold, N: far beyond any fin rig's load cell.
pub const MAX_THRUST_N: f64 = 1e6;

/// More samples than any log holds (a year at 30 kHz is 1e12): bounds sample counts derived
/// from the cutoff.
const MAX_LOG_SAMPLES: f64 = 1e15;

/// The plausible range of a fitted drag coefficient C_n (a flat plate's is about 1–3).
pub const PLAUSIBLE_DRAG_COEFFICIENT: std::ops::RangeInclusive<f64> = 1e-3..=100.0;

/// Relative tolerance on each sampling interval against the mean, by default.
pub const DEFAULT_SAMPLING_TOLERANCE: f64 = 0.1;

/// Parses a log (see the module docs), checking time and sampling.
///
/// `sampling_tolerance` is the largest relative deviation of one interval from the mean
/// interval (e.g. [`DEFAULT_SAMPLING_TOLERANCE`]).
pub fn parse_log(text: &str, sampling_tolerance: f64) -> Result<MeasuredRun, ReplayError> {
    parse_log_with_servo(text, sampling_tolerance, None)
}

/// Refuses an angle column `qK_…` beyond the rays `q1..qN` found (a gap: `q1`, `q3`).
fn refuse_detached_angles(names: &[String], n_rays: usize) -> Result<(), ReplayError> {
    match names.iter().find(|n| {
        let Some(rest) = n.strip_prefix('q') else { return false };
        let digits = rest.split('_').next().unwrap_or("");
        (rest.ends_with("_rad") || rest.ends_with("_deg") || rest.ends_with("_counts"))
            && digits.parse::<usize>().is_ok_and(|i| i > n_rays + 1 || i == 0)
    }) {
        Some(extra) => Err(ReplayError::Header {
            reason: format!("column `{extra}` without the rays before it (found q1..q{n_rays} only)"),
        }),
        None => Ok(()),
    }
}

/// The angle columns `q1..qN` of a log's header, all in one unit (`_rad`, `_deg` or `_counts`),
/// and that unit.
fn angle_columns(find: &dyn Fn(&str) -> Option<usize>, names: &[String]) -> Result<(Vec<usize>, LogUnit), ReplayError> {
    let mut angle_cols = Vec::new();
    let mut unit = None;
    for i in 1.. {
        let given: Vec<(usize, LogUnit)> = [
            (find(&format!("q{i}_rad")), LogUnit::Rad),
            (find(&format!("q{i}_deg")), LogUnit::Deg),
            (find(&format!("q{i}_counts")), LogUnit::Counts),
        ]
        .into_iter()
        .filter_map(|(col, unit)| col.map(|c| (c, unit)))
        .collect();
        let (col, this_unit) = match given[..] {
            [] => break,
            [one] => one,
            _ => {
                let names: Vec<String> = given.iter().map(|(c, _)| format!("`{}`", names[*c])).collect();
                return Err(ReplayError::Header { reason: format!("both {} are given", names.join(" and ")) });
            }
        };
        if unit.is_some_and(|u| u != this_unit) {
            return Err(ReplayError::Header {
                reason: format!(
                    "angle columns mix units (`q{i}_...` differs from `q1_...`): use all _rad, all _deg or all _counts"
                ),
            });
        }
        unit = Some(this_unit);
        angle_cols.push(col);
    }
    let unit = unit.ok_or_else(|| ReplayError::Header {
        reason: format!(
            "missing angle columns `q1_rad`..`qN_rad`, `q1_deg`..`qN_deg` or `q1_counts`..`qN_counts` (found: {})",
            finopt_problems::error::shorten(&names.join(", "))
        ),
    })?;
    Ok((angle_cols, unit))
}

/// [`parse_log`], also reading servo position counts `q1_counts..qN_counts` (an `export
/// --units servo` table) through `servo`: `q = (count − centre)·range/counts / direction`.
pub fn parse_log_with_servo(
    text: &str,
    sampling_tolerance: f64,
    servo: Option<&crate::table::ServoSettings>,
) -> Result<MeasuredRun, ReplayError> {
    // A byte-order mark (spreadsheet exports) is not part of the first column's name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(k, l)| (k + 1, l.trim())).filter(|(_, l)| !l.is_empty());
    let (_, header) = lines.find(|(_, l)| !l.starts_with('#')).ok_or(ReplayError::Empty)?;
    let names: Vec<String> = header.split(',').map(|s| s.trim().trim_matches('"').to_string()).collect();
    let mut columns: std::collections::HashMap<&str, usize> = std::collections::HashMap::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        if !name.is_empty() && columns.insert(name.as_str(), k).is_some() {
            return Err(ReplayError::Header {
                reason: format!("column `{}` appears twice", finopt_problems::error::shorten(name)),
            });
        }
    }
    let find = |name: &str| columns.get(name).copied();
    let time_col = find("t_s").ok_or_else(|| ReplayError::Header {
        reason: format!("missing column `t_s` (found: {})", finopt_problems::error::shorten(&names.join(", "))),
    })?;
    // Angle columns: q1..qN, all in one unit.
    let (angle_cols, unit) = angle_columns(&find, &names)?;
    let n_rays = angle_cols.len();
    let servo = match (unit, servo) {
        (LogUnit::Counts, None) => {
            return Err(ReplayError::Header {
                reason: "servo counts (`q1_counts`…) need the servo settings (counts, range, centre, direction)".into(),
            });
        }
        (LogUnit::Counts, Some(servo)) => {
            servo.validate(n_rays).map_err(|e| ReplayError::Header { reason: e.to_string() })?;
            Some(servo)
        }
        _ => None,
    };
    refuse_detached_angles(&names, n_rays)?;
    let thrust_col = find("Fz_N");
    let current_col = find("current_A");

    let mut run = MeasuredRun {
        angles_rad: vec![Vec::new(); n_rays],
        thrust_n: thrust_col.map(|_| Vec::new()),
        current_a: current_col.map(|_| Vec::new()),
        ..MeasuredRun::default()
    };
    for (line, text) in lines {
        if text.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(ReplayError::FieldCount { line, found: fields.len(), expected: names.len() });
        }
        let value = |col: usize| -> Result<f64, ReplayError> {
            crate::finite_field(fields[col]).map_err(|reason| ReplayError::Field {
                line,
                column: names[col].clone(),
                reason,
            })
        };
        let t = value(time_col)?;
        if let (Some(&previous_s), Some(&previous_line)) = (run.time_s.last(), run.lines.last())
            && t <= previous_s
        {
            return Err(ReplayError::NonMonotonicTime { line, time_s: t, previous_line, previous_s });
        }
        run.time_s.push(t);
        run.lines.push(line);
        for (ray, &col) in angle_cols.iter().enumerate() {
            let v = value(col)?;
            let rad = match (unit, servo) {
                (LogUnit::Rad, _) => v,
                (LogUnit::Deg, _) => v.to_radians(),
                (LogUnit::Counts, Some(servo)) => servo.angle_rad(ray, v),
                (LogUnit::Counts, None) => unreachable!("counts need the servo settings (checked above)"),
            };
            if rad.abs() > MAX_RAY_ANGLE_RAD {
                return Err(ReplayError::ImplausibleValue {
                    line,
                    column: names[col].clone(),
                    reason: match unit {
                        LogUnit::Rad => format!(
                            "{v} is beyond a full turn (|q| ≤ {MAX_RAY_ANGLE_RAD:.4} rad = 360°): degrees in a _rad column?"
                        ),
                        LogUnit::Deg => format!("{v}° is beyond a full turn (|q| ≤ 360°)"),
                        LogUnit::Counts => format!(
                            "{v} counts is beyond a full turn (|q| ≤ 360°) with these servo settings: check \
                             --servo-counts, --servo-range-deg and --servo-centre"
                        ),
                    },
                });
            }
            run.angles_rad[ray].push(rad);
        }
        if let (Some(col), Some(thrust)) = (thrust_col, run.thrust_n.as_mut()) {
            let v = value(col)?;
            if v.abs() > MAX_THRUST_N {
                return Err(ReplayError::ImplausibleValue {
                    line,
                    column: names[col].clone(),
                    reason: format!(
                        "{} N is beyond any fin's thrust (|Fz| ≤ {MAX_THRUST_N:e} N)",
                        finopt_problems::error::compact_number(v)
                    ),
                });
            }
            thrust.push(v);
        }
        if let (Some(col), Some(current)) = (current_col, run.current_a.as_mut()) {
            current.push(value(col)?);
        }
    }
    check_sampling(&run, sampling_tolerance)?;
    Ok(run)
}

/// Checks that every sampling interval is within `tolerance` (relative) of the mean interval.
pub fn check_sampling(run: &MeasuredRun, tolerance: f64) -> Result<(), ReplayError> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(ReplayError::Settings {
            key: "sampling_tolerance".to_string(),
            reason: format!("must be a finite number > 0 (got {tolerance})"),
        });
    }
    let mean = run.mean_interval_s();
    for j in 1..run.len() {
        let dt = run.time_s[j] - run.time_s[j - 1];
        if dt <= 0.0 {
            return Err(ReplayError::NonMonotonicTime {
                line: run.lines.get(j).copied().unwrap_or(j + 2),
                time_s: run.time_s[j],
                previous_line: run.lines.get(j - 1).copied().unwrap_or(j + 1),
                previous_s: run.time_s[j - 1],
            });
        }
        if (dt - mean).abs() > tolerance * mean {
            return Err(ReplayError::NonUniformSampling {
                line: run.lines.get(j).copied().unwrap_or(j + 2),
                previous_line: run.lines.get(j - 1).copied().unwrap_or(j + 1),
                interval_s: dt,
                mean_interval_s: mean,
                tolerance_percent: tolerance * 100.0,
            });
        }
    }
    Ok(())
}

/// Settings of a replay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplaySettings {
    /// Low-pass cutoff, Hz (< the log's Nyquist frequency).
    pub cutoff_hz: f64,
    /// Butterworth order (≥ 1).
    pub order: usize,
}

impl Default for ReplaySettings {
    fn default() -> Self {
        Self { cutoff_hz: 10.0, order: 4 }
    }
}

/// The least-squares drag coefficient and how well it fits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DragFit {
    /// Fitted C_n = Σ m p / Σ p².
    pub drag_coefficient: f64,
    /// Coefficient of determination `1 − SS_res / SS_tot` of the measured thrust.
    pub r_squared: f64,
    /// Root-mean-square residual, N.
    pub rmse_n: f64,
    /// Mean filtered measured thrust, N.
    pub mean_thrust_measured_n: f64,
    /// Mean predicted thrust at the fitted C_n, N.
    pub mean_thrust_predicted_n: f64,
}

/// Least-squares fit of `measured ≈ C p`; `None` if `p` is zero throughout.
pub fn fit_drag(measured: &[f64], unit_prediction: &[f64]) -> Option<DragFit> {
    let fit = fit_scale(measured, unit_prediction)?;
    Some(DragFit {
        drag_coefficient: fit.scale,
        r_squared: fit.r_squared,
        rmse_n: fit.rmse,
        mean_thrust_measured_n: fit.mean_observed,
        mean_thrust_predicted_n: fit.mean_fitted,
    })
}

/// A replayed run: the filtered motion, the model's predictions and the fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Filtered angles, rad, `[ray][sample]`.
    pub angles_rad: Vec<Vec<f64>>,
    /// Rates of the filtered angles, rad/s.
    pub rates_rad_s: Vec<Vec<f64>>,
    /// Accelerations of the filtered angles, rad/s².
    pub accelerations_rad_s2: Vec<Vec<f64>>,
    /// Filtered measured thrust, N, if logged.
    pub thrust_measured_n: Option<Vec<f64>>,
    /// Predicted drag thrust Fz at C_n = 1 (without the added mass), N.
    pub thrust_per_unit_drag_n: Vec<f64>,
    /// The C_n of the predictions: the fitted one if thrust was logged, else the problem's.
    pub drag_coefficient: f64,
    /// Predicted thrust Fz at [`Replay::drag_coefficient`], N.
    pub thrust_predicted_n: Vec<f64>,
    /// Predicted actuator torques τ_i at [`Replay::drag_coefficient`], N m, `[ray][sample]`.
    pub torque_nm: Vec<Vec<f64>>,
    /// The fit, if thrust was logged.
    pub fit: Option<DragFit>,
    /// The filter used.
    pub filter: Butterworth,
}

impl Replay {
    /// Mean predicted thrust, N.
    pub fn mean_thrust_predicted_n(&self) -> f64 {
        self.thrust_predicted_n.iter().sum::<f64>() / self.time_s.len() as f64
    }

    /// Duration from the first to the last sample, s.
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// The predictions' CSV header:
    /// `t_s,q1_rad..qN_rad,qd1_rad_s..qdN_rad_s,[Fz_measured_N,]Fz_predicted_N,tau1_Nm..tauN_Nm`.
    pub fn csv_header(&self) -> Vec<String> {
        let n_rays = self.angles_rad.len();
        let mut header = vec!["t_s".to_string()];
        header.extend((1..=n_rays).map(|i| format!("q{i}_rad")));
        header.extend((1..=n_rays).map(|i| format!("qd{i}_rad_s")));
        if self.thrust_measured_n.is_some() {
            header.push("Fz_measured_N".to_string());
        }
        header.push("Fz_predicted_N".to_string());
        header.extend((1..=n_rays).map(|i| format!("tau{i}_Nm")));
        header
    }

    /// The CSV values of sample `j`, in the order of [`Replay::csv_header`].
    pub fn csv_row(&self, j: usize) -> Vec<f64> {
        let mut row = vec![self.time_s[j]];
        row.extend(self.angles_rad.iter().map(|q| q[j]));
        row.extend(self.rates_rad_s.iter().map(|q| q[j]));
        if let Some(m) = &self.thrust_measured_n {
            row.push(m[j]);
        }
        row.push(self.thrust_predicted_n[j] + 0.0);
        row.extend(self.torque_nm.iter().map(|t| t[j]));
        row
    }
}

/// The JSON summary of a replay (`replay --json`): the fit and the filter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// The log's path as given.
    pub log: String,
    /// The problem's name.
    pub problem: String,
    /// Whether C_n was fitted (the log has measured thrust).
    pub fitted: bool,
    /// The C_n of the predictions.
    pub drag_coefficient: f64,
    /// R² of the fit (null without a fit or when undefined).
    pub r_squared: Option<f64>,
    /// RMSE of the fit, N.
    #[serde(rename = "rmse_N")]
    pub rmse_n: Option<f64>,
    /// Mean filtered measured thrust, N.
    #[serde(rename = "mean_thrust_measured_N")]
    pub mean_thrust_measured_n: Option<f64>,
    /// Mean predicted thrust, N.
    #[serde(rename = "mean_thrust_predicted_N")]
    pub mean_thrust_predicted_n: f64,
    /// Filter cutoff, Hz.
    pub cutoff_hz: f64,
    /// Filter order.
    pub order: usize,
    /// Number of samples.
    pub samples: usize,
    /// Duration, s.
    pub duration_s: f64,
}

impl ReplaySummary {
    /// The summary of `result`, the replay of `log` on problem `problem`.
    pub fn new(result: &Replay, problem: &str, log: &str) -> Self {
        let fit = result.fit;
        Self {
            log: log.to_string(),
            problem: problem.to_string(),
            fitted: fit.is_some(),
            drag_coefficient: result.drag_coefficient,
            r_squared: fit.map(|f| f.r_squared).filter(|v| v.is_finite()),
            rmse_n: fit.map(|f| f.rmse_n),
            mean_thrust_measured_n: fit.map(|f| f.mean_thrust_measured_n),
            mean_thrust_predicted_n: fit.map_or(result.mean_thrust_predicted_n(), |f| f.mean_thrust_predicted_n),
            cutoff_hz: result.filter.cutoff_hz(),
            order: result.filter.order(),
            samples: result.time_s.len(),
            duration_s: result.duration_s(),
        }
    }
}

/// A log's angles low-passed (zero phase) and differentiated, with the filter used.
#[derive(Clone, Debug, PartialEq)]
pub struct FilteredMotion {
    /// Filtered angles, rad, `[ray][sample]`.
    pub angles_rad: Vec<Vec<f64>>,
    /// Their rates, rad/s.
    pub rates_rad_s: Vec<Vec<f64>>,
    /// Their accelerations, rad/s².
    pub accelerations_rad_s2: Vec<Vec<f64>>,
    /// The filter (apply it to the measured series too, so that they stay in phase).
    pub filter: Butterworth,
}

/// Filters a run's angles with the Butterworth low-pass of `settings` (forward and backward)
/// and differentiates them on the mean sampling interval; refuses a cutoff at or above Nyquist,
/// one that would average the whole run away, and runs too short for the filter.
pub fn filtered_motion(run: &MeasuredRun, settings: ReplaySettings) -> Result<FilteredMotion, ReplayError> {
    if run.len() < 2 {
        return Err(FilterError::TooFewSamples {
            found: run.len(),
            needed: 4.max(3 * (settings.order + 1) + 1),
            order: settings.order,
            cutoff_hz: settings.cutoff_hz,
        }
        .into());
    }
    let dt = run.mean_interval_s();
    let filter = Butterworth::low_pass(settings.order, settings.cutoff_hz, 1.0 / dt)?;
    // The filter's padding is a period of the cutoff, fs/fc samples; a cutoff so low that no log
    // could be that long is refused here, before that count is taken.
    if 1.0 / (dt * settings.cutoff_hz) > MAX_LOG_SAMPLES {
        let duration_s = run.time_s[run.len() - 1] - run.time_s[0];
        return Err(ReplayError::Settings {
            key: "cutoff_hz".into(),
            reason: format!(
                "{} Hz is far below 1/(the log's duration {} s) = {} Hz: the filter would average the whole run away",
                finopt_problems::error::compact_number(settings.cutoff_hz),
                finopt_numerics::display::sig(duration_s, 4),
                finopt_numerics::display::sig(1.0 / duration_s, 4)
            ),
        });
    }
    if run.len() < filter.min_samples() {
        return Err(FilterError::TooFewSamples {
            found: run.len(),
            needed: filter.min_samples(),
            order: settings.order,
            cutoff_hz: settings.cutoff_hz,
        }
        .into());
    }
    let angles: Vec<Vec<f64>> = run.angles_rad.iter().map(|q| filter.filtfilt(q)).collect::<Result<_, _>>()?;
    let rates: Vec<Vec<f64>> = angles.iter().map(|q| derivative(q, dt)).collect();
    let accelerations: Vec<Vec<f64>> = angles.iter().map(|q| second_derivative(q, dt)).collect();
    Ok(FilteredMotion { angles_rad: angles, rates_rad_s: rates, accelerations_rad_s2: accelerations, filter })
}

/// Replays `run` through the fin of `fin`: filter, differentiate, inverse dynamics (surge joint
/// clamped, the true Coulomb sign), and the C_n fit if thrust was logged.
pub fn replay(fin: &FinParams, run: &MeasuredRun, settings: ReplaySettings) -> Result<Replay, ReplayError> {
    let n_rays = fin.rays.len();
    if run.ray_count() != n_rays {
        return Err(ReplayError::RayCount { log: run.ray_count(), fin: n_rays });
    }
    let FilteredMotion { angles_rad: angles, rates_rad_s: rates, accelerations_rad_s2: accelerations, filter } =
        filtered_motion(run, settings)?;
    let thrust_measured = run.thrust_n.as_ref().map(|m| filter.filtfilt(m)).transpose()?;

    // The drag at C_n = 1 (thrust and hydrodynamic torques per unit C_n, with the membrane and
    // rigid torques), and the added mass at the fin's C_a (no drag): the outputs are the drag's
    // times C_n plus the added mass's.
    let part = |drag_coefficient: f64, added_mass_coefficient: f64| -> Result<Fin, ReplayError> {
        let mut params = fin.clone();
        params.fluid.drag_coefficient = drag_coefficient;
        params.fluid.added_mass_coefficient = added_mass_coefficient;
        params.coulomb_smoothing_rad_s = 0.0;
        Fin::new(params).map_err(|e| ReplayError::Model(e.to_string()))
    };
    let n = run.len();
    let measured = |j: usize, _t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]| {
        for i in 0..n_rays {
            (q[i], qd[i], qdd[i]) = (angles[i][j], rates[i][j], accelerations[i][j]);
        }
    };
    let mut unit_thrust = Vec::with_capacity(n);
    let mut hydro = vec![Vec::with_capacity(n); n_rays];
    let mut other = vec![Vec::with_capacity(n); n_rays];
    play_clamped(&part(1.0, 0.0)?, &mut Player::new(n_rays), run.time_s.iter().copied(), measured, |sample| {
        let out = sample.output;
        unit_thrust.push(out.force_n[2]);
        for i in 0..n_rays {
            hydro[i].push(out.hydro_torque_nm[i]);
            other[i].push(out.membrane_torque_nm[i] + out.rigid_torque_nm[i]);
        }
    });
    let mut added_thrust = vec![0.0; n];
    if fin.fluid.added_mass_coefficient > 0.0 {
        let added = part(0.0, fin.fluid.added_mass_coefficient)?;
        let mut j = 0;
        play_clamped(&added, &mut Player::new(n_rays), run.time_s.iter().copied(), measured, |sample| {
            let out = sample.output;
            added_thrust[j] = out.force_n[2];
            for i in 0..n_rays {
                other[i][j] += out.hydro_torque_nm[i];
            }
            j += 1;
        });
    }
    let fit = match &thrust_measured {
        Some(m) => {
            let drag_part: Vec<f64> = m.iter().zip(&added_thrust).map(|(m, a)| m - a).collect();
            Some(check_fit(fit_drag(&drag_part, &unit_thrust).ok_or(ReplayError::Degenerate)?)?)
        }
        None => None,
    };
    let c = fit.map_or(fin.fluid.drag_coefficient, |f| f.drag_coefficient);
    let thrust_predicted = unit_thrust.iter().zip(&added_thrust).map(|(p, a)| c * p + a).collect();
    let torque = (0..n_rays).map(|i| (0..n).map(|j| other[i][j] + c * hydro[i][j]).collect()).collect();
    Ok(Replay {
        time_s: run.time_s.clone(),
        angles_rad: angles,
        rates_rad_s: rates,
        accelerations_rad_s2: accelerations,
        thrust_measured_n: thrust_measured,
        thrust_per_unit_drag_n: unit_thrust,
        drag_coefficient: c,
        thrust_predicted_n: thrust_predicted,
        torque_nm: torque,
        fit,
        filter,
    })
}

/// Refuses a fit that says nothing physical: an undefined or negative R² (constant measured
/// thrust, or one the model does not explain at all) or a C_n outside
/// [`PLAUSIBLE_DRAG_COEFFICIENT`].
fn check_fit(fit: DragFit) -> Result<DragFit, ReplayError> {
    let implausible = |reason: String| Err(ReplayError::Implausible { reason });
    if !fit.r_squared.is_finite() {
        return implausible(
            "the filtered measured thrust is constant, so R² is undefined (is the Fz_N column logged?)".into(),
        );
    }
    if fit.r_squared < 0.0 {
        return implausible(format!(
            "the fit explains less of the measured thrust than its mean does (R² = {:.3}): the measured thrust does \
             not follow the model's (constant up to noise, offset or unrelated?)",
            fit.r_squared
        ));
    }
    if !PLAUSIBLE_DRAG_COEFFICIENT.contains(&fit.drag_coefficient) {
        return implausible(format!(
            "the least-squares C_n = {} is outside the plausible {}..{} (R² = {:.3}): the measured thrust does not \
             follow the model's",
            finopt_numerics::display::num(fit.drag_coefficient),
            PLAUSIBLE_DRAG_COEFFICIENT.start(),
            PLAUSIBLE_DRAG_COEFFICIENT.end(),
            fit.r_squared
        ));
    }
    Ok(fit)
}

/// A synthetic run made by the model: a traveling sine `q_i = A r(t) sin(2πft − (i−1)φ0)` whose
/// amplitude ramps up smoothly like a CPG's start-up (`r` the C² quintic smoothstep from 0 to 1
/// over `ramp_s`), sampled at `rate_hz`, with seeded Gaussian noise on the angles and the thrust.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyntheticRun {
    /// Steady amplitude A, rad.
    pub amplitude_rad: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift between neighbouring rays φ0, rad.
    pub phase_rad: f64,
    /// Length of the amplitude ramp, s.
    pub ramp_s: f64,
    /// Length of the whole run, s.
    pub duration_s: f64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// True drag coefficient C_n of the thrust.
    pub drag_coefficient: f64,
    /// Standard deviation of the angle noise, rad.
    pub angle_noise_rad: f64,
    /// Standard deviation of the thrust noise, as a fraction of the peak |Fz|.
    pub thrust_noise_fraction: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for SyntheticRun {
    fn default() -> Self {
        Self {
            amplitude_rad: 30f64.to_radians(),
            frequency_hz: 1.0,
            phase_rad: 60f64.to_radians(),
            ramp_s: 2.5,
            duration_s: 8.0,
            rate_hz: 1000.0,
            drag_coefficient: 2.8,
            angle_noise_rad: 0.2f64.to_radians(),
            thrust_noise_fraction: 0.05,
            seed: 7,
        }
    }
}

/// Generates a [`SyntheticRun`] with the fin of `fin` (its C_n replaced by the run's).
pub fn synthetic_run(fin: &FinParams, s: &SyntheticRun) -> Result<MeasuredRun, ReplayError> {
    let mut params = fin.clone();
    params.fluid.drag_coefficient = s.drag_coefficient;
    params.coulomb_smoothing_rad_s = 0.0;
    let model = Fin::new(params).map_err(|e| ReplayError::Model(e.to_string()))?;
    let n_rays = model.ray_count();
    let samples = (s.duration_s * s.rate_hz).floor() as usize + 1;
    let gait = TravelingSine {
        amplitude_deg: s.amplitude_rad.to_degrees(),
        frequency_hz: s.frequency_hz,
        phase_deg: s.phase_rad.to_degrees(),
    }
    .gait(n_rays)
    .map_err(|e| ReplayError::Settings { key: "synthetic_run".to_string(), reason: e.to_string() })?;
    let mut ramped = RampedGait::new(&gait, s.ramp_s, f64::INFINITY);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed);
    let mut noise = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut run = MeasuredRun {
        angles_rad: vec![Vec::with_capacity(samples); n_rays],
        thrust_n: Some(Vec::with_capacity(samples)),
        ..MeasuredRun::default()
    };
    let mut thrust = Vec::with_capacity(samples);
    let times = (0..samples).map(|j| j as f64 / s.rate_hz);
    play_clamped(
        &model,
        &mut Player::new(n_rays),
        times,
        |_, t, q, qd, qdd| ramped.motion_at(t, q, qd, qdd),
        |sample| {
            thrust.push(sample.output.force_n[2]);
            run.time_s.push(sample.time_s);
            run.lines.push(sample.index + 2);
            for i in 0..n_rays {
                run.angles_rad[i].push(sample.angles_rad[i] + s.angle_noise_rad * noise());
            }
        },
    );
    let peak = thrust.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let sigma = s.thrust_noise_fraction * peak;
    run.thrust_n = Some(thrust.iter().map(|f| f + sigma * noise()).collect());
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_model::{FinOutput, FinState};

    #[test]
    fn logs_parse_in_any_column_order_and_units() {
        let text = "current_A,q2_deg,t_s,Fz_N,q1_deg\n0.5,10,0,0.1,-5\n\n# comment\n0.6,20,0.001,0.2,-10\n";
        let run = parse_log(text, 0.1).unwrap();
        assert_eq!(run.ray_count(), 2);
        assert_eq!(run.time_s, vec![0.0, 0.001]);
        assert!((run.angles_rad[0][1] - (-10f64).to_radians()).abs() < 1e-15);
        assert!((run.angles_rad[1][0] - 10f64.to_radians()).abs() < 1e-15);
        assert_eq!(run.thrust_n, Some(vec![0.1, 0.2]));
        assert_eq!(run.current_a, Some(vec![0.5, 0.6]));
        assert_eq!(run.lines, vec![2, 5]);
    }

    #[test]
    fn runs_write_back_as_logs() {
        let run = MeasuredRun {
            time_s: vec![0.0, 0.5],
            angles_rad: vec![vec![0.1, -0.25], vec![1.0 / 3.0, 0.0]],
            thrust_n: Some(vec![1.5, -2e-7]),
            current_a: None,
            lines: vec![2, 3],
        };
        assert_eq!(
            run.to_csv(AngleUnit::Rad),
            "t_s,q1_rad,q2_rad,Fz_N\n0,0.1,0.3333333333333333,1.5\n0.5,-0.25,0,-0.0000002\n"
        );
        let back = parse_log(&run.to_csv(AngleUnit::Deg), 0.1).unwrap();
        assert_eq!((back.time_s, back.thrust_n), (run.time_s.clone(), run.thrust_n.clone()));
        assert!((back.angles_rad[1][0] - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn bad_logs_name_the_line_and_column() {
        let err = |text: &str| parse_log(text, 0.1).unwrap_err().to_string();
        assert!(err("q1_rad,q2_rad\n0,0\n").contains("missing column `t_s`"));
        assert!(err("t_s,Fz_N\n0,0\n").contains("missing angle columns"));
        assert!(err("t_s,q1_rad,q1_deg\n0,0,0\n").contains("both `q1_rad` and `q1_deg`"));
        assert!(err("t_s,q1_rad,q3_rad\n0,0,0\n").contains("`q3_rad` without"));
        assert_eq!(
            err("t_s,q1_rad,q2_rad\n0,0,0\n0.001,0,0\n0.001,0,0\n"),
            "line 4, column `t_s`: time is not increasing (0.001 s after 0.001 s on line 3)"
        );
        assert_eq!(err("t_s,q1_rad,q2_rad\n0,0,0\n0.001,NaN,0\n"), "line 3, column `q1_rad`: NaN");
        assert_eq!(err("t_s,q1_rad,q2_rad\n0,0,x\n"), "line 2, column `q2_rad`: `x` is not a number");
        assert_eq!(err("t_s,q1_rad,q2_rad\n0,0\n"), "line 2: 2 fields, the header has 3");
        let e = err("t_s,q1_rad,q2_rad\n0,0,0\n0.001,0,0\n0.002,0,0\n0.0035,0,0\n0.004,0,0\n0.005,0,0\n");
        assert!(e.starts_with("line 5, column `t_s`: non-uniform sampling"), "{e}");
        assert!(matches!(parse_log("", 0.1), Err(ReplayError::Empty)));
    }

    #[test]
    fn replay_recovers_the_drag_coefficient_of_a_synthetic_run() {
        let fin = FinParams::paper(2);
        let truth = SyntheticRun { duration_s: 7.5, ..SyntheticRun::default() };
        let run = synthetic_run(&fin, &truth).unwrap();
        assert_eq!(run.len(), 7501);
        // Round trip through the log format in degrees.
        let run = parse_log(&run.to_csv(AngleUnit::Deg), DEFAULT_SAMPLING_TOLERANCE).unwrap();
        let result = replay(&fin, &run, ReplaySettings::default()).unwrap();
        let fit = result.fit.unwrap();
        let error = (fit.drag_coefficient - truth.drag_coefficient).abs() / truth.drag_coefficient;
        assert!(error < 0.02, "C_n = {} (truth {}), error {error}", fit.drag_coefficient, truth.drag_coefficient);
        assert!(fit.r_squared > 0.9, "R² = {}", fit.r_squared);
        assert!(fit.mean_thrust_predicted_n > 0.0);
        let rel = (fit.mean_thrust_predicted_n - fit.mean_thrust_measured_n).abs() / fit.mean_thrust_measured_n;
        assert!(rel < 0.05, "mean thrust {} vs {}", fit.mean_thrust_predicted_n, fit.mean_thrust_measured_n);
        assert_eq!(result.drag_coefficient, fit.drag_coefficient);
        assert_eq!(result.torque_nm.len(), 2);
        assert_eq!(result.torque_nm[0].len(), run.len());
        // Predictions scale linearly with C_n: the torques equal the model's at the fitted C_n.
        let mut params = fin.clone();
        params.fluid.drag_coefficient = fit.drag_coefficient;
        let model = Fin::new(params).unwrap();
        let j = 4321;
        let q = [result.angles_rad[0][j], result.angles_rad[1][j]];
        let qd = [result.rates_rad_s[0][j], result.rates_rad_s[1][j]];
        let qdd = [result.accelerations_rad_s2[0][j], result.accelerations_rad_s2[1][j]];
        let mut out = FinOutput::new(2);
        model.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
        assert!((out.force_n[2] - result.thrust_predicted_n[j]).abs() < 1e-9 * (1.0 + out.force_n[2].abs()));
        for i in 0..2 {
            assert!((out.torque_nm[i] - result.torque_nm[i][j]).abs() < 1e-9 * (1.0 + out.torque_nm[i].abs()));
        }
    }

    #[test]
    fn replay_without_thrust_uses_the_fins_drag_coefficient() {
        let fin = FinParams::paper(2);
        let mut run = synthetic_run(&fin, &SyntheticRun { duration_s: 1.0, ..SyntheticRun::default() }).unwrap();
        run.thrust_n = None;
        let result = replay(&fin, &run, ReplaySettings::default()).unwrap();
        assert!(result.fit.is_none());
        assert_eq!(result.drag_coefficient, fin.fluid.drag_coefficient);
        let e = replay(&FinParams::paper(3), &run, ReplaySettings::default()).unwrap_err();
        assert!(e.to_string().contains("the log has 2 rays"), "{e}");
        let e = replay(&fin, &run, ReplaySettings { cutoff_hz: 600.0, order: 4 }).unwrap_err();
        assert!(e.to_string().starts_with("cutoff_hz: 600 Hz must be below the Nyquist frequency 500 Hz"), "{e}");
    }
}
