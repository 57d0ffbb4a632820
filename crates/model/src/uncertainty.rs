//! The model's uncertain coefficients and a box of their values.
//!
//! At a fixed motion (q, q̇, q̈) every output of the model is affine in each of the drag
//! coefficient C_n (the drag is `−½ρC_n e_n v_n|v_n|`), the added-mass coefficient C_a
//! (`−C_a ρ (π/4) w a_n e_n`), the viscous joint friction b (`b q̇`) and the Coulomb joint
//! friction k_c (`k_c sgn q̇`, or `k_c tanh(q̇/ε)` smoothed), and they enter separate terms, so a
//! ray torque is affine in θ = (C_n, C_a, b, k_c) jointly:
//! `τ_i(θ) = τ_i(θ₀) + Σ_k (θ_k − θ₀_k) ∂τ_i/∂θ_k` with `∂τ_i/∂θ_k` independent of θ. An affine
//! function takes its extremes over a box at the box's vertices, so a limit `|τ_i(t; θ)| ≤ τ_max`
//! holds for every θ in the box exactly when it holds at the 2^K vertices ([`CoefficientBox`]).

use crate::{Fin, FinParams, ModelError};

/// A coefficient of the model that calibration fits and an uncertainty box bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Coefficient {
    /// The drag coefficient C_n (`fluid.drag_coefficient`).
    Drag,
    /// The added-mass coefficient C_a (`fluid.added_mass_coefficient`).
    AddedMass,
    /// Viscous joint friction b, N m s/rad (`ray.viscous_friction_nm_s_rad`, every ray).
    ViscousFriction,
    /// Coulomb joint friction k_c, N m (`ray.coulomb_friction_nm`, every ray).
    CoulombFriction,
}

impl Coefficient {
    /// Every coefficient, in the order of the reports.
    pub const ALL: [Self; 4] = [Self::Drag, Self::AddedMass, Self::ViscousFriction, Self::CoulombFriction];

    /// Its key in a problem file's table (and in `--fit`, and in `[uncertainty]`).
    pub fn key(self) -> &'static str {
        match self {
            Self::Drag => "drag_coefficient",
            Self::AddedMass => "added_mass_coefficient",
            Self::ViscousFriction => "viscous_friction_nm_s_rad",
            Self::CoulombFriction => "coulomb_friction_nm",
        }
    }

    /// The coefficient of a key ([`Coefficient::key`]), if it is one.
    pub fn from_key(key: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.key() == key)
    }

    /// Its symbol in reports: `C_n`, `C_a`, `b`, `k_c`.
    pub fn symbol(self) -> &'static str {
        match self {
            Self::Drag => "C_n",
            Self::AddedMass => "C_a",
            Self::ViscousFriction => "b",
            Self::CoulombFriction => "k_c",
        }
    }

    /// Its unit (empty for the dimensionless fluid coefficients).
    pub fn unit(self) -> &'static str {
        match self {
            Self::Drag | Self::AddedMass => "",
            Self::ViscousFriction => "N m s/rad",
            Self::CoulombFriction => "N m",
        }
    }

    /// The problem file's table holding it.
    pub fn table(self) -> &'static str {
        match self {
            Self::Drag | Self::AddedMass => "fluid",
            Self::ViscousFriction | Self::CoulombFriction => "ray",
        }
    }

    /// Whether forces depend on it (friction acts on the torques only).
    pub fn moves_forces(self) -> bool {
        matches!(self, Self::Drag | Self::AddedMass)
    }

    /// Its value in a fin's parameters (friction: the first ray's).
    pub fn get(self, fin: &FinParams) -> f64 {
        match self {
            Self::Drag => fin.fluid.drag_coefficient,
            Self::AddedMass => fin.fluid.added_mass_coefficient,
            Self::ViscousFriction => fin.rays[0].viscous_friction_nm_s_rad,
            Self::CoulombFriction => fin.rays[0].coulomb_friction_nm,
        }
    }

    /// Its values in a fin: one for the fluid's, one per ray for friction.
    pub fn values_in(self, fin: &Fin) -> Vec<f64> {
        match self {
            Self::Drag => vec![fin.fluid().drag_coefficient],
            Self::AddedMass => vec![fin.fluid().added_mass_coefficient],
            Self::ViscousFriction => fin.rays().iter().map(|r| r.viscous_friction_nm_s_rad).collect(),
            Self::CoulombFriction => fin.rays().iter().map(|r| r.coulomb_friction_nm).collect(),
        }
    }

    /// Sets it in a fin's parameters (friction: on every ray).
    pub fn set(self, fin: &mut FinParams, value: f64) {
        match self {
            Self::Drag => fin.fluid.drag_coefficient = value,
            Self::AddedMass => fin.fluid.added_mass_coefficient = value,
            Self::ViscousFriction => fin.rays.iter_mut().for_each(|r| r.viscous_friction_nm_s_rad = value),
            Self::CoulombFriction => fin.rays.iter_mut().for_each(|r| r.coulomb_friction_nm = value),
        }
    }

    /// Parses a comma-separated list of keys, each known and listed once; the error is the reason.
    pub fn parse_list(text: &str) -> Result<Vec<Self>, String> {
        let mut out = Vec::new();
        for name in text.split(',').map(str::trim) {
            let coefficient = Self::from_key(name).ok_or_else(|| {
                let known: Vec<&str> = Self::ALL.iter().map(|c| c.key()).collect();
                let shown: String = name.chars().take(40).collect();
                let more = if name.chars().count() > 40 { "…" } else { "" };
                format!("unknown coefficient `{shown}{more}` (expected a comma-separated list of {})", known.join(", "))
            })?;
            if out.contains(&coefficient) {
                return Err(format!("`{name}` is listed twice"));
            }
            out.push(coefficient);
        }
        Ok(out)
    }
}

