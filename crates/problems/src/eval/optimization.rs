//! Gait optimization problems: decision variables, bounds, an objective and constraints over one
//! period of steady undulation with the surge joint clamped, all with exact gradients.
//!
//! A period is sampled at M phases `θ_j = 2πj/M` (times `t_j = j/(M f)`). At each sample the gait
//! gives q, q̇, q̈ and their derivatives with respect to the variables x; the fin's inverse
//! dynamics gives the force and the torques with their derivatives with respect to q, q̇, q̈ (and
//! the chain rule combines them: `dτ_i/dx = Σ_j ∂τ_i/∂q_j dq_j/dx + ∂τ_i/∂q̇_j dq̇_j/dx +
//! ∂τ_i/∂q̈_i dq̈_i/dx`). Frequency enters through `q̇ = ω g'(θ)`, `q̈ = ω² g''(θ)`.
//!
//! Objectives (all maximized):
//! - `mean-thrust`: `F̄z = (1/M) Σ_j Fz(t_j)`, N.
//! - `thrust-per-power`: `F̄z / P̄⁺`, N/W, with the mean positive mechanical power
//!   `P̄⁺ = (1/M) Σ_j Σ_i max(τ_i q̇_i, 0)` (servos do not recover energy).
//! - `reverse-thrust`: `−F̄z`, N (a thrust map's reverse end).
//! - `least-mean-positive-power`: `−P̄⁺`, W (a thrust map's points, with a thrust demand).
//!
//! Constraints, each written `c(x) ≤ 0` and scaled by its limit (so a value of −0.2 means 20 %
//! margin): at every sample `±τ_i/τ_max,i − 1`, `±q̇_i/q̇_max − 1`, `±q_i/q_max − 1`,
//! `±(q_i − q_{i+1})/Δq_max − 1`; over the period `1 − F̄z/F_min`, `P̄⁺/P_max − 1` and a thrust
//! demand's `±(F̄z − F_d)/F_s − β` ([`crate::constraints::ThrustDemand`]).
//!
//! Coulomb friction `k_c sgn(q̇)` makes torque constraints jump where a ray reverses. Gradient
//! solvers may evaluate with the smooth `k_c tanh(q̇/ε)` ([`Friction::Smoothed`]); reports
//! always use the true sign ([`Friction::True`]).
//!
//! # Limits at every instant
//!
//! A servo plays the motion continuously, so a limit must hold at every instant, not only at
//! the samples. In [`LimitMode::Continuous`] (the default of problems built from files) the rows
//! keep the sampled rows' count and order, but row (sample j, kind, series i, side s) is the
//! maximum over the interval `[t_j, t_{j+1}]` (periodic: `t_M = t_0 + T`) of
//! `s·g_i(t)/limit − 1`, g_i the limited quantity (τ_i, q̇_i, q_i or q_i − q_{i+1}). Where the
//! maximum is at an endpoint it is the larger of sample rows j and j + 1; interior maxima are
//! located from the sample-discrete local maxima (`r_j > r_{j−1}`, `r_j ≥ r_{j+1}`, periodic) by
//! Brent's method on `[t_{j−1}, t_{j+1}]` ([`finopt_numerics::peaks`]), evaluating only what the
//! quantity needs ([`Fin::ray_torque`]: two units; speed, angle and separation: the gait), and
//! assigned to the interval that contains them. For the sine families the peaks of q_i, q̇_i and
//! q_i − q_{i+1} (a sine too) are closed form. With the true Coulomb sign τ_i jumps by 2k_ci where
//! q̇_i crosses 0, so in an interval where q̇_i changes sign the one-sided limit
//! `s·τ_i|_{k_c = 0} + k_ci` at the crossing is a candidate too. A row's gradient is the
//! gradient at its argmax phase θ* (Danskin), at fixed phase like the samples' (at an interior
//! maximum the phase derivative vanishes, so fixed phase and fixed time agree). A NaN anywhere
//! in a quantity makes its rows NaN. [`LimitMode::Sampled`] keeps the rows at the samples.

pub use crate::constraints::Limits;
use crate::constraints::{Constrained, ConstraintInfo, ConstraintKind, ConstraintLayout, ConstraintRows};
use crate::continuous::SampleBuffers;
use crate::continuous::SeriesRows;
use crate::gait::{Gait, GaitLayout, sample_phase_rad};
use crate::nlp::{DenseCheck, FineCheck, NlpProblem, NlpValues, NlpWorkspace, PeakCurvature};
use crate::pattern::{DerivativePattern, RayMotion};
use crate::sparse::SparseRows;
use finopt_model::{Fin, FinJacobian, FinOutput, FinState, VertexCombination};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// What the optimizer maximizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Mean surge force F̄z over a period, N.
    MeanThrust,
    /// Mean thrust per mean positive mechanical power, N/W.
    ThrustPerPower,
    /// The reverse mean thrust −F̄z, N.
    ReverseThrust,
    /// Minus the mean positive mechanical power, −P̄⁺, W (maximizing it spends the least).
    LeastMeanPositivePower,
}

impl Objective {
    /// The objective's name as written in problem files.
    pub fn name(self) -> &'static str {
        match self {
            Self::MeanThrust => "mean-thrust",
            Self::ThrustPerPower => "thrust-per-power",
            Self::ReverseThrust => "reverse-thrust",
            Self::LeastMeanPositivePower => "least-mean-positive-power",
        }
    }

    /// The objective's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::MeanThrust | Self::ReverseThrust => "N",
            Self::ThrustPerPower => "N/W",
            Self::LeastMeanPositivePower => "W",
        }
    }
}

/// Where the per-instant limits (torque, speed, angle, separation) are enforced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum LimitMode {
    /// At the M samples only (the quantity may exceed its limit between them).
    Sampled,
    /// At every instant: each row the maximum of its quantity over its sample interval.
    #[default]
    Continuous,
}

impl LimitMode {
    /// The mode's name (`sampled`, `continuous`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Sampled => "sampled",
            Self::Continuous => "continuous",
        }
    }

    /// Where the mode holds the limits, in words (`at every instant`, `at the samples only`).
    pub fn description(self) -> &'static str {
        match self {
            Self::Sampled => "at the samples only",
            Self::Continuous => "at every instant",
        }
    }
}

impl finopt_numerics::Choice for LimitMode {
    const ALL: &'static [Self] = &[Self::Continuous, Self::Sampled];

    fn name(self) -> &'static str {
        Self::name(self)
    }
}

/// Coulomb friction model used in an evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Friction {
    /// The true `k_c sgn(q̇)`.
    True,
    /// The smooth `k_c tanh(q̇/ε)` with the problem's ε.
    Smoothed,
}

