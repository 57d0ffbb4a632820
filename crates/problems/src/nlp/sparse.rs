//! A sparse matrix stored by rows (compressed sparse rows), the form of constraint Jacobians:
//! each row lists the variables it touches and only those derivatives.
//!
//! A fin's limit row touches the variables of at most three rays (a torque couples a ray to its
//! neighbours), so the Jacobian of an N-ray Fourier fin has O(N) nonzeros per sample, not
//! O(N²) as its dense form.

use faer::Mat;

/// A `row_count × column_count` sparse matrix by rows; within a row the columns ascend.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseRows {
    /// Number of columns (variables).
    column_count: usize,
    /// Row r's entries are `row_starts[r]..row_starts[r + 1]` of `columns` and `values`.
    row_starts: Vec<usize>,
    /// Column of each stored entry.
    columns: Vec<usize>,
    /// Value of each stored entry.
    values: Vec<f64>,
}

impl SparseRows {
    /// An empty matrix (no rows) of `column_count` columns, with room for `rows` rows and
    /// `entries` entries.
    pub fn with_capacity(column_count: usize, rows: usize, entries: usize) -> Self {
        let mut row_starts = Vec::with_capacity(rows + 1);
        row_starts.push(0);
        Self { column_count, row_starts, columns: Vec::with_capacity(entries), values: Vec::with_capacity(entries) }
    }

    /// Appends a row with entries at `columns` (ascending, each < the column count).
    pub fn push_row(&mut self, columns: &[usize], values: &[f64]) {
        debug_assert_eq!(columns.len(), values.len());
        debug_assert!(columns.windows(2).all(|w| w[0] < w[1]) && columns.iter().all(|&c| c < self.column_count));
        self.columns.extend_from_slice(columns);
        self.values.extend_from_slice(values);
        self.row_starts.push(self.columns.len());
    }

    /// The matrix of `dense`, storing its nonzero entries.
    pub fn from_dense(dense: &Mat<f64>) -> Self {
        let mut out = Self::with_capacity(dense.ncols(), dense.nrows(), 0);
        for r in 0..dense.nrows() {
            for c in 0..dense.ncols() {
                let v = dense[(r, c)];
                if v != 0.0 {
                    out.columns.push(c);
                    out.values.push(v);
                }
            }
            out.row_starts.push(out.columns.len());
        }
        out
    }

    /// The matrix of the given rows (each row dense, `column_count` long), storing nonzeros.
    pub fn from_dense_rows(column_count: usize, rows: &[Vec<f64>]) -> Self {
        let mut out = Self::with_capacity(column_count, rows.len(), 0);
        for row in rows {
            for (c, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    out.columns.push(c);
                    out.values.push(v);
                }
            }
            out.row_starts.push(out.columns.len());
        }
        out
    }

    /// The dense matrix (for tests and small problems).
    pub fn to_dense(&self) -> Mat<f64> {
        let mut out = Mat::zeros(self.row_count(), self.column_count);
        for r in 0..self.row_count() {
            let (columns, values) = self.row(r);
            for (&c, &v) in columns.iter().zip(values) {
                out[(r, c)] = v;
            }
        }
        out
    }

    /// Number of rows.
    pub fn row_count(&self) -> usize {
        self.row_starts.len() - 1
    }

    /// Number of columns.
    pub fn column_count(&self) -> usize {
        self.column_count
    }

    /// Number of stored entries.
    pub fn stored_count(&self) -> usize {
        self.values.len()
    }

    /// Row r: its columns and values.
    pub fn row(&self, r: usize) -> (&[usize], &[f64]) {
        let range = self.row_starts[r]..self.row_starts[r + 1];
        (&self.columns[range.clone()], &self.values[range])
    }

    /// Row r's values, mutable (its pattern stays).
    pub fn row_values_mut(&mut self, r: usize) -> &mut [f64] {
        let range = self.row_starts[r]..self.row_starts[r + 1];
        &mut self.values[range]
    }

    /// Entry (r, c) (0 where not stored).
    pub fn get(&self, r: usize, c: usize) -> f64 {
        let (columns, values) = self.row(r);
        columns.binary_search(&c).map_or(0.0, |k| values[k])
    }

    /// `J_r · x`.
    pub fn row_dot(&self, r: usize, x: &[f64]) -> f64 {
        let (columns, values) = self.row(r);
        columns.iter().zip(values).map(|(&c, &v)| v * x[c]).sum()
    }

    /// `out += scale · J_rᵀ`.
    pub fn add_row_to(&self, r: usize, scale: f64, out: &mut [f64]) {
        let (columns, values) = self.row(r);
        for (&c, &v) in columns.iter().zip(values) {
            out[c] += scale * v;
        }
    }

    /// Multiplies column c by `scales[c]` (J · diag(s)).
    pub fn scale_columns(&mut self, scales: &[f64]) {
        for (v, &c) in self.values.iter_mut().zip(&self.columns) {
            *v *= scales[c];
        }
    }

    /// Largest |entry| (0 when empty).
    pub fn max_abs(&self) -> f64 {
        self.values.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    /// Whether every stored entry is finite.
    pub fn all_finite(&self) -> bool {
        self.values.iter().all(|v| v.is_finite())
    }

    /// The transpose's columns: for each column c, the (row, value) pairs of its entries, rows
    /// ascending.
    pub fn columns_of(&self) -> Vec<Vec<(usize, f64)>> {
        let mut out = vec![Vec::new(); self.column_count];
        for r in 0..self.row_count() {
            let (columns, values) = self.row(r);
            for (&c, &v) in columns.iter().zip(values) {
                out[c].push((r, v));
            }
        }
        out
    }

    /// Bytes the matrix holds (8 per value, 8 per column index, 8 per row start).
    pub fn bytes(&self) -> usize {
        8 * (2 * self.values.len() + self.row_starts.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_through_dense_and_products_match_the_dense_ones() {
        let dense = Mat::from_fn(4, 5, |r, c| if (r + 2 * c) % 3 == 0 { (r * 5 + c) as f64 + 0.5 } else { 0.0 });
        let sparse = SparseRows::from_dense(&dense);
        assert_eq!(sparse.to_dense(), dense);
        let stored = (0..4).flat_map(|r| (0..5).map(move |c| (r, c))).filter(|&(r, c)| dense[(r, c)] != 0.0).count();
        assert_eq!(sparse.stored_count(), stored);
        let x = [1.0, -2.0, 0.5, 3.0, -1.5];
        for r in 0..4 {
            let expected: f64 = (0..5).map(|c| dense[(r, c)] * x[c]).sum();
            assert!((sparse.row_dot(r, &x) - expected).abs() < 1e-12);
            for c in 0..5 {
                assert_eq!(sparse.get(r, c), dense[(r, c)]);
            }
        }
        let mut scaled = sparse.clone();
        scaled.scale_columns(&x);
        assert_eq!(scaled.to_dense(), Mat::from_fn(4, 5, |r, c| dense[(r, c)] * x[c]));
        let mut sum = vec![0.0; 5];
        sparse.add_row_to(2, 2.0, &mut sum);
        assert_eq!(sum, (0..5).map(|c| 2.0 * dense[(2, c)]).collect::<Vec<_>>());
        let columns = sparse.columns_of();
        for c in 0..5 {
            let expected: Vec<(usize, f64)> =
                (0..4).filter(|&r| dense[(r, c)] != 0.0).map(|r| (r, dense[(r, c)])).collect();
            assert_eq!(columns[c], expected);
        }
    }
}
