//! The two-ray unit: hydrodynamic force, generalized hydrodynamic forces and membrane torque.
//!
//! Everything here is written once, generic over the scalar type, so that the same code gives
//! plain values (`f64`), exact first derivatives and exact second derivatives (forward-mode
//! dual and second-order dual numbers from num-dual).
//!
//! Fast path for the drag integral (spec §2). With the exact surface element,
//! `f_n ds = −½ρC_n N D² h² P|P| / δ² dh dw̄` with `δ² = a + b h²`,
//! `a = D²(1 − 2w̄(1−w̄)(1−C))`, `b = S²`; `P(w̄) = p0 + p1 w̄ + p2 w̄²` does not depend on h.
//! So for fixed w̄ the h-integrals `I2 = ∫ h²/δ² dh` and `I3 = ∫ h³/δ² dh` are closed form:
//! with `x = bH²/a`,
//! `∫_0^H h²/δ² dh = (H³/a)·(√x − atan √x)/x^{3/2}` and `∫_0^H h³/δ² dh = (H⁴/a)·(x − ln(1+x))/(2x²)`,
//! evaluated by their Taylor series in x when x is small (q1 − q2 → 0). The remaining integral
//! over w̄ is split at the roots of P in (0, 1), where `P|P|` changes sign, and each piece is
//! integrated by Gauss–Legendre: on a piece `P|P| = ±P²` is a polynomial, so the integrand is
//! smooth (analytic) and the rule converges geometrically.
//!
//! The paper's surface element `ds = w_max dh dw̄` has no closed-form h-integral; it uses a
//! tensor Gauss–Legendre rule in h on the same w̄ pieces.
//!
//! Added mass (strip theory, after Lighthill's elongated-body theory): each strip of local chord
//! `w(h) = |r(h, 1) − r(h, 0)| = sqrt(D² + 2h²(1 − C))` accelerating normal to itself feels
//! `df_a = −C_a ρ (π/4) w(h) a_n e_n ds`, `a_n = e_n·r̈`. Differentiating r twice at fixed
//! (h, w̄), `N·r̈ = D h Q(w̄)` with `Q = A0 + A1 w̄ + A2 w̄²` independent of h:
//! `A0 = q̈1 − S q̈0/D`, `A1 = C(q̈1 + q̈2) − 2q̈1 + S(q̇2² − q̇1²)`,
//! `A2 = (1 − C)(q̈1 + q̈2) − S(q̇2² − q̇1²)`. With `K = C_a ρ π/4` and the exact element,
//! `Fx = −K D² ∫∫ w h Q (s1(w̄−1) − s2 w̄)/δ`, `Fy = −K D² ∫∫ w h Q (c1(1−w̄) + c2 w̄)/δ`,
//! `Fz = K D S ∫∫ w h² Q/δ`, `τ1 = K D² ∫∫ w h² Q (1−w̄)((1−w̄) + C w̄)/δ`,
//! `τ2 = K D² ∫∫ w h² Q w̄((1−w̄)C + w̄)/δ` (the paper element has `w²/δ²` for `w/δ`). Q and the
//! ray factors are polynomials in w̄, so every output is a combination of the moments
//! `∫∫ h^p w̄^k w/δ dh dw̄` (p = 1, 2; k ≤ 4), which depend on the separation q12 alone: in
//! `s = w̄ − ½`, `δ² = D²(1 + C)/2 + S²h² + 2D²(1 − C)s²` is even, so only the even s-moments
//! `μ_{p,m}` (m = 0, 2, 4) are integrated, by a tensor Gauss–Legendre rule, once per state and
//! with the derivatives in q12 only; the outputs' derivatives in every column follow by the
//! chain rule. The outputs are linear in the accelerations and in `q̇²`.

use crate::ModelError;
use crate::params::{FluidParams, MembraneParams, SurfaceElement};
use finopt_numerics::GaussLegendre;
use num_dual::{Dual2_64, Dual2SVec64, Dual64, DualNum, DualNumCopy, DualSVec64};

/// Columns of every derivative row of a two-ray unit: `[q1, q2, q̇0, q̇1, q̇2]`.
///
/// The unit's outputs do not depend on the surge position q0 (the fin is invariant under
/// translation along the body), so that column is identically zero and is not stored; the surge
/// acceleration q̈0 enters only the added mass, linearly, and has no column (it is 0 with the
/// carriage clamped, and self-propulsion uses [`TwoRayUnit::surge_added_mass_kg`]).
pub mod column {
    /// ∂/∂q1 (first ray's angle, rad).
    pub const ANGLE_1: usize = 0;
    /// ∂/∂q2 (second ray's angle, rad).
    pub const ANGLE_2: usize = 1;
    /// ∂/∂q̇0 (surge velocity, m/s).
    pub const SURGE_VELOCITY: usize = 2;
    /// ∂/∂q̇1 (first ray's rate, rad/s).
    pub const RATE_1: usize = 3;
    /// ∂/∂q̇2 (second ray's rate, rad/s).
    pub const RATE_2: usize = 4;
    /// ∂/∂q̈1 (first ray's acceleration, rad/s²; the added mass).
    pub const ACCELERATION_1: usize = 5;
    /// ∂/∂q̈2 (second ray's acceleration, rad/s²; the added mass).
    pub const ACCELERATION_2: usize = 6;
    /// Number of columns.
    pub const COUNT: usize = 7;
    /// Columns the drag and membrane depend on (the first five).
    pub(crate) const DRAG_COUNT: usize = 5;
}

/// Kinematic state of a two-ray unit. The surge position q0 does not enter the forces.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitState {
    /// Surge velocity q̇0 of the body along z, m/s (0 with the carriage clamped).
    pub surge_velocity_m_s: f64,
    /// Ray angles [q1, q2], rad.
    pub angles_rad: [f64; 2],
    /// Ray rates [q̇1, q̇2], rad/s.
    pub rates_rad_s: [f64; 2],
    /// Ray accelerations [q̈1, q̈2], rad/s² (the added mass).
    pub accelerations_rad_s2: [f64; 2],
    /// Surge acceleration q̈0, m/s² (the added mass; 0 with the carriage clamped).
    pub surge_acceleration_m_s2: f64,
}

