//! `finopt selfprop`: self-propulsion with the surge joint free (spec §4, paper Section V). The
//! rays follow a gait, the carriage's q0 is integrated (Dormand–Prince 5(4)); writes the surge
//! time series, a summary with the steady speed and a plot.

use crate::gait::{SineGait, check_ray_count, check_sine_flags, describe, read_gait_file};
use crate::load::load_problem;
use crate::output::{CsvSink, StagedFile, check_distinct, commit};
use anyhow::{Context, Result, bail};
use finopt_model::surge::{BodyDrag, SelfPropulsion};
use finopt_problems::Problem;
use finopt_problems::gait::Gait;
use finopt_rig::selfprop::SelfPropulsionSettings;
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

/// Most output samples one run may write.
const MAX_SAMPLES: f64 = 10_000_000.0;

/// Arguments of `finopt selfprop`.
#[derive(Debug, clap::Args)]
pub struct SelfpropArgs {
    /// Problem file (TOML); its `[carriage]` gives the mass M0, b0 and kc0.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Gait file (JSON, any family). [default: the traveling-wave flags if any is given, else the
    /// problem's optimize.start point, else its gait section]
    #[arg(long, value_name = "GAIT.json", conflicts_with_all = ["amplitude_deg", "frequency_hz", "phase_deg"])]
    pub gait: Option<PathBuf>,

    /// Traveling sine: ray amplitude A, degrees [default: the problem's gait.amplitude_deg].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub amplitude_deg: Option<f64>,

    /// Traveling sine: frequency f, Hz [default: the problem's gait.frequency_hz].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency_hz: Option<f64>,

    /// Traveling sine: phase shift φ0, degrees [default: the problem's gait.phase_deg].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub phase_deg: Option<f64>,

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

    /// Output CSV: t_s, q0_m, qd0_m_s, Fz_N, resistance_N per output sample.
    #[arg(long, value_name = "RUN.csv")]
    pub out: PathBuf,

    /// Also write a JSON summary: steady_speed_m_s, time_to_95_s, mean_thrust_N, distance_m, ….
    #[arg(long, value_name = "SUMMARY.json")]
    pub json: Option<PathBuf>,

    /// Also write an SVG plot of speed and position over time with the steady speed marked.
    #[arg(long, value_name = "RUN.svg")]
    pub plot: Option<PathBuf>,
}

/// The JSON summary.
#[derive(Debug, Serialize)]
struct Summary {
    problem: String,
    gait: String,
    duration_s: f64,
    period_s: f64,
    steady_speed_m_s: f64,
    time_to_95_s: Option<f64>,
    #[serde(rename = "mean_thrust_N")]
    mean_thrust_n: f64,
    #[serde(rename = "mean_resistance_N")]
    mean_resistance_n: f64,
    distance_m: f64,
    steady_converged: bool,
    steady_window_start_s: f64,
    steady_periods: usize,
    body_drag_coefficient: Option<f64>,
    body_area_m2: Option<f64>,
    accepted_steps: usize,
    rejected_steps: usize,
}

fn resolve_gait(problem: &Problem, args: &SelfpropArgs) -> Result<Gait> {
    let n = problem.ray_count();
    if let Some(path) = &args.gait {
        let gait = read_gait_file(path)?;
        check_ray_count(path, &gait, &problem.name, n)?;
        return Ok(gait);
    }
    let flags = (args.amplitude_deg, args.frequency_hz, args.phase_deg);
    if flags == (None, None, None) {
        return match problem.default_gait() {
            Some((gait, _)) => Ok(gait),
            None => bail!(
                "{}: the problem has neither an [optimize] nor a [gait] section: give --gait GAIT.json or \
                 --amplitude-deg, --frequency-hz and --phase-deg",
                args.problem.display()
            ),
        };
    }
    let mut gait = match &problem.gait {
        Some(wave) => SineGait::from_wave(wave),
        None => match flags {
            (Some(amplitude_deg), Some(frequency_hz), Some(phase_deg)) => {
                SineGait { amplitude_deg, frequency_hz, phase_deg }
            }
            _ => bail!(
                "{}: the problem has no [gait] section, so --amplitude-deg, --frequency-hz and --phase-deg are all \
                 required",
                args.problem.display()
            ),
        },
    };
    if let Some(v) = args.amplitude_deg {
        gait.amplitude_deg = v;
    }
    if let Some(v) = args.frequency_hz {
        gait.frequency_hz = v;
    }
    if let Some(v) = args.phase_deg {
        gait.phase_deg = v;
    }
    check_sine_flags(&gait)?;
    Ok(gait.to_gait(n))
}

