//! Excitations of the moving-average road: Gaussian white noise, the Laplace motion of the
//! Laplace moving average (LMA, eqs. 4.17–4.20), the non-homogeneous Laplace model
//! (eqs. 4.15–4.16) and the truncated jump series of the hybrid model.
//!
//! Every excitation here has unit variance per sample, so [`MovingAverage`] scales it to the
//! target spectrum; they differ only in their distribution (kurtosis, clustering).
//!
//! Laplace motion (Bogsjö, Podgórski & Rychlik 2012): `Λ(s) = B(Γ(s))`, `Γ` a gamma process
//! with `E dΓ = ds`, `Var dΓ = ν ds`. On a grid, `ΔΓ_i ~ Gamma(shape dx/ν, scale ν)` and
//! `ΔΛ_i = √ΔΓ_i·Z_i`, so the excitation is `e_i = √(ΔΓ_i/dx)·Z_i`. The profile's excess
//! kurtosis is then `3ν·∫f⁴/(∫f²)²` (eq. 4.19 inverted).
//!
//! The non-homogeneous Laplace model of eq. 4.15 uses one variance factor per block of length
//! `L0`: `R_j ~ Gamma(shape L0/ν, scale ν/L0)` (mean 1, variance ν/L0). The thesis states
//! "shape 1/ν, scale ν", i.e. ν measured in units of L0; with ν in metres, as here, the LMA is
//! exactly the limit `L0 = dx` the thesis describes (`dx·R_j = ΔΓ_j`).
//!
//! The jump series (eqs. 4.17/4.18) is Rosiński's series for the gamma process on `[0, L]`:
//! jump `J_i = ν·e^{−ν·γ_i/L}·W_i` at a uniform location `U_i`, `γ_i` the arrival times of a
//! unit Poisson process, `W_i` standard exponential; the Laplace jump is `√J_i·Z_i`. Eq. 4.18
//! prints `e^{+νγ/L}` (a sign typo: the series must converge) and omits the Gaussian factor
//! `Z_i` (without it every irregularity would point up). Keeping the first `N` jumps keeps
//! `1 − e^{−νN/L}` of the variance; eq. 4.20's `N = −2(L/ν)·ln p` leaves exactly `p²`,
//! which the hybrid model's Gaussian part `p·Z0` supplies.
//!
//! Portability: `--seed` promises the same bytes on any machine, so the variates are drawn
//! here from the ChaCha stream with `libm` (pure Rust, the same bits everywhere) rather than
//! with `rand_distr`, whose samplers call the platform's `ln`/`exp`/`powf`: normals by
//! Marsaglia's polar method, exponentials by inversion, gammas by Marsaglia & Tsang (2000)
//! with the `U^{1/k}` boost for shape `k < 1`.

use crate::error::RoadError;
use rand::{Rng, RngExt};

/// Uniform in the open interval (0, 1): the top 53 bits of one draw, offset by half a step.
fn uniform_open(rng: &mut impl Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// A pair of independent standard normals (Marsaglia's polar method).
fn normal_pair(rng: &mut impl Rng) -> (f64, f64) {
    loop {
        let x = 2.0 * uniform_open(rng) - 1.0;
        let y = 2.0 * uniform_open(rng) - 1.0;
        let s = x * x + y * y;
        if s < 1.0 && s > 0.0 {
            let f = (-2.0 * libm::log(s) / s).sqrt();
            return (x * f, y * f);
        }
    }
}

/// One standard normal.
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    normal_pair(rng).0
}

/// One standard exponential (mean 1).
pub fn standard_exponential(rng: &mut impl Rng) -> f64 {
    -libm::log(uniform_open(rng))
}

/// One Gamma(shape, scale) variate; `shape`, `scale` finite and > 0.
pub fn gamma(shape: f64, scale: f64, rng: &mut impl Rng) -> f64 {
    if shape < 1.0 {
        // Gamma(k) = Gamma(k + 1)·U^{1/k}.
        let u = uniform_open(rng);
        return gamma(shape + 1.0, scale, rng) * libm::pow(u, 1.0 / shape);
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = standard_normal(rng);
        let t = 1.0 + c * x;
        if t <= 0.0 {
            continue;
        }
        let v = t * t * t;
        let u = uniform_open(rng);
        let x2 = x * x;
        if u < 1.0 - 0.0331 * x2 * x2 || libm::log(u) < 0.5 * x2 + d * (1.0 - v + libm::log(v)) {
            return d * v * scale;
        }
    }
}

