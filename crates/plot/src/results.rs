//! Plots of `optimize` (the optimum over one period and the convergence history) and `bench`
//! (the Dolan–Moré performance profile).

use crate::Result;
use crate::panel::{Curve, LegendKey, Marker, Panel, Stroke, TAB10, ray_color, render};
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::optimization::{EvaluationRequest, LimitMode, OptimizationProblem, SampleRecord};
use finopt_solvers::bench::PerformanceProfile;
use finopt_solvers::optimize::OptimizeResult;
use finopt_solvers::{FINE_OBJECTIVE_FACTOR, HistoryEntry};
use plotters::prelude::{BLACK, RGBColor};

/// What the optimum's figure shows.
#[derive(Clone, Debug, Default)]
pub struct OptimumTrace {
    /// Per-sample records over one period (fine grid).
    pub samples: Vec<SampleRecord>,
    /// Peak torque limit per ray, N m.
    pub torque_limits_nm: Option<Vec<f64>>,
    /// Rate limit, rad/s.
    pub speed_limit_rad_s: Option<f64>,
    /// Angle limit, deg.
    pub angle_limit_deg: Option<f64>,
    /// Separation limit |q_i − q_{i+1}|, deg.
    pub separation_limit_deg: Option<f64>,
    /// The located peaks: the worst instant of each limited kind and ray.
    pub peaks: Vec<PeakMark>,
    /// The solver's history.
    pub history: Vec<HistoryEntry>,
    /// `mean-thrust (N)`.
    pub objective_label: String,
}

/// A located peak of one limited quantity: the instant of its worst row (both sides) over the
/// period.
#[derive(Clone, Debug, PartialEq)]
pub struct PeakMark {
    /// The kind (torque, speed, angle or separation).
    pub kind: ConstraintKind,
    /// The ray (a separation's first ray), 0-based.
    pub ray: usize,
    /// The time within the period, s.
    pub time_s: f64,
    /// The quantity there (signed), in the plot's unit (N m, rad/s, deg).
    pub value: f64,
}

/// The located peak of every limited kind and ray of `x`: its continuous rows' worst instants.
fn located_peaks(problem: &OptimizationProblem, x: &[f64]) -> Vec<PeakMark> {
    let m = problem.samples_per_period;
    let request = EvaluationRequest { limit_mode: Some(LimitMode::Continuous), ..EvaluationRequest::values() };
    let evaluation = problem.evaluate(x, &request);
    let Some(times) = evaluation.peak_times_s.as_deref() else { return Vec::new() };
    let layout = problem.constraint_layout();
    layout
        .worst_by_kind_and_ray(&evaluation.constraints, m)
        .into_iter()
        .filter_map(|(row, info)| {
            let (ray, limit) = (info.ray?, layout.limit_of(&info)?);
            let value = f64::from(info.side) * (1.0 + evaluation.constraints[row]) * info.kind.report_scale(limit);
            Some(PeakMark { kind: info.kind, ray, time_s: times[row], value })
        })
        .collect()
}

impl OptimumTrace {
    /// The trace of an `optimize` result on `problem`: one period sampled on a fine grid
    /// ([`FINE_OBJECTIVE_FACTOR`] × the problem's samples), the limits, the located peaks and the
    /// history.
    pub fn of_result(problem: &OptimizationProblem, result: &OptimizeResult) -> Self {
        let samples_per_period = Some(FINE_OBJECTIVE_FACTOR * result.samples_per_period);
        let request =
            EvaluationRequest { samples: true, samples_per_period, parallel: true, ..EvaluationRequest::values() };
        Self {
            samples: problem.evaluate(result.x(), &request).samples.unwrap_or_default(),
            torque_limits_nm: problem.limits.torque_nm.clone(),
            speed_limit_rad_s: problem.limits.speed_rad_s,
            angle_limit_deg: problem.limits.angle_rad.map(f64::to_degrees),
            separation_limit_deg: problem.limits.separation_rad.map(f64::to_degrees),
            peaks: located_peaks(problem, result.x()),
            history: result.history.clone(),
            objective_label: format!("{} ({})", result.objective_name, result.objective_unit),
        }
    }
}

fn columns(samples: &[SampleRecord], pick: impl Fn(&SampleRecord) -> Vec<f64>, count: usize) -> Vec<Vec<f64>> {
    let mut out = vec![Vec::with_capacity(samples.len()); count];
    for s in samples {
        for (column, v) in out.iter_mut().zip(pick(s)) {
            column.push(v);
        }
    }
    out
}

