//! Checks of the tetrahedra and the wedge: integration rules, patch tests, mass, refusal
//! of bad geometry.

use super::assembly::assemble;
use super::quadrature::{Point, TET_1, TET_4, TET_14, WEDGE_6};
use super::solid::{self, Fault};
use super::statics::solve_clamped;
use super::stress::nodal_stress;
use super::*;

const STEEL: Material = Material::STEEL;

fn factorial(n: u32) -> f64 {
    (1..=n).map(|k| k as f64).product()
}

/// ∫ over the unit tetrahedron of x^a y^b z^c = a! b! c! / (a + b + c + 3)!.
fn tet_monomial(a: u32, b: u32, c: u32) -> f64 {
    factorial(a) * factorial(b) * factorial(c) / factorial(a + b + c + 3)
}

fn apply(rule: &[Point], f: impl Fn([f64; 3]) -> f64) -> f64 {
    rule.iter().map(|&(x, w)| w * f(x)).sum()
}

#[test]
fn quadrature_rules_are_exact_to_their_degree() {
    for (rule, degree, name) in [
        (&TET_1[..], 1, "TET_1"),
        (&TET_4[..], 2, "TET_4"),
        (&TET_14[..], 5, "TET_14"),
    ] {
        for a in 0..=degree {
            for b in 0..=degree - a {
                for c in 0..=degree - a - b {
                    let q = apply(rule, |x| {
                        x[0].powi(a as i32) * x[1].powi(b as i32) * x[2].powi(c as i32)
                    });
                    let e = tet_monomial(a, b, c);
                    assert!(
                        (q - e).abs() < 1e-14,
                        "{name}: x^{a} y^{b} z^{c}: {q} vs {e}"
                    );
                }
            }
        }
    }
    // Prism: triangle degree 2 × ζ degree 3; ∫ ξ^a η^b over the triangle = a! b! / (a+b+2)!.
    for a in 0..=2u32 {
        for b in 0..=2 - a {
            for c in 0..=3u32 {
                let q = apply(&WEDGE_6, |x| {
                    x[0].powi(a as i32) * x[1].powi(b as i32) * x[2].powi(c as i32)
                });
                let zc = if c % 2 == 1 {
                    0.0
                } else {
                    2.0 / (c as f64 + 1.0)
                };
                let e = factorial(a) * factorial(b) / factorial(a + b + 2) * zc;
                assert!((q - e).abs() < 1e-14, "WEDGE_6: {a} {b} {c}: {q} vs {e}");
            }
        }
    }
}

/// A 2×2×2 block of 6-node wedges (each cube cut across its x–y diagonal), grid node
/// (i, j, k) at i + 3 (j + 3 k).
fn wedge_block(mesh: &mut Mesh) {
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                mesh.add_node([i as f64 * 0.5, j as f64 * 0.5, k as f64 * 0.5]);
            }
        }
    }
    let id = |i: usize, j: usize, k: usize| i + 3 * (j + 3 * k);
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                for tri in [
                    [(i, j), (i + 1, j), (i + 1, j + 1)],
                    [(i, j), (i + 1, j + 1), (i, j + 1)],
                ] {
                    let n: Vec<usize> = [k, k + 1]
                        .iter()
                        .flat_map(|&kk| tri.iter().map(move |&(a, b)| id(a, b, kk)))
                        .collect();
                    mesh.solids
                        .push(Solid::new(SolidKind::Wedge6, &n, STEEL).unwrap());
                }
            }
        }
    }
}

/// Re-centres every tet10 mid-edge node between its corners (after corners were moved).
fn recentre_midnodes(mesh: &mut Mesh) {
    for e in mesh.solids.clone() {
        if e.kind == SolidKind::Tet10 {
            for (m, &[a, b]) in tet10::EDGES.iter().enumerate() {
                let (pa, pb) = (mesh.nodes_m[e.nodes[a]], mesh.nodes_m[e.nodes[b]]);
                mesh.nodes_m[e.nodes[4 + m]] = std::array::from_fn(|q| 0.5 * (pa[q] + pb[q]));
            }
        }
    }
}

/// Constant-strain patch test: a linear displacement field prescribed on the boundary
/// nodes (those on the faces of the unit cube) must come out exactly at the interior
/// nodes, and the nodal stress everywhere must be D ε.
fn patch_test(mesh: &Mesh, what: &str) {
    let asm = assemble(mesh).unwrap();
    let a = [
        [1e-3, 2e-4, -3e-4],
        [-1e-4, 5e-4, 2e-4],
        [3e-4, -2e-4, -4e-4],
    ];
    let field = |p: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|i| {
            1e-4 * (i as f64 + 1.0) + a[i][0] * p[0] + a[i][1] * p[1] + a[i][2] * p[2]
        })
    };
    let on_boundary = |p: [f64; 3]| {
        p.iter()
            .any(|&c| c.abs() < 1e-12 || (c - 1.0).abs() < 1e-12)
    };
    let n = asm.dofs.n_dof();
    let mut u = vec![0.0; n];
    let mut fixed = Vec::new();
    let mut interior = Vec::new();
    for (node, p) in mesh.nodes_m.iter().enumerate() {
        let f = asm.dofs.node_first[node].unwrap();
        if on_boundary(*p) {
            let v = field(*p);
            for c in 0..3 {
                u[f + c] = v[c];
                fixed.push(f + c);
            }
        } else {
            interior.push(node);
        }
    }
    assert!(!interior.is_empty(), "{what}: no interior node");
    let mut rhs = vec![0.0; n];
    sparse::matvec_add(&asm.k, &u, &mut rhs, -1.0);
    let ui = solve_clamped(&asm.k, &rhs, &fixed).unwrap();
    for &node in &interior {
        let f = asm.dofs.node_first[node].unwrap();
        let exact = field(mesh.nodes_m[node]);
        for c in 0..3 {
            assert!(
                (ui[f + c] - exact[c]).abs() < 1e-13,
                "{what}: interior node {node} comp {c}: {} vs {}",
                ui[f + c],
                exact[c]
            );
            u[f + c] = ui[f + c];
        }
    }
    let s = nodal_stress(mesh, &asm.dofs, &[&u]);
    let eps = [
        a[0][0],
        a[1][1],
        a[2][2],
        a[0][1] + a[1][0],
        a[1][2] + a[2][1],
        a[2][0] + a[0][2],
    ];
    let d = STEEL.d_matrix();
    for node in 0..mesh.nodes_m.len() {
        for c in 0..6 {
            let sig: f64 = (0..6).map(|j| d[c][j] * eps[j]).sum();
            // Stresses are ~1e8 Pa: 1e-6 relative catches any error in B or D.
            assert!(
                (s[0][node][c] - sig).abs() < 1e2,
                "{what}: node {node} stress {c}: {} vs {sig}",
                s[0][node][c]
            );
        }
    }
}

