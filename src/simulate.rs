//! `finopt simulate`: the clamped inverse dynamics of one gait (any family) as a time series
//! (paper fig. 3).

use crate::gait::{SineGait, check_ray_count, check_sine_flags, describe, read_gait_file, sine_parameters};
use crate::load::load_problem;
use crate::output::{CsvSink, StagedFile, check_distinct, commit};
use anyhow::{Context, Result, bail};
use finopt_plot::SimulationTrace;
use finopt_problems::gait::{Gait, GaitDocument};
use finopt_problems::{GaitSource, Problem};
use finopt_rig::simulation::{GaitStats, Sampling, StatsAccumulator, Workspace, simulate_clamped};
use serde::Serialize;
use std::io::Write;
use std::path::PathBuf;

/// Most samples (`--periods` × `--samples-per-period`) one simulation may write.
const MAX_SAMPLES: u64 = 10_000_000;

/// Most samples drawn in the plot; longer simulations are thinned evenly for it.
const MAX_PLOT_SAMPLES: usize = 20_000;

/// Arguments of `finopt simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Problem file (TOML), e.g. problems/two_ray_paper.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Gait file (JSON, any family: traveling-sine, per-ray-sine, fourier, wave-shape); an
    /// optimizer's result file is read through its `gait` field. Its ray count must be the fin's.
    /// [default: the traveling-wave flags if any is given, else the problem's optimize.start
    /// point, else its gait section]
    #[arg(long, value_name = "GAIT.json", conflicts_with_all = ["amplitude_deg", "frequency_hz", "phase_deg"])]
    pub gait: Option<PathBuf>,

    /// Traveling sine: ray amplitude A, degrees [default: the problem's gait.amplitude_deg;
    /// required without a gait section].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub amplitude_deg: Option<f64>,

    /// Traveling sine: undulation frequency f, Hz, > 0 [default: the problem's gait.frequency_hz;
    /// required without a gait section].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency_hz: Option<f64>,

    /// Traveling sine: phase shift φ0 between neighbouring rays, degrees [default: the problem's
    /// gait.phase_deg; required without a gait section].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub phase_deg: Option<f64>,

    /// Number of periods N to simulate (≥ 1).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..),
    )]
    pub periods: u32,

    /// Samples per period M (≥ 1): t_j = j/(M f), j = 0..N·M−1.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 100,
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..),
    )]
    pub samples_per_period: u32,

    /// Output CSV: one row per sample with t_s, q_i (rad), q̇_i (rad/s), Fx, Fy, Fz (N) and the
    /// total, hydrodynamic, membrane and rigid torque of every ray (N m).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,

    /// Also write a JSON summary: mean thrust and forces (N), peak forces (N), peak torque per
    /// ray (N m), peak angles and rates, mean power and mean positive power (W), the gait (as
    /// a gait document) and the sampling.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,

    /// Also write an SVG plot of angles, forces and torque parts over time (paper fig. 3).
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

/// Where the simulated gait came from.
#[derive(Clone, Debug, PartialEq)]
enum GaitOrigin {
    /// `--gait FILE`.
    File(PathBuf),
    /// The traveling-wave flags (the problem's `[gait]` filling unset ones).
    Flags,
    /// The problem's `[optimize]` start point or `[gait]`.
    Problem(GaitSource),
}

impl GaitOrigin {
    /// The `gait_source` of the summary: `file`, `flags`, `optimize.start` or `gait`.
    fn key(&self) -> &'static str {
        match self {
            Self::File(_) => "file",
            Self::Flags => "flags",
            Self::Problem(source) => source.name(),
        }
    }

    /// For the console: `from g.json`, `from the flags`, or the problem's optimize start.
    fn text(&self) -> String {
        match self {
            Self::File(path) => format!("from {}", path.display()),
            Self::Flags => "from the flags".to_string(),
            Self::Problem(GaitSource::OptimizeStart) => "the problem's [optimize] start point".to_string(),
            Self::Problem(GaitSource::GaitSection) => "the problem's [gait]".to_string(),
        }
    }
}

