//! Playing a ray motion into the model: a closure writes `q, q̇, q̈` at each sample, the fin's
//! clamped inverse dynamics `τ = L + Γ + Φ` (eq. 17, q̇0 = 0) turns them into forces and
//! torques, and each sample is handed on, all in reused buffers.
//!
//! Also the ramped gait of exports and synthetic runs, `q(t) = e(t) g(t)` with a C² envelope
//! `e` built from the quintic smoothstep, whose exact derivatives are
//! `q̇ = e'g + e ġ`, `q̈ = e''g + 2e'ġ + e g̈`.

use finopt_model::{Fin, FinOutput, FinState};
use finopt_numerics::smoothstep;
use finopt_problems::gait::{Gait, ShapeSample};

/// Reusable buffers of a fin's clamped inverse dynamics: the ray kinematics and the output.
#[derive(Clone, Debug)]
pub struct Player {
    angles_rad: Vec<f64>,
    rates_rad_s: Vec<f64>,
    accelerations_rad_s2: Vec<f64>,
    output: FinOutput,
}

impl Player {
    /// Buffers for a fin of `ray_count` rays.
    pub fn new(ray_count: usize) -> Self {
        Self {
            angles_rad: vec![0.0; ray_count],
            rates_rad_s: vec![0.0; ray_count],
            accelerations_rad_s2: vec![0.0; ray_count],
            output: FinOutput::new(ray_count),
        }
    }

    /// The ray count the buffers were made for.
    pub fn ray_count(&self) -> usize {
        self.angles_rad.len()
    }
}

/// One played sample, borrowed from the [`Player`].
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// Sample index j.
    pub index: usize,
    /// Time t_j, s.
    pub time_s: f64,
    /// Ray angles q_i, rad.
    pub angles_rad: &'a [f64],
    /// Ray rates q̇_i, rad/s.
    pub rates_rad_s: &'a [f64],
    /// Ray accelerations q̈_i, rad/s².
    pub accelerations_rad_s2: &'a [f64],
    /// Forces and torque parts.
    pub output: &'a FinOutput,
}

/// Plays sample j at each time `t_j` of `times`: `motion(j, t_j, q, q̇, q̈)` writes the ray
/// kinematics, the fin's inverse dynamics runs with the surge joint clamped, and `visit` gets
/// the sample, in order.
///
/// Panics if the player was made for another ray count than the fin's.
pub fn play_clamped(
    fin: &Fin,
    player: &mut Player,
    times: impl IntoIterator<Item = f64>,
    motion: impl FnMut(usize, f64, &mut [f64], &mut [f64], &mut [f64]),
    visit: impl FnMut(Sample<'_>),
) {
    let never = std::sync::atomic::AtomicBool::new(false);
    play_clamped_until(fin, player, times, motion, &never, visit);
}

/// [`play_clamped`], stopping before the next sample once `stop` is set (by another thread or a
/// signal handler); returns whether every sample was played.
pub fn play_clamped_until(
    fin: &Fin,
    player: &mut Player,
    times: impl IntoIterator<Item = f64>,
    mut motion: impl FnMut(usize, f64, &mut [f64], &mut [f64], &mut [f64]),
    stop: &std::sync::atomic::AtomicBool,
    mut visit: impl FnMut(Sample<'_>),
) -> bool {
    assert_eq!(player.ray_count(), fin.ray_count(), "player made for another ray count");
    let Player { angles_rad, rates_rad_s, accelerations_rad_s2, output } = player;
    for (index, time_s) in times.into_iter().enumerate() {
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            return false;
        }
        motion(index, time_s, angles_rad, rates_rad_s, accelerations_rad_s2);
        fin.inverse_dynamics(&FinState::clamped(angles_rad, rates_rad_s, accelerations_rad_s2), output);
        visit(Sample { index, time_s, angles_rad, rates_rad_s, accelerations_rad_s2, output });
    }
    true
}

/// The envelope `[e, e', e'']` at time `t` for ramps of `ramp_s` and total duration
/// `duration_s` (0 after the end; `f64::INFINITY` for a ramp in only); 1 everywhere when
/// `ramp_s = 0`.
pub fn envelope(t: f64, ramp_s: f64, duration_s: f64) -> [f64; 3] {
    if ramp_s <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    if t < ramp_s {
        let [e, d, dd] = smoothstep(t / ramp_s);
        [e, d / ramp_s, dd / (ramp_s * ramp_s)]
    } else if t > duration_s - ramp_s {
        let [e, d, dd] = smoothstep((duration_s - t) / ramp_s);
        [e, -d / ramp_s, dd / (ramp_s * ramp_s)]
    } else {
        [1.0, 0.0, 0.0]
    }
}

/// A commanded motion: `q, q̇, q̈` of every ray at any instant (a ramped gait, a thrust
/// schedule), what a joint table samples and its limit check inspects between the rows.
pub trait Commanded {
    /// Writes `q, q̇, q̈` at time `t` into the three slices (one entry per ray).
    fn motion_at(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]);
}

