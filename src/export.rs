//! `finopt export`: a gait as a servo joint table (CSV or JSON) with ramps in and out,
//! predicted torques and thrust, checked against the problem's limits before anything is
//! written. The work is done by [`finopt_rig::export`].

use crate::load::load_problem;
use crate::output::{StagedFile, commit};
use crate::provenance::stamped;
use crate::range::flag;
use anyhow::{Result, anyhow, bail};
use finopt_problems::gait::Gait;
use finopt_rig::export::{ExportError, ExportSettings, MAX_ROWS, ProblemMatch, Units, export_gait, to_csv};
use finopt_rig::table::UnitsName;
use std::path::PathBuf;

/// Output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// One row per servo sample, header line first.
    Csv,
    /// Metadata and the columns as arrays.
    Json,
}

/// Arguments of `finopt export`.
#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.value_name("FILE").help(
        "Output file (written atomically, only if every sample respects the limits)"
    )),
    mut_arg("plot", |a| a.value_name("TABLE.svg").requires("schedule").help(
        "With --schedule: plot the demand and the predicted period-mean thrust against time (SVG)"
    ))
)]
pub struct ExportArgs {
    /// Gait file (JSON, any family) or an optimizer's result file (its `gait` field is read).
    #[arg(value_name = "RESULT.json|GAIT.json", required_unless_present = "map", conflicts_with = "map")]
    pub gait: Option<PathBuf>,

    /// A thrust map (`finopt map`'s MAP.json) to play a --schedule of demands with, instead of
    /// one gait: each demand's gait from the map (interpolated and re-solved between its
    /// points), the changes blended C² in every ray angle.
    #[arg(long, value_name = "MAP.json", requires = "schedule")]
    pub map: Option<PathBuf>,

    /// The thrust demand (CSV with columns t_s, thrust_N; times from 0, non-decreasing: rows at
    /// different times ramp, two rows at one time step, equal demands hold); needs --map.
    #[arg(long, value_name = "DEMAND.csv", requires = "map")]
    pub schedule: Option<PathBuf>,

    /// With --schedule: a step's blend time to start from, s (made longer, up to
    /// --max-transition-s, until every limit holds).
    #[arg(long, value_name = "S", default_value_t = 0.5, allow_negative_numbers = true)]
    pub transition_s: f64,

    /// With --schedule: the longest a step's blend may be made, s.
    #[arg(long, value_name = "S", default_value_t = 10.0, allow_negative_numbers = true)]
    pub max_transition_s: f64,

    /// Problem file (TOML): the fin (for the predicted torques and thrust) and the limits every
    /// exported sample must respect.
    #[arg(long, value_name = "PROBLEM.toml")]
    pub problem: PathBuf,

    /// Servo update rate, Hz (> 0): rows at t_k = k / rate.
    #[arg(long, value_name = "HZ", default_value_t = 100.0, allow_negative_numbers = true)]
    pub rate_hz: f64,

    /// Steady periods of the gait between the ramps (≥ 1).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub periods: u32,

    /// Length of the ramp in and of the ramp out, s (≥ 0; 0: only the steady periods, from
    /// t = 0, without the last sample at the end of the last period).
    #[arg(long, value_name = "S", default_value_t = 2.5, allow_negative_numbers = true)]
    pub ramp_s: f64,

    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,

    /// Units of the angle and rate columns (servo: integer position counts and deg/s).
    #[arg(long, value_enum, default_value_t = UnitsName::Rad)]
    pub units: UnitsName,

    /// The servo encoding of `--units servo`.
    #[command(flatten)]
    pub servo: crate::servo::ServoArgs,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// Export even when the result records another problem file than --problem (by its
    /// SHA-256), or when --rate-hz gives fewer than 10 rows per gait period. The limits of
    /// --problem are checked all the same.
    #[arg(long)]
    pub force: bool,
}

