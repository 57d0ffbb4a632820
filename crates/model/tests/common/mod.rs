//! Brute-force reference of the two-ray unit, built from first principles and independent of the
//! fast path in `unit.rs`: no roots of P, no closed-form h-integrals, no series.
//!
//! - [`integrate`]: globally adaptive Gauss–Kronrod (G7K15) quadrature of a vector integrand.
//! - [`reference_hydrodynamics`]: `∫∫` of the raw drag integrand built from the surface point
//!   `r(h, w̄)` (eqs. 8-9), its partial derivatives, the normal `N = r_h × r_w̄`, the point velocity
//!   `ṙ = Σ ∂r/∂q_i q̇_i` and the drag law `f_n = −½ρC_n e_n v_n|v_n|` (eq. 11); adaptive in w̄
//!   (outer) and in h (inner), so the kinks of `v_n|v_n|` are found by adaptivity alone.
//! - [`reference_membrane_torque`]: eq. 6 with the `asinh` part written as the integral it came
//!   from, `(D²/2p³)(sqrt(κ⁴+κ²) − asinh κ) = ∫_0^x s²/sqrt(D² + p²s²) ds`, so it does not cancel.
//! - [`strip_torque`], [`strip_energy_excess`]: the ν = 0 strip model of spec §3.
#![allow(dead_code)] // each test binary uses a part of the reference

use finopt_model::{FluidParams, MembraneParams, SurfaceElement, TravelingWave, UnitForces, UnitState};

/// Abscissae of the 15-point Kronrod rule on [−1, 1] (non-negative half, descending; QUADPACK qk15).
#[allow(clippy::excessive_precision)] // QUADPACK's published digits, kept verbatim
const XGK: [f64; 8] = [
    0.991_455_371_120_812_639_206_854_697_526_329,
    0.949_107_912_342_758_524_526_189_684_047_851,
    0.864_864_423_359_769_072_789_712_788_640_926,
    0.741_531_185_599_394_439_863_864_773_280_788,
    0.586_087_235_467_691_130_294_144_845_693_013,
    0.405_845_151_377_397_166_906_606_412_076_961,
    0.207_784_955_007_898_467_600_689_403_773_245,
    0.0,
];
/// Kronrod weights matching [`XGK`].
#[allow(clippy::excessive_precision)] // QUADPACK's published digits, kept verbatim
const WGK: [f64; 8] = [
    0.022_935_322_010_529_224_963_732_008_058_970,
    0.063_092_092_629_978_553_290_700_663_189_204,
    0.104_790_010_322_250_183_839_876_322_541_518,
    0.140_653_259_715_525_918_745_189_590_510_238,
    0.169_004_726_639_267_902_826_583_426_598_550,
    0.190_350_578_064_785_409_913_256_402_421_014,
    0.204_432_940_075_298_892_414_161_999_234_649,
    0.209_482_141_084_727_828_012_999_174_891_714,
];
/// Weights of the embedded 7-point Gauss rule, at XGK[1], XGK[3], XGK[5], XGK[7].
#[allow(clippy::excessive_precision)] // QUADPACK's published digits, kept verbatim
const WG: [f64; 4] = [
    0.129_484_966_168_869_693_270_611_432_679_082,
    0.279_705_391_489_276_667_901_467_771_423_780,
    0.381_830_050_505_118_944_950_369_775_488_975,
    0.417_959_183_673_469_387_755_102_040_816_327,
];

/// One G7K15 panel: (Kronrod value, |Kronrod − Gauss|, Kronrod value of |f|) per component.
fn gk15<const M: usize>(f: &mut impl FnMut(f64) -> [f64; M], a: f64, b: f64) -> ([f64; M], [f64; M], [f64; M]) {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    let mut kronrod = [0.0; M];
    let mut gauss = [0.0; M];
    let mut absolute = [0.0; M];
    for (j, (&x, &wk)) in XGK.iter().zip(&WGK).enumerate() {
        let points: &[f64] = if x == 0.0 { &[0.0] } else { &[-x, x] };
        for &t in points {
            let value = f(mid + half * t);
            for c in 0..M {
                kronrod[c] += wk * value[c];
                absolute[c] += wk * value[c].abs();
                if j % 2 == 1 {
                    gauss[c] += WG[j / 2] * value[c];
                }
            }
        }
    }
    let mut error = [0.0; M];
    for c in 0..M {
        kronrod[c] *= half;
        absolute[c] *= half.abs();
        error[c] = ((kronrod[c] - gauss[c] * half).abs()).max(f64::EPSILON * absolute[c]);
    }
    (kronrod, error, absolute)
}

