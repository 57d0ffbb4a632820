//! A heatmap panel: one cell per grid point of two axes, coloured by value (viridis) with a
//! colour bar beside it; cells can be faded (e.g. gaits that exceed a limit) and points marked.

use crate::Result;
use crate::panel::{Marker, font, line, padded_range, px, tick, tick_decimals, viridis};
use crate::plot_error;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Width of the colour-bar strip, nominal pixels.
const BAR_STRIP: i32 = 120;

/// The values of a grid over two axes, and how to draw them.
pub(crate) struct Heatmap<'a> {
    pub caption: String,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// The colour bar's label, with its unit.
    pub value_label: &'a str,
    /// The x axis values (cell centres), any order.
    pub x: &'a [f64],
    /// The y axis values (cell centres), any order.
    pub y: &'a [f64],
    /// `value(ix, iy)`.
    pub values: Vec<f64>,
    /// Cells drawn faded, indexed as `values` (None: none).
    pub faded: Option<Vec<bool>>,
    /// What a faded cell means, for the legend.
    pub faded_label: Option<String>,
    /// Points marked on top.
    pub markers: Vec<Marker>,
}

impl Heatmap<'_> {
    /// Index of cell `(ix, iy)` in `values`.
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.x.len() + ix
    }
}

/// The edges of cells centred on `values` (sorted), half-way between neighbours.
fn edges(values: &[f64]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<f64> = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let half = |k: usize| match (k.checked_sub(1).map(|j| sorted[j]), sorted.get(k + 1)) {
        (Some(a), Some(&b)) => ((sorted[k] - a) / 2.0, (b - sorted[k]) / 2.0),
        (Some(a), None) => ((sorted[k] - a) / 2.0, (sorted[k] - a) / 2.0),
        (None, Some(&b)) => ((b - sorted[k]) / 2.0, (b - sorted[k]) / 2.0),
        (None, None) => (0.5_f64.max(sorted[k].abs() * 0.1), 0.5_f64.max(sorted[k].abs() * 0.1)),
    };
    values
        .iter()
        .map(|v| {
            let k = sorted.iter().position(|s| s == v).unwrap_or(0);
            let (below, above) = half(k);
            (v - below, v + above)
        })
        .collect()
}

