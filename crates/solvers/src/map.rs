//! The `finopt map` driver: the optimal gait for every demanded mean thrust, forward and reverse.
//!
//! 1. **The range.** The largest forward mean thrust `F⁺` ([`Objective::MeanThrust`]) and the
//!    largest reverse one `F⁻ < 0` ([`Objective::ReverseThrust`], started from the forward
//!    optimum's mirror, [`OptimizationProblem::mirrored`]) within every limit at every instant,
//!    each by [`optimize`] with the map's settings. Phase bounds `[l ≥ 0, u]` are widened to
//!    `[−u, u]` first ([`OptimizationProblem::with_reversible_waves`]) so that the wave can travel
//!    both ways.
//! 2. **The points.** `points` demands spread evenly over `[F⁻, F⁺]` (or the part asked for);
//!    at each, the least mean positive power `P̄⁺` with the mean thrust held within
//!    [`DEMAND_BAND`] `× F_s` of the demand (`F_s = max(F⁺, −F⁻)`,
//!    [`OptimizationProblem::at_thrust_demand`]) and every limit at every instant. A demand at an
//!    end is that end's optimum (the only gait there).
//! 3. **Continuation.** Demands ≥ 0 are walked down from `F⁺`, demands < 0 up from `F⁻` (the
//!    two walks in parallel), each point solved from its neighbour's gait (one start), so the map is continuous in its
//!    parameters where the optimum is; a point whose solve fails is solved again from its end's
//!    optimum and the better verified one kept. Where neighbouring gaits differ by more than
//!    [`BRANCH_JUMP`] of a variable's bound width, the map reports a branch switch.
//!
//! Every point is verified at every instant ([`crate::verify()`]), as `optimize` verifies.

use crate::optimize::{OptimizeResult, OptimizeSettings, StopOnly, Variables, optimize};
use crate::{Observer, SolverError, SolverStatus, check, finite_or_null};
use finopt_problems::constraints::{DEMAND_BAND, ThrustDemand};
use finopt_problems::gait::GaitDocument;
use finopt_problems::optimization::{LimitMode, Objective, OptimizationProblem};
use serde::Serialize;
use std::time::Instant;

/// Points of a map when none are asked for.
pub const DEFAULT_POINTS: usize = 21;

/// The most points a map takes.
pub const MAX_POINTS: usize = 1001;

/// Neighbouring points whose gaits differ by more than this fraction of a variable's bound width
/// are reported as a branch switch.
pub const BRANCH_JUMP: f64 = 0.2;

/// Bisection steps of a peak-torque point (the torque scale to 2⁻¹² of the limit).
pub const PEAK_TORQUE_BISECTIONS: usize = 12;

/// What each point of a map minimizes (spelled `mean-power`, `peak-torque` on the command
/// line and in Python; the map document records [`MapCost::document_name`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum MapCost {
    /// The mean positive mechanical power P̄⁺.
    #[default]
    #[cfg_attr(feature = "clap", value(name = "mean-power", help = "The mean positive mechanical power P̄⁺"))]
    MeanPositivePower,
    /// The peak torque over the rays and the period: the least uniform scale `s` of the torque
    /// limits at which the demand is still reached, by bisection on s (each step the most
    /// forward, or reverse, thrust within `s τ_max`, warm-started), then the demand held within
    /// the limits at that s (the least P̄⁺ there).
    #[cfg_attr(feature = "clap", value(help = "The peak torque (the least uniform fraction of the torque limits)"))]
    PeakTorque,
}

impl MapCost {
    /// As the map document records it: `mean-positive-power` or `peak-torque`.
    pub fn document_name(self) -> &'static str {
        match self {
            Self::MeanPositivePower => "mean-positive-power",
            Self::PeakTorque => "peak-torque",
        }
    }
}

impl finopt_numerics::Choice for MapCost {
    const ALL: &'static [Self] = &[Self::MeanPositivePower, Self::PeakTorque];

    /// As the command line and Python spell it: `mean-power` or `peak-torque`.
    fn name(self) -> &'static str {
        match self {
            Self::MeanPositivePower => "mean-power",
            Self::PeakTorque => "peak-torque",
        }
    }
}

