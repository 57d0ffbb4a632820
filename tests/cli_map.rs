//! End-to-end tests of `finopt map`: the files it writes chain into `evaluate`, and bad input is
//! refused with one line and nothing written.

mod common;
use common::{
    assert_keys, assert_untouched, column, finopt_err, finopt_ok, listing, number, path, problem, read_csv, read_json,
};

#[test]
fn a_map_writes_its_points_and_each_gait_evaluates_to_its_demand() {
    let dir = tempfile::tempdir().unwrap();
    let (json, csv, svg) = (path(dir.path(), "m.json"), path(dir.path(), "m.csv"), path(dir.path(), "m.svg"));
    let problem = problem("two_ray_torque_limited");
    let stdout = finopt_ok(&["map", &problem, "--points", "5", "--out", &json, "--csv", &csv, "--plot", &svg]);
    assert!(stdout.contains("map of two_ray_torque_limited") && stdout.contains("wrote"), "{stdout}");
    let map = read_json(&json);
    assert_keys(
        &map,
        "problem problem_file solver minimize limits thrust_band_N reversible_phases forward reverse points branch_switches statistics provenance",
    );
    assert_eq!(map["minimize"], "mean-positive-power");
    let points = map["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    assert_keys(
        &points[0],
        "demand_N gait mean_thrust_N mean_power_W mean_positive_power_W peak_torque_Nm worst_margin status feasible variables",
    );
    let (header, rows) = read_csv(&csv);
    assert_eq!(rows.len(), 5);
    for (k, point) in points.iter().enumerate() {
        assert_eq!(rows[k][column(&header, "demand_N")], number(&point["demand_N"]));
        // Each point's gait, written alone, is a gait file `evaluate` reads: its thrust is the
        // demand and it holds the limits.
        let gait = common::write_json(dir.path(), &format!("g{k}.json"), &point["gait"]);
        let out = path(dir.path(), &format!("e{k}.json"));
        finopt_ok(&["evaluate", &problem, "--gait", &gait, "--json", &out]);
        let evaluated = read_json(&out);
        let demand = number(&point["demand_N"]);
        let thrust = number(&evaluated["mean_thrust_N"]);
        // Within the band (and the feasibility tolerance of a row, 1e-7 of the map's scale).
        let band = number(&map["thrust_band_N"]);
        assert!((thrust - demand).abs() <= 1.1 * band * (1.0 + 1e-9), "{thrust} vs {demand} (band {band} N)");
        assert_eq!(evaluated["feasible"], true, "point {k}");
    }
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
}

#[test]
fn bad_map_input_is_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = path(dir.path(), "m.json");
    let problem = problem("two_ray_torque_limited");
    let before = listing(dir.path());
    for (args, expected) in [
        (vec!["--points", "1"], "--points: must be from 2 to 1001 (got 1)"),
        (vec!["--thrust-n", "0.5,0.1"], "--thrust-n: the first end must be below the second"),
        (vec!["--thrust-n", "0,nan"], "--thrust-n"),
        (vec!["--thrust-n", "1,2,3"], "--thrust-n: expected two numbers FROM,TO (got 3)"),
        (vec!["--thrust-fraction", "-2,1"], "--thrust-fraction: must lie in [-1, 1]"),
        (vec!["--thrust-n", "-5,5"], "--thrust-n: [-5, 5] N is outside what the fin can push"),
    ] {
        let mut all = vec!["map", problem.as_str(), "--out", out.as_str()];
        all.extend(args);
        let stderr = finopt_err(&all);
        assert!(stderr.contains(expected), "{all:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert_untouched(dir.path(), &before);
    }
    let stderr = finopt_err(&["map", &common::problem("two_ray_paper"), "--out", &out]);
    assert!(stderr.contains("has no [optimize] section"), "{stderr}");
    assert_untouched(dir.path(), &before);
}