/// When an adaptive quadrature may stop: for every component c,
/// `Σ |K − G|_c ≤ max(relative · ∫|f_{scale_from[c]}|, absolute[c])`.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance<const M: usize> {
    /// Relative tolerance.
    pub relative: f64,
    /// Absolute floor per component (needed where a component is pure rounding noise).
    pub absolute: [f64; M],
    /// Which component's absolute integral scales the relative tolerance of each component.
    pub scale_from: [usize; M],
}

impl<const M: usize> Tolerance<M> {
    /// Relative to each component's own absolute integral, no floor.
    pub fn relative(relative: f64) -> Self {
        Self { relative, absolute: [0.0; M], scale_from: std::array::from_fn(|c| c) }
    }
}

/// Globally adaptive G7K15 quadrature of a vector integrand over [a, b].
///
/// Starts from `initial_panels` equal panels, each bisected once, and then bisects the panel with
/// the largest normalized error estimate until the [`Tolerance`] is met. The error estimate of a
/// panel is the larger of `|K15 − G7|` and a quarter of `|K(parent) − K(child 1) − K(child 2)|`:
/// at a kink (a jump of f'') `|K15 − G7|` alone can be small by accident for some kink positions,
/// while the parent's error, of which the children's is at most about 1/8 each, cannot. Panics if
/// it needs more than `max_panels` (a reference that silently stops early is worse than none).
pub fn integrate<const M: usize>(
    mut f: impl FnMut(f64) -> [f64; M],
    a: f64,
    b: f64,
    tolerance: &Tolerance<M>,
    initial_panels: usize,
    max_panels: usize,
) -> [f64; M] {
    #[derive(Clone, Copy)]
    struct Panel<const M: usize> {
        a: f64,
        b: f64,
        value: [f64; M],
        error: [f64; M],
        absolute: [f64; M],
    }
    fn evaluate<const M: usize>(f: &mut impl FnMut(f64) -> [f64; M], lo: f64, hi: f64) -> Panel<M> {
        let (value, error, absolute) = gk15(f, lo, hi);
        Panel { a: lo, b: hi, value, error, absolute }
    }
    fn bisect<const M: usize>(f: &mut impl FnMut(f64) -> [f64; M], parent: &Panel<M>) -> [Panel<M>; 2] {
        let mid = 0.5 * (parent.a + parent.b);
        let mut children = [evaluate(f, parent.a, mid), evaluate(f, mid, parent.b)];
        for c in 0..M {
            let parent_error = (parent.value[c] - children[0].value[c] - children[1].value[c]).abs();
            for child in &mut children {
                child.error[c] = child.error[c].max(0.25 * parent_error);
            }
        }
        children
    }
    let mut panels: Vec<Panel<M>> = Vec::with_capacity(4 * initial_panels);
    for k in 0..initial_panels {
        let lo = a + (b - a) * k as f64 / initial_panels as f64;
        let hi = a + (b - a) * (k + 1) as f64 / initial_panels as f64;
        let parent = evaluate(&mut f, lo, hi);
        panels.extend(bisect(&mut f, &parent));
    }
    loop {
        let mut absolute = [0.0; M];
        let mut error = [0.0; M];
        for p in &panels {
            for c in 0..M {
                absolute[c] += p.absolute[c];
                error[c] += p.error[c];
            }
        }
        let allowed: [f64; M] = std::array::from_fn(|c| {
            (tolerance.relative * absolute[tolerance.scale_from[c]]).max(tolerance.absolute[c])
        });
        if (0..M).all(|c| error[c] <= allowed[c]) {
            let mut total = [0.0; M];
            for p in &panels {
                for c in 0..M {
                    total[c] += p.value[c];
                }
            }
            return total;
        }
        assert!(
            panels.len() < max_panels,
            "adaptive quadrature did not converge on [{a}, {b}] within {max_panels} panels: error {error:?} vs allowed {allowed:?}"
        );
        let normalized = |p: &Panel<M>| {
            (0..M).map(|c| if allowed[c] > 0.0 { p.error[c] / allowed[c] } else { p.error[c] }).fold(0.0, f64::max)
        };
        let worst = (0..panels.len())
            .max_by(|&i, &j| normalized(&panels[i]).total_cmp(&normalized(&panels[j])))
            .expect("at least one panel");
        let parent = panels.swap_remove(worst);
        panels.extend(bisect(&mut f, &parent));
    }
}

