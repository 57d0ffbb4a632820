//! The sparsity of a fin problem's derivatives: which variables each ray's motion depends on,
//! and so which variables each limit row touches (a torque: its ray and the two neighbours; a
//! speed or angle: its ray; a separation: its two rays). Evaluations compute only these
//! derivatives, per ray in compact form.
//!
//! For the `fourier` family a ray's motion depends on its own coefficients (and the frequency
//! when it is a variable); for the other families on every shape parameter.

use crate::constraints::{ConstraintKind, ConstraintLayout};
use crate::gait::{GaitFamily, GaitLayout, ShapeSample, fourier};
use std::f64::consts::TAU;

/// Columns of a series' row gradient and where each contributing ray's compact derivatives go.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesPattern {
    /// The variables the rows touch, ascending.
    pub columns: Vec<usize>,
    /// For each ray that enters (ascending): the ray and the position in `columns` of each of
    /// the ray's columns.
    pub rays: Vec<(usize, Vec<usize>)>,
}

impl SeriesPattern {
    /// The pattern of a quantity of these rays (ascending).
    fn of_rays(ray_columns: &[Vec<usize>], rays: impl Iterator<Item = usize>) -> Self {
        let rays: Vec<usize> = rays.collect();
        let mut columns: Vec<usize> = rays.iter().flat_map(|&r| ray_columns[r].iter().copied()).collect();
        columns.sort_unstable();
        columns.dedup();
        let rays = rays
            .iter()
            .map(|&r| (r, ray_columns[r].iter().map(|c| columns.binary_search(c).unwrap_or(0)).collect()))
            .collect();
        Self { columns, rays }
    }
}

/// The sparsity of one problem's derivatives (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct DerivativePattern {
    /// Each ray's variables, ascending (the frequency last when it is one).
    pub ray_columns: Vec<Vec<usize>>,
    /// Start of each ray's compact derivatives in a per-sample buffer (N + 1 entries).
    pub ray_offsets: Vec<usize>,
    /// Each ray's torque (the ray and its neighbours).
    pub torques: Vec<SeriesPattern>,
    /// Each series of the layout's blocks, in row order (two rows per series).
    pub series: Vec<SeriesPattern>,
    /// Start of each per-sample row's gradient in a sample's compact gradients
    /// (rows per sample + 1 entries).
    pub row_offsets: Vec<usize>,
    /// The frequency's column, when it is a variable.
    pub frequency_column: Option<usize>,
    /// Number of variables.
    pub variable_count: usize,
}

impl DerivativePattern {
    /// The pattern of a gait layout under a constraint layout.
    pub fn new(gait: &GaitLayout, constraints: &ConstraintLayout) -> Self {
        let n = gait.ray_count;
        let shape = gait.shape_parameter_count();
        let frequency_column = gait.frequency_is_parameter.then_some(shape);
        let ray_columns: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut columns: Vec<usize> = match gait.family {
                    GaitFamily::Fourier(series) => {
                        let first = fourier::first_coefficient(&series, i);
                        (first..first + series.coefficient_count()).collect()
                    }
                    _ => (0..shape).collect(),
                };
                columns.extend(frequency_column);
                columns
            })
            .collect();
        let mut ray_offsets = vec![0];
        for columns in &ray_columns {
            ray_offsets.push(ray_offsets.last().copied().unwrap_or(0) + columns.len());
        }
        let torques: Vec<SeriesPattern> =
            (0..n).map(|i| SeriesPattern::of_rays(&ray_columns, i.saturating_sub(1)..(i + 2).min(n))).collect();
        let mut series = Vec::new();
        let mut row_offsets = vec![0];
        for block in &constraints.blocks {
            for i in 0..block.series() {
                let pattern = match block.kind {
                    ConstraintKind::Torque => torques[i].clone(),
                    ConstraintKind::Speed | ConstraintKind::Angle => SeriesPattern::of_rays(&ray_columns, i..i + 1),
                    _ => SeriesPattern::of_rays(&ray_columns, i..i + 2),
                };
                let last = row_offsets.last().copied().unwrap_or(0);
                row_offsets.push(last + pattern.columns.len());
                row_offsets.push(last + 2 * pattern.columns.len());
                series.push(pattern);
            }
        }
        Self {
            ray_columns,
            ray_offsets,
            torques,
            series,
            row_offsets,
            frequency_column,
            variable_count: shape + usize::from(frequency_column.is_some()),
        }
    }

    /// Stored derivatives of one sample's rows.
    pub fn row_entries(&self) -> usize {
        self.row_offsets.last().copied().unwrap_or(0)
    }

    /// Stored derivatives of one sample's ray motions (one of q, q̇, q̈).
    pub fn ray_entries(&self) -> usize {
        self.ray_offsets.last().copied().unwrap_or(0)
    }

    /// The series of per-sample row `row` (two rows per series).
    pub fn series_of_row(&self, row: usize) -> &SeriesPattern {
        &self.series[row / 2]
    }
}