/// A gait optimization problem over one period.
#[derive(Clone, Debug, PartialEq)]
pub struct OptimizationProblem {
    /// The problem's name.
    pub name: String,
    /// The fin with the true Coulomb sign.
    pub fin: Fin,
    /// The fin with smooth Coulomb friction (ε from the problem file).
    pub smoothed_fin: Fin,
    /// The gait family and its sizes; `frequency_is_parameter` says whether f is the last variable.
    pub layout: GaitLayout,
    /// Frequency when it is not a variable, Hz.
    pub fixed_frequency_hz: f64,
    /// Variable names with units (`amplitude_deg`, ...).
    pub variable_names: Vec<String>,
    /// Lower bounds of the variables.
    pub lower: Vec<f64>,
    /// Upper bounds of the variables.
    pub upper: Vec<f64>,
    /// Starting point (inside the bounds).
    pub start: Vec<f64>,
    /// Samples per period M.
    pub samples_per_period: usize,
    /// What is maximized.
    pub objective: Objective,
    /// The limits.
    pub limits: Limits,
    /// Where the per-instant limits are enforced (files: continuous).
    pub limit_mode: LimitMode,
    /// The problem file's solver settings (`[optimize.sqp]`); the defaults where it has none.
    pub solver_options: SolverOptions,
}

/// Solver settings a problem file may give (`[optimize.sqp]`), each None for the solver's
/// default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverOptions {
    /// SQP's iteration cap (`max_iterations`, default 200).
    pub sqp_max_iterations: Option<usize>,
    /// After how many BFGS iterations SQP switches to the exact Hessian (`exact_hessian_after`,
    /// default 30; 0: from the start).
    pub sqp_exact_hessian_after: Option<usize>,
}

/// Per-sample quantities of an evaluation (for reports and plots).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleRecord {
    /// Time t_j, s.
    pub time_s: f64,
    /// Ray angles, rad.
    pub angles_rad: Vec<f64>,
    /// Ray rates, rad/s.
    pub rates_rad_s: Vec<f64>,
    /// Force [Fx, Fy, Fz], N.
    pub force_n: [f64; 3],
    /// Total torque per ray, N m.
    pub torque_nm: Vec<f64>,
}

/// The result of evaluating a point.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// The objective (to maximize).
    pub objective: f64,
    /// Mean thrust F̄z, N.
    pub mean_thrust_n: f64,
    /// Mean mechanical power (signed) `(1/M) Σ_j Σ_i τ_i q̇_i`, W.
    pub mean_power_w: f64,
    /// Mean positive mechanical power P̄⁺, W.
    pub mean_positive_power_w: f64,
    /// Peak |τ_i| per ray over the samples, N m.
    pub peak_torque_nm: Vec<f64>,
    /// Constraint values `c ≤ 0`, in the order of [`OptimizationProblem::constraint_info`].
    pub constraints: Vec<f64>,
    /// Gradient of the objective, if requested.
    pub objective_gradient: Option<Vec<f64>>,
    /// Constraint Jacobian (rows: constraints, columns: variables; each row stores the
    /// variables it touches), if requested.
    pub jacobian: Option<SparseRows>,
    /// Per-sample records, if requested.
    pub samples: Option<Vec<SampleRecord>>,
    /// With continuous limits, the time of each row's worst instant, s (NaN for period rows).
    pub peak_times_s: Option<Vec<f64>>,
    /// With continuous limits and derivatives, the curvature of the rows at interior peaks.
    pub peak_curvature: Option<PeakCurvature>,
}

impl Evaluation {
    /// Largest constraint value (≤ 0 when feasible) and its row, or None without constraints.
    pub fn worst_constraint(&self) -> Option<(usize, f64)> {
        self.constraints.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Largest violation `max(0, max c)`; infinite if a row is NaN (never feasible).
    pub fn violation(&self) -> f64 {
        if self.constraints.iter().any(|c| c.is_nan()) {
            return f64::INFINITY;
        }
        self.worst_constraint().map_or(0.0, |(_, v)| v.max(0.0))
    }
}

impl ConstraintRows for Evaluation {
    fn constraint_values(&self) -> &[f64] {
        &self.constraints
    }
    fn row_times_s(&self) -> Option<&[f64]> {
        self.peak_times_s.as_deref()
    }
}

/// What an evaluation computes beyond values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvaluationRequest {
    /// Objective gradient and constraint Jacobian.
    pub derivatives: bool,
    /// Per-sample records.
    pub samples: bool,
    /// Friction model.
    pub friction: Friction,
    /// Samples per period (None: the problem's M).
    pub samples_per_period: Option<usize>,
    /// Evaluate samples in parallel (rayon); evaluations of at least [`PARALLEL_UNIT_SAMPLES`]
    /// ray-samples run in parallel anyway (the numbers are the same).
    pub parallel: bool,
    /// Where per-instant limits are enforced (None: the problem's mode).
    pub limit_mode: Option<LimitMode>,
}

impl EvaluationRequest {
    /// Values only, true friction, the problem's M, serial (below [`PARALLEL_UNIT_SAMPLES`]).
    pub fn values() -> Self {
        Self {
            derivatives: false,
            samples: false,
            friction: Friction::True,
            samples_per_period: None,
            parallel: false,
            limit_mode: None,
        }
    }

    /// Values and derivatives with smoothed friction (what gradient solvers use).
    pub fn derivatives() -> Self {
        Self { derivatives: true, friction: Friction::Smoothed, ..Self::values() }
    }
}

/// One fin's outputs at a sample: forces, torques and the torques' derivatives.
#[derive(Clone, Debug)]
struct FinSample {
    output: FinOutput,
    jacobian: FinJacobian,
    /// Each ray's torque derivatives over its torque pattern, at the workspace's `torque_offsets`.
    d_torque: Vec<f64>,
}

impl FinSample {
    fn new(ray_count: usize, torque_entries: usize) -> Self {
        Self {
            output: FinOutput::new(ray_count),
            jacobian: FinJacobian::new(ray_count),
            d_torque: vec![0.0; torque_entries],
        }
    }

    /// Evaluates `fin` at the motion's state, with the torques' derivatives chained through the
    /// gait over each ray's torque pattern when `derivatives` is set.
    fn evaluate(
        &mut self,
        fin: &Fin,
        pattern: &DerivativePattern,
        motion: &RayMotion,
        torque_offsets: &[usize],
        derivatives: bool,
    ) {
        let state = FinState {
            surge_velocity_m_s: 0.0,
            angles_rad: &motion.angles,
            rates_rad_s: &motion.rates,
            accelerations_rad_s2: &motion.accelerations,
        };
        if !derivatives {
            fin.inverse_dynamics(&state, &mut self.output);
            return;
        }
        fin.inverse_dynamics_with_jacobian(&state, &mut self.output, &mut self.jacobian);
        let (n, jac) = (pattern.ray_columns.len(), &self.jacobian);
        for i in 0..n {
            let torque = &pattern.torques[i];
            let row = &mut self.d_torque[torque_offsets[i]..torque_offsets[i + 1]];
            row.fill(0.0);
            // The fin's torque Jacobian is tridiagonal: ray i couples to its neighbours only.
            for (jr, positions) in &torque.rays {
                let at = i * n + *jr;
                let (tq, tqd, tqdd) =
                    (jac.torque_wrt_angle[at], jac.torque_wrt_rate[at], jac.torque_wrt_acceleration[at]);
                if tq == 0.0 && tqd == 0.0 && tqdd == 0.0 {
                    continue;
                }
                let (d_angle, d_rate, d_acceleration) = motion.ray(pattern, *jr);
                for (k, &pos) in positions.iter().enumerate() {
                    row[pos] += tq * d_angle[k] + tqd * d_rate[k] + tqdd * d_acceleration[k];
                }
            }
        }
    }
}

