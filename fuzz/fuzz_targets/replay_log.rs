//! The replay log parser on arbitrary bytes: `Ok` or an error of one line, never a panic; an
//! accepted run holds only finite times and angles.
#![no_main]

use finopt_rig::replay::{DEFAULT_SAMPLING_TOLERANCE, parse_log};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match parse_log(text, DEFAULT_SAMPLING_TOLERANCE) {
        Ok(run) => {
            assert!(run.time_s.iter().all(|t| t.is_finite()));
            assert!(run.angles_rad.iter().flatten().all(|q| q.is_finite()));
        }
        Err(error) => assert!(!error.to_string().contains('\n')),
    }
});
