//! The N-ray fin: N rigid rays chained by N − 1 two-ray units (spec §5), and its inverse
//! dynamics with the surge joint clamped (eq. 17, Section IV-A).
//!
//! Unit k joins rays k and k + 1 (0-based). Its "ray 1" torques act on ray k and its "ray 2"
//! torques on ray k + 1, so an inner ray carries two membrane and two hydrodynamic
//! contributions. Forces add over units; the surge velocity q̇0 is shared.
//!
//! Per ray i the actuator torque is `τ_i = τL,i + τΓ,i + τΦ,i` with the rigid part
//! `τL,i = M_i q̈_i + b_i q̇_i + k_ci sgn(q̇_i) + g_i sin q_i` (eq. 18).

use crate::ModelError;
use crate::params::{CarriageParams, FluidParams, MembraneParams, RayParams, STANDARD_GRAVITY_M_S2};
use crate::unit::{QuadratureSettings, TwoRayUnit, UnitState, column};

/// Kinematic state of every ray of a fin at one instant (borrowed, so no allocation per sample).
#[derive(Clone, Copy, Debug)]
pub struct FinState<'a> {
    /// Surge velocity q̇0, m/s (0 with the carriage clamped).
    pub surge_velocity_m_s: f64,
    /// Ray angles q_i, rad, one per ray.
    pub angles_rad: &'a [f64],
    /// Ray rates q̇_i, rad/s, one per ray.
    pub rates_rad_s: &'a [f64],
    /// Ray accelerations q̈_i, rad/s², one per ray.
    pub accelerations_rad_s2: &'a [f64],
}

impl<'a> FinState<'a> {
    /// The state with the surge joint clamped (q̇0 = 0) and the rays at `q`, `q̇`, `q̈`.
    pub fn clamped(angles_rad: &'a [f64], rates_rad_s: &'a [f64], accelerations_rad_s2: &'a [f64]) -> Self {
        Self { surge_velocity_m_s: 0.0, angles_rad, rates_rad_s, accelerations_rad_s2 }
    }
}

/// Inverse-dynamics result for one instant: the force on the body and each ray's torque parts.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FinOutput {
    /// Total hydrodynamic force `[Fx, Fy, Fz]` (heave, sway, surge), N.
    pub force_n: [f64; 3],
    /// Actuator torque τ_i per ray, N m (sum of the three parts below).
    pub torque_nm: Vec<f64>,
    /// Hydrodynamic part τΦ,i per ray, N m.
    pub hydro_torque_nm: Vec<f64>,
    /// Membrane part τΓ,i per ray, N m.
    pub membrane_torque_nm: Vec<f64>,
    /// Rigid part τL,i per ray (inertia, friction, gravity), N m.
    pub rigid_torque_nm: Vec<f64>,
}

impl FinOutput {
    /// A zeroed output for `ray_count` rays, to be reused across samples.
    pub fn new(ray_count: usize) -> Self {
        Self {
            force_n: [0.0; 3],
            torque_nm: vec![0.0; ray_count],
            hydro_torque_nm: vec![0.0; ray_count],
            membrane_torque_nm: vec![0.0; ray_count],
            rigid_torque_nm: vec![0.0; ray_count],
        }
    }
}

/// Exact first derivatives of a [`FinOutput`]'s force and total torques.
///
/// Matrices are dense, row-major `ray_count × ray_count`: entry `(i, j)` is `∂τ_i/∂x_j`.
/// Torques depend on the accelerations through the rays' inertia `M_i` (diagonal) and the
/// added mass of the membranes beside them (tridiagonal).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FinJacobian {
    /// Number of rays N.
    pub ray_count: usize,
    /// `∂[Fx, Fy, Fz]/∂q_j`: three rows of N entries, N/rad.
    pub force_wrt_angle: [Vec<f64>; 3],
    /// `∂[Fx, Fy, Fz]/∂q̇_j`: three rows of N entries, N s/rad.
    pub force_wrt_rate: [Vec<f64>; 3],
    /// `∂[Fx, Fy, Fz]/∂q̈_j` (the added mass): three rows of N entries, N s²/rad.
    pub force_wrt_acceleration: [Vec<f64>; 3],
    /// `∂[Fx, Fy, Fz]/∂q̇0`, N s/m.
    pub force_wrt_surge_velocity: [f64; 3],
    /// `∂τ_i/∂q_j`, N m/rad, N × N row-major.
    pub torque_wrt_angle: Vec<f64>,
    /// `∂τ_i/∂q̇_j`, N m s/rad, N × N row-major.
    pub torque_wrt_rate: Vec<f64>,
    /// `∂τ_i/∂q̈_j`, kg m², N × N row-major (tridiagonal).
    pub torque_wrt_acceleration: Vec<f64>,
    /// `∂τ_i/∂q̇0`, N s.
    pub torque_wrt_surge_velocity: Vec<f64>,
}

