//! FE core checks against closed-form solutions.

use super::assembly::assemble;
use super::mass_props::mass_properties;
use super::statics::solve_clamped;
use super::stress::nodal_stress;
use super::*;
use crate::eigen::{dense, lambda_to_hz, lanczos};
use std::f64::consts::PI;

const STEEL: Material = Material::STEEL;

/// Constant-strain patch test on a distorted 2×2×2 block: prescribing a linear field on
/// the outer nodes must reproduce it inside and give the exact constant stress.
#[test]
fn patch_test_distorted_block() {
    let mut mesh = Mesh::default();
    add_block(&mut mesh, [2, 2, 2], [0.0; 3], [1.0, 1.0, 1.0], STEEL);
    // Move the centre node and an edge-mid node off the grid.
    mesh.nodes_m[13] = [0.57, 0.41, 0.46];
    mesh.nodes_m[1] = [0.45, 0.0, 0.0];
    mesh.nodes_m[10] = [0.55, 0.0, 0.45];
    mesh.nodes_m[4] = [0.42, 0.58, 0.0];
    let asm = assemble(&mesh).unwrap();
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
    let n = asm.dofs.n_dof();
    let mut u = vec![0.0; n];
    let mut fixed = Vec::new();
    for (node, p) in mesh.nodes_m.iter().enumerate() {
        let f = asm.dofs.node_first[node].unwrap();
        if node != 13 {
            let v = field(*p);
            for c in 0..3 {
                u[f + c] = v[c];
                fixed.push(f + c);
            }
        }
    }
    // K_II u_I = −K_IB u_B: load = −K u_B, solved with the prescribed DOFs fixed.
    let mut rhs = vec![0.0; n];
    sparse::matvec_add(&asm.k, &u, &mut rhs, -1.0);
    let ui = solve_clamped(&asm.k, &rhs, &fixed).unwrap();
    let f13 = asm.dofs.node_first[13].unwrap();
    let exact = field(mesh.nodes_m[13]);
    for c in 0..3 {
        assert!(
            (ui[f13 + c] - exact[c]).abs() < 1e-12,
            "interior node {c}: {} vs {}",
            ui[f13 + c],
            exact[c]
        );
        u[f13 + c] = ui[f13 + c];
    }
    let s = nodal_stress(&mesh, &asm.dofs, &[&u]);
    let eps = [
        a[0][0],
        a[1][1],
        a[2][2],
        a[0][1] + a[1][0],
        a[1][2] + a[2][1],
        a[2][0] + a[0][2],
    ];
    let d = STEEL.d_matrix();
    let sig: Vec<f64> = (0..6)
        .map(|i| (0..6).map(|j| d[i][j] * eps[j]).sum())
        .collect();
    for node in 0..mesh.nodes_m.len() {
        for c in 0..6 {
            assert!(
                (s[0][node][c] - sig[c]).abs() < 1e-6 * 1e8,
                "node {node} comp {c}: {} vs {}",
                s[0][node][c],
                sig[c]
            );
        }
    }
}

