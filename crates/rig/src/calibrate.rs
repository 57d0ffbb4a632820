//! Calibrating the model's coefficients on measured or computed data (`finopt calibrate`).
//!
//! At a fixed motion every output is affine in the coefficients a calibration fits: the forces
//! `F = F₀ + C_n F_n + C_a F_a` (the drag is linear in C_n, eq. 11; the added mass in C_a), the
//! torques `τ_i = τ₀,i + C_n τ_n,i + C_a τ_a,i + b q̇_i + k_c sgn q̇_i`. So with θ the fitted
//! coefficients, `y(θ) = y(0) + A θ`, the columns of A being the outputs at `θ = e_k` minus those
//! at `θ = 0` (exact, not differences: the model is affine there), and the fit is the weighted
//! linear least-squares problem
//!
//! ```text
//! min_θ Σ_s Σ_j w_s² (m_sj − y_sj(0) − A_sj θ)²,   w_s = 1 / (r_s √n_s)
//! ```
//!
//! over every measured series s (n_s samples, measured range r_s; a mean-thrust table's scale
//! is its largest |value|), so each series counts alike whatever its unit and length. It is
//! solved by a singular value decomposition (nalgebra); a singular value below 1e-9 of the
//! largest is a coefficient the data cannot determine, named in the error. With `ν = n − p`
//! degrees of freedom, `σ̂² = RSS_w / ν`, `Cov θ = σ̂² (AᵀW²A)⁻¹` and the 95 % interval is
//! `θ ± t₀.₉₇₅(ν) se`. (Residuals of a time series are correlated, so these intervals are the
//! least they can be; a longer record does not make them honest.)
//!
//! Data kinds, told apart by their header:
//! - a force series for a known motion: `time_s` (or `t_s`) and any of `Fx_heave_N`,
//!   `Fy_sway_N`, `Fz_surge_N`, played as the gait's own formula at the given times (a steady
//!   periodic run; times need not start at 0). The columns are finopt's hydrodynamic force
//!   `F = [Fx, Fy, Fz]` (heave, sway, surge) with the gait's time origin;
//! - a mean-thrust table: `mean_surge_force_N` and the traveling sine `amplitude_deg`,
//!   `frequency_hz`, `phase_deg` (an omitted one taken from the problem's `[gait]`), each row's
//!   model value the mean of Fz over one period at 256 samples;
//! - a rig log as `replay` reads it (`t_s`, `q1_rad`.. or `q1_deg`..), with measured `Fz_N` and
//!   servo torques `tau1_Nm`.. or currents `current1_A`.. times a torque constant, all low-passed
//!   with the replay's zero-phase filter and the motion differentiated from the filtered angles.
//!
//! Lag: the model is compared at `t − lag` with the data at t (a positive lag is data behind the
//! model, a sensor's delay). `--lag auto` scans each time series dataset over ±¼ of its gait's
//! period (±0.25 s for a log) at its sampling interval and refines the best by golden section;
//! each series' own best lag (highest correlation) is reported before and after the fit.

use crate::gait_choice::TravelingSine;
use crate::motion::{Player, play_clamped};
use crate::replay::{DEFAULT_SAMPLING_TOLERANCE, ReplayError, ReplaySettings, filtered_motion, parse_log};
use finopt_model::{Fin, FinParams, FluidParams};
use finopt_numerics::display::num;
use finopt_problems::Problem;
use finopt_problems::gait::Gait;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Why a calibration could not be made. Data errors name the file, line and column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrateError {
    /// A setting is invalid (`--fit`, `--lag`, the torque constant...).
    #[error("{key}: {reason}")]
    Settings {
        /// The flag or setting.
        key: String,
        /// Why it was refused.
        reason: String,
    },
    /// A data file is unusable as a whole.
    #[error("{file}: {reason}")]
    Data {
        /// The file as given.
        file: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A value in a data file is unusable.
    #[error("{file}: line {line}, column `{column}`: {reason}")]
    Field {
        /// The file as given.
        file: String,
        /// 1-based line.
        line: usize,
        /// The column's name.
        column: String,
        /// What is wrong with the value.
        reason: String,
    },
    /// A rig log failed to read (the log reader's message names the line and column).
    #[error("{file}: {source}")]
    Log {
        /// The file as given.
        file: String,
        /// The log reader's error.
        source: ReplayError,
    },
    /// The data do not determine a fitted coefficient.
    #[error("the fit is rank-deficient: {reason}")]
    RankDeficient {
        /// Which coefficient, and why.
        reason: String,
    },
    /// A fitted coefficient is outside what the model accepts.
    #[error("{key} fitted {value}: {reason}; nothing written")]
    Implausible {
        /// The coefficient's key.
        key: &'static str,
        /// The least-squares value.
        value: String,
        /// Why it was refused.
        reason: String,
    },
    /// The model rejected the fin.
    #[error("model: {0}")]
    Model(String),
}

/// The coefficients `finopt calibrate` can fit (the model's, [`finopt_model::Coefficient`]).
pub use finopt_model::Coefficient;

/// Parses a comma-separated `--fit` list: known keys, each once.
pub fn parse_fit_list(text: &str) -> Result<Vec<Coefficient>, CalibrateError> {
    Coefficient::parse_list(text).map_err(|reason| CalibrateError::Settings { key: "--fit".into(), reason })
}

/// How the time offset between data and model is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lag {
    /// Scanned per dataset and reported.
    Auto,
    /// Given, s (the same for every time series).
    Fixed(f64),
}

impl Lag {
    /// Parses `auto` or a number of seconds (finite, |lag| ≤ 10 s).
    pub fn parse(text: &str) -> Result<Self, CalibrateError> {
        let err = |reason: String| CalibrateError::Settings { key: "--lag".into(), reason };
        if text.trim() == "auto" {
            return Ok(Self::Auto);
        }
        let value: f64 = text.trim().parse().map_err(|_| err(format!("`{text}` is neither `auto` nor seconds")))?;
        if !(value.is_finite() && value.abs() <= MAX_LAG_S) {
            return Err(err(format!("must be `auto` or seconds within ±{MAX_LAG_S} (got {text})")));
        }
        Ok(Self::Fixed(value))
    }
}

/// The largest lag accepted, s.
pub const MAX_LAG_S: f64 = 10.0;