/// Scalar convenience wrapper of [`integrate`], relative tolerance only.
pub fn integrate_scalar(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, rel_tol: f64) -> f64 {
    integrate(|x| [f(x)], a, b, &Tolerance::relative(rel_tol), 2, 4000)[0]
}

fn cross(u: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
}

fn dot(u: [f64; 3], v: [f64; 3]) -> f64 {
    u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
}

fn norm(u: [f64; 3]) -> f64 {
    dot(u, u).sqrt()
}

/// The membrane surface of one unit at one configuration `q = [q0, q1, q2]` (eqs. 8-9).
#[derive(Clone, Copy, Debug)]
pub struct Surface {
    /// Surge position q0, m (does not enter the forces; kept to write r literally).
    pub q0: f64,
    /// Ray angles [q1, q2], rad.
    pub angles: [f64; 2],
    /// Spacing D between the ray joints, m.
    pub spacing: f64,
}

impl Surface {
    /// `r(h, w̄) = [h(c1(1−w̄) + c2 w̄), h(s1(1−w̄) + s2 w̄), q0 + D/2 − D w̄]`.
    pub fn point(&self, h: f64, w: f64) -> [f64; 3] {
        let [q1, q2] = self.angles;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        [h * (c1 * (1.0 - w) + c2 * w), h * (s1 * (1.0 - w) + s2 * w), self.q0 + 0.5 * self.spacing - self.spacing * w]
    }

    /// `∂r/∂h`, differentiated by hand from [`Surface::point`].
    pub fn r_h(&self, _h: f64, w: f64) -> [f64; 3] {
        let [q1, q2] = self.angles;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        [c1 * (1.0 - w) + c2 * w, s1 * (1.0 - w) + s2 * w, 0.0]
    }

    /// `∂r/∂w̄`, differentiated by hand from [`Surface::point`].
    pub fn r_w(&self, h: f64, _w: f64) -> [f64; 3] {
        let [q1, q2] = self.angles;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        [h * (c2 - c1), h * (s2 - s1), -self.spacing]
    }

    /// `[∂r/∂q0, ∂r/∂q1, ∂r/∂q2]` (the columns of J), differentiated by hand from [`Surface::point`].
    pub fn r_q(&self, h: f64, w: f64) -> [[f64; 3]; 3] {
        let [q1, q2] = self.angles;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        [[0.0, 0.0, 1.0], [-h * s1 * (1.0 - w), h * c1 * (1.0 - w), 0.0], [-h * s2 * w, h * c2 * w, 0.0]]
    }

    /// `[∂²r/∂q1², ∂²r/∂q2²]` (the mixed and q0 second derivatives vanish), differentiated by
    /// hand from [`Surface::r_q`].
    pub fn r_qq(&self, h: f64, w: f64) -> [[f64; 3]; 2] {
        let [q1, q2] = self.angles;
        let (s1, c1) = q1.sin_cos();
        let (s2, c2) = q2.sin_cos();
        [[-h * c1 * (1.0 - w), -h * s1 * (1.0 - w), 0.0], [-h * c2 * w, -h * s2 * w, 0.0]]
    }

    /// The unit normal `e_n = N/|N|` and the area element `|N|`, `N = r_h × r_w̄`; None where
    /// the surface degenerates (`|N| = 0`).
    pub fn unit_normal(&self, h: f64, w: f64) -> Option<([f64; 3], f64)> {
        let normal = cross(self.r_h(h, w), self.r_w(h, w));
        let area = norm(normal);
        (area != 0.0).then(|| (normal.map(|v| v / area), area))
    }

    /// Length of the strip at height h, `|r(h, 1) − r(h, 0)|` (the paper's w_max).
    pub fn strip_length(&self, h: f64) -> f64 {
        let (p0, p1) = (self.point(h, 0.0), self.point(h, 1.0));
        norm([p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]])
    }
}

