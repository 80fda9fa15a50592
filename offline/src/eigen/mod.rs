//! # eigen: generalized symmetric eigenproblems K x = λ M x
//!
//! Two paths: a dense solver for the small reduced (Craig-Bampton) matrices, robust to a
//! singular K (free components) and a singular M (massless DOFs, as real Nastran CB
//! exports have), and a sparse shift-invert block Lanczos on a faer sparse Cholesky for
//! the few hundred lowest modes of large FE models.
//!
//! Everything runs sequentially in a fixed order so the same input gives the same bits
//! regardless of how many threads the machine has.

pub mod dense;
pub mod lanczos;

use thiserror::Error;

/// Why an eigenproblem could not be solved.
#[derive(Debug, Error)]
pub enum EigenError {
    #[error("matrix dimensions differ: K is {k_rows}x{k_cols}, M is {m_rows}x{m_cols}")]
    Shape {
        k_rows: usize,
        k_cols: usize,
        m_rows: usize,
        m_cols: usize,
    },
    #[error("matrix {which} contains a non-finite entry")]
    NonFinite { which: &'static str },
    #[error("the mass matrix has no positive mass (trace {trace})")]
    NoMass { trace: f64 },
    #[error(
        "K - sigma*M is not positive definite at shift sigma = {sigma} (K indefinite, or K and M share a null space: an unconstrained massless DOF)"
    )]
    NotPositiveDefinite { sigma: f64 },
    #[error("Lanczos did not converge: {converged} of {wanted} modes after {steps} vectors")]
    NoConvergence {
        converged: usize,
        wanted: usize,
        steps: usize,
    },
}

/// Eigenpairs, ascending, M-normalized (xᵀ M x = 1).
#[derive(Clone, Debug)]
pub struct Modes {
    /// Eigenvalues λ = ω² (rad²/s²).
    pub lambda: Vec<f64>,
    /// Eigenvectors as columns.
    pub vectors: nalgebra::DMatrix<f64>,
}

impl Modes {
    /// Frequencies in Hz (negative round-off eigenvalues of rigid modes map to 0).
    pub fn hz(&self) -> Vec<f64> {
        self.lambda.iter().map(|&l| lambda_to_hz(l)).collect()
    }
}

/// f = √λ / 2π, with tiny negative round-off clamped to 0.
pub fn lambda_to_hz(l: f64) -> f64 {
    l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
}
