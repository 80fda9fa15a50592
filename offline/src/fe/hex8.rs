//! 8-node hexahedron with incompatible modes (Wilson–Taylor, "QM6"-type, 9 bubble modes).
//!
//! A plain trilinear hexahedron locks in bending (parasitic shear): a one-element-thick
//! cantilever comes out several times too stiff. Adding the internal displacement modes
//! `1 − ξ²`, `1 − η²`, `1 − ζ²` per direction and condensing them statically lets the
//! element bend. Taylor's modification (derivatives of the bubbles through the Jacobian
//! at the element centre, weighted by det J₀/det J) keeps the constant-strain patch test
//! exact on distorted meshes. Integration is 2×2×2 Gauss for stiffness and consistent mass.

use super::Material;
use nalgebra::SMatrix;

pub type Mat24 = SMatrix<f64, 24, 24>;
type Mat6x24 = SMatrix<f64, 6, 24>;
type Mat6x9 = SMatrix<f64, 6, 9>;
type Mat9 = SMatrix<f64, 9, 9>;
type Mat9x24 = SMatrix<f64, 9, 24>;

/// Natural coordinates of the 8 nodes (Nastran CHEXA / VTK order).
pub const NODE_XI: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

const G: f64 = 0.577_350_269_189_625_8; // 1/√3

fn shape(xi: [f64; 3]) -> [f64; 8] {
    let mut n = [0.0; 8];
    for a in 0..8 {
        let s = NODE_XI[a];
        n[a] = 0.125 * (1.0 + s[0] * xi[0]) * (1.0 + s[1] * xi[1]) * (1.0 + s[2] * xi[2]);
    }
    n
}

/// dN_a/dξ_i.
fn shape_dxi(xi: [f64; 3]) -> [[f64; 3]; 8] {
    let mut d = [[0.0; 3]; 8];
    for a in 0..8 {
        let s = NODE_XI[a];
        let f = [1.0 + s[0] * xi[0], 1.0 + s[1] * xi[1], 1.0 + s[2] * xi[2]];
        d[a] = [
            0.125 * s[0] * f[1] * f[2],
            0.125 * s[1] * f[0] * f[2],
            0.125 * s[2] * f[0] * f[1],
        ];
    }
    d
}

/// Jacobian J_ij = ∂x_j/∂ξ_i, its inverse and determinant.
fn jacobian(x: &[[f64; 3]; 8], xi: [f64; 3]) -> (nalgebra::Matrix3<f64>, f64) {
    let d = shape_dxi(xi);
    let mut j = nalgebra::Matrix3::zeros();
    for a in 0..8 {
        for i in 0..3 {
            for k in 0..3 {
                j[(i, k)] += d[a][i] * x[a][k];
            }
        }
    }
    let det = j.determinant();
    let inv = j.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
    (inv, det)
}

/// det J at ξ (the element quality check uses it at the corners as well).
pub fn det_j(x: &[[f64; 3]; 8], xi: [f64; 3]) -> f64 {
    jacobian(x, xi).1
}

/// Fills the strain-displacement columns of one displacement "node" with gradient `b`.
fn put_b<const C: usize>(bm: &mut SMatrix<f64, 6, C>, col: usize, b: [f64; 3]) {
    bm[(0, col)] = b[0];
    bm[(1, col + 1)] = b[1];
    bm[(2, col + 2)] = b[2];
    bm[(3, col)] = b[1];
    bm[(3, col + 1)] = b[0];
    bm[(4, col + 1)] = b[2];
    bm[(4, col + 2)] = b[1];
    bm[(5, col)] = b[2];
    bm[(5, col + 2)] = b[0];
}

