//! Measuring a profile: displacement PSD (eq. 4.1 periodogram and Welch), the ISO 8608
//! least-squares fit of waviness `w` and level `Gd(n0)`, the ISO class, and kurtosis.
//!
//! Estimates are one-sided, in the cyclic form `Gd(n)` (m³, n in cycles/m), as ISO 8608 and
//! the contract's `psd_m3` use. Eq. 4.1 is `Φ = 2/(N·Fs)·|fft(z)|²` with `Fs = 1/dx`
//! (samples per metre); we do not double the DC and Nyquist bins, so that
//! `Σ Φ_k·Δn` equals the sample variance exactly (Parseval), and we remove the mean first.
//!
//! **Fit.** A raw periodogram bin is (for a Gaussian road) the true PSD times an
//! exponential variable, so the mean of its logarithm is biased low by Euler's γ (a factor
//! 0.56). ISO 8608 smooths the PSD in fractional-octave bands before the log-log fit; we
//! average the periodogram in third-octave bands over the ISO band and correct each band's
//! log-mean for the exact bias `ψ(m) − ln m` of a mean of `m` exponentials, weighting bands
//! by `1/ψ'(m)` (the variance of that log-mean). The fit is then unbiased for any class.

use crate::special::{digamma, trigamma};
use crate::spectrum::{IsoClass, N0_CYCLES_PER_M};
use realfft::RealFftPlanner;
use std::f64::consts::PI;

/// A one-sided displacement PSD estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Psd {
    /// Spatial frequencies (cycles/m), ascending, DC excluded.
    pub n_cycles_per_m: Vec<f64>,
    /// `Gd(n)` (m³) at those frequencies.
    pub gd_m3: Vec<f64>,
    /// Bin width (cycles/m).
    pub dn_cycles_per_m: f64,
}

/// Why an analysis could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PsdError {
    #[error("profile has {got} samples; at least {need} are needed")]
    TooShort { got: usize, need: usize },
    #[error("sample spacing dx must be finite and > 0, got {0}")]
    BadDx(f64),
    #[error("profile sample {index} is not finite")]
    NonFinite { index: usize },
    #[error(
        "the profile resolves too few of the ISO band's third-octave bands ({got}, need 3): it must be longer (resolution 1/L cycles/m) or finer (Nyquist 1/(2dx))"
    )]
    BandNotResolved { got: usize },
}

fn check(z: &[f64], dx_m: f64, need: usize) -> Result<(), PsdError> {
    if !(dx_m.is_finite() && dx_m > 0.0) {
        return Err(PsdError::BadDx(dx_m));
    }
    if z.len() < need {
        return Err(PsdError::TooShort { got: z.len(), need });
    }
    if let Some(index) = z.iter().position(|v| !v.is_finite()) {
        return Err(PsdError::NonFinite { index });
    }
    Ok(())
}

/// Eq. 4.1: the one-sided periodogram of the mean-removed profile (no window).
pub fn periodogram(z: &[f64], dx_m: f64) -> Result<Psd, PsdError> {
    check(z, dx_m, 4)?;
    let n = z.len();
    let mean = z.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<f64> = z.iter().map(|v| v - mean).collect();
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut spec = fft.make_output_vec();
    fft.process(&mut buf, &mut spec)
        .expect("buffer sizes come from the plan");
    let fs = 1.0 / dx_m;
    let dn = fs / n as f64;
    let mut out_n = Vec::with_capacity(n / 2);
    let mut out_g = Vec::with_capacity(n / 2);
    for (k, c) in spec.iter().enumerate().skip(1) {
        let nyquist = n.is_multiple_of(2) && k == n / 2;
        let factor = if nyquist { 1.0 } else { 2.0 };
        out_n.push(k as f64 * dn);
        out_g.push(factor / (n as f64 * fs) * c.norm_sqr());
    }
    Ok(Psd {
        n_cycles_per_m: out_n,
        gd_m3: out_g,
        dn_cycles_per_m: dn,
    })
}

