//! DOF numbering with rigid spiders eliminated, and sparse assembly of K and M.
//!
//! RBE2 spiders are applied by master–slave elimination: each slave DOF is written as a
//! linear combination of its master's 6 DOFs (u_s = u_m + θ_m × r, θ_s = θ_m), so element
//! matrices are assembled straight into the independent DOFs (K_r = Tᵀ K T without forming
//! T). This keeps K positive semi-definite and adds no Lagrange multipliers.

use super::mesh::{Mesh, MeshError};
use super::sparse::{Csc, from_triplets};
use super::{beam, hex8};
use faer::sparse::Triplet;
use rayon::prelude::*;

/// Maps each node component (ux..rz) to independent (reduced) DOFs.
#[derive(Clone, Debug)]
pub struct DofMap {
    /// DOFs per node: 0 (unused), 3 (solid node) or 6 (beam node / spider master).
    pub node_ndof: Vec<u8>,
    /// First independent DOF of a node that is not a slave (None for slaves, unused nodes).
    pub node_first: Vec<Option<usize>>,
    n_dof: usize,
    exp_start: Vec<usize>,
    exp: Vec<(usize, f64)>,
}

impl DofMap {
    pub fn new(mesh: &Mesh) -> Result<Self, MeshError> {
        mesh.validate()?;
        let nn = mesh.nodes_m.len();
        let mut ndof = vec![0u8; nn];
        for h in &mesh.hexes {
            for &a in &h.nodes {
                ndof[a] = ndof[a].max(3);
            }
        }
        for b in &mesh.beams {
            for &a in &b.nodes {
                ndof[a] = 6;
            }
        }
        let mut master_of: Vec<Option<usize>> = vec![None; nn];
        for (s, sp) in mesh.spiders.iter().enumerate() {
            ndof[sp.master] = 6;
            for &sl in &sp.slaves {
                if sl == sp.master {
                    return Err(MeshError::BadSpider {
                        spider: s,
                        what: format!("master {} listed as its own slave", sl),
                    });
                }
                if master_of[sl].is_some() {
                    return Err(MeshError::BadSpider {
                        spider: s,
                        what: format!("node {sl} is a slave of two spiders"),
                    });
                }
                master_of[sl] = Some(sp.master);
            }
        }
        for (s, sp) in mesh.spiders.iter().enumerate() {
            if master_of[sp.master].is_some() {
                return Err(MeshError::BadSpider {
                    spider: s,
                    what: format!("master {} is itself a slave (chained spiders)", sp.master),
                });
            }
        }
        let mut node_first = vec![None; nn];
        let mut n_dof = 0;
        for a in 0..nn {
            if master_of[a].is_none() && ndof[a] > 0 {
                node_first[a] = Some(n_dof);
                n_dof += ndof[a] as usize;
            }
        }
        let mut exp_start = Vec::with_capacity(6 * nn + 1);
        let mut exp = Vec::with_capacity(6 * nn);
        for a in 0..nn {
            for c in 0..6 {
                exp_start.push(exp.len());
                if (c as u8) >= ndof[a] {
                    continue;
                }
                if let Some(f) = node_first[a] {
                    exp.push((f + c, 1.0));
                } else if let Some(m) = master_of[a] {
                    let fm = node_first[m].expect("master is independent");
                    let r = [
                        mesh.nodes_m[a][0] - mesh.nodes_m[m][0],
                        mesh.nodes_m[a][1] - mesh.nodes_m[m][1],
                        mesh.nodes_m[a][2] - mesh.nodes_m[m][2],
                    ];
                    match c {
                        // u_s = u_m + θ × r
                        0 => exp.extend([(fm, 1.0), (fm + 4, r[2]), (fm + 5, -r[1])]),
                        1 => exp.extend([(fm + 1, 1.0), (fm + 5, r[0]), (fm + 3, -r[2])]),
                        2 => exp.extend([(fm + 2, 1.0), (fm + 3, r[1]), (fm + 4, -r[0])]),
                        _ => exp.push((fm + c, 1.0)),
                    }
                }
            }
        }
        exp_start.push(exp.len());
        Ok(DofMap {
            node_ndof: ndof,
            node_first,
            n_dof,
            exp_start,
            exp,
        })
    }

