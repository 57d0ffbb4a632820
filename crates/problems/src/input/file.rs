//! The problem file as written (TOML), and its validation into a [`Problem`].

use crate::error::{
    ProblemError, check_finite, check_non_negative, check_plausible, model_error, parse_toml, read_text,
};
use crate::optimize_file::{self, FrequencySpec};
use crate::plausible;
use crate::problem::{BodySection, Problem};
use finopt_model::{
    CarriageParams, Coefficient, CoefficientBox, CoefficientInterval, Fin, FinParams, FluidParams, MembraneParams,
    QuadratureSettings, RayParams, STANDARD_GRAVITY_M_S2, TravelingWave,
};
use serde::Deserialize;
use std::path::Path;

/// The `[fin]` section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FinSection {
    /// Number of rays N ≥ 2.
    pub ray_count: usize,
    /// Gravity along the rays' rest direction, m/s² (default 9.81).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
    /// Smooth Coulomb friction width ε in `k_c tanh(q̇/ε)`, rad/s (default 0: the true sign).
    #[serde(default)]
    pub coulomb_smoothing_rad_s: f64,
}

fn default_gravity() -> f64 {
    STANDARD_GRAVITY_M_S2
}

/// The `[carriage]` section: the surge joint q0.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CarriageSection {
    /// Total moving mass along surge M0, kg (default: the sum of the ray masses).
    pub mass_kg: Option<f64>,
    /// Viscous friction b0, N s/m (default 0).
    #[serde(default)]
    pub viscous_friction_n_s_m: f64,
    /// Coulomb friction kc0, N (default 0).
    #[serde(default)]
    pub coulomb_friction_n: f64,
}

/// The `[gait]` section: a default traveling wave `q_i = A sin(2πft − (i−1)φ0)`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GaitSection {
    /// Ray amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift between neighbouring rays φ0, degrees.
    pub phase_deg: f64,
}

/// The whole problem file, as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// Short name of the problem (default: the file stem).
    pub name: Option<String>,
    /// Free-text description: where the numbers come from.
    pub description: Option<String>,
    /// Ray count, gravity, friction smoothing.
    pub fin: FinSection,
    /// Parameters shared by every ray (give this or `rays`).
    pub ray: Option<RayParams>,
    /// Parameters of each ray, N entries (give this or `ray`).
    pub rays: Option<Vec<RayParams>>,
    /// Parameters shared by every membrane (give this or `membranes`).
    pub membrane: Option<MembraneParams>,
    /// Parameters of each membrane, N − 1 entries (give this or `membrane`).
    pub membranes: Option<Vec<MembraneParams>>,
    /// The fluid.
    pub fluid: FluidParams,
    /// The surge joint (optional).
    pub carriage: Option<CarriageSection>,
    /// The body's drag in self-propulsion (optional).
    pub body: Option<BodySection>,
    /// The default gait used by `simulate` (optional).
    pub gait: Option<GaitSection>,
    /// The gait optimization: family, bounds, start, objective (optional).
    pub optimize: Option<optimize_file::OptimizeSection>,
    /// Actuator and membrane limits (optional).
    pub limits: Option<optimize_file::LimitsSection>,
    /// The coefficients' intervals over which every torque limit must hold (optional).
    pub uncertainty: Option<UncertaintySection>,
}

/// The `[uncertainty]` section: intervals `[low, high]` of the model's coefficients (e.g. the
/// 95 % intervals `finopt calibrate` writes). With it every torque limit holds at every instant
/// for every coefficient value in the box; the objective stays at the fin's values.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySection {
    /// Interval of the drag coefficient C_n.
    #[serde(default, deserialize_with = "crate::optimize_file::optional_exact_pair")]
    pub drag_coefficient: Option<[f64; 2]>,
    /// Interval of the added-mass coefficient C_a.
    #[serde(default, deserialize_with = "crate::optimize_file::optional_exact_pair")]
    pub added_mass_coefficient: Option<[f64; 2]>,
    /// Interval of every ray's viscous friction b, N m s/rad.
    #[serde(default, deserialize_with = "crate::optimize_file::optional_exact_pair")]
    pub viscous_friction_nm_s_rad: Option<[f64; 2]>,
    /// Interval of every ray's Coulomb friction k_c, N m.
    #[serde(default, deserialize_with = "crate::optimize_file::optional_exact_pair")]
    pub coulomb_friction_nm: Option<[f64; 2]>,
}

