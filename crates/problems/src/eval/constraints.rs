//! The constraint list: every kind of limit, its name, unit and file key, the rows it makes, and
//! for an evaluated point every kind's worst margin and where it occurs.
//!
//! A constraint row's value is `c ≤ 0` scaled by its limit (see [`crate::optimization`]), so
//! the worst margin of a kind is its largest `c`: −0.2 means 20 % headroom at the tightest
//! sample, 0 means the limit is reached, +0.05 means it is exceeded by 5 %.

use crate::gait::degrees_of;

/// The largest scaled constraint value `c` still called feasible, everywhere finopt judges a
/// point (optimize, evaluate, check, export): 1e-7 of a limit. A row that is NaN is never
/// feasible.
pub const FEASIBILITY_TOLERANCE: f64 = 1e-7;

/// Whether a scaled constraint value holds within [`FEASIBILITY_TOLERANCE`] (false for NaN).
pub fn within_tolerance(c: f64) -> bool {
    c <= FEASIBILITY_TOLERANCE
}

/// Actuator and membrane limits; every one is optional.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Limits {
    /// Peak |τ_i| per ray, N m (one entry per ray).
    pub torque_nm: Option<Vec<f64>>,
    /// Peak |q̇_i|, rad/s.
    pub speed_rad_s: Option<f64>,
    /// Peak |q_i|, rad.
    pub angle_rad: Option<f64>,
    /// Peak |q_i − q_{i+1}|, rad.
    pub separation_rad: Option<f64>,
    /// Floor on the mean thrust F̄z, N.
    pub mean_thrust_min_n: Option<f64>,
    /// Cap on the mean positive mechanical power P̄⁺, W.
    pub mean_power_max_w: Option<f64>,
    /// A demanded mean thrust, held within a band (a thrust map's point; not a problem-file key).
    pub mean_thrust_demand: Option<ThrustDemand>,
    /// The coefficient box over which every torque limit holds (the file's `[uncertainty]`):
    /// one torque block per vertex of the box, each played on the fin at that vertex.
    pub uncertainty: Option<finopt_model::CoefficientBox>,
}

/// A demanded mean thrust `F_d`, held as two rows `±(F̄z − F_d)/F_s − β ≤ 0` (β =
/// [`DEMAND_BAND`]): the mean thrust within `β F_s` of the demand, F_s the map's thrust scale
/// (the largest |thrust| it spans, so that a zero demand has a band too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustDemand {
    /// The demanded mean thrust F_d, N (negative: reverse).
    pub target_n: f64,
    /// The scale F_s the band is relative to, N (> 0).
    pub scale_n: f64,
}

/// The half-width of a [`ThrustDemand`]'s band, relative to its scale: 1e-6.
pub const DEMAND_BAND: f64 = 1e-6;

