//! DOF numbering with rigid spiders eliminated, and sparse assembly of K and M.
//!
//! RBE2 spiders are applied by master–slave elimination: each slave DOF is written as a
//! linear combination of its master's 6 DOFs (u_s = u_m + θ_m × r, θ_s = θ_m), so element
//! matrices are assembled straight into the independent DOFs (K_r = Tᵀ K T without forming
//! T). This keeps K positive semi-definite and adds no Lagrange multipliers.

use super::mesh::{Mesh, MeshError};
use super::sparse::Csc;
use super::{beam, hex8, shell, solid};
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
        for e in &mesh.solids {
            for &a in e.nodes() {
                ndof[a] = ndof[a].max(3);
            }
        }
        for b in &mesh.beams {
            for &a in &b.nodes {
                ndof[a] = 6;
            }
        }
        for s in &mesh.shells {
            for &a in s.nodes() {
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
        for (i, pm) in mesh.point_masses.iter().enumerate() {
            let rotary = pm.inertia_kgm2.iter().flatten().any(|v| *v != 0.0);
            let what = match ndof[pm.node] {
                0 => Some("the node belongs to no element or spider"),
                3 if rotary => {
                    Some("rotary inertia needs a 6-DOF node (beam or shell node, or spider master)")
                }
                _ => None,
            };
            if let Some(what) = what {
                return Err(MeshError::BadPointMass {
                    index: i,
                    node: pm.node,
                    what: what.into(),
                });
            }
        }
        for (i, r) in mesh.rbe3_masses.iter().enumerate() {
            if let Some(&a) = r.nodes.iter().find(|&&a| ndof[a] == 0) {
                return Err(MeshError::BadRbe3 {
                    index: i,
                    what: format!("independent node {a} belongs to no element or spider"),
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

/// Independent DOFs an element touches (sorted, unique) and, per local DOF, its expansion.
fn element_dofs(dofs: &DofMap, nodes: &[usize], per_node: usize) -> Vec<usize> {
    let mut d: Vec<usize> = Vec::with_capacity(nodes.len() * per_node);
    for l in 0..nodes.len() * per_node {
        d.extend(
            dofs.expansion(nodes[l / per_node], l % per_node)
                .iter()
                .map(|e| e.0),
        );
    }
    d.sort_unstable();
    d.dedup();
    d
}

/// The sparsity pattern (CSC, rows sorted) of a set of element DOF lists.
fn pattern(n: usize, elems: &[Vec<usize>]) -> (Vec<usize>, Vec<usize>) {
    // DOF → elements incidence.
    let mut cnt = vec![0usize; n + 1];
    for e in elems {
        for &d in e {
            cnt[d + 1] += 1;
        }
    }
    for d in 0..n {
        cnt[d + 1] += cnt[d];
    }
    let mut inc = vec![0usize; cnt[n]];
    let mut fill = cnt.clone();
    for (ei, e) in elems.iter().enumerate() {
        for &d in e {
            inc[fill[d]] = ei;
            fill[d] += 1;
        }
    }
    let cols: Vec<Vec<usize>> = (0..n)
        .into_par_iter()
        .map(|c| {
            let mut rows: Vec<usize> = inc[cnt[c]..cnt[c + 1]]
                .iter()
                .flat_map(|&e| elems[e].iter().copied())
                .collect();
            rows.sort_unstable();
            rows.dedup();
            rows
        })
        .collect();
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut row_idx = Vec::with_capacity(cols.iter().map(|c| c.len()).sum());
    for c in cols {
        row_idx.extend_from_slice(&c);
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

/// Adds an element matrix (row-major `ke`, `me`) into the value arrays of the pattern.
fn scatter(
    dofs: &DofMap,
    nodes: &[usize],
    per_node: usize,
    ke: &[f64],
    me: &[f64],
    col_ptr: &[usize],
    row_idx: &[usize],
    kv: &mut [f64],
    mv: &mut [f64],
) {
    let n = nodes.len() * per_node;
    let loc: Vec<&[(usize, f64)]> = (0..n)
        .map(|l| dofs.expansion(nodes[l / per_node], l % per_node))
        .collect();
    for j in 0..n {
        for &(b, wb) in loc[j] {
            let rows = &row_idx[col_ptr[b]..col_ptr[b + 1]];
            for i in 0..n {
                let (k, m) = (ke[i * n + j], me[i * n + j]);
                if k == 0.0 && m == 0.0 {
                    continue;
                }
                for &(a, wa) in loc[i] {
                    let p =
                        col_ptr[b] + rows.binary_search(&a).expect("pattern covers the element");
                    let w = wa * wb;
                    kv[p] += w * k;
                    mv[p] += w * m;
                }
            }
        }
    }
}

/// Assembles K and M of the whole mesh: the sparsity pattern from the element
/// connectivity, element matrices in parallel, values added in a fixed order.
pub fn assemble(mesh: &Mesh) -> Result<Assembled, MeshError> {
    let dofs = DofMap::new(mesh)?;
    let n = dofs.n_dof();
    let mut elems: Vec<Vec<usize>> = mesh
        .hexes
        .par_iter()
        .map(|h| element_dofs(&dofs, &h.nodes, 3))
        .collect();
    elems.extend(
        mesh.solids
            .par_iter()
            .map(|e| element_dofs(&dofs, e.nodes(), 3))
            .collect::<Vec<_>>(),
    );
    elems.extend(
        mesh.shells
            .par_iter()
            .map(|e| element_dofs(&dofs, e.nodes(), 6))
            .collect::<Vec<_>>(),
    );
    elems.extend(mesh.beams.iter().map(|b| element_dofs(&dofs, &b.nodes, 6)));
    elems.extend(
        mesh.point_masses
            .iter()
            .map(|pm| element_dofs(&dofs, &[pm.node], dofs.node_ndof[pm.node] as usize)),
    );
    elems.extend(
        mesh.rbe3_masses
            .iter()
            .map(|r| element_dofs(&dofs, &r.nodes, 3)),
    );
    let (col_ptr, row_idx) = pattern(n, &elems);
    drop(elems);
    let nnz = row_idx.len();
    let (mut kv, mut mv) = (vec![0.0; nnz], vec![0.0; nnz]);
    const CHUNK: usize = 1024;
    for (ci, chunk) in mesh.hexes.chunks(CHUNK).enumerate() {
        let mats: Vec<Result<hex8::HexMatrices, MeshError>> = chunk
            .par_iter()
            .enumerate()
            .map(|(k, h)| {
                let x: [[f64; 3]; 8] = std::array::from_fn(|a| mesh.nodes_m[h.nodes[a]]);
                hex8::matrices(&x, &h.material).map_err(|det_j| MeshError::BadJacobian {
                    elem: ci * CHUNK + k,
                    det_j,
                })
            })
            .collect();
        for (h, em) in chunk.iter().zip(mats) {
            let em = em?;
            // nalgebra is column-major; the matrices are symmetric, so its slice is row-major too.
            scatter(
                &dofs,
                &h.nodes,
                3,
                em.k.as_slice(),
                em.m.as_slice(),
                &col_ptr,
                &row_idx,
                &mut kv,
                &mut mv,
            );
        }
    }
    for (ci, chunk) in mesh.solids.chunks(CHUNK).enumerate() {
        type KM = (Vec<f64>, Vec<f64>);
        let mats: Vec<Result<KM, MeshError>> = chunk
            .par_iter()
            .enumerate()
            .map(|(k, e)| {
                let x: Vec<[f64; 3]> = e.nodes().iter().map(|&a| mesh.nodes_m[a]).collect();
                solid::matrices(e.kind, e.nodes(), &x, &e.material).map_err(|fault| {
                    MeshError::BadSolid {
                        kind: e.kind.name(),
                        elem: ci * CHUNK + k,
                        fault,
                    }
                })
            })
            .collect();
        for (e, em) in chunk.iter().zip(mats) {
            let (ke, me) = em?;
            scatter(
                &dofs,
                e.nodes(),
                3,
                &ke,
                &me,
                &col_ptr,
                &row_idx,
                &mut kv,
                &mut mv,
            );
        }
    }
    for (ci, chunk) in mesh.shells.chunks(CHUNK).enumerate() {
        type KM = (Vec<f64>, Vec<f64>);
        let mats: Vec<Result<KM, MeshError>> = chunk
            .par_iter()
            .enumerate()
            .map(|(k, e)| {
                let x: Vec<[f64; 3]> = e.nodes().iter().map(|&a| mesh.nodes_m[a]).collect();
                shell::matrices(e.kind, e.nodes(), &x, &e.material, e.thickness_m).map_err(
                    |fault| MeshError::BadShell {
                        kind: e.kind.name(),
                        elem: ci * CHUNK + k,
                        fault,
                    },
                )
            })
            .collect();
        for (e, em) in chunk.iter().zip(mats) {
            let (ke, me) = em?;
            scatter(
                &dofs,
                e.nodes(),
                6,
                &ke,
                &me,
                &col_ptr,
                &row_idx,
                &mut kv,
                &mut mv,
            );
        }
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
        let (ke, me) = (ke.transpose(), me.transpose());
        scatter(
            &dofs,
            &b.nodes,
            6,
            ke.as_slice(),
            me.as_slice(),
            &col_ptr,
            &row_idx,
            &mut kv,
            &mut mv,
        );
    }
    for pm in &mesh.point_masses {
        let nd = dofs.node_ndof[pm.node] as usize;
        let mut me = vec![0.0; nd * nd];
        for i in 0..3 {
            me[i * nd + i] = pm.mass_kg;
        }
        if nd == 6 {
            for i in 0..3 {
                for j in 0..3 {
                    me[(3 + i) * nd + 3 + j] = pm.inertia_kgm2[i][j];
                }
            }
        }
        let ke = vec![0.0; nd * nd];
        scatter(
            &dofs,
            &[pm.node],
            nd,
            &ke,
            &me,
            &col_ptr,
            &row_idx,
            &mut kv,
            &mut mv,
        );
    }
    for r in &mesh.rbe3_masses {
        // M_add = Tᵀ M_ref T over the independent nodes' translations; K gets nothing.
        let t = r.transfer(&mesh.nodes_m).expect("validated by DofMap::new");
        let nt = 3 * r.nodes.len();
        let mut mref = [[0.0; 6]; 6];
        for i in 0..3 {
            mref[i][i] = r.mass_kg;
            for j in 0..3 {
                mref[3 + i][3 + j] = r.inertia_kgm2[i][j];
            }
        }
        let mut mt = vec![0.0; 6 * nt]; // M_ref T, 6 × nt
        for p in 0..6 {
            for c in 0..nt {
                mt[p * nt + c] = (0..6).map(|q| mref[p][q] * t[q * nt + c]).sum();
            }
        }
        let mut me = vec![0.0; nt * nt];
        for a in 0..nt {
            for b in 0..nt {
                me[a * nt + b] = (0..6).map(|p| t[p * nt + a] * mt[p * nt + b]).sum();
            }
        }
        let ke = vec![0.0; nt * nt];
        scatter(
            &dofs, &r.nodes, 3, &ke, &me, &col_ptr, &row_idx, &mut kv, &mut mv,
        );
    }
    let sym = faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    let k = Csc::new(sym.clone(), kv);
    let m = Csc::new(sym, mv);
    Ok(Assembled { dofs, k, m })
}
