//! The moving-average road: a white excitation convolved with a kernel (eqs. 4.10–4.14),
//! done as an FFT convolution.
//!
//! **Scale.** The excitation `e_i` has unit variance per sample (Gaussian: `e = W`; Laplace:
//! `e = dΛ/√dx`), and the profile is `z_i = Σ_j h_j e_{i−j}` with `h_j = √dx·g(j·dx)`
//! (eq. 4.10). We build `h` through its DFT on a circle of `M` samples: cell `k` (width
//! `ΔΩ = 2π/(M·dx)`) gets `|H_k|² = (M/2)·∫_{cell k} Gd(Ω) dΩ`, so the profile variance,
//! `(1/M)·Σ_k |H_k|²`, is **exactly** the integral of the one-sided target spectrum over the
//! band the grid resolves; no factor π or 2π is left to chance (see the tests).
//!
//! **Kernel shape.** The modulus of the kernel's Fourier transform is fixed by the spectrum
//! (any spectrum: ISO, BSI, Matérn); its phase is that of the asymmetric Matérn kernel of
//! eqs. 4.12/4.13, `(1 + i·L_r·c̃·Ω/Ω0)^{−(2q−1)·w/2}`, with `w` the local waviness. The
//! modulus part `(1 + (c̃Ω/Ω0)²)^{−(1−q)w/2}` of 4.13 only sets the spectrum, which we take
//! exactly from the chosen spectrum instead (so `c̃`, the thesis's "normalized constant", is
//! the corner of the phase factor, Table 4.1's 10, and the normalisation is the scale rule
//! above). Choices where the thesis is ambiguous, following Bogsjö, Podgórski & Rychlik (2012):
//! - The text says q = 1 is symmetric and q = 1/2 causal; the formula says the opposite
//!   (at q = 1/2 the complex factor vanishes: a real, symmetric transform). We follow the
//!   formula: q = 1/2 symmetric, q = 1 one-sided.
//! - "g(x) = −g(x)" is a typo for symmetry `g(x) = g(−x)` (only at q = 1/2).
//! - With our DFT sign (`e^{−iΩx}` forward), `L_r = +1` and q = 1 give a kernel supported
//!   on `x ≥ 0`: an irregularity rises abruptly and decays along +u; `L_r = −1` mirrors it.
//!
//! **Circle.** The convolution is circular on `M ≥ N + 4·λ_max/dx` samples (λ_max the longest
//! wavelength of the band), and the first `N` samples are returned, so the wrap-around
//! correlation never reaches inside the returned profile by more than a negligible tail.

use crate::error::RoadError;
use crate::spectrum::Spectrum;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::f64::consts::PI;
use std::sync::Arc;

/// Asymmetry of the Matérn kernel, eqs. 4.12/4.13.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KernelShape {
    /// Symmetry parameter q ∈ [1/2, 1]: 1/2 symmetric, 1 one-sided.
    pub q: f64,
    /// Driving direction L_r: +1 or −1.
    pub l_r: f64,
    /// Corner c̃ of the phase factor (Table 4.1: 10).
    pub c_tilde: f64,
    /// Reference frequency Ω0 (rad/m; Table 4.1: 1).
    pub omega0_rad_per_m: f64,
}

impl KernelShape {
    /// Table 4.1: q = 0.7, L_r = −1, c̃ = 10, Ω0 = 1 rad/m.
    pub const THESIS: KernelShape = KernelShape {
        q: 0.7,
        l_r: -1.0,
        c_tilde: 10.0,
        omega0_rad_per_m: 1.0,
    };
    /// A symmetric (zero-phase) kernel.
    pub const SYMMETRIC: KernelShape = KernelShape {
        q: 0.5,
        l_r: 1.0,
        c_tilde: 10.0,
        omega0_rad_per_m: 1.0,
    };

    pub fn validate(&self) -> Result<(), RoadError> {
        if !(self.q >= 0.5 && self.q <= 1.0) {
            return Err(RoadError::out_of_range("q", self.q, "in [0.5, 1]"));
        }
        if self.l_r != 1.0 && self.l_r != -1.0 {
            return Err(RoadError::out_of_range("L_r", self.l_r, "1 or -1"));
        }
        if !(self.c_tilde.is_finite() && self.c_tilde > 0.0) {
            return Err(RoadError::not_positive("c~", self.c_tilde));
        }
        if !(self.omega0_rad_per_m.is_finite() && self.omega0_rad_per_m > 0.0) {
            return Err(RoadError::not_positive("Omega0", self.omega0_rad_per_m));
        }
        Ok(())
    }

    /// Phase (rad) of the kernel's transform at Ω for local waviness `w`.
    pub fn phase(&self, omega_rad_per_m: f64, w: f64) -> f64 {
        -(2.0 * self.q - 1.0)
            * 0.5
            * w
            * libm::atan(self.l_r * self.c_tilde * omega_rad_per_m / self.omega0_rad_per_m)
    }
}

