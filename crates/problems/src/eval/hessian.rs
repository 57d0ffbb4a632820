//! The exact Hessian of an optimization problem's Lagrangian, from the model's exact second
//! derivatives ([`finopt_model::Fin::weighted_hessian`]).
//!
//! For `L(x) = w f(x) + Σ_r λ_r c_r(x)` (f the mean thrust `(1/M) Σ_j Fz(t_j)`, c the rows):
//! - the objective gives `(w/M) Σ_j ∇²Fz(t_j)`;
//! - a torque row `s τ_i(t)/τ_max − 1` at instant t (its sample, or in
//!   [`LimitMode::Continuous`] its worst instant) gives `(λ s/τ_max) ∇²τ_i(t)`, τ_i of the fin
//!   the row is played on (under an uncertainty box, its vertex's fin); the mean-thrust
//!   floor `1 − F̄z/F_min` gives `−(λ/F_min)` times the objective's term;
//! - angle, speed and separation rows are linear in the coefficients at a fixed instant (0);
//! - a continuous row whose maximum is an interior peak θ* of `g(x, θ)` (moving with x) adds
//!   `λ u uᵀ/κ` (`u = ∂²g/∂x∂θ`, `κ = −∂²g/∂θ²`: the peak's movement, [`crate::nlp::PeakCurvature`]),
//!   since `∇²[g(x, θ*(x))] = g_xx + u uᵀ/κ`.
//!
//! At each instant the fin's weighted Hessian over angles, rates and accelerations is chained
//! through the gait, which is linear in a Fourier fin's coefficients (at a fixed frequency):
//! `∇²_x = Σ Jᵀ B J` with J the rays' `∂(q, q̇, q̈)/∂x`. Derivatives use the smoothed Coulomb friction, as the gradients do;
//! at a Coulomb jump (a row at a rate reversal) the jump's own second-order term is left out.

use crate::constraints::ConstraintKind;
use crate::gait::{GaitFamily, sample_phase_rad};
use crate::optimization::{EvaluationRequest, LimitMode, Objective, OptimizationProblem};
use crate::pattern::{DerivativePattern, RayMotion};
use finopt_model::{Fin, FinHessian, FinState, OutputWeights};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Why a problem has no exact Lagrangian Hessian here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HessianUnsupported {
    /// Only the `fourier` family (linear in its coefficients) is supported.
    #[error("the exact Hessian needs the fourier family")]
    Family,
    /// The frequency is a variable (the motion is then nonlinear in it).
    #[error("the exact Hessian needs a fixed frequency")]
    FrequencyVariable,
    /// Only the mean-thrust objective is supported.
    #[error("the exact Hessian needs the mean-thrust objective")]
    Objective,
    /// A mean positive power row (not twice differentiable).
    #[error("the exact Hessian has no mean-power row")]
    PowerRow,
    /// A multiplier's row index is out of range.
    #[error("a multiplier's row is out of range")]
    Row,
}

impl OptimizationProblem {
    /// Whether [`OptimizationProblem::lagrangian_hessian`] supports this problem.
    pub fn hessian_support(&self) -> Result<(), HessianUnsupported> {
        if self.constraint_layout().period.iter().any(|row| row.kind == ConstraintKind::MeanPowerCap) {
            return Err(HessianUnsupported::PowerRow);
        }
        if !matches!(self.layout.family, GaitFamily::Fourier(_)) {
            return Err(HessianUnsupported::Family);
        }
        if self.layout.frequency_is_parameter {
            return Err(HessianUnsupported::FrequencyVariable);
        }
        if !matches!(self.objective, Objective::MeanThrust | Objective::ReverseThrust) {
            return Err(HessianUnsupported::Objective);
        }
        Ok(())
    }

