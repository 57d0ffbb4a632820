//! finopt-problems: problem files (TOML) describing a fin, its fluid, its carriage and a gait.
//!
//! A problem file names every quantity with its SI unit in the key (`spacing_m`, `mass_kg`,
//! `amplitude_deg`). Unknown keys are rejected (`deny_unknown_fields`), and every value is
//! checked for physical sense; errors name the key, e.g. `membrane.spacing_m: must be > 0`.
//!
//! ```toml
//! name = "two_ray_paper"
//! [fin]
//! ray_count = 2
//! [ray]                      # every ray (eq. 18); [[rays]] lists them one by one instead
//! mass_kg = 0.01
//! length_m = 0.12
//! inertia_kg_m2 = 72e-6
//! viscous_friction_nm_s_rad = 0.02
//! coulomb_friction_nm = 0.001
//! [membrane]                 # every unit (eqs. 5-9); [[membranes]] lists them one by one
//! spacing_m = 0.08
//! h_min_m = 0.0
//! h_max_m = 0.12
//! stiffness_n_m = 360.0
//! poisson_ratio = 0.5
//! tension_ratio = 1.0
//! [fluid]                    # eq. 11
//! density_kg_m3 = 1022.0
//! drag_coefficient = 2.8
//! surface_element = "exact"  # or "paper"
//! [gait]                     # optional default traveling wave (eq. 1)
//! amplitude_deg = 30.0
//! frequency_hz = 1.0
//! phase_deg = 60.0
//! ```

pub mod constraints;
pub mod gait;
pub mod nlp;
pub mod optimization;
pub mod optimize_file;

use finopt_model::{
    CarriageParams, Fin, FinParams, FluidParams, MembraneParams, ModelError, QuadratureSettings, RayParams,
    STANDARD_GRAVITY_M_S2, TravelingWave,
};
use gait::Gait;
use optimization::{Limits, Objective, OptimizationProblem};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a problem file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    /// The file could not be read.
    #[error("cannot read {path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason (kept in the message, not as a separate cause).
        reason: std::io::Error,
    },
    /// The file is not valid TOML or does not match the schema (unknown or missing key, wrong type).
    #[error("{origin}: {}", parse_location(.key.as_deref(), *.line, *.column, .reason))]
    Parse {
        /// Where the text came from (a path or `<string>`).
        origin: String,
        /// The dotted key the error is about (`rays[1].mass_kg`), when the schema names one.
        key: Option<String>,
        /// 1-based line of the error in the text.
        line: usize,
        /// 1-based column of the error in the text.
        column: usize,
        /// The parser's reason, on one line.
        reason: String,
    },
    /// A value is non-physical or inconsistent.
    #[error("{origin}: {key}: {reason}")]
    Invalid {
        /// Where the text came from.
        origin: String,
        /// The offending key, e.g. `membrane.spacing_m`.
        key: String,
        /// Why it was rejected.
        reason: String,
    },
}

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

/// The `[body]` section: the hull's drag in self-propulsion, `½ ρ C_d A q̇0|q̇0|`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodySection {
    /// Drag coefficient C_d of the body, dimensionless (≥ 0).
    pub drag_coefficient: f64,
    /// Frontal area A of the body, m² (≥ 0).
    pub frontal_area_m2: f64,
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
}

/// A validated problem: a fin ready to build, an optional default gait, limits and an optional
/// optimization.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// The problem's name.
    pub name: String,
    /// The problem's description (may be empty).
    pub description: String,
    /// The fin's parameters (validated).
    pub fin: FinParams,
    /// The default traveling wave, if the file has one.
    pub gait: Option<TravelingWave>,
    /// The body's drag in self-propulsion, if the file gives one.
    pub body: Option<BodySection>,
    /// The limits (all optional).
    pub limits: Limits,
    /// The optimization problem of the `[optimize]` section, if any.
    pub optimization: Option<OptimizationProblem>,
}

