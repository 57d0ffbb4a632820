//! The nine simulation results of the paper's Section IV (spec §7), as tests of the model.
//!
//! Every test runs the inverse dynamics of the paper's two-ray simulation fin
//! (`FinParams::paper(2)`, Section IV parameters) with the carriage clamped (q0 = q̇0 = q̈0 = 0)
//! over whole periods of the traveling wave `q_i = A sin(2πft − (i−1)φ0)`, and checks a physical
//! claim of the paper, not numbers copied from the code.
//!
//! Gaits. The paper's text does not state the gait of Fig. 3 (the figures are not in the text).
//! The default gait here is A = 30° (the amplitude of all the paper's experiments, and the
//! "moderate gait" of spec §7.3), φ0 = 60° (spec §7.3) and f = 2 Hz (the frequency the paper
//! states for Fig. 5a). Variations follow the paper's figures: f from 0.5 to 2 Hz (Fig. 4a),
//! A from 10° to 45° (Fig. 4b), φ0 over (0°, 180°] (Figs. 4c, 5, 6), A ∈ {15°, 30°, 45°, 60°} at
//! f = 2 Hz (Fig. 5a), D ∈ {4, 6, 8, 10, 12} cm at A = 30°, f = 2 Hz (Fig. 5b) and f ∈ {1, 2} Hz
//! (Fig. 6). Where a claim holds only for part of that range in the model, the test says so in
//! a comment and asserts what the model does.
//!
//! Run `cargo test -p finopt-model --test paper_results -- --nocapture` to see the key numbers.

use std::f64::consts::{PI, TAU};

use finopt_model::{Fin, FinOutput, FinParams, FinState, SurfaceElement, TravelingWave};

/// Both surface-element conventions of spec §2: every claim should hold for either.
const ELEMENTS: [SurfaceElement; 2] = [SurfaceElement::Exact, SurfaceElement::Paper];

/// Samples per period for time series (enough for means to ~1e-10 of the peak, see result 2).
const SAMPLES: usize = 400;

/// Samples per period when a value at a special instant is compared with the maximum over time.
const FINE_SAMPLES: usize = 4000;

/// The default gait: A = 30°, f = 2 Hz, φ0 = 60° (see the file comment).
const DEFAULT_AMPLITUDE_DEG: f64 = 30.0;
const DEFAULT_FREQUENCY_HZ: f64 = 2.0;
const DEFAULT_PHASE_DEG: f64 = 60.0;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// The paper's Section IV two-ray fin with the given surface element.
fn paper_fin(element: SurfaceElement) -> Fin {
    fin_with(element, |_| {})
}

/// The paper's Section IV two-ray fin, modified by `edit`.
fn fin_with(element: SurfaceElement, edit: impl FnOnce(&mut FinParams)) -> Fin {
    let mut params = FinParams::paper(2);
    params.fluid.surface_element = element;
    edit(&mut params);
    Fin::new(params).expect("valid fin parameters")
}

fn wave(amplitude_deg: f64, frequency_hz: f64, phase_deg: f64) -> TravelingWave {
    TravelingWave::from_degrees(amplitude_deg, frequency_hz, phase_deg)
}

fn default_wave() -> TravelingWave {
    wave(DEFAULT_AMPLITUDE_DEG, DEFAULT_FREQUENCY_HZ, DEFAULT_PHASE_DEG)
}

/// Everything the inverse dynamics gives at one instant, for a two-ray fin.
#[derive(Clone, Copy, Debug)]
struct Sample {
    /// Ray angles [q1, q2], rad.
    angle: [f64; 2],
    /// `[Fx, Fy, Fz]` (heave, sway, surge), N.
    force: [f64; 3],
    /// Hydrodynamic torques τΦ,i, N m.
    hydro: [f64; 2],
    /// Membrane torques τΓ,i, N m.
    membrane: [f64; 2],
    /// Rigid torques τL,i, N m.
    rigid: [f64; 2],
    /// Total actuator torques τ_i, N m.
    total: [f64; 2],
}

impl Sample {
    fn separation(&self) -> f64 {
        self.angle[0] - self.angle[1]
    }
}

const HEAVE: usize = 0;
const SWAY: usize = 1;
const SURGE: usize = 2;

/// Inverse dynamics with the carriage clamped, at time `time_s` of the wave.
fn sample_at(fin: &Fin, wave: &TravelingWave, time_s: f64) -> Sample {
    let motion = [wave.ray_motion(0, time_s), wave.ray_motion(1, time_s)];
    let angles = motion.map(|m| m.angle_rad);
    let rates = motion.map(|m| m.rate_rad_s);
    let accelerations = motion.map(|m| m.acceleration_rad_s2);
    let state = FinState {
        surge_velocity_m_s: 0.0,
        angles_rad: &angles,
        rates_rad_s: &rates,
        accelerations_rad_s2: &accelerations,
    };
    let mut out = FinOutput::new(2);
    fin.inverse_dynamics(&state, &mut out);
    let pair = |v: &[f64]| [v[0], v[1]];
    Sample {
        angle: angles,
        force: out.force_n,
        hydro: pair(&out.hydro_torque_nm),
        membrane: pair(&out.membrane_torque_nm),
        rigid: pair(&out.rigid_torque_nm),
        total: pair(&out.torque_nm),
    }
}

/// One period sampled uniformly at `t_k = k T / n`, k = 0..n (the last point excluded), so that
/// sample k sits at the same phase 2πk/n for every frequency.
fn simulate(fin: &Fin, wave: &TravelingWave, samples_per_period: usize) -> Vec<Sample> {
    let period = wave.period_s();
    (0..samples_per_period).map(|k| sample_at(fin, wave, period * k as f64 / samples_per_period as f64)).collect()
}