/// Compatible B (6×24) and Taylor-modified incompatible G̃ (6×9) at ξ, and det J.
fn b_and_g(
    x: &[[f64; 3]; 8],
    xi: [f64; 3],
    j0_inv: &nalgebra::Matrix3<f64>,
    det_j0: f64,
) -> (Mat6x24, Mat6x9, f64) {
    let (jinv, det) = jacobian(x, xi);
    let d = shape_dxi(xi);
    let mut b = Mat6x24::zeros();
    for a in 0..8 {
        let g = jinv * nalgebra::Vector3::from(d[a]);
        put_b(&mut b, 3 * a, [g[0], g[1], g[2]]);
    }
    let mut gm = Mat6x9::zeros();
    let scale = det_j0 / det;
    for k in 0..3 {
        let mut dp = nalgebra::Vector3::zeros();
        dp[k] = -2.0 * xi[k];
        let g = j0_inv * dp * scale;
        put_b(&mut gm, 3 * k, [g[0], g[1], g[2]]);
    }
    (b, gm, det)
}

fn d_mat(m: &Material) -> SMatrix<f64, 6, 6> {
    let d = m.d_matrix();
    SMatrix::<f64, 6, 6>::from_fn(|i, j| d[i][j])
}

fn gauss_points() -> impl Iterator<Item = [f64; 3]> {
    (0..8).map(|g| {
        [
            if g & 1 == 0 { -G } else { G },
            if g & 2 == 0 { -G } else { G },
            if g & 4 == 0 { -G } else { G },
        ]
    })
}

/// Element matrices and the bubble-recovery operator `R` (α = R·u).
pub struct HexMatrices {
    pub k: Mat24,
    pub m: Mat24,
    pub recover: Mat9x24,
}

/// Stiffness (incompatible modes condensed), consistent mass and recovery operator.
/// Err(det J) when the element is inverted or degenerate at a Gauss point.
pub fn matrices(x: &[[f64; 3]; 8], mat: &Material) -> Result<HexMatrices, f64> {
    let (j0_inv, det_j0) = jacobian(x, [0.0; 3]);
    if det_j0.is_nan() || det_j0 <= 0.0 {
        return Err(det_j0);
    }
    let d = d_mat(mat);
    let mut kuu = Mat24::zeros();
    let mut kau = Mat9x24::zeros();
    let mut kaa = Mat9::zeros();
    let mut m = Mat24::zeros();
    for xi in gauss_points() {
        let (b, g, det) = b_and_g(x, xi, &j0_inv, det_j0);
        if det.is_nan() || det <= 0.0 {
            return Err(det);
        }
        let db = d * b * det;
        kuu += b.transpose() * db;
        kau += g.transpose() * db;
        kaa += g.transpose() * d * g * det;
        let n = shape(xi);
        let w = mat.density_kgm3 * det;
        for a in 0..8 {
            for c in 0..8 {
                let v = w * n[a] * n[c];
                for i in 0..3 {
                    m[(3 * a + i, 3 * c + i)] += v;
                }
            }
        }
    }
    let kaa_inv = kaa.try_inverse().ok_or(det_j0)?;
    let recover = -(kaa_inv * kau);
    let k = kuu + kau.transpose() * recover;
    // Symmetrize away round-off so the assembled matrix is exactly symmetric.
    let k = (k + k.transpose()) * 0.5;
    Ok(HexMatrices { k, m, recover })
}

/// Nodal stress operator: row `6·a + c` gives stress component c (σxx, σyy, σzz, τxy,
/// τyz, τzx) at element node a for element displacements u (24, node-major), including
/// the condensed bubble modes. Computed once per element, applied to many modes.
pub fn stress_operator(x: &[[f64; 3]; 8], mat: &Material) -> Option<SMatrix<f64, 48, 24>> {
    let hm = matrices(x, mat).ok()?;
    let (j0_inv, det_j0) = jacobian(x, [0.0; 3]);
    let d = d_mat(mat);
    let mut s = SMatrix::<f64, 48, 24>::zeros();
    for (a, xi) in NODE_XI.iter().enumerate() {
        let (b, g, _) = b_and_g(x, *xi, &j0_inv, det_j0);
        let sa = d * (b + g * hm.recover);
        s.fixed_view_mut::<6, 24>(6 * a, 0).copy_from(&sa);
    }
    Some(s)
}
