//! `finopt study`: design studies, one optimization per cell of a cross product of problem-file
//! overrides. `run` runs one shard (cell k belongs to shard k mod N; the shard comes from
//! `--shard`, a Slurm job array or a Kubernetes indexed job) into `DIR/shard-I.jsonl`,
//! resumably; `merge` reads every shard file into one CSV in cell order, with optional plots and
//! best gaits. The logic is [`finopt_study`]; this is the command line around it.

use crate::output::{StagedFile, check_outputs, commit};
use anyhow::{Context, Result, bail};
use finopt_study::{Shard, Study, StudyQuantity, check_study_dir, merge_dir, run_shard};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The exit code of a merge with cells missing (the table of the others is still written).
pub const EXIT_CELLS_MISSING: i32 = 4;

/// Arguments of `finopt study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: StudyCommand,
}

/// The study subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum StudyCommand {
    /// Runs one shard of a study: its cells not yet in DIR/shard-I.jsonl, in parallel, each
    /// appended as one whole line when it finishes (re-running skips the cells present).
    Run(RunArgs),
    /// Merges the shard files of DIR into one table in cell order (the same bytes whatever the
    /// shard and thread counts), with optional plot and best gaits; lists the missing cells.
    Merge(MergeArgs),
}

/// Arguments of `finopt study run`.
#[derive(Debug, clap::Args)]
#[command(after_help = "The shard: --shard I/N; else (SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN) / \
SLURM_ARRAY_TASK_STEP of SLURM_ARRAY_TASK_COUNT (a Slurm job array, any MIN and STEP); a second process on the \
same shard and directory is refused (the journal is locked); else JOB_COMPLETION_INDEX of --shard-count (a Kubernetes \
indexed job); else 0/1 (every cell). Exit status: 0 when the shard's cells are all recorded (a cell \
that is infeasible is a result, with feasible = false); 2 for bad input.")]
pub struct RunArgs {
    /// The study file (TOML): base problem, `[axes]`, `[[cells]]`, `[run]`.
    #[arg(value_name = "STUDY.toml")]
    pub study: PathBuf,

    /// The study directory (created if missing): the shard writes DIR/shard-I.jsonl.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,

    /// This process's shard I of N (0 ≤ I < N): the cells k with k mod N = I.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,

    /// The shard count N of a Kubernetes indexed job (the index is JOB_COMPLETION_INDEX).
    #[arg(long, value_name = "N")]
    pub shard_count: Option<usize>,
}

/// Arguments of `finopt study merge`.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 when every cell is present; 4 when cells are missing (they are \
listed, and the table of the others is written); 2 for bad input.")]
#[command(
    mut_arg("out", |a| a.value_name("TABLE.csv").help(
        "The table (CSV): a column per axis, then objective, mean_thrust_N, mean_power_W, feasible, the worst \
         margin of each constraint kind, status, starts, starts_at_best"
    )),
    mut_arg("plot", |a| a.value_name("PLOT.svg").help(
        "Also plot the objective (SVG): a heatmap over the first two axes with more than one value (one panel \
         per value of the others), or curves over the one such axis"
    ))
)]
pub struct MergeArgs {
    /// The study directory with the shards' shard-*.jsonl files.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,

    /// The output file and the plot.
    #[command(flatten)]
    pub output: crate::output::OutputArgs,

    /// What the plot shows: objective, or objective-per-ray (per servo).
    #[arg(long, value_name = "QUANTITY", value_enum, default_value_t = StudyQuantity::Objective)]
    pub plot_quantity: StudyQuantity,

    /// Also write each cell's best gait, GAITDIR/cell-K.json (created if missing).
    #[arg(long, value_name = "GAITDIR")]
    pub gaits: Option<PathBuf>,
}

/// A bar of the shard's cells with the ETA, on stderr, drawn only when stderr is a terminal.
fn cells_bar(cells: usize) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(cells as u64);
    let template = "{elapsed_precise} [{bar:30}] {pos}/{len} cells {msg}, ETA {eta}";
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// Runs `finopt study`.
pub fn run(args: &StudyArgs) -> Result<()> {
    match &args.command {
        StudyCommand::Run(args) => run_study(args),
        StudyCommand::Merge(args) => merge(args),
    }
}