/// Reusable buffers of one sample evaluation (no allocation per sample).
#[derive(Clone, Debug)]
pub struct SampleWorkspace {
    motion: RayMotion,
    /// The fin's outputs (forces, power, and the torques without an uncertainty box).
    nominal: FinSample,
    /// Under an uncertainty box, each direction fin's outputs ([`VertexCombination`]).
    directions: Vec<FinSample>,
    /// Under an uncertainty box, each vertex's torques and their derivatives (combined).
    vertices: Vec<FinSample>,
    torque_offsets: Vec<usize>,
    /// `∂(τ_i q̇_i)` over ray i's torque pattern (scratch).
    d_power: Vec<f64>,
}

impl SampleWorkspace {
    /// Under an uncertainty box: every vertex's torques (and their derivatives) from the K
    /// direction fins evaluated at the workspace's motion (affine in the coefficients).
    fn combine_vertices(&mut self, combination: &VertexCombination, pattern: &DerivativePattern, derivatives: bool) {
        let n = pattern.ray_columns.len();
        for (direction, direction_fin) in self.directions.iter_mut().zip(&combination.direction_fins) {
            direction.evaluate(direction_fin, pattern, &self.motion, &self.torque_offsets, derivatives);
        }
        let (nominal, directions, offsets) = (&self.nominal, &self.directions, &self.torque_offsets);
        for (v, vertex) in self.vertices.iter_mut().enumerate() {
            for i in 0..n {
                let base = nominal.output.torque_nm[i];
                let mut torque = base;
                for (k, direction) in directions.iter().enumerate() {
                    torque += combination.weight(v, k, i) * (direction.output.torque_nm[i] - base);
                }
                vertex.output.torque_nm[i] = torque;
                if derivatives {
                    for p in offsets[i]..offsets[i + 1] {
                        let base = nominal.d_torque[p];
                        let mut d = base;
                        for (k, direction) in directions.iter().enumerate() {
                            d += combination.weight(v, k, i) * (direction.d_torque[p] - base);
                        }
                        vertex.d_torque[p] = d;
                    }
                }
            }
        }
    }

    /// Buffers for a problem's derivative pattern, with the uncertainty box's `combination`.
    pub fn new(pattern: &DerivativePattern, gait: &GaitLayout, combination: Option<&VertexCombination>) -> Self {
        let n = pattern.ray_columns.len();
        let mut torque_offsets = vec![0];
        for t in &pattern.torques {
            torque_offsets.push(torque_offsets.last().copied().unwrap_or(0) + t.columns.len());
        }
        let widest = pattern.torques.iter().map(|t| t.columns.len()).max().unwrap_or(0);
        let entries = torque_offsets.last().copied().unwrap_or(0);
        Self {
            motion: RayMotion::new(pattern, gait),
            nominal: FinSample::new(n, entries),
            directions: vec![FinSample::new(n, entries); combination.map_or(0, |c| c.direction_fins.len())],
            vertices: vec![FinSample::new(n, entries); combination.map_or(0, VertexCombination::vertex_count)],
            torque_offsets,
            d_power: vec![0.0; widest],
        }
    }
}

/// A solve's workspaces ([`NlpProblem::create_workspace`]): one for exact values, one for
/// derivatives, each made at its first use.
#[derive(Debug, Default)]
struct SolveWorkspaces {
    /// For [`NlpProblem::values_in`].
    values: Option<EvaluationWorkspace>,
    /// For [`NlpProblem::derivatives_in`].
    derivatives: Option<EvaluationWorkspace>,
}

/// What an [`EvaluationWorkspace`] was made for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct WorkspaceKey {
    /// Samples per period.
    samples: usize,
    /// Whether derivatives are computed.
    derivatives: bool,
    /// The friction model.
    friction: Friction,
}

impl WorkspaceKey {
    /// The key of `request` on `problem`.
    fn of(problem: &OptimizationProblem, request: &EvaluationRequest) -> Self {
        Self {
            samples: request.samples_per_period.unwrap_or(problem.samples_per_period).max(1),
            derivatives: request.derivatives,
            friction: request.friction,
        }
    }
}

/// The per-sample strides of an [`EvaluationWorkspace`]'s buffers.
#[derive(Clone, Copy, Debug)]
struct Strides {
    /// `[thrust, power, positive power, |τ_i| (N), d thrust (P), d positive power (P)]`.
    scalar: usize,
    /// The sample's rows.
    row: usize,
    /// The rows' compact gradients.
    gradient: usize,
    /// The limited quantities.
    quantity: usize,
    /// The rays' rates.
    rate: usize,
}

/// The mean thrust and positive power of an evaluation.
#[derive(Clone, Copy, Debug)]
struct Means {
    /// F̄z, N.
    thrust: f64,
    /// P̄⁺, W.
    positive_power: f64,
}

/// Everything an evaluation needs besides the point (Crocoddyl's `createData`): the constraint
/// layout and the derivative pattern, the samples' buffers, the sample workspace and, under an
/// uncertainty box, the vertex fins. Made by [`OptimizationProblem::workspace_for`] for one kind of
/// evaluation (samples, derivatives, friction) and reused by
/// [`OptimizationProblem::evaluate_in`]; a solve keeps one per kind ([`NlpProblem::create_workspace`]).
#[derive(Clone, Debug)]
pub struct EvaluationWorkspace {
    key: WorkspaceKey,
    strides: Strides,
    layout: ConstraintLayout,
    pattern: DerivativePattern,
    combination: Option<VertexCombination>,
    vertex_fins: Vec<Fin>,
    sample: SampleWorkspace,
    scalars: Vec<f64>,
    rows: Vec<f64>,
    row_gradients: Vec<f64>,
    quantities: Vec<f64>,
    rates: Vec<f64>,
}

/// One ray's mechanical power `τ_i q̇_i` at a sample, for its derivative.
struct RayPower<'a> {
    pattern: &'a DerivativePattern,
    motion: &'a RayMotion,
    ray: usize,
    torque_nm: f64,
    /// `∂τ_i` over the ray's torque pattern.
    d_torque: &'a [f64],
}

