//! Gait families: periodic ray motions with analytic q, q̇, q̈ and their parameter derivatives.
//!
//! Every family writes ray i's angle as a 2π-periodic shape of the phase `θ = 2πft`,
//! `q_i(t) = g_i(θ)`, so `q̇_i = ω g_i'(θ)` and `q̈_i = ω² g_i''(θ)` with `ω = 2πf`. Sampling a
//! period at fixed phases `θ_j = 2πj/M` keeps the shapes independent of the frequency, which
//! makes f an ordinary (differentiable) variable.
//!
//! Families (rays indexed i = 0..N−1 here; the files and the docs number them from 1):
//! - `traveling-sine`: `g_i = A sin(θ − iφ0)`; parameters `amplitude_deg`, `phase_deg`.
//! - `per-ray-sine`: `g_i = A_i sin(θ − φ_i)`, `φ_0 = 0`; parameters `amplitude_deg[N]`,
//!   `phase_deg[N−1]` (rays 2..N).
//! - `fourier`: `g_i = c_i0 + Σ_k a_ik cos kθ + b_ik sin kθ`, k = 1..K; parameters per ray
//!   (`offset_deg` if enabled), then `a1_deg, b1_deg, …, aK_deg, bK_deg`.
//! - `wave-shape`: one shared shape `W(θ) = c0 + Σ_k a_k cos kθ + b_k sin kθ`, `g_i = W(θ − iφ0)`;
//!   parameters the shape's coefficients and `phase_deg`.
//!
//! All angle parameters are in degrees (so variables of one problem share a scale); the
//! frequency is in Hz and may be a parameter of any family (the last one).

pub mod convert;
pub mod fourier;
mod json;
pub mod per_ray_sine;
pub mod series;
pub mod sine;
pub mod traveling_sine;
pub mod wave_shape;

pub use convert::convert;
pub use series::Series;

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// A family's name as files write it (`family = "fourier"`); [`GaitFamily`] carries its sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum FamilyName {
    /// `traveling-sine`: q_i = A sin(θ − iφ0), one amplitude and one phase shift.
    TravelingSine,
    /// `per-ray-sine`: q_i = A_i sin(θ − φ_i), an amplitude and a phase per ray.
    PerRaySine,
    /// `fourier`: a Fourier series of K harmonics per ray (non-sinusoidal).
    Fourier,
    /// `wave-shape`: one non-sinusoidal shape of K harmonics traveling along the fin.
    WaveShape,
}

impl FamilyName {
    /// The name as written in files (`traveling-sine`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Self::TravelingSine => "traveling-sine",
            Self::PerRaySine => "per-ray-sine",
            Self::Fourier => "fourier",
            Self::WaveShape => "wave-shape",
        }
    }
}

/// Which family a gait belongs to, with the sizes only it has (so a sine with harmonics cannot
/// be built).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitFamily {
    /// One amplitude and one inter-ray phase shift (eq. 1).
    TravelingSine,
    /// An amplitude and a phase per ray.
    PerRaySine,
    /// A truncated Fourier series per ray (non-sinusoidal).
    Fourier(Series),
    /// A traveling wave of one shared non-sinusoidal shape.
    WaveShape(Series),
}

impl GaitFamily {
    /// The family of `name` with the file's `harmonics` (required by, and only allowed for,
    /// the series families; K ≥ 1) and `offset` (series families only); the error names the
    /// key without prefix (`harmonics`, `offset`).
    pub fn new(name: FamilyName, harmonics: Option<usize>, offset: bool) -> Result<Self, GaitError> {
        let series = |harmonics: Option<usize>| match harmonics {
            None => Err(gait_error("harmonics", format!("required by the {} family", name.name()))),
            Some(0) => Err(gait_error("harmonics", "must be ≥ 1 (got 0)")),
            Some(k) => Ok(Series { harmonics: k, offset }),
        };
        let sine = |family: Self| {
            if harmonics.is_some() {
                Err(gait_error("harmonics", format!("the {} family has no harmonics", name.name())))
            } else if offset {
                Err(gait_error("offset", "only the fourier and wave-shape families have an offset term"))
            } else {
                Ok(family)
            }
        };
        match name {
            FamilyName::TravelingSine => sine(Self::TravelingSine),
            FamilyName::PerRaySine => sine(Self::PerRaySine),
            FamilyName::Fourier => Ok(Self::Fourier(series(harmonics)?)),
            FamilyName::WaveShape => Ok(Self::WaveShape(series(harmonics)?)),
        }
    }

    /// The family's file name.
    pub fn kind(self) -> FamilyName {
        match self {
            Self::TravelingSine => FamilyName::TravelingSine,
            Self::PerRaySine => FamilyName::PerRaySine,
            Self::Fourier(_) => FamilyName::Fourier,
            Self::WaveShape(_) => FamilyName::WaveShape,
        }
    }

