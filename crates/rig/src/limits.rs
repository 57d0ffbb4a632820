//! An export's motion checked against the problem's limits at every instant, between the rows
//! too, ramps included.
//!
//! The commanded motion `q(t) = e(t) g(t + t0)` ([`RampedGait`]) is continuous between the rows of a
//! [`JointTable`]. For each ray and limited quantity `g` (q_i, q̇_i, τ_i, q_i − q_{i+1}) and side
//! `s = ±1`, every row is checked, and every discrete local maximum of `s·g` over the rows
//! (`r_k > r_{k−1}`, `r_k ≥ r_{k+1}`) brackets an interior maximum on `[t_{k−1}, t_{k+1}]`,
//! located by Brent's method ([`finopt_numerics::peaks`]); torques are evaluated from the two
//! neighbouring units only ([`Fin::ray_torque`]). With the true Coulomb sign τ_i jumps by
//! `2 k_ci` where q̇_i reverses, so in every row interval where q̇_i changes sign the one-sided
//! limits `τ_i|_{q̇_i = 0} ± k_ci` at the located reversal count too. A value exceeds its limit
//! when it is above it by more than [`FEASIBILITY_TOLERANCE`] relative (a NaN always does).
//! With servo units the angle a servo is commanded after rounding to counts (count → angle) must
//! hold the angle limit too. Under an uncertainty box ([`Limits::uncertainty`]) the torques are
//! checked so on the fin at every vertex of the box (a torque is affine in the coefficients, so
//! its extremes over the box are there), each row's torque recomputed on that fin.

use crate::motion::{Commanded, RampedGait};
use crate::table::{ExportError, JointTable, ServoSettings, Units, check_stop, check_stop_at};
pub use crate::table::{Found, LimitViolation};
use finopt_model::{Fin, FinState};
use finopt_numerics::peaks::{bracketed_maxima, sign_changes};
use finopt_problems::constraints::{ConstraintKind, FEASIBILITY_TOLERANCE};
use finopt_problems::gait::Gait;
use finopt_problems::optimization::Limits;
use serde::Serialize;
use std::sync::atomic::AtomicBool;

/// Which limits an export checked, and how.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LimitsChecked {
    /// `every-instant` (rows and between rows, ramps included).
    pub how: &'static str,
    /// The per-instant kinds checked (`torque`, `speed`, `angle`, `separation`), in that order.
    pub kinds: Vec<&'static str>,
    /// Whether the servo's commanded angles (counts → angle) were checked against the angle limit.
    pub servo_command_angle: bool,
    /// Under an uncertainty box, the box the torques were checked over (in words).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_over: Option<String>,
    /// The problem's limits that are means over a period (not a property of the motion's
    /// instants; not checked by export).
    pub not_checked: Vec<&'static str>,
}

impl LimitsChecked {
    /// `limits checked at every instant: torque, angle`, or `limits checked: none (…)`.
    pub fn text(&self) -> String {
        if self.kinds.is_empty() {
            return if self.not_checked.is_empty() {
                "limits checked: none (the problem has no [limits])".to_string()
            } else {
                format!(
                    "limits checked: none (the problem's [limits] are means over a period: {})",
                    self.not_checked.join(", ")
                )
            };
        }
        let servo =
            if self.servo_command_angle { ", and the servos' commanded angles after rounding to counts" } else { "" };
        let over = self.torque_over.as_ref().map_or(String::new(), |b| format!(" (torques for every {b})"));
        format!("limits checked at every instant: {}{over}{servo}", self.kinds.join(", "))
    }
}

/// The commanded motion at any instant, with reused buffers.
struct Motion<'a> {
    fin: &'a Fin,
    commanded: Box<dyn Commanded + 'a>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

impl Motion<'_> {
    fn at(&mut self, t: f64) {
        self.commanded.motion_at(t, &mut self.q, &mut self.qd, &mut self.qdd);
    }

    /// The quantity of `kind` of series `i` at `t`.
    fn value(&mut self, kind: ConstraintKind, i: usize, t: f64) -> f64 {
        self.at(t);
        match kind {
            ConstraintKind::Angle => self.q[i],
            ConstraintKind::Separation => self.q[i] - self.q[i + 1],
            ConstraintKind::Speed => self.qd[i],
            _ => self.fin.ray_torque(i, &FinState::clamped(&self.q, &self.qd, &self.qdd)),
        }
    }

    /// τ_i at `t` with ray i's rate set to 0: the middle of the Coulomb jump.
    fn torque_at_rest(&mut self, i: usize, t: f64) -> f64 {
        self.at(t);
        self.qd[i] = 0.0;
        self.fin.ray_torque(i, &FinState::clamped(&self.q, &self.qd, &self.qdd))
    }
}

