//! `finopt simulate`: the clamped inverse dynamics of one gait (any family) as a time series
//! (paper fig. 3).

use crate::gait::{GaitArgs, choose};
use crate::load::load_problem;
use crate::output::{CsvSink, StagedFile, check_outputs, commit};
use crate::provenance::stamped;
use crate::range::count;
use anyhow::{Context, Result};
use finopt_plot::SimulationTrace;
use finopt_problems::report::num;
use finopt_rig::gait_choice::describe;
use finopt_rig::simulation::{
    MAX_SAMPLES, Sampling, SimulationSummary, StatsAccumulator, Workspace, csv_header, csv_row, located_peaks,
    non_finite_value, simulate_clamped,
};
use std::path::PathBuf;

/// Most samples drawn in the plot; longer simulations are thinned evenly for it.
const MAX_PLOT_SAMPLES: usize = 20_000;

/// Arguments of `finopt simulate`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("FILE.csv").help(
        "Output CSV: one row per sample with t_s, q_i (rad), q̇_i (rad/s), Fx, Fy, Fz (N) and the total, \
         hydrodynamic, membrane and rigid torque of every ray (N m)"
    )),
    mut_arg("plot", |a| a.value_name("FILE.svg").help(
        "Also write an SVG plot of angles, forces and torque parts over time (paper fig. 3)"
    ))
)]
pub struct SimulateArgs {
    /// Problem file (TOML), e.g. problems/two_ray_paper.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// The gait: a file or the traveling-wave flags.
    #[command(flatten)]
    pub gait: GaitArgs,

    /// Number of periods N to simulate (≥ 1).
    #[arg(long, value_name = "N", default_value_t = 1, allow_negative_numbers = true, value_parser = count())]
    pub periods: u32,

    /// Samples per period M (≥ 1): t_j = j/(M f), j = 0..N·M−1.
    #[arg(long, value_name = "M", default_value_t = 100, allow_negative_numbers = true, value_parser = count())]
    pub samples_per_period: u32,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// Also write a JSON summary: mean thrust and forces (N), peak forces (N), peak torque per
    /// ray (N m), peak angles and rates at the samples, the true peaks located at every instant
    /// with their times (peak_torque_located_Nm, peak_torque_time_s, …), mean power and mean positive power (W), the gait (as
    /// a gait document) and the sampling.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,
}

/// Runs `finopt simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let (gait, origin) = choose(&args.problem, &problem, &args.gait)?;
    let total = u64::from(args.periods) * u64::from(args.samples_per_period);
    let sampling = Sampling::checked(args.periods as usize, args.samples_per_period as usize).map_err(|_| {
        anyhow::anyhow!("--periods × --samples-per-period: at most {MAX_SAMPLES} samples (got {total})")
    })?;
    let fin = problem.build_fin()?;
    let n = fin.ray_count();

    let (mut csv_file, plot_file) = args.output.stage()?;
    let summary_file = StagedFile::optional("--summary", args.summary.as_deref())?;
    check_outputs(&[Some(&csv_file), summary_file.as_ref(), plot_file.as_ref()])?;

    // One pass: CSV rows stream into the staged file, statistics and the plot's trace accumulate.
    let stride = sampling.sample_count().div_ceil(MAX_PLOT_SAMPLES);
    let mut trace = plot_file.as_ref().map(|_| SimulationTrace::with_capacity(n, sampling.sample_count() / stride + 1));
    let mut accumulator = StatsAccumulator::new(n);
    let csv_path = csv_file.path().display().to_string();
    let header = csv_header(n);
    let mut csv = CsvSink::new(csv_file.writer(), &header)?;
    let mut row = Vec::with_capacity(1 + 6 * n + 3);
    let mut write_result = Ok(());
    let mut non_finite = None;
    simulate_clamped(&fin, &gait, sampling, &mut Workspace::new(n), |sample| {
        accumulator.push(&sample);
        if let Some(trace) = trace.as_mut()
            && sample.index % stride == 0
        {
            trace.push(&sample);
        }
        if write_result.is_ok() && non_finite.is_none() {
            csv_row(&sample, &mut row);
            non_finite = non_finite_value(&header, &row);
            if non_finite.is_none() {
                write_result = csv.row(&row);
            }
        }
    });
    if let Some(reason) = non_finite {
        anyhow::bail!("gait: {reason}; nothing written");
    }
    write_result.and_then(|()| csv.finish()).with_context(|| format!("--out: cannot write {csv_path}"))?;
    let stats = accumulator.finish();

    let mut files = vec![csv_file];
    if let Some(mut file) = summary_file {
        let located = located_peaks(&fin, &gait, sampling);
        let summary = SimulationSummary::new(&problem, &gait, &origin, sampling, &stats, &located);
        file.write_json(&stamped(&summary, &args.problem)?)?;
        files.push(file);
    }
    if let (Some(mut file), Some(trace)) = (plot_file, trace) {
        let title = format!("{}: {} ({} rays, clamped)", problem.name, describe(&gait), n);
        file.write_svg(finopt_plot::simulation_svg(&trace, &title))?;
        files.push(file);
    }
    let written = commit(files)?;
    crate::report!(
        "{}: {} ({}), {} samples: mean thrust {} N, mean power {} W",
        problem.name,
        describe(&gait),
        origin.text(),
        stats.sample_count,
        num(stats.mean_thrust_n()),
        num(stats.mean_power_w)
    );
    crate::report!("wrote {written}");
    Ok(())
}
