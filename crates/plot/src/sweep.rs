//! The figure of a sweep: one curve per amplitude × frequency × spacing against the phase
//! shift (paper figs. 4-6), or, when exactly two axes are swept, heatmaps over those two. With
//! `[limits]` the torque limit is drawn and the best gait that keeps every limit is marked; the
//! heatmaps fade the cells that exceed a limit.

use crate::heatmap::{Heatmap, draw_heatmap};
use crate::panel::{
    Curve, LegendKey, MAX_LEGEND_ENTRIES, Marker, Panel, Stroke, TAB10, draw_panel, render_with, viridis,
};
use crate::{Result, short};
use finopt_rig::sweep::{Sweep, SweepGrid, SweepRow};
use plotters::prelude::*;

/// Most curves drawn in a sweep plot; beyond this an evenly spread subset is drawn.
const MAX_DRAWN_CURVES: usize = 120;

/// One curve of a sweep: every phase of one (amplitude, frequency, spacing) combination.
#[derive(Clone, Debug, Default)]
pub struct SweepCurve {
    /// Legend label, e.g. `A = 30°, f = 2 Hz`.
    pub label: String,
    /// Phase shifts φ0, degrees, increasing.
    pub phase_deg: Vec<f64>,
    /// Mean thrust per phase, N.
    pub mean_thrust_n: Vec<f64>,
    /// Peak |τΦ| over rays per phase, N m.
    pub peak_hydro_nm: Vec<f64>,
    /// Peak |τΓ| over rays per phase, N m.
    pub peak_membrane_nm: Vec<f64>,
    /// Peak `[|Fx|, |Fy|, |Fz|]` per phase, N.
    pub peak_force_n: [Vec<f64>; 3],
    /// Peak total |τ| over rays per phase, N m (the limited torque).
    pub peak_torque_nm: Vec<f64>,
}

/// What a sweep's figure marks of the problem's limits.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SweepLimits {
    /// The distinct torque limits, N m (drawn on the torque panel).
    pub torque_nm: Vec<f64>,
    /// The best gait that keeps every limit: its phase (deg), mean thrust (N) and a label.
    pub best_feasible: Option<(f64, f64, String)>,
}

/// Color `i` of `count` curves: tab10 for a few, the colour map (similar parameters, similar
/// colours) for many.
fn curve_color(i: usize, count: usize) -> RGBColor {
    if count <= TAB10.len() { TAB10[i] } else { viridis(0.9 * i as f64 / (count - 1) as f64) }
}

/// Index and value of the largest finite entry.
fn arg_max(values: &[f64]) -> Option<(usize, f64)> {
    values.iter().copied().enumerate().filter(|(_, v)| v.is_finite()).fold(None, |best, (i, v)| match best {
        Some((_, b)) if b >= v => best,
        _ => Some((i, v)),
    })
}

