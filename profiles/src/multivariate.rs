//! The hybrid multi-variate (3D) road of seed section 4.6.1.2: long sections that are
//! neither identical nor independent, with a physically sensible lateral coherence.
//!
//! Every long section is a hybrid road with the same spectrum and kernel. Each gets its own
//! excitation (Gaussian part and Laplace jumps); the sections are then mixed **per spatial
//! frequency** with the Cholesky factor `L(Ω)` of the coherence matrix
//! `R_jk(Ω) = ρ(Ω, |v_j − v_k|)`: `Z_j(Ω) = H(Ω)·Σ_k L_jk(Ω)·E_k(Ω)`. The rows of `L` have unit
//! norm, so each section keeps the target spectrum exactly, and the cross-spectrum of two
//! sections is `ρ·Gd`: the coherence is the model's by construction (field notes: mixing
//! random phases instead gives the wrong coherence).
//!
//! Coherence models:
//! - [`Coherence::Isotropic`]: Kamash & Robson (1978), the coherence of two parallel tracks
//!   `b` apart on an isotropic surface with track spectrum `∝ Ω^−w`:
//!   `ρ(Ω) = 2(Ωb/2)^{w/2}·K_{w/2}(Ωb)/Γ(w/2)` (= Ωb·K₁(Ωb) for w = 2). Long waves are common
//!   to both tracks, short ones independent. `w` is the spectrum's local waviness.
//! - [`Coherence::Layered`]: the thesis's two layers (Table 4.3), a laterally uniform layer of
//!   roughness `C_m` plus independent sections of `C_0`: the coherence `C_m/(C_m + C_0)` at
//!   every frequency and separation. The thesis uses w1 = 2.9, w2 = 2.3 for this road (step 1).
//!
//! `L(Ω)` varies slowly with Ω, so it is factorised at 256 log-spaced frequencies over the
//! band and each DFT bin uses the nearest one (relative frequency error < 1.5 %).

use crate::error::RoadError;
use crate::rough::RoughRoad;
use crate::special::matern_correlation;
use crate::spectrum::IsoClass;
use rand::Rng;
use realfft::num_complex::Complex;

/// Lateral coherence between long sections.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Coherence {
    /// Kamash & Robson isotropic surface.
    Isotropic,
    /// The thesis's layered road: constant coherence `rho` between distinct sections.
    Layered { rho: f64 },
}

impl Coherence {
    /// The layered coherence `C_m/C` of Table 4.3 for a class.
    pub fn thesis_layered(class: IsoClass) -> Coherence {
        let (cm, c0) = class.split_m3();
        Coherence::Layered {
            rho: cm / (cm + c0),
        }
    }

    /// ρ(Ω) for two tracks `b_m` apart with local waviness `w`.
    pub fn rho(&self, omega_rad_per_m: f64, b_m: f64, w: f64) -> f64 {
        if b_m == 0.0 {
            return 1.0;
        }
        match *self {
            Coherence::Isotropic => matern_correlation(0.5 * w, omega_rad_per_m * b_m),
            Coherence::Layered { rho } => rho,
        }
    }
}

/// Thesis step 1 waviness for the multi-variate road.
pub const THESIS_3D_W1: f64 = 2.9;
pub const THESIS_3D_W2: f64 = 2.3;

const NODES: usize = 256;

/// Lower-triangular Cholesky factor of a symmetric positive semi-definite matrix (row-major
/// n×n), tolerating round-off singularity (negative pivots are clamped to 0).
fn cholesky(a: &[f64], n: usize) -> Vec<f64> {
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        let d = d.max(0.0).sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = if d > 1e-12 { s / d } else { 0.0 };
        }
    }
    // Re-normalise rows so each section keeps unit gain even where pivots were clamped.
    for i in 0..n {
        let norm: f64 = (0..=i).map(|k| l[i * n + k].powi(2)).sum::<f64>().sqrt();
        if norm > 0.0 {
            for k in 0..=i {
                l[i * n + k] /= norm;
            }
        } else {
            l[i * n + i] = 1.0;
        }
    }
    l
}

