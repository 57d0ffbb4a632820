//! Loading problem files. Every error is one line naming the key, e.g. `p.toml:
//! optimize.bounds.coefficient_deg: invalid length 0, expected an array of length 2 (line 42)`:
//! the problems crate takes the key from the deserializer's path and the line from the parser's
//! span.

use anyhow::Result;
use finopt_problems::Problem;
use std::path::Path;

/// Reads, parses and validates a problem file; every error is one line naming the key.
pub fn load_problem(path: &Path) -> Result<Problem> {
    Ok(Problem::from_path(path)?)
}
