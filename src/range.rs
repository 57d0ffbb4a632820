//! Values on the command line: lists `a,b,c`, inclusive ranges `start:stop:step`, the checks
//! of single values, and the flag of a library setting key.

use anyhow::{Result, bail};

/// Most values a single flag may expand to.
pub const MAX_POINTS: usize = 10_000_000;

/// Parses `a,b,c` or `start:stop:step` into its values; errors are prefixed with `flag`.
///
/// A range includes `stop` when it lies within `1e-9·step` of the grid (so `0:0.3:0.1` gives
/// four values, the last exactly 0.3). Values are `start + k·step`, never accumulated.
pub fn parse_values(flag: &str, text: &str) -> Result<Vec<f64>> {
    let text = text.trim();
    if text.is_empty() {
        bail!("{flag}: expected a list a,b,c or a range START:STOP:STEP (got an empty value)");
    }
    if text.contains(':') { parse_range(flag, text) } else { parse_list(flag, text) }
}

fn parse_number(flag: &str, item: &str, whole: &str) -> Result<f64> {
    let item = item.trim();
    let value: f64 = match item.parse() {
        Ok(value) => value,
        Err(_) => bail!("{flag}: '{item}' is not a number (in '{whole}')"),
    };
    if !value.is_finite() {
        bail!("{flag}: values must be finite numbers (got '{item}')");
    }
    Ok(value)
}

fn parse_list(flag: &str, text: &str) -> Result<Vec<f64>> {
    let values: Vec<f64> = text.split(',').map(|item| parse_number(flag, item, text)).collect::<Result<_>>()?;
    if values.len() > MAX_POINTS {
        bail!("{flag}: at most {MAX_POINTS} values (got {})", values.len());
    }
    Ok(values)
}

fn parse_range(flag: &str, text: &str) -> Result<Vec<f64>> {
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        bail!("{flag}: a range is START:STOP:STEP with three numbers (got '{text}')");
    }
    let start = parse_number(flag, parts[0], text)?;
    let stop = parse_number(flag, parts[1], text)?;
    let step = parse_number(flag, parts[2], text)?;
    if step <= 0.0 {
        bail!("{flag}: step must be > 0 (got {step})");
    }
    if start > stop {
        bail!("{flag}: start must be ≤ stop (got {start}:{stop}:{step})");
    }
    let intervals = ((stop - start) / step + 1e-9).floor();
    // Also catches an infinite quotient (a tiny step); it is never NaN (finite bounds, step > 0).
    if intervals >= MAX_POINTS as f64 {
        bail!("{flag}: '{text}' has more than {MAX_POINTS} points");
    }
    let count = intervals as usize + 1;
    let mut values: Vec<f64> = (0..count).map(|k| start + k as f64 * step).collect();
    if let Some(last) = values.last_mut()
        && (*last - stop).abs() <= 1e-9 * step
    {
        *last = stop;
    }
    Ok(values)
}

/// The parser of a count flag: an integer ≥ 1.
pub fn count() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..)
}

/// The flag of a library setting key: `rate_hz` → `--rate-hz`.
pub fn flag(key: &str) -> String {
    format!("--{}", key.replace('_', "-"))
}

/// Checks that `value` is finite and `> 0`, naming the flag.
pub fn positive(flag: &str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{flag}: must be a finite number > 0 (got {value})");
    }
    Ok(())
}

/// Checks that every value of a list (finite, as parsed) is `> 0`, naming the flag.
pub fn require_positive(flag: &str, values: &[f64]) -> Result<()> {
    for &value in values {
        if !(value.is_finite() && value > 0.0) {
            bail!("{flag}: must be > 0 (got {value})");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse_values("--x", text).unwrap_err().to_string()
    }

    #[test]
    fn lists_and_single_values() {
        assert_eq!(parse_values("--x", "1,2.5, -3").unwrap(), vec![1.0, 2.5, -3.0]);
        assert_eq!(parse_values("--x", "30").unwrap(), vec![30.0]);
    }

    #[test]
    fn ranges_are_inclusive_and_robust_to_rounding() {
        assert_eq!(parse_values("--x", "0:180:1").unwrap().len(), 181);
        assert_eq!(parse_values("--x", "0:0.3:0.1").unwrap(), vec![0.0, 0.1, 0.2, 0.3]);
        let v = parse_values("--x", "0.1:0.7:0.1").unwrap();
        assert_eq!(v.len(), 7);
        assert_eq!(*v.last().unwrap(), 0.7);
        assert_eq!(parse_values("--x", "0:1:0.3").unwrap(), vec![0.0, 0.3, 0.6, 0.8999999999999999]);
        assert_eq!(parse_values("--x", "5:5:1").unwrap(), vec![5.0]);
        assert_eq!(parse_values("--x", "-90:90:45").unwrap(), vec![-90.0, -45.0, 0.0, 45.0, 90.0]);
    }

    #[test]
    fn bad_ranges_are_rejected_with_the_flag() {
        assert_eq!(err("0:10:0"), "--x: step must be > 0 (got 0)");
        assert!(err("0:10:-1").contains("step must be > 0"));
        assert!(err("10:0:1").contains("start must be ≤ stop"));
        assert!(err("0:10").contains("START:STOP:STEP"));
        assert!(err("0:nan:1").contains("finite"));
        assert!(err("0:inf:1").contains("finite"));
        assert!(err("0:1:1e-300").contains("more than"));
        assert!(err("0:1e9:1").contains("more than"));
        assert!(err("a,b").contains("'a' is not a number"));
        assert!(err("1,,2").contains("is not a number"));
        assert!(err("").contains("empty"));
        assert!(require_positive("--f", &[1.0, 0.0]).unwrap_err().to_string().contains("--f: must be > 0"));
        assert_eq!(positive("--f", f64::NAN).unwrap_err().to_string(), "--f: must be a finite number > 0 (got NaN)");
        assert_eq!(flag("servo_range_deg"), "--servo-range-deg");
    }

    /// The command line spells every choice as the libraries and Python do.
    fn spelled_alike<T: finopt_numerics::Choice + clap::ValueEnum>() {
        let mut clap: Vec<String> =
            T::value_variants().iter().map(|v| v.to_possible_value().unwrap().get_name().to_string()).collect();
        let mut ours: Vec<&str> = T::ALL.iter().map(|c| c.name()).collect();
        clap.sort();
        ours.sort();
        assert_eq!(clap, ours);
    }

    #[test]
    fn choices_are_spelled_alike() {
        spelled_alike::<finopt_problems::optimization::LimitMode>();
        spelled_alike::<finopt_solvers::SolverKind>();
        spelled_alike::<finopt_solvers::map::MapCost>();
        spelled_alike::<finopt_rig::table::UnitsName>();
    }
}
