//! `finopt check`: validates a problem file and prints what it describes.

use crate::gait::describe;
use crate::load::load_problem;
use crate::text::{constraint_table, limit_mode_text, location, num, sig, table};
use anyhow::Result;
use finopt_model::{FinParams, MembraneParams, RayParams, SurfaceElement};
use finopt_problems::constraints::{ConstraintKind, all_within_tolerance, constraint_counts, worst_by_kind};
use finopt_problems::gait::degrees_of;
use finopt_problems::gait::{Gait, GaitFamily};
use finopt_problems::optimization::{EvaluationRequest, Limits, OptimizationProblem};
use std::path::PathBuf;

/// Variables listed in one column up to this count; more are laid out in several columns.
const ONE_COLUMN_VARIABLES: usize = 16;
/// Columns of the variable table for larger problems.
const VARIABLE_COLUMNS: usize = 3;

/// Arguments of `finopt check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Problem file (TOML), e.g. problems/eight_ray_fourier.toml.
    #[arg(value_name = "PROBLEM.toml")]
    pub problem: PathBuf,
}

/// Runs `finopt check`.
pub fn run(args: &CheckArgs) -> Result<()> {
    let problem = load_problem(&args.problem)?;
    let mut lines = vec![format!("problem: {} ({})", problem.name, args.problem.display())];
    if !problem.description.is_empty() {
        lines.push(format!("  {}", problem.description));
    }
    fin_lines(&problem.fin, &mut lines);
    if let Some(wave) = &problem.gait {
        let gait = Gait::from_traveling_wave(problem.ray_count(), wave);
        lines.push(format!("gait ([gait], traveling sine): {}", describe(&gait)));
    }
    limit_lines(&problem.limits, &mut lines);
    match &problem.optimization {
        None => lines.push(
            "simulation problem: no [optimize] section (variables: none); use simulate, sweep or evaluate --gait"
                .to_string(),
        ),
        Some(optimization) => optimization_lines(optimization, &mut lines),
    }
    for line in lines {
        crate::report!("{line}");
    }
    Ok(())
}

fn ray_text(r: &RayParams) -> String {
    format!(
        "m = {} kg, l = {} m, I = {} kg m², b = {} N m s/rad, kc = {} N m",
        num(r.mass_kg),
        num(r.length_m),
        num(r.inertia_kg_m2),
        num(r.viscous_friction_nm_s_rad),
        num(r.coulomb_friction_nm)
    )
}

fn membrane_text(m: &MembraneParams) -> String {
    format!(
        "spacing D = {} m, h = {}..{} m, Eζ = {} N/m, ν = {}, α = {}",
        num(m.spacing_m),
        num(m.h_min_m),
        num(m.h_max_m),
        num(m.stiffness_n_m),
        num(m.poisson_ratio),
        num(m.tension_ratio)
    )
}

/// Rays, membranes, fluid, carriage: one line for identical entries, else one per entry.
fn fin_lines(fin: &FinParams, lines: &mut Vec<String>) {
    let n = fin.rays.len();
    let length: f64 = fin.membranes.iter().map(|m| m.spacing_m).sum();
    let friction = if fin.coulomb_smoothing_rad_s > 0.0 {
        format!("smooth Coulomb friction ε = {} rad/s", num(fin.coulomb_smoothing_rad_s))
    } else {
        "true Coulomb sign".to_string()
    };
    lines.push(format!(
        "fin: {n} rays, {} membrane unit{}, {} m from first to last joint, gravity {} m/s², {friction}",
        n - 1,
        if n == 2 { "" } else { "s" },
        num(length),
        num(fin.gravity_m_s2)
    ));
    if fin.rays.iter().all(|r| *r == fin.rays[0]) {
        lines.push(format!("  rays (every ray): {}", ray_text(&fin.rays[0])));
    } else {
        for (i, r) in fin.rays.iter().enumerate() {
            lines.push(format!("  ray {}: {}", i + 1, ray_text(r)));
        }
    }
    if fin.membranes.iter().all(|m| *m == fin.membranes[0]) {
        lines.push(format!("  membranes (every unit): {}", membrane_text(&fin.membranes[0])));
    } else {
        for (k, m) in fin.membranes.iter().enumerate() {
            lines.push(format!("  membrane {} (rays {}-{}): {}", k + 1, k + 1, k + 2, membrane_text(m)));
        }
    }
    let surface = match fin.fluid.surface_element {
        SurfaceElement::Exact => "exact",
        SurfaceElement::Paper => "paper",
    };
    lines.push(format!(
        "  fluid: ρ = {} kg/m³, Cn = {}, added mass Ca = {}, surface element {surface}",
        num(fin.fluid.density_kg_m3),
        num(fin.fluid.drag_coefficient),
        num(fin.fluid.added_mass_coefficient)
    ));
    let c = &fin.carriage;
    lines.push(format!(
        "  carriage: M0 = {} kg, b0 = {} N s/m, kc0 = {} N (clamped in simulate, evaluate and optimize)",
        num(c.mass_kg),
        num(c.viscous_friction_n_s_m),
        num(c.coulomb_friction_n)
    ));
}

