//! Continuous limit rows: each per-instant row becomes the maximum of its quantity over its
//! sample interval (the definition is in [`crate::optimization`]'s module docs).
//!
//! The samples' rows, gradients and unscaled quantities are computed first (as for sampled
//! rows); this module then locates interior peaks of each series with Brent's method, closed
//! forms for the sine families, and the one-sided limits at Coulomb jumps, evaluating only what
//! a quantity needs.

use crate::constraints::{ConstraintKind, ConstraintLayout};
use crate::gait::{GaitFamily, sample_phase_rad};
use crate::optimization::{EvaluationRequest, Friction, OptimizationProblem};
use crate::pattern::{DerivativePattern, RayMotion};
use finopt_model::{Fin, FinState};
use finopt_numerics::peaks::{bracketed_maxima, sign_changes};
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The sampled part of an evaluation that continuous rows start from.
pub(crate) struct SampleBuffers<'a> {
    /// Samples per period M.
    pub m: usize,
    /// The derivatives' sparsity.
    pub pattern: &'a DerivativePattern,
    /// Sample rows, `row_stride` per sample.
    pub rows: &'a [f64],
    /// Stride of `rows`.
    pub row_stride: usize,
    /// Sample row gradients, `gradient_stride` per sample (compact, at the pattern's row offsets).
    pub row_gradients: &'a [f64],
    /// Stride of `row_gradients`.
    pub gradient_stride: usize,
    /// Unscaled quantities, one per series, `quantity_stride` per sample.
    pub quantities: &'a [f64],
    /// Stride of `quantities`.
    pub quantity_stride: usize,
    /// Every ray's rate at every sample, N per sample, rad/s.
    pub rates: &'a [f64],
}

/// The continuous rows of one series (both sides): global row indices, values, worst-instant
/// times and gradients (each row over its series' columns, empty without derivatives).
#[derive(Default)]
pub(crate) struct SeriesRows {
    pub rows: Vec<usize>,
    pub values: Vec<f64>,
    pub times_s: Vec<f64>,
    pub gradients: Vec<f64>,
    /// With derivatives, the rows whose maximum is an interior peak (global rows), with their κ
    /// and u (over the series' columns, `curvature_directions` holds one run of the series' width
    /// per row), see [`crate::nlp::PeakCurvature`].
    pub curvature_rows: Vec<usize>,
    pub curvature_kappa: Vec<f64>,
    pub curvature_directions: Vec<f64>,
    /// With derivatives, `(row, peak row)` of the rows whose maximum is the sample they share
    /// with the adjacent interval's interior peak, see [`crate::nlp::PeakCurvature`].
    pub shared_samples: Vec<(usize, usize)>,
}

impl SeriesRows {
    /// Empty rows with room for `rows` rows and `gradients` gradient entries.
    fn with_capacity(rows: usize, gradients: usize) -> Self {
        Self {
            rows: Vec::with_capacity(rows),
            values: Vec::with_capacity(rows),
            times_s: Vec::with_capacity(rows),
            gradients: Vec::with_capacity(gradients),
            curvature_rows: Vec::new(),
            curvature_kappa: Vec::new(),
            curvature_directions: Vec::new(),
            shared_samples: Vec::new(),
        }
    }
}

/// Half-width of the central differences in phase that give a peak's curvature, as a fraction
/// of the sample interval.
const CURVATURE_STEP: f64 = 2e-3;

/// A limited quantity of one series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Quantity {
    /// τ of a ray, played on one of the torque fins (the fin, or a vertex fin of the box).
    Torque {
        ray: usize,
        fin: usize,
    },
    Speed(usize),
    Angle(usize),
    Separation(usize),
}

/// Where a row's maximum is.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// At sample k.
    Sample(usize),
    /// At an interior peak located numerically, phase in rad.
    Phase(f64),
    /// At the closed-form peak of a sine family's quantity, phase in rad: the row is then a
    /// smooth function of the variables (an amplitude), with no peak-curvature term.
    Closed(f64),
    /// At a rate reversal (the one-sided limit of the Coulomb jump), phase in rad.
    Jump(f64),
}

impl Source {
    /// The phase of the row's worst instant, rad (of `m` samples).
    fn phase(self, m: usize) -> f64 {
        match self {
            Source::Sample(k) => sample_phase_rad(k, m),
            Source::Phase(phase) | Source::Closed(phase) | Source::Jump(phase) => phase,
        }
    }
}