/// The raw integrand at (h, w̄) per dh dw̄: `[f_n ds (3 components), Jᵀ(−f_n) ds (3 components),
/// |f_n| ds, h |f_n| ds, ½ρC_n |ṙ|² ds]`. The last three are magnitudes that set the tolerances:
/// no force component exceeds `|f_n| ds` and no torque `h |f_n| ds`; the rounding noise of
/// `v_n = e_n·ṙ` is relative to |ṙ|, so `½ρC_n |ṙ|² ds` bounds the noise of the drag.
pub fn raw_integrand(
    surface: &Surface,
    rates: [f64; 3],
    fluid: &FluidParams,
    element: SurfaceElement,
    h: f64,
    w: f64,
) -> [f64; 9] {
    let Some((e_n, area)) = surface.unit_normal(h, w) else {
        return [0.0; 9];
    };
    let columns = surface.r_q(h, w);
    let mut velocity = [0.0; 3];
    for (column, rate) in columns.iter().zip(rates) {
        for k in 0..3 {
            velocity[k] += column[k] * rate;
        }
    }
    let v_n = dot(e_n, velocity);
    let half_rho_cn = 0.5 * fluid.density_kg_m3 * fluid.drag_coefficient;
    let pressure = -half_rho_cn * v_n * v_n.abs();
    let ds = match element {
        SurfaceElement::Exact => area,
        SurfaceElement::Paper => surface.strip_length(h),
    };
    let f = e_n.map(|v| v * pressure * ds);
    let magnitude = pressure.abs() * ds;
    let bound = half_rho_cn * dot(velocity, velocity) * ds;
    [f[0], f[1], f[2], -dot(columns[0], f), -dot(columns[1], f), -dot(columns[2], f), magnitude, h * magnitude, bound]
}

/// Relative tolerance of the outer (w̄) reference quadrature.
pub const OUTER_TOLERANCE: f64 = 1e-14;
/// Relative tolerance of the inner (h) reference quadrature.
pub const INNER_TOLERANCE: f64 = 1e-15;

/// `[Fx, Fy, Fz, Φ0, τΦ1, τΦ2]` by adaptive quadrature of [`raw_integrand`] (w̄ outer, h inner).
///
/// Tolerances: the forces to [`OUTER_TOLERANCE`] of `∫∫|f_n| ds`, the torques of `∫∫ h|f_n| ds`,
/// with absolute floors of 1e-14 (outer) and 2e-15 (inner) of `B = ∫∫ ½ρC_n|ṙ|² ds` (times h_max
/// for torques). Without a floor no tolerance can be met on lines w̄ where P nearly vanishes: there
/// v_n = e_n·ṙ is mostly rounding noise of relative size 1e-16 |ṙ|/|v_n|.
pub fn reference_hydrodynamics(membrane: &MembraneParams, fluid: &FluidParams, state: &UnitState) -> [f64; 6] {
    reference_hydrodynamics_with(membrane, fluid, state, OUTER_TOLERANCE, INNER_TOLERANCE, 4)
}

/// [`reference_hydrodynamics`] with explicit relative tolerances (outer, inner) and number of
/// initial panels in w̄ (a different count puts the kinks at different places in the panels:
/// two runs that agree were not fooled by a lucky error estimate).
pub fn reference_hydrodynamics_with(
    membrane: &MembraneParams,
    fluid: &FluidParams,
    state: &UnitState,
    outer_tolerance: f64,
    inner_tolerance: f64,
    initial_panels: usize,
) -> [f64; 6] {
    let surface = Surface { q0: 0.0, angles: state.angles_rad, spacing: membrane.spacing_m };
    let rates = [state.surge_velocity_m_s, state.rates_rad_s[0], state.rates_rad_s[1]];
    let element = fluid.surface_element;
    let (h_min, h_max) = (membrane.h_min_m, membrane.h_max_m);
    let integrand = |h: f64, w: f64| raw_integrand(&surface, rates, fluid, element, h, w);
    let scale_from = [6, 6, 6, 6, 7, 7, 6, 7, 8];
    // Rough total of the bound B, for the floors: a fixed 60 × 30 Kronrod product.
    let fixed = Tolerance { relative: f64::INFINITY, absolute: [0.0; 9], scale_from };
    let rough = integrate(|w| integrate(|h| integrand(h, w), h_min, h_max, &fixed, 2, 2), 0.0, 1.0, &fixed, 4, 4);
    let lever = [1.0, 1.0, 1.0, 1.0, h_max, h_max, 1.0, h_max, 1.0];
    let floor = |relative: f64| -> [f64; 9] { std::array::from_fn(|c| relative * rough[8] * lever[c]) };
    let inner = Tolerance { relative: inner_tolerance, absolute: floor(2e-15), scale_from };
    let outer = Tolerance { relative: outer_tolerance, absolute: floor(1e-14), scale_from };
    let total = integrate(
        |w| integrate(|h| integrand(h, w), h_min, h_max, &inner, 1, 400),
        0.0,
        1.0,
        &outer,
        initial_panels,
        20_000,
    );
    [total[0], total[1], total[2], total[3], total[4], total[5]]
}