fn series(samples: &[Sample], pick: impl Fn(&Sample) -> f64) -> Vec<f64> {
    samples.iter().map(pick).collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn max(x: &[f64]) -> f64 {
    x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

fn min(x: &[f64]) -> f64 {
    x.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Amplitude (maximum instantaneous |value|, the paper's "amplitude" of Fig. 4).
fn peak(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}

/// Amplitude of the k-th harmonic (frequency k·f) of one period sampled uniformly:
/// `x(t) ≈ mean + Σ_k c_k cos(2πkft + θ_k)`, returns `c_k` (k ≥ 1).
fn harmonic(x: &[f64], k: usize) -> f64 {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    for (j, v) in x.iter().enumerate() {
        let angle = TAU * ((k * j) % n) as f64 / n as f64;
        re += v * angle.cos();
        im += v * angle.sin();
    }
    2.0 * re.hypot(im) / n as f64
}

/// Harmonics 1..=count.
fn spectrum(x: &[f64], count: usize) -> Vec<f64> {
    (1..=count).map(|k| harmonic(x, k)).collect()
}

/// Angular frequency ω = 2πf.
fn omega(wave: &TravelingWave) -> f64 {
    TAU * wave.frequency_hz
}

/// The two instants of the first period where `q1 − q2 = +Θ` and `−Θ`, solved from eq. 3:
/// `q1 − q2 = Θ sgn(φ0) cos(ωt − φ0/2)` (A > 0), so `ωt − φ0/2 = 0` gives `+Θ sgn(φ0)`, and
/// `ωt − φ0/2 = π` gives `−Θ sgn(φ0)`.
fn max_separation_times(wave: &TravelingWave) -> [f64; 2] {
    let w = omega(wave);
    let base = 0.5 * wave.phase_shift_rad;
    [base / w, (base + PI) / w].map(|t| t.rem_euclid(wave.period_s()))
}

/// The two instants of the first period where `q1 − q2 = 0`: `ωt − φ0/2 = ±π/2`.
fn zero_separation_times(wave: &TravelingWave) -> [f64; 2] {
    let w = omega(wave);
    let base = 0.5 * wave.phase_shift_rad;
    [(base + 0.5 * PI) / w, (base + 1.5 * PI) / w].map(|t| t.rem_euclid(wave.period_s()))
}

/// Index of the maximum and a parabolic refinement of its abscissa, for samples `y` at
/// abscissae `x` equally spaced.
fn refined_argmax(x: &[f64], y: &[f64]) -> f64 {
    let k = (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b])).expect("non-empty");
    assert!(k > 0 && k + 1 < y.len(), "maximum at the edge of the sweep (x = {})", x[k]);
    let (y0, y1, y2) = (y[k - 1], y[k], y[k + 1]);
    let step = x[k + 1] - x[k];
    let denominator = y0 - 2.0 * y1 + y2;
    x[k] + 0.5 * step * (y0 - y2) / denominator
}

/// The phase shift φ0* (degrees) that maximizes the mean surge force, from a 1° sweep over
/// 1°..179° refined by a parabola through the best three points.
fn optimal_phase_shift_deg(fin: &Fin, amplitude_deg: f64, frequency_hz: f64) -> f64 {
    let phases: Vec<f64> = (1..180).map(f64::from).collect();
    let thrust: Vec<f64> = phases
        .iter()
        .map(|&phase| mean(&series(&simulate(fin, &wave(amplitude_deg, frequency_hz, phase), 200), |s| s.force[SURGE])))
        .collect();
    refined_argmax(&phases, &thrust)
}

/// Whether `x` is strictly decreasing.
fn strictly_decreasing(x: &[f64]) -> bool {
    x.windows(2).all(|w| w[1] < w[0])
}

/// Whether `x` is strictly increasing.
fn strictly_increasing(x: &[f64]) -> bool {
    x.windows(2).all(|w| w[1] > w[0])
}

/// Least-squares slope of log y against log x: the exponent p of `y ∝ x^p`.
fn log_log_slope(x: &[f64], y: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let ly: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let (mx, my) = (mean(&lx), mean(&ly));
    let num: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let den: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    num / den
}

// ---------------------------------------------------------------------------------------------
// Result 1: Fz oscillates at 2f, is never negative for 0 < φ0 < 180°, mean thrust > 0; a
// standing wave (φ0 = 180°) gives zero mean.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 1: in-place undulation with 0 < φ0 < 180° gives a surge force that is never
/// negative and a positive mean thrust, for several amplitudes and both surface elements.
#[test]
fn result1_surge_force_is_never_negative_and_mean_thrust_is_positive() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for amplitude in [15.0, 30.0, 45.0, 60.0] {
            for phase in [5.0, 10.0, 30.0, 45.0, 60.0, 90.0, 120.0, 150.0, 170.0, 178.0] {
                let samples = simulate(&fin, &wave(amplitude, DEFAULT_FREQUENCY_HZ, phase), SAMPLES);
                let fz = series(&samples, |s| s.force[SURGE]);
                let (lowest, highest, average) = (min(&fz), max(&fz), mean(&fz));
                assert!(highest > 0.0, "{element:?} A={amplitude} φ0={phase}: no thrust at all");
                assert!(
                    lowest >= -1e-12 * highest,
                    "{element:?} A={amplitude}° φ0={phase}°: Fz goes negative, min {lowest:e} N (peak {highest} N)"
                );
                assert!(
                    average > 0.1 * highest,
                    "{element:?} A={amplitude}° φ0={phase}°: mean thrust {average} N, peak {highest} N"
                );
            }
        }
    }
}

/// Spec §7 result 1: a standing wave (φ0 = 180°) gives no mean thrust, and the mean thrust
/// falls continuously to zero as φ0 → 180°.
#[test]
fn result1_standing_wave_gives_no_mean_thrust() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        let reference = max(&series(&simulate(&fin, &default_wave(), SAMPLES), |s| s.force[SURGE]));
        let mean_at = |phase: f64| {
            mean(&series(&simulate(&fin, &wave(DEFAULT_AMPLITUDE_DEG, DEFAULT_FREQUENCY_HZ, phase), SAMPLES), |s| {
                s.force[SURGE]
            }))
        };
        let standing = mean_at(180.0);
        eprintln!("{element:?}: mean Fz at φ0 = 180°: {standing:e} N (peak at the default gait {reference} N)");
        assert!(standing.abs() <= 1e-12 * reference, "{element:?}: standing wave mean thrust {standing:e} N");
        let approach: Vec<f64> = [150.0, 165.0, 170.0, 175.0, 179.0].map(mean_at).to_vec();
        assert!(strictly_decreasing(&approach), "{element:?}: mean thrust near 180°: {approach:?}");
        assert!(approach[4] < 0.05 * reference, "{element:?}: mean thrust at 179° {} N", approach[4]);
    }
}