/// Everything a two-ray unit exerts for one state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitForces {
    /// Hydrodynamic force on the membrane `[Fx, Fy, Fz]` (heave, sway, surge), N (eq. 13, plus
    /// the added mass).
    pub force_n: [f64; 3],
    /// Generalized hydrodynamic forces `Φ = [Φ0, τΦ1, τΦ2] = [−Fz (N), τΦ1 (N m), τΦ2 (N m)]`
    /// (eqs. 14-16): the torques the rays must overcome against the water (drag and added mass).
    pub generalized_force: [f64; 3],
    /// Membrane restoring torques `[τΓ1, τΓ2]`, N m, with `τΓ2 = −τΓ1` (eqs. 5-7).
    pub membrane_torque_nm: [f64; 2],
}

/// First derivatives of [`UnitForces`]: each row is a gradient over the [`column`](mod@column)s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitJacobian {
    /// ∂[Fx, Fy, Fz]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2].
    pub force_n: [[f64; column::COUNT]; 3],
    /// ∂[Φ0, τΦ1, τΦ2]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2].
    pub generalized_force: [[f64; column::COUNT]; 3],
    /// ∂[τΓ1, τΓ2]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2].
    pub membrane_torque_nm: [[f64; column::COUNT]; 2],
}

/// Second derivatives of [`UnitForces`]: each entry is a symmetric Hessian over the
/// [`column`](mod@column)s, `[row][column]` (the acceleration-acceleration block is 0: the
/// outputs are linear in the accelerations).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitHessian {
    /// ∂²[Fx, Fy, Fz]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2]².
    pub force_n: [UnitHessianMatrix; 3],
    /// ∂²[Φ0, τΦ1, τΦ2]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2]².
    pub generalized_force: [UnitHessianMatrix; 3],
    /// ∂²[τΓ1, τΓ2]/∂[q1, q2, q̇0, q̇1, q̇2, q̈1, q̈2]².
    pub membrane_torque_nm: [UnitHessianMatrix; 2],
}

/// One output's Hessian over the unit's [`column`](mod@column)s.
pub type UnitHessianMatrix = [[f64; column::COUNT]; column::COUNT];

/// Numerical settings of the drag integral.
///
/// The integrand's nearest complex singularity (a zero of `δ² = a + b h²` in w̄) approaches the
/// real interval as the separation |q1 − q2| grows, so the default picks the Gauss–Legendre
/// size from `1 − cos(q1 − q2)`: 8 points per piece up to 50°, 10 up to 70°, 12 up to 85°,
/// 16 up to 120° and 24 beyond (and, for the paper element, 16 points along the ray up to 90°,
/// 24 beyond). The added mass's tensor rule uses the points per piece both across the strip and
/// along the ray. Against an adaptive reference this keeps every output within 1e-10 of its
/// period maximum for units up to D/h_max ≈ 1.2 (see `tests/reference.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuadratureSettings {
    /// Gauss–Legendre points on each w̄ piece between roots of P; `None` (default) chooses by
    /// separation as above.
    pub points_per_piece: Option<usize>,
    /// Gauss–Legendre points along h, used by [`SurfaceElement::Paper`]'s drag and by the added
    /// mass; `None` (default) chooses by separation.
    pub points_along_ray: Option<usize>,
}

/// `(1 − cos q12 upper limit, points per piece, points along the ray)`, by growing separation.
const SCHEDULE: [(f64, usize, usize); 5] = [
    (0.357_212, 8, 16),  // 50°
    (0.657_980, 10, 16), // 70°
    (0.912_844, 12, 16), // 85°
    (1.5, 16, 24),       // 120°
    (f64::INFINITY, 24, 24),
];

/// A two-ray unit: two rigid rays a distance D apart with an elastic membrane, in a fluid.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoRayUnit {
    membrane: MembraneParams,
    fluid: FluidParams,
    /// The quadrature rules, by growing separation.
    rules: Vec<Rules>,
}

/// One level of the quadrature schedule: the rules used up to a separation.
#[derive(Clone, Debug, PartialEq)]
struct Rules {
    /// Upper limit of `1 − cos q12` for this level.
    limit: f64,
    /// Gauss–Legendre rule on each w̄ piece of the drag integral.
    along_fin: GaussLegendre,
    /// Gauss–Legendre rule along the ray (the paper element's drag integral).
    along_ray: GaussLegendre,
    /// The added mass's rule across the strip, `s = w̄ − ½ ∈ [−½, ½]`: `(s², weight)` of the
    /// nodes s ≥ 0 of `along_fin`, weights doubled off the centre (the integrands are even in s).
    across_strip: Vec<(f64, f64)>,
    /// The added mass's rule along the ray, `(h, weight)` on `[h_min, h_max]`: `along_fin`'s size
    /// (its integrand is analytic, and as far from its singularities as across the strip).
    along_membrane: Vec<(f64, f64)>,
}

impl Rules {
    fn new(limit: f64, points_along_fin: usize, points_along_ray: usize, membrane: &MembraneParams) -> Self {
        let along_fin = GaussLegendre::new(points_along_fin);
        let along_ray = GaussLegendre::new(points_along_ray);
        let across_strip = along_fin
            .nodes
            .iter()
            .zip(&along_fin.weights)
            .filter(|(node, _)| **node >= 0.0)
            .map(|(&node, &weight)| {
                let s = 0.5 * node;
                // Mapped to [−½, ½] (weight/2); the mirror node s < 0 adds the same again.
                (s * s, if node == 0.0 { 0.5 * weight } else { weight })
            })
            .collect();
        let (h_min, h_max) = (membrane.h_min_m, membrane.h_max_m);
        let (half, mid) = (0.5 * (h_max - h_min), 0.5 * (h_max + h_min));
        let along_membrane = along_fin
            .nodes
            .iter()
            .zip(&along_fin.weights)
            .map(|(&node, &weight)| (mid + half * node, half * weight))
            .collect();
        Self { limit, along_fin, along_ray, across_strip, along_membrane }
    }
}

/// The scalar the generic model is written in: `f64`, or a dual number over `f64`.
pub(crate) trait ModelScalar: DualNumCopy + DualNum<Primitive = f64> {}
impl<T: DualNumCopy + DualNum<Primitive = f64>> ModelScalar for T {}

/// Dual number carrying the drag's five unit derivative columns.
pub(crate) type UnitDual = DualSVec64<{ column::DRAG_COUNT }>;

/// Second-order dual number over the drag's five columns (value, gradient, Hessian).
type UnitDual2 = Dual2SVec64<{ column::DRAG_COUNT }>;

/// Dual number over the two ray angles (the added mass's response, which depends on them alone).
type AngleDual = DualSVec64<2>;

