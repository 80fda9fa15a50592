//! `vpg road` end to end, per the contract: every model generates a file our reader (and so
//! the OpenCRG tools) load; `--seed` gives the same bytes; `psd` and `drive` print their JSON
//! keys; bad input exits 2, names the file and leaves no output behind.

use profiles::{crg, rpc3};
use tests::{run_vpg, scratch_dir};

fn json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout).unwrap_or_else(|e| panic!("{e}: {stdout}"))
}

#[test]
fn every_model_generates_a_loadable_road() {
    let d = scratch_dir("road", "models");
    for (model, extra) in [
        ("iso", &["--length", "20"][..]),
        ("gaussian", &["--length", "20"]),
        ("lma", &["--length", "20"]),
        ("hybrid", &["--length", "20"]),
        // Few long sections: the coherent synthesis is slow in a debug build.
        (
            "hybrid-3d",
            &[
                "--length", "10", "--dx", "0.05", "--width", "1", "--dv", "0.5",
            ],
        ),
        ("belgian", &["--length", "2", "--width", "1"]),
        ("pothole", &[]),
        ("curb", &[]),
        ("bump", &[]),
        ("cleat", &[]),
        ("washboard", &["--phase", "out"]),
    ] {
        let out = d.join(format!("{model}.crg"));
        let o = out.to_str().unwrap();
        let mut args = vec!["road", "generate", model, "-o", o, "--quiet"];
        args.extend_from_slice(extra);
        let (code, _, err) = run_vpg(&args);
        assert_eq!(code, 0, "{model}: {err}");
        let s = crg::read(&std::fs::read(&out).unwrap()).unwrap();
        assert!(s.nu > 100 && s.nv() >= 2, "{model}: {} x {}", s.nu, s.nv());
        let peak = s.z_m.iter().fold(0f32, |m, z| m.max(z.abs()));
        assert!(peak > 1e-4 && peak < 0.5, "{model}: peak {peak} m");
    }
}

