//! The report of one gait evaluated against a problem (`evaluate`): the objective, the means
//! and peaks, each constraint kind's worst row (`c ≤ 0`, each scaled by its limit), and where
//! the gait lies against the problem's `[optimize]` bounds.

use finopt_problems::constraints::{KindReport, MarginRecord, all_within_tolerance, worst_by_kind};
use finopt_problems::gait::{Gait, GaitDocument};
use finopt_problems::optimization::{Evaluation, EvaluationRequest, Objective, OptimizationProblem};
use finopt_problems::{Problem, ProblemError};
use serde::Serialize;

/// One gait evaluated against a problem: what `evaluate` prints and writes.
#[derive(Clone, Debug)]
pub struct GaitEvaluation {
    /// The gait evaluated.
    pub gait: Gait,
    /// The problem's objective and limits for this gait (its variables are the gait's).
    pub problem: OptimizationProblem,
    /// Samples per period M of the evaluation.
    pub samples_per_period: usize,
    /// The values (true Coulomb sign; limits as the problem holds them, at every instant by
    /// default).
    pub evaluation: Evaluation,
    /// Each constraint kind's worst row.
    pub reports: Vec<KindReport>,
    /// Where the gait lies against the `[optimize]` bounds (None without that section; an error
    /// when the gait is not a point of that problem).
    pub bounds: Option<Result<Vec<OutOfBounds>, String>>,
}

impl GaitEvaluation {
    /// The JSON report.
    pub fn record<'a>(&'a self, problem: &'a str) -> EvaluationRecord<'a> {
        let within_bounds = self.bounds.as_ref().and_then(|b| b.as_ref().ok()).map(Vec::is_empty);
        EvaluationRecord::new(
            problem,
            &self.gait,
            &self.problem,
            &self.evaluation,
            &self.reports,
            within_bounds,
            self.samples_per_period,
        )
    }
}

/// Evaluates `gait` against `problem` at `samples_per_period` (default: the problem's M): the
/// objective, means, peaks, every constraint kind's worst row and the `[optimize]` bounds.
pub fn evaluate_gait(
    problem: &Problem,
    gait: &Gait,
    samples_per_period: Option<usize>,
) -> Result<GaitEvaluation, ProblemError> {
    let never = std::sync::atomic::AtomicBool::new(false);
    evaluate_gait_until(problem, gait, samples_per_period, &never).map(|e| e.expect("never stopped"))
}

