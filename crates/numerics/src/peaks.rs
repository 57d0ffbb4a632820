//! One-dimensional peak location: Brent's safeguarded maximizer (golden section plus successive
//! parabolic interpolation) and Brent's bracketing root finder, over plain closures.
//!
//! [`maximize_on`] finds a local maximum of `f` on `[a, b]`; [`maximize_bracketed`] starts from
//! three known points `a < x < b` with `f(x) ≥ f(a), f(b)` (for instance three neighbouring
//! samples of a periodic signal), so its first step is the parabola through them and no
//! evaluation is spent on the known values. Both stop when the bracket is below the tolerance
//! in `t` or when a step changes the best value by no more than [`VALUE_TOLERANCE`] relative; the
//! peak is then polished by the vertex of a parabola through three points [`POLISH_STEP`] apart.
//! A NaN value stops the search and is returned (a peak of a NaN signal is NaN, never a number).

/// Relative change of the best value below which a maximizer stops: above the rounding noise
/// of a model evaluation (about 1e-14 relative), which a tighter test would chase for dozens of
/// evaluations; at a smooth peak it leaves the value within about this much of the maximum.
pub const VALUE_TOLERANCE: f64 = 1e-13;

/// Half-width, relative to the initial bracket, of the three points whose parabola polishes a
/// located peak (well above the noise band of a model evaluation, about 1e-8 of a bracket).
pub const POLISH_STEP: f64 = 1e-4;
/// Most evaluations of one search.
pub const MAX_EVALUATIONS: usize = 200;

/// Relative tolerance in time (or phase) of a located peak of a sampled signal: what every check
/// of a limit at every instant uses ([`bracketed_maxima`]).
pub const PEAK_TOLERANCE: f64 = 1e-12;

/// Relative tolerance in time (or phase) of a located sign change, such as a rate reversal
/// ([`sign_changes`]).
pub const ROOT_TOLERANCE: f64 = 1e-15;

/// `(3 − √5)/2`, the golden-section fraction.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// A located maximum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// Where it is.
    pub t: f64,
    /// The value there (NaN if the function gave NaN).
    pub value: f64,
    /// Evaluations of the function spent on the search.
    pub evaluations: usize,
}

/// A local maximum of `f` on `[a, b]` (Brent's method) to `tolerance` relative in t; returns
/// `(t, f(t))`.
pub fn maximize_on(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, tolerance: f64) -> (f64, f64) {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let x = a + GOLDEN * (b - a);
    let fx = f(x);
    let peak = brent(&mut f, a, b, (x, fx), None, tolerance);
    (peak.t, peak.value)
}

/// A local maximum of `f` on `[a.0, b.0]` starting from the known points `a = (t, f(t))`,
/// `mid`, `b` with `a.0 < mid.0 < b.0` and `f(mid) ≥ f(a), f(b)`, to `tolerance` relative in t.
/// The result is never worse than `mid`.
pub fn maximize_bracketed(
    mut f: impl FnMut(f64) -> f64,
    a: (f64, f64),
    mid: (f64, f64),
    b: (f64, f64),
    tolerance: f64,
) -> Peak {
    if mid.1.is_nan() || a.1.is_nan() || b.1.is_nan() {
        return Peak { t: mid.0, value: f64::NAN, evaluations: 0 };
    }
    brent(&mut f, a.0, b.0, mid, Some((a, b)), tolerance)
}