/// Which demands the map spans.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum MapRange {
    /// From the largest reverse to the largest forward mean thrust.
    #[default]
    Full,
    /// From one mean thrust to another, N (inside the full range).
    ThrustN(f64, f64),
    /// As fractions of the range: −1 the largest reverse thrust, 0 none, 1 the largest forward.
    Fraction(f64, f64),
}

/// Checked settings of [`map`]; made by [`MapSettings::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct MapSettings {
    points: usize,
    range: MapRange,
    optimize: OptimizeSettings,
    cost: MapCost,
}

impl MapSettings {
    /// `points` demands (2..=[`MAX_POINTS`]) over `range`, the end solves run with `optimize`
    /// (its solver, seed, starts and budget; the points take its solver and budget, one start
    /// each). The error names the setting (`points`, `thrust_n`, `thrust_fraction`).
    pub fn new(points: usize, range: MapRange, optimize: OptimizeSettings) -> Result<Self, SolverError> {
        if !(2..=MAX_POINTS).contains(&points) {
            return Err(check::invalid("points", format!("must be from 2 to {MAX_POINTS} (got {points})")));
        }
        let ordered = |name: &str, (from, to): (f64, f64)| {
            if !(from.is_finite() && to.is_finite()) {
                Err(check::invalid(name, "both ends must be finite numbers"))
            } else if from >= to {
                Err(check::invalid(name, format!("the first end must be below the second (got {from}, {to})")))
            } else {
                Ok(())
            }
        };
        match range {
            MapRange::Full => {}
            MapRange::ThrustN(from, to) => ordered("thrust_n", (from, to))?,
            MapRange::Fraction(from, to) => {
                ordered("thrust_fraction", (from, to))?;
                if from < -1.0 || to > 1.0 {
                    return Err(check::invalid("thrust_fraction", format!("must lie in [-1, 1] (got {from}, {to})")));
                }
            }
        }
        if optimize.limit_mode() != LimitMode::Continuous {
            return Err(check::invalid("limits", "a map holds its limits at every instant (continuous)"));
        }
        Ok(Self { points, range, optimize, cost: MapCost::default() })
    }

    /// The same settings minimizing `cost` at each point.
    pub fn with_cost(self, cost: MapCost) -> Self {
        Self { cost, ..self }
    }

    /// The number of points.
    pub fn points(&self) -> usize {
        self.points
    }
}

/// One end of the map: the most forward or reverse mean thrust.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapEnd {
    /// Its mean thrust, N.
    #[serde(rename = "mean_thrust_N", serialize_with = "finite_or_null")]
    pub mean_thrust_n: f64,
    /// How its solve ended.
    pub status: SolverStatus,
    /// Whether it holds every limit at every instant (verified).
    pub feasible: bool,
    /// Its gait.
    pub gait: GaitDocument,
}

/// One point of the map: the least-power gait at a demanded mean thrust.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapPoint {
    /// The demanded mean thrust, N.
    #[serde(rename = "demand_N")]
    pub demand_n: f64,
    /// The gait (a gait document: `evaluate`, `simulate` and `export` read it).
    pub gait: GaitDocument,
    /// Its mean thrust, N (true Coulomb sign, the problem's samples).
    #[serde(rename = "mean_thrust_N", serialize_with = "finite_or_null")]
    pub mean_thrust_n: f64,
    /// Its mean mechanical power P̄, W.
    #[serde(rename = "mean_power_W", serialize_with = "finite_or_null")]
    pub mean_power_w: f64,
    /// Its mean positive mechanical power P̄⁺ (what the map minimizes), W.
    #[serde(rename = "mean_positive_power_W", serialize_with = "finite_or_null")]
    pub mean_positive_power_w: f64,
    /// Peak |τ| per ray, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: Vec<f64>,
    /// The worst margin of the per-instant limits (c ≤ 0 holds; −0.2 is 20 % headroom).
    #[serde(serialize_with = "finite_or_null")]
    pub worst_margin: f64,
    /// The kind of that worst limit (`torque`, ...), if there is one.
    pub worst_constraint: Option<&'static str>,
    /// How the point's solve ended.
    pub status: SolverStatus,
    /// Whether it meets the demand and holds every limit at every instant (verified).
    pub feasible: bool,
    /// Evaluations of its solve (0 at an end: the end's solve is counted there).
    pub evaluations: usize,
    /// Wall time of its solve and verification, s.
    pub wall_time_s: f64,
    /// For a peak-torque map, the fraction of the torque limits the point was solved within.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_scale: Option<f64>,
    /// Where its solve started: `forward-end`, `reverse-end` (the end itself), `neighbour`, or
    /// `end-retry` (its neighbour's start failed).
    pub started_from: &'static str,
    /// The gait's variables.
    pub variables: Variables,
}

