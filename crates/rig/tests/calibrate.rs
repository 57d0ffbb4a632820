//! `calibrate`: coefficients and lags recovered from series the model made (exactly, and with
//! white noise inside their 95 % intervals), friction from a rig log's torques, the CFD targets,
//! disagreeing sources, and bad data named by file, line and column.

use finopt_model::{Fin, FinOutput, FinParams, FinState};
use finopt_problems::Problem;
use finopt_problems::gait::Gait;
use finopt_rig::calibrate::{
    CalibrateError, CalibrationSettings, Coefficient, DataFile, Lag, calibrate, calibrated_problem_text,
};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

fn data_path(name: &str) -> String {
    format!("{}/../../data/cfd/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn openfoam_problem() -> Problem {
    Problem::from_path(data_path("cfd_openfoam_phi0.toml")).unwrap()
}

fn file(name: &str, text: String) -> DataFile {
    DataFile { name: name.to_string(), text }
}

fn data_file(name: &str) -> DataFile {
    file(name, std::fs::read_to_string(data_path(name)).unwrap())
}

/// Heave, sway and surge of `fin` playing `gait` at `t − lag`, by the fin's own inverse
/// dynamics, as a force-series CSV (with `noise(k, j)` added to series k at sample j).
fn force_series(fin: &Fin, gait: &Gait, times: &[f64], lag: f64, mut noise: impl FnMut(usize, usize) -> f64) -> String {
    let n = fin.ray_count();
    let mut scratch = gait.scratch();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut out = FinOutput::new(n);
    let mut text = String::from("time_s,Fx_heave_N,Fy_sway_N,Fz_surge_N\n");
    for (j, t) in times.iter().enumerate() {
        gait.motion_at(t - lag, &mut scratch, &mut q, &mut qd, &mut qdd);
        fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
        let f: Vec<f64> = (0..3).map(|k| out.force_n[k] + noise(k, j)).collect();
        text.push_str(&format!("{t},{},{},{}\n", f[0], f[1], f[2]));
    }
    text
}

fn with_coefficients(params: &FinParams, drag: f64, added_mass: f64) -> Fin {
    let mut params = params.clone();
    params.fluid.drag_coefficient = drag;
    params.fluid.added_mass_coefficient = added_mass;
    Fin::new(params).unwrap()
}

/// A traveling wave at φ0 = 40° (all three forces move), 1 Hz, 30°.
fn wave(problem: &Problem) -> Gait {
    Gait::traveling_sine(problem.ray_count(), 30.0, 40.0, 1.0).unwrap()
}

fn times(count: usize, start: f64, step: f64) -> Vec<f64> {
    (0..count).map(|j| start + j as f64 * step).collect()
}

#[test]
fn recovers_the_coefficients_and_the_lag_of_a_series_the_model_made() {
    let problem = openfoam_problem();
    let gait = wave(&problem);
    let truth = with_coefficients(&problem.fin, 3.1, 0.7);
    let text = force_series(&truth, &gait, &times(200, 2.0, 0.005), 0.012, |_, _| 0.0);
    let settings = CalibrationSettings::default();
    let calibration = calibrate(&problem, &[file("synthetic.csv", text)], Some(&gait), &settings).unwrap();
    let report = &calibration.report;
    assert!((report.value("drag_coefficient").unwrap() - 3.1).abs() < 1e-5, "{report:?}");
    assert!((report.value("added_mass_coefficient").unwrap() - 0.7).abs() < 1e-5, "{report:?}");
    let dataset = &report.datasets[0];
    assert!((dataset.lag_s.unwrap() - 0.012).abs() < 1e-6, "lag {:?}", dataset.lag_s);
    for series in &dataset.series {
        assert!(series.after.nrmse_percent < 0.05, "{series:?}");
        assert!((series.after.best_lag_s.unwrap() - 0.012).abs() < 1e-5, "{series:?}");
    }
    assert!(report.consistent());
    assert_eq!(calibration.fin.fluid.drag_coefficient, report.value("drag_coefficient").unwrap());
}

/// With white noise of known σ the 95 % intervals hold the truth about 19 times in 20 (seeded, so
/// deterministic): at least 17 of 20 here, and the standard errors scale with σ.
#[test]
fn intervals_hold_the_truth_under_white_noise() {
    let problem = openfoam_problem();
    let gait = wave(&problem);
    let truth = with_coefficients(&problem.fin, 2.5, 1.2);
    let settings = CalibrationSettings { lag: Lag::Fixed(0.0), ..CalibrationSettings::default() };
    let (mut covered, mut errors) = ([0; 2], Vec::new());
    for seed in 0..20 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let normal = Normal::new(0.0, 0.05).unwrap();
        let text = force_series(&truth, &gait, &times(200, 0.0, 0.005), 0.0, |_, _| normal.sample(&mut rng));
        let calibration = calibrate(&problem, &[file("noisy.csv", text)], Some(&gait), &settings).unwrap();
        for (k, truth) in [2.5, 1.2].into_iter().enumerate() {
            let c = &calibration.report.coefficients[k];
            let [lo, hi] = c.interval_95.unwrap();
            covered[k] += usize::from(lo <= truth && truth <= hi);
            errors.push(c.standard_error.unwrap());
        }
    }
    assert!(covered.iter().all(|&c| c >= 17), "covered {covered:?} of 20");
    // Twice the noise, twice the standard error.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let normal = Normal::new(0.0, 0.1).unwrap();
    let text = force_series(&truth, &gait, &times(200, 0.0, 0.005), 0.0, |_, _| normal.sample(&mut rng));
    let loud = calibrate(&problem, &[file("noisy.csv", text)], Some(&gait), &settings).unwrap();
    let ratio = loud.report.coefficients[0].standard_error.unwrap() / errors[0];
    assert!((ratio - 2.0).abs() < 0.05, "standard error ratio {ratio}");
}