/// Weights of a scalar combination `w_F·[Fx, Fy, Fz] + Σ_i w_i τ_i` of a fin's outputs at one
/// instant (e.g. one sample's part of an optimizer's Lagrangian).
#[derive(Clone, Copy, Debug)]
pub struct OutputWeights<'a> {
    /// Weights of the force components `[Fx, Fy, Fz]`, 1/N.
    pub force_n: [f64; 3],
    /// Weight of each ray's torque τ_i, 1/(N m), one per ray.
    pub torque_nm: &'a [f64],
}

/// Exact second derivatives of a weighted combination of a fin's outputs ([`OutputWeights`])
/// over the rays' angles, rates and accelerations, the surge velocity held.
///
/// A unit couples only its two rays, so the Hessian is the sum of one 6 × 6 block per unit over
/// `[q_k, q_{k+1}, q̇_k, q̇_{k+1}, q̈_k, q̈_{k+1}]` (the outputs are linear in the accelerations, so
/// the acceleration-acceleration part is 0; the added mass couples them to angles and rates) and
/// one 2 × 2 block per ray over `[q_i, q̇_i]` (the rigid torque's gravity and Coulomb terms):
/// block-tridiagonal by ray.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FinHessian {
    /// Per unit k (rays k and k + 1): the block over `[q_k, q_{k+1}, q̇_k, q̇_{k+1}, q̈_k, q̈_{k+1}]`.
    pub unit_blocks: Vec<[[f64; 6]; 6]>,
    /// Per ray i: the rigid torque's weighted block over `[q_i, q̇_i]`.
    pub ray_blocks: Vec<[[f64; 2]; 2]>,
}

impl FinHessian {
    /// A zeroed Hessian for `ray_count` rays, to be reused across samples.
    pub fn new(ray_count: usize) -> Self {
        Self {
            unit_blocks: vec![[[0.0; 6]; 6]; ray_count.saturating_sub(1)],
            ray_blocks: vec![[[0.0; 2]; 2]; ray_count],
        }
    }

    /// The whole Hessian, dense and row-major over `[q_0 … q_{N−1}, q̇_0 … q̇_{N−1},
    /// q̈_0 … q̈_{N−1}]` (3N × 3N).
    pub fn to_dense(&self) -> Vec<f64> {
        let n = self.ray_blocks.len();
        let size = 3 * n;
        let mut dense = vec![0.0; size * size];
        for (k, block) in self.unit_blocks.iter().enumerate() {
            let index = [k, k + 1, n + k, n + k + 1, 2 * n + k, 2 * n + k + 1];
            for (a, &i) in index.iter().enumerate() {
                for (b, &j) in index.iter().enumerate() {
                    dense[i * size + j] += block[a][b];
                }
            }
        }
        for (i, block) in self.ray_blocks.iter().enumerate() {
            let index = [i, n + i];
            for (a, &r) in index.iter().enumerate() {
                for (b, &c) in index.iter().enumerate() {
                    dense[r * size + c] += block[a][b];
                }
            }
        }
        dense
    }
}

impl FinJacobian {
    /// A zeroed Jacobian for `ray_count` rays, to be reused across samples.
    pub fn new(ray_count: usize) -> Self {
        let n = ray_count;
        Self {
            ray_count: n,
            force_wrt_angle: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            force_wrt_rate: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            force_wrt_acceleration: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            force_wrt_surge_velocity: [0.0; 3],
            torque_wrt_angle: vec![0.0; n * n],
            torque_wrt_rate: vec![0.0; n * n],
            torque_wrt_acceleration: vec![0.0; n * n],
            torque_wrt_surge_velocity: vec![0.0; n],
        }
    }

