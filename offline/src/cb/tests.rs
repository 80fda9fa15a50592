//! Craig-Bampton checks: exactness with all modes, upper bounds with fewer, the CB
//! identities, and orthogonalization with massless DOFs.

use super::component::{Component, ReduceOptions, reduce_component};
use super::*;
use crate::eigen::dense::generalized;
use crate::fe::assembly::{Assembled, assemble};
use crate::fe::sparse::to_dense;
use crate::fe::{Material, Mesh, Rbe2, add_block};

/// A free steel bar with rigid spiders on both end faces; returns the mesh, assembly and
/// boundary DOFs (the two masters).
fn bar(n: [usize; 3]) -> (Mesh, Assembled, Vec<usize>, [usize; 2]) {
    let (l, b, h) = (0.6, 0.05, 0.03);
    let mut mesh = Mesh::default();
    add_block(&mut mesh, n, [0.0; 3], [l, b, h], Material::STEEL);
    let face = |x: f64, mesh: &Mesh| {
        (0..mesh.nodes_m.len())
            .filter(|&i| (mesh.nodes_m[i][0] - x).abs() < 1e-12)
            .collect::<Vec<_>>()
    };
    let (s0, s1) = (face(0.0, &mesh), face(l, &mesh));
    let m0 = mesh.add_node([-0.02, b / 2.0, h / 2.0]);
    let m1 = mesh.add_node([l + 0.02, b / 2.0, h / 2.0]);
    mesh.spiders.push(Rbe2 {
        master: m0,
        slaves: s0,
    });
    mesh.spiders.push(Rbe2 {
        master: m1,
        slaves: s1,
    });
    let asm = assemble(&mesh).unwrap();
    let mut bd = asm.dofs.node6(m0).unwrap().to_vec();
    bd.extend(asm.dofs.node6(m1).unwrap());
    (mesh, asm, bd, [m0, m1])
}

#[test]
fn all_modes_kept_reproduces_full_model() {
    let (_, asm, bd, _) = bar([6, 2, 1]);
    let n = asm.dofs.n_dof();
    let ni = n - bd.len();
    let cb = reduce(&asm.k, &asm.m, &bd, ni, &Default::default()).unwrap();
    let orth = orthogonalize(&cb.m_cb, &cb.k_cb, cb.fixed_lambda.first().copied()).unwrap();
    let full = generalized(&to_dense(&asm.k), &to_dense(&asm.m)).unwrap();
    assert_eq!(orth.rigid_modes, 6);
    assert_eq!(orth.lambda.len(), full.lambda.len());
    let mut worst: f64 = 0.0;
    for i in 6..full.lambda.len() {
        worst = worst.max((orth.lambda[i] - full.lambda[i]).abs() / full.lambda[i]);
    }
    eprintln!("CB with all {ni} interior modes: worst relative eigenvalue error {worst:.2e}");
    assert!(worst < 1e-8, "worst relative eigenvalue error {worst:e}");
}

