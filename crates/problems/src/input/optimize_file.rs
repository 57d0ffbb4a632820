//! The `[optimize]` and `[limits]` sections of a problem file, and their validation into an
//! [`OptimizationProblem`].
//!
//! ```toml
//! [optimize]
//! family = "fourier"              # traveling-sine | per-ray-sine | fourier | wave-shape
//! harmonics = 3                   # K, fourier and wave-shape only
//! offset = false                  # constant term, fourier and wave-shape only
//! frequency_hz = 2.0              # fixed; or { lower = 0.5, upper = 3.0, start = 2.0 }
//! samples_per_period = 64         # M
//! objective = "mean-thrust"       # or "thrust-per-power"
//! coulomb_smoothing_rad_s = 0.05  # ε of tanh(q̇/ε) for gradient solvers
//! [optimize.bounds]               # [lower, upper] per variable, degrees
//! coefficient_deg = [-45.0, 45.0] # every Fourier coefficient; "a1_deg" = every ray's a1; "ray3.a1_deg" one
//! [optimize.start]
//! traveling_sine = { amplitude_deg = 30.0, phase_deg = 45.0 }  # converted into the family
//! values = { "ray1.b2_deg" = 1.0 }                               # explicit overrides
//! [limits]
//! torque_nm = 0.5                 # or one per ray: [0.5, 0.4, ...]
//! speed_rad_s = 7.0
//! angle_deg = 45.0
//! separation_deg = 60.0
//! mean_thrust_min_n = 0.3
//! mean_power_max_w = 5.0
//! ```

use crate::error::ProblemError;
use crate::gait::{FamilyName, GaitFamily, GaitLayout, fourier, wave_shape};
use crate::optimization::{LimitMode, Limits, Objective, OptimizationProblem, SolverOptions};
use crate::plausible::{
    ANGLE_LIMIT_DEG, POWER_CAP_W, SEPARATION_LIMIT_DEG, SPEED_LIMIT_RAD_S, THRUST_FLOOR_N, TORQUE_LIMIT_NM,
};
use finopt_model::{Fin, FinParams};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Default samples per period M.
pub const DEFAULT_SAMPLES_PER_PERIOD: usize = 64;
/// Default Coulomb smoothing width ε for gradient solvers, rad/s.
pub const DEFAULT_COULOMB_SMOOTHING_RAD_S: f64 = 0.05;

/// `[lower, upper]`: exactly two numbers (serde's `[f64; 2]` would drop extra elements).
fn exact_pair<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<[f64; 2], D::Error> {
    let values = Vec::<f64>::deserialize(deserializer)?;
    <[f64; 2]>::try_from(values.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!("needs exactly two numbers [lower, upper] (got {})", values.len()))
    })
}

/// A `[lower, upper]` per key, each exactly two numbers.
fn exact_pairs<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<BTreeMap<String, [f64; 2]>, D::Error> {
    #[derive(Deserialize)]
    struct Pair(#[serde(deserialize_with = "exact_pair")] [f64; 2]);
    let pairs = BTreeMap::<String, Pair>::deserialize(deserializer)?;
    Ok(pairs.into_iter().map(|(key, pair)| (key, pair.0)).collect())
}

/// An optional `[lower, upper]` of exactly two numbers.
pub(crate) fn optional_exact_pair<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<[f64; 2]>, D::Error> {
    exact_pair(deserializer).map(Some)
}

/// The frequency: fixed, or a bounded variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrequencySpec {
    /// A fixed frequency, Hz.
    Fixed(f64),
    /// A variable frequency within bounds, Hz.
    Free {
        /// Lower bound, Hz.
        lower: f64,
        /// Upper bound, Hz.
        upper: f64,
        /// Starting value, Hz (default: the midpoint).
        start: Option<f64>,
    },
}

/// The table form of [`FrequencySpec::Free`] (unknown keys refused).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FreeFrequency {
    lower: f64,
    upper: f64,
    start: Option<f64>,
}