/// Tip load through an RBE2 spider on a hex cantilever: Timoshenko deflection within 2 %.
#[test]
fn hex_cantilever_tip_deflection_and_frequency() {
    let (l, b, h) = (1.0, 0.1, 0.1);
    let mut mesh = Mesh::default();
    add_block(&mut mesh, [20, 2, 2], [0.0; 3], [l, b, h], STEEL);
    let tip: Vec<usize> = (0..mesh.nodes_m.len())
        .filter(|&i| (mesh.nodes_m[i][0] - l).abs() < 1e-12)
        .collect();
    let master = mesh.add_node([l, b / 2.0, h / 2.0]);
    mesh.spiders.push(Rbe2 {
        master,
        slaves: tip,
    });
    let asm = assemble(&mesh).unwrap();
    let mut fixed = Vec::new();
    for (node, p) in mesh.nodes_m.iter().enumerate() {
        if p[0].abs() < 1e-12 {
            let f = asm.dofs.node_first[node].unwrap();
            fixed.extend(f..f + 3);
        }
    }
    let p_n = 1000.0;
    let mut f = vec![0.0; asm.dofs.n_dof()];
    let dm = asm.dofs.node6(master).unwrap();
    f[dm[2]] = p_n;
    let u = solve_clamped(&asm.k, &f, &fixed).unwrap();
    let i = b * h.powi(3) / 12.0;
    let area = b * h;
    let exact = p_n * l.powi(3) / (3.0 * STEEL.youngs_pa * i)
        + p_n * l / (5.0 / 6.0 * STEEL.shear_pa() * area);
    let rel = (u[dm[2]] - exact) / exact;
    eprintln!(
        "hex cantilever tip deflection {:.4e} m vs Timoshenko {exact:.4e} m ({:+.2} %)",
        u[dm[2]],
        rel * 100.0
    );
    assert!(
        rel.abs() < 0.02,
        "tip deflection {} vs {exact} ({:.2} %)",
        u[dm[2]],
        rel * 100.0
    );

    // First bending frequency (two equal ones, y and z) vs Euler–Bernoulli.
    let mut map = vec![None; asm.dofs.n_dof()];
    let mut cnt = 0;
    for d in 0..asm.dofs.n_dof() {
        if !fixed.contains(&d) {
            map[d] = Some(cnt);
            cnt += 1;
        }
    }
    let kf = sparse::extract(&asm.k, &map, &map, cnt, cnt);
    let mf = sparse::extract(&asm.m, &map, &map, cnt, cnt);
    let modes = lanczos::lowest_modes(&kf, &mf, 4, &lanczos::LanczosOptions::default()).unwrap();
    let f_eb = 1.875_104_068_7_f64.powi(2) / (2.0 * PI)
        * (STEEL.youngs_pa * i / (STEEL.density_kgm3 * area * l.powi(4))).sqrt();
    let hz = modes.hz();
    for m in 0..2 {
        let rel = (hz[m] - f_eb) / f_eb;
        eprintln!(
            "hex cantilever bending mode {m}: {:.2} Hz vs Euler-Bernoulli {f_eb:.2} Hz ({:+.2} %)",
            hz[m],
            rel * 100.0
        );
        assert!(
            rel.abs() < 0.02,
            "mode {m}: {} Hz vs {f_eb} Hz ({:.2} %)",
            hz[m],
            rel * 100.0
        );
    }
    // The sparse Lanczos path agrees with the dense solver.
    let d = dense::generalized(&sparse::to_dense(&kf), &sparse::to_dense(&mf)).unwrap();
    for m in 0..4 {
        assert!(
            (modes.lambda[m] - d.lambda[m]).abs() < 1e-9 * d.lambda[m],
            "mode {m}"
        );
    }
}

fn beam_cantilever(n_el: usize) -> (Mesh, Vec<usize>) {
    let mut mesh = Mesh::default();
    let s = BeamSection::rectangle(0.02, 0.04);
    for e in 0..=n_el {
        mesh.add_node([e as f64 / n_el as f64, 0.0, 0.0]);
    }
    for e in 0..n_el {
        mesh.beams.push(Beam {
            nodes: [e, e + 1],
            section: s,
            material: STEEL,
            orientation: [0.0, 1.0, 0.0],
        });
    }
    (mesh, (0..6).collect())
}

