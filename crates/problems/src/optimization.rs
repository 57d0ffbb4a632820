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
//!
//! Constraints, each written `c(x) ≤ 0` and scaled by its limit (so a value of −0.2 means 20 %
//! margin): at every sample `±τ_i/τ_max,i − 1`, `±q̇_i/q̇_max − 1`, `±q_i/q_max − 1`,
//! `±(q_i − q_{i+1})/Δq_max − 1`; over the period `1 − F̄z/F_min` and `P̄⁺/P_max − 1`.
//!
//! Coulomb friction `k_c sgn(q̇)` makes torque constraints jump where a ray reverses. Gradient
//! solvers may evaluate with the smooth `k_c tanh(q̇/ε)` ([`Friction::Smoothed`]); reports
//! always use the true sign ([`Friction::True`]).

use crate::constraints::{ConstraintInfo, ConstraintKind};
use crate::gait::{Gait, GaitLayout, ShapeSample, sample_phase_rad};
use crate::nlp::{FineCheck, NlpProblem, NlpValues};
use faer::Mat;
use finopt_model::{Fin, FinJacobian, FinOutput, FinState};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// What the optimizer maximizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// Mean surge force F̄z over a period, N.
    MeanThrust,
    /// Mean thrust per mean positive mechanical power, N/W.
    ThrustPerPower,
}

impl Objective {
    /// The objective's name as written in problem files.
    pub fn name(self) -> &'static str {
        match self {
            Self::MeanThrust => "mean-thrust",
            Self::ThrustPerPower => "thrust-per-power",
        }
    }

    /// The objective's unit.
    pub fn unit(self) -> &'static str {
        match self {
            Self::MeanThrust => "N",
            Self::ThrustPerPower => "N/W",
        }
    }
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
    /// Peak |τ_i| per ray, N m.
    pub peak_torque_nm: Vec<f64>,
    /// Constraint values `c ≤ 0`, in the order of [`OptimizationProblem::constraint_info`].
    pub constraints: Vec<f64>,
    /// Gradient of the objective, if requested.
    pub objective_gradient: Option<Vec<f64>>,
    /// Constraint Jacobian (rows: constraints, columns: variables), if requested.
    pub jacobian: Option<Mat<f64>>,
    /// Per-sample records, if requested.
    pub samples: Option<Vec<SampleRecord>>,
}

impl Evaluation {
    /// Largest constraint value (≤ 0 when feasible) and its row, or None without constraints.
    pub fn worst_constraint(&self) -> Option<(usize, f64)> {
        self.constraints.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Largest violation `max(0, max c)`.
    pub fn violation(&self) -> f64 {
        self.worst_constraint().map_or(0.0, |(_, v)| v.max(0.0))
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
    /// Evaluate samples in parallel (rayon).
    pub parallel: bool,
}

impl EvaluationRequest {
    /// Values only, true friction, the problem's M, serial.
    pub fn values() -> Self {
        Self { derivatives: false, samples: false, friction: Friction::True, samples_per_period: None, parallel: false }
    }

    /// Values and derivatives with smoothed friction (what gradient solvers use).
    pub fn derivatives() -> Self {
        Self { derivatives: true, friction: Friction::Smoothed, ..Self::values() }
    }
}

/// Reusable buffers of one sample evaluation (no allocation per sample).
#[derive(Clone, Debug)]
pub struct SampleWorkspace {
    shape: ShapeSample,
    angles: Vec<f64>,
    rates: Vec<f64>,
    accelerations: Vec<f64>,
    d_angles: Vec<f64>,
    d_rates: Vec<f64>,
    d_accelerations: Vec<f64>,
    output: FinOutput,
    jacobian: FinJacobian,
    d_torque: Vec<f64>,
    d_thrust: Vec<f64>,
}

impl SampleWorkspace {
    /// Buffers for `ray_count` rays and `variable_count` variables.
    pub fn new(ray_count: usize, variable_count: usize) -> Self {
        let n = ray_count;
        let np = n * variable_count;
        Self {
            shape: ShapeSample::new(n, variable_count),
            angles: vec![0.0; n],
            rates: vec![0.0; n],
            accelerations: vec![0.0; n],
            d_angles: vec![0.0; np],
            d_rates: vec![0.0; np],
            d_accelerations: vec![0.0; np],
            output: FinOutput::new(n),
            jacobian: FinJacobian::new(n),
            d_torque: vec![0.0; np],
            d_thrust: vec![0.0; variable_count],
        }
    }
}

/// Where one sample writes its results: disjoint slices of the evaluation's buffers.
struct SampleSlots<'a> {
    /// `[thrust, power, positive power, peak |τ_i| (N), d thrust (P), d positive power (P)]`.
    scalars: &'a mut [f64],
    /// The sample's constraint rows.
    rows: &'a mut [f64],
    /// The rows' gradients, row-major rows × P.
    row_gradients: &'a mut [f64],
}

impl OptimizationProblem {
    /// Number of variables.
    pub fn variable_count(&self) -> usize {
        self.lower.len()
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.fin.ray_count()
    }