impl RayPower<'_> {
    /// Adds `∂(τ_i q̇_i) = ∂τ_i q̇_i + τ_i ∂q̇_i` (over the ray's torque pattern) to `out`
    /// (`scratch`: at least the pattern's width).
    fn add_derivative(&self, scratch: &mut [f64], out: &mut [f64]) {
        let (i, torque) = (self.ray, &self.pattern.torques[self.ray]);
        let d_power = &mut scratch[..torque.columns.len()];
        d_power.fill(0.0);
        let (_, d_rate, _) = self.motion.ray(self.pattern, i);
        if let Some((_, positions)) = torque.rays.iter().find(|(r, _)| *r == i) {
            for (k, &pos) in positions.iter().enumerate() {
                d_power[pos] = d_rate[k];
            }
        }
        for (pos, &c) in torque.columns.iter().enumerate() {
            out[c] += self.d_torque[pos] * self.motion.rates[i] + self.torque_nm * d_power[pos];
        }
    }
}

/// Where one sample writes its results: disjoint slices of the evaluation's buffers.
struct SampleSlots<'a> {
    /// `[thrust, power, positive power, peak |τ_i| (N), d thrust (P), d positive power (P)]`.
    scalars: &'a mut [f64],
    /// The sample's constraint rows.
    rows: &'a mut [f64],
    /// The rows' gradients, compact: row r at [`DerivativePattern::row_offsets`]`[r]`.
    row_gradients: &'a mut [f64],
    /// The limited quantities, one per series of each block (unscaled: N m, rad/s, rad).
    quantities: &'a mut [f64],
    /// Every ray's rate, rad/s.
    rates: &'a mut [f64],
}

impl OptimizationProblem {
    /// The problem of one concrete gait: its parameters are the variables, unbounded, starting
    /// at the gait; the frequency fixed; limits at every instant.
    #[allow(clippy::too_many_arguments)]
    pub fn of_gait(
        name: &str,
        fin: Fin,
        smoothed_fin: Fin,
        gait: &Gait,
        samples_per_period: usize,
        objective: Objective,
        limits: Limits,
    ) -> Self {
        let count = gait.layout.parameter_count();
        Self {
            name: name.to_string(),
            fin,
            smoothed_fin,
            layout: gait.layout.clone(),
            fixed_frequency_hz: gait.frequency_hz,
            variable_names: gait.layout.parameter_names(),
            lower: vec![f64::NEG_INFINITY; count],
            upper: vec![f64::INFINITY; count],
            start: gait.parameters.clone(),
            samples_per_period,
            objective,
            limits,
            limit_mode: LimitMode::Continuous,
            solver_options: SolverOptions::default(),
        }
    }
}

impl OptimizationProblem {
    /// The same problem in another fluid (both fins rebuilt, validated): e.g. the paper's model
    /// without added mass, `FluidParams { added_mass_coefficient: 0.0, ..*problem.fin.fluid() }`.
    pub fn with_fluid(&self, fluid: finopt_model::FluidParams) -> Result<Self, finopt_model::ModelError> {
        Ok(Self {
            fin: self.fin.with_fluid(fluid)?,
            smoothed_fin: self.smoothed_fin.with_fluid(fluid)?,
            ..self.clone()
        })
    }

    /// The same problem without added mass (C_a = 0): the paper's model, which the
    /// independently computed optima in the tests (`tests/common/reference.rs`) solve.
    pub fn without_added_mass(&self) -> Self {
        let fluid = finopt_model::FluidParams { added_mass_coefficient: 0.0, ..*self.fin.fluid() };
        self.with_fluid(fluid).expect("C_a = 0 is valid")
    }

    /// Under [`Limits::uncertainty`], `fin` (the problem's fin or its smoothed twin) at every
    /// vertex of the box, in vertex order; empty without a box or a torque limit.
    pub fn vertex_fins(&self, fin: &Fin) -> Vec<Fin> {
        match (&self.limits.uncertainty, &self.limits.torque_nm) {
            (Some(vertices), Some(_)) => {
                vertices.vertex_fins(fin).expect("a validated box gives valid fins (coefficients ≥ 0, C_a ≤ 3)")
            }
            _ => Vec::new(),
        }
    }

    /// Under [`Limits::uncertainty`], how every vertex's torques on `fin` combine from K + 1
    /// evaluations (None without a box or a torque limit).
    pub fn vertex_combination(&self, fin: &Fin) -> Option<VertexCombination> {
        match (&self.limits.uncertainty, &self.limits.torque_nm) {
            (Some(vertices), Some(_)) => Some(
                VertexCombination::new(vertices, fin)
                    .expect("a validated box gives valid fins (coefficients ≥ 0, C_a ≤ 3)"),
            ),
            _ => None,
        }
    }

    /// The fins the torque blocks are played on, by the blocks' [`SampleBlock::vertex`] (0
    /// without one): `fin` alone, or the vertex fins.
    ///
    /// [`SampleBlock::vertex`]: crate::constraints::SampleBlock::vertex
    pub fn torque_fins<'a>(fin: &'a Fin, vertex_fins: &'a [Fin]) -> Vec<&'a Fin> {
        if vertex_fins.is_empty() { vec![fin] } else { vertex_fins.iter().collect() }
    }

    /// Number of variables.
    pub fn variable_count(&self) -> usize {
        self.lower.len()
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.fin.ray_count()
    }

    /// The constraint list of the problem's limits ([`ConstraintLayout`]).
    pub fn constraint_layout(&self) -> ConstraintLayout {
        ConstraintLayout::new(&self.limits, self.ray_count())
    }

    /// A copy that enforces the per-instant limits in `mode`.
    pub fn with_limit_mode(mut self, mode: LimitMode) -> Self {
        self.limit_mode = mode;
        self
    }

    /// Number of constraint rows at `samples_per_period` samples.
    pub fn constraint_count(&self, samples_per_period: usize) -> usize {
        self.constraint_layout().row_count(samples_per_period)
    }

    /// What each constraint row measures, at `samples_per_period` samples.
    pub fn constraint_info(&self, samples_per_period: usize) -> Vec<ConstraintInfo> {
        self.constraint_layout().info(samples_per_period)
    }

    /// Frequency at `x`, Hz.
    pub fn frequency_hz(&self, x: &[f64]) -> f64 {
        self.layout.frequency_hz(x, self.fixed_frequency_hz)
    }

    /// The concrete gait at `x`.
    pub fn gait(&self, x: &[f64]) -> Gait {
        let shape = self.layout.shape_parameter_count();
        Gait {
            layout: GaitLayout { frequency_is_parameter: false, ..self.layout.clone() },
            parameters: x[..shape].to_vec(),
            frequency_hz: self.frequency_hz(x),
        }
    }

    /// The variables of a concrete gait of the problem's family and sizes, or of one that
    /// [`crate::gait::convert()`] carries over exactly (its frequency becomes the frequency
    /// variable when f is one).
    pub fn variables_of(&self, gait: &Gait) -> Result<Vec<f64>, String> {
        let expected = GaitLayout { frequency_is_parameter: false, ..self.layout.clone() };
        // A gait of another family that plays exactly the same motion is carried over; any
        // other is refused with both layouts named.
        let converted;
        let gait = if gait.layout == expected {
            gait
        } else {
            converted = crate::gait::convert(gait, &expected).map_err(|e| e.reason)?;
            &converted
        };
        let mut x = gait.parameters.clone();
        if self.layout.frequency_is_parameter {
            x.push(gait.frequency_hz);
        } else if (gait.frequency_hz - self.fixed_frequency_hz).abs() > 1e-12 * self.fixed_frequency_hz {
            return Err(format!(
                "the gait's frequency {} Hz differs from the problem's fixed {} Hz",
                gait.frequency_hz, self.fixed_frequency_hz
            ));
        }
        Ok(x)
    }

