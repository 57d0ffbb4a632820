//! Zero-phase digital low-pass filtering: a Butterworth filter designed by the bilinear transform
//! with a pre-warped cutoff, `K = tan(π f_c / f_s)`, realised as cascaded second-order sections
//! (direct form II transposed), and forward-backward filtering (`filtfilt`, gain |H|², no phase)
//! over the signal padded by its odd reflection at each end.
//!
//! Analog prototype of order n: poles on the unit circle, sections `Ω_c² / (s² + 2ζΩ_c s + Ω_c²)`
//! with `2ζ = 2 sin(π(2p + 1)/(2n))`, plus `Ω_c / (s + Ω_c)` for odd n.

use std::f64::consts::PI;

/// Why a filter could not be designed or applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// Too few samples for the filter's padding.
    #[error("too few samples: {found}, the order-{order} filter at {cutoff_hz} Hz needs at least {needed}")]
    TooFewSamples {
        /// Samples given.
        found: usize,
        /// Samples needed.
        needed: usize,
        /// Filter order.
        order: usize,
        /// Cutoff, Hz.
        cutoff_hz: f64,
    },
    /// The filter's settings are invalid (cutoff ≥ Nyquist, order 0, ...).
    #[error("{key}: {reason}")]
    Settings {
        /// The setting, e.g. `cutoff_hz`.
        key: String,
        /// Why it was rejected.
        reason: String,
    },
}

/// One second-order section `(b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)` (b2 = a2 = 0 for
/// a first-order section).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Numerator `[b0, b1, b2]`.
    pub b: [f64; 3],
    /// Denominator `[a1, a2]` (a0 = 1).
    pub a: [f64; 2],
}

impl Section {
    /// Filters `x` in place (direct form II transposed), starting from the steady state of a
    /// constant input equal to `x[0]` (every section has unit DC gain).
    pub fn apply(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let mut z2 = (b2 - a2) * x0;
        let mut z1 = (b1 - a1) * x0 + z2;
        for v in x.iter_mut() {
            let input = *v;
            let y = b0 * input + z1;
            z1 = b1 * input - a1 * y + z2;
            z2 = b2 * input - a2 * y;
            *v = y;
        }
    }

    /// Complex response at `z = e^{jω}`, as (re, im).
    pub fn response(&self, omega: f64) -> (f64, f64) {
        let (c1, s1) = (omega.cos(), -omega.sin());
        let (c2, s2) = ((2.0 * omega).cos(), -(2.0 * omega).sin());
        let num = (self.b[0] + self.b[1] * c1 + self.b[2] * c2, self.b[1] * s1 + self.b[2] * s2);
        let den = (1.0 + self.a[0] * c1 + self.a[1] * c2, self.a[0] * s1 + self.a[1] * s2);
        let d = den.0 * den.0 + den.1 * den.1;
        ((num.0 * den.0 + num.1 * den.1) / d, (num.1 * den.0 - num.0 * den.1) / d)
    }
}

/// A digital Butterworth low-pass as cascaded sections.
#[derive(Clone, Debug, PartialEq)]
pub struct Butterworth {
    order: usize,
    cutoff_hz: f64,
    sample_rate_hz: f64,
    sections: Vec<Section>,
}

