//! The built thesis-scale car on the rig: the whole `vpg rig run` cycle and the plant's own
//! step, 4 flexible tires, class C road at 50 km/h, stepped on the loopback rig, for
//! - the synthetic thesis-size car (`rt_core::synth`, every mode integrated),
//! - the car built from `vehicles/thesis_scale.toml` at the default residual-flexibility
//!   cutoff,
//! - the same file with every mode integrated (`--dynamic-below-hz inf`, the reference),
//!
//! then the 40 s event with the built car, stepped (wall time) and on the realtime clock
//! (overruns). The built model is cached under `target/thesis-bench/` (its build takes
//! minutes). Run: `cargo bench -p tests --bench thesis_cycle`; `VPG_BENCH_SECONDS` sets
//! the length of the timed runs (default 10 s of road).

use std::path::{Path, PathBuf};
use std::time::Instant;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn vpg(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = tests::run_vpg(args);
    // A realtime run that a busy machine safe-stops (exit 1, overrun burst) is a result of
    // the benchmark, reported with its state; anything else is a failure.
    let v: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("vpg {args:?}: {e}: {out}: {err}"));
    let safe_stop = code == 1 && v["state"] == "safe_stop";
    assert!(code == 0 || safe_stop, "vpg {args:?}: exit {code}: {err}");
    v
}

fn main() {
    let bin = tests::vpg_bin();
    let target = bin.parent().and_then(|p| p.parent()).unwrap().to_path_buf();
    let cache = target.join("thesis-bench");
    std::fs::create_dir_all(&cache).unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let thesis = cache.join("thesis.vpgm");
    let stale = std::fs::read(&thesis)
        .ok()
        .is_none_or(|b| rt_core::model::Model::decode(&b).is_err());
    if stale {
        eprintln!("thesis_cycle: building {} (minutes) ...", thesis.display());
        let t = Instant::now();
        let cfg = repo.join("vehicles/thesis_scale.toml");
        vpg(&["model", "build", s(&cfg), "-o", s(&thesis), "--json"]);
        eprintln!("thesis_cycle: built in {:.0} s", t.elapsed().as_secs_f64());
    }
    let synth = cache.join("synth.vpgm");
    let car = rt_core::synth::full_car(
        &rt_core::synth::CarParams::default(),
        &rt_core::model::TireParams::default(),
        3276,
        true,
        1,
    );
    std::fs::write(&synth, car.encode().unwrap()).unwrap();
    let road = cache.join("rough_c.crg");
    if !road.exists() {
        vpg(&[
            "road",
            "generate",
            "hybrid",
            "--class",
            "C",
            "--length",
            "700",
            "--seed",
            "1",
            "-o",
            s(&road),
            "--json",
        ]);
    }
    let secs: f64 = std::env::var("VPG_BENCH_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10.0);
    let log = cache.join("run.vpglog");
    let run = |model: &Path, clock: &str, duration: f64, extra: &[&str]| {
        let d = format!("{duration}");
        let mut a = vec![
            "rig",
            "run",
            "--model",
            s(model),
            "--road",
            s(&road),
            "--speed-kmh",
            "50",
            "--duration",
            &d,
            "--tire",
            "flex",
            "--clock",
            clock,
            "--log",
            s(&log),
        ];
        a.extend_from_slice(extra);
        a.push("--json");
        let t = Instant::now();
        let v = vpg(&a);
        (v, t.elapsed().as_secs_f64())
    };
    let load = || std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let pct = |v: &serde_json::Value| {
        format!(
            "{:.1} / {:.1} / {:.1}",
            v["p50"].as_f64().unwrap_or(f64::NAN),
            v["p99"].as_f64().unwrap_or(f64::NAN),
            v["p999"].as_f64().unwrap_or(f64::NAN)
        )
    };
    let cases: [(&str, &PathBuf, &[&str]); 3] = [
        ("synthetic thesis-size car (3,283 modes)", &synth, &[]),
        ("built thesis car, default cutoff", &thesis, &[]),
        (
            "built thesis car, cutoff inf (exact)",
            &thesis,
            &["--dynamic-below-hz", "inf"],
        ),
    ];
    println!("load before: {}", load().trim());
    for (name, model, extra) in cases {
        let (v, wall) = run(model, "stepped", secs, extra);
        println!(
            "{{\"case\": {name:?}, \"seconds\": {secs}, \"dynamic_modes\": {}, \"model_modes\": {}, \"cycle_us\": \"{}\", \"plant_us\": \"{}\", \"stages_mean_us\": {}, \"wall_s\": {wall:.2}}}",
            v["dynamic_modes"],
            v["model_modes"],
            pct(&v["step_us"]),
            pct(&v["plant_step_us"]),
            v["stages_mean_us"]
        );
    }
    let (_, wall) = run(&thesis, "stepped", 40.0, &[]);
    println!("{{\"case\": \"40 s class C, built thesis car, stepped\", \"wall_s\": {wall:.2}}}");
    let (v, _) = run(&thesis, "realtime", 40.0, &[]);
    println!(
        "{{\"case\": \"40 s class C, built thesis car, realtime loopback\", \"cycles\": {}, \"overruns\": {}, \"state\": {}, \"cycle_us\": \"{}\", \"latency_us\": \"{}\"}}",
        v["cycles"],
        v["overruns"],
        v["state"],
        pct(&v["step_us"]),
        pct(&v["latency_us"])
    );
    println!("load after: {}", load().trim());
    let _ = std::fs::remove_file(&log);
}
