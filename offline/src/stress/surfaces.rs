//! Both surfaces of a shell: a shell node has a top (+t/2 along the shell normal) and a
//! bottom stress, and under bending they have opposite signs, so one is in tension where
//! the other is in compression. A crack starts on the worse one: recovery runs on the
//! top-surface shapes of every node and on the bottom-surface shapes of the shell nodes,
//! and each shell node keeps the result of its worse surface (more damage, then the higher
//! peak von Mises), with the surface named.

use std::ops::Range;

use super::{
    ModalHistory, NodeResult, Recovery, RecoveryConfig, ShapeMatrix, StressError, recover,
};

/// Which surface a node's result is from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Surface {
    /// A solid or beam node: one stress state.
    Single,
    /// A shell node, the top surface (+t/2 along its normal) is the worse.
    Top,
    /// A shell node, the bottom surface (−t/2) is the worse.
    Bottom,
}

impl Surface {
    /// The name in `summary.json` (`None` for a solid or beam node).
    pub fn name(self) -> Option<&'static str> {
        match self {
            Surface::Single => None,
            Surface::Top => Some("top"),
            Surface::Bottom => Some("bottom"),
        }
    }

    /// The value of the `shell_surface` point field of `stress.vtu`: 0 a solid or beam
    /// node, 1 top, −1 bottom.
    pub fn code(self) -> f64 {
        match self {
            Surface::Single => 0.0,
            Surface::Top => 1.0,
            Surface::Bottom => -1.0,
        }
    }
}

/// The bottom surface's shapes of a component's shell nodes.
#[derive(Clone, Debug)]
pub struct BottomShapes {
    /// Shell nodes, strictly ascending.
    pub nodes: Vec<usize>,
    /// Row block `k` is node `nodes[k]`.
    pub shapes: ShapeMatrix,
}

/// A recovery with both surfaces of the shell nodes merged: `recovery.nodes[k]` is node
/// `range.start + k` on the surface `surface[k]`.
#[derive(Clone, Debug)]
pub struct SurfaceRecovery {
    pub recovery: Recovery,
    pub surface: Vec<Surface>,
}

/// Whether `b` is the worse of two results at one node: more damage, then (equal damage,
/// e.g. both zero off the fatigue set) the higher peak von Mises.
fn worse(b: &NodeResult, than: &NodeResult) -> bool {
    b.damage
        .total_cmp(&than.damage)
        .then(b.max_von_mises_pa.total_cmp(&than.max_von_mises_pa))
        .is_gt()
}

