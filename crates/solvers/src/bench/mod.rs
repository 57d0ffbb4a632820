//! The benchmark harness: every solver on every problem, repeated with different seeds, and a
//! Dolan–Moré performance profile.
//!
//! A run counts as *solved* when its point is feasible at the problem's own sampling (violation
//! within the feasibility tolerance) and its objective is within `solved_tolerance` (relative) of
//! the best such objective any solver reached on that problem (problems from files hold their
//! limits at every instant, so that is feasible at every instant up to the located peaks). The
//! verification at every instant of every run is recorded beside it: the located peaks'
//! violation and, independently, the dense grid's (64 × M). For problem p and solver s, the
//! performance measure `t_{p,s}` is
//! the median wall time of the solved runs (∞ when none solved it); the ratio is
//! `r_{p,s} = t_{p,s} / min_s t_{p,s}` and the profile is `ρ_s(τ) = |{p : r_{p,s} ≤ τ}| / |P|`.
//! Runs are made one after the other, so timings do not compete for cores (a solver may still
//! use every core inside its own run).

mod report;

pub use report::{BenchDocument, DocumentSettings, markdown_table};

use crate::solver::SolverKind;
use crate::{NoObserver, RunSettings, Solver, SolverError, check, solve_and_verify};
use finopt_problems::nlp::NlpProblem;
use finopt_problems::optimization::OptimizationProblem;
use finopt_problems::{Problem, ProblemError};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Why a benchmark's problems or solvers could not be gathered.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The solver list or the problem folder is wrong; names the setting (`solvers`, `problems`).
    #[error("{setting}: {reason}")]
    Invalid {
        /// `solvers` or `problems`.
        setting: &'static str,
        /// Why.
        reason: String,
    },
    /// A problem file of the library is invalid.
    #[error(transparent)]
    Problem(#[from] ProblemError),
}

/// The solvers named in `names` (blank names skipped; None: every solver, in
/// [`SolverKind::ALL`] order); refuses an empty list, an unknown name and a name given twice.
pub fn solver_list(names: Option<&[String]>) -> Result<Vec<SolverKind>, BenchError> {
    let Some(names) = names else { return Ok(SolverKind::ALL.to_vec()) };
    let invalid = |reason: String| BenchError::Invalid { setting: "solvers", reason };
    let mut kinds = Vec::new();
    for name in names.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        let kind: SolverKind = name.parse().map_err(|e| invalid(format!("{e}")))?;
        if kinds.contains(&kind) {
            return Err(invalid(format!("{name} is named twice")));
        }
        kinds.push(kind);
    }
    if kinds.is_empty() {
        return Err(invalid("no solver named".into()));
    }
    Ok(kinds)
}

/// A problem of a benchmark's library, with its file and the warnings its loading gave.
#[derive(Clone, Debug)]
pub struct LibraryProblem {
    /// The problem file.
    pub path: PathBuf,
    /// Its `[optimize]` problem.
    pub problem: OptimizationProblem,
    /// Values accepted but unusual (likely unit typos), one line each.
    pub warnings: Vec<String>,
}

/// The problem library of a benchmark: every `*.toml` file directly in `dir` (in name order)
/// that has an `[optimize]` section; refuses a folder that is not one, a file that is invalid,
/// two files defining one problem name and a folder with no such problem.
pub fn problem_library(dir: &Path) -> Result<Vec<LibraryProblem>, BenchError> {
    let invalid = |reason: String| BenchError::Invalid { setting: "problems", reason };
    if !dir.is_dir() {
        return Err(invalid(format!("{} is not a directory", dir.display())));
    }
    let entries = std::fs::read_dir(dir).map_err(|e| invalid(format!("cannot read {}: {e}", dir.display())))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml") && p.is_file())
        .collect();
    paths.sort();
    let mut library: Vec<LibraryProblem> = Vec::new();
    for path in paths {
        let file = Problem::from_path(&path)?;
        if let Some(problem) = file.optimization {
            if library.iter().any(|p| p.problem.name == problem.name) {
                return Err(invalid(format!("two files define problem {} ({})", problem.name, path.display())));
            }
            library.push(LibraryProblem { path, problem, warnings: file.warnings });
        }
    }
    if library.is_empty() {
        return Err(invalid(format!("no problem file with an [optimize] section in {}", dir.display())));
    }
    Ok(library)
}