impl<'de> Deserialize<'de> for FrequencySpec {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = FrequencySpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a frequency in Hz, or a table { lower, upper, start }")
            }
            fn visit_f64<E: serde::de::Error>(self, value: f64) -> Result<FrequencySpec, E> {
                Ok(FrequencySpec::Fixed(value))
            }
            fn visit_i64<E: serde::de::Error>(self, value: i64) -> Result<FrequencySpec, E> {
                Ok(FrequencySpec::Fixed(value as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, value: u64) -> Result<FrequencySpec, E> {
                Ok(FrequencySpec::Fixed(value as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<FrequencySpec, A::Error> {
                let free = FreeFrequency::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(FrequencySpec::Free { lower: free.lower, upper: free.upper, start: free.start })
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// Names of the objectives in files.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectiveName {
    /// Maximize the mean thrust.
    #[default]
    MeanThrust,
    /// Maximize thrust per mean positive mechanical power.
    ThrustPerPower,
}

/// A traveling-sine seed for the start point, converted into the problem's family.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SineSeed {
    /// Amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Phase shift φ0, degrees.
    pub phase_deg: f64,
}

/// The `[optimize.start]` table.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StartSection {
    /// A traveling sine converted into the family.
    pub traveling_sine: Option<SineSeed>,
    /// Explicit values per variable (the same name matching as bounds), overriding the seed.
    #[serde(default)]
    pub values: BTreeMap<String, f64>,
}

/// The `[optimize]` section.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OptimizeSection {
    /// Gait family.
    pub family: FamilyName,
    /// Harmonics K (fourier, wave-shape).
    pub harmonics: Option<usize>,
    /// Constant offset term (fourier, wave-shape).
    #[serde(default)]
    pub offset: bool,
    /// Fixed frequency or bounds.
    pub frequency_hz: FrequencySpec,
    /// Samples per period M (default 64).
    pub samples_per_period: Option<usize>,
    /// Objective (default mean-thrust).
    #[serde(default)]
    pub objective: ObjectiveName,
    /// Coulomb smoothing ε for gradient solvers, rad/s (default 0.05).
    pub coulomb_smoothing_rad_s: Option<f64>,
    /// Bounds per variable name (see the module docs for the matching rules).
    #[serde(default, deserialize_with = "exact_pairs")]
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// Start point.
    #[serde(default)]
    pub start: StartSection,
    /// SQP's settings (`[optimize.sqp]`).
    pub sqp: Option<SqpSection>,
}

/// The `[optimize.sqp]` section: what a user may tune of the SQP solver.
#[derive(Clone, Debug, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct SqpSection {
    /// The iteration cap (1 to [`MAX_SQP_ITERATIONS`]; default 200).
    pub max_iterations: Option<usize>,
    /// BFGS iterations before the exact Hessian (0 to [`MAX_SQP_ITERATIONS`]; default 30).
    pub exact_hessian_after: Option<usize>,
}

/// The largest `optimize.sqp.max_iterations` (and `exact_hessian_after`) a file may give.
pub const MAX_SQP_ITERATIONS: usize = 100_000;

/// One value or one per ray.
#[derive(Clone, Debug, PartialEq)]
pub enum PerRay {
    /// The same value for every ray.
    All(f64),
    /// One value per ray.
    Each(Vec<f64>),
}

impl<'de> Deserialize<'de> for PerRay {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = PerRay;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, or a list of one number per ray")
            }
            fn visit_f64<E: serde::de::Error>(self, value: f64) -> Result<PerRay, E> {
                Ok(PerRay::All(value))
            }
            fn visit_i64<E: serde::de::Error>(self, value: i64) -> Result<PerRay, E> {
                Ok(PerRay::All(value as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, value: u64) -> Result<PerRay, E> {
                Ok(PerRay::All(value as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<PerRay, A::Error> {
                Vec::<f64>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(PerRay::Each)
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// The `[limits]` section.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsSection {
    /// Peak |τ_i|, N m.
    pub torque_nm: Option<PerRay>,
    /// Peak |q̇_i|, rad/s.
    pub speed_rad_s: Option<f64>,
    /// Peak |q_i|, degrees.
    pub angle_deg: Option<f64>,
    /// Peak |q_i − q_{i+1}|, degrees.
    pub separation_deg: Option<f64>,
    /// Floor on mean thrust, N.
    pub mean_thrust_min_n: Option<f64>,
    /// Cap on mean positive mechanical power, W.
    pub mean_power_max_w: Option<f64>,
}

/// How specifically a bound or start key names a variable (higher wins).
fn match_rank(key: &str, variable: &str) -> Option<u8> {
    if key == variable {
        return Some(3);
    }
    let suffix = variable.rsplit('.').next().unwrap_or(variable);
    if key == suffix {
        return Some(2);
    }
    let is_coefficient = suffix == "offset_deg"
        || ((suffix.starts_with('a') || suffix.starts_with('b'))
            && suffix.ends_with("_deg")
            && suffix[1..suffix.len() - 4].chars().all(|c| c.is_ascii_digit())
            && suffix.len() > 5);
    if key == "coefficient_deg" && is_coefficient {
        return Some(1);
    }
    None
}

/// The most specific entry of `table` for `variable`.
fn lookup<'a, T>(table: &'a BTreeMap<String, T>, variable: &str) -> Option<&'a T> {
    table
        .iter()
        .filter_map(|(key, value)| match_rank(key, variable).map(|rank| (rank, value)))
        .max_by_key(|(rank, _)| *rank)
        .map(|(_, value)| value)
}

/// A limit: a finite number > 0 inside its plausible range (the range named when it is not).
fn plausible_limit(
    origin: &str,
    key: &str,
    value: Option<f64>,
    plausible: crate::plausible::PlausibleRange,
) -> Result<Option<f64>, ProblemError> {
    let invalid = |reason: String| ProblemError::Invalid { origin: origin.to_string(), key: key.to_string(), reason };
    match value {
        Some(v) if !(v.is_finite() && v > 0.0) => {
            Err(invalid(format!("must be a finite number > 0 (got {})", crate::error::compact_number(v))))
        }
        Some(v) if !plausible.contains(v) => Err(invalid(plausible.check(v).err().unwrap_or_default())),
        other => Ok(other),
    }
}

/// Builds the optimization problem of a problem file's `[optimize]` and `[limits]` sections.
pub fn build_optimization(
    origin: &str,
    name: &str,
    fin_params: &FinParams,
    section: &OptimizeSection,
    limits: &Limits,
) -> Result<OptimizationProblem, ProblemError> {
    let invalid =
        |key: &str, reason: String| ProblemError::Invalid { origin: origin.to_string(), key: key.to_string(), reason };
    let n = fin_params.rays.len();
    let family = GaitFamily::new(section.family, section.harmonics, section.offset)
        .map_err(|e| invalid(&format!("optimize.{}", e.key), e.reason))?;
    let (fixed_frequency_hz, frequency_bounds) = frequency_of(section.frequency_hz, &invalid)?;
    let layout = GaitLayout { family, ray_count: n, frequency_is_parameter: frequency_bounds.is_some() };
    layout.validate().map_err(|e| invalid(&format!("optimize.{}", e.key), e.reason))?;
    let samples_per_period = section.samples_per_period.unwrap_or(DEFAULT_SAMPLES_PER_PERIOD);
    if samples_per_period < 4 {
        return Err(invalid("optimize.samples_per_period", format!("must be ≥ 4 (got {samples_per_period})")));
    }
    check_evaluation_memory(&layout, samples_per_period, limits, &invalid)?;
    let smoothing = section.coulomb_smoothing_rad_s.unwrap_or(DEFAULT_COULOMB_SMOOTHING_RAD_S);
    if !(smoothing.is_finite() && smoothing > 0.0) {
        return Err(invalid(
            "optimize.coulomb_smoothing_rad_s",
            format!("must be a finite number > 0 (got {smoothing})"),
        ));
    }

    // Bounds: every shape variable needs one; the frequency's come from frequency_hz.
    let names = layout.parameter_names();
    let (lower, upper) = bounds_of(section, &layout, &names, frequency_bounds, &invalid)?;

    let start = start_of(section, &layout, &names, &lower, &upper, &invalid)?;

    let limits = limits.clone();

    let fin = Fin::new(FinParams { coulomb_smoothing_rad_s: 0.0, ..fin_params.clone() })
        .map_err(|e| invalid("fin", e.to_string()))?;
    let smoothed_fin = fin.with_coulomb_smoothing(smoothing).map_err(|e| invalid("optimize", e.to_string()))?;
    Ok(OptimizationProblem {
        name: name.to_string(),
        fin,
        smoothed_fin,
        layout,
        fixed_frequency_hz,
        variable_names: names,
        lower,
        upper,
        start,
        samples_per_period,
        objective: match section.objective {
            ObjectiveName::MeanThrust => Objective::MeanThrust,
            ObjectiveName::ThrustPerPower => Objective::ThrustPerPower,
        },
        limits,
        limit_mode: LimitMode::Continuous,
        solver_options: solver_options(section.sqp.as_ref(), &invalid)?,
    })
}

/// The type of the error builder of a key and a reason.
type Invalid<'a> = &'a dyn Fn(&str, String) -> ProblemError;

/// A free frequency's `(lower, upper, start)`, Hz.
type FrequencyBounds = (f64, f64, f64);

/// The fixed frequency, or the start and bounds of a free one.
fn frequency_of(frequency: FrequencySpec, invalid: Invalid) -> Result<(f64, Option<FrequencyBounds>), ProblemError> {
    Ok(match frequency {
        FrequencySpec::Fixed(f) => {
            if !(f.is_finite() && f > 0.0) {
                return Err(invalid("optimize.frequency_hz", format!("must be a finite number > 0 (got {f})")));
            }
            (f, None)
        }
        FrequencySpec::Free { lower, upper, start } => {
            if !(lower.is_finite() && lower > 0.0) {
                return Err(invalid(
                    "optimize.frequency_hz.lower",
                    format!("must be a finite number > 0 (got {lower})"),
                ));
            }
            if !upper.is_finite() || upper < lower {
                return Err(invalid("optimize.frequency_hz.upper", format!("must be ≥ lower = {lower} (got {upper})")));
            }
            let start = start.unwrap_or(0.5 * (lower + upper));
            if !(lower..=upper).contains(&start) {
                return Err(invalid(
                    "optimize.frequency_hz.start",
                    format!("{start} is outside the bounds [{lower}, {upper}]"),
                ));
            }
            (start, Some((lower, upper, start)))
        }
    })
}

/// Refuses sizes whose evaluation would not fit in memory, before any of it is built.
fn check_evaluation_memory(
    layout: &GaitLayout,
    samples_per_period: usize,
    limits: &Limits,
    invalid: Invalid,
) -> Result<(), ProblemError> {
    let n = layout.ray_count;
    let variables = layout.parameter_count_estimate();
    let rows_per_sample = crate::constraints::ConstraintLayout::new(limits, n).rows_per_sample() as f64;
    // A row touches three rays' coefficients (a torque) for the Fourier family, all else.
    let row_width = match layout.family {
        GaitFamily::Fourier(series) => 3.0 * series.coefficient_count() as f64 + 1.0,
        _ => variables,
    };
    let bytes = crate::memory::evaluation_bytes(samples_per_period as f64, rows_per_sample, row_width, variables);
    let what = format!(
        "optimizing {variables} variables at {samples_per_period} samples per period ({} constraint rows)",
        samples_per_period as f64 * rows_per_sample
    );
    crate::memory::check_fits(bytes, &what).map_err(|reason| {
        let key = if samples_per_period > DEFAULT_SAMPLES_PER_PERIOD && variables < 1e4 {
            "optimize.samples_per_period"
        } else if layout.family.series().is_some() && layout.harmonics() > 64 {
            "optimize.harmonics"
        } else {
            "fin.ray_count"
        };
        invalid(key, reason)
    })
}

/// Every variable's bounds `(lower, upper)`: `[optimize.bounds]` for the shape variables (each
/// matched, finite, ordered and plausible), then the frequency's.
fn bounds_of(
    section: &OptimizeSection,
    layout: &GaitLayout,
    names: &[String],
    frequency_bounds: Option<FrequencyBounds>,
    invalid: Invalid,
) -> Result<(Vec<f64>, Vec<f64>), ProblemError> {
    let shape_count = layout.shape_parameter_count();
    for key in section.bounds.keys() {
        if !names[..shape_count].iter().any(|v| match_rank(key, v).is_some()) {
            return Err(invalid(
                &format!("optimize.bounds.{key}"),
                format!(
                    "matches no variable of the {} family (variables: {})",
                    section.family.name(),
                    names.join(", ")
                ),
            ));
        }
    }
    let mut lower = Vec::with_capacity(names.len());
    let mut upper = Vec::with_capacity(names.len());
    for name in &names[..shape_count] {
        let [lo, hi] = *lookup(&section.bounds, name).ok_or_else(|| {
            invalid(&format!("optimize.bounds.{name}"), "missing: every variable needs bounds".into())
        })?;
        if !lo.is_finite() || !hi.is_finite() {
            return Err(invalid(&format!("optimize.bounds.{name}"), format!("must be finite (got [{lo}, {hi}])")));
        }
        if lo > hi {
            return Err(invalid(&format!("optimize.bounds.{name}"), format!("lower {lo} > upper {hi}")));
        }
        // The gait's plausible ranges (as a gait file's): every gait inside the bounds is one.
        let range =
            if name.ends_with("phase_deg") { &crate::plausible::PHASE_DEG } else { &crate::plausible::AMPLITUDE_DEG };
        for bound in [lo, hi] {
            range.check(bound).map_err(|reason| invalid(&format!("optimize.bounds.{name}"), reason))?;
        }
        lower.push(lo);
        upper.push(hi);
    }
    if let Some((lo, hi, _)) = frequency_bounds {
        lower.push(lo);
        upper.push(hi);
    }

    Ok((lower, upper))
}

/// The start: the traveling-sine seed converted, else the bounds' midpoints; then the
/// `[optimize.start.values]` overrides; inside the bounds.
fn start_of(
    section: &OptimizeSection,
    layout: &GaitLayout,
    names: &[String],
    lower: &[f64],
    upper: &[f64],
    invalid: Invalid,
) -> Result<Vec<f64>, ProblemError> {
    let shape_count = layout.shape_parameter_count();
    let mut start: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| 0.5 * (l + u)).collect();
    if let Some(seed) = section.start.traveling_sine {
        if !seed.amplitude_deg.is_finite() || !seed.phase_deg.is_finite() {
            return Err(invalid("optimize.start.traveling_sine", "must be finite numbers".into()));
        }
        start[..shape_count].copy_from_slice(&sine_in_family(layout, seed));
    }
    for (key, value) in &section.start.values {
        if !value.is_finite() {
            return Err(invalid(&format!("optimize.start.values.{key}"), format!("must be finite (got {value})")));
        }
        if !names[..shape_count].iter().any(|v| match_rank(key, v).is_some()) {
            return Err(invalid(&format!("optimize.start.values.{key}"), "matches no variable".into()));
        }
    }
    for (k, name) in names[..shape_count].iter().enumerate() {
        if let Some(value) = lookup(&section.start.values, name) {
            start[k] = *value;
        }
    }
    for (k, name) in names.iter().enumerate() {
        if !(lower[k]..=upper[k]).contains(&start[k]) {
            return Err(invalid(
                "optimize.start",
                format!("{name} = {} is outside its bounds [{}, {}]", start[k], lower[k], upper[k]),
            ));
        }
    }

    Ok(start)
}

/// The solver settings of `[optimize.sqp]`, each checked against its range.
fn solver_options(
    sqp: Option<&SqpSection>,
    invalid: &dyn Fn(&str, String) -> ProblemError,
) -> Result<SolverOptions, ProblemError> {
    let Some(sqp) = sqp else { return Ok(SolverOptions::default()) };
    let check = |key: &str, value: Option<usize>, low: usize| match value {
        Some(v) if !(low..=MAX_SQP_ITERATIONS).contains(&v) => {
            Err(invalid(&format!("optimize.sqp.{key}"), format!("must be in [{low}, {MAX_SQP_ITERATIONS}] (got {v})")))
        }
        _ => Ok(value),
    };
    Ok(SolverOptions {
        sqp_max_iterations: check("max_iterations", sqp.max_iterations, 1)?,
        sqp_exact_hessian_after: check("exact_hessian_after", sqp.exact_hessian_after, 0)?,
    })
}

/// The shape parameters of `A sin(θ − iφ0)` in a family (exact for every family).
pub fn sine_in_family(layout: &GaitLayout, seed: SineSeed) -> Vec<f64> {
    let n = layout.ray_count;
    let (a, phi) = (seed.amplitude_deg, seed.phase_deg);
    let mut out = vec![0.0; layout.shape_parameter_count()];
    match layout.family {
        GaitFamily::TravelingSine => {
            out[0] = a;
            out[1] = phi;
        }
        GaitFamily::PerRaySine => {
            for i in 0..n {
                out[i] = a;
                if i > 0 {
                    out[n + i - 1] = i as f64 * phi;
                }
            }
        }
        GaitFamily::Fourier(series) => {
            // A sin(θ − iφ0) = −A sin(iφ0) cos θ + A cos(iφ0) sin θ.
            for i in 0..n {
                let first = fourier::first_coefficient(&series, i) + usize::from(series.offset);
                let lag = (i as f64 * phi).to_radians();
                out[first] = -a * lag.sin();
                out[first + 1] = a * lag.cos();
            }
        }
        GaitFamily::WaveShape(series) => {
            let first = usize::from(series.offset);
            out[first + 1] = a; // b1
            out[wave_shape::phase_index(&series)] = phi;
        }
    }
    out
}

/// Validates the `[limits]` section for a fin of `ray_count` rays (each limit > 0 and inside its
/// plausible range, [`crate::plausible`]).
pub fn parse_limits(origin: &str, ray_count: usize, limits: &LimitsSection) -> Result<Limits, ProblemError> {
    let n = ray_count;
    let invalid =
        |key: &str, reason: String| ProblemError::Invalid { origin: origin.to_string(), key: key.to_string(), reason };
    let torque_nm = match &limits.torque_nm {
        None => None,
        Some(PerRay::All(v)) => Some(vec![*v; n]),
        Some(PerRay::Each(list)) => {
            if list.len() != n {
                return Err(invalid("limits.torque_nm", format!("needs one value per ray ({n}), got {}", list.len())));
            }
            Some(list.clone())
        }
    };
    if let Some(list) = &torque_nm {
        for (i, v) in list.iter().enumerate() {
            plausible_limit(origin, &format!("limits.torque_nm[{i}]"), Some(*v), TORQUE_LIMIT_NM)?;
        }
    }
    Ok(Limits {
        uncertainty: None,
        mean_thrust_demand: None,
        torque_nm,
        speed_rad_s: plausible_limit(origin, "limits.speed_rad_s", limits.speed_rad_s, SPEED_LIMIT_RAD_S)?,
        angle_rad: plausible_limit(origin, "limits.angle_deg", limits.angle_deg, ANGLE_LIMIT_DEG)?.map(f64::to_radians),
        separation_rad: plausible_limit(origin, "limits.separation_deg", limits.separation_deg, SEPARATION_LIMIT_DEG)?
            .map(f64::to_radians),
        mean_thrust_min_n: plausible_limit(
            origin,
            "limits.mean_thrust_min_n",
            limits.mean_thrust_min_n,
            THRUST_FLOOR_N,
        )?,
        mean_power_max_w: plausible_limit(origin, "limits.mean_power_max_w", limits.mean_power_max_w, POWER_CAP_W)?,
    })
}
