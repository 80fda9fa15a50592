//! Modal stress recovery with fatigue on the fly: `σ(t) = Σᵢ σᵢ ηᵢ(t)` at every node, from
//! the component's stress shapes `σᵢ` and its orthogonalized modal coordinates `η(t)`.
//!
//! Nodes × time is never held at once: nodes are taken in blocks (in parallel, one block
//! per rayon task) and time in blocks; each (node block × time block) stress tile is one
//! matrix product `S = Φ_block · H_block` into a buffer owned by the worker, then streamed
//! into per-node maxima and per-plane rainflow counters (critical-plane damage). Working
//! memory is `workers × (6·block_nodes·block_samples + counters)` and is reported.

use super::StressError;
use super::invariants::{principal, von_mises};
use crate::fatigue::Material;
use crate::fatigue::critical_plane::{CriticalPlaneCounter, PlaneSet};
use nalgebra::{DMatrix, DMatrixView};
use rayon::prelude::*;

/// Stress shapes as one matrix: row `6·node + component`, column `mode` (Pa per unit η).
#[derive(Clone, Debug)]
pub struct ShapeMatrix {
    pub n_nodes: usize,
    pub n_modes: usize,
    pub phi: DMatrix<f64>,
}

impl ShapeMatrix {
    /// From `shapes[mode][node]` (the layout of `Superelement::stress_shapes`).
    pub fn from_mode_major(shapes: &[Vec<[f64; 6]>]) -> Result<Self, StressError> {
        let n_modes = shapes.len();
        let n_nodes = shapes.first().map_or(0, |s| s.len());
        if n_modes == 0 || n_nodes == 0 {
            return Err(StressError::NoShapes);
        }
        let mut phi = DMatrix::zeros(6 * n_nodes, n_modes);
        for (i, mode) in shapes.iter().enumerate() {
            if mode.len() != n_nodes {
                return Err(StressError::Mismatch {
                    what: format!("stress shape of mode {i}: node count"),
                    expected: n_nodes,
                    found: mode.len(),
                });
            }
            for (n, s) in mode.iter().enumerate() {
                for c in 0..6 {
                    phi[(6 * n + c, i)] = check(s[c], i, n)?;
                }
            }
        }
        Ok(ShapeMatrix {
            n_nodes,
            n_modes,
            phi,
        })
    }

    /// From a flat `n_modes × n_nodes × 6` array (the model file's layout).
    pub fn from_flat(flat: &[f32], n_modes: usize) -> Result<Self, StressError> {
        if n_modes == 0 || flat.is_empty() {
            return Err(StressError::NoShapes);
        }
        if !flat.len().is_multiple_of(6 * n_modes) {
            return Err(StressError::Mismatch {
                what: "stress shape values (a multiple of 6 × modes)".into(),
                expected: 6 * n_modes,
                found: flat.len(),
            });
        }
        let n_nodes = flat.len() / (6 * n_modes);
        let mut phi = DMatrix::zeros(6 * n_nodes, n_modes);
        for i in 0..n_modes {
            for r in 0..6 * n_nodes {
                phi[(r, i)] = check(flat[i * 6 * n_nodes + r] as f64, i, r / 6)?;
            }
        }
        Ok(ShapeMatrix {
            n_nodes,
            n_modes,
            phi,
        })
    }

    /// The shapes of nodes `range` only (a shard of a component: recovery of each node
    /// depends on that node's rows alone, so shards started at a multiple of
    /// [`RecoveryConfig::block_nodes`] give the very tiles, and bits, of the whole).
    pub fn node_range(&self, range: std::ops::Range<usize>) -> ShapeMatrix {
        let (a, b) = (range.start.min(self.n_nodes), range.end.min(self.n_nodes));
        let b = b.max(a);
        ShapeMatrix {
            n_nodes: b - a,
            n_modes: self.n_modes,
            phi: self.phi.rows(6 * a, 6 * (b - a)).into_owned(),
        }
    }