    /// The family's name as written in files (`traveling-sine`, ...).
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// The series of the Fourier families (None for the sines).
    pub fn series(self) -> Option<Series> {
        match self {
            Self::Fourier(series) | Self::WaveShape(series) => Some(series),
            Self::TravelingSine | Self::PerRaySine => None,
        }
    }
}

/// The shape of a gait family for a given fin: how many parameters and what they mean.
#[derive(Clone, Debug, PartialEq)]
pub struct GaitLayout {
    /// The family and its sizes.
    pub family: GaitFamily,
    /// Number of rays N.
    pub ray_count: usize,
    /// Whether the frequency is a parameter (the last one).
    pub frequency_is_parameter: bool,
}

impl GaitLayout {
    /// A layout of `family` on `ray_count` rays, the frequency fixed.
    pub fn new(family: GaitFamily, ray_count: usize) -> Self {
        Self { family, ray_count, frequency_is_parameter: false }
    }

    /// Harmonics K of the series families (1 for the sine families).
    pub fn harmonics(&self) -> usize {
        self.family.series().map_or(1, |s| s.harmonics)
    }

    /// Whether the series families carry their constant term.
    pub fn offset(&self) -> bool {
        self.family.series().is_some_and(|s| s.offset)
    }

    /// Number of shape parameters (without the frequency).
    pub fn shape_parameter_count(&self) -> usize {
        let n = self.ray_count;
        match &self.family {
            GaitFamily::TravelingSine => traveling_sine::PARAMETER_COUNT,
            GaitFamily::PerRaySine => per_ray_sine::parameter_count(n),
            GaitFamily::Fourier(series) => fourier::parameter_count(series, n),
            GaitFamily::WaveShape(series) => wave_shape::parameter_count(series),
        }
    }

    /// [`GaitLayout::parameter_count`] in floating point, which cannot overflow: for checking a
    /// size taken from a file before anything of that size is built.
    pub fn parameter_count_estimate(&self) -> f64 {
        let n = self.ray_count as f64;
        let series = |s: &Series| 2.0 * s.harmonics as f64 + f64::from(u8::from(s.offset));
        let shape = match &self.family {
            GaitFamily::TravelingSine => 2.0,
            GaitFamily::PerRaySine => 2.0 * n - 1.0,
            GaitFamily::Fourier(s) => n * series(s),
            GaitFamily::WaveShape(s) => series(s) + 1.0,
        };
        shape + f64::from(u8::from(self.frequency_is_parameter))
    }

    /// Number of parameters, the frequency included when it is one.
    pub fn parameter_count(&self) -> usize {
        self.shape_parameter_count() + usize::from(self.frequency_is_parameter)
    }

    /// The indices of the parameters that are phases (a traveling sine's or wave shape's φ0, a
    /// per-ray sine's φ_i): the ones whose sign says which way the wave travels.
    pub fn phase_indices(&self) -> Vec<usize> {
        let n = self.ray_count;
        match &self.family {
            GaitFamily::TravelingSine => vec![1],
            GaitFamily::PerRaySine => (n..2 * n - 1).collect(),
            GaitFamily::Fourier(_) => Vec::new(),
            GaitFamily::WaveShape(series) => vec![wave_shape::phase_index(series)],
        }
    }

    /// The parameters of the mirrored gait: ray i plays what ray N − 1 − i played (up to a
    /// shift in time), so the wave travels the other way. On a fin of equal units the mirrored
    /// gait has the opposite mean thrust, the same mean power and the mirrored torques.
    ///
    /// - traveling sine and wave shape: φ0 → −φ0 (`W(θ + iφ0) = W(θ' − (N−1−i)φ0)`,
    ///   `θ' = θ + (N−1)φ0`);
    /// - per-ray sine: `A'_i = A_{N−1−i}`, `φ'_i = φ_{N−1−i} − φ_{N−1}` (φ'_0 = 0);
    /// - Fourier: the rays' coefficient blocks in reverse order.
    ///
    /// The frequency, if a parameter, is kept. Panics if `parameters` is not of this layout.
    pub fn mirrored(&self, parameters: &[f64]) -> Vec<f64> {
        assert_eq!(parameters.len(), self.parameter_count(), "parameters of this layout");
        let n = self.ray_count;
        let mut out = parameters.to_vec();
        match &self.family {
            GaitFamily::TravelingSine | GaitFamily::WaveShape(_) => {
                for k in self.phase_indices() {
                    out[k] = -parameters[k];
                }
            }
            GaitFamily::PerRaySine => {
                let lag = |i: usize| if i == 0 { 0.0 } else { parameters[n + i - 1] };
                for i in 0..n {
                    out[i] = parameters[n - 1 - i];
                    if i > 0 {
                        out[n + i - 1] = lag(n - 1 - i) - lag(n - 1);
                    }
                }
            }
            GaitFamily::Fourier(series) => {
                let width = series.coefficient_count();
                for i in 0..n {
                    let from = fourier::first_coefficient(series, n - 1 - i);
                    let to = fourier::first_coefficient(series, i);
                    out[to..to + width].copy_from_slice(&parameters[from..from + width]);
                }
            }
        }
        out
    }

