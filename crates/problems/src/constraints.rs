//! The constraint list: every kind of limit, its name, unit and file key, the rows it makes, and
//! for an evaluated point every kind's worst margin and where it occurs.
//!
//! A constraint row's value is `c ≤ 0` scaled by its limit (see [`crate::optimization`]), so
//! the worst margin of a kind is its largest `c`: −0.2 means 20 % headroom at the tightest
//! sample, 0 means the limit is reached, +0.05 means it is exceeded by 5 %.

use crate::gait::degrees_of;
use crate::optimization::{Evaluation, OptimizationProblem};

/// Kind of a constraint row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConstraintKind {
    /// `±τ_i/τ_max − 1 ≤ 0` at a sample.
    Torque,
    /// `±q̇_i/q̇_max − 1 ≤ 0` at a sample.
    Speed,
    /// `±q_i/q_max − 1 ≤ 0` at a sample.
    Angle,
    /// `±(q_i − q_{i+1})/Δq_max − 1 ≤ 0` at a sample.
    Separation,
    /// `1 − F̄z/F_min ≤ 0` over the period.
    MeanThrustFloor,
    /// `P̄⁺/P_max − 1 ≤ 0` over the period.
    MeanPowerCap,
}

impl ConstraintKind {
    /// Short name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Torque => "torque",
            Self::Speed => "speed",
            Self::Angle => "angle",
            Self::Separation => "separation",
            Self::MeanThrustFloor => "mean_thrust_floor",
            Self::MeanPowerCap => "mean_power_cap",
        }
    }
}

/// What one constraint row measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConstraintInfo {
    /// The kind of limit.
    pub kind: ConstraintKind,
    /// The sample index (None for period constraints).
    pub sample: Option<usize>,
    /// The ray (or for separations, the first ray of the pair), 0-based (None for period ones).
    pub ray: Option<usize>,
    /// +1 for the upper side (`value ≤ limit`), −1 for the lower side (`−value ≤ limit`).
    pub side: i8,
}

/// Every constraint kind, in the order rows appear in an evaluation.
pub const CONSTRAINT_KINDS: [ConstraintKind; 6] = [
    ConstraintKind::Torque,
    ConstraintKind::Speed,
    ConstraintKind::Angle,
    ConstraintKind::Separation,
    ConstraintKind::MeanThrustFloor,
    ConstraintKind::MeanPowerCap,
];

/// The unit in which a kind's limit and value are reported.
pub fn limit_unit(kind: ConstraintKind) -> &'static str {
    match kind {
        ConstraintKind::Torque => "N m",
        ConstraintKind::Speed => "rad/s",
        ConstraintKind::Angle | ConstraintKind::Separation => "deg",
        ConstraintKind::MeanThrustFloor => "N",
        ConstraintKind::MeanPowerCap => "W",
    }
}

/// The problem-file key of a kind's limit.
pub fn limit_key(kind: ConstraintKind) -> &'static str {
    match kind {
        ConstraintKind::Torque => "limits.torque_nm",
        ConstraintKind::Speed => "limits.speed_rad_s",
        ConstraintKind::Angle => "limits.angle_deg",
        ConstraintKind::Separation => "limits.separation_deg",
        ConstraintKind::MeanThrustFloor => "limits.mean_thrust_min_n",
        ConstraintKind::MeanPowerCap => "limits.mean_power_max_w",
    }
}

/// How many rows of one kind a problem has at M samples per period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConstraintCount {
    /// The kind.
    pub kind: ConstraintKind,
    /// Rows per sample (2 sides × rays, or × ray pairs); 0 for a period constraint.
    pub rows_per_sample: usize,
    /// Samples per period M (1 for a period constraint).
    pub samples: usize,
    /// Total rows of this kind.
    pub rows: usize,
}

