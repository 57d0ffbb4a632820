//! finopt-numerics: the numerical kernels finopt's crates share. No domain types: plain slices,
//! closures and numbers.
//!
//! - [`choice`]: values chosen by name from a fixed list (one spelling, one parse, one error).
//! - [`display`]: numbers for people, to a number of significant digits.
//! - [`quadrature`]: Gauss–Legendre rules on [−1, 1], `∫f ≈ Σ w_k f(x_k)`, exact to degree 2n − 1.
//! - [`ode`]: the Dormand–Prince 5(4) integrator with error control.
//! - [`filter`]: Butterworth low-pass (bilinear transform, pre-warped) and zero-phase filtfilt.
//! - [`differentiate`]: finite-difference derivatives of uniformly sampled signals.
//! - [`fit`]: least squares for one scale factor, `y ≈ c·x`, with R² and RMSE.
//! - [`smoothstep`](mod@smoothstep): the C² quintic ramp `10s³ − 15s⁴ + 6s⁵`.
//! - [`peaks`]: Brent's safeguarded 1-D maximizer and a bracketing root finder.

pub mod choice;
pub mod differentiate;
pub mod display;
pub mod filter;
pub mod fit;
pub mod ode;
pub mod peaks;
pub mod quadrature;
pub mod smoothstep;

pub use choice::{Choice, UnknownChoice};
pub use differentiate::{derivative, second_derivative};
pub use filter::{Butterworth, FilterError, Section};
pub use fit::{ScaleFit, fit_scale};
pub use ode::{OdeError, OdeSettings, OdeStats, integrate_dopri5};
pub use peaks::{Peak, find_root, maximize_bracketed, maximize_on};
pub use quadrature::GaussLegendre;
pub use smoothstep::smoothstep;

/// Whether a stop was asked for: `stop` is given and set (by another thread or a signal
/// handler; one relaxed atomic load, cheap enough to look at per sample).
pub fn stop_requested(stop: Option<&std::sync::atomic::AtomicBool>) -> bool {
    stop.is_some_and(|flag| flag.load(std::sync::atomic::Ordering::Relaxed))
}
