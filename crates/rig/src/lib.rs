//! finopt-rig: playing a fin motion through the model and reporting on it.
//!
//! - [`motion`]: one sample loop for every command, a motion closure `t ↦ (q, q̇, q̈)` played
//!   into the clamped inverse dynamics `τ = L + Γ + Φ` (eq. 17, surge joint fixed, q̇0 = 0), and
//!   the ramped gait `q = e g` with `q̇ = e'g + e ġ`, `q̈ = e''g + 2e'ġ + e g̈` (quintic smoothstep
//!   envelope `S(s) = 10s³ − 15s⁴ + 6s⁵`).
//! - [`gait_choice`]: which gait a run plays: a gait file, else the traveling sine
//!   `q_i = A sin(2πft − (i−1)φ0)` of the settings over the problem's `[gait]`, else the
//!   problem's default gait.
//! - [`simulation`]: the clamped inverse dynamics sampled over whole periods at
//!   `t_j = j/(M f)`, its means (rectangle rule) and peaks, and the `simulate` summary.
//! - [`sweep`]: the statistics of every traveling sine of a grid amplitude × frequency ×
//!   spacing × phase (paper figs. 4-6), in parallel.
//! - [`selfprop`]: the surge joint free (Section V), `M0 q̈0 = Fz − R`, integrated from rest.
//! - [`replay`]: a measured run filtered, differentiated and replayed through the model, with the
//!   least-squares drag coefficient `C_n = Σ m p / Σ p²` (thrust is linear in C_n, eq. 11).
//! - [`calibrate`]: coefficients fitted on data. At a fixed motion the outputs are affine in
//!   (C_n, C_a, b, k_c), `y = y(0) + A θ`, so the fit is weighted linear least squares (SVD),
//!   with standard errors `σ̂² (AᵀW²A)⁻¹` and Student-t 95 % intervals, per-dataset fits and lags.
//! - [`evaluation`]: the `evaluate` report of one gait: objective, means, peaks and each
//!   constraint kind's worst row `c ≤ 0` (scaled by its limit), and the `[optimize]` bounds.
//! - [`export`]: a servo joint table with C² ramps, exact rates, predicted torques and thrust,
//!   every row checked against the problem's limits.
//! - [`table`]: what exports are made of: the sampling settings, the joint table, its units and
//!   the servo encoding, and the export errors (shared by `export` and `limits`).
//! - [`limits`]: an export's whole ramped motion checked against the limits at every instant
//!   (located peaks between rows, Coulomb jumps, servo commands after rounding).

pub mod calibrate;
pub mod evaluation;
pub mod export;
pub mod gait_choice;
pub mod limits;
pub mod motion;
pub mod replay;
pub mod schedule;
pub mod selfprop;
pub mod simulation;
pub mod sweep;
pub mod table;

/// CSV text of a header and rows of cells, all of the header's length (the `csv` crate's
/// writer: comma-separated, `\n` after each record, a field quoted only where it needs it).
pub(crate) fn csv_text<R: IntoIterator<Item = String>>(header: &[String], rows: impl IntoIterator<Item = R>) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    // Records of one length written to memory: the writer has no way to fail.
    writer.write_record(header).expect("CSV header in memory");
    for row in rows {
        writer.write_record(row.into_iter().collect::<Vec<_>>()).expect("CSV record of the header's length in memory");
    }
    String::from_utf8(writer.into_inner().expect("CSV in memory")).expect("CSV of UTF-8 cells")
}

/// A CSV field of a log or data file as a finite number, else the reason (`empty field`, `` `x`
/// is not a number``, `NaN`, `` `inf` is not finite``); surrounding quotes are dropped.
pub(crate) fn finite_field(field: &str) -> Result<f64, String> {
    let field = field.trim_matches('"');
    if field.is_empty() {
        return Err("empty field".into());
    }
    let value: f64 =
        field.parse().map_err(|_| format!("`{}` is not a number", finopt_problems::error::shorten(field)))?;
    if value.is_nan() {
        return Err("NaN".into());
    }
    if !value.is_finite() {
        return Err(format!("`{field}` is not finite"));
    }
    Ok(value)
}

/// `Ok` for a finite number > 0, else the reason `must be a finite number > 0 (got v)`.
pub(crate) fn check_positive(value: f64) -> Result<(), String> {
    if value.is_finite() && value > 0.0 { Ok(()) } else { Err(format!("must be a finite number > 0 (got {value})")) }
}
