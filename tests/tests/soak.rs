//! The short soak of the test command: 12 s of the realtime loop (1 kHz, the virtual rig
//! over loopback) with zero allocations on the `vpg-rt` thread after start-up, a flat
//! resident set, and every interval accounted for. The hour-long soak is the benchmark
//! `cargo bench -p tests --bench soak`.

tests::loop_alloc_counter!();

#[test]
fn a_short_soak_allocates_nothing_in_the_loop_and_keeps_memory_flat() {
    let cfg = tests::soak::SoakConfig {
        duration_s: 12.0,
        interval_s: 2.0,
        rss_every_s: 1.0,
        clock: rt_core::exec::ClockKind::Realtime,
    };
    // The counter counts (negative control): one allocation between the hooks.
    let before = loop_allocs();
    enter();
    let v = std::hint::black_box(vec![1u8; 64]);
    leave();
    drop(v);
    assert_eq!(loop_allocs() - before, 1);
    let r = tests::soak::run(&cfg, (enter, leave), loop_allocs);
    println!("{}", r.to_json(&cfg));
    assert_eq!(
        r.run.state,
        rt_core::exec::RunState::Completed,
        "{:?}",
        r.run.faults
    );
    assert_eq!(
        r.loop_allocs, 0,
        "allocations in the RT loop after start-up"
    );
    assert_eq!((r.samples_lost, r.log_dropped), (0, 0));
    // 12,000 cycles of run, then the ramp to neutral; six full 2 s intervals.
    assert!(r.run.cycles > 12_000, "{}", r.run.cycles);
    assert!(r.intervals.len() >= 6);
    for i in &r.intervals[..6] {
        assert_eq!(i.cycles, 2000);
    }
    assert_eq!(
        r.intervals.iter().map(|i| i.cycles).sum::<u64>(),
        r.run.cycles
    );
    assert_eq!(
        r.intervals.iter().map(|i| i.overruns).sum::<u64>(),
        r.run.overruns
    );
    // Resident memory sampled every second stays flat after start-up (a leak of one
    // allocation per cycle of even 100 bytes would add 1.2 MB).
    assert!(r.rss_kib.len() >= 10, "{} RSS samples", r.rss_kib.len());
    assert!(
        r.rss_growth_kib() < 512,
        "RSS grew {} KiB",
        r.rss_growth_kib()
    );
}