fn limit_lines(limits: &Limits, lines: &mut Vec<String>) {
    let mut items = Vec::new();
    if let Some(torque) = &limits.torque_nm {
        if torque.iter().all(|t| *t == torque[0]) {
            items.push(format!("|τ_i| ≤ {} N m (every ray)", num(torque[0])));
        } else {
            let each: Vec<String> = torque.iter().map(|t| num(*t)).collect();
            items.push(format!("|τ_i| ≤ [{}] N m", each.join(", ")));
        }
    }
    if let Some(v) = limits.speed_rad_s {
        items.push(format!("|q̇_i| ≤ {} rad/s", num(v)));
    }
    if let Some(v) = limits.angle_rad {
        items.push(format!("|q_i| ≤ {}°", num(degrees_of(v))));
    }
    if let Some(v) = limits.separation_rad {
        items.push(format!("|q_i − q_i+1| ≤ {}°", num(degrees_of(v))));
    }
    if let Some(v) = limits.mean_thrust_min_n {
        items.push(format!("mean thrust ≥ {} N", num(v)));
    }
    if let Some(v) = limits.mean_power_max_w {
        items.push(format!("mean positive power ≤ {} W", num(v)));
    }
    if items.is_empty() {
        lines.push("limits: none".to_string());
    } else {
        lines.push(format!("limits: {}", items.join(", ")));
    }
    lines.extend(crate::text::uncertainty_line(limits).map(|l| format!("  {l}")));
}

