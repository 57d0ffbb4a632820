//! `finopt replay`: a measured run replayed through the model (paper Section V-B): the log is
//! low-pass filtered (zero-phase Butterworth), differentiated and fed to the inverse dynamics;
//! with a measured thrust column the drag coefficient C_n is fitted by least squares. The work
//! is done by [`finopt_rig::replay`].

use crate::load::load_problem;
use crate::output::{CsvSink, StagedFile, check_distinct, commit};
use anyhow::{Context, Result, anyhow};
use finopt_rig::replay::{DEFAULT_SAMPLING_TOLERANCE, Replay, ReplaySettings, parse_log, replay};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `finopt replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Measured run (CSV): `t_s` and `q1_rad..qN_rad` (or `q1_deg..qN_deg`), optionally `Fz_N`
    /// (measured thrust) and `current_A`, columns in any order, uniformly sampled.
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

    /// Predictions per sample (CSV): filtered angles and rates, filtered measured and predicted
    /// thrust, predicted torques.
    #[arg(long, value_name = "PRED.csv")]
    pub out: PathBuf,

    /// The fit (JSON): C_n, R², RMSE, mean measured and predicted thrust, filter settings.
    #[arg(long, value_name = "FIT.json")]
    pub json: Option<PathBuf>,

    /// Plot (SVG) of the measured and predicted thrust over time.
    #[arg(long, value_name = "FIT.svg")]
    pub plot: Option<PathBuf>,
}

/// Runs `finopt replay`.
pub fn run(args: &ReplayArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    if !(args.sampling_tolerance.is_finite() && args.sampling_tolerance > 0.0) {
        anyhow::bail!("--sampling-tolerance: must be a finite number > 0 (got {})", args.sampling_tolerance);
    }
    let log = args.log.display().to_string();
    let text = std::fs::read_to_string(&args.log).with_context(|| format!("cannot read {log}"))?;
    // Fail fast on unwritable outputs, before the computation.
    let mut files = vec![StagedFile::create("--out", &args.out)?];
    if let Some(path) = &args.json {
        files.push(StagedFile::create("--json", path)?);
    }
    if let Some(path) = &args.plot {
        files.push(StagedFile::create("--plot", path)?);
    }
    check_distinct(&files.iter().collect::<Vec<_>>())?;

    let run = parse_log(&text, args.sampling_tolerance).map_err(|e| anyhow!("{log}: {e}"))?;
    let settings = ReplaySettings { cutoff_hz: args.cutoff_hz, order: args.order };
    let result = replay(&problem.fin, &run, settings).map_err(|e| match e {
        finopt_rig::replay::ReplayError::Settings { key, reason }
        | finopt_rig::replay::ReplayError::Filter(finopt_numerics::FilterError::Settings { key, reason }) => {
            anyhow!("--{}: {reason}", key.replace('_', "-"))
        }
        finopt_rig::replay::ReplayError::RayCount { log: rays, fin } => anyhow!(
            "{log}: line 1 (header): the log has {rays} rays (q1..q{rays}), the fin of problem {} (--problem) has {fin}",
            problem.name
        ),
        e => anyhow!("{log}: {e}"),
    })?;

    let mut iter = files.into_iter();
    let mut out = iter.next().expect("--out is staged first");
    write_csv(&mut out, &result)?;
    let mut staged = vec![out];
    if args.json.is_some() {
        let mut file = iter.next().expect("--json is staged second");
        let mut text = serde_json::to_string_pretty(&fit_document(&result, &problem.name, &log))?;
        text.push('\n');
        file.write_all(text.as_bytes())?;
        staged.push(file);
    }
    if args.plot.is_some() {
        let mut file = iter.next().expect("--plot is staged last");
        let title = format!("{} replayed through {}: {}", log_name(&args.log), problem.name, thrust_title(&result));
        file.write_all(finopt_plot::runs::replay_svg(&result, &title)?.as_bytes())?;
        staged.push(file);
    }
    commit(staged)?;

    let n = result.time_s.len();
    match &result.fit {
        Some(fit) => println!(
            "replayed {n} samples ({:.3} s, order-{} Butterworth at {} Hz, zero phase) of {log}: C_n = {:.4}, \
             R² = {:.4}, RMSE = {:.6} N, mean thrust measured {:.6} N, predicted {:.6} N; wrote {}",
            result.time_s[n - 1] - result.time_s[0],
            settings.order,
            settings.cutoff_hz,
            fit.drag_coefficient,
            fit.r_squared,
            fit.rmse_n,
            fit.mean_thrust_measured_n,
            fit.mean_thrust_predicted_n,
            args.out.display()
        ),
        None => println!(
            "replayed {n} samples ({:.3} s, order-{} Butterworth at {} Hz, zero phase) of {log}: no Fz_N column, \
             predictions at the problem's C_n = {}; mean predicted thrust {:.6} N; wrote {}",
            result.time_s[n - 1] - result.time_s[0],
            settings.order,
            settings.cutoff_hz,
            result.drag_coefficient,
            result.thrust_predicted_n.iter().sum::<f64>() / n as f64,
            args.out.display()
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

/// `t_s,q1_rad..qN_rad,qd1_rad_s..qdN_rad_s,[Fz_measured_N,]Fz_predicted_N,tau1_Nm..tauN_Nm`.
fn write_csv(file: &mut StagedFile, result: &Replay) -> Result<()> {
    let n_rays = result.angles_rad.len();
    let mut header = vec!["t_s".to_string()];
    header.extend((1..=n_rays).map(|i| format!("q{i}_rad")));
    header.extend((1..=n_rays).map(|i| format!("qd{i}_rad_s")));
    if result.thrust_measured_n.is_some() {
        header.push("Fz_measured_N".to_string());
    }
    header.push("Fz_predicted_N".to_string());
    header.extend((1..=n_rays).map(|i| format!("tau{i}_Nm")));
    let context = format!("--out: cannot write {}", file.path().display());
    let mut sink = CsvSink::new(file.writer(), &header).context(context.clone())?;
    let mut row = Vec::with_capacity(header.len());
    for j in 0..result.time_s.len() {
        row.clear();
        row.push(result.time_s[j]);
        row.extend(result.angles_rad.iter().map(|q| q[j]));
        row.extend(result.rates_rad_s.iter().map(|q| q[j]));
        if let Some(m) = &result.thrust_measured_n {
            row.push(m[j]);
        }
        row.push(result.thrust_predicted_n[j] + 0.0);
        row.extend(result.torque_nm.iter().map(|t| t[j]));
        sink.row(&row).context(context.clone())?;
    }
    sink.finish().context(context)
}

fn fit_document(result: &Replay, problem: &str, log: &str) -> serde_json::Value {
    let n = result.time_s.len();
    let mean_predicted = result.thrust_predicted_n.iter().sum::<f64>() / n as f64;
    let fit = result.fit;
    json!({
        "log": log,
        "problem": problem,
        "fitted": fit.is_some(),
        "drag_coefficient": result.drag_coefficient,
        "r_squared": fit.map(|f| f.r_squared).filter(|v| v.is_finite()),
        "rmse_N": fit.map(|f| f.rmse_n),
        "mean_thrust_measured_N": fit.map(|f| f.mean_thrust_measured_n),
        "mean_thrust_predicted_N": fit.map_or(mean_predicted, |f| f.mean_thrust_predicted_n),
        "cutoff_hz": result.filter.cutoff_hz(),
        "order": result.filter.order(),
        "samples": n,
        "duration_s": result.time_s[n - 1] - result.time_s[0],
    })
}