/// Smallest `m ≥ n` of the form 2^a·3^b·5^c (fast FFT sizes).
pub fn fft_size(n: usize) -> usize {
    let mut best = usize::MAX;
    let mut p5 = 1usize;
    while p5 < 2 * n.max(1) {
        let mut p35 = p5;
        while p35 < 2 * n.max(1) {
            let mut p = p35;
            while p < n {
                p *= 2;
            }
            best = best.min(p);
            p35 *= 3;
        }
        p5 *= 5;
    }
    best
}

/// A configured moving-average filter: FFT plans and the transfer function on the circle.
pub struct MovingAverage {
    n_out: usize,
    m: usize,
    dx_m: f64,
    transfer: Vec<Complex<f64>>,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
}

impl std::fmt::Debug for MovingAverage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MovingAverage")
            .field("n_out", &self.n_out)
            .field("m", &self.m)
            .field("dx_m", &self.dx_m)
            .finish()
    }
}

impl MovingAverage {
    /// Plans a filter returning `n_out` samples at `dx_m`.
    pub fn new(
        spectrum: &Spectrum,
        shape: &KernelShape,
        n_out: usize,
        dx_m: f64,
    ) -> Result<Self, RoadError> {
        spectrum.validate()?;
        shape.validate()?;
        if !(dx_m.is_finite() && dx_m > 0.0) {
            return Err(RoadError::not_positive("dx", dx_m));
        }
        if n_out < 2 {
            return Err(RoadError::Inconsistent(format!(
                "a profile needs at least 2 samples, got {n_out}"
            )));
        }
        let lambda_max = 2.0 * PI / spectrum.band().lo_rad_per_m;
        let pad = (4.0 * lambda_max / dx_m).ceil().min(1e9) as usize;
        let m = fft_size(n_out + pad);
        if m > 1 << 30 {
            return Err(RoadError::TooLarge(format!(
                "profile of {n_out} samples is too long to generate"
            )));
        }
        let d_omega = 2.0 * PI / (m as f64 * dx_m);
        let mut transfer = vec![Complex::new(0.0, 0.0); m / 2 + 1];
        // DC and Nyquist stay 0: real-valued, and outside any road band.
        for k in 1..m.div_ceil(2) {
            let om = k as f64 * d_omega;
            let power = spectrum.integral(om - 0.5 * d_omega, om + 0.5 * d_omega);
            if power <= 0.0 {
                continue;
            }
            let modulus = (0.5 * m as f64 * power).sqrt();
            let ph = shape.phase(om, spectrum.local_waviness(om));
            // libm, not from_polar (std sin/cos): the same bits on every platform.
            transfer[k] = Complex::new(modulus * libm::cos(ph), modulus * libm::sin(ph));
        }
        let mut planner = RealFftPlanner::<f64>::new();
        Ok(MovingAverage {
            n_out,
            m,
            dx_m,
            transfer,
            r2c: planner.plan_fft_forward(m),
            c2r: planner.plan_fft_inverse(m),
        })
    }

    /// Samples on the circle (the excitation length).
    pub fn circle_len(&self) -> usize {
        self.m
    }

    pub fn n_out(&self) -> usize {
        self.n_out
    }

    pub fn dx_m(&self) -> f64 {
        self.dx_m
    }

    /// The transfer function `H_k`, k = 0..=M/2.
    pub fn transfer(&self) -> &[Complex<f64>] {
        &self.transfer
    }

    /// Variance (m²) the filter gives a unit-variance white excitation: `(1/M)Σ|H_k|²`.
    pub fn variance_m2(&self) -> f64 {
        let m = self.m as f64;
        let mut s = 0.0;
        for (k, h) in self.transfer.iter().enumerate() {
            let twice = k != 0 && !(self.m.is_multiple_of(2) && k == self.m / 2);
            s += if twice { 2.0 } else { 1.0 } * h.norm_sqr();
        }
        s / m
    }

    /// DFT of an excitation of `circle_len()` samples (consumed as scratch).
    pub fn forward(&self, excitation: &mut [f64]) -> Vec<Complex<f64>> {
        assert_eq!(
            excitation.len(),
            self.m,
            "excitation length must be circle_len()"
        );
        let mut spec = self.r2c.make_output_vec();
        self.r2c
            .process(excitation, &mut spec)
            .expect("buffer sizes come from the plan");
        spec
    }

