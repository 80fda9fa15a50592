//! System modes and static equilibrium of the assembled linear structure.
//!
//! A car's spectrum is wide: ride modes at 1 Hz (ω² ≈ 40 rad²/s²) next to the interface
//! modes of thesis-scale superelements at several MHz (ω² ≈ 10¹⁵). A dense symmetric
//! eigensolver is accurate to ε·λmax in absolute terms, so the standard form
//! `L⁻¹ K L⁻ᵀ` (Cholesky of M) leaves ride modes with errors of whole rad²/s² and mixes
//! their shapes. [`solve_modes`] therefore works as FE codes do (shift-invert): on the
//! Jacobi-scaled pencil it decomposes `(K + sM)⁻¹ M`, whose largest eigenvalues are the
//! lowest modes, accurate to ε relative to the shift `s`; the modes above the crossover
//! `√(s·λmax)`, which shift-invert resolves poorly, are re-solved in their own subspace
//! in the standard form, where they are accurate relative to λmax. Both halves are
//! mass-normalized (`Φᵀ M Φ = I`, as the plant needs) and `Φᵀ K Φ = diag(ω²)`. Dense is the
//! right tool here: a car is a few dozen DOFs rigid and a few thousand with thesis-scale
//! superelements.

use faer::{Mat, Side};
use nalgebra::{DMatrix, DVector};

/// Why modes or equilibrium cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModesError {
    #[error(
        "the mass matrix is not positive definite (a DOF without mass or inertia); check part masses and inertias"
    )]
    MassNotPositive,
    #[error(
        "the stiffness matrix is singular or indefinite: the structure is not held (a mechanism) or a stiffness is negative"
    )]
    StiffnessNotPositive,
    #[error("the eigensolver did not converge")]
    NoConvergence,
}

/// Mass-normalized modes, ascending.
#[derive(Clone, Debug)]
pub struct Modes {
    /// ω² (rad²/s²), ascending; tiny negative round-off of rigid-body modes is clamped to 0.
    pub omega2: Vec<f64>,
    /// `n_dof × n_modes`, columns mass-normalized.
    pub phi: DMatrix<f64>,
}

impl Modes {
    pub fn frequency_hz(&self, i: usize) -> f64 {
        self.omega2[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
    }
    pub fn frequencies_hz(&self) -> Vec<f64> {
        (0..self.omega2.len())
            .map(|i| self.frequency_hz(i))
            .collect()
    }
}

fn to_faer(a: &DMatrix<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)])
}

/// The shift `s` (rad²/s²) of the shift-invert solve: below every elastic mode of a car
/// (0.16 Hz), so the ride modes are resolved to ε relative to it, and far enough from 0 that
/// `K + sM` is positive definite for a free structure (rigid-body modes at ω² = 0).
const SHIFT_OMEGA2: f64 = 1.0;

