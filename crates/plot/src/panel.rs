//! The shared panel renderer: curves against a shared x, markers with non-colliding labels,
//! and a legend (or a colour bar for many rays) in a strip beside the data, never over it.
//!
//! Figures are drawn on a canvas [`SCALE`] times their nominal size and shown at the nominal
//! size (the SVG's `viewBox`), so lines and markers fall between pixels rather than on them.

use crate::{PlotError, Result, plot_error};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Font of every text.
pub(crate) const FONT: &str = "sans-serif";
/// Canvas units per nominal pixel.
pub(crate) const SCALE: i32 = 4;
/// Most legend entries per panel; the rest are summarized by one "… and K more" entry.
pub(crate) const MAX_LEGEND_ENTRIES: usize = 12;
/// Up to this many rays each gets a named legend entry; beyond it a colour bar along the fin.
pub(crate) const MAX_NAMED_RAYS: usize = 10;

/// Matplotlib's "tab10" palette: distinct and readable on white.
pub(crate) const TAB10: [RGBColor; 10] = [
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

/// Nominal pixels → canvas units.
pub(crate) fn px(v: i32) -> i32 {
    v * SCALE
}

/// A font of nominal size `size`.
pub(crate) fn font(size: i32) -> (&'static str, i32) {
    (FONT, px(size))
}

/// The viridis colour map at `t` ∈ [0, 1] (dark blue → green → yellow), interpolated between
/// five of its stops.
pub(crate) fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] =
        [(68.0, 1.0, 84.0), (59.0, 82.0, 139.0), (33.0, 145.0, 140.0), (94.0, 201.0, 98.0), (253.0, 231.0, 37.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let position = t * (STOPS.len() - 1) as f64;
    let k = (position.floor() as usize).min(STOPS.len() - 2);
    let f = position - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour of ray `i` of `count`: tab10 for a few rays, else the colour map along the fin (the
/// yellow end left out: it is too faint on white).
pub(crate) fn ray_color(i: usize, count: usize) -> RGBColor {
    if count <= MAX_NAMED_RAYS { TAB10[i % TAB10.len()] } else { viridis(0.88 * i as f64 / (count - 1) as f64) }
}

/// A line of nominal width `width` in `color`.
pub(crate) fn line(color: RGBColor, width: i32) -> ShapeStyle {
    color.stroke_width((px(width) / 2).max(1) as u32 * 2)
}

/// How a curve is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stroke {
    Solid,
    Dashed,
    Dotted,
}

/// One curve of a panel: `y` against `x`.
pub(crate) struct Curve<'a> {
    pub label: Option<String>,
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub color: RGBColor,
    pub stroke: Stroke,
}

impl<'a> Curve<'a> {
    /// A solid labelled curve.
    pub fn solid(label: impl Into<String>, x: &'a [f64], y: &'a [f64], color: RGBColor) -> Self {
        Self { label: Some(label.into()), x, y, color, stroke: Stroke::Solid }
    }
}

/// A marked point, with a text placed where it collides with nothing.
pub(crate) struct Marker {
    pub x: f64,
    pub y: f64,
    pub color: RGBColor,
    pub text: Option<String>,
}

/// A legend entry drawn without a curve of its own (style keys, "… and K more").
pub(crate) struct LegendKey {
    pub label: String,
    pub color: RGBColor,
    pub stroke: Option<Stroke>,
}

impl LegendKey {
    /// A key for a dashed limit line.
    pub fn limit(label: impl Into<String>, color: RGBColor) -> Self {
        Self { label: label.into(), color, stroke: Some(Stroke::Dashed) }
    }
}

/// A colour bar naming the rays along the fin, in place of one legend entry per ray.
pub(crate) struct RayBar {
    /// Number of rays.
    pub count: usize,
    /// The quantity's symbol, e.g. `q` or `τ`.
    pub symbol: String,
}

/// One panel: curves, markers, legend keys and an optional ray colour bar.
pub(crate) struct Panel<'a> {
    pub caption: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub curves: Vec<Curve<'a>>,
    pub markers: Vec<Marker>,
    pub keys: Vec<LegendKey>,
    pub ray_bar: Option<RayBar>,
}