impl Commanded for RampedGait<'_> {
    fn motion_at(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        RampedGait::motion_at(self, t, q, qd, qdd);
    }
}

/// A gait under the [`envelope`]: `q(t) = e(t) g(t + t0)` with exact rates and accelerations
/// (`t0` the gait's time at t = 0, 0 unless set by [`RampedGait::with_gait_time_offset`]).
#[derive(Clone, Debug)]
pub struct RampedGait<'a> {
    gait: &'a Gait,
    ramp_s: f64,
    duration_s: f64,
    gait_time_offset_s: f64,
    scratch: ShapeSample,
    kinematics: [Vec<f64>; 3],
}

impl<'a> RampedGait<'a> {
    /// `gait` ramped in over `ramp_s` and out over the last `ramp_s` before `duration_s`.
    pub fn new(gait: &'a Gait, ramp_s: f64, duration_s: f64) -> Self {
        let n = gait.ray_count();
        Self {
            gait,
            ramp_s,
            duration_s,
            gait_time_offset_s: 0.0,
            scratch: gait.scratch(),
            kinematics: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        }
    }

    /// The same with the gait's clock started at `offset_s`: `q(t) = e(t) g(t + offset_s)`.
    pub fn with_gait_time_offset(mut self, offset_s: f64) -> Self {
        self.gait_time_offset_s = offset_s;
        self
    }

    /// Writes `q, q̇, q̈` at time `t` into the three slices (one entry per ray).
    pub fn motion_at(&mut self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        let [g, gd, gdd] = &mut self.kinematics;
        self.gait.motion_at(t + self.gait_time_offset_s, &mut self.scratch, g, gd, gdd);
        let [e, ed, edd] = envelope(t, self.ramp_s, self.duration_s);
        for i in 0..q.len() {
            q[i] = e * g[i];
            qd[i] = ed * g[i] + e * gd[i];
            qdd[i] = edd * g[i] + 2.0 * ed * gd[i] + e * gdd[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_is_c2_at_the_joins() {
        let (ramp, duration) = (0.8, 3.0);
        let h = 1e-9;
        for join in [0.0, ramp, duration - ramp, duration] {
            let left = envelope(join - h, ramp, duration);
            let right = envelope(join + h, ramp, duration);
            for d in 0..3 {
                assert!((left[d] - right[d]).abs() < 1e-6, "derivative {d} jumps at {join}: {left:?} {right:?}");
            }
        }
        // The analytic derivatives are those of the value (central differences inside the ramps).
        let h = 1e-5;
        for t in [0.1, 0.4, 0.79, 2.3, 2.6, 2.95] {
            let [_, d, dd] = envelope(t, ramp, duration);
            let [ep, dp, _] = envelope(t + h, ramp, duration);
            let [em, dm, _] = envelope(t - h, ramp, duration);
            assert!(((ep - em) / (2.0 * h) - d).abs() < 1e-6, "e' at {t}");
            assert!(((dp - dm) / (2.0 * h) - dd).abs() < 1e-4, "e'' at {t}");
        }
        assert_eq!(envelope(1.5, ramp, duration), [1.0, 0.0, 0.0]);
        assert_eq!(envelope(0.0, ramp, duration), [0.0; 3]);
        assert_eq!(envelope(duration, ramp, duration), [0.0; 3]);
        assert_eq!(envelope(duration + 0.1, ramp, duration), [0.0; 3]);
        assert_eq!(envelope(1e9, ramp, f64::INFINITY), [1.0, 0.0, 0.0], "ramp in only");
    }
}