/// Neighbouring points whose optimal gaits differ by much: the optimum changes branch there.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchSwitch {
    /// The two points (indices into `points`).
    pub between: [usize; 2],
    /// Their demands, N.
    #[serde(rename = "demand_N")]
    pub demand_n: [f64; 2],
    /// The variable that moved most.
    pub variable: String,
    /// How far, as a fraction of its bound width.
    pub jump: f64,
}

/// Counts and times of a map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapStatistics {
    /// Solves run (the ends, the points, the retries).
    pub solves: usize,
    /// Points verified feasible.
    pub feasible_points: usize,
    /// Evaluations of every solve.
    pub evaluations: usize,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// The result of [`map`]: the map file's document (serde_json writes it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ThrustMap {
    /// The problem's name.
    pub problem: String,
    /// The problem file ([`map`] leaves it empty; the caller knows the path).
    pub problem_file: String,
    /// The solver.
    pub solver: crate::SolverKind,
    /// What each point minimizes: `mean-positive-power` (P̄⁺, servos do not recover energy) or
    /// `peak-torque`.
    pub minimize: &'static str,
    /// Where the limits hold: `continuous` (at every instant).
    pub limits: &'static str,
    /// The half-width of each point's thrust band, N ([`DEMAND_BAND`] × the map's thrust scale).
    #[serde(rename = "thrust_band_N")]
    pub thrust_band_n: f64,
    /// The phase variables whose bounds `[0, u]` were widened to `[−u, u]` for reverse waves.
    pub reversible_phases: Vec<String>,
    /// The largest forward mean thrust.
    pub forward: MapEnd,
    /// The largest reverse mean thrust (the most negative).
    pub reverse: MapEnd,
    /// The points, in increasing demand.
    pub points: Vec<MapPoint>,
    /// Where neighbouring optima differ by more than [`BRANCH_JUMP`] of a bound width.
    pub branch_switches: Vec<BranchSwitch>,
    /// Counts and times.
    pub statistics: MapStatistics,
}

impl ThrustMap {
    /// Whether every point is verified feasible.
    pub fn all_feasible(&self) -> bool {
        self.points.iter().all(|p| p.feasible)
    }
}

/// The demands of `range` given the ends `forward > 0 > reverse` (or whatever they are), or the
/// error naming the setting whose end lies outside them.
fn demands(settings: &MapSettings, reverse: f64, forward: f64) -> Result<Vec<f64>, SolverError> {
    let (from, to) = match settings.range {
        MapRange::Full => (reverse, forward),
        MapRange::ThrustN(from, to) => {
            let outside = |v: f64| v < reverse - 1e-12 * forward.abs() || v > forward + 1e-12 * forward.abs();
            if outside(from) || outside(to) {
                return Err(check::invalid(
                    "thrust_n",
                    format!(
                        "[{from}, {to}] N is outside what the fin can push within its limits: [{}, {}] N",
                        finopt_numerics::display::num(reverse),
                        finopt_numerics::display::num(forward)
                    ),
                ));
            }
            (from.max(reverse), to.min(forward))
        }
        MapRange::Fraction(from, to) => {
            let of = |f: f64| if f >= 0.0 { f * forward.max(0.0) } else { -f * reverse.min(0.0) };
            (of(from), of(to))
        }
    };
    let n = settings.points;
    // A demand within the band of 0 is 0: zero thrust is a point of its own.
    let zero_band = DEMAND_BAND * forward.abs().max(reverse.abs());
    let snapped = |d: f64| if d.abs() <= zero_band { 0.0 } else { d };
    Ok((0..n)
        .map(|k| match k {
            0 => from,
            k if k == n - 1 => to,
            // Weighted so that a range symmetric about 0 has an exact 0 in its middle.
            k => {
                let t = k as f64 / (n - 1) as f64;
                from * (1.0 - t) + to * t
            }
        })
        .map(snapped)
        .collect())
}