/// Brent's localmin on `−f`, from the best point `x` (and optionally the bracket's values).
fn brent(
    f: &mut dyn FnMut(f64) -> f64,
    mut a: f64,
    mut b: f64,
    (x0, fx0): (f64, f64),
    ends: Option<((f64, f64), (f64, f64))>,
    tolerance: f64,
) -> Peak {
    // Minimize g = −f: x best, w second best, v previous w.
    let (mut x, mut gx) = (x0, -fx0);
    let (mut w, mut gw, mut v, mut gv) = match ends {
        Some((lo, hi)) if -lo.1 <= -hi.1 => (lo.0, -lo.1, hi.0, -hi.1),
        Some((lo, hi)) => (hi.0, -hi.1, lo.0, -lo.1),
        None => (x, gx, x, gx),
    };
    if gx.is_nan() {
        return Peak { t: x, value: f64::NAN, evaluations: 0 };
    }
    let scale = (b - a).abs();
    let absolute = tolerance * scale + f64::MIN_POSITIVE;
    // d: the last step; e: the step before. With a known bracket the parabola through its three
    // points is a good first step, and a second parabolic step must not be refused for want of
    // a previous step: both start at the bracket's width.
    let (mut d, mut e): (f64, f64) = if ends.is_some() { (b - a, b - a) } else { (0.0, 0.0) };
    let mut evaluations = 0;
    while evaluations < MAX_EVALUATIONS {
        let xm = 0.5 * (a + b);
        let tol1 = tolerance * x.abs() + absolute;
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (gx - gv);
            let mut q = (x - v) * (gx - gw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let previous = e;
            if p.abs() < (0.5 * q * previous).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = GOLDEN * e;
        }
        let u = if d.abs() >= tol1 { x + d } else { x + tol1.copysign(d) };
        let gu = -f(u);
        evaluations += 1;
        if gu.is_nan() {
            return Peak { t: u, value: f64::NAN, evaluations };
        }
        let change = (gu - gx).abs();
        let converged = change <= VALUE_TOLERANCE * gx.abs().max(gu.abs());
        if gu <= gx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, gv) = (w, gw);
            (w, gw) = (x, gx);
            (x, gx) = (u, gu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if gu <= gw || w == x {
                (v, gv) = (w, gw);
                (w, gw) = (u, gu);
            } else if gu <= gv || v == x || v == w {
                (v, gv) = (u, gu);
            }
        }
        if converged {
            break;
        }
    }
    // Polish. Stopping on a small change of the value can leave x off the peak by far more than
    // the value's noise suggests (a parabolic step lands next to x with nearly its value while
    // both are off the peak), and a gradient taken there by Danskin's theorem is then off by the
    // peak's movement. The vertex of the parabola through x − δ, x, x + δ, with δ well above the
    // noise band, is the peak to O(δ²) and a smooth function of the signal (no dependence on
    // which points the search happened to try).
    let delta = POLISH_STEP * scale;
    if !(gx.is_finite() && delta > 0.0) {
        return Peak { t: x, value: -gx, evaluations };
    }
    let (g_before, g_after) = (-f(x - delta), -f(x + delta));
    evaluations += 2;
    let curvature = g_after - 2.0 * gx + g_before;
    if curvature > 0.0 {
        let offset = 0.5 * delta * (g_before - g_after) / curvature;
        if offset.abs() <= delta {
            let t = x + offset;
            let gt = -f(t);
            evaluations += 1;
            if gt.is_finite() {
                return Peak { t, value: -gt, evaluations };
            }
        }
    }
    Peak { t: x, value: -gx, evaluations }
}

/// A root of `f` in `[a, b]` where `f(a)` and `f(b)` (given as `fa`, `fb`) have opposite signs
/// or one is zero: Brent's method (bisection, secant and inverse quadratic interpolation) to
/// `tolerance` relative (plus `tolerance × |b − a|`) in t. Returns `a` or `b` when `f` is zero
/// there; a NaN value ends the search at that point.
pub fn find_root(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, fa: f64, fb: f64, tolerance: f64) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let absolute = tolerance * (b - a).abs();
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    let (mut c, mut fc) = (b, fb);
    let (mut d, mut e) = (b - a, b - a);
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            (c, fc) = (a, fa);
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            (a, fa) = (b, fb);
            (b, fb) = (c, fc);
            (c, fc) = (a, fa);
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * (tolerance * b.abs() + absolute);
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q) = if a == c {
                (2.0 * xm * s, 1.0 - s)
            } else {
                let (q, r) = (fa / fc, fb / fc);
                (s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0)), (q - 1.0) * (r - 1.0) * (s - 1.0))
            };
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        (a, fa) = (b, fb);
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b);
        if fb.is_nan() {
            return b;
        }
    }
    b
}

/// Whether a signal sampled `a` then `b` changes sign between them: the two are of opposite
/// signs, or one of them is zero and the other is not (a rate that reverses there).
pub fn changes_sign(a: f64, b: f64) -> bool {
    !(a == 0.0 && b == 0.0) && (a == 0.0 || b == 0.0 || (a > 0.0) != (b > 0.0))
}

/// The interior maxima of a signal `f` that its `count` samples bracket, the one peak search of
/// every limit-at-every-instant check. Sample k (value `sample(k)`) is a discrete local maximum
/// when `v_k > v_{k−1}` and `v_k ≥ v_{k+1}`; then the maximum of `f` on `[t_{k−1}, t_{k+1}]`
/// (`times(k)` = `[t_{k−1}, t_k, t_{k+1}]`) is located by [`maximize_bracketed`] from the three
/// samples to [`PEAK_TOLERANCE`] and passed to `found(k, peak)`. With `periodic` the first and
/// last samples' neighbours wrap around (and `times` gives their times beyond the ends);
/// otherwise only samples 1..count−1 are tested. The samples should be `f` at their times.
pub fn bracketed_maxima(
    count: usize,
    periodic: bool,
    sample: impl Fn(usize) -> f64,
    times: impl Fn(usize) -> [f64; 3],
    mut f: impl FnMut(f64) -> f64,
    mut found: impl FnMut(usize, Peak),
) {
    let range = if periodic { 0..count } else { 1..count.saturating_sub(1) };
    for k in range {
        let (previous, next) = if periodic { ((k + count - 1) % count, (k + 1) % count) } else { (k - 1, k + 1) };
        let (a, mid, b) = (sample(previous), sample(k), sample(next));
        if !(mid > a && mid >= b) {
            continue;
        }
        let [ta, t, tb] = times(k);
        found(k, maximize_bracketed(&mut f, (ta, a), (t, mid), (tb, b), PEAK_TOLERANCE));
    }
}