#[test]
fn beam_cantilever_deflection_and_frequencies() {
    let (mesh, fixed) = beam_cantilever(10);
    let asm = assemble(&mesh).unwrap();
    let s = mesh.beams[0].section;
    let tip = asm.dofs.node6(10).unwrap();
    // Load along local z (global z): bending with Iy; along y: Iz.
    for (dir, inertia, kappa) in [(2usize, s.iy_m4, s.kappa_z), (1, s.iz_m4, s.kappa_y)] {
        let mut f = vec![0.0; asm.dofs.n_dof()];
        f[tip[dir]] = 100.0;
        let u = solve_clamped(&asm.k, &f, &fixed).unwrap();
        let exact = 100.0 / (3.0 * STEEL.youngs_pa * inertia)
            + 100.0 / (kappa * STEEL.shear_pa() * s.area_m2);
        assert!(
            (u[tip[dir]] - exact).abs() < 1e-9 * exact,
            "dir {dir}: {} vs {exact}",
            u[tip[dir]]
        );
    }
    // Torsion: θ = T L / (G J).
    let mut f = vec![0.0; asm.dofs.n_dof()];
    f[tip[3]] = 10.0;
    let u = solve_clamped(&asm.k, &f, &fixed).unwrap();
    let exact = 10.0 / (STEEL.shear_pa() * s.j_m4);
    assert!((u[tip[3]] - exact).abs() < 1e-9 * exact);

    let free: Vec<Option<usize>> = (0..asm.dofs.n_dof()).map(|d| d.checked_sub(6)).collect();
    let nf = asm.dofs.n_dof() - 6;
    let kf = sparse::to_dense(&sparse::extract(&asm.k, &free, &free, nf, nf));
    let mf = sparse::to_dense(&sparse::extract(&asm.m, &free, &free, nf, nf));
    let modes = dense::generalized(&kf, &mf).unwrap();
    let hz = modes.hz();
    let base =
        |i: f64| (STEEL.youngs_pa * i / (STEEL.density_kgm3 * s.area_m2)).sqrt() / (2.0 * PI);
    // Lowest: bending about the weak axis (Iz: b = 0.02 along y), then the strong axis.
    let f1z = 1.875_104_07_f64.powi(2) * base(s.iz_m4);
    let f1y = 1.875_104_07_f64.powi(2) * base(s.iy_m4);
    let f2z = 4.694_091_13_f64.powi(2) * base(s.iz_m4);
    eprintln!(
        "beam cantilever f1 {:.2} Hz vs {f1z:.2} Hz ({:+.3} %)",
        hz[0],
        (hz[0] / f1z - 1.0) * 100.0
    );
    assert!((hz[0] - f1z).abs() < 0.02 * f1z, "{} vs {f1z}", hz[0]);
    let near = |f: f64| {
        hz.iter()
            .map(|h| (h - f).abs() / f)
            .fold(f64::MAX, f64::min)
    };
    assert!(
        near(f1y) < 0.02,
        "strong-axis bending {f1y} Hz not found in {:?}",
        &hz[..6]
    );
    assert!(near(f2z) < 0.02, "second bending {f2z} Hz not found");
}

#[test]
fn free_solid_has_exactly_six_rigid_modes() {
    let mut mesh = Mesh::default();
    add_block(
        &mut mesh,
        [4, 2, 2],
        [0.1, -0.2, 0.3],
        [0.4, 0.1, 0.1],
        STEEL,
    );
    let asm = assemble(&mesh).unwrap();
    let modes = dense::generalized(&sparse::to_dense(&asm.k), &sparse::to_dense(&asm.m)).unwrap();
    let hz = modes.hz();
    let rigid = hz.iter().filter(|&&f| f < 1.0).count();
    assert_eq!(rigid, 6, "lowest frequencies {:?}", &hz[..8]);
    assert!(hz[6] > 100.0);
    // Sparse path with a negative shift finds the same.
    let opts = lanczos::LanczosOptions {
        sigma: -1e3,
        dense_below: 0,
        ..Default::default()
    };
    let lz = lanczos::lowest_modes(&asm.k, &asm.m, 10, &opts).unwrap();
    assert_eq!(
        lz.lambda.iter().filter(|&&l| lambda_to_hz(l) < 1.0).count(),
        6
    );
    for m in 6..10 {
        assert!((lz.lambda[m] - modes.lambda[m]).abs() < 1e-8 * modes.lambda[m]);
    }
}

