//! The figure of `finopt bench --scaling`: the optimization's wall time and peak memory
//! against the ray count, log-log, with the slopes N¹ and N² for reference.

use crate::Result;
use crate::panel::{Curve, Panel, Stroke, TAB10, render};
use finopt_solvers::scaling::ScalingRow;

/// Renders wall time (s) and peak memory (MB) against rays, both axes log₂ / log₁₀.
pub fn scaling_svg(rows: &[ScalingRow], title: &str) -> Result<String> {
    let log_rays: Vec<f64> = rows.iter().map(|r| (r.rays as f64).log2()).collect();
    let log_time: Vec<f64> = rows.iter().map(|r| r.wall_time_s.max(1e-6).log10()).collect();
    let log_memory: Vec<f64> =
        rows.iter().map(|r| (r.peak_rss_bytes.unwrap_or(0) as f64 / 1e6).max(1e-3).log10()).collect();
    // Reference slopes through the first point: time ∝ N and ∝ N² (log₁₀ 2 per doubling).
    let (x0, t0) = (log_rays.first().copied().unwrap_or(0.0), log_time.first().copied().unwrap_or(0.0));
    let linear: Vec<f64> = log_rays.iter().map(|x| t0 + (x - x0) * 2f64.log10()).collect();
    let quadratic: Vec<f64> = log_rays.iter().map(|x| t0 + 2.0 * (x - x0) * 2f64.log10()).collect();
    let series = [
        ("optimize wall time, log₁₀ s", &log_time, TAB10[0], Stroke::Solid),
        ("peak memory, log₁₀ MB", &log_memory, TAB10[1], Stroke::Solid),
        ("∝ N (time)", &linear, TAB10[7], Stroke::Dashed),
        ("∝ N² (time)", &quadratic, TAB10[7], Stroke::Dotted),
    ];
    let mut panel =
        Panel::new("SQP from the problem's start, one start", "log₂ N (rays)", "log₁₀ (time in s, memory in MB)");
    for (label, y, color, stroke) in series {
        panel.curves.push(Curve { label: Some(label.to_string()), x: &log_rays, y, color, stroke });
    }
    render(&[panel], (1, 1), (900, 600), (title, 22))
}