/// One line saying what a benchmark measured (its problems, repeats, budget, verification and
/// what counts as solved), for the head of its table.
pub fn description(problem_count: usize, problems_dir: &Path, settings: &BenchSettings) -> String {
    format!(
        "{problem_count} problems from `{}`, {} repeats, {} evaluations per run; objectives verified at \
         every instant with the true Coulomb sign (located peaks at M, and a dense grid of {} × M samples); solved = \
         feasible at the problem's samples and within {} (relative) of the best such objective.",
        problems_dir.display(),
        settings.repeats,
        settings.budget_text(),
        crate::verify::DENSE_FACTOR,
        finopt_numerics::display::num(settings.solved_tolerance)
    )
}

/// The status of a run whose solver cannot take the problem.
pub const UNSUPPORTED: &str = "unsupported";

/// The default budget of a benchmark run per variable of its problem (up to
/// `run.max_evaluations`): a swarm on a 2-variable problem creeping along a curved limit would
/// otherwise spend a budget sized for 12 variables.
pub const EVALUATIONS_PER_VARIABLE: usize = 10_000;

/// Settings of a benchmark.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchSettings {
    /// Runs per solver and problem, with seeds `run.seed + r`. Default 3.
    pub repeats: usize,
    /// Budget and tolerances of every run.
    pub run: RunSettings,
    /// Relative distance to the best verified objective that still counts as solved. Default 1e-4.
    pub solved_tolerance: f64,
    /// When set, each run's budget is at most this many evaluations per variable of its problem
    /// (and at most `run.max_evaluations`). Default [`EVALUATIONS_PER_VARIABLE`]; `None`: every
    /// run has `run.max_evaluations`.
    pub evaluations_per_variable: Option<usize>,
}

impl Default for BenchSettings {
    fn default() -> Self {
        Self {
            repeats: 3,
            run: RunSettings::default(),
            solved_tolerance: 1e-4,
            evaluations_per_variable: Some(EVALUATIONS_PER_VARIABLE),
        }
    }
}

impl BenchSettings {
    /// `repeats` runs of every solver on every problem with the `run` settings (the default
    /// solved tolerance); the error names a setting out of range.
    pub fn new(repeats: usize, run: RunSettings) -> Result<Self, SolverError> {
        let settings = Self { repeats, run, ..Self::default() };
        settings.validate()?;
        Ok(settings)
    }

    /// Every run with the same budget, `run.max_evaluations` (no per-variable budget).
    pub fn with_fixed_budget(self) -> Self {
        Self { evaluations_per_variable: None, ..self }
    }

    /// The budget of a run on a problem of `variables` variables.
    pub fn budget_for(&self, variables: usize) -> usize {
        match self.evaluations_per_variable {
            Some(k) => self.run.max_evaluations.min(k.saturating_mul(variables.max(1))),
            None => self.run.max_evaluations,
        }
    }

    /// The budget in words: `at most 100000` or `at most min(100000, 10000 × variables)`.
    pub fn budget_text(&self) -> String {
        match self.evaluations_per_variable {
            Some(k) => format!("at most min({}, {k} × variables)", self.run.max_evaluations),
            None => format!("at most {}", self.run.max_evaluations),
        }
    }

    /// Checks the settings; the error names the setting.
    pub fn validate(&self) -> Result<(), SolverError> {
        check::at_least_one("repeats", self.repeats)?;
        if let Some(k) = self.evaluations_per_variable {
            check::at_least_one("evaluations_per_variable", k)?;
        }
        check::fits_in_memory("repeats", self.repeats, "repeats")?;
        check::non_negative("solved_tolerance", self.solved_tolerance)?;
        self.run.validate()
    }
}

/// One run of one solver on one problem.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchRun {
    /// The problem.
    pub problem: String,
    /// The solver.
    pub solver: String,
    /// Repeat index.
    pub repeat: usize,
    /// Seed of the run.
    pub seed: u64,
    /// Final status (`unsupported` when the solver cannot take the problem).
    pub status: String,
    /// Objective at the problem's sampling.
    pub objective: f64,
    /// Violation at the problem's sampling.
    pub violation: f64,
    /// Whether verification passed.
    pub verified_feasible: bool,
    /// Objective of the verification (true Coulomb sign).
    pub verified_objective: f64,
    /// Violation at every instant: the worse of the located peaks and the dense grid.
    pub verified_violation: f64,
    /// Violation of the located peaks at the problem's M (the limits at every instant).
    pub peak_violation: f64,
    /// Violation of the per-instant limits on the dense grid (64 × M).
    pub dense_violation: f64,
    /// Evaluations made (values + gradients).
    pub evaluations: usize,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Whether the run counts as solved (see the module docs).
    pub solved: bool,
}