/// The settings of a calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationSettings {
    /// The coefficients to fit (the others keep the problem's values).
    pub fit: Vec<Coefficient>,
    /// The lag between data and model.
    pub lag: Lag,
    /// The low-pass filter of rig logs.
    pub filter: ReplaySettings,
    /// Servo torque constant, N m/A, to read `current{i}_A` columns as torques.
    pub torque_constant_nm_per_a: Option<f64>,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            fit: vec![Coefficient::Drag, Coefficient::AddedMass],
            lag: Lag::Auto,
            filter: ReplaySettings::default(),
            torque_constant_nm_per_a: None,
        }
    }
}

/// One data file: its name as given (for messages) and its text.
#[derive(Clone, Debug, PartialEq)]
pub struct DataFile {
    /// The path as given.
    pub name: String,
    /// The file's contents.
    pub text: String,
}

/// A measured quantity the model predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    Heave,
    Sway,
    Surge,
    Torque(usize),
    MeanSurge,
}

impl Channel {
    fn name(self) -> String {
        match self {
            Self::Heave => "Fx_heave_N".into(),
            Self::Sway => "Fy_sway_N".into(),
            Self::Surge => "Fz_surge_N".into(),
            Self::Torque(i) => format!("tau{}_Nm", i + 1),
            Self::MeanSurge => "mean_surge_force_N".into(),
        }
    }
}

/// The motion a dataset's model plays.
#[derive(Clone, Debug)]
enum Motion {
    /// A gait's formula at the given times.
    Gait(Gait),
    /// A log's filtered angles, rates and accelerations, sample by sample.
    /// The model's series are low-passed by the same filter as the measured ones (a linear
    /// filter: the fit stays linear), so both see the same smoothing of, e.g., a Coulomb step.
    Log {
        angles: Vec<Vec<f64>>,
        rates: Vec<Vec<f64>>,
        accelerations: Vec<Vec<f64>>,
        filter: finopt_numerics::Butterworth,
    },
    /// One gait per row, each row's value the mean Fz over a period.
    MeanThrust(Vec<Gait>),
}

/// A dataset read and ready to fit.
#[derive(Clone, Debug)]
struct Dataset {
    name: String,
    kind: &'static str,
    time_s: Vec<f64>,
    motion: Motion,
    series: Vec<(Channel, Vec<f64>)>,
    /// Half-width of the lag scan and its step, s (None: no lag, a mean-thrust table).
    lag_scan: Option<(f64, f64)>,
}

/// Samples per period of a mean-thrust row's model mean.
const MEAN_SAMPLES_PER_PERIOD: usize = 256;

/// The fewest samples of a time series.
const MIN_SERIES_SAMPLES: usize = 8;

/// Relative singular value below which the fit is rank-deficient.
const RANK_TOLERANCE: f64 = 1e-9;

/// The numbers of one file: its columns by name, a row's 1-based line.
struct Table {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    lines: Vec<usize>,
}

impl Table {
    fn read(file: &str, text: &str) -> Result<Self, CalibrateError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(text.as_bytes());
        let data = |reason: String| CalibrateError::Data { file: file.to_string(), reason };
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| data(format!("not a CSV file ({e})")))?
            .iter()
            .map(|s| s.trim_matches('"').to_string())
            .collect();
        if names.iter().all(String::is_empty) {
            return Err(data("empty: expected a header line naming the columns".into()));
        }
        for (k, name) in names.iter().enumerate() {
            if !name.is_empty() && names[..k].contains(name) {
                return Err(data(format!(
                    "line 1 (header): column `{}` appears twice",
                    finopt_problems::error::shorten(name)
                )));
            }
        }
        let mut table = Self { columns: vec![Vec::new(); names.len()], names, lines: Vec::new() };
        for record in reader.records() {
            let record = record.map_err(|e| data(format!("not a CSV file ({e})")))?;
            let line = record.position().map_or(0, |p| p.line() as usize);
            if record.len() != table.names.len() {
                return Err(data(format!(
                    "line {line}: {} fields, the header has {}",
                    record.len(),
                    table.names.len()
                )));
            }
            for (k, field) in record.iter().enumerate() {
                let value = crate::finite_field(field).map_err(|reason| CalibrateError::Field {
                    file: file.to_string(),
                    line,
                    column: table.names[k].clone(),
                    reason,
                })?;
                table.columns[k].push(value);
            }
            table.lines.push(line);
        }
        Ok(table)
    }

    fn column(&self, name: &str) -> Option<&[f64]> {
        self.names.iter().position(|n| n == name).map(|k| self.columns[k].as_slice())
    }

    fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }
}

impl Dataset {
    /// Reads a data file of any kind (told apart by its header).
    fn read(
        file: &DataFile,
        problem: &Problem,
        gait: Option<&Gait>,
        settings: &CalibrationSettings,
    ) -> Result<Self, CalibrateError> {
        let table = Table::read(&file.name, &file.text)?;
        let data = |reason: String| CalibrateError::Data { file: file.name.clone(), reason };
        if table.has("mean_surge_force_N") {
            return Self::mean_thrust(file, &table, problem);
        }
        let log = ["q1_rad", "q1_deg", "q1_counts"].iter().any(|c| table.has(c));
        if log {
            return Self::rig_log(file, &table, problem, settings);
        }
        let forces: Vec<Channel> =
            [Channel::Heave, Channel::Sway, Channel::Surge].into_iter().filter(|c| table.has(&c.name())).collect();
        if forces.is_empty() {
            return Err(data(format!(
                "line 1 (header): not a dataset calibrate reads (found: {}); expected a force series (`time_s`, \
                 `Fx_heave_N`, `Fy_sway_N`, `Fz_surge_N`), a mean-thrust table (`mean_surge_force_N`) or a rig log \
                 (`t_s`, `q1_rad`..)",
                finopt_problems::error::shorten(&table.names.join(", "))
            )));
        }
        let time_name = match (table.has("time_s"), table.has("t_s")) {
            (true, true) => return Err(data("line 1 (header): both `time_s` and `t_s` are given".into())),
            (true, false) => "time_s",
            (false, true) => "t_s",
            (false, false) => return Err(data("line 1 (header): missing the time column `time_s` (or `t_s`)".into())),
        };
        let time = table.column(time_name).expect("checked").to_vec();
        check_time(&file.name, time_name, &time, &table.lines)?;
        let gait = match gait {
            Some(gait) => gait.clone(),
            None => {
                problem
                    .default_gait()
                    .ok_or_else(|| {
                        data(
                        "a force series needs its motion: the problem has no [gait] or [optimize] start; give --gait"
                            .into(),
                    )
                    })?
                    .0
            }
        };
        if gait.ray_count() != problem.ray_count() {
            return Err(data(format!("the gait has {} rays, the fin {}", gait.ray_count(), problem.ray_count())));
        }
        let period = 1.0 / gait.frequency_hz;
        let step = mean_interval(&time);
        let series = forces.into_iter().map(|c| (c, table.column(&c.name()).expect("present").to_vec())).collect();
        Ok(Self {
            name: file.name.clone(),
            kind: "force series",
            time_s: time,
            motion: Motion::Gait(gait),
            series,
            lag_scan: Some((0.25 * period, step)),
        })
    }

