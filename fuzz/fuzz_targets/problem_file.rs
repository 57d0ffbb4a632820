//! The problem loader on arbitrary bytes: `Ok` or an error of one line, never a panic or an
//! allocation abort; an accepted fin holds only finite values.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match finopt_problems::Problem::from_toml_str(text, "<fuzz>", "fuzz") {
        Ok(problem) => {
            assert!(problem.fin.membranes.iter().all(|m| m.spacing_m.is_finite() && m.spacing_m > 0.0));
            assert!(problem.fin.rays.iter().all(|r| r.length_m.is_finite()));
        }
        Err(error) => assert!(!error.to_string().contains('\n')),
    }
});
