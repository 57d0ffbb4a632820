//! Which gait a run plays, decided once for every command: a gait file, else the traveling
//! sine `q_i = A sin(2πft − (i−1)φ0)` of the given settings with the problem's `[gait]`
//! filling the unset ones, else the problem's default gait ([`Problem::default_gait`]).

use finopt_problems::gait::{FamilyName, Gait, GaitError, GaitFamily};
use finopt_problems::{GaitSource, Problem};
use std::path::PathBuf;

/// Why no gait could be chosen. Keys are the settings' names (`amplitude_deg`, …).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GaitChoiceError {
    /// No gait was given and the problem implies none.
    #[error("the problem has neither an [optimize] nor a [gait] section")]
    NoGait,
    /// Some traveling-sine settings were given, the others have no default.
    #[error(
        "the problem has no [gait] section, so amplitude_deg, frequency_hz and phase_deg are all required (missing: \
         {})",
        missing.join(", ")
    )]
    MissingWave {
        /// The settings not given, in the order amplitude_deg, frequency_hz, phase_deg.
        missing: Vec<&'static str>,
    },
    /// A setting is out of range.
    #[error("{key}: {reason}")]
    Invalid {
        /// The setting, e.g. `frequency_hz`.
        key: String,
        /// Why.
        reason: String,
    },
    /// The gait does not fit the fin.
    #[error("ray_count: the gait has {gait} rays, the fin has {fin}")]
    RayCount {
        /// Rays of the gait.
        gait: usize,
        /// Rays of the fin.
        fin: usize,
    },
}

/// A traveling sine in the units of a problem file: degrees and hertz.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelingSine {
    /// Ray amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift between neighbouring rays φ0, degrees.
    pub phase_deg: f64,
}

impl TravelingSine {
    /// The problem's `[gait]`, its degrees as written (None without that section).
    pub fn of_problem(problem: &Problem) -> Option<Self> {
        let gait = Gait::from_traveling_wave(problem.ray_count(), problem.gait.as_ref()?);
        sine_parameters(&gait).map(|(amplitude_deg, phase_deg)| Self {
            amplitude_deg,
            frequency_hz: gait.frequency_hz,
            phase_deg,
        })
    }

    /// The gait on `ray_count` rays; the angles must be finite, the frequency finite and > 0.
    pub fn gait(self, ray_count: usize) -> Result<Gait, GaitChoiceError> {
        for (key, value) in [("amplitude_deg", self.amplitude_deg), ("phase_deg", self.phase_deg)] {
            if !value.is_finite() {
                let reason = format!("must be a finite number (got {value})");
                return Err(GaitChoiceError::Invalid { key: key.to_string(), reason });
            }
        }
        Gait::traveling_sine(ray_count, self.amplitude_deg, self.phase_deg, self.frequency_hz)
            .map_err(|e| GaitChoiceError::Invalid { key: e.key, reason: e.reason })
    }
}

/// What a command was given to choose its gait from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GaitRequest {
    /// A gait read from a file, with the file's path.
    pub file: Option<(PathBuf, Gait)>,
    /// Traveling sine: amplitude A, degrees.
    pub amplitude_deg: Option<f64>,
    /// Traveling sine: frequency f, Hz.
    pub frequency_hz: Option<f64>,
    /// Traveling sine: phase shift φ0, degrees.
    pub phase_deg: Option<f64>,
}

/// Where the chosen gait came from.
#[derive(Clone, Debug, PartialEq)]
pub enum GaitOrigin {
    /// A gait file.
    File(PathBuf),
    /// The traveling-sine settings (the problem's `[gait]` filling unset ones).
    Flags,
    /// The problem's `[optimize]` start point or `[gait]`.
    Problem(GaitSource),
}

