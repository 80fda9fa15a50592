//! Critical-plane search: the damage of a multiaxial stress history judged on material
//! planes. On each sampled plane the normal stress `σₙ(t) = nᵀ σ(t) n` is rainflow-counted and
//! its damage summed; the plane with the largest damage is the critical one (seed section
//! 2.4: FEMFAT's approach, which handles out-of-phase loads that equivalent stresses miss).
//!
//! Planes are sampled on a hemisphere (a normal and its opposite are the same plane) on
//! rings of constant polar angle θ spaced at most `step` apart, with points on each ring
//! at most `step` apart along the ring, so every direction is within about `step/√2` of a
//! sample. The counters stream: stress samples go in one at a time.

use super::{FatigueError, MeanStressCorrection, PreparedSn, Rainflow, SnCurve, cycle_damage};

/// The sampled plane normals, with the weights that turn a stress tensor (σxx, σyy, σzz,
/// τxy, τyz, τzx) into the normal stress on each plane.
#[derive(Clone, Debug)]
pub struct PlaneSet {
    pub normals: Vec<[f64; 3]>,
    weights: Vec<[f64; 6]>,
}

impl PlaneSet {
    /// Normals on a hemisphere at most `max_step_deg` apart (0 < step ≤ 10 keeps the issue's
    /// "at most every 10°"; any step up to 90° is accepted).
    pub fn hemisphere(max_step_deg: f64) -> Result<Self, FatigueError> {
        if !(max_step_deg.is_finite() && max_step_deg > 0.0 && max_step_deg <= 90.0) {
            return Err(FatigueError::Parameter {
                name: "plane_step_deg",
                value: max_step_deg,
                expected: "an angle in (0, 90] degrees",
            });
        }
        let n_theta = (90.0 / max_step_deg).ceil() as usize;
        let mut normals = Vec::new();
        for i in 0..=n_theta {
            let theta = (i as f64 * 90.0 / n_theta as f64).to_radians();
            if i == 0 {
                normals.push([0.0, 0.0, 1.0]);
                continue;
            }
            // On the equator n and −n are both on the ring: half a turn suffices.
            let (turn, n_phi) = if i == n_theta {
                (180.0, (180.0 / max_step_deg).ceil() as usize)
            } else {
                (360.0, (360.0 * theta.sin() / max_step_deg).ceil() as usize)
            };
            for j in 0..n_phi {
                let phi = (j as f64 * turn / n_phi as f64).to_radians();
                let z = if i == n_theta { 0.0 } else { theta.cos() };
                normals.push([theta.sin() * phi.cos(), theta.sin() * phi.sin(), z]);
            }
        }
        let weights = normals
            .iter()
            .map(|n| {
                [
                    n[0] * n[0],
                    n[1] * n[1],
                    n[2] * n[2],
                    2.0 * n[0] * n[1],
                    2.0 * n[1] * n[2],
                    2.0 * n[2] * n[0],
                ]
            })
            .collect();
        Ok(PlaneSet { normals, weights })
    }

    pub fn len(&self) -> usize {
        self.normals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Normal stress on plane `k` for the tensor `s` (σxx, σyy, σzz, τxy, τyz, τzx).
    #[inline]
    pub fn normal_stress(&self, k: usize, s: &[f64; 6]) -> f64 {
        weighted_normal_stress(&self.weights[k], s)
    }
}

/// `σₙ = nᵀ σ n` from a plane's weights (see [`PlaneSet`]): the one expression both
/// [`PlaneSet::normal_stress`] and the block counter use, so they agree bit for bit.
#[inline(always)]
fn weighted_normal_stress(w: &[f64; 6], s: &[f64; 6]) -> f64 {
    w[0] * s[0] + w[1] * s[1] + w[2] * s[2] + w[3] * s[3] + w[4] * s[4] + w[5] * s[5]
}

/// The outcome at one node: the damage on the critical plane and its normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneDamage {
    pub damage: f64,
    pub normal: [f64; 3],
}

/// Streaming critical-plane damage for one node: one rainflow counter per plane.
#[derive(Clone, Debug)]
pub struct CriticalPlaneCounter {
    counters: Vec<Rainflow>,
    damage: Vec<f64>,
    sn: PreparedSn,
    msc: MeanStressCorrection,
}