#[test]
fn patch_tests_tet4_tet10_wedge6() {
    for quadratic in [false, true] {
        let mut mesh = Mesh::default();
        let grid = add_tet_block(&mut mesh, [2, 2, 2], [0.0; 3], [1.0; 3], STEEL, quadratic);
        // Move the centre grid node off the grid (distorted patch).
        mesh.nodes_m[grid[13]] = [0.57, 0.41, 0.46];
        recentre_midnodes(&mut mesh);
        patch_test(&mesh, if quadratic { "tet10" } else { "tet4" });
    }
    let mut mesh = Mesh::default();
    wedge_block(&mut mesh);
    mesh.nodes_m[13] = [0.56, 0.43, 0.47];
    patch_test(&mesh, "wedge6");
}

#[test]
fn consistent_mass_is_the_geometric_mass() {
    let mut mesh = Mesh::default();
    add_tet_block(
        &mut mesh,
        [2, 1, 3],
        [0.1, 0.0, -0.2],
        [0.4, 0.05, 0.3],
        STEEL,
        true,
    );
    let mut w = Mesh::default();
    wedge_block(&mut w);
    for (m, vol) in [(mesh, 0.4 * 0.05 * 0.3), (w, 1.0)] {
        let asm = assemble(&m).unwrap();
        let mp = mass_props::mass_properties(&asm, &m.nodes_m);
        let e = STEEL.density_kgm3 * vol;
        assert!((mp.mass_kg - e).abs() < 1e-12 * e, "{} vs {e}", mp.mass_kg);
    }
    // Tet10 mass matrix: the corner/mid-edge split of a quadratic tet's consistent mass
    // (corner diagonal ρV/… > 0, total ρV).
    let x = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let mut xt = x.to_vec();
    for &[a, b] in &tet10::EDGES {
        xt.push(std::array::from_fn(|q| 0.5 * (x[a][q] + x[b][q])));
    }
    let nodes: Vec<usize> = (0..10).collect();
    let (_, m) = solid::matrices(SolidKind::Tet10, &nodes, &xt, &STEEL).unwrap();
    let rho_v = STEEL.density_kgm3 / 6.0;
    // Exact consistent mass of the quadratic tet: corner–corner diagonal ρV·6/420,
    // mid–mid diagonal ρV·32/420 (Zienkiewicz).
    assert!((m[0] - rho_v * 6.0 / 420.0).abs() < 1e-12 * rho_v);
    assert!((m[12 * 30 + 12] - rho_v * 32.0 / 420.0).abs() < 1e-12 * rho_v);
}

#[test]
fn bad_solids_are_refused_naming_the_element() {
    // Mirrored node order.
    let mut mesh = Mesh::default();
    add_tet_block(&mut mesh, [1, 1, 1], [0.0; 3], [1.0; 3], STEEL, true);
    mesh.solids[3].nodes.swap(1, 2);
    mesh.solids[3].nodes.swap(4, 6);
    mesh.solids[3].nodes.swap(8, 9);
    match assemble(&mesh) {
        Err(MeshError::BadSolid {
            elem: 3,
            fault: Fault::Inverted { .. },
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    // A flat tet: its four corners on one plane.
    let x = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.5, 0.5, 1e-9],
    ];
    let r = solid::check(SolidKind::Tet4, &[0, 1, 2, 3], &x);
    assert!(matches!(r, Err(Fault::Degenerate { .. })), "{r:?}");
    // A mid-edge node pulled past the opposite corner.
    let x10: Vec<[f64; 3]> = {
        let base = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut v = base.to_vec();
        for &[a, b] in &tet10::EDGES {
            v.push(std::array::from_fn(|q| 0.5 * (base[a][q] + base[b][q])));
        }
        v[4] = [0.9, 0.0, 0.0];
        v
    };
    let r = solid::check(SolidKind::Tet10, &(0..10).collect::<Vec<_>>(), &x10);
    assert!(matches!(r, Err(Fault::Inverted { .. })), "{r:?}");
    let r = solid::check(SolidKind::Tet4, &[0, 1, 1, 3], &x);
    assert_eq!(r, Err(Fault::RepeatedNode(1)));
    let e = MeshError::BadSolid {
        kind: "tet10",
        elem: 7,
        fault: Fault::Inverted { det_j: -1.0 },
    };
    assert!(
        e.to_string().starts_with("tet10 element 7: inverted"),
        "{e}"
    );
}
