//! A reduced flexible component (superelement): what Craig-Bampton reduction of an FE
//! component hands to the vehicle assembly and to stress recovery.
//!
//! Coordinates of the Craig-Bampton form are `[u_b; q]`: 6 physical DOFs per boundary
//! (interface) node, in the order ux, uy, uz, rx, ry, rz (m, rad), followed by the
//! fixed-interface modal coordinates. Orthogonalization (seed eqs. 2.17–2.18) gives the
//! eigenvector basis `T` with `x_cb = T · η`, `Tᵀ M_cb T = I`, `Tᵀ K_cb T = diag(ω²)`;
//! `η` are the component's orthogonalized modal coordinates that logs and stress recovery use.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// A boundary (interface) node of a superelement: where it attaches to the rest of the car.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BoundaryNode {
    /// Name of the hard point it represents (e.g. "lca_front_bushing").
    pub name: String,
    /// Position in the component frame (m).
    pub position_m: [f64; 3],
}

/// A Craig-Bampton reduced component, orthogonalized.
#[derive(Clone, Debug)]
pub struct Superelement {
    pub name: String,
    pub boundary: Vec<BoundaryNode>,
    /// Number of fixed-interface normal modes kept.
    pub n_interior_modes: usize,
    /// Craig-Bampton mass and stiffness, `(6·n_b + n_q)` square (kg, N/m, consistent units).
    pub m_cb: DMatrix<f64>,
    pub k_cb: DMatrix<f64>,
    /// Orthogonalization basis `T` (columns = orthogonalized modes, ascending frequency,
    /// rigid-body modes first), mass-normalized: `Tᵀ M_cb T = I`.
    pub t_orth: DMatrix<f64>,
    /// Frequencies of the orthogonalized modes (Hz), rigid ones ≈ 0.
    pub orth_hz: Vec<f64>,
    /// Number of rigid-body modes among the orthogonalized modes.
    pub rigid_modes: usize,
    /// FE node coordinates (m), for stress output; may be empty for imported matrices.
    pub nodes_m: Vec<[f64; 3]>,
    /// Independent DOFs of the full FE model it was reduced from (3 per solid node, 6 per
    /// beam node or spider master, spider slaves eliminated); 0 when unknown.
    pub fe_dof: usize,
    /// Nodal stress shape of each orthogonalized mode: `stress_shapes[mode][node]` is the
    /// stress tensor (σxx, σyy, σzz, τxy, τyz, τzx) in Pa per unit modal coordinate.
    /// Empty when the component has no stress data.
    pub stress_shapes: Vec<Vec<[f64; 6]>>,
    /// Nodes of shell elements, ascending; at these `stress_shapes` is the top surface
    /// (+t/2 along the shell normal) and `stress_shapes_bottom` the bottom one.
    pub shell_nodes: Vec<usize>,
    /// Bottom-surface stress shape of each orthogonalized mode at each shell node,
    /// `stress_shapes_bottom[mode][k]` at node `shell_nodes[k]`; empty with `stress_shapes`.
    pub stress_shapes_bottom: Vec<Vec<[f64; 6]>>,
    /// Surface node indices (critical-plane fatigue is evaluated there); empty = all nodes.
    pub surface_nodes: Vec<usize>,
    /// Element connectivity for pictures of the component (indices into `nodes_m`): 8-node
    /// hexahedra in VTK/CHEXA order and 2-node beams; empty for imported matrices.
    pub hex8: Vec<[usize; 8]>,
    pub beam2: Vec<[usize; 2]>,
    /// The outer surface of its tetrahedra and wedges as triangles (pictures only).
    pub tri3: Vec<[usize; 3]>,
    /// Mass (kg), centre of gravity (m) and inertia about the CG (kg·m²) of the component.
    pub mass_kg: f64,
    pub cg_m: [f64; 3],
    pub inertia_kgm2: [[f64; 3]; 3],
}

impl Superelement {
    /// How far the reduced matrices are from the Craig-Bampton identities: the largest
    /// |M_qq − I| entry and the largest |K_bq| entry relative to the largest diagonal of
    /// K_cb (both 0 in exact arithmetic).
    pub fn cb_residuals(&self) -> (f64, f64) {
        let nb = 6 * self.boundary.len();
        let nq = self.n_interior_modes;
        let kscale = self.k_cb.diagonal().max();
        let (mut worst_m, mut worst_k) = (0.0_f64, 0.0_f64);
        for i in 0..nq {
            for j in 0..nq {
                let e = if i == j { 1.0 } else { 0.0 };
                worst_m = worst_m.max((self.m_cb[(nb + i, nb + j)] - e).abs());
            }
            for b in 0..nb {
                worst_k = worst_k.max(self.k_cb[(b, nb + i)].abs() / kscale);
            }
        }
        (worst_m, worst_k)
    }
}
