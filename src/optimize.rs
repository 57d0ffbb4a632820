//! `finopt optimize`: solve a problem's `[optimize]` section, verify the optimum on the fine grid
//! and write it as a result file (readable back as a gait by `evaluate` and `simulate`).

use crate::gait::{check_ray_count, describe, read_gait_file};
use crate::load::load_problem;
use crate::output::{StagedFile, check_distinct, commit};
use crate::text::{num, sig, table};
use anyhow::{Context, Result, anyhow, bail};
use finopt_plot::results::{OptimumTrace, optimum_svg};
use finopt_problems::constraints::{KindReport, limit_unit, worst_by_kind};
use finopt_problems::optimization::{EvaluationRequest, OptimizationProblem};
use finopt_solvers::continuous::{ContinuousReport, ContinuousSettings, solve_continuous};
use finopt_solvers::multistart::{MultiStartReport, MultiStartSettings, multistart};
use finopt_solvers::solver::{SOLVER_NAMES, by_name};
use finopt_solvers::{HistoryEntry, Observer, RunSettings, SolverError, SolverReport, Verification, solve_and_verify};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Map, Value, json};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Relative distance to the best objective that still counts a start as a success.
const SUCCESS_TOLERANCE: f64 = 1e-4;

/// Arguments of `finopt optimize`.
#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    /// Problem file (TOML) with an `[optimize]` section, e.g. problems/two_ray_torque_limited.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Solver: sqp (gradient-based SQP, the best for torque-limited problems), lbfgs-al
    /// (augmented Lagrangian with L-BFGS-B), nelder-mead, pso (particle swarm) or grid (≤ 4
    /// variables).
    #[arg(long, value_name = "NAME", default_value = "sqp")]
    pub solver: String,

    /// Seed of every random choice (multi-start points, swarms); the same seed gives the same
    /// result.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// Budget of point evaluations per run [default: 100000].
    #[arg(long, value_name = "N")]
    pub max_evals: Option<usize>,

    /// Number of starts K: K > 1 runs the solver from the problem's start and K − 1 seeded
    /// starts in parallel and keeps the best [default: 8 for sqp and lbfgs-al on problems of up to
    /// 12 variables (cheap, and they are local methods), else 1].
    #[arg(long, value_name = "K")]
    pub starts: Option<usize>,

    /// Start from this gait (JSON; a result file works too) instead of the problem's start; it
    /// must be of the problem's family and sizes and inside the bounds.
    #[arg(long, value_name = "GAIT.json")]
    pub start: Option<PathBuf>,

    /// Continuous feasibility: after the solve, while the limits fail on the 4× finer grid,
    /// tighten them by the violation found and re-solve; reports both the sampled and the
    /// fine-grid optimum (the result's gait is the fine-grid one). Off by default.
    #[arg(long)]
    pub continuous: bool,

    /// Result file (JSON): the optimal gait, objective, variables, constraint margins,
    /// verification, statistics and history.
    #[arg(long, value_name = "RESULT.json")]
    pub out: PathBuf,

    /// Also plot the optimum (SVG): ray angles, rates, forces, torques against their limits
    /// over one period, and the convergence history.
    #[arg(long, value_name = "RESULT.svg")]
    pub plot: Option<PathBuf>,
}

/// A progress bar on stderr, drawn only when stderr is a terminal.
pub fn progress_bar(length: Option<u64>) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = match length {
        Some(n) => ProgressBar::new(n).with_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        ),
        None => ProgressBar::new_spinner().with_style(
            ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        ),
    };
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// Shows each iteration's objective and violation on the progress bar.
struct ProgressObserver {
    bar: ProgressBar,
    unit: &'static str,
    best: Option<(f64, f64)>,
}

