//! `finopt evaluate`: a problem's objective and constraints for one gait of any family.

use crate::gait::{check_ray_count, describe, read_gait_file};
use crate::load::load_problem;
use crate::output::{StagedFile, commit};
use crate::text::{constraint_table, num, num_digits, sig};
use anyhow::{Result, bail};
use finopt_problems::constraints::{KindReport, limit_unit, worst_by_kind};
use finopt_problems::gait::GaitDocument;
use finopt_problems::optimization::EvaluationRequest;
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

/// Most samples per period of one evaluation (every sample holds every constraint row).
const MAX_SAMPLES_PER_PERIOD: u32 = 100_000;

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
    #[arg(
        long,
        value_name = "M",
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..),
    )]
    pub samples_per_period: Option<u32>,

    /// Also write the result as JSON: objective and its unit, mean thrust (N), mean power and
    /// mean positive power (W), peak torque per ray (N m), feasibility, every constraint kind's
    /// worst margin with its time (s), ray, side and limit, the sampling and the gait.
    #[arg(long, value_name = "OUT.json")]
    pub json: Option<PathBuf>,
}

/// One constraint kind in the JSON output.
#[derive(Debug, Serialize)]
struct ConstraintRecord {
    /// `torque`, `speed`, `angle`, `separation`, `mean_thrust_floor`, `mean_power_cap`.
    kind: &'static str,
    /// Number of rows of this kind.
    rows: usize,
    /// The kind's largest scaled value c (≤ 0 satisfied).
    worst_margin: f64,
    /// Time of the worst row, s (null for a period constraint).
    time_s: Option<f64>,
    /// Its ray, 1-based (a separation: the first ray of the pair; null for a period one).
    ray: Option<usize>,
    /// +1 where the quantity reaches +limit, −1 where it reaches −limit (null for a period one).
    side: Option<i8>,
    /// The limited quantity at the worst row, in `limit_unit`.
    value: f64,
    /// The limit of that row.
    limit: f64,
    /// `N m`, `rad/s`, `deg`, `N` or `W`.
    limit_unit: &'static str,
    /// Whether every row of the kind holds.
    satisfied: bool,
}

impl ConstraintRecord {
    fn new(r: &KindReport) -> Self {
        Self {
            kind: r.kind.name(),
            rows: r.rows,
            worst_margin: r.worst_margin,
            time_s: r.time_s,
            ray: r.ray.map(|i| i + 1),
            side: r.side,
            value: r.value,
            limit: r.limit,
            limit_unit: limit_unit(r.kind),
            satisfied: r.satisfied(),
        }
    }
}

/// The JSON output of `evaluate`.
#[derive(Debug, Serialize)]
struct EvaluationRecord<'a> {
    problem: &'a str,
    /// `mean-thrust` or `thrust-per-power` (maximized).
    objective_name: &'static str,
    objective: f64,
    objective_unit: &'static str,
    #[serde(rename = "mean_thrust_N")]
    mean_thrust_n: f64,
    #[serde(rename = "mean_power_W")]
    mean_power_w: f64,
    #[serde(rename = "mean_positive_power_W")]
    mean_positive_power_w: f64,
    #[serde(rename = "peak_torque_Nm")]
    peak_torque_nm: &'a [f64],
    /// Every constraint row c ≤ 0.
    feasible: bool,
    /// max(0, max c).
    max_violation: f64,
    constraints: Vec<ConstraintRecord>,
    /// Whether the gait lies within the `[optimize]` bounds (null when the problem has no
    /// `[optimize]` section or the gait is not of its family, sizes and fixed frequency).
    within_bounds: Option<bool>,
    samples_per_period: usize,
    /// Always `true-sign`: reports never use the smoothed Coulomb friction.
    coulomb_friction: &'static str,
    gait: GaitDocument,
}

/// Runs `finopt evaluate`.
pub fn run(args: &EvaluateArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let gait = read_gait_file(&args.gait)?;
    check_ray_count(&args.gait, &gait, &problem.name, problem.ray_count())?;
    if let Some(m) = args.samples_per_period
        && m > MAX_SAMPLES_PER_PERIOD
    {
        bail!("--samples-per-period: at most {MAX_SAMPLES_PER_PERIOD} (got {m})");
    }
    let json_file = args.json.as_deref().map(|p| StagedFile::create("--json", p)).transpose()?;

    let evaluation_problem = problem.evaluation_for(&gait)?;
    let m = args.samples_per_period.map_or(evaluation_problem.samples_per_period, |m| m as usize);
    let x = &evaluation_problem.start;
    let request = EvaluationRequest { samples_per_period: Some(m), parallel: true, ..EvaluationRequest::values() };
    let evaluation = evaluation_problem.evaluate(x, &request);
    let reports = worst_by_kind(&evaluation_problem, x, &evaluation, m);
    let feasible = evaluation.constraints.iter().all(|c| *c <= 0.0);
    let objective = evaluation_problem.objective;

    // How the gait relates to the problem's own [optimize] variables, if any.
    let (within_bounds, bounds_note) = match &problem.optimization {
        None => (None, None),
        Some(o) => match o.variables_of(&gait) {
            Err(reason) => (None, Some(format!("not a point of the [optimize] problem: {reason}"))),
            Ok(v) => {
                let outside: Vec<String> = v
                    .iter()
                    .enumerate()
                    .filter(|(k, value)| !(o.lower[k.to_owned()]..=o.upper[k.to_owned()]).contains(*value))
                    .map(|(k, value)| {
                        format!(
                            "{} = {} not in [{}, {}]",
                            o.variable_names[k],
                            num(*value),
                            num(o.lower[k]),
                            num(o.upper[k])
                        )
                    })
                    .collect();
                let note = if outside.is_empty() {
                    "within the [optimize] bounds".to_string()
                } else {
                    format!("outside the [optimize] bounds: {}", outside.join(", "))
                };
                (Some(outside.is_empty()), Some(note))
            }
        },
    };

    let mut files = Vec::new();
    if let Some(mut file) = json_file {
        let record = EvaluationRecord {
            problem: &problem.name,
            objective_name: objective.name(),
            objective: evaluation.objective,
            objective_unit: objective.unit(),
            mean_thrust_n: evaluation.mean_thrust_n,
            mean_power_w: evaluation.mean_power_w,
            mean_positive_power_w: evaluation.mean_positive_power_w,
            peak_torque_nm: &evaluation.peak_torque_nm,
            feasible,
            max_violation: evaluation.violation(),
            constraints: reports.iter().map(ConstraintRecord::new).collect(),
            within_bounds,
            samples_per_period: m,
            coulomb_friction: "true-sign",
            gait: gait.to_document(),
        };
        let mut json = serde_json::to_vec_pretty(&record)?;
        json.push(b'\n');
        file.write_all(&json)?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;

    let mut lines = vec![
        format!(
            "{}: {} from {}, {m} samples per period, true Coulomb sign",
            problem.name,
            describe(&gait),
            args.gait.display()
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
            "constraints ({} rows, c ≤ 0, each scaled by its limit; worst row of each kind):",
            evaluation.constraints.len()
        ));
        lines.extend(constraint_table(&reports, "  "));
    }
    lines.push(if feasible {
        "feasible: yes".to_string()
    } else {
        format!("feasible: no (largest violation c = {})", num(evaluation.violation()))
    });
    lines.extend(bounds_note);
    if !written.is_empty() {
        lines.push(format!("wrote {}", written.join(", ")));
    }
    let mut stdout = std::io::stdout().lock();
    for line in lines {
        let _ = writeln!(stdout, "{line}");
    }
    Ok(())
}