/// Checks the whole ramped motion of `table` (the export of `gait` on `fin`) against `limits` at
/// every instant (see the module docs) and, for servo `units`, the commanded angles; the first
/// violation in time is the error (ties: angle, separation, speed, torque).
pub fn check_limits(
    fin: &Fin,
    gait: &Gait,
    table: &JointTable,
    limits: &Limits,
    units: &Units,
) -> Result<LimitsChecked, ExportError> {
    check_limits_until(fin, gait, table, limits, units, &AtomicBool::new(false))
}

/// [`check_limits`], stopping with [`ExportError::Interrupted`] soon after `stop` is set (it is
/// looked at every few thousand rows).
pub fn check_limits_until(
    fin: &Fin,
    gait: &Gait,
    table: &JointTable,
    limits: &Limits,
    units: &Units,
    stop: &AtomicBool,
) -> Result<LimitsChecked, ExportError> {
    let (ramp, duration, offset) = (table.settings.ramp_s, table.duration_s, table.gait_time_offset_s);
    let motion = || Box::new(RampedGait::new(gait, ramp, duration).with_gait_time_offset(offset)) as Box<dyn Commanded>;
    check_motion_limits_until(fin, &motion, table, limits, units, stop)
}

/// Checks the motion `commanded` makes (a fresh one per limited series), which `table`
/// samples, against `limits` at every instant (see the module docs) and, for servo `units`, the
/// commanded angles; the first violation in time is the error (ties: angle, separation, speed,
/// torque).
pub fn check_motion_limits<'a>(
    fin: &Fin,
    commanded: &dyn Fn() -> Box<dyn Commanded + 'a>,
    table: &JointTable,
    limits: &Limits,
    units: &Units,
) -> Result<LimitsChecked, ExportError> {
    check_motion_limits_until(fin, commanded, table, limits, units, &AtomicBool::new(false))
}

/// [`check_motion_limits`], stopping with [`ExportError::Interrupted`] soon after `stop` is set
/// (it is looked at every few thousand rows of each series).
pub fn check_motion_limits_until<'a>(
    fin: &Fin,
    commanded: &dyn Fn() -> Box<dyn Commanded + 'a>,
    table: &JointTable,
    limits: &Limits,
    units: &Units,
    stop: &AtomicBool,
) -> Result<LimitsChecked, ExportError> {
    let n = table.ray_count();
    if let Some(torque) = &limits.torque_nm
        && torque.len() != n
    {
        return Err(ExportError::Mismatch(format!("limits.torque_nm has {} entries for {n} rays", torque.len())));
    }
    // (kind, limits, vertex of the uncertainty box whose fin plays the torques).
    let mut series: Vec<(ConstraintKind, Vec<f64>, Option<usize>)> = Vec::new();
    if let Some(limit) = limits.angle_rad {
        series.push((ConstraintKind::Angle, vec![limit; n], None));
    }
    if let Some(limit) = limits.separation_rad {
        series.push((ConstraintKind::Separation, vec![limit; n.saturating_sub(1)], None));
    }
    if let Some(limit) = limits.speed_rad_s {
        series.push((ConstraintKind::Speed, vec![limit; n], None));
    }
    let uncertainty = limits.torque_nm.as_ref().and(limits.uncertainty.as_ref());
    let vertex_fins = match uncertainty {
        Some(b) => b.vertex_fins(fin).map_err(|e| ExportError::Mismatch(e.to_string()))?,
        None => Vec::new(),
    };
    if let Some(torque) = &limits.torque_nm {
        match uncertainty {
            Some(b) => series.extend((0..b.vertex_count()).map(|v| (ConstraintKind::Torque, torque.clone(), Some(v)))),
            None => series.push((ConstraintKind::Torque, torque.clone(), None)),
        }
    }
    let servo = match units {
        Units::Servo(servo) if limits.angle_rad.is_some() => Some(servo),
        _ => None,
    };
    let order = [ConstraintKind::Torque, ConstraintKind::Speed, ConstraintKind::Angle, ConstraintKind::Separation]
        .into_iter()
        .filter(|k| series.iter().any(|(s, _, _)| s == k));
    let checked = LimitsChecked {
        how: "every-instant",
        kinds: order.map(ConstraintKind::name).collect(),
        servo_command_angle: servo.is_some(),
        torque_over: uncertainty.map(|b| b.describe()),
        not_checked: [
            (ConstraintKind::MeanThrustFloor, limits.mean_thrust_min_n),
            (ConstraintKind::MeanPowerCap, limits.mean_power_max_w),
        ]
        .into_iter()
        .filter_map(|(k, l)| l.map(|_| k.name()))
        .collect(),
    };
    let mut first: Option<LimitViolation> = None;
    for (kind, limits, vertex) in &series {
        let mut motion = Motion {
            fin: vertex.map_or(fin, |v| &vertex_fins[v]),
            commanded: commanded(),
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
        };
        let at_coefficients = vertex.zip(uncertainty).map(|(v, b)| b.describe_vertex(v));
        for (i, &limit) in limits.iter().enumerate() {
            let where_ = Series { kind: *kind, ray: i, limit, at_coefficients: at_coefficients.as_deref() };
            check_series(&mut motion, table, &where_, &mut first, stop)?;
        }
    }
    if let (Some(servo), Some(limit)) = (servo, limits.angle_rad) {
        check_servo(servo, table, limit, &mut first, stop)?;
    }
    match first {
        Some(violation) => Err(ExportError::Limit(violation)),
        None => Ok(checked),
    }
}

