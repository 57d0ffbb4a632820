//! The `finopt` command-line tool: check problem files, evaluate, simulate and sweep gaits of
//! robotic undulatory fins.
//!
//! The CLI is thin: argument parsing ([`clap`]) and printing. Problem files, gaits and
//! evaluation are [`finopt_problems`], the model [`finopt_model`], simulations, sweeps, gait
//! choice, self-propulsion, replays and exports [`finopt_rig`], figures [`finopt_plot`]; here
//! only flags, output formatting (text, CSV, JSON) and atomic writes.
//! Every error is reported as one `error: <message>` line on stderr, and no output file appears
//! unless the whole command succeeded. Exit codes: 0 done (an optimization: solved and
//! verified), 2 bad input (flags, files, values), 3 an optimization ended infeasible or
//! numerically failed, 130 / 143 interrupted by SIGINT / SIGTERM (temporaries removed).

mod bench;
mod calibrate;
mod check;
mod csv_sink;
mod evaluate;
mod export;
mod export_schedule;
mod file_safety;
mod gait;
mod init;
mod load;
mod map;
mod optimize;
mod optimize_summary;
mod output;
mod provenance;
mod range;
mod replay;
mod report;
mod selfprop;
mod servo;
mod simulate;
mod study;
mod sweep;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

/// The exit code of bad input: flags, files or values.
const EXIT_BAD_INPUT: u8 = 2;

/// Model, optimize and export gaits of robotic undulatory fins.
#[derive(Debug, Parser)]
#[command(name = "finopt", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// No report on the console (errors and warnings still go to standard error).
    #[arg(long, short, global = true)]
    quiet: bool,

    /// What to do.
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
enum Command {
    /// Validates a problem file and prints it: fin, limits, variables with bounds and start,
    /// constraint counts, and the objective and worst constraint margin at the start point.
    Check(check::CheckArgs),
    /// Objective and constraints of a problem for one gait of any family (true Coulomb sign):
    /// mean thrust and power, peak torques, each constraint kind's worst margin, feasibility.
    Evaluate(evaluate::EvaluateArgs),
    /// Inverse dynamics of one gait with the surge joint clamped: time series, summary and plot.
    ///
    /// Samples t_j = j/(M f), j = 0..N·M−1, of any gait family (a gait file, the traveling wave
    /// q_i = A sin(2πft − (i−1)φ0) of the flags, or the problem's own gait); writes angles,
    /// rates, forces and every torque part per sample (paper fig. 3).
    Simulate(simulate::SimulateArgs),
    /// Mean thrust and peak forces and torques over a grid of gaits (paper figs. 4-6).
    ///
    /// Every combination of amplitude, frequency, membrane spacing and phase is evaluated over
    /// one period at M samples, in parallel.
    Sweep(sweep::SweepArgs),
    /// Maximizes a problem's objective over its `[optimize]` variables with its limits holding at
    /// every instant, verifies the optimum (located peaks and a dense grid, true Coulomb sign)
    /// and writes it (a gait file for `evaluate` and `simulate --gait`), with an optional plot.
    Optimize(optimize::OptimizeArgs),
    /// The least-power gait for every demanded mean thrust, forward and reverse, within the
    /// limits at every instant: the ends (the most forward and reverse thrust), then each point
    /// warm-started from its neighbour, verified, written as a map (JSON, CSV, plot).
    Map(map::MapArgs),
    /// Benchmarks solvers on every problem of a directory: a table per problem × solver and a
    /// Dolan–Moré performance profile.
    Bench(bench::BenchArgs),
    /// Exports a gait as a servo joint table (CSV or JSON): ramps in and out, rates, predicted
    /// torques and thrust, every sample checked against the problem's limits.
    Export(export::ExportArgs),
    /// Self-propulsion with the surge joint free (paper Section V): integrates the carriage
    /// M0 q̈0 + b0 q̇0 + kc0 sgn(q̇0) + ½ρC_dA q̇0|q̇0| = Fz from rest; speed, steady speed, plot.
    Selfprop(selfprop::SelfpropArgs),
    /// Replays a measured run through the model (paper Section V-B): zero-phase Butterworth
    /// low-pass, differentiated angles, inverse dynamics with the surge joint clamped; with a
    /// measured thrust column, the least-squares drag coefficient C_n, R² and RMSE.
    Replay(replay::ReplayArgs),
    /// Fits the model's coefficients (C_n, C_a, joint friction) to measured or computed data:
    /// rig logs, force series of a known motion, mean-thrust tables. Weighted linear least
    /// squares (the outputs are affine in them at a fixed motion), with standard errors, 95 %
    /// intervals, per-series NRMSE, correlation and lag; writes the calibrated problem.
    Calibrate(calibrate::CalibrateArgs),
    /// Writes a commented problem file to start from: a fin preset, a gait family's
    /// `[optimize]` section and servo `[limits]`, every key with its unit.
    Init(init::InitArgs),
    /// Design studies: one optimization per cell of a cross product of problem-key overrides,
    /// run as shards (`--shard I/N`, a Slurm job array), resumable, merged into one table.
    Study(study::StudyArgs),
}

