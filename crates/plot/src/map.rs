//! The figure of a thrust map ([`map_svg`]): (a) the least mean positive power against the
//! demanded thrust, (b) the peak torque of every ray with its limit, (c) the gait along the
//! thrust axis (its variables, or for many variables each ray's angle amplitude).

use crate::Result;
use crate::panel::{Curve, LegendKey, Marker, Panel, Stroke, TAB10, render};
use finopt_problems::gait::Gait;
use finopt_problems::optimization::OptimizationProblem;
use finopt_solvers::map::ThrustMap;
use plotters::prelude::*;

/// Up to this many variables the gait panel draws each; beyond, each ray's angle amplitude.
const MAX_DRAWN_VARIABLES: usize = 6;

/// The red of limits and of points not verified feasible.
const LIMIT_RED: RGBColor = RGBColor(200, 30, 30);

/// Each ray's largest |q_i| over a period, degrees (256 phases).
fn ray_amplitudes_deg(gait: &Gait) -> Vec<f64> {
    let n = gait.ray_count();
    let (mut scratch, mut q, mut v, mut a) = (gait.scratch(), vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut peak = vec![0.0_f64; n];
    for j in 0..256 {
        gait.motion_at(j as f64 / (256.0 * gait.frequency_hz), &mut scratch, &mut q, &mut v, &mut a);
        for (p, q) in peak.iter_mut().zip(&q) {
            *p = p.max(q.abs().to_degrees());
        }
    }
    peak
}

/// The map's figure (SVG).
pub fn map_svg(map: &ThrustMap, problem: &OptimizationProblem, title: &str) -> Result<String> {
    let thrust: Vec<f64> = map.points.iter().map(|p| p.demand_n).collect();
    let positive_power: Vec<f64> = map.points.iter().map(|p| p.mean_positive_power_w).collect();
    let power: Vec<f64> = map.points.iter().map(|p| p.mean_power_w).collect();
    let x_label = "demanded mean thrust F_d (N)";
    let least_power = map.minimize != "peak-torque";
    let caption = if least_power {
        "(a) Least mean positive power P̄⁺ at each demanded thrust"
    } else {
        "(a) Mean positive power P̄⁺ of the least-peak-torque gait at each demanded thrust"
    };
    let mut cost = Panel::new(caption, x_label, "power (W)");
    let label = if least_power { "P̄⁺ (minimized)" } else { "P̄⁺" };
    cost.curves.push(Curve::solid(label, &thrust, &positive_power, TAB10[0]));
    cost.curves.push(Curve {
        label: Some("P̄ (mean)".into()),
        x: &thrust,
        y: &power,
        color: TAB10[1],
        stroke: Stroke::Dashed,
    });
    for p in map.points.iter().filter(|p| !p.feasible) {
        cost.markers.push(Marker {
            x: p.demand_n,
            y: p.mean_positive_power_w,
            color: LIMIT_RED,
            text: Some("not feasible".into()),
        });
    }
    for b in &map.branch_switches {
        let [i, j] = b.between;
        let (x, y) = (0.5 * (thrust[i] + thrust[j]), 0.5 * (positive_power[i] + positive_power[j]));
        cost.markers.push(Marker { x, y, color: BLACK, text: Some(format!("branch switch ({})", b.variable)) });
    }

    let rays = problem.ray_count();
    let torques: Vec<Vec<f64>> = (0..rays).map(|i| map.points.iter().map(|p| p.peak_torque_nm[i]).collect()).collect();
    let torque_caption = if least_power {
        "(b) Peak |τ_i| of each ray over the period"
    } else {
        "(b) Peak |τ_i| of each ray (the largest minimized)"
    };
    let mut torque = Panel::new(torque_caption, x_label, "peak torque (N m)");
    torque.add_rays(&thrust, &torques, "τ");
    let ends = [thrust.first().copied().unwrap_or(0.0), thrust.last().copied().unwrap_or(0.0)];
    let mut limits: Vec<f64> = problem.limits.torque_nm.clone().unwrap_or_default();
    limits.dedup();
    let limit_lines: Vec<[f64; 2]> = limits.iter().map(|&l| [l, l]).collect();
    for y in &limit_lines {
        torque.curves.push(Curve { label: None, x: &ends, y, color: LIMIT_RED, stroke: Stroke::Dashed });
    }
    if !limit_lines.is_empty() {
        torque.keys.push(LegendKey::limit("torque limit", LIMIT_RED));
    }

    let names = &problem.variable_names;
    let (caption, y_label, columns, labels): (&str, &str, Vec<Vec<f64>>, Vec<String>) = if names.len()
        <= MAX_DRAWN_VARIABLES
    {
        let columns = (0..names.len()).map(|k| map.points.iter().map(|p| p.variables.values[k]).collect()).collect();
        ("(c) The optimal gait's variables along the thrust axis", "value (deg, Hz)", columns, names.clone())
    } else {
        let amplitudes: Vec<Vec<f64>> = map
            .points
            .iter()
            .map(|p| {
                Gait::from_document(&p.gait).map(|g| ray_amplitudes_deg(&g)).unwrap_or_else(|_| vec![f64::NAN; rays])
            })
            .collect();
        let columns = (0..rays).map(|i| amplitudes.iter().map(|a| a[i]).collect()).collect();
        (
            "(c) The optimal gait along the thrust axis: each ray's angle amplitude max |q_i|",
            "amplitude (deg)",
            columns,
            Vec::new(),
        )
    };
    let mut gait = Panel::new(caption, x_label, y_label);
    if labels.is_empty() {
        gait.add_rays(&thrust, &columns, "q");
    } else {
        for (k, (column, label)) in columns.iter().zip(labels).enumerate() {
            gait.curves.push(Curve::solid(label, &thrust, column, TAB10[k % TAB10.len()]));
        }
    }
    render(&[cost, torque, gait], (3, 1), (1200, 1650), (title, 24))
}
