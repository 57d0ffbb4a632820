//! Multi-start and continuous-feasibility runs on the shipped problems (release):
//! `cargo run --release -p finopt-solvers --example global_targets [starts]`.

use finopt_problems::Problem;
use finopt_solvers::continuous::{ContinuousSettings, solve_continuous};
use finopt_solvers::multistart::{MultiStartSettings, multistart, verified_objective};
use finopt_solvers::solver::sqp::Sqp;
use finopt_solvers::{NoObserver, RunSettings};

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

    for name in ["two_ray_torque_limited", "eight_ray_fourier"] {
        let problem = Problem::from_path(format!("{root}{name}.toml")).unwrap().optimization.unwrap();
        let c =
            solve_continuous(&solver, &problem, &problem.start, &run, &ContinuousSettings::default(), &mut NoObserver)
                .unwrap();
        println!(
            "{name}: sampled optimum {:.6}, fine-feasible optimum {:.6} ({})",
            c.sampled.objective, c.fine.objective, c.fine_feasible
        );
        for r in &c.rounds {
            println!(
                "   factor {:.6} objective {:.6} fine violation {:.3e}",
                r.limit_factor, r.objective, r.fine_violation
            );
        }
    }
}