/// Unit-variance Gaussian white noise.
pub fn gaussian(m: usize, rng: &mut impl Rng) -> Vec<f64> {
    let mut e = Vec::with_capacity(m + 1);
    while e.len() < m {
        let (a, b) = normal_pair(rng);
        e.push(a);
        e.push(b);
    }
    e.truncate(m);
    e
}

/// Laplace-motion excitation with variance factors per block of `block_cells` samples
/// (`block_cells = 1`: the LMA; larger: the non-homogeneous Laplace model). `nu_m` > 0.
pub fn laplace(
    m: usize,
    dx_m: f64,
    nu_m: f64,
    block_cells: usize,
    rng: &mut impl Rng,
) -> Result<Vec<f64>, RoadError> {
    if !(nu_m.is_finite() && nu_m > 0.0) {
        return Err(RoadError::not_positive("Laplace nu", nu_m));
    }
    let block_cells = block_cells.max(1);
    let l0 = block_cells as f64 * dx_m;
    let (shape, scale) = (l0 / nu_m, nu_m / l0);
    if !(shape.is_finite() && shape > 0.0 && scale.is_finite()) {
        return Err(RoadError::Inconsistent(format!(
            "Laplace variance factor: shape L0/nu = {shape} must be finite and > 0"
        )));
    }
    let mut e = Vec::with_capacity(m);
    while e.len() < m {
        let s = gamma(shape, scale, rng).sqrt();
        for _ in 0..block_cells.min(m - e.len()) {
            e.push(s * standard_normal(rng));
        }
    }
    Ok(e)
}

/// Number of jumps eq. 4.20 keeps for irregularity parameter `p` on a circle of `length_m`.
pub fn jump_count(p: f64, length_m: f64, nu_m: f64) -> f64 {
    if p >= 1.0 {
        0.0
    } else {
        (-2.0 * (length_m / nu_m) * libm::log(p)).ceil()
    }
}

/// Most jumps we draw; beyond this `p` is so small that the pure LMA is the model meant.
pub const MAX_JUMPS: f64 = 2e8;

