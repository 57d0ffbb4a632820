//! Property tests of the four parsers that read user files: the problem loader, the gait JSON,
//! the replay log and the study file (with its base problem). Random and mutated inputs (bytes replaced, inserted, deleted; lines
//! duplicated; numbers swapped for extreme ones) must give `Ok` or an error whose message is
//! one short line, never a panic; what is accepted holds only finite values. A fixed case count
//! bounds the time (the cargo-fuzz targets in fuzz/ run the same parsers without a bound).

use finopt_problems::Problem;
use finopt_problems::gait::Gait;
use finopt_rig::replay::{DEFAULT_SAMPLING_TOLERANCE, parse_log};
use proptest::prelude::*;

mod common;

/// Numbers that have broken parsers and models: extremes, non-finite spellings, huge counts.
const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "100000000000",
    "1e300",
    "\"2\"",
    "[]",
    "{}",
    "true",
    "1000000000",
];

/// One edit of a text: replace, insert or delete a byte, duplicate a line, or put an extreme
/// number in place of a number.
#[derive(Clone, Debug)]
enum Edit {
    Replace(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    DuplicateLine(usize),
    Extreme(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Replace(at, byte)),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Insert(at, byte)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::DuplicateLine),
        (any::<usize>(), 0..EXTREMES.len()).prop_map(|(at, k)| Edit::Extreme(at, k)),
    ]
}

/// `text` with `edits` applied, as bytes (possibly invalid UTF-8).
fn mutate(text: &str, edits: &[Edit]) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for edit in edits {
        let len = bytes.len().max(1);
        match *edit {
            Edit::Replace(at, byte) if !bytes.is_empty() => bytes[at % len] = byte,
            Edit::Insert(at, byte) => bytes.insert(at % (bytes.len() + 1), byte),
            Edit::Delete(at) if !bytes.is_empty() => {
                bytes.remove(at % len);
            }
            Edit::DuplicateLine(at) => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let k = at % lines.len();
                    let mut out: Vec<&str> = lines[..=k].to_vec();
                    out.extend(&lines[k..]);
                    bytes = out.join("\n").into_bytes();
                }
            }
            Edit::Extreme(at, k) => {
                // Replace the number that starts at or after `at` (if any) with an extreme one.
                let start = (at % len..bytes.len()).find(|&i| bytes[i].is_ascii_digit());
                if let Some(start) = start {
                    let end = (start..bytes.len())
                        .find(|&i| !(bytes[i].is_ascii_digit() || matches!(bytes[i], b'.' | b'e' | b'-')))
                        .unwrap_or(bytes.len());
                    bytes.splice(start..end, EXTREMES[k].bytes());
                }
            }
            _ => {}
        }
    }
    bytes
}

/// An error message must be one line of bounded length.
fn check_message(message: &str) -> Result<(), TestCaseError> {
    prop_assert!(!message.contains('\n'), "one line: {message}");
    prop_assert!(message.len() < 2000, "short: {} bytes", message.len());
    Ok(())
}

const GAIT: &str = r#"{"family": "fourier", "ray_count": 2, "harmonics": 1, "offset": true, "frequency_hz": 1.5,
 "parameters": {"ray1.offset_deg": 1, "ray1.a1_deg": 20, "ray1.b1_deg": 0, "ray2.offset_deg": 0, "ray2.a1_deg": 10, "ray2.b1_deg": 5}}"#;

const LOG: &str = "t_s,q1_deg,q2_deg,Fz_N,current_A\n0,0,0,0.1,1\n0.01,1,0.5,0.2,1\n0.02,2,1,0.1,1\n0.03,1,2,0.3,1\n";

fn config() -> ProptestConfig {
    ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_problem_files_load_or_fail_cleanly(edits in proptest::collection::vec(edit(), 1..4)) {
        let text = std::fs::read_to_string(common::problem("two_ray_efficiency")).unwrap();
        let bytes = mutate(&text, &edits);
        let Ok(text) = String::from_utf8(bytes) else { return Ok(()) };
        match Problem::from_toml_str(&text, "<fuzz>", "fuzz") {
            Ok(problem) => {
                let fin = &problem.fin;
                prop_assert!(fin.rays.iter().all(|r| r.mass_kg.is_finite() && r.length_m.is_finite()));
                prop_assert!(fin.membranes.iter().all(|m| m.spacing_m.is_finite() && m.spacing_m > 0.0));
                prop_assert!(fin.fluid.density_kg_m3.is_finite() && fin.gravity_m_s2.is_finite());
            }
            Err(error) => check_message(&error.to_string())?,
        }
    }

    #[test]
    fn mutated_gait_documents_parse_or_fail_cleanly(edits in proptest::collection::vec(edit(), 1..4)) {
        let Ok(text) = String::from_utf8(mutate(GAIT, &edits)) else { return Ok(()) };
        match Gait::from_json_str(&text) {
            Ok(gait) => {
                prop_assert!(gait.frequency_hz.is_finite() && gait.frequency_hz > 0.0);
                prop_assert!(gait.parameters.iter().all(|p| p.is_finite()));
            }
            Err(error) => check_message(&error.to_string())?,
        }
    }

    #[test]
    fn mutated_logs_parse_or_fail_cleanly(edits in proptest::collection::vec(edit(), 1..4)) {
        let Ok(text) = String::from_utf8(mutate(LOG, &edits)) else { return Ok(()) };
        match parse_log(&text, DEFAULT_SAMPLING_TOLERANCE) {
            Ok(run) => {
                prop_assert!(run.time_s.iter().all(|t| t.is_finite()));
                prop_assert!(run.angles_rad.iter().flatten().all(|q| q.is_finite()));
            }
            Err(error) => check_message(&error.to_string())?,
        }
    }

    #[test]
    fn mutated_study_files_load_or_fail_cleanly(edits in proptest::collection::vec(edit(), 1..4)) {
        let studies = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/studies");
        let text = std::fs::read_to_string(studies.join("rays_spacing.toml")).unwrap();
        let Ok(text) = String::from_utf8(mutate(&text, &edits)) else { return Ok(()) };
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(studies.join("fin_2hz.toml"), dir.path().join("fin_2hz.toml")).unwrap();
        let file = dir.path().join("study.toml");
        std::fs::write(&file, &text).unwrap();
        match finopt_study::Study::load(&file) {
            Ok(study) => {
                prop_assert!(!study.cells.is_empty());
                for cell in study.cells.iter().take(3) {
                    let problem = study.problem_of(cell).unwrap();
                    prop_assert!(problem.limits.torque_nm.iter().flatten().all(|t| t.is_finite() && *t > 0.0));
                }
            }
            Err(error) => check_message(&error.to_string())?,
        }
    }

    #[test]
    fn random_text_never_panics_a_parser(text in "\\PC{0,200}") {
        if let Err(error) = Problem::from_toml_str(&text, "<fuzz>", "fuzz") {
            check_message(&error.to_string())?;
        }
        if let Err(error) = Gait::from_json_str(&text) {
            check_message(&error.to_string())?;
        }
        if let Err(error) = parse_log(&text, DEFAULT_SAMPLING_TOLERANCE) {
            check_message(&error.to_string())?;
        }
    }
}
