//! `finopt calibrate`: the model's coefficients fitted on measured or computed data (rig logs,
//! force series of a known motion, mean-thrust tables), with standard errors, 95 % intervals,
//! per-series fit quality and lags. The work is done by [`finopt_rig::calibrate`].

use crate::load::load_problem;
use crate::output::{StagedFile, check_outputs, commit};
use crate::provenance::stamped;
use anyhow::{Result, anyhow, bail};
use finopt_numerics::display::num;
use finopt_rig::calibrate::{
    Calibration, CalibrationSettings, DataFile, Lag, calibrate, calibrated_problem_text, parse_fit_list,
};
use finopt_rig::replay::ReplaySettings;
use std::path::PathBuf;

/// Arguments of `finopt calibrate`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("CALIBRATED.toml").help(
        "The calibrated problem (TOML): the problem file with the fitted values (comments kept) and an \
         `[uncertainty]` table of their 95 % intervals; chains into optimize and export"
    )),
    mut_arg("plot", |a| a.value_name("FIT.svg").help(
        "Plot (SVG): each measured series over the model before and after the fit"
    ))
)]
pub struct CalibrateArgs {
    /// Problem file (TOML): the fin to calibrate, and the motion of force series (its `[gait]`).
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Data files (CSV), any mix of: a force series for a known motion (`time_s`, `Fx_heave_N`,
    /// `Fy_sway_N`, `Fz_surge_N`), a mean-thrust table (`amplitude_deg`, `frequency_hz`,
    /// `phase_deg`, `mean_surge_force_N`), a rig log (`t_s`, `q1_rad`.., `Fz_N`, `tau1_Nm`..).
    #[arg(value_name = "DATA.csv", required = true)]
    pub data: Vec<PathBuf>,

    /// The coefficients to fit, comma-separated: drag_coefficient, added_mass_coefficient,
    /// viscous_friction_nm_s_rad, coulomb_friction_nm (friction needs measured torques).
    #[arg(long, value_name = "LIST", default_value = "drag_coefficient,added_mass_coefficient")]
    pub fit: String,

    /// Time offset of the data behind the model, s (the model at t − lag against the data at t),
    /// or `auto`: scanned over ±¼ period per dataset and reported.
    #[arg(long, value_name = "auto|SECONDS", default_value = "auto")]
    pub lag: String,

    /// Gait file (JSON) of the force series' motion (default: the problem's `[gait]`).
    #[arg(long, value_name = "GAIT.json")]
    pub gait: Option<PathBuf>,

    /// Rig logs: low-pass cutoff of the zero-phase Butterworth filter, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 10.0)]
    pub cutoff_hz: f64,

    /// Rig logs: order of the Butterworth filter (each pass; ≥ 1).
    #[arg(long, value_name = "K", default_value_t = 4)]
    pub order: usize,

    /// Rig logs: the servos' torque constant, N m/A, to read `current{i}_A` columns as torques.
    #[arg(long, value_name = "NM_PER_A")]
    pub torque_constant_nm_per_a: Option<f64>,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// The report (JSON): every coefficient with its standard error and interval, each series'
    /// NRMSE, correlation and lag before and after, each dataset's own fit.
    #[arg(long, value_name = "REPORT.json")]
    pub json: Option<PathBuf>,
}

/// Runs `finopt calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let problem_text = finopt_problems::error::read_text(&args.problem)?;
    let fit = parse_fit_list(&args.fit)?;
    let lag = Lag::parse(&args.lag)?;
    let gait = match &args.gait {
        Some(path) => Some(crate::gait::gait_file(path, &problem)?),
        None => None,
    };
    let files: Vec<DataFile> = args
        .data
        .iter()
        .map(|path| Ok(DataFile { name: path.display().to_string(), text: finopt_problems::error::read_text(path)? }))
        .collect::<Result<_>>()?;
    let (mut out, plot_file) = args.output.stage()?;
    let json_file = StagedFile::optional("--json", args.json.as_deref())?;
    check_outputs(&[Some(&out), json_file.as_ref(), plot_file.as_ref()])?;

