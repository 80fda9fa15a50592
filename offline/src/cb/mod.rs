//! # cb: Craig-Bampton reduction and orthogonalization (seed eqs. 2.11–2.18)
//!
//! The DOFs split into boundary B (where the component attaches) and interior I. Interior
//! motion is spanned by the static constraint modes Ψ_B = −K_II⁻¹ K_IB (unit displacement
//! of each boundary DOF, no inertia) and by n fixed-interface normal modes Ψ_I of
//! (K_II, M_II) (eq. 2.12–2.13); x = [I 0; Ψ_B Ψ_I] q_cb (2.14) gives M_cb, K_cb (2.15–2.16).
//! Orthogonalization (2.17–2.18) solves the reduced pencil once more: rigid-body modes
//! (6 for a free component), boundary modes with frequencies, and modes approximating the
//! free-interface ones; T is the mass-normalized eigenvector basis.
//!
//! Large interiors use the sparse path (faer sparse Cholesky of K_II for the constraint
//! modes, shift-invert block Lanczos for the normal modes); products with the reduced
//! bases are matrix–matrix. Reduced matrices are computed, not assumed: M_qq = I and
//! K_bq = 0 hold to solver accuracy and the tests check them.

pub mod component;

use crate::eigen::{self, EigenError, lanczos::LanczosOptions};
use crate::fe::sparse::{Csc, extract, matvec};
use faer::linalg::solvers::Solve;
use faer::{Accum, MatRef, Par, Side};
use nalgebra::DMatrix;
use thiserror::Error;

/// Dense reduced matrices.
pub type Dense = DMatrix<f64>;

/// Why a reduction failed.
#[derive(Debug, Error)]
pub enum CbError {
    #[error("boundary DOF {dof} out of range (model has {n} DOFs)")]
    BoundaryOutOfRange { dof: usize, n: usize },
    #[error("boundary DOF {dof} listed twice")]
    BoundaryDuplicate { dof: usize },
    #[error("K is {k}x{k} but M is {m}x{m}")]
    Shape { k: usize, m: usize },
    #[error(
        "the interior stiffness K_II is singular: the boundary DOFs do not hold the component (constraint modes undefined)"
    )]
    Unconstrained,
    #[error("requested {wanted} fixed-interface modes but the interior has only {available} DOFs")]
    TooManyModes { wanted: usize, available: usize },
    #[error("eigen-solution: {0}")]
    Eigen(#[from] EigenError),
}

/// A Craig-Bampton reduced pair, coordinates `[u_b; q]`.
#[derive(Clone, Debug)]
pub struct CraigBampton {
    pub boundary: Vec<usize>,
    pub interior: Vec<usize>,
    /// Fixed-interface eigenvalues ω² (ascending), one per kept mode.
    pub fixed_lambda: Vec<f64>,
    pub m_cb: DMatrix<f64>,
    pub k_cb: DMatrix<f64>,
    /// Constraint modes Ψ_B (n_I × n_B), column-major.
    pub psi_b: Vec<f64>,
    /// Fixed-interface modes Ψ_I (n_I × n_q), column-major, M_II-normalized.
    pub psi_i: Vec<f64>,
}

impl CraigBampton {
    pub fn n_boundary(&self) -> usize {
        self.boundary.len()
    }
    pub fn n_modes(&self) -> usize {
        self.fixed_lambda.len()
    }

    /// Physical displacement fields (over all n DOFs, column-major n × ncols) of reduced
    /// vectors `x_cb` (columns of an (n_B + n_q) × ncols matrix): x = Ψ_CB x_cb.
    pub fn expand(&self, x_cb: &DMatrix<f64>) -> Vec<f64> {
        let (nb, nq, ni) = (self.n_boundary(), self.n_modes(), self.interior.len());
        let n = nb + ni;
        let nc = x_cb.ncols();
        let xb = faer::Mat::<f64>::from_fn(nb, nc, |i, j| x_cb[(i, j)]);
        let xq = faer::Mat::<f64>::from_fn(nq, nc, |i, j| x_cb[(nb + i, j)]);
        let mut yi = faer::Mat::<f64>::zeros(ni, nc);
        faer::linalg::matmul::matmul(
            yi.as_mut(),
            Accum::Replace,
            MatRef::from_column_major_slice(&self.psi_b, ni, nb),
            xb.as_ref(),
            1.0,
            Par::Seq,
        );
        if nq > 0 {
            faer::linalg::matmul::matmul(
                yi.as_mut(),
                Accum::Add,
                MatRef::from_column_major_slice(&self.psi_i, ni, nq),
                xq.as_ref(),
                1.0,
                Par::Seq,
            );
        }
        let mut out = vec![0.0; n * nc];
        for c in 0..nc {
            let col = &mut out[c * n..(c + 1) * n];
            for (i, &d) in self.boundary.iter().enumerate() {
                col[d] = x_cb[(i, c)];
            }
            for (i, &d) in self.interior.iter().enumerate() {
                col[d] = yi[(i, c)];
            }
        }
        out
    }
}