/// `p² = 2(1 − cos q12)`, written as `4 sin²(q12/2)` so that it keeps its digits at small q12.
fn p_squared(separation: f64) -> f64 {
    let s = (0.5 * separation).sin();
    4.0 * s * s
}

/// `U(x) = x³/(3D) − ∫_0^x s²/sqrt(D² + p²s²) ds = ∫_0^x s² (w − D)/(D w) ds`, w = sqrt(D² + p²s²),
/// by quadrature with `w − D = p²s²/(w + D)`: no cancellation as p → 0. (Eq. 7's asinh term is
/// `(D²/2p³)(sqrt(κ⁴+κ²) − asinh κ) = ∫_0^x s²/w ds = x³/(3D) − U(x)`.)
fn strip_deficit(spacing: f64, p_sq: f64, x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let integrand = |s: f64| {
        let w = (spacing * spacing + p_sq * s * s).sqrt();
        s * s * (p_sq * s * s / (w + spacing)) / (spacing * w)
    };
    integrate_scalar(integrand, 0.0, x, 1e-15)
}

/// Membrane torque on ray 1 by eq. 6 of the paper, `τΓ1 = sin q12 · Eζ · (Λ(h_max) − Λ(h_min))`,
/// `Λ(x) = (x³α/3D)(1 + ν(8 − 3α sqrt(κ²+1))/4) − (1 + ν(4+α²)/4)(D²/2p³)(sqrt(κ⁴+κ²) − asinh κ)`.
///
/// Evaluated without cancellation: the asinh term as `x³/(3D) − U(x)` ([`strip_deficit`]) and
/// `sqrt(κ²+1) = 1 + κ²/(sqrt(κ²+1) + 1)`, so that `Λ = (x³/3D)[(α − 1) − ν(α − 1)²]
/// − (x³α/3D)(3αν/4) κ²/(sqrt(κ²+1) + 1) + (1 + ν(4+α²)/4) U(x)`. (The constant collects
/// `α(1 + ν(8 − 3α)/4) − (1 + ν(4+α²)/4)`.)
pub fn reference_membrane_torque(membrane: &MembraneParams, separation: f64) -> f64 {
    let d = membrane.spacing_m;
    let alpha = membrane.tension_ratio;
    let nu = membrane.poisson_ratio;
    let p_sq = p_squared(separation);
    let lambda = |x: f64| {
        if x == 0.0 {
            return 0.0;
        }
        let cube = x.powi(3) / (3.0 * d);
        let kappa_sq = x * x * p_sq / (d * d);
        let root_excess = kappa_sq / ((kappa_sq + 1.0).sqrt() + 1.0);
        let constant = (alpha - 1.0) - nu * (alpha - 1.0) * (alpha - 1.0);
        cube * constant - cube * alpha * 0.75 * alpha * nu * root_excess
            + (1.0 + nu * (4.0 + alpha * alpha) / 4.0) * strip_deficit(d, p_sq, x)
    };
    separation.sin() * membrane.stiffness_n_m * (lambda(membrane.h_max_m) - lambda(membrane.h_min_m))
}

/// Eq. 6 evaluated literally (asinh and all), for a check of the rearrangement above where it
/// does not cancel.
pub fn literal_membrane_torque(membrane: &MembraneParams, separation: f64) -> f64 {
    let d = membrane.spacing_m;
    let alpha = membrane.tension_ratio;
    let nu = membrane.poisson_ratio;
    let p = (2.0 * (1.0 - separation.cos())).sqrt();
    let lambda = |x: f64| {
        let kappa = x * p / d;
        x.powi(3) * alpha / (3.0 * d) * (1.0 + nu * (8.0 - 3.0 * alpha * (kappa * kappa + 1.0).sqrt()) / 4.0)
            - d * d / (2.0 * p.powi(3))
                * ((kappa.powi(4) + kappa * kappa).sqrt() - kappa.asinh())
                * (1.0 + nu * (4.0 + alpha * alpha) / 4.0)
    };
    separation.sin() * membrane.stiffness_n_m * (lambda(membrane.h_max_m) - lambda(membrane.h_min_m))
}

