//! `finopt bench`: every solver on every problem of a directory, repeated with different seeds;
//! a table per problem × solver and a Dolan–Moré performance profile.

use crate::optimize::{progress_bar, solver_error};
use crate::output::{StagedFile, check_distinct, commit};
use anyhow::{Context, Result};
use finopt_plot::results::profile_svg;
use finopt_problems::nlp::NlpProblem;
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_problems::report::{sig, table};
use finopt_solvers::bench::{BenchError, BenchProgress, BenchSettings, problem_library, run_bench, solver_list};
use finopt_solvers::{RunSettings, Solver};
use std::path::PathBuf;

#[path = "bench_scaling.rs"]
mod scaling;

/// Arguments of `finopt bench`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("BENCH.json").help(
        "Benchmark file (JSON): every run, the summaries and the performance profile"
    )),
    mut_arg("plot", |a| a.value_name("PROFILE.svg").help(
        "Also plot the performance profile ρ_s(τ) against log₂ τ (SVG; with --scaling: time and memory \
         against rays, log-log)"
    ))
)]
pub struct BenchArgs {
    /// Directory of problem files: every *.toml with an `[optimize]` section is benchmarked.
    #[arg(long, value_name = "DIR", default_value = "problems")]
    pub problems: PathBuf,

    /// Comma-separated solvers [default: every solver: sqp,lbfgs-al,nelder-mead,pso,grid].
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub solvers: Option<Vec<String>>,

    /// Runs per problem and solver (seeds S, S+1, …).
    #[arg(long, value_name = "R", default_value_t = 3)]
    pub repeats: usize,

    /// Budget of point evaluations of every run [default: 10000 per variable of the problem, at
    /// most 100000].
    #[arg(long, value_name = "N")]
    pub max_evals: Option<usize>,

    /// Seed of the first repeat.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// Also write the table as Markdown.
    #[arg(long, value_name = "BENCH.md")]
    pub markdown: Option<PathBuf>,

    /// Instead: how SQP's cost grows with the ray count, on this problem rebuilt with each of
    /// --rays rays (one start from its start, side by side).
    #[arg(long, value_name = "PROBLEM.toml")]
    pub scaling: Option<PathBuf>,

    /// Ray counts of --scaling (comma-separated).
    #[arg(long, value_name = "LIST", value_delimiter = ',', default_value = "8,16,32,64")]
    pub rays: Vec<usize>,

    /// Where --scaling's limits hold: continuous (at every instant, as `finopt optimize`) or
    /// sampled (at the problem's M samples only).
    #[arg(long, value_name = "MODE", value_enum, default_value_t = LimitMode::Continuous, requires = "scaling")]
    pub limits: LimitMode,
}

/// A benchmark error as the user sees it, naming the flag.
fn bench_error(error: BenchError) -> anyhow::Error {
    match error {
        BenchError::Invalid { setting, reason } => anyhow::anyhow!("--{setting}: {reason}"),
        BenchError::Problem(e) => anyhow::anyhow!(e),
    }
}

/// Runs `finopt bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(problem) = &args.scaling {
        return scaling::run(args, problem);
    }
    let kinds = solver_list(args.solvers.as_deref()).map_err(bench_error)?;
    let names: Vec<String> = kinds.iter().map(|k| k.to_string()).collect();
    let solvers: Vec<Box<dyn Solver>> = kinds.iter().map(|k| k.solver()).collect();
    let defaults = RunSettings::default();
    let run = RunSettings {
        seed: args.seed,
        max_evaluations: args.max_evals.unwrap_or(defaults.max_evaluations),
        ..defaults
    };
    let settings = BenchSettings::new(args.repeats, run).map_err(solver_error)?;
    // A budget given is every run's; the default scales with each problem's variables.
    let settings = if args.max_evals.is_some() { settings.with_fixed_budget() } else { settings };
    let library = problem_library(&args.problems).map_err(bench_error)?;
    for entry in &library {
        for warning in &entry.warnings {
            eprintln!("warning: {}: {warning}", entry.path.display());
        }
    }
    let problems: Vec<OptimizationProblem> = library.into_iter().map(|entry| entry.problem).collect();
    let (mut out_file, plot_file) = args.output.stage()?;
    let md_file = args.markdown.as_deref().map(|p| StagedFile::create("--markdown", p)).transpose()?;
    {
        let mut all = vec![&out_file];
        all.extend(md_file.as_ref());
        all.extend(plot_file.as_ref());
        check_distinct(&all)?;
    }

    let problem_refs: Vec<&dyn NlpProblem> = problems.iter().map(|p| p as &dyn NlpProblem).collect();
    let solver_refs: Vec<&dyn Solver> = solvers.iter().map(|s| s.as_ref()).collect();
    let total = problem_refs.len() * solver_refs.len() * args.repeats;
    let bar = progress_bar(Some(total as u64));
    let started = std::time::Instant::now();
    let mut progress = |p: BenchProgress<'_>| {
        bar.set_position(p.done as u64);
        if let Some((problem, solver, repeat)) = p.next {
            bar.set_message(format!("now {solver} on {problem}, repeat {}", repeat + 1));
        }
    };
    let result = run_bench(&problem_refs, &solver_refs, &settings, &mut progress).map_err(solver_error)?;
    bar.finish_and_clear();
    let wall_time = started.elapsed().as_secs_f64();

    let units: Vec<(String, &'static str)> = problems.iter().map(|p| (p.name.clone(), p.objective.unit())).collect();
    let table_rows = result.table(&units);
    let unsupported_pairs = result.unsupported_pairs();

    out_file.write_json(&result.document(&settings, &args.problems, &names, wall_time))?;
    let mut files = vec![out_file];
    if let Some(mut file) = md_file {
        let text = result.markdown(problems.len(), &args.problems, &settings, &units);
        file.write_all(text.as_bytes())?;
        files.push(file);
    }
    if let Some(mut file) = plot_file {
        let title = format!("finopt bench: {} problems, {} repeats", problems.len(), args.repeats);
        let svg = profile_svg(&result.profile, &title).context("--plot")?;
        file.write_all(svg.as_bytes())?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;

    let mut lines = vec![format!(
        "{} runs ({} problems × {} solvers × {} repeats) in {} s, {} evaluations per run",
        result.runs.len(),
        problems.len(),
        solvers.len(),
        args.repeats,
        sig(wall_time, 3),
        settings.budget_text()
    )];
    lines.extend(table(&table_rows, &[false, false, true, true, true, true, true], ""));
    if !unsupported_pairs.is_empty() {
        lines.push(format!("unsupported: {}", unsupported_pairs.join(", ")));
    }
    lines.push(format!("wrote {}", written.join(", ")));
    for line in lines {
        crate::report!("{line}");
    }
    Ok(())
}