impl GaitOrigin {
    /// The summaries' `gait_source`: `file`, `flags`, `optimize.start` or `gait`.
    pub fn key(&self) -> &'static str {
        match self {
            Self::File(_) => "file",
            Self::Flags => "flags",
            Self::Problem(source) => source.name(),
        }
    }

    /// For the console: `from g.json`, `from the flags`, or the problem's section.
    pub fn text(&self) -> String {
        match self {
            Self::File(path) => format!("from {}", path.display()),
            Self::Flags => "from the flags".to_string(),
            Self::Problem(GaitSource::OptimizeStart) => "the problem's [optimize] start point".to_string(),
            Self::Problem(GaitSource::GaitSection) => "the problem's [gait]".to_string(),
        }
    }
}

/// Checks that a gait has the fin's `ray_count` rays.
pub fn check_ray_count(gait: &Gait, ray_count: usize) -> Result<(), GaitChoiceError> {
    if gait.ray_count() != ray_count {
        return Err(GaitChoiceError::RayCount { gait: gait.ray_count(), fin: ray_count });
    }
    Ok(())
}

/// Chooses the gait: the file, else the traveling-sine settings over the problem's `[gait]`,
/// else the problem's `[optimize]` start point, else its `[gait]`.
pub fn resolve_gait(problem: &Problem, request: GaitRequest) -> Result<(Gait, GaitOrigin), GaitChoiceError> {
    let n = problem.ray_count();
    if let Some((path, gait)) = request.file {
        check_ray_count(&gait, n)?;
        return Ok((gait, GaitOrigin::File(path)));
    }
    let given = [request.amplitude_deg, request.frequency_hz, request.phase_deg];
    if given.iter().all(Option::is_none) {
        return problem
            .default_gait()
            .map(|(gait, source)| (gait, GaitOrigin::Problem(source)))
            .ok_or(GaitChoiceError::NoGait);
    }
    let wave = match TravelingSine::of_problem(problem) {
        Some(wave) => TravelingSine {
            amplitude_deg: request.amplitude_deg.unwrap_or(wave.amplitude_deg),
            frequency_hz: request.frequency_hz.unwrap_or(wave.frequency_hz),
            phase_deg: request.phase_deg.unwrap_or(wave.phase_deg),
        },
        None => match given {
            [Some(amplitude_deg), Some(frequency_hz), Some(phase_deg)] => {
                TravelingSine { amplitude_deg, frequency_hz, phase_deg }
            }
            _ => {
                let keys = ["amplitude_deg", "frequency_hz", "phase_deg"];
                let missing = keys.into_iter().zip(given).filter(|(_, v)| v.is_none()).map(|(k, _)| k).collect();
                return Err(GaitChoiceError::MissingWave { missing });
            }
        },
    };
    Ok((wave.gait(n)?, GaitOrigin::Flags))
}

/// A gait in one line: `A = 30°, f = 2 Hz, φ0 = 60°`, `Fourier K = 2 per ray, f = 2 Hz`, ….
pub use finopt_problems::gait::describe;

/// The family names accepted in gait files.
const FAMILIES: [FamilyName; 4] =
    [FamilyName::TravelingSine, FamilyName::PerRaySine, FamilyName::Fourier, FamilyName::WaveShape];

/// Reads a gait document (JSON, any family; an optimizer's result file through its `gait`
/// field). Errors name the key, an unknown family too: `family: unknown gait family "square"`.
pub fn parse_gait(text: &str) -> Result<Gait, GaitError> {
    // The problems crate names every key but an unknown family (a serde enum error has no
    // field name), so that one is checked here first.
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(text)
        && let Ok(document) = finopt_problems::gait::gait_document_of(&value)
        && let Some(family) = document.get("family")
    {
        let known: Vec<&str> = FAMILIES.iter().map(|f| f.name()).collect();
        if !family.as_str().is_some_and(|name| known.contains(&name)) {
            let family = finopt_problems::error::shorten(&family.to_string());
            let reason = format!("unknown gait family {family} (expected one of {})", known.join(", "));
            return Err(GaitError { key: "family".to_string(), reason });
        }
    }
    Gait::from_json_str(text)
}

