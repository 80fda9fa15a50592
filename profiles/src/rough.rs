//! Stochastic rough roads: Gaussian moving average (eq. 4.14), Laplace moving average and
//! non-homogeneous Laplace (eqs. 4.15–4.20) and the hybrid model (eqs. 4.21–4.22), one
//! longitudinal track at a time; the multi-variate (two-dimensional) road builds on these in
//! [`crate::multivariate`].
//!
//! A rough road is a spectrum (the scale: variance = its integral), a kernel shape (the shape
//! of single irregularities) and an excitation (the distribution). The hybrid model of
//! Table 4.1 is `Z = p·Z0 + Z_LMA` with the Gaussian part carrying `p²` of the variance and
//! the `N` largest Laplace jumps the remaining `1 − p²` (Bogsjö et al. 2012; the thesis's
//! eq. 4.21 reads as if both parts had the full variance, which would make the road
//! `1 + p²` times too rough).

use crate::error::RoadError;
use crate::laplace;
use crate::moving_average::{KernelShape, MovingAverage};
use crate::spectrum::{IsoClass, Spectrum};
use rand::Rng;

/// The distribution of the road: what drives the moving average.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Excitation {
    /// Gaussian white noise: a stationary Gaussian road.
    Gaussian,
    /// Laplace motion with excess kurtosis `k_e` of the profile; variance factors per block of
    /// `block_length_m` (= dx for the LMA, longer for the non-homogeneous Laplace model).
    Laplace {
        excess_kurtosis: f64,
        block_length_m: f64,
    },
    /// The hybrid model: Gaussian part `p` plus the LMA's largest jumps (`k_e` as for the LMA).
    Hybrid { excess_kurtosis: f64, p: f64 },
}

/// A stochastic rough road model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RoughRoad {
    pub spectrum: Spectrum,
    pub shape: KernelShape,
    pub excitation: Excitation,
}

/// Table 4.1 values.
pub const THESIS_W1: f64 = 2.6;
pub const THESIS_W2: f64 = 2.1;
pub const THESIS_EXCESS_KURTOSIS: f64 = 3.1;
pub const THESIS_P: f64 = 0.6;
pub const THESIS_DX_M: f64 = 0.01;

impl RoughRoad {
    /// The hybrid road of Table 4.1 for an ISO class: BSI spectrum (eq. 4.6) with `C` from
    /// Table 4.2, w1 = 2.6, w2 = 2.1, k_e = 3.1, p = 0.6, q = 0.7, L_r = −1, c̃ = 10.
    pub fn hybrid_thesis(class: IsoClass) -> Self {
        RoughRoad {
            spectrum: Spectrum::bsi(class.gd_omega0_m3(), THESIS_W1, THESIS_W2),
            shape: KernelShape::THESIS,
            excitation: Excitation::Hybrid {
                excess_kurtosis: THESIS_EXCESS_KURTOSIS,
                p: THESIS_P,
            },
        }
    }

    /// A Gaussian ISO 8608 road (eq. 4.4) of a class, symmetric kernel.
    pub fn iso(class: IsoClass) -> Self {
        RoughRoad {
            spectrum: Spectrum::iso(class),
            shape: KernelShape::SYMMETRIC,
            excitation: Excitation::Gaussian,
        }
    }

    /// Plans the moving average for `n` samples at `dx_m`.
    pub fn plan(&self, n: usize, dx_m: f64) -> Result<MovingAverage, RoadError> {
        MovingAverage::new(&self.spectrum, &self.shape, n, dx_m)
    }

    /// One excitation on the plan's circle.
    pub fn excitation(
        &self,
        plan: &MovingAverage,
        rng: &mut impl Rng,
    ) -> Result<Vec<f64>, RoadError> {
        let m = plan.circle_len();
        let dx = plan.dx_m();
        if plan.variance_m2() == 0.0 {
            // A zero spectrum (e.g. roughness switched off): any excitation gives a flat road.
            return Ok(laplace::gaussian(m, rng));
        }
        match self.excitation {
            Excitation::Gaussian => Ok(laplace::gaussian(m, rng)),
            Excitation::Laplace {
                excess_kurtosis,
                block_length_m,
            } => {
                check_kurtosis(excess_kurtosis)?;
                if !(block_length_m.is_finite() && block_length_m > 0.0) {
                    return Err(RoadError::not_positive("block length", block_length_m));
                }
                let nu = plan.nu_for_excess_kurtosis(excess_kurtosis);
                let cells = (block_length_m / dx).round().max(1.0) as usize;
                laplace::laplace(m, dx, nu, cells, rng)
            }
            Excitation::Hybrid { excess_kurtosis, p } => {
                check_kurtosis(excess_kurtosis)?;
                let nu = plan.nu_for_excess_kurtosis(excess_kurtosis);
                laplace::hybrid(m, dx, nu, p, rng)
            }
        }
    }

    /// A profile of `n` samples at `dx_m` (m).
    pub fn profile(&self, n: usize, dx_m: f64, rng: &mut impl Rng) -> Result<Vec<f64>, RoadError> {
        let plan = self.plan(n, dx_m)?;
        let mut e = self.excitation(&plan, rng)?;
        Ok(plan.filter(&mut e))
    }
}

