//! The gait JSON reader on arbitrary bytes: `Ok` or an error of one line naming a key, never a
//! panic; an accepted gait has a finite frequency and finite parameters.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match finopt_problems::gait::Gait::from_json_str(text) {
        Ok(gait) => {
            assert!(gait.frequency_hz.is_finite() && gait.frequency_hz > 0.0);
            assert!(gait.parameters.iter().all(|p| p.is_finite()));
        }
        Err(error) => assert!(!error.to_string().contains('\n')),
    }
});