/// Spec §7 result 1 (corollary): reversing the wave (φ0 → −φ0) reverses the surge force's
/// mean, i.e. the thrust points against the direction of wave propagation.
#[test]
fn result1_reversing_the_wave_reverses_the_thrust() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [30.0, 60.0, 120.0] {
            let forward = mean(&series(&simulate(&fin, &wave(30.0, 2.0, phase), SAMPLES), |s| s.force[SURGE]));
            let backward = mean(&series(&simulate(&fin, &wave(30.0, 2.0, -phase), SAMPLES), |s| s.force[SURGE]));
            assert!(forward > 0.0 && backward < 0.0, "{element:?} φ0 = ±{phase}°: {forward} vs {backward}");
            assert!(
                (forward + backward).abs() <= 1e-9 * forward,
                "{element:?} φ0 = ±{phase}°: {forward} vs {backward}"
            );
        }
    }
}

/// Spec §7 result 1: Fz oscillates at 2f: the f harmonic (and every odd one) is negligible,
/// and for φ0 up to 120° the 2f harmonic dominates all others.
///
/// Model behaviour beyond the paper: for large φ0 Fz still has period T/2 (odd harmonics
/// vanish), but a higher harmonic overtakes the 2f one (from φ0 ≈ 132° at A = 30°, 148° at
/// A = 15°, 116° at A = 45°; at A = 30°, φ0 = 150°: 4f 0.064 N vs 2f 0.030 N), i.e. the surge
/// force then shows two bumps per half period.
#[test]
fn result1_surge_force_oscillates_at_twice_the_undulation_frequency() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [10.0, 30.0, 60.0, 90.0, 120.0, 150.0, 170.0] {
            let fz = series(&simulate(&fin, &wave(30.0, 2.0, phase), SAMPLES), |s| s.force[SURGE]);
            let scale = peak(&fz);
            let harmonics = spectrum(&fz, 20);
            for k in (1..=19).step_by(2) {
                assert!(
                    harmonics[k - 1] <= 1e-12 * scale,
                    "{element:?} φ0={phase}°: harmonic {k}f of Fz is {:e} (peak {scale})",
                    harmonics[k - 1]
                );
            }
            let (h2, h4) = (harmonics[1], harmonics[3]);
            let other = harmonics.iter().enumerate().filter(|&(i, _)| i != 1).map(|(_, h)| *h).fold(0.0, f64::max);
            if phase <= 120.0 {
                assert!(h2 > 1.5 * other, "{element:?} φ0={phase}°: 2f harmonic {h2} vs largest other {other}");
            } else {
                // What the model does at large φ0 (see the doc comment).
                assert!(h4 > h2, "{element:?} φ0={phase}°: 2f {h2}, 4f {h4}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Result 2: Fx (heave) at 2f with zero mean, Fy (sway) at f with zero mean.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 2: heave Fx has zero mean and period T/2 (2f), and its 2f harmonic is the
/// largest.
///
/// Model behaviour beyond the paper: Fx always has period T/2 (odd harmonics vanish), but in a
/// band of φ0 around the heave-amplitude minimum (result 6) the 2f harmonic is not the largest:
/// at A = 30° for φ0 ∈ [104°, 123°] (at 120°: 2f 0.0127 N, 4f 0.0253 N); [107°, 123°] at
/// A = 15°, [99°, 122°] at A = 45°.
///
/// The sampled mean is not zero to machine precision for every φ0: Fx is not smooth in time
/// (P|P| in the drag), so the sampled mean converges like n⁻⁴ (2.5e-10 N at 400 samples per
/// period, 4e-15 N at 6400, for a 0.25 N peak at the default gait). The bound 1e-8 of the peak
/// allows for that.
#[test]
fn result2_heave_has_zero_mean_and_oscillates_at_twice_the_frequency() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [10.0, 30.0, 60.0, 90.0, 120.0, 135.0, 150.0, 180.0] {
            let fx = series(&simulate(&fin, &wave(30.0, 2.0, phase), SAMPLES), |s| s.force[HEAVE]);
            let scale = peak(&fx);
            assert!(scale > 0.0);
            assert!(mean(&fx).abs() <= 1e-8 * scale, "{element:?} φ0={phase}°: mean Fx {:e}, peak {scale}", mean(&fx));
            let harmonics = spectrum(&fx, 20);
            for k in (1..=19).step_by(2) {
                assert!(
                    harmonics[k - 1] <= 1e-12 * scale,
                    "{element:?} φ0={phase}°: Fx harmonic {k}f {:e}",
                    harmonics[k - 1]
                );
            }
            let other = harmonics.iter().enumerate().filter(|&(i, _)| i != 1).map(|(_, h)| *h).fold(0.0, f64::max);
            if phase == 120.0 {
                // Inside the band where 4f takes over (see the doc comment).
                assert!(
                    harmonics[3] > harmonics[1],
                    "{element:?} φ0={phase}°: Fx 2f {}, 4f {}",
                    harmonics[1],
                    harmonics[3]
                );
            } else {
                assert!(harmonics[1] > other, "{element:?} φ0={phase}°: Fx 2f {} vs other {other}", harmonics[1]);
            }
        }
    }
}

/// Spec §7 result 2: sway Fy has zero mean, only odd harmonics (`Fy(t + T/2) = −Fy(t)`), and
/// the f harmonic is the largest.
#[test]
fn result2_sway_has_zero_mean_and_oscillates_at_the_undulation_frequency() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [10.0, 30.0, 60.0, 90.0, 120.0, 150.0, 170.0] {
            let fy = series(&simulate(&fin, &wave(30.0, 2.0, phase), SAMPLES), |s| s.force[SWAY]);
            let scale = peak(&fy);
            assert!(mean(&fy).abs() <= 1e-12 * scale, "{element:?} φ0={phase}°: mean Fy {:e}", mean(&fy));
            let harmonics = spectrum(&fy, 20);
            for k in (2..=20).step_by(2) {
                assert!(
                    harmonics[k - 1] <= 1e-12 * scale,
                    "{element:?} φ0={phase}°: Fy harmonic {k}f {:e}",
                    harmonics[k - 1]
                );
            }
            let other = harmonics.iter().skip(1).copied().fold(0.0, f64::max);
            assert!(harmonics[0] > other, "{element:?} φ0={phase}°: Fy f {} vs other {other}", harmonics[0]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Result 3: forces vanish at q1 − q2 = 0; Fz peaks at ±Θ, where Fx = 0; |Fy| peaks there at
// moderate gaits only.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 3: all three force components vanish when the rays are aligned
/// (q1 − q2 = 0, instants solved from eq. 3).
#[test]
fn result3_forces_vanish_when_the_rays_are_aligned() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for (amplitude, phase) in [(30.0, 60.0), (15.0, 30.0), (45.0, 90.0), (30.0, 150.0), (60.0, 120.0)] {
            let gait = wave(amplitude, 2.0, phase);
            let samples = simulate(&fin, &gait, SAMPLES);
            let scale: [f64; 3] = [0, 1, 2].map(|c| peak(&series(&samples, |s| s.force[c])));
            for t in zero_separation_times(&gait) {
                let s = sample_at(&fin, &gait, t);
                assert!(s.separation().abs() < 1e-14, "q1 − q2 = {} at t = {t}", s.separation());
                for (c, (force, scale)) in s.force.iter().zip(scale).enumerate() {
                    assert!(
                        force.abs() <= 1e-12 * scale,
                        "{element:?} A={amplitude}° φ0={phase}°: F[{c}] = {force:e} at q1 = q2 (peak {scale})"
                    );
                }
            }
        }
    }
}

/// Spec §7 result 3: at the instants of maximum separation q1 − q2 = ±Θ, Fz reaches its
/// maximum over the period and Fx vanishes (to machine precision relative to its peak).
///
/// Model behaviour beyond the paper: Fx = 0 at ±Θ holds for every gait, but the Fz peak sits
/// at ±Θ only up to a φ0 that shrinks with A (A = 15°: up to ≈ 123°, 30°: ≈ 110°, 45°: ≈ 96°,
/// 60°: ≈ 84°): see `result3_surge_peak_leaves_maximum_separation_at_large_phase_shifts`.
#[test]
fn result3_surge_peaks_and_heave_vanishes_at_maximum_separation() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for (amplitude, phase) in [
            (30.0, 60.0),
            (30.0, 10.0),
            (30.0, 30.0),
            (30.0, 90.0),
            (15.0, 90.0),
            (45.0, 45.0),
            (45.0, 90.0),
            (60.0, 60.0),
        ] {
            let gait = wave(amplitude, 2.0, phase);
            let samples = simulate(&fin, &gait, FINE_SAMPLES);
            let fz_max = max(&series(&samples, |s| s.force[SURGE]));
            let fx_peak = peak(&series(&samples, |s| s.force[HEAVE]));
            let theta = gait.separation_amplitude_rad();
            for (t, sign) in max_separation_times(&gait).into_iter().zip([1.0, -1.0]) {
                let s = sample_at(&fin, &gait, t);
                assert!((s.separation() - sign * theta).abs() < 1e-14, "q1 − q2 = {} vs ±Θ = {theta}", s.separation());
                // The eq. 3 facts at ±Θ: q1 = −q2 (and, checked through the torques, q̇1 = q̇2).
                assert!((s.angle[0] + s.angle[1]).abs() < 1e-14);
                let fz = s.force[SURGE];
                assert!(
                    fz >= fz_max * (1.0 - 1e-12),
                    "{element:?} A={amplitude}° φ0={phase}°: Fz at ±Θ {fz} below the period's max {fz_max}"
                );
                assert!(
                    s.force[HEAVE].abs() <= 1e-13 * fx_peak,
                    "{element:?} A={amplitude}° φ0={phase}°: Fx at ±Θ {:e} (peak {fx_peak})",
                    s.force[HEAVE]
                );
            }
        }
    }
}

