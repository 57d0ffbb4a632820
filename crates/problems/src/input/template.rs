//! A commented problem file to start from (`finopt init`): a fin preset, a gait family, the
//! `[optimize]` section for it and servo `[limits]`, every key with its unit and meaning. The
//! text is a valid problem as written (the tests load it back).

use crate::gait::FamilyName;

/// The fins a template can start from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum FinPreset {
    /// The paper's simulated two-ray fin (Section IV).
    Paper,
    /// The paper's prototype with the 7 cm membrane (Section V).
    RigD7,
    /// The paper's prototype with the 9 cm membrane (Section V).
    RigD9,
    /// Eight rays of the paper's simulated unit.
    EightRay,
}

impl FinPreset {
    /// Every preset, in the order the help lists them.
    pub const ALL: [FinPreset; 4] = [Self::Paper, Self::RigD7, Self::RigD9, Self::EightRay];

    /// The preset's name as the CLI spells it (`paper`, `rig-d7`, `rig-d9`, `eight-ray`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::RigD7 => "rig-d7",
            Self::RigD9 => "rig-d9",
            Self::EightRay => "eight-ray",
        }
    }
}

/// The fin sections of a preset: `[fin]`, `[ray]`, `[membrane]`, `[fluid]`, `[carriage]`.
fn fin_sections(fin: FinPreset) -> String {
    let (rays, ray, spacing, h_min, h_max, stiffness, density, carriage) = match fin {
        FinPreset::Paper => (2, (0.01, 0.12, 72e-6), 0.08, 0.0, 0.12, 360.0, 1022.0, None),
        FinPreset::EightRay => (8, (0.01, 0.12, 72e-6), 0.08, 0.0, 0.12, 360.0, 1022.0, None),
        FinPreset::RigD7 => (2, (0.0334, 0.176, 8.62e-5), 0.07, 0.034, 0.174, 357.5, 1000.0, Some(2.42)),
        FinPreset::RigD9 => (2, (0.0334, 0.176, 8.62e-5), 0.09, 0.034, 0.174, 357.5, 1000.0, Some(2.42)),
    };
    let (mass, length, inertia) = ray;
    let mut text = format!(
        r#"[fin]
ray_count = {rays}                    # N ≥ 2 rays, joined by N − 1 membranes
gravity_m_s2 = 9.81              # along the rays' rest direction

[ray]                            # every ray; [[rays]] lists them one by one instead
mass_kg = {mass}
length_m = {length}
inertia_kg_m2 = {inertia:e}          # about the ray's centre of mass
viscous_friction_nm_s_rad = 0.02 # joint friction b_i
coulomb_friction_nm = 0.001      # joint friction k_ci (the true sign in every report)

[membrane]                       # every unit; [[membranes]] lists them one by one instead
spacing_m = {spacing}                 # D, between neighbouring ray joints
h_min_m = {h_min}                    # the membrane spans h_min..h_max along each ray
h_max_m = {h_max}
stiffness_n_m = {stiffness}            # Young's modulus × thickness, Eζ
poisson_ratio = 0.5              # ν in [0, 0.5]
tension_ratio = 1.0              # α = D/ℓ ≥ 1 (ℓ the membrane's natural length)

[fluid]
density_kg_m3 = {density}           # ρ
drag_coefficient = 2.8           # C_n of the drag law f_n = −½ρC_n e_n v_n|v_n|
surface_element = "exact"        # or "paper" (the paper's ds = dh dw)
added_mass_coefficient = 1.0     # C_a in [0, 3] of the strips' added mass −C_a ρ (π/4) w a_n e_n
                                 # (strip theory: 1; 0 leaves it out, as the paper's model does)
"#
    );
    if let Some(carriage) = carriage {
        text.push_str(&format!(
            r#"
[carriage]                       # the surge joint (self-propulsion)
mass_kg = {carriage}                   # everything that moves along the body axis
viscous_friction_n_s_m = 0.0
coulomb_friction_n = 0.0
"#
        ));
    }
    text
}

