//! The quintic smoothstep `r(s) = 10s³ − 15s⁴ + 6s⁵` on [0, 1] (0 before, 1 after): C² at both
//! ends, `r' = 30s²(1 − s)²`, `r'' = 60s(1 − s)(1 − 2s)`.

/// `[r, r', r'']` at `s` (derivatives with respect to s).
pub fn smoothstep(s: f64) -> [f64; 3] {
    if s <= 0.0 {
        return [0.0; 3];
    }
    if s >= 1.0 {
        return [1.0, 0.0, 0.0];
    }
    let s2 = s * s;
    [s2 * s * (10.0 + s * (-15.0 + 6.0 * s)), 30.0 * s2 * (1.0 - s) * (1.0 - s), 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_differences_and_ends_are_flat() {
        let h = 1e-6;
        for s in [0.1, 0.37, 0.5, 0.81] {
            let [_, d, dd] = smoothstep(s);
            let fd = (smoothstep(s + h)[0] - smoothstep(s - h)[0]) / (2.0 * h);
            let fdd = (smoothstep(s + h)[1] - smoothstep(s - h)[1]) / (2.0 * h);
            assert!((fd - d).abs() < 1e-8 && (fdd - dd).abs() < 1e-6);
        }
        assert_eq!(smoothstep(0.0), [0.0; 3]);
        assert_eq!(smoothstep(1.0), [1.0, 0.0, 0.0]);
        assert!((smoothstep(0.5)[0] - 0.5).abs() < 1e-15);
    }
}
