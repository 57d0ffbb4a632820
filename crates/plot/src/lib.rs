//! finopt-plot: every figure finopt draws, as SVG text (plotters), one entry per figure:
//! [`simulation_svg`] (the time series of a simulation, paper fig. 3), [`sweep_svg`] (phase
//! sweeps, paper figs. 4-6), [`results::optimum_svg`], [`results::profile_svg`],
//! [`runs::selfprop_svg`] and [`runs::replay_svg`].

use finopt_rig::motion::Sample;
use finopt_rig::sweep::{Sweep, SweepGrid, SweepRow};
use plotters::coord::Shift;
use plotters::prelude::*;

pub mod results;
pub mod runs;
pub mod study;

/// Font of every text.
const FONT: &str = "sans-serif";
/// Most legend entries per panel; the rest are summarized by one "… and K more" entry.
const MAX_LEGEND_ENTRIES: usize = 10;
/// Most curves drawn in a sweep plot; beyond this an evenly spread subset is drawn.
const MAX_DRAWN_CURVES: usize = 120;

/// Matplotlib's "tab10" palette: distinct and readable on white.
const TAB10: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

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

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stroke {
    Solid,
    Dashed,
    Dotted,
}

/// One curve of a panel: `y` against the panel's shared `x`.
struct Curve<'a> {
    label: Option<String>,
    x: &'a [f64],
    y: &'a [f64],
    color: RGBColor,
    stroke: Stroke,
}

/// A marked point with a text next to it (a sweep curve's optimum).
struct Marker {
    x: f64,
    y: f64,
    color: RGBColor,
    text: Option<String>,
}

/// A legend entry drawn without a curve of its own (style keys, "… and K more").
struct LegendKey {
    label: String,
    color: RGBColor,
    stroke: Option<Stroke>,
}

struct Panel<'a> {
    caption: String,
    x_label: &'a str,
    y_label: &'a str,
    curves: Vec<Curve<'a>>,
    markers: Vec<Marker>,
    keys: Vec<LegendKey>,
}

impl<'a> Panel<'a> {
    /// A panel with a caption and axis labels and nothing in it yet.
    fn new(caption: impl Into<String>, x_label: &'a str, y_label: &'a str) -> Self {
        Self { caption: caption.into(), x_label, y_label, curves: Vec::new(), markers: Vec::new(), keys: Vec::new() }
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

/// `[min, max]` of the finite values, padded by 5 %, never empty.
fn padded_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Decimals that resolve ticks of a span split in about eight steps.
fn tick_decimals(lo: f64, hi: f64) -> usize {
    let step = (hi - lo) / 8.0;
    (-step.log10()).ceil().clamp(0.0, 10.0) as usize
}

/// A tick label with `decimals` decimals, without a "-0.00".
fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// Short display of a number: at most 6 decimals, trailing zeros dropped (hides the rounding
/// noise of range grids such as 0.30000000000000004).
pub fn short(v: f64) -> String {
    let text = format!("{v:.6}");
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { &text };
    if text == "-0" { "0".to_string() } else { text.to_string() }
}

fn style(color: RGBColor) -> ShapeStyle {
    color.stroke_width(2)
}

/// Dash segments `[x0, x1]` of a 20-pixel legend glyph (all empty for a text-only entry).
fn glyph_segments(stroke: Option<Stroke>) -> [(i32, i32); 4] {
    match stroke {
        None => [(0, 0); 4],
        Some(Stroke::Solid) => [(0, 5), (5, 10), (10, 15), (15, 20)],
        Some(Stroke::Dashed) => [(0, 7), (13, 20), (13, 20), (13, 20)],
        Some(Stroke::Dotted) => [(0, 2), (6, 8), (12, 14), (18, 20)],
    }
}

/// Adds a legend entry `label` drawn as `stroke` in `color` to a just-drawn series.
macro_rules! legend_entry {
    ($annotation:expr, $label:expr, $color:expr, $stroke:expr) => {{
        let stroke: Option<Stroke> = $stroke;
        let s = if stroke.is_some() { style($color) } else { WHITE.mix(0.0).stroke_width(0) };
        let [a, b, c, d] = glyph_segments(stroke);
        $annotation.label($label).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(a.0, 0), (a.1, 0)], s)
                + PathElement::new(vec![(b.0, 0), (b.1, 0)], s)
                + PathElement::new(vec![(c.0, 0), (c.1, 0)], s)
                + PathElement::new(vec![(d.0, 0), (d.1, 0)], s)
        });
    }};
}

