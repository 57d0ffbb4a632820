//! Reports for people: the aligned text tables and lines `finopt check`, `evaluate` and
//! `optimize` print (and Python's `Problem.report()`), built once here for every front.
//!
//! [`problem_report`] describes a problem file: the fin (rays, membranes, fluid, carriage), its
//! default gait, the limits, the optimization (family, frequency, objective, variables with
//! their bounds and start, constraint rows per kind) and the start point's objective and worst
//! margins with the true Coulomb sign. [`constraint_table`] is the per-kind margin table the
//! reports share.

use crate::Problem;
use crate::constraints::{
    ConstraintKind, KindReport, all_within_tolerance, constraint_counts, limit_unit, within_tolerance, worst_by_kind,
};
use crate::gait::{Gait, GaitFamily, degrees_of, describe};
use crate::optimization::{EvaluationRequest, LimitMode, Limits, OptimizationProblem};
use finopt_model::{CoefficientBox, FinParams, MembraneParams, RayParams, SurfaceElement};

pub use finopt_numerics::display::{num, num_digits, sig};

/// Variables listed in one column up to this count; more are laid out in several columns.
const ONE_COLUMN_VARIABLES: usize = 16;
/// Columns of the variable table for larger problems.
const VARIABLE_COLUMNS: usize = 3;

/// The report of `problem` read from `path` (as `finopt check` prints it, a line each).
pub fn problem_report(problem: &Problem, path: &str) -> Vec<String> {
    let mut lines = vec![format!("problem: {} ({path})", problem.name)];
    if !problem.description.is_empty() {
        lines.push(format!("  {}", problem.description));
    }
    fin_lines(&problem.fin, &mut lines);
    if let Some(wave) = &problem.gait {
        let gait = Gait::from_traveling_wave(problem.ray_count(), wave);
        lines.push(format!("gait ([gait], traveling sine): {}", describe(&gait)));
    }
    limit_lines(&problem.limits, &mut lines);
    match &problem.optimization {
        None => lines.push(
            "simulation problem: no [optimize] section (variables: none); use simulate, sweep or evaluate --gait"
                .to_string(),
        ),
        Some(optimization) => optimization_lines(optimization, &mut lines),
    }
    lines
}

/// Rows of cells as aligned lines: columns padded to their widest cell (by characters),
/// `right[c]` right-aligns column c; each line is indented by `indent`.
pub fn table(rows: &[Vec<String>], right: &[bool], indent: &str) -> Vec<String> {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let mut widths = vec![0; columns];
    for row in rows {
        for (c, cell) in row.iter().enumerate() {
            widths[c] = widths[c].max(cell.chars().count());
        }
    }
    rows.iter()
        .map(|row| {
            let cells: Vec<String> = row
                .iter()
                .enumerate()
                .map(|(c, cell)| {
                    // Padded by hand: format!'s width is limited to u16.
                    let pad = " ".repeat(widths[c] - cell.chars().count());
                    if right.get(c).copied().unwrap_or(false) { format!("{pad}{cell}") } else { format!("{cell}{pad}") }
                })
                .collect();
            format!("{indent}{}", cells.join("  ").trim_end())
        })
        .collect()
}

/// `ray 3, t = 0.0234 s, + side` (a separation names its pair of rays; a period constraint
/// `over the period`; a torque under an uncertainty box adds its vertex, `at C_n = 3.08, …`).
pub fn location(report: &KindReport, uncertainty: Option<&CoefficientBox>) -> String {
    match (report.ray, report.time_s) {
        (Some(ray), Some(t)) => {
            let rays = match report.kind {
                ConstraintKind::Separation => format!("rays {}-{}", ray + 1, ray + 2),
                _ => format!("ray {}", ray + 1),
            };
            let side = if report.side == Some(-1) { "−" } else { "+" };
            let vertex = match (report.vertex, uncertainty) {
                (Some(v), Some(b)) => format!(", at {}", b.describe_vertex(v)),
                _ => String::new(),
            };
            format!("{rays}, t = {} s, {side} side{vertex}", num(t))
        }
        _ => "over the period".to_string(),
    }
}