/// Kind of a constraint row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ConstraintKind {
    /// `±τ_i/τ_max − 1 ≤ 0` at a sample (or over a sample interval).
    Torque,
    /// `±q̇_i/q̇_max − 1 ≤ 0` at a sample (or over a sample interval).
    Speed,
    /// `±q_i/q_max − 1 ≤ 0` at a sample (or over a sample interval).
    Angle,
    /// `±(q_i − q_{i+1})/Δq_max − 1 ≤ 0` at a sample (or over a sample interval).
    Separation,
    /// `1 − F̄z/F_min ≤ 0` over the period.
    MeanThrustFloor,
    /// `P̄⁺/P_max − 1 ≤ 0` over the period.
    MeanPowerCap,
    /// `±(F̄z − F_d)/F_s − β ≤ 0` over the period (a [`ThrustDemand`]; side +1 then −1).
    MeanThrustDemand,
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
            Self::MeanThrustDemand => "mean_thrust_demand",
        }
    }

    /// The unit in which the kind's limit and value are reported.
    pub fn unit(self) -> &'static str {
        match self {
            Self::Torque => "N m",
            Self::Speed => "rad/s",
            Self::Angle | Self::Separation => "deg",
            Self::MeanThrustFloor | Self::MeanThrustDemand => "N",
            Self::MeanPowerCap => "W",
        }
    }

    /// The problem-file key of the kind's limit.
    pub fn file_key(self) -> &'static str {
        match self {
            Self::Torque => "limits.torque_nm",
            Self::Speed => "limits.speed_rad_s",
            Self::Angle => "limits.angle_deg",
            Self::Separation => "limits.separation_deg",
            Self::MeanThrustFloor => "limits.mean_thrust_min_n",
            Self::MeanPowerCap => "limits.mean_power_max_w",
            Self::MeanThrustDemand => "map demand",
        }
    }

    /// Whether the kind limits a quantity at every instant (rows per sample) rather than a
    /// mean over the period (one row).
    pub fn is_instant(self) -> bool {
        matches!(self, Self::Torque | Self::Speed | Self::Angle | Self::Separation)
    }

    /// A quantity or limit in the model's units (rad for angles) in [`ConstraintKind::unit`]
    /// (degrees for angles and separations): the one conversion every report uses.
    pub fn report_scale(self, value: f64) -> f64 {
        match self {
            Self::Angle | Self::Separation => degrees_of(value),
            _ => value,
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
    /// For a torque row under [`Limits::uncertainty`], the vertex of the box it is played at.
    pub vertex: Option<usize>,
}

/// The unit in which a kind's limit and value are reported ([`ConstraintKind::unit`]).
pub fn limit_unit(kind: ConstraintKind) -> &'static str {
    kind.unit()
}

/// One per-sample block of rows: a kind and the limit of each of its series (rays, or ray
/// pairs for separations). Each series makes two rows per sample, side +1 then side −1.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleBlock {
    /// The kind (one of the instant kinds).
    pub kind: ConstraintKind,
    /// The limit of each series, in the model's units (N m, rad/s, rad).
    pub limits: Vec<f64>,
    /// For a torque block under [`Limits::uncertainty`], the vertex of the box whose fin plays it.
    pub vertex: Option<usize>,
}

impl SampleBlock {
    /// Number of series (rays, or ray pairs).
    pub fn series(&self) -> usize {
        self.limits.len()
    }

    /// Rows of the block per sample: two sides per series.
    pub fn rows(&self) -> usize {
        2 * self.series()
    }
}

/// One constraint over the whole period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodRow {
    /// The kind (mean thrust floor, mean power cap or a side of a thrust demand).
    pub kind: ConstraintKind,
    /// Its limit, N or W (a demand's F_d).
    pub limit: f64,
    /// +1, or −1 for the lower side of a thrust demand.
    pub side: i8,
    /// What the row is relative to: the limit, or a demand's F_s.
    pub scale: f64,
}

impl PeriodRow {
    /// A row of `kind` with `limit`, side +1, relative to the limit.
    fn of_limit(kind: ConstraintKind, limit: f64) -> Self {
        Self { kind, limit, side: 1, scale: limit }
    }

    /// The row's value `c` at mean thrust `mean_thrust_n` and mean positive power
    /// `mean_positive_power_w`.
    pub fn value(&self, mean_thrust_n: f64, mean_positive_power_w: f64) -> f64 {
        match self.kind {
            ConstraintKind::MeanThrustFloor => 1.0 - mean_thrust_n / self.limit,
            ConstraintKind::MeanThrustDemand => {
                f64::from(self.side) * (mean_thrust_n - self.limit) / self.scale - DEMAND_BAND
            }
            _ => mean_positive_power_w / self.limit - 1.0,
        }
    }

    /// The row's derivative along a direction in which F̄z changes by `d_thrust` and P̄⁺ by
    /// `d_positive_power` (the row is linear in the two means).
    pub fn derivative(&self, d_thrust: f64, d_positive_power: f64) -> f64 {
        match self.kind {
            ConstraintKind::MeanThrustFloor => -d_thrust / self.limit,
            ConstraintKind::MeanThrustDemand => f64::from(self.side) * d_thrust / self.scale,
            _ => d_positive_power / self.limit,
        }
    }

