//! Reading OP4 files written by MSC Nastran (and by pyyeti), every variant: ASCII and binary,
//! both endiannesses, dense / bigmat / nonbigmat, single / double, 32- and 64-bit words.
//! All variants hold the same 25 × 31 matrix `RMAT`, so they must agree with each other;
//! a few entries are also checked against the numbers printed in the ASCII files.

use offline::matrix_io::{self, CscMatrix, op4};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/op4")
        .join(name)
}

fn read(name: &str, mat: &str) -> CscMatrix {
    matrix_io::read_matrix(&data(name), Some(mat)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn max_rel_diff(a: &CscMatrix, b: &CscMatrix) -> f64 {
    assert_eq!((a.nrows, a.ncols), (b.nrows, b.ncols));
    let (da, db) = (a.to_dense(), b.to_dense());
    let scale = da.amax();
    (da - db).amax() / scale
}

#[test]
fn nastran_variants_agree() {
    let reference = read("double_dense_ascii.op4", "RMAT");
    assert_eq!((reference.nrows, reference.ncols), (25, 31));
    // Numbers as printed in the ASCII files (1-based row, column).
    assert_eq!(reference.get(6, 1), -4.062035008e2);
    assert_eq!(reference.get(13, 1), 2.102038380e3);
    assert_eq!(reference.get(15, 1), -1.166030979e3);
    assert_eq!(reference.get(4, 5), -2.448399364e3);
    assert_eq!(reference.get(21, 6), -3.113921888e1);
    assert_eq!(reference.get(0, 0), 0.0);
    assert_eq!(reference.nnz(), 32);

    // ASCII has 10 digits; binary double has all of them.
    let doubles = [
        ("double_bigmat_ascii_d.op4", "RMAT", 1e-9),
        ("double_dense_le.op4", "RMAT", 1e-9),
        ("double_bigmat_be.op4", "RMAT", 1e-9),
        ("double_nonbigmat_le.op4", "RMAT", 1e-9),
        ("single_bigmat_le_i64.op4", "RMATS", 1e-6),
        ("single_nonbigmat_ascii.op4", "RMATS", 1e-6),
        ("single_dense_be.op4", "RMATS", 1e-6),
        ("single_nonbigmat_be.op4", "RMATS", 1e-6),
    ];
    for (file, name, tol) in doubles {
        let m = read(file, name);
        let d = max_rel_diff(&m, &reference);
        assert!(d < tol, "{file}: max relative difference {d:e}");
        assert_eq!(m.nnz(), reference.nnz(), "{file}: sparsity pattern");
    }
    // The binary double files agree with each other to the last bit.
    let le = read("double_dense_le.op4", "RMAT");
    assert_eq!(le, read("double_bigmat_be.op4", "RMAT"));
    assert_eq!(le, read("double_nonbigmat_le.op4", "RMAT"));
    // Single-precision binary files are exactly representable in f32.
    let s = read("single_dense_be.op4", "RMATS");
    assert!(s.values.iter().all(|&v| (v as f32) as f64 == v));
}

#[test]
fn complex_matrices_are_listed_but_refused() {
    let bytes = std::fs::read(data("double_dense_le.op4")).unwrap();
    let mats = op4::parse(&bytes, "double_dense_le.op4").unwrap();
    let names: Vec<&str> = mats.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["RMAT", "CMAT", "RCMAT"]);
    assert_eq!(mats[1].mtype, 4);
    let e = matrix_io::read_matrix(&data("double_dense_le.op4"), Some("cmat"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("complex"), "{e}");
    // Without a name there is exactly one real matrix here.
    assert_eq!(
        matrix_io::read_matrix(&data("double_dense_le.op4"), None).unwrap(),
        read("double_dense_le.op4", "RMAT")
    );
}

#[test]
fn sixty_four_bit_binary_equals_ascii() {
    for name in ["R1", "R2", "R3"] {
        let a = read("rd.op4", name);
        let b = read("rdbin.op4", name);
        assert_eq!(a, b, "{name}");
    }
    let r1 = read("rd.op4", "R1");
    assert_eq!((r1.nrows, r1.ncols), (5, 6));
    assert_eq!(r1.get(0, 0), 1.233_140_833_282_189);
    assert_eq!(read("rd.op4", "R2").nnz(), 0);
}

#[test]
fn truncated_and_corrupt_binary_files_name_the_offset() {
    let bytes = std::fs::read(data("double_dense_le.op4")).unwrap();
    let cut = &bytes[..bytes.len() - 10];
    let e = op4::parse(cut, "cut.op4").unwrap_err().to_string();
    assert!(e.starts_with("cut.op4: byte offset "), "{e}");
    let mut bad = bytes.clone();
    bad[33] ^= 0x01; // the first column record's length marker (at 32, little-endian)
    let e = op4::parse(&bad, "bad.op4").unwrap_err().to_string();
    assert!(
        e.starts_with("bad.op4: byte offset ") && e.contains("marker"),
        "{e}"
    );
    let e = op4::parse(&[0, 0, 0, 7, 1, 2, 3, 4], "junk.op4")
        .unwrap_err()
        .to_string();
    assert!(e.contains("24 or 48"), "{e}");
}

#[test]
fn write_read_round_trip_through_files() {
    let m = read("double_dense_le.op4", "RMAT");
    let dir = std::env::temp_dir().join(format!("vpg-op4-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for layout in [op4::Op4Layout::Dense, op4::Op4Layout::Bigmat] {
        let p = dir.join("rt.op4");
        let mut f = std::fs::File::create(&p).unwrap();
        op4::write_ascii(&mut f, &[("RMAT", &m)], layout).unwrap();
        drop(f);
        assert_eq!(matrix_io::read_matrix(&p, None).unwrap(), m);
    }
    let p = dir.join("rt.mtx");
    let mut f = std::fs::File::create(&p).unwrap();
    matrix_io::mtx::write(&mut f, &m, false).unwrap();
    drop(f);
    assert_eq!(matrix_io::read_matrix(&p, None).unwrap(), m);
    std::fs::remove_dir_all(&dir).unwrap();
}