#[test]
fn same_seed_same_bytes_in_every_encoding() {
    let d = scratch_dir("road", "seed");
    let gen_road = |name: &str, seed: &str, fmt: &str| {
        let out = d.join(name);
        let (code, _, err) = run_vpg(&[
            "road",
            "generate",
            "hybrid-3d",
            "--length",
            "15",
            "--dx",
            "0.05",
            "--width",
            "1",
            "--dv",
            "0.5",
            "--seed",
            seed,
            "--crg-format",
            fmt,
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "{err}");
        std::fs::read(out).unwrap()
    };
    for fmt in ["krbi", "kdbi", "lrfi", "ldfi"] {
        let a = gen_road(&format!("a_{fmt}.crg"), "4", fmt);
        let b = gen_road(&format!("b_{fmt}.crg"), "4", fmt);
        let c = gen_road(&format!("c_{fmt}.crg"), "5", fmt);
        assert_eq!(a, b, "{fmt}: same seed, other bytes");
        assert_ne!(a, c, "{fmt}: another seed gave the same road");
    }
    // The text encodings hold the binary ones' values to their field precision.
    let k = crg::read(&gen_road("k.crg", "4", "kdbi")).unwrap();
    let l = crg::read(&gen_road("l.crg", "4", "ldfi")).unwrap();
    for (x, y) in k.z_m.iter().zip(&l.z_m) {
        assert!((x - y).abs() <= 1e-9, "{x} vs {y}");
    }
}

#[test]
fn psd_and_drive_report_the_contract_keys() {
    let d = scratch_dir("road", "psd_drive");
    let road = d.join("iso_d.crg");
    let r = road.to_str().unwrap();
    let (code, _, err) = run_vpg(&[
        "road", "generate", "iso", "--class", "D", "--length", "400", "--dx", "0.05", "-o", r,
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let plot = d.join("psd.png");
    let (code, out, err) = run_vpg(&["road", "psd", r, "--plot", plot.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let j = json(&out);
    let n = j["n_cycles_per_m"].as_array().unwrap();
    assert_eq!(n.len(), j["psd_m3"].as_array().unwrap().len());
    let w = j["waviness_w"].as_f64().unwrap();
    assert!((w - 2.0).abs() < 0.25, "ISO one-slope road: w = {w}");
    assert_eq!(j["iso_class"], "D");
    // Gd(n0) and Gd(Ω0) are the same level: Gd(Ω) = Gd(n)/(2π) at n = Ω/(2π), w = 2.
    let (gn, go) = (
        j["gd_n0_m3"].as_f64().unwrap(),
        j["gd_omega0_m3"].as_f64().unwrap(),
    );
    let expect_go =
        gn * (1.0 / (2.0 * std::f64::consts::PI) / 0.1f64).powf(-w) / (2.0 * std::f64::consts::PI);
    assert!((go / expect_go - 1.0).abs() < 1e-6, "{go} vs {expect_go}");
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000);

    let rsp = d.join("drive.rsp");
    let (code, out, err) = run_vpg(&[
        "road",
        "drive",
        r,
        "--speed-kmh",
        "36",
        "--wheelbase",
        "2.5",
        "--track",
        "1.5",
        "--rate",
        "200",
        "-o",
        rsp.to_str().unwrap(),
        "--json",
        // Class D at 36 km/h is beyond the default rig (1.2 m/s, 80 m/s²): written only
        // when asked, flagged.
        "--allow-violations",
    ]);
    assert_eq!(code, 0, "{err}");
    let j = json(&out);
    assert_eq!(j["written"], true);
    assert!(!j["violations"].as_array().unwrap().is_empty());
    assert_eq!(j["dt_s"].as_f64().unwrap(), 0.005);
    let samples = j["samples"].as_u64().unwrap() as usize;
    assert!(samples > 7000, "{samples}");
    assert_eq!(j["channels"].as_array().unwrap().len(), 4);
    let th = rpc3::read(&std::fs::read(&rsp).unwrap()).unwrap();
    assert_eq!(th.names, ["FL", "FR", "RL", "RR"]);
    assert_eq!(th.time_type, "DRIVE");
    assert_eq!(th.data[0].len(), samples);
}

#[test]
fn bad_input_exits_2_and_leaves_no_file() {
    let d = scratch_dir("road", "bad");
    let out = d.join("x.crg");
    let o = out.to_str().unwrap();
    let (code, _, err) = run_vpg(&["road", "generate", "hybrid", "--dx", "0", "-o", o]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("dx"), "{err}");
    assert!(!out.exists(), "a refused road left a file behind");
    // A truncated binary road: the file and the byte offset are named.
    let good = d.join("good.crg");
    let (code, _, err) = run_vpg(&[
        "road",
        "generate",
        "hybrid",
        "--length",
        "20",
        "-o",
        good.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&good).unwrap();
    let cut = d.join("cut.crg");
    std::fs::write(&cut, &bytes[..bytes.len() - 4000]).unwrap();
    let (code, _, err) = run_vpg(&["road", "psd", cut.to_str().unwrap(), "--json"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("cut.crg") && err.contains("truncated"),
        "{err}"
    );
}

// The tests below were the vpg binary's unit tests (vpg/src/cmd/road.rs), which cost a
// second build of the whole binary for the test harness; they check the same through the
// binary the other tests run.

/// `vpg road ARGS... --quiet`: (exit code, stderr).
fn road(args: &[&str]) -> (i32, String) {
    let mut a = vec!["road"];
    a.extend_from_slice(args);
    a.push("--quiet");
    let (code, _, err) = run_vpg(&a);
    (code, err)
}

#[test]
fn every_model_generates_deterministically_at_the_asked_size() {
    let d = scratch_dir("road", "determinism");
    let models = [
        "iso",
        "gaussian",
        "lma",
        "hybrid",
        "hybrid-3d",
        "belgian",
        "pothole",
        "curb",
        "bump",
        "cleat",
        "washboard",
    ];
    let common = [
        "--length", "12", "--width", "1", "--dx", "0.02", "--dv", "0.25",
    ];
    for m in models {
        let gen_road = |name: &str, seed: &str| {
            let p = d.join(name);
            let mut args = vec!["generate", m, "-o", p.to_str().unwrap(), "--seed", seed];
            args.extend(common);
            let (code, err) = road(&args);
            assert_eq!(code, 0, "{m}: {err}");
            std::fs::read(p).unwrap()
        };
        let x = gen_road(&format!("{m}-a.crg"), "1");
        assert_eq!(
            x,
            gen_road(&format!("{m}-b.crg"), "1"),
            "{m}: same seed, same bytes"
        );
        let s = profiles::read_road(&d.join(format!("{m}-a.crg"))).unwrap();
        assert_eq!(s.nu, 601, "{m}");
        if !matches!(m, "pothole" | "curb" | "bump" | "cleat" | "washboard") {
            assert_ne!(gen_road(&format!("{m}-c.crg"), "2"), x, "{m}: other seed");
        }
    }
    // CSV output and every CRG encoding.
    let csv = d.join("w.csv");
    let (code, err) = road(&[
        "generate",
        "washboard",
        "-o",
        csv.to_str().unwrap(),
        "--length",
        "5",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with("u_m,z_m\n")
    );
    for f in ["krbi", "kdbi", "lrfi", "ldfi"] {
        let p = d.join(format!("p-{f}.crg"));
        let (code, err) = road(&[
            "generate",
            "pothole",
            "-o",
            p.to_str().unwrap(),
            "--crg-format",
            f,
        ]);
        assert_eq!(code, 0, "{f}: {err}");
        let s = profiles::read_road(&p).unwrap();
        let deepest = s.z_m.iter().fold(0.0f32, |a, z| a.min(*z));
        assert!((deepest + 0.07).abs() < 1e-6, "{f}: {deepest}");
    }
}

#[test]
fn a_long_class_d_road_classifies_as_d_and_its_drive_is_refused_unless_allowed() {
    let d = scratch_dir("road", "class_d_drive");
    let r = d.join("iso-d.crg");
    let (code, err) = road(&[
        "generate",
        "iso",
        "--class",
        "D",
        "--length",
        "2000",
        "--dx",
        "0.05",
        "-o",
        r.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let png = d.join("iso-d.png");
    let (code, err) = road(&["psd", r.to_str().unwrap(), "--plot", png.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    // The library's classifier on the file's centre section, independent of the CLI's.
    let mut s = profiles::read_road(&r).unwrap();
    s.fill_missing();
    let z = s.long_section(s.nearest_section(0.0));
    let fit = profiles::psd::classify(&z, 0.05).unwrap();
    assert_eq!(fit.iso_class, profiles::spectrum::IsoClass::D);
    let rsp = d.join("drive.rsp");
    let args = [
        "drive",
        r.to_str().unwrap(),
        "--speed-kmh",
        "72",
        "--wheelbase",
        "2.7",
        "--track",
        "1.5",
        "--rate",
        "200",
        "-o",
        rsp.to_str().unwrap(),
    ];
    // Class D at 72 km/h is more than the default rig can play (1.2 m/s, 80 m/s²):
    // refused (exit 1, a run-time refusal, not bad input), nothing written; with
    // --allow-violations it is written, flagged.
    let (code, err) = road(&args);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("limit ±"), "{err}");
    assert!(!rsp.exists());
    let mut flagged = args.to_vec();
    flagged.push("--allow-violations");
    let (code, err) = road(&flagged);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&rsp).unwrap();
    let recs = rpc3::header_records(&bytes).unwrap();
    assert!(recs.iter().any(|(k, _)| k == "DRIVE_LIMIT_VIOLATIONS"));
    let th = rpc3::read(&bytes).unwrap();
    assert_eq!(th.names, ["FL", "FR", "RL", "RR"]);
    assert_eq!(th.time_type, "DRIVE");
    // (2000 − 2.7) m at 20 m/s, 200 Hz.
    let expect = 1997.3 / 20.0 * 200.0 + 1.0;
    assert!(
        (th.data[0].len() as f64 - expect).abs() <= 1.0,
        "{}",
        th.data[0].len()
    );
}

#[test]
fn bad_road_inputs_exit_2_and_leave_no_file() {
    let d = scratch_dir("road", "bad2");
    let r = d.join("good.crg");
    let (code, err) = road(&["generate", "curb", "-o", r.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&r).unwrap();
    let cut = d.join("cut.crg");
    std::fs::write(&cut, &bytes[..bytes.len() - 500]).unwrap();
    let (code, err) = road(&["psd", cut.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("cut.crg") && err.contains("truncated"),
        "{err}"
    );
    let out = d.join("never.rsp");
    let (code, err) = road(&[
        "drive",
        cut.to_str().unwrap(),
        "--speed-kmh",
        "50",
        "--wheelbase",
        "2.7",
        "--track",
        "1.5",
        "--rate",
        "500",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!out.exists());
    let (code, err) = road(&["generate", "iso", "-o", d.join("x.txt").to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    let (code, err) = road(&[
        "generate",
        "iso",
        "--class",
        "Z",
        "-o",
        d.join("x.crg").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    let y = d.join("y.crg");
    let (code, err) = road(&[
        "generate",
        "hybrid",
        "--p",
        "1.5",
        "-o",
        y.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(!y.exists());
}