/// Whether `value` (≥ 0 side of a limit) exceeds `limit` beyond the tolerance (NaN: always).
fn exceeds(value: f64, limit: f64) -> bool {
    value.is_nan() || value > limit * (1.0 + FEASIBILITY_TOLERANCE)
}

/// Keeps the earlier of `first` and `candidate`.
fn offer(first: &mut Option<LimitViolation>, candidate: LimitViolation) {
    if first.as_ref().is_none_or(|f| candidate.time_s < f.time_s) {
        *first = Some(candidate);
    }
}

/// One limited series: its kind, ray, limit and (under an uncertainty box) its vertex.
struct Series<'a> {
    kind: ConstraintKind,
    ray: usize,
    limit: f64,
    at_coefficients: Option<&'a str>,
}

/// One series' rows, interior peaks and (torques) Coulomb jumps.
/// Stops with [`ExportError::Interrupted`] once `stop` is set (looked at every few thousand
/// rows and between the steps).
fn check_series(
    motion: &mut Motion,
    table: &JointTable,
    series: &Series,
    first: &mut Option<LimitViolation>,
    stop: &AtomicBool,
) -> Result<(), ExportError> {
    let Series { kind, ray: i, limit, at_coefficients } = *series;
    let t = &table.time_s;
    check_stop(stop)?;
    let rows: Vec<f64> = match kind {
        ConstraintKind::Angle => table.angles_rad[i].clone(),
        ConstraintKind::Separation => {
            table.angles_rad[i].iter().zip(&table.angles_rad[i + 1]).map(|(a, b)| a - b).collect()
        }
        ConstraintKind::Speed => table.rates_rad_s[i].clone(),
        // A vertex fin's torques are not the table's (the nominal model's): recomputed.
        _ if at_coefficients.is_some() => {
            let mut rows = Vec::with_capacity(t.len());
            for (k, &time) in t.iter().enumerate() {
                check_stop_at(k, stop)?;
                rows.push(motion.value(kind, i, time));
            }
            rows
        }
        _ => table.torques_nm[i].clone(),
    };
    let report = |first: &mut Option<LimitViolation>, time_s: f64, value: f64, found: Found| {
        if exceeds(value, limit) {
            let value = kind.report_scale(value);
            let at_coefficients = at_coefficients.map(str::to_string);
            let limit = kind.report_scale(limit);
            offer(first, LimitViolation { kind, ray: i + 1, time_s, value, limit, found, at_coefficients });
        }
    };
    let k_last = rows.len().saturating_sub(1);
    for (k, &v) in rows.iter().enumerate() {
        check_stop_at(k, stop)?;
        report(first, t[k], v.abs(), Found::Row);
    }
    for side in [1.0, -1.0] {
        check_stop(stop)?;
        bracketed_maxima(
            rows.len(),
            false,
            |k| side * rows[k],
            |k| [t[k - 1], t[k], t[k + 1]],
            |s| side * motion.value(kind, i, s),
            |_, peak| report(first, peak.t, peak.value, Found::BetweenRows),
        );
    }
    let coulomb = motion.fin.rays()[i].coulomb_friction_nm;
    if kind != ConstraintKind::Torque || motion.fin.coulomb_smoothing_rad_s() > 0.0 || coulomb <= 0.0 {
        return Ok(());
    }
    check_stop(stop)?;
    let rates = &table.rates_rad_s[i];
    let mut reversals = Vec::new();
    let ends = |k: usize| ((t[k], rates[k]), (t[k + 1], rates[k + 1]));
    sign_changes(k_last, ends, |s| motion.value(ConstraintKind::Speed, i, s), |_, at| reversals.push(at));
    for at in reversals {
        // The one-sided limits τ_i|_{q̇_i = 0} ± k_ci.
        let tau = motion.torque_at_rest(i, at);
        report(first, at, tau.abs() + coulomb, Found::BetweenRows);
    }
    Ok(())
}

