//! Soak benchmark: the realtime loop with the virtual rig over loopback for `VPG_SOAK_S`
//! seconds (default 3600; `VPG_SOAK_S=60` for the short variant), reporting per 10 s
//! interval the overruns and latency/step percentiles, the resident memory every 5 s, and
//! the allocations of the `vpg-rt` thread after start-up. Prints the figures and writes
//! `$VPG_BENCH_OUT/soak.json` (default `target/bench-results/`).
//!
//! Run with `VPG_SOAK_S=60 cargo bench -p tests --bench soak`.

tests::loop_alloc_counter!();

fn main() {
    let duration_s: f64 = std::env::var("VPG_SOAK_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|s: &f64| s.is_finite() && *s > 0.0)
        .unwrap_or(3600.0);
    let cfg = tests::soak::SoakConfig {
        duration_s,
        interval_s: 10.0,
        rss_every_s: 5.0,
        clock: rt_core::exec::ClockKind::Realtime,
    };
    println!("soak: {duration_s} s of the realtime loop over loopback");
    let r = tests::soak::run(&cfg, (enter, leave), loop_allocs);
    for i in &r.intervals {
        println!(
            "  t {:7.1} s: {:6} cycles, {:4} overruns, latency p50/p99/p99.9/max {:.0}/{:.0}/{:.0}/{:.0} µs, step p99/max {:.0}/{:.0} µs",
            i.t_end_s,
            i.cycles,
            i.overruns,
            i.latency_us.p50,
            i.latency_us.p99,
            i.latency_us.p999,
            i.latency_us.max,
            i.step_us.p99,
            i.step_us.max
        );
    }
    let first = r.rss_kib.first().map(|s| s.1).unwrap_or(0);
    let last = r.rss_kib.last().map(|s| s.1).unwrap_or(0);
    println!(
        "  {} cycles, state {}, {} overruns; allocations in vpg-rt after start-up: {}; RSS {} → {} KiB (max growth {} KiB, {} samples); log dropped {}",
        r.run.cycles,
        r.run.state.as_str(),
        r.run.overruns,
        r.loop_allocs,
        first,
        last,
        r.rss_growth_kib(),
        r.rss_kib.len(),
        r.log_dropped
    );
    for f in &r.run.faults {
        println!(
            "  fault: {} at cycle {} (channel {:?}, detail {:#x})",
            f.kind.as_str(),
            f.cycle,
            f.channel,
            f.detail
        );
    }
    for e in r.run.events.iter().take(tests::soak::SOAK_EVENTS) {
        println!(
            "  event at cycle {}: {} (channel {})",
            e.cycle,
            e.name(),
            e.channel
        );
    }
    for w in &r.run.warnings {
        println!("  warning: {w}");
    }
    let dir = std::env::var("VPG_BENCH_OUT")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../target/bench-results").into());
    let _ = std::fs::create_dir_all(&dir);
    let path = std::path::Path::new(&dir).join("soak.json");
    std::fs::write(&path, r.to_json(&cfg).to_string() + "\n").expect("write soak.json");
    println!("wrote {}", path.display());
}
