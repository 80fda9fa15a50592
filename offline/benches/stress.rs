//! Benchmark: modal stress recovery plus critical-plane fatigue, the case of
//! 20 000 nodes × 318 modes × 40 s at 1 kHz, on synthetic shapes and coordinates that
//! `scripts/bench/stress_numpy.py` generates identically (same formulas), so the NumPy +
//! `rainflow` pipeline can be timed on the same data side by side.
//!
//! The pipeline's cost is linear in the node count (every node is independent), so the
//! full case is timed on `VPG_BENCH_NODES` nodes (default 400) and scaled to 20 000; the
//! printed figures say which is which. Writes `$VPG_BENCH_OUT/stress.json` (default
//! `target/bench-results/`). Environment: `VPG_BENCH_NODES`, `VPG_BENCH_MODES` (318),
//! `VPG_BENCH_SECONDS` (40), `VPG_BENCH_PLANE_STEP` (10 degrees).

use nalgebra::DMatrix;
use offline::stress::{ModalHistory, RecoveryConfig, ShapeMatrix, recover};
use std::time::Instant;

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Stress shape of (node, component, mode) in Pa per unit η: the same formula as the
/// Python script.
fn shape(n: usize, c: usize, i: usize) -> f64 {
    1e6 * (0.37 * n as f64 + 1.1 * c as f64 + 0.13 * i as f64).sin() / (1.0 + i as f64).sqrt()
}

/// Modal coordinate i at time t (s): two sines per mode.
fn eta(i: usize, t: f64) -> f64 {
    let f = 1.0 + 0.9 * i as f64;
    let a = 30.0 / (1.0 + i as f64);
    let w = 2.0 * std::f64::consts::PI * f;
    a * (w * t + 0.7 * i as f64).sin() + 0.5 * a * (1.7 * w * t + 0.3 * i as f64).sin()
}

fn main() {
    let full_nodes = 20_000usize;
    let nodes = env("VPG_BENCH_NODES", 400.0) as usize;
    let modes = env("VPG_BENCH_MODES", 318.0) as usize;
    let seconds = env("VPG_BENCH_SECONDS", 40.0);
    let step = env("VPG_BENCH_PLANE_STEP", 10.0);
    let dt = 1e-3;
    let samples = (seconds / dt).round() as usize;

    let t_gen = Instant::now();
    let phi = DMatrix::from_fn(6 * nodes, modes, |r, i| shape(r / 6, r % 6, i));
    let shapes = ShapeMatrix {
        n_nodes: nodes,
        n_modes: modes,
        phi,
    };
    let mut data = Vec::with_capacity(samples * modes);
    for t in 0..samples {
        for i in 0..modes {
            data.push(eta(i, t as f64 * dt));
        }
    }
    let history = ModalHistory::new(modes, dt, data).expect("valid history");
    let gen_s = t_gen.elapsed().as_secs_f64();

    let cfg = RecoveryConfig {
        plane_step_deg: step,
        ..Default::default()
    };
    let t0 = Instant::now();
    let rec = recover(&shapes, &history, &cfg, &|_| {}).expect("recovery runs");
    let run_s = t0.elapsed().as_secs_f64();
    let per_node_s = run_s / nodes as f64;
    let full_s = per_node_s * full_nodes as f64;
    let max_damage = rec.nodes.iter().map(|n| n.damage).fold(0.0, f64::max);
    let max_vm = rec
        .nodes
        .iter()
        .map(|n| n.max_von_mises_pa)
        .fold(0.0, f64::max);

    println!(
        "stress recovery + critical plane: {nodes} nodes x {modes} modes x {samples} samples, {} planes, {} threads",
        rec.planes,
        rayon::current_num_threads()
    );
    println!("  data generation {gen_s:.2} s (not timed below)");
    println!(
        "  measured {run_s:.2} s = {:.3} ms per node",
        per_node_s * 1e3
    );
    println!("  scaled to {full_nodes} nodes: {full_s:.1} s");
    println!(
        "  working memory {:.1} MB ({} workers), inputs {:.1} MB for {nodes} nodes",
        rec.memory.working_bytes() as f64 / 1e6,
        rec.memory.workers,
        rec.memory.input_bytes as f64 / 1e6
    );
    println!(
        "  node 0: damage {:.6e}, max von Mises {:.6e} Pa",
        rec.nodes[0].damage, rec.nodes[0].max_von_mises_pa
    );
    println!("  max damage {max_damage:.6e}, max von Mises {max_vm:.6e} Pa");

    let out_dir = std::env::var("VPG_BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::path::PathBuf::from("target/bench-results"));
    std::fs::create_dir_all(&out_dir).expect("create bench output dir");
    let json = format!(
        concat!(
            "{{\"bench\":\"stress\",\"nodes_measured\":{},\"nodes_full\":{},\"modes\":{},\"samples\":{},",
            "\"planes\":{},\"threads\":{},\"measured_s\":{},\"per_node_ms\":{},\"full_case_s\":{},",
            "\"working_bytes\":{},\"input_bytes_measured\":{},\"node0_damage\":{:e},\"node0_max_von_mises_pa\":{:e}}}"
        ),
        nodes,
        full_nodes,
        modes,
        samples,
        rec.planes,
        rayon::current_num_threads(),
        run_s,
        per_node_s * 1e3,
        full_s,
        rec.memory.working_bytes(),
        rec.memory.input_bytes,
        rec.nodes[0].damage,
        rec.nodes[0].max_von_mises_pa
    );
    std::fs::write(out_dir.join("stress.json"), json + "\n").expect("write stress.json");
}