/// The servos' commanded angles `(count − centre)·range/counts` at every row against `limit`.
fn check_servo(
    servo: &ServoSettings,
    table: &JointTable,
    limit: f64,
    first: &mut Option<LimitViolation>,
    stop: &AtomicBool,
) -> Result<(), ExportError> {
    let limit_deg = limit.to_degrees();
    let per_count = servo.range_deg / f64::from(servo.counts);
    for (i, column) in table.angles_rad.iter().enumerate() {
        for (k, &q) in column.iter().enumerate() {
            check_stop_at(k, stop)?;
            let count = servo.raw_counts(i, q);
            let commanded = (count - servo.centre) * per_count;
            if exceeds(commanded.abs(), limit_deg) {
                let found = Found::ServoCommand(count as i64);
                let violation = LimitViolation {
                    kind: ConstraintKind::Angle,
                    ray: i + 1,
                    time_s: table.time_s[k],
                    value: commanded.abs(),
                    limit: limit_deg,
                    found,
                    at_coefficients: None,
                };
                offer(first, violation);
                break;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::{ExportSettings, build_table};
    use finopt_model::FinParams;

    #[test]
    fn a_crest_between_rows_is_found() {
        let fin = Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..FinParams::paper(2) }).unwrap();
        let gait = Gait::traveling_sine(2, 40.0, 180.0, 2.0).unwrap();
        // 100 Hz at 2 Hz: the crests θ = π/2 (ray 2: 3π/2) fall half-way between rows, whose largest |q| is
        // 40° cos(π/50) = 39.92°.
        let settings = ExportSettings { rate_hz: 100.0, periods: 2, ramp_s: 0.0, allow_coarse_rate: false };
        let table = build_table(&fin, &gait, settings).unwrap();
        let row_peak = table.angles_rad.iter().flatten().fold(0.0_f64, |m, q| m.max(q.abs())).to_degrees();
        assert!(row_peak < 39.95, "{row_peak}");
        let limits = Limits { angle_rad: Some(39.95_f64.to_radians()), ..Limits::default() };
        let err = check_limits(&fin, &gait, &table, &limits, &Units::Rad).unwrap_err();
        let ExportError::Limit(v) = err else { panic!("{err}") };
        // Ray 1's first crest: 2π · 2 Hz · t = π/2.
        assert_eq!((v.kind, v.ray, v.found), (ConstraintKind::Angle, 1, Found::BetweenRows));
        assert!((v.value - 40.0).abs() < 1e-9 && (v.time_s - 0.125).abs() < 1e-6, "{v:?}");
        assert!(v.to_string().contains("(by 0.0500 deg, 0.13 %)"), "{v}");
        let limits = Limits { angle_rad: Some(40.0_f64.to_radians()), ..Limits::default() };
        let checked = check_limits(&fin, &gait, &table, &limits, &Units::Rad).unwrap();
        assert_eq!(checked.kinds, ["angle"]);
    }

    #[test]
    fn a_value_that_is_not_a_number_is_named_without_nan_percent() {
        let v = LimitViolation {
            kind: ConstraintKind::Torque,
            ray: 1,
            time_s: 0.5,
            value: f64::NAN,
            limit: 0.5,
            found: Found::Row,
            at_coefficients: None,
        };
        assert_eq!(
            v.to_string(),
            "ray 1 exceeds the torque limit (limits.torque_nm) at t = 0.5000 s: |τ| is NaN, not a number within it \
             (limit 0.5 N m)"
        );
        let infinite = LimitViolation { value: f64::INFINITY, ..v };
        assert!(!infinite.to_string().contains('%'), "{infinite}");
    }
}