    /// Per-sample constraint rows, in order: torque (±, per ray), speed, angle, separation.
    fn rows_per_sample(&self) -> usize {
        let n = self.ray_count();
        let l = &self.limits;
        2 * (n * usize::from(l.torque_nm.is_some())
            + n * usize::from(l.speed_rad_s.is_some())
            + n * usize::from(l.angle_rad.is_some())
            + (n - 1) * usize::from(l.separation_rad.is_some()))
    }

    /// Number of constraint rows at `samples_per_period` samples.
    pub fn constraint_count(&self, samples_per_period: usize) -> usize {
        samples_per_period * self.rows_per_sample()
            + usize::from(self.limits.mean_thrust_min_n.is_some())
            + usize::from(self.limits.mean_power_max_w.is_some())
    }

    /// What each constraint row measures, at `samples_per_period` samples.
    pub fn constraint_info(&self, samples_per_period: usize) -> Vec<ConstraintInfo> {
        let n = self.ray_count();
        let l = &self.limits;
        let mut out = Vec::with_capacity(self.constraint_count(samples_per_period));
        for sample in 0..samples_per_period {
            let mut push = |kind, count: usize| {
                for ray in 0..count {
                    for side in [1, -1] {
                        out.push(ConstraintInfo { kind, sample: Some(sample), ray: Some(ray), side });
                    }
                }
            };
            if l.torque_nm.is_some() {
                push(ConstraintKind::Torque, n);
            }
            if l.speed_rad_s.is_some() {
                push(ConstraintKind::Speed, n);
            }
            if l.angle_rad.is_some() {
                push(ConstraintKind::Angle, n);
            }
            if l.separation_rad.is_some() {
                push(ConstraintKind::Separation, n - 1);
            }
        }
        if l.mean_thrust_min_n.is_some() {
            out.push(ConstraintInfo { kind: ConstraintKind::MeanThrustFloor, sample: None, ray: None, side: 1 });
        }
        if l.mean_power_max_w.is_some() {
            out.push(ConstraintInfo { kind: ConstraintKind::MeanPowerCap, sample: None, ray: None, side: 1 });
        }
        out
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

    /// The variables of a concrete gait of the same family and sizes (its frequency becomes the
    /// frequency variable when f is one).
    pub fn variables_of(&self, gait: &Gait) -> Result<Vec<f64>, String> {
        let expected = GaitLayout { frequency_is_parameter: false, ..self.layout.clone() };
        if gait.layout != expected {
            return Err(format!(
                "the gait is {} with {} rays, K = {}, offset = {}; the problem needs {} with {} rays, K = {}, offset = {}",
                gait.layout.family.name(),
                gait.layout.ray_count,
                gait.layout.harmonics,
                gait.layout.offset,
                expected.family.name(),
                expected.ray_count,
                expected.harmonics,
                expected.offset
            ));
        }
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

    /// Evaluates the objective and constraints at `x` (and what `request` asks for besides).
    ///
    /// Panics if `x` does not have one entry per variable.
    pub fn evaluate(&self, x: &[f64], request: &EvaluationRequest) -> Evaluation {
        assert_eq!(x.len(), self.variable_count(), "one value per variable");
        let m = request.samples_per_period.unwrap_or(self.samples_per_period).max(1);
        let fin = match request.friction {
            Friction::True => &self.fin,
            Friction::Smoothed => &self.smoothed_fin,
        };
        let n = self.ray_count();
        let nv = self.variable_count();
        let rows_per_sample = self.rows_per_sample();
        // Each sample writes into its own slots of these buffers (allocated once per evaluation;
        // a zero-width stride would make empty chunks, so strides are at least 1).
        let scalar_stride = 3 + n + 2 * nv;
        let row_stride = rows_per_sample.max(1);
        let gradient_stride = if request.derivatives { (rows_per_sample * nv).max(1) } else { 1 };
        let mut scalars = vec![0.0; m * scalar_stride];
        let mut rows = vec![0.0; m * row_stride];
        let mut row_gradients = vec![0.0; m * gradient_stride];
        let records: Option<Vec<SampleRecord>> = if request.parallel {
            let slots = scalars
                .par_chunks_mut(scalar_stride)
                .zip(rows.par_chunks_mut(row_stride))
                .zip(row_gradients.par_chunks_mut(gradient_stride))
                .enumerate();
            let records: Vec<Option<SampleRecord>> = slots
                .map_init(
                    || SampleWorkspace::new(n, nv),
                    |ws, (j, ((scalars, rows), row_gradients))| {
                        self.sample(fin, x, j, m, request, ws, SampleSlots { scalars, rows, row_gradients })
                    },
                )
                .collect();
            request.samples.then(|| records.into_iter().flatten().collect())
        } else {
            let mut ws = SampleWorkspace::new(n, nv);
            let mut records = Vec::new();
            let slots = scalars
                .chunks_mut(scalar_stride)
                .zip(rows.chunks_mut(row_stride))
                .zip(row_gradients.chunks_mut(gradient_stride))
                .enumerate();
            for (j, ((scalars, rows), row_gradients)) in slots {
                let record = self.sample(fin, x, j, m, request, &mut ws, SampleSlots { scalars, rows, row_gradients });
                records.extend(record);
            }
            request.samples.then_some(records)
        };

        let inv_m = 1.0 / m as f64;
        let per_sample = || scalars.chunks(scalar_stride);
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
        };

        let total_rows = self.constraint_count(m);
        let mut constraints = Vec::with_capacity(total_rows);
        for sample_rows in rows.chunks(row_stride) {
            constraints.extend_from_slice(&sample_rows[..rows_per_sample]);
        }
        if let Some(floor) = self.limits.mean_thrust_min_n {
            constraints.push(1.0 - mean_thrust / floor);
        }
        if let Some(cap) = self.limits.mean_power_max_w {
            constraints.push(mean_positive_power / cap - 1.0);
        }

        let (objective_gradient, jacobian) = if request.derivatives {
            let mut d_thrust = vec![0.0; nv];
            let mut d_power = vec![0.0; nv];
            for s in per_sample() {
                let (thrust_part, power_part) = s[3 + n..].split_at(nv);
                for p in 0..nv {
                    d_thrust[p] += thrust_part[p] * inv_m;
                    d_power[p] += power_part[p] * inv_m;
                }
            }
            let gradient: Vec<f64> = match self.objective {
                Objective::MeanThrust => d_thrust.clone(),
                Objective::ThrustPerPower => (0..nv)
                    .map(|p| {
                        (d_thrust[p] * mean_positive_power - mean_thrust * d_power[p])
                            / (mean_positive_power * mean_positive_power)
                    })
                    .collect(),
            };
            let mut jacobian = Mat::<f64>::zeros(total_rows, nv);
            for (j, gradients) in row_gradients.chunks(gradient_stride).enumerate() {
                for r in 0..rows_per_sample {
                    for p in 0..nv {
                        jacobian[(j * rows_per_sample + r, p)] = gradients[r * nv + p];
                    }
                }
            }
            let mut row = m * rows_per_sample;
            if let Some(floor) = self.limits.mean_thrust_min_n {
                for p in 0..nv {
                    jacobian[(row, p)] = -d_thrust[p] / floor;
                }
                row += 1;
            }
            if let Some(cap) = self.limits.mean_power_max_w {
                for p in 0..nv {
                    jacobian[(row, p)] = d_power[p] / cap;
                }
            }
            (Some(gradient), Some(jacobian))
        } else {
            (None, None)
        };
        Evaluation {
            objective,
            mean_thrust_n: mean_thrust,
            mean_power_w: mean_power,
            mean_positive_power_w: mean_positive_power,
            peak_torque_nm: peak_torque,
            constraints,
            objective_gradient,
            jacobian,
            samples: records,
        }
    }

    /// Evaluates sample `j` of `m` into `slots`; returns the record if requested.
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &self,
        fin: &Fin,
        x: &[f64],
        j: usize,
        m: usize,
        request: &EvaluationRequest,
        ws: &mut SampleWorkspace,
        slots: SampleSlots,
    ) -> Option<SampleRecord> {
        let n = self.ray_count();
        let nv = self.variable_count();
        let frequency = self.frequency_hz(x);
        let omega = TAU * frequency;
        let phase = sample_phase_rad(j, m);
        let time = phase / omega;
        let derivatives = request.derivatives;
        self.layout.shape(x, phase, derivatives, &mut ws.shape);
        for i in 0..n {
            ws.angles[i] = ws.shape.value[i];
            ws.rates[i] = omega * ws.shape.slope[i];
            ws.accelerations[i] = omega * omega * ws.shape.curvature[i];
        }
        let state = FinState {
            surge_velocity_m_s: 0.0,
            angles_rad: &ws.angles,
            rates_rad_s: &ws.rates,
            accelerations_rad_s2: &ws.accelerations,
        };
        if derivatives {
            fin.inverse_dynamics_with_jacobian(&state, &mut ws.output, &mut ws.jacobian);
            // Chain rule through the gait: dq/dx, dq̇/dx, dq̈/dx.
            let frequency_column = self.layout.frequency_is_parameter.then(|| nv - 1);
            for i in 0..n {
                for p in 0..nv {
                    let k = i * nv + p;
                    ws.d_angles[k] = ws.shape.d_value[k];
                    ws.d_rates[k] = omega * ws.shape.d_slope[k];
                    ws.d_accelerations[k] = omega * omega * ws.shape.d_curvature[k];
                }
                if let Some(p) = frequency_column {
                    // q̇ = 2πf g', q̈ = (2πf)² g''.
                    ws.d_rates[i * nv + p] = TAU * ws.shape.slope[i];
                    ws.d_accelerations[i * nv + p] = 2.0 * TAU * omega * ws.shape.curvature[i];
                }
            }
            let jac = &ws.jacobian;
            ws.d_thrust.fill(0.0);
            for jr in 0..n {
                let (fq, fqd) = (jac.force_wrt_angle[2][jr], jac.force_wrt_rate[2][jr]);
                for p in 0..nv {
                    ws.d_thrust[p] += fq * ws.d_angles[jr * nv + p] + fqd * ws.d_rates[jr * nv + p];
                }
            }
            for i in 0..n {
                let row = &mut ws.d_torque[i * nv..(i + 1) * nv];
                let tqdd = jac.torque_wrt_acceleration[i];
                for p in 0..nv {
                    row[p] = tqdd * ws.d_accelerations[i * nv + p];
                }
                // The fin's torque Jacobian is tridiagonal: ray i couples to its neighbours only.
                for jr in i.saturating_sub(1)..(i + 2).min(n) {
                    let (tq, tqd) = (jac.torque_wrt_angle[i * n + jr], jac.torque_wrt_rate[i * n + jr]);
                    if tq == 0.0 && tqd == 0.0 {
                        continue;
                    }
                    for p in 0..nv {
                        row[p] += tq * ws.d_angles[jr * nv + p] + tqd * ws.d_rates[jr * nv + p];
                    }
                }
            }
        } else {
            fin.inverse_dynamics(&state, &mut ws.output);
        }
        let out = &ws.output;

        let (head, derivative_part) = slots.scalars.split_at_mut(3 + n);
        let (d_thrust_slot, d_positive_power) = derivative_part.split_at_mut(nv);
        let mut power = 0.0;
        let mut positive_power = 0.0;
        d_positive_power.fill(0.0);
        for i in 0..n {
            let p = out.torque_nm[i] * ws.rates[i];
            power += p;
            if p > 0.0 {
                positive_power += p;
                if derivatives {
                    for (k, d) in d_positive_power.iter_mut().enumerate() {
                        *d += ws.d_torque[i * nv + k] * ws.rates[i] + out.torque_nm[i] * ws.d_rates[i * nv + k];
                    }
                }
            }
            head[3 + i] = out.torque_nm[i].abs();
        }
        head[0] = out.force_n[2];
        head[1] = power;
        head[2] = positive_power;
        if derivatives {
            d_thrust_slot.copy_from_slice(&ws.d_thrust);
        }

        let mut row = 0;
        let rows = slots.rows;
        let row_gradients = slots.row_gradients;
        let mut push_pair = |value: f64, limit: f64, gradient: &mut dyn FnMut(usize) -> f64| {
            rows[row] = value / limit - 1.0;
            rows[row + 1] = -value / limit - 1.0;
            if derivatives {
                for p in 0..nv {
                    let g = gradient(p) / limit;
                    row_gradients[row * nv + p] = g;
                    row_gradients[(row + 1) * nv + p] = -g;
                }
            }
            row += 2;
        };
        let l = &self.limits;
        if let Some(torque) = &l.torque_nm {
            for i in 0..n {
                push_pair(out.torque_nm[i], torque[i], &mut |p| ws.d_torque[i * nv + p]);
            }
        }
        if let Some(speed) = l.speed_rad_s {
            for i in 0..n {
                push_pair(ws.rates[i], speed, &mut |p| ws.d_rates[i * nv + p]);
            }
        }
        if let Some(angle) = l.angle_rad {
            for i in 0..n {
                push_pair(ws.angles[i], angle, &mut |p| ws.d_angles[i * nv + p]);
            }
        }
        if let Some(separation) = l.separation_rad {
            for i in 0..n - 1 {
                push_pair(ws.angles[i] - ws.angles[i + 1], separation, &mut |p| {
                    ws.d_angles[i * nv + p] - ws.d_angles[(i + 1) * nv + p]
                });
            }
        }
        request.samples.then(|| SampleRecord {
            time_s: time,
            angles_rad: ws.angles.clone(),
            rates_rad_s: ws.rates.clone(),
            force_n: out.force_n,
            torque_nm: out.torque_nm.clone(),
        })
    }
}

/// Samples per period of the fine check of a returned point: this many times the problem's.
pub const FINE_CHECK_FACTOR: usize = 4;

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

    fn nlp_values(evaluation: Evaluation) -> NlpValues {
        NlpValues {
            objective: evaluation.objective,
            constraints: evaluation.constraints,
            gradient: evaluation.objective_gradient,
            jacobian: evaluation.jacobian,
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
    fn fine_check(&self, x: &[f64]) -> FineCheck {
        let samples = FINE_CHECK_FACTOR * self.samples_per_period;
        let request = EvaluationRequest { samples_per_period: Some(samples), ..EvaluationRequest::values() };
        let evaluation = self.evaluate(x, &request);
        let info = self.constraint_info(samples);
        let worst = evaluation.worst_constraint().map(|(row, _)| info[row]);
        let period = 1.0 / self.frequency_hz(x);
        FineCheck {
            samples_per_period: Some(samples),
            objective: evaluation.objective,
            violation: evaluation.violation(),
            worst_constraint: worst.map(|w| w.kind.name().to_string()),
            worst_ray: worst.and_then(|w| w.ray.map(|r| r + 1)),
            worst_time_s: worst.and_then(|w| w.sample.map(|j| j as f64 * period / samples as f64)),
        }
    }
}