    /// Names of the parameters with their units, in order (`amplitude_deg`, `ray3.b2_deg`, ...).
    pub fn parameter_names(&self) -> Vec<String> {
        let n = self.ray_count;
        let mut names = Vec::with_capacity(self.parameter_count());
        match &self.family {
            GaitFamily::TravelingSine => traveling_sine::push_names(&mut names),
            GaitFamily::PerRaySine => per_ray_sine::push_names(n, &mut names),
            GaitFamily::Fourier(series) => fourier::push_names(series, n, &mut names),
            GaitFamily::WaveShape(series) => wave_shape::push_names(series, &mut names),
        }
        if self.frequency_is_parameter {
            names.push("frequency_hz".into());
        }
        names
    }
}

/// Shape values of every ray at one phase, and their derivatives with respect to parameters.
///
/// `value[i]`, `slope[i]`, `curvature[i]` are `g_i, g_i', g_i''` in rad (per rad of phase);
/// `d_value[i * P + p]` etc. are their derivatives with respect to parameter p (P parameters,
/// the frequency's column, if any, is zero since shapes do not depend on f).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShapeSample {
    /// g_i(θ), rad.
    pub value: Vec<f64>,
    /// g_i'(θ), rad per rad of phase.
    pub slope: Vec<f64>,
    /// g_i''(θ), rad per rad² of phase.
    pub curvature: Vec<f64>,
    /// ∂g_i/∂p, row-major N × P.
    pub d_value: Vec<f64>,
    /// ∂g_i'/∂p, row-major N × P.
    pub d_slope: Vec<f64>,
    /// ∂g_i''/∂p, row-major N × P.
    pub d_curvature: Vec<f64>,
}

impl ShapeSample {
    /// A zeroed sample for `ray_count` rays and `parameter_count` parameters.
    pub fn new(ray_count: usize, parameter_count: usize) -> Self {
        let n = ray_count;
        let np = n * parameter_count;
        Self {
            value: vec![0.0; n],
            slope: vec![0.0; n],
            curvature: vec![0.0; n],
            d_value: vec![0.0; np],
            d_slope: vec![0.0; np],
            d_curvature: vec![0.0; np],
        }
    }
}

const DEG: f64 = std::f64::consts::PI / 180.0;

impl GaitLayout {
    /// Frequency in Hz: the last parameter if it is one, else `fixed_frequency_hz`.
    pub fn frequency_hz(&self, parameters: &[f64], fixed_frequency_hz: f64) -> f64 {
        if self.frequency_is_parameter { parameters[self.parameter_count() - 1] } else { fixed_frequency_hz }
    }

    /// Evaluates every ray's shape at `phase_rad`; with `derivatives`, also their parameter
    /// derivatives (otherwise the `d_*` fields are left untouched).
    pub fn shape(&self, parameters: &[f64], phase_rad: f64, derivatives: bool, out: &mut ShapeSample) {
        let n = self.ray_count;
        let np = self.parameter_count();
        debug_assert_eq!(parameters.len(), np);
        if derivatives {
            out.d_value.fill(0.0);
            out.d_slope.fill(0.0);
            out.d_curvature.fill(0.0);
        }
        match &self.family {
            GaitFamily::TravelingSine | GaitFamily::PerRaySine => {
                for i in 0..n {
                    self.sine_ray(i).write(parameters, phase_rad, i, derivatives, np, out);
                }
            }
            GaitFamily::Fourier(series) => {
                for i in 0..n {
                    let first = fourier::first_coefficient(series, i);
                    series.write(parameters, first, phase_rad, i, derivatives, np, out);
                }
            }
            GaitFamily::WaveShape(series) => {
                let phase_index = wave_shape::phase_index(series);
                for i in 0..n {
                    let lag = wave_shape::lag(series, parameters, i);
                    series.write(parameters, 0, phase_rad - lag, i, derivatives, np, out);
                    if derivatives {
                        // d/dφ0 of W(θ − iφ0) = −i W'(·) (deg → rad).
                        let row = i * np;
                        let dlag = i as f64 * DEG;
                        out.d_value[row + phase_index] = -out.slope[i] * dlag;
                        out.d_slope[row + phase_index] = -out.curvature[i] * dlag;
                        out.d_curvature[row + phase_index] =
                            -series.third_derivative(parameters, 0, phase_rad - lag) * dlag;
                    }
                }
            }
        }
    }

    /// The sine of ray `ray` for the sine families (panics for the series families).
    fn sine_ray(&self, ray: usize) -> sine::SineRay {
        match self.family {
            GaitFamily::TravelingSine => traveling_sine::ray(ray),
            GaitFamily::PerRaySine => per_ray_sine::ray(self.ray_count, ray),
            GaitFamily::Fourier(_) | GaitFamily::WaveShape(_) => unreachable!("a series family has no sine"),
        }
    }