/// Pixel rectangle `[x0, x1] × [y0, y1]`.
type Rect = (i32, i32, i32, i32);

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.0 < b.1 && b.0 < a.1 && a.2 < b.3 && b.2 < a.3
}

/// Whether any data point falls in the box `[x0, x1] × [y0, y1]` (fractions of the axes).
fn box_is_free(panel: &Panel<'_>, x_range: (f64, f64), y_range: (f64, f64), frame: (f64, f64, f64, f64)) -> bool {
    let (x0, x1, y0, y1) = frame;
    let fx = |x: f64| (x - x_range.0) / (x_range.1 - x_range.0);
    let fy = |y: f64| (y - y_range.0) / (y_range.1 - y_range.0);
    let inside = |x: f64, y: f64| (x0..=x1).contains(&fx(x)) && (y0..=y1).contains(&fy(y));
    let curve_points = panel.curves.iter().flat_map(|c| c.x.iter().zip(c.y.iter()).map(|(x, y)| (*x, *y)));
    let marker_points = panel.markers.iter().map(|m| (m.x, m.y));
    !curve_points.chain(marker_points).any(|(x, y)| inside(x, y))
}

fn draw_panel(area: &DrawingArea<SVGBackend<'_>, Shift>, panel: &Panel<'_>) -> Result<()> {
    // Legend entries: the labeled curves (capped, the rest summarized), then the style keys.
    let labeled = panel.curves.iter().filter(|c| c.label.is_some()).count();
    let curve_slots = if labeled + panel.keys.len() <= MAX_LEGEND_ENTRIES {
        labeled
    } else {
        MAX_LEGEND_ENTRIES.saturating_sub(panel.keys.len() + 1)
    };
    let hidden = labeled - curve_slots.min(labeled);
    let mut legend_labels: Vec<String> =
        panel.curves.iter().filter_map(|c| c.label.clone()).take(curve_slots).collect();
    legend_labels.extend(panel.keys.iter().map(|k| k.label.clone()));
    if hidden > 0 {
        legend_labels.push(format!("… and {hidden} more"));
    }

    let (x_lo, x_hi) = {
        let (lo, hi) = padded_range(panel.curves.iter().flat_map(|c| c.x.iter()));
        // The time or phase axis needs no padding unless it is a single point.
        let mut exact = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in panel.curves.iter().flat_map(|c| c.x.iter()).filter(|v| v.is_finite()) {
            exact = (exact.0.min(v), exact.1.max(v));
        }
        if exact.0 < exact.1 { exact } else { (lo, hi) }
    };
    let (y_lo, mut y_hi) =
        padded_range(panel.curves.iter().flat_map(|c| c.y.iter()).chain(panel.markers.iter().map(|m| &m.y)));

    // Put the legend in a free upper corner; if neither is free, make room above the data.
    let (width, height) = area.dim_in_pixel();
    let plot_width = (width as f64 - 78.0 - 24.0).max(100.0);
    let plot_height = (height as f64 - 42.0 - 24.0 - 30.0).max(100.0);
    let longest = legend_labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let legend_width = ((longest * 7.0 + 50.0) / plot_width).min(1.0);
    let legend_height = ((legend_labels.len() as f64 * 18.0 + 16.0) / plot_height).min(0.9);
    let mut position = SeriesLabelPosition::UpperRight;
    if !legend_labels.is_empty() {
        let (xr, yr) = ((x_lo, x_hi), (y_lo, y_hi));
        let right = (1.0 - legend_width, 1.0, 1.0 - legend_height, 1.0);
        let left = (0.0, legend_width, 1.0 - legend_height, 1.0);
        if box_is_free(panel, xr, yr, right) {
        } else if box_is_free(panel, xr, yr, left) {
            position = SeriesLabelPosition::UpperLeft;
        } else {
            let fraction = legend_height.min(0.5);
            y_hi += fraction / (1.0 - fraction) * (y_hi - y_lo);
        }
    }

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.caption, (FONT, 20))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(78)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(plot_error)?;
    let (x_decimals, y_decimals) = (tick_decimals(x_lo, x_hi), tick_decimals(y_lo, y_hi));
    chart
        .configure_mesh()
        .x_desc(panel.x_label)
        .y_desc(panel.y_label)
        .x_label_formatter(&|v| tick(*v, x_decimals))
        .y_label_formatter(&|v| tick(*v, y_decimals))
        .axis_desc_style((FONT, 16))
        .label_style((FONT, 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(plot_error)?;
    // A zero line, where it is inside the range: forces and torques oscillate around it.
    if y_lo < 0.0 && y_hi > 0.0 {
        chart
            .draw_series(LineSeries::new([(x_lo, 0.0), (x_hi, 0.0)], RGBColor(160, 160, 160).stroke_width(1)))
            .map_err(plot_error)?;
    }

    let mut legend_entries = 0;
    for curve in &panel.curves {
        let points =
            curve.x.iter().copied().zip(curve.y.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let s = style(curve.color);
        if curve.x.len() == 1 {
            chart.draw_series(points.clone().map(|p| Circle::new(p, 3, s.filled()))).map_err(plot_error)?;
        }
        let annotation = match curve.stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(points.clone(), s)),
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(points.clone(), 8, 5, s)),
            Stroke::Dotted => chart.draw_series(DashedLineSeries::new(points.clone(), 2, 4, s)),
        }
        .map_err(plot_error)?;
        if let Some(label) = &curve.label
            && legend_entries < curve_slots
        {
            legend_entry!(annotation, label.clone(), curve.color, Some(curve.stroke));
            legend_entries += 1;
        }
    }
    for key in &panel.keys {
        let annotation = chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>()).map_err(plot_error)?;
        legend_entry!(annotation, key.label.clone(), key.color, key.stroke);
    }
    if hidden > 0 {
        let annotation = chart.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>()).map_err(plot_error)?;
        legend_entry!(annotation, format!("… and {hidden} more"), BLACK, None);
    }

    // Markers: every point; texts only where they do not collide with earlier ones or the legend.
    let (px, py) = chart.plotting_area().get_pixel_range();
    let legend_px = (legend_width * f64::from(px.end - px.start)) as i32;
    let legend_py = (legend_height * f64::from(py.end - py.start)) as i32;
    let mut taken: Vec<Rect> = Vec::new();
    if !legend_labels.is_empty() {
        taken.push(match position {
            SeriesLabelPosition::UpperLeft => (px.start, px.start + legend_px, py.start, py.start + legend_py),
            _ => (px.end - legend_px, px.end, py.start, py.start + legend_py),
        });
    }
    for marker in &panel.markers {
        let s = marker.color.filled();
        let dot = EmptyElement::at((marker.x, marker.y))
            + Circle::new((0, 0), 5, s)
            + Circle::new((0, 0), 5, BLACK.stroke_width(1));
        chart.draw_series(std::iter::once(dot)).map_err(plot_error)?;
        let Some(text) = &marker.text else { continue };
        let (x, y) = chart.backend_coord(&(marker.x, marker.y));
        let width = text.chars().count() as i32 * 7 + 4;
        // Above right of the point, else below right.
        let placement = [(-16, (x + 6, x + 8 + width, y - 17, y - 2)), (4, (x + 6, x + 8 + width, y + 3, y + 18))]
            .into_iter()
            .find(|(_, rect)| {
                rect.1 <= px.end && rect.2 >= py.start && rect.3 <= py.end && !taken.iter().any(|r| overlaps(r, rect))
            });
        let Some((dy, rect)) = placement else { continue };
        taken.push(rect);
        let label = EmptyElement::at((marker.x, marker.y))
            + Text::new(text.clone(), (7, dy), (FONT, 13).into_font().color(&marker.color));
        chart.draw_series(std::iter::once(label)).map_err(plot_error)?;
    }
    if !legend_labels.is_empty() {
        chart
            .configure_series_labels()
            .position(position)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 13))
            .draw()
            .map_err(plot_error)?;
    }
    Ok(())
}