/// Per problem and solver: the table row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchSummary {
    /// The problem.
    pub problem: String,
    /// The solver.
    pub solver: String,
    /// Best objective over the repeats among points feasible at the problem's sampling (NaN when
    /// none was).
    pub best_objective: f64,
    /// Best objective verified feasible at every instant over the repeats (NaN when none was).
    pub best_verified_objective: f64,
    /// Smallest violation at every instant over the repeats (the worse of peaks and dense grid).
    pub best_violation: f64,
    /// Smallest violation of the located peaks over the repeats.
    pub best_peak_violation: f64,
    /// Smallest violation on the dense grid over the repeats.
    pub best_dense_violation: f64,
    /// Median evaluations.
    pub median_evaluations: f64,
    /// Median wall time, s.
    pub median_time_s: f64,
    /// Solved runs out of the repeats.
    pub solved_runs: usize,
    /// Runs made.
    pub runs: usize,
}

/// A Dolan–Moré performance profile: `fraction[s][k]` is ρ_s(τ_k).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PerformanceProfile {
    /// Ratios τ at which the profile is tabulated (from 1).
    pub taus: Vec<f64>,
    /// Solver names, in the order of `fraction`.
    pub solvers: Vec<String>,
    /// ρ_s(τ) for each solver and τ.
    pub fraction: Vec<Vec<f64>>,
}

/// Everything a benchmark produced.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BenchResult {
    /// Every run.
    pub runs: Vec<BenchRun>,
    /// One row per problem and solver.
    pub summaries: Vec<BenchSummary>,
    /// The performance profile over median solved times.
    pub profile: PerformanceProfile,
}

impl BenchResult {
    /// Whether every run of the summary's problem and solver was unsupported (and there was one).
    pub fn is_unsupported(&self, summary: &BenchSummary) -> bool {
        let mut runs =
            self.runs.iter().filter(|r| r.problem == summary.problem && r.solver == summary.solver).peekable();
        runs.peek().is_some() && runs.all(|r| r.status == UNSUPPORTED)
    }

    /// `solver on problem` for every unsupported pair, in summary order.
    pub fn unsupported_pairs(&self) -> Vec<String> {
        self.summaries
            .iter()
            .filter(|s| self.is_unsupported(s))
            .map(|s| format!("{} on {}", s.solver, s.problem))
            .collect()
    }
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

/// Where a bench is: runs done, runs in all, and the run about to start (None once all are done).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BenchProgress<'a> {
    /// Runs done.
    pub done: usize,
    /// Runs in all.
    pub total: usize,
    /// The run about to start: problem, solver and repeat (0-based).
    pub next: Option<(&'a str, &'a str, usize)>,
}

impl BenchRun {
    /// The record of a verified run.
    fn of(report: &crate::SolverReport, repeat: usize, seed: u64) -> Self {
        let v = report.verification.clone().expect("solve_and_verify verifies");
        Self {
            problem: report.problem.clone(),
            solver: report.solver.clone(),
            repeat,
            seed,
            status: report.status.name().to_string(),
            objective: report.objective,
            violation: report.violation,
            verified_feasible: v.feasible,
            verified_objective: v.objective,
            verified_violation: v.violation,
            peak_violation: v.peak_violation.unwrap_or(v.violation),
            dense_violation: v.dense.violation.unwrap_or(v.violation),
            evaluations: report.counts.total(),
            wall_time_s: report.wall_time_s,
            solved: false,
        }
    }

    /// The record of a solver that cannot take the problem.
    fn unsupported(problem: &dyn NlpProblem, solver: &dyn Solver, repeat: usize, seed: u64) -> Self {
        Self {
            problem: problem.name().to_string(),
            solver: solver.name().to_string(),
            repeat,
            seed,
            status: UNSUPPORTED.into(),
            objective: f64::NAN,
            violation: f64::NAN,
            verified_feasible: false,
            verified_objective: f64::NAN,
            verified_violation: f64::NAN,
            peak_violation: f64::NAN,
            dense_violation: f64::NAN,
            evaluations: 0,
            wall_time_s: f64::NAN,
            solved: false,
        }
    }
}