/// `torque limits hold for every C_n ∈ [2.52, 3.08], C_a ∈ [0.9, 1.1] ([uncertainty], 4
/// vertices)`, or None without a box.
pub fn uncertainty_line(limits: &Limits) -> Option<String> {
    let b = limits.uncertainty.as_ref()?;
    Some(format!(
        "torque limits hold for every {} ([uncertainty], {} vertices; the objective at the fin's values)",
        b.describe(),
        b.vertex_count()
    ))
}

/// The per-kind table: kind, rows, worst c, the quantity there, its limit and where (under an
/// `uncertainty` box, at which vertex).
pub fn constraint_table(reports: &[KindReport], uncertainty: Option<&CoefficientBox>, indent: &str) -> Vec<String> {
    let mut rows = vec![["kind", "rows", "worst c", "value", "limit", "where", ""].map(String::from).to_vec()];
    for r in reports {
        let unit = limit_unit(r.kind);
        rows.push(vec![
            r.kind.name().to_string(),
            r.rows.to_string(),
            num(r.worst_margin),
            // One digit more than the margin's: 0.5000002 N m shows a violation of 3.6e-7.
            format!("{} {unit}", num_digits(r.value, 7)),
            format!("{} {unit}", num(r.limit)),
            location(r, uncertainty),
            status(r.worst_margin).to_string(),
        ]);
    }
    table(&rows, &[false, true, true, true, true, false, false], indent)
}

/// Where the per-instant limits are evaluated, for the reports' headings.
pub fn limit_mode_text(mode: LimitMode) -> &'static str {
    match mode {
        LimitMode::Continuous => "limits at every instant",
        LimitMode::Sampled => "limits at the samples",
    }
}

/// `ok`, `active` (within 1e-6 of its limit), `active (within tolerance)` (over it by at most the
/// 1e-7 feasibility tolerance) or `VIOLATED` (also for NaN).
fn status(worst_margin: f64) -> &'static str {
    if !within_tolerance(worst_margin) {
        "VIOLATED"
    } else if worst_margin > 0.0 {
        "active (within tolerance)"
    } else if worst_margin >= -1e-6 {
        "active"
    } else {
        "ok"
    }
}

fn ray_text(r: &RayParams) -> String {
    format!(
        "m = {} kg, l = {} m, I = {} kg m², b = {} N m s/rad, kc = {} N m",
        num(r.mass_kg),
        num(r.length_m),
        num(r.inertia_kg_m2),
        num(r.viscous_friction_nm_s_rad),
        num(r.coulomb_friction_nm)
    )
}

fn membrane_text(m: &MembraneParams) -> String {
    format!(
        "spacing D = {} m, h = {}..{} m, Eζ = {} N/m, ν = {}, α = {}",
        num(m.spacing_m),
        num(m.h_min_m),
        num(m.h_max_m),
        num(m.stiffness_n_m),
        num(m.poisson_ratio),
        num(m.tension_ratio)
    )
}

/// Rays, membranes, fluid, carriage: one line for identical entries, else one per entry.
fn fin_lines(fin: &FinParams, lines: &mut Vec<String>) {
    let n = fin.rays.len();
    let length: f64 = fin.membranes.iter().map(|m| m.spacing_m).sum();
    let friction = if fin.coulomb_smoothing_rad_s > 0.0 {
        format!("smooth Coulomb friction ε = {} rad/s", num(fin.coulomb_smoothing_rad_s))
    } else {
        "true Coulomb sign".to_string()
    };
    lines.push(format!(
        "fin: {n} rays, {} membrane unit{}, {} m from first to last joint, gravity {} m/s², {friction}",
        n - 1,
        if n == 2 { "" } else { "s" },
        num(length),
        num(fin.gravity_m_s2)
    ));
    if fin.rays.iter().all(|r| *r == fin.rays[0]) {
        lines.push(format!("  rays (every ray): {}", ray_text(&fin.rays[0])));
    } else {
        for (i, r) in fin.rays.iter().enumerate() {
            lines.push(format!("  ray {}: {}", i + 1, ray_text(r)));
        }
    }
    if fin.membranes.iter().all(|m| *m == fin.membranes[0]) {
        lines.push(format!("  membranes (every unit): {}", membrane_text(&fin.membranes[0])));
    } else {
        for (k, m) in fin.membranes.iter().enumerate() {
            lines.push(format!("  membrane {} (rays {}-{}): {}", k + 1, k + 1, k + 2, membrane_text(m)));
        }
    }
    let surface = match fin.fluid.surface_element {
        SurfaceElement::Exact => "exact",
        SurfaceElement::Paper => "paper",
    };
    lines.push(format!(
        "  fluid: ρ = {} kg/m³, Cn = {}, added mass Ca = {}, surface element {surface}",
        num(fin.fluid.density_kg_m3),
        num(fin.fluid.drag_coefficient),
        num(fin.fluid.added_mass_coefficient)
    ));
    let c = &fin.carriage;
    lines.push(format!(
        "  carriage: M0 = {} kg, b0 = {} N s/m, kc0 = {} N (clamped in simulate, evaluate and optimize)",
        num(c.mass_kg),
        num(c.viscous_friction_n_s_m),
        num(c.coulomb_friction_n)
    ));
}

