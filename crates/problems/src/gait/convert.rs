//! A gait carried over to another family (or other sizes) when that family represents the same
//! motion exactly: a traveling sine is a per-ray sine with `A_i = A`, `φ_i = iφ0`, and a wave
//! shape `W(θ) = A sin θ`; every family is a per-ray Fourier series with
//! `A sin(θ − λ) = −A sin λ cos θ + A cos λ sin θ` and, for a shape shifted by `δ = iφ0`,
//! `a cos k(θ−δ) + b sin k(θ−δ) = (a cos kδ − b sin kδ) cos kθ + (a sin kδ + b cos kδ) sin kθ`.
//!
//! Each ray's motion goes through that Fourier form; the target family reads its parameters from
//! it, and the result is accepted only if it plays the same angles: both gaits are compared at
//! more phases than their harmonics can hide between (`4 (K + 1)`, at least 64).

use super::{DEG, Gait, GaitError, GaitFamily, GaitLayout, Series, gait_error, wave_shape};

/// One ray's motion as a Fourier series in degrees: `c0 + Σ a_k cos kθ + b_k sin kθ`.
#[derive(Clone, Debug, PartialEq)]
struct RaySeries {
    /// Constant term c0, degrees.
    offset_deg: f64,
    /// `(a_k, b_k)` for k = 1.., degrees.
    harmonics_deg: Vec<(f64, f64)>,
}

/// The series of a sine `A sin(θ − λ)` (degrees).
fn sine_series(amplitude_deg: f64, lag_deg: f64) -> RaySeries {
    let (sin, cos) = (lag_deg * DEG).sin_cos();
    RaySeries { offset_deg: 0.0, harmonics_deg: vec![(-amplitude_deg * sin, amplitude_deg * cos)] }
}

/// The coefficients `parameters[first..]` of a series with sizes `series`, shifted by `lag` rad.
fn shifted_series(series: &Series, parameters: &[f64], first: usize, lag: f64) -> RaySeries {
    let mut index = first;
    let offset_deg = if series.offset {
        index += 1;
        parameters[first]
    } else {
        0.0
    };
    let harmonics_deg = (1..=series.harmonics)
        .map(|k| {
            let (a, b) = (parameters[index + 2 * (k - 1)], parameters[index + 2 * (k - 1) + 1]);
            let (sin, cos) = (k as f64 * lag).sin_cos();
            (a * cos - b * sin, a * sin + b * cos)
        })
        .collect();
    RaySeries { offset_deg, harmonics_deg }
}

/// Every ray of `gait` as a Fourier series.
fn ray_series(gait: &Gait) -> Vec<RaySeries> {
    let layout = &gait.layout;
    let p = &gait.parameters;
    (0..layout.ray_count)
        .map(|ray| match layout.family {
            GaitFamily::TravelingSine | GaitFamily::PerRaySine => {
                let (amplitude, lag) = layout.sine_of(p, ray).expect("a sine family");
                sine_series(amplitude / DEG, lag / DEG)
            }
            GaitFamily::Fourier(series) => {
                shifted_series(&series, p, super::fourier::first_coefficient(&series, ray), 0.0)
            }
            GaitFamily::WaveShape(series) => shifted_series(&series, p, 0, wave_shape::lag(&series, p, ray)),
        })
        .collect()
}

/// `(a_k, b_k)` of a ray, zero beyond its harmonics.
fn harmonic(ray: &RaySeries, k: usize) -> (f64, f64) {
    ray.harmonics_deg.get(k - 1).copied().unwrap_or((0.0, 0.0))
}

/// The amplitude and lag (degrees) of a ray that is a pure first harmonic.
fn amplitude_and_lag_deg(ray: &RaySeries) -> (f64, f64) {
    let (a, b) = harmonic(ray, 1);
    (a.hypot(b), (-a).atan2(b) / DEG)
}