/// Hybrid excitation (eqs. 4.21/4.22): `p·W` plus the `N` largest Laplace jumps, so the total
/// variance per sample is 1 (`p²` Gaussian + `1 − p²` jumps on average). `p = 0` is the full
/// LMA; `p = 1` Gaussian.
pub fn hybrid(
    m: usize,
    dx_m: f64,
    nu_m: f64,
    p: f64,
    rng: &mut impl Rng,
) -> Result<Vec<f64>, RoadError> {
    if !(0.0..=1.0).contains(&p) {
        return Err(RoadError::out_of_range(
            "irregularity parameter p",
            p,
            "in [0, 1]",
        ));
    }
    if p == 0.0 {
        return laplace(m, dx_m, nu_m, 1, rng);
    }
    if !(nu_m.is_finite() && nu_m > 0.0) {
        return Err(RoadError::not_positive("Laplace nu", nu_m));
    }
    let length = m as f64 * dx_m;
    let n = jump_count(p, length, nu_m);
    if n > MAX_JUMPS {
        return Err(RoadError::TooLarge(format!(
            "p = {p} needs {n:.3e} irregularities; use p = 0 (the pure LMA) instead"
        )));
    }
    let mut e = gaussian(m, rng);
    for x in &mut e {
        *x *= p;
    }
    let mut gamma_t = 0.0;
    for _ in 0..n as u64 {
        gamma_t += standard_exponential(rng);
        let w = standard_exponential(rng);
        let jump = nu_m * libm::exp(-nu_m * gamma_t / length) * w;
        let z = standard_normal(rng);
        // u64 range: the same draw on 32- and 64-bit machines.
        let at = rng.random_range(0..m as u64) as usize;
        e[at] += (jump / dx_m).sqrt() * z;
    }
    Ok(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn moments(e: &[f64]) -> (f64, f64) {
        let n = e.len() as f64;
        let m2 = e.iter().map(|v| v * v).sum::<f64>() / n;
        let m4 = e.iter().map(|v| v.powi(4)).sum::<f64>() / n;
        (m2, m4 / (m2 * m2))
    }

    #[test]
    fn portable_samplers_have_the_right_moments() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = 200_000;
        let z = gaussian(n, &mut rng);
        let mean = z.iter().sum::<f64>() / n as f64;
        let (m2, k) = moments(&z);
        assert!(
            mean.abs() < 0.01 && (m2 - 1.0).abs() < 0.01 && (k - 3.0).abs() < 0.05,
            "{mean} {m2} {k}"
        );
        let x: Vec<f64> = (0..n).map(|_| standard_exponential(&mut rng)).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        assert!(
            (mean - 1.0).abs() < 0.01 && (var - 1.0).abs() < 0.03,
            "{mean} {var}"
        );
        // Gamma(k, θ): mean kθ, variance kθ², both branches (k < 1 boosted, k ≥ 1).
        for (shape, scale) in [(0.05, 20.0), (0.5, 2.0), (3.0, 0.5)] {
            let g: Vec<f64> = (0..n).map(|_| gamma(shape, scale, &mut rng)).collect();
            let mean = g.iter().sum::<f64>() / n as f64;
            let var = g.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
            let (em, ev) = (shape * scale, shape * scale * scale);
            assert!(
                (mean / em - 1.0).abs() < 0.03,
                "k={shape}: mean {mean} vs {em}"
            );
            assert!(
                (var / ev - 1.0).abs() < 0.08,
                "k={shape}: var {var} vs {ev}"
            );
        }
    }

    #[test]
    fn laplace_increments_have_unit_variance_and_gamma_kurtosis() {
        // e = √R·Z, R ~ Gamma(dx/ν, ν/dx): E e² = 1, E e⁴ = 3(1 + ν/dx).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let (dx, nu) = (0.01, 0.02);
        let e = laplace(400_000, dx, nu, 1, &mut rng).unwrap();
        let (m2, k) = moments(&e);
        assert!((m2 - 1.0).abs() < 0.03, "{m2}");
        let expect = 3.0 * (1.0 + nu / dx);
        assert!((k / expect - 1.0).abs() < 0.1, "{k} vs {expect}");
    }

    #[test]
    fn non_homogeneous_blocks_share_one_variance_factor() {
        // Blocks of 50 cells: R ~ Gamma(L0/ν, ν/L0), E e⁴ = 3(1 + ν/L0), and e²'s within a
        // block are correlated (same R) while blocks are independent.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let (dx, nu, cells) = (0.01, 0.4, 50);
        let e = laplace(500_000, dx, nu, cells, &mut rng).unwrap();
        let (m2, k) = moments(&e);
        assert!((m2 - 1.0).abs() < 0.05, "{m2}");
        let l0 = cells as f64 * dx;
        let expect = 3.0 * (1.0 + nu / l0);
        assert!((k / expect - 1.0).abs() < 0.1, "{k} vs {expect}");
        // Block energies vary like R: Var(mean e² over a block) ≈ ν/L0 (+ 2/cells of noise).
        let means: Vec<f64> = e
            .chunks(cells)
            .map(|c| c.iter().map(|v| v * v).sum::<f64>() / cells as f64)
            .collect();
        let mm = means.iter().sum::<f64>() / means.len() as f64;
        let var = means.iter().map(|v| (v - mm).powi(2)).sum::<f64>() / means.len() as f64;
        let theory = (1.0 + nu / l0) * (1.0 + 2.0 / cells as f64) - 1.0;
        assert!((var / theory - 1.0).abs() < 0.15, "{var} vs {theory}");
    }

    #[test]
    fn hybrid_excitation_splits_variance_p_squared() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (dx, nu, p) = (0.01, 0.5, 0.6);
        let e = hybrid(1_000_000, dx, nu, p, &mut rng).unwrap();
        let (m2, k) = moments(&e);
        assert!((m2 - 1.0).abs() < 0.05, "{m2}");
        assert!(k > 3.5, "jumps make it heavy-tailed: {k}");
        let g = hybrid(100_000, dx, nu, 1.0, &mut rng).unwrap();
        let (m2, k) = moments(&g);
        assert!((m2 - 1.0).abs() < 0.02 && (k - 3.0).abs() < 0.1);
        assert!(hybrid(10, dx, nu, 1.5, &mut rng).is_err());
        assert!(laplace(10, dx, -1.0, 1, &mut rng).is_err());
    }
}