    /// The mean (F̄z or P̄⁺) at which the row's value is `c`.
    pub fn quantity(&self, c: f64) -> f64 {
        match self.kind {
            ConstraintKind::MeanThrustFloor => (1.0 - c) * self.limit,
            ConstraintKind::MeanThrustDemand => self.limit + f64::from(self.side) * (c + DEMAND_BAND) * self.scale,
            _ => (c + 1.0) * self.limit,
        }
    }
}

/// The one ordered list of a problem's constraints: per sample the blocks in order (torque,
/// one block per vertex of [`Limits::uncertainty`] when it is set; speed, angle, separation;
/// each series two rows, side +1 then −1), then the period rows (mean thrust floor, mean power
/// cap). Every row count, row description and the evaluation's row writing iterate it.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintLayout {
    /// The per-sample blocks, in row order (kinds without a limit are left out).
    pub blocks: Vec<SampleBlock>,
    /// The period rows, in row order, after every sample's rows.
    pub period: Vec<PeriodRow>,
    /// The box the torque blocks' vertices come from ([`Limits::uncertainty`]).
    pub uncertainty: Option<finopt_model::CoefficientBox>,
}

impl ConstraintLayout {
    /// The layout of `limits` on a fin of `ray_count` rays.
    pub fn new(limits: &Limits, ray_count: usize) -> Self {
        let n = ray_count;
        let mut blocks = Vec::new();
        if let Some(torque) = &limits.torque_nm {
            match &limits.uncertainty {
                Some(vertices) => blocks.extend((0..vertices.vertex_count()).map(|v| SampleBlock {
                    kind: ConstraintKind::Torque,
                    limits: torque.clone(),
                    vertex: Some(v),
                })),
                None => blocks.push(SampleBlock { kind: ConstraintKind::Torque, limits: torque.clone(), vertex: None }),
            }
        }
        let mut block = |kind, limits: Option<Vec<f64>>| {
            if let Some(limits) = limits {
                blocks.push(SampleBlock { kind, limits, vertex: None });
            }
        };
        block(ConstraintKind::Speed, limits.speed_rad_s.map(|v| vec![v; n]));
        block(ConstraintKind::Angle, limits.angle_rad.map(|v| vec![v; n]));
        block(ConstraintKind::Separation, limits.separation_rad.map(|v| vec![v; n.saturating_sub(1)]));
        let mut period = Vec::new();
        if let Some(limit) = limits.mean_thrust_min_n {
            period.push(PeriodRow::of_limit(ConstraintKind::MeanThrustFloor, limit));
        }
        if let Some(limit) = limits.mean_power_max_w {
            period.push(PeriodRow::of_limit(ConstraintKind::MeanPowerCap, limit));
        }
        if let Some(demand) = limits.mean_thrust_demand {
            for side in [1, -1] {
                let (kind, limit, scale) = (ConstraintKind::MeanThrustDemand, demand.target_n, demand.scale_n);
                period.push(PeriodRow { kind, limit, side, scale });
            }
        }
        let uncertainty = limits.torque_nm.as_ref().and(limits.uncertainty.clone());
        Self { blocks, period, uncertainty }
    }

    /// Rows per sample.
    pub fn rows_per_sample(&self) -> usize {
        self.blocks.iter().map(SampleBlock::rows).sum()
    }

    /// Number of rows at `samples_per_period` samples.
    pub fn row_count(&self, samples_per_period: usize) -> usize {
        samples_per_period * self.rows_per_sample() + self.period.len()
    }

    /// The first row of each block within a sample's rows.
    pub fn block_offsets(&self) -> Vec<usize> {
        let mut offset = 0;
        self.blocks
            .iter()
            .map(|b| {
                let first = offset;
                offset += b.rows();
                first
            })
            .collect()
    }

