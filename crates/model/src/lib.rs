//! finopt-model: the dynamic model of a robotic undulatory fin. Pure math, no I/O.
//!
//! The model follows "Dynamic Modeling and Experimental Analysis of a Two-Ray Undulatory Fin
//! Robot" (equation numbers are the paper's; docs/model.md in the repository states them cleanly).
//! All quantities are SI, angles in radians.
//!
//! - [`kinematics`]: the traveling wave `q_i = A sin(2πft − (i−1)φ0)` (eqs. 1-3).
//! - [`unit`](mod@unit): the two-ray unit. Surface point `r(h, w̄) = [h(c1(1−w̄) + c2 w̄), h(s1(1−w̄) + s2 w̄),
//!   q0 + D/2 − D w̄]` (eqs. 8-9); normal `N = r_h × r_w̄`, `δ = |N|` (eq. 10); normal velocity
//!   `v_n = (D h/δ) P(w̄)`, `P = p0 + p1 w̄ + p2 w̄²` with `p0 = q̇1 − S q̇0/D`,
//!   `p1 = C(q̇1 + q̇2) − 2q̇1`, `p2 = (1 − C)(q̇1 + q̇2)` (eq. 12); drag `f_n = −½ρC_n e_n v_n|v_n|`
//!   (eq. 11); force `F = ∫∫ f_n ds` (eq. 13) and generalized forces `Φ = ∫∫ Jᵀ(−f_n) ds =
//!   [−Fz, τΦ1, τΦ2]` (eqs. 14-16), with the exact surface element `ds = δ dh dw̄` (default) or the
//!   paper's `ds = w_max dh dw̄`. Membrane torque `τΓ1 = −τΓ2 = sin q12 · Eζ · (Λ(h_max) − Λ(h_min))`
//!   (eqs. 5-7). Beyond the paper, the strips' added mass (strip theory)
//!   `df_a = −C_a ρ (π/4) w(h) (e_n·r̈) e_n ds`, `w(h) = sqrt(D² + 2h²(1 − cos q12))`, joins the
//!   hydrodynamic forces and torques.
//! - [`surge`]: the surge joint free (spec §4): `(M0 + m_a) q̈0 + b0 q̇0 + kc0 sgn(q̇0) +
//!   ½ρC_dA q̇0|q̇0| = Fz(q, q̇, q̈, q̇0)` (m_a the membranes' surge added mass), its right-hand
//!   side and the Coulomb stick law.
//! - [`fin`]: N rays chained by N − 1 units (spec §5) and the inverse dynamics `τ = L + Γ + Φ`
//!   (eq. 17) with `L = M q̈ + B q̇ + K_c sgn(q̇) + G(q)`, `M_i = m_i(l_i/2)² + I_zi`,
//!   `G_i = (l_i/2) m_i g sin q_i` (eq. 18).
//!
//! - [`uncertainty`]: the coefficients calibration fits (C_n, C_a, b, k_c) and a box of their
//!   values; a torque is affine in them at a fixed motion, so its extremes over the box are at
//!   the box's vertices.
//!
//! Every output has exact first derivatives (forward-mode dual numbers through the same code):
//! [`TwoRayUnit::forces_with_jacobian`] and [`Fin::inverse_dynamics_with_jacobian`]; a unit's
//! outputs also have exact second derivatives over its state, [`TwoRayUnit::forces_with_hessian`]
//! (second-order dual numbers), and a fin's weighted combinations of outputs have their exact
//! block-tridiagonal Hessian, [`Fin::weighted_hessian`]: the building blocks of an exact
//! Lagrangian Hessian.

pub mod fin;
pub mod kinematics;
pub mod params;
pub mod surge;
pub mod uncertainty;
pub mod unit;

pub use fin::{Fin, FinHessian, FinJacobian, FinOutput, FinParams, FinState, OutputWeights, RayTorqueGradient};
pub use kinematics::{RayMotion, TravelingWave};
pub use params::{CarriageParams, FluidParams, MembraneParams, RayParams, STANDARD_GRAVITY_M_S2, SurfaceElement};
pub use uncertainty::{Coefficient, CoefficientBox, CoefficientInterval, VertexCombination};
pub use unit::{QuadratureSettings, TwoRayUnit, UnitForces, UnitHessian, UnitHessianMatrix, UnitJacobian, UnitState};

/// Why a set of model parameters was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter is non-physical or malformed.
    #[error("{key}: {reason}")]
    InvalidParameter {
        /// The parameter's key, e.g. `membranes[0].spacing_m`.
        key: String,
        /// Why it was rejected, with the offending value.
        reason: String,
    },
}

impl ModelError {
    pub(crate) fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::InvalidParameter { key: key.into(), reason: reason.into() }
    }
}
