//! The SQP's quasi-Newton approximation of the Lagrangian's Hessian: damped BFGS, either one
//! dense matrix or (for problems that declare variable groups, such as the rays of a Fourier
//! fin) one dense block per group, so that the QP's Hessian stays as sparse as the problem.
//!
//! The block-diagonal approximation is the diagonal blocks of a dense damped-BFGS matrix (up to
//! [`TRACKED_MAX_VARIABLES`] variables): the QP sees only the blocks, the update sees the whole
//! secant pair, and the diagonal blocks of a positive definite matrix are positive definite.
//! Beyond that size each block gets the damped update with its own parts of the step and of the
//! gradient change (the partitioned update of a Lagrangian whose curvature between groups is
//! left out), skipping blocks whose part of the step is negligible.

/// Dense damped BFGS up to this many variables; block-diagonal beyond (when the problem gives
/// groups): every shipped problem stays dense.
pub const DENSE_HESSIAN_MAX_VARIABLES: usize = 128;

/// B ≻ 0, dense or block-diagonal.
#[derive(Clone, Debug)]
pub(crate) struct Hessian {
    /// The groups of variables (one group of all variables when dense), each ascending.
    groups: Vec<Vec<usize>>,
    /// Each group's block, row-major.
    blocks: Vec<Vec<f64>>,
    /// Each variable's (group, position in it).
    place: Vec<(usize, usize)>,
    /// With groups, the dense damped-BFGS matrix (row-major n × n) whose diagonal blocks the
    /// QP gets, up to [`TRACKED_MAX_VARIABLES`] variables; None beyond (partitioned updates).
    tracked: Option<Vec<f64>>,
}

/// Up to this many variables a block-diagonal B is the diagonal blocks of a dense damped BFGS
/// matrix (n² entries: 32 MB at 2,048 variables); beyond, each block gets its own update.
///
/// The dense update sees the whole secant pair: a block's own update sees only its part of the
/// gradient change, which also holds the coupling to the other blocks' steps, and when its part
/// of the step is small that coupling reads as huge curvature (its entries then grow without
/// bound). The diagonal blocks of a positive definite matrix are positive definite.
pub const TRACKED_MAX_VARIABLES: usize = 2048;

impl Hessian {
    /// B = I over `n` variables: dense, or one block per group of `groups` (which must
    /// partition the variables) when there are more than [`DENSE_HESSIAN_MAX_VARIABLES`].
    pub fn identity(n: usize, groups: Option<Vec<Vec<usize>>>) -> Self {
        Self::build(n, groups, n <= TRACKED_MAX_VARIABLES)
    }

    /// [`Hessian::identity`], with the dense tracking matrix or not (when blocks).
    fn build(n: usize, groups: Option<Vec<Vec<usize>>>, track: bool) -> Self {
        let groups = match groups {
            Some(groups) if n > DENSE_HESSIAN_MAX_VARIABLES && partitions(&groups, n) => groups,
            _ => vec![(0..n).collect()],
        };
        let mut place = vec![(0, 0); n];
        for (g, group) in groups.iter().enumerate() {
            for (k, &j) in group.iter().enumerate() {
                place[j] = (g, k);
            }
        }
        let blocks = groups.iter().map(|g| identity(g.len())).collect();
        let tracked = (groups.len() > 1 && track).then(|| identity(n));
        Self { groups, blocks, place, tracked }
    }

    /// Replaces B by the symmetric `dense` (row-major n × n); B must be one dense block.
    pub fn set_dense(&mut self, dense: &[f64]) {
        debug_assert!(self.groups.len() == 1 && self.tracked.is_none());
        self.blocks[0].copy_from_slice(dense);
    }

    /// `dᵀ B d`.
    pub fn quadratic_form(&self, d: &[f64]) -> f64 {
        let mut value = 0.0;
        for (group, block) in self.groups.iter().zip(&self.blocks) {
            let m = group.len();
            for (a, &i) in group.iter().enumerate() {
                for (b, &j) in group.iter().enumerate() {
                    value += d[i] * block[a * m + b] * d[j];
                }
            }
        }
        value
    }

    /// The upper triangle of column j: `(row, value)` with rows ascending.
    pub fn upper_column(&self, j: usize, mut push: impl FnMut(usize, f64)) {
        let (g, k) = self.place[j];
        let (group, block) = (&self.groups[g], &self.blocks[g]);
        let m = group.len();
        for (a, &i) in group.iter().enumerate().take(k + 1) {
            push(i, block[a * m + k]);
        }
    }

