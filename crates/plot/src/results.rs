//! Plots of `optimize` (the optimum over one period and the convergence history) and `bench`
//! (the Dolan–Moré performance profile).

use super::{Curve, FONT, LegendKey, Marker, Panel, Stroke, TAB10, draw_panel, plot_error};
use crate::Result;
use finopt_problems::constraints::ConstraintKind;
use finopt_problems::optimization::{EvaluationRequest, LimitMode, OptimizationProblem, SampleRecord};
use finopt_solvers::bench::PerformanceProfile;
use finopt_solvers::optimize::OptimizeResult;
use finopt_solvers::{FINE_OBJECTIVE_FACTOR, HistoryEntry};
use plotters::prelude::*;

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
    let mut best: Vec<(PeakMark, f64)> = Vec::new();
    for (row, info) in layout.info(m).into_iter().enumerate() {
        let (Some(ray), Some(limit)) = (info.ray, layout.limit_of(&info)) else { continue };
        if !info.kind.is_instant() {
            continue;
        }
        let c = evaluation.constraints[row];
        let scale = if matches!(info.kind, ConstraintKind::Angle | ConstraintKind::Separation) {
            limit.to_degrees()
        } else {
            limit
        };
        let mark =
            PeakMark { kind: info.kind, ray, time_s: times[row], value: f64::from(info.side) * (1.0 + c) * scale };
        match best.iter_mut().find(|(p, _)| p.kind == info.kind && p.ray == ray) {
            Some(entry) if c > entry.1 => *entry = (mark, c),
            Some(_) => {}
            None => best.push((mark, c)),
        }
    }
    best.into_iter().map(|(p, _)| p).collect()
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

fn solid<'a>(label: String, x: &'a [f64], y: &'a [f64], color: RGBColor) -> Curve<'a> {
    Curve { label: Some(label), x, y, color, stroke: Stroke::Solid }
}