    fn clear(&mut self) {
        for row in self
            .force_wrt_angle
            .iter_mut()
            .chain(self.force_wrt_rate.iter_mut())
            .chain(self.force_wrt_acceleration.iter_mut())
        {
            row.fill(0.0);
        }
        self.force_wrt_surge_velocity = [0.0; 3];
        self.torque_wrt_angle.fill(0.0);
        self.torque_wrt_rate.fill(0.0);
        self.torque_wrt_acceleration.fill(0.0);
        self.torque_wrt_surge_velocity.fill(0.0);
    }
}

/// One ray's total torque and its exact first derivatives ([`Fin::ray_torque_with_gradient`]).
///
/// Index 0, 1, 2 of the arrays is ray `i − 1`, `i`, `i + 1` (entries for rays that do not exist
/// are 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayTorqueGradient {
    /// τ_i, N m.
    pub torque_nm: f64,
    /// `∂τ_i/∂q_j`, j = i − 1, i, i + 1, N m/rad.
    pub wrt_angle: [f64; 3],
    /// `∂τ_i/∂q̇_j`, j = i − 1, i, i + 1, N m s/rad.
    pub wrt_rate: [f64; 3],
    /// `∂τ_i/∂q̈_j`, j = i − 1, i, i + 1, kg m² (the ray's inertia and the added mass).
    pub wrt_acceleration: [f64; 3],
    /// `∂τ_i/∂q̇0`, N s.
    pub wrt_surge_velocity: f64,
}

/// A fin of N ≥ 2 rays joined by N − 1 membranes, in one fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct Fin {
    rays: Vec<RayParams>,
    units: Vec<TwoRayUnit>,
    carriage: CarriageParams,
    gravity_m_s2: f64,
    coulomb_smoothing_rad_s: f64,
}

/// Everything needed to build a [`Fin`].
#[derive(Clone, Debug, PartialEq)]
pub struct FinParams {
    /// One entry per ray, N ≥ 2.
    pub rays: Vec<RayParams>,
    /// One entry per unit (between rays k and k + 1), N − 1 entries.
    pub membranes: Vec<MembraneParams>,
    /// The fluid around the whole fin.
    pub fluid: FluidParams,
    /// The surge joint.
    pub carriage: CarriageParams,
    /// Gravity acceleration along the rays' rest direction, m/s² (paper: 9.81).
    pub gravity_m_s2: f64,
    /// Width ε of the smooth Coulomb friction `k_c tanh(q̇/ε)`, rad/s; 0 keeps the true `sgn(q̇)`.
    pub coulomb_smoothing_rad_s: f64,
    /// Quadrature of the drag integral.
    pub quadrature: QuadratureSettings,
}

impl FinParams {
    /// The paper's Section IV fin with `ray_count` rays, every unit as in the simulation.
    pub fn paper(ray_count: usize) -> Self {
        let ray = RayParams::paper();
        Self {
            rays: vec![ray; ray_count],
            membranes: vec![MembraneParams::paper(); ray_count.saturating_sub(1)],
            fluid: FluidParams::paper(),
            carriage: CarriageParams {
                mass_kg: ray.mass_kg * ray_count as f64,
                viscous_friction_n_s_m: 0.0,
                coulomb_friction_n: 0.0,
            },
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            coulomb_smoothing_rad_s: 0.0,
            quadrature: QuadratureSettings::default(),
        }
    }
}