/// All modes of the pencil (K, M), K symmetric positive semi-definite, M positive definite.
/// Eigenvalues below `rigid_tol_omega2` in magnitude are rigid-body modes (or mechanisms)
/// and set to exactly 0.
pub fn solve_modes(
    k: &DMatrix<f64>,
    m: &DMatrix<f64>,
    rigid_tol_omega2: f64,
) -> Result<Modes, ModesError> {
    let n = k.nrows();
    let d = jacobi_scale(m)?;
    let ks = Mat::from_fn(n, n, |i, j| d[i] * k[(i, j)] * d[j]);
    let ms = Mat::from_fn(n, n, |i, j| d[i] * m[(i, j)] * d[j]);
    let s = SHIFT_OMEGA2;
    // (K + sM) = L Lᵀ; B = L⁻¹ M L⁻ᵀ has eigenvalues μ = 1/(ω² + s).
    let shifted = Mat::from_fn(n, n, |i, j| ks[(i, j)] + s * ms[(i, j)]);
    let llt = shifted
        .llt(Side::Lower)
        .map_err(|_| ModesError::StiffnessNotPositive)?;
    let l = llt.L();
    let (mu, v) = sym_eigen(congruence_inverse(l, &ms))?;
    // μ descending = ω² ascending. Back-transform x = L⁻ᵀ v (scaled coordinates).
    let mut x = v;
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        x.as_mut(),
        faer::Par::Seq,
    );
    // Crossover: modes above √(s·λmax) are resolved better in the standard form. λmax is
    // bounded below by the largest diagonal ratio of the scaled pencil (M_ii = 1).
    let lmax = (0..n).map(|i| ks[(i, i)]).fold(0.0, f64::max);
    let crossover = (s * lmax).sqrt().max(s);
    let mut low = Vec::new();
    let mut high = Vec::new();
    for idx in (0..n).rev() {
        let w2 = 1.0 / mu[idx] - s;
        if mu[idx] > 0.0 && w2 <= crossover {
            low.push((idx, w2));
        } else {
            high.push(idx);
        }
    }
    let nl = low.len();
    let mut omega2 = Vec::with_capacity(n);
    let mut phi_s = Mat::<f64>::zeros(n, n);
    for (c, &(idx, w2)) in low.iter().enumerate() {
        // xᵀ (K + sM) x = 1 and xᵀ M x = μ: scale to unit modal mass.
        let scale = 1.0 / mu[idx].sqrt();
        for i in 0..n {
            phi_s[(i, c)] = x[(i, idx)] * scale;
        }
        omega2.push(w2);
    }
    if !high.is_empty() {
        let nh = high.len();
        // The high modes' subspace, made M-orthogonal to the low modes, then re-solved in
        // the standard form (its mass matrix is well conditioned after Jacobi scaling).
        let mut q = Mat::from_fn(n, nh, |i, c| x[(i, high[c])]);
        if nl > 0 {
            let pl = phi_s.subcols(0, nl);
            let c = pl.transpose() * (&ms * &q);
            q -= pl * c;
        }
        let kh = q.transpose() * (&ks * &q);
        let mh = q.transpose() * (&ms * &q);
        let kh = DMatrix::from_fn(nh, nh, |i, j| 0.5 * (kh[(i, j)] + kh[(j, i)]));
        let mh = DMatrix::from_fn(nh, nh, |i, j| 0.5 * (mh[(i, j)] + mh[(j, i)]));
        let hm = solve_standard(&kh, &mh)?;
        let vh = Mat::from_fn(nh, nh, |i, j| hm.phi[(i, j)]);
        let xh = &q * &vh;
        for c in 0..nh {
            for i in 0..n {
                phi_s[(i, nl + c)] = xh[(i, c)];
            }
        }
        omega2.extend_from_slice(&hm.omega2);
    }
    // A negative eigenvalue beyond round-off (−s < ω² < 0 passes the Cholesky of K + sM):
    // the stiffness is indefinite.
    if omega2.iter().any(|&w| w < -rigid_tol_omega2.max(1e-8 * s)) {
        return Err(ModesError::StiffnessNotPositive);
    }
    // Ascending overall (the two halves meet at the crossover; sort out round-off there).
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| omega2[a].total_cmp(&omega2[b]));
    let omega2: Vec<f64> = order
        .iter()
        .map(|&c| {
            let w = omega2[c];
            if w.abs() < rigid_tol_omega2 { 0.0 } else { w }
        })
        .collect();
    let phi = DMatrix::from_fn(n, n, |i, j| d[i] * phi_s[(i, order[j])]);
    Ok(Modes { omega2, phi })
}

/// Jacobi scaling `d_i = 1/√M_ii`: the scaled mass has a unit diagonal, so Cholesky
/// factors and triangular solves do not amplify round-off by the spread of part masses
/// (a 1260 kg body next to the gram-scale rotary inertia of an interface node).
fn jacobi_scale(m: &DMatrix<f64>) -> Result<Vec<f64>, ModesError> {
    (0..m.nrows())
        .map(|i| {
            let x = m[(i, i)];
            if x.is_finite() && x > 0.0 {
                Ok(1.0 / x.sqrt())
            } else {
                Err(ModesError::MassNotPositive)
            }
        })
        .collect()
}

/// `L⁻¹ A L⁻ᵀ` for symmetric A, symmetrized.
fn congruence_inverse(l: faer::MatRef<'_, f64>, a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let par = faer::Par::Seq;
    let mut w = a.clone();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, w.as_mut(), par);
    let mut b = w.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, b.as_mut(), par);
    Mat::from_fn(n, n, |i, j| 0.5 * (b[(i, j)] + b[(j, i)]))
}

/// Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric matrix, by
/// Householder tridiagonalization and the implicit QR algorithm. Not faer's default
/// divide and conquer (used above 128 rows): on our graded pencils (a Jacobi-scaled
/// spectrum over 15+ decades) it returned eigenpairs with residuals of ~10⁻⁴·‖A‖, far from
/// backward stable, where QR keeps them at ~10⁻¹⁴·‖A‖ (measured on the thesis-scale car:
/// 2.4·10¹² against 13 for ‖A‖ = 10¹⁵), at about 3× the time.
fn sym_eigen(a: Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), ModesError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd;
    let n = a.nrows();
    let mut params: evd::SelfAdjointEvdParams = faer::Auto::<f64>::auto();
    params.recursion_threshold = usize::MAX;
    let par = faer::Par::Seq;
    let mut mem = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        evd::ComputeEigenvectors::Yes,
        par,
        params.into(),
    ));
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    evd::self_adjoint_evd(
        a.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut mem),
        params.into(),
    )
    .map_err(|_| ModesError::NoConvergence)?;
    let s = s.column_vector();
    Ok(((0..n).map(|i| s[i]).collect(), u))
}

/// The standard form on the Jacobi-scaled pencil: Cholesky `M = L Lᵀ`, eigen of
/// `L⁻¹ K L⁻ᵀ`, `φ = L⁻ᵀ v`. Accurate to ε·λmax: right for the upper part of a spectrum.
fn solve_standard(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<Modes, ModesError> {
    let n = k.nrows();
    let d = jacobi_scale(m)?;
    let ms = Mat::from_fn(n, n, |i, j| d[i] * m[(i, j)] * d[j]);
    let ks = Mat::from_fn(n, n, |i, j| d[i] * k[(i, j)] * d[j]);
    let llt = ms
        .llt(Side::Lower)
        .map_err(|_| ModesError::MassNotPositive)?;
    let l = llt.L();
    let (omega2, mut v) = sym_eigen(congruence_inverse(l, &ks))?;
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        v.as_mut(),
        faer::Par::Seq,
    );
    let phi = DMatrix::from_fn(n, n, |i, j| d[i] * v[(i, j)]);
    Ok(Modes { omega2, phi })
}