    /// What each row measures, at `samples_per_period` samples.
    pub fn info(&self, samples_per_period: usize) -> Vec<ConstraintInfo> {
        let mut out = Vec::with_capacity(self.row_count(samples_per_period));
        for sample in 0..samples_per_period {
            for block in &self.blocks {
                for ray in 0..block.series() {
                    for side in [1, -1] {
                        let (kind, vertex) = (block.kind, block.vertex);
                        out.push(ConstraintInfo { kind, sample: Some(sample), ray: Some(ray), side, vertex });
                    }
                }
            }
        }
        for row in &self.period {
            out.push(ConstraintInfo { kind: row.kind, sample: None, ray: None, side: row.side, vertex: None });
        }
        out
    }

    /// What row `row` measures at `samples_per_period` samples (without listing every row).
    ///
    /// Panics if the row is out of range.
    pub fn info_of_row(&self, row: usize, samples_per_period: usize) -> ConstraintInfo {
        let per_sample = self.rows_per_sample();
        let sampled = samples_per_period * per_sample;
        if row >= sampled {
            let PeriodRow { kind, side, .. } = self.period[row - sampled];
            return ConstraintInfo { kind, sample: None, ray: None, side, vertex: None };
        }
        let (sample, mut within) = (row / per_sample, row % per_sample);
        for block in &self.blocks {
            if within < block.rows() {
                let side = if within % 2 == 0 { 1 } else { -1 };
                let (kind, ray, vertex) = (block.kind, Some(within / 2), block.vertex);
                return ConstraintInfo { kind, sample: Some(sample), ray, side, vertex };
            }
            within -= block.rows();
        }
        unreachable!("row {row} within a sample's rows")
    }

    /// The rows of every kind (kinds without a limit are left out; a kind's blocks, one per
    /// vertex for torques under an uncertainty box, together), in row order.
    pub fn counts(&self, samples_per_period: usize) -> Vec<ConstraintCount> {
        let m = samples_per_period;
        let mut out: Vec<ConstraintCount> = Vec::new();
        for b in &self.blocks {
            match out.iter_mut().find(|c| c.kind == b.kind) {
                Some(count) => {
                    count.rows_per_sample += b.rows();
                    count.rows += b.rows() * m;
                }
                None => out.push(ConstraintCount {
                    kind: b.kind,
                    rows_per_sample: b.rows(),
                    samples: m,
                    rows: b.rows() * m,
                }),
            }
        }
        out.extend(self.period.iter().map(|p| ConstraintCount {
            kind: p.kind,
            rows_per_sample: 0,
            samples: 1,
            rows: 1,
        }));
        out
    }

    /// The limit of a row, in the model's units, or None if the layout has no such row.
    pub fn limit_of(&self, info: &ConstraintInfo) -> Option<f64> {
        if info.kind.is_instant() {
            let block = self.blocks.iter().find(|b| b.kind == info.kind && b.vertex == info.vertex)?;
            block.limits.get(info.ray?).copied()
        } else {
            self.period.iter().find(|p| p.kind == info.kind).map(|p| p.limit)
        }
    }

    /// The worst row of each (kind, ray) of the per-instant kinds among `constraints` (an
    /// evaluation's rows at `samples_per_period` samples; both sides and every vertex of an
    /// uncertainty box together), as `(row, its info)` in the order each (kind, ray) first
    /// appears: the one per-(kind, ray) reduction behind located peaks and their plots. The
    /// first row wins ties, and a NaN row is never hidden.
    ///
    /// Panics if `constraints` has another number of rows than the layout at that M.
    pub fn worst_by_kind_and_ray(
        &self,
        constraints: &[f64],
        samples_per_period: usize,
    ) -> Vec<(usize, ConstraintInfo)> {
        let info = self.info(samples_per_period);
        assert_eq!(info.len(), constraints.len(), "evaluation at another M");
        let mut out: Vec<(usize, ConstraintInfo)> = Vec::new();
        for (row, (info, &c)) in info.into_iter().zip(constraints).enumerate() {
            if !info.kind.is_instant() || info.ray.is_none() {
                continue;
            }
            match out.iter_mut().find(|(_, o)| o.kind == info.kind && o.ray == info.ray) {
                None => out.push((row, info)),
                Some(entry) => {
                    let worst = constraints[entry.0];
                    if c > worst || (c.is_nan() && !worst.is_nan()) {
                        *entry = (row, info);
                    }
                }
            }
        }
        out
    }