    fn mean_thrust(file: &DataFile, table: &Table, problem: &Problem) -> Result<Self, CalibrateError> {
        let data = |reason: String| CalibrateError::Data { file: file.name.clone(), reason };
        let wave = TravelingSine::of_problem(problem);
        let column = |name: &str, default: Option<f64>| -> Result<Vec<f64>, CalibrateError> {
            match (table.column(name), default) {
                (Some(values), _) => Ok(values.to_vec()),
                (None, Some(v)) => Ok(vec![v; table.lines.len()]),
                (None, None) => Err(data(format!(
                    "line 1 (header): no column `{name}`, and the problem has no traveling-sine [gait] to take it from"
                ))),
            }
        };
        let amplitude = column("amplitude_deg", wave.map(|w| w.amplitude_deg))?;
        let frequency = column("frequency_hz", wave.map(|w| w.frequency_hz))?;
        let phase = column("phase_deg", wave.map(|w| w.phase_deg))?;
        let measured = table.column("mean_surge_force_N").expect("checked").to_vec();
        if measured.is_empty() {
            return Err(data("no rows: a mean-thrust table needs at least one".into()));
        }
        let mut gaits = Vec::with_capacity(measured.len());
        for j in 0..measured.len() {
            let sine = TravelingSine { amplitude_deg: amplitude[j], frequency_hz: frequency[j], phase_deg: phase[j] };
            let gait = sine.gait(problem.ray_count()).map_err(|e| {
                let (column, reason) = match &e {
                    crate::gait_choice::GaitChoiceError::Invalid { key, reason } => (key.clone(), reason.clone()),
                    other => ("amplitude_deg".to_string(), other.to_string()),
                };
                CalibrateError::Field { file: file.name.clone(), line: table.lines[j], column, reason }
            })?;
            gaits.push(gait);
        }
        Ok(Self {
            name: file.name.clone(),
            kind: "mean-thrust table",
            time_s: Vec::new(),
            motion: Motion::MeanThrust(gaits),
            series: vec![(Channel::MeanSurge, measured)],
            lag_scan: None,
        })
    }

    fn rig_log(
        file: &DataFile,
        table: &Table,
        problem: &Problem,
        settings: &CalibrationSettings,
    ) -> Result<Self, CalibrateError> {
        let log_error = |source: ReplayError| CalibrateError::Log { file: file.name.clone(), source };
        let data = |reason: String| CalibrateError::Data { file: file.name.clone(), reason };
        let run = parse_log(&file.text, DEFAULT_SAMPLING_TOLERANCE).map_err(log_error)?;
        let n = problem.ray_count();
        if run.ray_count() != n {
            return Err(log_error(ReplayError::RayCount { log: run.ray_count(), fin: n }));
        }
        let motion = filtered_motion(&run, settings.filter).map_err(log_error)?;
        let filter = |values: &[f64]| motion.filter.filtfilt(values).map_err(|e| log_error(e.into()));
        let mut series = Vec::new();
        if let Some(thrust) = &run.thrust_n {
            series.push((Channel::Surge, filter(thrust)?));
        }
        for i in 0..n {
            let torque = format!("tau{}_Nm", i + 1);
            let current = format!("current{}_A", i + 1);
            let measured = match (table.column(&torque), table.column(&current)) {
                (Some(_), Some(_)) => {
                    return Err(data(format!("line 1 (header): both `{torque}` and `{current}` are given")));
                }
                (Some(t), None) => Some(t.to_vec()),
                (None, Some(a)) => {
                    let k = settings.torque_constant_nm_per_a.ok_or_else(|| CalibrateError::Settings {
                        key: "--torque-constant-nm-per-a".into(),
                        reason: format!(
                            "`{current}` holds currents: give the servos' torque constant to read them as torques"
                        ),
                    })?;
                    Some(a.iter().map(|a| k * a).collect())
                }
                (None, None) => None,
            };
            if let Some(measured) = measured {
                series.push((Channel::Torque(i), filter(&measured)?));
            }
        }
        if series.is_empty() {
            return Err(data(
                "line 1 (header): the log has no measured series to fit (`Fz_N`, `tau1_Nm`.. or `current1_A`..)".into(),
            ));
        }
        let step = run.mean_interval_s();
        Ok(Self {
            name: file.name.clone(),
            kind: "rig log",
            time_s: run.time_s.clone(),
            motion: Motion::Log {
                angles: motion.angles_rad,
                rates: motion.rates_rad_s,
                accelerations: motion.accelerations_rad_s2,
                filter: motion.filter.clone(),
            },
            series,
            lag_scan: Some((0.25, step)),
        })
    }

