//! The period evaluation: objectives, the named constraint list and its rows ([`constraints`]),
//! the evaluation of a problem over one period with exact sparse derivatives
//! ([`optimization`], [`pattern`]), the limits at every instant ([`continuous`]), the Lagrangian's
//! exact Hessian ([`hessian`]) and the smaller families a family contains ([`contained`]).

pub mod constraints;
pub mod contained;
pub mod continuous;
pub mod demand;
pub mod hessian;
pub mod optimization;
pub mod pattern;
