//! Nodal stress recovery: element stresses evaluated at the element nodes and averaged
//! over the elements that share a node, for any number of displacement fields at once
//! (every mode of a component gets a stress shape this way). Shells have two surfaces:
//! [`nodal_surface_stress`] gives both, [`nodal_stress`] the top one.

use super::assembly::DofMap;
use super::mesh::Mesh;
use super::{beam, hex8, shell, solid};
use rayon::prelude::*;

/// Stress tensors (σxx, σyy, σzz, τxy, τyz, τzx; Pa) at every mesh node for each field.
/// `fields[f]` is a vector over the independent DOFs; the result is `[field][node]`.
/// Nodes that belong to no element (spider masters) get zeros; shell nodes get the top
/// surface's stress (see [`nodal_surface_stress`]).
pub fn nodal_stress(mesh: &Mesh, dofs: &DofMap, fields: &[&[f64]]) -> Vec<Vec<[f64; 6]>> {
    nodal_surface_stress(mesh, dofs, fields)
        .into_iter()
        .map(|f| f.into_iter().map(|[top, _]| top).collect())
        .collect()
}

/// Stress tensors at every node on the top and bottom surfaces, `[field][node][surface]`
/// (surface 0 the top, +t/2 along the shell normal, 1 the bottom). Solid, brick and beam
/// stresses are the same on both; at a node shared by shells whose normals disagree the
/// surfaces mix, as in any nodal averaging of shell results.
pub fn nodal_surface_stress(
    mesh: &Mesh,
    dofs: &DofMap,
    fields: &[&[f64]],
) -> Vec<Vec<[[f64; 6]; 2]>> {
    let nn = mesh.nodes_m.len();
    let nf = fields.len();
    let mut count = vec![0u32; nn];
    for h in &mesh.hexes {
        for &a in &h.nodes {
            count[a] += 1;
        }
    }
    for e in &mesh.solids {
        for &a in e.nodes() {
            count[a] += 1;
        }
    }
    for b in &mesh.beams {
        for &a in &b.nodes {
            count[a] += 1;
        }
    }
    for e in &mesh.shells {
        for &a in e.nodes() {
            count[a] += 1;
        }
    }
    let shell_ops: Vec<Option<Vec<f64>>> = mesh
        .shells
        .par_iter()
        .map(|e| {
            let x: Vec<[f64; 3]> = e.nodes().iter().map(|&a| mesh.nodes_m[a]).collect();
            shell::stress_operator(e.kind, e.nodes(), &x, &e.material, e.thickness_m)
        })
        .collect();
    let solid_ops: Vec<Vec<f64>> = mesh
        .solids
        .par_iter()
        .map(|e| {
            let x: Vec<[f64; 3]> = e.nodes().iter().map(|&a| mesh.nodes_m[a]).collect();
            solid::stress_operator(e.kind, &x, &e.material)
        })
        .collect();
    // Each field is independent: parallel over fields, elements in a fixed order inside.
    let ops: Vec<Option<nalgebra::SMatrix<f64, 48, 24>>> = mesh
        .hexes
        .par_iter()
        .map(|h| {
            let x: [[f64; 3]; 8] = std::array::from_fn(|a| mesh.nodes_m[h.nodes[a]]);
            hex8::stress_operator(&x, &h.material)
        })
        .collect();
    (0..nf)
        .into_par_iter()
        .map(|f| {
            let x = fields[f];
            let mut out = vec![[0.0; 6]; nn];
            let mut top = vec![[0.0; 6]; nn];
            let mut bottom = vec![[0.0; 6]; nn];
            for (e, op) in mesh.shells.iter().zip(&shell_ops) {
                let Some(op) = op else { continue };
                let nodes = e.nodes();
                let nc = 6 * nodes.len();
                let mut ue = vec![0.0; nc];
                for (a, &node) in nodes.iter().enumerate() {
                    ue[6 * a..6 * a + 6].copy_from_slice(&dofs.node_displacement(node, x));
                }
                for (a, &node) in nodes.iter().enumerate() {
                    for (s, target) in [&mut top, &mut bottom].into_iter().enumerate() {
                        for c in 0..6 {
                            let r = (6 * (2 * a + s) + c) * nc;
                            target[node][c] += op[r..r + nc]
                                .iter()
                                .zip(&ue)
                                .map(|(s, u)| s * u)
                                .sum::<f64>();
                        }
                    }
                }
            }
            // Everything but shells (added to `out` below) has one stress for both surfaces.
            for (h, op) in mesh.hexes.iter().zip(&ops) {
                let Some(op) = op else { continue };
                let mut ue = nalgebra::SVector::<f64, 24>::zeros();
                for a in 0..8 {
                    let d = dofs.node_displacement(h.nodes[a], x);
                    ue[3 * a] = d[0];
                    ue[3 * a + 1] = d[1];
                    ue[3 * a + 2] = d[2];
                }
                let s = op * ue;
                for a in 0..8 {
                    for c in 0..6 {
                        out[h.nodes[a]][c] += s[6 * a + c];
                    }
                }
            }
            for (e, op) in mesh.solids.iter().zip(&solid_ops) {
                let nodes = e.nodes();
                let nc = 3 * nodes.len();
                let mut ue = vec![0.0; nc];
                for (a, &node) in nodes.iter().enumerate() {
                    let d = dofs.node_displacement(node, x);
                    ue[3 * a..3 * a + 3].copy_from_slice(&d[..3]);
                }
                for (a, &node) in nodes.iter().enumerate() {
                    for c in 0..6 {
                        let row = &op[(6 * a + c) * nc..(6 * a + c + 1) * nc];
                        out[node][c] += row.iter().zip(&ue).map(|(s, u)| s * u).sum::<f64>();
                    }
                }
            }
            for b in &mesh.beams {
                let d1 = dofs.node_displacement(b.nodes[0], x);
                let d2 = dofs.node_displacement(b.nodes[1], x);
                let ue: [f64; 12] = std::array::from_fn(|i| if i < 6 { d1[i] } else { d2[i - 6] });
                let s = beam::nodal_stress(
                    mesh.nodes_m[b.nodes[0]],
                    mesh.nodes_m[b.nodes[1]],
                    b.orientation,
                    &b.section,
                    &b.material,
                    &ue,
                );
                for e in 0..2 {
                    for c in 0..6 {
                        out[b.nodes[e]][c] += s[e][c];
                    }
                }
            }
            let mut res = vec![[[0.0; 6]; 2]; nn];
            for a in 0..nn {
                if count[a] > 0 {
                    let w = 1.0 / count[a] as f64;
                    for c in 0..6 {
                        res[a][0][c] = (top[a][c] + out[a][c]) * w;
                        res[a][1][c] = (bottom[a][c] + out[a][c]) * w;
                    }
                }
            }
            res
        })
        .collect()
}

/// Von Mises equivalent stress of a tensor (σxx, σyy, σzz, τxy, τyz, τzx).
pub fn von_mises(s: &[f64; 6]) -> f64 {
    let [a, b, c, xy, yz, zx] = *s;
    (0.5 * ((a - b).powi(2) + (b - c).powi(2) + (c - a).powi(2))
        + 3.0 * (xy * xy + yz * yz + zx * zx))
        .sqrt()
}
