//! What an export is made of and checked against, shared by the export and the limit checks:
//! the sampling settings ([`ExportSettings`]), the sampled joint table ([`JointTable`]), the
//! units of its columns and the servo encoding ([`Units`], [`ServoSettings`]), and the errors
//! ([`ExportError`], with a limit's first violation, [`LimitViolation`]). ([`crate::export`] builds tables and their columns, [`crate::limits`]
//! checks them: both use these, neither the other's.)

use finopt_numerics::display::num;
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::gait::Gait;

/// Most rows one export may hold.
pub const MAX_ROWS: f64 = 10_000_000.0;

/// Why an export failed. Keys are the settings' names (`rate_hz`, `servo_centre`, …).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExportError {
    /// A schedule's change breaks a limit however long its blend (and with the gaits' largest
    /// headroom): names the change and the violation.
    #[error("schedule: {0}")]
    BlendBreaksLimit(String),
    /// A setting is out of range.
    #[error("{key}: {reason}")]
    Invalid {
        /// The setting, e.g. `rate_hz`.
        key: String,
        /// Why.
        reason: String,
    },
    /// The settings ask for more than [`MAX_ROWS`] rows.
    #[error("rate_hz: {} rows exceed the maximum of {}: lower rate_hz, periods or ramp_s", num(*rows), num(MAX_ROWS))]
    TooManyRows {
        /// Rows asked for.
        rows: f64,
    },
    /// The gait or the limits do not fit the problem's fin.
    #[error("{0}")]
    Mismatch(String),
    /// The result was computed for another problem file (or its record cannot be read).
    #[error("{0}")]
    OtherProblem(String),
    /// The rate gives fewer than [`MIN_ROWS_PER_PERIOD`] rows per gait period.
    #[error(
        "rate_hz: {} Hz gives {} rows per period of the {} Hz gait; at least {MIN_ROWS_PER_PERIOD} are needed (≥ {} Hz)",
        num(*rate_hz),
        num(rate_hz / frequency_hz),
        num(*frequency_hz),
        num(MIN_ROWS_PER_PERIOD * frequency_hz)
    )]
    CoarseRate {
        /// The rate asked for, Hz.
        rate_hz: f64,
        /// The gait's frequency, Hz.
        frequency_hz: f64,
    },
    /// A value of the table is not a finite number (nothing is written).
    #[error("row {row}, column {column}: {value} is not a finite number; nothing was written")]
    NotFinite {
        /// Row, 1-based.
        row: usize,
        /// The column's name.
        column: String,
        /// The value.
        value: f64,
    },
    /// The motion exceeds one of the problem's limits (at a row, between rows or in a servo
    /// command).
    #[error("{0}")]
    Limit(LimitViolation),
    /// The export was stopped (its stop flag set, e.g. by Ctrl-C) before it was done; nothing
    /// is returned.
    #[error("interrupted before the export was done; nothing was written")]
    Interrupted,
    /// A servo position count falls outside `[0, counts − 1]`.
    #[error(
        "ray {ray} leaves the servo's position range at t = {time_s:.4} s: {value} counts outside [0, {limit}] counts \
         (by {excess} counts)",
        excess = (.value - .limit).abs()
    )]
    ServoRange {
        /// Ray, 1-based.
        ray: usize,
        /// Time of the sample, s.
        time_s: f64,
        /// The count.
        value: f64,
        /// The largest count.
        limit: f64,
    },
}

pub(crate) fn invalid(key: &str, reason: impl Into<String>) -> ExportError {
    ExportError::Invalid { key: key.to_string(), reason: reason.into() }
}

/// Rows between two looks at a stop flag in the loops over a table's rows (a look per row would
/// cost more than the row; this many take well under a millisecond).
pub(crate) const STOP_CHECK_ROWS: usize = 4096;

/// [`ExportError::Interrupted`] once `stop` is set.
pub(crate) fn check_stop(stop: &std::sync::atomic::AtomicBool) -> Result<(), ExportError> {
    if stop.load(std::sync::atomic::Ordering::Relaxed) { Err(ExportError::Interrupted) } else { Ok(()) }
}

/// [`check_stop`] at every [`STOP_CHECK_ROWS`]th row `k`.
pub(crate) fn check_stop_at(k: usize, stop: &std::sync::atomic::AtomicBool) -> Result<(), ExportError> {
    if k.is_multiple_of(STOP_CHECK_ROWS) { check_stop(stop) } else { Ok(()) }
}