    /// The standard deviation over time of the stress normal to the plane of unit normal
    /// `normal` at `node` (Pa): what a strain gauge laid along `normal` there reads once
    /// zeroed (the static preload is the mean, not part of it). `σₙ(t) = Σᵢ cᵢ ηᵢ(t)` with
    /// `cᵢ = n·σᵢ·n` is linear in η, so it is one dot product per sample; two passes (mean,
    /// then squares about it) keep the small fluctuation of a large preload exact.
    pub fn normal_stress_sd_pa(&self, node: usize, normal: [f64; 3], h: &ModalHistory) -> f64 {
        let n = normal;
        let w = [
            n[0] * n[0],
            n[1] * n[1],
            n[2] * n[2],
            2.0 * n[0] * n[1],
            2.0 * n[1] * n[2],
            2.0 * n[2] * n[0],
        ];
        let c: Vec<f64> = (0..self.n_modes)
            .map(|i| (0..6).map(|k| w[k] * self.phi[(6 * node + k, i)]).sum())
            .collect();
        let t = h.n_samples();
        if t == 0 || c.len() != h.n_modes {
            return 0.0;
        }
        let s: Vec<f64> = h
            .data
            .chunks_exact(h.n_modes)
            .map(|eta| eta.iter().zip(&c).map(|(e, ci)| e * ci).sum())
            .collect();
        let mean = s.iter().sum::<f64>() / t as f64;
        (s.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / t as f64).sqrt()
    }

    /// Stress tensor at `node` for one vector of modal coordinates (a reference path).
    pub fn tensor(&self, node: usize, eta: &[f64]) -> [f64; 6] {
        std::array::from_fn(|c| {
            (0..self.n_modes)
                .map(|i| self.phi[(6 * node + c, i)] * eta[i])
                .sum()
        })
    }
}

fn check(v: f64, mode: usize, node: usize) -> Result<f64, StressError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(StressError::NonFiniteShape { mode, node })
    }
}

/// Modal coordinates over time, sample-major: `data[t · n_modes + i]` is `ηᵢ(t)`.
#[derive(Clone, Debug)]
pub struct ModalHistory {
    pub n_modes: usize,
    pub dt_s: f64,
    pub data: Vec<f64>,
}

impl ModalHistory {
    pub fn new(n_modes: usize, dt_s: f64, data: Vec<f64>) -> Result<Self, StressError> {
        if n_modes == 0 || data.is_empty() || !data.len().is_multiple_of(n_modes) {
            return Err(StressError::Mismatch {
                what: "modal history values (a positive multiple of the mode count)".into(),
                expected: n_modes,
                found: data.len(),
            });
        }
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(StressError::Parameter {
                name: "dt_s",
                value: dt_s,
                expected: "a finite time step > 0",
            });
        }
        if let Some(k) = data.iter().position(|v| !v.is_finite()) {
            return Err(StressError::NonFiniteCoordinate {
                sample: k / n_modes,
                mode: k % n_modes,
            });
        }
        Ok(ModalHistory {
            n_modes,
            dt_s,
            data,
        })
    }

    pub fn n_samples(&self) -> usize {
        self.data.len() / self.n_modes
    }

    /// The quasi-static counterpart: each flexible mode's static response to the same
    /// modal load, `η_qs = η + η̈/ω²` (the modal equation `η̈ + ω²η = f` without inertia;
    /// inertia relief for the rigid modes, which carry no stress). `η̈` by central
    /// differences (one-sided second differences at the ends). Modes below `rigid_hz` are
    /// kept as they are.
    pub fn quasi_static(&self, frequencies_hz: &[f64], rigid_hz: f64) -> Result<Self, StressError> {
        if frequencies_hz.len() != self.n_modes {
            return Err(StressError::Mismatch {
                what: "mode frequencies".into(),
                expected: self.n_modes,
                found: frequencies_hz.len(),
            });
        }
        let (m, n) = (self.n_modes, self.n_samples());
        let mut out = self.data.clone();
        if n < 3 {
            return Ok(ModalHistory { data: out, ..*self });
        }
        let dt2 = self.dt_s * self.dt_s;
        for (i, &f) in frequencies_hz.iter().enumerate() {
            if f < rigid_hz {
                continue;
            }
            let w2 = (2.0 * std::f64::consts::PI * f).powi(2);
            let x = |t: usize| self.data[t * m + i];
            for t in 0..n {
                let c = t.clamp(1, n - 2);
                let acc = (x(c + 1) - 2.0 * x(c) + x(c - 1)) / dt2;
                out[t * m + i] = x(t) + acc / w2;
            }
        }
        Ok(ModalHistory { data: out, ..*self })
    }
}