/// Recovery of the nodes `range` of a component (a shard; `0..n` for all): `top` holds every
/// node's top-surface (or only) shapes, `bottom` the shell nodes' second surface. Fatigue
/// runs at `fatigue_nodes` (component node indices; `None`: all), on both surfaces of a
/// shell node; `cfg.fatigue_nodes` is ignored. `progress(done)` counts nodes of both passes.
pub fn recover_surfaces(
    top: &ShapeMatrix,
    bottom: Option<&BottomShapes>,
    history: &ModalHistory,
    range: Range<usize>,
    fatigue_nodes: Option<&[usize]>,
    cfg: &RecoveryConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<SurfaceRecovery, StressError> {
    let (a, b) = (range.start.min(top.n_nodes), range.end.min(top.n_nodes));
    let b = b.max(a);
    // The fatigue nodes (component indices) among `nodes` (ascending), as indices into it.
    let local = |nodes: &[usize], fatigue: &[usize]| -> Vec<usize> {
        fatigue
            .iter()
            .filter_map(|k| nodes.binary_search(k).ok())
            .collect()
    };
    let in_range: Vec<usize> = (a..b).collect();
    let fat_sorted = fatigue_nodes.map(|f| {
        let mut v = f.to_vec();
        v.sort_unstable();
        v.dedup();
        v
    });
    let top_cfg = RecoveryConfig {
        fatigue_nodes: fat_sorted.as_deref().map(|f| local(&in_range, f)),
        ..cfg.clone()
    };
    let mut rec = recover(&top.node_range(a..b), history, &top_cfg, progress)?;
    let mut surface = vec![Surface::Single; b - a];
    let Some(bot) = bottom.filter(|s| !s.nodes.is_empty()) else {
        return Ok(SurfaceRecovery {
            recovery: rec,
            surface,
        });
    };
    if bot.shapes.n_nodes != bot.nodes.len() {
        return Err(StressError::Mismatch {
            what: "bottom-surface stress shapes (shell node count)".into(),
            expected: bot.nodes.len(),
            found: bot.shapes.n_nodes,
        });
    }
    // The shell nodes of the range are a contiguous run of the ascending list.
    let (i0, i1) = (
        bot.nodes.partition_point(|&k| k < a),
        bot.nodes.partition_point(|&k| k < b),
    );
    for k in i0..i1 {
        surface[bot.nodes[k] - a] = Surface::Top;
    }
    if i0 == i1 {
        return Ok(SurfaceRecovery {
            recovery: rec,
            surface,
        });
    }
    let shell = &bot.nodes[i0..i1];
    let bot_cfg = RecoveryConfig {
        fatigue_nodes: Some(match &fat_sorted {
            Some(f) => local(shell, f),
            None => (0..shell.len()).collect(),
        }),
        ..cfg.clone()
    };
    let done = b - a;
    let back = recover(&bot.shapes.node_range(i0..i1), history, &bot_cfg, &|d| {
        progress(done + d)
    })?;
    for (r, &node) in back.nodes.iter().zip(shell) {
        let k = node - a;
        if worse(r, &rec.nodes[k]) {
            rec.nodes[k] = *r;
            surface[k] = Surface::Bottom;
        }
    }
    rec.memory.input_bytes += back.memory.input_bytes;
    rec.memory.bytes_per_worker = rec
        .memory
        .bytes_per_worker
        .max(back.memory.bytes_per_worker);
    Ok(SurfaceRecovery {
        recovery: rec,
        surface,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::Material as FeMaterial;
    use crate::fe::assembly::assemble;
    use crate::fe::mesh::Mesh;
    use crate::fe::shell::{Shell, ShellKind};
    use crate::fe::statics::solve_clamped;
    use crate::fe::stress::nodal_surface_stress;

    const L: f64 = 0.4;
    const B: f64 = 0.04;
    const T: f64 = 0.004;
    const NX: usize = 20;
    const NY: usize = 2;
    /// Tip moment about +y (N·m): σ = 6M/(b t²) = 200 MPa on the surfaces.
    const M: f64 = 2e8 * B * T * T / 6.0;

    /// A cantilever strip of MITC4 shells in the x–y plane, clamped at x = 0, with the
    /// moment `M` about +y at the tip; the elements' normal is +z, or −z when `flipped`
    /// (node order reversed: the "top" surface is then the physical bottom). Returns the
    /// mesh and the nodal stresses `[node][surface]` of the static solution.
    fn strip(flipped: bool) -> (Mesh, Vec<[[f64; 6]; 2]>) {
        let mut mesh = Mesh::default();
        for j in 0..=NY {
            for i in 0..=NX {
                mesh.add_node([L * i as f64 / NX as f64, B * j as f64 / NY as f64, 0.0]);
            }
        }
        let id = |i: usize, j: usize| i + (NX + 1) * j;
        for j in 0..NY {
            for i in 0..NX {
                let mut q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                if flipped {
                    q = [q[0], q[3], q[2], q[1]];
                }
                let e = Shell::new(ShellKind::Quad4, &q, FeMaterial::STEEL, T).unwrap();
                mesh.shells.push(e);
            }
        }
        let asm = assemble(&mesh).unwrap();
        let mut f = vec![0.0; asm.dofs.n_dof()];
        let mut fixed = Vec::new();
        for j in 0..=NY {
            let root = asm.dofs.node_first[id(0, j)].unwrap();
            fixed.extend(root..root + 6);
            // The consistent share of a uniform edge moment: ends half of the middle.
            let w = if j == 0 || j == NY { 0.5 } else { 1.0 } / NY as f64;
            f[asm.dofs.node_first[id(NX, j)].unwrap() + 4] = M * w;
        }
        let u = solve_clamped(&asm.k, &f, &fixed).unwrap();
        let s = nodal_surface_stress(&mesh, &asm.dofs, &[&u]).remove(0);
        (mesh, s)
    }

    fn shapes(mesh: &Mesh, s: &[[[f64; 6]; 2]]) -> (ShapeMatrix, BottomShapes) {
        let top: Vec<[f64; 6]> = s.iter().map(|n| n[0]).collect();
        let nodes = mesh.shell_nodes();
        let bottom: Vec<[f64; 6]> = nodes.iter().map(|&a| s[a][1]).collect();
        (
            ShapeMatrix::from_mode_major(&[top]).unwrap(),
            BottomShapes {
                nodes,
                shapes: ShapeMatrix::from_mode_major(&[bottom]).unwrap(),
            },
        )
    }

    /// One-sided: the moment goes 0 → M → 0, ten times (the stress shape is per unit M).
    fn one_sided() -> ModalHistory {
        let data = (0..1000)
            .map(|t| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * t as f64 / 100.0).cos()))
            .collect();
        ModalHistory::new(1, 1e-3, data).unwrap()
    }

    #[test]
    fn shell_bending_top_and_bottom_are_opposite_and_match_6m_over_t2() {
        let sigma = 6.0 * M / (B * T * T);
        let (mesh, s) = strip(false);
        let mut checked = 0;
        for (a, p) in mesh.nodes_m.iter().enumerate() {
            // Away from the clamp, where the strip's anticlastic curvature is restrained.
            if p[0] < 2.0 * B {
                continue;
            }
            let [top, bottom] = s[a];
            // A moment about +y puts the +z side (the top, normal +z) in tension.
            assert!(
                (top[0] / sigma - 1.0).abs() < 0.01,
                "node {a}: top σxx {} vs 6M/(bt²) = {sigma}",
                top[0]
            );
            assert!(
                (bottom[0] / sigma + 1.0).abs() < 0.01,
                "node {a}: bottom σxx {} vs −{sigma}",
                bottom[0]
            );
            for c in 0..6 {
                assert!(
                    (top[c] + bottom[c]).abs() < 1e-6 * sigma,
                    "node {a} comp {c}"
                );
            }
            checked += 1;
        }
        assert!(checked > 40);
    }

    #[test]
    fn hot_spot_is_on_the_surface_in_tension_whichever_the_normal() {
        let cfg = RecoveryConfig {
            plane_step_deg: 15.0,
            ..Default::default()
        };
        let h = one_sided();
        let mid = NX / 2 + (NX + 1); // the middle row, mid-span
        let mut merged = Vec::new();
        for (flipped, tension) in [(false, Surface::Top), (true, Surface::Bottom)] {
            let (mesh, s) = strip(flipped);
            let (top, bottom) = shapes(&mesh, &s);
            let n = top.n_nodes;
            let r = recover_surfaces(&top, Some(&bottom), &h, 0..n, None, &cfg, &|_| {}).unwrap();
            assert!(
                r.surface.iter().all(|&x| x == tension),
                "flipped {flipped}: every node's worse surface is the one in tension"
            );
            let node = r.recovery.nodes[mid];
            assert!(node.max_principal_pa > 0.99 * 2e8, "{node:?}");
            // One surface alone: the "top" of the flipped strip is in compression, where the
            // mean stress (FKM) makes the same range less damaging.
            let top_only = recover(&top, &h, &cfg, &|_| {}).unwrap().nodes[mid];
            if flipped {
                assert!(
                    top_only.damage * 1.5 < node.damage,
                    "the compressed surface {} vs the tensile {}",
                    top_only.damage,
                    node.damage
                );
                assert!(top_only.max_principal_pa < 1e-3 * 2e8);
            } else {
                assert_eq!(top_only, node);
            }
            merged.push(node);
        }
        // Both normals give the same physics.
        let (a, b) = (merged[0], merged[1]);
        assert!((a.damage / b.damage - 1.0).abs() < 1e-9, "{a:?} vs {b:?}");
        assert!(a.damage > 0.0);

        // A shard of the nodes gives the same nodes' results as the whole.
        let (mesh, s) = strip(true);
        let (top, bottom) = shapes(&mesh, &s);
        let whole =
            recover_surfaces(&top, Some(&bottom), &h, 0..top.n_nodes, None, &cfg, &|_| {}).unwrap();
        let part = recover_surfaces(
            &top,
            Some(&bottom),
            &h,
            30..50,
            Some(&[31, 40]),
            &cfg,
            &|_| {},
        )
        .unwrap();
        for (k, r) in part.recovery.nodes.iter().enumerate() {
            let w = whole.recovery.nodes[30 + k];
            assert!((r.max_von_mises_pa / w.max_von_mises_pa - 1.0).abs() < 1e-12);
            if [31, 40].contains(&(30 + k)) {
                assert!((r.damage / w.damage - 1.0).abs() < 1e-9);
            } else {
                assert_eq!(r.damage, 0.0, "node {} is not a fatigue node", 30 + k);
            }
        }
    }
}