/// Second-order dual number over the two ray angles.
type AngleDual2 = Dual2SVec64<2>;

/// Below this `x = bH²/a` the h-integrals are summed as series (relative error < 1e-17).
const SERIES_THRESHOLD: f64 = 0.01;
/// Series terms used below [`SERIES_THRESHOLD`]: 0.01^10 = 1e-20.
const SERIES_TERMS: usize = 10;

impl TwoRayUnit {
    /// Builds a unit with the default quadrature, after validating membrane and fluid.
    pub fn new(membrane: MembraneParams, fluid: FluidParams) -> Result<Self, ModelError> {
        Self::with_quadrature(membrane, fluid, QuadratureSettings::default())
    }

    /// Builds a unit with explicit quadrature settings.
    pub fn with_quadrature(
        membrane: MembraneParams,
        fluid: FluidParams,
        quadrature: QuadratureSettings,
    ) -> Result<Self, ModelError> {
        membrane.validate("membrane")?;
        fluid.validate()?;
        if quadrature.points_per_piece == Some(0) || quadrature.points_along_ray == Some(0) {
            return Err(ModelError::invalid("quadrature", "needs at least one point per rule"));
        }
        let rules = SCHEDULE
            .iter()
            .map(|&(limit, along_fin, along_ray)| {
                Rules::new(
                    limit,
                    quadrature.points_per_piece.unwrap_or(along_fin),
                    quadrature.points_along_ray.unwrap_or(along_ray),
                    &membrane,
                )
            })
            .collect();
        Ok(Self { membrane, fluid, rules })
    }

    /// The same unit in another fluid (validated; the quadrature is kept).
    pub fn with_fluid(&self, fluid: FluidParams) -> Result<Self, ModelError> {
        fluid.validate()?;
        Ok(Self { fluid, ..self.clone() })
    }

    /// The unit's membrane parameters.
    pub fn membrane(&self) -> &MembraneParams {
        &self.membrane
    }

    /// The unit's fluid parameters.
    pub fn fluid(&self) -> &FluidParams {
        &self.fluid
    }

    /// Whether the fluid has added mass (C_a > 0).
    fn has_added_mass(&self) -> bool {
        self.fluid.added_mass_coefficient > 0.0
    }

    /// Hydrodynamic force, generalized forces and membrane torque for one state.
    pub fn forces(&self, state: &UnitState) -> UnitForces {
        let (mut hydro, membrane) = self.seeded_outputs(state, |value, _| value);
        if self.has_added_mass() {
            for (total, part) in hydro.iter_mut().zip(self.added_mass(state)) {
                *total += part;
            }
        }
        let (force_n, generalized_force, membrane_torque_nm) = arrange(&hydro, &membrane, |v| -v);
        UnitForces { force_n, generalized_force, membrane_torque_nm }
    }

    /// [`TwoRayUnit::forces`] and its exact first derivatives (forward-mode dual numbers).
    pub fn forces_with_jacobian(&self, state: &UnitState) -> (UnitForces, UnitJacobian) {
        let (hydro, membrane) = self.seeded_outputs(state, |value, index| UnitDual::from_re(value).derivative(index));
        let mut values = hydro.map(|v| v.re);
        let mut rows = hydro.map(|v| gradient(&v));
        if self.has_added_mass() {
            let (added, added_rows) = self.added_mass_with_jacobian(state);
            for c in 0..5 {
                values[c] += added[c];
                add_rows(&mut rows[c], &added_rows[c]);
            }
        }
        let (force_n, generalized_force, membrane_torque_nm) = arrange(&values, &membrane.re, |v| -v);
        let forces = UnitForces { force_n, generalized_force, membrane_torque_nm };
        let (force_n, generalized_force, membrane_torque_nm) = arrange(&rows, &gradient(&membrane), negated_row);
        (forces, UnitJacobian { force_n, generalized_force, membrane_torque_nm })
    }

    /// [`TwoRayUnit::forces`] with its exact first and second derivatives (second-order dual
    /// numbers through the same code). The w̄ pieces split at the roots of P are fixed at the
    /// state's values; that is exact, because `P|P|` and its first derivatives vanish at a root.
    pub fn forces_with_hessian(&self, state: &UnitState) -> (UnitForces, UnitJacobian, UnitHessian) {
        let (hydro, membrane) = self.seeded_outputs(state, |value, index| UnitDual2::from_re(value).derivative(index));
        let mut values = hydro.map(|v| v.re);
        let mut rows = hydro.map(|v| gradient_of_second(&v));
        let mut matrices = hydro.map(|v| hessian_of(&v));
        if self.has_added_mass() {
            let (added, added_rows, added_matrices) = self.added_mass_with_hessian(state);
            for c in 0..5 {
                values[c] += added[c];
                add_rows(&mut rows[c], &added_rows[c]);
                for (row, added_row) in matrices[c].iter_mut().zip(&added_matrices[c]) {
                    add_rows(row, added_row);
                }
            }
        }
        let (force_n, generalized_force, membrane_torque_nm) = arrange(&values, &membrane.re, |v| -v);
        let forces = UnitForces { force_n, generalized_force, membrane_torque_nm };
        let (force_n, generalized_force, membrane_torque_nm) =
            arrange(&rows, &gradient_of_second(&membrane), negated_row);
        let jacobian = UnitJacobian { force_n, generalized_force, membrane_torque_nm };
        let (force_n, generalized_force, membrane_torque_nm) =
            arrange(&matrices, &hessian_of(&membrane), |matrix| matrix.map(negated_row));
        (forces, jacobian, UnitHessian { force_n, generalized_force, membrane_torque_nm })
    }

    /// The surge added mass `m_a = C_a ρ (π/4) S² ∫∫ w h²/δ dh dw̄` (kg) at separation q12 (rad):
    /// the added mass contributes `−m_a q̈0` to Fz, so a free carriage moves as
    /// `(M0 + Σ m_a) q̈0 = Fz(q̈0 = 0) − R`.
    pub fn surge_added_mass_kg(&self, separation_rad: f64) -> f64 {
        if !self.has_added_mass() {
            return 0.0;
        }
        let sin_sep = separation_rad.sin();
        self.added_mass_factor() * sin_sep * sin_sep * self.added_mass_moments(separation_rad)[2]
    }

    /// `C_a ρ π/4`, kg/m³.
    fn added_mass_factor(&self) -> f64 {
        self.fluid.added_mass_coefficient * self.fluid.density_kg_m3 * std::f64::consts::FRAC_PI_4
    }