/// A peak-torque point (see [`MapCost::PeakTorque`]) and its (solves, evaluations).
fn least_peak_torque(
    problem: &OptimizationProblem,
    settings: &OptimizeSettings,
    demand: f64,
    from: &[f64],
    scale_n: f64,
    observer: &mut dyn Observer,
) -> Result<(MapPoint, (usize, usize)), SolverError> {
    let (objective, sign) = if demand >= 0.0 { (Objective::MeanThrust, 1.0) } else { (Objective::ReverseThrust, -1.0) };
    let band = DEMAND_BAND * scale_n;
    let (mut lo, mut hi, mut x) = (0.0_f64, 1.0_f64, from.to_vec());
    let (mut solves, mut evaluations) = (0, 0);
    for _ in 0..PEAK_TORQUE_BISECTIONS {
        if observer.stop_requested() {
            break;
        }
        let s = 0.5 * (lo + hi);
        let most = problem.with_torque_scaled(s).with_objective(objective);
        let result = optimize(&most, &settings.single_start_from(x.clone())?, observer)?;
        (solves, evaluations) = (solves + 1, evaluations + result.statistics.evaluations);
        if result.succeeded() && sign * result.mean_thrust_n >= sign * demand - band {
            hi = s;
            x = result.x().to_vec();
        } else {
            lo = s;
        }
    }
    let at = problem.with_torque_scaled(hi).at_thrust_demand(ThrustDemand { target_n: demand, scale_n });
    let result = optimize(&at, &settings.single_start_from(x)?, observer)?;
    (solves, evaluations) = (solves + 1, evaluations + result.statistics.evaluations);
    let mut point = point_of(demand, &result, "neighbour");
    // Margins against the problem's own limits (the solve held the scaled ones).
    let own = problem.at_thrust_demand(ThrustDemand { target_n: demand, scale_n });
    let evaluation = own.evaluate(result.x(), &finopt_problems::optimization::EvaluationRequest::values());
    let margins = finopt_problems::constraints::worst_by_kind(&own, result.x(), &evaluation, own.samples_per_period);
    (point.worst_margin, point.worst_constraint) = worst_instant_margin(&margins);
    point.torque_scale = Some(hi);
    point.evaluations = evaluations;
    Ok((point, (solves, evaluations)))
}

/// The worst margin of the per-instant limits among `margins`, and its kind.
fn worst_instant_margin(margins: &[finopt_problems::constraints::KindReport]) -> (f64, Option<&'static str>) {
    margins.iter().filter(|r| r.kind.is_instant()).fold((f64::NEG_INFINITY, None), |(worst, kind), r| {
        if r.worst_margin > worst || r.worst_margin.is_nan() {
            (r.worst_margin, Some(r.kind.name()))
        } else {
            (worst, kind)
        }
    })
}

/// A map point of a solve's result.
fn point_of(demand_n: f64, result: &OptimizeResult, started_from: &'static str) -> MapPoint {
    let (worst_margin, worst_constraint) = worst_instant_margin(&result.margins);
    MapPoint {
        demand_n,
        gait: result.gait.clone(),
        mean_thrust_n: result.mean_thrust_n,
        mean_power_w: result.mean_power_w,
        mean_positive_power_w: result.mean_positive_power_w,
        peak_torque_nm: result.peak_torque_nm.clone(),
        worst_margin,
        worst_constraint,
        status: result.status,
        feasible: result.succeeded(),
        torque_scale: None,
        evaluations: if started_from.ends_with("-end") { 0 } else { result.statistics.evaluations },
        wall_time_s: if started_from.ends_with("-end") { 0.0 } else { result.statistics.total_wall_time_s },
        started_from,
        variables: result.variables.clone(),
    }
}