/// The target family's parameters read from the rays' series (None: no reading exists, e.g.
/// a first ray with a lag for a per-ray sine; [`convert`] then refuses).
fn target_parameters(source: &Gait, rays: &[RaySeries], target: &GaitLayout) -> Option<Vec<f64>> {
    let mut parameters = Vec::with_capacity(target.shape_parameter_count());
    match target.family {
        GaitFamily::TravelingSine => {
            let first = rays.first()?;
            let (amplitude, _) = amplitude_and_lag_deg(first);
            let phase = match (source.layout.family, rays.get(1)) {
                (GaitFamily::TravelingSine, _) => source.parameters[1],
                (GaitFamily::WaveShape(series), _) => source.parameters[wave_shape::phase_index(&series)],
                (_, Some(second)) => amplitude_and_lag_deg(second).1,
                (_, None) => return None,
            };
            parameters.extend([amplitude, phase]);
        }
        GaitFamily::PerRaySine => {
            let readings: Vec<(f64, f64)> = rays.iter().map(amplitude_and_lag_deg).collect();
            parameters.extend(readings.iter().map(|(amplitude, _)| *amplitude));
            // The per-ray sine keeps the lags the source wrote where it has them (a traveling
            // sine's iφ0 beyond 360°), else the lags read from the series.
            let lags: Vec<f64> = match source.layout.family {
                GaitFamily::TravelingSine => (0..rays.len()).map(|i| i as f64 * source.parameters[1]).collect(),
                _ => readings.iter().map(|(_, lag)| *lag).collect(),
            };
            parameters.extend(&lags[1..]);
        }
        GaitFamily::Fourier(series) => {
            for ray in rays {
                if series.offset {
                    parameters.push(ray.offset_deg);
                }
                for k in 1..=series.harmonics {
                    let (a, b) = harmonic(ray, k);
                    parameters.extend([a, b]);
                }
            }
        }
        GaitFamily::WaveShape(series) => {
            let phase = match source.layout.family {
                GaitFamily::TravelingSine => source.parameters[1],
                GaitFamily::WaveShape(source_series) => source.parameters[wave_shape::phase_index(&source_series)],
                _ => return None,
            };
            let shape = rays.first()?;
            if series.offset {
                parameters.push(shape.offset_deg);
            }
            for k in 1..=series.harmonics {
                let (a, b) = harmonic(shape, k);
                parameters.extend([a, b]);
            }
            parameters.push(phase);
        }
    }
    Some(parameters)
}

/// The largest harmonic any family of `layout` plays (1 for the sines).
fn harmonic_count(layout: &GaitLayout) -> usize {
    layout.family.series().map_or(1, |series| series.harmonics)
}

