//! What fits: sizes taken from a file (rays, harmonics, samples per period) are refused before
//! anything is allocated when the work they imply needs more memory than the machine has free.
//! Bounds come from the estimate and the machine, not from fixed caps.
//!
//! Estimates, in bytes (8 per number):
//! - a fin of N rays: its dense ray Jacobians `2N²` per workspace, plus per-ray and per-unit
//!   buffers;
//! - one period evaluation with derivatives at M samples, P variables and R rows per sample,
//!   each row touching at most W variables (a Fourier fin: three rays' coefficients; the other
//!   families: all P): the rows and their sparse gradients `M·R·(1 + 2W)` (a value and a column
//!   index per derivative), held about four times over (the per-sample buffers, the Jacobian, a
//!   solver's copy and its subproblem), plus the per-sample objective terms `2·M·P`.

/// Bytes of memory available to this process: `MemAvailable` of `/proc/meminfo`, else 8 GiB.
pub fn available_bytes() -> f64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib * 1024.0)
        })
        .unwrap_or(8.0 * 1024.0 * 1024.0 * 1024.0)
}

/// `bytes` as `12.3 GB` (decimal units).
pub fn human(bytes: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut value = bytes;
    let mut unit = 0;
    while value >= 1000.0 && unit + 1 < units.len() {
        value /= 1000.0;
        unit += 1;
    }
    if !value.is_finite() {
        "more than can be counted".into()
    } else if value >= 1000.0 {
        format!("{bytes:.1e} B")
    } else {
        format!("{value:.1} {}", units[unit])
    }
}

/// Bytes a fin of `ray_count` rays needs (its buffers and one dense Jacobian workspace).
pub fn fin_bytes(ray_count: usize) -> f64 {
    let n = ray_count as f64;
    8.0 * (2.0 * n * n + 64.0 * n)
}

/// Bytes one period evaluation with derivatives needs (see the module docs), rows touching at
/// most `row_width` of the `variables`.
/// (Sizes as floating point, so sizes read from a file cannot overflow here.)
pub fn evaluation_bytes(samples_per_period: f64, rows_per_sample: f64, row_width: f64, variables: f64) -> f64 {
    let width = row_width.min(variables);
    8.0 * (4.0 * samples_per_period * rows_per_sample.max(1.0) * (1.0 + 2.0 * width)
        + 2.0 * samples_per_period * variables)
}

/// Refuses `bytes` beyond what is available: the reason names what needs it and both figures.
pub fn check_fits(bytes: f64, what: &str) -> Result<(), String> {
    let available = available_bytes();
    if bytes <= available {
        Ok(())
    } else {
        Err(format!("{what} needs about {} of memory, more than the {} available", human(bytes), human(available)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_grow_as_stated_and_huge_sizes_are_refused() {
        assert_eq!(fin_bytes(2), 8.0 * (8.0 + 128.0));
        assert_eq!(evaluation_bytes(64.0, 10.0, 3.0, 3.0), 8.0 * (4.0 * 64.0 * 10.0 * 7.0 + 2.0 * 64.0 * 3.0));
        // A 256-ray Fourier fin (K = 3: rows touch 18 of 1,536 variables) fits in well under 1 GB.
        let rows = 2.0 * (3.0 * 256.0 - 1.0);
        assert!(evaluation_bytes(64.0, rows, 18.0, 1536.0) < 0.2e9);
        assert!(check_fits(fin_bytes(8), "a fin").is_ok());
        let error = check_fits(fin_bytes(usize::MAX), "a fin of 2^64 rays").unwrap_err();
        assert!(error.contains("a fin of 2^64 rays needs about") && error.contains("available"), "{error}");
        assert_eq!(human(1.5e9), "1.5 GB");
        assert_eq!(human(2.5e30), "2.5e30 B");
        assert!(available_bytes() > 0.0);
    }
}
