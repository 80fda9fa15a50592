//! Road generation benchmark: a 10 km hybrid profile at dx = 1 cm (10^6 points, Table 4.1,
//! class C) and the default 3 m × 50 m Belgian block road (Table 4.4).
//!
//! Prints the figures and writes them as one JSON object to
//! `$VPG_BENCH_OUT/road_gen.json` (default `target/bench-results/`).
//! Run: `cargo bench -p profiles --bench road_gen`.

use profiles::belgian::{self, BelgianParams};
use profiles::rough::RoughRoad;
use profiles::spectrum::IsoClass;
use rand::SeedableRng;
use std::time::Instant;

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let out = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(out);
    }
    (best, last.expect("runs >= 1"))
}

fn main() {
    let road = RoughRoad::hybrid_thesis(IsoClass::C);
    let n = 1_000_000;
    let (t_hybrid, z) = best_of(5, || {
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(1);
        road.profile(n, 0.01, &mut rng).expect("hybrid profile")
    });
    let rms = profiles::psd::variance(&z).sqrt();
    let p = BelgianParams::default();
    let (t_belgian, s) = best_of(3, || {
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(1);
        belgian::generate(&p, &mut rng).expect("belgian road")
    });
    let (t_fit, fit) = best_of(3, || profiles::psd::classify(&z, 0.01).expect("fit"));
    println!(
        "hybrid 10^6 points (10 km at 1 cm): {:.3} s (rms {:.2} mm)",
        t_hybrid,
        rms * 1e3
    );
    println!(
        "belgian 3 m x 50 m ({} x {} nodes): {:.3} s",
        s.nu,
        s.nv(),
        t_belgian
    );
    println!(
        "ISO fit of the 10^6-point profile: {:.3} s (w {:.2}, class {})",
        t_fit,
        fit.waviness_w,
        fit.iso_class.letter()
    );
    let json = format!(
        "{{\"bench\":\"road_gen\",\"hybrid_1e6_s\":{t_hybrid:.6},\"belgian_default_s\":{t_belgian:.6},\"belgian_nodes\":{},\"iso_fit_1e6_s\":{t_fit:.6},\"hybrid_rms_m\":{rms:.6e}}}\n",
        s.nu * s.nv()
    );
    let dir = std::env::var_os("VPG_BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/bench-results")
        });
    if let Err(e) = std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(dir.join("road_gen.json"), &json))
    {
        eprintln!("cannot write {}: {e}", dir.display());
    }
    print!("{json}");
}
