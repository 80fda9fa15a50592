#!/usr/bin/env python3
"""The stress-recovery + critical-plane fatigue pipeline of `offline/benches/stress.rs` in
NumPy with the `rainflow` package (PyPI), on the same synthetic data (same formulas), timed
side by side with the Rust benchmark.

    pip install numpy rainflow
    cargo bench -p offline --bench stress          # writes target/bench-results/stress.json
    python3 scripts/bench/stress_numpy.py [--nodes 2]

The pipeline is linear in the node count, so both sides time a subset of the 20 000 nodes
and scale; this script times `--nodes` nodes (Python is slow) and prints the ratio to the
Rust figure. It also prints node 0's damage and peak von Mises, which must agree with the
Rust benchmark's (same physics: S-N with knee and Haibach slope, FKM mean stress, planes
every 10 degrees).
"""
import argparse, json, math, os, time
import numpy as np
import rainflow

ap = argparse.ArgumentParser()
ap.add_argument("--nodes", type=int, default=2)
ap.add_argument("--modes", type=int, default=int(os.environ.get("VPG_BENCH_MODES", 318)))
ap.add_argument("--seconds", type=float, default=float(os.environ.get("VPG_BENCH_SECONDS", 40)))
ap.add_argument("--plane-step", type=float, default=float(os.environ.get("VPG_BENCH_PLANE_STEP", 10)))
ap.add_argument("--rust-json", default=os.path.join(os.environ.get("VPG_BENCH_OUT", "target/bench-results"), "stress.json"))
a = ap.parse_args()

dt = 1e-3
T = int(round(a.seconds / dt))
m = a.modes
t = np.arange(T) * dt
i = np.arange(m)
f = 1.0 + 0.9 * i
amp = 30.0 / (1.0 + i)
w = 2 * np.pi * f
# Q: modes x samples, as the Rust side (eta formula).
Q = amp[:, None] * np.sin(w[:, None] * t[None, :] + 0.7 * i[:, None]) + 0.5 * amp[:, None] * np.sin(
    1.7 * w[:, None] * t[None, :] + 0.3 * i[:, None])

def shapes(nodes):
    n = np.arange(nodes)[:, None, None]
    c = np.arange(6)[None, :, None]
    ii = i[None, None, :]
    return (1e6 * np.sin(0.37 * n + 1.1 * c + 0.13 * ii) / np.sqrt(1.0 + ii)).reshape(6 * nodes, m)

def hemisphere(step):
    n_theta = math.ceil(90.0 / step)
    normals = []
    for k in range(n_theta + 1):
        th = math.radians(k * 90.0 / n_theta)
        if k == 0:
            normals.append((0.0, 0.0, 1.0)); continue
        if k == n_theta:
            turn, n_phi = 180.0, math.ceil(180.0 / step)
        else:
            turn, n_phi = 360.0, math.ceil(360.0 * math.sin(th) / step)
        for j in range(n_phi):
            ph = math.radians(j * turn / n_phi)
            z = 0.0 if k == n_theta else math.cos(th)
            normals.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), z))
    N = np.array(normals)
    W = np.stack([N[:, 0]**2, N[:, 1]**2, N[:, 2]**2, 2*N[:, 0]*N[:, 1], 2*N[:, 1]*N[:, 2], 2*N[:, 2]*N[:, 0]], axis=1)
    return N, W

# Material: offline::fatigue::Material::lca_steel().
RM = 530e6
SLOPE, NREF, SREF, NKNEE, SLOPE2 = 5.0, 1e6, 2 * 0.45 * RM, 1e6, 9.0
MFKM = 0.35e-3 * (RM / 1e6) - 0.1
SKNEE = SREF * (NREF / NKNEE) ** (1 / SLOPE)

def cycles_to_failure(s):
    if s <= 0: return math.inf
    n = NREF * (SREF / s) ** SLOPE
    if n > NKNEE:
        return NKNEE * (SKNEE / s) ** SLOPE2
    return n

def eq_range(rng, mean):
    sa, sm, M = 0.5 * rng, mean, MFKM
    if sa <= 0: return 0.0
    if sm < -sa: e = sa * (1 - M)
    elif sm <= sa: e = sa + M * sm
    elif sm < 3 * sa: e = (1 + M) / (1 + M / 3) * (sa + M / 3 * sm)
    else: e = sa * (1 + M) ** 2 / (1 + M / 3)
    return 2 * e

def von_mises(S):
    sx, sy, sz, txy, tyz, tzx = S
    return np.sqrt(0.5 * ((sx - sy)**2 + (sy - sz)**2 + (sz - sx)**2) + 3 * (txy**2 + tyz**2 + tzx**2))

N, W = hemisphere(a.plane_step)
t0 = time.perf_counter()
PHI = shapes(a.nodes)
S_all = PHI @ Q  # (6 nodes) x T
results = []
for n in range(a.nodes):
    S = S_all[6 * n:6 * n + 6]
    vm = von_mises(S).max()
    SN = W @ S  # planes x T
    best = 0.0
    for k in range(SN.shape[0]):
        d = 0.0
        for rng, mean, count, _, _ in rainflow.extract_cycles(SN[k]):
            d += count / cycles_to_failure(eq_range(rng, mean))
        best = max(best, d)
    results.append((best, vm))
run_s = time.perf_counter() - t0
per_node = run_s / a.nodes
print(f"NumPy + rainflow: {a.nodes} nodes x {m} modes x {T} samples, {len(N)} planes")
print(f"  measured {run_s:.2f} s = {per_node*1e3:.1f} ms per node; scaled to 20000 nodes: {per_node*20000:.0f} s")
print(f"  node 0: damage {results[0][0]:.6e}, max von Mises {results[0][1]:.6e} Pa")
out = {"bench": "stress_numpy", "nodes_measured": a.nodes, "modes": m, "samples": T, "planes": len(N),
       "measured_s": run_s, "per_node_ms": per_node * 1e3, "full_case_s": per_node * 20000,
       "node0_damage": results[0][0], "node0_max_von_mises_pa": results[0][1]}
if os.path.exists(a.rust_json):
    r = json.load(open(a.rust_json))
    if r.get("samples") == T and r.get("modes") == m and r.get("planes") == len(N):
        out["speedup"] = per_node * 1e3 / r["per_node_ms"]
        print(f"  Rust: {r['per_node_ms']:.3f} ms per node -> {out['speedup']:.0f}x faster")
        print(f"  Rust node 0: damage {r['node0_damage']:.6e}, max von Mises {r['node0_max_von_mises_pa']:.6e} Pa")
    else:
        print(f"  {a.rust_json} is for another case; not compared")
os.makedirs(os.path.dirname(a.rust_json) or ".", exist_ok=True)
with open(os.path.join(os.path.dirname(a.rust_json) or ".", "stress_numpy.json"), "w") as fh:
    json.dump(out, fh)
    fh.write("\n")
