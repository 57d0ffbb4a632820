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

#[test]
fn a_schedule_played_from_a_map_delivers_its_demands_when_replayed() {
    let dir = tempfile::tempdir().unwrap();
    let problem = problem("two_ray_torque_limited");
    let map = path(dir.path(), "map.json");
    finopt_ok(&["map", &problem, "--points", "9", "--out", &map]);
    let demand = path(dir.path(), "demand.csv");
    // A hold, a step up, a ramp through zero to reverse, a hold.
    std::fs::write(&demand, "t_s,thrust_N\n0,0.3\n4,0.3\n4,0.8\n8,0.8\n10,-0.5\n14,-0.5\n").unwrap();
    let (table, svg) = (path(dir.path(), "table.csv"), path(dir.path(), "table.svg"));
    let stdout = finopt_ok(&[
        "export",
        "--map",
        &map,
        "--schedule",
        &demand,
        "--problem",
        &problem,
        "--out",
        &table,
        "--plot",
        &svg,
    ]);
    assert!(stdout.contains("limits checked at every instant"), "{stdout}");
    // Each change says when it settled: parse "<kind> at <start> s: ... settled (within 5 %) after <s> s".
    let settled: Vec<(f64, f64)> = stdout
        .lines()
        .filter_map(|line| {
            let start: f64 = line.split(" at ").nth(1)?.split(" s:").next()?.trim().parse().ok()?;
            let settle: f64 = line.split("after ").nth(1)?.trim_end_matches(" s").parse().ok()?;
            Some((start, settle))
        })
        .collect();
    assert_eq!(settled.len(), 4, "ramp in, step, ramp, ramp out: {stdout}");
    let (header, _) = read_csv(&table);
    assert_eq!(&header[header.len() - 2..], ["demand_N", "mean_thrust_N"]);
    // Replay the table's angles through the model (filtered and differentiated, not the table's
    // own rates): after each change has settled, the predicted thrust averaged over whole periods
    // of the 2 Hz gaits is the demand within 5 % of the change.
    let predicted = path(dir.path(), "pred.csv");
    finopt_ok(&["replay", &table, "--problem", &problem, "--out", &predicted]);
    let (replay_header, replayed) = read_csv(&predicted);
    let (t, fz) = (column(&replay_header, "t_s"), column(&replay_header, "Fz_predicted_N"));
    for (level, (start, settle), end, change) in
        [(0.3, settled[0], 4.0, 0.3), (0.8, settled[1], 8.0, 0.5), (-0.5, settled[2], 14.0, 1.3)]
    {
        let from = start + settle;
        let periods = ((end - from) / 0.5).floor();
        assert!(periods >= 1.0, "settled too late to check: {from} s");
        let window: Vec<f64> =
            replayed.iter().filter(|r| r[t] >= end - periods * 0.5 && r[t] < end).map(|r| r[fz]).collect();
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        assert!(
            (mean - level).abs() <= 0.05 * change,
            "over [{}, {end}) s the replay gives {mean} N for {level} N",
            end - periods * 0.5
        );
    }
    // The same as JSON: the levels, the changes as played and the columns.
    let json = path(dir.path(), "table.json");
    finopt_ok(&[
        "export",
        "--map",
        &map,
        "--schedule",
        &demand,
        "--problem",
        &problem,
        "--format",
        "json",
        "--out",
        &json,
    ]);
    let document = read_json(&json);
    assert_keys(
        &document,
        "problem rate_hz ramp_s transition_s demand levels transitions limits_checked columns provenance",
    );
    assert_eq!(document["levels"].as_array().unwrap().len(), 3);
    assert_eq!(document["transitions"].as_array().unwrap().len(), 4);
    assert_eq!(
        document["columns"]["mean_thrust_N"].as_array().unwrap().len(),
        document["rows"].as_u64().unwrap() as usize
    );
    // Bad schedules: one line, nothing written.
    let out = path(dir.path(), "bad.csv");
    for (text, expected) in [
        ("t_s,thrust_N\n", "has no rows"),
        ("t_s,thrust_N\n0,0.3\n2,5.0\n", "is outside the map"),
        ("t_s,thrust_N\n0,0.3\n2,0.3\n1,0.3\n", "row 3: t_s = 1 is before the row above"),
        ("t_s,thrust_N\n0,nan\n", "must be finite numbers"),
    ] {
        let bad = path(dir.path(), "bad_demand.csv");
        std::fs::write(&bad, text).unwrap();
        let before = listing(dir.path());
        let stderr = finopt_err(&["export", "--map", &map, "--schedule", &bad, "--problem", &problem, "--out", &out]);
        assert!(stderr.contains(expected), "{text:?}: {stderr}");
        assert_untouched(dir.path(), &before);
    }
    // A map made for another problem file is refused, as a result would be.
    let other = common::problem("two_ray_efficiency");
    let stderr = finopt_err(&["export", "--map", &map, "--schedule", &demand, "--problem", &other, "--out", &out]);
    assert!(stderr.contains("--problem"), "{stderr}");
}

/// A step between two eight-ray gaits that both hold the torque limit needed more torque while
/// blended than either alone, however long the blend (0.16 % over at 2 → 6 N): the gaits are
/// solved again with more headroom below the limits until a blend holds, and the table's torques
/// stay within the limit while its period-mean thrust reaches each demand.
#[test]
fn a_step_between_gaits_at_their_torque_limit_is_played_with_the_headroom_it_needs() {
    let dir = tempfile::tempdir().unwrap();
    let schedule = path(dir.path(), "demand.csv");
    std::fs::write(&schedule, "t_s,thrust_N\n0,2\n6,2\n6,6\n16,6\n").unwrap();
    let map = format!("{}/docs/maps/eight_ray_fourier.json", env!("CARGO_MANIFEST_DIR"));
    let table = path(dir.path(), "table.csv");
    let problem = problem("eight_ray_fourier");
    let report = finopt_ok(&["export", "--map", &map, "--schedule", &schedule, "--problem", &problem, "--out", &table]);
    assert!(report.contains("% below every limit"), "{report}");
    assert!(!report.contains(", 0.01 % below every limit"), "more than the first headroom was needed: {report}");
    let (header, rows) = read_csv(&table);
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let peak = (1..=8).map(|i| rows.iter().map(|r| r[column(&format!("tau{i}_Nm"))].abs()).fold(0.0, f64::max));
    assert!(peak.clone().all(|p| p <= 0.5), "torques within 0.5 N m: {:?}", peak.collect::<Vec<_>>());
    let (t, mean) = (column("t_s"), column("mean_thrust_N"));
    let at = |time: f64| rows.iter().find(|r| r[t] >= time).map(|r| r[mean]).unwrap();
    assert!((at(5.9) - 2.0).abs() < 0.05 * 2.0, "2 N held before the step: {}", at(5.9));
    assert!((at(15.9) - 6.0).abs() < 0.05 * 6.0, "6 N after it: {}", at(15.9));
}
