//! System modes and static equilibrium of the assembled linear structure.
//!
//! Modes solve `K φ = ω² M φ` densely: Cholesky `M = L Lᵀ`, the symmetric eigenproblem of
//! `L⁻¹ K L⁻ᵀ` (faer), back-substitution `φ = L⁻ᵀ v`, so that `Φᵀ M Φ = I` (mass-normalized
//! as the plant needs) and `Φᵀ K Φ = diag(ω²)`. Dense is the right tool here: a car is a few
//! dozen DOFs rigid and a few thousand with the thesis-scale superelements.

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

/// All modes of the pencil (K, M). Eigenvalues below `rigid_tol_omega2` in magnitude are
/// rigid-body modes and set to exactly 0.
pub fn solve_modes(
    k: &DMatrix<f64>,
    m: &DMatrix<f64>,
    rigid_tol_omega2: f64,
) -> Result<Modes, ModesError> {
    let n = k.nrows();
    let mf = to_faer(m);
    let llt = mf
        .llt(Side::Lower)
        .map_err(|_| ModesError::MassNotPositive)?;
    let l = llt.L();
    let par = faer::Par::Seq;
    // A = L⁻¹ K L⁻ᵀ: W = L⁻¹ K, then A = L⁻¹ Wᵀ (K symmetric).
    let mut w = to_faer(k);
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, w.as_mut(), par);
    let mut a = w.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(l, a.as_mut(), par);
    // Symmetrize round-off.
    let a = Mat::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| ModesError::NoConvergence)?;
    let s = evd.S().column_vector();
    let mut v = evd.U().to_owned();
    // φ = L⁻ᵀ v
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(l.transpose(), v.as_mut(), par);
    let omega2: Vec<f64> = (0..n)
        .map(|i| {
            let x = s[i];
            if x.abs() < rigid_tol_omega2 { 0.0 } else { x }
        })
        .collect();
    let phi = DMatrix::from_fn(n, n, |i, j| v[(i, j)]);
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
}