    /// For the sine families, ray `ray`'s amplitude and lag in `g_i = A sin(θ − lag)`, rad
    /// (None for the Fourier families).
    pub fn sine_of(&self, parameters: &[f64], ray: usize) -> Option<(f64, f64)> {
        match self.family {
            GaitFamily::TravelingSine | GaitFamily::PerRaySine => {
                Some(self.sine_ray(ray).amplitude_and_lag(parameters))
            }
            GaitFamily::Fourier(_) | GaitFamily::WaveShape(_) => None,
        }
    }

    /// `[g_i, g_i', g_i'']` of one ray at `phase_rad`: the same numbers as
    /// [`GaitLayout::shape`] gives for that ray, at the cost of that ray alone.
    pub fn ray_shape(&self, parameters: &[f64], ray: usize, phase_rad: f64) -> [f64; 3] {
        match &self.family {
            GaitFamily::TravelingSine | GaitFamily::PerRaySine => self.sine_ray(ray).value(parameters, phase_rad),
            GaitFamily::Fourier(series) => series.value(parameters, fourier::first_coefficient(series, ray), phase_rad),
            GaitFamily::WaveShape(series) => {
                series.value(parameters, 0, phase_rad - wave_shape::lag(series, parameters, ray))
            }
        }
    }
}

/// Phase of sample j of M over one period, `θ_j = 2πj/M`, rad.
pub fn sample_phase_rad(sample: usize, samples_per_period: usize) -> f64 {
    TAU * sample as f64 / samples_per_period as f64
}

/// A concrete gait: a family laid out for a fin, its shape parameters and its frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct Gait {
    /// Family and sizes (`frequency_is_parameter` is false: the frequency is below).
    pub layout: GaitLayout,
    /// Shape parameters in the order of [`GaitLayout::parameter_names`], degrees.
    pub parameters: Vec<f64>,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
}

/// A gait as a plain JSON document: what `evaluate` and `simulate --gait` read and what the
/// optimizer writes.
///
/// ```json
/// { "family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
///   "parameters": { "amplitude_deg": 30.0, "phase_deg": 60.0 } }
/// ```
/// `harmonics` (K ≥ 1) is required for `fourier` and `wave-shape`; `offset` (default false) adds
/// the constant term. `parameters` must hold exactly the names of [`GaitLayout::parameter_names`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitDocument {
    /// `traveling-sine`, `per-ray-sine`, `fourier` or `wave-shape`.
    pub family: FamilyName,
    /// Number of rays N.
    pub ray_count: usize,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Harmonics K of the Fourier families.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub harmonics: Option<usize>,
    /// Whether the Fourier families have a constant offset term.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub offset: bool,
    /// Named parameters, degrees.
    pub parameters: serde_json::Map<String, serde_json::Value>,
}

/// A one-line description, numbers to 6 significant digits: `A = 30°, f = 2 Hz, φ0 = 60°` for a
/// traveling sine, else the family, its size and the frequency (`Fourier K = 3 per ray, f = 2 Hz`).
pub fn describe(gait: &Gait) -> String {
    let l = &gait.layout;
    let f = finopt_numerics::display::num(gait.frequency_hz);
    let offset = if l.offset() { " with offset" } else { "" };
    match l.family {
        GaitFamily::TravelingSine => {
            let (a, p) = match gait.parameters.as_slice() {
                [a, p] => (*a, *p),
                _ => (f64::NAN, f64::NAN),
            };
            format!("A = {}°, f = {f} Hz, φ0 = {}°", finopt_numerics::display::num(a), finopt_numerics::display::num(p))
        }
        GaitFamily::PerRaySine => format!("per-ray sine, f = {f} Hz"),
        GaitFamily::Fourier(series) => format!("Fourier K = {} per ray{offset}, f = {f} Hz", series.harmonics),
        GaitFamily::WaveShape(series) => {
            let phase = gait.parameters.last().copied().unwrap_or(f64::NAN);
            format!(
                "wave shape K = {}{offset}, φ0 = {}°, f = {f} Hz",
                series.harmonics,
                finopt_numerics::display::num(phase)
            )
        }
    }
}

/// The gait document of a JSON value: the value itself, or the document under `gait` of a finopt
/// output that holds one (optimize, evaluate, simulate --summary, selfprop --json). Refuses a
/// value that is neither, naming what is missing.
pub fn gait_document_of(value: &serde_json::Value) -> Result<&serde_json::Value, GaitError> {
    let kind = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    };
    const DOCUMENT: &str = "an object with family, ray_count, frequency_hz and parameters";
    match value.get("gait") {
        Some(inner) if inner.is_object() => Ok(inner),
        Some(other) => Err(gait_error("gait", format!("must be a gait document ({DOCUMENT}), not {}", kind(other)))),
        None if !value.is_object() => {
            Err(gait_error("", format!("must be a gait document ({DOCUMENT}) or a finopt result, not {}", kind(value))))
        }
        None if value.get("family").is_none() => Err(gait_error(
            "family",
            "missing: neither a gait document (family, ray_count, frequency_hz, parameters) nor a finopt result with a \
             `gait`",
        )),
        None => Ok(value),
    }
}

