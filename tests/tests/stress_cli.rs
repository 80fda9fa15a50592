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
    let n_sys = model.n_modes();
    // Component "arm": 2 modes following system modes 6 and 7, 5 nodes on a line.
    let mut map = vec![0.0; 2 * n_sys];
    map[6] = 1.0;
    map[n_sys + 7] = 1.0;
    let n_nodes = 5;
    let mut shapes = vec![0.0f32; 2 * n_nodes * 6];
    for n in 0..n_nodes {
        shapes[n * 6] = 1e9 * (n + 1) as f32; // mode 0: σxx
        shapes[6 * n_nodes + n * 6 + 3] = 5e8; // mode 1: τxy
    }
    model.components.push(rt_core::model::Component {
        name: "arm".into(),
        modes: 2,
        frequencies_hz: vec![50.0, 120.0],
        map,
        dof: 30,
        nodes_m: (0..n_nodes)
            .flat_map(|n| [0.1 * n as f64, 0.0, 0.0])
            .collect(),
        stress_shapes: shapes,
    });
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

    // A log from another model, an unknown component: exit 2, nothing written.
    model.name = "another car".into();
    let other = d.join("other.vpgm");
    std::fs::write(&other, model.encode().unwrap()).unwrap();
    let out2 = d.join("out2");
    let (code, _, err) = vpg(&[
        "stress",
        "--model",
        s(&other),
        "--log",
        s(&log),
        "--component",
        "arm",
        "-o",
        s(&out2),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("was written with model"), "{err}");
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
    std::fs::remove_dir_all(&d).unwrap();
}