impl Butterworth {
    /// Designs an order-`order` low-pass with cutoff `cutoff_hz` (−3 dB of one pass) at
    /// `sample_rate_hz`: bilinear transform of the analog prototype with the cutoff pre-warped.
    pub fn low_pass(order: usize, cutoff_hz: f64, sample_rate_hz: f64) -> Result<Self, FilterError> {
        let settings = |key: &str, reason: String| FilterError::Settings { key: key.to_string(), reason };
        if !(1..=20).contains(&order) {
            return Err(settings("order", format!("must be between 1 and 20 (got {order})")));
        }
        if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
            return Err(settings("sample_rate_hz", format!("must be a finite number > 0 (got {sample_rate_hz})")));
        }
        let nyquist = sample_rate_hz / 2.0;
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
            return Err(settings("cutoff_hz", format!("must be a finite number > 0 (got {cutoff_hz})")));
        }
        if cutoff_hz >= nyquist {
            return Err(settings(
                "cutoff_hz",
                format!(
                    "{cutoff_hz} Hz must be below the Nyquist frequency {nyquist} Hz (half the log's sample rate \
                     {sample_rate_hz} Hz)"
                ),
            ));
        }
        // Pre-warped analog cutoff, normalized: K = Ωc / (2 fs) = tan(π fc / fs).
        let k = (PI * cutoff_hz / sample_rate_hz).tan();
        let k2 = k * k;
        let mut sections = Vec::with_capacity(order.div_ceil(2));
        for pair in 0..order / 2 {
            // Analog section Ωc² / (s² + 2ζ Ωc s + Ωc²), 2ζ = 2 sin(π (2p + 1) / (2K)).
            let two_zeta = 2.0 * (PI * (2 * pair + 1) as f64 / (2 * order) as f64).sin();
            let norm = 1.0 / (1.0 + two_zeta * k + k2);
            let b0 = k2 * norm;
            sections.push(Section {
                b: [b0, 2.0 * b0, b0],
                a: [2.0 * (k2 - 1.0) * norm, (1.0 - two_zeta * k + k2) * norm],
            });
        }
        if order % 2 == 1 {
            // Analog Ωc / (s + Ωc).
            let b0 = k / (1.0 + k);
            sections.push(Section { b: [b0, b0, 0.0], a: [(k - 1.0) / (k + 1.0), 0.0] });
        }
        Ok(Self { order, cutoff_hz, sample_rate_hz, sections })
    }

    /// The filter's order.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The cutoff, Hz.
    pub fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// The sections.
    pub fn sections(&self) -> &[Section] {
        &self.sections
    }

    /// Gain |H(e^{j2πf/fs})| of one (forward) pass at `frequency_hz`.
    pub fn gain(&self, frequency_hz: f64) -> f64 {
        let omega = 2.0 * PI * frequency_hz / self.sample_rate_hz;
        self.sections
            .iter()
            .map(|s| {
                let (re, im) = s.response(omega);
                re.hypot(im)
            })
            .product()
    }

    /// Samples of odd reflection added at each end by [`Butterworth::filtfilt`]:
    /// `max(3 (order + 1), ⌈fs / fc⌉)` (at least one cutoff period, so the padding covers the
    /// filter's settling time).
    pub fn pad_len(&self) -> usize {
        (3 * (self.order + 1)).max((self.sample_rate_hz / self.cutoff_hz).ceil() as usize)
    }

    /// Samples [`Butterworth::filtfilt`] needs: the padding plus one.
    pub fn min_samples(&self) -> usize {
        self.pad_len() + 1
    }

    /// One forward pass over `x`, from the steady state of `x[0]`.
    pub fn filter(&self, x: &[f64]) -> Vec<f64> {
        let mut y = x.to_vec();
        for section in &self.sections {
            section.apply(&mut y);
        }
        y
    }

    /// Zero-phase filtering: forward then backward over `x` padded at each end by its odd
    /// reflection (`2 x[0] − x[k]`, `2 x[n−1] − x[n−1−k]`, k = 1..=pad).
    pub fn filtfilt(&self, x: &[f64]) -> Result<Vec<f64>, FilterError> {
        let n = x.len();
        let pad = self.pad_len();
        if n < pad + 1 {
            return Err(FilterError::TooFewSamples {
                found: n,
                needed: pad + 1,
                order: self.order,
                cutoff_hz: self.cutoff_hz,
            });
        }
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
        let mut y = self.filter(&ext);
        y.reverse();
        let mut y = self.filter(&y);
        y.reverse();
        Ok(y[pad..pad + n].to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(n: usize, fs: f64, f: f64) -> Vec<f64> {
        (0..n).map(|j| (2.0 * PI * f * j as f64 / fs).sin()).collect()
    }

    fn amplitude(x: &[f64]) -> f64 {
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        rms * 2f64.sqrt()
    }

    #[test]
    fn butterworth_frequency_response() {
        for order in 1..=8 {
            let filter = Butterworth::low_pass(order, 10.0, 1000.0).unwrap();
            assert_eq!(filter.sections().len(), order.div_ceil(2));
            assert!((filter.gain(0.0) - 1.0).abs() < 1e-12, "order {order}: DC gain {}", filter.gain(0.0));
            let at_cutoff = filter.gain(10.0);
            assert!((at_cutoff - 0.5f64.sqrt()).abs() < 1e-9, "order {order}: cutoff gain {at_cutoff}");
            // Beyond the cutoff the analog roll-off is 20·K dB/decade; the bilinear transform
            // only steepens it.
            let decade = filter.gain(100.0);
            assert!(decade < 1.01 * 10f64.powi(-(order as i32)), "order {order}: gain at 10 fc {decade}");
        }
        // filtfilt applies |H|²: measured on a steady sinusoid at the cutoff, away from the ends.
        let filter = Butterworth::low_pass(4, 10.0, 1000.0).unwrap();
        for (f, expected) in [(10.0, 0.5), (1.0, 1.0), (40.0, filter.gain(40.0).powi(2))] {
            let x = sine(20_000, 1000.0, f);
            let y = filter.filtfilt(&x).unwrap();
            let a = amplitude(&y[5000..15000]);
            assert!((a - expected).abs() < 2e-3, "{f} Hz: filtfilt gain {a}, expected {expected}");
        }
        assert!(filter.gain(40.0).powi(2) < 1e-4);
    }

    #[test]
    fn filtfilt_has_zero_phase_and_no_edge_transients() {
        let filter = Butterworth::low_pass(4, 10.0, 1000.0).unwrap();
        // A slow sinusoid with an offset is returned unshifted: in the interior it is unchanged to
        // 1e-5 (a shift of one sample would deviate by 8e-3); near the ends the odd reflection
        // (which keeps value and slope but flips the curvature) costs a few thousandths.
        let x: Vec<f64> = (0..3000).map(|j| 0.3 + (2.0 * PI * 1.3 * j as f64 / 1000.0 + 0.4).sin()).collect();
        let y = filter.filtfilt(&x).unwrap();
        let deviation = |range: std::ops::Range<usize>| range.map(|j| (x[j] - y[j]).abs()).fold(0.0, f64::max);
        let interior = deviation(300..2700);
        assert!(interior < 1e-5, "interior deviation {interior}");
        let edges = deviation(0..3000);
        assert!(edges < 1e-2, "edge deviation {edges}");
        // The single forward pass lags: it is visibly shifted.
        let forward = filter.filter(&x);
        let lag = x.iter().zip(&forward).skip(500).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(lag > 0.05, "forward pass deviation {lag}");
        // Constants pass exactly.
        let c = filter.filtfilt(&[2.5; 200]).unwrap();
        assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-12));
    }

    #[test]
    fn filter_settings_errors() {
        let e = Butterworth::low_pass(4, 500.0, 1000.0).unwrap_err();
        assert!(e.to_string().contains("Nyquist"), "{e}");
        assert!(Butterworth::low_pass(0, 10.0, 1000.0).is_err());
        let filter = Butterworth::low_pass(4, 10.0, 1000.0).unwrap();
        let e = filter.filtfilt(&[0.0; 50]).unwrap_err();
        assert_eq!(e.to_string(), "too few samples: 50, the order-4 filter at 10 Hz needs at least 101");
    }
}
