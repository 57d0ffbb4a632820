//! `finopt optimize`: solve a problem's `[optimize]` section with its limits at every instant (or
//! at the samples only), verify the optimum at every instant and write it as a result file
//! (readable back as a gait by `evaluate` and `simulate`). The policy (start counts, multi-start,
//! the limit mode, the record) is [`finopt_solvers::optimize`]; this is the command line around
//! it, with the summary's verdict and the exit code ([`EXIT_NOT_VERIFIED`]).

use crate::gait::{check_ray_count, read_gait_file};
use crate::load::load_problem;
use crate::output::{check_distinct, commit};
use crate::provenance::stamped;
use anyhow::{Context, Result, anyhow, bail};
use finopt_plot::results::{OptimumTrace, optimum_svg};
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_problems::report::{num, sig};
use finopt_solvers::optimize::{OptimizeSettings, optimize};
use finopt_solvers::{HistoryEntry, Observer, SolverError, SolverKind, first_out_of_bounds};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The exit code of a run whose result is infeasible or numerically failed (the result file is
/// still written); 0 means solved and verified feasible at every instant, 2 bad input.
pub const EXIT_NOT_VERIFIED: i32 = 3;

/// Arguments of `finopt optimize`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 when solved and verified feasible at every instant; 3 when the result is \
infeasible or numerically failed (the result file and plot are still written); 2 for bad input.")]
#[command(
    mut_arg("out", |a| a.value_name("RESULT.json").help(
        "Result file (JSON): the optimal gait, objective, variables, constraint margins, verification, \
         statistics and history"
    )),
    mut_arg("plot", |a| a.value_name("RESULT.svg").help(
        "Also plot the optimum (SVG): ray angles, rates, forces, torques against their limits over one \
         period, and the convergence history"
    ))
)]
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

    /// Do not solve the traveling sine a larger family contains first (by default its optimum,
    /// lifted exactly, is one more start, so the result is never below it).
    #[arg(long)]
    pub no_contained_start: bool,

    /// Start from this gait (JSON; a result file works too) instead of the problem's start; it
    /// must be of the problem's family and sizes and inside the bounds.
    #[arg(long, value_name = "GAIT.json")]
    pub start: Option<PathBuf>,

    /// Where the torque, speed, angle and separation limits hold: continuous (at every instant:
    /// each constraint is its quantity's maximum between two samples, located by Brent's method)
    /// or sampled (at the problem's M samples only).
    #[arg(long, value_name = "MODE", value_enum, default_value_t = LimitMode::Continuous)]
    pub limits: LimitMode,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,
}

/// A progress bar on stderr, drawn only when stderr is a terminal.
pub fn progress_bar(length: Option<u64>) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let (bar, template) = match length {
        Some(n) => (ProgressBar::new(n), "{elapsed_precise} [{bar:30}] {pos}/{len}, ETA {eta} {msg}"),
        None => (ProgressBar::new_spinner(), "{spinner} {elapsed_precise} {msg}"),
    };
    let style = ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style.progress_chars("=> "));
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

/// Shows each iteration's best objective and violation so far on the progress bar, or the
/// starts done of a multi-start run.
struct ProgressObserver {
    bar: ProgressBar,
    unit: &'static str,
    best: Option<(f64, f64)>,
    starts: Box<dyn Fn(usize, usize) + Sync>,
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

    fn starts_progress(&self) -> Option<&(dyn Fn(usize, usize) + Sync)> {
        Some(self.starts.as_ref())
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

/// Runs `finopt optimize`.
pub fn run(args: &OptimizeArgs) -> Result<()> {
    let command_started = Instant::now();
    let limits = args.limits;
    let builder = OptimizeSettings::builder().solver(args.solver).seed(args.seed).starts(args.starts);
    let builder = builder.max_evaluations(args.max_evals).limit_mode(limits).contained_start(!args.no_contained_start);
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
    let (mut out_file, plot_file) = args.output.stage()?;
    check_distinct(&[&out_file].into_iter().chain(plot_file.as_ref()).collect::<Vec<_>>())?;

    let starts = settings.starts_for(problem);
    let bar = progress_bar((starts > 1).then_some(starts as u64));
    let parallel = if starts > 1 { format!(": {starts} starts in parallel") } else { String::new() };
    bar.set_message(format!("{} on {}{parallel}", args.solver, problem.name));
    let starts_bar = bar.clone();
    let mut observer = ProgressObserver {
        bar: bar.clone(),
        unit: problem.objective.unit(),
        best: None,
        starts: Box::new(move |done, _| starts_bar.set_position(done as u64)),
    };
    let mut result = optimize(problem, &settings, &mut observer).map_err(solver_error)?;
    bar.finish_and_clear();
    result.problem_file = args.problem.display().to_string();
    result.statistics.total_wall_time_s = command_started.elapsed().as_secs_f64();

    let mut json_bytes = serde_json::to_vec_pretty(&stamped(&result, &args.problem)?)?;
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
    let mut lines = crate::optimize_summary::summary(&args.problem, problem, &result);
    lines.push(format!("wrote {}", written.join(", ")));
    for line in lines {
        crate::report!("{line}");
    }
    if !result.succeeded() {
        let why = if result.verified_feasible() { result.status.name() } else { "not verified feasible" };
        eprintln!("note: exit status {EXIT_NOT_VERIFIED}: the result is {why} (written anyway)");
        std::process::exit(EXIT_NOT_VERIFIED);
    }
    Ok(())
}
