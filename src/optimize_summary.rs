//! The summary `finopt optimize` prints: the result table, the verification at every instant
//! and the closing verdict.

use crate::gait::describe;
use finopt_problems::optimization::{LimitMode, OptimizationProblem};
use finopt_problems::report::{constraint_table, num, sig, table};
use finopt_solvers::Verification;
use finopt_solvers::optimize::OptimizeResult;

/// The summary table: problem, solver, status, objective, verification, multi-start, ....
pub fn summary(problem_path: &std::path::Path, problem: &OptimizationProblem, r: &OptimizeResult) -> Vec<String> {
    let (unit, m, stats) = (r.objective_unit, r.samples_per_period, &r.statistics);
    let objective = sig(r.objective, 7);
    let mut rows: Vec<(&str, String)> = vec![
        ("problem", format!("{} ({})", r.problem, problem_path.display())),
        ("solver", r.solver.to_string()),
        ("status", r.status.name().into()),
        ("objective", format!("{objective} {unit} ({}, maximized, {m} samples per period)", r.objective_name)),
        ("mean thrust", format!("{} N", sig(r.mean_thrust_n, 7))),
        ("mean power", format!("{} W", sig(r.mean_power_w, 7))),
        ("violation", num(r.violation)),
    ];
    if let Some(v) = &r.verification {
        rows.extend(verification_rows(v, unit));
    }
    if let Some(c) = &r.contained_start {
        let objective = sig(c.objective, 7);
        let outcome = match (c.ran, c.won) {
            (false, _) => "the result is above it",
            (true, true) => "the runs ended below it; the run from it, lifted exactly, gave the result",
            (true, false) => "the runs ended below it; the run from it, lifted exactly, did no better",
        };
        let at = if c.harmonic > 1 { format!(" at {} × f", c.harmonic) } else { String::new() };
        rows.push(("contained", format!("the {}{at} optimum is {objective} {unit}: {outcome}", c.family)));
    }
    if let Some(k) = &r.kkt_residual {
        let (s, c, i) = (sig(k.stationarity, 3), sig(k.complementarity, 3), k.iteration);
        let at = format!("at the result, after {i} iterations");
        rows.push(("KKT residual", format!("stationarity {s}, complementarity {c} ({at})")));
    }
    if let Some(c) = &r.certificate {
        let (reaches, gap) = (sig(c.relaxation_objective, 7), sig(100.0 * c.gap_relative, 3));
        let status = c.relaxation_status;
        rows.push((
            "certificate",
            format!(
                "the relaxation at {} samples per period reaches {reaches} {unit} from here ({status}; the result \
                 {} {unit} there): within {gap} %",
                c.relaxation_samples_per_period,
                sig(c.objective_at_relaxation_samples, 7)
            ),
        ));
    }
    let (values, gradients, iterations) = (stats.value_evaluations, stats.gradient_evaluations, stats.iterations);
    rows.push(("evaluations", format!("{values} values, {gradients} gradients, {iterations} iterations")));
    let per_start = match &r.multistart {
        Some(ms) => {
            let times = ms.runs.iter().map(|run| run.wall_time_s);
            let (fastest, slowest) = times.fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| (lo.min(t), hi.max(t)));
            let (fastest, slowest, best) = (sig(fastest, 3), sig(slowest, 3), sig(stats.wall_time_s, 3));
            format!(" ({} starts in parallel, {fastest}–{slowest} s each; best start {best} s)", ms.starts)
        }
        None => format!(" (solve {} s)", sig(stats.wall_time_s, 3)),
    };
    rows.push(("wall time", format!("{} s for the whole run{per_start}", sig(stats.total_wall_time_s, 4))));
    if let Some(ms) = &r.multistart {
        let (starts, seed, within) = (ms.starts, stats.seed, num(ms.success_tolerance));
        let reached = format!("{} reached the best objective within {within} (relative)", ms.success_count);
        let best = format!("best is start {}", ms.best_index);
        rows.push(("multi-start", format!("starts: {starts} (seed {seed}), {reached}, {best}")));
    }
    rows.push(("gait", describe(&problem.gait(r.x()))));
    let mut lines = table(&rows.into_iter().map(|(k, v)| vec![k.into(), v]).collect::<Vec<_>>(), &[false, false], "");
    lines.push("optimal variables:".into());
    let (names, bounds) =
        (&problem.variable_names, |k: usize| format!("[{}, {}]", num(problem.lower[k]), num(problem.upper[k])));
    let variables: Vec<Vec<String>> =
        (0..names.len()).map(|k| vec![names[k].clone(), sig(r.x()[k], 7), bounds(k)]).collect();
    lines.extend(table(&variables, &[false, true, false], "  "));
    if !r.margins.is_empty() {
        lines.push(format!("constraints at the optimum ({m} samples per period, worst row of each kind):"));
        lines.extend(finopt_problems::report::uncertainty_line(&problem.limits).map(|l| format!("  {l}")));
        lines.extend(constraint_table(&r.margins, problem.limits.uncertainty.as_ref(), "  "));
    }
    lines.push(verdict(r));
    lines
}