    /// The rules for a separation with `1 − cos q12 = one_minus_cos`.
    fn rules_for(&self, one_minus_cos: f64) -> &Rules {
        self.rules.iter().find(|rules| one_minus_cos <= rules.limit).unwrap_or(&self.rules[self.rules.len() - 1])
    }

    /// The added mass's separation-only moments `[μ_{1,0}, μ_{1,2}, μ_{2,0}, μ_{2,2}, μ_{2,4}]`,
    /// `μ_{p,m} = ∫∫ h^p s^m K dh ds` over `h ∈ [h_min, h_max]`, `s = w̄ − ½ ∈ [−½, ½]`, with
    /// `K = w/δ` (exact element) or `w²/δ²` (paper element), `w² = D² + 2h²(1 − C)` and
    /// `δ² = c0 + c2 s²`, `c0 = D²(1 + C)/2 + S²h²`, `c2 = 2D²(1 − C)`; by a tensor Gauss–Legendre
    /// rule (the integrand is analytic; the rule's size grows with the separation).
    fn added_mass_moments<M: ModelScalar>(&self, separation: M) -> [M; 5] {
        let spacing_sq = self.membrane.spacing_m * self.membrane.spacing_m;
        let half_sin = (separation * 0.5).sin();
        let one_minus_cos = half_sin * half_sin * 2.0;
        let sin_sep = separation.sin();
        let b = sin_sep * sin_sep;
        let c0_rest = (one_minus_cos * (-0.5) + 1.0) * spacing_sq;
        let c2 = one_minus_cos * (2.0 * spacing_sq);
        let rules = self.rules_for(one_minus_cos.re());
        let exact = self.fluid.surface_element == SurfaceElement::Exact;
        let zero = M::from(0.0);
        let mut out = [zero; 5];
        for &(h, weight) in &rules.along_membrane {
            let h_sq = h * h;
            let width_sq = one_minus_cos * (2.0 * h_sq) + spacing_sq;
            let c0 = c0_rest + b * h_sq;
            let (mut i0, mut i2, mut i4) = (zero, zero, zero);
            for &(s_sq, strip_weight) in &rules.across_strip {
                let delta_sq = c0 + c2 * s_sq;
                let kernel = if exact { delta_sq.sqrt().recip() } else { delta_sq.recip() } * strip_weight;
                i0 += kernel;
                i2 += kernel * s_sq;
                i4 += kernel * (s_sq * s_sq);
            }
            let first = if exact { width_sq.sqrt() } else { width_sq } * (weight * h);
            let second = first * h;
            out[0] += first * i0;
            out[1] += first * i2;
            out[2] += second * i0;
            out[3] += second * i2;
            out[4] += second * i4;
        }
        out
    }

    /// The added mass's response to each of its drivers `d = [q̈1, q̈2, q̈0, q̇2² − q̇1²]`:
    /// `R[c][j]` with the outputs `[Fx, Fy, Fz, τ1, τ2]_c = Σ_j R[c][j] d_j` (module docs; the
    /// outputs are linear in d, and R depends on the angles alone). `q1`, `q2` are seeded by the
    /// caller (plain values, or dual numbers over the two angles), and `moments` holds the
    /// moments' Taylor coefficients `[μ, dμ/dq12, d²μ/dq12²]` at the state's separation.
    fn added_mass_response<T: ModelScalar>(&self, q1: T, q2: T, moments: &[[f64; 3]; 5]) -> [[T; 4]; 5] {
        let spacing = self.membrane.spacing_m;
        let separation = q1 - q2;
        // μ(q12) lifted into T by its Taylor series about the state's separation: exact to second
        // order, which is all a (second-order) dual number carries.
        let offset = separation - separation.re();
        let [m10, m12, m20, m22, m24] = moments.map(|[f0, f1, f2]| offset * (offset * (0.5 * f2) + f1) + f0);
        // w̄-moments W_k = ∫∫ h^p w̄^k K from the s-moments (w̄ = s + ½; odd s-moments vanish).
        let w1 = [m10, m10 * 0.5, m12 + m10 * 0.25, m12 * 1.5 + m10 * 0.125];
        let w2 = [m20, m20 * 0.5, m22 + m20 * 0.25, m22 * 1.5 + m20 * 0.125, m24 + m22 * 1.5 + m20 * 0.0625];
        let (sin_sep, cos_sep) = separation.sin_cos();
        let half_sin = (separation * 0.5).sin();
        let one_minus_cos = half_sin * half_sin * 2.0;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        let k = self.added_mass_factor();
        let k_d2 = k * spacing * spacing;
        // L[c][i]: output c for Q = w̄^i. The ray factors are (1 − w̄)((1 − w̄) + C w̄) =
        // 1 − (2 − C) w̄ + (1 − C) w̄² and w̄((1 − w̄)C + w̄) = C w̄ + (1 − C) w̄².
        let per_power = |i: usize| {
            let tail = one_minus_cos * (w2[i + 1] - w2[i + 2]);
            [
                (s1 * w1[i] - (s1 - s2) * w1[i + 1]) * k_d2,
                -(c1 * w1[i] + (c2 - c1) * w1[i + 1]) * k_d2,
                sin_sep * w2[i] * (k * spacing),
                (w2[i] - w2[i + 1] - tail) * k_d2,
                (w2[i + 1] - tail) * k_d2,
            ]
        };
        let l = [per_power(0), per_power(1), per_power(2)];
        // [A0, A1, A2] per driver: q̈1 → (1, C − 2, 1 − C), q̈2 → (0, C, 1 − C), q̈0 → (−S/D, 0, 0),
        // q̇2² − q̇1² → (0, S, −S).
        std::array::from_fn(|c| {
            let (a, b, e) = (l[0][c], l[1][c], l[2][c]);
            [
                a + b * (cos_sep - 2.0) + e * one_minus_cos,
                b * cos_sep + e * one_minus_cos,
                a * sin_sep * (-1.0 / spacing),
                (b - e) * sin_sep,
            ]
        })
    }

    /// The added mass's drivers `[q̈1, q̈2, q̈0, q̇2² − q̇1²]` at `state`.
    fn added_mass_drivers(state: &UnitState) -> [f64; 4] {
        let [qd1, qd2] = state.rates_rad_s;
        let [qdd1, qdd2] = state.accelerations_rad_s2;
        [qdd1, qdd2, state.surge_acceleration_m_s2, qd2 * qd2 - qd1 * qd1]
    }