/// Static solution `K u = f` (K symmetric positive definite).
pub fn solve_static(k: &DMatrix<f64>, f: &DVector<f64>) -> Result<DVector<f64>, ModesError> {
    let kf = to_faer(k);
    let llt = kf
        .llt(Side::Lower)
        .map_err(|_| ModesError::StiffnessNotPositive)?;
    let mut rhs = Mat::from_fn(f.len(), 1, |i, _| f[i]);
    faer::linalg::solvers::SolveCore::solve_in_place_with_conj(&llt, faer::Conj::No, rhs.as_mut());
    Ok(DVector::from_fn(f.len(), |i, _| rhs[(i, 0)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two masses on springs: analytic frequencies of the 2-DOF chain.
    #[test]
    fn two_dof_chain_matches_analytic() {
        let (m1, m2, k1, k2) = (2.0, 1.0, 1000.0, 500.0);
        let m = DMatrix::from_row_slice(2, 2, &[m1, 0.0, 0.0, m2]);
        let k = DMatrix::from_row_slice(2, 2, &[k1 + k2, -k2, -k2, k2]);
        let modes = solve_modes(&k, &m, 1e-9).unwrap();
        // det(K − λM) = 0: m1 m2 λ² − (m1 k2 + m2 (k1 + k2)) λ + k1 k2 = 0
        let a = m1 * m2;
        let b = -(m1 * k2 + m2 * (k1 + k2));
        let c = k1 * k2;
        let d = (b * b - 4.0 * a * c).sqrt();
        let l1 = (-b - d) / (2.0 * a);
        let l2 = (-b + d) / (2.0 * a);
        assert!((modes.omega2[0] / l1 - 1.0).abs() < 1e-12);
        assert!((modes.omega2[1] / l2 - 1.0).abs() < 1e-12);
        let mm = modes.phi.transpose() * &m * &modes.phi;
        assert!((mm - DMatrix::identity(2, 2)).amax() < 1e-12);
        let f = DVector::from_vec(vec![0.0, 10.0]);
        let u = solve_static(&k, &f).unwrap();
        // Series springs: u2 = F/k1 + F/k2
        assert!((u[1] - (10.0 / k1 + 10.0 / k2)).abs() < 1e-14);
        assert!(solve_static(&DMatrix::zeros(2, 2), &f).is_err());
        assert!(solve_modes(&k, &DMatrix::zeros(2, 2), 1e-9).is_err());
    }

    /// Exact eigenvalues of the 2-DOF chain (ground spring k1 on m1, k2 between m1 and m2),
    /// from the characteristic quadratic without cancellation.
    fn chain_eigen(m1: f64, m2: f64, k1: f64, k2: f64) -> (f64, f64) {
        let a = m1 * m2;
        let b = -(m1 * k2 + m2 * (k1 + k2));
        let c = k1 * k2;
        let d = (b * b - 4.0 * a * c).sqrt();
        let hi = (-b + d) / (2.0 * a);
        (c / (a * hi), hi)
    }

    /// A wide spectrum like a thesis-scale car's: a 1000 kg body on a soft spring and a
    /// milligram interface mass on a joint of 10⁹ N/m (ω² from 10⁻² to 10¹⁵). The standard
    /// form would bury the low mode in ε·λmax ≈ 0.1 (ten times the mode); shift-invert keeps
    /// it to the 10⁻⁸ with which `k1 + k2` itself is stored, and the top mode is right too
    /// (re-solved in its own subspace).
    #[test]
    fn wide_spectrum_low_and_high_modes_are_accurate() {
        let (m1, m2, k1, k2) = (1000.0, 1e-6, 10.0, 1e9);
        let m = DMatrix::from_row_slice(2, 2, &[m1, 0.0, 0.0, m2]);
        let k = DMatrix::from_row_slice(2, 2, &[k1 + k2, -k2, -k2, k2]);
        let modes = solve_modes(&k, &m, 0.0).unwrap();
        let (lo, hi) = chain_eigen(m1, m2, k1, k2);
        assert!(
            (modes.omega2[0] / lo - 1.0).abs() < 1e-7,
            "{} vs {lo}",
            modes.omega2[0]
        );
        assert!(
            (modes.omega2[1] / hi - 1.0).abs() < 1e-10,
            "{} vs {hi}",
            modes.omega2[1]
        );
        let mm = modes.phi.transpose() * &m * &modes.phi;
        assert!((mm - DMatrix::identity(2, 2)).amax() < 1e-10);
        // Free (no ground spring): one exact rigid-body mode, the joint mode unchanged.
        let k = DMatrix::from_row_slice(2, 2, &[k2, -k2, -k2, k2]);
        let modes = solve_modes(&k, &m, 1e-2).unwrap();
        assert_eq!(modes.omega2[0], 0.0);
        let joint = k2 * (1.0 / m1 + 1.0 / m2);
        assert!((modes.omega2[1] / joint - 1.0).abs() < 1e-10);
        // Rigid-body mode: both masses move together, unit modal mass.
        let r = modes.phi.column(0);
        assert!((r[0] / r[1] - 1.0).abs() < 1e-12);
        assert!((r[0] * r[0] * (m1 + m2) - 1.0).abs() < 1e-12);
        // An indefinite stiffness is refused.
        for kneg in [-5000.0, -100.0] {
            let k = DMatrix::from_row_slice(2, 2, &[kneg, 0.0, 0.0, 1.0]);
            assert_eq!(
                solve_modes(&k, &m, 1e-2).unwrap_err(),
                ModesError::StiffnessNotPositive
            );
        }
    }

    /// A thesis-scale superelement (the strut's piston rod: 2 interface nodes, 330 interior
    /// modes up to ~5 MHz, a Jacobi-scaled spectrum over 17 decades) solved as a free
    /// structure: exactly 6 rigid-body modes, no negative ω², and the elastic frequencies
    /// of its own orthogonalization (an independent dense solve in `cb`) to 1e-6. Faer's
    /// divide-and-conquer tridiagonal solver returned eigenpairs with residuals of ~10⁻⁴·λmax
    /// on such pencils (a "negative" ω² of −5·10⁶ here, the thesis-scale car refused as a
    /// mechanism); the QR algorithm is backward stable on them.
    #[test]
    fn thesis_scale_superelement_has_six_rigid_modes_and_its_own_frequencies() {
        let se = crate::components::superelement_at(
            "strut_rod",
            &[("a", [0.0, 0.6, 0.5]), ("b", [0.0, 0.62, 0.8])],
            Some(330),
            Some("thesis"),
        )
        .unwrap();
        let modes = solve_modes(&se.k_cb, &se.m_cb, 1e-2).unwrap();
        assert_eq!(modes.omega2.iter().filter(|&&w| w == 0.0).count(), 6);
        let f = modes.frequencies_hz();
        let elastic: Vec<f64> = se.orth_hz[se.rigid_modes..].to_vec();
        assert_eq!(f.len() - 6, elastic.len());
        for (i, (a, b)) in f[6..].iter().zip(&elastic).enumerate().take(60) {
            assert!((a / b - 1.0).abs() < 1e-6, "mode {i}: {a} Hz vs {b} Hz");
        }
    }
}