impl Fin {
    /// Validates the parameters and builds the fin.
    pub fn new(params: FinParams) -> Result<Self, ModelError> {
        let n = params.rays.len();
        if n < 2 {
            return Err(ModelError::invalid("rays", format!("a fin needs at least 2 rays (got {n})")));
        }
        if params.membranes.len() != n - 1 {
            return Err(ModelError::invalid(
                "membranes",
                format!("{n} rays need {} membranes (got {})", n - 1, params.membranes.len()),
            ));
        }
        for (k, ray) in params.rays.iter().enumerate() {
            ray.validate(&format!("rays[{k}]"))?;
        }
        params.carriage.validate()?;
        if !params.gravity_m_s2.is_finite() {
            return Err(ModelError::invalid("gravity_m_s2", "must be a finite number"));
        }
        if !(params.coulomb_smoothing_rad_s.is_finite() && params.coulomb_smoothing_rad_s >= 0.0) {
            return Err(ModelError::invalid("coulomb_smoothing_rad_s", "must be a finite number ≥ 0"));
        }
        let mut units = Vec::with_capacity(n - 1);
        for (k, membrane) in params.membranes.iter().enumerate() {
            membrane.validate(&format!("membranes[{k}]"))?;
            units.push(TwoRayUnit::with_quadrature(*membrane, params.fluid, params.quadrature)?);
        }
        Ok(Self {
            rays: params.rays,
            units,
            carriage: params.carriage,
            gravity_m_s2: params.gravity_m_s2,
            coulomb_smoothing_rad_s: params.coulomb_smoothing_rad_s,
        })
    }

    /// Number of rays N.
    pub fn ray_count(&self) -> usize {
        self.rays.len()
    }

    /// The rays' parameters.
    pub fn rays(&self) -> &[RayParams] {
        &self.rays
    }

    /// The N − 1 two-ray units, unit k between rays k and k + 1.
    pub fn units(&self) -> &[TwoRayUnit] {
        &self.units
    }

    /// The surge joint's parameters.
    pub fn carriage(&self) -> &CarriageParams {
        &self.carriage
    }

    /// Gravity, m/s².
    pub fn gravity_m_s2(&self) -> f64 {
        self.gravity_m_s2
    }

    /// Coulomb smoothing width ε, rad/s (0 = true sign).
    pub fn coulomb_smoothing_rad_s(&self) -> f64 {
        self.coulomb_smoothing_rad_s
    }

    /// A copy of this fin with another Coulomb smoothing width ε (rad/s, 0 = true sign).
    pub fn with_coulomb_smoothing(&self, smoothing_rad_s: f64) -> Result<Self, ModelError> {
        if !(smoothing_rad_s.is_finite() && smoothing_rad_s >= 0.0) {
            return Err(ModelError::invalid("coulomb_smoothing_rad_s", "must be a finite number ≥ 0"));
        }
        let mut fin = self.clone();
        fin.coulomb_smoothing_rad_s = smoothing_rad_s;
        Ok(fin)
    }

    /// A copy of this fin in another fluid (validated), e.g. without added mass to compare
    /// with the paper's model.
    pub fn with_fluid(&self, fluid: FluidParams) -> Result<Self, ModelError> {
        let units = self.units.iter().map(|unit| unit.with_fluid(fluid)).collect::<Result<_, _>>()?;
        Ok(Self { units, ..self.clone() })
    }

    /// Changes every ray's parameters (the caller validates them).
    pub(crate) fn set_rays(&mut self, change: impl FnMut(&mut RayParams)) {
        self.rays.iter_mut().for_each(change);
    }

    /// The fluid around the fin.
    pub fn fluid(&self) -> &FluidParams {
        self.units[0].fluid()
    }

    fn check_state(&self, state: &FinState) {
        let n = self.ray_count();
        assert!(
            state.angles_rad.len() == n && state.rates_rad_s.len() == n && state.accelerations_rad_s2.len() == n,
            "FinState slices must have one entry per ray ({n})"
        );
    }

    /// Rigid torque of ray `ray` (eq. 18) and its derivatives `(value, ∂/∂q, ∂/∂q̇, ∂/∂q̈)`.
    fn rigid_torque(&self, ray: usize, angle: f64, rate: f64, acceleration: f64) -> [f64; 4] {
        let params = &self.rays[ray];
        let inertia = params.joint_inertia_kg_m2();
        let gravity = params.gravity_torque_nm(self.gravity_m_s2);
        let kc = params.coulomb_friction_nm;
        let (friction, friction_slope) = if self.coulomb_smoothing_rad_s > 0.0 {
            let t = (rate / self.coulomb_smoothing_rad_s).tanh();
            (kc * t, kc * (1.0 - t * t) / self.coulomb_smoothing_rad_s)
        } else {
            let sign = if rate > 0.0 {
                1.0
            } else if rate < 0.0 {
                -1.0
            } else {
                0.0
            };
            (kc * sign, 0.0)
        };
        let (sin, cos) = angle.sin_cos();
        let b = params.viscous_friction_nm_s_rad;
        [inertia * acceleration + b * rate + friction + gravity * sin, gravity * cos, b + friction_slope, inertia]
    }