/// The end of a solve.
fn end_of(result: &OptimizeResult) -> MapEnd {
    MapEnd {
        mean_thrust_n: result.mean_thrust_n,
        status: result.status,
        feasible: result.succeeded(),
        gait: result.gait.clone(),
    }
}

/// Whether `a` is a better point than `b`: verified first, then less power.
fn better(a: &OptimizeResult, b: &OptimizeResult) -> bool {
    match (a.succeeded(), b.succeeded()) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.mean_positive_power_w < b.mean_positive_power_w,
        (false, false) => a.violation < b.violation,
    }
}

/// The branch switches between neighbouring points.
fn branch_switches(problem: &OptimizationProblem, points: &[MapPoint]) -> Vec<BranchSwitch> {
    points
        .windows(2)
        .enumerate()
        .filter_map(|(k, pair)| {
            let (a, b) = (&pair[0].variables.values, &pair[1].variables.values);
            let (variable, jump) = (0..a.len())
                .map(|v| (v, (a[v] - b[v]).abs() / (problem.upper[v] - problem.lower[v]).max(f64::MIN_POSITIVE)))
                .fold((0, 0.0), |best, this| if this.1 > best.1 { this } else { best });
            (jump > BRANCH_JUMP).then(|| BranchSwitch {
                between: [k, k + 1],
                demand_n: [pair[0].demand_n, pair[1].demand_n],
                variable: problem.variable_names[variable].clone(),
                jump,
            })
        })
        .collect()
}

/// What a walk along the thrust axis gives: its points (with their indices) and its counts.
type Walked = (Vec<(usize, MapPoint)>, usize, usize);