/// Welch's estimate: Hann-windowed segments of `segment_len` samples with 50 % overlap,
/// each segment's mean removed, scaled so that a white sequence gives its true level.
/// `segment_len` is clipped to the profile length.
pub fn welch(z: &[f64], dx_m: f64, segment_len: usize) -> Result<Psd, PsdError> {
    check(z, dx_m, 8)?;
    let m = segment_len.clamp(8, z.len());
    let step = (m / 2).max(1);
    let window: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * libm::cos(2.0 * PI * i as f64 / m as f64))
        .collect();
    let u: f64 = window.iter().map(|w| w * w).sum();
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(m);
    let mut spec = fft.make_output_vec();
    let mut buf = vec![0.0; m];
    let mut acc = vec![0.0; m / 2 + 1];
    let mut segments = 0usize;
    let mut start = 0usize;
    while start + m <= z.len() {
        let seg = &z[start..start + m];
        let mean = seg.iter().sum::<f64>() / m as f64;
        for i in 0..m {
            buf[i] = (seg[i] - mean) * window[i];
        }
        fft.process(&mut buf, &mut spec)
            .expect("buffer sizes come from the plan");
        for (a, c) in acc.iter_mut().zip(&spec) {
            *a += c.norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let fs = 1.0 / dx_m;
    let dn = fs / m as f64;
    let mut out_n = Vec::with_capacity(m / 2);
    let mut out_g = Vec::with_capacity(m / 2);
    for (k, a) in acc.iter().enumerate().skip(1) {
        let nyquist = m.is_multiple_of(2) && k == m / 2;
        let factor = if nyquist { 1.0 } else { 2.0 };
        out_n.push(k as f64 * dn);
        out_g.push(factor * a / (segments as f64 * fs * u));
    }
    Ok(Psd {
        n_cycles_per_m: out_n,
        gd_m3: out_g,
        dn_cycles_per_m: dn,
    })
}

/// Result of the ISO 8608 fit `Gd(n) = Gd(n0)·(n/n0)^−w`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct IsoFit {
    pub waviness_w: f64,
    /// Fitted `Gd(n0)` at n0 = 0.1 cycles/m (m³).
    pub gd_n0_m3: f64,
    /// The fitted line at Ω0 = 1 rad/m in the angular form: `Gd(n = 1/2π)/(2π)` (m³).
    pub gd_omega0_m3: f64,
    pub iso_class: IsoClass,
    /// Number of third-octave bands used.
    pub bands: usize,
}

/// Fits waviness and level to a **periodogram** (see the module docs) over
/// `[n_lo, n_hi]` cycles/m (ISO: 0.011–2.83).
pub fn fit_iso(periodogram: &Psd, n_lo: f64, n_hi: f64) -> Result<IsoFit, PsdError> {
    // Third-octave bands centred on n0·2^(k/3), so that n0 is a band centre.
    let ratio = libm::pow(2f64, 1.0 / 3.0);
    let half = libm::pow(2f64, 1.0 / 6.0);
    let k_lo = (libm::log2(n_lo / N0_CYCLES_PER_M) * 3.0).floor() as i32;
    let k_hi = (libm::log2(n_hi / N0_CYCLES_PER_M) * 3.0).ceil() as i32;
    let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut bands = 0usize;
    for k in k_lo..=k_hi {
        let centre = N0_CYCLES_PER_M * ratio.powi(k);
        let lo = (centre / half).max(n_lo);
        let hi = (centre * half).min(n_hi);
        if hi <= lo {
            continue;
        }
        let mut sum = 0.0;
        let mut logn = 0.0;
        let mut m = 0usize;
        for (n, g) in periodogram.n_cycles_per_m.iter().zip(&periodogram.gd_m3) {
            if *n >= lo && *n < hi {
                sum += g;
                logn += libm::log(*n);
                m += 1;
            }
        }
        if m == 0 || sum <= 0.0 {
            continue;
        }
        let mf = m as f64;
        // Regress on the mean log-frequency of the bins actually averaged.
        let x = logn / mf - libm::log(N0_CYCLES_PER_M);
        let y = libm::log(sum / mf) - (digamma(mf) - libm::log(mf));
        let w = 1.0 / trigamma(mf);
        sw += w;
        sx += w * x;
        sy += w * y;
        sxx += w * x * x;
        sxy += w * x * y;
        bands += 1;
    }
    if bands < 3 {
        return Err(PsdError::BandNotResolved { got: bands });
    }
    let det = sw * sxx - sx * sx;
    let slope = (sw * sxy - sx * sy) / det;
    let intercept = (sy - slope * sx) / sw;
    let gd_n0 = libm::exp(intercept);
    let w = -slope;
    let n_omega0 = 1.0 / (2.0 * PI);
    let gd_omega0 = gd_n0 * libm::pow(n_omega0 / N0_CYCLES_PER_M, -w) / (2.0 * PI);
    Ok(IsoFit {
        waviness_w: w,
        gd_n0_m3: gd_n0,
        gd_omega0_m3: gd_omega0,
        iso_class: IsoClass::classify_gd_n0(gd_n0).unwrap_or(IsoClass::H),
        bands,
    })
}

/// Periodogram + ISO-band fit of a profile in one call.
pub fn classify(z: &[f64], dx_m: f64) -> Result<IsoFit, PsdError> {
    let p = periodogram(z, dx_m)?;
    fit_iso(
        &p,
        crate::spectrum::ISO_BAND_CYCLES_PER_M.0,
        crate::spectrum::ISO_BAND_CYCLES_PER_M.1,
    )
}