/// One solid curve per ray, labeled `{symbol}1`, `{symbol}2`, …
fn per_ray<'a>(t: &'a [f64], columns: &'a [Vec<f64>], symbol: &str) -> Vec<Curve<'a>> {
    columns
        .iter()
        .enumerate()
        .map(|(i, y)| Curve {
            label: Some(format!("{symbol}{}", i + 1)),
            x: t,
            y,
            color: TAB10[i % TAB10.len()],
            stroke: Stroke::Solid,
        })
        .collect()
}

/// Renders `simulate`'s figure-3 panels: (a) ray and separation angles, (b) forces,
/// (c) hydrodynamic, (d) membrane, (e) rigid and (f) total torques, all against time.
pub fn simulation_svg(trace: &SimulationTrace, title: &str) -> Result<String> {
    let t = &trace.time_s;
    let color = |i: usize| TAB10[i % TAB10.len()];
    let mut angles = per_ray(t, &trace.angles_deg, "q");
    if !trace.separation_deg.is_empty() {
        let y = &trace.separation_deg;
        angles.push(Curve { label: Some("q1 − q2".to_string()), x: t, y, color: BLACK, stroke: Stroke::Dashed });
    }
    let forces = ["Fx (heave)", "Fy (sway)", "Fz (surge, thrust)"]
        .iter()
        .zip(&trace.force_n)
        .enumerate()
        .map(|(c, (label, y))| Curve {
            label: Some(label.to_string()),
            x: t,
            y,
            color: color(c),
            stroke: Stroke::Solid,
        })
        .collect();
    let time = "t (s)";
    let make = |caption: &str, y_label: &'static str, curves| Panel { curves, ..Panel::new(caption, time, y_label) };
    let panels = [
        make("(a) Ray angles q_i and separation angle q1 − q2", "angle (deg)", angles),
        make("(b) Hydrodynamic force on the fin", "force (N)", forces),
        make("(c) Hydrodynamic torques τΦ", "torque (N m)", per_ray(t, &trace.hydro_nm, "τΦ")),
        make("(d) Membrane torques τΓ", "torque (N m)", per_ray(t, &trace.membrane_nm, "τΓ")),
        make(
            "(e) Rigid-body torques τL (inertia, friction, gravity)",
            "torque (N m)",
            per_ray(t, &trace.rigid_nm, "τL"),
        ),
        make("(f) Total actuator torques τ", "torque (N m)", per_ray(t, &trace.torque_nm, "τ")),
    ];
    render(&panels, (3, 2), (1400, 1500), (title, 24))
}