fn check_positive(flag: &str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{flag}: must be a finite number > 0 (got {value})");
    }
    Ok(())
}

/// Runs `finopt selfprop`.
pub fn run(args: &SelfpropArgs) -> Result<()> {
    check_positive("--duration-s", args.duration_s)?;
    if let Some(dt) = args.output_interval_s {
        check_positive("--output-interval-s", dt)?;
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
    let gait = resolve_gait(&problem, args)?;
    let period = 1.0 / gait.frequency_hz;
    let mut settings = SelfPropulsionSettings::new(args.duration_s, period);
    if let Some(dt) = args.output_interval_s {
        settings.output_interval_s = dt;
    }
    if args.duration_s / settings.output_interval_s > MAX_SAMPLES {
        bail!("--output-interval-s: more than {MAX_SAMPLES} samples over --duration-s {}", args.duration_s);
    }

    let mut csv_file = StagedFile::create("--out", &args.out)?;
    let mut json_file = args.json.as_deref().map(|p| StagedFile::create("--json", p)).transpose()?;
    let mut plot_file = args.plot.as_deref().map(|p| StagedFile::create("--plot", p)).transpose()?;
    {
        let mut all = vec![&csv_file];
        all.extend(json_file.as_ref());
        all.extend(plot_file.as_ref());
        check_distinct(&all)?;
    }

    let fin = problem.build_fin().with_context(|| args.problem.display().to_string())?;
    let setup = SelfPropulsion::new(fin, body_drag).context("--body-drag-coefficient")?;
    let mut scratch = gait.scratch();
    let mut accelerations = vec![0.0; gait.ray_count()];
    let result = finopt_rig::selfprop::simulate(
        &setup,
        |t, angles, rates| gait.motion_at(t, &mut scratch, angles, rates, &mut accelerations),
        &settings,
    )
    .context("self-propulsion")?;

    {
        let header: Vec<String> =
            ["t_s", "q0_m", "qd0_m_s", "Fz_N", "resistance_N"].iter().map(|s| s.to_string()).collect();
        let mut sink = CsvSink::new(csv_file.writer(), &header)?;
        for s in &result.samples {
            sink.row(&[s.time_s, s.position_m, s.velocity_m_s, s.thrust_n, s.resistance_n])?;
        }
        sink.finish().with_context(|| format!("--out: cannot write {}", args.out.display()))?;
    }
    let steady = result.steady;
    let gait_text = describe(&gait);
    if let Some(file) = json_file.as_mut() {
        let summary = Summary {
            problem: problem.name.clone(),
            gait: gait_text.clone(),
            duration_s: args.duration_s,
            period_s: period,
            steady_speed_m_s: steady.speed_m_s,
            time_to_95_s: steady.time_to_95_s,
            mean_thrust_n: steady.thrust_n,
            mean_resistance_n: steady.resistance_n,
            distance_m: result.distance_m(),
            steady_converged: steady.converged,
            steady_window_start_s: steady.window_start_s,
            steady_periods: steady.periods,
            body_drag_coefficient: body_drag.map(|d| d.drag_coefficient),
            body_area_m2: body_drag.map(|d| d.frontal_area_m2),
            accepted_steps: result.stats.accepted_steps,
            rejected_steps: result.stats.rejected_steps,
        };
        let mut text = serde_json::to_string_pretty(&summary)?;
        text.push('\n');
        file.write_all(text.as_bytes())?;
    }
    if let Some(file) = plot_file.as_mut() {
        let title = format!("Self-propulsion: {} — {}", problem.name, gait_text);
        let svg = finopt_plot::runs::selfprop_svg(&result, &title)?;
        file.write_all(svg.as_bytes())?;
    }
    let mut files = vec![csv_file];
    files.extend(json_file);
    files.extend(plot_file);
    commit(files)?;

    let mut out = std::io::stdout().lock();
    writeln!(out, "{}: {}", problem.name, gait_text)?;
    writeln!(
        out,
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
    )?;
    Ok(())
}
