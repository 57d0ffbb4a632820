//! Physical parameters of rays, membranes, the fluid and the carriage, with validation.

use crate::ModelError;

/// Standard gravity used by the paper, in m/s².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// How the membrane surface element `ds` is measured (spec §2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(rename_all = "kebab-case"))]
pub enum SurfaceElement {
    /// The true area of the skew quadrilateral, `ds = |r_h × r_w̄| dh dw̄ = δ dh dw̄`.
    #[default]
    Exact,
    /// The paper's convention, `ds = dh dw = w_max dh dw̄`, `w_max = sqrt(2h²(1 − cos q12) + D²)`.
    Paper,
}

/// The fluid: its quasi-steady drag law `f_n = −½ ρ C_n e_n v_n |v_n|` (eq. 11) and the
/// strip-theory added mass `f_a = −C_a ρ (π/4) w a_n e_n` (the reaction of the water a strip of
/// chord w accelerates normal to itself).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(deny_unknown_fields))]
pub struct FluidParams {
    /// Fluid density ρ, kg/m³ (sea water in the paper: 1022).
    pub density_kg_m3: f64,
    /// Normal drag coefficient C_n of a membrane element (paper: 2.8), dimensionless.
    pub drag_coefficient: f64,
    /// Which surface element the force integral uses (`"exact"`, the default, or `"paper"`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub surface_element: SurfaceElement,
    /// Added-mass coefficient C_a of a membrane strip, dimensionless, in [0, 3]: 1 is strip
    /// theory's flat plate (the default of a problem file that does not set it, and what
    /// `finopt init` writes), 0 leaves the added mass out as the paper's model does.
    #[cfg_attr(feature = "serde", serde(default = "FluidParams::default_added_mass_coefficient"))]
    pub added_mass_coefficient: f64,
}

impl FluidParams {
    /// Largest accepted added-mass coefficient C_a (a flat plate in strip theory has 1).
    pub const MAX_ADDED_MASS_COEFFICIENT: f64 = 3.0;

    /// The paper's Section IV fluid: ρ = 1022 kg/m³, C_n = 2.8, exact surface element and no
    /// added mass (C_a = 0: the paper's model is quasi-steady drag only).
    pub fn paper() -> Self {
        Self {
            density_kg_m3: 1022.0,
            drag_coefficient: 2.8,
            surface_element: SurfaceElement::Exact,
            added_mass_coefficient: 0.0,
        }
    }

    /// The added-mass coefficient a problem file gets when it does not set one: 1, strip theory's
    /// flat plate (a user optimizing for a rig gets the physics unless they turn it off).
    pub fn default_added_mass_coefficient() -> f64 {
        1.0
    }

    /// Checks that density and drag coefficient are finite and non-negative and the added-mass
    /// coefficient lies in [0, 3].
    pub fn validate(&self) -> Result<(), ModelError> {
        non_negative("fluid.density_kg_m3", self.density_kg_m3)?;
        non_negative("fluid.drag_coefficient", self.drag_coefficient)?;
        let c_a = self.added_mass_coefficient;
        finite("fluid.added_mass_coefficient", c_a)?;
        if !(0.0..=Self::MAX_ADDED_MASS_COEFFICIENT).contains(&c_a) {
            return Err(ModelError::invalid(
                "fluid.added_mass_coefficient",
                format!("must lie in [0, {}] (got {c_a})", Self::MAX_ADDED_MASS_COEFFICIENT),
            ));
        }
        Ok(())
    }
}

/// Geometry and elasticity of one membrane between two rays (eqs. 5-9).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(deny_unknown_fields))]
pub struct MembraneParams {
    /// Distance D between the two ray joints along the body, m.
    pub spacing_m: f64,
    /// Radial start h_min of the membrane along each ray, m (0 = from the joint).
    pub h_min_m: f64,
    /// Radial end h_max of the membrane along each ray, m.
    pub h_max_m: f64,
    /// Membrane stiffness Eζ, Young's modulus times thickness, N/m.
    pub stiffness_n_m: f64,
    /// Poisson ratio ν of the membrane material, dimensionless.
    pub poisson_ratio: f64,
    /// Tension ratio α = D/ℓ ≥ 1 (ℓ the membrane's natural length), dimensionless.
    pub tension_ratio: f64,
}

impl MembraneParams {
    /// The paper's Section IV unit: D = 0.08 m, h ∈ [0, 0.12] m, Eζ = 360 N/m, ν = 0.5, α = 1.
    pub fn paper() -> Self {
        Self {
            spacing_m: 0.08,
            h_min_m: 0.0,
            h_max_m: 0.12,
            stiffness_n_m: 360.0,
            poisson_ratio: 0.5,
            tension_ratio: 1.0,
        }
    }