impl UncertaintySection {
    /// The box of the section, checked against the fin (every interval contains the fin's
    /// values, each end inside the coefficient's plausible range); None for an empty section.
    pub fn to_box(&self, origin: &str, fin: &Fin) -> Result<Option<CoefficientBox>, ProblemError> {
        let entries = [
            (Coefficient::Drag, self.drag_coefficient, &plausible::DRAG_COEFFICIENT),
            (Coefficient::AddedMass, self.added_mass_coefficient, &plausible::ADDED_MASS_COEFFICIENT),
            (Coefficient::ViscousFriction, self.viscous_friction_nm_s_rad, &plausible::RAY_VISCOUS_FRICTION),
            (Coefficient::CoulombFriction, self.coulomb_friction_nm, &plausible::RAY_COULOMB_FRICTION_NM),
        ];
        let mut intervals = Vec::new();
        for (coefficient, interval, range) in entries {
            let Some([low, high]) = interval else { continue };
            let key = format!("uncertainty.{}", coefficient.key());
            for end in [low, high].into_iter().filter(|v| v.is_finite() && *v > 0.0) {
                range.check(end).map_err(|reason| ProblemError::Invalid {
                    origin: origin.to_string(),
                    key: key.clone(),
                    reason,
                })?;
            }
            intervals.push(CoefficientInterval { coefficient, low, high });
        }
        if intervals.is_empty() {
            return Ok(None);
        }
        let coefficients = CoefficientBox::new(intervals).map_err(|e| model_error("", e, origin))?;
        coefficients.check_contains(fin).map_err(|e| model_error("", e, origin))?;
        Ok(Some(coefficients))
    }
}

impl Problem {
    /// Reads, parses and validates a problem file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let text = read_text(path)?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("problem");
        Self::from_toml_str(&text, &path.display().to_string(), stem)
    }

    /// Parses and validates problem text; `origin` names it in errors, `default_name` is used
    /// when the file has no `name`.
    pub fn from_toml_str(text: &str, origin: &str, default_name: &str) -> Result<Self, ProblemError> {
        let file: ProblemFile = parse_toml(text, origin)?;
        file.into_problem(origin, default_name)
    }
}

/// The error of the value at `key` of the file `origin`.
fn invalid_at(origin: &str) -> impl Fn(&str, String) -> ProblemError + '_ {
    move |key, reason| ProblemError::Invalid { origin: origin.to_string(), key: key.to_string(), reason }
}

/// Most rays a problem file may have.
pub const MAX_RAYS: usize = 1024;

/// Most characters of a problem's `name`.
pub const MAX_NAME_CHARS: usize = 200;

/// A problem's name is printed in every report and table: at most [`MAX_NAME_CHARS`] characters,
/// none of them a control character (a newline or an escape could forge a line on the terminal).
pub fn check_name(name: &str) -> Result<(), String> {
    let count = name.chars().count();
    if count > MAX_NAME_CHARS {
        return Err(format!("at most {MAX_NAME_CHARS} characters (got {count})"));
    }
    match name.chars().find(|c| c.is_control()) {
        Some(c) => Err(format!("must not hold control characters (got {:?})", c)),
        None => Ok(()),
    }
}