/// Resolves the gait: `--gait`, else the traveling-wave flags over the problem's `[gait]`, else
/// the `[optimize]` start point, else the `[gait]`.
fn resolve_gait(problem: &Problem, args: &SimulateArgs) -> Result<(Gait, GaitOrigin)> {
    let n = problem.ray_count();
    if let Some(path) = &args.gait {
        let gait = read_gait_file(path)?;
        check_ray_count(path, &gait, &problem.name, n)?;
        return Ok((gait, GaitOrigin::File(path.clone())));
    }
    let flags = (args.amplitude_deg, args.frequency_hz, args.phase_deg);
    if flags == (None, None, None) {
        return match problem.default_gait() {
            Some((gait, source)) => Ok((gait, GaitOrigin::Problem(source))),
            None => bail!(
                "{}: the problem has neither an [optimize] nor a [gait] section: give --gait GAIT.json or \
                 --amplitude-deg, --frequency-hz and --phase-deg",
                args.problem.display()
            ),
        };
    }
    let gait = match &problem.gait {
        Some(wave) => {
            let mut gait = SineGait::from_wave(wave);
            if let Some(deg) = args.amplitude_deg {
                gait.amplitude_deg = deg;
            }
            if let Some(hz) = args.frequency_hz {
                gait.frequency_hz = hz;
            }
            if let Some(deg) = args.phase_deg {
                gait.phase_deg = deg;
            }
            gait
        }
        None => match flags {
            (Some(amplitude_deg), Some(frequency_hz), Some(phase_deg)) => {
                SineGait { amplitude_deg, frequency_hz, phase_deg }
            }
            (a, f, p) => {
                let missing: Vec<&str> = [(a, "--amplitude-deg"), (f, "--frequency-hz"), (p, "--phase-deg")]
                    .into_iter()
                    .filter_map(|(value, flag)| value.is_none().then_some(flag))
                    .collect();
                bail!(
                    "{}: the problem has no [gait] section, so --amplitude-deg, --frequency-hz and --phase-deg \
                     are all required (missing: {})",
                    args.problem.display(),
                    missing.join(", ")
                );
            }
        },
    };
    check_sine_flags(&gait)?;
    Ok((gait.to_gait(n), GaitOrigin::Flags))
}

/// The CSV header for `n` rays.
pub fn csv_header(n: usize) -> Vec<String> {
    let mut header = vec!["t_s".to_string()];
    header.extend((1..=n).map(|i| format!("q{i}_rad")));
    header.extend((1..=n).map(|i| format!("qd{i}_rad_s")));
    header.extend(["Fx_N", "Fy_N", "Fz_N"].map(String::from));
    for part in ["", "_hydro", "_membrane", "_rigid"] {
        header.extend((1..=n).map(|i| format!("tau{i}{part}_Nm")));
    }
    header
}

/// The JSON summary of a simulation.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    problem: &'a str,
    ray_count: usize,
    /// `file`, `flags`, `optimize.start` or `gait`.
    gait_source: &'static str,
    family: &'static str,
    /// Traveling sine only.
    #[serde(skip_serializing_if = "Option::is_none")]
    amplitude_deg: Option<f64>,
    frequency_hz: f64,
    /// Traveling sine only.
    #[serde(skip_serializing_if = "Option::is_none")]
    phase_deg: Option<f64>,
    periods: usize,
    samples_per_period: usize,
    sample_count: usize,
    /// Traveling sine only: Θ = A sqrt(2(1 − cos φ0)), the amplitude of every separation angle
    /// q_i − q_{i+1}.
    #[serde(skip_serializing_if = "Option::is_none")]
    separation_amplitude_deg: Option<f64>,
    #[serde(rename = "mean_thrust_N")]
    mean_thrust_n: f64,
    #[serde(rename = "mean_Fx_N")]
    mean_fx_n: f64,
    #[serde(rename = "mean_Fy_N")]
    mean_fy_n: f64,
    #[serde(rename = "mean_Fz_N")]
    mean_fz_n: f64,
    #[serde(rename = "peak_Fx_N")]
    peak_fx_n: f64,
    #[serde(rename = "peak_Fy_N")]
    peak_fy_n: f64,
    #[serde(rename = "peak_Fz_N")]
    peak_fz_n: f64,
    #[serde(rename = "peak_torque_Nm")]
    peak_torque_nm: &'a [f64],
    #[serde(rename = "peak_hydro_torque_Nm")]
    peak_hydro_torque_nm: &'a [f64],
    #[serde(rename = "peak_membrane_torque_Nm")]
    peak_membrane_torque_nm: &'a [f64],
    #[serde(rename = "peak_rigid_torque_Nm")]
    peak_rigid_torque_nm: &'a [f64],
    peak_angle_deg: Vec<f64>,
    peak_rate_rad_s: &'a [f64],
    peak_separation_deg: Vec<f64>,
    #[serde(rename = "mean_power_W")]
    mean_power_w: f64,
    #[serde(rename = "mean_positive_power_W")]
    mean_positive_power_w: f64,
    gait: GaitDocument,
}