/// An export error with its flags.
pub fn export_error(error: ExportError) -> anyhow::Error {
    match error {
        ExportError::Invalid { key, reason } => anyhow!("{}: {reason}", flag(&key)),
        ExportError::TooManyRows { rows } => {
            let (rows, max) = (finopt_numerics::display::num(rows), finopt_numerics::display::num(MAX_ROWS));
            anyhow!("--rate-hz: {rows} rows exceed the maximum of {max}: lower --rate-hz, --periods or --ramp-s")
        }
        ExportError::Mismatch(reason) | ExportError::OtherProblem(reason) => anyhow!("--problem: {reason}"),
        e @ ExportError::ServoRange { .. } => {
            anyhow!("{e}; check --servo-centre, --servo-counts and --servo-range-deg")
        }
        e @ (ExportError::Limit(_)
        | ExportError::NotFinite { .. }
        | ExportError::BlendBreaksLimit(_)
        | ExportError::Interrupted) => anyhow!(e),
        e @ ExportError::CoarseRate { .. } => {
            anyhow!("--{}; or give --force", e.to_string().replacen("rate_hz", "rate-hz", 1))
        }
    }
}

/// The units the flags ask for (servo settings checked for `ray_count` rays).
pub fn units(args: &ExportArgs, ray_count: usize) -> Result<Units> {
    let servo = args.servo.settings(ray_count);
    if args.units == UnitsName::Servo {
        servo.validate(ray_count).map_err(export_error)?;
    }
    Ok(args.units.units(|| servo))
}

/// The other-problem refusal of a result or map `document` read from `path`, with the flags'
/// wording.
pub fn problem_match(args: &ExportArgs, document: &serde_json::Value, path: &std::path::Path) -> Result<ProblemMatch> {
    let problem_bytes = finopt_problems::error::read_input(&args.problem)?;
    ProblemMatch::check(document, &problem_bytes, &path.display().to_string(), args.force).map_err(|e| {
        let text = e
            .to_string()
            .replace("or force the export against this one", "or --force to export it against this one")
            .replace("force the export to skip the check", "give --force to skip the check");
        anyhow!("--problem {}: {text}", args.problem.display())
    })
}

/// Runs `finopt export` of one result or gait (`main` sends `--map --schedule` to
/// [`crate::export_schedule::run`]).
pub fn run(args: &ExportArgs) -> Result<()> {
    let (Some(gait_path), None) = (&args.gait, &args.map) else {
        bail!("give a result or gait file, or --map with --schedule");
    };
    let problem = load_problem(&args.problem)?;
    let text = finopt_problems::error::read_text(gait_path)?;
    let gait = Gait::from_json_str(&text).map_err(|e| anyhow!("{}: {e}", gait_path.display()))?;
    let document: serde_json::Value = serde_json::from_str(&text)?;
    let problem_match = problem_match(args, &document, gait_path)?;
    let settings = ExportSettings {
        rate_hz: args.rate_hz,
        periods: args.periods,
        ramp_s: args.ramp_s,
        allow_coarse_rate: args.force,
    };
    // Settings first, so a bad flag is reported before an unwritable --out.
    settings.validate().map_err(export_error)?;
    let units = units(args, problem.ray_count())?;
    // Fail fast on an unwritable --out, before the computation.
    let mut file = StagedFile::create("--out", &args.output.out)?;
    let export = export_gait(&problem, &gait, settings, &units).map_err(export_error)?;
    let (table, checked) = (&export.table, &export.checked);
    let bytes = match args.format {
        Format::Csv => to_csv(&export.columns).into_bytes(),
        Format::Json => {
            let document = stamped(&export.document(&problem.name, &gait, &units), &args.problem)?;
            let mut text = serde_json::to_string_pretty(&document)?;
            text.push('\n');
            text.into_bytes()
        }
    };
    file.write_all(&bytes)?;
    commit(vec![file])?;
    crate::report!(
        "exported {} rows ({:.3} s at {} Hz, {} steady periods, {} s ramps) to {}: mean steady thrust {:.6} N, \
         peak torque {} N m; {}",
        table.time_s.len(),
        table.duration_s,
        settings.rate_hz,
        settings.periods,
        settings.ramp_s,
        args.output.out.display(),
        table.mean_steady_thrust_n(),
        table.peak_torque_nm().iter().map(|t| format!("{t:.4}")).collect::<Vec<_>>().join(", "),
        checked.text()
    );
    crate::report!("{}", problem_match.text());
    Ok(())
}
