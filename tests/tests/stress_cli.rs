//! `vpg stress` end to end: the default car with a small synthetic flexible component
//! added, a short stepped rig run, then stress recovery from the run's log. The peak von
//! Mises stress is checked against a direct computation from the log; logs that do not
//! belong to the model are refused with exit code 2.

use std::path::Path;
use std::process::Command;

fn vpg(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(tests::vpg_bin()).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn stress_from_a_rig_run_log() {
    let d = std::env::temp_dir().join(format!("vpg-stress-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let base = d.join("base.vpgm");
    let (code, _, err) = vpg(&["model", "build", "--default", "-o", s(&base)]);
    assert_eq!(code, 0, "{err}");
    let mut model = rt_core::model::Model::decode(&std::fs::read(&base).unwrap()).unwrap();
    tests::add_arm(&mut model);
    let m = d.join("arm.vpgm");
    std::fs::write(&m, model.encode().unwrap()).unwrap();
    let road = d.join("road.crg");
    let (code, _, err) = vpg(&[
        "road",
        "generate",
        "iso",
        "-o",
        s(&road),
        "--class",
        "D",
        "--length",
        "40",
    ]);
    assert_eq!(code, 0, "{err}");
    let log = d.join("run.vpglog");
    let (code, _, err) = vpg(&[
        "rig",
        "run",
        "--model",
        s(&m),
        "--road",
        s(&road),
        "--speed-kmh",
        "50",
        "--duration",
        "0.5",
        "--clock",
        "stepped",
        "--log",
        s(&log),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");

    let out = d.join("out");
    let (code, stdout, err) = vpg(&[
        "stress",
        "--model",
        s(&m),
        "--log",
        s(&log),
        "--component",
        "arm",
        "-o",
        s(&out),
        "--json",
        "--quasi-static",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["component"], "arm");
    assert_eq!(v["nodes"], 5);
    assert_eq!(v["hot_spots"].as_array().unwrap().len(), 5);
    for f in ["stress.vtu", "damage.png", "summary.json"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let vtu = std::fs::read_to_string(out.join("stress.vtu")).unwrap();
    assert!(vtu.contains(r#"NumberOfPoints="5""#) && vtu.contains(r#"Name="damage""#));

    // Direct: node 4 has σxx = 5e9 η0, τxy = 5e8 η1 with η = map·q from the log.
    let parsed = rt_core::log::parse(&std::fs::read(&log).unwrap()).unwrap();
    let vm_direct = parsed
        .modal_rows()
        .iter()
        .map(|(_, q)| {
            let (e0, e1) = (q[6] as f64, q[7] as f64);
            let (sx, txy) = (5e9 * e0, 5e8 * e1);
            (sx * sx + 3.0 * txy * txy).sqrt()
        })
        .fold(0.0, f64::max);
    assert!(vm_direct > 0.0);
    let node4 = v["hot_spots"]
        .as_array()
        .unwrap()
        .iter()
        .find(|h| h["node"] == 4)
        .unwrap();
    let vm = node4["von_mises_pa"].as_f64().unwrap();
    assert!((vm / vm_direct - 1.0).abs() < 1e-6, "{vm} vs {vm_direct}");
    assert!((node4["x_m"].as_f64().unwrap() - 0.4).abs() < 1e-12);

    // A log from another model: exit 2, nothing written, both checksums named. Model B
    // differs from A only in name; model C only in one stress-shape value (same name, same
    // modes), which only the checksum can tell.
    let crc_a = rt_core::model::file_crc32(&std::fs::read(&m).unwrap()).unwrap();
    let out2 = d.join("out2");
    let mut variants = Vec::new();
    let mut b = model.clone();
    b.name = "another car".into();
    variants.push(("b", b));
    let mut c = model.clone();
    c.components.last_mut().unwrap().stress_shapes[0] *= 1.01;
    variants.push(("c", c));
    for (tag, other) in variants {
        let bytes = other.encode().unwrap();
        let crc_b = rt_core::model::file_crc32(&bytes).unwrap();
        assert_ne!(crc_a, crc_b);
        let path = d.join(format!("{tag}.vpgm"));
        std::fs::write(&path, bytes).unwrap();
        let (code, _, err) = vpg(&[
            "stress",
            "--model",
            s(&path),
            "--log",
            s(&log),
            "--component",
            "arm",
            "-o",
            s(&out2),
        ]);
        assert_eq!(code, 2, "{tag}: {err}");
        assert!(
            err.contains(&format!("{crc_a:#010x}"))
                && err.contains(&format!("{crc_b:#010x}"))
                && err.contains("does not belong to"),
            "{tag}: {err}"
        );
        assert!(!out2.exists());
    }
    let (code, _, err) = vpg(&[
        "stress",
        "--model",
        s(&m),
        "--log",
        s(&log),
        "--component",
        "lca",
        "-o",
        s(&out2),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("no flexible component \"lca\"") && err.contains("arm"),
        "{err}"
    );
    assert!(!out2.exists());
    // The same log with cycle 100's modal records dropped (a gap), or with cycles 100 and 101
    // swapped (out of order): refused by name, nothing written.
    let parsed = rt_core::log::parse(&std::fs::read(&log).unwrap()).unwrap();
    let rewrite = |edit: &dyn Fn(&rt_core::log::Record) -> Option<rt_core::log::Record>| {
        let mut bytes = rt_core::log::file_header().to_vec();
        rt_core::log::encode_frame(
            &rt_core::log::Record::Header(parsed.header.clone()),
            &mut bytes,
        );
        for r in &parsed.records {
            if let Some(r) = edit(r) {
                rt_core::log::encode_frame(&r, &mut bytes);
            }
        }
        bytes
    };
    use rt_core::log::Record;
    let gap = rewrite(&|r| match r {
        Record::Modal { cycle: 100, .. } => None,
        r => Some(r.clone()),
    });
    let swapped = rewrite(&|r| match r {
        Record::Modal {
            cycle,
            offset,
            vals,
        } if *cycle == 100 || *cycle == 101 => Some(Record::Modal {
            cycle: 201 - cycle,
            offset: *offset,
            vals: vals.clone(),
        }),
        r => Some(r.clone()),
    });
    for (tag, bytes, want) in [
        (
            "gap",
            gap,
            "1 cycles of modal coordinates are missing (dropped) after cycle 99",
        ),
        ("swapped", swapped, "cycle 100 follows cycle 101"),
    ] {
        let bad = d.join(format!("{tag}.vpglog"));
        std::fs::write(&bad, bytes).unwrap();
        let (code, _, err) = vpg(&[
            "stress",
            "--model",
            s(&m),
            "--log",
            s(&bad),
            "--component",
            "arm",
            "-o",
            s(&out2),
        ]);
        assert_eq!(code, 2, "{tag}: {err}");
        assert!(err.contains(want), "{tag}: {err}");
        assert!(!out2.exists());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// Numbers of the `DataArray` named `name` in a VTU file (our own ASCII layout).
fn vtu_array(xml: &str, name: &str) -> Vec<f64> {
    let tag = format!("Name=\"{name}\"");
    let start = xml.find(&tag).unwrap_or_else(|| panic!("no {name}"));
    let body = start + xml[start..].find('>').unwrap() + 1;
    let end = body + xml[body..].find("</DataArray>").unwrap();
    xml[body..end]
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect()
}

/// The volume a closed surface of triangles encloses, Σ (x_c · n) A / 3 (divergence
/// theorem): positive when every triangle faces outwards.
fn enclosed_volume(p: &[f64], tri: &[u32]) -> f64 {
    let x = |a: u32| {
        let a = a as usize;
        [p[3 * a], p[3 * a + 1], p[3 * a + 2]]
    };
    tri.chunks(3)
        .map(|t| {
            let (a, b, c) = (x(t[0]), x(t[1]), x(t[2]));
            // a · (b × c) / 6 is the signed volume of the tetrahedron (0, a, b, c).
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

#[test]
fn flexible_lca_solid_cells_and_surface_fatigue() {
    let d = tests::scratch_dir("stress", "lca");
    // The default car has flexible front LCAs (the forged tet10 arm, Craig-Bampton reduced).
    let m = d.join("car.vpgm");
    let (code, _, err) = tests::run_vpg(&["model", "build", "--default", "-o", s(&m)]);
    assert_eq!(code, 0, "{err}");
    let model = rt_core::model::Model::decode(&std::fs::read(&m).unwrap()).unwrap();
    // Both LCAs carry their surface triangles (closed, facing outwards on the mirrored
    // right one too: they enclose the arm's volume, 5.046 kg of steel) and a fatigue
    // surface that leaves the interior nodes out.
    assert!(model.components.len() >= 2);
    for c in &model.components {
        let n_nodes = c.nodes_m.len() / 3;
        let mesh = &c.mesh;
        assert!(mesh.hex8.is_empty(), "{}", c.name);
        assert!(
            mesh.tri3.len() >= 3 * 1000,
            "{}: {} triangles",
            c.name,
            mesh.tri3.len() / 3
        );
        let v = enclosed_volume(&c.nodes_m, &mesh.tri3);
        assert!(
            (v * 7850.0 / 5.046 - 1.0).abs() < 1e-3,
            "{}: the surface encloses {v} m^3",
            c.name
        );
        let ns = mesh.surface_nodes.len();
        assert!(
            ns > n_nodes / 2 && ns < n_nodes,
            "{}: {ns} of {n_nodes}",
            c.name
        );
    }
    let lca = &model.components[0];
    let surface: Vec<usize> = lca.mesh.surface_nodes.iter().map(|&k| k as usize).collect();

    let road = tests::write_track(&d, "road.csv", 4000, |u| 0.01 * (7.0 * u).sin());
    let log = d.join("run.vpglog");
    let (code, _, err) = tests::run_vpg(&[
        "rig",
        "run",
        "--model",
        s(&m),
        "--road",
        s(&road),
        "--speed-kmh",
        "50",
        "--duration",
        "0.4",
        "--clock",
        "stepped",
        "--log",
        s(&log),
    ]);
    assert_eq!(code, 0, "{err}");
    let out = d.join("out");
    let (code, stdout, err) = tests::run_vpg(&[
        "stress",
        "--model",
        s(&m),
        "--log",
        s(&log),
        "--component",
        &lca.name,
        "-o",
        s(&out),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let n_tri = lca.mesh.tri3.len() / 3;
    assert_eq!(v["surface_nodes"], surface.len());
    assert_eq!(v["cells"]["hex8"], 0);
    assert_eq!(v["cells"]["tri3"], n_tri);
    for h in v["hot_spots"].as_array().unwrap() {
        let k = h["node"].as_u64().unwrap() as usize;
        assert!(
            surface.binary_search(&k).is_ok(),
            "hot spot {k} not on the surface"
        );
    }

    // The VTU: the surface triangles (type 5) with the model's connectivity, point data
    // per node, damage only where fatigue was evaluated.
    let xml = std::fs::read_to_string(out.join("stress.vtu")).unwrap();
    let n_nodes = lca.nodes_m.len() / 3;
    assert!(xml.contains(&format!(
        r#"NumberOfPoints="{n_nodes}" NumberOfCells="{n_tri}""#
    )));
    assert_eq!(vtu_array(&xml, "types"), vec![5.0; n_tri]);
    let offsets: Vec<f64> = (1..=n_tri).map(|c| 3.0 * c as f64).collect();
    assert_eq!(vtu_array(&xml, "offsets"), offsets);
    let conn: Vec<u32> = vtu_array(&xml, "connectivity")
        .iter()
        .map(|&x| x as u32)
        .collect();
    assert_eq!(conn, lca.mesh.tri3);
    let flag = vtu_array(&xml, "surface");
    let damage = vtu_array(&xml, "damage");
    assert_eq!(flag.len(), n_nodes);
    assert_eq!(damage.len(), n_nodes);
    assert_eq!(vtu_array(&xml, "critical_plane_normal").len(), 3 * n_nodes);
    for k in 0..n_nodes {
        let on = surface.binary_search(&k).is_ok();
        assert_eq!(flag[k], if on { 1.0 } else { 0.0 });
        if !on {
            assert_eq!(damage[k], 0.0, "interior node {k} evaluated");
        }
    }
    assert!(damage.iter().any(|&x| x > 0.0));

    // An independent reader (meshio), where installed.
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/check_vtu.py");
    match std::process::Command::new("python3")
        .arg(&script)
        .arg(&out)
        .output()
    {
        Ok(o) if o.status.code() == Some(3) => {
            eprintln!(
                "SKIPPED meshio cross-check: {}",
                String::from_utf8_lossy(&o.stderr)
            )
        }
        Ok(o) => assert!(
            o.status.success(),
            "check_vtu.py: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => eprintln!("SKIPPED meshio cross-check: no python3 ({e})"),
    }
    std::fs::remove_dir_all(&d).unwrap();
}
