//! Gaits on the command line: the traveling-wave flags, gait files (`--gait GAIT.json`) and a
//! one-line description of any gait for outputs.

use anyhow::{Context, Result, bail};
use finopt_model::TravelingWave;
use finopt_problems::gait::degrees_of;
use finopt_problems::gait::{Gait, GaitFamily, GaitLayout};
use std::path::Path;

/// A traveling sine `q_i = A sin(2πft − (i−1)φ0)` as the user sees it: degrees and hertz.
///
/// A problem file's `[gait]` reaches the CLI as a [`TravelingWave`] in radians; its degrees are
/// recovered as written (30° stays 30, see [`degrees_of`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineGait {
    /// Ray amplitude A, degrees.
    pub amplitude_deg: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Phase shift between neighbouring rays φ0, degrees.
    pub phase_deg: f64,
}

impl SineGait {
    /// The problem crate's wave, in degrees.
    pub fn from_wave(wave: &TravelingWave) -> Self {
        Self {
            amplitude_deg: degrees_of(wave.amplitude_rad),
            frequency_hz: wave.frequency_hz,
            phase_deg: degrees_of(wave.phase_shift_rad),
        }
    }

    /// The gait on a fin of `ray_count` rays (the values must be finite, f > 0: see
    /// [`check_sine_flags`]).
    pub fn to_gait(self, ray_count: usize) -> Gait {
        Gait {
            layout: GaitLayout {
                family: GaitFamily::TravelingSine,
                ray_count,
                harmonics: 1,
                offset: false,
                frequency_is_parameter: false,
            },
            parameters: vec![self.amplitude_deg, self.phase_deg],
            frequency_hz: self.frequency_hz,
        }
    }
}

/// Rejects NaN/infinite angles and a non-positive or non-finite frequency, naming the flag.
pub fn check_sine_flags(gait: &SineGait) -> Result<()> {
    for (flag, value) in [("--amplitude-deg", gait.amplitude_deg), ("--phase-deg", gait.phase_deg)] {
        if !value.is_finite() {
            bail!("{flag}: must be a finite number (got {value})");
        }
    }
    let f = gait.frequency_hz;
    if !(f.is_finite() && f > 0.0) {
        bail!("--frequency-hz: must be a finite number > 0 (got {f})");
    }
    Ok(())
}

/// The family names accepted in gait files.
const FAMILIES: [GaitFamily; 4] =
    [GaitFamily::TravelingSine, GaitFamily::PerRaySine, GaitFamily::Fourier, GaitFamily::WaveShape];

/// Reads a gait file (JSON, any family; an optimizer's result file is read through its `gait`
/// field). Errors name the flag, the file and the key: `--gait g.json: harmonics: must be ≥ 1`.
pub fn read_gait_file(path: &Path) -> Result<Gait> {
    let origin = format!("--gait {}", path.display());
    let text = std::fs::read_to_string(path).with_context(|| format!("--gait: cannot read {}", path.display()))?;
    // The problems crate names every key but an unknown family (a serde enum error has no
    // field name), so that one is checked here first.
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(&text) {
        let document = match value.get("gait") {
            Some(inner) if value.get("family").is_none() => inner,
            _ => &value,
        };
        if let Some(family) = document.get("family") {
            let known: Vec<&str> = FAMILIES.iter().map(|f| f.name()).collect();
            match family.as_str() {
                Some(name) if known.contains(&name) => {}
                _ => bail!("{origin}: family: unknown gait family {family} (expected one of {})", known.join(", ")),
            }
        }
    }
    Gait::from_json_str(&text).map_err(|e| anyhow::anyhow!("{origin}: {e}"))
}

/// Checks that a gait file's gait fits the problem's fin.
pub fn check_ray_count(path: &Path, gait: &Gait, problem_name: &str, ray_count: usize) -> Result<()> {
    if gait.ray_count() != ray_count {
        bail!(
            "--gait {}: ray_count: the gait has {} rays, the fin of problem {problem_name} has {ray_count}",
            path.display(),
            gait.ray_count()
        );
    }
    Ok(())
}

/// The amplitude and phase of a traveling-sine gait, degrees (None for other families).
pub fn sine_parameters(gait: &Gait) -> Option<(f64, f64)> {
    match (gait.layout.family, gait.parameters.as_slice()) {
        (GaitFamily::TravelingSine, [amplitude, phase]) => Some((*amplitude, *phase)),
        _ => None,
    }
}

/// A one-line description: `A = 30°, f = 2 Hz, φ0 = 60°` for a traveling sine, else the family,
/// its size and the frequency (`Fourier K = 3 per ray, f = 2 Hz`).
pub fn describe(gait: &Gait) -> String {
    let l = &gait.layout;
    let f = gait.frequency_hz;
    let offset = if l.offset { " with offset" } else { "" };
    match l.family {
        GaitFamily::TravelingSine => {
            let (a, p) = sine_parameters(gait).unwrap_or((f64::NAN, f64::NAN));
            format!("A = {a}°, f = {f} Hz, φ0 = {p}°")
        }
        GaitFamily::PerRaySine => format!("per-ray sine, f = {f} Hz"),
        GaitFamily::Fourier => format!("Fourier K = {} per ray{offset}, f = {f} Hz", l.harmonics),
        GaitFamily::WaveShape => {
            let phase = gait.parameters.last().copied().unwrap_or(f64::NAN);
            format!("wave shape K = {}{offset}, φ0 = {phase}°, f = {f} Hz", l.harmonics)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problem_degrees_come_back_as_written() {
        let wave = TravelingWave::from_degrees(30.0, 2.0, 60.0);
        let gait = SineGait::from_wave(&wave);
        assert_eq!((gait.amplitude_deg, gait.frequency_hz, gait.phase_deg), (30.0, 2.0, 60.0));
        let gait = gait.to_gait(3);
        assert_eq!(describe(&gait), "A = 30°, f = 2 Hz, φ0 = 60°");
        assert_eq!(sine_parameters(&gait), Some((30.0, 60.0)));
        assert_eq!(Gait::from_document(&gait.to_document()).unwrap(), gait);
    }

    #[test]
    fn gait_files_name_the_key() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("g.json");
        std::fs::write(&file, r#"{"family": "square", "ray_count": 2, "frequency_hz": 1, "parameters": {}}"#).unwrap();
        let err = read_gait_file(&file).unwrap_err().to_string();
        assert!(err.contains("family: unknown gait family \"square\"") && err.contains("fourier"), "{err}");
        std::fs::write(&file, r#"{"gait": {"family": 3, "ray_count": 2, "frequency_hz": 1, "parameters": {}}}"#)
            .unwrap();
        assert!(read_gait_file(&file).unwrap_err().to_string().contains("family: unknown gait family 3"));
        std::fs::write(
            &file,
            r#"{"family": "traveling-sine", "ray_count": 2, "frequency_hz": 1, "parameters": {"amplitude_deg": 30}}"#,
        )
        .unwrap();
        let err = read_gait_file(&file).unwrap_err().to_string();
        assert!(err.contains("g.json: parameters.phase_deg: missing"), "{err}");
        let err = read_gait_file(&dir.path().join("none.json")).unwrap_err();
        assert!(format!("{err:#}").starts_with("--gait: cannot read"), "{err:#}");
    }
}