/// Strip length `w(x) = sqrt(D² + 2x²(1 − cos q12))` and `w − D` without cancellation.
fn strip_length_and_excess(spacing: f64, separation: f64, x: f64) -> (f64, f64) {
    let stretch = x * x * p_squared(separation);
    let w = (spacing * spacing + stretch).sqrt();
    (w, stretch / (w + spacing))
}

/// ν = 0 strip model: `τ = ∫ Eζ ε(x) ∂w(x)/∂q12 dx`, `ε = (w − ℓ)/ℓ`, `∂w/∂q12 = x² sin q12 / w`.
pub fn strip_torque(membrane: &MembraneParams, separation: f64) -> f64 {
    let d = membrane.spacing_m;
    let natural = d / membrane.tension_ratio;
    let integrand = |x: f64| {
        let (w, excess) = strip_length_and_excess(d, separation, x);
        let strain = (excess + (d - natural)) / natural;
        let dw = x * x * separation.sin() / w;
        membrane.stiffness_n_m * strain * dw
    };
    integrate_scalar(integrand, membrane.h_min_m, membrane.h_max_m, 1e-15)
}

/// ν = 0 strip energy above its value at q12 = 0, `E(q12) − E(0) = ½Eζℓ ∫ (ε² − ε0²) dx`,
/// `ε0 = α − 1`, with `ε² − ε0² = (ε − ε0)(ε + ε0)`, `ε − ε0 = (w − D)/ℓ`.
pub fn strip_energy_excess(membrane: &MembraneParams, separation: f64) -> f64 {
    let d = membrane.spacing_m;
    let natural = d / membrane.tension_ratio;
    let strain0 = membrane.tension_ratio - 1.0;
    let integrand = |x: f64| {
        let (_, excess) = strip_length_and_excess(d, separation, x);
        let delta = excess / natural;
        0.5 * membrane.stiffness_n_m * natural * delta * (delta + 2.0 * strain0)
    };
    integrate_scalar(integrand, membrane.h_min_m, membrane.h_max_m, 1e-15)
}

/// Number of outputs compared: `[Fx, Fy, Fz, Φ0, τΦ1, τΦ2, τΓ1, τΓ2]`.
pub const OUTPUTS: usize = 8;
/// Names of the compared outputs, for messages.
pub const OUTPUT_NAMES: [&str; OUTPUTS] = ["Fx", "Fy", "Fz", "Phi0", "tauPhi1", "tauPhi2", "tauGamma1", "tauGamma2"];

/// Reference values of every output of `TwoRayUnit::forces`.
pub fn reference_outputs(membrane: &MembraneParams, fluid: &FluidParams, state: &UnitState) -> [f64; OUTPUTS] {
    let hydro = reference_hydrodynamics(membrane, fluid, state);
    let separation = state.angles_rad[0] - state.angles_rad[1];
    let torque = reference_membrane_torque(membrane, separation);
    [hydro[0], hydro[1], hydro[2], hydro[3], hydro[4], hydro[5], torque, -torque]
}

/// The outputs of the fast path, in the order of [`reference_outputs`].
pub fn flatten(forces: &UnitForces) -> [f64; OUTPUTS] {
    let [fx, fy, fz] = forces.force_n;
    let [g0, g1, g2] = forces.generalized_force;
    let [m1, m2] = forces.membrane_torque_nm;
    [fx, fy, fz, g0, g1, g2, m1, m2]
}

/// The unit state of rays `k`, `k + 1` of a traveling wave at time t, clamped carriage.
pub fn gait_state(wave: &TravelingWave, k: usize, time_s: f64) -> UnitState {
    let a = wave.ray_motion(k, time_s);
    let b = wave.ray_motion(k + 1, time_s);
    UnitState {
        surge_velocity_m_s: 0.0,
        angles_rad: [a.angle_rad, b.angle_rad],
        rates_rad_s: [a.rate_rad_s, b.rate_rad_s],
        accelerations_rad_s2: [a.acceleration_rad_s2, b.acceleration_rad_s2],
        surge_acceleration_m_s2: 0.0,
    }
}