    /// The model's value of every series at every sample, the model at `t − lag` (None where a
    /// shifted log sample falls outside the log).
    fn respond(&self, fin: &Fin, lag_s: f64) -> Vec<Vec<Option<f64>>> {
        let n_rays = fin.ray_count();
        let mut player = Player::new(n_rays);
        let pick = |channel: Channel, out: &finopt_model::FinOutput| match channel {
            Channel::Heave => out.force_n[0],
            Channel::Sway => out.force_n[1],
            Channel::Surge | Channel::MeanSurge => out.force_n[2],
            Channel::Torque(i) => out.torque_nm[i],
        };
        match &self.motion {
            Motion::Gait(gait) => {
                let mut scratch = gait.scratch();
                let mut values = vec![Vec::with_capacity(self.time_s.len()); self.series.len()];
                let times = self.time_s.iter().map(|t| t - lag_s);
                play_clamped(
                    fin,
                    &mut player,
                    times,
                    |_, t, q, qd, qdd| gait.motion_at(t, &mut scratch, q, qd, qdd),
                    |sample| {
                        for (k, (channel, _)) in self.series.iter().enumerate() {
                            values[k].push(Some(pick(*channel, sample.output)));
                        }
                    },
                );
                values
            }
            Motion::MeanThrust(gaits) => {
                let means = gaits
                    .iter()
                    .map(|gait| {
                        let mut scratch = gait.scratch();
                        let m = MEAN_SAMPLES_PER_PERIOD;
                        let times = (0..m).map(|j| j as f64 / (m as f64 * gait.frequency_hz));
                        let mut sum = 0.0;
                        play_clamped(
                            fin,
                            &mut player,
                            times,
                            |_, t, q, qd, qdd| gait.motion_at(t, &mut scratch, q, qd, qdd),
                            |sample| sum += sample.output.force_n[2],
                        );
                        Some(sum / m as f64)
                    })
                    .collect();
                vec![means]
            }
            Motion::Log { angles, rates, accelerations, filter } => {
                let mut at_samples = vec![Vec::with_capacity(self.time_s.len()); self.series.len()];
                play_clamped(
                    fin,
                    &mut player,
                    self.time_s.iter().copied(),
                    |j, _, q, qd, qdd| {
                        for i in 0..n_rays {
                            (q[i], qd[i], qdd[i]) = (angles[i][j], rates[i][j], accelerations[i][j]);
                        }
                    },
                    |sample| {
                        for (k, (channel, _)) in self.series.iter().enumerate() {
                            at_samples[k].push(pick(*channel, sample.output));
                        }
                    },
                );
                at_samples
                    .iter()
                    .map(|series| {
                        // The log passed the filter's length check when it was read.
                        let filtered = filter.filtfilt(series).unwrap_or_else(|_| series.clone());
                        shift(&self.time_s, &filtered, lag_s)
                    })
                    .collect()
            }
        }
    }

    /// The lags a scan tries: a grid over ±half-width at the step, 0 included.
    fn lag_grid(&self) -> Vec<f64> {
        let Some((half_width, step)) = self.lag_scan else { return vec![0.0] };
        let count = (half_width / step).floor().min(2000.0) as i64;
        (-count..=count).map(|k| k as f64 * step).collect()
    }
}

/// A log series' values at `t − lag`, linearly interpolated (None outside the log).
fn shift(time: &[f64], values: &[f64], lag_s: f64) -> Vec<Option<f64>> {
    if lag_s == 0.0 {
        return values.iter().map(|v| Some(*v)).collect();
    }
    let (t0, dt) = (time[0], mean_interval(time));
    time.iter()
        .map(|t| {
            let u = (t - lag_s - t0) / dt;
            let k = u.floor();
            if k < 0.0 || k as usize + 1 >= values.len() {
                return None;
            }
            let (k, f) = (k as usize, u - k);
            Some(values[k] * (1.0 - f) + values[k + 1] * f)
        })
        .collect()
}

fn mean_interval(time: &[f64]) -> f64 {
    (time[time.len() - 1] - time[0]) / (time.len() - 1) as f64
}

/// Refuses a time column that is not strictly increasing, or too short.
fn check_time(file: &str, column: &str, time: &[f64], lines: &[usize]) -> Result<(), CalibrateError> {
    if time.len() < MIN_SERIES_SAMPLES {
        return Err(CalibrateError::Data {
            file: file.to_string(),
            reason: format!("too few samples: {} (a time series needs at least {MIN_SERIES_SAMPLES})", time.len()),
        });
    }
    for j in 1..time.len() {
        if time[j] <= time[j - 1] {
            return Err(CalibrateError::Field {
                file: file.to_string(),
                line: lines[j],
                column: column.to_string(),
                reason: format!(
                    "time is not increasing ({} s after {} s on line {})",
                    num(time[j]),
                    num(time[j - 1]),
                    lines[j - 1]
                ),
            });
        }
    }
    Ok(())
}

/// A fin with the fitted coefficients at `values` (the others at the problem's).
fn fin_with(base: &FinParams, fit: &[Coefficient], values: &[f64]) -> Result<Fin, CalibrateError> {
    let mut params = base.clone();
    params.coulomb_smoothing_rad_s = 0.0;
    for (c, v) in fit.iter().zip(values) {
        c.set(&mut params, *v);
    }
    // The added-mass coefficient's range is the model's; a unit column at C_a = 1 is within it.
    Fin::new(params).map_err(|e| CalibrateError::Model(e.to_string()))
}

/// One dataset's least-squares rows at a lag: weighted observations minus the model at θ = 0,
/// and the weighted columns (the model at θ = e_k minus at 0).
struct Design {
    rhs: Vec<f64>,
    columns: Vec<Vec<f64>>,
    /// Per series: whether it is in the fit (a series the model cannot produce is not).
    fitted: Vec<bool>,
}

fn design(dataset: &Dataset, base: &FinParams, fit: &[Coefficient], lag_s: f64) -> Result<Design, CalibrateError> {
    let zero = vec![0.0; fit.len()];
    let at_zero = dataset.respond(&fin_with(base, fit, &zero)?, lag_s);
    let mut units = Vec::with_capacity(fit.len());
    for k in 0..fit.len() {
        let mut e = zero.clone();
        e[k] = 1.0;
        units.push(dataset.respond(&fin_with(base, fit, &e)?, lag_s));
    }
    let mut rhs = Vec::new();
    let mut columns = vec![Vec::new(); fit.len()];
    let mut fitted = Vec::with_capacity(dataset.series.len());
    for (s, (channel, measured)) in dataset.series.iter().enumerate() {
        // A series the model predicts as zero whatever the coefficients (the surge force of a
        // flapping plate) says nothing about them: it is reported, not fitted.
        let silent = |series: &[Option<f64>]| {
            series.iter().flatten().all(|v| v.abs() <= 1e-12 * series_scale(*channel, measured))
        };
        fitted.push(!(silent(&at_zero[s]) && units.iter().all(|u| silent(&u[s]))));
        if !fitted[s] {
            continue;
        }
        let weight = series_weight(*channel, measured);
        for j in 0..measured.len() {
            let Some(y0) = at_zero[s][j] else { continue };
            let unit: Option<Vec<f64>> = units.iter().map(|u| u[s][j].map(|v| v - y0)).collect();
            let Some(unit) = unit else { continue };
            rhs.push(weight * (measured[j] - y0));
            for k in 0..fit.len() {
                columns[k].push(weight * unit[k]);
            }
        }
    }
    Ok(Design { rhs, columns, fitted })
}

/// A series' least-squares weight `1/(scale √n)`: the scale is the measured range of a time
/// series, the largest |value| of a table (so one row counts as much as one series).
fn series_weight(channel: Channel, measured: &[f64]) -> f64 {
    let scale = series_scale(channel, measured);
    if scale > 0.0 { 1.0 / (scale * (measured.len() as f64).sqrt()) } else { 0.0 }
}