fn limit_lines(limits: &Limits, lines: &mut Vec<String>) {
    let mut items = Vec::new();
    if let Some(torque) = &limits.torque_nm {
        if torque.iter().all(|t| *t == torque[0]) {
            items.push(format!("|τ_i| ≤ {} N m (every ray)", num(torque[0])));
        } else {
            let each: Vec<String> = torque.iter().map(|t| num(*t)).collect();
            items.push(format!("|τ_i| ≤ [{}] N m", each.join(", ")));
        }
    }
    if let Some(v) = limits.speed_rad_s {
        items.push(format!("|q̇_i| ≤ {} rad/s", num(v)));
    }
    if let Some(v) = limits.angle_rad {
        items.push(format!("|q_i| ≤ {}°", num(degrees_of(v))));
    }
    if let Some(v) = limits.separation_rad {
        items.push(format!("|q_i − q_i+1| ≤ {}°", num(degrees_of(v))));
    }
    if let Some(v) = limits.mean_thrust_min_n {
        items.push(format!("mean thrust ≥ {} N", num(v)));
    }
    if let Some(v) = limits.mean_power_max_w {
        items.push(format!("mean positive power ≤ {} W", num(v)));
    }
    if items.is_empty() {
        lines.push("limits: none".to_string());
    } else {
        lines.push(format!("limits: {}", items.join(", ")));
    }
    lines.extend(uncertainty_line(limits).map(|l| format!("  {l}")));
}