/// Long sections at lateral positions `v_m` (m), `n` samples at `dx_m` each, coupled by
/// `coherence`. Returns one profile per position.
pub fn sections(
    road: &RoughRoad,
    coherence: Coherence,
    v_m: &[f64],
    n: usize,
    dx_m: f64,
    rng: &mut impl Rng,
) -> Result<Vec<Vec<f64>>, RoadError> {
    if v_m.is_empty() {
        return Err(RoadError::Inconsistent(
            "at least one long section is needed".into(),
        ));
    }
    if let Coherence::Layered { rho } = coherence
        && !(0.0..=1.0).contains(&rho)
    {
        return Err(RoadError::out_of_range(
            "layered coherence",
            rho,
            "in [0, 1]",
        ));
    }
    let plan = road.plan(n, dx_m)?;
    let nv = v_m.len();
    let mut spectra = Vec::with_capacity(nv);
    for _ in 0..nv {
        let mut e = road.excitation(&plan, rng)?;
        spectra.push(plan.forward(&mut e));
    }
    // Cholesky factors at log-spaced nodes over the band.
    let band = road.spectrum.band();
    let (lo, hi) = (libm::log(band.lo_rad_per_m), libm::log(band.hi_rad_per_m));
    let node_of = |om: f64| -> usize {
        let t = (libm::log(om) - lo) / (hi - lo);
        ((t * (NODES - 1) as f64).round().max(0.0) as usize).min(NODES - 1)
    };
    let mut factors = Vec::with_capacity(NODES);
    let mut r = vec![0.0; nv * nv];
    // ρ depends on the distance only: evaluate each distinct one once per node (a regular
    // grid has nv of them, not nv²); the Bessel function is the generator's hot spot.
    let mut seen: Vec<(u64, f64)> = Vec::with_capacity(nv);
    for i in 0..NODES {
        let om = libm::exp(lo + (hi - lo) * i as f64 / (NODES - 1) as f64);
        let w = road.spectrum.local_waviness(om);
        seen.clear();
        for a in 0..nv {
            for b in 0..=a {
                let d = (v_m[a] - v_m[b]).abs();
                let rho = match seen.iter().find(|(bits, _)| *bits == d.to_bits()) {
                    Some(&(_, rho)) => rho,
                    None => {
                        let rho = coherence.rho(om, d, w);
                        seen.push((d.to_bits(), rho));
                        rho
                    }
                };
                r[a * nv + b] = rho;
                r[b * nv + a] = rho;
            }
        }
        factors.push(cholesky(&r, nv));
    }
    let m = plan.circle_len();
    let d_omega = 2.0 * std::f64::consts::PI / (m as f64 * dx_m);
    let transfer = plan.transfer();
    let mut mixed = vec![vec![Complex::new(0.0, 0.0); transfer.len()]; nv];
    let mut e_k = vec![Complex::new(0.0, 0.0); nv];
    for (k, h) in transfer.iter().enumerate() {
        if h.norm_sqr() == 0.0 {
            continue;
        }
        let l = &factors[node_of(k as f64 * d_omega)];
        for j in 0..nv {
            e_k[j] = spectra[j][k];
        }
        for j in 0..nv {
            let mut s = Complex::new(0.0, 0.0);
            for q in 0..=j {
                s += e_k[q] * l[j * nv + q];
            }
            mixed[j][k] = s * h;
        }
    }
    Ok(mixed.iter_mut().map(|s| plan.inverse(s)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moving_average::KernelShape;
    use crate::rough::Excitation;
    use crate::spectrum::Spectrum;
    use rand::SeedableRng;
    use realfft::RealFftPlanner;

    /// Magnitude-squared coherence estimate of two records, Welch-averaged.
    fn coherence_at(a: &[f64], b: &[f64], seg: usize, dx: f64) -> (Vec<f64>, Vec<f64>) {
        let mut planner = RealFftPlanner::<f64>::new();
        let fft = planner.plan_fft_forward(seg);
        let nb = seg / 2 + 1;
        let (mut saa, mut sbb) = (vec![0.0; nb], vec![0.0; nb]);
        let mut sab = vec![Complex::new(0.0, 0.0); nb];
        let mut start = 0;
        while start + seg <= a.len() {
            let w =
                |i: usize| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / seg as f64).cos();
            let mut xa: Vec<f64> = (0..seg).map(|i| a[start + i] * w(i)).collect();
            let mut xb: Vec<f64> = (0..seg).map(|i| b[start + i] * w(i)).collect();
            let mut fa = fft.make_output_vec();
            let mut fb = fft.make_output_vec();
            fft.process(&mut xa, &mut fa).unwrap();
            fft.process(&mut xb, &mut fb).unwrap();
            for k in 0..nb {
                saa[k] += fa[k].norm_sqr();
                sbb[k] += fb[k].norm_sqr();
                sab[k] += fa[k] * fb[k].conj();
            }
            start += seg / 2;
        }
        let om: Vec<f64> = (0..nb)
            .map(|k| 2.0 * std::f64::consts::PI * k as f64 / (seg as f64 * dx))
            .collect();
        let c: Vec<f64> = (0..nb)
            .map(|k| sab[k].norm_sqr() / (saa[k] * sbb[k]))
            .collect();
        (om, c)
    }

    #[test]
    fn two_track_coherence_follows_kamash_robson() {
        // Gaussian sections 1.5 m apart (a wheel track), w = 2: ρ = Ωb·K1(Ωb).
        let road = RoughRoad {
            spectrum: Spectrum::one_slope(16e-6, 2.0),
            shape: KernelShape::SYMMETRIC,
            excitation: Excitation::Gaussian,
        };
        let (n, dx, b) = (200_000, 0.05, 1.5);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let z = sections(
            &road,
            Coherence::Isotropic,
            &[-0.5 * b, 0.5 * b],
            n,
            dx,
            &mut rng,
        )
        .unwrap();
        let (om, c) = coherence_at(&z[0], &z[1], 1024, dx);
        let mut checked = 0;
        for (o, c) in om.iter().zip(&c) {
            // Where the model is informative (ρ² between 0.1 and 0.9) and inside the band.
            let rho = Coherence::Isotropic.rho(*o, b, 2.0);
            if rho * rho > 0.1 && rho * rho < 0.9 && *o > 0.2 {
                assert!((c - rho * rho).abs() < 0.12, "Ω {o}: {c} vs {}", rho * rho);
                checked += 1;
            }
        }
        assert!(checked >= 3, "{checked}");
        // And the tracks are neither identical nor independent overall.
        let r = correlation(&z[0], &z[1]);
        assert!(r > 0.2 && r < 0.99, "{r}");
    }

    fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let mut sab = 0.0;
        let mut saa = 0.0;
        let mut sbb = 0.0;
        for i in 0..a.len() {
            sab += (a[i] - ma) * (b[i] - mb);
            saa += (a[i] - ma).powi(2);
            sbb += (b[i] - mb).powi(2);
        }
        sab / (saa * sbb).sqrt()
    }

    #[test]
    fn layered_coherence_is_the_table_split() {
        let mut road = RoughRoad::hybrid_thesis(IsoClass::C);
        road.spectrum = Spectrum::bsi(16e-6, THESIS_3D_W1, THESIS_3D_W2);
        let coh = Coherence::thesis_layered(IsoClass::C);
        let Coherence::Layered { rho } = coh else {
            unreachable!()
        };
        assert!((rho - 14.0 / 16.0).abs() < 1e-12);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let z = sections(&road, coh, &[-1.0, 0.0, 1.0], 40_000, 0.05, &mut rng).unwrap();
        let r = correlation(&z[0], &z[2]);
        assert!((r - rho).abs() < 0.06, "{r}");
        // Each section keeps its variance.
        let v0 = crate::psd::variance(&z[0]);
        let v2 = crate::psd::variance(&z[2]);
        assert!((v0 / v2 - 1.0).abs() < 0.5);
    }
}