/// The sign changes of a signal `f` known at the ends of `count` intervals: for each interval k
/// whose ends `ends(k)` = `((t_a, f(t_a)), (t_b, f(t_b)))` change sign ([`changes_sign`]), the
/// root of `f` there by [`find_root`] to [`ROOT_TOLERANCE`], passed to `found(k, t)`.
pub fn sign_changes(
    count: usize,
    ends: impl Fn(usize) -> ((f64, f64), (f64, f64)),
    mut f: impl FnMut(f64) -> f64,
    mut found: impl FnMut(usize, f64),
) {
    for k in 0..count {
        let ((ta, a), (tb, b)) = ends(k);
        if changes_sign(a, b) {
            found(k, find_root(&mut f, ta, tb, a, b, ROOT_TOLERANCE));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_maximum_of_known_functions() {
        // sin peaks at π/2; −(t − 0.3)² at 0.3; t e^{−t} at 1; cos(3t) + 0.1 t near 0.0334.
        let (t, v) = maximize_on(f64::sin, 0.0, 3.0, 1e-12);
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-6 && (v - 1.0).abs() < 1e-13, "{t} {v}");
        let (t, v) = maximize_on(|t| -(t - 0.3) * (t - 0.3), -1.0, 2.0, 1e-12);
        assert!((t - 0.3).abs() < 1e-6 && v.abs() < 1e-13, "{t} {v}");
        let (t, v) = maximize_on(|t| t * (-t).exp(), 0.0, 5.0, 1e-12);
        assert!((t - 1.0).abs() < 1e-6 && (v - (-1.0f64).exp()).abs() < 1e-13, "{t} {v}");
        // A quartic peak is flat: the value converges long before t.
        let (t, v) = maximize_on(|t| 1.0 - (t - 0.7).powi(4), 0.0, 1.0, 1e-12);
        assert!((t - 0.7).abs() < 1e-3 && (v - 1.0).abs() < 1e-12, "{t} {v}");
        // Brute force on a non-trivial function: f(t) = cos 3t + 0.1 t, maximum where
        // −3 sin 3t + 0.1 = 0, t = asin(0.1/3)/3.
        let exact = (0.1f64 / 3.0).asin() / 3.0;
        let f = |t: f64| (3.0 * t).cos() + 0.1 * t;
        let (t, v) = maximize_on(f, -0.5, 0.6, 1e-13);
        assert!((t - exact).abs() < 1e-6 && (v - f(exact)).abs() < 1e-13, "{t} vs {exact}");
    }

    /// cos(3θ − 0.2) over a period at 16 samples: its three maxima, θ = (0.2 + 2πk)/3, each found
    /// once (periodic, so the one near θ = 2π's wrap too); without wrap the search skips the
    /// ends' samples.
    #[test]
    fn bracketed_maxima_finds_every_peak_of_a_sampled_periodic_signal() {
        let f = |t: f64| (3.0 * t - 0.2).cos();
        let (m, h) = (16, std::f64::consts::TAU / 16.0);
        let time = |k: usize| k as f64 * h;
        let mut peaks = Vec::new();
        bracketed_maxima(
            m,
            true,
            |k| f(time(k)),
            |k| [time(k) - h, time(k), time(k) + h],
            f,
            |k, p| peaks.push((k, p)),
        );
        assert_eq!(peaks.len(), 3, "{peaks:?}");
        for (j, (k, p)) in peaks.iter().enumerate() {
            let exact = (0.2 + std::f64::consts::TAU * j as f64) / 3.0;
            assert!((p.t - exact).abs() < 1e-6 && (p.value - 1.0).abs() < 1e-13, "{k}: {p:?} vs {exact}");
            assert!((time(*k) - exact).abs() <= h, "bracketed by its sample");
        }
        // A maximum at the last sample of an open series is not an interior one.
        let mut open = Vec::new();
        bracketed_maxima(
            5,
            false,
            |k| k as f64,
            |k| [k as f64 - 1.0, k as f64, k as f64 + 1.0],
            |t| t,
            |k, _| open.push(k),
        );
        assert!(open.is_empty());
    }

    /// sin over [−1, 7] at integer samples changes sign at 0 (a sample) and π and 2π: each root
    /// found in its interval, to the tolerance.
    #[test]
    fn sign_changes_finds_the_roots_between_samples() {
        let mut roots = Vec::new();
        let ends = |k: usize| {
            let (a, b) = (k as f64 - 1.0, k as f64);
            ((a, a.sin()), (b, b.sin()))
        };
        sign_changes(8, ends, f64::sin, |k, t| roots.push((k, t)));
        let want = [0.0, std::f64::consts::PI, std::f64::consts::TAU];
        // t = 0 is a sample: the intervals on both sides touch zero there.
        let found: Vec<f64> = roots.iter().map(|r| r.1).collect();
        assert_eq!(found.len(), 4, "{roots:?}");
        assert!(found[0] == 0.0 && found[1] == 0.0);
        for (t, w) in found[2..].iter().zip(&want[1..]) {
            assert!((t - w).abs() < 1e-12, "{t} vs {w}");
        }
        assert!(
            changes_sign(-1.0, 1.0) && changes_sign(0.0, 2.0) && !changes_sign(0.0, 0.0) && !changes_sign(1.0, 3.0)
        );
    }

    #[test]
    fn bracketed_search_is_cheap_and_never_worse_than_the_middle() {
        let f = |t: f64| (t - 0.1234).cos();
        let h = 0.1;
        let peak = maximize_bracketed(f, (0.1 - h, f(0.1 - h)), (0.1, f(0.1)), (0.1 + h, f(0.1 + h)), 1e-12);
        assert!((peak.t - 0.1234).abs() < 1e-6, "{peak:?}");
        assert!((peak.value - 1.0).abs() < 1e-13);
        assert!(peak.evaluations <= 8, "{peak:?}");
        // The maximum on an endpoint side: the result stays at or above the middle.
        let g = |t: f64| t;
        let peak = maximize_bracketed(g, (0.0, 0.0), (0.5, 0.5), (1.0, 1.0), 1e-12);
        assert!(peak.value >= 0.5 && peak.t <= 1.0);
    }

    #[test]
    fn rounding_noise_does_not_keep_the_search_going() {
        // A smooth peak with noise of 1e-15 relative (a deterministic hash of t).
        let noisy = |t: f64| {
            let hash = (t.to_bits().wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64;
            0.3 * (t - 0.046).cos() + 3e-16 * hash
        };
        let h = 0.098;
        let peak = maximize_bracketed(noisy, (-h, noisy(-h)), (0.0, noisy(0.0)), (h, noisy(h)), 1e-12);
        assert!((peak.value - 0.3).abs() < 1e-13, "{peak:?}");
        assert!(peak.evaluations <= 10, "{peak:?}");
    }

    #[test]
    fn nan_values_are_returned_not_hidden() {
        let peak = maximize_bracketed(|_| f64::NAN, (0.0, 0.0), (0.5, 1.0), (1.0, 0.0), 1e-12);
        assert!(peak.value.is_nan());
        let peak = maximize_bracketed(|t| t, (0.0, 0.0), (0.5, f64::NAN), (1.0, 0.0), 1e-12);
        assert!(peak.value.is_nan());
        let (_, v) = maximize_on(|t| if t > 0.4 { f64::NAN } else { t }, 0.0, 1.0, 1e-12);
        assert!(v.is_nan());
    }

    #[test]
    fn roots_are_found_in_few_evaluations() {
        let mut count = 0;
        let r = find_root(
            |t| {
                count += 1;
                t.cos()
            },
            1.0,
            2.0,
            1f64.cos(),
            2f64.cos(),
            1e-15,
        );
        assert!((r - std::f64::consts::FRAC_PI_2).abs() < 1e-14, "{r}");
        assert!(count <= 12, "{count} evaluations");
        assert_eq!(find_root(|t| t, 0.0, 1.0, 0.0, 1.0, 1e-15), 0.0);
        let r = find_root(|t| t * t * t - 0.001, 0.0, 1.0, -0.001, 0.999, 1e-15);
        assert!((r - 0.1).abs() < 1e-14, "{r}");
        // A decreasing function, and a step (bisection's worst case for a secant).
        let r = find_root(|t| 0.3 - t, 0.0, 1.0, 0.3, -0.7, 1e-15);
        assert!((r - 0.3).abs() < 1e-14, "{r}");
        let r = find_root(|t| if t < 0.7 { -1.0 } else { 1.0 }, 0.0, 1.0, -1.0, 1.0, 1e-15);
        assert!((r - 0.7).abs() < 1e-14, "{r}");
    }
}