/// [`evaluate_gait`], stopping soon after `stop` is set (by another thread or a signal
/// handler: it is looked at before each sample and each limited series); `Ok(None)` when it was.
pub fn evaluate_gait_until(
    problem: &Problem,
    gait: &Gait,
    samples_per_period: Option<usize>,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<Option<GaitEvaluation>, ProblemError> {
    let evaluation_problem = problem.evaluation_for(gait)?;
    let m = samples_per_period.unwrap_or(evaluation_problem.samples_per_period);
    check_samples_per_period(&evaluation_problem, m).map_err(|reason| ProblemError::Invalid {
        origin: problem.name.clone(),
        key: "samples_per_period".into(),
        reason,
    })?;
    let x = &evaluation_problem.start;
    let request = EvaluationRequest { samples_per_period: Some(m), parallel: true, ..EvaluationRequest::values() };
    let Some(evaluation) = evaluation_problem.evaluate_until(x, &request, stop) else { return Ok(None) };
    // Nothing non-finite is reported as a number: a gait the model cannot evaluate is an error.
    let means = [evaluation.objective, evaluation.mean_thrust_n, evaluation.mean_power_w];
    if let Some(v) = means.iter().chain(&evaluation.constraints).find(|v| !v.is_finite()) {
        let reason = if evaluation_problem.objective == Objective::ThrustPerPower
            && evaluation.mean_positive_power_w == 0.0
            && evaluation.objective.is_nan()
        {
            "thrust per power is undefined for this gait: it does no positive work (mean positive power 0 W)".into()
        } else {
            format!("the model gives a non-finite value ({v}) for this gait")
        };
        return Err(ProblemError::Invalid { origin: problem.name.clone(), key: "gait".into(), reason });
    }
    let reports = worst_by_kind(&evaluation_problem, x, &evaluation, m);
    let bounds = problem.optimization.as_ref().map(|o| out_of_bounds(o, gait));
    Ok(Some(GaitEvaluation {
        gait: gait.clone(),
        problem: evaluation_problem,
        samples_per_period: m,
        evaluation,
        reports,
        bounds,
    }))
}

/// Most samples per period of one evaluation (every sample holds every constraint row).
pub const MAX_SAMPLES_PER_PERIOD: usize = 100_000;

/// Checks the samples per period of an evaluation of `problem`: at least 1, at most
/// [`MAX_SAMPLES_PER_PERIOD`], and its buffers within the memory available (the one check every
/// front makes before anything is allocated).
pub fn check_samples_per_period(
    problem: &finopt_problems::optimization::OptimizationProblem,
    m: usize,
) -> Result<(), String> {
    if m == 0 {
        return Err("must be ≥ 1 (got 0)".into());
    }
    if m > MAX_SAMPLES_PER_PERIOD {
        return Err(format!("at most {MAX_SAMPLES_PER_PERIOD} (got {m})"));
    }
    let rows = problem.constraint_layout().rows_per_sample() as f64;
    let variables = problem.variable_count() as f64;
    let bytes = finopt_problems::memory::evaluation_bytes(m as f64, rows, variables, variables);
    finopt_problems::memory::check_fits(bytes, &format!("an evaluation at {m} samples per period"))
}

/// The JSON report of `evaluate`.
#[derive(Debug, Serialize)]
pub struct EvaluationRecord<'a> {
    /// The problem's name.
    pub problem: &'a str,
    /// `mean-thrust` or `thrust-per-power` (maximized).
    pub objective_name: &'static str,
    /// The objective's value.
    pub objective: f64,
    /// The objective's unit.
    pub objective_unit: &'static str,
    /// Mean thrust, N.
    #[serde(rename = "mean_thrust_N")]
    pub mean_thrust_n: f64,
    /// Mean power, W.
    #[serde(rename = "mean_power_W")]
    pub mean_power_w: f64,
    /// Mean positive power, W.
    #[serde(rename = "mean_positive_power_W")]
    pub mean_positive_power_w: f64,
    /// Peak |τ_i| per ray, N m.
    #[serde(rename = "peak_torque_Nm")]
    pub peak_torque_nm: &'a [f64],
    /// Every constraint row holds within the feasibility tolerance, c ≤ 1e-7
    /// ([`FEASIBILITY_TOLERANCE`](finopt_problems::constraints::FEASIBILITY_TOLERANCE)); never
    /// with a NaN row.
    pub feasible: bool,
    /// max(0, max c).
    pub max_violation: f64,
    /// Where the per-instant limits were evaluated: `continuous` (every instant: each row the
    /// located maximum over its sample interval, its time the located instant) or `sampled`.
    pub limit_mode: &'static str,
    /// Each kind's worst row.
    pub constraints: Vec<MarginRecord>,
    /// Whether the gait lies within the `[optimize]` bounds (null when the problem has no
    /// `[optimize]` section or the gait is not of its family, sizes and fixed frequency).
    pub within_bounds: Option<bool>,
    /// Samples per period M.
    pub samples_per_period: usize,
    /// Always `true-sign`: reports never use the smoothed Coulomb friction.
    pub coulomb_friction: &'static str,
    /// The gait as a gait document.
    pub gait: GaitDocument,
}

