//! Sparse-matrix plumbing on faer's compressed-column type: assembly from triplets,
//! products, and extraction of the boundary/interior partitions Craig-Bampton needs.

use faer::sparse::{SparseColMat, Triplet};

/// Compressed sparse column matrix of f64 with usize indices (both triangles stored for
/// symmetric matrices, so products need no special casing).
pub type Csc = SparseColMat<usize, f64>;

/// Builds an `nrows × ncols` matrix, summing duplicate entries.
pub fn from_triplets(nrows: usize, ncols: usize, t: &[Triplet<usize, usize, f64>]) -> Csc {
    // Indices are produced by our own assembly and are in range by construction.
    Csc::try_new_from_triplets(nrows, ncols, t).expect("triplet indices in range")
}

/// Builds a matrix from (row, col, value) entries, summing duplicates.
pub fn from_coo(
    nrows: usize,
    ncols: usize,
    entries: impl Iterator<Item = (usize, usize, f64)>,
) -> Csc {
    let t: Vec<Triplet<usize, usize, f64>> =
        entries.map(|(i, j, v)| Triplet::new(i, j, v)).collect();
    from_triplets(nrows, ncols, &t)
}

/// y ← A x.
pub fn matvec(a: &Csc, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    matvec_add(a, x, y, 1.0);
}

/// y ← y + s · A x.
pub fn matvec_add(a: &Csc, x: &[f64], y: &mut [f64], s: f64) {
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let v = a.val();
    for j in 0..a.ncols() {
        let xj = s * x[j];
        if xj == 0.0 {
            continue;
        }
        // Zipped slices rather than indices: one bounds check per column instead of two per
        // entry (the model build's eigen-solver spends a quarter of its time here, and
        // `offline` is at opt-level 1 in the dev build). The same operations in the same order.
        let (r, p) = (cp[j], cp[j + 1]);
        for (&i, &a_ij) in ri[r..p].iter().zip(&v[r..p]) {
            y[i] += a_ij * xj;
        }
    }
}

/// xᵀ A y for a symmetric or general A.
pub fn quad(a: &Csc, x: &[f64], y: &[f64]) -> f64 {
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let v = a.val();
    let mut s = 0.0;
    for j in 0..a.ncols() {
        let mut c = 0.0;
        let (r, p) = (cp[j], cp[j + 1]);
        for (&i, &a_ij) in ri[r..p].iter().zip(&v[r..p]) {
            c += a_ij * x[i];
        }
        s += c * y[j];
    }
    s
}

/// The sub-matrix `A[rows, cols]` where `row_map[i]` / `col_map[j]` give the new index of
/// an old row/column (None = dropped).
pub fn extract(
    a: &Csc,
    row_map: &[Option<usize>],
    col_map: &[Option<usize>],
    nrows: usize,
    ncols: usize,
) -> Csc {
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let v = a.val();
    let mut t = Vec::new();
    for j in 0..a.ncols() {
        let Some(jn) = col_map[j] else { continue };
        for p in cp[j]..cp[j + 1] {
            if let Some(i) = row_map[ri[p]] {
                t.push(Triplet::new(i, jn, v[p]));
            }
        }
    }
    from_triplets(nrows, ncols, &t)
}

/// A − s·B for two matrices of the same shape (the shifted pencil K − σM).
pub fn shifted(a: &Csc, b: &Csc, s: f64) -> Csc {
    let mut t = Vec::with_capacity(a.val().len() + b.val().len());
    for (m, f) in [(a, 1.0), (b, -s)] {
        let sym = m.symbolic();
        let cp = sym.col_ptr();
        let ri = sym.row_idx();
        let v = m.val();
        for j in 0..m.ncols() {
            for p in cp[j]..cp[j + 1] {
                t.push(Triplet::new(ri[p], j, f * v[p]));
            }
        }
    }
    from_triplets(a.nrows(), a.ncols(), &t)
}

/// Dense copy (tests and small problems only).
pub fn to_dense(a: &Csc) -> nalgebra::DMatrix<f64> {
    let mut d = nalgebra::DMatrix::zeros(a.nrows(), a.ncols());
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let v = a.val();
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            d[(ri[p], j)] += v[p];
        }
    }
    d
}

/// Sparse copy of a dense matrix, dropping exact zeros.
pub fn from_dense(d: &nalgebra::DMatrix<f64>) -> Csc {
    let mut t = Vec::new();
    for j in 0..d.ncols() {
        for i in 0..d.nrows() {
            let x = d[(i, j)];
            if x != 0.0 {
                t.push(Triplet::new(i, j, x));
            }
        }
    }
    from_triplets(d.nrows(), d.ncols(), &t)
}

/// Dense column-major copy (n_rows × n_cols) of a tall sparse block with few columns.
pub fn to_dense_cols(a: &Csc) -> Vec<f64> {
    let nr = a.nrows();
    let mut d = vec![0.0; nr * a.ncols()];
    let sym = a.symbolic();
    let cp = sym.col_ptr();
    let ri = sym.row_idx();
    let v = a.val();
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            d[j * nr + ri[p]] += v[p];
        }
    }
    d
}