/// A rig log at 200 Hz whose torques the model made with b = 0.035 N m s/rad and
/// k_c = 0.004 N m: the filtered replay recovers both (the derivatives of the filtered angles
/// are not exact: b to 1 %, the small k_c, a few per cent of the torques, to 5 %); from its
/// thrust alone friction is not determined.
#[test]
fn friction_comes_from_a_logs_torques_and_not_from_its_thrust() {
    let problem = openfoam_problem();
    let gait = wave(&problem);
    let mut params = problem.fin.clone();
    for ray in &mut params.rays {
        ray.viscous_friction_nm_s_rad = 0.035;
        ray.coulomb_friction_nm = 0.004;
    }
    let truth = Fin::new(params).unwrap();
    let n = problem.ray_count();
    let mut scratch = gait.scratch();
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut out = FinOutput::new(n);
    let mut log = String::from("t_s,q1_rad,q2_rad,Fz_N,tau1_Nm,tau2_Nm\n");
    for t in times(1200, 0.0, 0.005) {
        gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
        truth.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
        log.push_str(&format!("{t},{},{},{},{},{}\n", q[0], q[1], out.force_n[2], out.torque_nm[0], out.torque_nm[1]));
    }
    let settings = CalibrationSettings {
        fit: vec![Coefficient::ViscousFriction, Coefficient::CoulombFriction],
        lag: Lag::Fixed(0.0),
        ..CalibrationSettings::default()
    };
    let calibration = calibrate(&problem, &[file("rig.csv", log.clone())], None, &settings).unwrap();
    let b = calibration.report.value("viscous_friction_nm_s_rad").unwrap();
    let kc = calibration.report.value("coulomb_friction_nm").unwrap();
    assert!((b / 0.035 - 1.0).abs() < 0.01 && (kc / 0.004 - 1.0).abs() < 0.05, "b = {b}, k_c = {kc}");
    assert!(calibration.fin.rays.iter().all(|r| r.viscous_friction_nm_s_rad == b));
    let thrust_only: String =
        log.lines().map(|l| l.split(',').take(4).collect::<Vec<_>>().join(",")).collect::<Vec<_>>().join("\n");
    let err = calibrate(&problem, &[file("rig.csv", thrust_only)], None, &settings).unwrap_err();
    assert!(
        matches!(&err, CalibrateError::RankDeficient { reason } if reason.contains("viscous_friction_nm_s_rad") && reason.contains("torques")),
        "{err}"
    );
}