/// Dashed ±limit lines over `[x0, x1]` for each distinct limit, as (x, y) pairs.
fn limit_lines(limits: &[f64], x0: f64, x1: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    crate::panel::distinct(limits)
        .iter()
        .flat_map(|&l| [(vec![x0, x1], vec![l, l]), (vec![x0, x1], vec![-l, -l])])
        .collect()
}

/// Renders the optimum: (a) ray angles (deg) with the angle limit, and the separations
/// q_i − q_{i+1} with theirs, (b) ray rates with the speed limit, (c) forces, (d) torques with
/// dashed ±limit lines, (e) objective and (f) violation against iteration. Every limited panel
/// marks the located peaks (the worst instant of each limited kind and ray).
pub fn optimum_svg(trace: &OptimumTrace, title: &str) -> Result<String> {
    let samples = &trace.samples;
    let n = samples.first().map_or(0, |s| s.angles_rad.len());
    let t: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let angles = columns(samples, |s| s.angles_rad.iter().map(|q| q.to_degrees()).collect(), n);
    let rates = columns(samples, |s| s.rates_rad_s.clone(), n);
    let torques = columns(samples, |s| s.torque_nm.clone(), n);
    let forces = columns(samples, |s| s.force_n.to_vec(), 3);
    let (t0, t1) = (t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0));
    let limit_color = RGBColor(200, 30, 30);
    let separation_color = RGBColor(120, 120, 120);
    let time = "t (s)";

    let separations: Vec<Vec<f64>> = if trace.separation_limit_deg.is_some() {
        (0..n.saturating_sub(1)).map(|i| angles[i].iter().zip(&angles[i + 1]).map(|(a, b)| a - b).collect()).collect()
    } else {
        Vec::new()
    };
    let lines = |limits: Option<&[f64]>| limits.map(|l| limit_lines(l, t0, t1)).unwrap_or_default();
    let angle_lines = lines(trace.angle_limit_deg.as_ref().map(std::slice::from_ref));
    let separation_lines = lines(trace.separation_limit_deg.as_ref().map(std::slice::from_ref));
    let speed_lines = lines(trace.speed_limit_rad_s.as_ref().map(std::slice::from_ref));
    let torque_lines = lines(trace.torque_limits_nm.as_deref());
    let peak_markers = |kinds: &[ConstraintKind]| -> Vec<Marker> {
        let marks = trace.peaks.iter().filter(|p| kinds.contains(&p.kind));
        marks.map(|p| Marker { x: p.time_s, y: p.value, color: ray_color(p.ray, n), text: None }).collect()
    };
    // A panel of one curve per ray, its ±limit lines and located peaks.
    let limited = |caption: &str, y_label: &'static str, columns, symbol: &str| {
        Panel::of_rays(caption, time, y_label, &t, columns, symbol)
    };
    let add_limits = |panel: &mut Panel<'_>, label: &str, peaks: Vec<Marker>, present: bool| {
        if present {
            panel.keys.push(LegendKey::limit(label, limit_color));
        }
        if !peaks.is_empty() {
            panel.keys.push(LegendKey { label: "● located peak".into(), color: BLACK, stroke: None });
        }
        panel.markers = peaks;
    };

    let mut angle_panel = limited(
        if separations.is_empty() {
            "(a) Ray angles q_i over one period"
        } else {
            "(a) Ray angles q_i, separations q_i − q_{i+1} dotted"
        },
        "angle (deg)",
        &angles,
        "q",
    );
    for (i, y) in separations.iter().enumerate() {
        angle_panel.curves.push(Curve { label: None, x: &t, y, color: ray_color(i, n), stroke: Stroke::Dotted });
    }
    for (x, y) in &angle_lines {
        angle_panel.curves.push(Curve { label: None, x, y, color: limit_color, stroke: Stroke::Dashed });
    }
    for (x, y) in &separation_lines {
        angle_panel.curves.push(Curve { label: None, x, y, color: separation_color, stroke: Stroke::Dashed });
    }
    if !separation_lines.is_empty() {
        angle_panel.keys.push(LegendKey::limit("± separation limit", separation_color));
    }
    let angle_peaks = peak_markers(&[ConstraintKind::Angle, ConstraintKind::Separation]);
    add_limits(&mut angle_panel, "± angle limit", angle_peaks, !angle_lines.is_empty());

    let mut rate_panel = limited("(b) Ray rates q̇_i", "rate (rad/s)", &rates, "q̇");
    for (x, y) in &speed_lines {
        rate_panel.curves.push(Curve { label: None, x, y, color: limit_color, stroke: Stroke::Dashed });
    }
    add_limits(&mut rate_panel, "± speed limit", peak_markers(&[ConstraintKind::Speed]), !speed_lines.is_empty());

    let mut force_panel = Panel::new("(c) Hydrodynamic force on the fin", time, "force (N)");
    for (c, (label, y)) in ["Fx (heave)", "Fy (sway)", "Fz (surge, thrust)"].iter().zip(&forces).enumerate() {
        force_panel.curves.push(Curve::solid(*label, &t, y, TAB10[c]));
    }

    let mut torque_panel = limited("(d) Actuator torques τ_i and their limits", "torque (N m)", &torques, "τ");
    for (x, y) in &torque_lines {
        torque_panel.curves.push(Curve { label: None, x, y, color: limit_color, stroke: Stroke::Dashed });
    }
    add_limits(&mut torque_panel, "± torque limit", peak_markers(&[ConstraintKind::Torque]), !torque_lines.is_empty());

    let iterations: Vec<f64> = trace.history.iter().map(|h| h.iteration as f64).collect();
    let objective: Vec<f64> = trace.history.iter().map(|h| h.objective).collect();
    let positive = trace.history.iter().any(|h| h.violation > 0.0);
    let (violation, violation_label, violation_caption): (Vec<f64>, &str, &str) = if positive {
        // Log scale: log10 of the violation; a zero violation (feasible) is not drawn.
        (
            trace.history.iter().map(|h| if h.violation > 0.0 { h.violation.log10() } else { f64::NAN }).collect(),
            "log10 violation",
            "(f) Constraint violation vs iteration (log10; feasible iterates not drawn)",
        )
    } else {
        (trace.history.iter().map(|h| h.violation).collect(), "violation", "(f) Constraint violation vs iteration")
    };
    let mut objective_panel = Panel::new("(e) Objective vs iteration", "iteration", &trace.objective_label);
    objective_panel.curves.push(Curve::solid("objective", &iterations, &objective, TAB10[0]));
    let mut violation_panel = Panel::new(violation_caption, "iteration", violation_label);
    violation_panel.curves.push(Curve::solid("violation", &iterations, &violation, TAB10[3]));
    // Dots too: an infeasible iterate between feasible ones has no line to draw.
    violation_panel.markers = iterations
        .iter()
        .zip(&violation)
        .filter(|(_, v)| v.is_finite())
        .map(|(&x, &y)| Marker { x, y, color: TAB10[3], text: None })
        .collect();

    let panels = [angle_panel, rate_panel, force_panel, torque_panel, objective_panel, violation_panel];
    render(&panels, (3, 2), (1400, 1500), (title, 24))
}