fn optimization_lines(o: &OptimizationProblem, lines: &mut Vec<String>) {
    let l = &o.layout;
    let shape = match l.family {
        GaitFamily::TravelingSine => "amplitude and phase shift".to_string(),
        GaitFamily::PerRaySine => "an amplitude per ray, a phase per ray after the first".to_string(),
        GaitFamily::Fourier(series) => format!("K = {} harmonics per ray", series.harmonics),
        GaitFamily::WaveShape(series) => {
            format!("one shared shape of K = {} harmonics and a phase shift", series.harmonics)
        }
    };
    let offset = match l.family.series() {
        Some(series) if series.offset => ", with offset",
        Some(_) => ", no offset",
        None => "",
    };
    lines.push(format!("optimization ([optimize]): family {} ({shape}{offset})", l.family.name()));
    let frequency = if l.frequency_is_parameter {
        let k = o.variable_count() - 1;
        format!("variable in [{}, {}] Hz (the last variable)", num(o.lower[k]), num(o.upper[k]))
    } else {
        format!("fixed {} Hz", num(o.fixed_frequency_hz))
    };
    lines.push(format!("  frequency: {frequency}"));
    lines.push(format!("  objective: maximize {} ({})", o.objective.name(), o.objective.unit()));
    lines.push(format!(
        "  {} samples per period; gradient solvers use smooth Coulomb friction ε = {} rad/s, reports the true sign",
        o.samples_per_period,
        num(o.smoothed_fin.coulomb_smoothing_rad_s())
    ));

    // Variables: name, bounds, start; in several columns when there are many.
    let count = o.variable_count();
    lines.push(format!("variables: {count}"));
    let columns = if count > ONE_COLUMN_VARIABLES { VARIABLE_COLUMNS } else { 1 };
    let per_column = count.div_ceil(columns);
    let mut rows = vec![Vec::new(); per_column + 1];
    for c in 0..columns {
        rows[0].extend(["name", "lower", "upper", "start"].map(String::from));
        if c + 1 < columns {
            rows[0].push("|".to_string());
        }
        for r in 0..per_column {
            let k = c * per_column + r;
            let cells = if k < count {
                // Rounding noise of the seed's conversion (sin 180° = 1.2e-16) shows as 0.
                let scale = o.lower[k].abs().max(o.upper[k].abs()).max(1.0);
                let start = if o.start[k].abs() < 1e-12 * scale { 0.0 } else { o.start[k] };
                [o.variable_names[k].clone(), num(o.lower[k]), num(o.upper[k]), num(start)]
            } else {
                [String::new(), String::new(), String::new(), String::new()]
            };
            rows[r + 1].extend(cells);
            if c + 1 < columns {
                rows[r + 1].push("|".to_string());
            }
        }
    }
    let right: Vec<bool> = (0..rows[0].len()).map(|i| i % 5 != 0 && i % 5 != 4).collect();
    lines.extend(table(&rows, &right, "  "));

    // Constraint rows per kind.
    let m = o.samples_per_period;
    let counts = constraint_counts(o, m);
    let total: usize = counts.iter().map(|c| c.rows).sum();
    if counts.is_empty() {
        lines.push("constraints: none (no [limits])".to_string());
    } else {
        lines.push(format!(
            "constraints: {total} rows (c ≤ 0, each scaled by its limit; {})",
            limit_mode_text(o.limit_mode)
        ));
        let rows: Vec<Vec<String>> = counts
            .iter()
            .map(|c| {
                let how = if c.rows_per_sample == 0 {
                    "period constraint".to_string()
                } else {
                    let vertices = match (&o.limits.uncertainty, c.kind) {
                        (Some(b), ConstraintKind::Torque) => b.vertex_count(),
                        _ => 1,
                    };
                    let per = c.rows_per_sample / 2 / vertices;
                    let what = if c.kind == ConstraintKind::Separation { "ray pairs" } else { "rays" };
                    let over = if vertices > 1 { format!(" × {vertices} vertices") } else { String::new() };
                    format!("{} rows per sample (± × {per} {what}{over}) × {} samples", c.rows_per_sample, c.samples)
                };
                vec![c.kind.name().to_string(), how, "=".to_string(), c.rows.to_string()]
            })
            .collect();
        lines.extend(table(&rows, &[false, false, false, true], "  "));
    }

    // The start point, with the true Coulomb sign.
    let evaluation = o.evaluate(&o.start, &EvaluationRequest { parallel: true, ..EvaluationRequest::values() });
    lines.push(format!("start point ({m} samples per period, true Coulomb sign):"));
    lines.push(format!(
        "  objective {} {} (mean thrust {} N, mean power {} W, mean positive power {} W)",
        sig(evaluation.objective, 7),
        o.objective.unit(),
        sig(evaluation.mean_thrust_n, 7),
        sig(evaluation.mean_power_w, 7),
        sig(evaluation.mean_positive_power_w, 7)
    ));
    let reports = worst_by_kind(o, &o.start, &evaluation, m);
    let worst = reports.iter().max_by(|a, b| a.worst_margin.total_cmp(&b.worst_margin));
    match worst {
        None => lines.push("  no constraints: feasible".to_string()),
        Some(w) => {
            let verdict = if all_within_tolerance(&evaluation.constraints) { "feasible" } else { "infeasible" };
            lines.push(format!(
                "  worst constraint margin: {} c = {} ({}) → {verdict}",
                w.kind.name(),
                num(w.worst_margin),
                location(w, o.limits.uncertainty.as_ref())
            ));
            lines.extend(constraint_table(&reports, o.limits.uncertainty.as_ref(), "  "));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_align_their_columns() {
        let lines = table(&[vec!["a".into(), "1".into()], vec!["bcd".into(), "22".into()]], &[false, true], "  ");
        assert_eq!(lines, ["  a     1", "  bcd  22"]);
    }
}