    /// Evaluates the objective and constraints at `x` (and what `request` asks for besides), with
    /// a workspace made for this call (see [`OptimizationProblem::evaluate_in`] to reuse one).
    ///
    /// Panics if `x` does not have one entry per variable.
    pub fn evaluate(&self, x: &[f64], request: &EvaluationRequest) -> Evaluation {
        self.evaluate_in(x, request, &mut self.workspace_for(request))
    }

    /// The workspace of evaluations like `request` (its samples, derivatives and friction):
    /// Crocoddyl's `createData`, made once and filled by [`OptimizationProblem::evaluate_in`].
    pub fn workspace_for(&self, request: &EvaluationRequest) -> EvaluationWorkspace {
        let key = WorkspaceKey::of(self, request);
        let fin = self.fin_for(key.friction);
        let layout = self.constraint_layout();
        let pattern = DerivativePattern::new(&self.layout, &layout);
        let (n, nv, m) = (self.ray_count(), self.variable_count(), key.samples);
        // Each sample writes into its own slots of these buffers (a zero-width stride would make
        // empty chunks, so strides are at least 1).
        let strides = Strides {
            scalar: 3 + n + 2 * nv,
            row: layout.rows_per_sample().max(1),
            gradient: if key.derivatives { pattern.row_entries().max(1) } else { 1 },
            quantity: layout.blocks.iter().map(|b| b.series()).sum::<usize>().max(1),
            rate: n,
        };
        let combination = self.vertex_combination(fin);
        let sample = SampleWorkspace::new(&pattern, &self.layout, combination.as_ref());
        EvaluationWorkspace {
            key,
            scalars: vec![0.0; m * strides.scalar],
            rows: vec![0.0; m * strides.row],
            row_gradients: vec![0.0; m * strides.gradient],
            quantities: vec![0.0; m * strides.quantity],
            rates: vec![0.0; m * strides.rate],
            strides,
            vertex_fins: self.vertex_fins(fin),
            layout,
            pattern,
            combination,
            sample,
        }
    }

    /// The fin of a friction model.
    fn fin_for(&self, friction: Friction) -> &Fin {
        match friction {
            Friction::True => &self.fin,
            Friction::Smoothed => &self.smoothed_fin,
        }
    }

    /// [`OptimizationProblem::evaluate`] in `workspace`: no scratch is allocated when the
    /// workspace was made for evaluations like `request` (otherwise it is made again first).
    ///
    /// Samples run in parallel when `request.parallel` is set or the evaluation is large
    /// (at least [`PARALLEL_UNIT_SAMPLES`] ray-samples); the numbers are the same either way
    /// (each sample writes its own slots, and the sums run in sample order).
    ///
    /// Panics if `x` does not have one entry per variable.
    pub fn evaluate_in(
        &self,
        x: &[f64],
        request: &EvaluationRequest,
        workspace: &mut EvaluationWorkspace,
    ) -> Evaluation {
        self.evaluate_in_until(x, request, workspace, None).expect("never stopped")
    }

    /// [`OptimizationProblem::evaluate`], stopping soon after `stop` is set (by another thread
    /// or a signal handler: it is looked at before each sample and each limited series); None
    /// when it was.
    pub fn evaluate_until(
        &self,
        x: &[f64],
        request: &EvaluationRequest,
        stop: &std::sync::atomic::AtomicBool,
    ) -> Option<Evaluation> {
        self.evaluate_in_until(x, request, &mut self.workspace_for(request), Some(stop))
    }