    /// Entries of the upper triangle.
    pub fn upper_count(&self) -> usize {
        self.groups.iter().map(|g| g.len() * (g.len() + 1) / 2).sum()
    }

    /// The damped BFGS update with the step `s` and gradient change `y`, block by block.
    ///
    /// With tracking the dense matrix gets the whole pair and the blocks are copied from it;
    /// without, a block whose part of the step is negligible (below [`BLOCK_STEP_FLOOR`] of the
    /// longest block's part) keeps its matrix: its curvature pair would be rounding noise.
    pub fn update(&mut self, s: &[f64], y: &[f64], damping: f64, first: bool) {
        if let Some(dense) = &mut self.tracked {
            damped_bfgs(dense, s, y, damping, first);
            let n = s.len();
            for (group, block) in self.groups.iter().zip(self.blocks.iter_mut()) {
                let m = group.len();
                for (a, &i) in group.iter().enumerate() {
                    for (b, &j) in group.iter().enumerate() {
                        block[a * m + b] = dense[i * n + j];
                    }
                }
            }
            return;
        }
        let block_length = |group: &Vec<usize>| group.iter().map(|&j| s[j] * s[j]).sum::<f64>().sqrt();
        let longest = self.groups.iter().map(block_length).fold(0.0f64, f64::max);
        for (group, block) in self.groups.iter().zip(self.blocks.iter_mut()) {
            let sg: Vec<f64> = group.iter().map(|&j| s[j]).collect();
            if block_length(group) <= BLOCK_STEP_FLOOR * longest {
                continue;
            }
            let yg: Vec<f64> = group.iter().map(|&j| y[j]).collect();
            damped_bfgs(block, &sg, &yg, damping, first);
        }
    }
}

/// Length of a block's part of the step, relative to the longest block's part, below which the
/// partitioned update leaves the block alone.
const BLOCK_STEP_FLOOR: f64 = 1e-6;

/// Whether `groups` partition `0..n` with each group ascending.
fn partitions(groups: &[Vec<usize>], n: usize) -> bool {
    let mut seen = vec![false; n];
    for group in groups {
        if group.windows(2).any(|w| w[0] >= w[1]) {
            return false;
        }
        for &j in group {
            if j >= n || seen[j] {
                return false;
            }
            seen[j] = true;
        }
    }
    seen.iter().all(|s| *s)
}

/// The m × m identity, row-major.
fn identity(m: usize) -> Vec<f64> {
    (0..m * m).map(|k| if k % (m + 1) == 0 { 1.0 } else { 0.0 }).collect()
}