/// Spec §7 result 3, limit of the claim: for large φ0 the surge peak is no longer at ±Θ (the
/// paper shows only one gait). At A = 30°, φ0 = 120°: Fz(±Θ) = 0.278 N vs max 0.306 N; at
/// A = 60°, φ0 = 120°: 0.607 N vs 1.105 N. Fx is still exactly 0 at ±Θ.
#[test]
fn result3_surge_peak_leaves_maximum_separation_at_large_phase_shifts() {
    let fin = paper_fin(SurfaceElement::Exact);
    for (amplitude, phase) in [(30.0, 120.0), (30.0, 150.0), (60.0, 120.0)] {
        let gait = wave(amplitude, 2.0, phase);
        let samples = simulate(&fin, &gait, FINE_SAMPLES);
        let fz_max = max(&series(&samples, |s| s.force[SURGE]));
        let fx_peak = peak(&series(&samples, |s| s.force[HEAVE]));
        for t in max_separation_times(&gait) {
            let s = sample_at(&fin, &gait, t);
            eprintln!("A={amplitude}° φ0={phase}°: Fz(±Θ) = {:.4} N, max Fz = {fz_max:.4} N", s.force[SURGE]);
            assert!(s.force[SURGE] < 0.95 * fz_max);
            assert!(s.force[HEAVE].abs() <= 1e-13 * fx_peak);
        }
    }
}

/// Spec §7 result 3: |Fy| peaks at q1 − q2 = ±Θ at the moderate gait A = 30°, φ0 = 60°, but
/// not at every gait: at A = 45°, φ0 = 90° its peak is elsewhere (|Fy(±Θ)| is 0.917 of the
/// peak with the exact element, 0.971 with the paper's). In the model (exact element) |Fy|
/// peaks at ±Θ up to φ0 ≈ 111° at A = 15°, 93° at 30°, 78° at 45°, 68° at 60°.
#[test]
fn result3_sway_peaks_at_maximum_separation_only_for_moderate_gaits() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        let ratio = |amplitude: f64, phase: f64| {
            let gait = wave(amplitude, 2.0, phase);
            let fy_peak = peak(&series(&simulate(&fin, &gait, FINE_SAMPLES), |s| s.force[SWAY]));
            let at_theta = max_separation_times(&gait).map(|t| sample_at(&fin, &gait, t).force[SWAY].abs());
            // Fy(t + T/2) = −Fy(t): both instants give the same |Fy|.
            assert!((at_theta[0] - at_theta[1]).abs() <= 1e-12 * fy_peak);
            at_theta[0] / fy_peak
        };
        let moderate = ratio(30.0, 60.0);
        let large = ratio(45.0, 90.0);
        eprintln!("{element:?}: |Fy(±Θ)|/max|Fy| = {moderate:.6} (A=30°, φ0=60°), {large:.4} (A=45°, φ0=90°)");
        assert!(moderate >= 1.0 - 1e-9, "{element:?}: A=30°, φ0=60°: ratio {moderate}");
        assert!(large < 0.99, "{element:?}: A=45°, φ0=90°: ratio {large}");
    }
}

