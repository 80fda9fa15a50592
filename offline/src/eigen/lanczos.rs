//! Shift-invert block Lanczos for the lowest modes of a large sparse pencil (K, M).
//!
//! The operator is Op = (K − σM)⁻¹ M, self-adjoint in the M-inner product; its largest
//! eigenvalues θ = 1/(λ − σ) are the modes nearest above σ, so a few hundred of them
//! converge in a Krylov space of roughly twice that size. K − σM is factored once with
//! faer's supernodal sparse Cholesky (fill-reducing AMD ordering); each block step is one
//! multi-right-hand-side solve. Every new block is M-orthogonalized against the whole
//! basis twice (full reorthogonalization, as ARPACK's DGKS step), so the projected matrix
//! stays accurate without restarts. Blocks (default 8 vectors) turn the reorthogonalization
//! into matrix–matrix products and resolve repeated eigenvalues such as the 6 rigid modes
//! of a free body. Convergence is tested on the Ritz residual ‖K x − λ M x‖-type estimate
//! ‖R_{j+1} s_last‖ ≤ tol·θ.

use super::{EigenError, Modes, dense};
use crate::sparse::{Csc, matvec, shifted, to_dense};
use faer::linalg::solvers::Solve;
use faer::{Accum, MatMut, MatRef, Par, Side};
use nalgebra::DMatrix;

/// Options of the Lanczos solver.
#[derive(Clone, Copy, Debug)]
pub struct LanczosOptions {
    /// Shift σ (rad²/s²); must lie below the wanted modes and make K − σM positive
    /// definite (σ = 0 for a constrained structure, σ < 0 for a free one).
    pub sigma: f64,
    /// Block size.
    pub block: usize,
    /// Relative residual tolerance on θ.
    pub tol: f64,
    /// Seed of the deterministic start block.
    pub seed: u64,
    /// Problems up to this size are solved densely (all modes, then truncated).
    pub dense_below: usize,
}

impl Default for LanczosOptions {
    fn default() -> Self {
        LanczosOptions {
            sigma: 0.0,
            block: 8,
            tol: 1e-10,
            seed: 1,
            dense_below: 400,
        }
    }
}

/// splitmix64: a fixed, portable stream for the start block (reproducible bits).
fn start_value(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// Y ← M X, column by column.
fn m_times(m: &Csc, x: &[f64], y: &mut [f64], n: usize) {
    for (xc, yc) in x.chunks(n).zip(y.chunks_mut(n)) {
        matvec(m, xc, yc);
    }
}

fn mref(s: &[f64], n: usize, k: usize) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(&s[..n * k], n, k)
}

fn mmut(s: &mut [f64], n: usize, k: usize) -> MatMut<'_, f64> {
    MatMut::from_column_major_slice_mut(&mut s[..n * k], n, k)
}