/// The OpenFOAM run with (C_n, C_a) fitted: heave NRMSE ≤ 13 %, sway ≤ 9 %, lags within 20 ms.
#[test]
fn the_openfoam_run_meets_its_targets() {
    let problem = openfoam_problem();
    let calibration =
        calibrate(&problem, &[data_file("openfoam_two_ray_phi0.csv")], None, &CalibrationSettings::default()).unwrap();
    let report = &calibration.report;
    let dataset = &report.datasets[0];
    assert!(dataset.lag_s.unwrap().abs() <= 0.020, "lag {:?}", dataset.lag_s);
    let series = |name: &str| dataset.series.iter().find(|s| s.column == name).unwrap();
    let (heave, sway, surge) = (series("Fx_heave_N"), series("Fy_sway_N"), series("Fz_surge_N"));
    assert!(heave.after.nrmse_percent <= 13.0 && heave.before.nrmse_percent > heave.after.nrmse_percent, "{heave:?}");
    assert!(sway.after.nrmse_percent <= 9.0 && sway.before.nrmse_percent > sway.after.nrmse_percent, "{sway:?}");
    for s in [heave, sway] {
        assert!(s.after.best_lag_s.unwrap().abs() <= 0.020, "{s:?}");
        assert!(s.after.correlation.unwrap() > 0.94, "{s:?}");
    }
    // The model has no surge force for a flapping plate: that series is reported, not fitted.
    assert!(!surge.fitted && surge.after.mean_model == 0.0, "{surge:?}");
    let c_n = report.value("drag_coefficient").unwrap();
    let c_a = report.value("added_mass_coefficient").unwrap();
    assert!((3.5..5.0).contains(&c_n) && (0.9..1.4).contains(&c_a), "C_n = {c_n}, C_a = {c_a}");
    for c in &report.coefficients {
        let [lo, hi] = c.interval_95.unwrap();
        assert!(lo < c.value && c.value < hi && hi - lo < 0.2 * c.value, "{c:?}");
    }
}

/// The COMSOL mean thrust alone gives C_n exactly (one equation); with the OpenFOAM run the two
/// sources disagree and calibrate says so instead of writing their average.
#[test]
fn the_two_cfd_sources_disagree_and_the_calibration_says_so() {
    let comsol = Problem::from_path(data_path("cfd_comsol_phi30.toml")).unwrap();
    let settings = CalibrationSettings { fit: vec![Coefficient::Drag], ..CalibrationSettings::default() };
    let calibration = calibrate(&comsol, &[data_file("comsol_two_ray_mean_thrust.csv")], None, &settings).unwrap();
    let c_n = calibration.report.value("drag_coefficient").unwrap();
    assert_eq!(calibration.report.coefficients[0].interval_95, None, "no residual for an interval");
    // The model's mean thrust at that C_n is the measured one: check by a separate simulation.
    let fin = Fin::new(calibration.fin.clone()).unwrap();
    let gait = Gait::traveling_sine(2, 30.0, 30.0, 1.0).unwrap();
    let mut scratch = gait.scratch();
    let (mut q, mut qd, mut qdd) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
    let mut out = FinOutput::new(2);
    let m = 4096;
    let mean = (0..m)
        .map(|j| {
            gait.motion_at(j as f64 / m as f64, &mut scratch, &mut q, &mut qd, &mut qdd);
            fin.inverse_dynamics(&FinState::clamped(&q, &qd, &qdd), &mut out);
            out.force_n[2]
        })
        .sum::<f64>()
        / m as f64;
    assert!((mean - 0.252460).abs() < 1e-6, "mean thrust {mean} at C_n = {c_n}");
    assert!((1.5..3.0).contains(&c_n), "{c_n}");

    let both = [data_file("openfoam_two_ray_phi0.csv"), data_file("comsol_two_ray_mean_thrust.csv")];
    let joint = calibrate(&openfoam_problem(), &both, None, &CalibrationSettings::default()).unwrap();
    assert!(!joint.report.consistent());
    let line = &joint.report.disagreements[0];
    assert!(line.starts_with("drag_coefficient: ") && line.contains("disagree"), "{line}");
    let text = std::fs::read_to_string(data_path("cfd_openfoam_phi0.toml")).unwrap();
    assert!(calibrated_problem_text(&text, &joint.report).is_err(), "nothing to write");
}

