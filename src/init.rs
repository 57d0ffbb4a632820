//! `finopt init`: a commented problem file to start from ([`finopt_problems::template`]).

use crate::output::{StagedFile, commit};
use anyhow::{Result, anyhow, bail};
use finopt_problems::Problem;
use finopt_problems::gait::FamilyName;
use finopt_problems::template::{FinPreset, problem_template};
use std::path::PathBuf;

/// Arguments of `finopt init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// The fin to start from: the paper's simulated two-ray fin, its prototype with the 7 or
    /// 9 cm membrane, or eight rays of the simulated unit.
    #[arg(long, value_enum, default_value = "paper")]
    pub fin: FinPreset,

    /// The gait family of the `[optimize]` section.
    #[arg(long, value_enum, default_value = "traveling-sine")]
    pub family: FamilyName,

    /// The problem's name [default: the file name without .toml].
    #[arg(long)]
    pub name: Option<String>,

    /// The new problem file (refused if it exists).
    #[arg(long, value_name = "NEW.toml")]
    pub out: PathBuf,
}

/// Runs `finopt init`.
pub fn run(args: &InitArgs) -> Result<()> {
    if args.out.exists() {
        bail!("--out {}: the file exists; finopt init writes only new files", args.out.display());
    }
    let stem = args.out.file_stem().and_then(|s| s.to_str()).unwrap_or("my_fin");
    let name = args.name.as_deref().unwrap_or(stem);
    finopt_problems::file::check_name(name).map_err(|reason| anyhow!("--name: {reason}"))?;
    let text = problem_template(name, args.fin, args.family);
    // The template is a valid problem as written; check it before writing anything.
    Problem::from_toml_str(&text, &args.out.display().to_string(), name)?;
    let mut file = StagedFile::create("--out", &args.out)?;
    file.write_all(text.as_bytes())?;
    let written = commit(vec![file])?;
    crate::report!("wrote {written}: problem {name}, fin {}, family {}", args.fin.name(), args.family.name());
    crate::report!(
        "next: finopt check {written} (edit it first), then finopt optimize {written} --out out/result.json"
    );
    Ok(())
}
