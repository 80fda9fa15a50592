//! Linear static solution K u = f with some DOFs held at zero (clamps, test set-ups,
//! and the constraint modes of Craig-Bampton use the same sparse Cholesky path).

use super::sparse::{Csc, extract};
use faer::Side;
use faer::linalg::solvers::Solve;

/// Solves K u = f with `fixed` DOFs at zero; Err if the constrained K is singular.
pub fn solve_clamped(k: &Csc, f: &[f64], fixed: &[usize]) -> Result<Vec<f64>, &'static str> {
    let n = k.nrows();
    let mut map = vec![None; n];
    let mut free = Vec::new();
    let mut is_fixed = vec![false; n];
    for &d in fixed {
        is_fixed[d] = true;
    }
    for d in 0..n {
        if !is_fixed[d] {
            map[d] = Some(free.len());
            free.push(d);
        }
    }
    let kff = extract(k, &map, &map, free.len(), free.len());
    let llt = kff
        .sp_cholesky(Side::Lower)
        .map_err(|_| "constrained stiffness is not positive definite")?;
    let mut rhs = faer::Mat::<f64>::from_fn(free.len(), 1, |i, _| f[free[i]]);
    llt.solve_in_place(rhs.as_mut());
    let mut u = vec![0.0; n];
    for (i, &d) in free.iter().enumerate() {
        u[d] = rhs[(i, 0)];
    }
    Ok(u)
}
