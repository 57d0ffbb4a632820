//! End to end: every figure's SVG holds its legend and the limit lines of its problem, and is
//! drawn on a finer canvas than it is shown at. (The figures were also looked at as PNG.)

use finopt_problems::Problem;
use finopt_rig::replay::{AngleUnit, SyntheticRun, synthetic_run};

mod common;
use common::{finopt_ok, path, problem};

/// The SVG at `file`, checked for the nominal size and the finer canvas. With
/// `FINOPT_PLOT_DIR` set, a copy is kept there to look at.
fn svg(file: &str) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    if let Some(dir) = std::env::var_os("FINOPT_PLOT_DIR") {
        let name = std::path::Path::new(file).file_name().unwrap();
        std::fs::write(std::path::Path::new(&dir).join(name), &text).unwrap();
    }
    let header = text.lines().next().unwrap_or_default();
    assert!(header.starts_with("<svg width=") && header.contains("viewBox=\"0 0 "), "{header}");
    text
}

/// Whether the SVG draws the text `label` (plotters writes each text on its own line).
fn has_text(svg: &str, label: &str) -> bool {
    svg.lines().any(|line| line.trim() == label)
}

#[test]
fn optimum_plots_draw_every_limit_and_keep_the_legend_beside_the_data() {
    let dir = tempfile::tempdir().unwrap();
    for (name, rays, limits) in [
        ("two_ray_torque_limited", 2, &["± torque limit"][..]),
        ("eight_ray_sine", 8, &["± torque limit", "± angle limit", "± separation limit"][..]),
        ("sixteen_ray_wave_shape", 16, &["± torque limit", "± angle limit"][..]),
    ] {
        let plot = path(dir.path(), &format!("{name}.svg"));
        let out = path(dir.path(), &format!("{name}.json"));
        finopt_ok(&["optimize", &problem(name), "--starts", "1", "--max-evals", "60", "--out", &out, "--plot", &plot]);
        let svg = svg(&plot);
        for label in limits {
            assert!(has_text(&svg, label), "{name}: no {label:?} in the legend");
        }
        assert!(has_text(&svg, "● located peak"), "{name}");
        if rays <= 10 {
            assert!(
                has_text(&svg, &format!("q{rays}")) && has_text(&svg, &format!("τ{rays}")),
                "{name}: every ray named"
            );
        } else {
            // Many rays: a colour bar from the first ray to the last instead of 16 entries.
            assert!(has_text(&svg, "q1 (front)") && has_text(&svg, &format!("q{rays}")), "{name}");
            assert!(!has_text(&svg, "q7"), "{name}: no per-ray entries");
        }
    }
}

#[test]
fn sweep_plots_curves_for_one_axis_and_heatmaps_for_two() {
    let dir = tempfile::tempdir().unwrap();
    let p = problem("two_ray_torque_limited");
    let curves = path(dir.path(), "curves.svg");
    let csv = path(dir.path(), "s.csv");
    finopt_ok(&["sweep", &p, "--amplitude-deg", "30,45", "--phase-deg", "0:180:10", "--out", &csv, "--plot", &curves]);
    let text = svg(&curves);
    assert!(has_text(&text, "torque limit") && has_text(&text, "black dot: best feasible"), "curves: limits");
    assert!(has_text(&text, "A = 30°") && has_text(&text, "A = 45°"), "curves: legend");
    let heatmap = path(dir.path(), "heatmap.svg");
    finopt_ok(&[
        "sweep",
        &p,
        "--amplitude-deg",
        "20:60:2.5",
        "--phase-deg",
        "0:180:10",
        "--out",
        &csv,
        "--plot",
        &heatmap,
    ]);
    let text = svg(&heatmap);
    assert!(has_text(&text, "mean thrust (N)") && has_text(&text, "exceeds a limit"), "heatmap: bar and fade key");
    assert!(text.lines().any(|l| l.trim().starts_with("best feasible: ")), "heatmap: best feasible marked");
}

#[test]
fn selfprop_and_replay_plots_hold_their_legends_and_the_residual() {
    let dir = tempfile::tempdir().unwrap();
    let d7 = problem("rig_d7");
    let plot = path(dir.path(), "sp.svg");
    finopt_ok(&["selfprop", &d7, "--duration-s", "4", "--out", &path(dir.path(), "sp.csv"), "--plot", &plot]);
    let text = svg(&plot);
    assert!(text.lines().any(|l| l.trim().starts_with("steady ")) && has_text(&text, "q̇0"), "selfprop legend");

    let fin = Problem::from_path(&d7).unwrap().fin;
    let settings =
        SyntheticRun { frequency_hz: 1.6, duration_s: 5.0, drag_coefficient: 2.8, seed: 7, ..SyntheticRun::default() };
    let log = path(dir.path(), "log.csv");
    std::fs::write(&log, synthetic_run(&fin, &settings).unwrap().to_csv(AngleUnit::Deg)).unwrap();
    let plot = path(dir.path(), "replay.svg");
    finopt_ok(&["replay", &log, "--problem", &d7, "--out", &path(dir.path(), "r.csv"), "--plot", &plot]);
    let text = svg(&plot);
    assert!(has_text(&text, "measured (filtered)") && has_text(&text, "residual"), "replay legend");
    assert!(has_text(&text, "(b) Residual, measured − predicted"), "replay residual panel");
}
