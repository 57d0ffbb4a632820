//! finopt-rig: playing a fin motion through the model and reporting on it.
//!
//! - [`simulation`]: the clamped inverse dynamics `τ = L + Γ + Φ` (eq. 17, surge joint fixed)
//!   sampled over whole periods at `t_j = j/(M f)`, and its means and peaks.
//! - [`selfprop`]: the surge joint free (Section V), `M0 q̈0 = Fz − R`, integrated from rest.
//! - [`replay`]: a measured run filtered, differentiated and replayed through the model, with the
//!   least-squares drag coefficient (thrust is linear in C_n).
//! - [`export`]: a servo joint table with C² ramps, exact rates, predicted torques and thrust,
//!   every row checked against the problem's limits.

pub mod export;
pub mod replay;
pub mod selfprop;
pub mod simulation;