    /// The added mass's `[Fx, Fy, Fz, τ1, τ2]` at `state`.
    fn added_mass(&self, state: &UnitState) -> [f64; 5] {
        let [q1, q2] = state.angles_rad;
        let moments = self.added_mass_moments(q1 - q2).map(|m| [m, 0.0, 0.0]);
        let response = self.added_mass_response(q1, q2, &moments);
        let drivers = Self::added_mass_drivers(state);
        response.map(|row| row.iter().zip(drivers).map(|(r, d)| r * d).sum())
    }

    /// [`TwoRayUnit::added_mass`] and its derivative rows over the unit's columns.
    fn added_mass_with_jacobian(&self, state: &UnitState) -> ([f64; 5], [[f64; column::COUNT]; 5]) {
        let [q1, q2] = state.angles_rad;
        let separation = Dual64::from_re(q1 - q2).derivative();
        let moments = self.added_mass_moments(separation).map(|m| [m.re, m.eps, 0.0]);
        let angle = |value: f64, index: usize| AngleDual::from_re(value).derivative(index);
        let response = self.added_mass_response(angle(q1, 0), angle(q2, 1), &moments);
        let drivers = Self::added_mass_drivers(state);
        let [qd1, qd2] = state.rates_rad_s;
        let mut values = [0.0; 5];
        let mut rows = [[0.0; column::COUNT]; 5];
        for c in 0..5 {
            let response = &response[c];
            for (r, d) in response.iter().zip(drivers) {
                values[c] += r.re * d;
                let g = gradient(r);
                rows[c][column::ANGLE_1] += g[0] * d;
                rows[c][column::ANGLE_2] += g[1] * d;
            }
            rows[c][column::ACCELERATION_1] = response[0].re;
            rows[c][column::ACCELERATION_2] = response[1].re;
            rows[c][column::RATE_1] = -2.0 * qd1 * response[3].re;
            rows[c][column::RATE_2] = 2.0 * qd2 * response[3].re;
        }
        (values, rows)
    }

    /// [`TwoRayUnit::added_mass`] with its derivative rows and Hessians over the unit's columns:
    /// the angle-angle block from the response's second derivatives, the angle-rate and
    /// angle-acceleration blocks from its gradients, `∂²/∂q̇² = ∓2 R[·][3]`; the rest is 0.
    fn added_mass_with_hessian(
        &self,
        state: &UnitState,
    ) -> ([f64; 5], [[f64; column::COUNT]; 5], [UnitHessianMatrix; 5]) {
        use column::{ACCELERATION_1, ACCELERATION_2, ANGLE_1, ANGLE_2, RATE_1, RATE_2};
        let [q1, q2] = state.angles_rad;
        let separation = Dual2_64::from_re(q1 - q2).derivative();
        let moments = self.added_mass_moments(separation).map(|m| [m.re, m.v1, m.v2]);
        let angle = |value: f64, index: usize| AngleDual2::from_re(value).derivative(index);
        let response = self.added_mass_response(angle(q1, 0), angle(q2, 1), &moments);
        let drivers = Self::added_mass_drivers(state);
        let [qd1, qd2] = state.rates_rad_s;
        // ∂(q̇2² − q̇1²)/∂q̇ = (−2q̇1, 2q̇2); the second derivatives are (−2, 2).
        let rate_factor = [(RATE_1, -2.0 * qd1, -2.0), (RATE_2, 2.0 * qd2, 2.0)];
        let mut values = [0.0; 5];
        let mut rows = [[0.0; column::COUNT]; 5];
        let mut matrices = [[[0.0; column::COUNT]; column::COUNT]; 5];
        for c in 0..5 {
            let response = &response[c];
            let (row, matrix) = (&mut rows[c], &mut matrices[c]);
            for (r, d) in response.iter().zip(drivers) {
                values[c] += r.re * d;
                let (g, h) = (gradient_of_second(r), hessian_of(r));
                row[ANGLE_1] += g[0] * d;
                row[ANGLE_2] += g[1] * d;
                matrix[ANGLE_1][ANGLE_1] += h[0][0] * d;
                matrix[ANGLE_2][ANGLE_2] += h[1][1] * d;
                // One of the mixed entries for both, so that the matrix is exactly symmetric.
                matrix[ANGLE_1][ANGLE_2] += h[0][1] * d;
                matrix[ANGLE_2][ANGLE_1] = matrix[ANGLE_1][ANGLE_2];
            }
            row[ACCELERATION_1] = response[0].re;
            row[ACCELERATION_2] = response[1].re;
            let centripetal = gradient_of_second(&response[3]);
            for (rate, slope, curvature) in rate_factor {
                row[rate] = slope * response[3].re;
                matrix[rate][rate] = curvature * response[3].re;
            }
            for (a, angle) in [ANGLE_1, ANGLE_2].into_iter().enumerate() {
                let acceleration = [gradient_of_second(&response[0])[a], gradient_of_second(&response[1])[a]];
                for (other, value) in [
                    (ACCELERATION_1, acceleration[0]),
                    (ACCELERATION_2, acceleration[1]),
                    (RATE_1, -2.0 * qd1 * centripetal[a]),
                    (RATE_2, 2.0 * qd2 * centripetal[a]),
                ] {
                    matrix[angle][other] = value;
                    matrix[other][angle] = value;
                }
            }
        }
        (values, rows, matrices)
    }

    /// `[Fx, Fy, Fz, τΦ1, τΦ2]` of the drag and the membrane torque τΓ1 at `state`, each state
    /// entry seeded by `seed(value, column)` (the identity for values, a dual number's variable
    /// otherwise).
    fn seeded_outputs<T: ModelScalar>(&self, state: &UnitState, seed: impl Fn(f64, usize) -> T) -> ([T; 5], T) {
        let [q1, q2] = state.angles_rad;
        let [qd1, qd2] = state.rates_rad_s;
        let q1 = seed(q1, column::ANGLE_1);
        let q2 = seed(q2, column::ANGLE_2);
        let qd0 = seed(state.surge_velocity_m_s, column::SURGE_VELOCITY);
        let qd1 = seed(qd1, column::RATE_1);
        let qd2 = seed(qd2, column::RATE_2);
        (self.hydrodynamics(q1, q2, qd0, qd1, qd2), self.membrane_torque(q1 - q2))
    }

