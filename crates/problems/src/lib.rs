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

// Three concerns, one folder each: reading problem files, the period evaluation, and the
// interface solvers see. Every module is also reachable at the crate's root
// (`finopt_problems::optimization`, …).
pub mod eval;
pub mod gait;
pub mod input;
pub mod nlp;
pub mod report;

pub use eval::{constraints, contained, continuous, hessian, optimization, pattern};
pub use input::{error, file, memory, optimize_file, plausible, problem, provenance, template};
pub use nlp::sparse;

/// Optima computed independently of finopt (test data, kept with the integration tests).
#[cfg(test)]
#[path = "../tests/common/reference.rs"]
pub(crate) mod reference;

pub use error::{ProblemError, parse_toml};
pub use file::ProblemFile;
pub use problem::{BodySection, GaitSource, Problem};
