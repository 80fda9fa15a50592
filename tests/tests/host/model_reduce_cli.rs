//! `vpg model reduce` on Matrix Market files of a component built here (a free steel bar with
//! spiders at both ends): the frequencies it prints and the matrices it writes are the
//! library's Craig-Bampton reduction of the same matrices; bad inputs exit 2 naming the
//! problem and write nothing. (These were the vpg binary's unit tests, which cost a second
//! build of the binary for the test harness.)

use offline::cb;
use offline::fe::sparse::Csc;
use offline::fe::{Material, Mesh, Rbe2, add_block, assembly::assemble};
use offline::matrix_io::{self, CscMatrix, op4};
use std::path::Path;
use tests::{run_vpg, scratch_dir};

fn write_mtx(path: &Path, m: &Csc) {
    let d = offline::fe::sparse::to_dense(m);
    let c = CscMatrix::from_dense(&d);
    let mut f = std::fs::File::create(path).unwrap();
    matrix_io::mtx::write(&mut f, &c, true).unwrap();
}

/// A free steel bar with spiders at both ends, written as Matrix Market files.
fn bar_files(dir: &Path) -> (Csc, Csc, Vec<usize>) {
    let mut mesh = Mesh::default();
    add_block(
        &mut mesh,
        [6, 2, 1],
        [0.0; 3],
        [0.6, 0.05, 0.03],
        Material::STEEL,
    );
    let face = |x: f64, mesh: &Mesh| {
        (0..mesh.nodes_m.len())
            .filter(|&i| (mesh.nodes_m[i][0] - x).abs() < 1e-12)
            .collect::<Vec<_>>()
    };
    let (s0, s1) = (face(0.0, &mesh), face(0.6, &mesh));
    let m0 = mesh.add_node([0.0, 0.025, 0.015]);
    let m1 = mesh.add_node([0.6, 0.025, 0.015]);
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
    write_mtx(&dir.join("k.mtx"), &asm.k);
    write_mtx(&dir.join("m.mtx"), &asm.m);
    let text: Vec<String> = bd.iter().map(|d| d.to_string()).collect();
    std::fs::write(dir.join("b.txt"), text.join("\n")).unwrap();
    (asm.k, asm.m, bd)
}

/// `vpg model reduce` of the files in `dir` with 8 modes into `out` (exit code, stderr).
fn reduce(dir: &Path, out: &str) -> (i32, String) {
    let p = |f: &str| dir.join(f).to_str().unwrap().to_string();
    let (k, m, b, o, x) = (p("k.mtx"), p("m.mtx"), p("b.txt"), p(out), p("export"));
    let (code, _, err) = run_vpg(&[
        "model",
        "reduce",
        "--stiffness",
        &k,
        "--mass",
        &m,
        "--boundary",
        &b,
        "--modes",
        "8",
        "-o",
        &o,
        "--export-mtx",
        &x,
        "--seed",
        "1",
        "--quiet",
    ]);
    (code, err)
}

#[test]
fn reduces_matrix_market_files_like_the_library() {
    let dir = scratch_dir("model-reduce", "ok");
    let (k, m, bd) = bar_files(&dir);
    let (code, err) = reduce(&dir, "red.json");
    assert_eq!(code, 0, "{err}");
    let doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("red.json")).unwrap()).unwrap();
    let red = cb::reduce(&k, &m, &bd, 8, &Default::default()).unwrap();
    let orth = cb::orthogonalize(&red.m_cb, &red.k_cb, Some(red.fixed_lambda[0])).unwrap();
    assert_eq!(doc["rigid_modes"], 6);
    let hz: Vec<f64> = doc["orthogonal_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(hz.len(), 12 + 8);
    for (a, b) in hz.iter().zip(orth.hz()).skip(6) {
        assert!((a - b).abs() < 1e-6 * b, "{a} vs {b}");
    }
    assert_eq!(doc["fixed_interface_hz"].as_array().unwrap().len(), 8);
    // Exported M_cb reads back with M_qq = I.
    let mcb = matrix_io::read_matrix(&dir.join("export/mcb.mtx"), None).unwrap();
    assert_eq!(mcb.nrows, 20);
    assert!((mcb.get(12, 12) - 1.0).abs() < 1e-9 && mcb.get(12, 13).abs() < 1e-9);
    let (code, err) = reduce(&dir, "red.op4");
    assert_eq!(code, 0, "{err}");
    let mats = op4::parse(&std::fs::read(dir.join("red.op4")).unwrap(), "red.op4").unwrap();
    assert_eq!(mats.len(), 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_inputs_are_input_errors_without_output() {
    let dir = scratch_dir("model-reduce", "bad");
    bar_files(&dir);
    // Boundary DOF out of range: the file and line named.
    std::fs::write(dir.join("b.txt"), "0 1 2\n999999\n").unwrap();
    let (code, err) = reduce(&dir, "x.json");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("b.txt:2"), "{err}");
    // Boundary that does not hold the component: K_II singular.
    std::fs::write(dir.join("b.txt"), "0\n").unwrap();
    let (code, err) = reduce(&dir, "x.json");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("singular"), "{err}");
    // Non-symmetric K.
    std::fs::write(
        dir.join("k.mtx"),
        "%%MatrixMarket matrix coordinate real general\n2 2 2\n1 1 1.0\n1 2 5.0\n",
    )
    .unwrap();
    let (code, err) = reduce(&dir, "x.json");
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not symmetric"), "{err}");
    assert!(!dir.join("x.json").exists());
    // Output extension: a usage error.
    let (code, err) = reduce(&dir, "x.txt");
    assert_eq!(code, 2, "{err}");
    assert!(!dir.join("x.txt").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
