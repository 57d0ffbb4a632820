//! `finopt optimize`: solve a problem's `[optimize]` section with its limits at every instant (or
//! at the samples only), verify the optimum at every instant and write it as a result file
//! (readable back as a gait by `evaluate` and `simulate`). The policy (start counts, multi-start,
//! the limit mode, the record) is [`finopt_solvers::optimize`]; this is the command line around
//! it, with the summary's verdict and the exit code ([`EXIT_NOT_VERIFIED`]).

use crate::gait::{check_ray_count, describe, read_gait_file};
use crate::load::load_problem;
use crate::output::{StagedFile, check_distinct, commit};
use crate::text::{constraint_table, num, sig, table};
use anyhow::{Context, Result, anyhow, bail};
use finopt_plot::results::{OptimumTrace, optimum_svg};
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_solvers::optimize::{OptimizeResult, OptimizeSettings, optimize};
use finopt_solvers::{HistoryEntry, Observer, SolverError, SolverKind, Verification, first_out_of_bounds};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The exit code of a run whose result is infeasible or numerically failed (the result file is
/// still written); 0 means solved and verified feasible at every instant, 2 bad input.
pub const EXIT_NOT_VERIFIED: i32 = 3;

/// Where `--limits` enforces the per-instant limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LimitsArg {
    /// At every instant: each row the maximum of its quantity between two samples.
    Continuous,
    /// At the M samples only (the quantity may exceed its limit between them).
    Sampled,
}

impl From<LimitsArg> for LimitMode {
    fn from(arg: LimitsArg) -> Self {
        match arg {
            LimitsArg::Continuous => LimitMode::Continuous,
            LimitsArg::Sampled => LimitMode::Sampled,
        }
    }
}

/// Arguments of `finopt optimize`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 when solved and verified feasible at every instant; 3 when the result is \
infeasible or numerically failed (the result file and plot are still written); 2 for bad input.")]
pub struct OptimizeArgs {
    /// Problem file (TOML) with an `[optimize]` section, e.g. problems/two_ray_torque_limited.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Solver: sqp (gradient-based SQP, the best for torque-limited problems), lbfgs-al
    /// (augmented Lagrangian with L-BFGS-B), nelder-mead, pso (particle swarm) or grid (≤ 4
    /// variables).
    #[arg(long, value_name = "NAME", value_enum, default_value_t = SolverKind::Sqp, hide_possible_values = true)]
    pub solver: SolverKind,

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

    /// Where the torque, speed, angle and separation limits hold: continuous (at every instant:
    /// each constraint is its quantity's maximum between two samples, located by Brent's method)
    /// or sampled (at the problem's M samples only).
    #[arg(long, value_name = "MODE", value_enum, default_value_t = LimitsArg::Continuous)]
    pub limits: LimitsArg,

    /// Deprecated: the same as `--limits continuous` (the default).
    #[arg(long, hide = true, conflicts_with = "limits")]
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
    let (bar, template) = match length {
        Some(n) => (ProgressBar::new(n), "{elapsed_precise} [{bar:30}] {pos}/{len} {msg}"),
        None => (ProgressBar::new_spinner(), "{spinner} {elapsed_precise} {msg}"),
    };
    let style = ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style.progress_chars("=> "));
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// Shows each iteration's best objective and violation so far on the progress bar.
struct ProgressObserver {
    bar: ProgressBar,
    unit: &'static str,
    best: Option<(f64, f64)>,
}

impl Observer for ProgressObserver {
    fn on_iteration(&mut self, e: &HistoryEntry) {
        let (objective, violation) = match self.best {
            Some((o, v)) if !(e.violation < v || (e.violation <= v && e.objective > o)) => (o, v),
            _ => (e.objective, e.violation),
        };
        self.best = Some((objective, violation));
        let (objective, violation, unit) = (sig(objective, 7), num(violation), self.unit);
        self.bar.set_message(format!(
            "iteration {}, best objective {objective} {unit}, violation {violation}, {} evaluations",
            e.iteration, e.evaluations
        ));
    }
}

/// The options behind the settings that solver errors name.
const FLAGS: [(&str, &str); 4] =
    [("max_evaluations", "--max-evals"), ("starts", "--starts"), ("start", "--start"), ("repeats", "--repeats")];

