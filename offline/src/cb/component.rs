//! From a meshed component to a [`Superelement`]: assemble, reduce to the interface nodes,
//! orthogonalize, and recover a nodal stress shape for every orthogonalized mode.

use super::{CbError, orthogonalize, reduce};
use crate::eigen::lanczos::LanczosOptions;
use crate::fe::assembly::assemble;
use crate::fe::mass_props::mass_properties;
use crate::fe::mesh::{Mesh, MeshError};
use crate::fe::stress::nodal_surface_stress;
use crate::superelement::{BoundaryNode, Superelement};
use std::collections::HashMap;
use thiserror::Error;

/// Why a component could not be reduced.
#[derive(Debug, Error)]
pub enum ComponentError {
    #[error("mesh: {0}")]
    Mesh(#[from] MeshError),
    #[error(
        "boundary node {name:?} (node {node}) is not a 6-DOF independent node (make it a spider master or a beam node)"
    )]
    BoundaryNode { name: String, node: usize },
    #[error("Craig-Bampton: {0}")]
    Cb(#[from] CbError),
}

/// A meshed component and its named interface nodes.
#[derive(Clone, Debug)]
pub struct Component {
    pub name: String,
    pub mesh: Mesh,
    /// (hard-point name, node index); each must be a 6-DOF node.
    pub boundary: Vec<(String, usize)>,
}

impl Component {
    /// The mesh node of a named boundary node.
    pub fn node_of_boundary(&self, name: &str) -> Option<usize> {
        self.boundary.iter().find(|b| b.0 == name).map(|b| b.1)
    }
}

/// Options of [`reduce_component`].
#[derive(Clone, Copy, Debug)]
pub struct ReduceOptions {
    pub n_modes: usize,
    /// Recover nodal stress shapes for every orthogonalized mode.
    pub stress: bool,
    pub lanczos: LanczosOptions,
}

impl Default for ReduceOptions {
    fn default() -> Self {
        ReduceOptions {
            n_modes: 20,
            stress: true,
            lanczos: LanczosOptions::default(),
        }
    }
}

/// Faces of 8-node hexahedra (VTK/CHEXA order) that belong to one element only: the
/// outer surface, each face with its nodes counter-clockwise seen from outside (for a
/// hexahedron with positive Jacobian), in element order.
pub fn boundary_faces(hexes: &[[usize; 8]]) -> Vec<[usize; 4]> {
    const FACES: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    let mut count: HashMap<[usize; 4], u32> = HashMap::new();
    for h in hexes {
        for f in FACES {
            let mut key = f.map(|i| h[i]);
            key.sort_unstable();
            *count.entry(key).or_insert(0) += 1;
        }
    }
    let mut out = Vec::new();
    for h in hexes {
        for f in FACES {
            let face = f.map(|i| h[i]);
            let mut key = face;
            key.sort_unstable();
            if count.get(&key) == Some(&1) {
                out.push(face);
            }
        }
    }
    out
}