/// The scale of a series' errors: its measured range, or a table's largest |value|.
fn series_scale(channel: Channel, measured: &[f64]) -> f64 {
    if channel == Channel::MeanSurge {
        return measured.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    }
    let (lo, hi) = measured.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
    hi - lo
}

/// A weighted least-squares solution.
#[derive(Clone, Debug)]
struct Solution {
    values: Vec<f64>,
    /// Standard errors (None without residual degrees of freedom).
    standard_errors: Option<Vec<f64>>,
    degrees_of_freedom: usize,
    rss: f64,
}

/// Solves `min |A θ − b|²` over the designs' stacked rows; Err names what is not determined.
fn solve(designs: &[&Design], fit: &[Coefficient]) -> Result<Solution, String> {
    let p = fit.len();
    if p == 0 {
        return Err("no coefficient to fit".into());
    }
    let rows: usize = designs.iter().map(|d| d.rhs.len()).sum();
    if rows < p {
        return Err(format!("{rows} equations for {p} coefficients"));
    }
    let mut a = DMatrix::<f64>::zeros(rows, p);
    let mut b = DVector::<f64>::zeros(rows);
    let mut r = 0;
    for d in designs {
        for j in 0..d.rhs.len() {
            b[r] = d.rhs[j];
            for k in 0..p {
                a[(r, k)] = d.columns[k][j];
            }
            r += 1;
        }
    }
    let norms: Vec<f64> = (0..p).map(|k| a.column(k).norm()).collect();
    let largest = norms.iter().fold(0.0_f64, |m, v| m.max(*v));
    for (k, norm) in norms.iter().enumerate() {
        if norm.is_nan() || *norm <= 1e-12 * largest.max(1e-300) {
            let why = if fit[k].moves_forces() {
                "the data do not depend on it (no motion?)"
            } else {
                "forces do not depend on it: friction needs measured torques (a rig log with `tau1_Nm`.. or `current1_A`..)"
            };
            return Err(format!("{}: {why}", fit[k].key()));
        }
    }
    // Columns scaled to unit norm, so that the rank test does not depend on the units.
    let scale = DMatrix::from_diagonal(&DVector::from_iterator(p, norms.iter().map(|n| 1.0 / n)));
    let scaled = &a * &scale;
    let svd = scaled.clone().svd(true, true);
    let (s_max, s_min) = (svd.singular_values.max(), svd.singular_values.min());
    if s_min <= RANK_TOLERANCE * s_max {
        let k = svd.singular_values.imin();
        let v_t = svd.v_t.as_ref().expect("computed");
        let mut involved: Vec<(f64, &str)> = (0..p).map(|c| (v_t[(k, c)].abs(), fit[c].key())).collect();
        involved.sort_by(|x, y| y.0.total_cmp(&x.0));
        let names: Vec<&str> = involved.iter().filter(|(w, _)| *w > 0.1).map(|(_, n)| *n).collect();
        return Err(format!("{} cannot be told apart by these data", names.join(" and ")));
    }
    let z = svd.solve(&b, 0.0).map_err(|e| e.to_string())?;
    let theta = &scale * &z;
    let residual = &a * &theta - &b;
    let rss = residual.norm_squared();
    let dof = rows - p;
    let standard_errors = (dof > 0).then(|| {
        let sigma2 = rss / dof as f64;
        let v_t = svd.v_t.as_ref().expect("computed");
        (0..p)
            .map(|c| {
                let var: f64 = (0..p).map(|k| (v_t[(k, c)] / svd.singular_values[k]).powi(2)).sum();
                (sigma2 * var).sqrt() / norms[c]
            })
            .collect()
    });
    Ok(Solution { values: theta.iter().copied().collect(), standard_errors, degrees_of_freedom: dof, rss })
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom.
fn t_quantile(dof: usize) -> f64 {
    StudentsT::new(0.0, 1.0, dof as f64).map_or(f64::NAN, |t| t.inverse_cdf(0.975))
}

/// How well a model series follows a measured one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SeriesFit {
    /// RMS error in % of the measured range (of the largest |value| for a table).
    pub nrmse_percent: f64,
    /// Pearson correlation (null with fewer than 3 samples).
    pub correlation: Option<f64>,
    /// The lag at which this series' correlation peaks, s (null for a table).
    pub best_lag_s: Option<f64>,
    /// Mean of the model series, in the series' unit.
    pub mean_model: f64,
}

/// One series of a dataset, before and after the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SeriesReport {
    /// The column's name.
    pub column: String,
    /// Samples (rows) of the series.
    pub samples: usize,
    /// Whether it is in the fit (not when the model predicts 0 for it whatever the coefficients,
    /// e.g. the surge force of a flapping plate).
    pub fitted: bool,
    /// Mean of the measured series.
    pub mean_measured: f64,
    /// With the problem's coefficients at lag 0.
    pub before: SeriesFit,
    /// With the fitted coefficients at the dataset's lag.
    pub after: SeriesFit,
}

/// A coefficient fitted on one dataset alone.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AloneValue {
    /// The coefficient's key.
    pub key: &'static str,
    /// The value fitted on this dataset alone (null when it does not determine it).
    pub value: Option<f64>,
    /// Its 95 % interval (null without residual degrees of freedom).
    pub interval_95: Option<[f64; 2]>,
}

/// One dataset's part in the calibration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatasetReport {
    /// The file as given.
    pub file: String,
    /// `force series`, `mean-thrust table` or `rig log`.
    pub kind: &'static str,
    /// The lag used, s (null for a table).
    pub lag_s: Option<f64>,
    /// Whether the lag was scanned (`--lag auto`).
    pub lag_scanned: bool,
    /// Its series.
    pub series: Vec<SeriesReport>,
    /// The coefficients fitted on it alone (those it determines; the others held at the joint fit).
    pub alone: Vec<AloneValue>,
}

/// One fitted coefficient.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedValue {
    /// Its key in a problem file.
    pub key: &'static str,
    /// The problem's table holding it.
    pub table: &'static str,
    /// The problem's value before.
    pub before: f64,
    /// The least-squares value.
    pub value: f64,
    /// Its standard error (null without residual degrees of freedom).
    pub standard_error: Option<f64>,
    /// Its 95 % interval (null without residual degrees of freedom).
    pub interval_95: Option<[f64; 2]>,
}

