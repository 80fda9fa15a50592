//! Mass, centre of gravity and inertia of an assembled component, from its mass matrix.
//!
//! The 6 rigid-body fields (3 translations, 3 rotations about the origin) are projected on
//! M: Φᵀ M Φ is the rigid-body mass matrix, whose blocks are m·I, m·[c]× and the inertia
//! about the origin. This is what a multibody code sees of the component, and it is exact
//! for the consistent mass of straight-edged elements.

use super::assembly::Assembled;
use super::sparse::quad;

/// Rigid-body properties (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub cg_m: [f64; 3],
    /// Inertia tensor about the CG in the global axes (kg·m²).
    pub inertia_kgm2: [[f64; 3]; 3],
}

/// Rigid-body fields over the independent DOFs: columns tx, ty, tz, rx, ry, rz (about the
/// origin). `nodes_m` are the mesh node coordinates.
pub fn rigid_fields(asm: &Assembled, nodes_m: &[[f64; 3]]) -> [Vec<f64>; 6] {
    let n = asm.dofs.n_dof();
    let mut f: [Vec<f64>; 6] = std::array::from_fn(|_| vec![0.0; n]);
    // Per independent component (RBE3 patch nodes may have some of theirs eliminated;
    // the eliminated ones follow exactly, since an RBE3 reproduces rigid motion).
    for (a, p) in nodes_m.iter().enumerate() {
        let nd = asm.dofs.node_ndof[a] as usize;
        for k in 0..3 {
            // e_k × x
            let mut e = [0.0; 3];
            e[k] = 1.0;
            let r = [
                e[1] * p[2] - e[2] * p[1],
                e[2] * p[0] - e[0] * p[2],
                e[0] * p[1] - e[1] * p[0],
            ];
            for c in 0..nd.min(3) {
                if let Some(d) = asm.dofs.dof(a, c) {
                    f[k][d] = if c == k { 1.0 } else { 0.0 };
                    f[3 + k][d] = r[c];
                }
            }
            if nd == 6
                && let Some(d) = asm.dofs.dof(a, 3 + k)
            {
                f[3 + k][d] = 1.0;
            }
        }
    }
    f
}

/// Mass properties from the assembled mass matrix.
pub fn mass_properties(asm: &Assembled, nodes_m: &[[f64; 3]]) -> MassProperties {
    let f = rigid_fields(asm, nodes_m);
    let mut mr = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in i..6 {
            mr[i][j] = quad(&asm.m, &f[i], &f[j]);
            mr[j][i] = mr[i][j];
        }
    }
    let m = (mr[0][0] + mr[1][1] + mr[2][2]) / 3.0;
    let c = if m > 0.0 {
        [mr[1][5] / m, mr[2][3] / m, mr[0][4] / m]
    } else {
        [0.0; 3]
    };
    let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    let mut inertia = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let shift = m * (if i == j { c2 } else { 0.0 } - c[i] * c[j]);
            inertia[i][j] = mr[3 + i][3 + j] - shift;
        }
    }
    MassProperties {
        mass_kg: m,
        cg_m: c,
        inertia_kgm2: inertia,
    }
}