    /// Checks that the membrane is physical: D > 0, 0 ≤ h_min < h_max, Eζ ≥ 0, α ≥ 1, ν ∈ [0, 0.5].
    pub fn validate(&self, prefix: &str) -> Result<(), ModelError> {
        positive(&format!("{prefix}.spacing_m"), self.spacing_m)?;
        non_negative(&format!("{prefix}.h_min_m"), self.h_min_m)?;
        positive(&format!("{prefix}.h_max_m"), self.h_max_m)?;
        if self.h_max_m <= self.h_min_m {
            return Err(ModelError::invalid(
                format!("{prefix}.h_max_m"),
                format!("must exceed h_min_m = {} m (got {} m)", self.h_min_m, self.h_max_m),
            ));
        }
        non_negative(&format!("{prefix}.stiffness_n_m"), self.stiffness_n_m)?;
        finite(&format!("{prefix}.tension_ratio"), self.tension_ratio)?;
        if self.tension_ratio < 1.0 {
            return Err(ModelError::invalid(
                format!("{prefix}.tension_ratio"),
                format!("must be ≥ 1: a slack membrane (α < 1) is outside the model (got {})", self.tension_ratio),
            ));
        }
        finite(&format!("{prefix}.poisson_ratio"), self.poisson_ratio)?;
        if !(0.0..=0.5).contains(&self.poisson_ratio) {
            return Err(ModelError::invalid(
                format!("{prefix}.poisson_ratio"),
                format!("must lie in [0, 0.5] (got {})", self.poisson_ratio),
            ));
        }
        Ok(())
    }
}

/// Mass, inertia and friction of one rigid ray (eq. 18).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(deny_unknown_fields))]
pub struct RayParams {
    /// Ray mass m_i, kg.
    pub mass_kg: f64,
    /// Ray length l_i, m (its centre of mass sits at l_i/2).
    pub length_m: f64,
    /// Moment of inertia I_zi about the ray's own centre of mass, kg m².
    pub inertia_kg_m2: f64,
    /// Viscous joint friction b_i, N m s/rad.
    pub viscous_friction_nm_s_rad: f64,
    /// Coulomb joint friction k_ci, N m.
    pub coulomb_friction_nm: f64,
}

impl RayParams {
    /// The paper's Section IV ray: 0.01 kg, 0.12 m, 72e-6 kg m², 0.02 N m s/rad, 0.001 N m.
    pub fn paper() -> Self {
        Self {
            mass_kg: 0.01,
            length_m: 0.12,
            inertia_kg_m2: 72e-6,
            viscous_friction_nm_s_rad: 0.02,
            coulomb_friction_nm: 0.001,
        }
    }

    /// Joint-axis inertia `M_i = m_i (l_i/2)² + I_zi`, kg m².
    pub fn joint_inertia_kg_m2(&self) -> f64 {
        self.mass_kg * (0.5 * self.length_m).powi(2) + self.inertia_kg_m2
    }

    /// Gravity torque amplitude `g_i = (l_i/2) m_i g`, N m (torque is `g_i sin q_i`).
    pub fn gravity_torque_nm(&self, gravity_m_s2: f64) -> f64 {
        0.5 * self.length_m * self.mass_kg * gravity_m_s2
    }

    /// Checks that every field is finite and non-negative, and the length positive.
    pub fn validate(&self, prefix: &str) -> Result<(), ModelError> {
        non_negative(&format!("{prefix}.mass_kg"), self.mass_kg)?;
        positive(&format!("{prefix}.length_m"), self.length_m)?;
        non_negative(&format!("{prefix}.inertia_kg_m2"), self.inertia_kg_m2)?;
        non_negative(&format!("{prefix}.viscous_friction_nm_s_rad"), self.viscous_friction_nm_s_rad)?;
        non_negative(&format!("{prefix}.coulomb_friction_nm"), self.coulomb_friction_nm)
    }
}

/// The passive surge joint q0 (carriage or body) along the body z axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarriageParams {
    /// Total moving mass M0 along surge, kg (rays included).
    pub mass_kg: f64,
    /// Viscous friction b0 of the carriage, N s/m.
    pub viscous_friction_n_s_m: f64,
    /// Coulomb friction kc0 of the carriage, N.
    pub coulomb_friction_n: f64,
}

impl CarriageParams {
    /// Checks that every field is finite and non-negative.
    pub fn validate(&self) -> Result<(), ModelError> {
        non_negative("carriage.mass_kg", self.mass_kg)?;
        non_negative("carriage.viscous_friction_n_s_m", self.viscous_friction_n_s_m)?;
        non_negative("carriage.coulomb_friction_n", self.coulomb_friction_n)
    }
}

fn finite(key: &str, value: f64) -> Result<(), ModelError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::invalid(key, format!("must be a finite number (got {value})")))
    }
}

fn non_negative(key: &str, value: f64) -> Result<(), ModelError> {
    finite(key, value)?;
    if value < 0.0 {
        return Err(ModelError::invalid(key, format!("must be ≥ 0 (got {value})")));
    }
    Ok(())
}

fn positive(key: &str, value: f64) -> Result<(), ModelError> {
    finite(key, value)?;
    if value <= 0.0 {
        return Err(ModelError::invalid(key, format!("must be > 0 (got {value})")));
    }
    Ok(())
}