// ---------------------------------------------------------------------------------------------
// Result 4: torques at q1 − q2 = ±Θ.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 4: τΦ1 = τΦ2 exactly at q1 − q2 = ±Θ (where q1 = −q2 and q̇1 = q̇2, a
/// mirror-symmetric membrane), while the two differ at other instants.
#[test]
fn result4_hydrodynamic_torques_are_equal_at_maximum_separation() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for (amplitude, phase) in [(30.0, 60.0), (15.0, 20.0), (45.0, 90.0), (30.0, 150.0), (60.0, 120.0)] {
            let gait = wave(amplitude, 2.0, phase);
            let samples = simulate(&fin, &gait, SAMPLES);
            let scale = peak(&series(&samples, |s| s.hydro[0])).max(peak(&series(&samples, |s| s.hydro[1])));
            let spread = peak(&series(&samples, |s| s.hydro[0] - s.hydro[1]));
            assert!(spread > 0.1 * scale, "{element:?}: τΦ1 and τΦ2 are equal all the time?");
            for t in max_separation_times(&gait) {
                let s = sample_at(&fin, &gait, t);
                assert!(
                    (s.hydro[0] - s.hydro[1]).abs() <= 1e-12 * scale,
                    "{element:?} A={amplitude}° φ0={phase}°: τΦ = {:?} at ±Θ",
                    s.hydro
                );
            }
        }
    }
}

/// Spec §7 result 4: the membrane torque peaks at q1 − q2 = ±Θ, with τΓ2 = −τΓ1.
///
/// Model behaviour beyond the paper: τΓ(q12) (eqs. 5-7, a function of q12 only) reaches its
/// maximum 0.616 N m at q12 ≈ 81.2° for the paper's membrane and falls beyond (it vanishes at
/// q12 = 180°, where the strips' stretch is stationary). So the claim holds whenever Θ ≤ 81.2°,
/// which covers the paper's default gait; for A = 60°, φ0 = 120° (Θ = 104°) the peak comes
/// before and after ±Θ, and the torque at ±Θ is lower.
#[test]
fn result4_membrane_torque_peaks_at_maximum_separation() {
    let fin = paper_fin(SurfaceElement::Exact);
    for (amplitude, phase) in [(30.0, 60.0), (15.0, 30.0), (30.0, 90.0), (30.0, 180.0), (45.0, 120.0), (60.0, 60.0)] {
        let gait = wave(amplitude, 2.0, phase);
        let samples = simulate(&fin, &gait, FINE_SAMPLES);
        let gamma_peak = peak(&series(&samples, |s| s.membrane[0]));
        assert!(samples.iter().all(|s| s.membrane[0] == -s.membrane[1]));
        for t in max_separation_times(&gait) {
            let s = sample_at(&fin, &gait, t);
            assert!(
                s.membrane[0].abs() >= gamma_peak * (1.0 - 1e-12),
                "A={amplitude}° φ0={phase}°: |τΓ| at ±Θ {} vs max {gamma_peak}",
                s.membrane[0].abs()
            );
        }
    }
    // Θ beyond the membrane torque's maximum.
    let gait = wave(60.0, 2.0, 120.0);
    let gamma_peak = peak(&series(&simulate(&fin, &gait, FINE_SAMPLES), |s| s.membrane[0]));
    let at_theta = sample_at(&fin, &gait, max_separation_times(&gait)[0]).membrane[0].abs();
    eprintln!("A=60°, φ0=120° (Θ = 103.9°): |τΓ(Θ)| = {at_theta:.4} N m, max |τΓ| = {gamma_peak:.4} N m");
    assert!(at_theta < 0.9 * gamma_peak);
}

/// Spec §7 result 4: τL,1 ≈ τL,2 at q1 − q2 = ±Θ: there q̇1 = q̇2, so the viscous and Coulomb
/// parts are equal, while q1 = −q2 makes the (small) inertia and gravity parts opposite.
/// Checked three ways: the difference is small against the rigid torque's peak (and against
/// the difference at q1 = q2, where the rays move oppositely); it vanishes exactly for
/// massless rays; and for frictionless rays the two are exactly opposite instead.
#[test]
fn result4_rigid_torques_are_nearly_equal_at_maximum_separation() {
    let gait = default_wave();
    let fin = paper_fin(SurfaceElement::Exact);
    let samples = simulate(&fin, &gait, SAMPLES);
    let scale = peak(&series(&samples, |s| s.rigid[0]));
    for t in max_separation_times(&gait) {
        let s = sample_at(&fin, &gait, t);
        let gap = (s.rigid[0] - s.rigid[1]).abs();
        eprintln!("τL at ±Θ: {:?} N m (gap {:.2} % of the peak {scale:.4} N m)", s.rigid, 100.0 * gap / scale);
        assert!(gap <= 0.1 * scale, "τL at ±Θ: {:?}, peak {scale}", s.rigid);
    }
    for t in zero_separation_times(&gait) {
        let s = sample_at(&fin, &gait, t);
        assert!((s.rigid[0] - s.rigid[1]).abs() > scale, "τL at q1 = q2: {:?}", s.rigid);
    }
    let massless = fin_with(SurfaceElement::Exact, |p| {
        for ray in &mut p.rays {
            ray.mass_kg = 0.0;
            ray.inertia_kg_m2 = 0.0;
        }
    });
    let frictionless = fin_with(SurfaceElement::Exact, |p| {
        for ray in &mut p.rays {
            ray.viscous_friction_nm_s_rad = 0.0;
            ray.coulomb_friction_nm = 0.0;
        }
    });
    for t in max_separation_times(&gait) {
        let s = sample_at(&massless, &gait, t);
        assert!((s.rigid[0] - s.rigid[1]).abs() <= 1e-14 * s.rigid[0].abs(), "massless: {:?}", s.rigid);
        let s = sample_at(&frictionless, &gait, t);
        assert!((s.rigid[0] + s.rigid[1]).abs() <= 1e-14 * s.rigid[0].abs(), "frictionless: {:?}", s.rigid);
    }
}