impl CriticalPlaneCounter {
    pub fn new(planes: &PlaneSet, sn: SnCurve, msc: MeanStressCorrection) -> Self {
        CriticalPlaneCounter {
            counters: vec![Rainflow::new(); planes.len()],
            damage: vec![0.0; planes.len()],
            sn: PreparedSn::new(sn),
            msc,
        }
    }

    /// Feeds one stress tensor sample (Pa).
    #[inline]
    pub fn push(&mut self, planes: &PlaneSet, s: &[f64; 6]) {
        let (sn, msc) = (self.sn, self.msc);
        for (k, (rf, d)) in self
            .counters
            .iter_mut()
            .zip(self.damage.iter_mut())
            .enumerate()
        {
            let x = planes.normal_stress(k, s);
            rf.push(x, &mut |r, m, c| *d += cycle_damage(&sn, &msc, r, m, c));
        }
    }

    /// Feeds a block of stress tensor samples (Pa) in time order: the same counts and the
    /// same sums, bit for bit, as [`push`](Self::push) on each sample in turn, because the
    /// planes' counters are independent. Plane by plane over the block, the plane's weights,
    /// its counter and its running damage stay in registers instead of being reloaded for
    /// every sample (stress recovery feeds a block of `block_samples` per node: about half
    /// the time of a campaign's or the demo's fatigue evaluation, README).
    pub fn push_block(&mut self, planes: &PlaneSet, samples: &[[f64; 6]]) {
        let (sn, msc) = (self.sn, self.msc);
        for ((rf, d), w) in self
            .counters
            .iter_mut()
            .zip(self.damage.iter_mut())
            .zip(planes.weights.iter())
        {
            let mut acc = *d;
            let mut sink = |r, m, c| acc += cycle_damage(&sn, &msc, r, m, c);
            for s in samples {
                rf.push(weighted_normal_stress(w, s), &mut sink);
            }
            *d = acc;
        }
    }

    /// Ends the history (residue as half cycles) and returns the critical plane; the
    /// counter is ready for the next node afterwards.
    pub fn finish(&mut self, planes: &PlaneSet) -> PlaneDamage {
        let (sn, msc) = (self.sn, self.msc);
        for (rf, d) in self.counters.iter_mut().zip(self.damage.iter_mut()) {
            rf.finish(&mut |r, m, c| *d += cycle_damage(&sn, &msc, r, m, c));
        }
        let mut best = 0;
        for k in 1..self.damage.len() {
            if self.damage[k] > self.damage[best] {
                best = k;
            }
        }
        let out = PlaneDamage {
            damage: self.damage[best],
            normal: planes.normals[best],
        };
        self.damage.iter_mut().for_each(|d| *d = 0.0);
        out
    }
}