/// `torque, ray 2, t = 0.0312 s`.
fn place(kind: Option<&str>, ray: Option<usize>, time_s: Option<f64>) -> String {
    let mut place: Vec<String> = kind.map(String::from).into_iter().collect();
    place.extend(ray.map(|ray| format!("ray {ray}")));
    place.extend(time_s.map(|t| format!("t = {} s", sig(t, 4))));
    place.join(", ")
}

/// The verification's rows of the summary: the located peaks at M, the dense grid, the
/// objective's change on the finer grid.
fn verification_rows(v: &Verification, unit: &str) -> Vec<(&'static str, String)> {
    let yes_no = |yes: bool| if yes { "yes" } else { "NO" };
    let mut rows = Vec::new();
    let peaks = num(v.peak_violation.unwrap_or(v.violation));
    let where_ = place(v.worst_constraint.as_deref(), v.worst_ray, v.worst_time_s);
    let samples = v.samples_per_period.map_or(String::new(), |m| format!(" ({m} sample intervals)"));
    rows.push(("peak check", format!("located peaks{samples}: violation {peaks}, worst {where_}")));
    if let (Some(value), Some(limit), Some(u)) = (v.worst_value, v.worst_limit, v.worst_unit) {
        let kind = v.worst_constraint.as_deref().unwrap_or("");
        rows.push(("worst peak", format!("{kind} {} {u} (limit {} {u})", sig(value.abs(), 7), num(limit))));
    }
    if let Some(dense) = v.dense.violation {
        let where_ = place(v.dense.worst_constraint.as_deref(), v.dense.worst_ray, v.dense.worst_time_s);
        let samples = v.dense.samples_per_period.map_or(String::new(), |m| format!(" ({m} samples per period)"));
        rows.push(("dense check", format!("dense grid{samples}: violation {}, worst {where_}", num(dense))));
    }
    let feasible = format!("{} (violation {}, true Coulomb sign)", yes_no(v.feasible), num(v.violation));
    rows.push(("verified", feasible));
    if let (Some(fine), Some(change), Some(m)) = (v.fine_objective, v.fine_objective_change, v.fine_samples_per_period)
    {
        let relative = if v.objective != 0.0 {
            format!(", {} %", sig(100.0 * change / v.objective.abs(), 3))
        } else {
            String::new()
        };
        let line =
            format!("{} {unit} at {m} samples per period (change {} {unit}{relative})", sig(fine, 7), sig(change, 3));
        rows.push(("fine objective", line));
    }
    rows
}

/// The summary's last line: whether the limits hold at every instant, with the worst peak and
/// its limit, or by how much and where they do not.
pub fn verdict(r: &OptimizeResult) -> String {
    let Some(v) = &r.verification else { return "limits: not verified".into() };
    let at = |ray: Option<usize>, t: Option<f64>| {
        let mut parts: Vec<String> = ray.map(|ray| format!("ray {ray}")).into_iter().collect();
        parts.extend(t.map(|t| format!("t = {} s", sig(t, 3))));
        parts.join(", ")
    };
    let kind = v.worst_constraint.as_deref().unwrap_or("constraint");
    let worst = match (v.worst_value, v.worst_limit, v.worst_unit) {
        (Some(value), Some(limit), Some(u)) => Some((value.abs(), limit, u)),
        _ => None,
    };
    let holds = |prefix: &str| match worst {
        Some((value, limit, u)) => {
            let place = at(v.worst_ray, v.worst_time_s);
            let place = if place.is_empty() { String::new() } else { format!(", {place}") };
            format!("{prefix}: worst {kind} {value:.7} {u} (limit {} {u}){place}", num(limit))
        }
        None => format!("{prefix} (no per-instant limit)"),
    };
    let fails = |prefix: &str| match worst {
        Some((value, limit, u)) if value > limit => {
            let (excess, percent) = (value - limit, 100.0 * (value - limit) / limit);
            let place = at(v.worst_ray, v.worst_time_s);
            let place = if place.is_empty() { String::new() } else { format!(" at {place}") };
            format!(
                "{prefix}: {kind} exceeds {} {u} by {} {u} ({} %){place}",
                num(limit),
                sig(excess, 2),
                sig(percent, 2)
            )
        }
        _ => {
            let (dense, place) =
                (num(v.dense.violation.unwrap_or(v.violation)), at(v.dense.worst_ray, v.dense.worst_time_s));
            format!("{prefix}: violation {} (dense grid {dense}, {place})", num(v.violation))
        }
    };
    let dense = || {
        let m = v.dense.samples_per_period.map_or(String::new(), |m| format!(" at {m} samples per period"));
        let place = place(v.dense.worst_constraint.as_deref(), v.dense.worst_ray, v.dense.worst_time_s);
        format!("; dense check{m}: violation {} ({place})", num(v.dense.violation.unwrap_or(f64::NAN)))
    };
    if r.limits == LimitMode::Sampled.name() {
        let m = r.samples_per_period;
        let head = format!("limits enforced only at the {m} samples");
        if v.feasible {
            format!("{}{}", holds(&format!("{head}, and they hold at every instant")), dense())
        } else {
            format!("{}{}", fails(&format!("{head}; between them they do NOT hold")), dense())
        }
    } else if v.feasible {
        holds("limits hold at every instant")
    } else {
        fails("limits do NOT hold at every instant")
    }
}
