//! Gaits on the command line: the traveling-wave flags and gait files (`--gait GAIT.json`),
//! resolved by [`finopt_rig::gait_choice`], its errors named by flag.

use crate::range::flag;
use anyhow::{Context, Result, anyhow};
use finopt_problems::Problem;
use finopt_problems::gait::Gait;
pub use finopt_rig::gait_choice::describe;
use finopt_rig::gait_choice::{GaitChoiceError, GaitOrigin, GaitRequest, parse_gait, resolve_gait};
use std::path::{Path, PathBuf};

/// The gait flags of `simulate` and `selfprop`: a gait file or a traveling sine.
#[derive(Debug, clap::Args)]
pub struct GaitArgs {
    /// Gait file (JSON, any family: traveling-sine, per-ray-sine, fourier, wave-shape); an
    /// optimizer's result file is read through its `gait` field. Its ray count must be the fin's.
    /// [default: the traveling-wave flags if any is given, else the problem's optimize.start
    /// point, else its gait section]
    #[arg(long, value_name = "GAIT.json", conflicts_with_all = ["amplitude_deg", "frequency_hz", "phase_deg"])]
    pub gait: Option<PathBuf>,

    /// Traveling sine: ray amplitude A, degrees [default: the problem's gait.amplitude_deg;
    /// required without a gait section].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub amplitude_deg: Option<f64>,

    /// Traveling sine: undulation frequency f, Hz, > 0 [default: the problem's gait.frequency_hz;
    /// required without a gait section].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub frequency_hz: Option<f64>,

    /// Traveling sine: phase shift φ0 between neighbouring rays, degrees [default: the problem's
    /// gait.phase_deg; required without a gait section].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub phase_deg: Option<f64>,
}

/// The gait of `args` on the problem read from `problem_path`, and where it came from.
pub fn choose(problem_path: &Path, problem: &Problem, args: &GaitArgs) -> Result<(Gait, GaitOrigin)> {
    let file = match &args.gait {
        Some(path) => Some((path.clone(), read_gait_file(path)?)),
        None => None,
    };
    let request = GaitRequest {
        file,
        amplitude_deg: args.amplitude_deg,
        frequency_hz: args.frequency_hz,
        phase_deg: args.phase_deg,
    };
    resolve_gait(problem, request).map_err(|e| choice_error(e, problem_path, &problem.name, args.gait.as_deref()))
}

/// Reads a gait file for `problem`'s fin.
pub fn gait_file(path: &Path, problem: &Problem) -> Result<Gait> {
    let gait = read_gait_file(path)?;
    check_ray_count(path, &gait, &problem.name, problem.ray_count())?;
    Ok(gait)
}

/// Checks that a gait file's gait fits the problem's fin.
pub fn check_ray_count(path: &Path, gait: &Gait, problem_name: &str, ray_count: usize) -> Result<()> {
    let fits = finopt_rig::gait_choice::check_ray_count(gait, ray_count);
    fits.map_err(|e| choice_error(e, Path::new(""), problem_name, Some(path)))
}

/// A gait-choice error with its flags.
fn choice_error(error: GaitChoiceError, problem_path: &Path, problem_name: &str, gait: Option<&Path>) -> anyhow::Error {
    let problem_path = problem_path.display();
    match error {
        GaitChoiceError::NoGait => anyhow!(
            "{problem_path}: the problem has neither an [optimize] nor a [gait] section: give --gait GAIT.json or \
             --amplitude-deg, --frequency-hz and --phase-deg"
        ),
        GaitChoiceError::MissingWave { missing } => anyhow!(
            "{problem_path}: the problem has no [gait] section, so --amplitude-deg, --frequency-hz and --phase-deg are \
             all required (missing: {})",
            missing.iter().map(|key| flag(key)).collect::<Vec<_>>().join(", ")
        ),
        // A flag's value is checked as the gait's parameter (`parameters.amplitude_deg`).
        GaitChoiceError::Invalid { key, reason } => {
            anyhow!("{}: {reason}", flag(key.strip_prefix("parameters.").unwrap_or(&key)))
        }
        GaitChoiceError::RayCount { gait: rays, fin } => anyhow!(
            "--gait {}: ray_count: the gait has {rays} rays, the fin of problem {problem_name} has {fin}",
            gait.unwrap_or(Path::new("")).display(),
        ),
    }
}

/// Reads a gait file (JSON, any family; an optimizer's result file is read through its `gait`
/// field). Errors name the flag, the file and the key: `--gait g.json: harmonics: must be ≥ 1`.
pub fn read_gait_file(path: &Path) -> Result<Gait> {
    let text = finopt_problems::error::read_text(path).context("--gait")?;
    parse_gait(&text).map_err(|e| anyhow!("--gait {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gait_file_errors_name_the_flag_and_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("g.json");
        std::fs::write(
            &file,
            r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 1, "parameters": {"amplitude_deg": 30}}"#,
        )
        .unwrap();
        let err = read_gait_file(&file).unwrap_err().to_string();
        assert!(err.starts_with("--gait ") && err.contains("g.json: parameters.phase_deg: missing"), "{err}");
        let err = read_gait_file(&dir.path().join("none.json")).unwrap_err();
        assert!(format!("{err:#}").starts_with("--gait: cannot read"), "{err:#}");
    }
}