/// Why a gait document was rejected: the key and the reason (`key: reason`, or the reason alone
/// when the whole text is at fault).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", crate::error::compact_message(&if key.is_empty() { reason.clone() } else { format!("{key}: {reason}") }))]
pub struct GaitError {
    /// The offending key, e.g. `parameters.ray3.a1_deg` or `harmonics`; empty for the whole text
    /// (not JSON, not an object).
    pub key: String,
    /// Why.
    pub reason: String,
}

fn gait_error(key: impl Into<String>, reason: impl Into<String>) -> GaitError {
    GaitError { key: key.into(), reason: reason.into() }
}

impl GaitLayout {
    /// Checks the sizes: N ≥ 2, K ≥ 1 where the family has harmonics.
    pub fn validate(&self) -> Result<(), GaitError> {
        if self.ray_count < 2 {
            return Err(gait_error("ray_count", format!("a fin needs at least 2 rays (got {})", self.ray_count)));
        }
        if self.ray_count > crate::file::MAX_RAYS {
            return Err(gait_error(
                "ray_count",
                format!("at most {} rays, as a problem file (got {})", crate::file::MAX_RAYS, self.ray_count),
            ));
        }
        match self.family.series() {
            Some(series) if series.harmonics < 1 => {
                Err(gait_error("harmonics", format!("must be ≥ 1 (got {})", series.harmonics)))
            }
            _ => Ok(()),
        }
    }
}