    /// `[Fx, Fy, Fz, τΦ1, τΦ2]` of the drag for ray angles, surge velocity and ray rates.
    pub(crate) fn hydrodynamics<T: ModelScalar>(&self, q1: T, q2: T, qd0: T, qd1: T, qd2: T) -> [T; 5] {
        let spacing = self.membrane.spacing_m;
        let half_rho_cn = 0.5 * self.fluid.density_kg_m3 * self.fluid.drag_coefficient;
        let separation = q1 - q2;
        let (sin_sep, cos_sep) = separation.sin_cos();
        // 1 − cos q12 = 2 sin²(q12/2), without cancellation for small separations.
        let half_sin = (separation * 0.5).sin();
        let one_minus_cos = half_sin * half_sin * 2.0;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        let rate_sum = qd1 + qd2;
        let p0 = qd1 - sin_sep * qd0 / spacing;
        let p1 = cos_sep * rate_sum - qd1 * 2.0;
        let p2 = one_minus_cos * rate_sum;

        let one_minus_cos_value = one_minus_cos.re();
        let Rules { along_fin: rule_along_fin, along_ray: rule_along_ray, .. } = self.rules_for(one_minus_cos_value);

        let mut breaks = [0.0, 1.0, 1.0, 1.0];
        let piece_count = split_at_roots(p0.re(), p1.re(), p2.re(), &mut breaks);

        let zero = T::from(0.0);
        let mut sums = [zero; 5];
        let b = sin_sep * sin_sep;
        let spacing_sq = spacing * spacing;
        let h_min = self.membrane.h_min_m;
        let h_max = self.membrane.h_max_m;
        for piece in 0..piece_count {
            let (lower, upper) = (breaks[piece], breaks[piece + 1]);
            let half = 0.5 * (upper - lower);
            let mid = 0.5 * (upper + lower);
            let sign = {
                let w = mid;
                let p = p0.re() + w * (p1.re() + w * p2.re());
                if p < 0.0 { -1.0 } else { 1.0 }
            };
            let mut piece_sums = [zero; 5];
            for (&node, &weight) in rule_along_fin.nodes.iter().zip(&rule_along_fin.weights) {
                let w = mid + half * node;
                let one_minus_w = 1.0 - w;
                let poly = p0 + (p1 + p2 * w) * w;
                let a = (one_minus_cos * (-2.0 * w * one_minus_w) + 1.0) * spacing_sq;
                let (i2, i3) = match self.fluid.surface_element {
                    SurfaceElement::Exact => {
                        let (i2_max, i3_max) = h_integrals(a, b, h_max);
                        if h_min > 0.0 {
                            let (i2_min, i3_min) = h_integrals(a, b, h_min);
                            (i2_max - i2_min, i3_max - i3_min)
                        } else {
                            (i2_max, i3_max)
                        }
                    }
                    SurfaceElement::Paper => self.paper_h_integrals(rule_along_ray, a, b, one_minus_cos),
                };
                let weighted = poly * poly * weight;
                let weighted_i2 = weighted * i2;
                let weighted_i3 = weighted * i3;
                // N_x/D = s1(w̄−1) − s2 w̄, N_y/D = −c1(w̄−1) + c2 w̄.
                piece_sums[0] += weighted_i2 * (s1 * (-one_minus_w) - s2 * w);
                piece_sums[1] += weighted_i2 * (c1 * one_minus_w + c2 * w);
                piece_sums[2] += weighted_i3;
                piece_sums[3] += weighted_i3 * (cos_sep * w + one_minus_w) * one_minus_w;
                piece_sums[4] += weighted_i3 * (cos_sep * one_minus_w + w) * w;
            }
            let scale = sign * half;
            for (sum, piece_sum) in sums.iter_mut().zip(piece_sums) {
                *sum += piece_sum * scale;
            }
        }
        let cube = half_rho_cn * spacing_sq * spacing;
        [
            sums[0] * (-cube),
            sums[1] * (-cube),
            sums[2] * sin_sep * (half_rho_cn * spacing_sq),
            sums[3] * cube,
            sums[4] * cube,
        ]
    }

    /// `∫ h² w_max/δ³ dh` and `∫ h³ w_max/δ³ dh` over the membrane, by Gauss–Legendre in h: the
    /// h-integrals of the paper's surface element `ds = w_max dh dw̄`.
    fn paper_h_integrals<T: ModelScalar>(&self, rule: &GaussLegendre, a: T, b: T, one_minus_cos: T) -> (T, T) {
        let h_min = self.membrane.h_min_m;
        let h_max = self.membrane.h_max_m;
        let spacing_sq = self.membrane.spacing_m * self.membrane.spacing_m;
        let half = 0.5 * (h_max - h_min);
        let mid = 0.5 * (h_max + h_min);
        let mut i2 = T::from(0.0);
        let mut i3 = T::from(0.0);
        for (&node, &weight) in rule.nodes.iter().zip(&rule.weights) {
            let h = mid + half * node;
            let delta_sq = a + b * (h * h);
            let width = (one_minus_cos * (2.0 * h * h) + spacing_sq).sqrt();
            let common = width / (delta_sq * delta_sq.sqrt()) * (weight * half * h * h);
            i2 += common;
            i3 += common * h;
        }
        (i2, i3)
    }

    /// Membrane restoring torque on the first ray, `τΓ1 = sin q12 · Eζ · (Λ(h_max) − Λ(h_min))`,
    /// N m (eqs. 5-7); the second ray gets `−τΓ1`.
    pub(crate) fn membrane_torque<T: ModelScalar>(&self, separation: T) -> T {
        let m = &self.membrane;
        let alpha = m.tension_ratio;
        let nu = m.poisson_ratio;
        let half_sin = (separation * 0.5).sin();
        // κ² = x² p²/D², p² = 2(1 − cos q12) = 4 sin²(q12/2).
        let p_sq_over_d_sq = half_sin * half_sin * (4.0 / (m.spacing_m * m.spacing_m));
        // Λ(x) = (x³/D)·[(α/3)(1 + ν(8 − 3α sqrt(1+κ²))/4) − ½ g(κ²)(1 + ν(4+α²)/4)]. At κ = 0
        // the bracket is (α−1)/3 − ν(α−1)²/3, which is 0 for α = 1: the two terms of eq. 7 cancel
        // to leading order. Written as that constant plus terms that are each O(κ²)
        // (sqrt(1+κ²) − 1 and g(κ²) − 2/3, both without cancellation), Λ keeps full relative
        // precision as q1 − q2 → 0.
        let at_rest = (alpha - 1.0) / 3.0 - nu * (alpha - 1.0) * (alpha - 1.0) / 3.0;
        let stretch_slope = -0.25 * alpha * alpha * nu;
        let strip_factor = -0.5 * (1.0 + 0.25 * nu * (4.0 + alpha * alpha));
        let lambda = |x: f64| -> T {
            if x == 0.0 {
                return T::from(0.0);
            }
            let kappa_sq = p_sq_over_d_sq * (x * x);
            // sqrt(1 + s) − 1 = s/(sqrt(1 + s) + 1)
            let root_excess = kappa_sq / ((kappa_sq + 1.0).sqrt() + 1.0);
            let bracket = root_excess * stretch_slope + strip_excess(kappa_sq) * strip_factor + at_rest;
            bracket * (x * x * x / m.spacing_m)
        };
        let span = lambda(m.h_max_m) - lambda(m.h_min_m);
        separation.sin() * span * m.stiffness_n_m
    }
}