    /// Number of independent DOFs.
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }

    /// Independent DOFs a node component depends on, with coefficients.
    pub fn expansion(&self, node: usize, comp: usize) -> &[(usize, f64)] {
        let k = 6 * node + comp;
        &self.exp[self.exp_start[k]..self.exp_start[k + 1]]
    }

    /// The 6 independent DOF indices of a node that has 6 DOFs and is not a slave.
    pub fn node6(&self, node: usize) -> Option<[usize; 6]> {
        let f = self.node_first[node]?;
        (self.node_ndof[node] == 6).then(|| std::array::from_fn(|i| f + i))
    }

    /// Physical displacement (ux, uy, uz, rx, ry, rz) of a node from independent DOFs `x`.
    pub fn node_displacement(&self, node: usize, x: &[f64]) -> [f64; 6] {
        std::array::from_fn(|c| self.expansion(node, c).iter().map(|&(i, w)| w * x[i]).sum())
    }
}

/// Assembled stiffness and mass over the independent DOFs.
#[derive(Debug)]
pub struct Assembled {
    pub dofs: DofMap,
    pub k: Csc,
    pub m: Csc,
}

fn scatter(
    dofs: &DofMap,
    nodes: &[usize],
    per_node: usize,
    ke: &[f64],
    me: &[f64],
    tk: &mut Vec<Triplet<usize, usize, f64>>,
    tm: &mut Vec<Triplet<usize, usize, f64>>,
) {
    let n = nodes.len() * per_node;
    let loc: Vec<&[(usize, f64)]> = (0..n)
        .map(|l| dofs.expansion(nodes[l / per_node], l % per_node))
        .collect();
    for i in 0..n {
        for j in 0..n {
            let (kv, mv) = (ke[i * n + j], me[i * n + j]);
            if kv == 0.0 && mv == 0.0 {
                continue;
            }
            for &(a, wa) in loc[i] {
                for &(b, wb) in loc[j] {
                    let w = wa * wb;
                    if kv != 0.0 {
                        tk.push(Triplet::new(a, b, w * kv));
                    }
                    if mv != 0.0 {
                        tm.push(Triplet::new(a, b, w * mv));
                    }
                }
            }
        }
    }
}

type Trip = Vec<Triplet<usize, usize, f64>>;

/// Assembles K and M of the whole mesh (elements in parallel, deterministic order).
pub fn assemble(mesh: &Mesh) -> Result<Assembled, MeshError> {
    let dofs = DofMap::new(mesh)?;
    let n = dofs.n_dof();
    const CHUNK: usize = 256;
    let hex_parts: Vec<Result<(Trip, Trip), MeshError>> = mesh
        .hexes
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(ci, chunk)| {
            let (mut tk, mut tm) = (Vec::new(), Vec::new());
            for (k, h) in chunk.iter().enumerate() {
                let x: [[f64; 3]; 8] = std::array::from_fn(|a| mesh.nodes_m[h.nodes[a]]);
                let em =
                    hex8::matrices(&x, &h.material).map_err(|det_j| MeshError::BadJacobian {
                        elem: ci * CHUNK + k,
                        det_j,
                    })?;
                scatter(
                    &dofs,
                    &h.nodes,
                    3,
                    em.k.transpose().as_slice(),
                    em.m.transpose().as_slice(),
                    &mut tk,
                    &mut tm,
                );
            }
            Ok((tk, tm))
        })
        .collect();
    let (mut tk, mut tm): (Trip, Trip) = (Vec::new(), Vec::new());
    for p in hex_parts {
        let (a, b) = p?;
        tk.extend(a);
        tm.extend(b);
    }
    for (e, b) in mesh.beams.iter().enumerate() {
        let (ke, me) = beam::matrices(
            mesh.nodes_m[b.nodes[0]],
            mesh.nodes_m[b.nodes[1]],
            b.orientation,
            &b.section,
            &b.material,
        )
        .map_err(|what| MeshError::BadBeam { elem: e, what })?;
        scatter(
            &dofs,
            &b.nodes,
            6,
            ke.transpose().as_slice(),
            me.transpose().as_slice(),
            &mut tk,
            &mut tm,
        );
    }
    let k = from_triplets(n, n, &tk);
    drop(tk);
    let m = from_triplets(n, n, &tm);
    Ok(Assembled { dofs, k, m })
}
