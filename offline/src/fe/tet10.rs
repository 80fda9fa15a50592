//! 10-node (quadratic) tetrahedron, straight or curved edges.
//!
//! Linear strain inside the element, so a mesh two or three elements through a section
//! bends and twists correctly; it is what a mesher produces for cast and forged parts.
//! Stiffness with the 4-point rule (degree 2: exact for B linear, i.e. straight edges and
//! mid-edge nodes at the middle), consistent mass with the 14-point degree-5 rule (N_a N_b
//! is degree 4). Both rules are in [`super::quadrature`].
//!
//! Natural coordinates (ξ, η, ζ) = (L2, L3, L4), L1 = 1 − ξ − η − ζ. Node order of Nastran
//! CTETRA and Abaqus C3D10 (the same): corners 1–4, then mid-edge nodes on 1-2, 2-3, 3-1,
//! 1-4, 2-4, 3-4.

pub const N: usize = 10;

/// The corner pairs of the mid-edge nodes 5..10 (0-based corner indices).
pub const EDGES: [[usize; 2]; 6] = [[0, 1], [1, 2], [2, 0], [0, 3], [1, 3], [2, 3]];

pub const NODE_XI: [[f64; 3]; N] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.5, 0.0, 0.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.0],
    [0.0, 0.0, 0.5],
    [0.5, 0.0, 0.5],
    [0.0, 0.5, 0.5],
];

/// dL_i/dξ_k of the four volume coordinates.
const DL: [[f64; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Shape functions and their derivatives dN_a/dξ_i.
pub fn shape(xi: [f64; 3]) -> ([f64; N], [[f64; 3]; N]) {
    let l = [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]];
    let mut n = [0.0; N];
    let mut d = [[0.0; 3]; N];
    for i in 0..4 {
        n[i] = l[i] * (2.0 * l[i] - 1.0);
        let dn_dl = 4.0 * l[i] - 1.0;
        for k in 0..3 {
            d[i][k] = dn_dl * DL[i][k];
        }
    }
    for (e, &[i, j]) in EDGES.iter().enumerate() {
        n[4 + e] = 4.0 * l[i] * l[j];
        for k in 0..3 {
            d[4 + e][k] = 4.0 * (DL[i][k] * l[j] + l[i] * DL[j][k]);
        }
    }
    (n, d)
}
