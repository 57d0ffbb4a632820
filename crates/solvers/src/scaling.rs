//! How the optimization's cost grows with the ray count: one problem file (a Fourier fin such
//! as `problems/eight_ray_fourier.toml`) rebuilt with N rays (every ray and membrane as the
//! file's, the same family, M and limits), each solved by SQP from the problem's start, one
//! start, timed side by side in one process, with the limits at every instant (the default) or
//! at the samples only; at every instant each row also carries its certificate's gap (the
//! relaxation solved from the result, timed apart).

use crate::optimize::certificate;
use crate::solver::sqp::Sqp;
use crate::{NoObserver, RunSettings, Solver, SolverError};
use finopt_numerics::display::sig;
use finopt_problems::file::ProblemFile;
use finopt_problems::optimization::{EvaluationRequest, LimitMode, OptimizationProblem};
use finopt_problems::{ProblemError, parse_toml};
use serde::Serialize;
use std::time::Instant;

/// Why a scaling run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ScalingError {
    /// The base problem (or one rebuilt from it) is invalid.
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// The base problem has no `[optimize]` section.
    #[error("{0}: the problem has no [optimize] section")]
    NoOptimization(String),
    /// The solver refused to run.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// One ray count's solve.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScalingRow {
    /// Rays N.
    pub rays: usize,
    /// Where the limits hold (`continuous`: at every instant; `sampled`: at the M samples).
    pub limits: &'static str,
    /// Variables.
    pub variables: usize,
    /// Constraint rows.
    pub constraint_rows: usize,
    /// Stored entries of the constraint Jacobian at the start.
    pub jacobian_nonzeros: usize,
    /// What the dense Jacobian would hold (rows × variables).
    pub jacobian_dense_entries: usize,
    /// SQP iterations.
    pub iterations: usize,
    /// Evaluations (values and derivatives).
    pub evaluations: usize,
    /// The solver's status.
    pub status: String,
    /// The objective reached.
    pub objective: f64,
    /// Its largest constraint violation.
    pub violation: f64,
    /// Wall time of the solve, s.
    pub wall_time_s: f64,
    /// Milliseconds per iteration.
    pub ms_per_iteration: f64,
    /// The certificate's gap (limits at every instant only): how far the result can be from the
    /// optimum of its relaxation at [`crate::optimize::relaxation_samples_per_period`] nearby.
    pub gap_relative: Option<f64>,
    /// The relaxation's samples per period (limits at every instant only).
    pub relaxation_samples_per_period: Option<usize>,
    /// The relaxation solve's status (limits at every instant only).
    pub relaxation_status: Option<&'static str>,
    /// Wall time of the certificate's solve, s (not in `wall_time_s`).
    pub certificate_wall_time_s: Option<f64>,
    /// Peak resident memory of the process during the solve (`VmHWM`, reset before it where
    /// Linux allows), bytes; None where unknown.
    pub peak_rss_bytes: Option<u64>,
}