    /// The unit state of unit `k` (between rays k and k + 1), the surge joint not accelerating.
    fn unit_state(state: &FinState, k: usize) -> UnitState {
        UnitState {
            surge_velocity_m_s: state.surge_velocity_m_s,
            angles_rad: [state.angles_rad[k], state.angles_rad[k + 1]],
            rates_rad_s: [state.rates_rad_s[k], state.rates_rad_s[k + 1]],
            accelerations_rad_s2: [state.accelerations_rad_s2[k], state.accelerations_rad_s2[k + 1]],
            surge_acceleration_m_s2: 0.0,
        }
    }

    /// The total torque τ_i of ray `ray` alone, the same number as `inverse_dynamics`'s
    /// `torque_nm[ray]`: only units `ray − 1` and `ray` and the ray's rigid part are evaluated, so
    /// only the state's entries of rays `ray − 1 ..= ray + 1` are read.
    ///
    /// Panics if the state's slices do not have one entry per ray or `ray` is out of range.
    pub fn ray_torque(&self, ray: usize, state: &FinState) -> f64 {
        self.check_state(state);
        let n = self.ray_count();
        assert!(ray < n, "ray {ray} out of range ({n} rays)");
        let (mut hydro, mut membrane) = (0.0, 0.0);
        if ray > 0 {
            let forces = self.units[ray - 1].forces(&Self::unit_state(state, ray - 1));
            hydro += forces.generalized_force[2];
            membrane += forces.membrane_torque_nm[1];
        }
        if ray + 1 < n {
            let forces = self.units[ray].forces(&Self::unit_state(state, ray));
            hydro += forces.generalized_force[1];
            membrane += forces.membrane_torque_nm[0];
        }
        let rigid =
            self.rigid_torque(ray, state.angles_rad[ray], state.rates_rad_s[ray], state.accelerations_rad_s2[ray]);
        rigid[0] + membrane + hydro
    }

    /// [`Fin::ray_torque`] and its exact first derivatives with respect to the angles and rates
    /// of rays `ray − 1 ..= ray + 1`, the ray's acceleration and the surge velocity.
    ///
    /// Panics as [`Fin::ray_torque`].
    pub fn ray_torque_with_gradient(&self, ray: usize, state: &FinState) -> RayTorqueGradient {
        self.check_state(state);
        let n = self.ray_count();
        assert!(ray < n, "ray {ray} out of range ({n} rays)");
        let mut out = RayTorqueGradient::default();
        let (mut hydro, mut membrane) = (0.0, 0.0);
        // Unit k's local ray `local` (0: ray k, 1: ray k + 1) is `ray`; its neighbour in the unit
        // is ray − 1 (index 0 of the gradient) or ray + 1 (index 2).
        for (k, local) in [(ray.wrapping_sub(1), 1), (ray, 0)] {
            if k >= n - 1 {
                continue;
            }
            let (forces, d) = self.units[k].forces_with_jacobian(&Self::unit_state(state, k));
            hydro += forces.generalized_force[1 + local];
            membrane += forces.membrane_torque_nm[local];
            let h = &d.generalized_force[1 + local];
            let m = &d.membrane_torque_nm[local];
            // The unit's rays k and k + 1 are gradient slots (0, 1) left of the ray, (1, 2) right.
            let (first, second) = if local == 1 { (0, 1) } else { (1, 2) };
            out.wrt_angle[first] += h[column::ANGLE_1] + m[column::ANGLE_1];
            out.wrt_angle[second] += h[column::ANGLE_2] + m[column::ANGLE_2];
            out.wrt_rate[first] += h[column::RATE_1];
            out.wrt_rate[second] += h[column::RATE_2];
            out.wrt_acceleration[first] += h[column::ACCELERATION_1];
            out.wrt_acceleration[second] += h[column::ACCELERATION_2];
            out.wrt_surge_velocity += h[column::SURGE_VELOCITY];
        }
        let rigid =
            self.rigid_torque(ray, state.angles_rad[ray], state.rates_rad_s[ray], state.accelerations_rad_s2[ray]);
        out.torque_nm = rigid[0] + membrane + hydro;
        out.wrt_angle[1] += rigid[1];
        out.wrt_rate[1] += rigid[2];
        out.wrt_acceleration[1] += rigid[3];
        out
    }

