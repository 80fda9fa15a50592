#!/usr/bin/env python3
"""SciPy side of the Craig-Bampton benchmark (`cargo bench -p offline --bench cb_lca`).

Reads the LCA's K, M and boundary DOFs that the Rust benchmark exported as Matrix Market
(default directory target/bench-results), does the same reduction with SciPy -- sparse LU
of K_II for the constraint modes, `scipy.sparse.linalg.eigsh` in shift-invert mode
(sigma = 0, ARPACK) for the fixed-interface modes, then the reduced matrices -- and prints
the time, the peak memory and the ratio to the Rust figures in cb_lca.json.
Writes cb_scipy.json next to them. Usage: cb_scipy.py [DIR] [--modes N]
"""
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    d = Path(args[0]) if args else Path("target/bench-results")
    n_modes = 318
    if "--modes" in sys.argv:
        n_modes = int(sys.argv[sys.argv.index("--modes") + 1])
    t_read = time.perf_counter()
    k = sp.csc_matrix(scipy.io.mmread(d / "lca_k.mtx"))
    m = sp.csc_matrix(scipy.io.mmread(d / "lca_m.mtx"))
    b = np.loadtxt(d / "lca_boundary.txt", dtype=np.int64)
    t_read = time.perf_counter() - t_read
    n = k.shape[0]
    mask = np.ones(n, dtype=bool)
    mask[b] = False
    i = np.nonzero(mask)[0]

    t0 = time.perf_counter()
    c0 = time.process_time()
    kii = k[i][:, i].tocsc()
    mii = m[i][:, i].tocsc()
    kib = k[i][:, b].toarray()
    mib = m[i][:, b].toarray()
    kbb = k[b][:, b].toarray()
    mbb = m[b][:, b].toarray()
    lu = sla.splu(kii)
    psi_b = -lu.solve(kib)
    lam, psi_i = sla.eigsh(kii, k=n_modes, M=mii, sigma=0.0, which="LM")
    order = np.argsort(lam)
    lam, psi_i = lam[order], psi_i[:, order]
    xk = kib + kii @ psi_b
    xm = mib + mii @ psi_b
    kcb_bb = kbb + kib.T @ psi_b + psi_b.T @ xk
    mcb_bb = mbb + mib.T @ psi_b + psi_b.T @ xm
    mbq = xm.T @ psi_i
    kbq = xk.T @ psi_i
    kqq = psi_i.T @ (kii @ psi_i)
    mqq = psi_i.T @ (mii @ psi_i)
    nb = len(b)
    kcb = np.block([[kcb_bb, kbq], [kbq.T, kqq]])
    mcb = np.block([[mcb_bb, mbq], [mbq.T, mqq]])
    t_reduce = time.perf_counter() - t0
    cpu_reduce = time.process_time() - c0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    hz = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)

    out = {
        "bench": "cb_scipy",
        "dof": int(n),
        "boundary_dof": int(nb),
        "modes": n_modes,
        "read_s": round(t_read, 4),
        "reduce_s": round(t_reduce, 4),
        "reduce_cpu_s": round(cpu_reduce, 4),
        "peak_rss_mb": round(peak_mb, 1),
        "first_fixed_hz": float(hz[0]),
        "last_fixed_hz": float(hz[-1]),
        "scipy": scipy.__version__,
        "kcb_shape": list(kcb.shape),
        "mqq_identity_err": float(np.abs(mqq - np.eye(n_modes)).max()),
    }
    rust_path = d / "cb_lca.json"
    if rust_path.exists():
        rust = json.loads(rust_path.read_text())
        out["rust_reduce_s"] = rust["reduce_s"]
        out["rust_peak_rss_mb"] = rust["peak_rss_mb"]
        out["speedup_rust_vs_scipy"] = round(t_reduce / rust["reduce_s"], 3)
        if "reduce_cpu_s" in rust:
            out["rust_reduce_cpu_s"] = rust["reduce_cpu_s"]
            out["cpu_speedup_rust_vs_scipy"] = round(cpu_reduce / rust["reduce_cpu_s"], 3)
    fz = d / "cb_lca_fixed_hz.txt"
    if fz.exists():
        rust_hz = np.loadtxt(fz)
        if len(rust_hz) == len(hz):
            out["max_rel_freq_diff"] = float(np.max(np.abs(rust_hz - hz) / hz))
    (d / "cb_scipy.json").write_text(json.dumps(out) + "\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
