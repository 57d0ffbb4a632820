//! Plots of `selfprop` (surge speed and position over time) and `replay` (measured against
//! predicted thrust), drawn with the shared panel renderer.

use super::{Curve, Marker, Panel, Stroke, TAB10, render};
use crate::Result;
use finopt_rig::replay::Replay;
use finopt_rig::selfprop::SelfPropulsionRun;

/// Curves longer than this are thinned evenly (the SVG stays small; the plot looks the same).
const MAX_POINTS: usize = 4000;

fn thinned(values: &[f64]) -> Vec<f64> {
    let stride = (values.len() / MAX_POINTS).max(1);
    values.iter().step_by(stride).copied().collect()
}

/// Two panels against time: (a) surge speed with the steady speed (dashed) and the 95 % time,
/// (b) surge position.
pub fn selfprop_svg(run: &SelfPropulsionRun, title: &str) -> Result<String> {
    let t = thinned(&run.samples.iter().map(|s| s.time_s).collect::<Vec<_>>());
    let speed = thinned(&run.samples.iter().map(|s| s.velocity_m_s).collect::<Vec<_>>());
    let position = thinned(&run.samples.iter().map(|s| s.position_m).collect::<Vec<_>>());
    let steady = run.steady.speed_m_s;
    let t_span = [0.0, t.last().copied().unwrap_or(1.0).max(1e-9)];
    let steady_line = [steady, steady];
    let speed_panel = Panel {
        curves: vec![
            Curve { label: Some("q̇0".into()), x: &t, y: &speed, color: TAB10[0], stroke: Stroke::Solid },
            Curve {
                label: Some(format!("steady {steady:.4} m/s")),
                x: &t_span,
                y: &steady_line,
                color: TAB10[3],
                stroke: Stroke::Dashed,
            },
        ],
        markers: run
            .steady
            .time_to_95_s
            .map(|t95| Marker { x: t95, y: 0.95 * steady, color: TAB10[3], text: Some(format!("95 % at {t95:.2} s")) })
            .into_iter()
            .collect(),
        ..Panel::new("(a) Surge speed q̇0", "t (s)", "speed (m/s)")
    };
    let position_panel = Panel {
        curves: vec![Curve { label: None, x: &t, y: &position, color: TAB10[1], stroke: Stroke::Solid }],
        ..Panel::new("(b) Surge position q0", "t (s)", "position (m)")
    };
    render(&[speed_panel, position_panel], (2, 1), (1200, 900), (title, 22))
}

/// Measured (filtered) and predicted thrust against time.
pub fn replay_svg(result: &Replay, title: &str) -> Result<String> {
    let t = thinned(&result.time_s);
    let predicted = thinned(&result.thrust_predicted_n);
    let measured = result.thrust_measured_n.as_deref().map(thinned);
    let mut curves = Vec::new();
    if let Some(measured) = &measured {
        curves.push(Curve {
            label: Some("measured (filtered)".into()),
            x: &t,
            y: measured,
            color: TAB10[0],
            stroke: Stroke::Solid,
        });
    }
    curves.push(Curve {
        label: Some(format!("predicted (C_n = {:.4})", result.drag_coefficient)),
        x: &t,
        y: &predicted,
        color: TAB10[1],
        stroke: Stroke::Solid,
    });
    let panel = Panel { curves, ..Panel::new("Surge thrust", "t (s)", "thrust Fz (N)") };
    render(&[panel], (1, 1), (1200, 600), (title, 22))
}