    /// `∇²(w f + Σ_r λ_r c_r)` at `x` (module docs), dense and row-major over the variables, for
    /// `multipliers` `(row, λ_r)` and the objective's weight `w`. It evaluates the problem once
    /// with derivatives (for the rows' worst instants and the peaks' `u`, `κ`), then the fin's
    /// second derivatives at the M samples and at each weighted torque row's instant (there only
    /// the peak ray's two units).
    pub fn lagrangian_hessian(
        &self,
        x: &[f64],
        objective_weight: f64,
        multipliers: &[(usize, f64)],
    ) -> Result<Vec<f64>, HessianUnsupported> {
        self.hessian_support()?;
        let n = self.ray_count();
        let nv = self.variable_count();
        let m = self.samples_per_period;
        let layout = self.constraint_layout();
        let rows_per_sample = layout.rows_per_sample();
        let total_rows = layout.row_count(m);
        let continuous = self.limit_mode == LimitMode::Continuous;
        let evaluation = self.evaluate(x, &EvaluationRequest::derivatives());
        let omega = TAU * self.frequency_hz(x);

        // The fins the torque rows are played on (smoothed, as the gradients): the fin, or the
        // vertex fins of an uncertainty box.
        let vertex_fins = self.vertex_fins(&self.smoothed_fin);
        let torque_fin_count = vertex_fins.len().max(1);
        // Instants with their weights: [the M samples, then each torque row's peak].
        let mut force_weight = match self.objective {
            Objective::ReverseThrust => -objective_weight / m as f64,
            _ => objective_weight / m as f64,
        };
        let mut sample_torque = vec![0.0; torque_fin_count * m * n];
        let mut peak_instants: Vec<(f64, usize, usize, f64)> = Vec::new();
        let mut dense = vec![0.0; nv * nv];
        for &(row, lambda) in multipliers {
            if row >= total_rows {
                return Err(HessianUnsupported::Row);
            }
            if lambda == 0.0 {
                continue;
            }
            let info = layout.info_of_row(row, m);
            match (info.kind, info.sample, info.ray) {
                (ConstraintKind::MeanThrustFloor, _, _) => {
                    let limit = layout.period[row - m * rows_per_sample].limit;
                    force_weight -= lambda / (limit * m as f64);
                }
                (ConstraintKind::MeanThrustDemand, _, _) => {
                    let row = layout.period[row - m * rows_per_sample];
                    force_weight += lambda * f64::from(row.side) / (row.scale * m as f64);
                }
                (ConstraintKind::MeanPowerCap, _, _) => return Err(HessianUnsupported::PowerRow),
                (ConstraintKind::Torque, Some(sample), Some(ray)) => {
                    let limit = layout.limit_of(&info).unwrap_or(f64::NAN);
                    let weight = lambda * f64::from(info.side) / limit;
                    let fin = info.vertex.unwrap_or(0);
                    let time = evaluation.peak_times_s.as_ref().map(|times| times[row]);
                    match time {
                        Some(t) if continuous => peak_instants.push(((omega * t).rem_euclid(TAU), fin, ray, weight)),
                        _ => sample_torque[(fin * m + sample) * n + ray] += weight,
                    }
                }
                _ => {}
            }
        }
        // The peaks' movement: λ u uᵀ/κ.
        if let Some(peaks) = &evaluation.peak_curvature {
            for &(row, lambda) in multipliers {
                if lambda == 0.0 {
                    continue;
                }
                if let Ok(k) = peaks.rows.binary_search(&row) {
                    let (columns, values) = peaks.directions.row(k);
                    let scale = lambda / peaks.kappa[k];
                    for (a, &i) in columns.iter().enumerate() {
                        for (b, &j) in columns.iter().enumerate() {
                            dense[i * nv + j] += scale * values[a] * values[b];
                        }
                    }
                }
            }
        }

        let pattern = DerivativePattern::new(&self.layout, &layout);
        let instants: Vec<Instant> = (0..m)
            .map(|j| Instant { phase: sample_phase_rad(j, m), force: force_weight, sample: Some(j), peak: None })
            .chain(peak_instants.iter().map(|&(phase, fin, ray, weight)| Instant {
                phase,
                force: 0.0,
                sample: None,
                peak: Some((fin, ray, weight)),
            }))
            .collect();
        // Fixed chunks summed in order: the same numbers on any number of threads.
        let chunk = instants.len().div_ceil(HESSIAN_CHUNKS).max(1);
        let parts: Vec<Vec<f64>> = instants
            .par_chunks(chunk)
            .map(|instants| self.instants_hessian(&pattern, &vertex_fins, x, omega, instants, &sample_torque, nv))
            .collect();
        for part in parts {
            for (total, value) in dense.iter_mut().zip(part) {
                *total += value;
            }
        }
        Ok(dense)
    }
}

/// Chunks of instants for the two cores (fixed, so the sum is the same on any number of threads).
const HESSIAN_CHUNKS: usize = 8;

/// One instant of the Hessian: its phase (rad) and weights.
struct Instant {
    /// Phase, rad.
    phase: f64,
    /// Weight of the surge force.
    force: f64,
    /// The sample it is, whose rays' torques carry the weights of `sample_torque`.
    sample: Option<usize>,
    /// At a torque row's worst instant: the torque fin, the ray and the row's weight.
    peak: Option<(usize, usize, f64)>,
}

