//! finopt-plot: every figure finopt draws, as SVG text (plotters), one entry per figure:
//! [`simulation_svg`] (the time series of a simulation, paper fig. 3), [`sweep::sweep_figure`]
//! (phase sweeps as curves, paper figs. 4-6, or a heatmap over two swept axes),
//! [`results::optimum_svg`], [`results::profile_svg`], [`runs::selfprop_svg`] and
//! [`runs::replay_svg`]. Every panel keeps its legend beside the data (the panel module), draws each
//! limit it has, and colours many rays along the fin with a colour bar.

use finopt_rig::motion::Sample;
use panel::{Curve, Panel, Stroke, TAB10, render};
use plotters::prelude::*;

pub(crate) mod heatmap;
pub mod map;
pub(crate) mod panel;
pub mod results;
pub mod runs;
pub mod scaling;
pub mod study;
pub mod sweep;

pub use sweep::{SweepCurve, sweep_figure, sweep_svg};

/// The samples of a simulation kept for its plot, one column per quantity.
#[derive(Clone, Debug, Default)]
pub struct SimulationTrace {
    time_s: Vec<f64>,
    angles_deg: Vec<Vec<f64>>,
    /// The first unit's separation angle q1 − q2 (every unit's has the same amplitude Θ).
    separation_deg: Vec<f64>,
    force_n: [Vec<f64>; 3],
    hydro_nm: Vec<Vec<f64>>,
    membrane_nm: Vec<Vec<f64>>,
    rigid_nm: Vec<Vec<f64>>,
    torque_nm: Vec<Vec<f64>>,
}

impl SimulationTrace {
    /// An empty trace for `ray_count` rays with room for `samples` samples.
    pub fn with_capacity(ray_count: usize, samples: usize) -> Self {
        let columns = |count: usize| (0..count).map(|_| Vec::with_capacity(samples)).collect::<Vec<_>>();
        Self {
            time_s: Vec::with_capacity(samples),
            angles_deg: columns(ray_count),
            separation_deg: Vec::with_capacity(samples),
            force_n: [Vec::with_capacity(samples), Vec::with_capacity(samples), Vec::with_capacity(samples)],
            hydro_nm: columns(ray_count),
            membrane_nm: columns(ray_count),
            rigid_nm: columns(ray_count),
            torque_nm: columns(ray_count),
        }
    }

    /// Appends one sample.
    pub fn push(&mut self, sample: &Sample<'_>) {
        let out = sample.output;
        self.time_s.push(sample.time_s);
        for (column, q) in self.angles_deg.iter_mut().zip(sample.angles_rad) {
            column.push(q.to_degrees());
        }
        if let [q1, q2, ..] = sample.angles_rad {
            self.separation_deg.push((q1 - q2).to_degrees());
        }
        for (column, f) in self.force_n.iter_mut().zip(out.force_n) {
            column.push(f);
        }
        let parts = [
            (&mut self.hydro_nm, &out.hydro_torque_nm),
            (&mut self.membrane_nm, &out.membrane_torque_nm),
            (&mut self.rigid_nm, &out.rigid_torque_nm),
            (&mut self.torque_nm, &out.torque_nm),
        ];
        for (columns, values) in parts {
            for (column, v) in columns.iter_mut().zip(values) {
                column.push(*v);
            }
        }
    }
}

/// A figure could not be drawn (the drawing backend's reason).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot draw the plot: {0}")]
pub struct PlotError(pub String);

/// The result of drawing a figure.
pub type Result<T> = std::result::Result<T, PlotError>;

fn plot_error(error: impl std::fmt::Display) -> PlotError {
    PlotError(error.to_string())
}

pub use finopt_numerics::display::num as short;

/// Renders `simulate`'s figure-3 panels: (a) ray and separation angles, (b) forces,
/// (c) hydrodynamic, (d) membrane, (e) rigid and (f) total torques, all against time.
pub fn simulation_svg(trace: &SimulationTrace, title: &str) -> Result<String> {
    let t = &trace.time_s;
    let time = "t (s)";
    let rays = |caption: &str, y_label: &'static str, columns, symbol: &str| {
        Panel::of_rays(caption, time, y_label, t, columns, symbol)
    };
    let mut angles = rays("(a) Ray angles q_i and separation angle q1 − q2", "angle (deg)", &trace.angles_deg, "q");
    if !trace.separation_deg.is_empty() {
        let y = &trace.separation_deg;
        angles
            .curves
            .push(Curve { label: Some("q1 − q2".to_string()), x: t, y, color: BLACK, stroke: Stroke::Dashed });
    }
    let mut forces = Panel::new("(b) Hydrodynamic force on the fin", time, "force (N)");
    for (c, (label, y)) in ["Fx (heave)", "Fy (sway)", "Fz (surge, thrust)"].iter().zip(&trace.force_n).enumerate() {
        forces.curves.push(Curve::solid(*label, t, y, TAB10[c]));
    }
    let panels = [
        angles,
        forces,
        rays("(c) Hydrodynamic torques τΦ", "torque (N m)", &trace.hydro_nm, "τΦ"),
        rays("(d) Membrane torques τΓ", "torque (N m)", &trace.membrane_nm, "τΓ"),
        rays("(e) Rigid-body torques τL (inertia, friction, gravity)", "torque (N m)", &trace.rigid_nm, "τL"),
        rays("(f) Total actuator torques τ", "torque (N m)", &trace.torque_nm, "τ"),
    ];
    render(&panels, (3, 2), (1400, 1500), (title, 24))
}
