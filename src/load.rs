//! Loading problem files. Every error is one line naming the key, e.g. `p.toml:
//! optimize.bounds.coefficient_deg: invalid length 0, expected an array of length 2 (line 42)`:
//! the problems crate takes the key from the deserializer's path and the line from the parser's
//! span.

use anyhow::Result;
use finopt_problems::Problem;
use std::path::Path;

/// Reads, parses and validates a problem file; every error is one line naming the key.
/// Values accepted but unusual (likely unit typos) are printed as `warning:` lines on stderr.
pub fn load_problem(path: &Path) -> Result<Problem> {
    let problem = Problem::from_path(path)?;
    for warning in &problem.warnings {
        eprintln!("warning: {}: {warning}", path.display());
    }
    Ok(problem)
}