/// The report of a calibration (`calibrate --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// The problem's name.
    pub problem: String,
    /// The fitted coefficients, in `--fit` order.
    pub coefficients: Vec<FittedValue>,
    /// Equations (weighted samples) of the joint fit.
    pub equations: usize,
    /// Residual degrees of freedom.
    pub degrees_of_freedom: usize,
    /// Each dataset's fit.
    pub datasets: Vec<DatasetReport>,
    /// Where datasets fitted alone disagree (95 % intervals that do not overlap), one line each.
    pub disagreements: Vec<String>,
}

impl CalibrationReport {
    /// Whether the datasets agree (no disagreement found): only then is the joint fit a
    /// calibration rather than an average of sources that contradict each other.
    pub fn consistent(&self) -> bool {
        self.disagreements.is_empty()
    }

    /// The fitted value of `key`, if fitted.
    pub fn value(&self, key: &str) -> Option<f64> {
        self.coefficients.iter().find(|c| c.key == key).map(|c| c.value)
    }
}

/// A measured series with the model's before and after the fit, for plots.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesCurves {
    /// `file: column`.
    pub label: String,
    /// Times, s (row numbers for a table).
    pub time_s: Vec<f64>,
    /// The measured values.
    pub measured: Vec<f64>,
    /// The model with the problem's coefficients (lag 0).
    pub before: Vec<f64>,
    /// The model with the fitted coefficients at the dataset's lag.
    pub after: Vec<f64>,
}

/// A calibration: its report, the calibrated fin, and the curves to plot.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The report.
    pub report: CalibrationReport,
    /// The fin with the fitted values.
    pub fin: FinParams,
    /// Every series, measured and modelled.
    pub curves: Vec<SeriesCurves>,
}

/// Calibrates `settings.fit` of `problem`'s fin on the data files (see the module docs); `gait`
/// is the motion of force series (default: the problem's).
pub fn calibrate(
    problem: &Problem,
    files: &[DataFile],
    gait: Option<&Gait>,
    settings: &CalibrationSettings,
) -> Result<Calibration, CalibrateError> {
    let fit = &settings.fit;
    if fit.is_empty() {
        return Err(CalibrateError::Settings { key: "--fit".into(), reason: "no coefficient to fit".into() });
    }
    if let Some(k) = settings.torque_constant_nm_per_a
        && !(k.is_finite() && k > 0.0)
    {
        return Err(CalibrateError::Settings {
            key: "--torque-constant-nm-per-a".into(),
            reason: format!("must be a finite number > 0 (got {k})"),
        });
    }
    if files.is_empty() {
        return Err(CalibrateError::Settings { key: "DATA".into(), reason: "no data file given".into() });
    }
    let datasets: Vec<Dataset> =
        files.iter().map(|f| Dataset::read(f, problem, gait, settings)).collect::<Result<_, _>>()?;
    for d in &datasets {
        for (channel, measured) in &d.series {
            if series_scale(*channel, measured) <= 0.0 {
                return Err(CalibrateError::Data {
                    file: d.name.clone(),
                    reason: format!("column `{}` is constant (or zero): it cannot weigh a fit", channel.name()),
                });
            }
        }
    }
    let base = &problem.fin;
    let rank = |reason: String| CalibrateError::RankDeficient { reason };

    // Each dataset's lag: fixed, or where its own fit (of what it determines) is best.
    let lags: Vec<Option<f64>> = datasets
        .iter()
        .map(|d| match (d.lag_scan, settings.lag) {
            (None, _) => Ok(None),
            (Some(_), Lag::Fixed(lag)) => Ok(Some(lag)),
            (Some(_), Lag::Auto) => scan_lag(d, base, fit).map(Some),
        })
        .collect::<Result<_, _>>()?;
    let designs: Vec<Design> = datasets
        .iter()
        .zip(&lags)
        .map(|(d, lag)| design(d, base, fit, lag.unwrap_or(0.0)))
        .collect::<Result<_, _>>()?;
    let joint = solve(&designs.iter().collect::<Vec<_>>(), fit).map_err(rank)?;
    let t = t_quantile(joint.degrees_of_freedom);
    let mut coefficients = Vec::with_capacity(fit.len());
    for (k, c) in fit.iter().enumerate() {
        let value = joint.values[k];
        let se = joint.standard_errors.as_ref().map(|s| s[k]);
        check_fitted(*c, value, se)?;
        coefficients.push(FittedValue {
            key: c.key(),
            table: c.table(),
            before: c.get(base),
            value,
            standard_error: se,
            interval_95: se.map(|se| [value - t * se, value + t * se]),
        });
    }
    let mut fitted_fin = base.clone();
    for (c, v) in fit.iter().zip(&joint.values) {
        c.set(&mut fitted_fin, *v);
    }
    let before = fin_with(base, &[], &[])?;
    let after = fin_with(&fitted_fin, &[], &[])?;

    let mut reports = Vec::with_capacity(datasets.len());
    let mut curves = Vec::new();
    for ((d, design), lag) in datasets.iter().zip(&designs).zip(&lags) {
        let series = series_reports(d, design, *lag, [&before, &after], &mut curves);
        reports.push(DatasetReport {
            file: d.name.clone(),
            kind: d.kind,
            lag_s: *lag,
            lag_scanned: lag.is_some() && settings.lag == Lag::Auto,
            series,
            alone: fit_alone(design, fit, &joint.values),
        });
    }
    let disagreements = if datasets.len() > 1 { disagreements(&reports) } else { Vec::new() };
    let report = CalibrationReport {
        problem: problem.name.clone(),
        coefficients,
        equations: designs.iter().map(|d| d.rhs.len()).sum(),
        degrees_of_freedom: joint.degrees_of_freedom,
        datasets: reports,
        disagreements,
    };
    Ok(Calibration { report, fin: fitted_fin, curves })
}