    /// [`OptimizationProblem::evaluate_in`], stopping soon after `stop` (if any) is set; None
    /// when it was.
    fn evaluate_in_until(
        &self,
        x: &[f64],
        request: &EvaluationRequest,
        workspace: &mut EvaluationWorkspace,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Option<Evaluation> {
        let stopped = || finopt_numerics::stop_requested(stop);
        assert_eq!(x.len(), self.variable_count(), "one value per variable");
        if workspace.key != WorkspaceKey::of(self, request) {
            *workspace = self.workspace_for(request);
        }
        let ws = &mut *workspace;
        let (m, n) = (ws.key.samples, self.ray_count());
        let fin = self.fin_for(request.friction);
        let request = &EvaluationRequest { parallel: request.parallel || m * n >= PARALLEL_UNIT_SAMPLES, ..*request };
        let records = self.sample_all(fin, x, request, ws, stop);
        if stopped() {
            return None;
        }
        let strides = ws.strides;
        let inv_m = 1.0 / m as f64;
        let per_sample = || ws.scalars.chunks(strides.scalar);
        let mean_thrust = per_sample().map(|s| s[0]).sum::<f64>() * inv_m;
        let mean_power = per_sample().map(|s| s[1]).sum::<f64>() * inv_m;
        let mean_positive_power = per_sample().map(|s| s[2]).sum::<f64>() * inv_m;
        let mut peak_torque = vec![0.0f64; n];
        for s in per_sample() {
            for (p, v) in peak_torque.iter_mut().zip(&s[3..3 + n]) {
                *p = p.max(*v);
            }
        }
        let objective = match self.objective {
            Objective::MeanThrust => mean_thrust,
            Objective::ThrustPerPower => mean_thrust / mean_positive_power,
            Objective::ReverseThrust => -mean_thrust,
            Objective::LeastMeanPositivePower => -mean_positive_power,
        };
        let layout = &ws.layout;
        let (rows_per_sample, total_rows) = (layout.rows_per_sample(), layout.row_count(m));
        let mut constraints = Vec::with_capacity(total_rows);
        for sample_rows in ws.rows.chunks(strides.row) {
            constraints.extend_from_slice(&sample_rows[..rows_per_sample]);
        }
        for row in &layout.period {
            constraints.push(row.value(mean_thrust, mean_positive_power));
        }

        let continuous = request.limit_mode.unwrap_or(self.limit_mode) == LimitMode::Continuous;
        let continuous_rows = continuous.then(|| {
            let buffers = SampleBuffers {
                m,
                pattern: &ws.pattern,
                rows: &ws.rows,
                row_stride: strides.row,
                row_gradients: &ws.row_gradients,
                gradient_stride: strides.gradient,
                quantities: &ws.quantities,
                quantity_stride: strides.quantity,
                rates: &ws.rates,
            };
            // The vertex fins locate the peaks between samples (the samples combine theirs).
            let torque_fins = Self::torque_fins(fin, &ws.vertex_fins);
            self.continuous_rows(&torque_fins, layout, x, request, &buffers, stop)
        });
        if stopped() {
            return None;
        }
        let mut peak_times = continuous.then(|| vec![f64::NAN; total_rows]);
        if let (Some(series), Some(times)) = (&continuous_rows, &mut peak_times) {
            for s in series {
                for (k, &row) in s.rows.iter().enumerate() {
                    constraints[row] = s.values[k];
                    times[row] = s.times_s[k];
                }
            }
        }
        let (objective_gradient, jacobian, peak_curvature) = if request.derivatives {
            let means = Means { thrust: mean_thrust, positive_power: mean_positive_power };
            let (gradient, jacobian, curvature) = self.derivative_outputs(ws, means, continuous_rows.as_deref());
            (Some(gradient), Some(jacobian), curvature)
        } else {
            (None, None, None)
        };
        Some(Evaluation {
            objective,
            mean_thrust_n: mean_thrust,
            mean_power_w: mean_power,
            mean_positive_power_w: mean_positive_power,
            peak_torque_nm: peak_torque,
            constraints,
            objective_gradient,
            jacobian,
            samples: records,
            peak_times_s: peak_times,
            peak_curvature,
        })
    }

    /// Evaluates every sample into the workspace's buffers (in parallel when asked), and returns
    /// the samples' records if requested; once `stop` is set, the samples left are skipped.
    fn sample_all(
        &self,
        fin: &Fin,
        x: &[f64],
        request: &EvaluationRequest,
        ws: &mut EvaluationWorkspace,
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Option<Vec<SampleRecord>> {
        let stopped = || finopt_numerics::stop_requested(stop);
        let EvaluationWorkspace {
            key,
            strides,
            layout,
            pattern,
            combination,
            sample,
            scalars,
            rows,
            row_gradients,
            quantities,
            rates,
            ..
        } = ws;
        let (m, s) = (key.samples, *strides);
        let combination = combination.as_ref();
        let context = SampleContext { fin, combination, layout, pattern, x, m, request };
        if request.parallel {
            let slots = scalars
                .par_chunks_mut(s.scalar)
                .zip(rows.par_chunks_mut(s.row))
                .zip(row_gradients.par_chunks_mut(s.gradient))
                .zip(quantities.par_chunks_mut(s.quantity))
                .zip(rates.par_chunks_mut(s.rate))
                .enumerate();
            let records: Vec<Option<SampleRecord>> = slots
                .map_init(
                    || SampleWorkspace::new(pattern, &self.layout, combination),
                    |ws, (j, ((((scalars, rows), row_gradients), quantities), rates))| {
                        if stopped() {
                            return None;
                        }
                        let slots = SampleSlots { scalars, rows, row_gradients, quantities, rates };
                        self.sample(&context, j, ws, slots)
                    },
                )
                .collect();
            request.samples.then(|| records.into_iter().flatten().collect())
        } else {
            let mut records = Vec::new();
            let slots = scalars
                .chunks_mut(s.scalar)
                .zip(rows.chunks_mut(s.row))
                .zip(row_gradients.chunks_mut(s.gradient))
                .zip(quantities.chunks_mut(s.quantity))
                .zip(rates.chunks_mut(s.rate))
                .enumerate();
            for (j, ((((scalars, rows), row_gradients), quantities), rates)) in slots {
                if stopped() {
                    break;
                }
                let slots = SampleSlots { scalars, rows, row_gradients, quantities, rates };
                records.extend(self.sample(&context, j, sample, slots));
            }
            request.samples.then_some(records)
        }
    }

    /// The objective's gradient, the Jacobian (the samples' rows, the continuous rows' gradients
    /// at their peaks, the period rows) and the peak curvature of the continuous rows.
    fn derivative_outputs(
        &self,
        ws: &EvaluationWorkspace,
        means: Means,
        continuous_rows: Option<&[SeriesRows]>,
    ) -> (Vec<f64>, SparseRows, Option<PeakCurvature>) {
        let (m, nv, n) = (ws.key.samples, self.variable_count(), self.ray_count());
        let (layout, pattern, strides) = (&ws.layout, &ws.pattern, ws.strides);
        let inv_m = 1.0 / m as f64;
        let mut d_thrust = vec![0.0; nv];
        let mut d_power = vec![0.0; nv];
        for s in ws.scalars.chunks(strides.scalar) {
            let (thrust_part, power_part) = s[3 + n..].split_at(nv);
            for p in 0..nv {
                d_thrust[p] += thrust_part[p] * inv_m;
                d_power[p] += power_part[p] * inv_m;
            }
        }
        let (thrust, positive_power) = (means.thrust, means.positive_power);
        let gradient: Vec<f64> = match self.objective {
            Objective::MeanThrust => d_thrust.clone(),
            Objective::ThrustPerPower => (0..nv)
                .map(|p| (d_thrust[p] * positive_power - thrust * d_power[p]) / (positive_power * positive_power))
                .collect(),
            Objective::ReverseThrust => d_thrust.iter().map(|d| -d).collect(),
            Objective::LeastMeanPositivePower => d_power.iter().map(|d| -d).collect(),
        };
        let (rows_per_sample, total_rows) = (layout.rows_per_sample(), layout.row_count(m));
        let entries = m * pattern.row_entries() + layout.period.len() * nv;
        let mut jacobian = SparseRows::with_capacity(nv, total_rows, entries);
        for gradients in ws.row_gradients.chunks(strides.gradient) {
            for r in 0..rows_per_sample {
                let range = pattern.row_offsets[r]..pattern.row_offsets[r + 1];
                jacobian.push_row(&pattern.series_of_row(r).columns, &gradients[range]);
            }
        }
        let mut peak_curvature = None;
        if let Some(series) = continuous_rows {
            for s in series {
                let width = s.gradients.len() / s.rows.len().max(1);
                for (k, &row) in s.rows.iter().enumerate() {
                    jacobian.row_values_mut(row).copy_from_slice(&s.gradients[k * width..(k + 1) * width]);
                }
            }
            peak_curvature = Some(Self::peak_curvature(series, &jacobian, nv));
        }
        let all: Vec<usize> = (0..nv).collect();
        for row in &layout.period {
            let values: Vec<f64> = (0..nv).map(|p| row.derivative(d_thrust[p], d_power[p])).collect();
            jacobian.push_row(&all, &values);
        }
        (gradient, jacobian, peak_curvature)
    }

    /// The continuous rows' peak curvature, in row order, over the Jacobian's columns of each row.
    fn peak_curvature(series: &[SeriesRows], jacobian: &SparseRows, nv: usize) -> PeakCurvature {
        // (row, series, position in it), in row order.
        let mut entries: Vec<(usize, usize, usize)> = series
            .iter()
            .enumerate()
            .flat_map(|(k, s)| s.curvature_rows.iter().enumerate().map(move |(i, &row)| (row, k, i)))
            .collect();
        entries.sort_unstable();
        let stored = series.iter().map(|s| s.curvature_directions.len()).sum();
        let mut directions = SparseRows::with_capacity(nv, entries.len(), stored);
        for &(row, k, i) in &entries {
            let columns = jacobian.row(row).0;
            let width = columns.len();
            directions.push_row(columns, &series[k].curvature_directions[i * width..(i + 1) * width]);
        }
        let mut shared_samples: Vec<(usize, usize)> =
            series.iter().flat_map(|s| s.shared_samples.iter().copied()).collect();
        shared_samples.sort_unstable();
        PeakCurvature {
            rows: entries.iter().map(|entry| entry.0).collect(),
            kappa: entries.iter().map(|&(_, k, i)| series[k].curvature_kappa[i]).collect(),
            directions,
            shared_samples,
        }
    }

    /// Evaluates sample `j` into `slots`; returns the record if requested.
    fn sample(
        &self,
        context: &SampleContext,
        j: usize,
        ws: &mut SampleWorkspace,
        slots: SampleSlots,
    ) -> Option<SampleRecord> {
        let SampleContext { fin, combination, layout, pattern, x, m, request } = *context;
        let n = self.ray_count();
        let nv = self.variable_count();
        let frequency = self.frequency_hz(x);
        let omega = TAU * frequency;
        let phase = sample_phase_rad(j, m);
        let time = phase / omega;
        let derivatives = request.derivatives;
        ws.motion.set(pattern, x, phase, omega, derivatives, 0..n);
        ws.nominal.evaluate(fin, pattern, &ws.motion, &ws.torque_offsets, derivatives);
        if let Some(combination) = combination {
            ws.combine_vertices(combination, pattern, derivatives);
        }
        let motion = &ws.motion;
        let (head, derivative_part) = slots.scalars.split_at_mut(3 + n);
        let (d_thrust, d_positive_power) = derivative_part.split_at_mut(nv);
        if derivatives {
            // Chain rule through the gait over each ray's columns only.
            let jac = &ws.nominal.jacobian;
            d_thrust.fill(0.0);
            for jr in 0..n {
                let (fq, fqd, fqdd) =
                    (jac.force_wrt_angle[2][jr], jac.force_wrt_rate[2][jr], jac.force_wrt_acceleration[2][jr]);
                let (d_angle, d_rate, d_acceleration) = motion.ray(pattern, jr);
                for (k, &p) in pattern.ray_columns[jr].iter().enumerate() {
                    d_thrust[p] += fq * d_angle[k] + fqd * d_rate[k] + fqdd * d_acceleration[k];
                }
            }
        }
        let out = &ws.nominal.output;

        let mut power = 0.0;
        let mut positive_power = 0.0;
        d_positive_power.fill(0.0);
        for i in 0..n {
            let p = out.torque_nm[i] * motion.rates[i];
            power += p;
            if p > 0.0 {
                positive_power += p;
                if derivatives {
                    let torque = &ws.nominal.d_torque[ws.torque_offsets[i]..ws.torque_offsets[i + 1]];
                    let power = RayPower { pattern, motion, ray: i, torque_nm: out.torque_nm[i], d_torque: torque };
                    power.add_derivative(&mut ws.d_power, d_positive_power);
                }
            }
            head[3 + i] = out.torque_nm[i].abs();
        }
        head[0] = out.force_n[2];
        head[1] = power;
        head[2] = positive_power;

        slots.rates.copy_from_slice(&motion.rates);
        // The rows, block by block of the layout: per series side +1 then −1.
        let (rows, row_gradients, quantities) = (slots.rows, slots.row_gradients, slots.quantities);
        let mut row = 0;
        let mut series = 0;
        for block in &layout.blocks {
            // The fin whose torques the block holds: the vertex's under an uncertainty box.
            let torque_sample = block.vertex.map_or(&ws.nominal, |v| &ws.vertices[v]);
            for (i, &limit) in block.limits.iter().enumerate() {
                let value = match block.kind {
                    ConstraintKind::Torque => torque_sample.output.torque_nm[i],
                    ConstraintKind::Speed => motion.rates[i],
                    ConstraintKind::Angle => motion.angles[i],
                    _ => motion.angles[i] - motion.angles[i + 1],
                };
                quantities[series] = value;
                rows[row] = value / limit - 1.0;
                rows[row + 1] = -value / limit - 1.0;
                if derivatives {
                    let width = pattern.series[series].columns.len();
                    let (plus, minus) = row_gradients[pattern.row_offsets[row]..pattern.row_offsets[row] + 2 * width]
                        .split_at_mut(width);
                    match block.kind {
                        ConstraintKind::Torque => plus
                            .copy_from_slice(&torque_sample.d_torque[ws.torque_offsets[i]..ws.torque_offsets[i + 1]]),
                        ConstraintKind::Speed => plus.copy_from_slice(motion.ray(pattern, i).1),
                        ConstraintKind::Angle => plus.copy_from_slice(motion.ray(pattern, i).0),
                        _ => {
                            plus.fill(0.0);
                            for (side, (r, positions)) in pattern.series[series].rays.iter().enumerate() {
                                let sign = if side == 0 { 1.0 } else { -1.0 };
                                for (k, &pos) in positions.iter().enumerate() {
                                    plus[pos] += sign * motion.ray(pattern, *r).0[k];
                                }
                            }
                        }
                    }
                    for (g, minus) in plus.iter_mut().zip(minus) {
                        *g /= limit;
                        *minus = -*g;
                    }
                }
                series += 1;
                row += 2;
            }
        }
        request.samples.then(|| SampleRecord {
            time_s: time,
            angles_rad: motion.angles.clone(),
            rates_rad_s: motion.rates.clone(),
            force_n: out.force_n,
            torque_nm: out.torque_nm.clone(),
        })
    }
}

/// What every sample of one evaluation shares.
#[derive(Clone, Copy)]
struct SampleContext<'a> {
    fin: &'a Fin,
    /// Under an uncertainty box, how the vertices' torques combine from K + 1 fins.
    combination: Option<&'a VertexCombination>,
    layout: &'a ConstraintLayout,
    pattern: &'a DerivativePattern,
    x: &'a [f64],
    m: usize,
    request: &'a EvaluationRequest,
}

/// Evaluations of at least this many ray-samples (N · M) run their samples in parallel.
pub const PARALLEL_UNIT_SAMPLES: usize = 1024;

/// Samples per period at which the fine check restates the objective: this many times the
/// problem's.
pub const FINE_CHECK_FACTOR: usize = 4;
/// Samples per period of the fine check's dense grid: this many times the problem's.
pub const DENSE_CHECK_FACTOR: usize = 64;

impl OptimizationProblem {
    /// A copy whose per-sample limits (torque, speed, angle, separation) are multiplied by
    /// `factor` (< 1 tightens), for re-solving until a continuous-time check passes.
    pub fn with_scaled_limits(&self, factor: f64) -> Self {
        let mut out = self.clone();
        let l = &mut out.limits;
        if let Some(torque) = &mut l.torque_nm {
            for t in torque.iter_mut() {
                *t *= factor;
            }
        }
        l.speed_rad_s = l.speed_rad_s.map(|v| v * factor);
        l.angle_rad = l.angle_rad.map(|v| v * factor);
        l.separation_rad = l.separation_rad.map(|v| v * factor);
        out
    }

