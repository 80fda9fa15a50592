//! Reader checks: the three Nastran field formats, Abaqus, includes, and every kind of bad
//! input refused with its file, line and card.

use super::*;
use crate::fe::{self, Material};

const STEEL: Material = Material::STEEL;

fn nas(text: &str) -> Result<MeshModel, MeshIoError> {
    nastran::parse(text.as_bytes(), "t.bdf", &no_includes)
}

fn inp(text: &str) -> Result<MeshModel, MeshIoError> {
    abaqus::parse(text.as_bytes(), "t.inp", &no_includes)
}

fn err_text(r: Result<FeModel, MeshIoError>) -> String {
    match r {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// One 10-node tet written in small field (with an implicit exponent and a `+`
/// continuation), large field and free field: the same model.
#[test]
fn nastran_small_large_and_free_field_agree() {
    // Small field: 8-column fields, built so the columns are right.
    let sf = |f: &[&str]| -> String {
        let mut l = format!("{:<8}", f[0]);
        for x in &f[1..] {
            l.push_str(&format!("{x:>8}"));
        }
        l + "\n"
    };
    let mut small = String::from("$ one tet10\nBEGIN BULK\n");
    let c8 = ["0.", "1.0", ".5"];
    let idx = |v: f64| {
        if v == 0.0 {
            0
        } else if v == 1.0 {
            1
        } else {
            2
        }
    };
    let pts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.5, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.0, 0.5, 0.0],
        [0.0, 0.0, 0.5],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    for (i, p) in pts.iter().enumerate() {
        let id = (i + 1).to_string();
        small.push_str(&sf(&[
            "GRID",
            &id,
            "",
            c8[idx(p[0])],
            c8[idx(p[1])],
            c8[idx(p[2])],
        ]));
    }
    small.push_str(
        &(sf(&["CTETRA", "11", "1", "1", "2", "3", "4", "5", "6"])
            .trim_end()
            .to_string()
            + "+E1\n"),
    );
    small.push_str(&sf(&["+E1", "7", "8", "9", "10"]));
    small.push_str(&sf(&["PSOLID", "1", "2"]));
    // Implicit exponents, as Nastran writers squeeze numbers into 8 columns.
    small.push_str(&sf(&["MAT1", "2", "2.1+11", "", ".3", "7.85+3"]));
    small.push_str("ENDDATA\n");
    let mut large = String::from("BEGIN BULK\n");
    let coords = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.5, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.0, 0.5, 0.0],
        [0.0, 0.0, 0.5],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    for (i, c) in coords.iter().enumerate() {
        large.push_str(&format!(
            "GRID*   {:>16}{:>16}{:>16}{:>16}\n*       {:>16}\n",
            i + 1,
            "",
            format!("{:.6E}", c[0]),
            format!("{:.6E}", c[1]),
            format!("{:.6E}", c[2])
        ));
    }
    large.push_str(
        "CTETRA,11,1,1,2,3,4,5,6\n,7,8,9,10\nPSOLID,1,2\nMAT1*,2,2.1E11,,0.3\n*,7850.0\n",
    );
    let free = "BEGIN BULK\nCTETRA,11,1,1,2,3,4,5,6,+C1\n+C1,7,8,9,10\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3,7850.\n"
        .to_string()
        + &coords
            .iter()
            .enumerate()
            .map(|(i, c)| format!("GRID,{},,{},{},{}\n", i + 1, c[0], c[1], c[2]))
            .collect::<String>();
    let mut models = Vec::new();
    for (name, text) in [("small", small), ("large", large), ("free", free)] {
        let m = nas(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let fe = m.to_fe().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(fe.mesh.solids.len(), 1, "{name}");
        assert_eq!(fe.mesh.solids[0].kind, fe::SolidKind::Tet10, "{name}");
        let mat = fe.mesh.solids[0].material;
        assert_eq!(
            (mat.youngs_pa, mat.poisson, mat.density_kgm3),
            (2.1e11, 0.3, 7850.0),
            "{name}"
        );
        let mut x: Vec<(u64, [f64; 3])> = fe
            .node_ids
            .iter()
            .copied()
            .zip(fe.mesh.nodes_m.iter().copied())
            .collect();
        x.sort_by_key(|p| p.0);
        models.push((
            x,
            fe.mesh.solids[0]
                .nodes()
                .iter()
                .map(|&a| fe.node_ids[a])
                .collect::<Vec<_>>(),
        ));
    }
    assert_eq!(models[0], models[1]);
    assert_eq!(models[0], models[2]);
    assert_eq!(models[0].1, (1..=10).collect::<Vec<u64>>());
}

#[test]
fn nastran_connections_masses_constraints_and_sets() {
    let mut mesh = fe::Mesh::default();
    let grid = fe::add_tet_block(&mut mesh, [2, 1, 1], [0.0; 3], [0.2, 0.1, 0.1], STEEL, true);
    // Root face nodes (x = 0) as SET1 7.
    let root: Vec<usize> = (0..mesh.nodes_m.len())
        .filter(|&a| mesh.nodes_m[a][0] == 0.0)
        .collect();
    let mut deck = nastran::write_solids(&mesh, &STEEL, &[(7, root.clone())]);
    let n = mesh.nodes_m.len();
    let tip: Vec<usize> = (0..n).filter(|&a| mesh.nodes_m[a][0] == 0.2).collect();
    deck = deck.replace("ENDDATA\n", "");
    deck.push_str(&format!("GRID,{},,0.3,0.05,0.05\n", n + 1));
    deck.push_str(&format!("GRID,{},,0.3,0.05,0.06\n", n + 2));
    // RBE2 from node n+1 to the tip face, CONM2 on its master; RBE3 with a mass at n+2.
    let tip_ids: Vec<String> = tip.iter().map(|a| (a + 1).to_string()).collect();
    // Free field: 8 data fields a line (a 9th would be the continuation field).
    deck.push_str(&format!(
        "RBE2,90,{},123456,{}\n",
        n + 1,
        tip_ids[..5].join(",")
    ));
    deck.push_str(&format!("+,{}\n", tip_ids[5..].join(",")));
    deck.push_str(&format!("CONM2,91,{},,2.5\n", n + 1));
    deck.push_str(&format!(
        "RBE3,92,,{},123456,1.0,123,{},{}\n+,{}\n",
        n + 2,
        grid[1] + 1,
        grid[4] + 1,
        grid[10] + 1
    ));
    deck.push_str(&format!("CONM2,93,{},,1.5\n", n + 2));
    deck.push_str("SPC1,1,123,1,THRU,2\nPARAM,AUTOSPC,YES\nEIGRL,1,,,10\nENDDATA\n");
    let m = nas(&deck).unwrap();
    assert_eq!(m.ignored.len(), 2);
    let fe = m.to_fe().unwrap();
    assert_eq!(fe.mesh.spiders.len(), 1);
    assert_eq!(fe.mesh.spiders[0].slaves.len(), tip.len());
    assert_eq!(fe.mesh.point_masses.len(), 1);
    assert_eq!(fe.mesh.rbe3_masses.len(), 1);
    assert_eq!(fe.node_sets["7"], root);
    assert_eq!(fe.fixed.len(), 2);
    let (_, modes) = modes(&fe, Some("7"), 3).unwrap();
    let solid = STEEL.density_kgm3 * 0.2 * 0.1 * 0.1;
    assert!(
        (modes.mass_kg - (solid + 4.0)).abs() < 1e-9,
        "{}",
        modes.mass_kg
    );
}

#[test]
fn nastran_includes_and_case_control_sets() {
    let main = "SOL 103\nCEND\nSET 5 = 1 THRU 3,\n 4\nBEGIN BULK\nINCLUDE 'part.bdf'\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3,7850.\nENDDATA\n";
    let part = "GRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,0.,1.,0.\nGRID,4,,0.,0.,1.\nCTETRA,1,1,1,2,3,4\nFOO,1\n";
    let resolver = |name: &str, _from: &str| -> std::io::Result<(String, Vec<u8>)> {
        assert_eq!(name, "part.bdf");
        Ok(("part.bdf".into(), part.as_bytes().to_vec()))
    };
    // The unknown card in the included file is named with that file and line.
    let e = nastran::parse(main.as_bytes(), "main.bdf", &resolver)
        .unwrap_err()
        .to_string();
    assert!(e.contains("part.bdf:6: FOO"), "{e}");
    let part_ok = part.replace("FOO,1\n", "");
    let resolver = |_: &str, _: &str| -> std::io::Result<(String, Vec<u8>)> {
        Ok(("part.bdf".into(), part_ok.as_bytes().to_vec()))
    };
    let m = nastran::parse(main.as_bytes(), "main.bdf", &resolver).unwrap();
    let fe = m.to_fe().unwrap();
    assert_eq!(fe.node_sets["5"].len(), 4);
    assert_eq!(fe.element_counts["tet4"], 1);
    assert!(
        fe.warnings.iter().any(|w| w.contains("too stiff")),
        "{:?}",
        fe.warnings
    );
    // An include that cannot be read names the line.
    let e = nastran::parse(main.as_bytes(), "main.bdf", &no_includes)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("main.bdf:6: INCLUDE: cannot read part.bdf"),
        "{e}"
    );
}

