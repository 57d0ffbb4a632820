//! `finopt sweep`: mean thrust and peak forces and torques over a grid of gaits (figs. 4-6).

use crate::gait::SineGait;
use crate::load::load_problem;
use crate::output::{CsvSink, StagedFile, check_distinct, commit};
use crate::range::{MAX_POINTS, parse_values, require_positive};
use anyhow::{Context, Result, anyhow, bail};
use finopt_model::Fin;
use finopt_plot::{SweepCurve, short};
use finopt_problems::Problem;
use finopt_rig::simulation::{Sampling, Workspace, gait_stats, max_of};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The CSV header, in column order.
pub const CSV_HEADER: [&str; 11] = [
    "amplitude_deg",
    "frequency_hz",
    "phase_deg",
    "spacing_m",
    "mean_thrust_N",
    "peak_Fx_N",
    "peak_Fy_N",
    "peak_Fz_N",
    "peak_torque_hydro_Nm",
    "peak_torque_membrane_Nm",
    "peak_torque_Nm",
];

/// The progress bar appears only once a sweep has run this long (and stderr is a terminal).
const PROGRESS_DELAY: Duration = Duration::from_millis(500);

/// Arguments of `finopt sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Problem file (TOML), e.g. problems/two_ray_paper.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Phase shifts φ0 between neighbouring rays, degrees: START:STOP:STEP (inclusive, e.g.
    /// 0:180:1) or a list a,b,c.
    #[arg(long, value_name = "START:STOP:STEP", allow_hyphen_values = true)]
    pub phase_deg: String,

    /// Ray amplitudes A, degrees: a list a,b,c or a range START:STOP:STEP [default: the
    /// problem's gait.amplitude_deg].
    #[arg(long, value_name = "LIST|RANGE", allow_hyphen_values = true)]
    pub amplitude_deg: Option<String>,

    /// Frequencies f, Hz, each > 0: a list or a range [default: the problem's gait.frequency_hz].
    #[arg(long, value_name = "LIST|RANGE", allow_hyphen_values = true)]
    pub frequency_hz: Option<String>,

    /// Membrane spacings D, m, each > 0, applied to every membrane: a list or a range [default:
    /// the problem's membranes as they are; the CSV then shows the first membrane's spacing].
    #[arg(long, value_name = "LIST|RANGE", allow_hyphen_values = true)]
    pub spacing_m: Option<String>,

    /// Samples per period M (≥ 1) over which each gait's mean and peaks are taken.
    #[arg(
        long,
        value_name = "M",
        default_value_t = 64,
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..),
    )]
    pub samples_per_period: u32,

    /// Output CSV: one row per gait, columns amplitude_deg, frequency_hz, phase_deg, spacing_m,
    /// mean_thrust_N, peak |Fx|, |Fy|, |Fz| (N), peak |τΦ|, |τΓ|, |τ| over the rays (N m).
    /// Rows are ordered by amplitude, then frequency, then spacing, then phase.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,

    /// Also write an SVG plot: mean thrust with each curve's optimum phase, peak torques and
    /// peak forces against phase, one curve per amplitude × frequency × spacing (figs. 4-6).
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

/// The axes of a sweep, outermost first (rows nest amplitude, frequency, spacing, phase).
#[derive(Debug)]
struct Grid {
    /// Amplitudes A, degrees.
    amplitudes_deg: Vec<f64>,
    frequencies_hz: Vec<f64>,
    /// The spacing shown for each fin, m.
    spacings_m: Vec<f64>,
    /// Phase shifts φ0, degrees.
    phases_deg: Vec<f64>,
}

impl Grid {
    fn curve_count(&self) -> usize {
        self.amplitudes_deg.len() * self.frequencies_hz.len() * self.spacings_m.len()
    }

    /// `(amplitude, frequency, spacing, phase)` indices of row `row`.
    fn indices(&self, row: usize) -> (usize, usize, usize, usize) {
        let p = row % self.phases_deg.len();
        let rest = row / self.phases_deg.len();
        let s = rest % self.spacings_m.len();
        let rest = rest / self.spacings_m.len();
        let f = rest % self.frequencies_hz.len();
        (rest / self.frequencies_hz.len(), f, s, p)
    }

    /// Legend label of curve `(a, f, s)`: the varying parameters (all three when none varies).
    fn curve_label(&self, a: usize, f: usize, s: usize) -> String {
        let parts = [
            (self.amplitudes_deg.len(), format!("A = {}°", short(self.amplitudes_deg[a]))),
            (self.frequencies_hz.len(), format!("f = {} Hz", short(self.frequencies_hz[f]))),
            (self.spacings_m.len(), format!("D = {} m", short(self.spacings_m[s]))),
        ];
        let varying: Vec<&str> = parts.iter().filter(|(n, _)| *n > 1).map(|(_, text)| text.as_str()).collect();
        if varying.is_empty() { parts.map(|(_, text)| text).join(", ") } else { varying.join(", ") }
    }