/// Sampling of an export: servo rate, steady periods and ramp length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExportSettings {
    /// Servo update rate, Hz (> 0).
    pub rate_hz: f64,
    /// Steady periods (≥ 1).
    pub periods: u32,
    /// Length of each ramp, s (≥ 0; 0: no ramps).
    pub ramp_s: f64,
    /// Accept fewer than [`MIN_ROWS_PER_PERIOD`] rows per gait period (`--force`).
    pub allow_coarse_rate: bool,
}

impl ExportSettings {
    /// Checks the settings; errors name the setting.
    pub fn validate(&self) -> Result<(), ExportError> {
        crate::check_positive(self.rate_hz).map_err(|reason| invalid("rate_hz", reason))?;
        if self.periods == 0 {
            return Err(invalid("periods", "must be ≥ 1 (got 0)"));
        }
        if !(self.ramp_s == 0.0 || (MIN_RAMP_S..=MAX_RAMP_S).contains(&self.ramp_s)) {
            return Err(invalid(
                "ramp_s",
                format!(
                    "must be 0 (no ramps) or from {MIN_RAMP_S} to {MAX_RAMP_S} s (got {})",
                    finopt_problems::error::compact_number(self.ramp_s)
                ),
            ));
        }
        Ok(())
    }

    /// Checks that the rate samples the gait finely enough for a servo to follow it: at least
    /// [`MIN_ROWS_PER_PERIOD`] rows per period (`rate_hz ≥ 10 f`); a coarser table aliases the
    /// motion (a 3 Hz table of a 2 Hz gait plays a different motion).
    pub fn check_rate(&self, gait: &Gait) -> Result<(), ExportError> {
        if self.rate_hz < MIN_ROWS_PER_PERIOD * gait.frequency_hz {
            return Err(ExportError::CoarseRate { rate_hz: self.rate_hz, frequency_hz: gait.frequency_hz });
        }
        Ok(())
    }
}

/// Fewest rows per gait period an export accepts by default ([`ExportSettings::check_rate`]).
pub const MIN_ROWS_PER_PERIOD: f64 = 10.0;

/// The sampled joint table (one `Vec` per column; `angles_rad[i][k]` is ray i at row k).
#[derive(Clone, Debug, PartialEq)]
pub struct JointTable {
    /// The sampling.
    pub settings: ExportSettings,
    /// Total duration `2 ramp + periods/f` (without ramps: `periods/f`), s.
    pub duration_s: f64,
    /// Start and end of the steady periods, s.
    pub steady_s: [f64; 2],
    /// Row times, s.
    pub time_s: Vec<f64>,
    /// Angles per ray, rad.
    pub angles_rad: Vec<Vec<f64>>,
    /// Rates per ray, rad/s.
    pub rates_rad_s: Vec<Vec<f64>>,
    /// Accelerations per ray, rad/s².
    pub accelerations_rad_s2: Vec<Vec<f64>>,
    /// Predicted actuator torques per ray, N m.
    pub torques_nm: Vec<Vec<f64>>,
    /// Predicted thrust Fz, N.
    pub thrust_n: Vec<f64>,
    /// The gait's time at t = 0, s: rows follow `e(t) g(t + t0)` (module docs).
    pub gait_time_offset_s: f64,
}

impl JointTable {
    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.angles_rad.len()
    }

    /// Mean thrust over the rows of the steady periods (`steady_s[0] ≤ t < steady_s[1]`), N.
    pub fn mean_steady_thrust_n(&self) -> f64 {
        let [a, b] = self.steady_s;
        let eps = 1e-9 / self.settings.rate_hz;
        let (sum, count) = self
            .time_s
            .iter()
            .zip(&self.thrust_n)
            .filter(|&(&t, _)| t >= a - eps && t < b - eps)
            .fold((0.0, 0usize), |(s, c), (_, &f)| (s + f, c + 1));
        if count == 0 { 0.0 } else { sum / count as f64 }
    }

    /// Peak |τ_i| per ray over every row, N m.
    pub fn peak_torque_nm(&self) -> Vec<f64> {
        self.torques_nm.iter().map(|c| c.iter().fold(0.0_f64, |m, v| m.max(v.abs()))).collect()
    }
}

/// The shortest ramp in or out, s (a shorter one asks infinite accelerations of the servos).
pub const MIN_RAMP_S: f64 = 1e-3;
/// The longest ramp in or out, s (an hour).
pub const MAX_RAMP_S: f64 = 3600.0;

