//! `finopt replay`: a measured run replayed through the model (paper Section V-B): the log is
//! low-pass filtered (zero-phase Butterworth), differentiated and fed to the inverse dynamics;
//! with a measured thrust column the drag coefficient C_n is fitted by least squares. The work
//! is done by [`finopt_rig::replay`].

use crate::load::load_problem;
use crate::output::{StagedFile, check_outputs, commit};
use crate::provenance::stamped;
use crate::range::{flag, positive};
use anyhow::{Result, anyhow};
use finopt_numerics::FilterError;
use finopt_rig::replay::{
    DEFAULT_SAMPLING_TOLERANCE, Replay, ReplayError, ReplaySettings, ReplaySummary, parse_log_with_servo, replay,
};
use std::path::PathBuf;

/// Arguments of `finopt replay`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("PRED.csv").help(
        "Predictions per sample (CSV): filtered angles and rates, filtered measured and predicted thrust, \
         predicted torques"
    )),
    mut_arg("plot", |a| a.value_name("FIT.svg").help(
        "Plot (SVG): the measured and predicted thrust over time, and their residual"
    ))
)]
pub struct ReplayArgs {
    /// Measured run (CSV): `t_s` and `q1_rad..qN_rad` (or `q1_deg..qN_deg`, or servo counts
    /// `q1_counts..qN_counts` read with the --servo-* encoding, e.g. an `export --units servo`
    /// table), optionally `Fz_N` (measured thrust) and `current_A`, columns in any order,
    /// uniformly sampled.
    #[arg(value_name = "LOG.csv")]
    pub log: PathBuf,

    /// Problem file (TOML): the fin whose inverse dynamics is run on the measured motion.
    #[arg(long, value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Low-pass cutoff of the zero-phase Butterworth filter, Hz (below the log's Nyquist
    /// frequency; filtfilt halves the power there).
    #[arg(long, value_name = "HZ", default_value_t = 10.0, allow_negative_numbers = true)]
    pub cutoff_hz: f64,

    /// Order of the Butterworth filter (each pass; ≥ 1).
    #[arg(long, value_name = "K", default_value_t = 4)]
    pub order: usize,

    /// Largest deviation of one sampling interval from the mean, relative.
    #[arg(long, value_name = "FRACTION", default_value_t = DEFAULT_SAMPLING_TOLERANCE)]
    pub sampling_tolerance: f64,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// The fit (JSON): C_n, R², RMSE, mean measured and predicted thrust, filter settings.
    #[arg(long, value_name = "FIT.json")]
    pub json: Option<PathBuf>,

    /// The servo encoding of `q{i}_counts` columns.
    #[command(flatten)]
    pub servo: crate::servo::ServoArgs,
}

/// Runs `finopt replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    positive("--sampling-tolerance", args.sampling_tolerance)?;
    let log = args.log.display().to_string();
    let text = finopt_problems::error::read_text(&args.log)?;
    // Fail fast on unwritable outputs, before the computation.
    let (mut out, plot_file) = args.output.stage()?;
    let json_file = StagedFile::optional("--json", args.json.as_deref())?;
    check_outputs(&[Some(&out), json_file.as_ref(), plot_file.as_ref()])?;

    let servo = args.servo.settings(problem.ray_count());
    let run = parse_log_with_servo(&text, args.sampling_tolerance, Some(&servo)).map_err(|e| anyhow!("{log}: {e}"))?;
    let settings = ReplaySettings { cutoff_hz: args.cutoff_hz, order: args.order };
    let result = replay(&problem.fin, &run, settings).map_err(|e| match e {
        // The sample rate is the log's own (its t_s column), not a flag.
        ReplayError::Filter(FilterError::Settings { key, reason }) if key == "sample_rate_hz" => {
            anyhow!("{log}: column `t_s`: the sample rate {reason}")
        }
        ReplayError::Settings { key, reason } | ReplayError::Filter(FilterError::Settings { key, reason }) => {
            anyhow!("{}: {reason}", flag(&key))
        }
        ReplayError::RayCount { log: rays, fin } => anyhow!(
            "{log}: line 1 (header): the log has {rays} rays (q1..q{rays}), the fin of problem {} (--problem) has {fin}",
            problem.name
        ),
        e => anyhow!("{log}: {e}"),
    })?;

    out.write_csv(&result.csv_header(), (0..result.time_s.len()).map(|j| result.csv_row(j)))?;
    let mut files = vec![out];
    if let Some(mut file) = json_file {
        file.write_json(&stamped(&ReplaySummary::new(&result, &problem.name, &log), &args.problem)?)?;
        files.push(file);
    }
    if let Some(mut file) = plot_file {
        let title = format!("{} replayed through {}: {}", log_name(&args.log), problem.name, thrust_title(&result));
        file.write_svg(finopt_plot::runs::replay_svg(&result, &title))?;
        files.push(file);
    }
    let written = commit(files)?;

    let n = result.time_s.len();
    let head = format!(
        "replayed {n} samples ({:.3} s, order-{} Butterworth at {} Hz, zero phase) of {log}",
        result.duration_s(),
        settings.order,
        settings.cutoff_hz
    );
    match &result.fit {
        Some(fit) => crate::report!(
            "{head}: C_n = {:.4}, R² = {:.4}, RMSE = {:.6} N, mean thrust measured {:.6} N, predicted {:.6} N; wrote {written}",
            fit.drag_coefficient,
            fit.r_squared,
            fit.rmse_n,
            fit.mean_thrust_measured_n,
            fit.mean_thrust_predicted_n,
        ),
        None => crate::report!(
            "{head}: no Fz_N column, predictions at the problem's C_n = {}; mean predicted thrust {:.6} N; wrote {written}",
            result.drag_coefficient,
            result.mean_thrust_predicted_n(),
        ),
    }
    Ok(())
}

fn log_name(path: &std::path::Path) -> String {
    path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

fn thrust_title(result: &Replay) -> String {
    match &result.fit {
        Some(fit) => format!("fitted C_n = {:.4}, R² = {:.4}", fit.drag_coefficient, fit.r_squared),
        None => format!("C_n = {}", result.drag_coefficient),
    }
}
