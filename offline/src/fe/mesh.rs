//! The mesh: nodes, elements and rigid spiders, as the component generators build them.

use super::Material;
use super::beam::BeamSection;
use thiserror::Error;

/// Why a mesh cannot be assembled.
#[derive(Debug, Error)]
pub enum MeshError {
    #[error("node {node}: coordinate is not finite")]
    BadNode { node: usize },
    #[error("{kind} element {elem}: node index {node} out of range (mesh has {n_nodes} nodes)")]
    NodeOutOfRange {
        kind: &'static str,
        elem: usize,
        node: usize,
        n_nodes: usize,
    },
    #[error(
        "hex element {elem}: non-positive Jacobian determinant {det_j} (inverted or degenerate)"
    )]
    BadJacobian { elem: usize, det_j: f64 },
    #[error("beam element {elem}: {what}")]
    BadBeam { elem: usize, what: String },
    #[error("spider {spider}: {what}")]
    BadSpider { spider: usize, what: String },
    #[error("material: {0}")]
    BadMaterial(String),
    #[error("point mass {index} on node {node}: {what}")]
    BadPointMass {
        index: usize,
        node: usize,
        what: String,
    },
}

/// 8-node hexahedron; node order as in Nastran CHEXA / VTK: bottom face (ζ = −1)
/// counter-clockwise seen from +ζ, then the top face in the same order.
#[derive(Clone, Copy, Debug)]
pub struct Hex8 {
    pub nodes: [usize; 8],
    pub material: Material,
}

/// 2-node 3D Timoshenko beam. `orientation` is any vector in the local x–y plane (not
/// parallel to the axis), as a Nastran CBAR/CBEAM orientation vector.
#[derive(Clone, Copy, Debug)]
pub struct Beam {
    pub nodes: [usize; 2],
    pub section: BeamSection,
    pub material: Material,
    pub orientation: [f64; 3],
}

/// RBE2-like rigid spider: the slaves' translations (and rotations, where they have
/// them) follow the master node rigidly. The master keeps 6 independent DOFs.
#[derive(Clone, Debug)]
pub struct Rbe2 {
    pub master: usize,
    pub slaves: Vec<usize>,
}

/// Non-structural mass lumped at a node (Nastran CONM2): trim, powertrain, occupants,
/// a wheel end. `inertia_kgm2` is its own rotary inertia about the node (needs a 6-DOF
/// node unless zero). It adds mass, not stiffness, and carries no stress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMass {
    pub node: usize,
    pub mass_kg: f64,
    pub inertia_kgm2: [[f64; 3]; 3],
}

/// A complete FE mesh.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub nodes_m: Vec<[f64; 3]>,
    pub hexes: Vec<Hex8>,
    pub beams: Vec<Beam>,
    pub spiders: Vec<Rbe2>,
    pub point_masses: Vec<PointMass>,
}

impl Mesh {
    /// Adds a node and returns its index.
    pub fn add_node(&mut self, p: [f64; 3]) -> usize {
        self.nodes_m.push(p);
        self.nodes_m.len() - 1
    }

    /// Checks indices and finite coordinates (element geometry is checked at assembly).
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.nodes_m.len();
        for (i, p) in self.nodes_m.iter().enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(MeshError::BadNode { node: i });
            }
        }
        let check = |kind, elem, node: usize| {
            if node >= n {
                Err(MeshError::NodeOutOfRange {
                    kind,
                    elem,
                    node,
                    n_nodes: n,
                })
            } else {
                Ok(())
            }
        };
        for (e, h) in self.hexes.iter().enumerate() {
            h.material.validate()?;
            for &a in &h.nodes {
                check("hex", e, a)?;
            }
        }
        for (e, b) in self.beams.iter().enumerate() {
            b.material.validate()?;
            for &a in &b.nodes {
                check("beam", e, a)?;
            }
            b.section
                .validate()
                .map_err(|what| MeshError::BadBeam { elem: e, what })?;
        }
        for (s, sp) in self.spiders.iter().enumerate() {
            check("spider", s, sp.master)?;
            for &a in &sp.slaves {
                check("spider", s, a)?;
            }
            if sp.slaves.is_empty() {
                return Err(MeshError::BadSpider {
                    spider: s,
                    what: "no slave nodes".into(),
                });
            }
        }
        for (i, pm) in self.point_masses.iter().enumerate() {
            check("point mass", i, pm.node)?;
            let inertia_ok = pm.inertia_kgm2.iter().flatten().all(|v| v.is_finite())
                && (0..3).all(|a| {
                    pm.inertia_kgm2[a][a] >= 0.0
                        && (0..3).all(|b| pm.inertia_kgm2[a][b] == pm.inertia_kgm2[b][a])
                });
            if !(pm.mass_kg.is_finite() && pm.mass_kg >= 0.0 && inertia_ok) {
                return Err(MeshError::BadPointMass {
                    index: i,
                    node: pm.node,
                    what: format!(
                        "mass {} kg, inertia {:?} kg·m² (expected finite, mass >= 0, symmetric inertia with diagonal >= 0)",
                        pm.mass_kg, pm.inertia_kgm2
                    ),
                });
            }
        }
        Ok(())
    }
}

/// A structured block of `n[0]×n[1]×n[2]` hexahedra filling the box `origin + [0, size]`.
/// Returns the index of the first node; node (i, j, k) is `first + i + (n0+1)(j + (n1+1) k)`.
pub fn add_block(
    mesh: &mut Mesh,
    n: [usize; 3],
    origin: [f64; 3],
    size: [f64; 3],
    material: Material,
) -> usize {
    let first = mesh.nodes_m.len();
    let (nx, ny) = (n[0] + 1, n[1] + 1);
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                mesh.add_node([
                    origin[0] + size[0] * i as f64 / n[0] as f64,
                    origin[1] + size[1] * j as f64 / n[1] as f64,
                    origin[2] + size[2] * k as f64 / n[2] as f64,
                ]);
            }
        }
    }
    let id = |i: usize, j: usize, k: usize| first + i + nx * (j + ny * k);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                mesh.hexes.push(Hex8 {
                    nodes: [
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ],
                    material,
                });
            }
        }
    }
    first
}
