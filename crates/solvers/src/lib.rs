//! finopt-solvers: gait optimizers (argmin- and clarabel-based), rayon sweeps and the
//! benchmark harness.
//!
//! This crate is a placeholder until the solvers issue lands: it re-exports the problem
//! crate so that the dependency direction model <- problems <- solvers <- CLI is fixed now.

pub use finopt_problems as problems;
