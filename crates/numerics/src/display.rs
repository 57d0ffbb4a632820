//! Numbers for people: a fixed number of significant digits, fixed notation for magnitudes
//! 1e-4 ≤ |v| < 10^digits, scientific outside, trailing zeros dropped (`0.5`, `-21.2132`,
//! `3.2e-6`, `1.23457e6`), so grid noise such as 0.30000000000000004 prints as `0.3`.

/// `v` with 6 significant digits, trailing zeros dropped.
pub fn num(v: f64) -> String {
    num_digits(v, 6)
}

/// `v` with `digits` ≥ 1 significant digits, trailing zeros dropped.
pub fn num_digits(v: f64, digits: usize) -> String {
    let digits = digits.max(1) as i32;
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".to_string();
    }
    // Round first, so 999999.7 (→ 1e6) picks the exponent of the rounded value.
    let rounded: f64 = format!("{v:.prec$e}", prec = (digits - 1) as usize).parse().unwrap_or(v);
    let exponent = rounded.abs().log10().floor() as i32;
    if (-4..digits).contains(&exponent) {
        let decimals = (digits - 1 - exponent).max(0) as usize;
        trim_zeros(&format!("{rounded:.decimals$}"))
    } else {
        let text = format!("{rounded:.prec$e}", prec = (digits - 1) as usize);
        match text.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_zeros(mantissa)),
            None => text,
        }
    }
}

/// `v` with `digits` significant digits, zeros kept (headline values: `0.9898701`, `12.50000`).
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() || v == 0.0 {
        return num(v);
    }
    let exponent = v.abs().log10().floor() as i32;
    if (-4..7).contains(&exponent) {
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

fn trim_zeros(text: &str) -> String {
    let text = if text.contains('.') { text.trim_end_matches('0').trim_end_matches('.') } else { text };
    if text == "-0" { "0".to_string() } else { text.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_in_fixed_or_scientific_notation() {
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(45.0), "45");
        assert_eq!(num(44.86289963887107), "44.8629");
        assert_eq!(num(-21.213203435596427), "-21.2132");
        assert_eq!(num(-3.2e-6), "-3.2e-6");
        assert_eq!(num(1234567.0), "1.23457e6");
        assert_eq!(num(999999.7), "1e6");
        assert_eq!(num(0.30000000000000004), "0.3");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num_digits(0.50000018, 7), "0.5000002");
        assert_eq!(num_digits(-30.0, 7), "-30");
        assert_eq!(sig(0.98987012, 7), "0.9898701");
        assert_eq!(sig(12.5, 7), "12.50000");
    }
}