/// Each series of dataset `d` before (the problem's coefficients, lag 0) and after (the
/// fitted ones, the dataset's lag), and its curves for the plot.
fn series_reports(
    d: &Dataset,
    design: &Design,
    lag: Option<f64>,
    [before, after]: [&Fin; 2],
    curves: &mut Vec<SeriesCurves>,
) -> Vec<SeriesReport> {
    let lag_s = lag.unwrap_or(0.0);
    let model_before = d.respond(before, 0.0);
    let model_after = d.respond(after, lag_s);
    let mut series = Vec::with_capacity(d.series.len());
    for (s, (channel, measured)) in d.series.iter().enumerate() {
        let quality = |model: &[Option<f64>], fin: &Fin| SeriesFit {
            best_lag_s: d.lag_scan.map(|_| best_correlation_lag(d, fin, s)),
            ..series_fit(*channel, measured, model)
        };
        series.push(SeriesReport {
            column: channel.name(),
            samples: measured.len(),
            fitted: design.fitted[s],
            mean_measured: measured.iter().sum::<f64>() / measured.len() as f64,
            before: quality(&model_before[s], before),
            after: quality(&model_after[s], after),
        });
        let x = if d.time_s.is_empty() { (1..=measured.len()).map(|j| j as f64).collect() } else { d.time_s.clone() };
        curves.push(SeriesCurves {
            label: format!("{}: {}", d.name, channel.name()),
            time_s: x,
            measured: measured.clone(),
            before: model_before[s].iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
            after: model_after[s].iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
        });
    }
    series
}

/// Refuses a fitted value the model cannot take: negative, or outside the model's ranges.
fn check_fitted(c: Coefficient, value: f64, se: Option<f64>) -> Result<(), CalibrateError> {
    let err = |reason: String| CalibrateError::Implausible { key: c.key(), value: num(value), reason };
    let interval = se.map_or(String::new(), |se| format!(" ± {}", num(se)));
    if !value.is_finite() {
        return Err(err("not a number".into()));
    }
    if value < 0.0 {
        return Err(err(format!(
            "a coefficient of the model is ≥ 0 (the fit gives {}{interval}): the data do not follow the model's \
             dependence on it; check the signs and the time origin of the data, or fit fewer coefficients",
            num(value)
        )));
    }
    if c == Coefficient::AddedMass && value > FluidParams::MAX_ADDED_MASS_COEFFICIENT {
        return Err(err(format!("beyond the model's range [0, {}]", FluidParams::MAX_ADDED_MASS_COEFFICIENT)));
    }
    if c == Coefficient::Drag && !crate::replay::PLAUSIBLE_DRAG_COEFFICIENT.contains(&value) {
        return Err(err(format!(
            "outside the plausible {}..{}",
            crate::replay::PLAUSIBLE_DRAG_COEFFICIENT.start(),
            crate::replay::PLAUSIBLE_DRAG_COEFFICIENT.end()
        )));
    }
    Ok(())
}

/// The coefficients one dataset determines, fitted on it alone: all of them if it can, else the
/// largest well-determined subset (taken in `--fit` order), the others held at `held`.
fn fit_alone(design: &Design, fit: &[Coefficient], held: &[f64]) -> Vec<AloneValue> {
    let mut chosen: Vec<usize> = Vec::new();
    for k in 0..fit.len() {
        let mut trial = chosen.clone();
        trial.push(k);
        if solve(&[&sub_design(design, &trial, held)], &pick(fit, &trial)).is_ok() {
            chosen = trial;
        }
    }
    let solution = solve(&[&sub_design(design, &chosen, held)], &pick(fit, &chosen)).ok();
    fit.iter()
        .enumerate()
        .map(|(k, c)| {
            let position = chosen.iter().position(|&j| j == k);
            let (value, interval) = match (&solution, position) {
                (Some(s), Some(p)) => {
                    let t = t_quantile(s.degrees_of_freedom);
                    let v = s.values[p];
                    (Some(v), s.standard_errors.as_ref().map(|se| [v - t * se[p], v + t * se[p]]))
                }
                _ => (None, None),
            };
            AloneValue { key: c.key(), value, interval_95: interval }
        })
        .collect()
}

fn pick(fit: &[Coefficient], indices: &[usize]) -> Vec<Coefficient> {
    indices.iter().map(|&k| fit[k]).collect()
}

/// The design with only the columns `indices`, the other coefficients held at `held` (moved to
/// the right-hand side).
fn sub_design(design: &Design, indices: &[usize], held: &[f64]) -> Design {
    let mut rhs = design.rhs.clone();
    for (k, column) in design.columns.iter().enumerate() {
        if !indices.contains(&k) {
            rhs.iter_mut().zip(column).for_each(|(r, c)| *r -= held[k] * c);
        }
    }
    Design { rhs, columns: indices.iter().map(|&k| design.columns[k].clone()).collect(), fitted: design.fitted.clone() }
}

/// Lines naming the coefficients on which datasets fitted alone disagree: 95 % intervals that
/// do not overlap, or a value without interval outside another's interval.
fn disagreements(reports: &[DatasetReport]) -> Vec<String> {
    let mut lines = Vec::new();
    let keys: Vec<&'static str> = reports[0].alone.iter().map(|a| a.key).collect();
    for (k, key) in keys.iter().enumerate() {
        let values: Vec<(&str, f64, Option<[f64; 2]>)> = reports
            .iter()
            .filter_map(|r| r.alone[k].value.map(|v| (r.file.as_str(), v, r.alone[k].interval_95)))
            .collect();
        for a in 0..values.len() {
            for b in a + 1..values.len() {
                let (fa, va, ia) = values[a];
                let (fb, vb, ib) = values[b];
                let [la, ha] = ia.unwrap_or([va, va]);
                let [lb, hb] = ib.unwrap_or([vb, vb]);
                if ia.is_none() && ib.is_none() {
                    continue;
                }
                if ha < lb || hb < la {
                    let text = |f: &str, v: f64, i: Option<[f64; 2]>| match i {
                        Some([lo, hi]) => format!("{f} gives {} (95 %: {}..{})", num(v), num(lo), num(hi)),
                        None => format!("{f} gives {} (no residual to bound it)", num(v)),
                    };
                    lines.push(format!(
                        "{key}: {} but {}: the sources disagree, so one value cannot fit both; calibrate on each \
                         alone",
                        text(fa, va, ia),
                        text(fb, vb, ib)
                    ));
                }
            }
        }
    }
    lines
}