/// The outer surface of the tetrahedra and wedges as triangles: faces (told by their
/// corner nodes) that belong to one element only. A 10-node tetrahedron's face is drawn as
/// its four sub-triangles through the mid-edge nodes (so every surface node is a vertex),
/// a wedge's quadrilateral face as two triangles. Each triangle counter-clockwise seen
/// from outside for elements of positive volume; in element order.
pub fn solid_surface_triangles(mesh: &Mesh) -> Vec<[usize; 3]> {
    use crate::fe::SolidKind;
    // Faces per kind: corner indices (outward for a positive volume), and for the tet10
    // the mid-edge node index of each face edge (a-b, b-c, c-a).
    const TET_FACES: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
    const WEDGE_TRIS: [[usize; 3]; 2] = [[0, 2, 1], [3, 4, 5]];
    const WEDGE_QUADS: [[usize; 4]; 3] = [[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]];
    let mid = |a: usize, b: usize| -> usize {
        let e = crate::fe::tet10::EDGES
            .iter()
            .position(|e| (e[0] == a && e[1] == b) || (e[0] == b && e[1] == a))
            .expect("every tet face edge is an element edge");
        4 + e
    };
    let faces_of = |kind: SolidKind| -> Vec<Vec<usize>> {
        match kind {
            SolidKind::Tet4 | SolidKind::Tet10 => TET_FACES.iter().map(|f| f.to_vec()).collect(),
            SolidKind::Wedge6 => WEDGE_TRIS
                .iter()
                .map(|f| f.to_vec())
                .chain(WEDGE_QUADS.iter().map(|f| f.to_vec()))
                .collect(),
        }
    };
    let key = |nodes: &[usize], f: &[usize]| -> Vec<usize> {
        let mut k: Vec<usize> = f.iter().map(|&i| nodes[i]).collect();
        k.sort_unstable();
        k
    };
    let mut count: HashMap<Vec<usize>, u32> = HashMap::new();
    for e in &mesh.solids {
        for f in faces_of(e.kind) {
            *count.entry(key(e.nodes(), &f)).or_insert(0) += 1;
        }
    }
    let mut out = Vec::new();
    for e in &mesh.solids {
        let n = e.nodes();
        for f in faces_of(e.kind) {
            if count.get(&key(n, &f)) != Some(&1) {
                continue;
            }
            match (e.kind, f.len()) {
                (SolidKind::Tet10, _) => {
                    let (a, b, c) = (f[0], f[1], f[2]);
                    let (ab, bc, ca) = (n[mid(a, b)], n[mid(b, c)], n[mid(c, a)]);
                    out.extend([[n[a], ab, ca], [ab, n[b], bc], [ca, bc, n[c]], [ab, bc, ca]]);
                }
                (_, 3) => out.push([n[f[0]], n[f[1]], n[f[2]]]),
                _ => out.extend([[n[f[0]], n[f[1]], n[f[2]]], [n[f[0]], n[f[2]], n[f[3]]]]),
            }
        }
    }
    out
}

/// Nodes on the outer surface: nodes of hexahedron, tetrahedron and wedge faces that
/// belong to one element only (a 10-node tet's mid-edge nodes included), plus every beam
/// node (a beam's reported fibre is on its surface).
pub fn surface_nodes(mesh: &Mesh) -> Vec<usize> {
    let hexes: Vec<[usize; 8]> = mesh.hexes.iter().map(|h| h.nodes).collect();
    let mut on = vec![false; mesh.nodes_m.len()];
    for f in boundary_faces(&hexes) {
        f.iter().for_each(|&a| on[a] = true);
    }
    for t in solid_surface_triangles(mesh) {
        t.iter().for_each(|&a| on[a] = true);
    }
    for b in &mesh.beams {
        b.nodes.iter().for_each(|&a| on[a] = true);
    }
    // A shell is all surface.
    for e in &mesh.shells {
        e.nodes().iter().for_each(|&a| on[a] = true);
    }
    (0..on.len()).filter(|&a| on[a]).collect()
}