/// The interval `[low, high]` of one coefficient.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoefficientInterval {
    /// The coefficient.
    pub coefficient: Coefficient,
    /// Its smallest value.
    pub low: f64,
    /// Its largest value.
    pub high: f64,
}

/// A box of coefficient values: each listed coefficient anywhere in its interval, the others at
/// the fin's values. Its vertices are the 2^K corners (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CoefficientBox {
    intervals: Vec<CoefficientInterval>,
}

impl CoefficientBox {
    /// A box of these intervals (at most one per coefficient, in [`Coefficient::ALL`] order
    /// afterwards), each finite, `0 ≤ low ≤ high`, C_a's high end at most
    /// [`crate::FluidParams::MAX_ADDED_MASS_COEFFICIENT`]. Errors name `uncertainty.KEY`.
    pub fn new(mut intervals: Vec<CoefficientInterval>) -> Result<Self, ModelError> {
        for (k, interval) in intervals.iter().enumerate() {
            let key = format!("uncertainty.{}", interval.coefficient.key());
            let (low, high) = (interval.low, interval.high);
            if !(low.is_finite() && high.is_finite()) {
                return Err(ModelError::invalid(
                    key,
                    format!("must be two finite numbers [low, high] (got [{low}, {high}])"),
                ));
            }
            if low < 0.0 {
                return Err(ModelError::invalid(
                    key,
                    format!("the coefficient is ≥ 0, so low must be ≥ 0 (got {low})"),
                ));
            }
            if low > high {
                return Err(ModelError::invalid(key, format!("low must not exceed high (got [{low}, {high}])")));
            }
            let max = crate::FluidParams::MAX_ADDED_MASS_COEFFICIENT;
            if interval.coefficient == Coefficient::AddedMass && high > max {
                return Err(ModelError::invalid(key, format!("C_a lies in [0, {max}] (got high = {high})")));
            }
            if intervals[..k].iter().any(|other| other.coefficient == interval.coefficient) {
                return Err(ModelError::invalid(key, "is given twice"));
            }
        }
        intervals.sort_by_key(|i| Coefficient::ALL.iter().position(|c| *c == i.coefficient));
        Ok(Self { intervals })
    }

    /// The intervals, in [`Coefficient::ALL`] order.
    pub fn intervals(&self) -> &[CoefficientInterval] {
        &self.intervals
    }

    /// Number of vertices, 2^K (1 for an empty box).
    pub fn vertex_count(&self) -> usize {
        1 << self.intervals.len()
    }