/// The lag where a dataset's own fit (of what it determines) leaves the least residual.
fn scan_lag(dataset: &Dataset, base: &FinParams, fit: &[Coefficient]) -> Result<f64, CalibrateError> {
    let at_zero = design(dataset, base, fit, 0.0)?;
    let problem_values: Vec<f64> = fit.iter().map(|c| c.get(base)).collect();
    let determined: Vec<usize> = {
        let alone = fit_alone(&at_zero, fit, &problem_values);
        (0..fit.len()).filter(|&k| alone[k].value.is_some()).collect()
    };
    if determined.is_empty() {
        return Ok(0.0);
    }
    // The others keep the problem's values (they are not fitted in `sub_fit`).
    let sub_fit = pick(fit, &determined);
    let rss = |lag: f64| -> Result<f64, CalibrateError> {
        let d = design(dataset, base, &sub_fit, lag)?;
        // Rows lost off a log's ends change the count: compare the mean square.
        Ok(solve(&[&d], &sub_fit).map_or(f64::INFINITY, |s| s.rss / d.rhs.len().max(1) as f64))
    };
    let grid = dataset.lag_grid();
    let mut best = (0.0, rss(0.0)?);
    for &lag in &grid {
        let value = rss(lag)?;
        if value < best.1 {
            best = (lag, value);
        }
    }
    let step = dataset.lag_scan.map_or(0.0, |(_, s)| s);
    golden_minimum(rss, best.0 - step, best.0 + step, best)
}

/// Golden-section search of `f` on [a, b] down to 1e-8 s, never worse than `start`.
fn golden_minimum(
    mut f: impl FnMut(f64) -> Result<f64, CalibrateError>,
    mut a: f64,
    mut b: f64,
    start: (f64, f64),
) -> Result<f64, CalibrateError> {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let mut best = start;
    let (mut c, mut d) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > 1e-8 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - ratio * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + ratio * (b - a);
            fd = f(d)?;
        }
        for (x, v) in [(c, fc), (d, fd)] {
            if v < best.1 {
                best = (x, v);
            }
        }
    }
    Ok(best.0)
}

/// The lag at which series `s`'s model (fin fixed) correlates best with its measurement: the
/// best of the scan grid, refined by golden section between its neighbours.
fn best_correlation_lag(dataset: &Dataset, fin: &Fin, s: usize) -> f64 {
    let (channel, measured) = &dataset.series[s];
    let misfit = |lag: f64| -> Result<f64, CalibrateError> {
        let model = &dataset.respond(fin, lag)[s];
        Ok(series_fit(*channel, measured, model).correlation.map_or(f64::INFINITY, |r| -r))
    };
    let mut best = (0.0, f64::INFINITY);
    for lag in dataset.lag_grid() {
        let value = misfit(lag).unwrap_or(f64::INFINITY);
        if value < best.1 {
            best = (lag, value);
        }
    }
    if !best.1.is_finite() {
        return 0.0;
    }
    let step = dataset.lag_scan.map_or(0.0, |(_, s)| s);
    golden_minimum(misfit, best.0 - step, best.0 + step, best).unwrap_or(best.0)
}

/// NRMSE, correlation and mean of a model series against the measured one (samples where the
/// model is defined).
fn series_fit(channel: Channel, measured: &[f64], model: &[Option<f64>]) -> SeriesFit {
    let pairs: Vec<(f64, f64)> = measured.iter().zip(model).filter_map(|(m, y)| y.map(|y| (*m, y))).collect();
    let n = pairs.len().max(1) as f64;
    let rms = (pairs.iter().map(|(m, y)| (m - y).powi(2)).sum::<f64>() / n).sqrt();
    let scale = series_scale(channel, measured);
    let (mean_m, mean_y) = (pairs.iter().map(|p| p.0).sum::<f64>() / n, pairs.iter().map(|p| p.1).sum::<f64>() / n);
    let correlation = (pairs.len() >= 3).then(|| {
        let (mut smy, mut smm, mut syy) = (0.0, 0.0, 0.0);
        for (m, y) in &pairs {
            smy += (m - mean_m) * (y - mean_y);
            smm += (m - mean_m).powi(2);
            syy += (y - mean_y).powi(2);
        }
        smy / (smm * syy).sqrt()
    });
    SeriesFit {
        nrmse_percent: 100.0 * rms / scale,
        correlation: correlation.filter(|r| r.is_finite()),
        best_lag_s: None,
        mean_model: mean_y,
    }
}

/// The problem file's text with the fitted values set (comments kept) and their 95 % intervals
/// as its `[uncertainty]` box (kept for coefficients not fitted); refused when the datasets
/// disagree.
pub fn calibrated_problem_text(problem_text: &str, report: &CalibrationReport) -> Result<String, CalibrateError> {
    if !report.consistent() {
        return Err(CalibrateError::Data {
            file: "DATA".into(),
            reason: format!("{}; nothing written", report.disagreements.join("; ")),
        });
    }
    let mut doc: toml_edit::DocumentMut = problem_text
        .parse()
        .map_err(|e: toml_edit::TomlError| CalibrateError::Model(format!("the problem file: {}", e.message())))?;
    for c in &report.coefficients {
        let table = c.table;
        let set = |item: &mut toml_edit::Item| {
            let mut value = toml_edit::value(c.value);
            if let (Some(old), Some(new)) = (item.as_value(), value.as_value_mut()) {
                *new.decor_mut() = old.decor().clone();
            }
            *item = value;
        };
        if table == "ray" && doc.get("rays").is_some_and(|r| r.is_array_of_tables()) {
            let rays = doc["rays"].as_array_of_tables_mut().expect("checked");
            for ray in rays.iter_mut() {
                set(ray.entry(c.key).or_insert(toml_edit::Item::None));
            }
        } else {
            if doc.get(table).is_none() {
                doc[table] = toml_edit::table();
            }
            set(&mut doc[table][c.key]);
        }
    }
    // The 95 % intervals become the [uncertainty] box the torque limits hold over (clamped to
    // the coefficients' ranges: ≥ 0, C_a ≤ 3).
    let intervals: Vec<(&str, [f64; 2])> =
        report.coefficients.iter().filter_map(|c| c.interval_95.map(|interval| (c.key, interval))).collect();
    if !intervals.is_empty() {
        if !doc.get("uncertainty").is_some_and(toml_edit::Item::is_table) {
            let mut table = toml_edit::Table::new();
            table.decor_mut().set_prefix(
                "\n# 95 % intervals of the calibration (finopt calibrate): the torque limits hold for every value in\n\
                 # this box, the objective is at the values above.\n",
            );
            doc["uncertainty"] = toml_edit::Item::Table(table);
        }
        for (key, [low, high]) in intervals {
            let high = if key == Coefficient::AddedMass.key() {
                high.min(FluidParams::MAX_ADDED_MASS_COEFFICIENT)
            } else {
                high
            };
            let mut array = toml_edit::Array::new();
            array.push(low.max(0.0));
            array.push(high);
            doc["uncertainty"][key] = toml_edit::value(array);
        }
    }
    let text = doc.to_string();
    Ok(text)
}