#[test]
fn the_calibrated_file_keeps_its_comments_and_reads_back() {
    let problem = openfoam_problem();
    let text = std::fs::read_to_string(data_path("cfd_openfoam_phi0.toml")).unwrap();
    let calibration =
        calibrate(&problem, &[data_file("openfoam_two_ray_phi0.csv")], None, &CalibrationSettings::default()).unwrap();
    let written = calibrated_problem_text(&text, &calibration.report).unwrap();
    assert!(written.starts_with("# Two-ray fin of the peer CFD runs"), "{written}");
    assert!(written.contains("\n[uncertainty]\ndrag_coefficient = ["), "{written}");
    let back = Problem::from_toml_str(&written, "calibrated.toml", "calibrated").unwrap();
    assert_eq!(back.fin, calibration.fin);
    // The 95 % intervals are the box the torque limits hold over.
    let intervals = back.limits.uncertainty.as_ref().expect("[uncertainty]").intervals().to_vec();
    assert_eq!(intervals.len(), calibration.report.coefficients.len());
    for (interval, fitted) in intervals.iter().zip(&calibration.report.coefficients) {
        assert_eq!(interval.coefficient.key(), fitted.key);
        assert_eq!([interval.low, interval.high], fitted.interval_95.unwrap());
    }
    // Friction set on every ray of a [[rays]] list.
    let rays = text.replace(
        "[ray]\nmass_kg = 0.01\nlength_m = 0.12\ninertia_kg_m2 = 7.2e-05\nviscous_friction_nm_s_rad = 0.02\ncoulomb_friction_nm = 0.001\n",
        &"[[rays]]\nmass_kg = 0.01\nlength_m = 0.12\ninertia_kg_m2 = 7.2e-05\nviscous_friction_nm_s_rad = 0.02\ncoulomb_friction_nm = 0.001\n".repeat(2),
    );
    assert!(rays.contains("[[rays]]"));
    let mut report = calibration.report.clone();
    report.coefficients[0].key = "viscous_friction_nm_s_rad";
    report.coefficients[0].table = "ray";
    let written = calibrated_problem_text(&rays, &report).unwrap();
    let back = Problem::from_toml_str(&written, "calibrated.toml", "calibrated").unwrap();
    assert!(back.fin.rays.iter().all(|r| r.viscous_friction_nm_s_rad == report.coefficients[0].value));
}

#[test]
fn bad_data_is_named_by_file_line_and_column() {
    let problem = openfoam_problem();
    let settings = CalibrationSettings::default();
    let good = std::fs::read_to_string(data_path("openfoam_two_ray_phi0.csv")).unwrap();
    let lines: Vec<&str> = good.lines().collect();
    let err = |text: String| calibrate(&problem, &[file("bad.csv", text)], None, &settings).unwrap_err().to_string();
    // NaN on line 5 (the header is line 1).
    let mut nan = lines.clone();
    let broken = nan[4].replacen(&nan[4].split(',').nth(1).unwrap().to_string(), "NaN", 1);
    nan[4] = &broken;
    let e = err(nan.join("\n"));
    assert_eq!(e, "bad.csv: line 5, column `Fx_heave_N`: NaN");
    // Time going back on line 7.
    let mut back = lines.clone();
    back.swap(5, 6);
    let e = err(back.join("\n"));
    assert!(e.starts_with("bad.csv: line 7, column `time_s`: time is not increasing"), "{e}");
    // Too few samples.
    let e = err(lines[..4].join("\n"));
    assert!(e.contains("too few samples: 3"), "{e}");
    // Not a dataset.
    let e = err("a,b\n1,2\n".into());
    assert!(e.starts_with("bad.csv: line 1 (header): not a dataset calibrate reads"), "{e}");
    // Signs flipped: the least-squares C_n is negative, refused.
    let flipped: String = std::iter::once(lines[0].to_string())
        .chain(lines[1..].iter().map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            format!("{},{},{},{}", f[0], -f[1], -f[2], -f[3])
        }))
        .collect::<Vec<_>>()
        .join("\n");
    let e = err(flipped);
    assert!(e.contains("fitted -") && e.contains("nothing written"), "{e}");
    // A coefficient the data do not move.
    let friction = CalibrationSettings { fit: vec![Coefficient::CoulombFriction], ..CalibrationSettings::default() };
    let e = calibrate(&problem, &[file("of.csv", good.clone())], None, &friction).unwrap_err().to_string();
    assert!(e.contains("coulomb_friction_nm: forces do not depend on it"), "{e}");
    // Settings.
    assert!(
        finopt_rig::calibrate::parse_fit_list("drag_coefficient,drag")
            .unwrap_err()
            .to_string()
            .contains("unknown coefficient `drag`")
    );
    assert!(Lag::parse("soon").unwrap_err().to_string().starts_with("--lag: "));
    assert!(Lag::parse("NaN").is_err() && Lag::parse("1e9").is_err());
}
