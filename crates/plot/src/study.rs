//! The figure of a merged design study ([`study_svg`]): a heatmap of the objective over two
//! axes, one panel per combination of the other axes' values, or curves over one axis.

use crate::panel::{Curve, FONT, Panel, Stroke, TAB10, render, viridis};
use crate::{Result, plot_error};
use finopt_study::merge::value_text;
use finopt_study::{StudyQuantity, StudyTable};
use plotters::prelude::*;

/// Most panels drawn; a study with more combinations of its other axes is refused.
const MAX_PANELS: usize = 12;

/// The distinct values of every axis column, in order of first appearance.
fn distinct_values(table: &StudyTable) -> Vec<Vec<String>> {
    (0..table.columns.len())
        .map(|c| {
            let mut values: Vec<String> = Vec::new();
            for row in &table.rows {
                let text = value_text(&row.axes[c]);
                if !values.contains(&text) {
                    values.push(text);
                }
            }
            values
        })
        .collect()
}

/// `value` with 3 significant digits.
fn short(value: f64) -> String {
    finopt_numerics::display::sig(value, 3)
}

/// The study's `quantity`: a heatmap over the first two axes with more than one value (a panel per
/// combination of the other such axes' values; grey cells are not verified feasible), or a curve
/// over the one such axis.
pub fn study_svg(table: &StudyTable, quantity: StudyQuantity, title: &str) -> Result<String> {
    let values = distinct_values(table);
    let varying: Vec<usize> = (0..values.len()).filter(|&c| values[c].len() > 1).collect();
    let text = |row: &finopt_study::merge::StudyRow, c: usize| value_text(&row.axes[c]);
    let mut svg = String::new();
    match varying.as_slice() {
        [] => return Err(plot_error("nothing to plot: no axis of the study has two values")),
        [axis] => {
            let axis = *axis;
            let numeric: Option<Vec<f64>> = values[axis].iter().map(|v| v.parse().ok()).collect();
            let (x, y): (Vec<f64>, Vec<f64>) = table
                .rows
                .iter()
                .map(|row| {
                    let k = values[axis].iter().position(|v| *v == text(row, axis)).unwrap_or(0);
                    (numeric.as_ref().map_or(k as f64, |n| n[k]), quantity.of(row).unwrap_or(f64::NAN))
                })
                .unzip();
            let x_label = table.columns[axis].clone();
            let mut panel = Panel::new(format!("{} by cell", quantity.label()), &x_label, quantity.label());
            panel.curves.push(Curve { label: None, x: &x, y: &y, color: TAB10[0], stroke: Stroke::Solid });
            return render(&[panel], (1, 1), (900, 600), (title, 22));
        }
        [x_axis, y_axis, others @ ..] => {
            let (x_axis, y_axis) = (*x_axis, *y_axis);
            // Panels: the combinations of the other varying axes, in order of first appearance.
            let mut panels: Vec<Vec<String>> = Vec::new();
            for row in &table.rows {
                let key: Vec<String> = others.iter().map(|&c| text(row, c)).collect();
                if !panels.contains(&key) {
                    panels.push(key);
                }
            }
            if panels.len() > MAX_PANELS {
                return Err(plot_error(format!(
                    "{} panels (more than {MAX_PANELS}): give a study of at most 2 + a few axes",
                    panels.len()
                )));
            }
            let finite = table.rows.iter().filter_map(|r| quantity.of(r));
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            let columns = panels.len().min(2);
            let rows = panels.len().div_ceil(columns);
            let root =
                SVGBackend::with_string(&mut svg, (700 * columns as u32, 90 + 480 * rows as u32)).into_drawing_area();
            root.fill(&WHITE).map_err(plot_error)?;
            let root = root
                .titled(&format!("{title}: {} (colour: {} to {})", quantity.label(), short(lo), short(hi)), (FONT, 22))
                .map_err(plot_error)?;
            let (nx, ny) = (values[x_axis].len(), values[y_axis].len());
            for (area, key) in root.split_evenly((rows, columns)).iter().zip(&panels) {
                let caption: Vec<String> =
                    others.iter().zip(key).map(|(&c, v)| format!("{} = {v}", table.columns[c])).collect();
                let mut chart = ChartBuilder::on(area)
                    .caption(caption.join(", "), (FONT, 18))
                    .margin(12)
                    .x_label_area_size(45)
                    .y_label_area_size(70)
                    .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
                    .map_err(plot_error)?;
                let label_of = |axis: usize, n: usize| {
                    let labels = values[axis].clone();
                    move |v: &f64| {
                        let k = (v - 0.5).round();
                        if (v - 0.5 - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
                            labels[k as usize].clone()
                        } else {
                            String::new()
                        }
                    }
                };
                let (x_format, y_format) = (label_of(x_axis, nx), label_of(y_axis, ny));
                chart
                    .configure_mesh()
                    .disable_mesh()
                    .x_labels(2 * nx + 1)
                    .y_labels(2 * ny + 1)
                    .x_label_formatter(&x_format)
                    .y_label_formatter(&y_format)
                    .x_desc(table.columns[x_axis].as_str())
                    .y_desc(table.columns[y_axis].as_str())
                    .label_style((FONT, 14))
                    .draw()
                    .map_err(plot_error)?;
                for row in table.rows.iter().filter(|r| others.iter().map(|&c| text(r, c)).eq(key.iter().cloned())) {
                    let i = values[x_axis].iter().position(|v| *v == text(row, x_axis)).unwrap_or(0) as f64;
                    let j = values[y_axis].iter().position(|v| *v == text(row, y_axis)).unwrap_or(0) as f64;
                    let value = quantity.of(row);
                    let color = match value {
                        Some(v) if row.feasible => viridis(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 }),
                        _ => RGBColor(190, 190, 190),
                    };
                    chart
                        .draw_series(std::iter::once(Rectangle::new([(i, j), (i + 1.0, j + 1.0)], color.filled())))
                        .map_err(plot_error)?;
                    let label = value.map_or("—".to_string(), short);
                    let ink = if color.1 > 150 { BLACK } else { WHITE };
                    let style = TextStyle::from((FONT, 14).into_font()).color(&ink).pos(
                        plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        ),
                    );
                    chart
                        .draw_series(std::iter::once(Text::new(label, (i + 0.5, j + 0.5), style)))
                        .map_err(plot_error)?;
                }
            }
            root.present().map_err(plot_error)?;
        }
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_problems::gait::{FamilyName, GaitDocument};
    use finopt_study::merge::StudyRow;

    fn table(points: &[(f64, f64, &str, f64, usize)]) -> StudyTable {
        let rows = points
            .iter()
            .enumerate()
            .map(|(cell, &(x, y, family, objective, ray_count))| StudyRow {
                cell,
                axes: vec![x.into(), y.into(), family.into()],
                objective: Some(objective),
                mean_thrust_n: Some(objective),
                mean_power_w: Some(1.0),
                feasible: objective > 0.0,
                margins: Vec::new(),
                gap_relative: None,
                status: "converged".into(),
                starts: 1,
                starts_at_best: 1,
                gait: GaitDocument {
                    family: FamilyName::TravelingSine,
                    ray_count,
                    frequency_hz: 2.0,
                    harmonics: None,
                    offset: false,
                    parameters: Default::default(),
                },
            })
            .collect();
        StudyTable {
            study: "s".into(),
            cell_count: points.len(),
            columns: vec!["fin.ray_count".into(), "membrane.spacing_m".into(), "optimize.family".into()],
            margin_kinds: Vec::new(),
            rows,
            missing: Vec::new(),
        }
    }

    /// The text of every `<text>` element.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| Some(t.split_once('>')?.1.split_once("</text>")?.0.trim().to_string()))
            .collect()
    }

    #[test]
    fn heatmaps_have_a_panel_per_other_value_and_label_every_cell() {
        let t = table(&[
            (2.0, 0.06, "sine", 0.4, 2),
            (2.0, 0.08, "sine", 0.6, 2),
            (4.0, 0.06, "sine", 1.2, 4),
            (4.0, 0.08, "sine", -1.0, 4),
            (2.0, 0.06, "fourier", 0.5, 2),
        ]);
        let svg = study_svg(&t, StudyQuantity::ObjectivePerRay, "s").unwrap();
        let labels = texts(&svg);
        let has = |label: &str| labels.iter().filter(|t| *t == label).count();
        assert_eq!((has("optimize.family = sine"), has("optimize.family = fourier")), (1, 1), "{labels:?}");
        // Per ray: 0.4 N over 2 rays, 0.6 N over 2 and 1.2 N over 4, -1.0 N over 4, 0.5 N over 2.
        assert_eq!((has("0.200"), has("0.300"), has("-0.250"), has("0.250")), (1, 2, 1, 1), "{labels:?}");
        assert!(svg.contains("rgb(190,190,190)") || svg.contains("#BEBEBE"), "the infeasible cell is grey");
        let svg = study_svg(&t, StudyQuantity::Objective, "s").unwrap();
        assert_eq!(texts(&svg).iter().filter(|t| *t == "1.20").count(), 1);
    }

    #[test]
    fn one_varying_axis_is_a_curve_and_none_is_refused() {
        let t = table(&[(2.0, 0.06, "sine", 0.4, 2), (2.0, 0.08, "sine", 0.6, 2)]);
        assert!(study_svg(&t, StudyQuantity::Objective, "s").unwrap().contains("objective by cell"));
        let t = table(&[(2.0, 0.06, "sine", 0.4, 2)]);
        assert!(study_svg(&t, StudyQuantity::Objective, "s").unwrap_err().0.contains("nothing to plot"));
    }
}
