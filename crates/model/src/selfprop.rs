//! Self-propulsion (spec §4, paper Section V): the rays follow a prescribed motion and the surge
//! joint q0 is free,
//!
//! `M0 q̈0 + b0 q̇0 + kc0 sgn(q̇0) + ½ ρ C_d A_body q̇0|q̇0| = Fz(q, q̇, q̇0)`,
//!
//! where the fin's thrust Fz depends on q̇0 through the normal velocity (`p0 = q̇1 − S q̇0/D`), so
//! the fin's own drag is inside Fz. Everything on the left except the inertia is the *resistance*
//! R of the carriage and body; with Coulomb sticking (|q̇0| ≈ 0 and |Fz − b0 q̇0 − drag| ≤ kc0)
//! the static friction takes whatever value holds the carriage at rest, so always `M0 q̈0 = Fz − R`.
//!
//! The surge state is integrated by a hand-written Dormand–Prince 5(4) pair ([`integrate_dopri5`])
//! with error control, its step capped at a fraction of the gait period so the 2f thrust
//! oscillation is resolved. The integrator lands exactly on every output time and every period
//! boundary; the integrals of Fz and R are carried as extra states, so period means of speed,
//! thrust and resistance are exact to the integrator's tolerance.

use crate::ModelError;
use crate::fin::Fin;
use crate::unit::UnitState;

/// Body drag `½ ρ C_d A_body q̇0|q̇0|` of the hull carried by the fin (ρ from the fin's fluid).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyDrag {
    /// Drag coefficient C_d of the body, dimensionless.
    pub drag_coefficient: f64,
    /// Frontal area A_body of the body, m².
    pub frontal_area_m2: f64,
}

/// A fin with its surge joint free: the fin, the carriage (from [`Fin::carriage`]) and an optional
/// body drag.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfPropulsion {
    fin: Fin,
    body_drag: Option<BodyDrag>,
    /// `½ ρ C_d A_body`, kg/m (0 without body drag).
    quadratic_drag_kg_m: f64,
    /// Velocity band |q̇0| below which the Coulomb sticking law applies, m/s.
    stick_velocity_m_s: f64,
}

/// Settings of the Dormand–Prince integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdeSettings {
    /// Relative tolerance per component (default 1e-8).
    pub relative_tolerance: f64,
    /// Absolute tolerance per component (default 1e-10, in the state's units).
    pub absolute_tolerance: f64,
    /// Largest step, s (default: unbounded; [`SelfPropulsion::simulate`] sets a fraction of the period).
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

/// Settings of a self-propulsion run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfPropulsionSettings {
    /// Simulated time, s.
    pub duration_s: f64,
    /// Period T of the ray motion, s (steady-state detection and step cap).
    pub period_s: f64,
    /// Output interval, s (default in [`SelfPropulsionSettings::new`]: T/50).
    pub output_interval_s: f64,
    /// Largest integration step as a fraction of T (default 1/40: 20 steps per thrust
    /// oscillation at 2f).
    pub max_step_fraction: f64,
    /// Initial surge velocity q̇0(0), m/s (default 0: start at rest). q0(0) = 0.
    pub initial_velocity_m_s: f64,
    /// Relative change of the period-mean speed between consecutive periods below which the
    /// run counts as steady (default 1e-3).
    pub steady_tolerance: f64,
    /// Integrator tolerances (defaults of [`OdeSettings`]; `max_step_s` is overridden).
    pub ode: OdeSettings,
}

impl SelfPropulsionSettings {
    /// Defaults for a run of `duration_s` with a motion of period `period_s`.
    pub fn new(duration_s: f64, period_s: f64) -> Self {
        Self {
            duration_s,
            period_s,
            output_interval_s: period_s / 50.0,
            max_step_fraction: 1.0 / 40.0,
            initial_velocity_m_s: 0.0,
            steady_tolerance: 1e-3,
            ode: OdeSettings::default(),
        }
    }