/// Below this κ² the strip function is summed as a series (27 terms: 0.25^26 ≈ 2e-16, times
/// coefficients below 1e-2).
const STRIP_SERIES_THRESHOLD: f64 = 0.25;
/// Terms of the strip series.
const STRIP_TERMS: usize = 27;

/// `g(κ²) − 2/3`, where `g(κ²) = (sqrt(κ⁴ + κ²) − asinh κ)/κ³ = 2/3 − κ²/5 + 3κ⁴/28 − …`:
/// the series below [`STRIP_SERIES_THRESHOLD`], the closed form above (where g − 2/3 ≤ −0.04,
/// so the subtraction loses at most a factor 20 of precision).
fn strip_excess<T: ModelScalar>(kappa_sq: T) -> T {
    if kappa_sq.re() < STRIP_SERIES_THRESHOLD {
        horner(&STRIP_COEFFICIENTS[1..], kappa_sq) * kappa_sq
    } else {
        let kappa = kappa_sq.sqrt();
        (kappa * (kappa_sq + 1.0).sqrt() - kappa.asinh()) / (kappa * kappa_sq) - 2.0 / 3.0
    }
}

/// Coefficients c_n of κ^{2n+1} in `κ sqrt(1+κ²) − asinh κ`, n = 1..=STRIP_TERMS.
const STRIP_COEFFICIENTS: [f64; STRIP_TERMS] = strip_coefficients();

const fn strip_coefficients() -> [f64; STRIP_TERMS] {
    let mut out = [0.0; STRIP_TERMS];
    let mut binomial = 1.0; // binom(1/2, n)
    let mut central = 1.0; // (2n)!/(4^n n!²)
    let mut n = 1;
    while n <= STRIP_TERMS {
        let nf = n as f64;
        binomial *= (0.5 - (nf - 1.0)) / nf;
        central *= (2.0 * nf - 1.0) / (2.0 * nf);
        let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
        out[n - 1] = binomial - sign * central / (2.0 * nf + 1.0);
        n += 1;
    }
    out
}

/// `Σ_j (−x)^j/(2j+3)` and `Σ_j (−x)^j/(2j+4)`: the h-integral series.
const I2_COEFFICIENTS: [f64; SERIES_TERMS] = alternating_reciprocals(3.0);
const I3_COEFFICIENTS: [f64; SERIES_TERMS] = alternating_reciprocals(4.0);

const fn alternating_reciprocals(offset: f64) -> [f64; SERIES_TERMS] {
    let mut out = [0.0; SERIES_TERMS];
    let mut j = 0;
    while j < SERIES_TERMS {
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        out[j] = sign / (2.0 * j as f64 + offset);
        j += 1;
    }
    out
}

fn horner<T: ModelScalar>(coefficients: &[f64], x: T) -> T {
    let mut acc = T::from(coefficients[coefficients.len() - 1]);
    for &c in coefficients.iter().rev().skip(1) {
        acc = acc * x + c;
    }
    acc
}

/// `(∫_0^H h²/(a + b h²) dh, ∫_0^H h³/(a + b h²) dh)` for a > 0, b ≥ 0.
fn h_integrals<T: ModelScalar>(a: T, b: T, h: f64) -> (T, T) {
    let h_sq = h * h;
    let x = b * h_sq / a;
    let scale = a.recip() * (h_sq * h);
    if x.re() < SERIES_THRESHOLD {
        (scale * horner(&I2_COEFFICIENTS, x), scale * h * horner(&I3_COEFFICIENTS, x))
    } else {
        let u = x.sqrt();
        let phi2 = (u - u.atan()) / (u * x);
        let phi3 = (x - x.ln_1p()) / (x * x * 2.0);
        (scale * phi2, scale * h * phi3)
    }
}

/// Splits [0, 1] at the roots of `p0 + p1 w + p2 w²` inside (0, 1). `breaks` receives the piece
/// boundaries (starting 0, ending 1); returns the number of pieces (1 to 3).
fn split_at_roots(p0: f64, p1: f64, p2: f64, breaks: &mut [f64; 4]) -> usize {
    let mut roots = [f64::NAN; 2];
    let scale = p0.abs().max(p1.abs()).max(p2.abs());
    if scale == 0.0 || !scale.is_finite() {
        breaks[1] = 1.0;
        return 1;
    }
    if p2.abs() <= 1e-300 {
        if p1 != 0.0 {
            roots[0] = -p0 / p1;
        }
    } else {
        let discriminant = p1 * p1 - 4.0 * p2 * p0;
        if discriminant >= 0.0 {
            let q = -0.5 * (p1 + p1.signum() * discriminant.sqrt());
            if q != 0.0 {
                roots[0] = q / p2;
                roots[1] = p0 / q;
            } else {
                roots[0] = 0.0; // p1 = 0 and p0 = 0: a double root at 0.
            }
        }
    }
    let mut inner: [f64; 2] = [f64::NAN; 2];
    let mut count = 0;
    for root in roots {
        if root > 0.0 && root < 1.0 {
            inner[count] = root;
            count += 1;
        }
    }
    if count == 2 && inner[0] > inner[1] {
        inner.swap(0, 1);
    }
    breaks[0] = 0.0;
    for (k, root) in inner.iter().take(count).enumerate() {
        breaks[k + 1] = *root;
    }
    breaks[count + 1] = 1.0;
    count + 1
}