#[test]
fn mass_properties_equal_geometry() {
    let mut mesh = Mesh::default();
    let (o, s) = ([1.0, 2.0, -3.0], [0.3, 0.2, 0.1]);
    add_block(&mut mesh, [3, 2, 2], o, s, STEEL);
    // A distorted but straight-edged mesh is still exact for mass; keep it regular here
    // and add a beam to check rotary terms too.
    let asm = assemble(&mesh).unwrap();
    let mp = mass_properties(&asm, &mesh.nodes_m);
    let m = STEEL.density_kgm3 * s[0] * s[1] * s[2];
    assert!((mp.mass_kg - m).abs() < 1e-12 * m);
    for i in 0..3 {
        let c = o[i] + s[i] / 2.0;
        assert!(
            (mp.cg_m[i] - c).abs() < 1e-12,
            "cg {i}: {} vs {c}",
            mp.cg_m[i]
        );
    }
    let ixx = m / 12.0 * (s[1] * s[1] + s[2] * s[2]);
    let iyy = m / 12.0 * (s[0] * s[0] + s[2] * s[2]);
    let izz = m / 12.0 * (s[0] * s[0] + s[1] * s[1]);
    for (i, e) in [ixx, iyy, izz].iter().enumerate() {
        assert!(
            (mp.inertia_kgm2[i][i] - e).abs() < 1e-9 * e,
            "I{i}{i}: {} vs {e}",
            mp.inertia_kgm2[i][i]
        );
    }
    assert!(mp.inertia_kgm2[0][1].abs() < 1e-9 * ixx);
}

#[test]
fn bad_meshes_are_typed_errors() {
    let mut mesh = Mesh::default();
    add_block(&mut mesh, [1, 1, 1], [0.0; 3], [1.0; 3], STEEL);
    mesh.hexes[0].nodes.swap(0, 1);
    mesh.hexes[0].nodes.swap(2, 3);
    assert!(matches!(
        assemble(&mesh),
        Err(MeshError::BadJacobian { elem: 0, .. })
    ));
    let mut mesh = Mesh::default();
    add_block(&mut mesh, [1, 1, 1], [0.0; 3], [1.0; 3], STEEL);
    mesh.hexes[0].nodes[3] = 99;
    assert!(matches!(
        assemble(&mesh),
        Err(MeshError::NodeOutOfRange { node: 99, .. })
    ));
    let mut mesh = Mesh::default();
    add_block(
        &mut mesh,
        [1, 1, 1],
        [0.0; 3],
        [1.0; 3],
        Material {
            poisson: 0.5,
            ..STEEL
        },
    );
    assert!(matches!(assemble(&mesh), Err(MeshError::BadMaterial(_))));
    let (mut mesh, _) = beam_cantilever(2);
    mesh.beams[0].orientation = [1.0, 0.0, 0.0];
    assert!(matches!(
        assemble(&mesh),
        Err(MeshError::BadBeam { elem: 0, .. })
    ));
}

/// Beam stress recovery: tip load P along +z on a cantilever of length L gives
/// σxx = −P (L − x) c_z / I_y at the top fibre (compression at the root), and an axial
/// load gives N/A.
#[test]
fn beam_stress_recovery_matches_bending_theory() {
    let (mesh, fixed) = beam_cantilever(10);
    let asm = assemble(&mesh).unwrap();
    let s = mesh.beams[0].section;
    let tip = asm.dofs.node6(10).unwrap();
    let p = 100.0;
    let mut f = vec![0.0; asm.dofs.n_dof()];
    f[tip[2]] = p;
    let u_bend = solve_clamped(&asm.k, &f, &fixed).unwrap();
    let mut f = vec![0.0; asm.dofs.n_dof()];
    f[tip[0]] = 1000.0;
    let u_axial = solve_clamped(&asm.k, &f, &fixed).unwrap();
    let st = nodal_stress(&mesh, &asm.dofs, &[&u_bend, &u_axial]);
    for node in [0usize, 3, 7] {
        let x = mesh.nodes_m[node][0];
        let exact = -p * (1.0 - x) * s.c_z_m / s.iy_m4;
        assert!(
            (st[0][node][0] - exact).abs() < 1e-6 * exact.abs(),
            "node {node}: {} vs {exact}",
            st[0][node][0]
        );
        assert!((st[1][node][0] - 1000.0 / s.area_m2).abs() < 1e-6 * 1000.0 / s.area_m2);
    }
}