/// The Dolan–Moré performance profile of the solved runs' median times: for each solver, the
/// fraction of problems it solves within τ × the fastest solver's time, over log-spaced τ.
fn performance_profile(runs: &[BenchRun], problems: &[&dyn NlpProblem], solvers: &[&dyn Solver]) -> PerformanceProfile {
    // Performance measure: median time of the solved runs.
    let measure = |problem: &str, solver: &str| {
        let mut times: Vec<f64> = runs
            .iter()
            .filter(|r| r.problem == problem && r.solver == solver && r.solved)
            .map(|r| r.wall_time_s)
            .collect();
        if times.is_empty() { f64::INFINITY } else { median(&mut times) }
    };
    let mut ratios = vec![Vec::with_capacity(problems.len()); solvers.len()];
    for problem in problems {
        let times: Vec<f64> = solvers.iter().map(|s| measure(problem.name(), s.name())).collect();
        let best = times.iter().copied().fold(f64::INFINITY, f64::min);
        for (s, t) in times.iter().enumerate() {
            ratios[s].push(if best.is_finite() && t.is_finite() { t / best.max(1e-12) } else { f64::INFINITY });
        }
    }
    let largest = ratios.iter().flatten().copied().filter(|r| r.is_finite()).fold(1.0, f64::max);
    let steps = 200;
    let taus: Vec<f64> = (0..=steps).map(|k| largest.max(1.0).powf(k as f64 / steps as f64) * (1.0 + 1e-12)).collect();
    let fraction = ratios
        .iter()
        .map(|r| {
            taus.iter()
                .map(|tau| r.iter().filter(|x| **x <= *tau).count() as f64 / problems.len().max(1) as f64)
                .collect()
        })
        .collect();
    PerformanceProfile { taus, solvers: solvers.iter().map(|s| s.name().to_string()).collect(), fraction }
}

/// Runs every solver on every problem `settings.repeats` times from each problem's start.
/// `progress` is called before each run and once at the end.
pub fn run_bench(
    problems: &[&dyn NlpProblem],
    solvers: &[&dyn Solver],
    settings: &BenchSettings,
    progress: &mut dyn FnMut(BenchProgress<'_>),
) -> Result<BenchResult, SolverError> {
    settings.validate()?;
    let total = problems.len() * solvers.len() * settings.repeats;
    let mut runs = Vec::with_capacity(total);
    for problem in problems {
        for solver in solvers {
            for repeat in 0..settings.repeats {
                let next = Some((problem.name(), solver.name(), repeat));
                progress(BenchProgress { done: runs.len(), total, next });
                let seed = settings.run.seed.wrapping_add(repeat as u64);
                let max_evaluations = settings.budget_for(problem.variable_count());
                let run = RunSettings { seed, max_evaluations, ..settings.run.clone() };
                let record = match solve_and_verify(*solver, *problem, problem.start_point(), &run, &mut NoObserver) {
                    Ok(report) => BenchRun::of(&report, repeat, seed),
                    Err(SolverError::Unsupported { .. }) => BenchRun::unsupported(*problem, *solver, repeat, seed),
                    Err(other) => return Err(other),
                };
                runs.push(record);
            }
        }
    }
    progress(BenchProgress { done: runs.len(), total, next: None });

    // Solved: feasible at the problem's sampling and within the tolerance of the best such run.
    let tolerance = settings.run.feasibility_tolerance;
    let feasible = |r: &BenchRun| r.violation <= tolerance && r.objective.is_finite();
    for problem in problems {
        let best = runs
            .iter()
            .filter(|r| r.problem == problem.name() && feasible(r))
            .map(|r| r.objective)
            .fold(f64::NEG_INFINITY, f64::max);
        for run in runs.iter_mut().filter(|r| r.problem == problem.name()) {
            run.solved = feasible(run)
                && best.is_finite()
                && run.objective >= best - settings.solved_tolerance * best.abs().max(1e-12);
        }
    }

    let mut summaries = Vec::new();
    for problem in problems {
        for solver in solvers {
            let mine: Vec<&BenchRun> =
                runs.iter().filter(|r| r.problem == problem.name() && r.solver == solver.name()).collect();
            let verified: Vec<f64> = mine.iter().filter(|r| r.verified_feasible).map(|r| r.objective).collect();
            let sampled: Vec<f64> = mine.iter().filter(|r| feasible(r)).map(|r| r.objective).collect();
            summaries.push(BenchSummary {
                problem: problem.name().to_string(),
                solver: solver.name().to_string(),
                best_objective: sampled.iter().copied().fold(f64::NAN, f64::max),
                best_verified_objective: verified.iter().copied().fold(f64::NAN, f64::max),
                best_violation: mine.iter().map(|r| r.verified_violation).fold(f64::NAN, f64::min),
                best_peak_violation: mine.iter().map(|r| r.peak_violation).fold(f64::NAN, f64::min),
                best_dense_violation: mine.iter().map(|r| r.dense_violation).fold(f64::NAN, f64::min),
                median_evaluations: median(&mut mine.iter().map(|r| r.evaluations as f64).collect::<Vec<_>>()),
                median_time_s: median(
                    &mut mine.iter().map(|r| r.wall_time_s).filter(|t| t.is_finite()).collect::<Vec<_>>(),
                ),
                solved_runs: mine.iter().filter(|r| r.solved).count(),
                runs: mine.len(),
            });
        }
    }

    let profile = performance_profile(&runs, problems, solvers);
    Ok(BenchResult { runs, summaries, profile })
}
