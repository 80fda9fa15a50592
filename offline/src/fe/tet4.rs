//! 4-node (linear) tetrahedron: constant strain.
//!
//! Exact for constant strain (it passes the patch test) but far too stiff in bending: a
//! beam meshed a few tets thick comes out tens of percent too stiff. It is accepted so
//! that imported meshes made of it can be checked, with a warning ([`STIFF_WARNING`]);
//! mesh with 10-node tets ([`super::tet10`]) for results.
//!
//! Natural coordinates (ξ, η, ζ) = (L2, L3, L4), L1 = 1 − ξ − η − ζ; node order of Nastran
//! CTETRA / Abaqus C3D4: node 4 on the side of face 1-2-3 from which 1-2-3 turn
//! counter-clockwise (positive volume).

/// Why 4-node tets should not be trusted, for importers to pass on.
pub const STIFF_WARNING: &str = "4-node tetrahedra are constant-strain elements and too stiff in bending \
     (frequencies and stiffness come out high, stresses low); remesh with 10-node tetrahedra";

pub const N: usize = 4;

pub const NODE_XI: [[f64; 3]; N] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// Shape functions and their derivatives dN_a/dξ_i.
pub fn shape(xi: [f64; 3]) -> ([f64; N], [[f64; 3]; N]) {
    let n = [1.0 - xi[0] - xi[1] - xi[2], xi[0], xi[1], xi[2]];
    let d = [
        [-1.0, -1.0, -1.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    (n, d)
}