/// The `[optimize]` section of a family.
fn optimize_section(family: FamilyName) -> String {
    let (head, bounds) = match family {
        FamilyName::TravelingSine => (
            "family = \"traveling-sine\"       # q_i = A sin(2πft − (i−1)φ0)",
            "amplitude_deg = [0.0, 60.0]\nphase_deg = [0.0, 180.0]",
        ),
        FamilyName::PerRaySine => (
            "family = \"per-ray-sine\"         # q_i = A_i sin(2πft − φ_i), φ_1 = 0",
            "amplitude_deg = [0.0, 60.0]      # every ray's A_i\nphase_deg = [-360.0, 360.0]      # every ray's φ_i (lags grow along the fin)",
        ),
        FamilyName::Fourier => (
            "family = \"fourier\"              # q_i = Σ_k a_ik cos kθ + b_ik sin kθ\nharmonics = 3                    # K\noffset = false                   # a constant term c_i0 per ray",
            "coefficient_deg = [-45.0, 45.0]  # every a_k, b_k; \"ray2.a1_deg\" = [..] bounds one",
        ),
        FamilyName::WaveShape => (
            "family = \"wave-shape\"           # q_i = W(θ − (i−1)φ0), W a Fourier series\nharmonics = 3\noffset = false",
            "coefficient_deg = [-45.0, 45.0]\nphase_deg = [0.0, 180.0]",
        ),
    };
    format!(
        r#"
[optimize]                       # `finopt optimize` maximizes the objective over these variables
{head}
frequency_hz = 2.0               # fixed; or {{ lower = 0.5, upper = 3.0, start = 2.0 }}
samples_per_period = 64          # M: the objective is the mean over M samples
objective = "mean-thrust"        # or "thrust-per-power"

[optimize.bounds]                # [lower, upper] per variable, degrees
{bounds}

[optimize.start]
traveling_sine = {{ amplitude_deg = 30.0, phase_deg = 45.0 }}  # converted into the family
"#
    )
}

/// A commented problem file for `fin` with an `[optimize]` section of `family` and servo limits.
pub fn problem_template(name: &str, fin: FinPreset, family: FamilyName) -> String {
    let torque = match fin {
        FinPreset::RigD7 | FinPreset::RigD9 => 2.0,
        FinPreset::Paper | FinPreset::EightRay => 0.5,
    };
    // The name as a TOML string (quotes, backslashes and newlines escaped).
    let name = toml::Value::String(name.to_string()).to_string();
    format!(
        r#"# A finopt problem file: the fin, its fluid, the gait to optimize and the servo limits.
# Every key names its unit; `finopt check` validates the file and prints what it describes.
name = {name}
description = "{} fin, {} gait, {torque} N m servos: maximize the mean thrust"

{}{}
[limits]                         # each optional; they hold at every instant of the motion
torque_nm = {torque}                  # |τ_i| per ray; or one per ray: [0.5, 0.4, ...]
speed_rad_s = 7.0                # |q̇_i|
angle_deg = 45.0                 # |q_i|
separation_deg = 60.0            # |q_i − q_(i+1)|, the membrane's stretch
# mean_thrust_min_n = 0.3        # a floor on the mean thrust
# mean_power_max_w = 5.0         # a cap on the mean positive mechanical power
"#,
        fin.name(),
        family.name(),
        fin_sections(fin),
        optimize_section(family)
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Problem;

    #[test]
    fn every_template_is_a_valid_problem_of_its_family() {
        for fin in FinPreset::ALL {
            for family in
                [FamilyName::TravelingSine, FamilyName::PerRaySine, FamilyName::Fourier, FamilyName::WaveShape]
            {
                let text = problem_template("mine", fin, family);
                let problem = Problem::from_toml_str(&text, "<template>", "x")
                    .unwrap_or_else(|e| panic!("{} {}: {e}\n{text}", fin.name(), family.name()));
                assert_eq!(problem.name, "mine");
                let optimization = problem.optimization.expect("an [optimize] section");
                assert_eq!(optimization.layout.family.kind(), family);
                assert_eq!(problem.limits.torque_nm.as_ref().map(|t| t.len()), Some(problem.fin.rays.len()));
            }
        }
    }
}
