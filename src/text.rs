//! Console formatting shared by `check` and `evaluate`: numbers, aligned tables and the
//! per-kind constraint report.

use finopt_model::CoefficientBox;
use finopt_problems::constraints::{ConstraintKind, KindReport, limit_unit, within_tolerance};
use finopt_problems::optimization::{LimitMode, Limits};

pub use finopt_numerics::display::{num, num_digits, sig};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_align_their_columns() {
        let lines = table(&[vec!["a".into(), "1".into()], vec!["bcd".into(), "22".into()]], &[false, true], "  ");
        assert_eq!(lines, ["  a     1", "  bcd  22"]);
    }
}
