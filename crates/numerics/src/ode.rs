//! An explicit Runge–Kutta integrator with error control: the Dormand–Prince 5(4) pair
//! (Hairer, Nørsett & Wanner, Solving ODEs I, Table 5.2), first-same-as-last, 5th-order solution,
//! embedded 4th-order error estimate.
//!
//! Error control: the scaled RMS norm `‖e_i / (atol + rtol max(|y_i|, |y_new_i|))‖` must be ≤ 1;
//! the next step is `h · min(5, max(0.2, 0.9 err^(−1/5)))`.

/// Settings of the Dormand–Prince integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdeSettings {
    /// Relative tolerance per component (default 1e-8).
    pub relative_tolerance: f64,
    /// Absolute tolerance per component (default 1e-10, in the state's units).
    pub absolute_tolerance: f64,
    /// Largest step, s (default: unbounded; self-propulsion runs set a fraction of the period).
    pub max_step_s: f64,
    /// First trial step, s (default 1e-4; the controller adapts it).
    pub initial_step_s: f64,
    /// Give up after this many steps, accepted or rejected (default 10 000 000).
    pub max_steps: usize,
}

impl Default for OdeSettings {
    fn default() -> Self {
        Self {
            relative_tolerance: 1e-8,
            absolute_tolerance: 1e-10,
            max_step_s: f64::INFINITY,
            initial_step_s: 1e-4,
            max_steps: 10_000_000,
        }
    }
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OdeStats {
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
    /// Right-hand-side evaluations.
    pub evaluations: usize,
}

/// Why an integration failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The step size fell below the floating-point resolution of t.
    #[error("step size underflow at t = {time_s} s (stiff or discontinuous right-hand side)")]
    StepUnderflow {
        /// Where it happened, s.
        time_s: f64,
    },
    /// More than `max_steps` steps.
    #[error("more than {max_steps} steps before t = {time_s} s")]
    TooManySteps {
        /// The limit.
        max_steps: usize,
        /// Where it was reached, s.
        time_s: f64,
    },
    /// The right-hand side produced a non-finite value.
    #[error("non-finite state at t = {time_s} s")]
    NonFinite {
        /// Where it happened, s.
        time_s: f64,
    },
}

// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, Solving ODEs I, Table 5.2).
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
/// 5th-order weights (= last row of A, FSAL).
const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
/// Embedded 4th-order weights.
const B4: [f64; 7] =
    [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];