    /// The first `n_out` samples of the inverse DFT of `spec` (already filtered), /M.
    pub fn inverse(&self, spec: &mut [Complex<f64>]) -> Vec<f64> {
        // realfft requires exactly real DC (and Nyquist) bins.
        spec[0].im = 0.0;
        if self.m.is_multiple_of(2) {
            spec[self.m / 2].im = 0.0;
        }
        let mut out = self.c2r.make_output_vec();
        self.c2r
            .process(spec, &mut out)
            .expect("buffer sizes come from the plan");
        let scale = 1.0 / self.m as f64;
        out.truncate(self.n_out);
        for v in &mut out {
            *v *= scale;
        }
        out
    }

    /// Filters a white excitation of `circle_len()` samples: the road profile.
    pub fn filter(&self, excitation: &mut [f64]) -> Vec<f64> {
        let mut spec = self.forward(excitation);
        for (s, h) in spec.iter_mut().zip(&self.transfer) {
            *s *= h;
        }
        self.inverse(&mut spec)
    }

    /// The discrete kernel `h_j` on the circle (j = 0..M; negative lags at the end).
    pub fn impulse_response(&self) -> Vec<f64> {
        let mut spec = self.transfer.clone();
        let mut out = self.c2r.make_output_vec();
        spec[0].im = 0.0;
        if self.m.is_multiple_of(2) {
            spec[self.m / 2].im = 0.0;
        }
        self.c2r
            .process(&mut spec, &mut out)
            .expect("buffer sizes come from the plan");
        let scale = 1.0 / self.m as f64;
        out.iter_mut().for_each(|v| *v *= scale);
        out
    }

    /// `(Σh²)², Σh⁴` of the discrete kernel.
    pub fn kernel_moments(&self) -> (f64, f64) {
        let h = self.impulse_response();
        let s2: f64 = h.iter().map(|v| v * v).sum();
        let s4: f64 = h.iter().map(|v| v.powi(4)).sum();
        (s2 * s2, s4)
    }

    /// Eq. 4.19: the Laplace motion's ν (m) giving the LMA profile excess kurtosis `k_e`:
    /// `k_e = 3ν·∫f⁴/(∫f²)²`, i.e. in discrete form `k_e = 3(ν/dx)·Σh⁴/(Σh²)²`.
    pub fn nu_for_excess_kurtosis(&self, k_e: f64) -> f64 {
        let (s2sq, s4) = self.kernel_moments();
        k_e * self.dx_m * s2sq / (3.0 * s4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::IsoClass;

    #[test]
    fn fft_sizes_are_smooth() {
        assert_eq!(fft_size(1000), 1000);
        assert_eq!(fft_size(1001), 1024);
        assert_eq!(fft_size(7), 8);
        assert_eq!(fft_size(1), 1);
    }

    #[test]
    fn filter_variance_is_the_spectrum_integral() {
        // The DFT-cell construction makes (1/M)Σ|H|² the exact band integral (the cells
        // tile [ΔΩ/2, Nyquist), which covers the band for this M and dx).
        let s = Spectrum::iso(IsoClass::D);
        let ma = MovingAverage::new(&s, &KernelShape::THESIS, 20_000, 0.05).unwrap();
        let r = ma.variance_m2() / s.variance_m2();
        assert!((r - 1.0).abs() < 1e-9, "{r}");
        // The impulse response carries the same energy (Parseval).
        let h = ma.impulse_response();
        let e: f64 = h.iter().map(|v| v * v).sum();
        assert!((e / s.variance_m2() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn q_one_kernel_is_one_sided_in_the_driving_direction() {
        // q = 1, L_r = +1: mass at non-negative lags; L_r = −1 mirrors it.
        let s = Spectrum::bsi(16e-6, 2.6, 2.1);
        let energy = |l_r: f64| {
            let shape = KernelShape {
                q: 1.0,
                l_r,
                ..KernelShape::THESIS
            };
            let ma = MovingAverage::new(&s, &shape, 4096, 0.01).unwrap();
            let h = ma.impulse_response();
            let m = h.len();
            let e_pos: f64 = h[1..m / 2].iter().map(|v| v * v).sum();
            let e_neg: f64 = h[m / 2 + 1..].iter().map(|v| v * v).sum();
            (e_pos, e_neg)
        };
        let (p1, n1) = energy(1.0);
        let (p2, n2) = energy(-1.0);
        // The band limits of the spectrum leave some energy on the other side; most is ahead.
        assert!(p1 > 2.5 * n1, "{p1} vs {n1}");
        // L_r = −1 is the mirror image.
        assert!((p1 / n2 - 1.0).abs() < 1e-9 && (n1 / p2 - 1.0).abs() < 1e-9);
        // q = 1/2 is symmetric: h_j = h_{−j}.
        let ma = MovingAverage::new(&s, &KernelShape::SYMMETRIC, 4096, 0.01).unwrap();
        let h = ma.impulse_response();
        let m = h.len();
        let peak = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for j in 1..200 {
            assert!((h[j] - h[m - j]).abs() < 1e-9 * peak);
        }
    }
}