impl<'a> Panel<'a> {
    /// A panel with a caption and axis labels and nothing in it yet.
    pub fn new(caption: impl Into<String>, x_label: &'a str, y_label: &'a str) -> Self {
        Self {
            caption: caption.into(),
            x_label,
            y_label,
            curves: Vec::new(),
            markers: Vec::new(),
            keys: Vec::new(),
            ray_bar: None,
        }
    }

    /// A panel of one solid curve per ray against `x` ([`Panel::add_rays`]).
    pub fn of_rays(
        caption: &str,
        x_label: &'a str,
        y_label: &'a str,
        x: &'a [f64],
        columns: &'a [Vec<f64>],
        symbol: &str,
    ) -> Self {
        let mut panel = Self::new(caption, x_label, y_label);
        panel.add_rays(x, columns, symbol);
        panel
    }

    /// Adds one solid curve per ray coloured along the fin: labelled `{symbol}1`, … for a few
    /// rays, a colour bar for many.
    pub fn add_rays(&mut self, x: &'a [f64], columns: &'a [Vec<f64>], symbol: &str) {
        let count = columns.len();
        for (i, y) in columns.iter().enumerate() {
            let label = (count <= MAX_NAMED_RAYS).then(|| format!("{symbol}{}", i + 1));
            self.curves.push(Curve { label, x, y, color: ray_color(i, count), stroke: Stroke::Solid });
        }
        if count > MAX_NAMED_RAYS {
            self.ray_bar = Some(RayBar { count, symbol: symbol.to_string() });
        }
    }
}

/// `[min, max]` of the finite values, padded by 5 %, never empty.
pub(crate) fn padded_range<'a>(values: impl Iterator<Item = &'a f64>) -> (f64, f64) {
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
pub(crate) fn tick_decimals(lo: f64, hi: f64) -> usize {
    let step = (hi - lo) / 8.0;
    (-step.log10()).ceil().clamp(0.0, 10.0) as usize
}

/// A tick label with `decimals` decimals, without a "-0.00".
pub(crate) fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// The finite values of `values` without repeats (within 1e-12 relative), in order.
pub(crate) fn distinct(values: &[f64]) -> Vec<f64> {
    let mut kept: Vec<f64> = Vec::new();
    for &v in values {
        if v.is_finite() && !kept.iter().any(|k| (k - v).abs() <= 1e-12 * v.abs()) {
            kept.push(v);
        }
    }
    kept
}

/// Canvas rectangle `[x0, x1] × [y0, y1]`.
type Rect = (i32, i32, i32, i32);

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.0 < b.1 && b.0 < a.1 && a.2 < b.3 && b.2 < a.3
}

