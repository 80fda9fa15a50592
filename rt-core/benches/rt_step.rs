//! Real-time core figures: plant step time (p50/p99/p99.9) of the default car and of the
//! thesis-scale car (3,276 flexible modes, four flexible-ring tires), the cost of
//! component modal coordinates, allocations in the loop over 1e5 thesis-scale cycles, the
//! wall time of a 40 s event in stepped mode, and the realtime wake-up latency next to
//! `cyclictest` in the same run. Prints the figures and writes them as one JSON object to
//! `$VPG_BENCH_OUT/rt_step.json` (default `target/bench-results/`).
//!
//! Run with `cargo bench -p rt-core --bench rt_step` (add `-- --quick` for a short run).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};

use rt_core::exec::{self, ClockKind, ExecConfig};
use rt_core::hist::{Histogram, Percentiles};
use rt_core::io::{ChannelRole, Feedback, FollowerActuator, PassThrough, Setpoints};
use rt_core::log::{LogHeader, RunIdentity};
use rt_core::model::{Model, TireParams};
use rt_core::plant::{DT_S, Plant, PlantConfig, SpeedProfile};
use rt_core::road::RoadGrid;
use rt_core::rtos::monotonic_ns;
use rt_core::synth;
use rt_core::tire::TireKind;

struct Counting;
static ALLOCS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static IN_LOOP: Cell<bool> = const { Cell::new(false) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if IN_LOOP.with(|f| f.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarding to the system allocator.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: `p` came from `alloc` with `l`.
        unsafe { System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;
/// When the RT thread entered and left its loop (monotonic ns): the loop's wall time,
/// without the logger's start and final drain around it.
static LOOP_SPAN_NS: [AtomicU64; 2] = [AtomicU64::new(0), AtomicU64::new(0)];
fn enter() {
    LOOP_SPAN_NS[0].store(monotonic_ns(), Ordering::Relaxed);
    IN_LOOP.with(|f| f.set(true));
}
fn leave() {
    IN_LOOP.with(|f| f.set(false));
    LOOP_SPAN_NS[1].store(monotonic_ns(), Ordering::Relaxed);
}

fn rough_road() -> Vec<f32> {
    // A deterministic rough track: a sum of sines with ISO-like amplitude roll-off.
    (0..400_000)
        .map(|i| {
            let u = i as f64 * 0.005;
            let mut z = 0.0;
            for k in 1..40 {
                let n = 0.05 * k as f64; // cycles/m
                z += 0.004 / (k as f64)
                    * (2.0 * std::f64::consts::PI * n * u + k as f64 * 1.7).sin();
            }
            z as f32
        })
        .collect()
}

fn plant_for(model: &Model, tire: TireKind, road: &RoadGrid) -> Plant {
    let mut channels = heapless::Vec::new();
    for w in 0..4 {
        channels.push(ChannelRole::WheelPan { wheel: w }).unwrap();
    }
    let cfg = PlantConfig {
        tire,
        speed: SpeedProfile::constant(50.0 / 3.6),
        start_u_m: 0.0,
        lateral_offset_m: 0.0,
        channels,
        substeps: 1,
        driven: Default::default(),
        dynamic_below_hz: None,
        on_pans: false,
    };
    Plant::new(model, &cfg, road).unwrap()
}

/// Step times measured on a thread with the loop's real-time settings (SCHED_FIFO and
/// locked memory when permitted), as the executive runs the plant.
fn step_times(model: &Model, tire: TireKind, road: &RoadGrid, steps: usize) -> Percentiles {
    std::thread::scope(|s| {
        std::thread::Builder::new()
            .name("vpg-rt-bench".into())
            .spawn_scoped(s, || {
                let _ = rt_core::rtos::lock_memory();
                let _ = rt_core::rtos::pin_to_cpu(rt_core::rtos::cpus() - 1);
                let _ = rt_core::rtos::set_fifo(80);
                step_times_here(model, tire, road, steps)
            })
            .unwrap()
            .join()
            .unwrap()
    })
}

fn step_times_here(model: &Model, tire: TireKind, road: &RoadGrid, steps: usize) -> Percentiles {
    let mut p = plant_for(model, tire, road);
    let (fb, mut sp) = (Feedback::new(4), Setpoints::new(4));
    let mut h = Histogram::new();
    // Finer than the 1 µs bins: record in ns, report with 0.1 µs from sorted samples.
    let mut v = Vec::with_capacity(steps);
    for _ in 0..steps {
        let t0 = monotonic_ns();
        p.step(road, &fb, &mut sp);
        let dt = monotonic_ns() - t0;
        h.record_ns(dt);
        v.push(dt);
    }
    v.sort_unstable();
    let q = |f: f64| v[((f * (v.len() - 1) as f64) as usize).min(v.len() - 1)] as f64 / 1000.0;
    Percentiles {
        p50: q(0.5),
        p99: q(0.99),
        p999: q(0.999),
        max: q(1.0),
    }
}

struct LoopRun {
    wall_s: f64,
    allocs: u64,
    report: exec::RunReport,
}

fn exec_run(
    model: &Model,
    tire: TireKind,
    road: &RoadGrid,
    clock: ClockKind,
    cycles: u64,
) -> LoopRun {
    let mut plant = plant_for(model, tire, road);
    let names = exec::channel_names(model, 4);
    let header = LogHeader::for_run(
        Some((model, 0)),
        RunIdentity {
            tire: tire.as_str(),
            clock: clock.as_str(),
            seed: 1,
            speed_mps: 50.0 / 3.6,
            planned_cycles: cycles,
        },
        names,
        model.n_modes() as u32,
        None,
    );
    let mut bus = FollowerActuator::new(4, 50.0, DT_S);
    let ex = ExecConfig {
        clock,
        cycles,
        loop_hooks: Some((enter, leave)),
        ..Default::default()
    };
    let parts = exec::Loop {
        clock: &mut *clock.clock(),
        controller: &mut plant,
        road,
        bus: &mut bus,
        supervisor: &mut PassThrough,
    };
    ALLOCS.store(0, Ordering::Relaxed);
    let report = exec::run_logged(parts, header, &ex, std::io::sink(), |_| {})
        .unwrap()
        .report;
    let wall_s = LOOP_SPAN_NS[1]
        .load(Ordering::Relaxed)
        .saturating_sub(LOOP_SPAN_NS[0].load(Ordering::Relaxed)) as f64
        * 1e-9;
    let allocs = ALLOCS.load(Ordering::Relaxed);
    LoopRun {
        wall_s,
        allocs,
        report,
    }
}

/// `cyclictest -m -p 80 -i 1000 -l N -q -h 2000`: percentiles from its histogram.
fn cyclictest(loops: u64) -> Option<Percentiles> {
    let out = std::process::Command::new("cyclictest")
        .args([
            "-m",
            "-p",
            "80",
            "-i",
            "1000",
            "-l",
            &loops.to_string(),
            "-q",
            "-h",
            "2000",
        ])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let mut counts = Vec::new();
    let mut max = None;
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match (it.next(), it.next()) {
            (Some(a), Some(b)) if a.chars().all(|c| c.is_ascii_digit()) => {
                if let (Ok(us), Ok(c)) = (a.parse::<u64>(), b.parse::<u64>()) {
                    counts.push((us, c));
                }
            }
            (Some("#"), Some("Max")) => {
                max = line
                    .split_whitespace()
                    .last()
                    .and_then(|x| x.parse::<f64>().ok());
            }
            _ => {}
        }
    }
    let n: u64 = counts.iter().map(|c| c.1).sum();
    if n == 0 {
        return None;
    }
    let q = |f: f64| {
        let target = (f * (n - 1) as f64) as u64 + 1;
        let mut acc = 0;
        for (us, c) in &counts {
            acc += c;
            if acc >= target {
                return *us as f64;
            }
        }
        counts.last().map(|c| c.0 as f64).unwrap_or(0.0)
    };
    Some(Percentiles {
        p50: q(0.5),
        p99: q(0.99),
        p999: q(0.999),
        max: max.unwrap_or_else(|| q(1.0)),
    })
}

fn pj(p: &Percentiles) -> String {
    format!(
        "{{\"p50\": {:.2}, \"p99\": {:.2}, \"p999\": {:.2}, \"max\": {:.2}}}",
        p.p50, p.p99, p.p999, p.max
    )
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (steps, thesis_cycles, rt_cycles) = if quick {
        (2000, 5000, 2000)
    } else {
        (20_000, 100_000, 10_000)
    };
    let z = rough_road();
    let road = RoadGrid::track(0.0, 0.005, &z).unwrap();
    let tp = TireParams::default();
    let car = synth::full_car(&synth::CarParams::default(), &tp, 0, false, 1);
    let thesis = synth::full_car(&synth::CarParams::default(), &tp, 3276, false, 1);
    let mut json = String::from("{");
    let mut out = |k: &str, v: String| {
        println!("{k}: {v}");
        let _ = write!(
            json,
            "{}\"{k}\": {v}",
            if json.len() > 1 { ", " } else { "" }
        );
    };
    out("thesis_modes", thesis.n_modes().to_string());
    let (rows, live) = plant_for(&thesis, TireKind::Point, &road).rows();
    out(
        "thesis_attachment_rows",
        format!("{{\"laid_out\": {rows}, \"nonzero\": {live}}}"),
    );
    for (name, model) in [("default", &car), ("thesis", &thesis)] {
        for tire in [TireKind::Point, TireKind::Ring, TireKind::Flex] {
            let p = step_times(model, tire, &road, steps);
            out(&format!("step_us_{name}_{}", tire.as_str()), pj(&p));
        }
    }
    // Component modal coordinates η = map · q for all 3,276 component modes per cycle.
    {
        let n = thesis.n_modes();
        let p = plant_for(&thesis, TireKind::Point, &road);
        let map: Vec<f64> = (0..3276 * n)
            .map(|i| ((i % 97) as f64 - 48.0) * 1e-3)
            .collect();
        let mut eta = vec![0.0; 3276];
        let t0 = monotonic_ns();
        let reps = 20;
        for _ in 0..reps {
            p.component_coordinates(&map, &mut eta);
        }
        std::hint::black_box(&eta);
        let us = (monotonic_ns() - t0) as f64 / reps as f64 / 1000.0;
        out("component_coordinates_us_per_cycle", format!("{us:.1}"));
    }
    // 40 s event, stepped, default car with ring tires and thesis-scale with flex tires.
    let r = exec_run(&car, TireKind::Ring, &road, ClockKind::Stepped, 40_000);
    out("event_40s_wall_s_default_ring", format!("{:.3}", r.wall_s));
    let r = exec_run(
        &thesis,
        TireKind::Flex,
        &road,
        ClockKind::Stepped,
        40_000.min(thesis_cycles),
    );
    out(
        "event_40s_wall_s_thesis_flex",
        format!(
            "{:.3}",
            r.wall_s * 40_000.0 / 40_000.min(thesis_cycles) as f64
        ),
    );
    // Allocations in the loop over 1e5 thesis-scale cycles (flex tires, modal logging).
    let r = exec_run(
        &thesis,
        TireKind::Flex,
        &road,
        ClockKind::Stepped,
        thesis_cycles,
    );
    out("loop_allocations_thesis_flex", r.allocs.to_string());
    out("loop_allocation_cycles", r.report.cycles.to_string());
    assert_eq!(r.allocs, 0, "the loop allocated");
    // Realtime wake-up latency of our loop, then cyclictest, in the same run.
    let r = exec_run(&car, TireKind::Ring, &road, ClockKind::Realtime, rt_cycles);
    out("realtime_latency_us", pj(&r.report.latency_us));
    out("realtime_step_us", pj(&r.report.step_us));
    out("realtime_overruns", r.report.overruns.to_string());
    out("realtime_warnings", format!("{}", r.report.warnings.len()));
    match cyclictest(rt_cycles) {
        Some(p) => out("cyclictest_latency_us", pj(&p)),
        None => out("cyclictest_latency_us", "null".into()),
    }
    json.push('}');
    let dir = std::env::var("VPG_BENCH_OUT")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../target/bench-results").into());
    let _ = std::fs::create_dir_all(&dir);
    let path = std::path::Path::new(&dir).join("rt_step.json");
    std::fs::write(&path, json + "\n").expect("write bench json");
    println!("wrote {}", path.display());
}
