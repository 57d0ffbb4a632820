//! The problems behind a thrust map: the same fin, family and limits with another objective
//! (the most reverse thrust, or the least mean positive power `P̄⁺` at a demanded mean thrust
//! [`ThrustDemand`]), and phase bounds that let the wave travel both ways.

use crate::constraints::ThrustDemand;
use crate::optimization::{Objective, OptimizationProblem};

impl OptimizationProblem {
    /// The problem with `objective` maximized instead of its own.
    pub fn with_objective(&self, objective: Objective) -> Self {
        Self { objective, ..self.clone() }
    }

    /// The problem at a demanded mean thrust: the least mean positive power `P̄⁺` (objective
    /// [`Objective::LeastMeanPositivePower`]) with the mean thrust held at `demand`, within every
    /// limit of the problem.
    pub fn at_thrust_demand(&self, demand: ThrustDemand) -> Self {
        let mut problem = self.with_objective(Objective::LeastMeanPositivePower);
        problem.limits.mean_thrust_demand = Some(demand);
        problem
    }

    /// The problem with every torque limit multiplied by `factor` (the other limits kept).
    pub fn with_torque_scaled(&self, factor: f64) -> Self {
        let mut problem = self.clone();
        if let Some(torque) = &mut problem.limits.torque_nm {
            for t in torque.iter_mut() {
                *t *= factor;
            }
        }
        problem
    }

    /// The problem with every phase bound `[l, u]` with `l ≥ 0` widened to `[−u, u]`, so that
    /// the mirrored gait ([`crate::gait::GaitLayout::mirrored`]), whose wave travels the other
    /// way, is inside the bounds; the indices widened, in order.
    pub fn with_reversible_waves(&self) -> (Self, Vec<usize>) {
        let mut problem = self.clone();
        let mut widened = Vec::new();
        for k in self.layout.phase_indices() {
            if problem.lower[k] >= 0.0 && problem.upper[k] > 0.0 {
                problem.lower[k] = -problem.upper[k];
                widened.push(k);
            }
        }
        (problem, widened)
    }

    /// The point that plays the mirrored gait of `x` (the wave the other way), clamped into the
    /// bounds.
    pub fn mirrored(&self, x: &[f64]) -> Vec<f64> {
        let mut mirrored = self.layout.mirrored(x);
        for (k, v) in mirrored.iter_mut().enumerate() {
            *v = v.clamp(self.lower[k], self.upper[k]);
        }
        mirrored
    }
}

#[cfg(test)]
mod tests {
    use crate::Problem;
    use crate::constraints::{ConstraintKind, DEMAND_BAND, ThrustDemand};
    use crate::optimization::{EvaluationRequest, Objective, OptimizationProblem};

    fn problem(name: &str) -> OptimizationProblem {
        let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        Problem::from_path(&path).unwrap().optimization.unwrap()
    }

    /// A point inside the bounds that is not symmetric in any way.
    fn arbitrary_point(problem: &OptimizationProblem) -> Vec<f64> {
        (0..problem.variable_count())
            .map(|k| {
                let (l, u) = (problem.lower[k], problem.upper[k]);
                l + (u - l) * (0.2 + 0.6 * ((k as f64 * 0.618_034).fract()))
            })
            .collect()
    }