impl Gait {
    /// Builds a gait from a layout (its frequency flag is cleared), parameters and frequency.
    pub fn new(mut layout: GaitLayout, parameters: Vec<f64>, frequency_hz: f64) -> Result<Self, GaitError> {
        layout.frequency_is_parameter = false;
        layout.validate()?;
        if parameters.len() != layout.parameter_count() {
            return Err(gait_error(
                "parameters",
                format!(
                    "{} needs {} parameters (got {})",
                    layout.family.name(),
                    layout.parameter_count(),
                    parameters.len()
                ),
            ));
        }
        if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
            let got = crate::error::compact_number(frequency_hz);
            return Err(gait_error("frequency_hz", format!("must be a finite number > 0 (got {got})")));
        }
        if let Err(reason) = crate::plausible::FREQUENCY_HZ.check(frequency_hz) {
            return Err(gait_error("frequency_hz", reason));
        }
        for (name, value) in layout.parameter_names().iter().zip(&parameters) {
            if !value.is_finite() {
                let got = crate::error::compact_number(*value);
                return Err(gait_error(format!("parameters.{name}"), format!("must be a finite number (got {got})")));
            }
            // The same plausible ranges as a problem file's: a phase within two turns, an
            // amplitude or harmonic coefficient within half a turn (a 1e6° gait is a typo that
            // would make every sample's forces absurd and a self-propulsion crawl).
            let range = if name.ends_with("phase_deg") {
                &crate::plausible::PHASE_DEG
            } else {
                &crate::plausible::AMPLITUDE_DEG
            };
            if let Err(reason) = range.check(*value) {
                return Err(gait_error(format!("parameters.{name}"), reason));
            }
        }
        Ok(Self { layout, parameters, frequency_hz })
    }

    /// A traveling sine wave (eq. 1) on `ray_count` rays.
    pub fn traveling_sine(
        ray_count: usize,
        amplitude_deg: f64,
        phase_deg: f64,
        frequency_hz: f64,
    ) -> Result<Self, GaitError> {
        Self::new(GaitLayout::new(GaitFamily::TravelingSine, ray_count), vec![amplitude_deg, phase_deg], frequency_hz)
    }

    /// Reads a gait from its JSON document.
    pub fn from_document(document: &GaitDocument) -> Result<Self, GaitError> {
        let family = GaitFamily::new(document.family, document.harmonics, document.offset)?;
        let layout = GaitLayout::new(family, document.ray_count);
        layout.validate()?;
        // Every parameter is named in the document, so sizes implying far more parameters than
        // it names are a typo, refused before anything of that size is made (a few missing
        // ones get the per-parameter message below).
        let most = 2.0 * document.parameters.len() as f64 + 1024.0;
        if layout.parameter_count_estimate() > most {
            let key =
                if document.harmonics.is_some() && layout.ray_count < 1 << 20 { "harmonics" } else { "ray_count" };
            return Err(gait_error(
                key,
                format!(
                    "{} rays{} make {} parameters, but the document names {}",
                    document.ray_count,
                    document.harmonics.map_or(String::new(), |k| format!(" with K = {k}")),
                    layout.parameter_count_estimate(),
                    document.parameters.len()
                ),
            ));
        }
        let names = layout.parameter_names();
        for key in document.parameters.keys() {
            if !names.contains(key) {
                return Err(gait_error(
                    format!("parameters.{key}"),
                    format!("unknown parameter for {} (expected {})", document.family.name(), names.join(", ")),
                ));
            }
        }
        let mut parameters = Vec::with_capacity(names.len());
        for name in &names {
            let value = document
                .parameters
                .get(name)
                .ok_or_else(|| gait_error(format!("parameters.{name}"), "missing"))?
                .as_f64()
                .ok_or_else(|| gait_error(format!("parameters.{name}"), "must be a number"))?;
            parameters.push(value);
        }
        Self::new(layout, parameters, document.frequency_hz)
    }

    /// Parses a JSON gait document. If the text is a finopt output with a `gait` document
    /// (optimize, evaluate, simulate's summary, selfprop's JSON), that document is read.
    pub fn from_json_str(text: &str) -> Result<Self, GaitError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| gait_error("", crate::error::compact_message(&format!("not valid JSON: {e}"))))?;
        json::check_unique_keys(text)?;
        let value = gait_document_of(&value)?.clone();
        // The deserializer's path names the key of a type error (`ray_count`, `parameters.x`).
        let document: GaitDocument = serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let reason = crate::error::compact_message(&e.inner().to_string());
            gait_error(if path == "." { String::new() } else { crate::error::shorten(&path) }, reason)
        })?;
        Self::from_document(&document)
    }

    /// The gait as its JSON document.
    pub fn to_document(&self) -> GaitDocument {
        let mut parameters = serde_json::Map::new();
        for (name, value) in self.layout.parameter_names().into_iter().zip(&self.parameters) {
            parameters.insert(name, serde_json::Value::from(*value));
        }
        let series = self.layout.family.series();
        GaitDocument {
            family: self.layout.family.kind(),
            ray_count: self.layout.ray_count,
            frequency_hz: self.frequency_hz,
            harmonics: series.map(|s| s.harmonics),
            offset: series.is_some_and(|s| s.offset),
            parameters,
        }
    }

    /// Number of rays.
    pub fn ray_count(&self) -> usize {
        self.layout.ray_count
    }

    /// Angles, rates and accelerations of every ray at time `time_s` (rad, rad/s, rad/s²),
    /// written into the three slices (one entry per ray). `scratch` avoids allocation.
    pub fn motion_at(
        &self,
        time_s: f64,
        scratch: &mut ShapeSample,
        angles_rad: &mut [f64],
        rates_rad_s: &mut [f64],
        accelerations_rad_s2: &mut [f64],
    ) {
        let omega = TAU * self.frequency_hz;
        let phase = (omega * time_s).rem_euclid(TAU);
        self.layout.shape(&self.parameters, phase, false, scratch);
        for i in 0..self.ray_count() {
            angles_rad[i] = scratch.value[i];
            rates_rad_s[i] = omega * scratch.slope[i];
            accelerations_rad_s2[i] = omega * omega * scratch.curvature[i];
        }
    }

    /// A scratch sample sized for this gait (value fields only are used by `motion_at`).
    pub fn scratch(&self) -> ShapeSample {
        ShapeSample::new(self.ray_count(), self.layout.parameter_count())
    }
}

/// `rad` in degrees, rounded to 1e-9° when that changes it by no more than floating-point
/// noise: `30f64.to_radians()` comes back as 30, not 29.999999999999996.
pub fn degrees_of(rad: f64) -> f64 {
    let x = rad.to_degrees();
    let rounded = (x * 1e9).round() / 1e9;
    if (rounded - x).abs() <= 1e-12 * x.abs().max(1.0) { rounded } else { x }
}

