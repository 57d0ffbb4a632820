//! `finopt export --map MAP.json --schedule DEMAND.csv`: a joint table that follows a thrust
//! demand. The gaits come from [`finopt_solvers::map::gait_at_demand`], the motion, its check at
//! every instant and the blends' lengthening from [`finopt_rig::schedule`].

use crate::export::{ExportArgs, Format, export_error, problem_match, units};
use crate::load::load_problem;
use crate::output::{check_distinct, commit};
use anyhow::{Result, anyhow, bail};
use finopt_rig::export::{ExportError, to_csv};
use finopt_rig::schedule::{ScheduleSettings, export_schedule, read_demand_csv};
use finopt_solvers::map::MapPoints;
use finopt_solvers::optimize::OptimizeSettings;

/// Runs `finopt export --map --schedule`.
pub fn run(args: &ExportArgs) -> Result<()> {
    let (Some(map_path), Some(schedule_path)) = (&args.map, &args.schedule) else {
        bail!("--map and --schedule go together");
    };
    let loaded = load_problem(&args.problem)?;
    let Some(problem) = loaded.optimization.as_ref() else {
        bail!(
            "--problem {}: problem {} has no [optimize] section (a map needs one)",
            args.problem.display(),
            loaded.name
        );
    };
    let text = finopt_problems::error::read_text(map_path)?;
    let document: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| anyhow!("--map {}: not JSON: {e}", map_path.display()))?;
    let points = MapPoints::from_json(&document).map_err(|e| anyhow!("--map {}: {e}", map_path.display()))?;
    let matched = problem_match(args, &document, map_path)?;
    let rows = read_demand_csv(&finopt_problems::error::read_text(schedule_path)?).map_err(|e| {
        anyhow!("--schedule {}: {}", schedule_path.display(), e.to_string().trim_start_matches("schedule: "))
    })?;
    let settings = ScheduleSettings {
        rate_hz: args.rate_hz,
        ramp_s: args.ramp_s,
        transition_s: args.transition_s,
        max_transition_s: args.max_transition_s,
    };
    settings.validate().map_err(export_error)?;
    let units = units(args, problem.ray_count())?;
    let (mut out, plot) = args.output.stage()?;
    check_distinct(&[Some(&out), plot.as_ref()].into_iter().flatten().collect::<Vec<_>>())?;

    let solve = OptimizeSettings::builder().build().map_err(crate::optimize::solver_error)?;
    let mut resolved = Vec::new();
    let mut gait_for = |demand: f64, headroom: f64| {
        let (gait, polished) = points.gait_for(problem, demand, &solve, headroom).map_err(|e| e.to_string())?;
        resolved.push((demand, headroom, polished));
        Ok(gait)
    };
    let fin = loaded.true_sign_fin().map_err(|e| anyhow!("--problem: {e}"))?;
    let schedule_error = |reason: String| {
        let reason = reason.replace("max_transition_s", "--max-transition-s");
        anyhow!("--schedule {}: {reason}", schedule_path.display())
    };
    let export =
        export_schedule(&fin, &loaded.limits, &rows, &mut gait_for, settings, &units).map_err(|e| match e {
            ExportError::Invalid { key, reason } if key == "schedule" => schedule_error(reason),
            ExportError::BlendBreaksLimit(reason) => schedule_error(reason),
            other => export_error(other),
        })?;
    let bytes = match args.format {
        Format::Csv => to_csv(&export.columns).into_bytes(),
        Format::Json => {
            let document = export.document(&loaded.name, &rows, &settings, &units);
            let mut text = serde_json::to_string_pretty(&crate::provenance::stamped(&document, &args.problem)?)?;
            text.push('\n');
            text.into_bytes()
        }
    };
    out.write_all(&bytes)?;
    let mut files = vec![out];
    if let Some(mut file) = plot {
        let map_name = map_path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let title = format!("{}: thrust schedule played from {map_name}", loaded.name);
        file.write_svg(finopt_plot::runs::schedule_svg(&export, &title))?;
        files.push(file);
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;
    let table = &export.table;
    crate::report!(
        "exported {} rows ({:.3} s at {} Hz) following {} demand rows with {} gaits; {}",
        table.time_s.len(),
        table.duration_s,
        settings.rate_hz,
        rows.len(),
        export.levels.len(),
        export.checked.text()
    );
    // The gaits of the headroom played (earlier headrooms were refused by a blend).
    for (demand, _, polished) in resolved.iter().filter(|(_, h, _)| *h == export.headroom) {
        let how = if *polished { "re-solved between map points" } else { "a map point (or interpolated)" };
        crate::report!("gait for {demand} N: {how}, {} % below every limit", 100.0 * export.headroom);
    }
    for c in &export.transitions {
        let settle = c.settle_s.map_or("not settled before the next change".to_string(), |s| {
            format!("settled (within 5 %) after {s:.3} s")
        });
        let lengthened = if c.lengthened { " (lengthened for the limits)" } else { "" };
        crate::report!(
            "{:<8} at {:>8.3} s: {} N → {} N over {:.3} s{lengthened}; {settle}",
            c.kind,
            c.start_s,
            c.from_n,
            c.to_n,
            c.duration_s
        );
    }
    crate::report!("{}", matched.text());
    crate::report!("wrote {}", written.join(", "));
    Ok(())
}
