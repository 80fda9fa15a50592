//! From a meshed component to a [`Superelement`]: assemble, reduce to the interface nodes,
//! orthogonalize, and recover a nodal stress shape for every orthogonalized mode.

use super::{CbError, orthogonalize, reduce};
use crate::eigen::lanczos::LanczosOptions;
use crate::fe::assembly::assemble;
use crate::fe::mass_props::mass_properties;
use crate::fe::mesh::{Mesh, MeshError};
use crate::fe::stress::nodal_stress;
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

/// Nodes on the outer surface: nodes of hexahedron faces that belong to one element only,
/// plus every beam node (a beam's reported fibre is on its surface).
pub fn surface_nodes(mesh: &Mesh) -> Vec<usize> {
    const FACES: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    let mut count: HashMap<[usize; 4], u32> = HashMap::new();
    for h in &mesh.hexes {
        for f in FACES {
            let mut key = f.map(|i| h.nodes[i]);
            key.sort_unstable();
            *count.entry(key).or_insert(0) += 1;
        }
    }
    let mut on = vec![false; mesh.nodes_m.len()];
    for (key, c) in count {
        if c == 1 {
            key.iter().for_each(|&a| on[a] = true);
        }
    }
    for b in &mesh.beams {
        b.nodes.iter().for_each(|&a| on[a] = true);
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
    let stress_shapes = if opts.stress {
        let n = asm.dofs.n_dof();
        let fields = cb.expand(&orth.t);
        let cols: Vec<&[f64]> = fields.chunks(n).collect();
        nodal_stress(&c.mesh, &asm.dofs, &cols)
    } else {
        Vec::new()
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
        surface_nodes: surface_nodes(&c.mesh),
        mass_kg: mp.mass_kg,
        cg_m: mp.cg_m,
        inertia_kgm2: mp.inertia_kgm2,
    })
}