/// The smallest angle span of a servo's counts a table may use, degrees.
pub const MIN_SERVO_RANGE_DEG: f64 = 1.0;
/// The largest angle span of a servo's counts, degrees (ten turns).
pub const MAX_SERVO_RANGE_DEG: f64 = 3600.0;

/// Position encoding of a servo: `counts = round(centre + direction · q_deg · counts/range)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoSettings {
    /// Position counts over the range (Herkulex DRS-0201: 1024).
    pub counts: u32,
    /// Angle spanned by the counts, degrees (DRS-0201: 320).
    pub range_deg: f64,
    /// Count at q = 0 (DRS-0201: 512).
    pub centre: f64,
    /// +1 or −1 per ray.
    pub direction: Vec<i32>,
}

impl ServoSettings {
    /// Herkulex DRS-0201 defaults for `ray_count` rays (direction +1).
    pub fn drs_0201(ray_count: usize) -> Self {
        Self { counts: 1024, range_deg: 320.0, centre: 512.0, direction: vec![1; ray_count] }
    }

    /// The angle of ray `ray` (0-based) commanded by position `count`, rad:
    /// `(count − centre)·range/counts / direction` (the inverse of the export's encoding).
    pub fn angle_rad(&self, ray: usize, count: f64) -> f64 {
        let direction = f64::from(self.direction.get(ray).copied().unwrap_or(1));
        ((count - self.centre) * self.range_deg / f64::from(self.counts) / direction).to_radians()
    }

    /// Checks the settings for a fin of `ray_count` rays; errors name the setting.
    ///
    /// The range is [`MIN_SERVO_RANGE_DEG`] to [`MAX_SERVO_RANGE_DEG`]: beyond it every angle
    /// rounds to the centre count and the servos would not move.
    pub fn validate(&self, ray_count: usize) -> Result<(), ExportError> {
        if self.counts < 2 {
            return Err(invalid("servo_counts", format!("must be ≥ 2 (got {})", self.counts)));
        }
        let number = finopt_problems::error::compact_number;
        if !(MIN_SERVO_RANGE_DEG..=MAX_SERVO_RANGE_DEG).contains(&self.range_deg) {
            return Err(invalid(
                "servo_range_deg",
                format!(
                    "must be in [{MIN_SERVO_RANGE_DEG}, {MAX_SERVO_RANGE_DEG}] degrees (got {}; a servo spans \
                     from a few degrees to ten turns)",
                    number(self.range_deg)
                ),
            ));
        }
        let max = f64::from(self.counts - 1);
        if !(self.centre.is_finite() && (0.0..=max).contains(&self.centre)) {
            return Err(invalid("servo_centre", format!("must be in [0, {max}] (got {})", number(self.centre))));
        }
        if self.direction.len() != ray_count {
            return Err(invalid(
                "servo_direction",
                format!("needs one entry (+1 or −1) per ray: {ray_count} (got {})", self.direction.len()),
            ));
        }
        if let Some((i, d)) = self.direction.iter().enumerate().find(|(_, d)| d.abs() != 1) {
            return Err(invalid("servo_direction", format!("ray {}: must be 1 or -1 (got {d})", i + 1)));
        }
        Ok(())
    }

    /// The position count of ray `ray` (0-based) at `angle_rad`, unchecked.
    pub fn raw_counts(&self, ray: usize, angle_rad: f64) -> f64 {
        let q_deg = angle_rad.to_degrees();
        (self.centre + f64::from(self.direction[ray]) * q_deg * f64::from(self.counts) / self.range_deg).round()
    }

    /// The position count of ray `ray` (0-based) at `angle_rad` at time `time_s`; an error if it
    /// falls outside `[0, counts − 1]`.
    pub fn counts_at(&self, ray: usize, angle_rad: f64, time_s: f64) -> Result<i64, ExportError> {
        let c = self.raw_counts(ray, angle_rad);
        let max = f64::from(self.counts - 1);
        if !(0.0..=max).contains(&c) {
            return Err(ExportError::ServoRange { ray: ray + 1, time_s, value: c, limit: max });
        }
        Ok(c as i64)
    }
}

/// Units of the exported angle and rate columns.
#[derive(Clone, Debug, PartialEq)]
pub enum Units {
    /// rad, rad/s.
    Rad,
    /// deg, deg/s.
    Deg,
    /// Integer position counts, deg/s.
    Servo(ServoSettings),
}

