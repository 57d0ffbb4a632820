//! `finopt evaluate`: a problem's objective and constraints for one gait of any family.

use crate::gait::{describe, gait_file};
use crate::load::load_problem;
use crate::output::{StagedFile, commit};
use crate::provenance::stamped;
use crate::range::count;
use anyhow::{Result, anyhow};
use finopt_problems::report::{constraint_table, limit_mode_text, num, num_digits, sig};
use finopt_rig::evaluation::{OutOfBounds, check_samples_per_period, evaluate_gait};
use std::path::PathBuf;

/// Arguments of `finopt evaluate`.
#[derive(Debug, clap::Args)]
pub struct EvaluateArgs {
    /// Problem file (TOML), e.g. problems/two_ray_torque_limited.toml; with or without an
    /// optimize section (without one the objective is the mean thrust).
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Gait file (JSON, any family: traveling-sine, per-ray-sine, fourier, wave-shape); an
    /// optimizer's result file is read through its `gait` field. Its ray count must be the fin's.
    #[arg(long, value_name = "GAIT.json")]
    pub gait: PathBuf,

    /// Samples per period M (≥ 1) at which the objective and every per-sample constraint are
    /// evaluated, t_j = j/(M f) [default: the problem's optimize.samples_per_period, else 64].
    #[arg(long, value_name = "M", allow_negative_numbers = true, value_parser = count())]
    pub samples_per_period: Option<u32>,

    /// Also write the result as JSON: objective and its unit, mean thrust (N), mean power and
    /// mean positive power (W), peak torque per ray (N m), feasibility, every constraint kind's
    /// worst margin with its time (s), ray, side and limit, the sampling and the gait.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

/// Runs `finopt evaluate`.
pub fn run(args: &EvaluateArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let gait = gait_file(&args.gait, &problem)?;
    if let Some(m) = args.samples_per_period {
        let check = problem.evaluation_for(&gait)?;
        check_samples_per_period(&check, m as usize).map_err(|reason| anyhow!("--samples-per-period: {reason}"))?;
    }
    let json_file = StagedFile::optional("--json", args.json.as_deref())?;

    let result = evaluate_gait(&problem, &gait, args.samples_per_period.map(|m| m as usize))?;
    let (evaluation, reports, m) = (&result.evaluation, &result.reports, result.samples_per_period);
    let objective = result.problem.objective;
    let mode = result.problem.limit_mode;
    // How the gait relates to the problem's own [optimize] variables, if any.
    let bounds_note = result.bounds.as_ref().map(|b| match b {
        Err(reason) => format!("not a point of the [optimize] problem: {reason}"),
        Ok(outside) if outside.is_empty() => "within the [optimize] bounds".to_string(),
        Ok(outside) => {
            let text = |v: &OutOfBounds| {
                format!("{} = {} not in [{}, {}]", v.name, num(v.value), num(v.bounds[0]), num(v.bounds[1]))
            };
            format!("outside the [optimize] bounds: {}", outside.iter().map(text).collect::<Vec<_>>().join(", "))
        }
    });
    let record = result.record(&problem.name);
    let mut files = Vec::new();
    if let Some(mut file) = json_file {
        file.write_json(&stamped(&record, &args.problem)?)?;
        files.push(file);
    }
    let written = commit(files)?;

    let mut lines = vec![
        format!(
            "{}: {} from {}, {m} samples per period, true Coulomb sign, added mass Ca = {}",
            problem.name,
            describe(&gait),
            args.gait.display(),
            num(problem.fin.fluid.added_mass_coefficient)
        ),
        format!("objective ({}, maximized): {} {}", objective.name(), sig(evaluation.objective, 7), objective.unit()),
        format!(
            "mean thrust {} N, mean power {} W, mean positive power {} W",
            sig(evaluation.mean_thrust_n, 7),
            sig(evaluation.mean_power_w, 7),
            sig(evaluation.mean_positive_power_w, 7)
        ),
        format!(
            "peak torque per ray (N m): {}",
            evaluation.peak_torque_nm.iter().map(|v| num_digits(*v, 7)).collect::<Vec<_>>().join(", ")
        ),
    ];
    if reports.is_empty() {
        lines.push("constraints: none (the problem has no [limits])".to_string());
    } else {
        lines.push(format!(
            "constraints ({} rows, c ≤ 0, each scaled by its limit; {}; worst row of each kind):",
            evaluation.constraints.len(),
            limit_mode_text(mode)
        ));
        lines.extend(finopt_problems::report::uncertainty_line(&result.problem.limits).map(|l| format!("  {l}")));
        lines.extend(constraint_table(reports, result.problem.limits.uncertainty.as_ref(), "  "));
    }
    lines.push(if record.feasible {
        "feasible: yes".to_string()
    } else {
        format!("feasible: no (largest violation c = {})", num(evaluation.violation()))
    });
    lines.extend(bounds_note);
    if !written.is_empty() {
        lines.push(format!("wrote {written}"));
    }
    for line in lines {
        crate::report!("{line}");
    }
    Ok(())
}