/// Local evaluation of one quantity at any phase, with reusable buffers.
struct Local<'a> {
    problem: &'a OptimizationProblem,
    /// The fins the torque blocks are played on ([`OptimizationProblem::torque_fins`]).
    torque_fins: &'a [&'a Fin],
    x: &'a [f64],
    omega: f64,
    angles: Vec<f64>,
    rates: Vec<f64>,
    accelerations: Vec<f64>,
    pattern: &'a DerivativePattern,
    motion: RayMotion,
    gradient: Vec<f64>,
    /// A second gradient buffer (the peak curvature's central difference).
    gradient_ahead: Vec<f64>,
}

impl<'a> Local<'a> {
    fn new(
        problem: &'a OptimizationProblem,
        torque_fins: &'a [&'a Fin],
        x: &'a [f64],
        pattern: &'a DerivativePattern,
    ) -> Self {
        let n = problem.ray_count();
        let widest = pattern.series.iter().map(|s| s.columns.len()).max().unwrap_or(0);
        Self {
            problem,
            torque_fins,
            x,
            omega: TAU * problem.frequency_hz(x),
            angles: vec![0.0; n],
            rates: vec![0.0; n],
            accelerations: vec![0.0; n],
            pattern,
            motion: RayMotion::new(pattern, &problem.layout),
            gradient: vec![0.0; widest],
            gradient_ahead: vec![0.0; widest],
        }
    }

    fn ray(&self, ray: usize, phase: f64) -> [f64; 3] {
        self.problem.layout.ray_shape(self.x, ray, phase)
    }

    fn neighbours(&self, ray: usize) -> std::ops::Range<usize> {
        ray.saturating_sub(1)..(ray + 2).min(self.problem.ray_count())
    }

    /// Sets the motion of rays `ray − 1 ..= ray + 1` at `phase`.
    fn fill(&mut self, ray: usize, phase: f64) {
        for r in self.neighbours(ray) {
            let [g, slope, curvature] = self.ray(r, phase);
            self.angles[r] = g;
            self.rates[r] = self.omega * slope;
            self.accelerations[r] = self.omega * self.omega * curvature;
        }
    }

    fn state(&self) -> FinState<'_> {
        FinState {
            surge_velocity_m_s: 0.0,
            angles_rad: &self.angles,
            rates_rad_s: &self.rates,
            accelerations_rad_s2: &self.accelerations,
        }
    }

    /// The quantity at `phase` (the same numbers as the samples' at sample phases).
    fn value(&mut self, quantity: Quantity, phase: f64) -> f64 {
        match quantity {
            Quantity::Torque { ray, fin } => {
                self.fill(ray, phase);
                self.torque_fins[fin].ray_torque(ray, &self.state())
            }
            Quantity::Speed(i) => self.omega * self.ray(i, phase)[1],
            Quantity::Angle(i) => self.ray(i, phase)[0],
            Quantity::Separation(i) => self.ray(i, phase)[0] - self.ray(i + 1, phase)[0],
        }
    }

    /// τ_i at `phase` with ray i's rate set to 0 (no Coulomb or viscous part): the middle of the
    /// Coulomb jump where q̇_i reverses.
    fn torque_at_reversal(&mut self, ray: usize, fin: usize, phase: f64) -> f64 {
        self.fill(ray, phase);
        self.rates[ray] = 0.0;
        self.torque_fins[fin].ray_torque(ray, &self.state())
    }

    /// The quantity's gradient with respect to its series' columns at fixed `phase`, into
    /// `self.gradient[..columns]` (the frequency column as the samples': q̇ = 2πf g',
    /// q̈ = (2πf)² g'').
    fn gradient_at(&mut self, quantity: Quantity, series: usize, phase: f64) {
        let pattern = self.pattern;
        let rays = match quantity {
            Quantity::Torque { ray, .. } => self.neighbours(ray),
            Quantity::Speed(i) | Quantity::Angle(i) => i..i + 1,
            Quantity::Separation(i) => i..i + 2,
        };
        self.motion.set(pattern, self.x, phase, self.omega, true, rays);
        let motion = &self.motion;
        let target = &pattern.series[series];
        let gradient = &mut self.gradient[..target.columns.len()];
        gradient.fill(0.0);
        match quantity {
            Quantity::Torque { ray: i, fin } => {
                let state = FinState {
                    surge_velocity_m_s: 0.0,
                    angles_rad: &motion.angles,
                    rates_rad_s: &motion.rates,
                    accelerations_rad_s2: &motion.accelerations,
                };
                let g = self.torque_fins[fin].ray_torque_with_gradient(i, &state);
                for (r, positions) in &target.rays {
                    let slot = r + 1 - i;
                    let (d_angle, d_rate, d_acceleration) = motion.ray(pattern, *r);
                    for (k, &pos) in positions.iter().enumerate() {
                        gradient[pos] += g.wrt_angle[slot] * d_angle[k]
                            + g.wrt_rate[slot] * d_rate[k]
                            + g.wrt_acceleration[slot] * d_acceleration[k];
                    }
                }
            }
            Quantity::Speed(i) => gradient.copy_from_slice(motion.ray(pattern, i).1),
            Quantity::Angle(i) => gradient.copy_from_slice(motion.ray(pattern, i).0),
            Quantity::Separation(_) => {
                for (side, (r, positions)) in target.rays.iter().enumerate() {
                    let sign = if side == 0 { 1.0 } else { -1.0 };
                    let d_angle = motion.ray(pattern, *r).0;
                    for (k, &pos) in positions.iter().enumerate() {
                        gradient[pos] += sign * d_angle[k];
                    }
                }
            }
        }
    }
}