    /// The parameters every curve shares, for the title.
    fn fixed_label(&self) -> String {
        let mut parts = Vec::new();
        if self.amplitudes_deg.len() == 1 {
            parts.push(format!("A = {}°", short(self.amplitudes_deg[0])));
        }
        if self.frequencies_hz.len() == 1 {
            parts.push(format!("f = {} Hz", short(self.frequencies_hz[0])));
        }
        if self.spacings_m.len() == 1 {
            parts.push(format!("D = {} m", short(self.spacings_m[0])));
        }
        parts.join(", ")
    }
}

/// The error for an axis with neither a flag nor a problem default.
fn no_gait(args: &SweepArgs, flag: &str) -> anyhow::Error {
    anyhow!("{}: the problem has no [gait] section, so {flag} is required", args.problem.display())
}

/// Parses and validates every axis and builds one fin per spacing.
fn grid_and_fins(problem: &Problem, args: &SweepArgs) -> Result<(Grid, Vec<Fin>)> {
    let default = problem.gait.as_ref().map(SineGait::from_wave);
    let phases_deg = parse_values("--phase-deg", &args.phase_deg)?;
    let amplitudes_deg = match &args.amplitude_deg {
        Some(text) => parse_values("--amplitude-deg", text)?,
        None => vec![default.ok_or_else(|| no_gait(args, "--amplitude-deg"))?.amplitude_deg],
    };
    let frequencies_hz = match &args.frequency_hz {
        Some(text) => {
            let values = parse_values("--frequency-hz", text)?;
            require_positive("--frequency-hz", &values)?;
            values
        }
        None => vec![default.ok_or_else(|| no_gait(args, "--frequency-hz"))?.frequency_hz],
    };
    let spacings = match &args.spacing_m {
        Some(text) => {
            let values = parse_values("--spacing-m", text)?;
            require_positive("--spacing-m", &values)?;
            Some(values)
        }
        None => None,
    };
    let counts = [amplitudes_deg.len(), frequencies_hz.len(), spacings.as_ref().map_or(1, Vec::len), phases_deg.len()];
    let total = counts.iter().try_fold(1usize, |acc, &n| acc.checked_mul(n));
    match total {
        Some(total) if total <= MAX_POINTS => {}
        _ => bail!(
            "the sweep has {} × {} × {} × {} gaits (amplitudes × frequencies × spacings × phases); at most \
             {MAX_POINTS}",
            counts[0],
            counts[1],
            counts[2],
            counts[3]
        ),
    }
    // One fin per spacing, built once and shared by every gait.
    let (spacings_m, fins) = match spacings {
        None => (vec![problem.fin.membranes[0].spacing_m], vec![problem.build_fin()?]),
        Some(values) => {
            let fins = values
                .iter()
                .map(|&d| {
                    problem.with_spacing_m(d).and_then(|p| p.build_fin()).with_context(|| format!("--spacing-m {d}"))
                })
                .collect::<Result<Vec<_>>>()?;
            (values, fins)
        }
    };
    Ok((Grid { amplitudes_deg, frequencies_hz, spacings_m, phases_deg }, fins))
}

/// A progress bar on stderr that shows up only for sweeps that take a while, and only on a
/// terminal (so it never mixes into redirected output).
struct Progress {
    bar: ProgressBar,
    start: Instant,
    enabled: bool,
    shown: AtomicBool,
}