/// How recovery and fatigue are run.
#[derive(Clone, Debug)]
pub struct RecoveryConfig {
    /// Nodes per parallel task.
    pub block_nodes: usize,
    /// Time samples per stress tile.
    pub block_samples: usize,
    /// Largest angle between sampled critical planes (degrees).
    pub plane_step_deg: f64,
    pub material: Material,
    /// Nodes where critical-plane fatigue is evaluated (surface nodes); `None`: all.
    pub fatigue_nodes: Option<Vec<usize>>,
}

impl Default for RecoveryConfig {
    fn default() -> Self {
        RecoveryConfig {
            block_nodes: 32,
            block_samples: 1024,
            plane_step_deg: 10.0,
            material: Material::lca_steel(),
            fatigue_nodes: None,
        }
    }
}

/// Results at one node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeResult {
    /// Peak von Mises over time (Pa).
    pub max_von_mises_pa: f64,
    /// Signed von Mises of largest magnitude (Pa).
    pub peak_signed_von_mises_pa: f64,
    /// Largest and smallest principal stress over time (Pa).
    pub max_principal_pa: f64,
    pub min_principal_pa: f64,
    /// Critical-plane damage for one pass of the history (0 where not evaluated).
    pub damage: f64,
    /// Normal of the critical plane (zero where not evaluated).
    pub critical_normal: [f64; 3],
}

/// Working memory actually used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MemoryReport {
    pub workers: usize,
    /// Stress tile plus plane counters of one worker (bytes).
    pub bytes_per_worker: usize,
    /// Inputs held by the caller: shapes and modal history (bytes).
    pub input_bytes: usize,
}

impl MemoryReport {
    pub fn working_bytes(&self) -> usize {
        self.workers * self.bytes_per_worker
    }
}

#[derive(Clone, Debug)]
pub struct Recovery {
    pub nodes: Vec<NodeResult>,
    pub planes: usize,
    pub memory: MemoryReport,
}