impl<'a> EvaluationRecord<'a> {
    /// The report of `evaluation` (at `samples_per_period`) of `gait` on problem `problem`, with
    /// the kinds' `reports`; `evaluated` gives the objective, the limit mode and the
    /// uncertainty box.
    pub fn new(
        problem: &'a str,
        gait: &Gait,
        evaluated: &OptimizationProblem,
        evaluation: &'a Evaluation,
        reports: &[KindReport],
        within_bounds: Option<bool>,
        samples_per_period: usize,
    ) -> Self {
        let (objective, limit_mode) = (evaluated.objective, evaluated.limit_mode);
        let uncertainty = evaluated.limits.uncertainty.as_ref();
        Self {
            problem,
            objective_name: objective.name(),
            objective: evaluation.objective,
            objective_unit: objective.unit(),
            mean_thrust_n: evaluation.mean_thrust_n,
            mean_power_w: evaluation.mean_power_w,
            mean_positive_power_w: evaluation.mean_positive_power_w,
            peak_torque_nm: &evaluation.peak_torque_nm,
            feasible: all_within_tolerance(&evaluation.constraints),
            max_violation: evaluation.violation(),
            limit_mode: limit_mode.name(),
            constraints: reports.iter().map(|r| MarginRecord::new(r, uncertainty)).collect(),
            within_bounds,
            samples_per_period,
            coulomb_friction: "true-sign",
            gait: gait.to_document(),
        }
    }
}

/// A variable of the `[optimize]` problem outside its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct OutOfBounds {
    /// The variable's name.
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Its bounds `[lower, upper]`.
    pub bounds: [f64; 2],
}

/// The variables of `gait` outside the bounds of `optimization` (none: within the bounds), or
/// why the gait is not a point of that problem.
pub fn out_of_bounds(optimization: &OptimizationProblem, gait: &Gait) -> Result<Vec<OutOfBounds>, String> {
    let o = optimization;
    let variables = o.variables_of(gait)?;
    let outside = variables.iter().enumerate().filter(|&(k, value)| !(o.lower[k]..=o.upper[k]).contains(value));
    let record = |(k, &value): (usize, &f64)| OutOfBounds {
        name: o.variable_names[k].clone(),
        value,
        bounds: [o.lower[k], o.upper[k]],
    };
    Ok(outside.map(record).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use finopt_problems::Problem;

    #[test]
    fn bounds_name_the_variables_outside() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_torque_limited.toml");
        let problem = Problem::from_path(path).unwrap();
        let optimization = problem.optimization.as_ref().unwrap();
        let start = optimization.gait(&optimization.start);
        assert_eq!(out_of_bounds(optimization, &start), Ok(Vec::new()));
        let mut far = start.clone();
        far.parameters[0] = 1e6;
        let outside = out_of_bounds(optimization, &far).unwrap();
        assert_eq!((outside.len(), outside[0].value), (1, 1e6));
        let three = Gait::traveling_sine(3, 10.0, 20.0, 1.0).unwrap();
        assert!(out_of_bounds(optimization, &three).is_err());
    }

    #[test]
    fn an_evaluation_whose_stop_is_set_is_none_and_one_never_set_is_the_plain_one() {
        use std::sync::atomic::AtomicBool;
        for name in ["two_ray_torque_limited", "two_ray_torque_robust"] {
            let path = format!("{}/../../problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
            let problem = Problem::from_path(path).unwrap();
            let gait = Gait::traveling_sine(2, 30.0, 40.0, 2.0).unwrap();
            let stopped = evaluate_gait_until(&problem, &gait, Some(2000), &AtomicBool::new(true)).unwrap();
            assert!(stopped.is_none(), "{name}");
            let plain = evaluate_gait(&problem, &gait, Some(2000)).unwrap();
            let until = evaluate_gait_until(&problem, &gait, Some(2000), &AtomicBool::new(false)).unwrap().unwrap();
            let json = |e: &GaitEvaluation| serde_json::to_string(&e.record(name)).unwrap();
            assert_eq!(json(&plain), json(&until), "{name}");
            assert_eq!(plain.evaluation.constraints, until.evaluation.constraints, "{name}");
        }
    }
}