#[test]
fn fewer_modes_give_upper_bounds_and_cb_identities_hold() {
    let (_, asm, bd, _) = bar([8, 2, 2]);
    let nq = 12;
    let cb = reduce(&asm.k, &asm.m, &bd, nq, &Default::default()).unwrap();
    let nb = bd.len();
    let kscale = cb.k_cb.diagonal().max();
    for i in 0..nq {
        for j in 0..nq {
            let m = cb.m_cb[(nb + i, nb + j)];
            assert!(
                (m - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9,
                "M_qq[{i},{j}] = {m}"
            );
        }
        let kd = cb.k_cb[(nb + i, nb + i)];
        assert!(
            (kd - cb.fixed_lambda[i]).abs() < 1e-9 * cb.fixed_lambda[i],
            "K_qq diagonal {kd} vs {}",
            cb.fixed_lambda[i]
        );
        for b in 0..nb {
            assert!(
                cb.k_cb[(b, nb + i)].abs() < 1e-9 * kscale,
                "K_bq[{b},{i}] = {}",
                cb.k_cb[(b, nb + i)]
            );
        }
    }
    // Fixed-interface modes equal the clamped-interface eigenproblem.
    let bset: std::collections::HashSet<usize> = bd.iter().copied().collect();
    let imap: Vec<Option<usize>> = {
        let mut c = 0;
        (0..asm.dofs.n_dof())
            .map(|d| {
                (!bset.contains(&d)).then(|| {
                    c += 1;
                    c - 1
                })
            })
            .collect()
    };
    let ni = cb.interior.len();
    let kii = to_dense(&extract(&asm.k, &imap, &imap, ni, ni));
    let mii = to_dense(&extract(&asm.m, &imap, &imap, ni, ni));
    let fixed = generalized(&kii, &mii).unwrap();
    for i in 0..nq {
        assert!(
            (cb.fixed_lambda[i] - fixed.lambda[i]).abs() < 1e-8 * fixed.lambda[i],
            "fixed mode {i}"
        );
    }
    let orth = orthogonalize(&cb.m_cb, &cb.k_cb, Some(cb.fixed_lambda[0])).unwrap();
    let full = generalized(&to_dense(&asm.k), &to_dense(&asm.m)).unwrap();
    assert_eq!(orth.rigid_modes, 6);
    for i in 6..orth.lambda.len() {
        assert!(
            orth.lambda[i] >= full.lambda[i] * (1.0 - 1e-10),
            "mode {i}: {} below full {}",
            orth.lambda[i],
            full.lambda[i]
        );
    }
    // The first flexible modes are well captured (not merely bounded).
    assert!((orth.lambda[6] - full.lambda[6]) / full.lambda[6] < 1e-3);
    // Tᵀ M T = I and Tᵀ K T = diag(ω²).
    let tmt = orth.t.transpose() * &cb.m_cb * &orth.t;
    let tkt = orth.t.transpose() * &cb.k_cb * &orth.t;
    let lmax = orth.lambda.last().copied().unwrap();
    for i in 0..tmt.nrows() {
        for j in 0..tmt.ncols() {
            let e = if i == j { 1.0 } else { 0.0 };
            assert!((tmt[(i, j)] - e).abs() < 1e-9);
            let e = if i == j { orth.lambda[i] } else { 0.0 };
            assert!((tkt[(i, j)] - e).abs() < 1e-9 * lmax);
        }
    }
}

#[test]
fn sparse_path_matches_dense() {
    // Interior larger than the dense threshold: Cholesky + block Lanczos.
    let (_, asm, bd, _) = bar([30, 2, 2]);
    let cb = reduce(&asm.k, &asm.m, &bd, 20, &Default::default()).unwrap();
    assert!(cb.interior.len() > 400);
    let ni = cb.interior.len();
    let bset: std::collections::HashSet<usize> = bd.iter().copied().collect();
    let mut c = 0;
    let imap: Vec<Option<usize>> = (0..asm.dofs.n_dof())
        .map(|d| {
            (!bset.contains(&d)).then(|| {
                c += 1;
                c - 1
            })
        })
        .collect();
    let fixed = generalized(
        &to_dense(&extract(&asm.k, &imap, &imap, ni, ni)),
        &to_dense(&extract(&asm.m, &imap, &imap, ni, ni)),
    )
    .unwrap();
    for i in 0..20 {
        assert!(
            (cb.fixed_lambda[i] - fixed.lambda[i]).abs() < 1e-8 * fixed.lambda[i],
            "mode {i}: {} vs {}",
            cb.fixed_lambda[i],
            fixed.lambda[i]
        );
    }
}

#[test]
fn orthogonalization_copes_with_massless_dofs() {
    let (_, asm, bd, _) = bar([6, 2, 1]);
    let cb = reduce(&asm.k, &asm.m, &bd, 8, &Default::default()).unwrap();
    // Make boundary rotation DOF 3 massless, as in Nastran CB exports (M rank-deficient).
    let (mut m, k) = (cb.m_cb.clone(), cb.k_cb.clone());
    let z = 3;
    m.row_mut(z).fill(0.0);
    m.column_mut(z).fill(0.0);
    let orth = orthogonalize(&m, &k, Some(cb.fixed_lambda[0])).unwrap();
    assert_eq!(
        orth.lambda.len(),
        k.nrows() - 1,
        "one infinite-frequency direction dropped"
    );
    // Reference: condense the massless DOF statically, K* = K_rr − k_rz k_zr / k_zz.
    let keep: Vec<usize> = (0..k.nrows()).filter(|&i| i != z).collect();
    let ks = nalgebra::DMatrix::from_fn(keep.len(), keep.len(), |i, j| {
        let (a, b) = (keep[i], keep[j]);
        k[(a, b)] - k[(a, z)] * k[(z, b)] / k[(z, z)]
    });
    let ms = nalgebra::DMatrix::from_fn(keep.len(), keep.len(), |i, j| m[(keep[i], keep[j])]);
    // M of the condensed pencil is now positive definite: plain Cholesky reference.
    let l = nalgebra::Cholesky::new(ms.clone())
        .expect("condensed M is definite")
        .l();
    let li = l.clone().try_inverse().unwrap();
    let c = &li * &ks * li.transpose();
    let mut reference: Vec<f64> = nalgebra::SymmetricEigen::new((&c + c.transpose()) * 0.5)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    reference.sort_by(|a, b| a.total_cmp(b));
    assert_eq!(orth.rigid_modes, 6);
    for i in 6..reference.len() {
        assert!(
            (orth.lambda[i] - reference[i]).abs() < 1e-7 * reference[i],
            "mode {i}: {} vs {}",
            orth.lambda[i],
            reference[i]
        );
    }
}

#[test]
fn component_superelement_has_stress_shapes_and_mass() {
    let (mesh, _, _, [m0, m1]) = bar([6, 2, 1]);
    let c = Component {
        name: "bar".into(),
        mesh,
        boundary: vec![("a".into(), m0), ("b".into(), m1)],
    };
    let se = reduce_component(
        &c,
        &ReduceOptions {
            n_modes: 10,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(se.rigid_modes, 6);
    assert_eq!(se.orth_hz.len(), 22);
    assert_eq!(se.stress_shapes.len(), 22);
    let m = 7850.0 * 0.6 * 0.05 * 0.03;
    assert!((se.mass_kg - m).abs() < 1e-9 * m);
    // Rigid modes are stress-free; flexible ones are not.
    let vm = |k: usize| {
        se.stress_shapes[k]
            .iter()
            .map(crate::fe::stress::von_mises)
            .fold(0.0, f64::max)
    };
    let flex = vm(6);
    assert!(
        flex > 1e6,
        "first flexible mode peak stress {flex} Pa per unit modal coordinate"
    );
    for k in 0..6 {
        assert!(
            vm(k) < 1e-6 * flex,
            "rigid mode {k} carries stress {}",
            vm(k)
        );
    }
    assert!(!se.surface_nodes.is_empty() && se.surface_nodes.len() < se.nodes_m.len() + 1);
}