/// The scaling table (`finopt bench --scaling`): a header row, then one row per ray count.
pub fn table(result: &[ScalingRow]) -> Vec<Vec<String>> {
    let mut rows = vec![
        [
            "rays",
            "variables",
            "constraint rows",
            "Jacobian nonzeros (dense)",
            "iterations",
            "status",
            "objective",
            "gap to relaxation (%)",
            "optimize wall (s)",
            "ms per iteration",
            "peak RSS (MB)",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for r in result {
        rows.push(vec![
            r.rays.to_string(),
            r.variables.to_string(),
            r.constraint_rows.to_string(),
            format!("{} ({})", r.jacobian_nonzeros, r.jacobian_dense_entries),
            r.iterations.to_string(),
            r.status.clone(),
            sig(r.objective, 7),
            r.gap_relative.map_or("–".into(), |g| sig(100.0 * g, 3)),
            sig(r.wall_time_s, 3),
            sig(r.ms_per_iteration, 3),
            r.peak_rss_bytes.map_or("–".into(), |b| sig(b as f64 / 1e6, 3)),
        ]);
    }
    rows
}

/// The problem of `text` (a problem file) rebuilt with `rays` rays.
pub fn problem_with_rays(text: &str, origin: &str, rays: usize) -> Result<OptimizationProblem, ScalingError> {
    let mut file: ProblemFile = parse_toml(text, origin)?;
    file.fin.ray_count = rays;
    let base = file.name.clone().unwrap_or_else(|| "problem".into());
    file.name = Some(format!("{base}_{rays}_rays"));
    let problem = file.into_problem(origin, "problem")?;
    problem.optimization.ok_or_else(|| ScalingError::NoOptimization(origin.to_string()))
}

/// Resets the process's peak resident memory (Linux: `5` to `/proc/self/clear_refs`).
fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// The process's peak resident memory (`VmHWM` of `/proc/self/status`), bytes.
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Solves the problem of `text` with each ray count of `rays` (SQP, default settings, the
/// problem's start, one start) with its limits where `limits` says, in order, calling `done`
/// after each.
pub fn run_scaling(
    text: &str,
    origin: &str,
    rays: &[usize],
    limits: LimitMode,
    mut done: impl FnMut(&ScalingRow),
) -> Result<Vec<ScalingRow>, ScalingError> {
    let mut rows = Vec::new();
    for &n in rays {
        let problem = problem_with_rays(text, origin, n)?.with_limit_mode(limits);
        let start = problem.evaluate(&problem.start, &EvaluationRequest::derivatives());
        let jacobian_nonzeros = start.jacobian.as_ref().map_or(0, |j| j.stored_count());
        let constraint_rows = start.constraints.len();
        drop(start);
        reset_peak_rss();
        let clock = Instant::now();
        let report = Sqp::default().solve(&problem, &problem.start, &RunSettings::default(), &mut NoObserver)?;
        let wall_time_s = clock.elapsed().as_secs_f64();
        let peak_rss = peak_rss_bytes();
        let iterations = report.history.len().saturating_sub(1);
        let certificate = (limits == LimitMode::Continuous && report.objective.is_finite())
            .then(|| {
                certificate(
                    &Sqp::default(),
                    &problem,
                    &report.x,
                    report.objective,
                    &RunSettings::default(),
                    &mut NoObserver,
                )
            })
            .flatten();
        let row = ScalingRow {
            rays: n,
            limits: limits.name(),
            variables: problem.variable_count(),
            constraint_rows,
            jacobian_nonzeros,
            jacobian_dense_entries: constraint_rows * problem.variable_count(),
            iterations,
            evaluations: report.counts.total(),
            status: report.status.name().to_string(),
            objective: report.objective,
            violation: report.violation,
            wall_time_s,
            ms_per_iteration: 1e3 * wall_time_s / iterations.max(1) as f64,
            gap_relative: certificate.as_ref().map(|c| c.gap_relative),
            relaxation_samples_per_period: certificate.as_ref().map(|c| c.relaxation_samples_per_period),
            relaxation_status: certificate.as_ref().map(|c| c.relaxation_status),
            certificate_wall_time_s: certificate.as_ref().map(|c| c.wall_time_s),
            peak_rss_bytes: peak_rss,
        };
        done(&row);
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rebuilt problem has N rays and the Fourier sizes: 2K variables per ray, and per sample
    /// two rows per torque, angle and separation series.
    #[test]
    fn rebuilt_problems_have_the_ray_count_and_sizes() {
        let text = include_str!("../../../problems/eight_ray_fourier.toml");
        for n in [3, 12] {
            let problem = problem_with_rays(text, "eight_ray_fourier.toml", n).unwrap();
            assert_eq!(problem.ray_count(), n);
            assert_eq!(problem.variable_count(), 6 * n);
            assert_eq!(problem.constraint_count(64), 64 * 2 * (n + n + (n - 1)));
        }
    }
}