fn optimization_lines(o: &OptimizationProblem, lines: &mut Vec<String>) {
    let l = &o.layout;
    let shape = match l.family {
        GaitFamily::TravelingSine => "amplitude and phase shift".to_string(),
        GaitFamily::PerRaySine => "an amplitude per ray, a phase per ray after the first".to_string(),
        GaitFamily::Fourier(series) => format!("K = {} harmonics per ray", series.harmonics),
        GaitFamily::WaveShape(series) => {
            format!("one shared shape of K = {} harmonics and a phase shift", series.harmonics)
        }
    };
    let offset = match l.family.series() {
        Some(series) if series.offset => ", with offset",
        Some(_) => ", no offset",
        None => "",
    };
    lines.push(format!("optimization ([optimize]): family {} ({shape}{offset})", l.family.name()));
    let frequency = if l.frequency_is_parameter {
        let k = o.variable_count() - 1;
        format!("variable in [{}, {}] Hz (the last variable)", num(o.lower[k]), num(o.upper[k]))
    } else {
        format!("fixed {} Hz", num(o.fixed_frequency_hz))
    };
    lines.push(format!("  frequency: {frequency}"));
    lines.push(format!("  objective: maximize {} ({})", o.objective.name(), o.objective.unit()));
    lines.push(format!(
        "  {} samples per period; gradient solvers use smooth Coulomb friction ε = {} rad/s, reports the true sign",
        o.samples_per_period,
        num(o.smoothed_fin.coulomb_smoothing_rad_s())
    ));

    // Variables: name, bounds, start; in several columns when there are many.
    let count = o.variable_count();
    lines.push(format!("variables: {count}"));
    let columns = if count > ONE_COLUMN_VARIABLES { VARIABLE_COLUMNS } else { 1 };
    let per_column = count.div_ceil(columns);
    let mut rows = vec![Vec::new(); per_column + 1];
    for c in 0..columns {
        rows[0].extend(["name", "lower", "upper", "start"].map(String::from));
        if c + 1 < columns {
            rows[0].push("|".to_string());
        }
        for r in 0..per_column {
            let k = c * per_column + r;
            let cells = if k < count {
                // Rounding noise of the seed's conversion (sin 180° = 1.2e-16) shows as 0.
                let scale = o.lower[k].abs().max(o.upper[k].abs()).max(1.0);
                let start = if o.start[k].abs() < 1e-12 * scale { 0.0 } else { o.start[k] };
                [o.variable_names[k].clone(), num(o.lower[k]), num(o.upper[k]), num(start)]
            } else {
                [String::new(), String::new(), String::new(), String::new()]
            };
            rows[r + 1].extend(cells);
            if c + 1 < columns {
                rows[r + 1].push("|".to_string());
            }
        }
    }
    let right: Vec<bool> = (0..rows[0].len()).map(|i| i % 5 != 0 && i % 5 != 4).collect();
    lines.extend(table(&rows, &right, "  "));

    // Constraint rows per kind.
    let m = o.samples_per_period;
    let counts = constraint_counts(o, m);
    let total: usize = counts.iter().map(|c| c.rows).sum();
    if counts.is_empty() {
        lines.push("constraints: none (no [limits])".to_string());
    } else {
        lines.push(format!(
            "constraints: {total} rows (c ≤ 0, each scaled by its limit; {})",
            limit_mode_text(o.limit_mode)
        ));
        let rows: Vec<Vec<String>> = counts
            .iter()
            .map(|c| {
                let how = if c.rows_per_sample == 0 {
                    "period constraint".to_string()
                } else {
                    let vertices = match (&o.limits.uncertainty, c.kind) {
                        (Some(b), ConstraintKind::Torque) => b.vertex_count(),
                        _ => 1,
                    };
                    let per = c.rows_per_sample / 2 / vertices;
                    let what = if c.kind == ConstraintKind::Separation { "ray pairs" } else { "rays" };
                    let over = if vertices > 1 { format!(" × {vertices} vertices") } else { String::new() };
                    format!("{} rows per sample (± × {per} {what}{over}) × {} samples", c.rows_per_sample, c.samples)
                };
                vec![c.kind.name().to_string(), how, "=".to_string(), c.rows.to_string()]
            })
            .collect();
        lines.extend(table(&rows, &[false, false, false, true], "  "));
    }

    // The start point, with the true Coulomb sign.
    let evaluation = o.evaluate(&o.start, &EvaluationRequest { parallel: true, ..EvaluationRequest::values() });
    lines.push(format!("start point ({m} samples per period, true Coulomb sign):"));
    lines.push(format!(
        "  objective {} {} (mean thrust {} N, mean power {} W, mean positive power {} W)",
        sig(evaluation.objective, 7),
        o.objective.unit(),
        sig(evaluation.mean_thrust_n, 7),
        sig(evaluation.mean_power_w, 7),
        sig(evaluation.mean_positive_power_w, 7)
    ));
    let reports = worst_by_kind(o, &o.start, &evaluation, m);
    let worst = reports.iter().max_by(|a, b| a.worst_margin.total_cmp(&b.worst_margin));
    match worst {
        None => lines.push("  no constraints: feasible".to_string()),
        Some(w) => {
            let verdict = if all_within_tolerance(&evaluation.constraints) { "feasible" } else { "infeasible" };
            lines.push(format!(
                "  worst constraint margin: {} c = {} ({}) → {verdict}",
                w.kind.name(),
                num(w.worst_margin),
                location(w, o.limits.uncertainty.as_ref())
            ));
            lines.extend(constraint_table(&reports, o.limits.uncertainty.as_ref(), "  "));
        }
    }
}
