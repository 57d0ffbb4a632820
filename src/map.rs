//! `finopt map`: the least-power gait for every demanded mean thrust, forward and reverse, as a
//! map file (JSON), a table (CSV) and a plot. The policy (the ends, continuation, verification)
//! is [`finopt_solvers::map`]; this is the command line around it.

use crate::load::load_problem;
use crate::optimize::{EXIT_NOT_VERIFIED, progress_bar, solver_error};
use crate::output::{StagedFile, check_distinct, commit};
use crate::provenance::stamped;
use anyhow::{Result, anyhow, bail};
use finopt_problems::report::sig;
use finopt_solvers::map::{DEFAULT_POINTS, MapCost, MapRange, MapSettings, ThrustMap, map};
use finopt_solvers::optimize::OptimizeSettings;
use finopt_solvers::{NoObserver, SolverError, SolverKind};
use std::path::PathBuf;

/// Arguments of `finopt map`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Each point minimizes the mean positive mechanical power P̄⁺ (servos do not recover \
energy), or with --minimize peak-torque the peak torque, with its mean thrust held within 1e-6 of the map's thrust \
scale of the demand, and every limit at every instant. Exit status: 0 when every point is verified feasible; 3 when one is not (the files are still written); 2 \
for bad input.")]
#[command(
    mut_arg("out", |a| a.value_name("MAP.json").help(
        "Map file (JSON): the ends, every point's gait, thrust, power, peak torques, worst margin and status, \
         the branch switches"
    )),
    mut_arg("plot", |a| a.value_name("MAP.svg").help(
        "Also plot the map (SVG): power and peak torque against thrust, and the gait's variables"
    ))
)]
pub struct MapArgs {
    /// Problem file (TOML) with an `[optimize]` section; its objective is replaced (the ends
    /// maximize forward and reverse thrust, the points minimize power), its limits kept.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Number of demanded thrusts, evenly spaced over the range, ends included.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_POINTS)]
    pub points: usize,

    /// The demands' range in newtons, FROM,TO (e.g. -2,6), inside what the fin can push
    /// [default: from the largest reverse to the largest forward mean thrust].
    #[arg(long, value_name = "FROM,TO", conflicts_with = "thrust_fraction")]
    pub thrust_n: Option<String>,

    /// The demands' range as fractions FROM,TO of the largest thrusts: −1 the largest reverse,
    /// 0 none, 1 the largest forward (e.g. 0,1 for forward only).
    #[arg(long, value_name = "FROM,TO")]
    pub thrust_fraction: Option<String>,

    /// What each point minimizes: mean-power (the mean positive mechanical power P̄⁺) or
    /// peak-torque (the least fraction of the torque limits that still reaches the demand, by
    /// bisection: about 13 solves a point).
    #[arg(long, value_name = "COST", value_enum, default_value_t = MapCost::MeanPositivePower)]
    pub minimize: MapCost,

    /// Solver of every solve (see `finopt optimize --help`).
    #[arg(long, value_name = "NAME", value_enum, default_value_t = SolverKind::Sqp, hide_possible_values = true)]
    pub solver: SolverKind,

    /// Seed of the end solves' starts.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// Starts of the two end solves (the points start from their neighbours) [default: as
    /// `optimize`].
    #[arg(long, value_name = "K")]
    pub starts: Option<usize>,

    /// Budget of point evaluations per solve [default: 100000].
    #[arg(long, value_name = "N")]
    pub max_evals: Option<usize>,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// Also write the points as a table (CSV): demand, thrust, power, peak torque, margin,
    /// feasibility and the gait's variables.
    #[arg(long, value_name = "MAP.csv")]
    pub csv: Option<PathBuf>,
}

/// `FROM,TO` of a range flag.
fn pair(flag: &str, text: &str) -> Result<(f64, f64)> {
    let values = crate::range::parse_values(flag, text)?;
    match values[..] {
        [from, to] => Ok((from, to)),
        _ => bail!("{flag}: expected two numbers FROM,TO (got {})", values.len()),
    }
}

/// A map setting's error as the user sees it, naming the flag.
fn map_error(error: SolverError) -> anyhow::Error {
    match &error {
        SolverError::InvalidSetting { setting, reason } => match setting.as_str() {
            "points" | "thrust_n" | "thrust_fraction" | "minimize" => {
                anyhow!("--{}: {reason}", setting.replace('_', "-"))
            }
            s if s.starts_with("limits.") => anyhow!("{error}"),
            _ => solver_error(error),
        },
        SolverError::Unsupported { .. } => solver_error(error),
    }
}

