//! A validated problem: the fin, its default gait, limits and optimization.

use crate::error::{ProblemError, model_error};
use crate::gait::Gait;
use crate::optimization::{Limits, Objective, OptimizationProblem};
use crate::optimize_file;
use finopt_model::{Fin, FinParams, TravelingWave};
use serde::Deserialize;

/// The `[body]` section: the hull's drag in self-propulsion, `½ ρ C_d A q̇0|q̇0|`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodySection {
    /// Drag coefficient C_d of the body, dimensionless (≥ 0).
    pub drag_coefficient: f64,
    /// Frontal area A of the body, m² (≥ 0).
    pub frontal_area_m2: f64,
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
    /// Values accepted but unusual for a fin (likely unit typos), as `key: why` lines.
    pub warnings: Vec<String>,
}

impl Problem {
    /// Builds the model of the fin.
    pub fn build_fin(&self) -> Result<Fin, ProblemError> {
        Fin::new(self.fin.clone()).map_err(|e| model_error("", e, "problem"))
    }

    /// The fin with the true Coulomb sign `k_c sgn(q̇)` whatever the file's smoothing: the model
    /// every reported number, export and verification uses.
    pub fn true_sign_fin(&self) -> Result<Fin, ProblemError> {
        Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..self.fin.clone() })
            .map_err(|e| model_error("", e, &self.name))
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
                let fin = self.true_sign_fin()?;
                let smoothed = fin
                    .with_coulomb_smoothing(optimize_file::DEFAULT_COULOMB_SMOOTHING_RAD_S)
                    .map_err(|e| model_error("", e, &self.name))?;
                (Objective::MeanThrust, optimize_file::DEFAULT_SAMPLES_PER_PERIOD, fin, smoothed)
            }
        };
        Ok(OptimizationProblem::of_gait(
            &self.name,
            fin,
            smoothed_fin,
            gait,
            samples_per_period,
            objective,
            self.limits.clone(),
        ))
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.fin.rays.len()
    }

    /// The same problem without added mass (C_a = 0): the paper's model, which the
    /// independently computed optima in the tests (`tests/common/reference.rs`) solve.
    pub fn without_added_mass(&self) -> Self {
        let mut out = self.clone();
        out.fin.fluid.added_mass_coefficient = 0.0;
        out.optimization = self.optimization.as_ref().map(OptimizationProblem::without_added_mass);
        out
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