impl Progress {
    fn new(total: usize) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template("{bar:40} {pos}/{len} gaits, {elapsed} elapsed, ETA {eta}") {
            bar.set_style(style);
        }
        Self { bar, start: Instant::now(), enabled: std::io::stderr().is_terminal(), shown: AtomicBool::new(false) }
    }

    fn tick(&self) {
        self.bar.inc(1);
        if self.enabled
            && !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > PROGRESS_DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `finopt sweep`.
pub fn run(args: &SweepArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let (grid, fins) = grid_and_fins(&problem, args)?;
    let sampling = Sampling { periods: 1, samples_per_period: args.samples_per_period as usize };

    let mut csv_file = StagedFile::create("--out", &args.out)?;
    let plot_file = args.plot.as_deref().map(|p| StagedFile::create("--plot", p)).transpose()?;
    let staged: Vec<&StagedFile> = [Some(&csv_file), plot_file.as_ref()].into_iter().flatten().collect();
    check_distinct(&staged)?;

    let total = grid.curve_count() * grid.phases_deg.len();
    let n = problem.ray_count();
    let progress = Progress::new(total);
    let start = Instant::now();
    let rows: Vec<[f64; 11]> = (0..total)
        .into_par_iter()
        .map_init(
            || Workspace::new(n),
            |workspace, row| {
                let (a, f, s, p) = grid.indices(row);
                let gait = SineGait {
                    amplitude_deg: grid.amplitudes_deg[a],
                    frequency_hz: grid.frequencies_hz[f],
                    phase_deg: grid.phases_deg[p],
                };
                let stats = gait_stats(&fins[s], &gait.to_gait(n), sampling, workspace);
                progress.tick();
                [
                    gait.amplitude_deg,
                    gait.frequency_hz,
                    gait.phase_deg,
                    grid.spacings_m[s],
                    stats.mean_thrust_n(),
                    stats.peak_force_n[0],
                    stats.peak_force_n[1],
                    stats.peak_force_n[2],
                    max_of(&stats.peak_hydro_torque_nm),
                    max_of(&stats.peak_membrane_torque_nm),
                    max_of(&stats.peak_torque_nm),
                ]
            },
        )
        .collect();
    let elapsed = start.elapsed();
    progress.finish();

    let csv_path = csv_file.path().display().to_string();
    let header: Vec<String> = CSV_HEADER.iter().map(|h| h.to_string()).collect();
    let mut write = || -> Result<()> {
        let mut csv = CsvSink::new(csv_file.writer(), &header)?;
        for row in &rows {
            csv.row(row)?;
        }
        csv.finish()
    };
    write().with_context(|| format!("--out: cannot write {csv_path}"))?;

    let mut files = vec![csv_file];
    if let Some(mut file) = plot_file {
        let np = grid.phases_deg.len();
        let curves: Vec<SweepCurve> = rows
            .chunks(np)
            .enumerate()
            .map(|(k, chunk)| {
                let (a, f, s, _) = grid.indices(k * np);
                let column = |c: usize| chunk.iter().map(|r| r[c]).collect::<Vec<f64>>();
                SweepCurve {
                    label: grid.curve_label(a, f, s),
                    phase_deg: column(2),
                    mean_thrust_n: column(4),
                    peak_hydro_nm: column(8),
                    peak_membrane_nm: column(9),
                    peak_force_n: [column(5), column(6), column(7)],
                }
            })
            .collect();
        let fixed = grid.fixed_label();
        let title = format!(
            "{}: phase sweep{}{} ({} samples/period)",
            problem.name,
            if fixed.is_empty() { "" } else { ", " },
            fixed,
            sampling.samples_per_period
        );
        let svg = finopt_plot::sweep_svg(&curves, &title).context("--plot: cannot draw the plot")?;
        file.write_all(svg.as_bytes())?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;

    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(
        stdout,
        "{}: {total} gaits × {} samples in {:.3} s on {} threads",
        problem.name,
        sampling.samples_per_period,
        elapsed.as_secs_f64(),
        rayon::current_num_threads()
    );
    let best = rows.iter().filter(|r| r[4].is_finite()).max_by(|x, y| x[4].total_cmp(&y[4]));
    if let Some(best) = best {
        let _ = writeln!(
            stdout,
            "best mean thrust {:.6e} N at A = {}°, f = {} Hz, φ0 = {}°, D = {} m",
            best[4],
            short(best[0]),
            short(best[1]),
            short(best[2]),
            short(best[3])
        );
    }
    let _ = writeln!(stdout, "wrote {}", written.join(", "));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_nest_amplitude_frequency_spacing_phase() {
        let grid = Grid {
            amplitudes_deg: vec![10.0, 20.0],
            frequencies_hz: vec![1.0, 2.0, 3.0],
            spacings_m: vec![0.05, 0.08],
            phases_deg: vec![0.0, 90.0, 180.0],
        };
        assert_eq!(grid.indices(0), (0, 0, 0, 0));
        assert_eq!(grid.indices(1), (0, 0, 0, 1));
        assert_eq!(grid.indices(3), (0, 0, 1, 0));
        assert_eq!(grid.indices(6), (0, 1, 0, 0));
        assert_eq!(grid.indices(18), (1, 0, 0, 0));
        assert_eq!(grid.indices(35), (1, 2, 1, 2));
        assert_eq!(grid.curve_label(1, 2, 0), "A = 20°, f = 3 Hz, D = 0.05 m");
        let single = Grid {
            amplitudes_deg: vec![30.0],
            frequencies_hz: vec![2.0],
            spacings_m: vec![0.08],
            phases_deg: vec![0.0],
        };
        assert_eq!(single.curve_label(0, 0, 0), "A = 30°, f = 2 Hz, D = 0.08 m");
        assert_eq!(single.fixed_label(), "A = 30°, f = 2 Hz, D = 0.08 m");
    }
}
