//! The solvers, one file each, and [`SolverKind`], which names them.

pub mod grid;
pub mod hessian;
pub mod lbfgs_al;
pub mod nelder_mead;
pub mod pso;
pub mod sqp;

use crate::Solver;
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// One of the solvers, by the name the CLI and the result files spell (`sqp`, `lbfgs-al`,
/// `nelder-mead`, `pso`, `grid`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SolverKind {
    /// Gradient-based SQP with clarabel QPs, the best for torque-limited problems.
    Sqp,
    /// L-BFGS-B inside an augmented Lagrangian.
    LbfgsAl,
    /// Nelder–Mead with an exact penalty and restarts.
    NelderMead,
    /// Particle swarm with Deb's feasibility rules.
    Pso,
    /// Exhaustive grid search with zoom refinement (≤ 4 variables).
    Grid,
}

impl SolverKind {
    /// Every solver, in the order the CLI lists them.
    pub const ALL: [SolverKind; 5] = [Self::Sqp, Self::LbfgsAl, Self::NelderMead, Self::Pso, Self::Grid];

    /// The name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Sqp => "sqp",
            Self::LbfgsAl => "lbfgs-al",
            Self::NelderMead => "nelder-mead",
            Self::Pso => "pso",
            Self::Grid => "grid",
        }
    }

    /// The solver with its default settings.
    pub fn solver(self) -> Box<dyn Solver> {
        match self {
            Self::Sqp => Box::new(sqp::Sqp::default()),
            Self::LbfgsAl => Box::new(lbfgs_al::LbfgsAugmentedLagrangian::default()),
            Self::NelderMead => Box::new(nelder_mead::NelderMead::default()),
            Self::Pso => Box::new(pso::ParticleSwarm::default()),
            Self::Grid => Box::new(grid::GridSearch::default()),
        }
    }

    /// The solver with the settings a problem file gives (`[optimize.sqp]` for sqp), the defaults
    /// for the rest.
    pub fn solver_with(self, options: &finopt_problems::optimization::SolverOptions) -> Box<dyn Solver> {
        match self {
            Self::Sqp => {
                let defaults = sqp::SqpSettings::default();
                Box::new(sqp::Sqp::new(sqp::SqpSettings {
                    max_iterations: options.sqp_max_iterations.unwrap_or(defaults.max_iterations),
                    exact_hessian_after: options
                        .sqp_exact_hessian_after
                        .map(Some)
                        .unwrap_or(defaults.exact_hessian_after),
                    ..defaults
                }))
            }
            other => other.solver(),
        }
    }

    /// Whether the solver is a local method (sqp, lbfgs-al): cheap to restart from several points.
    pub fn is_local(self) -> bool {
        matches!(self, Self::Sqp | Self::LbfgsAl)
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A solver name that is none of [`SolverKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown solver {name:?} (expected one of {})", SolverKind::ALL.map(SolverKind::name).join(", "))]
pub struct UnknownSolver {
    /// The name given.
    pub name: String,
}

impl FromStr for SolverKind {
    type Err = UnknownSolver;

    fn from_str(name: &str) -> Result<Self, UnknownSolver> {
        <Self as finopt_numerics::Choice>::from_name(name).map_err(|_| UnknownSolver { name: name.into() })
    }
}

impl finopt_numerics::Choice for SolverKind {
    const ALL: &'static [Self] = &Self::ALL;

    fn name(self) -> &'static str {
        Self::name(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for kind in SolverKind::ALL {
            assert_eq!(kind.name().parse::<SolverKind>(), Ok(kind));
            assert_eq!(kind.solver().name(), kind.name());
            assert_eq!(serde_json::to_value(kind).unwrap(), kind.name());
        }
        let error = "magic".parse::<SolverKind>().unwrap_err().to_string();
        assert_eq!(error, r#"unknown solver "magic" (expected one of sqp, lbfgs-al, nelder-mead, pso, grid)"#);
    }
}