/// Integrates `y' = f(t, y)` from `(t0, y0)` with Dormand–Prince 5(4), landing exactly on every
/// time of `stop_times` (sorted, all > t0; the last one is the end) and calling `on_stop(t, y)`
/// there.
///
/// Error control: the scaled RMS norm `‖e_i / (atol + rtol max(|y_i|, |y_new_i|))‖` must be ≤ 1;
/// the next step is `h · min(5, max(0.2, 0.9 err^(−1/5)))`, capped by `max_step_s`. Landing on a
/// stop time shortens one step without shrinking the controller's proposal.
pub fn integrate_dopri5<const N: usize>(
    mut f: impl FnMut(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    y0: [f64; N],
    stop_times: &[f64],
    settings: &OdeSettings,
    mut on_stop: impl FnMut(f64, &[f64; N]),
) -> Result<OdeStats, OdeError> {
    let mut stats = OdeStats::default();
    let mut t = t0;
    let mut y = y0;
    let mut k = [[0.0; N]; 7];
    k[0] = f(t, &y);
    stats.evaluations += 1;
    let mut h = settings.initial_step_s.min(settings.max_step_s);
    for &stop in stop_times {
        while t < stop {
            if stats.accepted_steps + stats.rejected_steps >= settings.max_steps {
                return Err(OdeError::TooManySteps { max_steps: settings.max_steps, time_s: t });
            }
            let remaining = stop - t;
            // Take the remaining interval when it is within a hair of the proposal.
            let landing = remaining <= h * (1.0 + 1e-9);
            let step = if landing { remaining } else { h };
            if step <= f64::EPSILON * t.abs().max(1.0) * 4.0 && !landing {
                return Err(OdeError::StepUnderflow { time_s: t });
            }
            for s in 1..7 {
                let mut ys = y;
                for i in 0..N {
                    let mut acc = 0.0;
                    for j in 0..s {
                        acc += A[s][j] * k[j][i];
                    }
                    ys[i] += step * acc;
                }
                k[s] = f(t + C[s] * step, &ys);
            }
            stats.evaluations += 6;
            let mut y_new = y;
            let mut err_sq = 0.0;
            for i in 0..N {
                let mut high = 0.0;
                let mut low = 0.0;
                for s in 0..7 {
                    high += B5[s] * k[s][i];
                    low += B4[s] * k[s][i];
                }
                y_new[i] += step * high;
                let scale = settings.absolute_tolerance + settings.relative_tolerance * y[i].abs().max(y_new[i].abs());
                let e = step * (high - low) / scale;
                err_sq += e * e;
            }
            let err = (err_sq / N as f64).sqrt();
            if !err.is_finite() || y_new.iter().any(|v| !v.is_finite()) {
                if step <= f64::EPSILON * t.abs().max(1.0) * 4.0 {
                    return Err(OdeError::NonFinite { time_s: t });
                }
                stats.rejected_steps += 1;
                h = step * 0.2;
                continue;
            }
            let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
            if err <= 1.0 {
                stats.accepted_steps += 1;
                t = if landing { stop } else { t + step };
                y = y_new;
                k[0] = k[6];
                // A landing step is often short: do not let it shrink the proposal.
                let proposal = step * factor;
                h = if landing { h.max(proposal) } else { proposal };
            } else {
                stats.rejected_steps += 1;
                h = step * factor.min(1.0);
                if h <= f64::EPSILON * t.abs().max(1.0) * 4.0 {
                    return Err(OdeError::StepUnderflow { time_s: t });
                }
            }
            h = h.min(settings.max_step_s);
        }
        on_stop(t, &y);
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dopri5_linear_drag_constant_force() {
        let (force, b, mass) = (3.0, 5.0, 2.42);
        let times: Vec<f64> = (1..=40).map(|i| i as f64 * 0.1).collect();
        let settings = OdeSettings { relative_tolerance: 1e-9, absolute_tolerance: 1e-12, ..Default::default() };
        let mut worst = 0.0f64;
        let stats = integrate_dopri5(
            |_, y: &[f64; 2]| [y[1], (force - b * y[1]) / mass],
            0.0,
            [0.0, 0.0],
            &times,
            &settings,
            |t, y| {
                let tau = mass / b;
                let v = force / b * (1.0 - (-t / tau).exp());
                let x = force / b * (t - tau * (1.0 - (-t / tau).exp()));
                worst = worst.max((y[1] - v).abs() / (force / b)).max((y[0] - x).abs() / x.max(1.0));
            },
        )
        .unwrap();
        assert!(worst < 1e-8, "worst error {worst}");
        assert!(stats.accepted_steps > 10);
    }

    #[test]
    fn dopri5_quadratic_drag_constant_force() {
        let (force, k, mass) = (2.0, 5.11, 2.42);
        let times: Vec<f64> = (1..=100).map(|i| i as f64 * 0.05).collect();
        for rtol in [1e-6, 1e-9] {
            let settings =
                OdeSettings { relative_tolerance: rtol, absolute_tolerance: rtol * 1e-2, ..Default::default() };
            let mut worst = 0.0f64;
            integrate_dopri5(
                |_, y: &[f64; 1]| [(force - k * y[0] * y[0].abs()) / mass],
                0.0,
                [0.0],
                &times,
                &settings,
                |t, y| {
                    let v = (force / k).sqrt() * (t * (force * k).sqrt() / mass).tanh();
                    worst = worst.max((y[0] - v).abs() / (force / k).sqrt());
                },
            )
            .unwrap();
            assert!(worst < 20.0 * rtol, "rtol {rtol}: worst error {worst}");
        }
    }

    #[test]
    fn dopri5_stops_exactly_on_requested_times() {
        let times = [0.013, 0.5, 0.5000001, 2.0];
        let mut seen = Vec::new();
        integrate_dopri5(
            |_, y: &[f64; 1]| [-y[0]],
            0.0,
            [1.0],
            &times,
            &OdeSettings::default(),
            |t, y| seen.push((t, y[0])),
        )
        .unwrap();
        assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), times);
        for (t, y) in seen {
            assert!((y - (-t).exp()).abs() < 1e-9);
        }
    }
}