/// `a · b`.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The damped BFGS update of `b` (row-major n × n) with the step `s` and gradient change `y`
/// (Powell: when `sᵀy < θ_min sᵀBs`, `y ← θ y + (1 − θ) Bs` with `θ = (1 − θ_min) sᵀBs / (sᵀBs − sᵀy)`,
/// so that `sᵀy = θ_min sᵀBs > 0` and B stays positive definite).
fn damped_bfgs(b: &mut [f64], s: &[f64], y: &[f64], damping: f64, first: bool) {
    let n = s.len();
    let ss = dot(s, s);
    if ss.is_nan() || ss <= 0.0 {
        return;
    }
    if first {
        // Shanno–Phua scaling of the initial B = I to the curvature seen along the first step.
        let sy = dot(s, y);
        let yy = dot(y, y);
        if sy > 0.0 && yy > 0.0 {
            let gamma = yy / sy;
            for i in 0..n {
                for j in 0..n {
                    b[i * n + j] = if i == j { gamma } else { 0.0 };
                }
            }
        }
    }
    let bs: Vec<f64> = (0..n).map(|i| (0..n).map(|j| b[i * n + j] * s[j]).sum()).collect();
    let sbs = dot(s, &bs);
    if !(sbs > 0.0 && sbs.is_finite()) {
        return;
    }
    let sy = dot(s, y);
    let theta = if sy >= damping * sbs { 1.0 } else { (1.0 - damping) * sbs / (sbs - sy) };
    let r: Vec<f64> = (0..n).map(|i| theta * y[i] + (1.0 - theta) * bs[i]).collect();
    let sr = dot(s, &r);
    // sᵀr = θ_min sᵀBs > 0 in exact arithmetic; a pair whose sᵀr is lost to rounding is skipped.
    if !(sr > 1e-12 * ss.sqrt() * dot(&r, &r).sqrt() && sr.is_finite()) {
        return;
    }
    // B ← B − (Bs)(Bs)ᵀ/(sᵀBs) + r rᵀ/(sᵀr).
    let mut updated = b.to_vec();
    for i in 0..n {
        for j in 0..n {
            updated[i * n + j] += -bs[i] * bs[j] / sbs + r[i] * r[j] / sr;
        }
    }
    if updated.iter().all(|v| v.is_finite()) && (0..n).all(|i| updated[i * n + i] > 0.0) {
        b.copy_from_slice(&updated);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Groups of three over n variables.
    fn threes(n: usize) -> Vec<Vec<usize>> {
        (0..n).collect::<Vec<_>>().chunks(3).map(|c| c.to_vec()).collect()
    }

    /// A secant pair with coupling between neighbouring variables.
    fn pair(n: usize) -> (Vec<f64>, Vec<f64>) {
        let s: Vec<f64> = (0..n).map(|j| ((j * 7 % 5) as f64 - 2.0) * 0.1).collect();
        let y = (0..n)
            .map(|j| s[j] * (1.0 + j as f64 * 0.01) + 0.3 * s[(j + 1) % n] + 0.02 * ((j % 3) as f64 - 1.0))
            .collect();
        (s, y)
    }

    /// With tracking, the blocks are the diagonal blocks of the dense damped BFGS matrix
    /// (computed here independently), and they stay positive definite.
    #[test]
    fn tracked_blocks_are_the_diagonal_blocks_of_the_dense_update() {
        let n = DENSE_HESSIAN_MAX_VARIABLES + 2;
        let groups = threes(n);
        let mut blocks = Hessian::identity(n, Some(groups.clone()));
        assert!(blocks.tracked.is_some());
        let mut dense = identity(n);
        for round in 0..3 {
            let (s, mut y) = pair(n);
            y.rotate_left(round);
            blocks.update(&s, &y, 0.2, round == 0);
            damped_bfgs(&mut dense, &s, &y, 0.2, round == 0);
        }
        for group in &groups {
            for &j in group {
                let mut column = Vec::new();
                blocks.upper_column(j, |i, value| column.push((i, value)));
                let expected: Vec<(usize, f64)> =
                    group.iter().copied().filter(|&i| i <= j).map(|i| (i, dense[i * n + j])).collect();
                assert_eq!(column, expected);
            }
        }
        for k in 0..20 {
            let d: Vec<f64> = (0..n).map(|j| ((j * (k + 3)) as f64 * 0.37).sin()).collect();
            assert!(blocks.quadratic_form(&d) > 0.0);
        }
    }

    /// Without tracking, each block's update is the dense update of that block alone, and a
    /// block whose part of the step is negligible keeps its matrix; the upper columns list
    /// exactly the blocks' upper triangles.
    #[test]
    fn partitioned_update_is_the_dense_update_of_each_block() {
        let n = DENSE_HESSIAN_MAX_VARIABLES + 2;
        let groups = threes(n);
        let mut blocks = Hessian::build(n, Some(groups.clone()), false);
        assert!(blocks.tracked.is_none());
        assert_eq!(blocks.upper_count(), groups.iter().map(|g| g.len() * (g.len() + 1) / 2).sum::<usize>());
        let (mut s, y) = pair(n);
        // The first block barely moves: its pair is left out.
        for &j in &groups[0] {
            s[j] *= 1e-9;
        }
        blocks.update(&s, &y, 0.2, true);
        let d: Vec<f64> = (0..n).map(|j| (j as f64 * 0.37).sin()).collect();
        let mut expected = 0.0;
        for (g, group) in groups.iter().enumerate() {
            let m = group.len();
            let mut b = identity(m);
            if g > 0 {
                let sg: Vec<f64> = group.iter().map(|&j| s[j]).collect();
                let yg: Vec<f64> = group.iter().map(|&j| y[j]).collect();
                damped_bfgs(&mut b, &sg, &yg, 0.2, true);
            }
            for (a, &i) in group.iter().enumerate() {
                for (c, &j) in group.iter().enumerate() {
                    expected += d[i] * b[a * m + c] * d[j];
                }
            }
            // Column of the group's last variable: every row of the group, ascending.
            let mut rows = Vec::new();
            blocks.upper_column(*group.last().unwrap(), |r, _| rows.push(r));
            assert_eq!(&rows, group);
        }
        assert!((blocks.quadratic_form(&d) - expected).abs() <= 1e-12 * expected.abs());
        // Small problems and bad groups stay dense.
        assert_eq!(Hessian::identity(4, Some(vec![vec![0, 1], vec![2, 3]])).groups.len(), 1);
        assert_eq!(Hessian::identity(n, Some(vec![(0..n - 1).collect()])).groups.len(), 1);
    }
}