/// A walk along the thrust axis: the demands `indices` in order, each solved from the previous
/// one's gait (the first from the end's), an end's demand taken as the end itself; a point that
/// fails from its neighbour is solved again from the end. Returns its points, solves and
/// evaluations.
#[allow(clippy::too_many_arguments)]
fn walk(
    problem: &OptimizationProblem,
    settings: &OptimizeSettings,
    cost: MapCost,
    (end, end_name): (&OptimizeResult, &'static str),
    (demands, indices): (&[f64], &[usize]),
    scale_n: f64,
    observer: &mut dyn Observer,
    on_point: &(dyn Fn() + Sync),
) -> Result<Walked, SolverError> {
    let band = DEMAND_BAND * scale_n;
    let (mut points, mut solves, mut evaluations) = (Vec::with_capacity(indices.len()), 0, 0);
    let mut from = end.x().to_vec();
    for &k in indices {
        if observer.stop_requested() {
            break;
        }
        let demand = demands[k];
        let point = if (demand - end.mean_thrust_n).abs() <= band {
            point_of(demand, end, end_name)
        } else {
            if cost == MapCost::PeakTorque {
                let (point, counts) = least_peak_torque(problem, settings, demand, &from, scale_n, observer)?;
                (solves, evaluations) = (solves + counts.0, evaluations + counts.1);
                from.clone_from(&point.variables.values);
                points.push((k, point));
                on_point();
                continue;
            }
            let at = problem.at_thrust_demand(ThrustDemand { target_n: demand, scale_n });
            let mut result = optimize(&at, &settings.single_start_from(from.clone())?, observer)?;
            let mut started_from = "neighbour";
            (solves, evaluations) = (solves + 1, evaluations + result.statistics.evaluations);
            if !result.succeeded() && result.status != SolverStatus::Stopped && from != end.x() {
                let retry = optimize(&at, &settings.single_start_from(end.x().to_vec())?, observer)?;
                (solves, evaluations) = (solves + 1, evaluations + retry.statistics.evaluations);
                if better(&retry, &result) {
                    result = retry;
                    started_from = "end-retry";
                }
            }
            point_of(demand, &result, started_from)
        };
        from.clone_from(&point.variables.values);
        points.push((k, point));
        on_point();
    }
    Ok((points, solves, evaluations))
}

/// Maps `problem`: the least-power gait for every demanded mean thrust (module docs). The two
/// walks (demands ≥ 0 from the forward end, < 0 from the reverse end) run in parallel.
/// `observer` sees the end solves; its [`Observer::starts_observer`] may stop the walks (the
/// points solved so far are kept); `on_point` is called as each point is done with (points
/// done, points in all), from either walk's thread.
///
/// A mean-thrust floor (`limits.mean_thrust_min_n`) stays a limit: the reverse end is then the
/// least thrust at or above it. Refuses a thrust range outside what the fin can push.
pub fn map(
    problem: &OptimizationProblem,
    settings: &MapSettings,
    observer: &mut dyn Observer,
    on_point: &(dyn Fn(usize, usize) + Sync),
) -> Result<ThrustMap, SolverError> {
    let started = Instant::now();
    if settings.cost == MapCost::PeakTorque && problem.limits.torque_nm.is_none() {
        return Err(check::invalid("minimize", "peak-torque needs torque limits (limits.torque_nm) to scale"));
    }
    let (problem, widened) = problem.with_reversible_waves();
    let problem = &problem.with_limit_mode(LimitMode::Continuous);
    let mut solves = 0;
    let mut evaluations = 0;
    let mut solve = |problem: &OptimizationProblem, settings: &OptimizeSettings, observer: &mut dyn Observer| {
        let result = optimize(problem, settings, observer)?;
        solves += 1;
        evaluations += result
            .multistart
            .as_ref()
            .map_or(result.statistics.evaluations, |m| m.runs.iter().map(|r| r.evaluations).sum::<usize>());
        Ok::<_, SolverError>(result)
    };
    // The ends need no certificate: the map reports where they are, not how far they could be.
    let base = &settings.optimize.clone().without_certificate();
    let forward = solve(&problem.with_objective(Objective::MeanThrust), base, observer)?;
    let reverse_problem = problem.with_objective(Objective::ReverseThrust);
    let mirrored = reverse_problem.mirrored(forward.x());
    // On a fin of equal units the mirror of the forward optimum is the reverse one: solved from
    // there first (one start), and in full (the map's starts) only when that fails.
    let mut reverse = solve(&reverse_problem, &base.single_start_from(mirrored.clone())?, observer)?;
    let mirror_short = reverse.mean_thrust_n > -forward.mean_thrust_n * (1.0 - 1e-6);
    if (!reverse.succeeded() || mirror_short) && reverse.status != SolverStatus::Stopped {
        let full = solve(&reverse_problem, &base.clone().with_start(mirrored)?, observer)?;
        if full.succeeded() && (!reverse.succeeded() || full.mean_thrust_n < reverse.mean_thrust_n) {
            reverse = full;
        }
    }
    let (f_forward, f_reverse) = (forward.mean_thrust_n, reverse.mean_thrust_n);
    let scale_n = f_forward.abs().max(f_reverse.abs()).max(f64::MIN_POSITIVE);
    let demands = demands(settings, f_reverse, f_forward)?;

    // The walks: demands ≥ 0 down from the forward end, demands < 0 up from the reverse end
    // (all from the forward end when the fin cannot push backwards).
    let split = if f_reverse < 0.0 { demands.iter().position(|&d| d >= 0.0).unwrap_or(demands.len()) } else { 0 };
    let downward: Vec<usize> = (split..demands.len()).rev().collect();
    let upward: Vec<usize> = (0..split).collect();
    let (done, total) = (std::sync::atomic::AtomicUsize::new(0), demands.len());
    let tick = || on_point(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, total);
    let stops = observer.starts_observer();
    let walk_from = |end: &OptimizeResult, name: &'static str, indices: &[usize]| {
        let mut stop = StopOnly { starts: stops };
        walk(problem, base, settings.cost, (end, name), (&demands, indices), scale_n, &mut stop, &tick)
    };
    let (down, up) =
        rayon::join(|| walk_from(&forward, "forward-end", &downward), || walk_from(&reverse, "reverse-end", &upward));
    let mut points: Vec<(usize, MapPoint)> = Vec::with_capacity(total);
    for (walked, walk_solves, walk_evaluations) in [down?, up?] {
        points.extend(walked);
        solves += walk_solves;
        evaluations += walk_evaluations;
    }
    points.sort_by_key(|(k, _)| *k);
    let points: Vec<MapPoint> = points.into_iter().map(|(_, p)| p).collect();
    Ok(ThrustMap {
        problem: problem.name.clone(),
        problem_file: String::new(),
        solver: base.solver(),
        minimize: settings.cost.document_name(),
        limits: LimitMode::Continuous.name(),
        thrust_band_n: DEMAND_BAND * scale_n,
        reversible_phases: widened.iter().map(|&k| problem.variable_names[k].clone()).collect(),
        forward: end_of(&forward),
        reverse: end_of(&reverse),
        branch_switches: branch_switches(problem, &points),
        statistics: MapStatistics {
            solves,
            feasible_points: points.iter().filter(|p| p.feasible).count(),
            evaluations,
            wall_time_s: started.elapsed().as_secs_f64(),
        },
        points,
    })
}