/// Y = A X for sparse A and a column-major block X (ncols columns).
fn sp_times(a: &Csc, x: &[f64], ncols: usize) -> Vec<f64> {
    let (nr, nc) = (a.nrows(), a.ncols());
    let mut y = vec![0.0; nr * ncols];
    for c in 0..ncols {
        matvec(a, &x[c * nc..(c + 1) * nc], &mut y[c * nr..(c + 1) * nr]);
    }
    y
}

/// C = Aᵀ B for column-major blocks A (n × p), B (n × q).
fn at_b(a: &[f64], b: &[f64], n: usize, p: usize, q: usize) -> DMatrix<f64> {
    let mut c = faer::Mat::<f64>::zeros(p, q);
    if n > 0 && p > 0 && q > 0 {
        faer::linalg::matmul::matmul(
            c.as_mut(),
            Accum::Replace,
            MatRef::from_column_major_slice(a, n, p).transpose(),
            MatRef::from_column_major_slice(b, n, q),
            1.0,
            Par::Seq,
        );
    }
    DMatrix::from_fn(p, q, |i, j| c[(i, j)])
}

/// Craig-Bampton reduction of (K, M) to the `boundary` DOFs plus `n_modes` fixed-interface
/// modes. K and M are symmetric with both triangles stored.
pub fn reduce(
    k: &Csc,
    m: &Csc,
    boundary: &[usize],
    n_modes: usize,
    opts: &LanczosOptions,
) -> Result<CraigBampton, CbError> {
    let n = k.nrows();
    if m.nrows() != n || k.ncols() != n || m.ncols() != n {
        return Err(CbError::Shape { k: n, m: m.nrows() });
    }
    let mut bmap = vec![None; n];
    for (i, &d) in boundary.iter().enumerate() {
        if d >= n {
            return Err(CbError::BoundaryOutOfRange { dof: d, n });
        }
        if bmap[d].is_some() {
            return Err(CbError::BoundaryDuplicate { dof: d });
        }
        bmap[d] = Some(i);
    }
    let interior: Vec<usize> = (0..n).filter(|&d| bmap[d].is_none()).collect();
    let mut imap = vec![None; n];
    for (i, &d) in interior.iter().enumerate() {
        imap[d] = Some(i);
    }
    let (nb, ni) = (boundary.len(), interior.len());
    if n_modes > ni {
        return Err(CbError::TooManyModes {
            wanted: n_modes,
            available: ni,
        });
    }
    let k_ii = extract(k, &imap, &imap, ni, ni);
    let m_ii = extract(m, &imap, &imap, ni, ni);
    let k_ib = extract(k, &imap, &bmap, ni, nb);
    let m_ib = extract(m, &imap, &bmap, ni, nb);
    let k_bb = crate::fe::sparse::to_dense(&extract(k, &bmap, &bmap, nb, nb));
    let m_bb = crate::fe::sparse::to_dense(&extract(m, &bmap, &bmap, nb, nb));

    // Constraint modes Ψ_B = −K_II⁻¹ K_IB.
    let mut psi_b = vec![0.0; ni * nb];
    if ni > 0 && nb > 0 {
        let llt = k_ii
            .sp_cholesky(Side::Lower)
            .map_err(|_| CbError::Unconstrained)?;
        let mut rhs = faer::Mat::<f64>::zeros(ni, nb);
        let dense_ib = crate::fe::sparse::to_dense_cols(&k_ib);
        for c in 0..nb {
            for i in 0..ni {
                rhs[(i, c)] = -dense_ib[c * ni + i];
            }
        }
        llt.solve_in_place(rhs.as_mut());
        for c in 0..nb {
            psi_b[c * ni..(c + 1) * ni].copy_from_slice(rhs.col_as_slice(c));
        }
    }

    // Fixed-interface normal modes.
    let modes = if n_modes > 0 {
        match eigen::lanczos::lowest_modes(&k_ii, &m_ii, n_modes, opts) {
            Err(EigenError::NotPositiveDefinite { .. }) if nb == 0 => {
                let shifted = LanczosOptions {
                    sigma: -1.0,
                    ..*opts
                };
                eigen::lanczos::lowest_modes(&k_ii, &m_ii, n_modes, &shifted)?
            }
            r => r?,
        }
    } else {
        eigen::Modes {
            lambda: vec![],
            vectors: DMatrix::zeros(ni, 0),
        }
    };
    let nq = modes.lambda.len();
    let psi_i: Vec<f64> = modes.vectors.as_slice().to_vec();
    drop(modes.vectors);

    // Reduced blocks; X_B = K_IB + K_II Ψ_B (≈ 0 for K: the constraint-mode residual).
    let dense_kib = crate::fe::sparse::to_dense_cols(&k_ib);
    let dense_mib = crate::fe::sparse::to_dense_cols(&m_ib);
    let mut xk = sp_times(&k_ii, &psi_b, nb);
    let mut xm = sp_times(&m_ii, &psi_b, nb);
    for i in 0..ni * nb {
        xk[i] += dense_kib[i];
        xm[i] += dense_mib[i];
    }
    let ndim = nb + nq;
    let mut k_cb = DMatrix::zeros(ndim, ndim);
    let mut m_cb = DMatrix::zeros(ndim, ndim);
    // BB: A_BB + A_BI Ψ_B + Ψ_Bᵀ (A_IB + A_II Ψ_B)
    let kbb = &k_bb + at_b(&dense_kib, &psi_b, ni, nb, nb) + at_b(&psi_b, &xk, ni, nb, nb);
    let mbb = &m_bb + at_b(&dense_mib, &psi_b, ni, nb, nb) + at_b(&psi_b, &xm, ni, nb, nb);
    k_cb.view_mut((0, 0), (nb, nb)).copy_from(&kbb);
    m_cb.view_mut((0, 0), (nb, nb)).copy_from(&mbb);
    if nq > 0 {
        // Bq: (A_IB + A_II Ψ_B)ᵀ Ψ_I ; qq: Ψ_Iᵀ A_II Ψ_I
        let kbq = at_b(&xk, &psi_i, ni, nb, nq);
        let mbq = at_b(&xm, &psi_i, ni, nb, nq);
        let kpsi = sp_times(&k_ii, &psi_i, nq);
        let kqq = at_b(&psi_i, &kpsi, ni, nq, nq);
        drop(kpsi);
        let mpsi = sp_times(&m_ii, &psi_i, nq);
        let mqq = at_b(&psi_i, &mpsi, ni, nq, nq);
        k_cb.view_mut((0, nb), (nb, nq)).copy_from(&kbq);
        k_cb.view_mut((nb, 0), (nq, nb)).copy_from(&kbq.transpose());
        k_cb.view_mut((nb, nb), (nq, nq)).copy_from(&kqq);
        m_cb.view_mut((0, nb), (nb, nq)).copy_from(&mbq);
        m_cb.view_mut((nb, 0), (nq, nb)).copy_from(&mbq.transpose());
        m_cb.view_mut((nb, nb), (nq, nq)).copy_from(&mqq);
    }
    let k_cb = (&k_cb + k_cb.transpose()) * 0.5;
    let m_cb = (&m_cb + m_cb.transpose()) * 0.5;
    Ok(CraigBampton {
        boundary: boundary.to_vec(),
        interior,
        fixed_lambda: modes.lambda,
        m_cb,
        k_cb,
        psi_b,
        psi_i,
    })
}