    fn validate(&self) -> Result<(), ModelError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ModelError::invalid(key, format!("must be a finite number > 0 (got {v})")))
            }
        };
        positive("duration_s", self.duration_s)?;
        positive("period_s", self.period_s)?;
        positive("output_interval_s", self.output_interval_s)?;
        positive("max_step_fraction", self.max_step_fraction)?;
        positive("steady_tolerance", self.steady_tolerance)?;
        positive("relative_tolerance", self.ode.relative_tolerance)?;
        positive("absolute_tolerance", self.ode.absolute_tolerance)?;
        if !self.initial_velocity_m_s.is_finite() {
            return Err(ModelError::invalid("initial_velocity_m_s", "must be a finite number"));
        }
        Ok(())
    }
}

/// One output sample of a self-propulsion run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SelfPropulsionSample {
    /// Time t, s.
    pub time_s: f64,
    /// Surge position q0, m.
    pub position_m: f64,
    /// Surge velocity q̇0, m/s.
    pub velocity_m_s: f64,
    /// Fin thrust Fz, N (includes the fin's own drag through q̇0).
    pub thrust_n: f64,
    /// Resistance R = b0 q̇0 + kc0 sgn(q̇0) (or static friction) + body drag, N.
    pub resistance_n: f64,
}

/// Means over one whole period `[start, start + T]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PeriodMean {
    /// Start of the period, s.
    pub start_s: f64,
    /// Mean surge velocity, m/s.
    pub speed_m_s: f64,
    /// Mean thrust Fz, N.
    pub thrust_n: f64,
    /// Mean resistance R, N.
    pub resistance_n: f64,
}

/// The steady state of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SteadyState {
    /// Mean surge speed over the steady periods, m/s.
    pub speed_m_s: f64,
    /// Mean thrust over the steady periods, N.
    pub thrust_n: f64,
    /// Mean resistance over the steady periods, N.
    pub resistance_n: f64,
    /// Start of the averaging window, s.
    pub window_start_s: f64,
    /// Number of whole periods averaged.
    pub periods: usize,
    /// True if the period-mean speed settled within the tolerance; false if the window is just
    /// the last 20 % of the run.
    pub converged: bool,
    /// Time at which the period-mean speed first reaches 95 % of the steady speed (linear
    /// interpolation between period midpoints, starting from (0, q̇0(0))); `None` if never.
    pub time_to_95_s: Option<f64>,
}

/// Result of [`SelfPropulsion::simulate`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SelfPropulsionRun {
    /// Samples every output interval, from t = 0 to the end (the last one at `duration_s`).
    pub samples: Vec<SelfPropulsionSample>,
    /// Means over every whole period.
    pub periods: Vec<PeriodMean>,
    /// The steady state (speed, thrust, time to 95 %).
    pub steady: SteadyState,
    /// Integrator counters.
    pub stats: OdeStats,
}

impl SelfPropulsionRun {
    /// Distance travelled, q0 at the end, m.
    pub fn distance_m(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.position_m)
    }
}

