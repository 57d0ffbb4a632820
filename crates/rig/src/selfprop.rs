//! Self-propulsion runs (paper Section V): the surge joint free, the rays following a prescribed
//! motion, the surge state integrated over time from rest.
//!
//! The right-hand side is the model's [`SelfPropulsion`]: `M0 q̈0 = Fz(q, q̇, q̇0) − R(q̇0)`, with the
//! Coulomb stick law. The state `[q0, q̇0, ∫Fz dt, ∫R dt]` is integrated by Dormand–Prince 5(4)
//! ([`integrate_dopri5`]) with error control, its step capped at a fraction of the gait period so
//! the 2f thrust oscillation is resolved. The integrator lands exactly on every output time and
//! every period boundary; the integrals of Fz and R are carried as extra states, so period means
//! of speed, thrust and resistance are exact to the integrator's tolerance.

use crate::gait_choice::describe;
use finopt_model::ModelError;
use finopt_model::surge::{BodyDrag, SelfPropulsion};
use finopt_numerics::{OdeSettings, OdeStats, integrate_dopri5};
use finopt_problems::gait::{Gait, GaitDocument};
use serde::Serialize;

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
            crate::check_positive(v).map_err(|reason| ModelError::InvalidParameter { key: key.to_string(), reason })
        };
        positive("duration_s", self.duration_s)?;
        positive("period_s", self.period_s)?;
        positive("output_interval_s", self.output_interval_s)?;
        positive("max_step_fraction", self.max_step_fraction)?;
        positive("steady_tolerance", self.steady_tolerance)?;
        positive("relative_tolerance", self.ode.relative_tolerance)?;
        positive("absolute_tolerance", self.ode.absolute_tolerance)?;
        if !self.initial_velocity_m_s.is_finite() {
            return Err(ModelError::InvalidParameter {
                key: "initial_velocity_m_s".into(),
                reason: "must be a finite number".into(),
            });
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

/// Result of [`simulate`].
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

/// Integrates the surge state of `surge` from rest at q0 = 0 (or `initial_velocity_m_s`) for
/// `duration_s`, the rays following `ray_motion(t, angles, rates, accelerations)`, which writes
/// the ray angles (rad), rates (rad/s) and accelerations (rad/s², for the added mass) at time t
/// into the three slices (one entry per ray).
pub fn simulate(
    surge: &SelfPropulsion,
    mut ray_motion: impl FnMut(f64, &mut [f64], &mut [f64], &mut [f64]),
    settings: &SelfPropulsionSettings,
) -> Result<SelfPropulsionRun, ModelError> {
    settings.validate()?;
    let n = surge.fin().ray_count();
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
    let mut evaluate = |t: f64, y: &[f64; 4], motion: &mut [Vec<f64>; 3]| {
        let [angles, rates, accelerations] = motion;
        ray_motion(t, angles, rates, accelerations);
        let thrust = surge.thrust(angles, rates, accelerations, y[1]);
        let motion = surge.surge_acceleration(thrust, y[1]);
        (motion.thrust_n, motion.acceleration_m_s2, motion.resistance_n)
    };
    let y0 = [0.0, settings.initial_velocity_m_s, 0.0, 0.0];
    let mut motion = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let (thrust0, _, resistance0) = evaluate(0.0, &y0, &mut motion);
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
    let mut motion_stop = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut output = |t: f64, y: &[f64; 4], samples: &mut Vec<SelfPropulsionSample>, periods: &mut Vec<PeriodMean>| {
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
            let (thrust, acceleration, resistance) = evaluate(t, y, &mut motion);
            [y[1], acceleration, thrust, resistance]
        };
        integrate_dopri5(rhs, 0.0, y0, &stops, &ode, |t, y| output(t, y, &mut samples, &mut periods))
    }
    .map_err(|e| ModelError::InvalidParameter { key: "self-propulsion".into(), reason: e.to_string() })?;
    // Thrust and resistance at the samples (one extra evaluation each).
    for sample in samples.iter_mut().skip(1) {
        let (thrust, _, resistance) = evaluate(sample.time_s, &[0.0, sample.velocity_m_s, 0.0, 0.0], &mut motion_stop);
        sample.thrust_n = thrust;
        sample.resistance_n = resistance;
    }
    let steady = steady_state(&periods, period, end, settings.initial_velocity_m_s, settings.steady_tolerance);
    Ok(SelfPropulsionRun { samples, periods, steady, stats })
}