impl Command {
    /// The input files the command reads (no output may replace one of them).
    fn inputs(&self) -> Vec<&Path> {
        fn gait_file(gait: &gait::GaitArgs) -> Option<&Path> {
            gait.gait.as_deref()
        }
        match self {
            Command::Check(a) => vec![a.problem.as_path()],
            Command::Evaluate(a) => vec![a.problem.as_path(), a.gait.as_path()],
            Command::Simulate(a) => [Some(a.problem.as_path()), gait_file(&a.gait)].into_iter().flatten().collect(),
            Command::Sweep(a) => vec![a.problem.as_path()],
            Command::Optimize(a) => [Some(a.problem.as_path()), a.start.as_deref()].into_iter().flatten().collect(),
            Command::Map(a) => vec![a.problem.as_path()],
            Command::Bench(_) => Vec::new(),
            Command::Export(a) => {
                [Some(a.problem.as_path()), a.gait.as_deref(), a.map.as_deref(), a.schedule.as_deref()]
                    .into_iter()
                    .flatten()
                    .collect()
            }
            Command::Selfprop(a) => [Some(a.problem.as_path()), gait_file(&a.gait)].into_iter().flatten().collect(),
            Command::Replay(a) => vec![a.log.as_path(), a.problem.as_path()],
            Command::Calibrate(a) => {
                let mut inputs = vec![a.problem.as_path()];
                inputs.extend(a.data.iter().map(std::path::PathBuf::as_path));
                inputs.extend(a.gait.as_deref());
                inputs
            }
            Command::Init(_) => Vec::new(),
            Command::Study(_) => Vec::new(),
        }
    }
}

/// The command line's grammar, with negative numbers accepted as option values (so that a
/// negative value reaches its flag's own check instead of reading as an unknown flag).
fn grammar() -> clap::Command {
    fn negative_values(command: clap::Command) -> clap::Command {
        let names: Vec<String> = command.get_subcommands().map(|c| c.get_name().to_string()).collect();
        // An option's value may start with a hyphen (`--shard -1/2`, `--servo-direction -1,1`,
        // `--rate-hz -inf`), so it reaches the flag's own check; positionals take negative numbers.
        let command = command.mut_args(|arg| match (arg.get_action().takes_values(), arg.is_positional()) {
            (true, false) => arg.allow_hyphen_values(true),
            (true, true) => arg.allow_negative_numbers(true),
            _ => arg,
        });
        names.into_iter().fold(command, |command, name| command.mut_subcommand(name, negative_values))
    }
    negative_values(Cli::command())
}

/// Parses the command line; help and version are printed and exit 0, any other clap error is
/// one `error:` line naming the flag, exit 2.
fn parse() -> Result<Cli, ExitCode> {
    let parsed = grammar().try_get_matches().and_then(|matches| Cli::from_arg_matches(&matches));
    parsed.map_err(|error| {
        use clap::error::ErrorKind;
        match error.kind() {
            ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                let _ = error.print();
                ExitCode::SUCCESS
            }
            ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                let commands: Vec<String> =
                    Cli::command().get_subcommands().map(|c| c.get_name().to_string()).collect();
                let _ = writeln!(
                    std::io::stderr(),
                    "error: a command is required, one of: {} (see --help)",
                    commands.join(", ")
                );
                ExitCode::from(EXIT_BAD_INPUT)
            }
            _ => {
                let _ = writeln!(std::io::stderr(), "error: {}", clap_message(&error));
                ExitCode::from(EXIT_BAD_INPUT)
            }
        }
    })
}

/// A clap error on one line: its text without the usage block and tips, and a negative value
/// of a non-negative flag said as such.
fn clap_message(error: &clap::Error) -> String {
    use clap::error::{ContextKind, ContextValue};
    let context = |kind| match error.get(kind) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        _ => None,
    };
    if let (Some(arg), Some(value)) = (context(ContextKind::InvalidArg), context(ContextKind::InvalidValue)) {
        // An unsigned flag's parser says "invalid digit", a ranged one "is not in 0..=MAX".
        let text = error.to_string();
        let unsigned = text.contains("invalid digit") || text.contains("is not in 0..=");
        if unsigned && value.starts_with('-') && value.parse::<f64>().is_ok() {
            let flag = arg.split_whitespace().next().unwrap_or(&arg).to_string();
            return format!("{flag}: must not be negative (got {value})");
        }
    }
    let rendered = error.render().to_string();
    let lines: Vec<&str> = rendered
        .lines()
        .map(str::trim)
        .take_while(|line| {
            !line.starts_with("Usage:") && !line.starts_with("tip:") && !line.starts_with("For more information")
        })
        .filter(|line| !line.is_empty())
        .collect();
    let text = lines.join(" ");
    let text = text.strip_prefix("error: ").unwrap_or(&text).to_string();
    format!("{text} (see --help)")
}

fn main() -> ExitCode {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(code) => return code,
    };
    if let Err(error) = file_safety::remove_temporaries_on_signals() {
        let _ = writeln!(std::io::stderr(), "error: {}", error_message(&error));
        return ExitCode::from(EXIT_BAD_INPUT);
    }
    file_safety::note_inputs(cli.command.inputs());
    report::set_quiet(cli.quiet);
    let result = match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Evaluate(args) => evaluate::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Optimize(args) => optimize::run(&args),
        Command::Map(args) => map::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Export(args) if args.gait.is_some() && args.map.is_none() => export::run(&args),
        Command::Export(args) => export_schedule::run(&args),
        Command::Selfprop(args) => selfprop::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Init(args) => init::run(&args),
        Command::Study(args) => study::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            // Every number of every message in short form, whoever wrote it (`1e308`, not 309 digits).
            let message =
                finopt_problems::error::compact_numbers(&finopt_problems::error::one_line(&error_message(&error)));
            let _ = writeln!(std::io::stderr(), "error: {message}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}

/// The error and its causes on one line, `context: cause: root cause`, skipping a cause whose
/// text its parent already shows (some errors print their source in their own message).
fn error_message(error: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if message.contains(&text) {
            continue;
        }
        if !message.is_empty() {
            message.push_str(": ");
        }
        message.push_str(&text);
    }
    message
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_chains_print_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "gone");
        let error = anyhow::Error::new(io).context("cannot read x: gone").context("--out");
        assert_eq!(error_message(&error), "--out: cannot read x: gone");
    }
}