    /// The weighted combination `w_F·F + Σ_i w_i τ_i` of [`Fin::inverse_dynamics`]'s outputs at
    /// one instant, with its exact second derivatives over the angles and rates in `out` (see
    /// [`FinHessian`]): each unit's by [`TwoRayUnit::forces_with_hessian`], the rigid torque's
    /// `∂²/∂q² = −g_i sin q_i` and, with smoothing ε > 0, `∂²/∂q̇² = k_ci·d²tanh(q̇/ε)/dq̇²`
    /// (0 for the true sign away from q̇ = 0).
    ///
    /// Panics if the state's slices or the torque weights do not have one entry per ray.
    pub fn weighted_hessian(&self, state: &FinState, weights: &OutputWeights, out: &mut FinHessian) -> f64 {
        self.check_state(state);
        let n = self.ray_count();
        assert_eq!(weights.torque_nm.len(), n, "one torque weight per ray");
        if out.ray_blocks.len() != n {
            *out = FinHessian::new(n);
        }
        // Unit columns [q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2] → block positions [0, 1, −, 2, 3, 4, 5].
        let position = [Some(0), Some(1), None, Some(2), Some(3), Some(4), Some(5)];
        let mut value = 0.0;
        let force_weighted = weights.force_n.iter().any(|w| *w != 0.0);
        for (k, unit) in self.units.iter().enumerate() {
            let (w1, w2) = (weights.torque_nm[k], weights.torque_nm[k + 1]);
            // A unit none of whose outputs is weighted adds nothing (e.g. at a torque peak only
            // the peak ray's two units count): skip its second-order evaluation.
            if !force_weighted && w1 == 0.0 && w2 == 0.0 {
                out.unit_blocks[k] = [[0.0; 6]; 6];
                continue;
            }
            let (forces, _, hessian) = unit.forces_with_hessian(&Self::unit_state(state, k));
            for c in 0..3 {
                value += weights.force_n[c] * forces.force_n[c];
            }
            value += w1 * (forces.generalized_force[1] + forces.membrane_torque_nm[0]);
            value += w2 * (forces.generalized_force[2] + forces.membrane_torque_nm[1]);
            let terms = [
                (weights.force_n[0], &hessian.force_n[0]),
                (weights.force_n[1], &hessian.force_n[1]),
                (weights.force_n[2], &hessian.force_n[2]),
                (w1, &hessian.generalized_force[1]),
                (w1, &hessian.membrane_torque_nm[0]),
                (w2, &hessian.generalized_force[2]),
                (w2, &hessian.membrane_torque_nm[1]),
            ];
            let block = &mut out.unit_blocks[k];
            *block = [[0.0; 6]; 6];
            for (weight, matrix) in terms {
                if weight == 0.0 {
                    continue;
                }
                for (i, row) in matrix.iter().enumerate() {
                    let Some(a) = position[i] else { continue };
                    for (j, entry) in row.iter().enumerate() {
                        if let Some(b) = position[j] {
                            block[a][b] += weight * entry;
                        }
                    }
                }
            }
        }
        for i in 0..n {
            let weight = weights.torque_nm[i];
            if weight == 0.0 {
                out.ray_blocks[i] = [[0.0; 2]; 2];
                continue;
            }
            let (angle, rate) = (state.angles_rad[i], state.rates_rad_s[i]);
            let rigid = self.rigid_torque(i, angle, rate, state.accelerations_rad_s2[i]);
            value += weight * rigid[0];
            let params = &self.rays[i];
            let gravity = params.gravity_torque_nm(self.gravity_m_s2);
            let friction_curvature = if self.coulomb_smoothing_rad_s > 0.0 {
                let epsilon = self.coulomb_smoothing_rad_s;
                let t = (rate / epsilon).tanh();
                params.coulomb_friction_nm * (-2.0 * t * (1.0 - t * t)) / (epsilon * epsilon)
            } else {
                0.0
            };
            out.ray_blocks[i] = [[-weight * gravity * angle.sin(), 0.0], [0.0, weight * friction_curvature]];
        }
        value
    }