/// The gradient part of a dual number over the first `N` columns, as a full row.
fn gradient<const N: usize>(value: &DualSVec64<N>) -> [f64; column::COUNT] {
    let mut out = [0.0; column::COUNT];
    if let Some(eps) = &value.eps.0 {
        for (o, e) in out.iter_mut().zip(eps.iter()) {
            *o = *e;
        }
    }
    out
}

/// `row += other`, entry by entry.
fn add_rows(row: &mut [f64; column::COUNT], other: &[f64; column::COUNT]) {
    for (total, part) in row.iter_mut().zip(other) {
        *total += part;
    }
}

/// The unit's outputs in [`UnitForces`]' arrangement, `([Fx, Fy, Fz], [−Fz, τΦ1, τΦ2],
/// [τΓ1, −τΓ1])`, from `[Fx, Fy, Fz, τΦ1, τΦ2]` and τΓ1 (values or derivatives), negated by
/// `negate`.
fn arrange<R: Copy>(hydro: &[R; 5], membrane: &R, negate: impl Fn(R) -> R) -> ([R; 3], [R; 3], [R; 2]) {
    let h = hydro;
    let m = *membrane;
    ([h[0], h[1], h[2]], [negate(h[2]), h[3], h[4]], [m, negate(m)])
}

/// A derivative row with its sign flipped.
fn negated_row(row: [f64; column::COUNT]) -> [f64; column::COUNT] {
    row.map(|v| -v)
}

/// The gradient part of a second-order dual number over the first `N` columns, as a full row.
fn gradient_of_second<const N: usize>(value: &Dual2SVec64<N>) -> [f64; column::COUNT] {
    let mut out = [0.0; column::COUNT];
    if let Some(v1) = &value.v1.0 {
        for (o, e) in out.iter_mut().zip(v1.iter()) {
            *o = *e;
        }
    }
    out
}

/// The Hessian part of a second-order dual number over the first `N` columns, as a full
/// matrix `[row][column]`.
fn hessian_of<const N: usize>(value: &Dual2SVec64<N>) -> UnitHessianMatrix {
    let mut out = [[0.0; column::COUNT]; column::COUNT];
    if let Some(v2) = &value.v2.0 {
        for i in 0..N {
            for j in 0..N {
                out[i][j] = v2[(i, j)];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_excess_matches_closed_form_and_series_across_the_threshold() {
        let closed = |s: f64| {
            let kappa = s.sqrt();
            (kappa * (1.0 + s).sqrt() - kappa.asinh()) / (kappa * s) - 2.0 / 3.0
        };
        // Leading terms of the series: −s/5 + 3s²/28.
        for s in [1e-12_f64, 1e-8, 1e-4] {
            let leading = -s / 5.0 + 3.0 * s * s / 28.0;
            assert!((strip_excess(s) - leading).abs() <= s.powi(3) + 1e-15 * s, "s = {s}");
        }
        for s in [0.2499_f64, 0.2501, 0.5, 3.0] {
            assert!((strip_excess(s) - closed(s)).abs() < 1e-14, "s = {s}");
            let series = horner(&STRIP_COEFFICIENTS[1..], s) * s;
            if s < 0.26 {
                assert!((series - closed(s)).abs() < 1e-14, "s = {s}: {series} vs {}", closed(s));
            }
        }
        assert!((STRIP_COEFFICIENTS[0] - 2.0 / 3.0).abs() < 1e-16);
        assert!((STRIP_COEFFICIENTS[1] + 0.2).abs() < 1e-16);
        assert!((STRIP_COEFFICIENTS[2] - 3.0 / 28.0).abs() < 1e-16);
    }

    /// For α = 1 the membrane torque vanishes like q12³: τΓ1 ≈ Eζ K q12³ (h_max⁵ − h_min⁵)/D³ with
    /// K = −ν/8 + (1 + 5ν/4)/10 (expansion of eq. 7 by hand). Tiny separations keep full precision.
    #[test]
    fn membrane_torque_keeps_relative_precision_as_separation_vanishes() {
        let membrane = MembraneParams { h_min_m: 0.02, ..MembraneParams::paper() };
        let unit = TwoRayUnit::new(membrane, FluidParams::paper()).unwrap();
        let nu = membrane.poisson_ratio;
        let k = -nu / 8.0 + (1.0 + 1.25 * nu) / 10.0;
        let span = (membrane.h_max_m.powi(5) - membrane.h_min_m.powi(5)) / membrane.spacing_m.powi(3);
        for q12 in [1e-9_f64, 1e-7, 1e-6, -1e-6] {
            let expected = membrane.stiffness_n_m * k * q12.powi(3) * span;
            let got = unit.membrane_torque(q12);
            assert!((got - expected).abs() <= 1e-10 * expected.abs(), "q12 = {q12}: {got} vs {expected}");
        }
    }

    #[test]
    fn h_integrals_series_and_closed_form_agree_across_the_threshold() {
        let a = 0.0064;
        let h = 0.12;
        for &x in &[0.009_999_999, 0.010_000_001] {
            let b = x * a / (h * h);
            let (i2, i3) = h_integrals(a, b, h);
            // Simpson with many panels as an independent check.
            let n = 20_000;
            let step = h / n as f64;
            let (mut s2, mut s3) = (0.0, 0.0);
            for k in 0..=n {
                let t = k as f64 * step;
                let w = if k == 0 || k == n {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                s2 += w * t * t / (a + b * t * t);
                s3 += w * t * t * t / (a + b * t * t);
            }
            s2 *= step / 3.0;
            s3 *= step / 3.0;
            assert!((i2 - s2).abs() < 1e-12 * s2, "{i2} vs {s2}");
            assert!((i3 - s3).abs() < 1e-12 * s3, "{i3} vs {s3}");
        }
    }

    #[test]
    fn roots_split_the_interval_in_order() {
        let mut breaks = [0.0; 4];
        // (w − 0.25)(w − 0.75) = w² − w + 0.1875
        let n = split_at_roots(0.1875, -1.0, 1.0, &mut breaks);
        assert_eq!(n, 3);
        assert!((breaks[1] - 0.25).abs() < 1e-15 && (breaks[2] - 0.75).abs() < 1e-15);
        assert_eq!(split_at_roots(1.0, 0.0, 0.0, &mut breaks), 1);
        let n = split_at_roots(-0.5, 1.0, 0.0, &mut breaks);
        assert_eq!(n, 2);
        assert!((breaks[1] - 0.5).abs() < 1e-15);
    }
}