impl SelfPropulsion {
    /// A fin with its carriage free and an optional body drag.
    pub fn new(fin: Fin, body_drag: Option<BodyDrag>) -> Result<Self, ModelError> {
        let mut quadratic = 0.0;
        if let Some(drag) = body_drag {
            for (key, v) in [("body_drag_coefficient", drag.drag_coefficient), ("body_area_m2", drag.frontal_area_m2)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(ModelError::invalid(key, format!("must be a finite number ≥ 0 (got {v})")));
                }
            }
            let density = fin.units()[0].fluid().density_kg_m3;
            quadratic = 0.5 * density * drag.drag_coefficient * drag.frontal_area_m2;
        }
        Ok(Self { fin, body_drag, quadratic_drag_kg_m: quadratic, stick_velocity_m_s: 1e-9 })
    }

    /// The fin.
    pub fn fin(&self) -> &Fin {
        &self.fin
    }

    /// The body drag, if any.
    pub fn body_drag(&self) -> Option<BodyDrag> {
        self.body_drag
    }

    /// Fin thrust Fz (N) for ray angles and rates and the surge velocity q̇0.
    pub fn thrust_n(&self, angles_rad: &[f64], rates_rad_s: &[f64], surge_velocity_m_s: f64) -> f64 {
        let n = self.fin.ray_count();
        assert!(angles_rad.len() == n && rates_rad_s.len() == n, "one angle and rate per ray ({n})");
        self.fin
            .units()
            .iter()
            .enumerate()
            .map(|(k, unit)| {
                let state = UnitState {
                    surge_velocity_m_s,
                    angles_rad: [angles_rad[k], angles_rad[k + 1]],
                    rates_rad_s: [rates_rad_s[k], rates_rad_s[k + 1]],
                };
                unit.forces(&state).force_n[2]
            })
            .sum()
    }

    /// Surge acceleration q̈0 and resistance R for thrust `thrust_n` at velocity `v`
    /// (Karnopp stick law in |v| ≤ stick band).
    fn surge_acceleration(&self, thrust_n: f64, v: f64) -> (f64, f64) {
        let carriage = self.fin.carriage();
        let smooth = carriage.viscous_friction_n_s_m * v + self.quadratic_drag_kg_m * v * v.abs();
        let kc = carriage.coulomb_friction_n;
        let mass = carriage.mass_kg;
        if v.abs() <= self.stick_velocity_m_s {
            let driving = thrust_n - smooth;
            if driving.abs() <= kc {
                // Stuck: static friction balances the drive.
                return (0.0, thrust_n);
            }
            let resistance = smooth + kc * driving.signum();
            return ((thrust_n - resistance) / mass, resistance);
        }
        let resistance = smooth + kc * v.signum();
        ((thrust_n - resistance) / mass, resistance)
    }

    /// Integrates the surge state from rest at q0 = 0 (or `initial_velocity_m_s`) for
    /// `duration_s`, the rays following `ray_motion(t, angles, rates)`, which writes the ray
    /// angles (rad) and rates (rad/s) at time t into the two slices (one entry per ray).
    pub fn simulate(
        &self,
        mut ray_motion: impl FnMut(f64, &mut [f64], &mut [f64]),
        settings: &SelfPropulsionSettings,
    ) -> Result<SelfPropulsionRun, ModelError> {
        settings.validate()?;
        let n = self.fin.ray_count();
        let mut angles = vec![0.0; n];
        let mut rates = vec![0.0; n];
        let period = settings.period_s;
        let end = settings.duration_s;
        // Stop times: every output time and every period boundary, merged.
        let resolution = 1e-9 * period.min(settings.output_interval_s);
        let mut stops = Vec::new();
        let mut is_boundary = Vec::new();
        {
            let (mut i, mut j) = (1usize, 1usize);
            loop {
                let out = (i as f64 * settings.output_interval_s).min(end);
                let boundary = j as f64 * period;
                if boundary <= end + resolution && boundary <= out + resolution {
                    let coincide = (boundary - out).abs() <= resolution;
                    stops.push(boundary.min(end));
                    is_boundary.push((true, coincide));
                    j += 1;
                    if coincide {
                        i += 1;
                    }
                } else {
                    stops.push(out);
                    is_boundary.push((false, true));
                    i += 1;
                }
                if *stops.last().unwrap() >= end - resolution {
                    *stops.last_mut().unwrap() = end;
                    is_boundary.last_mut().unwrap().1 = true;
                    break;
                }
            }
        }
        // State: [q0, q̇0, ∫Fz dt, ∫R dt].
        let mut evaluate = |t: f64, y: &[f64; 4], angles: &mut [f64], rates: &mut [f64]| {
            ray_motion(t, angles, rates);
            let thrust = self.thrust_n(angles, rates, y[1]);
            let (acceleration, resistance) = self.surge_acceleration(thrust, y[1]);
            (thrust, acceleration, resistance)
        };
        let y0 = [0.0, settings.initial_velocity_m_s, 0.0, 0.0];
        let (thrust0, _, resistance0) = evaluate(0.0, &y0, &mut angles, &mut rates);
        let mut samples = vec![SelfPropulsionSample {
            time_s: 0.0,
            position_m: 0.0,
            velocity_m_s: y0[1],
            thrust_n: thrust0,
            resistance_n: resistance0,
        }];
        let mut periods = Vec::new();
        let mut last_boundary = (0.0, y0);
        let mut stop_index = 0usize;
        let ode = OdeSettings { max_step_s: period * settings.max_step_fraction, ..settings.ode };
        let mut angles_stop = vec![0.0; n];
        let mut rates_stop = vec![0.0; n];
        let mut output =
            |t: f64, y: &[f64; 4], samples: &mut Vec<SelfPropulsionSample>, periods: &mut Vec<PeriodMean>| {
                let (boundary, sample) = is_boundary[stop_index];
                stop_index += 1;
                if boundary {
                    let (t_prev, y_prev) = last_boundary;
                    let span = t - t_prev;
                    periods.push(PeriodMean {
                        start_s: t_prev,
                        speed_m_s: (y[0] - y_prev[0]) / span,
                        thrust_n: (y[2] - y_prev[2]) / span,
                        resistance_n: (y[3] - y_prev[3]) / span,
                    });
                    last_boundary = (t, *y);
                }
                if sample {
                    samples.push(SelfPropulsionSample {
                        time_s: t,
                        position_m: y[0],
                        velocity_m_s: y[1],
                        ..Default::default()
                    });
                }
            };
        let stats = {
            let rhs = |t: f64, y: &[f64; 4]| {
                let (thrust, acceleration, resistance) = evaluate(t, y, &mut angles, &mut rates);
                [y[1], acceleration, thrust, resistance]
            };
            integrate_dopri5(rhs, 0.0, y0, &stops, &ode, |t, y| output(t, y, &mut samples, &mut periods))
        }
        .map_err(|e| ModelError::invalid("self-propulsion", e.to_string()))?;
        // Thrust and resistance at the samples (one extra evaluation each).
        for sample in samples.iter_mut().skip(1) {
            ray_motion(sample.time_s, &mut angles_stop, &mut rates_stop);
            sample.thrust_n = self.thrust_n(&angles_stop, &rates_stop, sample.velocity_m_s);
            sample.resistance_n = self.surge_acceleration(sample.thrust_n, sample.velocity_m_s).1;
        }
        let steady = steady_state(&periods, period, end, settings.initial_velocity_m_s, settings.steady_tolerance);
        Ok(SelfPropulsionRun { samples, periods, steady, stats })
    }
}