/// The points as CSV rows: demand, thrust, power, margin, feasibility, the peak torques and the
/// gait's variables.
fn write_csv(file: &mut StagedFile, result: &ThrustMap) -> Result<()> {
    let ray_count = result.points.first().map_or(0, |p| p.peak_torque_nm.len());
    let mut header: Vec<String> =
        ["demand_N", "mean_thrust_N", "mean_positive_power_W", "mean_power_W", "worst_margin", "feasible"]
            .map(String::from)
            .into();
    header.extend((1..=ray_count).map(|i| format!("ray{i}.peak_torque_Nm")));
    header.extend(result.points.first().map_or(Vec::new(), |p| p.variables.names.clone()));
    let rows = result.points.iter().map(|p| {
        let mut row = vec![
            p.demand_n,
            p.mean_thrust_n,
            p.mean_positive_power_w,
            p.mean_power_w,
            p.worst_margin,
            f64::from(u8::from(p.feasible)),
        ];
        row.extend(&p.peak_torque_nm);
        row.extend(&p.variables.values);
        row
    });
    file.write_csv(&header, rows)
}

/// Runs `finopt map`.
pub fn run(args: &MapArgs) -> Result<()> {
    let range = match (&args.thrust_n, &args.thrust_fraction) {
        (Some(text), _) => {
            let (from, to) = pair("--thrust-n", text)?;
            MapRange::ThrustN(from, to)
        }
        (None, Some(text)) => {
            let (from, to) = pair("--thrust-fraction", text)?;
            MapRange::Fraction(from, to)
        }
        (None, None) => MapRange::Full,
    };
    let builder = OptimizeSettings::builder().solver(args.solver).seed(args.seed).starts(args.starts);
    let optimize = builder.max_evaluations(args.max_evals).build().map_err(solver_error)?;
    let cost = args.minimize;
    let settings = MapSettings::new(args.points, range, optimize).map_err(map_error)?.with_cost(cost);
    let loaded = load_problem(&args.problem)?;
    let Some(problem) = loaded.optimization.as_ref() else {
        bail!("{}: problem {} has no [optimize] section (nothing to map)", args.problem.display(), loaded.name);
    };
    let (mut out_file, plot_file) = args.output.stage()?;
    let mut csv_file = args.csv.as_deref().map(|p| StagedFile::create("--csv", p)).transpose()?;
    check_distinct(
        &[Some(&out_file), csv_file.as_ref(), plot_file.as_ref()].into_iter().flatten().collect::<Vec<_>>(),
    )?;

    let bar = progress_bar(Some(settings.points() as u64));
    bar.set_message(format!("{} map of {}: the ends, then {} points", args.solver, problem.name, settings.points()));
    let on_point = |done: usize, _total: usize| bar.set_position(done as u64);
    let mut result = map(problem, &settings, &mut NoObserver, &on_point).map_err(map_error)?;
    bar.finish_and_clear();
    result.problem_file = args.problem.display().to_string();

    let mut json_bytes = serde_json::to_vec_pretty(&stamped(&result, &args.problem)?)?;
    json_bytes.push(b'\n');
    out_file.write_all(&json_bytes)?;
    if let Some(file) = csv_file.as_mut() {
        write_csv(file, &result)?;
    }
    let mut files = vec![out_file];
    files.extend(csv_file);
    if let Some(mut file) = plot_file {
        let what = if cost == MapCost::PeakTorque { "least peak torque" } else { "least P̄⁺" };
        let title = format!("{}: {what} for each mean thrust ({})", result.problem, result.solver);
        file.write_svg(finopt_plot::map::map_svg(&result, problem, &title))?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;
    for line in summary(&result) {
        crate::report!("{line}");
    }
    crate::report!("wrote {}", written.join(", "));
    if !result.all_feasible() {
        let bad = result.points.len() - result.statistics.feasible_points;
        eprintln!("note: exit status {EXIT_NOT_VERIFIED}: {bad} point(s) not verified feasible (written anyway)");
        std::process::exit(EXIT_NOT_VERIFIED);
    }
    Ok(())
}

/// The console report: the range, a line per point, the branch switches.
fn summary(result: &ThrustMap) -> Vec<String> {
    let s = &result.statistics;
    let mut lines = vec![
        format!(
            "map of {}: mean thrust from {} N (most reverse) to {} N (most forward), {} points in {:.1} s ({} solves)",
            result.problem,
            sig(result.reverse.mean_thrust_n, 6),
            sig(result.forward.mean_thrust_n, 6),
            result.points.len(),
            s.wall_time_s,
            s.solves
        ),
        format!("{:>12} {:>12} {:>12} {:>14} {:>12}  status", "demand N", "thrust N", "P̄⁺ W", "peak τ N m", "margin"),
    ];
    for p in &result.points {
        let peak = p.peak_torque_nm.iter().copied().fold(0.0, f64::max);
        lines.push(format!(
            "{:>12} {:>12} {:>12} {:>14} {:>12}  {}{}",
            sig(p.demand_n, 6),
            sig(p.mean_thrust_n, 6),
            sig(p.mean_positive_power_w, 5),
            sig(peak, 4),
            sig(p.worst_margin, 3),
            p.status.name(),
            if p.feasible { "" } else { ", NOT verified feasible" }
        ));
    }
    for b in &result.branch_switches {
        lines.push(format!(
            "branch switch between {} N and {} N: {} moves {:.0} % of its bounds",
            sig(b.demand_n[0], 6),
            sig(b.demand_n[1], 6),
            b.variable,
            100.0 * b.jump
        ));
    }
    lines
}