/// The share of a profile's increments that are flat: `|Δz| ≤ 1 nm` (below any road's
/// texture and any file's resolution). A random road, measured or generated (Gaussian,
/// Laplace, hybrid, Belgian blocks), has none; discrete events on a flat road (potholes, a
/// curb, a bump, a cleat) are flat nearly everywhere (a 0.5 m bump on 30 m: 0.98). The
/// share of slope energy is no test: a Laplace road's heavy tails put 90 % of it in 2 % of
/// its samples, as a bump does. NaN for fewer than 2 samples.
pub fn flat_share(z: &[f64]) -> f64 {
    if z.len() < 2 {
        return f64::NAN;
    }
    let flat = z.windows(2).filter(|w| (w[1] - w[0]).abs() <= 1e-9).count();
    flat as f64 / (z.len() - 1) as f64
}

/// Above this [`flat_share`] a track is discrete events on a flat road, not a random road,
/// and an ISO 8608 class (a property of random roads) would mislead.
pub const EVENTS_FLAT_SHARE_MIN: f64 = 0.5;

/// Sample kurtosis `m4/m2²` (3 for a Gaussian). NaN for a constant profile.
pub fn kurtosis(z: &[f64]) -> f64 {
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let (mut m2, mut m4) = (0.0, 0.0);
    for v in z {
        let d = v - mean;
        let d2 = d * d;
        m2 += d2;
        m4 += d2 * d2;
    }
    m2 /= n;
    m4 /= n;
    m4 / (m2 * m2)
}

/// Sample variance (population form, mean removed).
pub fn variance(z: &[f64]) -> f64 {
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}

/// How [`analyse`] estimates the PSD it reports (the ISO fit always uses the periodogram).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Estimator {
    /// Welch: Hann-windowed, 50 % overlapping segments of about `segment_m` (clipped to
    /// the section, at least 8 samples).
    Welch { segment_m: f64 },
    /// Eq. 4.1: the raw periodogram of the whole section.
    Periodogram,
}

/// A long section measured as `vpg road psd` reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct SectionAnalysis {
    /// The estimate of the chosen [`Estimator`].
    pub estimate: Psd,
    /// What the estimate is, in words (for a plot's legend).
    pub estimator: String,
    /// The ISO 8608 fit of the periodogram over the ISO band.
    pub fit: IsoFit,
    /// [`flat_share`] of the section.
    pub flat_share: f64,
    /// A stationary random road (not discrete events on a flat road): only it has a class.
    pub stochastic: bool,
    pub rms_m: f64,
    pub kurtosis: f64,
}

impl SectionAnalysis {
    /// The ISO 8608 class, for a random road only.
    pub fn iso_class(&self) -> Option<IsoClass> {
        self.stochastic.then_some(self.fit.iso_class)
    }

    /// Why a track of discrete events has no class, with its flat share.
    pub fn not_random_note(&self) -> String {
        format!(
            "not a random road: {:.1} % of it is flat (discrete events on a flat road), so it has \
             no ISO 8608 class",
            100.0 * self.flat_share
        )
    }
}