    /// The worst row of every kind among `constraints` (an evaluation's rows at
    /// `samples_per_period` samples of a gait of frequency `frequency_hz`), in the order of
    /// [`ConstraintLayout::counts`]. `row_times_s`, if given, is the time of each row's worst
    /// instant (continuous rows); else a row's time is its sample's.
    ///
    /// Panics if `constraints` has another number of rows than the layout at that M.
    pub fn worst_by_kind(
        &self,
        constraints: &[f64],
        row_times_s: Option<&[f64]>,
        frequency_hz: f64,
        samples_per_period: usize,
    ) -> Vec<KindReport> {
        let info = self.info(samples_per_period);
        assert_eq!(info.len(), constraints.len(), "evaluation at another M");
        let mut out: Vec<KindReport> = Vec::new();
        for (row, (info, &c)) in info.iter().zip(constraints).enumerate() {
            let limit = info.kind.report_scale(self.limit_of(info).unwrap_or(f64::NAN));
            let periodic = info.sample.is_some();
            // c = side·v/limit − 1 at a sample, so v = side·(c + 1)·limit; a period row says.
            let sampled_rows = constraints.len() - self.period.len();
            let value = match row.checked_sub(sampled_rows) {
                Some(k) if !periodic => self.period[k].quantity(c),
                _ => f64::from(info.side) * (c + 1.0) * limit,
            };
            let time_s = match (info.sample, row_times_s) {
                (None, _) => None,
                (Some(_), Some(times)) => Some(times[row]),
                (Some(j), None) => Some(j as f64 / (samples_per_period as f64 * frequency_hz)),
            };
            let report = KindReport {
                kind: info.kind,
                rows: 1,
                worst_margin: c,
                row,
                sample: info.sample,
                time_s,
                ray: info.ray,
                side: periodic.then_some(info.side),
                vertex: info.vertex,
                limit,
                value,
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
}

/// A problem whose constraints follow a [`ConstraintLayout`] (for the free functions below).
pub trait Constrained {
    /// The problem's constraint layout.
    fn constraint_layout(&self) -> ConstraintLayout;
    /// The gait frequency at `x`, Hz.
    fn frequency_hz(&self, x: &[f64]) -> f64;
}

/// An evaluated point's constraint rows (for [`worst_by_kind`]).
pub trait ConstraintRows {
    /// The rows' values, in layout order.
    fn constraint_values(&self) -> &[f64];
    /// The time of each row's worst instant, s, where known (continuous rows).
    fn row_times_s(&self) -> Option<&[f64]> {
        None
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
pub fn constraint_counts(problem: &impl Constrained, samples_per_period: usize) -> Vec<ConstraintCount> {
    problem.constraint_layout().counts(samples_per_period)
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
    /// Its time, s: with continuous rows the row's worst instant, else `t_j = j/(M f)` (None
    /// for a period constraint).
    pub time_s: Option<f64>,
    /// Its ray, 0-based (for a separation the first ray of the pair; None for a period one).
    pub ray: Option<usize>,
    /// +1 where the quantity reaches `+limit`, −1 where it reaches `−limit` (None for a
    /// period constraint).
    pub side: Option<i8>,
    /// For a torque under an uncertainty box, the vertex of the box at which the worst row is
    /// ([`finopt_model::CoefficientBox::vertex`]).
    pub vertex: Option<usize>,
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
    problem: &impl Constrained,
    x: &[f64],
    evaluation: &impl ConstraintRows,
    samples_per_period: usize,
) -> Vec<KindReport> {
    problem.constraint_layout().worst_by_kind(
        evaluation.constraint_values(),
        evaluation.row_times_s(),
        problem.frequency_hz(x),
        samples_per_period,
    )
}

/// The JSON record of one kind's worst row ([`KindReport`]), as `evaluate`, `check` and the
/// optimizer's result file write it. Non-finite numbers are written as `null`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MarginRecord {
    /// `torque`, `speed`, `angle`, `separation`, `mean_thrust_floor`, `mean_power_cap`.
    pub kind: &'static str,
    /// Number of rows of this kind.
    pub rows: usize,
    /// The kind's largest scaled value c (≤ 0 satisfied).
    #[serde(serialize_with = "finite_or_null")]
    pub worst_margin: f64,
    /// Time of the worst row, s: with continuous rows the located worst instant (null for a
    /// period constraint).
    pub time_s: Option<f64>,
    /// Its ray, 1-based (a separation: the first ray of the pair; null for a period one).
    pub ray: Option<usize>,
    /// +1 where the quantity reaches +limit, −1 where it reaches −limit (null for a period one).
    pub side: Option<i8>,
    /// Under an uncertainty box, the coefficients (by file key) of the vertex where the worst
    /// torque row is; absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub at_coefficients: Option<std::collections::BTreeMap<&'static str, f64>>,
    /// The limited quantity at the worst row, in `limit_unit`.
    #[serde(serialize_with = "finite_or_null")]
    pub value: f64,
    /// The limit of that row.
    #[serde(serialize_with = "finite_or_null")]
    pub limit: f64,
    /// `N m`, `rad/s`, `deg`, `N` or `W`.
    pub limit_unit: &'static str,
    /// Whether every row of the kind holds within [`FEASIBILITY_TOLERANCE`] (false for NaN).
    pub satisfied: bool,
}

impl MarginRecord {
    /// The record of a kind's worst row; `uncertainty` names its vertex's coefficients.
    pub fn new(r: &KindReport, uncertainty: Option<&finopt_model::CoefficientBox>) -> Self {
        let at_coefficients = match (r.vertex, uncertainty) {
            (Some(v), Some(b)) if v < b.vertex_count() => {
                Some(b.vertex(v).iter().map(|(c, x)| (c.key(), *x)).collect())
            }
            _ => None,
        };
        Self {
            kind: r.kind.name(),
            rows: r.rows,
            worst_margin: r.worst_margin,
            time_s: r.time_s,
            ray: r.ray.map(|i| i + 1),
            side: r.side,
            at_coefficients,
            value: r.value,
            limit: r.limit,
            limit_unit: limit_unit(r.kind),
            satisfied: within_tolerance(r.worst_margin),
        }
    }
}

/// A number, or `null` where it is NaN or infinite.
fn finite_or_null<S: serde::Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() { serializer.serialize_f64(*value) } else { serializer.serialize_none() }
}

/// Whether every row of `constraints` holds within [`FEASIBILITY_TOLERANCE`] (false if any is
/// NaN; true without rows).
pub fn all_within_tolerance(constraints: &[f64]) -> bool {
    constraints.iter().all(|&c| within_tolerance(c))
}

/// The located maximum of one |quantity| over a period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocatedPeak {
    /// The peak of the absolute value, in the model's units (N m, rad/s, rad); NaN if the
    /// quantity is NaN anywhere it was evaluated.
    pub value: f64,
    /// Its time within the period, s.
    pub time_s: f64,
}

/// The located peaks over one period, at every instant, of a gait played on a fin with the
/// surge joint clamped: per ray |τ_i|, |q̇_i|, |q_i|, per unit |q_i − q_{i+1}|.
#[derive(Clone, Debug, PartialEq)]
pub struct InstantPeaks {
    /// Peak |τ_i| per ray, N m (with the true Coulomb sign, the one-sided limits at rate
    /// reversals count).
    pub torque_nm: Vec<LocatedPeak>,
    /// Peak |q̇_i| per ray, rad/s.
    pub rate_rad_s: Vec<LocatedPeak>,
    /// Peak |q_i| per ray, rad.
    pub angle_rad: Vec<LocatedPeak>,
    /// Peak |q_i − q_{i+1}| per unit (N − 1 entries), rad.
    pub separation_rad: Vec<LocatedPeak>,
}

/// The peaks of every per-instant quantity of `gait` on `fin` over a period, located by the same
/// machinery as the continuous rows ([`crate::optimization`]'s "Limits at every instant": sample
/// maxima at `samples_per_period` samples, interior peaks by Brent's method, closed forms for
/// the sine families, Coulomb jumps' one-sided limits when `fin` has the true sign). A fin with
/// smooth Coulomb friction is evaluated as it is, without jumps.
///
/// With an `uncertainty` box the torque peaks are the largest over the fins at its vertices.
///
/// Panics if the gait has another ray count than the fin.
pub fn instant_peaks(
    fin: &finopt_model::Fin,
    gait: &crate::gait::Gait,
    samples_per_period: usize,
    uncertainty: Option<&finopt_model::CoefficientBox>,
) -> InstantPeaks {
    use crate::optimization::{EvaluationRequest, Friction, LimitMode, Objective, OptimizationProblem};
    let n = fin.ray_count();
    assert_eq!(gait.ray_count(), n, "the gait has {} rays, the fin {n}", gait.ray_count());
    // Unit limits: a row is side·g − 1, so the quantity's peak is the largest row + 1.
    let limits = Limits {
        torque_nm: Some(vec![1.0; n]),
        speed_rad_s: Some(1.0),
        angle_rad: Some(1.0),
        separation_rad: Some(1.0),
        mean_thrust_min_n: None,
        mean_power_max_w: None,
        mean_thrust_demand: None,
        uncertainty: uncertainty.cloned(),
    };
    let problem = OptimizationProblem::of_gait(
        "",
        fin.clone(),
        fin.clone(),
        gait,
        samples_per_period,
        Objective::MeanThrust,
        limits,
    );
    let friction = if fin.coulomb_smoothing_rad_s() > 0.0 { Friction::Smoothed } else { Friction::True };
    let request = EvaluationRequest {
        friction,
        samples_per_period: Some(samples_per_period),
        parallel: true,
        limit_mode: Some(LimitMode::Continuous),
        ..EvaluationRequest::values()
    };
    let evaluation = problem.evaluate(&gait.parameters, &request);
    let sample_time = 1.0 / (samples_per_period as f64 * gait.frequency_hz);
    let empty = LocatedPeak { value: f64::NEG_INFINITY, time_s: 0.0 };
    let mut peaks = InstantPeaks {
        torque_nm: vec![empty; n],
        rate_rad_s: vec![empty; n],
        angle_rad: vec![empty; n],
        separation_rad: vec![empty; n.saturating_sub(1)],
    };
    let layout = problem.constraint_layout();
    for (row, info) in layout.worst_by_kind_and_ray(&evaluation.constraints, samples_per_period) {
        let (Some(ray), Some(sample)) = (info.ray, info.sample) else { continue };
        let series = match info.kind {
            ConstraintKind::Torque => &mut peaks.torque_nm,
            ConstraintKind::Speed => &mut peaks.rate_rad_s,
            ConstraintKind::Angle => &mut peaks.angle_rad,
            _ => &mut peaks.separation_rad,
        };
        let value = evaluation.constraints[row] + 1.0;
        let time_s = evaluation.peak_times_s.as_ref().map_or(sample as f64 * sample_time, |t| t[row]);
        series[ray] = LocatedPeak { value, time_s };
    }
    peaks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;
    use crate::optimization::{EvaluationRequest, LimitMode, OptimizationProblem};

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
    fn one_layout_orders_every_row() {
        let limits = Limits {
            torque_nm: Some(vec![0.5, 0.4, 0.3]),
            speed_rad_s: Some(7.0),
            angle_rad: None,
            separation_rad: Some(1.0),
            mean_thrust_min_n: Some(0.2),
            mean_power_max_w: Some(3.0),
            mean_thrust_demand: None,
            uncertainty: None,
        };
        let layout = ConstraintLayout::new(&limits, 3);
        let kinds: Vec<_> = layout.blocks.iter().map(|b| (b.kind, b.series())).collect();
        assert_eq!(kinds, [(ConstraintKind::Torque, 3), (ConstraintKind::Speed, 3), (ConstraintKind::Separation, 2)]);
        assert_eq!(layout.rows_per_sample(), 2 * (3 + 3 + 2));
        assert_eq!(layout.block_offsets(), [0, 6, 12]);
        let m = 5;
        let info = layout.info(m);
        assert_eq!(info.len(), layout.row_count(m));
        assert_eq!(info.len(), 5 * 16 + 2);
        for (row, i) in info.iter().enumerate() {
            assert_eq!(layout.info_of_row(row, m), *i);
        }
        // Sample 1, separation of rays 2-3, side −1: 16 + 12 + 2·1 + 1.
        assert_eq!(
            info[31],
            ConstraintInfo { kind: ConstraintKind::Separation, sample: Some(1), ray: Some(1), side: -1, vertex: None }
        );
        assert_eq!(layout.limit_of(&info[31]), Some(1.0));
        assert_eq!(layout.limit_of(&info[2]), Some(0.4));
        assert_eq!(info[80].kind, ConstraintKind::MeanThrustFloor);
        assert_eq!(layout.limit_of(&info[81]), Some(3.0));
        let counts = layout.counts(m);
        assert_eq!(counts.iter().map(|c| c.rows).sum::<usize>(), info.len());
        assert_eq!(
            counts[2],
            ConstraintCount { kind: ConstraintKind::Separation, rows_per_sample: 4, samples: 5, rows: 20 }
        );
    }

    #[test]
    fn kinds_name_their_unit_and_file_key() {
        assert_eq!(ConstraintKind::Torque.file_key(), "limits.torque_nm");
        assert_eq!(ConstraintKind::Separation.file_key(), "limits.separation_deg");
        assert_eq!(ConstraintKind::MeanPowerCap.file_key(), "limits.mean_power_max_w");
        assert_eq!(limit_unit(ConstraintKind::Angle), "deg");
        assert_eq!(ConstraintKind::Speed.unit(), "rad/s");
        assert_eq!(ConstraintKind::MeanThrustFloor.name(), "mean_thrust_floor");
        assert!(ConstraintKind::Angle.is_instant() && !ConstraintKind::MeanPowerCap.is_instant());
    }

    #[test]
    fn worst_rows_locate_the_limits() {
        let problem = load("two_ray_efficiency");
        let problem = problem.with_limit_mode(LimitMode::Sampled);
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

    #[test]
    fn continuous_worst_rows_report_the_peak_instant() {
        let problem = load("two_ray_torque_limited").without_added_mass();
        let x = crate::reference::TWO_RAY_TORQUE_LIMITED_SAMPLED.variables();
        let m = problem.samples_per_period;
        let evaluation = problem.evaluate(&x, &EvaluationRequest::values());
        let torque = worst_by_kind(&problem, &x, &evaluation, m)[0];
        let times = evaluation.peak_times_s.as_ref().unwrap();
        assert_eq!(torque.time_s, Some(times[torque.row]));
        // The peak lies within its row's interval [t_j, t_{j+1}] and exceeds the limit by ~0.18 %.
        let t_j = torque.sample.unwrap() as f64 / (m as f64 * 2.0);
        let t = torque.time_s.unwrap();
        assert!(t >= t_j - 1e-12 && t <= t_j + 1.0 / (m as f64 * 2.0) + 1e-12, "{t} vs {t_j}");
        assert!((torque.value.abs() / 0.5 - 1.0 - torque.worst_margin).abs() < 1e-12);
        assert!(torque.worst_margin > 0.001 && torque.worst_margin < 0.003, "{torque:?}");
    }
}