fn check_kurtosis(k: f64) -> Result<(), RoadError> {
    if k.is_finite() && k > 0.0 {
        Ok(())
    } else {
        Err(RoadError::not_positive("excess kurtosis k_e", k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::psd;
    use crate::spectrum::Band;
    use rand::SeedableRng;

    #[test]
    fn generated_variance_equals_spectrum_integral() {
        // Ensemble mean of the sample variance of a Gaussian ISO C road vs ∫Gd dΩ. The
        // integral of class C over the ISO band is 2.33e-4 m²; a π or 2π slip is caught.
        let road = RoughRoad::iso(IsoClass::C);
        let (n, dx) = (20_000, 0.05);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut acc = 0.0;
        let runs = 24;
        for _ in 0..runs {
            acc += psd::variance(&road.profile(n, dx, &mut rng).unwrap());
        }
        let expect = road.spectrum.variance_m2();
        let r = acc / runs as f64 / expect;
        // Sample variance of a 1 km window misses a little of the longest waves (~1/N_eff).
        assert!((r - 1.0).abs() < 0.08, "variance ratio {r}");
        // 16e-6·(1/(2π·0.011) − 1/(2π·2.83)) by hand.
        assert!((expect - 2.3058e-4).abs() < 0.0005e-4, "{expect}");
    }

    #[test]
    fn every_iso_class_is_recovered_by_the_fit() {
        // Ensemble over seeds: fitted w ≈ 2, Gd(n0) within 12 % of the class mean, class right.
        let (n, dx) = (40_000, 0.05);
        for class in IsoClass::ALL {
            let road = RoughRoad::iso(class);
            let mut ws = 0.0;
            let mut logs = 0.0;
            let runs = 4;
            for seed in 0..runs {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + seed);
                let z = road.profile(n, dx, &mut rng).unwrap();
                let fit = psd::classify(&z, dx).unwrap();
                assert_eq!(fit.iso_class, class, "seed {seed}: {fit:?}");
                ws += fit.waviness_w;
                logs += fit.gd_n0_m3.ln();
            }
            let w = ws / runs as f64;
            let gd = (logs / runs as f64).exp();
            // The generated Gd(n0) is Table 4.2's C at Ω0 = 1 moved to n0 with w = 2.
            let expect = class.gd_omega0_m3() * 2.0 * std::f64::consts::PI
                / (2.0 * std::f64::consts::PI * 0.1f64).powi(2);
            assert!((w - 2.0).abs() < 0.06, "{class:?}: w = {w}");
            assert!(
                (gd / expect - 1.0).abs() < 0.12,
                "{class:?}: {gd} vs {expect}"
            );
        }
    }

    #[test]
    fn gaussian_has_zero_excess_kurtosis_and_lma_matches_theory() {
        // A short-kernel spectrum keeps the test fast: many independent irregularities.
        let spectrum = Spectrum::OneSlope {
            gd_omega0_m3: 1e-5,
            omega0_rad_per_m: 1.0,
            waviness: 2.0,
            band: Band::cycles(0.5, 10.0),
        };
        let dx = 0.02;
        let n = 200_000;
        let g = RoughRoad {
            spectrum,
            shape: KernelShape::THESIS,
            excitation: Excitation::Gaussian,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let k = psd::kurtosis(&g.profile(n, dx, &mut rng).unwrap());
        assert!((k - 3.0).abs() < 0.1, "Gaussian kurtosis {k}");
        for k_e in [1.0, 3.1] {
            let l = RoughRoad {
                excitation: Excitation::Laplace {
                    excess_kurtosis: k_e,
                    block_length_m: dx,
                },
                ..g
            };
            // The LMA with ν from eq. 4.19: kurtosis 3 + 3ν∫f⁴/(∫f²)² = 3 + k_e.
            let plan = l.plan(n, dx).unwrap();
            let nu = plan.nu_for_excess_kurtosis(k_e);
            let (s2sq, s4) = plan.kernel_moments();
            let theory = 3.0 * (nu / dx) * s4 / s2sq;
            assert!((theory - k_e).abs() < 1e-9);
            let mut acc = 0.0;
            let runs = 4;
            for _ in 0..runs {
                acc += psd::kurtosis(&l.profile(n, dx, &mut rng).unwrap()) - 3.0;
            }
            let ke = acc / runs as f64;
            assert!((ke / k_e - 1.0).abs() < 0.15, "k_e {k_e}: measured {ke}");
        }
    }

    #[test]
    fn hybrid_keeps_the_variance_and_is_deterministic() {
        let road = RoughRoad::hybrid_thesis(IsoClass::C);
        let (n, dx) = (20_000, 0.05);
        let mut acc = 0.0;
        let runs = 24;
        for seed in 0..runs {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            acc += psd::variance(&road.profile(n, dx, &mut rng).unwrap());
        }
        let r = acc / runs as f64 / road.spectrum.variance_m2();
        assert!((r - 1.0).abs() < 0.15, "hybrid variance ratio {r}");
        let a = road
            .profile(1000, dx, &mut rand_chacha::ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        let b = road
            .profile(1000, dx, &mut rand_chacha::ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        assert_eq!(a, b);
    }
}