/// Reduces a component to a superelement (Craig-Bampton, orthogonalized, stress shapes).
pub fn reduce_component(
    c: &Component,
    opts: &ReduceOptions,
) -> Result<Superelement, ComponentError> {
    let asm = assemble(&c.mesh)?;
    let mut bdofs = Vec::with_capacity(6 * c.boundary.len());
    for (name, node) in &c.boundary {
        let d = (*node < c.mesh.nodes_m.len())
            .then(|| asm.dofs.node6(*node))
            .flatten()
            .ok_or_else(|| ComponentError::BoundaryNode {
                name: name.clone(),
                node: *node,
            })?;
        bdofs.extend(d);
    }
    let cb = reduce(&asm.k, &asm.m, &bdofs, opts.n_modes, &opts.lanczos)?;
    let orth = orthogonalize(&cb.m_cb, &cb.k_cb, cb.fixed_lambda.first().copied())?;
    let mp = mass_properties(&asm, &c.mesh.nodes_m);
    let shell_nodes = c.mesh.shell_nodes();
    let (stress_shapes, stress_shapes_bottom) = if opts.stress {
        let n = asm.dofs.n_dof();
        let fields = cb.expand(&orth.t);
        let cols: Vec<&[f64]> = fields.chunks(n).collect();
        nodal_surface_stress(&c.mesh, &asm.dofs, &cols)
            .into_iter()
            .map(|mode| {
                let bottom = shell_nodes.iter().map(|&a| mode[a][1]).collect();
                (mode.into_iter().map(|[top, _]| top).collect(), bottom)
            })
            .unzip()
    } else {
        (Vec::new(), Vec::new())
    };
    Ok(Superelement {
        name: c.name.clone(),
        boundary: c
            .boundary
            .iter()
            .map(|(name, node)| BoundaryNode {
                name: name.clone(),
                position_m: c.mesh.nodes_m[*node],
            })
            .collect(),
        n_interior_modes: cb.n_modes(),
        orth_hz: orth.hz(),
        rigid_modes: orth.rigid_modes,
        m_cb: cb.m_cb,
        k_cb: cb.k_cb,
        t_orth: orth.t,
        nodes_m: c.mesh.nodes_m.clone(),
        fe_dof: asm.dofs.n_dof(),
        stress_shapes,
        shell_nodes,
        stress_shapes_bottom,
        surface_nodes: surface_nodes(&c.mesh),
        hex8: c.mesh.hexes.iter().map(|h| h.nodes).collect(),
        tri3: solid_surface_triangles(&c.mesh),
        beam2: c.mesh.beams.iter().map(|b| b.nodes).collect(),
        mass_kg: mp.mass_kg,
        cg_m: mp.cg_m,
        inertia_kgm2: mp.inertia_kgm2,
    })
}

#[cfg(test)]
mod surface_tests {
    use super::*;
    use crate::fe::Material;
    use crate::fe::mesh::add_block;

    /// Nodes of an `a×b×c` block of hexahedra that lie on its outside: all nodes minus the
    /// interior `(a−1)(b−1)(c−1)`.
    fn closed_form(n: [usize; 3]) -> usize {
        let all = (n[0] + 1) * (n[1] + 1) * (n[2] + 1);
        let inner = n.iter().map(|&k| k.saturating_sub(1)).product::<usize>();
        all - inner
    }

    #[test]
    fn surface_of_a_box_matches_the_closed_form() {
        for n in [[1, 1, 1], [2, 3, 4], [5, 1, 3], [4, 4, 4], [7, 2, 5]] {
            let mut mesh = Mesh::default();
            add_block(&mut mesh, n, [0.0; 3], [1.0, 0.5, 0.25], Material::STEEL);
            let s = surface_nodes(&mesh);
            assert_eq!(s.len(), closed_form(n), "{n:?}");
            // Faces: 2(ab + bc + ca), each on the box's outside.
            let hexes: Vec<[usize; 8]> = mesh.hexes.iter().map(|h| h.nodes).collect();
            let faces = boundary_faces(&hexes);
            assert_eq!(faces.len(), 2 * (n[0] * n[1] + n[1] * n[2] + n[2] * n[0]));
            let size = [1.0, 0.5, 0.25];
            for f in &faces {
                let p = f.map(|a| mesh.nodes_m[a]);
                let on_side = (0..3).any(|ax| {
                    p.iter().all(|q| q[ax].abs() < 1e-12)
                        || p.iter().all(|q| (q[ax] - size[ax]).abs() < 1e-12)
                });
                assert!(on_side, "{p:?}");
                // Counter-clockwise seen from outside: the normal points away from the centre.
                let (a, b) = (
                    [0, 1, 2].map(|i| p[1][i] - p[0][i]),
                    [0, 1, 2].map(|i| p[3][i] - p[0][i]),
                );
                let nrm = [
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ];
                let out: f64 = (0..3).map(|i| nrm[i] * (p[0][i] - 0.5 * size[i])).sum();
                assert!(out > 0.0, "{p:?}");
            }
            // Every interior node (all indices strictly inside) is left out.
            for &k in &s {
                let q = mesh.nodes_m[k];
                assert!((0..3).any(|ax| q[ax].abs() < 1e-12 || (q[ax] - size[ax]).abs() < 1e-12));
            }
        }
    }
}
