//! `finopt sweep`: mean thrust and peak forces and torques over a grid of gaits (figs. 4-6).
//! The grid is run by [`finopt_rig::sweep`].

use crate::load::load_problem;
use crate::output::{check_outputs, commit};
use crate::range::{count, flag, parse_values, require_positive};
use anyhow::{Result, anyhow};
use finopt_problems::report::num;
use finopt_rig::sweep::{SweepError, SweepPlan, SweepRow, SweepSettings};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The progress bar appears only once a sweep has run this long (and stderr is a terminal).
const PROGRESS_DELAY: Duration = Duration::from_millis(500);

/// Arguments of `finopt sweep`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("FILE.csv").help(
        "Output CSV: one row per gait, columns amplitude_deg, frequency_hz, phase_deg, spacing_m, \
         mean_thrust_N, peak |Fx|, |Fy|, |Fz| (N), peak |τΦ|, |τΓ|, |τ| over the rays (N m). Rows are ordered \
         by amplitude, then frequency, then spacing, then phase"
    )),
    mut_arg("plot", |a| a.value_name("FILE.svg").help(
        "Also write an SVG plot: mean thrust with each curve's optimum phase, peak torques and peak forces \
         against phase, one curve per amplitude × frequency × spacing (figs. 4-6)"
    ))
)]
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
    #[arg(long, value_name = "M", default_value_t = 64, allow_negative_numbers = true, value_parser = count())]
    pub samples_per_period: u32,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,
}

/// The values of an optional list flag, `positive` ones checked > 0.
fn values(flag: &str, text: Option<&str>, positive: bool) -> Result<Option<Vec<f64>>> {
    let Some(text) = text else { return Ok(None) };
    let values = parse_values(flag, text)?;
    if positive {
        require_positive(flag, &values)?;
    }
    Ok(Some(values))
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
}

/// Runs `finopt sweep`.
pub fn run(args: &SweepArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let settings = SweepSettings {
        phases_deg: parse_values("--phase-deg", &args.phase_deg)?,
        amplitudes_deg: values("--amplitude-deg", args.amplitude_deg.as_deref(), false)?,
        frequencies_hz: values("--frequency-hz", args.frequency_hz.as_deref(), true)?,
        spacings_m: values("--spacing-m", args.spacing_m.as_deref(), true)?,
        samples_per_period: args.samples_per_period as usize,
    };
    let plan = SweepPlan::new(&problem, &settings).map_err(|e| match e {
        SweepError::NoDefault { key } => {
            anyhow!("{}: the problem has no [gait] section, so {} is required", args.problem.display(), flag(key))
        }
        SweepError::Invalid { key, reason } => anyhow!("{}: {reason}", flag(key)),
        SweepError::Spacing { spacing_m, source } => {
            anyhow::Error::new(source).context(format!("--spacing-m {spacing_m}"))
        }
        e => anyhow::Error::new(e),
    })?;

    let (mut csv_file, plot_file) = args.output.stage()?;
    check_outputs(&[Some(&csv_file), plot_file.as_ref()])?;

    let total = plan.grid.len();
    let progress = Progress::new(total);
    let start = Instant::now();
    let sweep = plan.run(&|| progress.tick());
    let elapsed = start.elapsed();
    progress.bar.finish_and_clear();

    csv_file.write_csv(&sweep.csv_header(), sweep.rows.iter().map(|row| sweep.csv_row(row)))?;
    let mut files = vec![csv_file];
    if let Some(mut file) = plot_file {
        file.write_svg(finopt_plot::sweep_figure(&sweep, &problem.name))?;
        files.push(file);
    }
    let written = commit(files)?;
    crate::report!(
        "{}: {total} gaits × {} samples in {:.3} s on {} threads",
        problem.name,
        sweep.sampling.samples_per_period,
        elapsed.as_secs_f64(),
        rayon::current_num_threads()
    );
    let at = |row: &SweepRow| {
        format!(
            "{} N at A = {}°, f = {} Hz, φ0 = {}°, D = {} m",
            num(row.mean_thrust_n),
            num(row.amplitude_deg),
            num(row.frequency_hz),
            num(row.phase_deg),
            num(row.spacing_m)
        )
    };
    if sweep.limited() {
        let feasible = sweep.feasible_count();
        crate::report!("{feasible} of {total} gaits keep every limit at every instant");
        match sweep.best_feasible() {
            Some(best) => crate::report!("best feasible mean thrust {}", at(best)),
            None => crate::report!("no gait of the sweep keeps the limits"),
        }
        if let Some(best) = sweep.best().filter(|b| b.feasible() != Some(true)) {
            crate::report!("(best mean thrust ignoring the limits {})", at(best));
        }
    } else if let Some(best) = sweep.best() {
        crate::report!("best mean thrust {} (the problem has no [limits])", at(best));
    }
    crate::report!("wrote {written}");
    Ok(())
}