/// Steady state from the period means (see [`SteadyState`]).
fn steady_state(periods: &[PeriodMean], period_s: f64, duration_s: f64, v0: f64, tolerance: f64) -> SteadyState {
    if periods.is_empty() {
        return SteadyState::default();
    }
    let settled =
        |a: f64, b: f64| (a - b).abs() <= tolerance * a.abs().max(b.abs()).max(1e-12) || (a == 0.0 && b == 0.0);
    // First period from which every later consecutive change is within the tolerance.
    let mut first = periods.len();
    let mut converged = false;
    if periods.len() >= 2 {
        let mut k = periods.len() - 1;
        while k >= 1 && settled(periods[k].speed_m_s, periods[k - 1].speed_m_s) {
            k -= 1;
        }
        if k < periods.len() - 1 {
            converged = true;
            first = k + 1;
        }
    }
    if !converged {
        let window_start = 0.8 * duration_s;
        first = periods.iter().position(|p| p.start_s >= window_start - 1e-9 * period_s).unwrap_or(periods.len());
        first = first.min(periods.len() - 1);
    }
    let window = &periods[first..];
    let count = window.len() as f64;
    let speed = window.iter().map(|p| p.speed_m_s).sum::<f64>() / count;
    let thrust = window.iter().map(|p| p.thrust_n).sum::<f64>() / count;
    let resistance = window.iter().map(|p| p.resistance_n).sum::<f64>() / count;
    let mut time_to_95 = None;
    let target = 0.95 * speed;
    let reached = |v: f64| if speed >= 0.0 { v >= target } else { v <= target };
    if speed != 0.0 {
        if reached(v0) {
            time_to_95 = Some(0.0);
        } else {
            let (mut t_prev, mut v_prev) = (0.0, v0);
            for p in periods {
                let t_mid = p.start_s + 0.5 * period_s;
                if reached(p.speed_m_s) {
                    let w = (target - v_prev) / (p.speed_m_s - v_prev);
                    time_to_95 = Some(t_prev + w * (t_mid - t_prev));
                    break;
                }
                (t_prev, v_prev) = (t_mid, p.speed_m_s);
            }
        }
    }
    SteadyState {
        speed_m_s: speed,
        thrust_n: thrust,
        resistance_n: resistance,
        window_start_s: window[0].start_s,
        periods: window.len(),
        converged,
        time_to_95_s: time_to_95,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fin::FinParams;
    use crate::kinematics::TravelingWave;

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

    fn rig_fin(viscous: f64, coulomb: f64) -> Fin {
        let mut params = FinParams::paper(2);
        params.carriage.mass_kg = 2.42;
        params.carriage.viscous_friction_n_s_m = viscous;
        params.carriage.coulomb_friction_n = coulomb;
        Fin::new(params).unwrap()
    }

    fn run(setup: &SelfPropulsion, wave: TravelingWave, duration_s: f64) -> SelfPropulsionRun {
        let settings = SelfPropulsionSettings::new(duration_s, wave.period_s());
        setup
            .simulate(
                |t, angles, rates| {
                    for i in 0..angles.len() {
                        let m = wave.ray_motion(i, t);
                        angles[i] = m.angle_rad;
                        rates[i] = m.rate_rad_s;
                    }
                },
                &settings,
            )
            .unwrap()
    }

    #[test]
    fn steady_state_momentum_balance() {
        let wave = TravelingWave::from_degrees(30.0, 1.6, 60.0);
        for (fin, drag) in [
            (rig_fin(5.0, 0.0), None),
            (rig_fin(0.0, 0.0), Some(BodyDrag { drag_coefficient: 1.0, frontal_area_m2: 0.01 })),
            (rig_fin(0.5, 0.02), Some(BodyDrag { drag_coefficient: 1.0, frontal_area_m2: 0.01 })),
        ] {
            let setup = SelfPropulsion::new(fin, drag).unwrap();
            let result = run(&setup, wave, 30.0);
            let steady = result.steady;
            assert!(steady.converged, "{steady:?}");
            assert!(steady.speed_m_s > 0.0, "{steady:?}");
            assert!(steady.thrust_n > 0.0, "{steady:?}");
            let imbalance = (steady.thrust_n - steady.resistance_n).abs() / steady.thrust_n;
            assert!(imbalance < 1e-3, "imbalance {imbalance}: {steady:?}");
            // Period means agree with the samples' trapezoid averages.
            let last = result.periods.last().unwrap();
            let inside: Vec<_> = result.samples.iter().filter(|s| s.time_s >= last.start_s - 1e-9).collect();
            let mut trapezoid = 0.0;
            for w in inside.windows(2) {
                trapezoid += 0.5 * (w[0].velocity_m_s + w[1].velocity_m_s) * (w[1].time_s - w[0].time_s);
            }
            let span = inside.last().unwrap().time_s - inside[0].time_s;
            assert!((trapezoid / span - last.speed_m_s).abs() < 1e-3 * last.speed_m_s);
            let t95 = steady.time_to_95_s.unwrap();
            assert!(t95 > 0.0 && t95 < 30.0);
        }
    }

    #[test]
    fn zero_thrust_stays_at_rest_with_coulomb_friction() {
        let setup = SelfPropulsion::new(rig_fin(0.0, 0.05), None).unwrap();
        // Rays at rest: no thrust at all.
        let resting = run(&setup, TravelingWave::from_degrees(0.0, 1.0, 60.0), 3.0);
        assert!(resting.samples.iter().all(|s| s.position_m == 0.0 && s.velocity_m_s == 0.0));
        // A small gait whose thrust never exceeds kc0: static friction holds the carriage.
        let wave = TravelingWave::from_degrees(3.0, 0.5, 60.0);
        let tiny = run(&setup, wave, 3.0);
        let peak = tiny.samples.iter().map(|s| s.thrust_n.abs()).fold(0.0, f64::max);
        assert!(peak > 0.0 && peak < 0.05, "peak thrust {peak}");
        assert!(tiny.samples.iter().all(|s| s.position_m == 0.0 && s.velocity_m_s == 0.0));
        assert!(tiny.samples.iter().all(|s| s.resistance_n == s.thrust_n));
    }

    #[test]
    fn mean_speed_grows_with_frequency() {
        let setup = SelfPropulsion::new(rig_fin(5.0, 0.0), None).unwrap();
        let mut previous = 0.0;
        for f in [0.4, 0.8, 1.2, 1.6] {
            let speed = run(&setup, TravelingWave::from_degrees(30.0, f, 60.0), 15.0).steady.speed_m_s;
            assert!(speed > previous, "f = {f}: {speed} ≤ {previous}");
            previous = speed;
        }
    }
}