impl ProblemFile {
    /// Validates the file and turns it into a [`Problem`].
    pub fn into_problem(self, origin: &str, default_name: &str) -> Result<Problem, ProblemError> {
        let invalid = invalid_at(origin);
        let n = self.fin.ray_count;
        if n < 2 {
            return Err(invalid("fin.ray_count", format!("a fin needs at least 2 rays (got {n})")));
        }
        if n > MAX_RAYS {
            return Err(invalid(
                "fin.ray_count",
                format!("at most {MAX_RAYS} rays (got {n}; a real fin has tens, and the cost grows with each ray)"),
            ));
        }
        if let Some(name) = &self.name {
            check_name(name).map_err(|reason| invalid("name", reason))?;
        }
        crate::memory::check_fits(crate::memory::fin_bytes(n), &format!("a fin of {n} rays"))
            .map_err(|reason| invalid("fin.ray_count", reason))?;
        let rays = self.ray_tables(origin)?;
        let membranes = self.membrane_tables(origin)?;
        let mut warnings = self.plausibility_warnings(origin, &rays, &membranes)?;
        let fluid = self.fluid;
        let ray_mass: f64 = rays.iter().map(|r| r.mass_kg).sum();
        let carriage = match self.carriage {
            Some(c) => CarriageParams {
                mass_kg: c.mass_kg.unwrap_or(ray_mass),
                viscous_friction_n_s_m: c.viscous_friction_n_s_m,
                coulomb_friction_n: c.coulomb_friction_n,
            },
            None => CarriageParams { mass_kg: ray_mass, viscous_friction_n_s_m: 0.0, coulomb_friction_n: 0.0 },
        };
        let gait = match self.gait {
            None => None,
            Some(g) => {
                check_finite(&invalid, "gait.amplitude_deg", g.amplitude_deg)?;
                check_finite(&invalid, "gait.phase_deg", g.phase_deg)?;
                check_finite(&invalid, "gait.frequency_hz", g.frequency_hz)?;
                if g.frequency_hz <= 0.0 {
                    return Err(invalid("gait.frequency_hz", format!("must be > 0 (got {})", g.frequency_hz)));
                }
                Some(TravelingWave::from_degrees(g.amplitude_deg, g.frequency_hz, g.phase_deg))
            }
        };
        let fin = FinParams {
            rays,
            membranes,
            fluid,
            carriage,
            gravity_m_s2: self.fin.gravity_m_s2,
            coulomb_smoothing_rad_s: self.fin.coulomb_smoothing_rad_s,
            quadrature: QuadratureSettings::default(),
        };
        // Full validation (every ray and membrane, the fluid, the carriage) by the model itself.
        let built = Fin::new(fin.clone()).map_err(|e| model_error("", e, origin))?;
        let name = self.name.unwrap_or_else(|| default_name.to_string());
        let limits_section = self.limits.unwrap_or_default();
        let mut limits = optimize_file::parse_limits(origin, n, &limits_section)?;
        limits.uncertainty = match &self.uncertainty {
            Some(section) => section.to_box(origin, &built)?,
            None => None,
        };
        if limits.uncertainty.is_some() && limits.torque_nm.is_none() {
            warnings.push(
                "uncertainty: bounds the torque limits, but the problem has no limits.torque_nm: the box has no effect"
                    .into(),
            );
        }
        let optimization = match &self.optimize {
            None => None,
            Some(section) => Some(optimize_file::build_optimization(origin, &name, &fin, section, &limits)?),
        };
        if let Some(body) = &self.body {
            check_non_negative(&invalid, "body.drag_coefficient", body.drag_coefficient)?;
            check_non_negative(&invalid, "body.frontal_area_m2", body.frontal_area_m2)?;
        }
        Ok(Problem {
            name,
            description: self.description.unwrap_or_default(),
            fin,
            gait,
            body: self.body,
            limits,
            optimization,
            warnings,
        })
    }

    /// Every ray's table: `[ray]` for all, or the N `[[rays]]` (exactly one of them given).
    fn ray_tables(&self, origin: &str) -> Result<Vec<RayParams>, ProblemError> {
        let invalid = invalid_at(origin);
        let n = self.fin.ray_count;
        let tables: Vec<RayParams> = match (self.ray, self.rays.clone()) {
            (Some(_), Some(_)) => return Err(invalid("rays", "give either [ray] or [[rays]], not both".into())),
            (None, None) => return Err(invalid("ray", "missing: give [ray] (all rays) or [[rays]] (one each)".into())),
            (Some(ray), None) => {
                ray.validate("ray").map_err(|e| model_error("", e, origin))?;
                vec![ray; n]
            }
            (None, Some(list)) => {
                if list.len() != n {
                    return Err(invalid(
                        "rays",
                        format!("fin.ray_count = {n} needs {n} [[rays]] (got {})", list.len()),
                    ));
                }
                list
            }
        };
        Ok(tables)
    }