/// The rows of every kind the problem has (kinds without a limit are left out), in row order.
pub fn constraint_counts(problem: &OptimizationProblem, samples_per_period: usize) -> Vec<ConstraintCount> {
    let n = problem.ray_count();
    let l = &problem.limits;
    let mut out = Vec::new();
    for (kind, present, per) in [
        (ConstraintKind::Torque, l.torque_nm.is_some(), 2 * n),
        (ConstraintKind::Speed, l.speed_rad_s.is_some(), 2 * n),
        (ConstraintKind::Angle, l.angle_rad.is_some(), 2 * n),
        (ConstraintKind::Separation, l.separation_rad.is_some(), 2 * (n - 1)),
    ] {
        if present {
            let m = samples_per_period;
            out.push(ConstraintCount { kind, rows_per_sample: per, samples: m, rows: per * m });
        }
    }
    for (kind, present) in [
        (ConstraintKind::MeanThrustFloor, l.mean_thrust_min_n.is_some()),
        (ConstraintKind::MeanPowerCap, l.mean_power_max_w.is_some()),
    ] {
        if present {
            out.push(ConstraintCount { kind, rows_per_sample: 0, samples: 1, rows: 1 });
        }
    }
    out
}

/// The worst row of one constraint kind at an evaluated point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KindReport {
    /// The kind.
    pub kind: ConstraintKind,
    /// Number of rows of this kind.
    pub rows: usize,
    /// The largest scaled value `c` of the kind (≤ 0 satisfied).
    pub worst_margin: f64,
    /// Index of that row among all constraints.
    pub row: usize,
    /// Its sample index j (None for a period constraint).
    pub sample: Option<usize>,
    /// Its time `t_j = j/(M f)`, s (None for a period constraint).
    pub time_s: Option<f64>,
    /// Its ray, 0-based (for a separation the first ray of the pair; None for a period one).
    pub ray: Option<usize>,
    /// +1 where the quantity reaches `+limit`, −1 where it reaches `−limit` (None for a
    /// period constraint).
    pub side: Option<i8>,
    /// The limit of that row, in [`limit_unit`] (the torque limit of that ray).
    pub limit: f64,
    /// The limited quantity at that row, in [`limit_unit`] (signed: τ_i, q̇_i, q_i or
    /// q_i − q_{i+1}; F̄z or P̄⁺ for a period constraint).
    pub value: f64,
}

impl KindReport {
    /// Whether every row of the kind holds (`c ≤ 0`).
    pub fn satisfied(&self) -> bool {
        self.worst_margin <= 0.0
    }
}