/// Measures a long section `z` (spacing `dx_m`): the estimate, the ISO fit of the
/// periodogram over [`crate::spectrum::ISO_BAND_CYCLES_PER_M`], whether it is a random
/// road at all (an ISO 8608 class describes a stationary random road; a track of discrete
/// events, a pothole or a curb on a flat road, has a spectrum but no class), rms and
/// kurtosis.
pub fn analyse(z: &[f64], dx_m: f64, estimator: Estimator) -> Result<SectionAnalysis, PsdError> {
    let (n_lo, n_hi) = crate::spectrum::ISO_BAND_CYCLES_PER_M;
    let p = periodogram(z, dx_m)?;
    let fit = fit_iso(&p, n_lo, n_hi)?;
    let (estimate, estimator) = match estimator {
        Estimator::Periodogram => (
            p,
            format!(
                "estimate: raw periodogram of the whole {:.0} m section (seed Eq. 4.1); red: ISO 8608 fit",
                z.len() as f64 * dx_m
            ),
        ),
        Estimator::Welch { segment_m } => {
            let seg = ((segment_m / dx_m).round() as usize).max(8).min(z.len());
            let averages = if seg >= z.len() {
                1
            } else {
                (z.len() - seg) / (seg / 2) + 1
            };
            (
                welch(z, dx_m, seg)?,
                format!(
                    "estimate: Welch, Hann-windowed {:.0} m segments, 50 % overlap, {averages} averages; red: ISO 8608 fit (periodogram, third-octave bands)",
                    seg as f64 * dx_m
                ),
            )
        }
    };
    let flat = flat_share(z);
    Ok(SectionAnalysis {
        estimate,
        estimator,
        fit,
        flat_share: flat,
        stochastic: flat.is_nan() || flat <= EVENTS_FLAT_SHARE_MIN,
        rms_m: variance(z).sqrt(),
        kurtosis: kurtosis(z),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        crate::laplace::gaussian(n, &mut rng)
    }

    #[test]
    fn periodogram_satisfies_parseval_and_sine_power() {
        let dx = 0.05;
        let z = white(1000, 3);
        let p = periodogram(&z, dx).unwrap();
        let total: f64 = p.gd_m3.iter().sum::<f64>() * p.dn_cycles_per_m;
        assert!((total / variance(&z) - 1.0).abs() < 1e-12);
        // A sine of amplitude A on a bin: all power A²/2 in that bin, Φ = A²/2 / Δn.
        let n = 1024;
        let k = 37;
        let a = 0.02;
        let s: Vec<f64> = (0..n)
            .map(|i| a * (2.0 * PI * k as f64 * i as f64 / n as f64).sin())
            .collect();
        let p = periodogram(&s, dx).unwrap();
        let peak = p.gd_m3[k - 1] * p.dn_cycles_per_m;
        assert!((peak / (a * a / 2.0) - 1.0).abs() < 1e-10, "{peak}");
        assert!((p.n_cycles_per_m[k - 1] - k as f64 / (n as f64 * dx)).abs() < 1e-12);
    }

    #[test]
    fn welch_gives_the_white_level() {
        // Unit-variance white noise at dx: one-sided level 2·dx.
        let dx = 0.01;
        let z = white(1 << 16, 5);
        let p = welch(&z, dx, 256).unwrap();
        let inner = &p.gd_m3[4..p.gd_m3.len() - 4];
        let mean = inner.iter().sum::<f64>() / inner.len() as f64;
        assert!((mean / (2.0 * dx) - 1.0).abs() < 0.02, "{mean}");
    }

    #[test]
    fn bad_input_is_named() {
        assert_eq!(
            periodogram(&[1.0, 2.0], 0.1),
            Err(PsdError::TooShort { got: 2, need: 4 })
        );
        assert_eq!(periodogram(&[1.0; 8], 0.0), Err(PsdError::BadDx(0.0)));
        let mut z = vec![0.0; 8];
        z[5] = f64::NAN;
        assert_eq!(periodogram(&z, 0.1), Err(PsdError::NonFinite { index: 5 }));
        // 10 m at 1 cm cannot resolve the ISO band's low end well enough for 3 bands? It can;
        // but 0.2 m cannot.
        assert!(matches!(
            classify(&white(20, 1), 0.01),
            Err(PsdError::BandNotResolved { .. })
        ));
    }

    #[test]
    fn kurtosis_of_gaussian_and_two_point() {
        let z = white(200_000, 9);
        assert!((kurtosis(&z) - 3.0).abs() < 0.05);
        let t = [1.0, -1.0, 1.0, -1.0];
        assert!((kurtosis(&t) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_section_is_classed_only_when_it_is_a_random_road() {
        // White noise of variance 1e-6 m² at dx = 0.05: Gd = 2·σ²·dx = 1e-7 m³ flat, so
        // w ≈ 0 and the Welch estimate averages to that level.
        let dx = 0.05;
        let z: Vec<f64> = white(40_000, 3).iter().map(|v| 1e-3 * v).collect();
        let a = analyse(&z, dx, Estimator::Welch { segment_m: 100.0 }).unwrap();
        assert!(a.stochastic && a.iso_class().is_some());
        assert!(a.fit.waviness_w.abs() < 0.1, "{}", a.fit.waviness_w);
        let mean = a.estimate.gd_m3.iter().sum::<f64>() / a.estimate.gd_m3.len() as f64;
        assert!((mean / 1e-7 - 1.0).abs() < 0.03, "{mean}");
        // 2000-sample segments, half overlapping: (40000 − 2000)/1000 + 1 averages.
        assert!(a.estimator.contains("100 m segments") && a.estimator.contains("39 averages"));
        assert!((a.rms_m - 1e-3).abs() < 2e-5 && (a.kurtosis - 3.0).abs() < 0.1);
        // The periodogram estimate is the fit's own input.
        let p = analyse(&z, dx, Estimator::Periodogram).unwrap();
        assert_eq!(p.estimate, periodogram(&z, dx).unwrap());
        assert_eq!(p.fit, a.fit);
        // A bump on a flat road: a spectrum, no class.
        let mut bump = vec![0.0; 4000];
        for v in &mut bump[1000..1100] {
            *v = 0.05;
        }
        let b = analyse(&bump, 0.01, Estimator::Periodogram).unwrap();
        assert!(!b.stochastic && b.iso_class().is_none());
        assert!(
            b.not_random_note().contains("99.9 % of it is flat"),
            "{}",
            b.not_random_note()
        );
        assert!(matches!(
            analyse(&z[..1], dx, Estimator::Periodogram),
            Err(PsdError::TooShort { .. })
        ));
    }
}
