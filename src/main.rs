//! The `finopt` command-line tool: check problem files, evaluate, simulate and sweep gaits of
//! robotic undulatory fins.
//!
//! The CLI is thin: argument parsing ([`clap`]) and printing. Problem files, gaits and
//! evaluation are [`finopt_problems`], the model [`finopt_model`], simulations, sweeps, gait
//! choice, self-propulsion, replays and exports [`finopt_rig`], figures [`finopt_plot`]; here
//! only flags, output formatting (text, CSV, JSON) and atomic writes.
//! Every error is reported as `error: <message>` on stderr with exit code 2, and no output file
//! appears unless the whole command succeeded.

mod bench;
mod check;
mod evaluate;
mod export;
mod gait;
mod load;
mod optimize;
mod optimize_summary;
mod output;
mod range;
mod replay;
mod selfprop;
mod simulate;
mod study;
mod sweep;
mod text;

use clap::{Parser, Subcommand};
use std::io::Write;
use std::process::ExitCode;

/// Model, optimize and export gaits of robotic undulatory fins.
#[derive(Debug, Parser)]
#[command(name = "finopt", version, about, long_about = None, propagate_version = true)]
struct Cli {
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
    /// Design studies: one optimization per cell of a cross product of problem-key overrides,
    /// run as shards (`--shard I/N`, a Slurm job array), resumable, merged into one table.
    Study(study::StudyArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Evaluate(args) => evaluate::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Optimize(args) => optimize::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Selfprop(args) => selfprop::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Study(args) => study::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            let _ = writeln!(std::io::stderr(), "error: {}", error_message(&error));
            ExitCode::from(2)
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
