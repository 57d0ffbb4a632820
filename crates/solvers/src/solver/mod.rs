//! The solvers, one file each, and a registry by name.

pub mod grid;
pub mod lbfgs_al;
pub mod nelder_mead;
pub mod pso;
pub mod sqp;

use crate::Solver;

/// Names of every solver, as the CLI spells them.
pub const SOLVER_NAMES: [&str; 5] = ["sqp", "lbfgs-al", "nelder-mead", "pso", "grid"];

/// The solver called `name` with its default settings, or None.
pub fn by_name(name: &str) -> Option<Box<dyn Solver>> {
    match name {
        "sqp" => Some(Box::new(sqp::Sqp::default())),
        "lbfgs-al" => Some(Box::new(lbfgs_al::LbfgsAugmentedLagrangian::default())),
        "nelder-mead" => Some(Box::new(nelder_mead::NelderMead::default())),
        "pso" => Some(Box::new(pso::ParticleSwarm::default())),
        "grid" => Some(Box::new(grid::GridSearch::default())),
        _ => None,
    }
}