    /// Every unit's membrane: `[membrane]` for all, or the N − 1 `[[membranes]]`.
    fn membrane_tables(&self, origin: &str) -> Result<Vec<MembraneParams>, ProblemError> {
        let invalid = invalid_at(origin);
        let n = self.fin.ray_count;
        let tables: Vec<MembraneParams> = match (self.membrane, self.membranes.clone()) {
            (Some(_), Some(_)) => {
                return Err(invalid("membranes", "give either [membrane] or [[membranes]], not both".into()));
            }
            (None, None) => {
                return Err(invalid("membrane", "missing: give [membrane] (all units) or [[membranes]]".into()));
            }
            (Some(m), None) => {
                m.validate("membrane").map_err(|e| model_error("", e, origin))?;
                vec![m; n - 1]
            }
            (None, Some(list)) => {
                if list.len() != n - 1 {
                    return Err(invalid(
                        "membranes",
                        format!("fin.ray_count = {n} needs {} [[membranes]] (got {})", n - 1, list.len()),
                    ));
                }
                list
            }
        };
        Ok(tables)
    }

    /// Checks every value against its plausible range ([`plausible`]); the warnings of the
    /// values accepted but unusually large.
    fn plausibility_warnings(
        &self,
        origin: &str,
        rays: &[RayParams],
        membranes: &[MembraneParams],
    ) -> Result<Vec<String>, ProblemError> {
        let invalid = invalid_at(origin);
        let fluid = &self.fluid;
        let (shared_ray, shared_membrane) = (self.ray.is_some(), self.membrane.is_some());
        let mut warnings = Vec::new();
        {
            let mut check = |key: &str, value: f64, range: &plausible::PlausibleRange| {
                check_plausible(&invalid, &mut warnings, key, value, range)
            };
            check("fin.gravity_m_s2", self.fin.gravity_m_s2, &plausible::GRAVITY_M_S2)?;
            check(
                "fin.coulomb_smoothing_rad_s",
                self.fin.coulomb_smoothing_rad_s,
                &plausible::COULOMB_SMOOTHING_RAD_S,
            )?;
            for (k, ray) in rays.iter().enumerate().take(if shared_ray { 1 } else { rays.len() }) {
                let prefix = if shared_ray { "ray".to_string() } else { format!("rays[{k}]") };
                check(&format!("{prefix}.mass_kg"), ray.mass_kg, &plausible::RAY_MASS_KG)?;
                check(&format!("{prefix}.length_m"), ray.length_m, &plausible::RAY_LENGTH_M)?;
                check(&format!("{prefix}.inertia_kg_m2"), ray.inertia_kg_m2, &plausible::RAY_INERTIA_KG_M2)?;
                let viscous = ray.viscous_friction_nm_s_rad;
                check(&format!("{prefix}.viscous_friction_nm_s_rad"), viscous, &plausible::RAY_VISCOUS_FRICTION)?;
                let coulomb = ray.coulomb_friction_nm;
                check(&format!("{prefix}.coulomb_friction_nm"), coulomb, &plausible::RAY_COULOMB_FRICTION_NM)?;
            }
            for (k, m) in membranes.iter().enumerate().take(if shared_membrane { 1 } else { membranes.len() }) {
                let prefix = if shared_membrane { "membrane".to_string() } else { format!("membranes[{k}]") };
                check(&format!("{prefix}.spacing_m"), m.spacing_m, &plausible::SPACING_M)?;
                check(&format!("{prefix}.h_min_m"), m.h_min_m, &plausible::MEMBRANE_HEIGHT_M)?;
                check(&format!("{prefix}.h_max_m"), m.h_max_m, &plausible::MEMBRANE_HEIGHT_M)?;
                check(&format!("{prefix}.stiffness_n_m"), m.stiffness_n_m, &plausible::STIFFNESS_N_M)?;
                check(&format!("{prefix}.tension_ratio"), m.tension_ratio, &plausible::TENSION_RATIO)?;
            }
            check("fluid.density_kg_m3", fluid.density_kg_m3, &plausible::DENSITY_KG_M3)?;
            check("fluid.drag_coefficient", fluid.drag_coefficient, &plausible::DRAG_COEFFICIENT)?;
            let added_mass = fluid.added_mass_coefficient;
            check("fluid.added_mass_coefficient", added_mass, &plausible::ADDED_MASS_COEFFICIENT)?;
            if let Some(c) = &self.carriage {
                if let Some(mass) = c.mass_kg {
                    check("carriage.mass_kg", mass, &plausible::CARRIAGE_MASS_KG)?;
                }
                let viscous = c.viscous_friction_n_s_m;
                check("carriage.viscous_friction_n_s_m", viscous, &plausible::CARRIAGE_VISCOUS_FRICTION)?;
                check("carriage.coulomb_friction_n", c.coulomb_friction_n, &plausible::CARRIAGE_COULOMB_FRICTION_N)?;
            }
            if let Some(body) = &self.body {
                check("body.drag_coefficient", body.drag_coefficient, &plausible::DRAG_COEFFICIENT)?;
                check("body.frontal_area_m2", body.frontal_area_m2, &plausible::FRONTAL_AREA_M2)?;
            }
            if let Some(g) = &self.gait {
                check("gait.amplitude_deg", g.amplitude_deg, &plausible::AMPLITUDE_DEG)?;
                check("gait.frequency_hz", g.frequency_hz, &plausible::FREQUENCY_HZ)?;
                check("gait.phase_deg", g.phase_deg, &plausible::PHASE_DEG)?;
            }
            // Optimized frequencies become gait files: the same range (a non-positive one gets
            // the section's own message).
            let frequencies = match self.optimize.as_ref().map(|o| &o.frequency_hz) {
                Some(FrequencySpec::Fixed(f)) => vec![("optimize.frequency_hz", *f)],
                Some(FrequencySpec::Free { lower, upper, .. }) => {
                    vec![("optimize.frequency_hz.lower", *lower), ("optimize.frequency_hz.upper", *upper)]
                }
                None => Vec::new(),
            };
            for (key, f) in frequencies.into_iter().filter(|(_, f)| f.is_finite() && *f > 0.0) {
                check(key, f, &plausible::FREQUENCY_HZ)?;
            }
        }
        Ok(warnings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{GaitSource, Problem};

    const PAPER: &str = r#"
        [fin]
        ray_count = 2
        [ray]
        mass_kg = 0.01
        length_m = 0.12
        inertia_kg_m2 = 72e-6
        viscous_friction_nm_s_rad = 0.02
        coulomb_friction_nm = 0.001
        [membrane]
        spacing_m = 0.08
        h_min_m = 0.0
        h_max_m = 0.12
        stiffness_n_m = 360.0
        poisson_ratio = 0.5
        tension_ratio = 1.0
        [fluid]
        density_kg_m3 = 1022.0
        drag_coefficient = 2.8
    "#;

    #[test]
    fn parses_the_paper_fin() {
        let problem = Problem::from_toml_str(PAPER, "<test>", "paper").unwrap();
        // The paper's fin, except the added mass a file gets when it does not set C_a.
        let mut expected = FinParams::paper(2);
        expected.fluid.added_mass_coefficient = FluidParams::default_added_mass_coefficient();
        assert_eq!(problem.fin, expected);
        assert_eq!(expected.fluid.added_mass_coefficient, 1.0);
        let text = PAPER.replace("drag_coefficient = 2.8", "drag_coefficient = 2.8\nadded_mass_coefficient = 0.0");
        assert_eq!(Problem::from_toml_str(&text, "<test>", "paper").unwrap().fin, FinParams::paper(2));
        assert_eq!(problem.name, "paper");
        assert!(problem.gait.is_none());
    }

    #[test]
    fn unknown_keys_are_named() {
        let text = PAPER.replace("spacing_m = 0.08", "spacing_m = 0.08\nspacing = 1");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("spacing"), "{err}");
    }

    #[test]
    fn non_physical_values_name_the_key() {
        let text = PAPER.replace("spacing_m = 0.08", "spacing_m = -0.08");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("membrane.spacing_m") && err.contains("> 0"), "{err}");
        let text = PAPER.replace("tension_ratio = 1.0", "tension_ratio = 0.5");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("membrane.tension_ratio"), "{err}");
        let text = PAPER.replace("h_max_m = 0.12", "h_max_m = nan");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("membrane.h_max_m"), "{err}");
    }

    #[test]
    fn per_ray_lists_must_match_the_ray_count() {
        let text = PAPER.replace("[ray]", "[[rays]]");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("rays") && err.contains("needs 2"), "{err}");
    }

    #[test]
    fn body_section_is_read_and_checked() {
        let text = format!("{PAPER}\n[body]\ndrag_coefficient = 1.0\nfrontal_area_m2 = 0.01\n");
        let problem = Problem::from_toml_str(&text, "<test>", "paper").unwrap();
        assert_eq!(problem.body, Some(BodySection { drag_coefficient: 1.0, frontal_area_m2: 0.01 }));
        let text = text.replace("frontal_area_m2 = 0.01", "frontal_area_m2 = -0.01");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("body.frontal_area_m2"), "{err}");
    }

    #[test]
    fn default_gaits_prefer_the_optimization_start() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/");
        let load = |name: &str| Problem::from_path(format!("{dir}{name}.toml")).unwrap();
        // two_ray_efficiency has a [gait] (30°, 60°) and an [optimize] start (40°, 45°).
        let (gait, source) = load("two_ray_efficiency").default_gait().unwrap();
        assert_eq!(source, GaitSource::OptimizeStart);
        assert_eq!(gait.parameters, vec![40.0, 45.0]);
        let (gait, source) = load("two_ray_paper").default_gait().unwrap();
        assert_eq!(source, GaitSource::GaitSection);
        assert_eq!((gait.parameters.clone(), gait.frequency_hz), (vec![30.0, 60.0], 2.0));
        let mut problem = load("two_ray_paper");
        problem.gait = None;
        assert!(problem.default_gait().is_none());
    }

    #[test]
    fn gait_frequency_must_be_positive() {
        let text = format!("{PAPER}\n[gait]\namplitude_deg = 30\nfrequency_hz = 0\nphase_deg = 60\n");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("gait.frequency_hz"), "{err}");
    }

    #[test]
    fn implausible_values_are_refused_with_the_range_and_unusual_ones_warned() {
        let text = PAPER.replace("spacing_m = 0.08", "spacing_m = 1e300");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert_eq!(err, "<test>: membrane.spacing_m: 1e300 is outside the plausible range 0.00001 ≤ x ≤ 100 m");
        let text = PAPER.replace("ray_count = 2", "ray_count = 2\ngravity_m_s2 = nan");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains(": fin.gravity_m_s2: "), "{err}");
        let text = PAPER.replace("spacing_m = 0.08", "spacing_m = 80.0");
        let problem = Problem::from_toml_str(&text, "<test>", "paper").unwrap();
        assert_eq!(problem.warnings.len(), 1);
        assert!(
            problem.warnings[0].starts_with("membrane.spacing_m: 80 m is unusually large"),
            "{:?}",
            problem.warnings
        );
        assert!(Problem::from_toml_str(PAPER, "<test>", "paper").unwrap().warnings.is_empty());
        // Per-ray entries are named by index.
        let ray = PAPER.split("[membrane]").next().unwrap().split("[ray]").nth(1).unwrap();
        let rays = format!("[[rays]]{ray}[[rays]]{}", ray.replace("length_m = 0.12", "length_m = 1e9"));
        let text = PAPER.replace(&format!("[ray]{ray}"), &rays);
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(
            err.contains("rays[1].length_m: 1000000000 is outside the plausible range 0.00001 ≤ x ≤ 10 m"),
            "{err}"
        );
    }

    #[test]
    fn syntax_errors_name_duplicate_keys_and_invalid_utf8() {
        let text = format!("{PAPER}\n[fin]\nray_count = 3\n");
        let err = Problem::from_toml_str(&text, "<test>", "paper").unwrap_err().to_string();
        assert!(err.contains("duplicate key `fin`"), "{err}");
        let path = std::env::temp_dir().join(format!("finopt-utf8-{}.toml", std::process::id()));
        std::fs::write(&path, b"# \xc3\n[fin]").unwrap();
        let err = Problem::from_path(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).unwrap();
        assert!(err.ends_with("line 1, column 3: invalid UTF-8 at byte 2 (the file must be UTF-8 text)"), "{err}");
    }
}