    /// Inverse dynamics with the surge joint clamped: forces and torque parts at one instant.
    ///
    /// Panics if the state's slices do not have one entry per ray.
    pub fn inverse_dynamics(&self, state: &FinState, out: &mut FinOutput) {
        self.check_state(state);
        out.force_n = [0.0; 3];
        out.hydro_torque_nm.fill(0.0);
        out.membrane_torque_nm.fill(0.0);
        for (k, unit) in self.units.iter().enumerate() {
            let forces = unit.forces(&Self::unit_state(state, k));
            for (total, part) in out.force_n.iter_mut().zip(forces.force_n) {
                *total += part;
            }
            out.hydro_torque_nm[k] += forces.generalized_force[1];
            out.hydro_torque_nm[k + 1] += forces.generalized_force[2];
            out.membrane_torque_nm[k] += forces.membrane_torque_nm[0];
            out.membrane_torque_nm[k + 1] += forces.membrane_torque_nm[1];
        }
        for i in 0..self.ray_count() {
            let rigid = self.rigid_torque(i, state.angles_rad[i], state.rates_rad_s[i], state.accelerations_rad_s2[i]);
            out.rigid_torque_nm[i] = rigid[0];
            out.torque_nm[i] = rigid[0] + out.membrane_torque_nm[i] + out.hydro_torque_nm[i];
        }
    }