/// The `nev` lowest eigenpairs above σ of K x = λ M x (K, M symmetric, both triangles
/// stored), ascending and M-normalized.
pub fn lowest_modes(
    k: &Csc,
    m: &Csc,
    nev: usize,
    opts: &LanczosOptions,
) -> Result<Modes, EigenError> {
    let n = k.nrows();
    if k.ncols() != n || m.nrows() != n || m.ncols() != n {
        return Err(EigenError::Shape {
            k_rows: k.nrows(),
            k_cols: k.ncols(),
            m_rows: m.nrows(),
            m_cols: m.ncols(),
        });
    }
    if k.val().iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite { which: "K" });
    }
    if m.val().iter().any(|v| !v.is_finite()) {
        return Err(EigenError::NonFinite { which: "M" });
    }
    let nev = nev.min(n);
    if nev == 0 {
        return Ok(Modes {
            lambda: vec![],
            vectors: DMatrix::zeros(n, 0),
        });
    }
    if n <= opts.dense_below {
        let all = dense::generalized(&to_dense(k), &to_dense(m))?;
        let keep: Vec<usize> = (0..all.lambda.len())
            .filter(|&i| all.lambda[i] > opts.sigma)
            .take(nev)
            .collect();
        let vectors = DMatrix::from_fn(n, keep.len(), |r, c| all.vectors[(r, keep[c])]);
        return Ok(Modes {
            lambda: keep.iter().map(|&i| all.lambda[i]).collect(),
            vectors,
        });
    }
    let a = shifted(k, m, opts.sigma);
    let llt = a
        .sp_cholesky(Side::Lower)
        .map_err(|_| EigenError::NotPositiveDefinite { sigma: opts.sigma })?;
    drop(a);
    let b = opts.block.max(1);
    let max_vec = n.min((3 * nev + 4 * b).max(nev + 40 * b));
    let mut q: Vec<f64> = Vec::with_capacity(n * (2 * nev + 4 * b).min(max_vec));
    // Projected matrix H = Qᵀ M Op Q, grown block by block (kept dense; ≤ max_vec²).
    let mut h: Vec<Vec<f64>> = Vec::new(); // h[col] = column of H (rows 0..len)
    let mut w = vec![0.0; n * b];
    let mut mw = vec![0.0; n * b];
    let mut state = opts.seed;
    for v in w.iter_mut() {
        *v = start_value(&mut state);
    }
    // Apply Op once so the start block lies in the range of Op (no massless components).
    let mut start = vec![0.0; n * b];
    m_times(m, &w, &mut start, n);
    llt.solve_in_place(mmut(&mut start, n, b));
    w.copy_from_slice(&start);
    drop(start);
    let mut last_r = DMatrix::<f64>::zeros(b, b);
    let mut next_check = (nev + nev / 2 + 2 * b).min(max_vec);
    let mut kcols = 0usize;
    let mut pending_h: Option<DMatrix<f64>> = None; // coefficients of Op(V_j) on Q
    loop {
        // M-orthogonalize W against Q (twice), then within the block (Cholesky QR, twice).
        let mut coef = DMatrix::<f64>::zeros(kcols, b);
        for _pass in 0..2 {
            if kcols == 0 {
                break;
            }
            m_times(m, &w, &mut mw, n);
            let mut hc = faer::Mat::<f64>::zeros(kcols, b);
            faer::linalg::matmul::matmul(
                hc.as_mut(),
                Accum::Replace,
                mref(&q, n, kcols).transpose(),
                mref(&mw, n, b),
                1.0,
                Par::Seq,
            );
            faer::linalg::matmul::matmul(
                mmut(&mut w, n, b),
                Accum::Add,
                mref(&q, n, kcols),
                hc.as_ref(),
                -1.0,
                Par::Seq,
            );
            for i in 0..kcols {
                for c in 0..b {
                    coef[(i, c)] += hc[(i, c)];
                }
            }
        }
        let mut r_total = DMatrix::<f64>::identity(b, b);
        let mut ok = true;
        for _pass in 0..2 {
            m_times(m, &w, &mut mw, n);
            let mut g = faer::Mat::<f64>::zeros(b, b);
            faer::linalg::matmul::matmul(
                g.as_mut(),
                Accum::Replace,
                mref(&w, n, b).transpose(),
                mref(&mw, n, b),
                1.0,
                Par::Seq,
            );
            let gd = DMatrix::from_fn(b, b, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
            let scale = gd.diagonal().max();
            let Some(ch) = nalgebra::Cholesky::new(gd) else {
                ok = false;
                break;
            };
            let r = ch.l().transpose();
            if r.diagonal()
                .iter()
                .any(|d| d.is_nan() || *d <= 1e-7 * scale.sqrt())
            {
                ok = false;
                break;
            }
            let rinv = r
                .clone()
                .try_inverse()
                .expect("triangular with positive diagonal");
            let rinv_f = faer::Mat::<f64>::from_fn(b, b, |i, j| rinv[(i, j)]);
            let mut vnew = vec![0.0; n * b];
            faer::linalg::matmul::matmul(
                mmut(&mut vnew, n, b),
                Accum::Replace,
                mref(&w, n, b),
                rinv_f.as_ref(),
                1.0,
                Par::Seq,
            );
            w = vnew;
            r_total = r * r_total;
        }
        if let Some(hj) = pending_h.take() {
            // Column block of H for the previous V: projections on Q plus R on the new block.
            let prev = kcols - b;
            for c in 0..b {
                let mut col = vec![0.0; kcols + b];
                for i in 0..kcols {
                    col[i] = hj[(i, c)] + coef[(i, c)];
                }
                if ok {
                    for i in 0..b {
                        col[kcols + i] = r_total[(i, c)];
                    }
                }
                h[prev + c] = col;
            }
            last_r = if ok {
                r_total.clone()
            } else {
                DMatrix::zeros(b, b)
            };
        }
        let exhausted = !ok || kcols + b > max_vec;
        let check = exhausted || kcols >= next_check;
        if check && kcols > 0 {
            // Ritz values of the symmetrized projected matrix.
            let hm = DMatrix::from_fn(kcols, kcols, |i, j| {
                let a = h[j].get(i).copied().unwrap_or(0.0);
                let bb = h[i].get(j).copied().unwrap_or(0.0);
                0.5 * (a + bb)
            });
            let eig = nalgebra::SymmetricEigen::new(hm);
            let mut order: Vec<usize> = (0..kcols).collect();
            order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
            let converged = order
                .iter()
                .take(nev)
                .take_while(|&&i| {
                    let s_last = eig.eigenvectors.view((kcols - b, i), (b, 1));
                    let res = (&last_r * s_last).norm();
                    let theta = eig.eigenvalues[i];
                    theta > 0.0 && res <= opts.tol * theta
                })
                .count();
            if converged >= nev || (exhausted && kcols >= n) {
                let take: Vec<usize> = order.iter().take(nev.min(kcols)).copied().collect();
                let s = faer::Mat::<f64>::from_fn(kcols, take.len(), |i, c| {
                    eig.eigenvectors[(i, take[c])]
                });
                let mut x = faer::Mat::<f64>::zeros(n, take.len());
                faer::linalg::matmul::matmul(
                    x.as_mut(),
                    Accum::Replace,
                    mref(&q, n, kcols),
                    s.as_ref(),
                    1.0,
                    Par::Seq,
                );
                let mut lambda = Vec::with_capacity(take.len());
                let mut vectors = DMatrix::<f64>::zeros(n, take.len());
                // Ascending λ = σ + 1/θ is the order of descending θ already taken.
                for (c, &i) in take.iter().enumerate() {
                    lambda.push(opts.sigma + 1.0 / eig.eigenvalues[i]);
                    let col = x.col_as_slice(c);
                    let mut imax = 0;
                    for r in 0..n {
                        if col[r].abs() > col[imax].abs() {
                            imax = r;
                        }
                    }
                    let sg = if col[imax] < 0.0 { -1.0 } else { 1.0 };
                    for r in 0..n {
                        vectors[(r, c)] = sg * col[r];
                    }
                }
                return Ok(Modes { lambda, vectors });
            }
            if exhausted {
                return Err(EigenError::NoConvergence {
                    converged,
                    wanted: nev,
                    steps: kcols,
                });
            }
            next_check = (kcols + (nev / 4).max(2 * b)).min(max_vec);
        } else if exhausted {
            return Err(EigenError::NoConvergence {
                converged: 0,
                wanted: nev,
                steps: kcols,
            });
        }
        // Accept the block, apply the operator to it.
        q.extend_from_slice(&w);
        for _ in 0..b {
            h.push(Vec::new());
        }
        kcols += b;
        m_times(m, &w, &mut mw, n);
        llt.solve_in_place(mmut(&mut mw, n, b));
        std::mem::swap(&mut w, &mut mw);
        pending_h = Some(DMatrix::zeros(kcols, b));
    }
}