/// Runs `finopt study run`.
fn run_study(args: &RunArgs) -> Result<()> {
    let (shard, source) = Shard::resolve(args.shard.as_deref(), args.shard_count, |name| std::env::var(name).ok())?;
    // A directory that cannot be is refused before the cells are built and checked.
    check_study_dir(&args.out).map_err(|e| anyhow::anyhow!("--out: {e}"))?;
    let study = Study::load(&args.study)?;
    let cells = study.cells.iter().filter(|c| shard.holds(c.index)).count();
    let bar = cells_bar(cells);
    bar.set_message(format!("of shard {shard}"));
    let summary = run_shard(&study, shard, source, &args.out, &|done| {
        bar.set_position(done.done as u64);
    })
    // An I/O error names its path itself; only say that it is --out's.
    .map_err(|e| match e {
        finopt_study::StudyError::Io { .. } => anyhow::anyhow!("--out: {e}"),
        other => anyhow::anyhow!(other),
    })?;
    bar.finish_and_clear();
    crate::report!(
        "study {}: shard {shard} holds {} of {} cells: {} already done, ran {} in {:.1} s ({} not verified feasible)",
        study.name,
        summary.cells,
        study.cells.len(),
        summary.skipped,
        summary.ran,
        summary.wall_time_s,
        summary.not_verified
    );
    if summary.ran > 0 {
        let per_cell_ms = |s: f64| 1e3 * s / summary.ran as f64;
        let (record_ms, append_ms) = (per_cell_ms(summary.record_time_s), per_cell_ms(summary.append_time_s));
        crate::report!(
            "overhead per cell beyond its optimization: {:.2} ms ({record_ms:.2} ms record, {append_ms:.2} ms hand-off; the write and fsync are another thread's)",
            record_ms + append_ms
        );
    }
    crate::report!("wrote {}", summary.path.display());
    Ok(())
}

/// Runs `finopt study merge`.
fn merge(args: &MergeArgs) -> Result<()> {
    // The shard journals are the merge's inputs: no output may replace one.
    let is_journal = |p: &Path| p.file_name().and_then(|n| n.to_str()).is_some_and(finopt_study::is_journal_name);
    if let Ok(entries) = std::fs::read_dir(&args.dir) {
        let journals: Vec<PathBuf> =
            entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| is_journal(p)).collect();
        crate::file_safety::note_inputs(journals.iter().map(PathBuf::as_path));
    }
    // Nor may an output be named like one in the study's directory: the next merge would read it.
    let study_dir = std::fs::canonicalize(&args.dir).ok();
    for (flag, path) in [("--out", Some(args.output.out.as_path())), ("--plot", args.output.plot.as_deref())] {
        let Some(path) = path else { continue };
        let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if is_journal(path) && study_dir.is_some() && std::fs::canonicalize(parent).ok() == study_dir {
            bail!(
                "{flag}: {} is named like a shard journal in the study's directory, which the next merge would read; \
                 name it otherwise",
                path.display()
            );
        }
    }
    let table = merge_dir(&args.dir)?;
    let (mut out_file, plot_file) = args.output.stage()?;
    check_outputs(&[Some(&out_file), plot_file.as_ref()])?;
    let context = format!("--out: cannot write {}", args.output.out.display());
    {
        let mut writer = csv::Writer::from_writer(out_file.writer());
        writer.write_record(table.header()).context(context.clone())?;
        for record in table.records() {
            writer.write_record(record).context(context.clone())?;
        }
        writer.flush().context(context)?;
    }
    let mut files = vec![out_file];
    if let Some(mut file) = plot_file {
        file.write_svg(finopt_plot::study::study_svg(&table, args.plot_quantity, &table.study))?;
        files.push(file);
    }
    let tables = files.len();
    if let Some(dir) = &args.gaits {
        std::fs::create_dir_all(dir).with_context(|| format!("--gaits: cannot create {}", dir.display()))?;
        for row in &table.rows {
            let mut file = StagedFile::create("--gaits", &dir.join(format!("cell-{:04}.json", row.cell)))?;
            file.write_json(&row.gait)?;
            files.push(file);
        }
    }
    let written: Vec<String> = files.iter().map(|f| f.path().display().to_string()).collect();
    commit(files)?;
    let (held, count) = (table.rows.len(), table.cell_count);
    crate::report!("study {}: {held} of {count} cells", table.study);
    match &args.gaits {
        Some(dir) => {
            crate::report!("wrote {} and {held} gaits in {}", written[..tables].join(", "), dir.display())
        }
        None => crate::report!("wrote {}", written.join(", ")),
    }
    if !table.missing.is_empty() {
        // The first few, then a count (a 100,000-cell list is no message).
        const SHOWN: usize = 20;
        let mut list: Vec<String> = table.missing.iter().take(SHOWN).map(|k| k.to_string()).collect();
        if table.missing.len() > SHOWN {
            list.push(format!("… and {} more", table.missing.len() - SHOWN));
        }
        eprintln!("error: {} of {count} cells missing: {}", table.missing.len(), list.join(", "));
        std::process::exit(EXIT_CELLS_MISSING);
    }
    Ok(())
}