    /// [`Fin::inverse_dynamics`] plus the exact first derivatives of force and total torques.
    pub fn inverse_dynamics_with_jacobian(&self, state: &FinState, out: &mut FinOutput, jacobian: &mut FinJacobian) {
        self.check_state(state);
        let n = self.ray_count();
        if jacobian.ray_count != n {
            *jacobian = FinJacobian::new(n);
        }
        jacobian.clear();
        out.force_n = [0.0; 3];
        out.hydro_torque_nm.fill(0.0);
        out.membrane_torque_nm.fill(0.0);
        for (k, unit) in self.units.iter().enumerate() {
            let (forces, d) = unit.forces_with_jacobian(&Self::unit_state(state, k));
            for c in 0..3 {
                out.force_n[c] += forces.force_n[c];
                let row = &d.force_n[c];
                jacobian.force_wrt_angle[c][k] += row[column::ANGLE_1];
                jacobian.force_wrt_angle[c][k + 1] += row[column::ANGLE_2];
                jacobian.force_wrt_rate[c][k] += row[column::RATE_1];
                jacobian.force_wrt_rate[c][k + 1] += row[column::RATE_2];
                jacobian.force_wrt_acceleration[c][k] += row[column::ACCELERATION_1];
                jacobian.force_wrt_acceleration[c][k + 1] += row[column::ACCELERATION_2];
                jacobian.force_wrt_surge_velocity[c] += row[column::SURGE_VELOCITY];
            }
            out.hydro_torque_nm[k] += forces.generalized_force[1];
            out.hydro_torque_nm[k + 1] += forces.generalized_force[2];
            out.membrane_torque_nm[k] += forces.membrane_torque_nm[0];
            out.membrane_torque_nm[k + 1] += forces.membrane_torque_nm[1];
            // Rays k (local 0) and k + 1 (local 1) each get hydrodynamic + membrane rows.
            for local in 0..2 {
                let ray = k + local;
                let hydro = &d.generalized_force[1 + local];
                let membrane = &d.membrane_torque_nm[local];
                let row = ray * n;
                jacobian.torque_wrt_angle[row + k] += hydro[column::ANGLE_1] + membrane[column::ANGLE_1];
                jacobian.torque_wrt_angle[row + k + 1] += hydro[column::ANGLE_2] + membrane[column::ANGLE_2];
                jacobian.torque_wrt_rate[row + k] += hydro[column::RATE_1];
                jacobian.torque_wrt_rate[row + k + 1] += hydro[column::RATE_2];
                jacobian.torque_wrt_acceleration[row + k] += hydro[column::ACCELERATION_1];
                jacobian.torque_wrt_acceleration[row + k + 1] += hydro[column::ACCELERATION_2];
                jacobian.torque_wrt_surge_velocity[ray] += hydro[column::SURGE_VELOCITY];
            }
        }
        for i in 0..n {
            let rigid = self.rigid_torque(i, state.angles_rad[i], state.rates_rad_s[i], state.accelerations_rad_s2[i]);
            out.rigid_torque_nm[i] = rigid[0];
            out.torque_nm[i] = rigid[0] + out.membrane_torque_nm[i] + out.hydro_torque_nm[i];
            jacobian.torque_wrt_angle[i * n + i] += rigid[1];
            jacobian.torque_wrt_rate[i * n + i] += rigid[2];
            jacobian.torque_wrt_acceleration[i * n + i] += rigid[3];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, scale: f64) -> bool {
        (a - b).abs() <= 1e-14 * scale.max(1.0)
    }

    #[test]
    fn one_ray_torque_matches_the_full_inverse_dynamics() {
        for smoothing in [0.0, 0.05] {
            let mut params = FinParams { coulomb_smoothing_rad_s: smoothing, ..FinParams::paper(5) };
            params.fluid.added_mass_coefficient = 1.0;
            let fin = Fin::new(params).unwrap();
            let n = 5;
            for sample in 0..7 {
                let s = sample as f64;
                let angles: Vec<f64> = (0..n).map(|i| 0.6 * (0.9 * s - 0.8 * i as f64).sin()).collect();
                let rates: Vec<f64> = (0..n).map(|i| 5.0 * (0.9 * s - 0.8 * i as f64 + 0.3).cos()).collect();
                let accelerations: Vec<f64> = (0..n).map(|i| -40.0 * (0.7 * s + i as f64).sin()).collect();
                let state = FinState {
                    surge_velocity_m_s: 0.02 * s,
                    angles_rad: &angles,
                    rates_rad_s: &rates,
                    accelerations_rad_s2: &accelerations,
                };
                let mut out = FinOutput::new(n);
                let mut jac = FinJacobian::new(n);
                fin.inverse_dynamics_with_jacobian(&state, &mut out, &mut jac);
                let mut plain = FinOutput::new(n);
                fin.inverse_dynamics(&state, &mut plain);
                for i in 0..n {
                    let tau = fin.ray_torque(i, &state);
                    assert!(close(tau, plain.torque_nm[i], tau.abs()), "ray {i}: {tau} vs {}", plain.torque_nm[i]);
                    let g = fin.ray_torque_with_gradient(i, &state);
                    assert!(close(g.torque_nm, out.torque_nm[i], g.torque_nm.abs()));
                    for (slot, j) in (i as isize - 1..=i as isize + 1).enumerate() {
                        if j < 0 || j as usize >= n {
                            assert_eq!(
                                (g.wrt_angle[slot], g.wrt_rate[slot], g.wrt_acceleration[slot]),
                                (0.0, 0.0, 0.0)
                            );
                            continue;
                        }
                        let at = i * n + j as usize;
                        let (a, r, c) =
                            (jac.torque_wrt_angle[at], jac.torque_wrt_rate[at], jac.torque_wrt_acceleration[at]);
                        assert!(close(g.wrt_angle[slot], a, a.abs()), "ray {i} wrt q{j}");
                        assert!(close(g.wrt_rate[slot], r, r.abs()), "ray {i} wrt qd{j}");
                        assert!(close(g.wrt_acceleration[slot], c, c.abs()), "ray {i} wrt qdd{j}");
                    }
                    let sv = jac.torque_wrt_surge_velocity[i];
                    assert!(close(g.wrt_surge_velocity, sv, sv.abs()));
                }
            }
        }
    }
}