impl Observer for ProgressObserver {
    fn on_iteration(&mut self, entry: &HistoryEntry) {
        let better = match self.best {
            None => true,
            Some((objective, violation)) => {
                (entry.violation < violation) || (entry.violation <= violation && entry.objective > objective)
            }
        };
        if better {
            self.best = Some((entry.objective, entry.violation));
        }
        let (objective, violation) = self.best.unwrap_or((entry.objective, entry.violation));
        self.bar.set_message(format!(
            "iteration {}, best objective {} {}, violation {}, {} evaluations",
            entry.iteration,
            sig(objective, 7),
            self.unit,
            num(violation),
            entry.evaluations
        ));
    }
}

/// A solver error as the user sees it, naming the option.
pub fn solver_error(error: SolverError) -> anyhow::Error {
    match &error {
        SolverError::InvalidSetting { setting, reason } => {
            let flag = match setting.as_str() {
                "max_evaluations" => "--max-evals",
                "starts" => "--starts",
                "start" => "--start",
                _ => return anyhow!("{error}"),
            };
            anyhow!("{flag}: {reason}")
        }
        SolverError::Unsupported { .. } => anyhow!("--solver: {error}"),
    }
}

/// The solver called `name`, or an error naming `--solver` and listing the names.
pub fn solver_by_name(name: &str) -> Result<Box<dyn finopt_solvers::Solver>> {
    by_name(name)
        .ok_or_else(|| anyhow!("--solver: unknown solver {name:?} (expected one of {})", SOLVER_NAMES.join(", ")))
}

/// The start point: the problem's, or the variables of a gait file.
fn start_point(problem: &OptimizationProblem, path: Option<&Path>) -> Result<Vec<f64>> {
    let Some(path) = path else { return Ok(problem.start.clone()) };
    let gait = read_gait_file(path).map_err(|e| anyhow!("{}", format!("{e:#}").replacen("--gait", "--start", 1)))?;
    check_ray_count(path, &gait, &problem.name, problem.ray_count())
        .map_err(|e| anyhow!("{}", e.to_string().replacen("--gait", "--start", 1)))?;
    let x = problem
        .variables_of(&gait)
        .map_err(|reason| anyhow!("--start {}: not a start of problem {}: {reason}", path.display(), problem.name))?;
    for (k, value) in x.iter().enumerate() {
        let (lower, upper) = (problem.lower[k], problem.upper[k]);
        if !(value.is_finite() && lower <= *value && *value <= upper) {
            bail!(
                "--start {}: {} = {} is outside its bounds [{}, {}]",
                path.display(),
                problem.variable_names[k],
                num(*value),
                num(lower),
                num(upper)
            );
        }
    }
    Ok(x)
}

fn variables(problem: &OptimizationProblem, x: &[f64]) -> Value {
    let map: Map<String, Value> = problem.variable_names.iter().zip(x).map(|(n, v)| (n.clone(), json!(v))).collect();
    Value::Object(map)
}