// ---------------------------------------------------------------------------------------------
// Result 5: force amplitudes grow quadratically with f; surge and heave roughly quadratically
// with A, sway more gradually.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 5: with q0 clamped the drag forces are exactly quadratic in the ray rates, so
/// at equal phase every force (and τΦ) scales exactly as f², and amplitudes at 2f are 4 times
/// those at f. The rigid part, which does not enter the forces, does not scale so.
#[test]
fn result5_forces_scale_exactly_with_frequency_squared() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [30.0, 60.0, 120.0] {
            let base = simulate(&fin, &wave(30.0, 1.0, phase), SAMPLES);
            for frequency in [0.5, 1.5, 2.0] {
                let faster = simulate(&fin, &wave(30.0, frequency, phase), SAMPLES);
                let factor = frequency * frequency;
                for c in 0..3 {
                    let scale = peak(&series(&base, |s| s.force[c]));
                    for (a, b) in base.iter().zip(&faster) {
                        assert!(
                            (b.force[c] - factor * a.force[c]).abs() <= 1e-12 * factor * scale,
                            "{element:?} φ0={phase}° f={frequency}: F[{c}] {} vs {factor}·{}",
                            b.force[c],
                            a.force[c]
                        );
                    }
                    let ratio = peak(&series(&faster, |s| s.force[c])) / scale;
                    assert!((ratio - factor).abs() <= 1e-12 * factor, "amplitude ratio {ratio} vs {factor}");
                }
                let hydro_ratio = peak(&series(&faster, |s| s.hydro[0])) / peak(&series(&base, |s| s.hydro[0]));
                assert!((hydro_ratio - factor).abs() <= 1e-12 * factor);
                let rigid_ratio = peak(&series(&faster, |s| s.rigid[0])) / peak(&series(&base, |s| s.rigid[0]));
                assert!((rigid_ratio - factor).abs() > 0.05 * factor, "rigid ratio {rigid_ratio}");
            }
        }
    }
}

/// Spec §7 result 5: surge and heave amplitudes grow roughly quadratically with A, sway more
/// gradually (Fig. 4b: A from 10° to 45°, here at f = 2 Hz and φ0 = 60° and 90°).
///
/// Fitted exponents (exact element): surge 2.52, heave 2.72, sway 1.57 at φ0 = 60°; surge 2.23,
/// heave 2.78, sway 1.34 at φ0 = 90°.
#[test]
fn result5_surge_and_heave_grow_roughly_quadratically_with_amplitude() {
    let amplitudes: Vec<f64> = (2..=9).map(|k| 5.0 * f64::from(k)).collect();
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for phase in [60.0, 90.0] {
            let mut amplitude_of = [vec![], vec![], vec![]];
            for &a in &amplitudes {
                let samples = simulate(&fin, &wave(a, 2.0, phase), SAMPLES);
                for (c, list) in amplitude_of.iter_mut().enumerate() {
                    list.push(peak(&series(&samples, |s| s.force[c])));
                }
            }
            let slopes = amplitude_of.clone().map(|y| log_log_slope(&amplitudes, &y));
            eprintln!(
                "{element:?} φ0={phase}°: amplitude exponents heave {:.2}, sway {:.2}, surge {:.2}",
                slopes[HEAVE], slopes[SWAY], slopes[SURGE]
            );
            for (c, list) in amplitude_of.iter().enumerate() {
                assert!(strictly_increasing(list), "{element:?} φ0={phase}°: F[{c}] amplitudes {list:?}");
            }
            for c in [HEAVE, SURGE] {
                assert!((1.6..=3.0).contains(&slopes[c]), "{element:?} φ0={phase}°: F[{c}] exponent {}", slopes[c]);
            }
            assert!(slopes[SWAY] < slopes[HEAVE] - 0.5 && slopes[SWAY] < slopes[SURGE] - 0.5, "sway {slopes:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Result 6: heave and sway amplitudes fall with φ0 (heave up to ~120°), surge has an interior
// optimum φ0*.
// ---------------------------------------------------------------------------------------------

/// Force amplitudes (per component) and mean surge over φ0 = 1°..180° in 1° steps.
fn phase_sweep(fin: &Fin, amplitude_deg: f64, frequency_hz: f64) -> (Vec<f64>, [Vec<f64>; 3], Vec<f64>) {
    let phases: Vec<f64> = (1..=180).map(f64::from).collect();
    let mut amplitudes = [vec![], vec![], vec![]];
    let mut thrust = vec![];
    for &phase in &phases {
        let samples = simulate(fin, &wave(amplitude_deg, frequency_hz, phase), SAMPLES);
        for (c, list) in amplitudes.iter_mut().enumerate() {
            list.push(peak(&series(&samples, |s| s.force[c])));
        }
        thrust.push(mean(&series(&samples, |s| s.force[SURGE])));
    }
    (phases, amplitudes, thrust)
}

/// Spec §7 result 6: the heave amplitude falls with φ0 up to about 120° and turns up again
/// towards 180°; the sway amplitude falls with φ0 all the way to 180° (where it vanishes).
///
/// In the model the heave minimum is at φ0 ≈ 115.5° for A = 15°, 30°, 45° (114.4° at 60°).
#[test]
fn result6_heave_and_sway_amplitudes_fall_with_phase_shift() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for amplitude in [15.0, 30.0, 45.0] {
            let (phases, amplitudes, _) = phase_sweep(&fin, amplitude, 2.0);
            let heave = &amplitudes[HEAVE];
            let turn = (0..heave.len()).min_by(|&a, &b| heave[a].total_cmp(&heave[b])).unwrap();
            eprintln!("{element:?} A={amplitude}°: heave amplitude minimum at φ0 = {}°", phases[turn]);
            assert!((105.0..=125.0).contains(&phases[turn]), "heave minimum at {}°", phases[turn]);
            assert!(
                strictly_decreasing(&heave[..=turn]),
                "{element:?} A={amplitude}°: heave not falling up to the turn"
            );
            assert!(strictly_increasing(&heave[turn..]), "{element:?} A={amplitude}°: heave not rising after the turn");
            assert!(heave[heave.len() - 1] > 2.0 * heave[turn]);
            let sway = &amplitudes[SWAY];
            assert!(strictly_decreasing(sway), "{element:?} A={amplitude}°: sway amplitude not falling");
            assert!(sway[sway.len() - 1] <= 1e-12 * sway[0], "sway at 180°: {}", sway[sway.len() - 1]);
        }
    }
}

/// Spec §7 result 6: the surge amplitude and the mean thrust each have a single interior
/// optimum in φ0 (rising, then falling).
///
/// The two optima are close but not equal (A = 30°, f = 2 Hz: amplitude at ≈ 50°, mean at
/// ≈ 58°); the paper treats them as one.
#[test]
fn result6_surge_has_an_interior_optimum_phase_shift() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for amplitude in [15.0, 30.0, 45.0] {
            let (phases, amplitudes, thrust) = phase_sweep(&fin, amplitude, 2.0);
            let amplitude_opt = refined_argmax(&phases, &amplitudes[SURGE]);
            let mean_opt = refined_argmax(&phases, &thrust);
            eprintln!(
                "{element:?} A={amplitude}°: surge amplitude optimum {amplitude_opt:.1}°, mean optimum {mean_opt:.1}°"
            );
            for (name, y) in [("amplitude", &amplitudes[SURGE]), ("mean", &thrust)] {
                let k = (0..y.len()).max_by(|&a, &b| y[a].total_cmp(&y[b])).unwrap();
                assert!(
                    (20.0..=100.0).contains(&phases[k]),
                    "{element:?} A={amplitude}°: {name} optimum {}°",
                    phases[k]
                );
                assert!(strictly_increasing(&y[..=k]) && strictly_decreasing(&y[k..]), "{name} not unimodal");
            }
            assert!((mean_opt - amplitude_opt).abs() < 15.0);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Result 7: φ0* falls as A grows and rises as D grows.
// ---------------------------------------------------------------------------------------------

/// Spec §7 result 7: the mean-thrust optimum φ0* moves to smaller values as A grows (Fig. 5a,
/// f = 2 Hz).
///
/// Model (exact element): A = 15°, 30°, 45°, 60° → φ0* ≈ 70°, 58°, 47°, 39°.
#[test]
fn result7_optimal_phase_shift_falls_as_amplitude_grows() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        let optimum: Vec<f64> = [15.0, 30.0, 45.0, 60.0].map(|a| optimal_phase_shift_deg(&fin, a, 2.0)).to_vec();
        eprintln!("{element:?}: φ0* for A = 15°, 30°, 45°, 60°: {optimum:.1?}");
        assert!(strictly_decreasing(&optimum), "{element:?}: {optimum:?}");
        assert!(optimum.windows(2).all(|w| w[0] - w[1] > 3.0), "{element:?}: {optimum:?}");
    }
}