/// Critical-plane damage of a whole tensor history (convenience for tests and small data).
pub fn critical_plane_damage(
    history: &[[f64; 6]],
    planes: &PlaneSet,
    sn: SnCurve,
    msc: MeanStressCorrection,
) -> PlaneDamage {
    let mut c = CriticalPlaneCounter::new(planes, sn, msc);
    for s in history {
        c.push(planes, s);
    }
    c.finish(planes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fatigue::signal_damage;
    use rand::{RngExt, SeedableRng};

    fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
        let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).abs().min(1.0);
        d.acos().to_degrees()
    }

    #[test]
    fn hemisphere_covers_every_direction_within_the_step() {
        let p = PlaneSet::hemisphere(10.0).unwrap();
        assert!(p.len() > 150 && p.len() < 300, "{}", p.len());
        for n in &p.normals {
            assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) - 1.0).abs() < 1e-12);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut worst: f64 = 0.0;
        for _ in 0..3000 {
            let v: [f64; 3] = [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let u = [v[0] / l, v[1] / l, v[2] / l];
            let best = p
                .normals
                .iter()
                .map(|n| angle_deg(*n, u))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(best);
        }
        assert!(worst <= 10.0 / 2f64.sqrt() + 0.1, "worst gap {worst}°");
        assert!(PlaneSet::hemisphere(0.0).is_err());
        assert!(PlaneSet::hemisphere(f64::NAN).is_err());
    }

    #[test]
    fn uniaxial_history_picks_the_load_axis_with_the_uniaxial_damage() {
        let sn = SnCurve::basquin(5.0, 1e6, 400e6).unwrap();
        let msc = MeanStressCorrection::Goodman { ultimate_pa: 600e6 };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let sig: Vec<f64> = (0..2000).map(|_| rng.random_range(-150e6..250e6)).collect();
        let planes = PlaneSet::hemisphere(10.0).unwrap();
        let hist: Vec<[f64; 6]> = sig.iter().map(|&s| [s, 0.0, 0.0, 0.0, 0.0, 0.0]).collect();
        let pd = critical_plane_damage(&hist, &planes, sn, msc);
        let uni = signal_damage(&sig, &sn, &msc).unwrap();
        assert!(
            (pd.damage / uni - 1.0).abs() < 1e-9,
            "{} vs {uni}",
            pd.damage
        );
        assert!(
            angle_deg(pd.normal, [1.0, 0.0, 0.0]) < 1e-6,
            "{:?}",
            pd.normal
        );
        // The same history along z.
        let hz: Vec<[f64; 6]> = sig.iter().map(|&s| [0.0, 0.0, s, 0.0, 0.0, 0.0]).collect();
        let pz = critical_plane_damage(&hz, &planes, sn, msc);
        assert!((pz.damage / uni - 1.0).abs() < 1e-9);
        assert!(angle_deg(pz.normal, [0.0, 0.0, 1.0]) < 1e-6);
    }

    #[test]
    fn block_counting_equals_sample_by_sample_bit_for_bit() {
        // A multiaxial history with out-of-phase components and plateaus, judged with the LCA
        // steel (FKM mean stress, Haibach's knee): blocks of uneven length, one counter per
        // path, every plane's damage equal to the last bit.
        let mat = crate::fatigue::Material::lca_steel();
        let planes = PlaneSet::hemisphere(10.0).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let hist: Vec<[f64; 6]> = (0..3000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let mut s: [f64; 6] = std::array::from_fn(|c| {
                    120e6 * (t * (7.0 + c as f64) + c as f64).sin() + rng.random_range(-60e6..60e6)
                });
                if i % 97 < 3 {
                    s = [50e6, 0.0, -20e6, 0.0, 10e6, 0.0]; // a plateau
                }
                s
            })
            .collect();
        let mut one = CriticalPlaneCounter::new(&planes, mat.sn, mat.mean_stress);
        let mut blocks = one.clone();
        for s in &hist {
            one.push(&planes, s);
        }
        let mut rest = &hist[..];
        for len in [1, 700, 0, 1023, 5].iter().cycle() {
            if rest.is_empty() {
                break;
            }
            let (b, r) = rest.split_at((*len).min(rest.len()));
            blocks.push_block(&planes, b);
            rest = r;
        }
        assert!(one.damage.iter().all(|d| *d > 0.0));
        let bits =
            |c: &CriticalPlaneCounter| c.damage.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&one), bits(&blocks));
        let (a, b) = (one.finish(&planes), blocks.finish(&planes));
        assert_eq!(a.damage.to_bits(), b.damage.to_bits());
        assert_eq!(a.normal, b.normal);
    }

    #[test]
    fn pure_shear_is_critical_at_45_degrees() {
        // τxy(t) alternating ±τ: principal normal stress ±τ on planes at 45° in x-y.
        let tau = 200e6;
        let sn = SnCurve::basquin(5.0, 1e6, 400e6).unwrap();
        let msc = MeanStressCorrection::None;
        let hist: Vec<[f64; 6]> = (0..201)
            .map(|i| [0.0, 0.0, 0.0, if i % 2 == 0 { tau } else { -tau }, 0.0, 0.0])
            .collect();
        let planes = PlaneSet::hemisphere(10.0).unwrap();
        let pd = critical_plane_damage(&hist, &planes, sn, msc);
        // Exact plane: 100 cycles of range 2τ. The nearest sampled plane is ≤ 5° off in φ,
        // where σₙ = τ sin 2φ: the range shrinks by at most cos(10°).
        let exact = 100.0 / sn.cycles_to_failure(2.0 * tau);
        assert!(
            pd.damage <= exact * (1.0 + 1e-12),
            "{} > {exact}",
            pd.damage
        );
        assert!(
            pd.damage >= exact * 10f64.to_radians().cos().powi(5) * (1.0 - 1e-9),
            "{} vs {exact} at {:?}",
            pd.damage,
            pd.normal
        );
        let d1 = angle_deg(pd.normal, [0.5f64.sqrt(), 0.5f64.sqrt(), 0.0]);
        let d2 = angle_deg(pd.normal, [0.5f64.sqrt(), -(0.5f64.sqrt()), 0.0]);
        assert!(d1.min(d2) <= 5.0 + 1e-9, "{:?}", pd.normal);
    }
}