/// `gait` in the family and sizes of `target` (ray count included), if that plays exactly the
/// same ray angles; otherwise an error naming both families. The frequency is kept.
pub fn convert(gait: &Gait, target: &GaitLayout) -> Result<Gait, GaitError> {
    let target = GaitLayout { frequency_is_parameter: false, ..target.clone() };
    if gait.layout == target {
        return Ok(gait.clone());
    }
    let describe = |layout: &GaitLayout| match layout.family.series() {
        Some(series) => format!(
            "{} with {} rays, K = {}{}",
            layout.family.name(),
            layout.ray_count,
            series.harmonics,
            if series.offset { ", offset" } else { "" }
        ),
        None => format!("{} with {} rays", layout.family.name(), layout.ray_count),
    };
    let refuse = |why: &str| {
        gait_error(
            "family",
            format!("the gait is {}; the problem needs {}: {why}", describe(&gait.layout), describe(&target)),
        )
    };
    if gait.layout.ray_count != target.ray_count {
        return Err(refuse("the ray counts differ"));
    }
    let rays = ray_series(gait);
    let parameters = target_parameters(gait, &rays, &target).ok_or_else(|| refuse("no exact conversion exists"))?;
    let converted = Gait::new(target.clone(), parameters, gait.frequency_hz)?;
    // Accept only the same motion: compare the angles at enough phases to see every harmonic.
    let phases = (4 * (harmonic_count(&gait.layout).max(harmonic_count(&target)) + 1)).max(64);
    let scale = gait.parameters.iter().fold(1.0_f64, |m, p| m.max(p.abs())) * DEG;
    for j in 0..phases {
        let phase = super::sample_phase_rad(j, phases);
        for ray in 0..target.ray_count {
            let [want, ..] = gait.layout.ray_shape(&gait.parameters, ray, phase);
            let [got, ..] = converted.layout.ray_shape(&converted.parameters, ray, phase);
            if (want - got).abs() > 1e-9 * scale {
                return Err(refuse(&format!(
                    "not exactly representable (ray {} differs by {:.3e}° at phase {:.1}°)",
                    ray + 1,
                    (want - got).abs() / DEG,
                    phase / DEG
                )));
            }
        }
    }
    Ok(converted)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(family: GaitFamily, ray_count: usize) -> GaitLayout {
        GaitLayout::new(family, ray_count)
    }

    fn fourier(harmonics: usize, offset: bool) -> GaitFamily {
        GaitFamily::Fourier(Series { harmonics, offset })
    }

    /// The angles of both gaits at arbitrary times, from the time-domain motion (not the
    /// phase-domain shapes the conversion checks with).
    fn assert_same_motion(a: &Gait, b: &Gait) {
        let n = a.ray_count();
        let (mut sa, mut sb) = (a.scratch(), b.scratch());
        let (mut qa, mut va, mut aa) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut qb, mut vb, mut ab) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for step in 0..97 {
            let t = 0.013 * step as f64 + 0.001;
            a.motion_at(t, &mut sa, &mut qa, &mut va, &mut aa);
            b.motion_at(t, &mut sb, &mut qb, &mut vb, &mut ab);
            for i in 0..n {
                for (x, y) in [(qa[i], qb[i]), (va[i], vb[i]), (aa[i], ab[i])] {
                    assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "ray {i} at t = {t}: {x} vs {y}");
                }
            }
        }
    }

    #[test]
    fn a_traveling_sine_becomes_a_per_ray_sine_a_fourier_series_and_a_wave_shape() {
        let sine = Gait::traveling_sine(4, 35.0, 70.0, 1.5).unwrap();
        for family in [
            GaitFamily::PerRaySine,
            fourier(1, false),
            fourier(3, true),
            GaitFamily::WaveShape(Series { harmonics: 2, offset: false }),
        ] {
            let converted = convert(&sine, &layout(family, 4)).unwrap();
            assert_eq!(converted.layout.family, family);
            assert_same_motion(&sine, &converted);
            // And back, to the parameters it came from.
            let back = convert(&converted, &sine.layout).unwrap();
            assert_same_motion(&sine, &back);
            assert!((back.parameters[0] - 35.0).abs() < 1e-9, "{:?}", back.parameters);
        }
        let per_ray = convert(&sine, &layout(GaitFamily::PerRaySine, 4)).unwrap();
        assert_eq!(per_ray.parameters, vec![35.0, 35.0, 35.0, 35.0, 70.0, 140.0, 210.0]);
        // A sin(θ − λ) = −A sin λ cos θ + A cos λ sin θ, by hand for ray 2 (λ = 70°).
        let series = convert(&sine, &layout(fourier(1, false), 4)).unwrap();
        let l = 70.0 * DEG;
        assert!((series.parameters[2] + 35.0 * l.sin()).abs() < 1e-12);
        assert!((series.parameters[3] - 35.0 * l.cos()).abs() < 1e-12);
    }

    #[test]
    fn what_is_not_representable_is_refused_with_both_families_named() {
        let mut rich =
            convert(&Gait::traveling_sine(3, 20.0, 30.0, 2.0).unwrap(), &layout(fourier(2, false), 3)).unwrap();
        rich.parameters[2] = 5.0; // ray 1, a2: a second harmonic no sine plays
        let err = convert(&rich, &layout(GaitFamily::PerRaySine, 3)).unwrap_err();
        assert_eq!(err.key, "family");
        assert!(err.reason.contains("fourier with 3 rays, K = 2") && err.reason.contains("per-ray-sine"), "{err}");
        assert!(err.reason.contains("not exactly representable"), "{err}");
        let err = convert(&rich, &layout(fourier(1, false), 3)).unwrap_err();
        assert!(err.reason.contains("ray 1 differs"), "{err}");
        // Unequal amplitudes are no traveling sine.
        let per_ray = Gait::new(layout(GaitFamily::PerRaySine, 2), vec![20.0, 25.0, 40.0], 2.0).unwrap();
        assert!(convert(&per_ray, &layout(GaitFamily::TravelingSine, 2)).is_err());
        // Other ray counts are refused outright.
        let err = convert(&per_ray, &layout(GaitFamily::PerRaySine, 3)).unwrap_err();
        assert!(err.reason.contains("ray counts differ"), "{err}");
        // A Fourier series with larger K but zero extra terms fits a smaller K.
        let small = convert(&per_ray, &layout(fourier(3, true), 2)).unwrap();
        let back = convert(&small, &layout(GaitFamily::PerRaySine, 2)).unwrap();
        assert_same_motion(&per_ray, &back);
    }
}
