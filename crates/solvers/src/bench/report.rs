//! What a benchmark writes: its document (the result with the settings it ran with), its table
//! (one row per problem × solver) and that table as Markdown.

use super::{BenchResult, BenchSettings, description};
use finopt_numerics::display::{num, sig};
use serde::Serialize;
use std::path::Path;

/// The benchmark document (`finopt bench --out`): every run, the summaries and the profile,
/// then the settings and the unsupported pairs.
#[derive(Clone, Debug, Serialize)]
pub struct BenchDocument<'a> {
    /// Runs, summaries and profile.
    #[serde(flatten)]
    pub result: &'a BenchResult,
    /// What the benchmark ran with.
    pub settings: DocumentSettings,
    /// `solver on problem` for each pair whose solver cannot take the problem.
    pub unsupported: Vec<String>,
}

/// The settings a benchmark document records.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DocumentSettings {
    /// The directory of problem files.
    pub problems_dir: String,
    /// The solvers, in their order of the runs.
    pub solvers: Vec<String>,
    /// Runs per problem and solver.
    pub repeats: usize,
    /// Budget of point evaluations of every run (the cap, with `evaluations_per_variable`).
    pub max_evaluations: usize,
    /// Each run's budget per variable of its problem, up to `max_evaluations` (null: none).
    pub evaluations_per_variable: Option<usize>,
    /// Seed of the first repeat.
    pub seed: u64,
    /// Relative distance to the best verified objective that still counts as solved.
    pub solved_tolerance: f64,
    /// Violation that still counts as feasible.
    pub feasibility_tolerance: f64,
    /// Wall time of the whole benchmark, s.
    pub wall_time_s: f64,
}

impl BenchResult {
    /// The document of this result, run with `settings` on `problems_dir` by `solvers` in
    /// `wall_time_s` seconds.
    pub fn document(
        &self,
        settings: &BenchSettings,
        problems_dir: &Path,
        solvers: &[String],
        wall_time_s: f64,
    ) -> BenchDocument<'_> {
        BenchDocument {
            result: self,
            settings: DocumentSettings {
                problems_dir: problems_dir.display().to_string(),
                solvers: solvers.to_vec(),
                repeats: settings.repeats,
                max_evaluations: settings.run.max_evaluations,
                evaluations_per_variable: settings.evaluations_per_variable,
                seed: settings.run.seed,
                solved_tolerance: settings.solved_tolerance,
                feasibility_tolerance: settings.run.feasibility_tolerance,
                wall_time_s,
            },
            unsupported: self.unsupported_pairs(),
        }
    }

    /// The table: a header row, then one row per problem × solver; `units` gives each problem's
    /// objective unit by name.
    pub fn table(&self, units: &[(String, &str)]) -> Vec<Vec<String>> {
        let dense = format!("violation at every instant (peaks / dense {}M)", crate::verify::DENSE_FACTOR);
        let header = [
            "problem",
            "solver",
            "best objective (feasible at M)",
            "best verified objective (every instant)",
            &dense,
            "median evals",
            "median time (s)",
            "solved",
        ];
        let mut rows = vec![header.map(String::from).to_vec()];
        for s in &self.summaries {
            let mut row = vec![s.problem.clone(), s.solver.clone()];
            if self.is_unsupported(s) {
                row.push("unsupported".into());
                row.extend(std::iter::repeat_n("–".to_string(), 5));
                rows.push(row);
                continue;
            }
            let unit = units.iter().find(|(n, _)| *n == s.problem).map_or("", |(_, u)| *u);
            let cell = |v: f64| if v.is_finite() { format!("{} {unit}", sig(v, 7)) } else { "none feasible".into() };
            row.extend([
                cell(s.best_objective),
                cell(s.best_verified_objective),
                if s.best_violation.is_finite() {
                    format!("{} / {}", num(s.best_peak_violation), num(s.best_dense_violation))
                } else {
                    "–".into()
                },
                count_cell(s.median_evaluations),
                if s.median_time_s.is_finite() { sig(s.median_time_s, 3) } else { "–".into() },
                format!("{}/{}", s.solved_runs, s.runs),
            ]);
            rows.push(row);
        }
        rows
    }

    /// The Markdown report (`finopt bench --markdown`): a title, what was measured, the table
    /// and the unsupported pairs.
    pub fn markdown(
        &self,
        problem_count: usize,
        problems_dir: &Path,
        settings: &BenchSettings,
        units: &[(String, &str)],
    ) -> String {
        let mut text = format!("# finopt bench\n\n{}\n\n", description(problem_count, problems_dir, settings));
        text.push_str(&markdown_table(&self.table(units), 2));
        let unsupported = self.unsupported_pairs();
        if !unsupported.is_empty() {
            text.push_str(&format!("\nUnsupported: {}.\n", unsupported.join(", ")));
        }
        text
    }
}

/// A median count: whole when it is (an odd number of runs), else with one decimal; `–` when
/// there is none.
fn count_cell(v: f64) -> String {
    if !v.is_finite() {
        "–".to_string()
    } else if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// Rows as a Markdown table: the first is the header; the first `left_columns` columns
/// left-aligned, the others right-aligned.
pub fn markdown_table(rows: &[Vec<String>], left_columns: usize) -> String {
    let mut text = String::new();
    for (k, row) in rows.iter().enumerate() {
        text.push_str(&format!("| {} |\n", row.join(" | ")));
        if k == 0 {
            let marks: Vec<&str> = (0..row.len()).map(|c| if c < left_columns { "---" } else { "---:" }).collect();
            text.push_str(&format!("| {} |\n", marks.join(" | ")));
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_are_whole_or_one_decimal() {
        assert_eq!(count_cell(7.0), "7");
        assert_eq!(count_cell(7.5), "7.5");
        assert_eq!(count_cell(f64::NAN), "–");
    }

    #[test]
    fn markdown_tables_align_numbers_right() {
        let rows = vec![
            vec!["problem".to_string(), "solver".to_string(), "time".to_string()],
            vec!["a".to_string(), "sqp".to_string(), "1.5".to_string()],
        ];
        assert_eq!(markdown_table(&rows, 2), "| problem | solver | time |\n| --- | --- | ---: |\n| a | sqp | 1.5 |\n");
        assert!(markdown_table(&rows, 0).contains("| ---: | ---: | ---: |"));
    }
}