    /// The coefficient values at vertex `v` (bit k of v: interval k's high end), in interval order.
    ///
    /// Panics if `v` is not below [`CoefficientBox::vertex_count`].
    pub fn vertex(&self, v: usize) -> Vec<(Coefficient, f64)> {
        assert!(v < self.vertex_count(), "vertex {v} of {}", self.vertex_count());
        self.intervals
            .iter()
            .enumerate()
            .map(|(k, i)| (i.coefficient, if v >> k & 1 == 1 { i.high } else { i.low }))
            .collect()
    }

    /// Vertex `v` in words: `C_n = 2.52, C_a = 1.1`.
    pub fn describe_vertex(&self, v: usize) -> String {
        self.vertex(v)
            .iter()
            .map(|(c, value)| {
                let unit = if c.unit().is_empty() { String::new() } else { format!(" {}", c.unit()) };
                format!("{} = {value}{unit}", c.symbol())
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The box in words: `C_n ∈ [2.52, 3.08], C_a ∈ [0.9, 1.1]`.
    pub fn describe(&self) -> String {
        self.intervals
            .iter()
            .map(|i| {
                let unit =
                    if i.coefficient.unit().is_empty() { String::new() } else { format!(" {}", i.coefficient.unit()) };
                format!("{} ∈ [{}, {}]{unit}", i.coefficient.symbol(), i.low, i.high)
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Whether every value of `fin` of a boxed coefficient lies in its interval; else the
    /// first that does not, with its key (`uncertainty.KEY`) and the reason.
    pub fn check_contains(&self, fin: &Fin) -> Result<(), ModelError> {
        for i in &self.intervals {
            for value in i.coefficient.values_in(fin) {
                if !(i.low..=i.high).contains(&value) {
                    return Err(ModelError::invalid(
                        format!("uncertainty.{}", i.coefficient.key()),
                        format!(
                            "[{}, {}] must contain the model's value {value} ({}.{})",
                            i.low,
                            i.high,
                            i.coefficient.table(),
                            i.coefficient.key()
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The fins at every vertex: `fin` with each boxed coefficient set to the vertex's value
    /// (friction on every ray), in vertex order.
    pub fn vertex_fins(&self, fin: &Fin) -> Result<Vec<Fin>, ModelError> {
        (0..self.vertex_count()).map(|v| fin.with_coefficients(&self.vertex(v))).collect()
    }
}

/// Every vertex's torques from K + 1 evaluations: the fin's own and one per interval k on a
/// direction fin, the fin with coefficient k at `d_k = 2·high_k` (above every ray's value, the
/// others unchanged). Affinity gives ray i's torque at vertex v as
/// `τ_i^v = τ_i + Σ_k w_vki (τ_i^(k) − τ_i)`, `w_vki = (θ^v_k − θ_ki)/(d_k − θ_ki)` (θ_ki the
/// fin's value of coefficient k at ray i), and the same for every derivative of τ_i.
#[derive(Clone, Debug)]
pub struct VertexCombination {
    /// One fin per interval, the coefficient at its `d_k` (an interval whose high end is 0 gets the
    /// fin itself and zero weights).
    pub direction_fins: Vec<Fin>,
    /// `w_vki` at `(v·K + k)·N + i`.
    weights: Vec<f64>,
    intervals: usize,
    ray_count: usize,
}

impl VertexCombination {
    /// The combination of `vertices` on `fin`.
    pub fn new(vertices: &CoefficientBox, fin: &Fin) -> Result<Self, ModelError> {
        let (k_count, n) = (vertices.intervals.len(), fin.ray_count());
        let mut direction_fins = Vec::with_capacity(k_count);
        let mut weights = vec![0.0; vertices.vertex_count() * k_count * n];
        for (k, interval) in vertices.intervals.iter().enumerate() {
            let direction = 2.0 * interval.high;
            direction_fins.push(if direction > 0.0 {
                fin.with_coefficients(&[(interval.coefficient, direction)])?
            } else {
                fin.clone()
            });
            let values = interval.coefficient.values_in(fin);
            for v in 0..vertices.vertex_count() {
                let at = if v >> k & 1 == 1 { interval.high } else { interval.low };
                for i in 0..n {
                    let own = values[if values.len() == 1 { 0 } else { i }];
                    let span = direction - own;
                    weights[(v * k_count + k) * n + i] = if span > 0.0 { (at - own) / span } else { 0.0 };
                }
            }
        }
        Ok(Self { direction_fins, weights, intervals: k_count, ray_count: n })
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.weights.len() / (self.intervals * self.ray_count).max(1)
    }

    /// `w_vki`: the weight of direction fin k in ray i's torque at vertex v.
    pub fn weight(&self, vertex: usize, interval: usize, ray: usize) -> f64 {
        self.weights[(vertex * self.intervals + interval) * self.ray_count + ray]
    }
}

impl Fin {
    /// A copy of this fin with coefficients set (friction on every ray), validated.
    pub fn with_coefficients(&self, values: &[(Coefficient, f64)]) -> Result<Self, ModelError> {
        let mut fluid = *self.fluid();
        let mut fin = self.clone();
        for &(coefficient, value) in values {
            match coefficient {
                Coefficient::Drag => fluid.drag_coefficient = value,
                Coefficient::AddedMass => fluid.added_mass_coefficient = value,
                Coefficient::ViscousFriction => fin.set_rays(|r| r.viscous_friction_nm_s_rad = value),
                Coefficient::CoulombFriction => fin.set_rays(|r| r.coulomb_friction_nm = value),
            }
        }
        for (k, ray) in fin.rays().iter().enumerate() {
            ray.validate(&format!("rays[{k}]"))?;
        }
        if fluid == *self.fluid() { Ok(fin) } else { fin.with_fluid(fluid) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FinOutput, FinState};

    fn interval(coefficient: Coefficient, low: f64, high: f64) -> CoefficientInterval {
        CoefficientInterval { coefficient, low, high }
    }

    #[test]
    fn vertices_are_the_corners() {
        let b = CoefficientBox::new(vec![
            interval(Coefficient::AddedMass, 0.9, 1.1),
            interval(Coefficient::Drag, 2.5, 3.1),
        ])
        .unwrap();
        assert_eq!(b.vertex_count(), 4);
        assert_eq!(b.intervals()[0].coefficient, Coefficient::Drag);
        assert_eq!(b.vertex(0), [(Coefficient::Drag, 2.5), (Coefficient::AddedMass, 0.9)]);
        assert_eq!(b.vertex(3), [(Coefficient::Drag, 3.1), (Coefficient::AddedMass, 1.1)]);
        assert_eq!(b.describe_vertex(1), "C_n = 3.1, C_a = 0.9");
        assert_eq!(b.describe(), "C_n ∈ [2.5, 3.1], C_a ∈ [0.9, 1.1]");
        let mut corners: Vec<_> = (0..4).map(|v| b.vertex(v)).collect();
        corners.dedup();
        assert_eq!(corners.len(), 4);
    }

    #[test]
    fn bad_boxes_name_the_key() {
        let err = |intervals| CoefficientBox::new(intervals).unwrap_err().to_string();
        assert!(err(vec![interval(Coefficient::Drag, 3.0, 2.0)]).starts_with("uncertainty.drag_coefficient: low"));
        assert!(err(vec![interval(Coefficient::Drag, f64::NAN, 2.0)]).contains("finite"));
        assert!(err(vec![interval(Coefficient::CoulombFriction, -1e-3, 2e-3)]).contains("≥ 0"));
        assert!(err(vec![interval(Coefficient::AddedMass, 1.0, 3.5)]).contains("[0, 3]"));
        let twice = vec![interval(Coefficient::Drag, 2.0, 3.0), interval(Coefficient::Drag, 2.0, 3.0)];
        assert!(err(twice).contains("twice"));
        let fin = Fin::new(FinParams::paper(2)).unwrap();
        let narrow = CoefficientBox::new(vec![interval(Coefficient::Drag, 3.0, 3.5)]).unwrap();
        let e = narrow.check_contains(&fin).unwrap_err().to_string();
        assert!(e.contains("must contain the model's value 2.8 (fluid.drag_coefficient)"), "{e}");
    }

    #[test]
    fn vertex_torques_combine_from_the_direction_fins() {
        let mut params = FinParams { coulomb_smoothing_rad_s: 0.0, ..FinParams::paper(3) };
        // Per-ray friction that differs: the weights are per ray.
        params.rays[1].viscous_friction_nm_s_rad = 0.03;
        params.rays[2].coulomb_friction_nm = 0.0;
        let fin = Fin::new(params).unwrap();
        let b = CoefficientBox::new(vec![
            interval(Coefficient::Drag, 2.5, 3.1),
            interval(Coefficient::AddedMass, 0.8, 1.2),
            interval(Coefficient::ViscousFriction, 0.015, 0.035),
            interval(Coefficient::CoulombFriction, 0.0, 0.002),
        ])
        .unwrap();
        let combination = VertexCombination::new(&b, &fin).unwrap();
        assert_eq!(combination.vertex_count(), 16);
        let (q, qd, qdd) = ([0.3, -0.2, 0.5], [1.5, -2.0, 0.7], [-20.0, 14.0, 9.0]);
        let state = FinState::clamped(&q, &qd, &qdd);
        let torques = |f: &Fin| {
            let mut out = FinOutput::new(3);
            f.inverse_dynamics(&state, &mut out);
            out.torque_nm
        };
        let own = torques(&fin);
        let directions: Vec<Vec<f64>> = combination.direction_fins.iter().map(torques).collect();
        for (v, vertex_fin) in b.vertex_fins(&fin).unwrap().iter().enumerate() {
            let direct = torques(vertex_fin);
            for i in 0..3 {
                let combined =
                    own[i] + (0..4).map(|k| combination.weight(v, k, i) * (directions[k][i] - own[i])).sum::<f64>();
                assert!((combined - direct[i]).abs() < 1e-12 * (direct[i].abs() + 1e-3), "vertex {v} ray {i}");
            }
        }
    }

    /// The property the vertices rest on: at a fixed motion a torque is affine in the
    /// coefficients, so its value anywhere in the box lies between its vertex extremes.
    #[test]
    fn a_torque_is_affine_in_the_coefficients() {
        let params = FinParams { coulomb_smoothing_rad_s: 0.05, ..FinParams::paper(3) };
        let fin = Fin::new(params).unwrap();
        let coefficients = [
            (Coefficient::Drag, 2.0, 3.5),
            (Coefficient::AddedMass, 0.0, 2.0),
            (Coefficient::ViscousFriction, 0.0, 0.05),
            (Coefficient::CoulombFriction, 0.0, 0.01),
        ];
        let (q, qd, qdd) = ([0.3, -0.2, 0.5], [1.5, -2.0, 0.7], [-20.0, 14.0, 9.0]);
        let state = FinState::clamped(&q, &qd, &qdd);
        let torques = |values: &[(Coefficient, f64)]| {
            let mut out = FinOutput::new(3);
            fin.with_coefficients(values).unwrap().inverse_dynamics(&state, &mut out);
            out.torque_nm
        };
        // Along each coefficient alone, three equally spaced values give equal steps (affine),
        // and the steps of two coefficients add (no cross term).
        let at = |t: [f64; 4]| -> Vec<(Coefficient, f64)> {
            coefficients.iter().zip(t).map(|(&(c, lo, hi), t)| (c, lo + t * (hi - lo))).collect()
        };
        let base = torques(&at([0.0; 4]));
        for k in 0..4 {
            let mut half = [0.0; 4];
            half[k] = 0.5;
            let mut one = [0.0; 4];
            one[k] = 1.0;
            let (mid, end) = (torques(&at(half)), torques(&at(one)));
            for i in 0..3 {
                let scale = base[i].abs() + end[i].abs() + 1e-3;
                assert!((2.0 * mid[i] - base[i] - end[i]).abs() < 1e-12 * scale, "coefficient {k} ray {i}");
            }
        }
        let both = torques(&at([1.0, 1.0, 0.0, 0.0]));
        let (a, b) = (torques(&at([1.0, 0.0, 0.0, 0.0])), torques(&at([0.0, 1.0, 0.0, 0.0])));
        for i in 0..3 {
            assert!((both[i] - a[i] - b[i] + base[i]).abs() < 1e-12 * (both[i].abs() + 1e-3), "ray {i}");
        }
    }
}