/// Compact derivatives of every ray's q, q̇, q̈ at one phase, with respect to the ray's columns.
#[derive(Clone, Debug)]
pub struct RayMotion {
    /// q_i, rad.
    pub angles: Vec<f64>,
    /// q̇_i, rad/s.
    pub rates: Vec<f64>,
    /// q̈_i, rad/s².
    pub accelerations: Vec<f64>,
    /// ∂q_i/∂x over ray i's columns, at [`DerivativePattern::ray_offsets`].
    pub d_angles: Vec<f64>,
    /// ∂q̇_i/∂x, likewise.
    pub d_rates: Vec<f64>,
    /// ∂q̈_i/∂x, likewise.
    pub d_accelerations: Vec<f64>,
    /// Scratch of the gait's shapes: one ray (series families) or all rays (the others).
    shape: ShapeSample,
    /// The gait family and sizes.
    gait: GaitLayout,
}

impl RayMotion {
    /// Buffers for the pattern.
    pub fn new(pattern: &DerivativePattern, gait: &GaitLayout) -> Self {
        let n = pattern.ray_columns.len();
        let entries = pattern.ray_entries();
        let shape_rays = if matches!(gait.family, GaitFamily::Fourier(_)) { 1 } else { n };
        Self {
            angles: vec![0.0; n],
            rates: vec![0.0; n],
            accelerations: vec![0.0; n],
            d_angles: vec![0.0; entries],
            d_rates: vec![0.0; entries],
            d_accelerations: vec![0.0; entries],
            shape: ShapeSample::new(shape_rays, pattern.variable_count),
            gait: gait.clone(),
        }
    }

    /// Sets the motion of `rays` (all of them for the non-series families) at `phase_rad` with
    /// angular frequency `omega`, and with `derivatives` their compact derivatives (the frequency
    /// column: `q̇ = 2πf g'`, `q̈ = (2πf)² g''`).
    pub fn set(
        &mut self,
        pattern: &DerivativePattern,
        x: &[f64],
        phase_rad: f64,
        omega: f64,
        derivatives: bool,
        rays: std::ops::Range<usize>,
    ) {
        let np = pattern.variable_count;
        let gait = &self.gait;
        let fourier = match gait.family {
            GaitFamily::Fourier(series) => Some(series),
            _ => None,
        };
        if fourier.is_none() {
            gait.shape(x, phase_rad, derivatives, &mut self.shape);
        }
        for i in rays {
            let row = if let Some(series) = fourier {
                let first = fourier::first_coefficient(&series, i);
                series.write(x, first, phase_rad, 0, derivatives, np, &mut self.shape);
                0
            } else {
                i
            };
            let (g, slope, curvature) = (self.shape.value[row], self.shape.slope[row], self.shape.curvature[row]);
            self.angles[i] = g;
            self.rates[i] = omega * slope;
            self.accelerations[i] = omega * omega * curvature;
            if !derivatives {
                continue;
            }
            let offset = pattern.ray_offsets[i];
            for (k, &p) in pattern.ray_columns[i].iter().enumerate() {
                let slot = offset + k;
                if Some(p) == pattern.frequency_column {
                    self.d_angles[slot] = 0.0;
                    self.d_rates[slot] = TAU * slope;
                    self.d_accelerations[slot] = 2.0 * TAU * omega * curvature;
                } else {
                    let dense = row * np + p;
                    self.d_angles[slot] = self.shape.d_value[dense];
                    self.d_rates[slot] = omega * self.shape.d_slope[dense];
                    self.d_accelerations[slot] = omega * omega * self.shape.d_curvature[dense];
                }
            }
        }
    }

    /// Ray r's compact derivatives `(∂q, ∂q̇, ∂q̈)`.
    pub fn ray(&self, pattern: &DerivativePattern, r: usize) -> (&[f64], &[f64], &[f64]) {
        let range = pattern.ray_offsets[r]..pattern.ray_offsets[r + 1];
        (&self.d_angles[range.clone()], &self.d_rates[range.clone()], &self.d_accelerations[range])
    }
}
