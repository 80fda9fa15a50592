//! Reads the OpenCRG project's own sample files (written by its MATLAB tools) when the shared
//! reference folder is present; skips with a message otherwise (they are not ours to copy).

use profiles::crg;
use std::path::PathBuf;

fn samples() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/opencrg");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIP: {} not present; OpenCRG sample cross-check not run",
            dir.display()
        );
        None
    }
}

#[test]
fn every_sample_file_loads() {
    let Some(dir) = samples() else { return };
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("crg") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let bytes = std::fs::read(&path).unwrap();
        match crg::read(&bytes) {
            Ok(s) => {
                assert!(s.nu >= 2 && s.nv() >= 2, "{name}");
                n += 1;
            }
            // The file-reference examples hold no data of their own.
            Err(e @ crg::CrgError::Reference(_)) => eprintln!("{name}: {e}"),
            Err(e) => panic!("{name}: {e}"),
        }
    }
    assert!(n >= 12, "{n}");
}

#[test]
fn straight_sample_has_the_documented_grid() {
    let Some(dir) = samples() else { return };
    // handmade_straight_minimalist: 3 m × 22 m, 0.5 m × 1 m grid, centred v, 2 missing values.
    let s =
        crg::read(&std::fs::read(dir.join("handmade_straight_minimalist.crg")).unwrap()).unwrap();
    assert_eq!((s.nu, s.nv()), (23, 7));
    assert_eq!(s.v_m[0], -1.5);
    assert_eq!(s.v_m[6], 1.5);
    assert_eq!(s.missing(), 3);
    assert!((s.at(1, 3) - 0.0111111).abs() < 1e-7);
    // The commented version of the same road reads the same.
    let c = crg::read(&std::fs::read(dir.join("handmade_straight.crg")).unwrap()).unwrap();
    assert_eq!(c.z_m.len(), s.z_m.len());
    for (a, b) in c.z_m.iter().zip(&s.z_m) {
        assert!(a.is_nan() && b.is_nan() || (a - b).abs() < 1e-7);
    }
}

#[test]
fn measured_belgian_block_road_loads() {
    let Some(dir) = samples() else { return };
    let s = crg::read(&std::fs::read(dir.join("belgian_block.crg")).unwrap()).unwrap();
    assert_eq!((s.nu, s.nv()), (1001, 341));
    assert!((s.u0_m - 730.0).abs() < 1e-9 && (s.v_m[0] + 1.7).abs() < 1e-9);
    let frac = s.missing() as f64 / s.z_m.len() as f64;
    assert!(frac > 0.03 && frac < 0.10, "{frac}");
    // Round trip through our writer in KRBI keeps every value bit for bit.
    let back = crg::read(&crg::write(&s, crg::Encoding::Krbi, "copy").unwrap()).unwrap();
    assert_eq!(back.nu, s.nu);
    for (a, b) in back.z_m.iter().zip(&s.z_m) {
        assert!(a.is_nan() && b.is_nan() || a == b);
    }
}

#[test]
fn banking_channel_tilts_the_surface() {
    let Some(dir) = samples() else { return };
    // handmade_banked: row u = 2 m has banking 0.011 m/m: z += 0.011·v.
    let s = crg::read(&std::fs::read(dir.join("handmade_banked.crg")).unwrap()).unwrap();
    assert_eq!(s.v_m, vec![-1.5, -1.25, -1.0, 0.0, 1.0, 1.25, 1.5]);
    assert!((s.at(2, 6) - 0.0165).abs() < 1e-6, "{}", s.at(2, 6));
    assert!((s.at(2, 0) + 0.0165).abs() < 1e-6);
    assert!((s.at(2, 3) - 0.0111111).abs() < 1e-6);
}

#[test]
fn sloped_samples_match_the_asam_c_api() {
    let Some(dir) = samples() else { return };
    // Heights the ASAM OpenCRG C API (crgEvaluv2z after crgLoaderReadFile) returns for these
    // files; the slope of row i belongs to the interval ending at row i.
    for (file, u, v, z_capi) in [
        ("handmade_sloped.crg", 11.0, -1.0, 0.627_222_200_4),
        ("handmade_sloped.crg", 17.0, -1.5, 1.111_111_100_2),
        ("handmade_curved_banked_sloped.crg", 16.0, 1.0, 1.111),
        ("handmade_platform.crg", 1.3, 0.2, 1.349_999_964_2),
    ] {
        let s = crg::read(&std::fs::read(dir.join(file)).unwrap()).unwrap();
        let z = s.height_m(u, v);
        assert!(
            (z - z_capi).abs() < 1e-6,
            "{file} ({u}, {v}): {z} vs {z_capi}"
        );
    }
}