/// Renders a Dolan–Moré performance profile: ρ_s(τ) against log₂ τ, one step curve per solver.
pub fn profile_svg(profile: &PerformanceProfile, title: &str) -> Result<String> {
    let log_taus: Vec<f64> = profile.taus.iter().map(|t| t.log2().max(0.0)).collect();
    let x_end = log_taus.last().copied().unwrap_or(0.0).max(1.0);
    let steps: Vec<(Vec<f64>, Vec<f64>)> = profile
        .fraction
        .iter()
        .map(|rho| {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for (k, (&lt, &r)) in log_taus.iter().zip(rho).enumerate() {
                if k > 0 {
                    x.push(lt);
                    y.push(y[y.len() - 1]);
                }
                x.push(lt);
                y.push(r);
            }
            if let Some(&last) = y.last() {
                x.push(x_end);
                y.push(last);
            }
            (x, y)
        })
        .collect();
    let mut panel = Panel::new(
        "Performance profile over median solved wall time",
        "log₂ τ (time ratio to the fastest solver)",
        "ρ_s(τ): fraction of problems solved",
    );
    for (s, (name, (x, y))) in profile.solvers.iter().zip(&steps).enumerate() {
        panel.curves.push(Curve::solid(name.clone(), x, y, TAB10[s % TAB10.len()]));
    }
    render(&[panel], (1, 1), (900, 600), (title, 22))
}
