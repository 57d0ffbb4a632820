//! Console formatting shared by `check` and `evaluate`: numbers, aligned tables and the
//! per-kind constraint report.

use finopt_problems::constraints::{ConstraintKind, KindReport, limit_unit, within_tolerance};
use finopt_problems::optimization::LimitMode;

/// A number with 6 significant digits, trailing zeros dropped (`0.5`, `-21.2132`, `3.2e-6`).
pub fn num(v: f64) -> String {
    num_digits(v, 6)
}

/// A number with `digits` ≥ 1 significant digits, trailing zeros dropped.
pub fn num_digits(v: f64, digits: usize) -> String {
    let digits = digits.max(1) as i32;
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-4..digits).contains(&exponent) {
        let decimals = (digits - 1 - exponent).max(0) as usize;
        trim_zeros(&format!("{v:.decimals$}"))
    } else {
        let text = format!("{v:.prec$e}", prec = (digits - 1) as usize);
        match text.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_zeros(mantissa)),
            None => text,
        }
    }
}

/// A number with `digits` significant digits, zeros kept (for the headline values).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return num(v);
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-4..7).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

fn trim_zeros(text: &str) -> String {
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { text };
    if text == "-0" { "0".to_string() } else { text.to_string() }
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
                    let w = widths[c];
                    if right.get(c).copied().unwrap_or(false) { format!("{cell:>w$}") } else { format!("{cell:<w$}") }
                })
                .collect();
            format!("{indent}{}", cells.join("  ").trim_end())
        })
        .collect()
}

/// `ray 3, t = 0.0234 s, + side` (a separation names its pair of rays; a period constraint
/// `over the period`).
pub fn location(report: &KindReport) -> String {
    match (report.ray, report.time_s) {
        (Some(ray), Some(t)) => {
            let rays = match report.kind {
                ConstraintKind::Separation => format!("rays {}-{}", ray + 1, ray + 2),
                _ => format!("ray {}", ray + 1),
            };
            let side = if report.side == Some(-1) { "−" } else { "+" };
            format!("{rays}, t = {} s, {side} side", num(t))
        }
        _ => "over the period".to_string(),
    }
}

/// The per-kind table: kind, rows, worst c, the quantity there, its limit and where.
pub fn constraint_table(reports: &[KindReport], indent: &str) -> Vec<String> {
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
            location(r),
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
    fn numbers_are_short_and_exact_enough() {
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(45.0), "45");
        assert_eq!(num(-21.213203435596427), "-21.2132");
        assert_eq!(num(-3.2e-6), "-3.2e-6");
        assert_eq!(num(1234567.0), "1.23457e6");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num_digits(0.50000018, 7), "0.5000002");
        assert_eq!(num_digits(-30.0, 7), "-30");
        assert_eq!(sig(0.98987012, 7), "0.9898701");
        assert_eq!(sig(12.5, 7), "12.50000");
        let lines = table(&[vec!["a".into(), "1".into()], vec!["bcd".into(), "22".into()]], &[false, true], "  ");
        assert_eq!(lines, ["  a     1", "  bcd  22"]);
    }
}