/// The worst row of every kind of `evaluation`, an evaluation of `problem` at `x` with
/// `samples_per_period` samples, in the order of [`constraint_counts`].
///
/// Panics if `evaluation` has another number of constraints than `problem` at that M.
pub fn worst_by_kind(
    problem: &OptimizationProblem,
    x: &[f64],
    evaluation: &Evaluation,
    samples_per_period: usize,
) -> Vec<KindReport> {
    let info = problem.constraint_info(samples_per_period);
    assert_eq!(info.len(), evaluation.constraints.len(), "evaluation at another M");
    let frequency = problem.frequency_hz(x);
    let l = &problem.limits;
    let mut out: Vec<KindReport> = Vec::new();
    for (row, (info, &c)) in info.iter().zip(&evaluation.constraints).enumerate() {
        let (limit, sign_value) = match info.kind {
            ConstraintKind::Torque => {
                let limit = l.torque_nm.as_ref().map_or(f64::NAN, |t| t[info.ray.unwrap_or(0)]);
                (limit, (c + 1.0) * limit)
            }
            ConstraintKind::Speed => {
                let limit = l.speed_rad_s.unwrap_or(f64::NAN);
                (limit, (c + 1.0) * limit)
            }
            ConstraintKind::Angle => {
                let limit = l.angle_rad.map_or(f64::NAN, degrees_of);
                (limit, (c + 1.0) * limit)
            }
            ConstraintKind::Separation => {
                let limit = l.separation_rad.map_or(f64::NAN, degrees_of);
                (limit, (c + 1.0) * limit)
            }
            ConstraintKind::MeanThrustFloor => {
                let limit = l.mean_thrust_min_n.unwrap_or(f64::NAN);
                (limit, (1.0 - c) * limit)
            }
            ConstraintKind::MeanPowerCap => {
                let limit = l.mean_power_max_w.unwrap_or(f64::NAN);
                (limit, (c + 1.0) * limit)
            }
        };
        let periodic = info.sample.is_some();
        let report = KindReport {
            kind: info.kind,
            rows: 1,
            worst_margin: c,
            row,
            sample: info.sample,
            time_s: info.sample.map(|j| j as f64 / (samples_per_period as f64 * frequency)),
            ray: info.ray,
            side: periodic.then_some(info.side),
            limit,
            // c = side·v/limit − 1 at a sample, so v = side·(c + 1)·limit.
            value: if periodic { f64::from(info.side) * sign_value } else { sign_value },
        };
        match out.iter_mut().find(|r| r.kind == info.kind) {
            None => out.push(report),
            Some(existing) => {
                let rows = existing.rows + 1;
                // The first row wins ties, and a NaN row is never hidden.
                if c > existing.worst_margin || (c.is_nan() && !existing.worst_margin.is_nan()) {
                    *existing = report;
                }
                existing.rows = rows;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;
    use crate::optimization::EvaluationRequest;

    fn load(name: &str) -> OptimizationProblem {
        let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        Problem::from_path(path).unwrap().optimization.unwrap()
    }

    #[test]
    fn counts_cover_every_row() {
        let problem = load("eight_ray_fourier");
        let counts = constraint_counts(&problem, 64);
        let kinds: Vec<_> = counts.iter().map(|c| c.kind).collect();
        assert_eq!(kinds, [ConstraintKind::Torque, ConstraintKind::Angle, ConstraintKind::Separation]);
        assert_eq!(counts[0].rows, 2 * 8 * 64);
        assert_eq!(counts[2].rows, 2 * 7 * 64);
        assert_eq!(counts.iter().map(|c| c.rows).sum::<usize>(), problem.constraint_count(64));
        let efficiency = load("two_ray_efficiency");
        let counts = constraint_counts(&efficiency, 16);
        assert_eq!(counts.iter().map(|c| c.rows).sum::<usize>(), efficiency.constraint_count(16));
        assert_eq!(counts[1].kind, ConstraintKind::MeanThrustFloor);
    }

    #[test]
    fn worst_rows_locate_the_limits() {
        let problem = load("two_ray_efficiency");
        let x = [44.0, 40.0];
        let m = 32;
        let request = EvaluationRequest { samples_per_period: Some(m), samples: true, ..EvaluationRequest::values() };
        let evaluation = problem.evaluate(&x, &request);
        let reports = worst_by_kind(&problem, &x, &evaluation, m);
        assert_eq!(reports.len(), 2);
        let torque = reports[0];
        assert_eq!(torque.rows, 2 * 2 * m);
        let worst = evaluation.constraints.iter().take(torque.rows).cloned().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(torque.worst_margin, worst);
        // The reported value is the torque of that ray at that sample.
        let samples = evaluation.samples.as_ref().unwrap();
        let (j, i) = (torque.sample.unwrap(), torque.ray.unwrap());
        approx::assert_relative_eq!(torque.value, samples[j].torque_nm[i], max_relative = 1e-12);
        approx::assert_relative_eq!(torque.time_s.unwrap(), samples[j].time_s, max_relative = 1e-12);
        assert_eq!(torque.limit, 0.5);
        let floor = reports[1];
        assert_eq!((floor.rows, floor.sample, floor.side), (1, None, None));
        approx::assert_relative_eq!(floor.value, evaluation.mean_thrust_n, max_relative = 1e-12);
        assert_eq!(floor.satisfied(), evaluation.mean_thrust_n >= 0.3);
    }
}