/// The amplitude and phase of a traveling-sine gait, degrees (None for other families).
pub fn sine_parameters(gait: &Gait) -> Option<(f64, f64)> {
    match (gait.layout.family, gait.parameters.as_slice()) {
        (GaitFamily::TravelingSine, [amplitude, phase]) => Some((*amplitude, *phase)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper(gait_section: bool) -> Problem {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../problems/two_ray_paper.toml");
        let mut problem = Problem::from_path(path).unwrap();
        if !gait_section {
            problem.gait = None;
        }
        problem
    }

    #[test]
    fn problem_degrees_come_back_as_written() {
        let wave = TravelingSine::of_problem(&paper(true)).unwrap();
        assert_eq!(wave, TravelingSine { amplitude_deg: 30.0, frequency_hz: 2.0, phase_deg: 60.0 });
        let gait = wave.gait(3).unwrap();
        assert_eq!(describe(&gait), "A = 30°, f = 2 Hz, φ0 = 60°");
        assert_eq!(sine_parameters(&gait), Some((30.0, 60.0)));
    }

    #[test]
    fn gait_documents_name_the_key() {
        let err =
            parse_gait(r#"{"family": "square", "ray_count": 2, "frequency_hz": 1, "parameters": {}}"#).unwrap_err();
        let err = err.to_string();
        assert!(err.starts_with("family: unknown gait family \"square\"") && err.contains("fourier"), "{err}");
        let wrapped = r#"{"gait": {"family": 3, "ray_count": 2, "frequency_hz": 1, "parameters": {}}}"#;
        assert!(parse_gait(wrapped).unwrap_err().to_string().starts_with("family: unknown gait family 3"));
        let sine =
            r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 1, "parameters": {"amplitude_deg": 30}}"#;
        assert!(parse_gait(sine).unwrap_err().to_string().starts_with("parameters.phase_deg: missing"));
    }

    #[test]
    fn files_then_settings_over_the_gait_section_then_the_default() {
        let problem = paper(true);
        let file = Gait::traveling_sine(2, 10.0, 20.0, 1.0).unwrap();
        let request = GaitRequest { file: Some(("g.json".into(), file.clone())), ..GaitRequest::default() };
        assert_eq!(resolve_gait(&problem, request).unwrap(), (file, GaitOrigin::File("g.json".into())));
        let request = GaitRequest { phase_deg: Some(90.0), ..GaitRequest::default() };
        let (gait, origin) = resolve_gait(&problem, request).unwrap();
        assert_eq!((gait.parameters, gait.frequency_hz, origin), (vec![30.0, 90.0], 2.0, GaitOrigin::Flags));
        let (_, origin) = resolve_gait(&problem, GaitRequest::default()).unwrap();
        assert_eq!(origin.key(), "gait");

        let gaitless = paper(false);
        assert_eq!(resolve_gait(&gaitless, GaitRequest::default()), Err(GaitChoiceError::NoGait));
        let request = GaitRequest { amplitude_deg: Some(30.0), ..GaitRequest::default() };
        let err = resolve_gait(&gaitless, request).unwrap_err();
        assert_eq!(err, GaitChoiceError::MissingWave { missing: vec!["frequency_hz", "phase_deg"] });
        let request = GaitRequest { frequency_hz: Some(0.0), ..GaitRequest::default() };
        let err = resolve_gait(&problem, request).unwrap_err().to_string();
        assert_eq!(err, "frequency_hz: must be a finite number > 0 (got 0)");
        let request = GaitRequest { amplitude_deg: Some(f64::NAN), frequency_hz: Some(0.0), ..GaitRequest::default() };
        assert!(resolve_gait(&problem, request).unwrap_err().to_string().starts_with("amplitude_deg: "));
        let three = Gait::traveling_sine(3, 10.0, 20.0, 1.0).unwrap();
        let request = GaitRequest { file: Some(("g.json".into(), three)), ..GaitRequest::default() };
        assert_eq!(resolve_gait(&problem, request), Err(GaitChoiceError::RayCount { gait: 3, fin: 2 }));
    }
}