/// Spec §7 result 7: φ0* moves to larger values as the ray spacing D grows (Fig. 5b, A = 30°,
/// f = 2 Hz).
///
/// Model (exact element): D = 4, 6, 8, 10, 12 cm → φ0* ≈ 43°, 52°, 58°, 62°, 64°.
#[test]
fn result7_optimal_phase_shift_rises_as_spacing_grows() {
    for element in ELEMENTS {
        let optimum: Vec<f64> = [0.04, 0.06, 0.08, 0.10, 0.12]
            .map(|d| {
                let fin = fin_with(element, |p| p.membranes[0].spacing_m = d);
                optimal_phase_shift_deg(&fin, 30.0, 2.0)
            })
            .to_vec();
        eprintln!("{element:?}: φ0* for D = 4, 6, 8, 10, 12 cm: {optimum:.1?}");
        assert!(strictly_increasing(&optimum), "{element:?}: {optimum:?}");
        assert!(optimum.windows(2).all(|w| w[1] - w[0] > 1.0), "{element:?}: {optimum:?}");
    }
}

/// Spec §7 result 7 (corollary of result 5): φ0* does not depend on f, since with q0 clamped
/// the whole thrust curve scales by f².
#[test]
fn result7_optimal_phase_shift_does_not_depend_on_frequency() {
    let fin = paper_fin(SurfaceElement::Exact);
    let at_2hz = optimal_phase_shift_deg(&fin, 30.0, 2.0);
    for frequency in [0.5, 1.0, 1.6] {
        let other = optimal_phase_shift_deg(&fin, 30.0, frequency);
        assert!((other - at_2hz).abs() < 1e-6, "φ0* at {frequency} Hz: {other}° vs {at_2hz}° at 2 Hz");
    }
}

// ---------------------------------------------------------------------------------------------
// Result 8: τΦ grows as φ0 shrinks; τΓ grows with φ0 and does not depend on f.
// ---------------------------------------------------------------------------------------------

/// Peak |torque part| over both rays and one period.
fn peak_torque(samples: &[Sample], part: impl Fn(&Sample) -> [f64; 2]) -> f64 {
    samples.iter().flat_map(part).fold(0.0, |acc, v| acc.max(v.abs()))
}

/// Spec §7 result 8: the peak hydrodynamic torque τΦ grows as φ0 shrinks (Fig. 6, at f = 1 and
/// 2 Hz, A = 30°), for φ0 over (0°, 180°].
///
/// Model behaviour beyond the paper: at larger amplitudes the trend holds only for φ0 up to
/// about 100°-130°: at A = 60° the peak τΦ is smallest near φ0 = 100° (0.1144 N m) and rises
/// again to 0.128 N m at 180°.
#[test]
fn result8_hydrodynamic_torque_grows_as_phase_shift_shrinks() {
    let phases: Vec<f64> = (1..=36).map(|k| 5.0 * f64::from(k)).collect();
    for element in ELEMENTS {
        let fin = paper_fin(element);
        for frequency in [1.0, 2.0] {
            let tau: Vec<f64> = phases
                .iter()
                .map(|&phase| peak_torque(&simulate(&fin, &wave(30.0, frequency, phase), SAMPLES), |s| s.hydro))
                .collect();
            assert!(strictly_decreasing(&tau), "{element:?} f={frequency}: peak τΦ over φ0: {tau:?}");
            assert!(tau[0] > 3.0 * tau[tau.len() - 1]);
        }
    }
    // The large-amplitude turn-up.
    let fin = paper_fin(SurfaceElement::Exact);
    let tau: Vec<f64> = phases
        .iter()
        .map(|&phase| peak_torque(&simulate(&fin, &wave(60.0, 2.0, phase), SAMPLES), |s| s.hydro))
        .collect();
    let turn = (0..tau.len()).min_by(|&a, &b| tau[a].total_cmp(&tau[b])).unwrap();
    eprintln!("A=60°: peak τΦ smallest at φ0 = {}° ({:.4} N m), {:.4} N m at 180°", phases[turn], tau[turn], tau[35]);
    assert!(strictly_decreasing(&tau[..=turn]) && (80.0..=120.0).contains(&phases[turn]));
    assert!(tau[35] > 1.05 * tau[turn]);
}

