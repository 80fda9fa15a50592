//! Benchmark: Craig-Bampton reduction of the ≥100k-DOF solid LCA to 318 fixed-interface
//! modes (the seed's Table 2.1 count), then orthogonalization. Prints the timings and peak
//! memory, writes them as one JSON object to `$VPG_BENCH_OUT/cb_lca.json` (default
//! `target/bench-results/`), and exports K, M and the boundary DOFs as Matrix Market for
//! the SciPy side-by-side (`scripts/bench/cb_scipy.py`).
//!
//! Environment: `VPG_BENCH_MODES` (default 318), `VPG_BENCH_MESH_MM` (grid spacing,
//! default 2.5), `VPG_BENCH_EXPORT=0` to skip the Matrix Market export.

use offline::cb;
use offline::components::lca::{LcaParams, build};
use offline::eigen::lanczos::LanczosOptions;
use offline::fe::assembly::assemble;
use offline::matrix_io::{CscMatrix, mtx};
use std::io::Write;
use std::time::Instant;

fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map(|kb| kb / 1024.0)
        .unwrap_or(f64::NAN)
}

/// CPU time of this process, all threads (s): the fair figure on a shared, loaded machine.
fn cpu_s() -> f64 {
    // /proc/self/stat fields 14 and 15 (utime, stime) in clock ticks (USER_HZ = 100).
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = &s[s.rfind(')')? + 2..];
            let f: Vec<&str> = rest.split_whitespace().collect();
            Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

fn export(path: &std::path::Path, m: &offline::fe::sparse::Csc) {
    let sym = m.symbolic();
    let (cp, ri, v) = (sym.col_ptr(), sym.row_idx(), m.val());
    let mut t = Vec::with_capacity(v.len());
    for j in 0..m.ncols() {
        for p in cp[j]..cp[j + 1] {
            t.push((ri[p], j, v[p]));
        }
    }
    let c = CscMatrix::from_triplets(m.nrows(), m.ncols(), t);
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).expect("create export file"));
    mtx::write(&mut w, &c, true).expect("write Matrix Market");
}

fn main() {
    let n_modes: usize = std::env::var("VPG_BENCH_MODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(318);
    let mesh_mm: f64 = std::env::var("VPG_BENCH_MESH_MM")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.5);
    let out_dir = std::env::var("VPG_BENCH_OUT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::path::PathBuf::from("target/bench-results"));
    std::fs::create_dir_all(&out_dir).expect("create bench output dir");

    let t0 = Instant::now();
    let comp = build(&LcaParams {
        mesh_size_m: mesh_mm * 1e-3,
        ..LcaParams::fine()
    });
    let asm = assemble(&comp.mesh).expect("LCA mesh assembles");
    let t_assemble = t0.elapsed().as_secs_f64();
    let n = asm.dofs.n_dof();
    let bdofs: Vec<usize> = comp
        .boundary
        .iter()
        .flat_map(|(_, node)| asm.dofs.node6(*node).expect("boundary node"))
        .collect();
    println!(
        "LCA: {} hexahedra, {} DOF ({} boundary), nnz(K) = {}; assembly {:.2} s",
        comp.mesh.hexes.len(),
        n,
        bdofs.len(),
        asm.k.val().len(),
        t_assemble
    );

    if std::env::var("VPG_BENCH_EXPORT").as_deref() != Ok("0") {
        let te = Instant::now();
        export(&out_dir.join("lca_k.mtx"), &asm.k);
        export(&out_dir.join("lca_m.mtx"), &asm.m);
        let mut f = std::fs::File::create(out_dir.join("lca_boundary.txt")).expect("boundary file");
        for d in &bdofs {
            writeln!(f, "{d}").expect("write boundary");
        }
        println!(
            "exported Matrix Market to {} in {:.1} s",
            out_dir.display(),
            te.elapsed().as_secs_f64()
        );
    }

    let c1 = cpu_s();
    let t1 = Instant::now();
    let red =
        cb::reduce(&asm.k, &asm.m, &bdofs, n_modes, &LanczosOptions::default()).expect("reduction");
    let t_reduce = t1.elapsed().as_secs_f64();
    let cpu_reduce = cpu_s() - c1;
    let t2 = Instant::now();
    let orth = cb::orthogonalize(&red.m_cb, &red.k_cb, red.fixed_lambda.first().copied())
        .expect("orthogonalization");
    let t_orth = t2.elapsed().as_secs_f64();
    let fixed_hz: Vec<f64> = red
        .fixed_lambda
        .iter()
        .map(|&l| offline::eigen::lambda_to_hz(l))
        .collect();
    let peak = peak_rss_mb();
    println!(
        "Craig-Bampton to {n_modes} modes: {t_reduce:.2} s wall, {cpu_reduce:.2} s CPU; orthogonalization: {t_orth:.2} s; peak RSS {peak:.0} MB"
    );
    println!(
        "fixed-interface Hz: first {:.3}, last {:.3}; rigid modes {}",
        fixed_hz[0],
        fixed_hz[fixed_hz.len() - 1],
        orth.rigid_modes
    );
    let json = format!(
        "{{\"bench\":\"cb_lca\",\"dof\":{n},\"boundary_dof\":{},\"modes\":{n_modes},\"nnz_k\":{},\"assemble_s\":{t_assemble:.4},\"reduce_s\":{t_reduce:.4},\"reduce_cpu_s\":{cpu_reduce:.4},\"orthogonalize_s\":{t_orth:.4},\"peak_rss_mb\":{peak:.1},\"first_fixed_hz\":{:.6},\"last_fixed_hz\":{:.6},\"threads\":1}}\n",
        bdofs.len(),
        asm.k.val().len(),
        fixed_hz[0],
        fixed_hz[fixed_hz.len() - 1]
    );
    std::fs::write(out_dir.join("cb_lca.json"), &json).expect("write bench JSON");
    std::fs::write(
        out_dir.join("cb_lca_fixed_hz.txt"),
        fixed_hz
            .iter()
            .map(|f| format!("{f:.9}\n"))
            .collect::<String>(),
    )
    .expect("write frequencies");
    print!("{json}");
}