impl Units {
    /// `rad`, `deg` or `servo`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Rad => "rad",
            Self::Deg => "deg",
            Self::Servo(_) => "servo",
        }
    }
}

/// The units of a table by name, before their servo settings are known.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum UnitsName {
    /// q in rad, q̇ in rad/s.
    #[default]
    Rad,
    /// q in degrees, q̇ in deg/s.
    Deg,
    /// q as integer servo position counts, q̇ in deg/s.
    Servo,
}

impl UnitsName {
    /// The units, with `servo` for [`UnitsName::Servo`] (called only for it).
    pub fn units(self, servo: impl FnOnce() -> ServoSettings) -> Units {
        match self {
            Self::Rad => Units::Rad,
            Self::Deg => Units::Deg,
            Self::Servo => Units::Servo(servo()),
        }
    }
}

impl finopt_numerics::Choice for UnitsName {
    const ALL: &'static [Self] = &[Self::Rad, Self::Deg, Self::Servo];

    fn name(self) -> &'static str {
        match self {
            Self::Rad => "rad",
            Self::Deg => "deg",
            Self::Servo => "servo",
        }
    }
}

/// Where a violation was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Found {
    /// At a row of the table.
    Row,
    /// Between two rows (a located peak, or a Coulomb jump's one-sided limit).
    BetweenRows,
    /// In the angle a servo is commanded at a row, after rounding to this count.
    ServoCommand(i64),
}

/// The first instant (in time) at which the motion exceeds a limit.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitViolation {
    /// The limit: torque, speed, angle or separation.
    pub kind: ConstraintKind,
    /// Ray, 1-based (for the separation: the first ray of the pair).
    pub ray: usize,
    /// Time, s.
    pub time_s: f64,
    /// The absolute value there, in [`LimitViolation::unit`].
    pub value: f64,
    /// The limit, in [`LimitViolation::unit`].
    pub limit: f64,
    /// Where it was found.
    pub found: Found,
    /// Under an uncertainty box, the vertex whose fin exceeds the torque limit, in words
    /// (`C_n = 3.08, C_a = 1.1`).
    pub at_coefficients: Option<String>,
}

impl LimitViolation {
    /// Unit of `value` and `limit`: the constraint kind's.
    pub fn unit(&self) -> &'static str {
        self.kind.unit()
    }
}

/// Decimals that show `x` with 2 significant digits, at least `min`, at most 15.
fn decimals(x: f64, min: i32) -> usize {
    let d = if x.is_finite() && x > 0.0 { 1 - x.log10().floor() as i32 } else { min };
    d.clamp(min, 15) as usize
}

impl std::fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (r, t, v, l, u) = (self.ray, self.time_s, self.value, self.limit, self.unit());
        let (who, symbol) = match self.kind {
            ConstraintKind::Separation => (format!("rays {r} and {} exceed", r + 1), format!("|q{r} − q{}|", r + 1)),
            ConstraintKind::Speed => (format!("ray {r} exceeds"), "|q̇|".to_string()),
            ConstraintKind::Torque => (format!("ray {r} exceeds"), "|τ|".to_string()),
            _ => (format!("ray {r} exceeds"), "|q|".to_string()),
        };
        let (who, symbol, place) = match self.found {
            Found::Row => (who, symbol, ""),
            Found::BetweenRows => (who, symbol, " (between rows)"),
            Found::ServoCommand(c) => (format!("ray {r}'s servo command exceeds"), format!("{c} counts: |q|"), ""),
        };
        let vertex = self.at_coefficients.as_ref().map_or(String::new(), |c| format!(" with {c} ([uncertainty])"));
        // A value that is not a number has no excess to state (and no `NaN %`).
        if !(v.is_finite() && l.is_finite() && l > 0.0) {
            let limit = if l.is_finite() { format!(" (limit {l} {u})") } else { String::new() };
            return write!(
                f,
                "{who} the {} limit ({}) at t = {t:.4} s{place}{vertex}: {symbol} is {v}, not a number within it{limit}",
                self.kind.name(),
                self.kind.file_key(),
            );
        }
        let excess = v - l;
        let percent = 100.0 * excess / l;
        let (d, p) = (decimals(excess, 4), decimals(percent, 1));
        write!(
            f,
            "{who} the {} limit ({}) at t = {t:.4} s{place}{vertex}: {symbol} = {v:.d$} {u} > {l:.d$} {u} (by \
             {excess:.d$} {u}, {percent:.p$} %)",
            self.kind.name(),
            self.kind.file_key(),
        )
    }
}
