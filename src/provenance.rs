//! The provenance of the CLI's JSON outputs: this binary's version and commit, the problem
//! file's SHA-256 and the command line ([`finopt_problems::provenance`]).

use anyhow::Result;
use finopt_problems::provenance::{Provenance, stamp};
use std::path::Path;

/// The provenance of this run on the problem file `problem`.
pub fn provenance(problem: Option<&Path>) -> Result<Provenance> {
    let bytes = match problem {
        Some(path) => Some(finopt_problems::error::read_input(path)?),
        None => None,
    };
    let command = std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect();
    Ok(Provenance::new(Some(env!("FINOPT_GIT_COMMIT")), bytes.as_deref(), command))
}

/// `document` with the provenance of this run on `problem` as its last key.
pub fn stamped(document: &impl serde::Serialize, problem: &Path) -> Result<serde_json::Value> {
    Ok(stamp(document, &provenance(Some(problem))?)?)
}
