//! The range checks of settings, written once: each returns [`SolverError::InvalidSetting`]
//! naming the setting, with the reason in the words every settings type uses.

use crate::SolverError;

/// The error for `setting`, with `reason`.
pub(crate) fn invalid(setting: &str, reason: impl Into<String>) -> SolverError {
    SolverError::InvalidSetting { setting: setting.into(), reason: reason.into() }
}

/// A count that must be at least 1.
pub(crate) fn at_least_one(setting: &str, value: usize) -> Result<(), SolverError> {
    if value == 0 { Err(invalid(setting, "must be ≥ 1")) } else { Ok(()) }
}

/// Bytes kept per run, start or repeat (its point, report and verification, generously): a
/// count of them is refused when `count` × this exceeds the memory available.
pub(crate) const RUN_RECORD_BYTES: f64 = 4096.0;

/// A count of runs whose records must fit in the memory available (the reason gives both figures).
pub(crate) fn fits_in_memory(setting: &str, count: usize, what: &str) -> Result<(), SolverError> {
    finopt_problems::memory::check_fits(count as f64 * RUN_RECORD_BYTES, &format!("{count} {what}"))
        .map_err(|reason| invalid(setting, reason))
}

/// A finite number above `bound`.
pub(crate) fn finite_above(setting: &str, value: f64, bound: f64) -> Result<(), SolverError> {
    if value.is_finite() && value > bound {
        Ok(())
    } else {
        Err(invalid(setting, format!("must be a finite number > {bound} (got {value})")))
    }
}

/// A finite number above 0.
pub(crate) fn positive(setting: &str, value: f64) -> Result<(), SolverError> {
    finite_above(setting, value, 0.0)
}

/// A finite number of at least 0.
pub(crate) fn non_negative(setting: &str, value: f64) -> Result<(), SolverError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(setting, format!("must be a finite number ≥ 0 (got {value})")))
    }
}

/// One end of an interval: the bound and whether it belongs to the interval.
#[derive(Clone, Copy)]
pub(crate) enum End {
    /// The bound itself is allowed: `[` or `]`.
    Closed(f64),
    /// Only values strictly inside: `(` or `)`.
    Open(f64),
}

/// A number in the interval from `lower` to `upper` (NaN is in none).
pub(crate) fn within(setting: &str, value: f64, lower: End, upper: End) -> Result<(), SolverError> {
    let (above, left) = match lower {
        End::Closed(l) => (value >= l, format!("[{l}")),
        End::Open(l) => (value > l, format!("({l}")),
    };
    let (below, right) = match upper {
        End::Closed(u) => (value <= u, format!("{u}]")),
        End::Open(u) => (value < u, format!("{u})")),
    };
    if above && below { Ok(()) } else { Err(invalid(setting, format!("must be in {left}, {right} (got {value})"))) }
}