/// Draws `panels` on a `rows × columns` grid of an SVG of `size` pixels under a title of the
/// given font size.
fn render(panels: &[Panel<'_>], grid: (usize, usize), size: (u32, u32), title: (&str, u32)) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title.0, (FONT, title.1)).map_err(plot_error)?;
        for (area, panel) in root.split_evenly(grid).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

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
}

/// Color `i` of `count` curves: tab10 for a few, a hue ramp (similar parameters, similar
/// colors) for many.
fn curve_color(i: usize, count: usize) -> RGBColor {
    if count <= TAB10.len() {
        return TAB10[i];
    }
    let hue = 0.8 * i as f64 / (count - 1) as f64;
    hsl_to_rgb(hue, 0.8, 0.42)
}

fn hsl_to_rgb(h: f64, s: f64, l: f64) -> RGBColor {
    let c = (1.0 - (2.0 * l - 1.0).abs()) * s;
    let hp = h * 6.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = l - c / 2.0;
    let byte = |v: f64| ((v + m) * 255.0).round().clamp(0.0, 255.0) as u8;
    RGBColor(byte(r), byte(g), byte(b))
}

/// Index and value of the largest finite entry.
fn arg_max(values: &[f64]) -> Option<(usize, f64)> {
    values.iter().copied().enumerate().filter(|(_, v)| v.is_finite()).fold(None, |best, (i, v)| match best {
        Some((_, b)) if b >= v => best,
        _ => Some((i, v)),
    })
}

/// Renders `sweep`'s panels: (a) mean thrust against phase with each curve's optimum marked
/// (figs. 4-5), (b) peak hydrodynamic and membrane torques (fig. 6), (c) peak |Fx|, |Fy|, |Fz|
/// (fig. 4c).
pub fn sweep_svg(curves: &[SweepCurve], title: &str) -> Result<String> {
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
        keys: vec![key("hydrodynamic |τΦ|", Some(Stroke::Solid)), key("membrane |τΓ|", Some(Stroke::Dashed))],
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
        torques.curves.push(Curve { label: None, x, y: &curve.peak_hydro_nm, color, stroke: Stroke::Solid });
        torques.curves.push(Curve { label: None, x, y: &curve.peak_membrane_nm, color, stroke: Stroke::Dashed });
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

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 1650)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, (FONT, 24)).map_err(plot_error)?;
        let (top, rest) = root.split_vertically(640);
        let bottom = rest.split_evenly((2, 1));
        draw_panel(&top, &thrust)?;
        draw_panel(&bottom[0], &torques)?;
        draw_panel(&bottom[1], &forces)?;
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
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