    let settings = CalibrationSettings {
        fit,
        lag,
        filter: ReplaySettings { cutoff_hz: args.cutoff_hz, order: args.order },
        torque_constant_nm_per_a: args.torque_constant_nm_per_a,
    };
    let calibration = calibrate(&problem, &files, gait.as_ref(), &settings)?;
    print_report(&calibration);
    if !calibration.report.consistent() {
        bail!(
            "the datasets disagree, so their joint fit would average sources that contradict each other; nothing \
             written: {}",
            calibration.report.disagreements.join("; ")
        );
    }
    let text = calibrated_problem_text(&problem_text, &calibration.report)?;
    // The written file must read back as a problem (it chains into optimize and export).
    finopt_problems::Problem::from_toml_str(&text, &args.output.out.display().to_string(), &problem.name)
        .map_err(|e| anyhow!("the calibrated problem does not read back: {e}"))?;
    out.write_all(text.as_bytes())?;
    let mut files = vec![out];
    if let Some(mut file) = json_file {
        file.write_json(&stamped(&calibration.report, &args.problem)?)?;
        files.push(file);
    }
    if let Some(mut file) = plot_file {
        let title = format!("{} calibrated ({})", problem.name, args.fit);
        file.write_svg(finopt_plot::runs::calibration_svg(&calibration.curves, &title))?;
        files.push(file);
    }
    let written = commit(files)?;
    crate::report!("wrote {written}");
    Ok(())
}

/// The coefficients, then each dataset's series before → after.
fn print_report(calibration: &Calibration) {
    let report = &calibration.report;
    crate::report!(
        "calibrated {} on {} equations ({} residual degrees of freedom):",
        report.problem,
        report.equations,
        report.degrees_of_freedom
    );
    let mut rows = vec![vec![
        "coefficient".to_string(),
        "before".into(),
        "fitted".into(),
        "std. error".into(),
        "95 % interval".into(),
    ]];
    for c in &report.coefficients {
        rows.push(vec![
            format!("{}.{}", c.table, c.key),
            num(c.before),
            format!("{:.6}", c.value),
            c.standard_error.map_or("—".into(), |s| format!("{s:.2e}")),
            c.interval_95.map_or("— (no residual)".into(), |[lo, hi]| format!("{lo:.6} .. {hi:.6}")),
        ]);
    }
    for line in finopt_problems::report::table(&rows, &[false, true, true, true, false], "  ") {
        crate::report!("{line}");
    }
    for d in &report.datasets {
        let lag = match (d.lag_s, d.lag_scanned) {
            (Some(lag), true) => format!("lag {:.1} ms (scanned)", 1e3 * lag),
            (Some(lag), false) => format!("lag {:.1} ms (given)", 1e3 * lag),
            (None, _) => "no lag (means)".into(),
        };
        let alone: Vec<String> = d
            .alone
            .iter()
            .map(|a| match (a.value, a.interval_95) {
                (Some(v), Some([lo, hi])) => format!("{} {:.4} ({:.4}..{:.4})", a.key, v, lo, hi),
                (Some(v), None) => format!("{} {:.4} (exact: no residual)", a.key, v),
                (None, _) => format!("{} not determined", a.key),
            })
            .collect();
        crate::report!("{} ({}, {lag}); alone: {}", d.file, d.kind, alone.join(", "));
        let mut rows = vec![vec![
            "series".to_string(),
            "NRMSE before → after".into(),
            "correlation".into(),
            "series lag (ms)".into(),
            "mean measured / model".into(),
        ]];
        for s in &d.series {
            let r = |v: Option<f64>| v.map_or("—".into(), |r| format!("{r:.3}"));
            let l = |v: Option<f64>| v.map_or("—".into(), |l| format!("{:.1}", 1e3 * l));
            rows.push(vec![
                if s.fitted { s.column.clone() } else { format!("{} (not fitted: the model predicts 0)", s.column) },
                format!("{:.1} % → {:.1} %", s.before.nrmse_percent, s.after.nrmse_percent),
                format!("{} → {}", r(s.before.correlation), r(s.after.correlation)),
                format!("{} → {}", l(s.before.best_lag_s), l(s.after.best_lag_s)),
                format!("{} / {}", num(s.mean_measured), num(s.after.mean_model)),
            ]);
        }
        for line in finopt_problems::report::table(&rows, &[false; 5], "  ") {
            crate::report!("{line}");
        }
    }
    for line in &report.disagreements {
        crate::report!("disagreement: {line}");
    }
}