/// Component-wise maximum of absolute values.
pub fn max_abs(acc: &mut [f64; OUTPUTS], values: &[f64; OUTPUTS]) {
    for (a, v) in acc.iter_mut().zip(values) {
        *a = a.max(v.abs());
    }
}

/// The raw added-mass integrand at (h, w̄) per dh dw̄: `[f_a ds (3 components), Jᵀ(−f_a) ds
/// (3 components), |f_a| ds, h |f_a| ds]` with `f_a = −C_a ρ (π/4) w a_n e_n` (strip theory), the
/// strip's chord `w = |r(h, 1) − r(h, 0)|`, `a_n = e_n·r̈` and the point acceleration
/// `r̈ = Σ ∂r/∂q_i q̈_i + Σ ∂²r/∂q_i² q̇_i²` built from the surface point alone.
pub fn raw_added_mass_integrand(
    surface: &Surface,
    rates: [f64; 3],
    accelerations: [f64; 3],
    fluid: &FluidParams,
    h: f64,
    w: f64,
) -> [f64; 8] {
    let Some((e_n, area)) = surface.unit_normal(h, w) else {
        return [0.0; 8];
    };
    let columns = surface.r_q(h, w);
    let second = surface.r_qq(h, w);
    let mut acceleration = [0.0; 3];
    for k in 0..3 {
        acceleration[k] = columns[0][k] * accelerations[0]
            + columns[1][k] * accelerations[1]
            + columns[2][k] * accelerations[2]
            + second[0][k] * rates[1] * rates[1]
            + second[1][k] * rates[2] * rates[2];
    }
    let chord = surface.strip_length(h);
    let a_n = dot(e_n, acceleration);
    let ds = match fluid.surface_element {
        SurfaceElement::Exact => area,
        SurfaceElement::Paper => chord,
    };
    let pressure = -fluid.added_mass_coefficient * fluid.density_kg_m3 * std::f64::consts::FRAC_PI_4 * chord * a_n;
    let f = e_n.map(|v| v * pressure * ds);
    let magnitude = pressure.abs() * ds;
    [f[0], f[1], f[2], -dot(columns[0], f), -dot(columns[1], f), -dot(columns[2], f), magnitude, h * magnitude]
}

/// `[Fx, Fy, Fz, Φ0, τ1, τ2]` of the added mass by adaptive quadrature of
/// [`raw_added_mass_integrand`] (w̄ outer, h inner; the integrand is smooth), forces to `tolerance`
/// of `∫∫|f_a| ds` and torques of `∫∫ h|f_a| ds`.
pub fn reference_added_mass(
    membrane: &MembraneParams,
    fluid: &FluidParams,
    state: &UnitState,
    tolerance: f64,
) -> [f64; 6] {
    let surface = Surface { q0: 0.0, angles: state.angles_rad, spacing: membrane.spacing_m };
    let rates = [state.surge_velocity_m_s, state.rates_rad_s[0], state.rates_rad_s[1]];
    let accelerations = [state.surge_acceleration_m_s2, state.accelerations_rad_s2[0], state.accelerations_rad_s2[1]];
    let (h_min, h_max) = (membrane.h_min_m, membrane.h_max_m);
    let integrand = |h: f64, w: f64| raw_added_mass_integrand(&surface, rates, accelerations, fluid, h, w);
    let scale_from = [6, 6, 6, 6, 7, 7, 6, 7];
    let fixed = Tolerance { relative: f64::INFINITY, absolute: [0.0; 8], scale_from };
    let rough = integrate(|w| integrate(|h| integrand(h, w), h_min, h_max, &fixed, 2, 2), 0.0, 1.0, &fixed, 4, 4);
    let lever = [1.0, 1.0, 1.0, 1.0, h_max, h_max, 1.0, h_max];
    let floor = |relative: f64| -> [f64; 8] { std::array::from_fn(|c| relative * rough[6] * lever[c]) };
    let inner = Tolerance { relative: 0.1 * tolerance, absolute: floor(1e-15), scale_from };
    let outer = Tolerance { relative: tolerance, absolute: floor(1e-14), scale_from };
    let total = integrate(|w| integrate(|h| integrand(h, w), h_min, h_max, &inner, 1, 400), 0.0, 1.0, &outer, 2, 4000);
    [total[0], total[1], total[2], total[3], total[4], total[5]]
}