/// The curvature of a row `scale·g(θ, x) − 1` at an interior peak θ* of `g`, by central
/// differences of half-width `step` in phase: `κ = −scale·∂²g/∂θ²` and
/// `u = scale·∂²g/∂x∂θ` over the series' columns (appended to `directions`, `width` of them);
/// None (and nothing appended) unless κ is positive and everything finite.
#[allow(clippy::too_many_arguments)]
fn peak_curvature(
    local: &mut Local,
    quantity: Quantity,
    slot: usize,
    width: usize,
    phase: f64,
    step: f64,
    scale: f64,
    directions: &mut Vec<f64>,
) -> Option<f64> {
    let centre = local.value(quantity, phase);
    let before = local.value(quantity, phase - step);
    let after = local.value(quantity, phase + step);
    let kappa = -scale * (after - 2.0 * centre + before) / (step * step);
    if !(kappa.is_finite() && kappa > 0.0) {
        return None;
    }
    local.gradient_at(quantity, slot, phase + step);
    std::mem::swap(&mut local.gradient, &mut local.gradient_ahead);
    local.gradient_at(quantity, slot, phase - step);
    let start = directions.len();
    let ahead = &local.gradient_ahead[..width];
    directions.extend(ahead.iter().zip(&local.gradient[..width]).map(|(a, b)| scale * (a - b) / (2.0 * step)));
    if directions[start..].iter().all(|v| v.is_finite()) {
        Some(kappa)
    } else {
        directions.truncate(start);
        None
    }
}