/// Whether the segment `p`–`q` meets the rectangle (Liang–Barsky clipping).
fn segment_meets(p: (f64, f64), q: (f64, f64), rect: &Rect) -> bool {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let edges = [
        (-dx, p.0 - f64::from(rect.0)),
        (dx, f64::from(rect.1) - p.0),
        (-dy, p.1 - f64::from(rect.2)),
        (dy, f64::from(rect.3) - p.1),
    ];
    for (pk, qk) in edges {
        if pk == 0.0 {
            if qk < 0.0 {
                return false;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// The legend's entries: the labelled curves (capped, the rest summarized), then the keys.
fn legend_entries(panel: &Panel<'_>) -> Vec<(String, RGBColor, Option<Stroke>)> {
    let labeled: Vec<&Curve<'_>> = panel.curves.iter().filter(|c| c.label.is_some()).collect();
    let slots = if labeled.len() + panel.keys.len() <= MAX_LEGEND_ENTRIES {
        labeled.len()
    } else {
        MAX_LEGEND_ENTRIES.saturating_sub(panel.keys.len() + 1)
    };
    let mut entries: Vec<(String, RGBColor, Option<Stroke>)> =
        labeled.iter().take(slots).map(|c| (c.label.clone().unwrap_or_default(), c.color, Some(c.stroke))).collect();
    entries.extend(panel.keys.iter().map(|k| (k.label.clone(), k.color, k.stroke)));
    if labeled.len() > slots {
        entries.push((format!("… and {} more", labeled.len() - slots), BLACK, None));
    }
    entries
}

/// Width of the legend strip, nominal pixels (0 without a legend).
fn legend_width(entries: &[(String, RGBColor, Option<Stroke>)], ray_bar: Option<&RayBar>) -> i32 {
    if entries.is_empty() && ray_bar.is_none() {
        return 0;
    }
    let longest = entries.iter().map(|(l, ..)| l.chars().count()).max().unwrap_or(0) as i32;
    (longest * 7 + 46).clamp(if ray_bar.is_some() { 96 } else { 70 }, 240)
}

/// Draws a legend glyph for `stroke` at canvas `(x, y)`, 22 nominal pixels wide.
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    color: RGBColor,
    stroke: Stroke,
) -> Result<()> {
    let segments: &[(i32, i32)] = match stroke {
        Stroke::Solid => &[(0, 22)],
        Stroke::Dashed => &[(0, 8), (14, 22)],
        Stroke::Dotted => &[(0, 2), (6, 8), (12, 14), (18, 20)],
    };
    for &(a, b) in segments {
        let path = PathElement::new(vec![(x + px(a), y), (x + px(b), y)], line(color, 2));
        area.draw(&path).map_err(plot_error)?;
    }
    Ok(())
}

/// Draws the legend (and the ray colour bar) into its strip, from canvas height `top`.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, RGBColor, Option<Stroke>)],
    ray_bar: Option<&RayBar>,
    top: i32,
) -> Result<()> {
    let text = |color: RGBColor| font(13).into_font().color(&color).pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = top;
    if let Some(bar) = ray_bar {
        // One swatch per ray, first ray at the top, with its first and last named.
        let height = px(150).min(px(8) * bar.count as i32);
        let cell = f64::from(height) / bar.count as f64;
        for i in 0..bar.count {
            let (y0, y1) = (y + (i as f64 * cell) as i32, y + ((i + 1) as f64 * cell).ceil() as i32);
            let swatch = Rectangle::new([(px(4), y0), (px(22), y1)], ray_color(i, bar.count).filled());
            area.draw(&swatch).map_err(plot_error)?;
        }
        area.draw(&Text::new(format!("{}1 (front)", bar.symbol), (px(28), y + px(5)), text(BLACK)))
            .map_err(plot_error)?;
        let last = format!("{}{}", bar.symbol, bar.count);
        area.draw(&Text::new(last, (px(28), y + height - px(5)), text(BLACK))).map_err(plot_error)?;
        y += height + px(16);
    }
    for (label, color, stroke) in entries {
        if let Some(stroke) = stroke {
            draw_glyph(area, (px(4), y), *color, *stroke)?;
        }
        area.draw(&Text::new(label.clone(), (px(30), y), text(BLACK))).map_err(plot_error)?;
        y += px(18);
    }
    Ok(())
}

/// The axes' ranges of a panel: x exactly over the curves (the time or phase axis needs no
/// padding unless it is a single point), y padded over the curves and markers.
fn panel_ranges(panel: &Panel<'_>) -> ((f64, f64), (f64, f64)) {
    let mut exact = (f64::INFINITY, f64::NEG_INFINITY);
    for &v in panel.curves.iter().flat_map(|c| c.x.iter()).filter(|v| v.is_finite()) {
        exact = (exact.0.min(v), exact.1.max(v));
    }
    let x = if exact.0 < exact.1 { exact } else { padded_range(panel.curves.iter().flat_map(|c| c.x.iter())) };
    let y = padded_range(panel.curves.iter().flat_map(|c| c.y.iter()).chain(panel.markers.iter().map(|m| &m.y)));
    (x, y)
}

/// Draws one panel into `area`: the chart on the left, its legend in a strip on the right.
pub(crate) fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, panel: &Panel<'_>) -> Result<()> {
    let entries = legend_entries(panel);
    let strip = px(legend_width(&entries, panel.ray_bar.as_ref()));
    let (width, _) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_horizontally(width as i32 - strip);

    let ((x_lo, x_hi), (y_lo, y_hi)) = panel_ranges(panel);

    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&panel.caption, font(18))
        .margin(px(12))
        .x_label_area_size(px(42))
        .y_label_area_size(px(74))
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(plot_error)?;
    let (x_decimals, y_decimals) = (tick_decimals(x_lo, x_hi), tick_decimals(y_lo, y_hi));
    chart
        .configure_mesh()
        .x_desc(panel.x_label)
        .y_desc(panel.y_label)
        .x_label_formatter(&|v| tick(*v, x_decimals))
        .y_label_formatter(&|v| tick(*v, y_decimals))
        .axis_desc_style(font(15))
        .label_style(font(13))
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(px(1) as u32 / 2))
        .light_line_style(RGBColor(240, 240, 240).stroke_width(px(1) as u32 / 2))
        .axis_style(RGBColor(90, 90, 90).stroke_width(px(1) as u32))
        .draw()
        .map_err(plot_error)?;
    // A zero line, where it is inside the range: forces and torques oscillate around it.
    if y_lo < 0.0 && y_hi > 0.0 {
        chart
            .draw_series(LineSeries::new([(x_lo, 0.0), (x_hi, 0.0)], line(RGBColor(150, 150, 150), 1)))
            .map_err(plot_error)?;
    }
    for curve in &panel.curves {
        let points =
            curve.x.iter().copied().zip(curve.y.iter().copied()).filter(|(x, y)| x.is_finite() && y.is_finite());
        let s = line(curve.color, 2);
        if curve.x.len() == 1 {
            chart.draw_series(points.clone().map(|p| Circle::new(p, px(3), s.filled()))).map_err(plot_error)?;
        }
        match curve.stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(points, s)),
            Stroke::Dashed => chart.draw_series(DashedLineSeries::new(points, px(8), px(6), s)),
            Stroke::Dotted => chart.draw_series(DashedLineSeries::new(points, px(2), px(4), s)),
        }
        .map_err(plot_error)?;
    }

    // Markers: every point; texts only where they meet no curve, no other text and stay inside.
    let (range_x, range_y) = chart.plotting_area().get_pixel_range();
    let to_canvas = |x: f64, y: f64| {
        let (cx, cy) = chart.backend_coord(&(x, y));
        (f64::from(cx), f64::from(cy))
    };
    let curve_segments: Vec<Vec<(f64, f64)>> = if panel.markers.iter().any(|m| m.text.is_some()) {
        panel
            .curves
            .iter()
            .map(|c| {
                c.x.iter()
                    .zip(c.y)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(&x, &y)| to_canvas(x, y))
                    .collect()
            })
            .collect()
    } else {
        Vec::new()
    };
    let meets_a_curve =
        |rect: &Rect| curve_segments.iter().any(|points| points.windows(2).any(|w| segment_meets(w[0], w[1], rect)));
    let mut taken: Vec<Rect> = Vec::new();
    for marker in &panel.markers {
        let dot = EmptyElement::at((marker.x, marker.y))
            + Circle::new((0, 0), px(5), marker.color.filled())
            + Circle::new((0, 0), px(5), BLACK.stroke_width(px(1) as u32 / 2));
        chart.draw_series(std::iter::once(dot)).map_err(plot_error)?;
        let Some(text) = &marker.text else { continue };
        let (x, y) = chart.backend_coord(&(marker.x, marker.y));
        let (w, h) = (px(text.chars().count() as i32 * 7 + 4), px(16));
        let candidates = [
            (px(8), -px(8) - h),
            (px(8), px(8)),
            (-px(8) - w, -px(8) - h),
            (-px(8) - w, px(8)),
            (px(8), -px(28) - h),
            (px(8), px(28)),
            (px(24), -px(52) - h),
            (px(24), px(52)),
            (-px(24) - w, -px(52) - h),
            (-px(24) - w, px(52)),
        ];
        let placement = candidates.into_iter().map(|(dx, dy)| (dx, dy, (x + dx, x + dx + w, y + dy, y + dy + h))).find(
            |(_, _, rect)| {
                rect.0 >= range_x.start
                    && rect.1 <= range_x.end
                    && rect.2 >= range_y.start
                    && rect.3 <= range_y.end
                    && !taken.iter().any(|r| overlaps(r, rect))
                    && !meets_a_curve(rect)
            },
        );
        let Some((dx, dy, rect)) = placement else { continue };
        taken.push(rect);
        let style = font(13).into_font().color(&marker.color).pos(Pos::new(HPos::Left, VPos::Center));
        let label = EmptyElement::at((marker.x, marker.y)) + Text::new(text.clone(), (dx + px(2), dy + h / 2), style);
        chart.draw_series(std::iter::once(label)).map_err(plot_error)?;
    }
    if strip > 0 {
        // The chart's pixel ranges are absolute; the strip draws in its own coordinates.
        let top = range_y.start - legend_area.get_base_pixel().1;
        draw_legend(&legend_area, &entries, panel.ray_bar.as_ref(), top + px(8))?;
    }
    Ok(())
}