/// [`simulate`] with the rays following `gait`.
pub fn simulate_gait(
    surge: &SelfPropulsion,
    gait: &Gait,
    settings: &SelfPropulsionSettings,
) -> Result<SelfPropulsionRun, ModelError> {
    let mut scratch = gait.scratch();
    simulate(
        surge,
        |t, angles, rates, accelerations| gait.motion_at(t, &mut scratch, angles, rates, accelerations),
        settings,
    )
}

/// The JSON summary of a run (`selfprop --json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SelfPropulsionSummary {
    /// The problem's name.
    pub problem: String,
    /// The gait, described in one line.
    pub gait_description: String,
    /// The gait as a gait document (`--gait` and `--start` read it).
    pub gait: GaitDocument,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Period T of the gait, s.
    pub period_s: f64,
    /// Steady surge speed, m/s.
    pub steady_speed_m_s: f64,
    /// Time to 95 % of the steady speed, s (null if never).
    pub time_to_95_s: Option<f64>,
    /// Mean thrust over the steady periods, N.
    #[serde(rename = "mean_thrust_N")]
    pub mean_thrust_n: f64,
    /// Mean resistance over the steady periods, N.
    #[serde(rename = "mean_resistance_N")]
    pub mean_resistance_n: f64,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Whether the period-mean speed settled.
    pub steady_converged: bool,
    /// Start of the steady window, s.
    pub steady_window_start_s: f64,
    /// Whole periods in the steady window.
    pub steady_periods: usize,
    /// Body drag coefficient C_d, if any.
    pub body_drag_coefficient: Option<f64>,
    /// Body frontal area, m², if any.
    pub body_area_m2: Option<f64>,
    /// Accepted integrator steps.
    pub accepted_steps: usize,
    /// Rejected integrator steps.
    pub rejected_steps: usize,
}

impl SelfPropulsionSummary {
    /// The summary of `run`, `gait` played on problem `problem` with `body_drag`.
    pub fn new(
        problem: &str,
        gait: &Gait,
        settings: &SelfPropulsionSettings,
        body_drag: Option<BodyDrag>,
        run: &SelfPropulsionRun,
    ) -> Self {
        let steady = run.steady;
        Self {
            problem: problem.to_string(),
            gait_description: describe(gait),
            gait: gait.to_document(),
            duration_s: settings.duration_s,
            period_s: settings.period_s,
            steady_speed_m_s: steady.speed_m_s,
            time_to_95_s: steady.time_to_95_s,
            mean_thrust_n: steady.thrust_n,
            mean_resistance_n: steady.resistance_n,
            distance_m: run.distance_m(),
            steady_converged: steady.converged,
            steady_window_start_s: steady.window_start_s,
            steady_periods: steady.periods,
            body_drag_coefficient: body_drag.map(|d| d.drag_coefficient),
            body_area_m2: body_drag.map(|d| d.frontal_area_m2),
            accepted_steps: run.stats.accepted_steps,
            rejected_steps: run.stats.rejected_steps,
        }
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
    use finopt_model::surge::BodyDrag;
    use finopt_model::{Fin, FinParams, TravelingWave};

    fn rig_fin(viscous: f64, coulomb: f64) -> Fin {
        let mut params = FinParams::paper(2);
        params.carriage.mass_kg = 2.42;
        params.carriage.viscous_friction_n_s_m = viscous;
        params.carriage.coulomb_friction_n = coulomb;
        Fin::new(params).unwrap()
    }

    fn run(setup: &SelfPropulsion, wave: TravelingWave, duration_s: f64) -> SelfPropulsionRun {
        let settings = SelfPropulsionSettings::new(duration_s, wave.period_s());
        simulate(
            setup,
            |t, angles, rates, accelerations| {
                for i in 0..angles.len() {
                    let m = wave.ray_motion(i, t);
                    angles[i] = m.angle_rad;
                    rates[i] = m.rate_rad_s;
                    accelerations[i] = m.acceleration_rad_s2;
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
