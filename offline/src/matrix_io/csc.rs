//! Compressed sparse column storage: the one in-memory form of imported matrices.

use nalgebra::DMatrix;

/// A real sparse matrix in compressed sparse column form (0-based indices).
///
/// Column `j` holds rows `row_idx[col_ptr[j]..col_ptr[j + 1]]` (ascending, no duplicates)
/// with values `values[...]` (no explicit zeros).
#[derive(Clone, Debug, PartialEq)]
pub struct CscMatrix {
    pub nrows: usize,
    pub ncols: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    pub values: Vec<f64>,
}

/// Column pointers cost 8 bytes a column whether or not the column holds anything, and a
/// matrix file states its column count before any data (an empty column costs a file
/// nothing). Readers refuse a count beyond this many columns per byte of the file before
/// building the matrix: a 100-byte file cannot make us allocate for 10^12 columns, and a
/// real FE matrix (a non-zero diagonal, so at least one entry a column) is far below it.
pub const MAX_COLUMNS_PER_BYTE: usize = 8;

impl CscMatrix {
    /// The largest column count a reader accepts from a file of `len_bytes` bytes
    /// ([`MAX_COLUMNS_PER_BYTE`]).
    pub fn max_columns_for(len_bytes: usize) -> usize {
        len_bytes.saturating_mul(MAX_COLUMNS_PER_BYTE)
    }

    /// Builds from (row, col, value) triplets; duplicates are summed, zeros dropped.
    /// Indices must be in range (callers check and report where they came from), and `ncols`
    /// is allocated for: readers bound it by their input first ([`Self::max_columns_for`]).
    pub fn from_triplets(nrows: usize, ncols: usize, mut t: Vec<(usize, usize, f64)>) -> Self {
        debug_assert!(t.iter().all(|&(r, c, _)| r < nrows && c < ncols));
        t.sort_by_key(|a| (a.1, a.0));
        let mut col_ptr = vec![0usize; ncols + 1];
        let mut row_idx = Vec::with_capacity(t.len());
        let mut values: Vec<f64> = Vec::with_capacity(t.len());
        let mut last: Option<(usize, usize)> = None;
        for (r, c, v) in t {
            if last == Some((r, c)) {
                *values.last_mut().expect("a previous entry exists") += v;
            } else {
                row_idx.push(r);
                values.push(v);
                col_ptr[c + 1] += 1;
                last = Some((r, c));
            }
        }
        for j in 0..ncols {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut m = CscMatrix {
            nrows,
            ncols,
            col_ptr,
            row_idx,
            values,
        };
        m.drop_zeros();
        m
    }

    /// From a dense matrix, keeping the non-zeros.
    pub fn from_dense(d: &DMatrix<f64>) -> Self {
        let mut t = Vec::new();
        for j in 0..d.ncols() {
            for i in 0..d.nrows() {
                let v = d[(i, j)];
                if v != 0.0 {
                    t.push((i, j, v));
                }
            }
        }
        Self::from_triplets(d.nrows(), d.ncols(), t)
    }

    fn drop_zeros(&mut self) {
        if !self.values.contains(&0.0) {
            return;
        }
        let mut k = 0;
        let mut start = 0;
        for j in 0..self.ncols {
            let end = self.col_ptr[j + 1];
            for p in start..end {
                if self.values[p] != 0.0 {
                    self.row_idx[k] = self.row_idx[p];
                    self.values[k] = self.values[p];
                    k += 1;
                }
            }
            start = end;
            self.col_ptr[j + 1] = k;
        }
        self.row_idx.truncate(k);
        self.values.truncate(k);
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// The entry at (row, col), zero when not stored.
    pub fn get(&self, row: usize, col: usize) -> f64 {
        let (a, b) = (self.col_ptr[col], self.col_ptr[col + 1]);
        match self.row_idx[a..b].binary_search(&row) {
            Ok(k) => self.values[a + k],
            Err(_) => 0.0,
        }
    }

    /// Iterates the stored entries as (row, col, value), column by column.
    pub fn triplets(&self) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
        (0..self.ncols).flat_map(move |j| {
            (self.col_ptr[j]..self.col_ptr[j + 1])
                .map(move |p| (self.row_idx[p], j, self.values[p]))
        })
    }

    /// The dense copy (only for matrices that fit comfortably in memory).
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut d = DMatrix::zeros(self.nrows, self.ncols);
        for (i, j, v) in self.triplets() {
            d[(i, j)] = v;
        }
        d
    }

    /// True when square and equal to its transpose within `rel_tol` of the largest entry.
    pub fn is_symmetric(&self, rel_tol: f64) -> bool {
        if self.nrows != self.ncols {
            return false;
        }
        let scale = self.values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.triplets()
            .all(|(i, j, v)| (v - self.get(j, i)).abs() <= rel_tol * scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_sum_duplicates_and_drop_zeros() {
        let m = CscMatrix::from_triplets(
            3,
            2,
            vec![
                (2, 1, 1.0),
                (0, 0, 2.0),
                (2, 1, 0.5),
                (1, 0, 3.0),
                (1, 1, 0.0),
                (0, 1, 1.0),
                (0, 1, -1.0),
            ],
        );
        assert_eq!(m.nnz(), 3);
        assert_eq!(m.col_ptr, vec![0, 2, 3]);
        assert_eq!(m.get(2, 1), 1.5);
        assert_eq!(m.get(0, 1), 0.0);
        assert_eq!(m.get(1, 0), 3.0);
        let d = m.to_dense();
        assert_eq!(CscMatrix::from_dense(&d), m);
    }
}