impl Gait {
    /// A traveling wave (radians, as the model holds it) as a traveling-sine gait on
    /// `ray_count` rays, its degrees as a problem file writes them.
    pub fn from_traveling_wave(ray_count: usize, wave: &finopt_model::TravelingWave) -> Self {
        Gait {
            layout: GaitLayout::new(GaitFamily::TravelingSine, ray_count),
            parameters: vec![degrees_of(wave.amplitude_rad), degrees_of(wave.phase_shift_rad)],
            frequency_hz: wave.frequency_hz,
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_document_that_is_no_gait_says_what_it_lacks() {
        let gait = r#"{ "family": "traveling-sine", "ray_count": 2, "frequency_hz": 2.0,
            "parameters": { "amplitude_deg": 30.0, "phase_deg": 40.0 } }"#;
        let result = format!(r#"{{ "objective": 1.0, "gait": {gait} }}"#);
        assert_eq!(super::Gait::from_json_str(gait), super::Gait::from_json_str(&result));
        let refused = |text: &str| super::Gait::from_json_str(text).unwrap_err().to_string();
        assert!(
            refused(r#"{ "gait": "x" }"#).starts_with("gait: must be a gait document"),
            "{}",
            refused(r#"{ "gait": "x" }"#)
        );
        assert!(refused(r#"{ "objective": 1.0 }"#).starts_with("family: missing: neither a gait document"));
        assert!(
            refused("[1, 2]").starts_with("must be a gait document") && refused("[1, 2]").ends_with("not an array")
        );
        assert!(refused("nope").starts_with("not valid JSON"), "{}", refused("nope"));
    }

    use super::*;
    use finopt_model::TravelingWave;

    fn layout(family: FamilyName, n: usize, k: usize, offset: bool, frequency: bool) -> GaitLayout {
        let series = matches!(family, FamilyName::Fourier | FamilyName::WaveShape);
        let family = GaitFamily::new(family, series.then_some(k), offset && series).unwrap();
        GaitLayout { family, ray_count: n, frequency_is_parameter: frequency }
    }

    fn parameters_for(layout: &GaitLayout, seed: u64) -> Vec<f64> {
        // A deterministic spread of values (degrees), distinct per index.
        (0..layout.parameter_count())
            .map(|p| 5.0 + 20.0 * (((p as u64 + 1) * 2654435761 + seed) % 1000) as f64 / 1000.0 - 8.0)
            .collect()
    }

    #[test]
    fn parameter_counts_match_the_families() {
        assert_eq!(layout(FamilyName::Fourier, 8, 3, false, false).parameter_count(), 48);
        assert_eq!(layout(FamilyName::TravelingSine, 8, 1, false, true).parameter_count(), 3);
        assert_eq!(layout(FamilyName::PerRaySine, 2, 1, false, false).parameter_count(), 3);
        assert_eq!(layout(FamilyName::WaveShape, 16, 4, false, false).parameter_count(), 9);
        for l in [
            layout(FamilyName::Fourier, 3, 2, true, true),
            layout(FamilyName::WaveShape, 4, 3, true, false),
            layout(FamilyName::PerRaySine, 5, 1, false, true),
        ] {
            assert_eq!(l.parameter_names().len(), l.parameter_count());
        }
    }

    #[test]
    fn traveling_sine_matches_the_model_kinematics() {
        let gait = Gait::traveling_sine(4, 30.0, 45.0, 1.5).unwrap();
        let wave = TravelingWave::from_degrees(30.0, 1.5, 45.0);
        let mut scratch = gait.scratch();
        let (mut q, mut qd, mut qdd) = ([0.0; 4], [0.0; 4], [0.0; 4]);
        for j in 0..50 {
            let t = j as f64 * 0.0137;
            gait.motion_at(t, &mut scratch, &mut q, &mut qd, &mut qdd);
            for i in 0..4 {
                let m = wave.ray_motion(i, t);
                assert!((q[i] - m.angle_rad).abs() < 1e-12);
                assert!((qd[i] - m.rate_rad_s).abs() < 1e-10);
                assert!((qdd[i] - m.acceleration_rad_s2).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn slope_and_curvature_are_phase_derivatives_of_the_shape() {
        for l in [
            layout(FamilyName::TravelingSine, 3, 1, false, false),
            layout(FamilyName::PerRaySine, 3, 1, false, false),
            layout(FamilyName::Fourier, 3, 3, true, false),
            layout(FamilyName::WaveShape, 4, 3, true, false),
        ] {
            let p = parameters_for(&l, 7);
            let at = |phase: f64| {
                let mut s = ShapeSample::new(l.ray_count, l.parameter_count());
                l.shape(&p, phase, false, &mut s);
                s
            };
            let h = 1e-5;
            for phase in [0.3, 2.0, 5.5] {
                let (minus, mid, plus) = (at(phase - h), at(phase), at(phase + h));
                for i in 0..l.ray_count {
                    let slope = (plus.value[i] - minus.value[i]) / (2.0 * h);
                    let curvature = (plus.slope[i] - minus.slope[i]) / (2.0 * h);
                    assert!((slope - mid.slope[i]).abs() < 1e-8, "{:?} slope", l.family);
                    assert!((curvature - mid.curvature[i]).abs() < 1e-8, "{:?} curvature", l.family);
                }
            }
        }
    }

    #[test]
    fn parameter_derivatives_match_central_differences() {
        for l in [
            layout(FamilyName::TravelingSine, 3, 1, false, true),
            layout(FamilyName::PerRaySine, 3, 1, false, false),
            layout(FamilyName::Fourier, 3, 2, true, true),
            layout(FamilyName::WaveShape, 4, 3, true, false),
        ] {
            let np = l.parameter_count();
            let p = parameters_for(&l, 11);
            let eval = |p: &[f64], derivatives: bool| {
                let mut s = ShapeSample::new(l.ray_count, np);
                l.shape(p, 1.234, derivatives, &mut s);
                s
            };
            let exact = eval(&p, true);
            let h = 1e-6;
            for k in 0..np {
                let (mut up, mut down) = (p.clone(), p.clone());
                up[k] += h;
                down[k] -= h;
                let (a, b) = (eval(&up, false), eval(&down, false));
                for i in 0..l.ray_count {
                    let fd = |x: &[f64], y: &[f64]| (x[i] - y[i]) / (2.0 * h);
                    let idx = i * np + k;
                    assert!((fd(&a.value, &b.value) - exact.d_value[idx]).abs() < 1e-8, "{:?} value p{k}", l.family);
                    assert!((fd(&a.slope, &b.slope) - exact.d_slope[idx]).abs() < 1e-8, "{:?} slope p{k}", l.family);
                    assert!(
                        (fd(&a.curvature, &b.curvature) - exact.d_curvature[idx]).abs() < 1e-7,
                        "{:?} curvature p{k}",
                        l.family
                    );
                }
            }
        }
    }

    #[test]
    fn one_ray_shapes_are_the_full_shapes() {
        for l in [
            layout(FamilyName::TravelingSine, 3, 1, false, true),
            layout(FamilyName::PerRaySine, 3, 1, false, false),
            layout(FamilyName::Fourier, 3, 2, true, true),
            layout(FamilyName::WaveShape, 4, 3, true, false),
        ] {
            let p = parameters_for(&l, 5);
            let mut s = ShapeSample::new(l.ray_count, l.parameter_count());
            for phase in [0.0, 0.7, 3.9, 6.2] {
                l.shape(&p, phase, false, &mut s);
                for i in 0..l.ray_count {
                    assert_eq!(l.ray_shape(&p, i, phase), [s.value[i], s.slope[i], s.curvature[i]], "{:?}", l.family);
                }
            }
        }
    }

    #[test]
    fn one_harmonic_wave_shape_is_a_traveling_sine() {
        // W = b1 sin θ is A sin θ; the traveling wave W(θ − iφ0).
        let wave_shape = layout(FamilyName::WaveShape, 3, 1, false, false);
        let sine = layout(FamilyName::TravelingSine, 3, 1, false, false);
        let (mut a, mut b) = (ShapeSample::new(3, 3), ShapeSample::new(3, 2));
        wave_shape.shape(&[0.0, 25.0, 40.0], 0.9, false, &mut a);
        sine.shape(&[25.0, 40.0], 0.9, false, &mut b);
        for i in 0..3 {
            assert!((a.value[i] - b.value[i]).abs() < 1e-14);
            assert!((a.slope[i] - b.slope[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn degrees_snap_to_what_was_written() {
        assert_eq!(degrees_of(30f64.to_radians()), 30.0);
        assert_eq!(degrees_of(0.1234567891234f64.to_radians()), 0.1234567891234f64.to_radians().to_degrees());
        let gait = Gait::from_traveling_wave(3, &TravelingWave::from_degrees(30.0, 2.0, 60.0));
        assert_eq!((gait.parameters.clone(), gait.frequency_hz), (vec![30.0, 60.0], 2.0));
    }

    #[test]
    fn documents_round_trip_and_bad_ones_name_the_key() {
        let l = layout(FamilyName::Fourier, 3, 2, true, false);
        let gait = Gait::new(l.clone(), parameters_for(&l, 3), 1.7).unwrap();
        let text = serde_json::to_string_pretty(&gait.to_document()).unwrap();
        assert_eq!(Gait::from_json_str(&text).unwrap(), gait);
        // A result file wrapping the gait is accepted.
        let wrapped = format!("{{\"objective\": 1.0, \"gait\": {text}}}");
        assert_eq!(Gait::from_json_str(&wrapped).unwrap(), gait);

        let bad = text.replace("\"ray2.b1_deg\"", "\"ray2.c1_deg\"");
        let err = Gait::from_json_str(&bad).unwrap_err();
        assert_eq!(err.key, "parameters.ray2.c1_deg");
        let bad = text.replace("\"harmonics\": 2", "\"harmonics\": 0");
        assert_eq!(Gait::from_json_str(&bad).unwrap_err().key, "harmonics");
        let bad = text.replace("\"frequency_hz\": 1.7", "\"frequency_hz\": -1.0");
        assert_eq!(Gait::from_json_str(&bad).unwrap_err().key, "frequency_hz");
        let typed = r#"{"family": "fourier", "ray_count": "2", "frequency_hz": 1, "parameters": {}}"#;
        assert_eq!(Gait::from_json_str(typed).unwrap_err().key, "ray_count", "type errors name the key");
        let unknown = r#"{"family": "square", "ray_count": 2, "frequency_hz": 1, "parameters": {}}"#;
        assert!(Gait::from_json_str(unknown).unwrap_err().reason.contains("square"));
    }
}