    #[test]
    fn the_mirrored_gait_plays_the_rays_in_reverse_order_and_reverses_the_thrust() {
        for name in ["two_ray_torque_limited", "eight_ray_sine", "eight_ray_fourier", "sixteen_ray_wave_shape"] {
            let (problem, _) = problem(name).with_reversible_waves();
            let x = arbitrary_point(&problem);
            let y = problem.layout.mirrored(&x);
            let (gait, mirrored) = (problem.gait(&x), problem.gait(&y));
            let n = problem.ray_count();
            // Ray i of the mirror plays ray N − 1 − i, up to one shift in time for all rays:
            // find it from ray 0 on a fine grid, then compare every ray at many times.
            let period = 1.0 / gait.frequency_hz;
            let angles = |g: &crate::gait::Gait, t: f64| {
                let (mut s, mut q, mut v, mut a) = (g.scratch(), vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                g.motion_at(t, &mut s, &mut q, &mut v, &mut a);
                q
            };
            let coarse = (0..2_000).map(|k| k as f64 * period / 2_000.0);
            let misfit = |shift: f64| {
                (0..16)
                    .map(|j| {
                        let t = j as f64 * period / 16.0;
                        (angles(&mirrored, t)[0] - angles(&gait, t + shift)[n - 1]).abs()
                    })
                    .fold(0.0, f64::max)
            };
            let best = |shifts: &mut dyn Iterator<Item = f64>| {
                shifts.min_by(|a, b| misfit(*a).total_cmp(&misfit(*b))).unwrap()
            };
            let near = best(&mut coarse.into_iter());
            let shift = best(&mut (-100..=100).map(|k| near + k as f64 * period / 200_000.0));
            for j in 0..40 {
                let t = 0.0123 + j as f64 * period / 37.0;
                let (q, q_mirror) = (angles(&gait, t + shift), angles(&mirrored, t));
                for i in 0..n {
                    assert!((q_mirror[i] - q[n - 1 - i]).abs() < 2e-3, "{name} ray {i} at {t}");
                }
            }
            // The fin's units are equal: the mirror pushes the other way with the same power.
            // (The time shift moves the samples, and neither mean is of a short trigonometric
            // series, so compare them where the quadrature is fine.)
            let fine = EvaluationRequest { samples_per_period: Some(4096), ..EvaluationRequest::values() };
            let (a, b) = (problem.evaluate(&x, &fine), problem.evaluate(&y, &fine));
            let scale = a.mean_thrust_n.abs().max(1e-3);
            assert!(
                (a.mean_thrust_n + b.mean_thrust_n).abs() < 1e-6 * scale,
                "{name}: {} vs {}",
                a.mean_thrust_n,
                b.mean_thrust_n
            );
            let power = a.mean_positive_power_w;
            assert!(
                (power - b.mean_positive_power_w).abs() < 1e-5 * power,
                "{name}: {power} vs {}",
                b.mean_positive_power_w
            );
        }
    }

    #[test]
    fn a_thrust_demand_makes_two_rows_and_the_least_power_objective() {
        let base = problem("eight_ray_fourier");
        let x = arbitrary_point(&base);
        let values = base.evaluate(&x, &EvaluationRequest::values());
        let smooth_values = base.evaluate(&x, &EvaluationRequest::derivatives());
        let demand = ThrustDemand { target_n: smooth_values.mean_thrust_n + 0.5, scale_n: 4.0 };
        let problem = base.at_thrust_demand(demand);
        assert_eq!(problem.objective, Objective::LeastMeanPositivePower);
        assert_eq!(problem.evaluate(&x, &EvaluationRequest::values()).objective, -values.mean_positive_power_w);
        // Derivatives are of the smoothed model: differences of the same model check them.
        let smooth = EvaluationRequest { derivatives: false, ..EvaluationRequest::derivatives() };
        let with = problem.evaluate(&x, &EvaluationRequest::derivatives());
        let rows = &with.constraints[with.constraints.len() - 2..];
        // Below the demand by 0.5 N (the smoothed model's thrust: the one evaluated with derivatives): the upper side holds by 0.5/4, the lower one is short by 0.5/4.
        assert!((rows[0] - (-0.125 - DEMAND_BAND)).abs() < 1e-12, "{rows:?}");
        assert!((rows[1] - (0.125 - DEMAND_BAND)).abs() < 1e-12, "{rows:?}");
        let layout = problem.constraint_layout();
        let info = layout.info(problem.samples_per_period);
        assert_eq!(info[info.len() - 1].kind, ConstraintKind::MeanThrustDemand);
        assert_eq!((info[info.len() - 2].side, info[info.len() - 1].side), (1, -1));
        // The rows' and the objective's gradients against central differences.
        let jacobian = with.jacobian.as_ref().unwrap();
        let gradient = with.objective_gradient.as_ref().unwrap();
        let total = with.constraints.len();
        for p in [0, 7, 23, 47] {
            let h = 1e-5;
            let mut plus = x.clone();
            plus[p] += h;
            let mut minus = x.clone();
            minus[p] -= h;
            let (a, b) = (problem.evaluate(&plus, &smooth), problem.evaluate(&minus, &smooth));
            for row in [total - 2, total - 1] {
                let numeric = (a.constraints[row] - b.constraints[row]) / (2.0 * h);
                let (columns, values) = jacobian.row(row);
                let exact = columns.iter().position(|&c| c == p).map_or(0.0, |k| values[k]);
                assert!(
                    (numeric - exact).abs() < 1e-6 * (1.0 + exact.abs()),
                    "row {row} column {p}: {numeric} vs {exact}"
                );
            }
            let numeric = (a.objective - b.objective) / (2.0 * h);
            assert!(
                (numeric - gradient[p]).abs() < 1e-4 * (1.0 + gradient[p].abs()),
                "objective column {p}: {numeric} vs {}",
                gradient[p]
            );
        }
        // The worst-row report gives the thrust back.
        let reports =
            layout.worst_by_kind(&with.constraints, with.peak_times_s.as_deref(), 2.0, problem.samples_per_period);
        let demand_report = reports.iter().find(|r| r.kind == ConstraintKind::MeanThrustDemand).unwrap();
        assert!((demand_report.value - smooth_values.mean_thrust_n).abs() < 1e-12);
    }

    #[test]
    fn reversible_waves_widen_only_nonnegative_phase_bounds() {
        let (problem, widened) = problem("two_ray_torque_limited").with_reversible_waves();
        assert_eq!(widened, [1]);
        assert_eq!((problem.lower[1], problem.upper[1]), (-180.0, 180.0));
        assert_eq!((problem.lower[0], problem.upper[0]), (0.0, 60.0), "amplitudes untouched");
        let (_, widened) = self::problem("eight_ray_fourier").with_reversible_waves();
        assert!(widened.is_empty(), "a Fourier series has no phase variable");
    }
}