/// The figure of a sweep of problem `problem`: one curve per amplitude × frequency × spacing
/// against phase ([`sweep_svg`]), titled with the parameters the curves share.
pub fn sweep_figure(sweep: &Sweep, problem: &str) -> Result<String> {
    let grid = &sweep.grid;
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
            }
        })
        .collect();
    let fixed = fixed_label(grid);
    let separator = if fixed.is_empty() { "" } else { ", " };
    let m = sweep.sampling.samples_per_period;
    sweep_svg(&curves, &format!("{problem}: phase sweep{separator}{fixed} ({m} samples/period)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers() {
        assert_eq!(short(57.0), "57");
        assert_eq!(tick(-0.0001, 2), "0.00");
        assert_eq!(tick(-0.5, 1), "-0.5");
        assert_eq!(short(0.30000000000000004), "0.3");
        assert_eq!(short(-0.0000001), "0");
        assert_eq!(short(0.0725), "0.0725");
        assert_eq!(arg_max(&[1.0, f64::NAN, 3.0, 2.0]), Some((2, 3.0)));
        assert_eq!(arg_max(&[]), None);
        assert_eq!(padded_range([2.0, 2.0].iter()), (1.8, 2.2));
        assert_eq!(padded_range([f64::NAN].iter()), (-1.0, 1.0));
        assert_eq!(hsl_to_rgb(0.0, 1.0, 0.5), RGBColor(255, 0, 0));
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
            })
            .collect();
        let svg = sweep_svg(&curves, "test").unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("showing 120 of 300 curves"));
        assert!(svg.contains("and 111 more in between"), "legend capped");
    }
}
