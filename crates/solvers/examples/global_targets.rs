//! Multi-start runs (limits at every instant) on the shipped problems (release):
//! `cargo run --release -p finopt-solvers --example global_targets [starts]`.

use finopt_problems::Problem;
use finopt_solvers::RunSettings;
use finopt_solvers::multistart::{MultiStartSettings, multistart, verified_objective};
use finopt_solvers::solver::sqp::Sqp;

fn main() {
    let starts: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/");
    let solver = Sqp::default();
    let run = RunSettings::default();

    let problem = Problem::from_path(format!("{root}eight_ray_fourier.toml")).unwrap().optimization.unwrap();
    let report =
        multistart(&solver, &problem, &problem.start, &run, &MultiStartSettings { starts, ..Default::default() })
            .unwrap();
    for o in &report.outcomes {
        println!(
            "start {:2}: {:>10} objective {:.6} N, verified {:?}, {:.3} s",
            o.start_index,
            o.report.status.name(),
            o.report.objective,
            verified_objective(&o.report),
            o.report.wall_time_s
        );
    }
    println!(
        "eight_ray_fourier multistart: best {:.6} N, success rate (>= 7.20 N at 64 samples) {:.2}, {:.2} s",
        report.best().objective,
        report.success_rate(7.20, run.feasibility_tolerance),
        report.wall_time_s
    );
}
