//! Plots of `selfprop` (surge speed and position over time) and `replay` (measured against
//! predicted thrust), drawn with the shared panel renderer.

use crate::Result;
use crate::panel::{Curve, Marker, Panel, Stroke, TAB10, render};
use finopt_rig::calibrate::SeriesCurves;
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
            Curve::solid("q̇0", &t, &speed, TAB10[0]),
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

/// (a) Measured (filtered) thrust, drawn over the predicted one (dashed), against time;
/// (b) their residual, measured − predicted, with its RMSE band.
pub fn replay_svg(result: &Replay, title: &str) -> Result<String> {
    let t = thinned(&result.time_s);
    let predicted = thinned(&result.thrust_predicted_n);
    let measured = result.thrust_measured_n.as_deref().map(thinned);
    let mut thrust = Panel::new("(a) Surge thrust Fz", "t (s)", "thrust Fz (N)");
    thrust.curves.push(Curve {
        label: Some(format!("predicted (C_n = {:.4})", result.drag_coefficient)),
        x: &t,
        y: &predicted,
        color: TAB10[1],
        stroke: Stroke::Dashed,
    });
    let Some(measured) = &measured else {
        return render(&[thrust], (1, 1), (1200, 600), (title, 22));
    };
    thrust.curves.insert(0, Curve::solid("measured (filtered)", &t, measured, TAB10[0]));
    // The measured trace on top: the dashed prediction shows through its gaps.
    thrust.curves.swap(0, 1);
    let residual: Vec<f64> = measured.iter().zip(&predicted).map(|(m, p)| m - p).collect();
    let rms =
        (residual.iter().filter(|r| r.is_finite()).map(|r| r * r).sum::<f64>() / residual.len().max(1) as f64).sqrt();
    let span = [t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(1.0)];
    let (plus, minus) = ([rms, rms], [-rms, -rms]);
    let mut residual_panel = Panel::new("(b) Residual, measured − predicted", "t (s)", "residual (N)");
    residual_panel.curves.push(Curve::solid("residual", &t, &residual, TAB10[2]));
    residual_panel.curves.push(Curve {
        label: Some(format!("± RMSE {:.4} N", rms)),
        x: &span,
        y: &plus,
        color: TAB10[7],
        stroke: Stroke::Dashed,
    });
    residual_panel.curves.push(Curve { label: None, x: &span, y: &minus, color: TAB10[7], stroke: Stroke::Dashed });
    render(&[thrust, residual_panel], (2, 1), (1200, 900), (title, 22))
}

/// One panel per calibrated series: the measured values (solid), the model with the problem's
/// coefficients (dashed) and with the fitted ones (solid), against time (row for a table).
pub fn calibration_svg(curves: &[SeriesCurves], title: &str) -> Result<String> {
    let thinned_curves: Vec<[Vec<f64>; 4]> = curves
        .iter()
        .map(|c| [thinned(&c.time_s), thinned(&c.measured), thinned(&c.before), thinned(&c.after)])
        .collect();
    let letters = "abcdefghijklmnopqrstuvwxyz";
    let panels: Vec<Panel> = curves
        .iter()
        .zip(&thinned_curves)
        .enumerate()
        .map(|(k, (c, [t, measured, before, after]))| {
            let table = c.time_s.len() == c.measured.len() && c.label.ends_with("mean_surge_force_N");
            let x_label = if table { "row" } else { "t (s)" };
            let letter = letters.chars().nth(k % 26).unwrap_or('x');
            let y_label = if c.label.ends_with("_Nm") { "torque (N m)" } else { "force (N)" };
            let mut panel = Panel::new(format!("({letter}) {}", c.label), x_label, y_label);
            panel.curves.push(Curve {
                label: Some("model before".into()),
                x: t,
                y: before,
                color: TAB10[7],
                stroke: Stroke::Dashed,
            });
            panel.curves.push(Curve::solid("measured", t, measured, TAB10[0]));
            panel.curves.push(Curve::solid("model, fitted", t, after, TAB10[3]));
            panel
        })
        .collect();
    let rows = panels.len().max(1);
    render(&panels, (rows, 1), (1200, 420 * rows as u32), (title, 22))
}

/// A played thrust schedule against time: (a) the demand, the predicted period-mean thrust and
/// the instantaneous Fz, each change's start marked with its settling time, (b) every ray's angle.
pub fn schedule_svg(export: &finopt_rig::schedule::ScheduleExport, title: &str) -> Result<String> {
    let table = &export.table;
    let t = thinned(&table.time_s);
    let column = |name: &str| {
        export.columns.iter().find(|(n, _)| n == name).and_then(|(_, c)| match c {
            finopt_rig::export::Column::Real(values) => Some(thinned(values)),
            finopt_rig::export::Column::Counts(_) => None,
        })
    };
    let (demand, mean) = (column("demand_N").unwrap_or_default(), column("mean_thrust_N").unwrap_or_default());
    let fz = thinned(&table.thrust_n);
    let mut thrust = Panel::new("(a) Demanded and delivered thrust", "t (s)", "thrust (N)");
    thrust.curves.push(Curve {
        label: Some("Fz (instantaneous)".into()),
        x: &t,
        y: &fz,
        color: RGB_LIGHT,
        stroke: Stroke::Solid,
    });
    thrust.curves.push(Curve {
        label: Some("demand".into()),
        x: &t,
        y: &demand,
        color: TAB10[3],
        stroke: Stroke::Dashed,
    });
    thrust.curves.push(Curve::solid("period-mean Fz (predicted)", &t, &mean, TAB10[0]));
    for change in &export.transitions {
        let text = change.settle_s.map_or("not settled".to_string(), |s| format!("settles in {s:.2} s"));
        thrust.markers.push(Marker { x: change.start_s, y: change.to_n, color: TAB10[3], text: Some(text) });
    }
    let angles: Vec<Vec<f64>> =
        table.angles_rad.iter().map(|q| thinned(&q.iter().map(|v| v.to_degrees()).collect::<Vec<_>>())).collect();
    let rays = Panel::of_rays("(b) Ray angles, blends C² between the gaits", "t (s)", "angle (deg)", &t, &angles, "q");
    render(&[thrust, rays], (2, 1), (1200, 1100), (title, 24))
}

/// The light grey of an instantaneous signal behind its mean.
const RGB_LIGHT: plotters::style::RGBColor = plotters::style::RGBColor(190, 190, 190);
