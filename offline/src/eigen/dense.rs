//! Dense generalized eigen-solver that tolerates a singular K and a singular M.
//!
//! With a positive shift s, A = K + s·M is positive definite whenever K ≥ 0 and K, M
//! share no null vector (a massless DOF that is also unconstrained). Then
//! K x = λ M x ⇔ M x = μ A x with μ = 1/(λ + s): with A = L Lᵀ, the symmetric matrix
//! C = L⁻¹ M L⁻ᵀ has eigenvalues μ ∈ [0, 1/s]. μ = 0 are the infinite-frequency
//! directions of massless DOFs (they are statically condensed out by dropping them);
//! every other μ gives a finite mode.

use super::{EigenError, Modes};
use nalgebra::DMatrix;

/// All finite eigenpairs of the pencil (K, M), ascending, M-normalized.
pub fn generalized(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<Modes, EigenError> {
    let n = k.nrows();
    if k.ncols() != n || m.nrows() != n || m.ncols() != n {
        return Err(EigenError::Shape {
            k_rows: k.nrows(),
            k_cols: k.ncols(),
            m_rows: m.nrows(),
            m_cols: m.ncols(),
        });
    }
    if k.iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite { which: "K" });
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite { which: "M" });
    }
    let tr_m: f64 = m.diagonal().iter().sum();
    if tr_m.is_nan() || tr_m <= 0.0 {
        return Err(EigenError::NoMass { trace: tr_m });
    }
    let tr_k: f64 = k.diagonal().iter().map(|v| v.abs()).sum();
    // A shift well below the mean eigenvalue: precise for low modes, A well conditioned.
    let s = if tr_k > 0.0 { 1e-3 * tr_k / tr_m } else { 1.0 };
    let sym = |a: &DMatrix<f64>| (a + a.transpose()) * 0.5;
    let (k, m) = (sym(k), sym(m));
    let a = &k + &m * s;
    let chol = nalgebra::Cholesky::new(a).ok_or(EigenError::NotPositiveDefinite { sigma: -s })?;
    let l = chol.l();
    // C = L⁻¹ M L⁻ᵀ
    let linv_m = l
        .solve_lower_triangular(&m)
        .expect("Cholesky factor is non-singular");
    let c = l
        .solve_lower_triangular(&linv_m.transpose())
        .expect("Cholesky factor is non-singular");
    let c = sym(&c);
    let eig = nalgebra::SymmetricEigen::new(c);
    let mu_max = eig.eigenvalues.iter().cloned().fold(0.0, f64::max);
    let lt = l.transpose();
    let mut pairs: Vec<(f64, usize)> = eig
        .eigenvalues
        .iter()
        .enumerate()
        .filter(|(_, mu)| **mu > 1e-12 * mu_max)
        .map(|(i, mu)| (1.0 / mu - s, i))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut vectors = DMatrix::zeros(n, pairs.len());
    for (col, &(_, i)) in pairs.iter().enumerate() {
        let y = eig.eigenvectors.column(i).into_owned();
        let mut x = lt
            .solve_upper_triangular(&y)
            .expect("Cholesky factor is non-singular");
        let norm = (x.transpose() * &m * &x)[(0, 0)].sqrt();
        x /= norm;
        // Deterministic sign: largest-magnitude component positive.
        let imax = x.iamax();
        if x[imax] < 0.0 {
            x = -x;
        }
        vectors.set_column(col, &x);
    }
    Ok(Modes {
        lambda: pairs.iter().map(|p| p.0).collect(),
        vectors,
    })
}
