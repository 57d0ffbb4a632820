//! The `finopt` command-line tool: simulate and sweep gaits of robotic undulatory fins.
//!
//! The CLI is thin: argument parsing ([`clap`]), problem loading ([`finopt_problems`]), the model
//! ([`finopt_model`]) and, here, only output formatting (CSV, JSON, SVG plots) and atomic writes.
//! Every error is reported as `error: <message>` on stderr with exit code 2, and no output file
//! appears unless the whole command succeeded.

mod analysis;
mod gait;
mod output;
mod plot;
mod range;
mod simulate;
mod sweep;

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
    /// Inverse dynamics of one gait with the surge joint clamped: time series, summary and plot.
    ///
    /// Samples t_j = j/(M f), j = 0..N·M−1, of the traveling wave q_i = A sin(2πft − (i−1)φ0);
    /// writes angles, rates, forces and every torque part per sample (paper fig. 3).
    Simulate(simulate::SimulateArgs),
    /// Mean thrust and peak forces and torques over a grid of gaits (paper figs. 4-6).
    ///
    /// Every combination of amplitude, frequency, membrane spacing and phase is evaluated over
    /// one period at M samples, in parallel.
    Sweep(sweep::SweepArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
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