/// Dashed ±limit lines over `[x0, x1]` for each distinct limit, as (x, y) pairs.
fn limit_lines(limits: &[f64], x0: f64, x1: f64) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut distinct: Vec<f64> = Vec::new();
    for &l in limits {
        if l.is_finite() && !distinct.iter().any(|d| (d - l).abs() <= 1e-12 * l.abs()) {
            distinct.push(l);
        }
    }
    distinct.iter().flat_map(|&l| [(vec![x0, x1], vec![l, l]), (vec![x0, x1], vec![-l, -l])]).collect()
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
    let color = |i: usize| TAB10[i % TAB10.len()];
    let per_ray = |cols: &'_ [Vec<f64>], symbol: &str| -> Vec<(String, usize)> {
        (0..cols.len()).map(|i| (format!("{symbol}{}", i + 1), i)).collect()
    };
    let grey = RGBColor(90, 90, 90);

    let mut angle_curves = Vec::new();
    for (label, i) in per_ray(&angles, "q") {
        angle_curves.push(solid(label, &t, &angles[i], color(i)));
    }
    let separations: Vec<Vec<f64>> = if trace.separation_limit_deg.is_some() {
        (0..n.saturating_sub(1)).map(|i| angles[i].iter().zip(&angles[i + 1]).map(|(a, b)| a - b).collect()).collect()
    } else {
        Vec::new()
    };
    for (i, y) in separations.iter().enumerate() {
        let label = Some(format!("q{}−q{}", i + 1, i + 2));
        angle_curves.push(Curve { label, x: &t, y, color: color(i), stroke: Stroke::Dotted });
    }
    let angle_lines = trace.angle_limit_deg.map(|l| limit_lines(&[l], t0, t1)).unwrap_or_default();
    for (x, y) in &angle_lines {
        angle_curves.push(Curve { label: None, x, y, color: grey, stroke: Stroke::Dashed });
    }
    let separation_grey = RGBColor(170, 120, 60);
    let separation_lines = trace.separation_limit_deg.map(|l| limit_lines(&[l], t0, t1)).unwrap_or_default();
    for (x, y) in &separation_lines {
        angle_curves.push(Curve { label: None, x, y, color: separation_grey, stroke: Stroke::Dashed });
    }
    let peak_markers = |kinds: &[ConstraintKind]| -> Vec<Marker> {
        trace
            .peaks
            .iter()
            .filter(|p| kinds.contains(&p.kind))
            .map(|p| Marker { x: p.time_s, y: p.value, color: color(p.ray), text: None })
            .collect()
    };
    let mut rate_curves = Vec::new();
    for (label, i) in per_ray(&rates, "q̇") {
        rate_curves.push(solid(label, &t, &rates[i], color(i)));
    }
    let speed_lines = trace.speed_limit_rad_s.map(|l| limit_lines(&[l], t0, t1)).unwrap_or_default();
    for (x, y) in &speed_lines {
        rate_curves.push(Curve { label: None, x, y, color: grey, stroke: Stroke::Dashed });
    }
    let force_names = ["Fx (heave)", "Fy (sway)", "Fz (surge, thrust)"];
    let force_curves: Vec<Curve<'_>> =
        force_names.iter().zip(&forces).enumerate().map(|(c, (l, y))| solid(l.to_string(), &t, y, color(c))).collect();
    let mut torque_curves = Vec::new();
    for (label, i) in per_ray(&torques, "τ") {
        torque_curves.push(solid(label, &t, &torques[i], color(i)));
    }
    let torque_lines = trace.torque_limits_nm.as_deref().map(|l| limit_lines(l, t0, t1)).unwrap_or_default();
    for (x, y) in &torque_lines {
        torque_curves.push(Curve { label: None, x, y, color: grey, stroke: Stroke::Dashed });
    }
    let limit_key = |present: bool, peaks: bool| -> Vec<LegendKey> {
        let mut keys = Vec::new();
        if present {
            keys.push(LegendKey { label: "± limit".into(), color: grey, stroke: Some(Stroke::Dashed) });
        }
        if peaks {
            keys.push(LegendKey { label: "located peak (worst instant)".into(), color: grey, stroke: None });
        }
        keys
    };
    let (angle_peaks, speed_peaks, torque_peaks) = (
        peak_markers(&[ConstraintKind::Angle, ConstraintKind::Separation]),
        peak_markers(&[ConstraintKind::Speed]),
        peak_markers(&[ConstraintKind::Torque]),
    );
    let mut angle_keys = limit_key(!angle_lines.is_empty(), !angle_peaks.is_empty());
    if !separation_lines.is_empty() {
        let key =
            LegendKey { label: "± separation limit".into(), color: separation_grey, stroke: Some(Stroke::Dashed) };
        angle_keys.insert(usize::from(!angle_lines.is_empty()), key);
    }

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

    let time = "t (s)";
    let panels = [
        Panel {
            caption: if separations.is_empty() {
                "(a) Ray angles q_i over one period".into()
            } else {
                "(a) Ray angles q_i and separations q_i − q_{i+1} over one period".into()
            },
            x_label: time,
            y_label: "angle (deg)",
            curves: angle_curves,
            markers: angle_peaks,
            keys: angle_keys,
        },
        Panel {
            caption: "(b) Ray rates q̇_i".into(),
            x_label: time,
            y_label: "rate (rad/s)",
            curves: rate_curves,
            keys: limit_key(!speed_lines.is_empty(), !speed_peaks.is_empty()),
            markers: speed_peaks,
        },
        Panel {
            caption: "(c) Hydrodynamic force on the fin".into(),
            x_label: time,
            y_label: "force (N)",
            curves: force_curves,
            markers: Vec::new(),
            keys: Vec::new(),
        },
        Panel {
            caption: "(d) Actuator torques τ_i and their limits".into(),
            x_label: time,
            y_label: "torque (N m)",
            curves: torque_curves,
            keys: limit_key(!torque_lines.is_empty(), !torque_peaks.is_empty()),
            markers: torque_peaks,
        },
        Panel {
            caption: "(e) Objective vs iteration".into(),
            x_label: "iteration",
            y_label: &trace.objective_label,
            curves: vec![solid("objective".into(), &iterations, &objective, color(0))],
            markers: Vec::new(),
            keys: Vec::new(),
        },
        Panel {
            caption: violation_caption.into(),
            x_label: "iteration",
            y_label: violation_label,
            curves: vec![solid("violation".into(), &iterations, &violation, color(3))],
            // Dots too: an infeasible iterate between feasible ones has no line to draw.
            markers: iterations
                .iter()
                .zip(&violation)
                .filter(|(_, v)| v.is_finite())
                .map(|(&x, &y)| Marker { x, y, color: color(3), text: None })
                .collect(),
            keys: Vec::new(),
        },
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1400, 1500)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, (FONT, 24)).map_err(plot_error)?;
        for (area, panel) in root.split_evenly((3, 2)).iter().zip(&panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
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
    let curves = profile
        .solvers
        .iter()
        .zip(&steps)
        .enumerate()
        .map(|(s, (name, (x, y)))| Curve {
            label: Some(name.clone()),
            x,
            y,
            color: TAB10[s % TAB10.len()],
            stroke: Stroke::Solid,
        })
        .collect();
    let panel = Panel {
        caption: "Performance profile over median solved wall time".into(),
        x_label: "log₂ τ (time ratio to the fastest solver)",
        y_label: "ρ_s(τ): fraction of problems solved",
        curves,
        markers: Vec::new(),
        keys: Vec::new(),
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, (FONT, 22)).map_err(plot_error)?;
        draw_panel(&root, &panel)?;
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}
