//! Benchmark: the thesis-scale hard-point components (subframe 426, body-in-white 558 and
//! twist-beam axle 360 fixed-interface modes, the seed's Table 2.1 counts) built at the
//! default car's points, reduced and orthogonalized. For each it prints the FE size, the
//! reduction time, the Craig-Bampton identity residuals (M_qq − I, K_bq) and the worst
//! ratio of the reduced model's first 20 free frequencies to the full model's (≥ 1: upper
//! bounds), and fails if a check fails. Writes one JSON object to
//! `$VPG_BENCH_OUT/cb_thesis.json` (default `target/bench-results/`).

use offline::components::{
    BiwGeometry, Fidelity, Kind, MassTarget, SubframeGeometry, TwistBeamGeometry, biw_at,
    reduce_built, subframe_at, table_2_1_modes, twist_beam_at,
};
use offline::eigen::lanczos::{LanczosOptions, lowest_modes};
use offline::fe::assembly::assemble;
use std::time::Instant;

fn main() {
    let out_dir = std::env::var("VPG_BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::path::PathBuf::from("target/bench-results"));
    std::fs::create_dir_all(&out_dir).expect("create bench output dir");
    // The default car's sprung body (vehicles/c_segment_sedan.toml).
    let body = BiwGeometry {
        carried_mass: Some(MassTarget {
            mass_kg: 1260.0,
            cg_m: [-1.056, 0.0, 0.55],
            inertia_kgm2: [[480.0, 0.0, 0.0], [0.0, 2100.0, 0.0], [0.0, 0.0, 2300.0]],
        }),
        ..BiwGeometry::reference()
    };
    let f = Fidelity::ThesisScale;
    let cases = [
        (
            Kind::Subframe,
            subframe_at(&SubframeGeometry::reference(), f).expect("subframe"),
        ),
        (Kind::Biw, biw_at(&body, f).expect("biw")),
        (
            Kind::RearAxle,
            twist_beam_at(&TwistBeamGeometry::reference(), f).expect("axle"),
        ),
    ];
    let mut entries = Vec::new();
    for (kind, c) in cases {
        let t0 = Instant::now();
        let se = reduce_built(&c, kind, None).expect("reduction");
        let t_reduce = t0.elapsed().as_secs_f64();
        let (res_m, res_k) = se.cb_residuals();
        let asm = assemble(&c.mesh).expect("assembly");
        let opts = LanczosOptions {
            sigma: -10.0,
            ..Default::default()
        };
        let full = lowest_modes(&asm.k, &asm.m, 26, &opts)
            .expect("full modes")
            .hz();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
        for i in 6..26 {
            let r = se.orth_hz[i] / full[i];
            lo = lo.min(r);
            hi = hi.max(r);
        }
        let nq = table_2_1_modes(kind);
        println!(
            "{:9} {:5} FE DOF, {nq} modes in {t_reduce:6.2} s; |M_qq-I| {res_m:.1e}, |K_bq|/max K {res_k:.1e}; CB/full over modes 7-26: {lo:.9}..{hi:.6}; first free {:.1} Hz; mass {:.1} kg",
            kind.name(),
            se.fe_dof,
            se.orth_hz[6],
            se.mass_kg
        );
        assert_eq!(se.n_interior_modes, nq);
        assert!(res_m < 1e-8 && res_k < 1e-9, "Craig-Bampton identities");
        assert!(lo >= 1.0 - 1e-8, "CB frequencies are upper bounds");
        entries.push(format!(
            "\"{}\":{{\"fe_dof\":{},\"modes\":{nq},\"reduce_s\":{t_reduce:.4},\"mqq_residual\":{res_m:.3e},\"kbq_residual\":{res_k:.3e},\"worst_cb_over_full\":{hi:.9},\"first_free_hz\":{:.4}}}",
            kind.name(),
            se.fe_dof,
            se.orth_hz[6]
        ));
    }
    let json = format!("{{\"bench\":\"cb_thesis\",{}}}\n", entries.join(","));
    std::fs::write(out_dir.join("cb_thesis.json"), &json).expect("write bench JSON");
    print!("{json}");
}