/// An SVG of nominal `size` pixels drawn by `draw` on a canvas [`SCALE`] times larger, under a
/// title of nominal font size `title.1`.
pub(crate) fn render_with(
    size: (u32, u32),
    title: (&str, i32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<String> {
    let canvas = (size.0 * SCALE as u32, size.1 * SCALE as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, canvas).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title.0, font(title.1)).map_err(plot_error)?;
        draw(&root)?;
        root.present().map_err(plot_error)?;
    }
    // Shown at the nominal size: the viewBox keeps the canvas coordinates.
    let canvas_size = format!("width=\"{}\" height=\"{}\"", canvas.0, canvas.1);
    if !svg.starts_with(&format!("<svg {canvas_size}")) {
        return Err(PlotError("unexpected SVG header from the drawing backend".into()));
    }
    Ok(svg.replacen(&canvas_size, &format!("width=\"{}\" height=\"{}\"", size.0, size.1), 1))
}

/// Draws `panels` on a `rows × columns` grid of an SVG of nominal `size` pixels.
pub(crate) fn render(
    panels: &[Panel<'_>],
    grid: (usize, usize),
    size: (u32, u32),
    title: (&str, i32),
) -> Result<String> {
    render_with(size, title, |root| {
        for (area, panel) in root.split_evenly(grid).iter().zip(panels) {
            draw_panel(area, panel)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers() {
        assert_eq!(tick(-0.0001, 2), "0.00");
        assert_eq!(tick(-0.5, 1), "-0.5");
        assert_eq!(padded_range([2.0, 2.0].iter()), (1.8, 2.2));
        assert_eq!(padded_range([f64::NAN].iter()), (-1.0, 1.0));
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(ray_color(3, 8), TAB10[3]);
        // Many rays: every ray its own colour, the first and last far apart.
        let colors: Vec<RGBColor> = (0..32).map(|i| ray_color(i, 32)).collect();
        assert!(colors.windows(2).all(|w| w[0] != w[1]));
        let (a, b) = (colors[0], colors[31]);
        assert!((i32::from(a.1) - i32::from(b.1)).abs() > 150, "{a:?} {b:?}");
    }

    #[test]
    fn segments_meet_rectangles_they_cross() {
        let rect = (10, 20, 10, 20);
        assert!(segment_meets((0.0, 15.0), (30.0, 15.0), &rect), "crosses without a vertex inside");
        assert!(segment_meets((12.0, 12.0), (13.0, 13.0), &rect), "inside");
        assert!(!segment_meets((0.0, 0.0), (30.0, 5.0), &rect), "passes below");
        assert!(!segment_meets((0.0, 30.0), (30.0, 30.0), &rect));
    }

    #[test]
    fn figures_are_drawn_on_a_finer_canvas_and_shown_at_their_size() {
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0, 0.5];
        let mut panel = Panel::new("p", "x", "y");
        panel.curves.push(Curve::solid("curve", &x, &y, TAB10[0]));
        let svg = render(&[panel], (1, 1), (300, 200), ("t", 20)).unwrap();
        assert!(svg.starts_with("<svg width=\"300\" height=\"200\" viewBox=\"0 0 1200 800\""), "{}", &svg[..80]);
        assert!(svg.contains(">\ncurve\n</text>") || svg.contains(">curve</text>"), "the legend names the curve");
    }
}
