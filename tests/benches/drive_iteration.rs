//! Drive iteration benchmark (issue 18): the wall time of `vpg rig iterate` on the 60 s
//! case of the issue (the default car, an ISO class C road at 50 km/h, the four spindle
//! accelerations of a road-mode run as targets, the raw road profile as iteration 0),
//! stepped on the in-process vehicle rig: the identification (random-drive play, FRF,
//! inverse) and each iteration (its play and the correction after it), as the command's
//! report times them. Prints the figures and the machine's load, and writes
//! `$VPG_BENCH_OUT/drive_iteration.json` (default `target/bench-results/`).
//!
//! Run: `cargo build --release -p vpg && cargo bench -p tests --bench drive_iteration`
//! (the bench runs the release `vpg`). `VPG_BENCH_SECONDS` sets the target's length
//! (default 60 s).

use std::path::Path;
use std::time::Instant;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn vpg(args: &[&str]) -> String {
    let (code, out, err) = tests::run_vpg(args);
    assert_eq!(code, 0, "vpg {args:?}: {err}");
    out
}

fn main() {
    let seconds: f64 = std::env::var("VPG_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|s: &f64| s.is_finite() && *s >= 8.0)
        .unwrap_or(60.0);
    let bin = tests::vpg_bin();
    let target_dir = bin.parent().and_then(|p| p.parent()).unwrap().to_path_buf();
    let d = target_dir.join("drive-iteration-bench");
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let (m, road, log) = (
        d.join("car.vpgm"),
        d.join("road.crg"),
        d.join("road.vpglog"),
    );
    vpg(&["model", "build", "--default", "-o", s(&m), "--quiet"]);
    // 50 km/h for the target's length, and the car's length and a margin of road beyond.
    let length_m = (seconds * 50.0 / 3.6 + 60.0).ceil().to_string();
    vpg(&[
        "road",
        "generate",
        "iso",
        "--class",
        "C",
        "--length",
        &length_m,
        "--seed",
        "5",
        "-o",
        s(&road),
        "--quiet",
    ]);
    let dur = seconds.to_string();
    vpg(&[
        "rig",
        "run",
        "--model",
        s(&m),
        "--road",
        s(&road),
        "--speed-kmh",
        "50",
        "--duration",
        &dur,
        "--clock",
        "stepped",
        "--tire",
        "point",
        "--no-modes",
        "--log",
        s(&log),
        "--quiet",
        "--json",
    ]);
    let (target, raw) = (d.join("target.rsp"), d.join("raw.rsp"));
    for (channels, out) in [
        (
            "FL.spindle_az_mps2,FR.spindle_az_mps2,RL.spindle_az_mps2,RR.spindle_az_mps2",
            &target,
        ),
        ("FL.pan_m,FR.pan_m,RL.pan_m,RR.pan_m", &raw),
    ] {
        vpg(&[
            "log",
            "export",
            s(&log),
            "--format",
            "rpc3",
            "--channels",
            channels,
            "-o",
            s(out),
        ]);
    }
    let load_before = uptime();
    let t = Instant::now();
    let out = vpg(&[
        "rig",
        "iterate",
        "--model",
        s(&m),
        "--target",
        s(&target),
        "--initial-drive",
        s(&raw),
        "-o",
        s(&d.join("drive.rsp")),
        "--report",
        s(&d.join("report")),
        "--json",
        "--quiet",
    ]);
    let process_s = t.elapsed().as_secs_f64();
    let load_after = uptime();
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let timing = &j["timing_s"];
    let its: Vec<f64> = timing["iterations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let plays: Vec<f64> = timing["plays"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let mean = its.iter().sum::<f64>() / its.len().max(1) as f64;
    println!(
        "drive_iteration: {seconds} s target, {} plays, converged {}",
        j["plays"], j["converged"]
    );
    println!(
        "  identification {:.2} s (its play {:.2} s); iterations {} (mean {mean:.2} s per iteration); total {:.2} s in the command, {process_s:.2} s the process",
        timing["identification"].as_f64().unwrap(),
        plays.first().copied().unwrap_or(f64::NAN),
        its.iter()
            .map(|v| format!("{v:.2}"))
            .collect::<Vec<_>>()
            .join(" "),
        j["wall_s"].as_f64().unwrap()
    );
    for it in j["iterations"].as_array().unwrap() {
        println!(
            "  iteration {}: rms error {} damage ratio {}",
            it["iteration"], it["rms_error"], it["damage_ratio"]
        );
    }
    println!("  load before: {load_before}; after: {load_after}");
    let out_dir = std::env::var("VPG_BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| target_dir.join("bench-results"));
    std::fs::create_dir_all(&out_dir).unwrap();
    let result = serde_json::json!({
        "target_s": seconds,
        "plays": j["plays"],
        "converged": j["converged"],
        "identification_s": timing["identification"],
        "iteration_s": its,
        "play_s": plays,
        "mean_iteration_s": mean,
        "wall_s": j["wall_s"],
        "process_s": process_s,
        "iterations": j["iterations"],
        "load_before": load_before,
        "load_after": load_after,
    });
    let p = out_dir.join("drive_iteration.json");
    std::fs::write(&p, serde_json::to_string_pretty(&result).unwrap()).unwrap();
    println!("  wrote {}", p.display());
}

/// The machine's load averages (the benchmark runs on a shared machine).
fn uptime() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}
