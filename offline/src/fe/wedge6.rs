//! 6-node wedge (pentahedron, triangular prism): linear triangle × linear through the
//! thickness, as meshers put in extruded layers and as transitions between hex and tet
//! regions. Fully integrated, so like a plain 8-node brick it is stiff in bending across
//! the triangle; it passes the constant-strain patch test.
//!
//! Natural coordinates: (ξ, η) area coordinates of the triangle (L1 = 1 − ξ − η), ζ ∈ [−1, 1].
//! Node order of Nastran CPENTA / Abaqus C3D6: triangle 1-2-3 at ζ = −1, then 4-5-6 above
//! 1-2-3 at ζ = +1; 1-2-3 turn counter-clockwise seen from the 4-5-6 side. Stiffness and
//! mass with 3 triangle points × 2 Gauss points (degree 2 × degree 3: exact for the mass of
//! straight-sided prisms).

pub const N: usize = 6;

pub const NODE_XI: [[f64; 3]; N] = [
    [0.0, 0.0, -1.0],
    [1.0, 0.0, -1.0],
    [0.0, 1.0, -1.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
];

/// Shape functions and their derivatives dN_a/dξ_i.
pub fn shape(xi: [f64; 3]) -> ([f64; N], [[f64; 3]; N]) {
    let l = [1.0 - xi[0] - xi[1], xi[0], xi[1]];
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    let mut n = [0.0; N];
    let mut d = [[0.0; 3]; N];
    for (h, z) in [(0usize, -1.0f64), (3, 1.0)] {
        let f = 0.5 * (1.0 + z * xi[2]);
        for i in 0..3 {
            n[h + i] = l[i] * f;
            d[h + i] = [dl[i][0] * f, dl[i][1] * f, l[i] * 0.5 * z];
        }
    }
    (n, d)
}