impl OptimizationProblem {
    /// `Σ` over `instants` of the fins' weighted Hessians chained through the gait (dense
    /// nv × nv): the surge force on the smoothed fin, the torques on it too or, under an
    /// uncertainty box, on the `vertex_fins`; `sample_torque` holds the rays' torque weights of
    /// each torque fin at each sample (fins × M × N).
    #[allow(clippy::too_many_arguments)]
    fn instants_hessian(
        &self,
        pattern: &DerivativePattern,
        vertex_fins: &[Fin],
        x: &[f64],
        omega: f64,
        instants: &[Instant],
        sample_torque: &[f64],
        nv: usize,
    ) -> Vec<f64> {
        let n = self.ray_count();
        let mut dense = vec![0.0; nv * nv];
        let mut motion = RayMotion::new(pattern, &self.layout);
        let mut fin_hessian = FinHessian::new(n);
        let torque_fins = Self::torque_fins(&self.smoothed_fin, vertex_fins);
        let m = sample_torque.len() / (torque_fins.len() * n).max(1);
        let mut torque_weights = vec![0.0; torque_fins.len() * n];
        let zeros = vec![0.0; n];
        // Without a box the force and the torques are one fin's: one weighted Hessian per instant.
        let shared = vertex_fins.is_empty();
        for instant in instants {
            for (f, weights) in torque_weights.chunks_mut(n).enumerate() {
                match instant.sample {
                    Some(j) => weights.copy_from_slice(&sample_torque[(f * m + j) * n..(f * m + j + 1) * n]),
                    None => weights.fill(0.0),
                }
            }
            if let Some((f, ray, weight)) = instant.peak {
                torque_weights[f * n + ray] = weight;
            }
            if instant.force == 0.0 && torque_weights.iter().all(|w| *w == 0.0) {
                continue;
            }
            motion.set(pattern, x, instant.phase, omega, true, 0..n);
            let state = FinState {
                surge_velocity_m_s: 0.0,
                angles_rad: &motion.angles,
                rates_rad_s: &motion.rates,
                accelerations_rad_s2: &motion.accelerations,
            };
            // (fin, surge force weight, torque weights) of each weighted Hessian at this instant.
            let mut parts: Vec<(&Fin, f64, &[f64])> = Vec::new();
            if shared {
                parts.push((&self.smoothed_fin, instant.force, &torque_weights[..n]));
            } else {
                if instant.force != 0.0 {
                    parts.push((&self.smoothed_fin, instant.force, &zeros));
                }
                for (fin, weights) in torque_fins.iter().zip(torque_weights.chunks(n)) {
                    if weights.iter().any(|w| *w != 0.0) {
                        parts.push((fin, 0.0, weights));
                    }
                }
            }
            for (fin, force, torques) in parts {
                let weights = OutputWeights { force_n: [0.0, 0.0, force], torque_nm: torques };
                fin.weighted_hessian(&state, &weights, &mut fin_hessian);
                // Unit k's block over [q_k, q_{k+1}, q̇_k, q̇_{k+1}, q̈_k, q̈_{k+1}], chained through
                // rays k and k + 1.
                for (k, block) in fin_hessian.unit_blocks.iter().enumerate() {
                    chain(pattern, &motion, &[k, k + 1], block, nv, &mut dense);
                }
                for (i, block) in fin_hessian.ray_blocks.iter().enumerate() {
                    let square = [[block[0][0], block[0][1], 0.0], [block[1][0], block[1][1], 0.0], [0.0; 3]];
                    chain(pattern, &motion, &[i], &square, nv, &mut dense);
                }
            }
        }
        dense
    }
}

/// Adds `Jᵀ B J` to `dense` (nv × nv), B over `[q_r …, q̇_r …, q̈_r …]` of `rays` and J their
/// `∂(q, q̇, q̈)/∂x` over each ray's columns.
fn chain<const S: usize>(
    pattern: &DerivativePattern,
    motion: &RayMotion,
    rays: &[usize],
    block: &[[f64; S]; S],
    nv: usize,
    dense: &mut [f64],
) {
    let count = rays.len();
    debug_assert_eq!(S, 3 * count);
    // Entry a of the block: quantity a / count (angle, rate, acceleration) of ray rays[a % count].
    let column_derivatives = |a: usize| {
        let ray = rays[a % count];
        let (d_angle, d_rate, d_acceleration) = motion.ray(pattern, ray);
        (&pattern.ray_columns[ray], [d_angle, d_rate, d_acceleration][a / count])
    };
    for a in 0..S {
        let (columns_a, derivative_a) = column_derivatives(a);
        for b in 0..S {
            let weight = block[a][b];
            if weight == 0.0 {
                continue;
            }
            let (columns_b, derivative_b) = column_derivatives(b);
            for (p, &i) in columns_a.iter().enumerate() {
                let left = weight * derivative_a[p];
                for (q, &j) in columns_b.iter().enumerate() {
                    dense[i * nv + j] += left * derivative_b[q];
                }
            }
        }
    }
}