/// Why a map cannot give a gait for a demand.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DemandError {
    /// The demand lies outside the map's points.
    #[error("{demand_n} N is outside the map, which spans [{from_n}, {to_n}] N")]
    Outside {
        /// The demand, N.
        demand_n: f64,
        /// The map's least demand, N.
        from_n: f64,
        /// Its largest, N.
        to_n: f64,
    },
    /// A map point's gait is not of the problem's family (a map of another problem).
    #[error("the map's gait at {demand_n} N is not a gait of this problem: {reason}")]
    NotOfProblem {
        /// The point's demand, N.
        demand_n: f64,
        /// Why.
        reason: String,
    },
}

/// What a map gives for any demand: its points' demands and gaits, in increasing demand, and its
/// thrust scale (the largest |thrust| it spans).
#[derive(Clone, Debug, PartialEq)]
pub struct MapPoints {
    /// The demands, N, increasing.
    pub demands_n: Vec<f64>,
    /// The gait at each.
    pub gaits: Vec<GaitDocument>,
    /// The map's thrust scale F_s, N.
    pub scale_n: f64,
}

impl MapPoints {
    /// The points of a map.
    pub fn of(map: &ThrustMap) -> Self {
        Self {
            demands_n: map.points.iter().map(|p| p.demand_n).collect(),
            gaits: map.points.iter().map(|p| p.gait.clone()).collect(),
            scale_n: map.forward.mean_thrust_n.abs().max(map.reverse.mean_thrust_n.abs()),
        }
    }

    /// The points of a map document (MAP.json); the error names what is missing or wrong.
    pub fn from_json(document: &serde_json::Value) -> Result<Self, String> {
        let points = document.get("points").and_then(|p| p.as_array()).ok_or("no `points` list (not a map file)")?;
        if points.is_empty() {
            return Err("`points` is empty".into());
        }
        let mut demands_n = Vec::with_capacity(points.len());
        let mut gaits = Vec::with_capacity(points.len());
        for (k, point) in points.iter().enumerate() {
            let demand = point.get("demand_N").and_then(|d| d.as_f64()).filter(|d| d.is_finite());
            let demand = demand.ok_or_else(|| format!("points[{k}].demand_N is not a finite number"))?;
            if demands_n.last().is_some_and(|&last| demand <= last) {
                return Err(format!("points[{k}].demand_N = {demand} does not increase"));
            }
            let gait = point.get("gait").cloned().ok_or_else(|| format!("points[{k}] has no gait"))?;
            let gait: GaitDocument = serde_json::from_value(gait).map_err(|e| format!("points[{k}].gait: {e}"))?;
            demands_n.push(demand);
            gaits.push(gait);
        }
        let end = |key: &str| document.get(key).and_then(|e| e.get("mean_thrust_N")).and_then(|f| f.as_f64());
        let scale_n = match (end("forward"), end("reverse")) {
            (Some(f), Some(r)) if f.is_finite() && r.is_finite() => f.abs().max(r.abs()),
            _ => demands_n.iter().fold(0.0_f64, |m, d| m.max(d.abs())),
        };
        if scale_n.is_nan() || scale_n <= 0.0 {
            return Err("the map spans no thrust".into());
        }
        Ok(Self { demands_n, gaits, scale_n })
    }
}