/// A number as JSON (null for NaN and infinities, which JSON cannot hold).
fn number(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

fn margin_record(r: &KindReport) -> Value {
    json!({
        "kind": r.kind.name(),
        "rows": r.rows,
        "worst_margin": number(r.worst_margin),
        "time_s": r.time_s,
        "ray": r.ray.map(|i| i + 1),
        "side": r.side,
        "value": number(r.value),
        "limit": number(r.limit),
        "limit_unit": limit_unit(r.kind),
        "satisfied": r.satisfied(),
    })
}

fn verification_json(v: Option<&Verification>) -> Value {
    match v {
        None => Value::Null,
        Some(v) => json!({
            "samples_per_period": v.samples_per_period,
            "objective": number(v.objective),
            "violation": number(v.violation),
            "feasible": v.feasible,
            "worst_constraint": v.worst_constraint,
            "worst_ray": v.worst_ray,
            "worst_time_s": v.worst_time_s,
        }),
    }
}

fn history_json(history: &[HistoryEntry]) -> Value {
    Value::Array(
        history
            .iter()
            .map(|h| {
                json!({
                    "iteration": h.iteration,
                    "objective": number(h.objective),
                    "violation": number(h.violation),
                    "step": number(h.step),
                    "evaluations": h.evaluations,
                })
            })
            .collect(),
    )
}

/// A short summary of one solve (for the multi-start and continuous sections).
fn report_summary(problem: &OptimizationProblem, report: &SolverReport) -> Value {
    json!({
        "status": report.status.name(),
        "objective": number(report.objective),
        "violation": number(report.violation),
        "variables": variables(problem, &report.x),
        "verification": verification_json(report.verification.as_ref()),
        "evaluations": report.counts.values + report.counts.gradients,
        "wall_time_s": report.wall_time_s,
    })
}

/// `torque, ray 2, t = 0.0312 s` from a verification.
fn verified_where(v: &Verification) -> String {
    let mut parts: Vec<String> = v.worst_constraint.iter().cloned().collect();
    if let Some(ray) = v.worst_ray {
        parts.push(format!("ray {ray}"));
    }
    if let Some(t) = v.worst_time_s {
        parts.push(format!("t = {} s", num(t)));
    }
    parts.join(", ")
}

/// Runs `finopt optimize`.
pub fn run(args: &OptimizeArgs) -> Result<()> {
    let command_started = Instant::now();
    let solver = solver_by_name(&args.solver)?;
    if args.starts == Some(0) {
        bail!("--starts: must be ≥ 1");
    }
    if args.max_evals == Some(0) {
        bail!("--max-evals: must be ≥ 1");
    }
    let loaded = load_problem(&args.problem)?;
    let Some(problem) = loaded.optimization.as_ref() else {
        bail!(
            "{}: problem {} has no [optimize] section (nothing to optimize; see `finopt check`)",
            args.problem.display(),
            loaded.name
        );
    };
    let x0 = start_point(problem, args.start.as_deref())?;
    let local_solver = matches!(solver.name(), "sqp" | "lbfgs-al");
    let starts = args.starts.unwrap_or(if local_solver && problem.variable_count() <= 12 { 8 } else { 1 });
    let out_file = StagedFile::create("--out", &args.out)?;
    let plot_file = args.plot.as_deref().map(|p| StagedFile::create("--plot", p)).transpose()?;
    {
        let mut all = vec![&out_file];
        all.extend(plot_file.as_ref());
        check_distinct(&all)?;
    }

    let defaults = RunSettings::default();
    let settings = RunSettings {
        seed: args.seed,
        max_evaluations: args.max_evals.unwrap_or(defaults.max_evaluations),
        ..defaults
    };
    let unit = problem.objective.unit();
    let bar = progress_bar(None);
    bar.set_message(format!("{} on {}", solver.name(), problem.name));
    let mut observer = ProgressObserver { bar: bar.clone(), unit, best: None };

    let mut multi: Option<MultiStartReport> = None;
    let mut continuous: Option<ContinuousReport> = None;
    let from = if starts > 1 {
        bar.set_message(format!("{} on {}: {} starts in parallel", solver.name(), problem.name, starts));
        let ms = MultiStartSettings { starts, ..MultiStartSettings::default() };
        let result = multistart(solver.as_ref(), problem, &x0, &settings, &ms).map_err(solver_error)?;
        let best = result.best().x.clone();
        multi = Some(result);
        best
    } else {
        x0.clone()
    };
    let report = if args.continuous {
        let result =
            solve_continuous(solver.as_ref(), problem, &from, &settings, &ContinuousSettings::default(), &mut observer)
                .map_err(solver_error)?;
        let fine = result.fine.clone();
        continuous = Some(result);
        fine
    } else if let Some(multi) = &multi {
        multi.best().clone()
    } else {
        solve_and_verify(solver.as_ref(), problem, &from, &settings, &mut observer).map_err(solver_error)?
    };
    bar.finish_and_clear();

    let x = &report.x;
    let m = problem.samples_per_period;
    let evaluation = problem.evaluate(x, &EvaluationRequest { parallel: true, ..EvaluationRequest::values() });
    let margins = worst_by_kind(problem, x, &evaluation, m);
    let gait = problem.gait(x);

    let mut record = json!({
        "gait": gait.to_document(),
        "problem": problem.name,
        "problem_file": args.problem.display().to_string(),
        "solver": solver.name(),
        "status": report.status.name(),
        "objective_name": problem.objective.name(),
        "objective": number(report.objective),
        "objective_unit": unit,
        "violation": number(report.violation),
        "mean_thrust_N": number(evaluation.mean_thrust_n),
        "mean_power_W": number(evaluation.mean_power_w),
        "mean_positive_power_W": number(evaluation.mean_positive_power_w),
        "peak_torque_Nm": evaluation.peak_torque_nm,
        "variables": variables(problem, x),
        "samples_per_period": m,
        "coulomb_friction": "true-sign",
        "constraint_margins": margins.iter().map(margin_record).collect::<Vec<_>>(),
        "verification": verification_json(report.verification.as_ref()),
        "statistics": {
            "value_evaluations": report.counts.values,
            "gradient_evaluations": report.counts.gradients,
            "evaluations": report.counts.values + report.counts.gradients,
            "iterations": report.history.len(),
            "wall_time_s": report.wall_time_s,
            "total_wall_time_s": command_started.elapsed().as_secs_f64(),
            "seed": args.seed,
            "max_evaluations": settings.max_evaluations,
        },
        "history": history_json(&report.history),
    });
    let mut success_line = None;
    if let Some(multi) = &multi {
        let best = multi.best();
        let target = best.objective - SUCCESS_TOLERANCE * best.objective.abs().max(1e-12);
        let rate = multi.success_rate(target, settings.feasibility_tolerance);
        let successes = (rate * multi.outcomes.len() as f64).round() as usize;
        success_line = Some(format!(
            "starts: {} (seed {}), {successes} reached the best objective within {} (relative), best is start {}",
            multi.outcomes.len(),
            args.seed,
            num(SUCCESS_TOLERANCE),
            multi.best_index
        ));
        let runs: Vec<Value> = multi
            .outcomes
            .iter()
            .map(|o| {
                json!({
                    "start_index": o.start_index,
                    "start": variables(problem, &o.start),
                    "status": o.report.status.name(),
                    "objective": number(o.report.objective),
                    "violation": number(o.report.violation),
                    "verified_feasible": o.report.verification.as_ref().map(|v| v.feasible),
                    "evaluations": o.report.counts.values + o.report.counts.gradients,
                    "wall_time_s": o.report.wall_time_s,
                })
            })
            .collect();
        record["multistart"] = json!({
            "starts": multi.outcomes.len(),
            "best_index": multi.best_index,
            "success_count": successes,
            "success_tolerance": SUCCESS_TOLERANCE,
            "wall_time_s": multi.wall_time_s,
            "runs": runs,
        });
    }
    if let Some(c) = &continuous {
        record["continuous"] = json!({
            "fine_feasible": c.fine_feasible,
            "rounds": c.rounds.iter().map(|r| json!({
                "limit_factor": r.limit_factor,
                "objective": number(r.objective),
                "fine_violation": number(r.fine_violation),
            })).collect::<Vec<_>>(),
            "sampled_optimum": report_summary(problem, &c.sampled),
            "fine_optimum": report_summary(problem, &c.fine),
        });
    }

    let mut out_file = out_file;
    let mut json_bytes = serde_json::to_vec_pretty(&record)?;
    json_bytes.push(b'\n');
    out_file.write_all(&json_bytes)?;
    let mut files = vec![out_file];
    if let Some(mut file) = plot_file {
        let fine_m = finopt_solvers::VERIFICATION_FACTOR * m;
        let request = EvaluationRequest {
            samples: true,
            samples_per_period: Some(fine_m),
            parallel: true,
            ..EvaluationRequest::values()
        };
        let fine = problem.evaluate(x, &request);
        let trace = OptimumTrace {
            samples: fine.samples.unwrap_or_default(),
            torque_limits_nm: problem.limits.torque_nm.clone(),
            speed_limit_rad_s: problem.limits.speed_rad_s,
            history: report.history.clone(),
            objective_label: format!("{} ({unit})", problem.objective.name()),
        };
        let title = format!(
            "{}: {} optimum, {} = {} {unit}",
            problem.name,
            solver.name(),
            problem.objective.name(),
            sig(report.objective, 7)
        );
        let svg = optimum_svg(&trace, &title).context("--plot")?;
        file.write_all(svg.as_bytes())?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;

    // The summary.
    let counts = report.counts;
    let mut rows: Vec<Vec<String>> = vec![
        vec!["problem".into(), format!("{} ({})", problem.name, args.problem.display())],
        vec!["solver".into(), solver.name().into()],
        vec!["status".into(), report.status.name().into()],
        vec![
            "objective".into(),
            format!(
                "{} {unit} ({}, maximized, {m} samples per period)",
                sig(report.objective, 7),
                problem.objective.name()
            ),
        ],
        vec!["mean thrust".into(), format!("{} N", sig(evaluation.mean_thrust_n, 7))],
        vec!["mean power".into(), format!("{} W", sig(evaluation.mean_power_w, 7))],
        vec!["violation".into(), num(report.violation)],
    ];
    if let Some(v) = &report.verification {
        let samples = v.samples_per_period.map_or(String::new(), |s| format!(", {s} samples per period"));
        rows.push(vec![
            "verified".into(),
            format!(
                "objective {} {unit}, violation {}, feasible {}{samples}, true Coulomb sign",
                sig(v.objective, 7),
                num(v.violation),
                if v.feasible { "yes" } else { "NO" }
            ),
        ]);
        let place = verified_where(v);
        if !place.is_empty() {
            rows.push(vec!["worst constraint".into(), place]);
        }
    }
    rows.push(vec![
        "evaluations".into(),
        format!("{} values, {} gradients, {} iterations", counts.values, counts.gradients, report.history.len()),
    ]);
    rows.push(vec!["wall time".into(), format!("{} s", sig(report.wall_time_s, 4))]);
    if let Some(line) = success_line {
        rows.push(vec!["multi-start".into(), line]);
    }
    if let Some(c) = &continuous {
        rows.push(vec![
            "sampled optimum".into(),
            format!(
                "{} {unit}, fine-grid violation {}",
                sig(c.sampled.objective, 7),
                num(c.sampled.verification.as_ref().map_or(f64::NAN, |v| v.violation))
            ),
        ]);
        rows.push(vec![
            "fine-grid optimum".into(),
            format!(
                "{} {unit} after {} rounds, fine-grid feasible {}",
                sig(c.fine.objective, 7),
                c.rounds.len(),
                if c.fine_feasible { "yes" } else { "NO" }
            ),
        ]);
    }
    rows.push(vec!["gait".into(), describe(&gait)]);
    let mut lines = table(&rows, &[false, false], "");
    lines.push("optimal variables:".into());
    let var_rows: Vec<Vec<String>> = problem
        .variable_names
        .iter()
        .zip(x)
        .enumerate()
        .map(|(k, (name, v))| {
            vec![name.clone(), sig(*v, 7), format!("[{}, {}]", num(problem.lower[k]), num(problem.upper[k]))]
        })
        .collect();
    lines.extend(table(&var_rows, &[false, true, false], "  "));
    if !margins.is_empty() {
        lines.push(format!("constraints at the optimum ({m} samples per period, worst row of each kind):"));
        lines.extend(crate::text::constraint_table(&margins, "  "));
    }
    lines.push(format!("wrote {}", written.join(", ")));
    let mut stdout = std::io::stdout().lock();
    for line in lines {
        let _ = writeln!(stdout, "{line}");
    }
    Ok(())
}