/// A solver error as the user sees it, naming the option.
pub fn solver_error(error: SolverError) -> anyhow::Error {
    match &error {
        SolverError::InvalidSetting { setting, reason } => match FLAGS.iter().find(|(name, _)| name == setting) {
            Some((_, flag)) => anyhow!("{flag}: {reason}"),
            None => anyhow!("{error}"),
        },
        SolverError::Unsupported { .. } => anyhow!("--solver: {error}"),
    }
}

/// The variables of the gait file `path` as a start of `problem` (inside its bounds).
fn start_point(problem: &OptimizationProblem, path: &Path) -> Result<Vec<f64>> {
    let gait = read_gait_file(path).map_err(|e| anyhow!("{}", format!("{e:#}").replacen("--gait", "--start", 1)))?;
    check_ray_count(path, &gait, &problem.name, problem.ray_count())
        .map_err(|e| anyhow!("{}", e.to_string().replacen("--gait", "--start", 1)))?;
    let x = problem
        .variables_of(&gait)
        .map_err(|reason| anyhow!("--start {}: not a start of problem {}: {reason}", path.display(), problem.name))?;
    if let Some(k) = first_out_of_bounds(problem, &x) {
        let (name, lower, upper) = (&problem.variable_names[k], problem.lower[k], problem.upper[k]);
        let (value, lower, upper) = (num(x[k]), num(lower), num(upper));
        bail!("--start {}: {name} = {value} is outside its bounds [{lower}, {upper}]", path.display());
    }
    Ok(x)
}

/// The summary table: problem, solver, status, objective, verification, multi-start, ....
fn summary(args: &OptimizeArgs, problem: &OptimizationProblem, r: &OptimizeResult) -> Vec<String> {
    let (unit, m, stats) = (r.objective_unit, r.samples_per_period, &r.statistics);
    let objective = sig(r.objective, 7);
    let mut rows: Vec<(&str, String)> = vec![
        ("problem", format!("{} ({})", r.problem, args.problem.display())),
        ("solver", r.solver.to_string()),
        ("status", r.status.name().into()),
        ("objective", format!("{objective} {unit} ({}, maximized, {m} samples per period)", r.objective_name)),
        ("mean thrust", format!("{} N", sig(r.mean_thrust_n, 7))),
        ("mean power", format!("{} W", sig(r.mean_power_w, 7))),
        ("violation", num(r.violation)),
    ];
    if let Some(v) = &r.verification {
        rows.extend(verification_rows(v, unit));
    }
    let (values, gradients, iterations) = (stats.value_evaluations, stats.gradient_evaluations, stats.iterations);
    rows.push(("evaluations", format!("{values} values, {gradients} gradients, {iterations} iterations")));
    rows.push(("wall time", format!("{} s", sig(stats.wall_time_s, 4))));
    if let Some(ms) = &r.multistart {
        let (starts, seed, within) = (ms.starts, stats.seed, num(ms.success_tolerance));
        let reached = format!("{} reached the best objective within {within} (relative)", ms.success_count);
        let best = format!("best is start {}", ms.best_index);
        rows.push(("multi-start", format!("starts: {starts} (seed {seed}), {reached}, {best}")));
    }
    rows.push(("gait", describe(&problem.gait(r.x()))));
    let mut lines = table(&rows.into_iter().map(|(k, v)| vec![k.into(), v]).collect::<Vec<_>>(), &[false, false], "");
    lines.push("optimal variables:".into());
    let (names, bounds) =
        (&problem.variable_names, |k: usize| format!("[{}, {}]", num(problem.lower[k]), num(problem.upper[k])));
    let variables: Vec<Vec<String>> =
        (0..names.len()).map(|k| vec![names[k].clone(), sig(r.x()[k], 7), bounds(k)]).collect();
    lines.extend(table(&variables, &[false, true, false], "  "));
    if !r.margins.is_empty() {
        lines.push(format!("constraints at the optimum ({m} samples per period, worst row of each kind):"));
        lines.extend(constraint_table(&r.margins, "  "));
    }
    lines.push(verdict(r));
    lines
}