impl MapPoints {
    /// [`gait_at_demand`] as a gait (of the problem with reversible waves), and whether it was
    /// re-solved: what a schedule's export asks for each demand.
    pub fn gait_for(
        &self,
        problem: &OptimizationProblem,
        demand_n: f64,
        settings: &OptimizeSettings,
        headroom: f64,
    ) -> Result<(finopt_problems::gait::Gait, bool), DemandError> {
        self.gait_for_observed(problem, demand_n, settings, headroom, &mut crate::NoObserver)
    }

    /// [`MapPoints::gait_for`] with the re-solve observed by `observer` (which may stop it: the
    /// map's variables are then kept, unsolved).
    pub fn gait_for_observed(
        &self,
        problem: &OptimizationProblem,
        demand_n: f64,
        settings: &OptimizeSettings,
        headroom: f64,
        observer: &mut dyn Observer,
    ) -> Result<(finopt_problems::gait::Gait, bool), DemandError> {
        let (x, solved) = gait_at_demand_observed(problem, self, demand_n, settings, headroom, observer)?;
        Ok((problem.with_reversible_waves().0.gait(&x), solved))
    }
}

/// The gait of `problem` for a demanded mean thrust inside the map `points`: the map's variables
/// there (a point's, or between two points interpolated linearly in the demand), re-solved at
/// the demand from there (one start, the map's least-power problem, `settings`' solver and
/// budget) with every per-instant limit `headroom` tighter (a fraction of it: one of a
/// schedule's headrooms, `finopt_rig::schedule::GAIT_HEADROOMS`), and kept if verified; else
/// the map's variables. Returns the variables (of the problem with reversible waves) and whether
/// they were re-solved.
pub fn gait_at_demand(
    problem: &OptimizationProblem,
    points: &MapPoints,
    demand_n: f64,
    settings: &OptimizeSettings,
    headroom: f64,
) -> Result<(Vec<f64>, bool), DemandError> {
    gait_at_demand_observed(problem, points, demand_n, settings, headroom, &mut crate::NoObserver)
}

/// [`gait_at_demand`] with the re-solve observed by `observer` (a stop it asks for ends the
/// re-solve, whose stopped result is not kept: the map's variables are returned).
pub fn gait_at_demand_observed(
    problem: &OptimizationProblem,
    points: &MapPoints,
    demand_n: f64,
    settings: &OptimizeSettings,
    headroom: f64,
    observer: &mut dyn Observer,
) -> Result<(Vec<f64>, bool), DemandError> {
    let (reversible, _) = problem.with_reversible_waves();
    let reversible = reversible.with_limit_mode(LimitMode::Continuous);
    let demands = &points.demands_n;
    let (from_n, to_n) = (demands[0], demands[demands.len() - 1]);
    if !(demand_n >= from_n && demand_n <= to_n) {
        return Err(DemandError::Outside { demand_n, from_n, to_n });
    }
    let variables = |k: usize| {
        finopt_problems::gait::Gait::from_document(&points.gaits[k])
            .map_err(|e| e.to_string())
            .and_then(|gait| reversible.variables_of(&gait))
            .map_err(|reason| DemandError::NotOfProblem { demand_n: demands[k], reason })
    };
    let k = demands.partition_point(|&d| d < demand_n);
    let interpolated = if demands[k] == demand_n {
        variables(k)?
    } else {
        let (xa, xb) = (variables(k - 1)?, variables(k)?);
        let t = (demand_n - demands[k - 1]) / (demands[k] - demands[k - 1]);
        xa.iter().zip(&xb).map(|(p, q)| p * (1.0 - t) + q * t).collect()
    };
    let at = reversible
        .with_scaled_limits(1.0 - headroom)
        .at_thrust_demand(ThrustDemand { target_n: demand_n, scale_n: points.scale_n });
    let solved = settings
        .single_start_from(interpolated.clone())
        .ok()
        .and_then(|s| optimize(&at, &s.without_certificate(), observer).ok())
        .filter(|r| r.status != SolverStatus::Stopped && r.succeeded());
    Ok(match solved {
        Some(result) => (result.x().to_vec(), true),
        None => (interpolated, false),
    })
}