    /// `request` at `x` in the solve's workspace of that kind (`slot`), made at its first use;
    /// without one (a workspace of another problem type), in a workspace of its own.
    fn solve_evaluation(
        &self,
        x: &[f64],
        request: &EvaluationRequest,
        workspace: &mut NlpWorkspace,
        slot: fn(&mut SolveWorkspaces) -> &mut Option<EvaluationWorkspace>,
    ) -> NlpValues {
        let evaluation = match workspace.get_mut::<SolveWorkspaces>() {
            Some(solve) => {
                let workspace = slot(solve).get_or_insert_with(|| self.workspace_for(request));
                self.evaluate_in(x, request, workspace)
            }
            None => self.evaluate(x, request),
        };
        Self::nlp_values(evaluation)
    }

    fn nlp_values(evaluation: Evaluation) -> NlpValues {
        NlpValues {
            objective: evaluation.objective,
            constraints: evaluation.constraints,
            gradient: evaluation.objective_gradient,
            jacobian: evaluation.jacobian,
            peak_curvature: evaluation.peak_curvature,
        }
    }
}

impl NlpProblem for OptimizationProblem {
    fn name(&self) -> &str {
        &self.name
    }
    fn variable_names(&self) -> &[String] {
        &self.variable_names
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.lower
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.upper
    }
    fn start_point(&self) -> &[f64] {
        &self.start
    }
    fn constraint_count(&self) -> usize {
        OptimizationProblem::constraint_count(self, self.samples_per_period)
    }
    fn values(&self, x: &[f64]) -> NlpValues {
        Self::nlp_values(self.evaluate(x, &EvaluationRequest::values()))
    }
    fn derivatives(&self, x: &[f64]) -> NlpValues {
        Self::nlp_values(self.evaluate(x, &EvaluationRequest::derivatives()))
    }
    fn create_workspace(&self) -> NlpWorkspace {
        NlpWorkspace::new(SolveWorkspaces::default())
    }
    fn values_in(&self, x: &[f64], workspace: &mut NlpWorkspace) -> NlpValues {
        self.solve_evaluation(x, &EvaluationRequest::values(), workspace, |solve| &mut solve.values)
    }
    fn derivatives_in(&self, x: &[f64], workspace: &mut NlpWorkspace) -> NlpValues {
        self.solve_evaluation(x, &EvaluationRequest::derivatives(), workspace, |solve| &mut solve.derivatives)
    }
    fn has_exact_lagrangian_hessian(&self) -> bool {
        self.hessian_support().is_ok()
    }
    fn exact_lagrangian_hessian(
        &self,
        x: &[f64],
        objective_weight: f64,
        multipliers: &[(usize, f64)],
    ) -> Option<Vec<f64>> {
        self.lagrangian_hessian(x, objective_weight, multipliers).ok()
    }
    fn variable_groups(&self) -> Option<Vec<Vec<usize>>> {
        let series = match self.layout.family {
            crate::gait::GaitFamily::Fourier(series) => series,
            _ => return None,
        };
        let count = series.coefficient_count();
        let mut groups: Vec<Vec<usize>> =
            (0..self.ray_count()).map(|i| (i * count..(i + 1) * count).collect()).collect();
        if self.layout.frequency_is_parameter {
            groups.push(vec![self.variable_count() - 1]);
        }
        Some(groups)
    }
    fn fine_check(&self, x: &[f64]) -> FineCheck {
        let m = self.samples_per_period;
        let layout = self.constraint_layout();
        let period = 1.0 / self.frequency_hz(x);
        // The located peaks at the problem's M (true sign, every instant).
        let request = EvaluationRequest { limit_mode: Some(LimitMode::Continuous), ..EvaluationRequest::values() };
        let continuous = self.evaluate(x, &request);
        let info = layout.info(m);
        let worst = continuous.worst_constraint();
        let worst_info = worst.map(|(row, _)| info[row]);
        let reports =
            layout.worst_by_kind(&continuous.constraints, continuous.peak_times_s.as_deref(), 1.0 / period, m);
        let worst_value = worst_info.and_then(|w| reports.iter().find(|r| r.kind == w.kind)).map(|r| r.value);
        // Independently, a dense grid of sampled rows (per-instant limits only).
        let dense_m = DENSE_CHECK_FACTOR * m;
        let request = EvaluationRequest {
            samples_per_period: Some(dense_m),
            limit_mode: Some(LimitMode::Sampled),
            parallel: true,
            ..EvaluationRequest::values()
        };
        let dense = self.evaluate(x, &request);
        let instant_rows = dense_m * layout.rows_per_sample();
        let dense_rows = &dense.constraints[..instant_rows];
        let dense_worst = dense_rows.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1));
        let dense_violation = if dense_rows.iter().any(|c| c.is_nan()) {
            f64::INFINITY
        } else {
            dense_worst.map_or(0.0, |(_, c)| c.max(0.0))
        };
        let dense_info = dense_worst.map(|(row, _)| layout.info_of_row(row, dense_m));
        // The objective at 4 × M, to state how much it moves.
        let request = EvaluationRequest {
            samples_per_period: Some(FINE_CHECK_FACTOR * m),
            limit_mode: Some(LimitMode::Sampled),
            ..EvaluationRequest::values()
        };
        let fine_objective = self.evaluate(x, &request).objective;
        let continuous_violation = continuous.violation();
        let violation = if continuous_violation.is_nan() || dense_violation.is_nan() {
            f64::INFINITY
        } else {
            continuous_violation.max(dense_violation)
        };
        let times = continuous.peak_times_s.as_deref();
        FineCheck {
            samples_per_period: Some(m),
            objective: continuous.objective,
            violation,
            worst_constraint: worst_info.map(|w| w.kind.name().to_string()),
            worst_ray: worst_info.and_then(|w| w.ray.map(|r| r + 1)),
            worst_time_s: worst
                .and_then(|(row, _)| info[row].sample.map(|j| times.map_or(j as f64 * period / m as f64, |t| t[row]))),
            worst_margin: worst.map(|(_, c)| c),
            worst_value,
            continuous_violation: Some(continuous_violation),
            dense: DenseCheck {
                samples_per_period: Some(dense_m),
                violation: Some(dense_violation),
                worst_constraint: dense_info.map(|w| w.kind.name().to_string()),
                worst_ray: dense_info.and_then(|w| w.ray.map(|r| r + 1)),
                worst_time_s: dense_info.and_then(|w| w.sample.map(|j| j as f64 * period / dense_m as f64)),
            },
            fine_samples_per_period: Some(FINE_CHECK_FACTOR * m),
            fine_objective: Some(fine_objective),
        }
    }
}

impl Constrained for OptimizationProblem {
    fn constraint_layout(&self) -> ConstraintLayout {
        OptimizationProblem::constraint_layout(self)
    }
    fn frequency_hz(&self, x: &[f64]) -> f64 {
        OptimizationProblem::frequency_hz(self, x)
    }
}
