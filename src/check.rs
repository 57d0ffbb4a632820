//! `finopt check`: validates a problem file and prints what it describes
//! ([`finopt_problems::report::problem_report`]).

use crate::load::load_problem;
use anyhow::Result;
use std::path::PathBuf;

/// Arguments of `finopt check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Problem file (TOML), e.g. problems/eight_ray_fourier.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,
}

/// Runs `finopt check`.
pub fn run(args: &CheckArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    for line in finopt_problems::report::problem_report(&problem, &args.problem.display().to_string()) {
        crate::report!("{line}");
    }
    Ok(())
}
