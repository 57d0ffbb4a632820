//! `finopt bench --scaling PROBLEM.toml`: the problem rebuilt with each ray count of `--rays`,
//! solved by SQP from its start (one start), side by side in one process: a table of rays,
//! variables, constraint rows, Jacobian nonzeros, iterations, the certificate's gap, time and
//! peak memory, with a
//! log-log plot. `--limits sampled` holds the limits at the samples only (default: at every
//! instant, as `finopt optimize`).

use crate::bench::BenchArgs;
use crate::output::{StagedFile, check_distinct, commit};
use anyhow::{Context, Result, bail};
use finopt_plot::scaling::scaling_svg;
use finopt_problems::report::{sig, table};
use finopt_solvers::bench::markdown_table;
use finopt_solvers::scaling::{run_scaling, table as scaling_table};
use std::path::Path;

/// Runs the scaling mode of `finopt bench` on `problem`.
pub fn run(args: &BenchArgs, problem: &Path) -> Result<()> {
    let rays = &args.rays;
    if let Some(&n) = rays.iter().find(|&&n| n < 2) {
        bail!("--rays: a fin needs at least 2 rays (got {n})");
    }
    let text = finopt_problems::error::read_text(problem).context("--scaling")?;
    let (mut out_file, plot_file) = args.output.stage()?;
    let md_file = StagedFile::optional("--markdown", args.markdown.as_deref())?;
    {
        let mut all = vec![&out_file];
        all.extend(md_file.as_ref());
        all.extend(plot_file.as_ref());
        check_distinct(&all)?;
    }
    let origin = problem.display().to_string();
    let limits = args.limits.name();
    crate::report!("limits {limits} ({})", args.limits.description());
    let result = run_scaling(&text, &origin, rays, args.limits, |row| {
        crate::report!("{} rays: {} s, {} iterations", row.rays, sig(row.wall_time_s, 3), row.iterations);
    })
    .map_err(|e| anyhow::anyhow!("--scaling: {e}"))?;
    let table_rows = scaling_table(&result);
    out_file.write_json(&serde_json::json!({ "problem": origin, "limits": limits, "rows": result }))?;
    let mut files = vec![out_file];
    if let Some(mut file) = md_file {
        file.write_all(markdown_table(&table_rows, 0).as_bytes())?;
        files.push(file);
    }
    if let Some(mut file) = plot_file {
        let name = problem.file_name().map_or(origin.clone(), |n| n.to_string_lossy().into_owned());
        file.write_svg(scaling_svg(&result, &format!("finopt bench --scaling {name} --limits {limits}")))?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;
    for line in table(&table_rows, &[true; 11], "") {
        crate::report!("{line}");
    }
    crate::report!("wrote {}", written.join(", "));
    Ok(())
}