fn summary<'a>(
    problem: &'a Problem,
    gait: &Gait,
    origin: &GaitOrigin,
    sampling: Sampling,
    stats: &'a GaitStats,
) -> Summary<'a> {
    let sine = sine_parameters(gait);
    let degrees = |values: &[f64]| values.iter().map(|v| v.to_degrees()).collect::<Vec<f64>>();
    Summary {
        problem: &problem.name,
        ray_count: problem.ray_count(),
        gait_source: origin.key(),
        family: gait.layout.family.name(),
        amplitude_deg: sine.map(|(a, _)| a),
        frequency_hz: gait.frequency_hz,
        phase_deg: sine.map(|(_, p)| p),
        periods: sampling.periods,
        samples_per_period: sampling.samples_per_period,
        sample_count: stats.sample_count,
        separation_amplitude_deg: sine.map(|(a, p)| 2.0 * a.abs() * (0.5 * p.to_radians()).sin().abs()),
        mean_thrust_n: stats.mean_thrust_n(),
        mean_fx_n: stats.mean_force_n[0],
        mean_fy_n: stats.mean_force_n[1],
        mean_fz_n: stats.mean_force_n[2],
        peak_fx_n: stats.peak_force_n[0],
        peak_fy_n: stats.peak_force_n[1],
        peak_fz_n: stats.peak_force_n[2],
        peak_torque_nm: &stats.peak_torque_nm,
        peak_hydro_torque_nm: &stats.peak_hydro_torque_nm,
        peak_membrane_torque_nm: &stats.peak_membrane_torque_nm,
        peak_rigid_torque_nm: &stats.peak_rigid_torque_nm,
        peak_angle_deg: degrees(&stats.peak_angle_rad),
        peak_rate_rad_s: &stats.peak_rate_rad_s,
        peak_separation_deg: degrees(&stats.peak_separation_rad),
        mean_power_w: stats.mean_power_w,
        mean_positive_power_w: stats.mean_positive_power_w,
        gait: gait.to_document(),
    }
}

/// Runs `finopt simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let (gait, origin) = resolve_gait(&problem, args)?;
    let total = u64::from(args.periods) * u64::from(args.samples_per_period);
    if total > MAX_SAMPLES {
        bail!("--periods × --samples-per-period: at most {MAX_SAMPLES} samples (got {total})");
    }
    let sampling = Sampling { periods: args.periods as usize, samples_per_period: args.samples_per_period as usize };
    let fin = problem.build_fin()?;
    let n = fin.ray_count();

    let mut csv_file = StagedFile::create("--out", &args.out)?;
    let summary_file = args.summary.as_deref().map(|p| StagedFile::create("--summary", p)).transpose()?;
    let plot_file = args.plot.as_deref().map(|p| StagedFile::create("--plot", p)).transpose()?;
    let staged: Vec<&StagedFile> =
        [Some(&csv_file), summary_file.as_ref(), plot_file.as_ref()].into_iter().flatten().collect();
    check_distinct(&staged)?;

    // One pass: CSV rows stream into the staged file, statistics and the plot's trace accumulate.
    let stride = sampling.sample_count().div_ceil(MAX_PLOT_SAMPLES);
    let mut trace = plot_file.as_ref().map(|_| SimulationTrace::with_capacity(n, sampling.sample_count() / stride + 1));
    let mut accumulator = StatsAccumulator::new(n);
    let mut workspace = Workspace::new(n);
    let csv_path = csv_file.path().display().to_string();
    let mut csv = CsvSink::new(csv_file.writer(), &csv_header(n))?;
    let mut row = Vec::with_capacity(1 + 6 * n + 3);
    let mut write_result = Ok(());
    simulate_clamped(&fin, &gait, sampling, &mut workspace, |sample| {
        accumulator.push(&sample);
        if let Some(trace) = trace.as_mut()
            && sample.index % stride == 0
        {
            trace.push(&sample);
        }
        if write_result.is_err() {
            return;
        }
        let out = sample.output;
        row.clear();
        row.push(sample.time_s);
        row.extend_from_slice(sample.angles_rad);
        row.extend_from_slice(sample.rates_rad_s);
        row.extend_from_slice(&out.force_n);
        for part in [&out.torque_nm, &out.hydro_torque_nm, &out.membrane_torque_nm, &out.rigid_torque_nm] {
            row.extend_from_slice(part);
        }
        write_result = csv.row(&row);
    });
    write_result.and_then(|()| csv.finish()).with_context(|| format!("--out: cannot write {csv_path}"))?;
    let stats = accumulator.finish();

    let mut files = vec![csv_file];
    if let Some(mut file) = summary_file {
        let mut json = serde_json::to_vec_pretty(&summary(&problem, &gait, &origin, sampling, &stats))?;
        json.push(b'\n');
        file.write_all(&json)?;
        files.push(file);
    }
    if let (Some(mut file), Some(trace)) = (plot_file, trace) {
        let title = format!("{}: {} ({} rays, clamped)", problem.name, describe(&gait), n);
        let svg = finopt_plot::simulation_svg(&trace, &title).context("--plot: cannot draw the plot")?;
        file.write_all(svg.as_bytes())?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;

    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: {} ({}), {} samples: mean thrust {:.6e} N, mean power {:.6e} W",
        problem.name,
        describe(&gait),
        origin.text(),
        stats.sample_count,
        stats.mean_thrust_n(),
        stats.mean_power_w
    );
    let _ = writeln!(stdout, "wrote {}", written.join(", "));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_for_two_rays() {
        assert_eq!(
            csv_header(2).join(","),
            "t_s,q1_rad,q2_rad,qd1_rad_s,qd2_rad_s,Fx_N,Fy_N,Fz_N,tau1_Nm,tau2_Nm,tau1_hydro_Nm,tau2_hydro_Nm,\
             tau1_membrane_Nm,tau2_membrane_Nm,tau1_rigid_Nm,tau2_rigid_Nm"
        );
    }
}