/// Spec §7 result 8: the peak membrane torque τΓ grows with φ0 (A = 30°: Θ goes from 0 to 60°,
/// below the 81° where τΓ(q12) is largest) and does not depend on f at all: at equal phase it
/// is the same at every frequency, while τΦ scales by f², so the hydrodynamic share grows
/// with f.
///
/// "Exactly" is up to the rounding of τΓ itself: eqs. 5-7 are evaluated as a difference of two
/// terms whose leading parts cancel for α = 1 (τΓ ∝ q12³ for small q12), so τΓ carries a
/// relative error of ~1e-11 near q12 ≈ 4°-5° and more for smaller q12; a one-ulp change of
/// the sample's phase then moves it by up to ~7e-12 of its peak at φ0 = 10°.
#[test]
fn result8_membrane_torque_grows_with_phase_shift_and_ignores_frequency() {
    let phases: Vec<f64> = (1..=36).map(|k| 5.0 * f64::from(k)).collect();
    for element in ELEMENTS {
        let fin = paper_fin(element);
        let gamma: Vec<f64> = phases
            .iter()
            .map(|&phase| peak_torque(&simulate(&fin, &wave(30.0, 2.0, phase), SAMPLES), |s| s.membrane))
            .collect();
        assert!(strictly_increasing(&gamma), "{element:?}: peak τΓ over φ0: {gamma:?}");
        for phase in [10.0, 60.0, 120.0, 180.0] {
            let slow = simulate(&fin, &wave(30.0, 1.0, phase), SAMPLES);
            let scale = peak_torque(&slow, |s| s.membrane);
            for frequency in [0.5, 2.0, 3.0] {
                let fast = simulate(&fin, &wave(30.0, frequency, phase), SAMPLES);
                for (a, b) in slow.iter().zip(&fast) {
                    for i in 0..2 {
                        let gap = (a.membrane[i] - b.membrane[i]).abs();
                        assert!(
                            gap <= 1e-11 * scale,
                            "φ0={phase}° f={frequency}: τΓ differs by {gap:e} (peak {scale:e})"
                        );
                    }
                }
                let share = |samples: &[Sample]| {
                    peak_torque(samples, |s| s.hydro) / peak_torque(samples, |s| s.membrane).max(f64::MIN_POSITIVE)
                };
                let growth = share(&fast) / share(&slow);
                assert!((growth - frequency * frequency).abs() <= 1e-9 * growth, "τΦ/τΓ grew by {growth}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Result 9: the leading ray needs more torque.
// ---------------------------------------------------------------------------------------------

/// Peak |τ_i| of each ray over one period.
fn total_torque_peaks(samples: &[Sample]) -> [f64; 2] {
    [0, 1].map(|i| peak(&series(samples, |s| s.total[i])))
}

/// Spec §7 result 9: the leading ray (q1 for φ0 > 0, q2 for φ0 < 0) needs a larger peak
/// actuator torque than the trailing one (A = 15°-45°, 10° ≤ |φ0| ≤ 170°); the standing wave
/// (φ0 = 180°) needs equal peaks. The asymmetry comes from the membrane: τΦ and τL have equal
/// peaks on both rays, and without membrane stiffness the two total peaks differ by < 1 %
/// (either way), far less than with it (e.g. 63 % at the default gait) once φ0 ≥ 20°.
#[test]
fn result9_leading_ray_needs_more_torque() {
    for element in ELEMENTS {
        let fin = paper_fin(element);
        let slack = fin_with(element, |p| p.membranes[0].stiffness_n_m = 0.0);
        for amplitude in [15.0, 30.0, 45.0] {
            for phase in [10.0, 20.0, 30.0, 60.0, 90.0, 120.0, 150.0, 170.0] {
                let samples = simulate(&fin, &wave(amplitude, 2.0, phase), SAMPLES);
                let peaks = total_torque_peaks(&samples);
                assert!(peaks[0] > peaks[1] * 1.001, "{element:?} A={amplitude}° φ0={phase}°: peaks {peaks:?}");
                let reversed = total_torque_peaks(&simulate(&fin, &wave(amplitude, 2.0, -phase), SAMPLES));
                assert!(reversed[1] > reversed[0] * 1.001, "{element:?} φ0=−{phase}°: {reversed:?}");
                for part in [|s: &Sample| s.hydro, |s: &Sample| s.rigid] {
                    let p = [0, 1].map(|i| peak(&series(&samples, |s| part(s)[i])));
                    assert!((p[0] - p[1]).abs() <= 1e-3 * p[0], "{element:?} A={amplitude}° φ0={phase}°: {p:?}");
                }
                let slack_peaks = total_torque_peaks(&simulate(&slack, &wave(amplitude, 2.0, phase), SAMPLES));
                let gap = (peaks[0] - peaks[1]) / peaks[0];
                let slack_gap = (slack_peaks[0] - slack_peaks[1]).abs() / slack_peaks[0];
                assert!(slack_gap < 0.01, "{element:?} A={amplitude}° φ0={phase}°: slack gap {slack_gap}");
                if phase >= 20.0 {
                    assert!(slack_gap < 0.2 * gap, "{element:?} A={amplitude}° φ0={phase}°: gap {gap} vs {slack_gap}");
                }
            }
        }
        let standing = total_torque_peaks(&simulate(&fin, &wave(30.0, 2.0, 180.0), SAMPLES));
        assert!((standing[0] - standing[1]).abs() <= 1e-9 * standing[0], "standing wave: {standing:?}");
    }
}

/// Spec §7 result 9, limit of the claim: for very small φ0 the membrane torque (∝ Θ³) is too
/// small to matter and the trailing ray needs very slightly more torque. At A = 15° the
/// leading ray needs more only from φ0 ≈ 7.1° (at A = 30° from ≈ 4.1°); at A = 15°, φ0 = 4°
/// the trailing ray's peak is 0.046 % larger.
#[test]
fn result9_trailing_ray_needs_slightly_more_torque_at_tiny_phase_shifts() {
    let fin = paper_fin(SurfaceElement::Exact);
    for (amplitude, phase) in [(15.0, 2.0), (15.0, 4.0), (15.0, 6.0), (30.0, 2.0), (30.0, 3.0)] {
        let peaks = total_torque_peaks(&simulate(&fin, &wave(amplitude, 2.0, phase), FINE_SAMPLES));
        let gap = (peaks[0] - peaks[1]) / peaks[0];
        eprintln!("A={amplitude}° φ0={phase}°: (leading − trailing)/leading peak torque = {gap:.2e}");
        assert!(gap < 0.0 && gap > -1e-3, "A={amplitude}° φ0={phase}°: gap {gap}");
    }
    for (amplitude, phase) in [(15.0, 8.0), (30.0, 5.0)] {
        let peaks = total_torque_peaks(&simulate(&fin, &wave(amplitude, 2.0, phase), FINE_SAMPLES));
        assert!(peaks[0] > peaks[1], "A={amplitude}° φ0={phase}°: {peaks:?}");
    }
}