/// Renders `sweep`'s panels: (a) mean thrust against phase with each curve's optimum marked
/// (figs. 4-5) and the best feasible gait, (b) peak hydrodynamic, membrane and total torques
/// (fig. 6) with the torque limit, (c) peak |Fx|, |Fy|, |Fz| (fig. 4c).
pub fn sweep_svg(curves: &[SweepCurve], limits: &SweepLimits, title: &str) -> Result<String> {
    let drawn: Vec<usize> = if curves.len() <= MAX_DRAWN_CURVES {
        (0..curves.len()).collect()
    } else {
        let last = curves.len() - 1;
        let mut picks: Vec<usize> = (0..MAX_DRAWN_CURVES).map(|k| k * last / (MAX_DRAWN_CURVES - 1)).collect();
        picks.dedup();
        picks
    };
    let subset_note = if drawn.len() < curves.len() {
        format!(" (showing {} of {} curves)", drawn.len(), curves.len())
    } else {
        String::new()
    };
    let count = drawn.len();
    let phase = "phase shift φ0 (deg)";

    let key = |label: &str, stroke| LegendKey { label: label.to_string(), color: BLACK, stroke };
    let mut thrust =
        Panel::new(format!("(a) Mean thrust vs phase, optimum φ0* marked{subset_note}"), phase, "mean thrust Fz (N)");
    let mut torques = Panel {
        keys: vec![
            key("total |τ|", Some(Stroke::Solid)),
            key("hydrodynamic |τΦ|", Some(Stroke::Dashed)),
            key("membrane |τΓ|", Some(Stroke::Dotted)),
        ],
        ..Panel::new(format!("(b) Peak torques over the period and the rays{subset_note}"), phase, "peak torque (N m)")
    };
    let mut forces = Panel {
        keys: vec![
            key("|Fz| surge", Some(Stroke::Solid)),
            key("|Fx| heave", Some(Stroke::Dashed)),
            key("|Fy| sway", Some(Stroke::Dotted)),
        ],
        ..Panel::new(format!("(c) Peak forces over the period{subset_note}"), phase, "peak force (N)")
    };
    if count > 1 {
        for panel in [&mut torques, &mut forces] {
            panel.keys.push(key("colors: as in (a)", None));
        }
    }
    // With many curves, the legend names an evenly spread subset (the hue ramp fills the rest).
    let legend_ranks: Vec<usize> = if count <= MAX_LEGEND_ENTRIES {
        (0..count).collect()
    } else {
        let slots = MAX_LEGEND_ENTRIES - 1;
        (0..slots).map(|k| k * (count - 1) / (slots - 1)).collect()
    };
    for (rank, &index) in drawn.iter().enumerate() {
        let curve = &curves[index];
        let color = curve_color(rank, count);
        let x = &curve.phase_deg;
        let label = legend_ranks.contains(&rank).then(|| curve.label.clone());
        thrust.curves.push(Curve { label, x, y: &curve.mean_thrust_n, color, stroke: Stroke::Solid });
        if let Some((best, value)) = arg_max(&curve.mean_thrust_n) {
            let text = Some(format!("φ0* = {}°", short(x[best])));
            thrust.markers.push(Marker { x: x[best], y: value, color, text });
        }
        torques.curves.push(Curve { label: None, x, y: &curve.peak_torque_nm, color, stroke: Stroke::Solid });
        torques.curves.push(Curve { label: None, x, y: &curve.peak_hydro_nm, color, stroke: Stroke::Dashed });
        torques.curves.push(Curve { label: None, x, y: &curve.peak_membrane_nm, color, stroke: Stroke::Dotted });
        for (c, stroke) in [(2, Stroke::Solid), (0, Stroke::Dashed), (1, Stroke::Dotted)] {
            forces.curves.push(Curve { label: None, x, y: &curve.peak_force_n[c], color, stroke });
        }
    }
    if count > legend_ranks.len() {
        let more = count - legend_ranks.len();
        thrust.keys.push(LegendKey { label: format!("… and {more} more in between"), color: BLACK, stroke: None });
    }
    // Label the highest optima first: they are the most spread out.
    thrust.markers.sort_by(|a, b| b.y.total_cmp(&a.y));
    if let Some((phase, value, text)) = &limits.best_feasible {
        thrust.markers.insert(0, Marker { x: *phase, y: *value, color: BLACK, text: Some(text.clone()) });
        thrust.keys.push(LegendKey { label: "black dot: best feasible".into(), color: BLACK, stroke: None });
    }
    let (x0, x1) = drawn
        .iter()
        .flat_map(|&k| curves[k].phase_deg.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let limit_x = [x0, x1];
    let limit_y: Vec<[f64; 2]> = limits.torque_nm.iter().map(|&l| [l, l]).collect();
    for y in &limit_y {
        torques.curves.push(Curve {
            label: None,
            x: &limit_x,
            y,
            color: RGBColor(200, 30, 30),
            stroke: Stroke::Dashed,
        });
    }
    if !limit_y.is_empty() {
        torques.keys.insert(0, LegendKey::limit("torque limit", RGBColor(200, 30, 30)));
    }

    render_with((1200, 1650), (title, 24), |root| {
        let (top, rest) = root.split_vertically(640 * crate::panel::SCALE);
        let bottom = rest.split_evenly((2, 1));
        draw_panel(&top, &thrust)?;
        draw_panel(&bottom[0], &torques)?;
        draw_panel(&bottom[1], &forces)
    })
}

/// Legend label of curve `(a, f, s)` of a sweep: the varying parameters (all three when none
/// varies).
fn curve_label(grid: &SweepGrid, a: usize, f: usize, s: usize) -> String {
    let parts = [
        (grid.amplitudes_deg.len(), format!("A = {}°", short(grid.amplitudes_deg[a]))),
        (grid.frequencies_hz.len(), format!("f = {} Hz", short(grid.frequencies_hz[f]))),
        (grid.spacings_m.len(), format!("D = {} m", short(grid.spacings_m[s]))),
    ];
    let varying: Vec<&str> = parts.iter().filter(|(n, _)| *n > 1).map(|(_, text)| text.as_str()).collect();
    if varying.is_empty() { parts.map(|(_, text)| text).join(", ") } else { varying.join(", ") }
}

/// The parameters every curve of a sweep shares, for the title.
fn fixed_label(grid: &SweepGrid) -> String {
    let axes =
        [(&grid.amplitudes_deg, "A = ", "°"), (&grid.frequencies_hz, "f = ", " Hz"), (&grid.spacings_m, "D = ", " m")];
    let fixed = axes.iter().filter(|(values, _, _)| values.len() == 1);
    fixed.map(|(values, name, unit)| format!("{name}{}{unit}", short(values[0]))).collect::<Vec<_>>().join(", ")
}

/// The sweep's limits as its figure marks them.
fn sweep_limits(sweep: &Sweep) -> SweepLimits {
    let torque_nm =
        crate::panel::distinct(sweep.limits.as_ref().and_then(|l| l.torque_nm.as_deref()).unwrap_or_default());
    let best_feasible = sweep.best_feasible().map(|best| {
        let text = format!("best feasible {} N at φ0 = {}°", short(best.mean_thrust_n), short(best.phase_deg));
        (best.phase_deg, best.mean_thrust_n, text)
    });
    SweepLimits { torque_nm, best_feasible }
}

/// The figure of a sweep of problem `problem`: heatmaps when exactly two axes are swept and
/// more than ten curves (or none against the phase) would show them ([`heatmap_figure`]), else one curve per amplitude × frequency × spacing against phase
/// ([`sweep_svg`]), titled with the parameters the curves share.
pub fn sweep_figure(sweep: &Sweep, problem: &str) -> Result<String> {
    let grid = &sweep.grid;
    let m = sweep.sampling.samples_per_period;
    let axes = axes(grid);
    let varying: Vec<usize> = (0..4).filter(|&k| axes[k].3.len() > 1).collect();
    // Two swept axes: a heatmap, unless a few curves against the phase read better.
    if let [outer, inner] = varying[..]
        && (inner != 3 || axes[outer].3.len() > TAB10.len())
    {
        return heatmap_figure(sweep, (outer, inner), problem);
    }
    let np = grid.phases_deg.len();
    let curves: Vec<SweepCurve> = sweep
        .rows
        .chunks(np.max(1))
        .enumerate()
        .map(|(k, chunk)| {
            let (a, f, s, _) = grid.indices(k * np);
            let column = |value: fn(&SweepRow) -> f64| chunk.iter().map(value).collect::<Vec<f64>>();
            SweepCurve {
                label: curve_label(grid, a, f, s),
                phase_deg: column(|r| r.phase_deg),
                mean_thrust_n: column(|r| r.mean_thrust_n),
                peak_hydro_nm: column(|r| r.peak_hydro_torque_nm),
                peak_membrane_nm: column(|r| r.peak_membrane_torque_nm),
                peak_force_n: [
                    column(|r| r.peak_force_n[0]),
                    column(|r| r.peak_force_n[1]),
                    column(|r| r.peak_force_n[2]),
                ],
                peak_torque_nm: column(|r| r.peak_torque_nm),
            }
        })
        .collect();
    let fixed = fixed_label(grid);
    let separator = if fixed.is_empty() { "" } else { ", " };
    let title = format!("{problem}: phase sweep{separator}{fixed} ({m} samples/period)");
    sweep_svg(&curves, &sweep_limits(sweep), &title)
}

/// The four axes of a sweep in row order: label with unit, symbol, unit, values.
fn axes(grid: &SweepGrid) -> [(&'static str, &'static str, &'static str, &[f64]); 4] {
    [
        ("amplitude A (deg)", "A", "°", &grid.amplitudes_deg),
        ("frequency f (Hz)", "f", " Hz", &grid.frequencies_hz),
        ("membrane spacing D (m)", "D", " m", &grid.spacings_m),
        ("phase shift φ0 (deg)", "φ0", "°", &grid.phases_deg),
    ]
}

/// Two heatmaps over the two swept axes (`outer` on y, `inner` on x, as indices 0..4 of
/// amplitude, frequency, spacing, phase): (a) mean thrust with the best feasible gait marked,
/// (b) the peak total torque; with `[limits]` the gaits that exceed one are faded in both.
pub fn heatmap_figure(sweep: &Sweep, (outer, inner): (usize, usize), problem: &str) -> Result<String> {
    let grid = &sweep.grid;
    let axes = axes(grid);
    let (y_label, _, _, y) = axes[outer];
    let (x_label, _, _, x) = axes[inner];
    let index_of = |row: usize| {
        let (a, f, s, p) = grid.indices(row);
        let i = [a, f, s, p];
        (i[inner], i[outer])
    };
    let mut thrust = vec![f64::NAN; x.len() * y.len()];
    let mut torque = thrust.clone();
    let mut faded = vec![false; thrust.len()];
    for (row, r) in sweep.rows.iter().enumerate() {
        let (ix, iy) = index_of(row);
        let k = iy * x.len() + ix;
        thrust[k] = r.mean_thrust_n;
        torque[k] = r.peak_torque_nm;
        faded[k] = r.feasible() == Some(false);
    }
    let best = sweep.best_feasible().or(if sweep.limited() { None } else { sweep.best() });
    let markers = |value: fn(&SweepRow) -> f64, unit: &str| -> Vec<Marker> {
        let kind = if sweep.limited() { "best feasible" } else { "best" };
        best.map(|b| {
            let at = |k: usize| [b.amplitude_deg, b.frequency_hz, b.spacing_m, b.phase_deg][k];
            let text = format!("{kind}: {} {unit}", short(value(b)));
            Marker { x: at(inner), y: at(outer), color: RGBColor(230, 30, 30), text: Some(text) }
        })
        .into_iter()
        .collect()
    };
    let faded_label = sweep.limited().then(|| "exceeds a limit".to_string());
    let fixed: Vec<String> = (0..4)
        .filter(|&k| k != inner && k != outer)
        .map(|k| format!("{} = {}{}", axes[k].1, short(axes[k].3[0]), axes[k].2))
        .collect();
    let m = sweep.sampling.samples_per_period;
    let title = format!("{problem}: sweep, {} ({m} samples/period)", fixed.join(", "));
    let panels = [
        Heatmap {
            caption: "(a) Mean thrust".into(),
            x_label,
            y_label,
            value_label: "mean thrust (N)",
            x,
            y,
            values: thrust,
            faded: sweep.limited().then(|| faded.clone()),
            faded_label: faded_label.clone(),
            markers: markers(|r| r.mean_thrust_n, "N"),
        },
        Heatmap {
            caption: "(b) Peak actuator torque |τ| over the rays (at the samples)".into(),
            x_label,
            y_label,
            value_label: "peak |τ| (N m)",
            x,
            y,
            values: torque,
            faded: sweep.limited().then_some(faded),
            faded_label,
            markers: markers(|r| r.peak_torque_nm, "N m"),
        },
    ];
    crate::panel::render_with((1100, 1300), (&title, 22), |root| {
        for (area, map) in root.split_evenly((2, 1)).iter().zip(&panels) {
            draw_heatmap(area, map)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers() {
        assert_eq!(arg_max(&[1.0, f64::NAN, 3.0, 2.0]), Some((2, 3.0)));
        assert_eq!(arg_max(&[]), None);
    }

    #[test]
    fn sweep_labels_name_what_varies() {
        let grid = SweepGrid {
            amplitudes_deg: vec![10.0, 20.0],
            frequencies_hz: vec![1.0, 2.0, 3.0],
            spacings_m: vec![0.05],
            phases_deg: vec![0.0, 90.0, 180.0],
        };
        assert_eq!(curve_label(&grid, 1, 2, 0), "A = 20°, f = 3 Hz");
        assert_eq!(fixed_label(&grid), "D = 0.05 m");
        let single = SweepGrid {
            amplitudes_deg: vec![30.0],
            frequencies_hz: vec![2.0],
            spacings_m: vec![0.08],
            phases_deg: vec![0.0],
        };
        assert_eq!(curve_label(&single, 0, 0, 0), "A = 30°, f = 2 Hz, D = 0.08 m");
        assert_eq!(fixed_label(&single), "A = 30°, f = 2 Hz, D = 0.08 m");
    }

    #[test]
    fn sweep_plot_with_many_curves_is_an_svg() {
        let curves: Vec<SweepCurve> = (0..300)
            .map(|k| SweepCurve {
                label: format!("A = {k}°"),
                phase_deg: vec![0.0, 90.0, 180.0],
                mean_thrust_n: vec![0.0, k as f64, 0.0],
                peak_hydro_nm: vec![1.0, 2.0, 3.0],
                peak_membrane_nm: vec![3.0, 2.0, 1.0],
                peak_force_n: [vec![1.0; 3], vec![2.0; 3], vec![3.0; 3]],
                peak_torque_nm: vec![2.0, 3.0, 4.0],
            })
            .collect();
        let svg = sweep_svg(&curves, &SweepLimits::default(), "test").unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("showing 120 of 300 curves"));
        let named = MAX_LEGEND_ENTRIES - 1;
        assert!(svg.contains(&format!("and {} more in between", 120 - named)), "legend capped");
    }
}