/// Runs recovery and critical-plane fatigue over all nodes. `progress(nodes_done)` is
/// called from worker threads after each node block.
pub fn recover(
    shapes: &ShapeMatrix,
    history: &ModalHistory,
    cfg: &RecoveryConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Recovery, StressError> {
    if history.n_modes != shapes.n_modes {
        return Err(StressError::Mismatch {
            what: "modes in the modal history vs the stress shapes".into(),
            expected: shapes.n_modes,
            found: history.n_modes,
        });
    }
    if cfg.block_nodes == 0 || cfg.block_samples == 0 {
        return Err(StressError::Parameter {
            name: "block size",
            value: 0.0,
            expected: "block_nodes and block_samples >= 1",
        });
    }
    cfg.material.validate()?;
    let planes = PlaneSet::hemisphere(cfg.plane_step_deg)?;
    let n_nodes = shapes.n_nodes;
    let mut fatigue = vec![cfg.fatigue_nodes.is_none(); n_nodes];
    if let Some(list) = &cfg.fatigue_nodes {
        for &k in list {
            if k >= n_nodes {
                return Err(StressError::Mismatch {
                    what: format!("fatigue node index {k} (node count)"),
                    expected: n_nodes,
                    found: k + 1,
                });
            }
            fatigue[k] = true;
        }
    }
    let (m, n_t) = (history.n_modes, history.n_samples());
    let q = DMatrixView::from_slice(&history.data, m, n_t);
    let bn = cfg.block_nodes.min(n_nodes);
    let bt = cfg.block_samples.min(n_t);
    let (sn, msc) = (cfg.material.sn, cfg.material.mean_stress);
    let done = std::sync::atomic::AtomicUsize::new(0);

    let blocks: Vec<(usize, usize)> = (0..n_nodes)
        .step_by(bn)
        .map(|a| (a, (a + bn).min(n_nodes)))
        .collect();
    struct Work {
        tile: DMatrix<f64>,
        counters: Vec<CriticalPlaneCounter>,
        /// One node's tensors over the current sample block, for the plane counters.
        tensors: Vec<[f64; 6]>,
    }
    let per_block: Vec<Vec<NodeResult>> = blocks
        .par_iter()
        .map_init(
            || Work {
                tile: DMatrix::zeros(6 * bn, bt),
                counters: (0..bn)
                    .map(|_| CriticalPlaneCounter::new(&planes, sn, msc))
                    .collect(),
                tensors: Vec::with_capacity(bt),
            },
            |w, &(a, b)| {
                let nb = b - a;
                let mut res = vec![
                    NodeResult {
                        max_von_mises_pa: 0.0,
                        peak_signed_von_mises_pa: 0.0,
                        max_principal_pa: f64::NEG_INFINITY,
                        min_principal_pa: f64::INFINITY,
                        damage: 0.0,
                        critical_normal: [0.0; 3],
                    };
                    nb
                ];
                let phi = shapes.phi.rows(6 * a, 6 * nb);
                for t0 in (0..n_t).step_by(bt) {
                    let len = bt.min(n_t - t0);
                    let mut tile = w.tile.view_mut((0, 0), (6 * nb, len));
                    tile.gemm(1.0, &phi, &q.columns(t0, len), 0.0);
                    for k in 0..nb {
                        let r = &mut res[k];
                        let fat = fatigue[a + k];
                        w.tensors.clear();
                        for t in 0..len {
                            let s: [f64; 6] = std::array::from_fn(|c| tile[(6 * k + c, t)]);
                            let vm = von_mises(&s);
                            if vm > r.max_von_mises_pa {
                                r.max_von_mises_pa = vm;
                            }
                            let p = principal(&s);
                            r.max_principal_pa = r.max_principal_pa.max(p[0]);
                            r.min_principal_pa = r.min_principal_pa.min(p[2]);
                            let dominant = if p[0].abs() >= p[2].abs() { p[0] } else { p[2] };
                            if vm > r.peak_signed_von_mises_pa.abs() {
                                r.peak_signed_von_mises_pa = if dominant < 0.0 { -vm } else { vm };
                            }
                            if fat {
                                w.tensors.push(s);
                            }
                        }
                        if fat {
                            w.counters[k].push_block(&planes, &w.tensors);
                        }
                    }
                }
                for k in 0..nb {
                    if fatigue[a + k] {
                        let pd = w.counters[k].finish(&planes);
                        res[k].damage = pd.damage;
                        res[k].critical_normal = pd.normal;
                    }
                }
                let d = done.fetch_add(nb, std::sync::atomic::Ordering::Relaxed) + nb;
                progress(d);
                res
            },
        )
        .collect();
    let nodes: Vec<NodeResult> = per_block.into_iter().flatten().collect();
    debug_assert_eq!(nodes.len(), n_nodes);
    // A plane counter holds a rainflow residue stack per plane; count its typical size
    // (a few dozen reversals) in the report.
    let counter_bytes =
        planes.len() * (std::mem::size_of::<crate::fatigue::Rainflow>() + 64 * 8 + 8);
    let memory = MemoryReport {
        workers: rayon::current_num_threads().min(blocks.len()),
        bytes_per_worker: 6 * bn * bt * 8 + bn * counter_bytes,
        input_bytes: shapes.phi.len() * 8 + history.data.len() * 8,
    };
    Ok(Recovery {
        nodes,
        planes: planes.len(),
        memory,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fatigue::critical_plane::critical_plane_damage;
    use rand::{RngExt, SeedableRng};

    fn random_case(
        n_nodes: usize,
        n_modes: usize,
        n_t: usize,
        seed: u64,
    ) -> (ShapeMatrix, ModalHistory) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let shapes: Vec<Vec<[f64; 6]>> = (0..n_modes)
            .map(|_| {
                (0..n_nodes)
                    .map(|_| std::array::from_fn(|_| rng.random_range(-50e6..50e6)))
                    .collect()
            })
            .collect();
        // Smooth-ish coordinates: sums of a few sines per mode.
        let data: Vec<f64> = (0..n_t)
            .flat_map(|t| {
                let tt = t as f64 * 1e-3;
                (0..n_modes)
                    .map(move |i| {
                        (2.0 * std::f64::consts::PI * (3.0 + 7.0 * i as f64) * tt).sin()
                            / (1.0 + i as f64)
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        (
            ShapeMatrix::from_mode_major(&shapes).unwrap(),
            ModalHistory::new(n_modes, 1e-3, data).unwrap(),
        )
    }

    #[test]
    fn normal_stress_sd_is_the_gauge_reading_of_the_tensor_history() {
        // Against the tensor of every sample projected on n by hand (n·S·n), and an
        // analytic case: one mode η = m + a·sin over whole periods has sd a/√2 whatever m.
        let (shapes, h) = random_case(5, 3, 2000, 4);
        let l = (1.0f64 + 4.0 + 9.0).sqrt();
        let n = [1.0 / l, -2.0 / l, 3.0 / l];
        for node in [0, 3] {
            let sn: Vec<f64> = h
                .data
                .chunks_exact(3)
                .map(|eta| {
                    let s = shapes.tensor(node, eta);
                    let t = [[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]];
                    (0..3)
                        .flat_map(|a| (0..3).map(move |b| (a, b)))
                        .map(|(a, b)| n[a] * t[a][b] * n[b])
                        .sum()
                })
                .collect();
            let mean = sn.iter().sum::<f64>() / sn.len() as f64;
            let sd = (sn.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / sn.len() as f64).sqrt();
            let got = shapes.normal_stress_sd_pa(node, n, &h);
            assert!((got / sd - 1.0).abs() < 1e-12, "node {node}: {got} vs {sd}");
        }
        let one = ShapeMatrix::from_mode_major(&[vec![[0.0, 0.0, 7e6, 0.0, 0.0, 0.0]]]).unwrap();
        let data: Vec<f64> = (0..1000)
            .map(|t| 40.0 + 2.0 * (2.0 * std::f64::consts::PI * t as f64 / 100.0).sin())
            .collect();
        let h1 = ModalHistory::new(1, 1e-3, data).unwrap();
        let sd = one.normal_stress_sd_pa(0, [0.0, 0.0, 1.0], &h1);
        assert!((sd / (7e6 * 2.0 / 2f64.sqrt()) - 1.0).abs() < 1e-9, "{sd}");
        // Across the plane (n along x) the gauge reads nothing of a zz stress.
        assert_eq!(one.normal_stress_sd_pa(0, [1.0, 0.0, 0.0], &h1), 0.0);
    }

    #[test]
    fn blocks_match_the_direct_sum_and_critical_plane_reference() {
        let (shapes, hist) = random_case(23, 5, 301, 1);
        let cfg = RecoveryConfig {
            block_nodes: 4,
            block_samples: 37,
            plane_step_deg: 15.0,
            ..Default::default()
        };
        let rec = recover(&shapes, &hist, &cfg, &|_| {}).unwrap();
        assert_eq!(rec.nodes.len(), 23);
        let planes = PlaneSet::hemisphere(15.0).unwrap();
        for node in [0, 7, 22] {
            let tensors: Vec<[f64; 6]> = (0..hist.n_samples())
                .map(|t| shapes.tensor(node, &hist.data[t * 5..t * 5 + 5]))
                .collect();
            let vm = tensors.iter().map(von_mises).fold(0.0, f64::max);
            let r = rec.nodes[node];
            assert!(
                (r.max_von_mises_pa / vm - 1.0).abs() < 1e-12,
                "{} vs {vm}",
                r.max_von_mises_pa
            );
            let pd =
                critical_plane_damage(&tensors, &planes, cfg.material.sn, cfg.material.mean_stress);
            assert!(pd.damage > 0.0);
            assert!(
                (r.damage / pd.damage - 1.0).abs() < 1e-9,
                "{} vs {}",
                r.damage,
                pd.damage
            );
            assert_eq!(r.critical_normal, pd.normal);
        }
        // Different blocking, same answer (bit-for-bit: each node's sums run in the same order).
        let cfg2 = RecoveryConfig {
            block_nodes: 23,
            block_samples: 1000,
            ..cfg.clone()
        };
        let rec2 = recover(&shapes, &hist, &cfg2, &|_| {}).unwrap();
        for (a, b) in rec.nodes.iter().zip(&rec2.nodes) {
            assert!((a.damage - b.damage).abs() <= 1e-12 * a.damage.abs());
            assert!((a.max_von_mises_pa - b.max_von_mises_pa).abs() <= 1e-9 * a.max_von_mises_pa);
        }
    }

    #[test]
    fn recovery_is_linear_in_the_modal_coordinates() {
        let (shapes, h1) = random_case(6, 4, 50, 2);
        let (_, h2) = random_case(6, 4, 50, 3);
        let (a, b) = (2.5, -0.75);
        for node in 0..6 {
            for t in [0, 17, 49] {
                let q1 = &h1.data[t * 4..t * 4 + 4];
                let q2: Vec<f64> = h2.data[t * 4..t * 4 + 4]
                    .iter()
                    .map(|v| v * 1.3 + 0.1)
                    .collect();
                let mix: Vec<f64> = q1.iter().zip(&q2).map(|(x, y)| a * x + b * y).collect();
                let (s1, s2, s) = (
                    shapes.tensor(node, q1),
                    shapes.tensor(node, &q2),
                    shapes.tensor(node, &mix),
                );
                for c in 0..6 {
                    assert!(
                        (s[c] - (a * s1[c] + b * s2[c])).abs() < 1e-6,
                        "node {node} t {t}"
                    );
                }
            }
        }
        // Through the blocked pipeline: scaling η by k scales every peak stress by |k|.
        let cfg = RecoveryConfig {
            plane_step_deg: 30.0,
            ..Default::default()
        };
        let r1 = recover(&shapes, &h1, &cfg, &|_| {}).unwrap();
        let scaled =
            ModalHistory::new(4, 1e-3, h1.data.iter().map(|v| -3.0 * v).collect()).unwrap();
        let r3 = recover(&shapes, &scaled, &cfg, &|_| {}).unwrap();
        for (x, y) in r1.nodes.iter().zip(&r3.nodes) {
            assert!((y.max_von_mises_pa / x.max_von_mises_pa - 3.0).abs() < 1e-12);
            assert!(
                (y.max_principal_pa + 3.0 * x.min_principal_pa).abs() < 1e-6 * x.max_von_mises_pa
            );
        }
    }

    #[test]
    fn quasi_static_removes_the_inertia_of_a_free_vibration() {
        // A mode in free vibration, η = cos ωt, has no modal load: η + η̈/ω² ≈ 0.
        let f = 20.0;
        let dt = 1e-3;
        let w = 2.0 * std::f64::consts::PI * f;
        let data: Vec<f64> = (0..500)
            .flat_map(|t| [(w * t as f64 * dt).cos(), 0.3])
            .collect();
        let h = ModalHistory::new(2, dt, data).unwrap();
        let qs = h.quasi_static(&[f, 0.0], 0.01).unwrap();
        for t in 1..499 {
            // Central difference error ≈ (ω dt)²/12 relative.
            assert!(qs.data[2 * t].abs() < 0.012, "t {t}: {}", qs.data[2 * t]);
            assert_eq!(qs.data[2 * t + 1], 0.3); // rigid mode untouched
        }
        // A slowly varying (quasi-static) coordinate is kept: η̈/ω² is tiny.
        let slow: Vec<f64> = (0..500).map(|t| (0.5 * t as f64 * dt).sin()).collect();
        let hs = ModalHistory::new(1, dt, slow.clone()).unwrap();
        let qs = hs.quasi_static(&[200.0], 0.01).unwrap();
        for (a, b) in qs.data.iter().zip(&slow) {
            assert!((a - b).abs() < 1e-6);
        }
    }

    #[test]
    fn mismatches_and_bad_values_are_refused() {
        let (shapes, _) = random_case(3, 4, 10, 4);
        let h = ModalHistory::new(3, 1e-3, vec![0.0; 30]).unwrap();
        assert!(matches!(
            recover(&shapes, &h, &RecoveryConfig::default(), &|_| {}),
            Err(StressError::Mismatch { .. })
        ));
        assert!(matches!(
            ModalHistory::new(2, 1e-3, vec![0.0, f64::NAN, 1.0, 2.0]),
            Err(StressError::NonFiniteCoordinate { sample: 0, mode: 1 })
        ));
        assert!(ModalHistory::new(2, 0.0, vec![0.0; 4]).is_err());
        assert!(ShapeMatrix::from_flat(&[0.0; 7], 1).is_err());
        assert!(matches!(
            ShapeMatrix::from_flat(&[f32::NAN; 6], 1),
            Err(StressError::NonFiniteShape { .. })
        ));
        let cfg = RecoveryConfig {
            fatigue_nodes: Some(vec![5]),
            ..Default::default()
        };
        let h4 = ModalHistory::new(4, 1e-3, vec![0.0; 40]).unwrap();
        assert!(recover(&shapes, &h4, &cfg, &|_| {}).is_err());
    }
}