impl Problem {
    /// Reads, parses and validates a problem file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProblemError> {
        let path = path.as_ref();
        let text =
            std::fs::read_to_string(path).map_err(|reason| ProblemError::Io { path: path.to_path_buf(), reason })?;
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("problem");
        Self::from_toml_str(&text, &path.display().to_string(), stem)
    }

    /// Parses and validates problem text; `origin` names it in errors, `default_name` is used
    /// when the file has no `name`.
    pub fn from_toml_str(text: &str, origin: &str, default_name: &str) -> Result<Self, ProblemError> {
        let file: ProblemFile = parse_toml(text, origin)?;
        file.into_problem(origin, default_name)
    }

    /// Builds the model of the fin.
    pub fn build_fin(&self) -> Result<Fin, ProblemError> {
        Fin::new(self.fin.clone()).map_err(|e| model_error("", e, "problem"))
    }

    /// The objective and constraints of this problem evaluated for any gait (of any family):
    /// the `[optimize]` section's objective, M and smoothing when there is one, else mean thrust
    /// at 64 samples; the problem's limits. The gait's parameters are the variables, unbounded,
    /// and its frequency is fixed.
    pub fn evaluation_for(&self, gait: &Gait) -> Result<OptimizationProblem, ProblemError> {
        let invalid = |key: &str, reason: String| ProblemError::Invalid {
            origin: self.name.clone(),
            key: key.to_string(),
            reason,
        };
        if gait.ray_count() != self.ray_count() {
            return Err(invalid(
                "gait.ray_count",
                format!("the gait has {} rays, the fin {}", gait.ray_count(), self.ray_count()),
            ));
        }
        let (objective, samples_per_period, fin, smoothed_fin) = match &self.optimization {
            Some(o) => (o.objective, o.samples_per_period, o.fin.clone(), o.smoothed_fin.clone()),
            None => {
                let fin = Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..self.fin.clone() })
                    .map_err(|e| model_error("", e, &self.name))?;
                let smoothed = fin
                    .with_coulomb_smoothing(optimize_file::DEFAULT_COULOMB_SMOOTHING_RAD_S)
                    .map_err(|e| model_error("", e, &self.name))?;
                (Objective::MeanThrust, optimize_file::DEFAULT_SAMPLES_PER_PERIOD, fin, smoothed)
            }
        };
        let count = gait.layout.parameter_count();
        Ok(OptimizationProblem {
            name: self.name.clone(),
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
            limits: self.limits.clone(),
        })
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.fin.rays.len()
    }

    /// A copy with every membrane's spacing D set to `spacing_m` (used by sweeps).
    pub fn with_spacing_m(&self, spacing_m: f64) -> Result<Self, ProblemError> {
        let mut out = self.clone();
        for (k, membrane) in out.fin.membranes.iter_mut().enumerate() {
            membrane.spacing_m = spacing_m;
            membrane.validate(&format!("membranes[{k}]")).map_err(|e| model_error("", e, &self.name))?;
        }
        Ok(out)
    }
}

/// Where a problem's default gait comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitSource {
    /// The start point of the `[optimize]` section.
    OptimizeStart,
    /// The `[gait]` section.
    GaitSection,
}

impl GaitSource {
    /// The section's name as written in the file.
    pub fn name(self) -> &'static str {
        match self {
            Self::OptimizeStart => "optimize.start",
            Self::GaitSection => "gait",
        }
    }
}

impl Problem {
    /// The gait the problem implies when none is given: the `[optimize]` start point if the
    /// problem has that section, else its `[gait]`; None if it has neither.
    pub fn default_gait(&self) -> Option<(Gait, GaitSource)> {
        if let Some(optimization) = &self.optimization {
            return Some((optimization.gait(&optimization.start), GaitSource::OptimizeStart));
        }
        self.gait.as_ref().map(|wave| (Gait::from_traveling_wave(self.ray_count(), wave), GaitSource::GaitSection))
    }
}

/// `key: reason (line L)`, or `line L, column C: reason` when no key is known.
fn parse_location(key: Option<&str>, line: usize, column: usize, reason: &str) -> String {
    match key {
        Some(key) => format!("{key}: {reason} (line {line})"),
        None => format!("line {line}, column {column}: {reason}"),
    }
}

/// 1-based (line, column) of byte `offset` in `text`.
fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Parses TOML text into `T`; a schema error names the dotted key (from the deserializer's path),
/// a syntax error its line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T, ProblemError> {
    let parse_error = |error: &toml::de::Error, key: Option<String>| {
        let (line, column) = error.span().map_or((1, 1), |span| line_and_column(text, span.start));
        let reason = error.message().split_whitespace().collect::<Vec<_>>().join(" ");
        ProblemError::Parse { origin: origin.to_string(), key, line, column, reason }
    };
    let deserializer = toml::de::Deserializer::parse(text).map_err(|e| parse_error(&e, None))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let key = (path != ".").then_some(path);
        parse_error(e.inner(), key)
    })
}

fn model_error(prefix: &str, error: ModelError, origin: &str) -> ProblemError {
    let ModelError::InvalidParameter { key, reason } = error;
    let key = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
    ProblemError::Invalid { origin: origin.to_string(), key, reason }
}

impl ProblemFile {
    /// Validates the file and turns it into a [`Problem`].
    pub fn into_problem(self, origin: &str, default_name: &str) -> Result<Problem, ProblemError> {
        let invalid = |key: &str, reason: String| ProblemError::Invalid {
            origin: origin.to_string(),
            key: key.to_string(),
            reason,
        };
        let n = self.fin.ray_count;
        if n < 2 {
            return Err(invalid("fin.ray_count", format!("a fin needs at least 2 rays (got {n})")));
        }
        let rays: Vec<RayParams> = match (self.ray, self.rays) {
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
        let membranes: Vec<MembraneParams> = match (self.membrane, self.membranes) {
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
        Fin::new(fin.clone()).map_err(|e| model_error("", e, origin))?;
        let name = self.name.unwrap_or_else(|| default_name.to_string());
        let limits_section = self.limits.unwrap_or_default();
        let limits = optimize_file::parse_limits(origin, n, &limits_section)?;
        let optimization = match &self.optimize {
            None => None,
            Some(section) => Some(optimize_file::build_optimization(origin, &name, &fin, section, &limits_section)?),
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
        })
    }
}

fn check_finite(invalid: &impl Fn(&str, String) -> ProblemError, key: &str, value: f64) -> Result<(), ProblemError> {
    if value.is_finite() { Ok(()) } else { Err(invalid(key, format!("must be a finite number (got {value})"))) }
}

fn check_non_negative(
    invalid: &impl Fn(&str, String) -> ProblemError,
    key: &str,
    value: f64,
) -> Result<(), ProblemError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("must be a finite number ≥ 0 (got {value})")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(problem.fin, FinParams::paper(2));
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
}