/// The orthogonalized reduced model (eqs. 2.17–2.18).
#[derive(Clone, Debug)]
pub struct Orthogonal {
    /// Eigenvalues ω² ascending, rigid modes first.
    pub lambda: Vec<f64>,
    /// T (n_cb × n_modes), Tᵀ M_cb T = I.
    pub t: DMatrix<f64>,
    pub rigid_modes: usize,
}

impl Orthogonal {
    pub fn hz(&self) -> Vec<f64> {
        self.lambda
            .iter()
            .map(|&l| eigen::lambda_to_hz(l))
            .collect()
    }
}

/// Orthogonalizes a reduced pair (dense; massless DOFs are condensed out by the solver).
/// A mode is rigid when ω² < 1e-6 · `lambda_ref` (the first fixed-interface eigenvalue, or
/// the reduced stiffness-to-mass scale when none is kept).
pub fn orthogonalize(
    m_cb: &DMatrix<f64>,
    k_cb: &DMatrix<f64>,
    lambda_ref: Option<f64>,
) -> Result<Orthogonal, CbError> {
    let modes = eigen::dense::generalized(k_cb, m_cb)?;
    let lref = lambda_ref.filter(|l| *l > 0.0).unwrap_or_else(|| {
        let tk: f64 = k_cb.diagonal().iter().map(|v| v.abs()).sum();
        let tm: f64 = m_cb.diagonal().iter().map(|v| v.abs()).sum();
        if tm > 0.0 { 1e-6 * tk / tm } else { 1.0 }
    });
    let rigid_modes = modes
        .lambda
        .iter()
        .take_while(|&&l| l < 1e-6 * lref)
        .count();
    Ok(Orthogonal {
        lambda: modes.lambda,
        t: modes.vectors,
        rigid_modes,
    })
}

#[cfg(test)]
mod tests;
