//! Built-in components: sizes, mass, rigid modes and the BiW's global modes.

use super::*;
use crate::cb::component::{ReduceOptions, reduce_component};
use crate::eigen::dense::generalized;
use crate::fe::assembly::assemble;
use crate::fe::sparse::to_dense;

#[test]
fn lca_density_range_and_mass() {
    let coarse = lca::build(&lca::LcaParams::for_fidelity(Fidelity::Coarse));
    let asm = assemble(&coarse.mesh).unwrap();
    let n = asm.dofs.n_dof();
    assert!((1500..4000).contains(&n), "coarse LCA has {n} DOF");
    // Mass equals density × the volume of the meshed cells.
    let p = lca::LcaParams::for_fidelity(Fidelity::Coarse);
    let vol: f64 = coarse.mesh.hexes.len() as f64 * p.mesh_size_m * p.mesh_size_m * p.thickness_m
        / p.layers as f64;
    let mp = crate::fe::mass_props::mass_properties(&asm, &coarse.mesh.nodes_m);
    assert!((mp.mass_kg - 7850.0 * vol).abs() < 1e-9 * mp.mass_kg);
    assert!(
        (2.0..6.0).contains(&mp.mass_kg),
        "LCA mass {} kg",
        mp.mass_kg
    );
    // The fine (benchmark) mesh reaches 100k DOF: count nodes without assembling.
    let fine = lca::build(&lca::LcaParams::fine());
    assert!(
        fine.mesh.nodes_m.len() * 3 >= 100_000,
        "fine LCA {} DOF",
        fine.mesh.nodes_m.len() * 3
    );
}

#[test]
fn free_lca_has_six_rigid_modes_and_reduces() {
    let c = lca::build(&lca::LcaParams::for_fidelity(Fidelity::Coarse));
    let se = reduce_component(
        &c,
        &ReduceOptions {
            n_modes: 12,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(se.rigid_modes, 6);
    assert_eq!(se.boundary.len(), 3);
    assert_eq!(se.stress_shapes.len(), se.orth_hz.len());
    assert!(
        se.orth_hz[6] > 100.0,
        "first free LCA mode {} Hz",
        se.orth_hz[6]
    );
}

#[test]
fn beam_components_free_modes() {
    for kind in [Kind::Strut, Kind::Subframe, Kind::TieRod, Kind::RearAxle] {
        let c = kind.build(Fidelity::Coarse);
        let asm = assemble(&c.mesh).unwrap();
        let modes = generalized(&to_dense(&asm.k), &to_dense(&asm.m)).unwrap();
        let rigid = modes.hz().iter().filter(|&&f| f < 1.0).count();
        assert_eq!(rigid, 6, "{}: {:?}", kind.name(), &modes.hz()[..8]);
    }
}

#[test]
fn thesis_scale_has_table_2_1_interior_dofs() {
    for kind in Kind::ALL {
        let c = kind.build(Fidelity::ThesisScale);
        let asm = assemble(&c.mesh).unwrap();
        let interior = asm.dofs.n_dof() - 6 * c.boundary.len();
        assert!(
            interior >= table_2_1_modes(kind),
            "{}: {interior} interior DOF",
            kind.name()
        );
    }
}

#[test]
fn biw_first_global_modes_in_table_5_1_range() {
    let c = biw::build(Fidelity::Standard);
    let asm = assemble(&c.mesh).unwrap();
    let opts = crate::eigen::lanczos::LanczosOptions {
        sigma: -10.0,
        ..Default::default()
    };
    let modes = crate::eigen::lanczos::lowest_modes(&asm.k, &asm.m, 13, &opts).unwrap();
    let hz = modes.hz();
    assert!(hz[5] < 1.0 && hz[6] > 1.0, "{hz:?}");
    let mp = crate::fe::mass_props::mass_properties(&asm, &c.mesh.nodes_m);
    eprintln!("BiW mass {:.1} kg, free modes {:?}", mp.mass_kg, &hz[6..]);
    // Table 5.1 (simulated): 30, 39, 44, 45, 51, 53, 66 Hz.
    assert!(
        (24.0..36.0).contains(&hz[6]),
        "first global mode {} Hz",
        hz[6]
    );
    assert!(
        (50.0..80.0).contains(&hz[12]),
        "seventh global mode {} Hz",
        hz[12]
    );
}

#[test]
fn lca_at_hard_points_puts_interfaces_on_them() {
    let pts = [
        ("lca_front", [0.1, 0.35, 0.2]),
        ("lca_rear", [-0.25, 0.37, 0.22]),
        ("ball_joint", [0.0, 0.72, 0.15]),
    ];
    let se = superelement_at("lca", &pts, Some(10), Some("coarse")).unwrap();
    for (b, (name, p)) in se.boundary.iter().zip(pts) {
        assert_eq!(b.name, name);
        for i in 0..3 {
            assert!((b.position_m[i] - p[i]).abs() < 1e-12);
        }
    }
    assert_eq!(se.rigid_modes, 6);
    assert!(
        superelement_at("lca", &pts[..2], None, None)
            .unwrap_err()
            .contains("ball_joint")
    );
    let line = [
        ("lca_front", [0.0, 0.0, 0.0]),
        ("lca_rear", [0.5, 0.0, 0.0]),
        ("ball_joint", [1.0, 0.0, 0.0]),
    ];
    assert!(
        superelement_at("lca", &line, None, None)
            .unwrap_err()
            .contains("collinear")
    );
    let rod = superelement_at(
        "tie_rod",
        &[("a", [0.0; 3]), ("b", [0.0, 0.3, 0.0])],
        Some(6),
        Some("coarse"),
    )
    .unwrap();
    assert_eq!(rod.rigid_modes, 6);
    assert!(superelement_at("knuckle", &pts, None, None).is_err());
}