/// `torque, ray 2, t = 0.0312 s`.
fn place(kind: Option<&str>, ray: Option<usize>, time_s: Option<f64>) -> String {
    let mut place: Vec<String> = kind.map(String::from).into_iter().collect();
    place.extend(ray.map(|ray| format!("ray {ray}")));
    place.extend(time_s.map(|t| format!("t = {} s", sig(t, 4))));
    place.join(", ")
}

/// The verification's rows of the summary: the located peaks at M, the dense grid, the
/// objective's change on the finer grid.
fn verification_rows(v: &Verification, unit: &str) -> Vec<(&'static str, String)> {
    let yes_no = |yes: bool| if yes { "yes" } else { "NO" };
    let mut rows = Vec::new();
    let peaks = num(v.peak_violation.unwrap_or(v.violation));
    let where_ = place(v.worst_constraint.as_deref(), v.worst_ray, v.worst_time_s);
    let samples = v.samples_per_period.map_or(String::new(), |m| format!(" ({m} sample intervals)"));
    rows.push(("peak check", format!("located peaks{samples}: violation {peaks}, worst {where_}")));
    if let (Some(value), Some(limit), Some(u)) = (v.worst_value, v.worst_limit, v.worst_unit) {
        let kind = v.worst_constraint.as_deref().unwrap_or("");
        rows.push(("worst peak", format!("{kind} {} {u} (limit {} {u})", sig(value.abs(), 7), num(limit))));
    }
    if let Some(dense) = v.dense_violation {
        let where_ = place(v.dense_worst_constraint.as_deref(), v.dense_worst_ray, v.dense_worst_time_s);
        let samples = v.dense_samples_per_period.map_or(String::new(), |m| format!(" ({m} samples per period)"));
        rows.push(("dense check", format!("dense grid{samples}: violation {}, worst {where_}", num(dense))));
    }
    let feasible = format!("{} (violation {}, true Coulomb sign)", yes_no(v.feasible), num(v.violation));
    rows.push(("verified", feasible));
    if let (Some(fine), Some(change), Some(m)) = (v.fine_objective, v.fine_objective_change, v.fine_samples_per_period)
    {
        let relative = if v.objective != 0.0 {
            format!(", {} %", sig(100.0 * change / v.objective.abs(), 3))
        } else {
            String::new()
        };
        let line =
            format!("{} {unit} at {m} samples per period (change {} {unit}{relative})", sig(fine, 7), sig(change, 3));
        rows.push(("fine objective", line));
    }
    rows
}

/// The summary's last line: whether the limits hold at every instant, with the worst peak and
/// its limit, or by how much and where they do not.
pub fn verdict(r: &OptimizeResult) -> String {
    let Some(v) = &r.verification else { return "limits: not verified".into() };
    let at = |ray: Option<usize>, t: Option<f64>| {
        let mut parts: Vec<String> = ray.map(|ray| format!("ray {ray}")).into_iter().collect();
        parts.extend(t.map(|t| format!("t = {} s", sig(t, 3))));
        parts.join(", ")
    };
    let kind = v.worst_constraint.as_deref().unwrap_or("constraint");
    let worst = match (v.worst_value, v.worst_limit, v.worst_unit) {
        (Some(value), Some(limit), Some(u)) => Some((value.abs(), limit, u)),
        _ => None,
    };
    let holds = |prefix: &str| match worst {
        Some((value, limit, u)) => {
            let place = at(v.worst_ray, v.worst_time_s);
            let place = if place.is_empty() { String::new() } else { format!(", {place}") };
            format!("{prefix}: worst {kind} {} {u} (limit {} {u}){place}", num_digits_fixed(value), num(limit))
        }
        None => format!("{prefix} (no per-instant limit)"),
    };
    let fails = |prefix: &str| match worst {
        Some((value, limit, u)) if value > limit => {
            let (excess, percent) = (value - limit, 100.0 * (value - limit) / limit);
            let place = at(v.worst_ray, v.worst_time_s);
            let place = if place.is_empty() { String::new() } else { format!(" at {place}") };
            format!(
                "{prefix}: {kind} exceeds {} {u} by {} {u} ({} %){place}",
                num(limit),
                sig(excess, 2),
                sig(percent, 2)
            )
        }
        _ => {
            let (dense, place) =
                (num(v.dense_violation.unwrap_or(v.violation)), at(v.dense_worst_ray, v.dense_worst_time_s));
            format!("{prefix}: violation {} (dense grid {dense}, {place})", num(v.violation))
        }
    };
    let dense = || {
        let m = v.dense_samples_per_period.map_or(String::new(), |m| format!(" at {m} samples per period"));
        let place = place(v.dense_worst_constraint.as_deref(), v.dense_worst_ray, v.dense_worst_time_s);
        format!("; dense check{m}: violation {} ({place})", num(v.dense_violation.unwrap_or(f64::NAN)))
    };
    if r.limits == LimitMode::Sampled.name() {
        let m = r.samples_per_period;
        let head = format!("limits enforced only at the {m} samples");
        if v.feasible {
            format!("{}{}", holds(&format!("{head}, and they hold at every instant")), dense())
        } else {
            format!("{}{}", fails(&format!("{head}; between them they do NOT hold")), dense())
        }
    } else if v.feasible {
        holds("limits hold at every instant")
    } else {
        fails("limits do NOT hold at every instant")
    }
}