impl OptimizationProblem {
    /// The continuous rows of every series of every block.
    pub(crate) fn continuous_rows(
        &self,
        torque_fins: &[&Fin],
        layout: &ConstraintLayout,
        x: &[f64],
        request: &EvaluationRequest,
        buffers: &SampleBuffers,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Vec<SeriesRows> {
        // One task per series: (quantity, limit, first row of side +1 in a sample, quantity slot).
        let mut tasks = Vec::new();
        let mut row = 0;
        let mut slot = 0;
        for block in &layout.blocks {
            for (i, &limit) in block.limits.iter().enumerate() {
                let quantity = match block.kind {
                    ConstraintKind::Torque => Quantity::Torque { ray: i, fin: block.vertex.unwrap_or(0) },
                    ConstraintKind::Speed => Quantity::Speed(i),
                    ConstraintKind::Angle => Quantity::Angle(i),
                    _ => Quantity::Separation(i),
                };
                tasks.push((quantity, limit, row, slot));
                row += 2;
                slot += 1;
            }
        }
        let rows_per_sample = row;
        let run = |local: &mut Local, &(quantity, limit, row, slot): &(Quantity, f64, usize, usize)| {
            // Once stopped, the series left are empty (the evaluation is dropped).
            if finopt_numerics::stop_requested(stop) {
                return SeriesRows::default();
            }
            self.series_rows(local, request, buffers, rows_per_sample, quantity, limit, row, slot)
        };
        let pattern = buffers.pattern;
        if request.parallel {
            tasks.par_iter().map_init(|| Local::new(self, torque_fins, x, pattern), run).collect()
        } else {
            let mut local = Local::new(self, torque_fins, x, pattern);
            tasks.iter().map(|task| run(&mut local, task)).collect()
        }
    }

    /// For the sine families, the phase of the maximum of `side·g` of a series in closed form
    /// (`Some(None)`: the quantity is identically 0); None for other families and torques.
    fn closed_form_peak(&self, x: &[f64], quantity: Quantity, side: f64) -> Option<Option<f64>> {
        let layout = &self.layout;
        if !matches!(layout.family, GaitFamily::TravelingSine | GaitFamily::PerRaySine) {
            return None;
        }
        let sine = |ray| layout.sine_of(x, ray).unwrap_or((f64::NAN, f64::NAN));
        let phase = match quantity {
            Quantity::Torque { .. } => return None,
            // side·A sin(θ − lag) peaks at θ = lag ± π/2.
            Quantity::Angle(i) => {
                let (a, lag) = sine(i);
                let sa = side * a;
                (sa != 0.0).then(|| lag + FRAC_PI_2.copysign(sa))
            }
            // side·ωA cos(θ − lag) peaks at θ = lag (side·A > 0) or lag + π.
            Quantity::Speed(i) => {
                let (a, lag) = sine(i);
                let sa = side * a;
                (sa != 0.0).then_some(if sa > 0.0 { lag } else { lag + PI })
            }
            // A1 sin(θ − l1) − A2 sin(θ − l2) = c sin θ + d cos θ = R sin(θ + ψ), ψ = atan2(d, c).
            Quantity::Separation(i) => {
                let ((a1, l1), (a2, l2)) = (sine(i), sine(i + 1));
                let c = a1 * l1.cos() - a2 * l2.cos();
                let d = -a1 * l1.sin() + a2 * l2.sin();
                (c != 0.0 || d != 0.0).then(|| FRAC_PI_2 * side - d.atan2(c))
            }
        };
        Some(phase.map(|p| p.rem_euclid(TAU)))
    }

    /// The rate reversals of a torque row's ray by interval, each with its phase and the torque
    /// there at q̇ = 0 (true Coulomb sign only; none otherwise), and the fin's Coulomb friction.
    fn rate_reversals(
        &self,
        local: &mut Local,
        request: &EvaluationRequest,
        buffers: &SampleBuffers,
        quantity: Quantity,
        any_nan: bool,
    ) -> (Vec<Option<(f64, f64)>>, f64) {
        let (m, x) = (buffers.m, local.x);
        let (i, torque_fin, coulomb) = match quantity {
            Quantity::Torque { ray, fin } => (ray, fin, local.torque_fins[fin].rays()[ray].coulomb_friction_nm),
            _ => (0, 0, 0.0),
        };
        let reversals: Vec<Option<(f64, f64)>> = if matches!(quantity, Quantity::Torque { .. })
            && request.friction == Friction::True
            && coulomb > 0.0
            && !any_nan
        {
            let n = self.ray_count();
            let omega = local.omega;
            let rate = |phase: f64| omega * self.layout.ray_shape(x, i, phase)[1];
            let ends = |j: usize| {
                let (sa, sb) = (buffers.rates[j * n + i], buffers.rates[(j + 1) % m * n + i]);
                ((sample_phase_rad(j, m), sa), (sample_phase_rad(j + 1, m), sb))
            };
            let mut phases = vec![None; m];
            sign_changes(m, ends, rate, |j, phase| phases[j] = Some(phase));
            phases.into_iter().map(|p| p.map(|phase| (phase, local.torque_at_reversal(i, torque_fin, phase)))).collect()
        } else {
            vec![None; m]
        };
        (reversals, coulomb)
    }

    /// Both sides' continuous rows of one series.
    #[allow(clippy::too_many_arguments)]
    fn series_rows(
        &self,
        local: &mut Local,
        request: &EvaluationRequest,
        buffers: &SampleBuffers,
        rows_per_sample: usize,
        quantity: Quantity,
        limit: f64,
        first_row: usize,
        slot: usize,
    ) -> SeriesRows {
        let m = buffers.m;
        let width = buffers.pattern.series[slot].columns.len();
        let h = TAU / m as f64;
        let x = local.x;
        let raw: Vec<f64> = (0..m).map(|j| buffers.quantities[j * buffers.quantity_stride + slot]).collect();
        let any_nan = raw.iter().any(|v| v.is_nan());
        // Rate reversals of ray i by interval, with τ_i there at q̇_i = 0 (torque rows with the
        // true sign only), and the torque fin's Coulomb friction.
        let (reversals, coulomb) = self.rate_reversals(local, request, buffers, quantity, any_nan);
        let derivatives = request.derivatives;
        let mut out = SeriesRows::with_capacity(2 * m, if derivatives { 2 * m * width } else { 0 });
        for (side_index, side) in [(0, 1.0), (1, -1.0)] {
            let row_in_sample = first_row + side_index;
            let r = |j: usize| buffers.rows[j * buffers.row_stride + row_in_sample];
            // A row value from `side·g`, as the samples write it.
            let row_of = |signed: f64| signed / limit - 1.0;
            let mut best: Vec<(f64, Source)> = (0..m)
                .map(|j| {
                    let next = (j + 1) % m;
                    let (a, b) = (r(j), r(next));
                    if any_nan {
                        (f64::NAN, Source::Sample(j))
                    } else if b > a {
                        (b, Source::Sample(next))
                    } else {
                        (a, Source::Sample(j))
                    }
                })
                .collect();
            if !any_nan {
                let offer = |best: &mut Vec<(f64, Source)>, interval: usize, value: f64, source: Source| {
                    if value > best[interval].0 || value.is_nan() {
                        best[interval] = (value, source);
                    }
                };
                let interval_of = |phase: f64| ((phase / h).floor() as i64).rem_euclid(m as i64) as usize;
                match self.closed_form_peak(x, quantity, side) {
                    Some(Some(phase)) => {
                        let value = row_of(side * local.value(quantity, phase));
                        offer(&mut best, interval_of(phase), value, Source::Closed(phase));
                    }
                    Some(None) => {}
                    None => {
                        let times = |j: usize| {
                            let theta = sample_phase_rad(j, m);
                            [theta - h, theta, theta + h]
                        };
                        let mut peaks = Vec::new();
                        bracketed_maxima(
                            m,
                            true,
                            |j| side * raw[j],
                            times,
                            |phase| side * local.value(quantity, phase),
                            |_, peak| peaks.push(peak),
                        );
                        for peak in peaks {
                            let phase = peak.t.rem_euclid(TAU);
                            offer(&mut best, interval_of(peak.t), row_of(peak.value), Source::Phase(phase));
                        }
                    }
                }
                for (j, reversal) in reversals.iter().enumerate() {
                    if let Some((phase, torque)) = *reversal {
                        // The one-sided limits at the jump are τ_i|_{k_c=0} ± k_ci.
                        offer(&mut best, j, row_of(side * torque + coulomb), Source::Jump(phase));
                    }
                }
            }
            for (j, &(value, source)) in best.iter().enumerate() {
                out.rows.push(j * rows_per_sample + row_in_sample);
                out.values.push(value);
                out.times_s.push(source.phase(m) / local.omega);
                if derivatives {
                    match source {
                        Source::Sample(k) => {
                            let first = k * buffers.gradient_stride + buffers.pattern.row_offsets[row_in_sample];
                            out.gradients.extend_from_slice(&buffers.row_gradients[first..first + width]);
                        }
                        Source::Phase(phase) | Source::Closed(phase) | Source::Jump(phase) => {
                            local.gradient_at(quantity, slot, phase);
                            out.gradients.extend(local.gradient[..width].iter().map(|d| d / limit * side));
                        }
                    }
                    if let Source::Sample(k) = source {
                        // The sample is shared with interval j − 1 (k = j) or j + 1.
                        let other = if k == j { (j + m - 1) % m } else { (j + 1) % m };
                        if matches!(best[other], (peak, Source::Phase(_)) if peak >= value) {
                            let rows = (j * rows_per_sample + row_in_sample, other * rows_per_sample + row_in_sample);
                            out.shared_samples.push(rows);
                        }
                    }
                    if let Source::Phase(phase) = source {
                        let step = CURVATURE_STEP * h;
                        let directions = &mut out.curvature_directions;
                        if let Some(kappa) =
                            peak_curvature(local, quantity, slot, width, phase, step, side / limit, directions)
                        {
                            out.curvature_rows.push(j * rows_per_sample + row_in_sample);
                            out.curvature_kappa.push(kappa);
                        }
                    }
                }
            }
        }
        out
    }
}