#[test]
fn nastran_bad_decks_name_file_line_and_card() {
    let base =
        "BEGIN BULK\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,0.,1.,0.\nGRID,4,,0.,0.,1.\n";
    let good = format!("{base}CTETRA,9,1,1,2,3,4\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3,7850.\n");
    assert!(nas(&good).unwrap().to_fe().is_ok());
    // Unknown cards: all listed with their lines.
    let e = nas(&format!("{good}CELAS2,1,1.0\nPLOAD4,1\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.bdf:9: CELAS2") && e.contains("t.bdf:10: PLOAD4"),
        "{e}"
    );
    // Missing property and material.
    let e = nas(&format!(
        "{base}CTETRA,9,3,1,2,3,4\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("t.bdf:6: CTETRA 9: property 3 is not defined"),
        "{e}"
    );
    let e = nas(&format!("{base}CTETRA,9,1,1,2,3,4\nPSOLID,1,5\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.bdf:7: PSOLID 1: material 5 (MAT1) is not defined"),
        "{e}"
    );
    // Inverted element: named by its id.
    let e = err_text(
        nas(&format!(
            "{base}CTETRA,9,1,1,3,2,4\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3\n"
        ))
        .unwrap()
        .to_fe(),
    );
    assert!(e.contains("t.bdf:6: CTETRA 9: inverted"), "{e}");
    // Missing node.
    let e = err_text(
        nas(&format!(
            "{base}CTETRA,9,1,1,2,3,8\nPSOLID,1,2\nMAT1,2,2.1e11,,0.3\n"
        ))
        .unwrap()
        .to_fe(),
    );
    assert!(e.contains("CTETRA 9: node 8 is not defined"), "{e}");
    // A set naming no node, and SPC1 on nodes that do not exist.
    let e = err_text(nas(&format!("{good}SET1,4,77,78\n")).unwrap().to_fe());
    assert!(e.contains("t.bdf:9: set 4: node 77 is not defined"), "{e}");
    let e = err_text(nas(&format!("{good}SET1,4,70,THRU,80\n")).unwrap().to_fe());
    assert!(e.contains("set 4: names no node"), "{e}");
    // Shells assemble; a zero-area one is refused with the element named, and so is a
    // PSHELL without a thickness.
    let e = err_text(
        nas(&format!(
            "{base}CQUAD4,5,1,1,2,3,4\nPSHELL,1,2,0.002\nMAT1,2,2.1e11,,0.3\n"
        ))
        .unwrap()
        .to_fe(),
    );
    assert!(e.contains("t.bdf:6: CQUAD4 5: warped"), "{e}");
    let e = err_text(
        nas(&format!(
            "{base}CTRIA3,5,1,1,2,2\nPSHELL,1,2,0.002\nMAT1,2,2.1e11,,0.3\n"
        ))
        .unwrap()
        .to_fe(),
    );
    assert!(e.contains("t.bdf:6: CTRIA3 5: node 1 appears twice"), "{e}");
    let e = nas(&format!(
        "{base}CTRIA3,5,1,1,2,3\nPSHELL,1,2\nMAT1,2,2.1e11,,0.3\n"
    ))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("t.bdf:7: PSHELL") && e.contains("no thickness T"),
        "{e}"
    );
    nas(&format!(
        "{base}CTRIA3,5,1,1,2,3\nPSHELL,1,2,0.002\nMAT1,2,2.1e11,,0.3\n"
    ))
    .unwrap()
    .to_fe()
    .unwrap();
    // Malformed fields.
    let e = nas("BEGIN BULK\nGRID,x\n").unwrap_err().to_string();
    assert!(e.starts_with("t.bdf:2: GRID: field 2 (ID)"), "{e}");
    let e = nas("BEGIN BULK\nGRID,1,,a.b\n").unwrap_err().to_string();
    assert!(e.contains("GRID 1: field 4 (X1): expected a number"), "{e}");
    let e = nas("BEGIN BULK\nGRID,1,2,0.,0.,0.\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("coordinate systems are not supported"), "{e}");
    let e = nas("+,1,2\n").unwrap_err().to_string();
    assert!(e.contains("continuation line without a card"), "{e}");
    // Partial mid-side nodes.
    let e = nas("BEGIN BULK\nCTETRA,1,1,1,2,3,4,5\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("5-node CTETRA: not supported"), "{e}");
}

#[test]
fn abaqus_reads_what_vpg_writes_and_the_keywords() {
    let mut mesh = fe::Mesh::default();
    fe::add_tet_block(&mut mesh, [2, 1, 1], [0.0; 3], [0.2, 0.1, 0.1], STEEL, true);
    let root: Vec<usize> = (0..mesh.nodes_m.len())
        .filter(|&a| mesh.nodes_m[a][0] == 0.0)
        .collect();
    let text = abaqus::write_solids(&mesh, &STEEL, &[("root", root.clone())]);
    let text = text
        + "*NSET, NSET=FIRST, GENERATE\n1, 5, 2\n*NSET, NSET=BOTH\nFIRST, ROOT\n*BOUNDARY\nFIRST, 1, 3\n*STEP\n*FREQUENCY\n10\n*END STEP\n";
    let m = inp(&text).unwrap();
    assert_eq!(m.ignored.len(), 4); // *HEADING, *STEP, *FREQUENCY, *END STEP
    let fe = m.to_fe().unwrap();
    assert_eq!(fe.mesh.nodes_m, mesh.nodes_m);
    assert_eq!(fe.element_counts["tet10"], 12);
    assert_eq!(fe.node_sets["ROOT"], root);
    assert_eq!(fe.node_sets["FIRST"], vec![0, 2, 4]);
    let mut both: Vec<usize> = root.iter().copied().chain([0, 2, 4]).collect();
    both.sort();
    both.dedup();
    assert_eq!(fe.node_sets["BOTH"], both);
    assert_eq!(fe.fixed.len(), 3);
    let s = &fe.mesh.solids[0];
    assert_eq!(s.material, STEEL);
}

#[test]
fn abaqus_bad_inputs_name_file_line_and_keyword() {
    let base = "*NODE\n1, 0, 0, 0\n2, 1, 0, 0\n3, 0, 1, 0\n4, 0, 0, 1\n";
    let tail = "*MATERIAL, NAME=S\n*ELASTIC\n2.1e11, 0.3\n*DENSITY\n7850\n";
    let good = format!(
        "{base}*ELEMENT, TYPE=C3D4, ELSET=E\n7, 1, 2, 3, 4\n*SOLID SECTION, ELSET=E, MATERIAL=S\n{tail}"
    );
    assert!(inp(&good).unwrap().to_fe().is_ok());
    let e = inp(&format!("{good}*CONTACT PAIR\nA, B\n*SURFACE, NAME=X\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.inp:14: *CONTACT PAIR") && e.contains("t.inp:16: *SURFACE"),
        "{e}"
    );
    let e = inp(&format!(
        "{base}*ELEMENT, TYPE=C3D4, ELSET=E\n7, 1, 2, 3, 4\n{tail}"
    ))
    .unwrap_err()
    .to_string();
    assert!(e.contains("t.inp:7: C3D4 7: no section"), "{e}");
    let e = inp(&format!("{base}*ELEMENT, TYPE=C3D4, ELSET=E\n7, 1, 3, 2, 4\n*SOLID SECTION, ELSET=E, MATERIAL=S\n{tail}"))
        .unwrap()
        .to_fe()
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.inp:7: C3D4 7: inverted"), "{e}");
    let e = inp(&format!("{base}*ELEMENT, TYPE=C3D4, ELSET=E\n7, 1, 2, 3\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.inp:7: *ELEMENT: C3D4: expected an id and 4 nodes, found 4 numbers"),
        "{e}"
    );
    let e = inp(&format!("{base}*ELEMENT, TYPE=C3D20\n7, 1, 2, 3, 4\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("element type C3D20 is not supported"), "{e}");
    let e = inp(&format!("{good}*NSET, NSET=N\n99\n"))
        .unwrap()
        .to_fe()
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("set N: node 99 is not defined"), "{e}");
    let e = inp(&format!("{base}*ELEMENT, TYPE=S3, ELSET=E\n7, 1, 2, 2\n*SHELL SECTION, ELSET=E, MATERIAL=S\n0.002\n{tail}"))
        .unwrap()
        .to_fe()
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.inp:7: S3 7: node 1 appears twice"), "{e}");
    inp(&format!("{base}*ELEMENT, TYPE=S3, ELSET=E\n7, 1, 2, 3\n*SHELL SECTION, ELSET=E, MATERIAL=S\n0.002\n{tail}"))
        .unwrap()
        .to_fe()
        .unwrap();
    let e = inp("*PART, NAME=P\n*NODE\n1, 0, 0, 0\n*END PART\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.inp:1: *PART"), "{e}");
}

/// A cantilever of 20 CBARs (PBAR with I1 ≠ I2, orientation vector along global y): the
/// first bending frequency in each plane from Euler–Bernoulli with the right second moment
/// (I1 bends in the element x–y plane), and the first mode along y.
#[test]
fn nastran_cbar_cantilever_uses_i1_and_i2_in_their_planes() {
    let (l, a, i1, i2, j) = (1.0, 1e-4, 2e-9, 8e-9, 5e-9);
    let mut deck = String::from("BEGIN BULK\n");
    let n = 20;
    for k in 0..=n {
        deck.push_str(&format!(
            "GRID,{},,{},0.,0.\n",
            k + 1,
            l * k as f64 / n as f64
        ));
    }
    for k in 0..n {
        deck.push_str(&format!("CBAR,{},7,{},{},0.,1.,0.\n", k + 1, k + 1, k + 2));
    }
    deck.push_str(&format!(
        "PBAR,7,1,{a:e},{i1:e},{i2:e},{j:e}\nMAT1,1,2.1e11,,0.3,7850.\nSPC1,1,123456,1\n"
    ));
    let fe_model = nas(&deck).unwrap().to_fe().unwrap();
    let (asm, m) = modes(&fe_model, None, 4).unwrap();
    let f = |i: f64| {
        1.875_104_f64.powi(2) / (2.0 * std::f64::consts::PI * l * l)
            * (2.1e11 * i / (7850.0 * a)).sqrt()
    };
    let (fy, fz) = (f(i1), f(i2));
    assert!(
        (m.frequencies_hz[0] - fy).abs() < 2e-3 * fy,
        "{} vs {fy}",
        m.frequencies_hz[0]
    );
    assert!(
        (m.frequencies_hz[1] - fz).abs() < 2e-3 * fz,
        "{} vs {fz}",
        m.frequencies_hz[1]
    );
    let x: Vec<f64> = m.shapes.column(0).iter().copied().collect();
    let tip = asm.dofs.node_displacement(n, &x);
    assert!(
        tip[1].abs() > 1e3 * tip[2].abs(),
        "first mode not along y: {tip:?}"
    );
    // RBE2 CM = 123 on beam nodes is refused (it would have to leave rotations free).
    let bad = format!("{deck}GRID,99,,1.,0.,0.1\nRBE2,5,99,123,{}\n", n + 1);
    let e = err_text(nas(&bad).unwrap().to_fe());
    assert!(e.contains("RBE2 5: CM = 123 on node 21"), "{e}");
}

/// CHEXA and CPENTA (Nastran), C3D8 and C3D6 (Abaqus) read; bad masses named by their card.
#[test]
fn bricks_wedges_and_bad_masses() {
    let base = "BEGIN BULK\nGRID,1,,0.,0.,0.\nGRID,2,,1.,0.,0.\nGRID,3,,1.,1.,0.\nGRID,4,,0.,1.,0.\n\
GRID,5,,0.,0.,1.\nGRID,6,,1.,0.,1.\nGRID,7,,1.,1.,1.\nGRID,8,,0.,1.,1.\n\
PSOLID,1,2\nMAT1,2,2.1e11,,0.3,7850.\n";
    let fe = nas(&format!("{base}CHEXA,1,1,1,2,3,4,5,6\n+,7,8\n"))
        .unwrap()
        .to_fe()
        .unwrap();
    assert_eq!(fe.element_counts["hex8"], 1);
    let fe = nas(&format!(
        "{base}CPENTA,1,1,1,2,3,5,6,7\nCPENTA,2,1,1,3,4,5,7,8\n"
    ))
    .unwrap()
    .to_fe()
    .unwrap();
    assert_eq!(fe.element_counts["wedge6"], 2);
    let (_, m) = modes(&fe, None, 7).unwrap();
    assert!((m.mass_kg - 7850.0).abs() < 1e-9, "{}", m.mass_kg);
    assert!(
        m.frequencies_hz[5] < 1e-2 && m.frequencies_hz[6] > 100.0,
        "{:?}",
        m.frequencies_hz
    );
    // A CONM2 with rotary inertia on a solid node; an RBE3 on collinear nodes.
    let e = err_text(
        nas(&format!(
            "{base}CHEXA,1,1,1,2,3,4,5,6\n+,7,8\nCONM2,9,1,,1.\n+,1.,,1.,,,1.\n"
        ))
        .unwrap()
        .to_fe(),
    );
    assert!(e.contains("CONM2 9: rotary inertia on node 1"), "{e}");
    let e = nas(&format!("{base}CHEXA,1,1,1,2,3,4,5,6\n+,7,8\nGRID,20,,.5,.5,.5\nRBE3,9,,20,123456,1.0,123,1,2\nCONM2,10,20,,1.\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.bdf:15: RBE3 9: needs at least 3 independent nodes"),
        "{e}"
    );
    let inp = "*NODE\n1,0,0,0\n2,1,0,0\n3,0,1,0\n4,0,0,1\n5,1,0,1\n6,0,1,1\n\
*ELEMENT, TYPE=C3D6, ELSET=E\n1, 1, 2, 3, 4, 5, 6\n*SOLID SECTION, ELSET=E, MATERIAL=S\n\
*MATERIAL, NAME=S\n*ELASTIC\n2.1e11, 0.3\n*DENSITY\n7850\n";
    let fe = self::inp(inp).unwrap().to_fe().unwrap();
    assert_eq!(fe.element_counts["wedge6"], 1);
}

/// PBARL BAR (b along the element y, h along z) and PBEAML ROD cantilevers of 20 CBARs /
/// CBEAMs: first bending frequencies within 0.3 % of Euler–Bernoulli with I = h b³/12
/// (bending along y), b h³/12 (along z) and π r⁴/4; unsupported library types and bad
/// dimensions named by the card.
#[test]
fn nastran_library_sections_pbarl_pbeaml() {
    let (l, n) = (1.0, 20);
    let deck = |elem: &str, prop: &str| {
        let mut d = String::from("BEGIN BULK\n");
        for k in 0..=n {
            d.push_str(&format!(
                "GRID,{},,{},0.,0.\n",
                k + 1,
                l * k as f64 / n as f64
            ));
        }
        for k in 0..n {
            d.push_str(&format!(
                "{elem},{},7,{},{},0.,1.,0.\n",
                k + 1,
                k + 1,
                k + 2
            ));
        }
        d.push_str(prop);
        d.push_str("MAT1,1,2.1e11,,0.3,7850.\nSPC1,1,123456,1\n");
        d
    };
    let f = |i: f64, a: f64| {
        1.875_104_f64.powi(2) / (2.0 * std::f64::consts::PI * l * l)
            * (2.1e11 * i / (7850.0 * a)).sqrt()
    };
    let (b, h) = (0.01f64, 0.02f64);
    let fe_model = nas(&deck("CBAR", "PBARL,7,1,,BAR\n,0.01,0.02\n"))
        .unwrap()
        .to_fe()
        .unwrap();
    let (_, m) = modes(&fe_model, None, 2).unwrap();
    let (fy, fz) = (
        f(h * b.powi(3) / 12.0, b * h),
        f(b * h.powi(3) / 12.0, b * h),
    );
    assert!(
        (m.frequencies_hz[0] / fy - 1.0).abs() < 3e-3,
        "{:?} vs {fy}",
        m.frequencies_hz
    );
    assert!(
        (m.frequencies_hz[1] / fz - 1.0).abs() < 3e-3,
        "{:?} vs {fz}",
        m.frequencies_hz
    );
    let r = 0.01f64;
    let fe_model = nas(&deck("CBEAM", "PBEAML,7,1,,ROD\n,0.01\n"))
        .unwrap()
        .to_fe()
        .unwrap();
    let (_, m) = modes(&fe_model, None, 1).unwrap();
    let fr = f(
        std::f64::consts::PI * r.powi(4) / 4.0,
        std::f64::consts::PI * r * r,
    );
    assert!(
        (m.frequencies_hz[0] / fr - 1.0).abs() < 3e-3,
        "{:?} vs {fr}",
        m.frequencies_hz
    );
    let e = nas(&deck("CBAR", "PBARL,7,1,,HAT\n,0.01,0.02,0.001,0.01\n"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("PBARL 7: section type \"HAT\""), "{e}");
    let e = nas(&deck("CBAR", "PBARL,7,1,,BAR\n,0.01,-0.02\n"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("PBARL 7: BAR: DIM2 must be a dimension > 0"),
        "{e}"
    );
}

/// Gmsh MSH 4.1: physical groups (named and by tag, points and curves) as node sets; the
/// boundary triangles of a volume mesh give sets, not shells; tet10 mid-edge nodes in
/// Gmsh's order; bad files named with their lines.
#[test]
fn gmsh_reader_sets_types_and_errors() {
    use super::gmsh::{GmshOptions, parse};
    let thick_opts = || GmshOptions {
        shell_thickness_m: Some(0.002),
        ..Default::default()
    };
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzz/corpus/gmsh/");
    let read = |f: &str| std::fs::read(format!("{root}{f}")).unwrap();
    let opts = GmshOptions::default();
    let m = parse(&read("tet4.msh"), "tet4.msh", &opts).unwrap();
    let fe = m.to_fe().unwrap();
    assert_eq!(fe.element_counts["tet4"], 2);
    // The point group "tip" is node 4; the volume group "body part" all five nodes.
    assert_eq!(
        fe.node_sets["tip"]
            .iter()
            .map(|&i| fe.node_ids[i])
            .collect::<Vec<_>>(),
        [4]
    );
    assert_eq!(fe.node_sets["body part"].len(), 5);
    // tet10 with Gmsh's numbering: a unit corner tet of volume 1/6.
    let fe = parse(&read("tet10.msh"), "tet10.msh", &opts)
        .unwrap()
        .to_fe()
        .unwrap();
    let s = fe.mesh.solids[0];
    let x: Vec<[f64; 3]> = s.nodes().iter().map(|&a| fe.mesh.nodes_m[a]).collect();
    assert!((crate::fe::solid::volume(s.kind, &x) - 1.0 / 6.0).abs() < 1e-14);
    assert_eq!(x[8], [0.5, 0.0, 0.5], "mid-node of edge 1-3");
    // A quadratic face on it (Gmsh saves those for a physical surface) only marks nodes;
    // alone, as a quadratic shell, it is refused.
    let t10 = String::from_utf8(read("tet10.msh")).unwrap();
    let with_face = t10.replace(
        "1 1 1 1\n3 1 11 1\n",
        "2 2 1 2\n2 1 9 1\n2 1 2 3 5 6 7\n3 1 11 1\n",
    );
    let fe = parse(with_face.as_bytes(), "f.msh", &opts)
        .unwrap()
        .to_fe()
        .unwrap();
    assert_eq!(fe.element_counts.len(), 1, "{:?}", fe.element_counts);
    let only_face = t10.replace(
        "1 1 1 1\n3 1 11 1\n1 1 2 3 4 5 6 7 8 9 10\n",
        "1 1 1 1\n2 1 9 1\n2 1 2 3 5 6 7\n",
    );
    let e = parse(only_face.as_bytes(), "f.msh", &thick_opts())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("f.msh:31: $Elements: a quadratic (6-node) shell"),
        "{e}"
    );
    // A surface mesh: shells with the given thickness; the lines only give the group.
    let e = parse(&read("shell.msh"), "shell.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("shell.msh: a surface mesh (shells, first at line 35) needs a thickness"),
        "{e}"
    );
    let thick = GmshOptions {
        shell_thickness_m: Some(0.002),
        ..opts.clone()
    };
    let fe = parse(&read("shell.msh"), "shell.msh", &thick)
        .unwrap()
        .to_fe()
        .unwrap();
    assert_eq!(fe.element_counts["quad4"], 1);
    assert_eq!(fe.element_counts["tri3"], 2);
    assert_eq!(fe.node_sets["edge"].len(), 3);
    // Errors with lines.
    let text = String::from_utf8(read("tet4.msh")).unwrap();
    let bad = text.replace("1 0 0\n", "1 zero 0\n");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("b.msh:25: $Nodes: y: expected a finite number, found \"zero\""),
        "{e}"
    );
    let bad = text.replace("4.1 0 8", "2.2 0 8");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("b.msh:2: $MeshFormat: version 2.2"), "{e}");
    let bad = text.replace("4.1 0 8", "4.1 1 8");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("binary .msh files are not read"), "{e}");
    let bad = text.replace(
        "$EndElements\n",
        "$EndElements\n$Periodic\n0\n$EndPeriodic\n$Foo\n$EndFoo\n",
    );
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("b.msh:40: $Foo") && !e.contains("Periodic"),
        "{e}"
    );
    let bad = text.replace("2 1 2 3 4\n", "2 1 2 3 9\n");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap()
        .to_fe()
        .unwrap_err()
        .to_string();
    assert!(e.contains("b.msh:34: tet4 2: node 9 is not defined"), "{e}");
    let bad = text.replace("2 1 2 3 4\n", "2 1 3 2 4\n");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap()
        .to_fe()
        .unwrap_err()
        .to_string();
    assert!(e.contains("b.msh:34: tet4 2: inverted"), "{e}");
    let bad = text.replace("$EndNodes", "");
    let e = parse(bad.as_bytes(), "b.msh", &opts)
        .unwrap_err()
        .to_string();
    assert!(e.contains("b.msh:14: $Nodes: no $EndNodes"), "{e}");
}
