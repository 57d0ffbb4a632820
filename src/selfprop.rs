//! `finopt selfprop`: self-propulsion with the surge joint free (spec §4, paper Section V). The
//! rays follow a gait, the carriage's q0 is integrated (Dormand–Prince 5(4)) by
//! [`finopt_rig::selfprop`]; writes the surge time series, a summary with the steady speed and
//! a plot.

use crate::gait::{GaitArgs, choose, describe};
use crate::load::load_problem;
use crate::output::{StagedFile, check_outputs, commit};
use crate::provenance::stamped;
use crate::range::positive;
use anyhow::{Context, Result, bail};
use finopt_model::surge::{BodyDrag, SelfPropulsion};
use finopt_rig::selfprop::{SelfPropulsionSettings, SelfPropulsionSummary, simulate_gait};
use std::path::PathBuf;

/// Most output samples one run may write.
const MAX_SAMPLES: f64 = 10_000_000.0;

/// Arguments of `finopt selfprop`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("RUN.csv").help(
        "Output CSV: t_s, q0_m, qd0_m_s, Fz_N, resistance_N per output sample"
    )),
    mut_arg("plot", |a| a.value_name("RUN.svg").help(
        "Also write an SVG plot of speed and position over time with the steady speed marked"
    ))
)]
pub struct SelfpropArgs {
    /// Problem file (TOML); its `[carriage]` gives the mass M0, b0 and kc0.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// The gait: a file or the traveling-wave flags.
    #[command(flatten)]
    pub gait: GaitArgs,

    /// Simulated time, s (> 0), starting at rest.
    #[arg(long, value_name = "S", default_value_t = 20.0, allow_negative_numbers = true)]
    pub duration_s: f64,

    /// Body drag coefficient C_d (≥ 0) of ½ ρ C_d A q̇0|q̇0|; needs --body-area-m2 [default: the
    /// problem's `[body]` section, else no body drag].
    #[arg(long, value_name = "CD", allow_negative_numbers = true, requires = "body_area_m2")]
    pub body_drag_coefficient: Option<f64>,

    /// Body frontal area A, m² (≥ 0); needs --body-drag-coefficient.
    #[arg(long, value_name = "M2", allow_negative_numbers = true, requires = "body_drag_coefficient")]
    pub body_area_m2: Option<f64>,

    /// Output interval, s (> 0) [default: period/50].
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub output_interval_s: Option<f64>,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// Also write a JSON summary: steady_speed_m_s, time_to_95_s, mean_thrust_N, distance_m, ….
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,
}

/// Runs `finopt selfprop`.
pub fn run(args: &SelfpropArgs) -> Result<()> {
    positive("--duration-s", args.duration_s)?;
    if let Some(dt) = args.output_interval_s {
        positive("--output-interval-s", dt)?;
    }
    let body_drag = match (args.body_drag_coefficient, args.body_area_m2) {
        (Some(cd), Some(area)) => {
            for (flag, v) in [("--body-drag-coefficient", cd), ("--body-area-m2", area)] {
                if !(v.is_finite() && v >= 0.0) {
                    bail!("{flag}: must be a finite number ≥ 0 (got {v})");
                }
            }
            Some(BodyDrag { drag_coefficient: cd, frontal_area_m2: area })
        }
        _ => None,
    };
    let problem = load_problem(&args.problem)?;
    // The flags override the problem file's [body] section.
    let body_drag = body_drag.or_else(|| {
        problem.body.map(|b| BodyDrag { drag_coefficient: b.drag_coefficient, frontal_area_m2: b.frontal_area_m2 })
    });
    let (gait, _) = choose(&args.problem, &problem, &args.gait)?;
    let mut settings = SelfPropulsionSettings::new(args.duration_s, 1.0 / gait.frequency_hz);
    if let Some(dt) = args.output_interval_s {
        settings.output_interval_s = dt;
    }
    if args.duration_s / settings.output_interval_s > MAX_SAMPLES {
        bail!("--output-interval-s: more than {MAX_SAMPLES} samples over --duration-s {}", args.duration_s);
    }

    let (mut csv_file, plot_file) = args.output.stage()?;
    let json_file = StagedFile::optional("--json", args.json.as_deref())?;
    check_outputs(&[Some(&csv_file), json_file.as_ref(), plot_file.as_ref()])?;

    let fin = problem.build_fin().with_context(|| args.problem.display().to_string())?;
    let setup = SelfPropulsion::new(fin, body_drag).context("--body-drag-coefficient")?;
    // One "self-propulsion:" prefix: the model's own errors of the run already carry it.
    let result = simulate_gait(&setup, &gait, &settings).map_err(|e| {
        let error = anyhow::Error::from(e);
        if error.to_string().starts_with("self-propulsion") { error } else { error.context("self-propulsion") }
    })?;

    let header: Vec<String> = ["t_s", "q0_m", "qd0_m_s", "Fz_N", "resistance_N"].map(String::from).to_vec();
    let rows = result.samples.iter().map(|s| [s.time_s, s.position_m, s.velocity_m_s, s.thrust_n, s.resistance_n]);
    csv_file.write_csv(&header, rows)?;
    let mut files = vec![csv_file];
    if let Some(mut file) = json_file {
        let summary = SelfPropulsionSummary::new(&problem.name, &gait, &settings, body_drag, &result);
        file.write_json(&stamped(&summary, &args.problem)?)?;
        files.push(file);
    }
    let gait_text = describe(&gait);
    if let Some(mut file) = plot_file {
        let title = format!("Self-propulsion: {} — {}", problem.name, gait_text);
        file.write_svg(finopt_plot::runs::selfprop_svg(&result, &title))?;
        files.push(file);
    }
    let written = commit(files)?;

    let steady = result.steady;
    crate::report!("{}: {}", problem.name, gait_text);
    crate::report!(
        "steady speed {:.4} m/s ({}), mean thrust {:.4} N, time to 95 % {}, distance {:.3} m in {} s",
        steady.speed_m_s,
        if steady.converged {
            format!("settled over the last {} periods", steady.periods)
        } else {
            "NOT settled: mean over the last 20 % of the run".to_string()
        },
        steady.thrust_n,
        steady.time_to_95_s.map_or("never".to_string(), |t| format!("{t:.2} s")),
        result.distance_m(),
        args.duration_s
    );
    crate::report!("wrote {written}");
    Ok(())
}