/// Draws the heatmap into `area`: cells, faded cells, markers, and the colour bar on the right.
pub(crate) fn draw_heatmap<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, map: &Heatmap<'_>) -> Result<()> {
    let (width, _) = area.dim_in_pixel();
    let (chart_area, bar_area) = area.split_horizontally(width as i32 - px(BAR_STRIP));
    let (x_edges, y_edges) = (edges(map.x), edges(map.y));
    let x_range = x_edges.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| (lo.min(e.0), hi.max(e.1)));
    let y_range = y_edges.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| (lo.min(e.0), hi.max(e.1)));
    let (v_lo, v_hi) = padded_range(map.values.iter());
    let (v_lo, v_hi) = {
        // The bar spans the data exactly (the padding is for axes).
        let (lo, hi) = map
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if lo < hi { (lo, hi) } else { (v_lo, v_hi) }
    };
    let color_of = |v: f64| if v.is_finite() { viridis((v - v_lo) / (v_hi - v_lo)) } else { RGBColor(200, 200, 200) };

    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&map.caption, font(18))
        .margin(px(12))
        .x_label_area_size(px(42))
        .y_label_area_size(px(74))
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(plot_error)?;
    let (xd, yd) = (tick_decimals(x_range.0, x_range.1), tick_decimals(y_range.0, y_range.1));
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(map.x_label)
        .y_desc(map.y_label)
        .x_label_formatter(&|v| tick(*v, xd))
        .y_label_formatter(&|v| tick(*v, yd))
        .axis_desc_style(font(15))
        .label_style(font(13))
        .draw()
        .map_err(plot_error)?;
    for (iy, ye) in y_edges.iter().enumerate() {
        for (ix, xe) in x_edges.iter().enumerate() {
            let k = map.index(ix, iy);
            let cell = Rectangle::new([(xe.0, ye.0), (xe.1, ye.1)], color_of(map.values[k]).filled());
            chart.draw_series(std::iter::once(cell)).map_err(plot_error)?;
            if map.faded.as_ref().is_some_and(|f| f[k]) {
                let veil = Rectangle::new([(xe.0, ye.0), (xe.1, ye.1)], WHITE.mix(0.62).filled());
                chart.draw_series(std::iter::once(veil)).map_err(plot_error)?;
            }
        }
    }
    for marker in &map.markers {
        let dot = EmptyElement::at((marker.x, marker.y))
            + Circle::new((0, 0), px(6), marker.color.filled())
            + Circle::new((0, 0), px(6), WHITE.stroke_width(px(1) as u32));
        chart.draw_series(std::iter::once(dot)).map_err(plot_error)?;
        if let Some(text) = &marker.text {
            let (cx, _) = chart.backend_coord(&(marker.x, marker.y));
            let (range_x, _) = chart.plotting_area().get_pixel_range();
            let room_right = range_x.end - cx > px(text.chars().count() as i32 * 7 + 20);
            let (dx, h) = if room_right { (px(10), HPos::Left) } else { (-px(10), HPos::Right) };
            let style = font(13).into_font().color(&BLACK).pos(Pos::new(h, VPos::Center));
            let label = EmptyElement::at((marker.x, marker.y))
                + Rectangle::new(
                    [
                        (if room_right { dx - px(2) } else { dx - px(text.chars().count() as i32 * 7 + 2) }, -px(9)),
                        (if room_right { dx + px(text.chars().count() as i32 * 7 + 2) } else { dx + px(2) }, px(9)),
                    ],
                    WHITE.mix(0.8).filled(),
                )
                + Text::new(text.clone(), (dx, 0), style);
            chart.draw_series(std::iter::once(label)).map_err(plot_error)?;
        }
    }

    // The colour bar: the value range top to bottom, five ticks, the label and the fade key.
    let (_, range_y) = chart.plotting_area().get_pixel_range();
    // The chart's pixel ranges are absolute; the strip draws in its own coordinates.
    let base = bar_area.get_base_pixel().1;
    let (top, bottom) = (range_y.start - base, range_y.end - base);
    let steps = 96;
    for k in 0..steps {
        let y0 = bottom - (f64::from(bottom - top) * k as f64 / steps as f64) as i32;
        let y1 = bottom - (f64::from(bottom - top) * (k + 1) as f64 / steps as f64) as i32;
        let t = (k as f64 + 0.5) / steps as f64;
        bar_area.draw(&Rectangle::new([(px(6), y1), (px(24), y0)], viridis(t).filled())).map_err(plot_error)?;
    }
    bar_area.draw(&Rectangle::new([(px(6), top), (px(24), bottom)], line(BLACK, 1))).map_err(plot_error)?;
    let decimals = tick_decimals(v_lo, v_hi);
    let text = |h| font(12).into_font().color(&BLACK).pos(Pos::new(h, VPos::Center));
    for k in 0..=4 {
        let v = v_lo + (v_hi - v_lo) * f64::from(k) / 4.0;
        let y = bottom - (f64::from(bottom - top) * f64::from(k) / 4.0) as i32;
        bar_area.draw(&PathElement::new(vec![(px(24), y), (px(28), y)], line(BLACK, 1))).map_err(plot_error)?;
        bar_area.draw(&Text::new(tick(v, decimals), (px(31), y), text(HPos::Left))).map_err(plot_error)?;
    }
    let label_style = font(13).into_font().color(&BLACK).pos(Pos::new(HPos::Left, VPos::Bottom));
    bar_area.draw(&Text::new(map.value_label.to_string(), (px(2), top - px(8)), label_style)).map_err(plot_error)?;
    if let Some(label) = &map.faded_label {
        let y = bottom + px(20);
        bar_area
            .draw(&Rectangle::new([(px(6), y - px(7)), (px(24), y + px(7))], viridis(0.6).filled()))
            .map_err(plot_error)?;
        bar_area
            .draw(&Rectangle::new([(px(6), y - px(7)), (px(15), y + px(7))], WHITE.mix(0.62).filled()))
            .map_err(plot_error)?;
        bar_area.draw(&Text::new(label.clone(), (px(28), y), text(HPos::Left))).map_err(plot_error)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_meet_half_way_between_their_centres() {
        assert_eq!(edges(&[0.0, 10.0, 30.0]), vec![(-5.0, 5.0), (5.0, 20.0), (20.0, 40.0)]);
        // Any order: each value keeps its own cell.
        assert_eq!(edges(&[30.0, 0.0, 10.0]), vec![(20.0, 40.0), (-5.0, 5.0), (5.0, 20.0)]);
        assert_eq!(edges(&[2.0]), vec![(1.5, 2.5)]);
    }
}