/// A value with 7 decimals (0.5000000), for a limited quantity next to its limit.
fn num_digits_fixed(v: f64) -> String {
    format!("{v:.7}")
}

/// Runs `finopt optimize`.
pub fn run(args: &OptimizeArgs) -> Result<()> {
    let command_started = Instant::now();
    let limits = if args.continuous {
        eprintln!(
            "note: --continuous is deprecated; the limits hold at every instant by default (--limits continuous)"
        );
        LimitsArg::Continuous
    } else {
        args.limits
    };
    let builder = OptimizeSettings::builder().solver(args.solver).seed(args.seed).starts(args.starts);
    let builder = builder.max_evaluations(args.max_evals).limit_mode(limits.into());
    let settings = builder.build().map_err(solver_error)?;
    let loaded = load_problem(&args.problem)?;
    let Some(problem) = loaded.optimization.as_ref() else {
        bail!(
            "{}: problem {} has no [optimize] section (nothing to optimize; see `finopt check`)",
            args.problem.display(),
            loaded.name
        );
    };
    let settings = match args.start.as_deref() {
        Some(path) => settings.with_start(start_point(problem, path)?).map_err(solver_error)?,
        None => settings,
    };
    let mut out_file = StagedFile::create("--out", &args.out)?;
    let plot_file = args.plot.as_deref().map(|p| StagedFile::create("--plot", p)).transpose()?;
    check_distinct(&[&out_file].into_iter().chain(plot_file.as_ref()).collect::<Vec<_>>())?;

    let bar = progress_bar(None);
    let parallel = Some(settings.starts_for(problem)).filter(|&k| k > 1).map(|k| format!(": {k} starts in parallel"));
    bar.set_message(format!("{} on {}{}", args.solver, problem.name, parallel.unwrap_or_default()));
    let mut observer = ProgressObserver { bar: bar.clone(), unit: problem.objective.unit(), best: None };
    let mut result = optimize(problem, &settings, &mut observer).map_err(solver_error)?;
    bar.finish_and_clear();
    result.problem_file = args.problem.display().to_string();
    result.statistics.total_wall_time_s = command_started.elapsed().as_secs_f64();

    let mut json_bytes = serde_json::to_vec_pretty(&result)?;
    json_bytes.push(b'\n');
    out_file.write_all(&json_bytes)?;
    let mut files = vec![out_file];
    if let Some(mut file) = plot_file {
        let (objective, unit) = (sig(result.objective, 7), result.objective_unit);
        let title =
            format!("{}: {} optimum, {} = {objective} {unit}", result.problem, result.solver, result.objective_name);
        file.write_all(optimum_svg(&OptimumTrace::of_result(problem, &result), &title).context("--plot")?.as_bytes())?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;
    let mut lines = summary(args, problem, &result);
    lines.push(format!("wrote {}", written.join(", ")));
    let mut stdout = std::io::stdout().lock();
    for line in lines {
        let _ = writeln!(stdout, "{line}");
    }
    if !result.succeeded() {
        let _ = stdout.flush();
        drop(stdout);
        let why = if result.verified_feasible() { result.status.name() } else { "not verified feasible" };
        eprintln!("note: exit status {EXIT_NOT_VERIFIED}: the result is {why} (written anyway)");
        std::process::exit(EXIT_NOT_VERIFIED);
    }
    Ok(())
}
