//! Drive iteration for a shaker rig, as MTS RPC ("Remote Parameter Control") and Siemens TWR
//! ("Time Waveform Replication") do it: find the actuator drives that make a specimen on the
//! rig reproduce target responses measured (here: simulated) on the road.
//!
//! Why: the road profile under each wheel is only a first guess of the drive. The servo
//! loop, a tire standing on a flat pan instead of rolling, and the car's own dynamics
//! distort the response; the rig's frequency response has to be measured and inverted, and
//! the drive corrected iteration by iteration until the responses match.
//!
//! Data flows (the caller owns the rig: a function `play(&drive) -> Result<response, E>`
//! that plays `n_in` drive channels, actuator displacement in m at `dt_s`, and returns the
//! `n_out` measured channels, as long as the drive and at the same step):
//! 1. identification: [`random_drive`] gives uncorrelated, band-limited random drives
//!    (random phases, flat amplitude in the band, faded in and out so the rig starts and
//!    ends at rest, scaled to an exact RMS and then, if needed, down into the limits); the
//!    rig plays them once; [`estimate_h1`] computes the MIMO FRF per frequency line by the
//!    H1 estimator `H = G_yx·G_xx⁻¹` from Welch cross-spectra ([`crate::signal`]) and the
//!    multiple coherence per response `γ² = G_yx·G_xx⁻¹·G_xy / G_yy`;
//! 2. inversion: [`invert`] builds per line a regularized inverse `H⁺` (Tikhonov
//!    `(HᴴH + λ·σ₁²·I)⁻¹Hᴴ` or truncated SVD, by the complex SVD), band-limited to
//!    `[f_lo, f_hi]` with a half-cosine taper inside each band edge, and refuses a band in
//!    which some response's coherence is too low (the FRF is singular there);
//! 3. iteration ([`iterate`]): `x₁ = H⁺·y_target` (or the caller's initial drive), then
//!    `x_{k+1} = x_k + β·H⁺·(y_target − y_k)`; each update is scaled down, if needed, so that
//!    the drive stays within every channel's stroke, velocity and acceleration limits
//!    ([`limit_scale`]), until every channel's RMS error and relative pseudo-damage
//!    ([`rms_error`], [`damage_ratio`]) are within tolerance, or a maximum count.
//!
//! Applying `H⁺` to a record ([`InverseFrf::apply`]): one FFT of the whole record, zero
//! padded by one FRF segment, with `H⁺` interpolated linearly (real and imaginary parts) to
//! the record's lines. The FRF is estimated from segments of `segment_len` samples, so its
//! impulse response is at most that long, and the padding keeps the circular convolution from
//! wrapping around; one long FFT is exact where block-wise overlap-add would add the window's
//! errors at every block edge, and for rig records (10⁴–10⁶ samples) it costs a few ms.
//! Interpolating re/im rather than magnitude/phase needs no phase unwrapping, and the Welch
//! FRF is smooth on the scale of one line, so the interpolation error is second order.
//!
//! Everything is deterministic: the random drive comes from ChaCha20 seeded by the caller
//! (one stream per channel), FFTs are `realfft` without run-time SIMD selection, windows and
//! phases use `libm`; the same inputs and seed give bit-identical drives.

use crate::fatigue::rainflow;
use crate::signal::{self, C64, SignalError};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use realfft::RealFftPlanner;
use std::f64::consts::PI;
use std::fmt;

/// Drive or response channels: `channels[c][sample]`.
pub type Channels = Vec<Vec<f64>>;

/// Why an identification, inversion or iteration could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IterationError {
    #[error("{what} is empty: expected at least one channel of samples")]
    Empty { what: String },
    #[error("{what} has {got} channels, expected {expected}")]
    ChannelCount {
        what: String,
        got: usize,
        expected: usize,
    },
    #[error("{what}: channel {channel} has {got} samples, expected {expected}")]
    Length {
        what: String,
        channel: String,
        got: usize,
        expected: usize,
    },
    #[error("{what}: channel {channel}, sample {index} is {value}: expected a finite number")]
    NonFinite {
        what: String,
        channel: String,
        index: usize,
        value: f64,
    },
    #[error("{what} has {got} samples: at least {need} are needed ({why})")]
    TooShort {
        what: String,
        got: usize,
        need: usize,
        why: String,
    },
    #[error(
        "target channel {channel} is constant: RMS error and damage ratio need a varying target"
    )]
    FlatTarget { channel: String },
    #[error("option {name} = {value}: expected {expected}")]
    BadOption {
        name: &'static str,
        value: String,
        expected: String,
    },
    #[error(
        "FRF singular: coherence below {threshold} from {lo_hz:.1} to {hi_hz:.1} Hz on response {channel} (lowest {lowest:.3}): raise the identification level or narrow the band"
    )]
    Singular {
        channel: String,
        threshold: f64,
        lo_hz: f64,
        hi_hz: f64,
        lowest: f64,
    },
    #[error(
        "FRF singular: the identification drives do not excite {lo_hz:.1} to {hi_hz:.1} Hz (drive {channel}): widen the identification band or narrow the inverse band"
    )]
    NotExcited {
        channel: String,
        lo_hz: f64,
        hi_hz: f64,
    },
    #[error(
        "target unreachable: drive {channel} would need {needed_m:.4} m, the stroke is ±{stroke_m:.4} m ({:.2}× the stroke)",
        .needed_m / .stroke_m
    )]
    Unreachable {
        channel: String,
        needed_m: f64,
        stroke_m: f64,
    },
    #[error(
        "initial drive {channel} breaks its {limit} limit: |{value:.4}| > {allowed:.4} at sample {index}"
    )]
    InitialDriveBeyondLimits {
        channel: String,
        limit: LimitKind,
        index: usize,
        value: f64,
        allowed: f64,
    },
    #[error("the rig failed playing {stage}: {message}")]
    Play { stage: String, message: String },
    #[error("the rig's response to {stage} is unusable: {problem}")]
    BadResponse { stage: String, problem: String },
    #[error(transparent)]
    Signal(#[from] SignalError),
}

fn bad_option(name: &'static str, value: impl fmt::Debug, expected: &str) -> IterationError {
    IterationError::BadOption {
        name,
        value: format!("{value:?}"),
        expected: expected.into(),
    }
}

fn check_step(dt_s: f64) -> Result<(), IterationError> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(bad_option("dt_s", dt_s, "a finite step > 0 s"))
    }
}

fn check_band(name: &'static str, band_hz: (f64, f64), dt_s: f64) -> Result<(), IterationError> {
    let (lo, hi) = band_hz;
    let nyquist = 0.5 / dt_s;
    if lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi && hi <= nyquist {
        Ok(())
    } else {
        Err(bad_option(
            name,
            band_hz,
            &format!("0 < f_lo < f_hi <= Nyquist ({nyquist} Hz)"),
        ))
    }
}

/// Checks that `channels` has `expected` channels (if given) of `len` samples (if given; else
/// all as long as the first), every sample finite; returns the length.
fn check_channels<X: AsRef<[f64]>>(
    what: &str,
    channels: &[X],
    names: &[String],
    expected: Option<usize>,
    len: Option<usize>,
) -> Result<usize, IterationError> {
    if channels.is_empty() || channels[0].as_ref().is_empty() {
        return Err(IterationError::Empty { what: what.into() });
    }
    if let Some(e) = expected
        && channels.len() != e
    {
        return Err(IterationError::ChannelCount {
            what: what.into(),
            got: channels.len(),
            expected: e,
        });
    }
    let n = len.unwrap_or(channels[0].as_ref().len());
    for (c, x) in channels.iter().enumerate() {
        let x = x.as_ref();
        let channel = name_of(names, c, "channel");
        if x.len() != n {
            return Err(IterationError::Length {
                what: what.into(),
                channel,
                got: x.len(),
                expected: n,
            });
        }
        if let Some(index) = x.iter().position(|v| !v.is_finite()) {
            return Err(IterationError::NonFinite {
                what: what.into(),
                channel,
                index,
                value: x[index],
            });
        }
    }
    Ok(n)
}

fn name_of(names: &[String], i: usize, kind: &str) -> String {
    names
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("{kind} {i}"))
}

/// A uniform variate in [0, 1) from the top 53 bits of one `u64` (portable: no
/// distribution code between the generator and the value).
fn uniform(rng: &mut impl Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// A half-cosine fade-in over the first `fade` samples and fade-out over the last `fade`.
fn fade_in_out(x: &mut [f64], fade: usize) {
    let n = x.len();
    let fade = fade.min(n / 2);
    for i in 0..fade {
        let w = 0.5 - 0.5 * libm::cos(PI * i as f64 / fade as f64);
        x[i] *= w;
        x[n - 1 - i] *= w;
    }
}

/// Uncorrelated band-limited random drives: `n_in` channels of `n_samples` at `dt_s`, flat
/// amplitude on every FFT line in `band_hz` and zero elsewhere, phases uniform from
/// ChaCha20 (`seed`, stream = channel), faded in and out over `fade_s` (a half cosine, at
/// most a quarter of the record each), then scaled to an RMS of exactly `rms_m`.
pub fn random_drive(
    n_in: usize,
    n_samples: usize,
    dt_s: f64,
    band_hz: (f64, f64),
    rms_m: f64,
    fade_s: f64,
    seed: u64,
) -> Result<Channels, IterationError> {
    check_step(dt_s)?;
    check_band("band_hz", band_hz, dt_s)?;
    if n_in == 0 {
        return Err(bad_option("n_in", n_in, "at least one drive channel"));
    }
    if !(rms_m.is_finite() && rms_m > 0.0) {
        return Err(bad_option("rms_m", rms_m, "a finite RMS > 0 m"));
    }
    if !(fade_s.is_finite() && fade_s >= 0.0) {
        return Err(bad_option("fade_s", fade_s, "a finite duration >= 0 s"));
    }
    let df = 1.0 / (n_samples as f64 * dt_s);
    let (k_lo, k_hi) = (
        (band_hz.0 / df).ceil() as usize,
        ((band_hz.1 / df).floor() as usize).min(n_samples.saturating_sub(1) / 2),
    );
    if n_samples < 16 || k_lo.max(1) > k_hi {
        return Err(IterationError::TooShort {
            what: "the random drive".into(),
            got: n_samples,
            need: ((2.0 / ((band_hz.1 - band_hz.0) * dt_s)).ceil() as usize).max(16),
            why: format!(
                "its line spacing 1/(n·dt) = {df:.4} Hz must resolve the band {:.3}–{:.3} Hz",
                band_hz.0, band_hz.1
            ),
        });
    }
    let ifft = RealFftPlanner::<f64>::new().plan_fft_inverse(n_samples);
    let fade = (fade_s / dt_s).round() as usize;
    let mut out = Vec::with_capacity(n_in);
    for c in 0..n_in {
        let mut rng = ChaCha20Rng::seed_from_u64(seed);
        rng.set_stream(c as u64);
        let mut spec = ifft.make_input_vec();
        for k in k_lo.max(1)..=k_hi {
            let phi = 2.0 * PI * uniform(&mut rng);
            spec[k] = C64::new(libm::cos(phi), libm::sin(phi));
        }
        let mut x = ifft.make_output_vec();
        ifft.process(&mut spec, &mut x)
            .expect("buffer sizes come from the plan; DC and Nyquist are zero");
        fade_in_out(&mut x, fade.min(n_samples / 4));
        let r = signal::rms(&x);
        for v in &mut x {
            *v *= rms_m / r;
        }
        out.push(x);
    }
    Ok(out)
}

/// The MIMO frequency response of the rig and specimen, per frequency line.
#[derive(Clone, Debug, PartialEq)]
pub struct Frf {
    /// Lines (Hz): `k·df_hz`, `k = 1 … segment_len/2`.
    pub freq_hz: Vec<f64>,
    pub df_hz: f64,
    pub dt_s: f64,
    pub segment_len: usize,
    /// Welch segments averaged.
    pub segments: usize,
    /// `H` per line, `n_out × n_in` (response unit per m of drive); zero where not excited.
    pub h: Vec<DMatrix<C64>>,
    /// Multiple coherence `γ²` per response and line: `coherence[o][line]`, in [0, 1].
    pub coherence: Vec<Vec<f64>>,
    /// Whether every drive excited the line (its auto-spectrum above 10⁻⁹ of its peak and
    /// `G_xx` positive definite): only there is `H` estimated.
    pub excited: Vec<bool>,
}

/// The FRF for plotting and JSON: magnitude and phase per response, drive and line.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FrfSummary {
    pub freq_hz: Vec<f64>,
    /// `magnitude[o][i][line] = |H_oi|`.
    pub magnitude: Vec<Vec<Vec<f64>>>,
    /// `phase_rad[o][i][line] = arg H_oi` in (−π, π].
    pub phase_rad: Vec<Vec<Vec<f64>>>,
    /// `coherence[o][line]`: the multiple coherence of response `o`.
    pub coherence: Vec<Vec<f64>>,
}

impl Frf {
    pub fn n_in(&self) -> usize {
        self.h.first().map_or(0, |h| h.ncols())
    }

    pub fn n_out(&self) -> usize {
        self.coherence.len()
    }

    /// `|H_oi|` per line.
    pub fn magnitude(&self, o: usize, i: usize) -> Vec<f64> {
        self.h.iter().map(|h| h[(o, i)].norm()).collect()
    }

    /// `arg H_oi` per line (rad).
    pub fn phase_rad(&self, o: usize, i: usize) -> Vec<f64> {
        self.h.iter().map(|h| h[(o, i)].arg()).collect()
    }

    pub fn summary(&self) -> FrfSummary {
        let (n_in, n_out) = (self.n_in(), self.n_out());
        FrfSummary {
            freq_hz: self.freq_hz.clone(),
            magnitude: (0..n_out)
                .map(|o| (0..n_in).map(|i| self.magnitude(o, i)).collect())
                .collect(),
            phase_rad: (0..n_out)
                .map(|o| (0..n_in).map(|i| self.phase_rad(o, i)).collect())
                .collect(),
            coherence: self.coherence.clone(),
        }
    }
}

/// The H1 estimate of the FRF from drives and responses (equally long, finite, at least one
/// segment): Welch spectral matrices with Hann segments of `segment_len` and 50 % overlap,
/// `H = G_yx·G_xx⁻¹` (by Cholesky of `G_xx`) and the multiple coherence per response.
pub fn estimate_h1<X: AsRef<[f64]>, Y: AsRef<[f64]>>(
    drive: &[X],
    response: &[Y],
    dt_s: f64,
    segment_len: usize,
) -> Result<Frf, IterationError> {
    check_step(dt_s)?;
    let n = check_channels("identification drive", drive, &[], None, None)?;
    check_channels("identification response", response, &[], None, Some(n))?;
    if n < segment_len {
        return Err(IterationError::TooShort {
            what: "the identification record".into(),
            got: n,
            need: segment_len,
            why: "one FRF segment".into(),
        });
    }
    let m = signal::spectral_matrices(drive, response, dt_s, segment_len)?;
    let (n_in, n_out, lines) = (drive.len(), response.len(), m.freq_hz.len());
    let peak: Vec<f64> = (0..n_in)
        .map(|i| m.gxx.iter().map(|g| g[(i, i)].re).fold(0.0, f64::max))
        .collect();
    let mut h = vec![DMatrix::<C64>::zeros(n_out, n_in); lines];
    let mut coherence = vec![vec![0.0; lines]; n_out];
    let mut excited = vec![false; lines];
    for k in 0..lines {
        let g = &m.gxx[k];
        // Inputs are finite, so the auto-spectra are too.
        if (0..n_in).any(|i| g[(i, i)].re <= 1e-9 * peak[i]) {
            continue;
        }
        let Some(chol) = g.clone().cholesky() else {
            continue;
        };
        // G_xx·Hᴴ = G_yxᴴ, G_xx Hermitian.
        let hk = chol.solve(&m.gyx[k].adjoint()).adjoint();
        for o in 0..n_out {
            let gyy = m.gyy[k][o];
            let num: f64 = (0..n_in)
                .map(|i| (hk[(o, i)] * m.gyx[k][(o, i)].conj()).re)
                .sum();
            coherence[o][k] = if gyy > 0.0 {
                (num / gyy).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        h[k] = hk;
        excited[k] = true;
    }
    Ok(Frf {
        freq_hz: m.freq_hz,
        df_hz: m.df_hz,
        dt_s,
        segment_len,
        segments: m.segments,
        h,
        coherence,
        excited,
    })
}

/// How the per-line inverse is regularized.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Regularization {
    /// `(HᴴH + λ·σ₁²·I)⁻¹Hᴴ`, `λ = lambda_rel`, σ₁ the line's largest singular value: each
    /// singular direction is inverted as `σ/(σ² + λσ₁²)`, so directions weaker than `√λ·σ₁`
    /// are damped smoothly instead of amplified.
    Tikhonov { lambda_rel: f64 },
    /// Singular values below `rcond·σ₁` are dropped, the others inverted exactly.
    TruncatedSvd { rcond: f64 },
}

/// Which couplings of `H` the inverse uses.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Coupling {
    /// The full MIMO inverse.
    Full,
    /// Only `H`'s diagonal, `n_in = n_out` (one SISO loop per actuator, as a rig without
    /// MIMO control): a comparison, it converges slower or not at all when channels couple.
    DiagonalOnly,
}

/// Options of the regularized, band-limited inverse.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct InverseOptions {
    /// The band (Hz) the inverse acts in; zero outside.
    pub band_hz: (f64, f64),
    /// Width of the half-cosine taper inside each band edge, relative to the edge
    /// frequency: from `f_lo` to `f_lo·(1 + t)` and from `f_hi/(1 + t)` to `f_hi` (0: none).
    pub edge_taper: f64,
    pub regularization: Regularization,
    /// The lowest multiple coherence accepted on any line of the band.
    pub min_coherence: f64,
    pub coupling: Coupling,
}

impl InverseOptions {
    /// Tikhonov with λ = 10⁻⁴ (directions with `σ < σ₁/100` damped), a 10 % edge taper,
    /// coherence at least 0.5, full coupling.
    pub fn new(band_hz: (f64, f64)) -> Self {
        Self {
            band_hz,
            edge_taper: 0.1,
            regularization: Regularization::Tikhonov { lambda_rel: 1e-4 },
            min_coherence: 0.5,
            coupling: Coupling::Full,
        }
    }

    /// The band weight at `f_hz`: 0 outside the band, a half-cosine rise over the tapers, 1
    /// inside.
    pub fn weight(&self, f_hz: f64) -> f64 {
        let (lo, hi) = self.band_hz;
        if !(lo..=hi).contains(&f_hz) {
            return 0.0;
        }
        let t = self.edge_taper;
        let (lo2, hi2) = (lo * (1.0 + t), hi / (1.0 + t));
        let rise = |x: f64| 0.5 - 0.5 * libm::cos(PI * x.clamp(0.0, 1.0));
        let mut w = 1.0;
        if f_hz < lo2 {
            w *= rise((f_hz - lo) / (lo2 - lo));
        }
        if f_hz > hi2 {
            w *= rise((hi - f_hz) / (hi - hi2));
        }
        w
    }
}

/// The regularized inverse `H⁺` per FRF line (`n_in × n_out`, without the band weight, zero
/// outside the band), ready to turn response errors into drive corrections.
#[derive(Clone, Debug, PartialEq)]
pub struct InverseFrf {
    pub freq_hz: Vec<f64>,
    pub df_hz: f64,
    pub dt_s: f64,
    /// The FRF's segment length: the longest impulse response the inverse can have.
    pub segment_len: usize,
    pub g: Vec<DMatrix<C64>>,
    pub options: InverseOptions,
}

/// The regularized pseudo-inverse of one line's `H` (`n_out × n_in` → `n_in × n_out`).
fn pinv(h: &DMatrix<C64>, reg: Regularization) -> DMatrix<C64> {
    let svd = h.clone().svd(true, true);
    let (u, v_t) = (
        svd.u.as_ref().expect("computed"),
        svd.v_t.as_ref().expect("computed"),
    );
    let s = &svd.singular_values;
    let s1 = s.iter().copied().fold(0.0, f64::max);
    let mut out = DMatrix::<C64>::zeros(h.ncols(), h.nrows());
    if s1 <= 0.0 {
        return out;
    }
    for (r, &sr) in s.iter().enumerate() {
        let inv = match reg {
            Regularization::Tikhonov { lambda_rel } => sr / (sr * sr + lambda_rel * s1 * s1),
            Regularization::TruncatedSvd { rcond } => {
                if sr >= rcond * s1 {
                    1.0 / sr
                } else {
                    0.0
                }
            }
        };
        if inv == 0.0 {
            continue;
        }
        // out += v_r · inv · u_rᴴ, v_r = conj(v_t row r).
        for i in 0..h.ncols() {
            let vi = v_t[(r, i)].conj() * inv;
            for o in 0..h.nrows() {
                out[(i, o)] += vi * u[(o, r)].conj();
            }
        }
    }
    out
}

/// The contiguous runs of lines (start, end inclusive) where `bad` holds, within `lines`.
fn runs(lines: &[usize], bad: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for &k in lines {
        if bad(k) {
            match out.last_mut() {
                Some(r) if r.1 + 1 == k => r.1 = k,
                _ => out.push((k, k)),
            }
        }
    }
    out
}

/// The regularized, band-limited inverse of `frf`. Every line in the band must be excited
/// and every response's multiple coherence there at least `min_coherence`; otherwise the
/// error names the widest failing band and the response (by `response_names`, else by
/// index) or drive.
pub fn invert(
    frf: &Frf,
    options: &InverseOptions,
    response_names: &[String],
) -> Result<InverseFrf, IterationError> {
    check_band("inverse band_hz", options.band_hz, frf.dt_s)?;
    if !(options.edge_taper.is_finite() && options.edge_taper >= 0.0) {
        return Err(bad_option(
            "edge_taper",
            options.edge_taper,
            "a finite relative width >= 0",
        ));
    }
    if !(options.min_coherence.is_finite() && (0.0..1.0).contains(&options.min_coherence)) {
        return Err(bad_option(
            "min_coherence",
            options.min_coherence,
            "0 <= γ² < 1",
        ));
    }
    match options.regularization {
        Regularization::Tikhonov { lambda_rel }
            if !(lambda_rel.is_finite() && lambda_rel >= 0.0) =>
        {
            return Err(bad_option("lambda_rel", lambda_rel, "a finite λ >= 0"));
        }
        Regularization::TruncatedSvd { rcond }
            if !(rcond.is_finite() && (0.0..1.0).contains(&rcond)) =>
        {
            return Err(bad_option("rcond", rcond, "0 <= rcond < 1"));
        }
        _ => {}
    }
    let (n_in, n_out) = (frf.n_in(), frf.n_out());
    if options.coupling == Coupling::DiagonalOnly && n_in != n_out {
        return Err(bad_option(
            "coupling",
            options.coupling,
            &format!(
                "Full: a diagonal-only inverse needs as many responses as drives ({n_out} vs {n_in})"
            ),
        ));
    }
    let (lo, hi) = options.band_hz;
    // The lines the inverse acts on with at least half its weight: the outer half of each
    // edge taper (weight → 0 at the edge) contributes little, and a response whose
    // coherence only fails there is not singular in the band.
    let in_band: Vec<usize> = (0..frf.freq_hz.len())
        .filter(|&k| {
            frf.freq_hz[k] >= lo && frf.freq_hz[k] <= hi && options.weight(frf.freq_hz[k]) >= 0.5
        })
        .collect();
    if in_band.len() < 2 {
        return Err(IterationError::TooShort {
            what: "the FRF".into(),
            got: in_band.len(),
            need: 2,
            why: format!(
                "lines in the inverse band {lo}–{hi} Hz at df = {:.4} Hz: use longer segments or a wider band",
                frf.df_hz
            ),
        });
    }
    let hz = |r: (usize, usize)| (frf.freq_hz[r.0], frf.freq_hz[r.1]);
    let widest = |rs: Vec<(usize, usize)>| rs.into_iter().max_by_key(|r| r.1 - r.0);
    if let Some(r) = widest(runs(&in_band, |k| !frf.excited[k])) {
        let (lo_hz, hi_hz) = hz(r);
        return Err(IterationError::NotExcited {
            channel: "(all)".into(),
            lo_hz,
            hi_hz,
        });
    }
    for o in 0..n_out {
        let c = &frf.coherence[o];
        if let Some(r) = widest(runs(&in_band, |k| c[k] < options.min_coherence)) {
            let (lo_hz, hi_hz) = hz(r);
            let lowest = c[r.0..=r.1].iter().copied().fold(f64::INFINITY, f64::min);
            return Err(IterationError::Singular {
                channel: name_of(response_names, o, "response"),
                threshold: options.min_coherence,
                lo_hz,
                hi_hz,
                lowest,
            });
        }
    }
    // Lines in the band and one either side (the interpolation's neighbours), if excited.
    let first = in_band[0].saturating_sub(1);
    let last = (in_band[in_band.len() - 1] + 1).min(frf.freq_hz.len() - 1);
    let g = (0..frf.freq_hz.len())
        .map(|k| {
            if k < first || k > last || !frf.excited[k] {
                return DMatrix::zeros(n_in, n_out);
            }
            match options.coupling {
                Coupling::Full => pinv(&frf.h[k], options.regularization),
                Coupling::DiagonalOnly => {
                    let mut d = DMatrix::zeros(n_in, n_out);
                    for i in 0..n_in {
                        let hi = DMatrix::from_element(1, 1, frf.h[k][(i, i)]);
                        d[(i, i)] = pinv(&hi, options.regularization)[(0, 0)];
                    }
                    d
                }
            }
        })
        .collect();
    Ok(InverseFrf {
        freq_hz: frf.freq_hz.clone(),
        df_hz: frf.df_hz,
        dt_s: frf.dt_s,
        segment_len: frf.segment_len,
        g,
        options: options.clone(),
    })
}

impl InverseFrf {
    pub fn n_in(&self) -> usize {
        self.g.first().map_or(0, |g| g.nrows())
    }

    pub fn n_out(&self) -> usize {
        self.g.first().map_or(0, |g| g.ncols())
    }

    /// `H⁺` at `f_hz`, linearly interpolated (real and imaginary parts) between lines.
    fn at(&self, f_hz: f64) -> DMatrix<C64> {
        let p = f_hz / self.df_hz - 1.0;
        let last = self.g.len() - 1;
        if p <= 0.0 {
            return self.g[0].clone();
        }
        if p >= last as f64 {
            return self.g[last].clone();
        }
        let k = p.floor() as usize;
        let t = p - k as f64;
        &self.g[k] * C64::new(1.0 - t, 0.0) + &self.g[k + 1] * C64::new(t, 0.0)
    }

    /// `H⁺` applied to `n_out` signals (e.g. response errors) sampled at the FRF's step:
    /// `n_in` drive signals as long as the input (see the module docs: one zero-padded FFT
    /// of the record, `H⁺` interpolated to its lines, the band weight applied).
    pub fn apply<Y: AsRef<[f64]>>(&self, signals: &[Y]) -> Result<Channels, IterationError> {
        let n = check_channels(
            "the signals to invert",
            signals,
            &[],
            Some(self.n_out()),
            None,
        )?;
        let nfft = signal::next_fast_len(n + self.segment_len);
        let mut planner = RealFftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(nfft);
        let inv = planner.plan_fft_inverse(nfft);
        let mut buf = fwd.make_input_vec();
        let spectra: Vec<Vec<C64>> = signals
            .iter()
            .map(|s| {
                buf[..n].copy_from_slice(s.as_ref());
                buf[n..].fill(0.0);
                let mut spec = fwd.make_output_vec();
                fwd.process(&mut buf, &mut spec)
                    .expect("buffer sizes come from the plan");
                spec
            })
            .collect();
        let lines = nfft / 2 + 1;
        let (n_in, n_out) = (self.n_in(), self.n_out());
        let mut out_spec = vec![vec![C64::default(); lines]; n_in];
        let df = 1.0 / (nfft as f64 * self.dt_s);
        for j in 1..lines {
            let f = j as f64 * df;
            let w = self.options.weight(f);
            if w == 0.0 {
                continue;
            }
            let g = self.at(f);
            for i in 0..n_in {
                let mut acc = C64::default();
                for o in 0..n_out {
                    acc += g[(i, o)] * spectra[o][j];
                }
                out_spec[i][j] = acc * w;
            }
        }
        let scale = 1.0 / nfft as f64;
        let mut out = Vec::with_capacity(n_in);
        for mut spec in out_spec {
            spec[0] = C64::default();
            if nfft.is_multiple_of(2) {
                spec[lines - 1].im = 0.0;
            }
            let mut x = inv.make_output_vec();
            inv.process(&mut spec, &mut x)
                .expect("buffer sizes come from the plan; DC and Nyquist are real");
            x.truncate(n);
            for v in &mut x {
                *v *= scale;
            }
            out.push(x);
        }
        Ok(out)
    }
}

/// What a drive channel may do, about its neutral position 0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DriveLimits {
    /// `|x| ≤ stroke_m`.
    pub stroke_m: f64,
    /// `|x[i+1] − x[i]|/dt ≤ velocity_mps`.
    pub velocity_mps: f64,
    /// `|x[i+1] − 2x[i] + x[i−1]|/dt² ≤ acceleration_mps2`.
    pub acceleration_mps2: f64,
}

/// Which limit binds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum LimitKind {
    Stroke,
    Velocity,
    Acceleration,
}

impl fmt::Display for LimitKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LimitKind::Stroke => "stroke",
            LimitKind::Velocity => "velocity",
            LimitKind::Acceleration => "acceleration",
        })
    }
}

/// Stroke, velocity and acceleration of `x` at sample `i` by finite differences, and the
/// limit each is judged against; `None` where a difference has no neighbours.
fn kinematics(x: &[f64], i: usize, dt_s: f64) -> [Option<f64>; 3] {
    let n = x.len();
    [
        Some(x[i]),
        (i + 1 < n).then(|| (x[i + 1] - x[i]) / dt_s),
        (i >= 1 && i + 1 < n).then(|| (x[i + 1] - 2.0 * x[i] + x[i - 1]) / (dt_s * dt_s)),
    ]
}

const KINDS: [LimitKind; 3] = [
    LimitKind::Stroke,
    LimitKind::Velocity,
    LimitKind::Acceleration,
];

fn allowed(l: &DriveLimits) -> [f64; 3] {
    [l.stroke_m, l.velocity_mps, l.acceleration_mps2]
}

/// The first sample at which `drive` breaks a limit: (channel, limit, sample, value, allowed).
pub fn limit_violation(
    drive: &[Vec<f64>],
    dt_s: f64,
    limits: &[DriveLimits],
) -> Option<(usize, LimitKind, usize, f64, f64)> {
    for (c, (x, l)) in drive.iter().zip(limits).enumerate() {
        let a = allowed(l);
        for i in 0..x.len() {
            for (q, v) in kinematics(x, i, dt_s).into_iter().enumerate() {
                if let Some(v) = v
                    && v.abs() > a[q]
                {
                    return Some((c, KINDS[q], i, v, a[q]));
                }
            }
        }
    }
    None
}

/// The largest `s ∈ [0, 1]` such that `drive + s·update` keeps every limit (given that
/// `drive` does), and the channel and limit that bind when `s < 1`. Each limit is linear in
/// `s` per sample: `|a + s·b| ≤ L` with `|a| ≤ L` gives `s ≤ (L − a·sign b)/|b|`.
pub fn limit_scale(
    drive: &[Vec<f64>],
    update: &[Vec<f64>],
    dt_s: f64,
    limits: &[DriveLimits],
) -> (f64, Option<(usize, LimitKind)>) {
    let mut s = 1.0f64;
    let mut binding = None;
    for (c, ((x, u), l)) in drive.iter().zip(update).zip(limits).enumerate() {
        let a = allowed(l);
        for i in 0..x.len() {
            let (kx, ku) = (kinematics(x, i, dt_s), kinematics(u, i, dt_s));
            for q in 0..3 {
                if let (Some(av), Some(bv)) = (kx[q], ku[q])
                    && bv != 0.0
                {
                    let room = (a[q] - av * bv.signum()).max(0.0) / bv.abs();
                    if room < s {
                        s = room;
                        binding = Some((c, KINDS[q]));
                    }
                }
            }
        }
    }
    if s < 1.0 {
        // A hair inside, so that round-off in `drive + s·update` cannot cross the limit.
        s *= 1.0 - 1e-9;
    }
    (s, binding)
}

/// `RMS(target − response)/RMS(target)`.
pub fn rms_error(target: &[f64], response: &[f64]) -> f64 {
    let n = target.len().min(response.len());
    let e: Vec<f64> = (0..n).map(|i| target[i] - response[i]).collect();
    signal::rms(&e) / signal::rms(&target[..n])
}

/// Pseudo-damage `D = Σ n·S^b` over the rainflow cycles of `x` (S the range, n the count
/// 1 or ½, b the Basquin exponent): proportional to Miner damage for any S-N curve of slope b.
pub fn pseudo_damage(x: &[f64], basquin_exponent: f64) -> f64 {
    rainflow::count(x)
        .iter()
        .map(|c| c.count * c.range.powf(basquin_exponent))
        .sum()
}

/// `D(response)/D(target)` ([`pseudo_damage`]).
pub fn damage_ratio(target: &[f64], response: &[f64], basquin_exponent: f64) -> f64 {
    pseudo_damage(response, basquin_exponent) / pseudo_damage(target, basquin_exponent)
}

/// The identification run's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IdentificationOptions {
    /// Band of the random drive (Hz); should contain the inverse band.
    pub band_hz: (f64, f64),
    /// RMS of each random drive channel (m), before scaling into the limits. A level well
    /// above the rig's noise but within its velocity limit (the random drive's velocity RMS
    /// is about `2π·f_hi/√3` times its RMS).
    pub rms_m: f64,
    /// Samples of the random drive; `None`: the target's length or 16 segments (31 Welch
    /// averages), whichever is longer.
    pub n_samples: Option<usize>,
    /// Welch segment of the H1 estimate (samples): sets the line spacing `1/(segment_len·dt)`.
    pub segment_len: usize,
    /// Fade-in and fade-out of the random drive (s).
    pub fade_s: f64,
    pub seed: u64,
}

/// Settings of [`iterate`].
#[derive(Clone, Debug, PartialEq)]
pub struct IterationOptions {
    pub dt_s: f64,
    /// Per drive channel (so `n_in = limits.len()`).
    pub limits: Vec<DriveLimits>,
    /// Names for messages and reports (`drive i` / `response o` where missing).
    pub drive_names: Vec<String>,
    pub response_names: Vec<String>,
    pub identification: IdentificationOptions,
    pub inverse: InverseOptions,
    /// β in `x_{k+1} = x_k + β·H⁺·(y_target − y_k)`.
    pub gain: f64,
    /// Played drives after identification (iteration 0, the caller's drive, not counted).
    pub max_iterations: usize,
    /// Converged when every channel's RMS error is at most this …
    pub rms_tolerance: f64,
    /// … and its damage ratio within this range.
    pub damage_ratio_range: (f64, f64),
    pub basquin_exponent: f64,
    /// A drive to play first as iteration 0 (e.g. the raw road profile under each wheel).
    pub initial_drive: Option<Channels>,
    /// Start correcting from `initial_drive` instead of from `H⁺·y_target`.
    pub start_from_initial_drive: bool,
}

/// The default gain β. Chosen from `gain_choice_on_a_nonlinear_specimen` (tests): on a
/// corner with a progressive spring and an asymmetric damper, identified at a quarter of
/// the target's level, the equivalent linear FRF at the identification level differs from
/// the target level's; β = 0.5–0.8 converged in 3 iterations, 0.9 in 4 and 1.0 in 5 (a
/// full correction overshoots), and 0.7 had the smallest error at convergence (2.9 %,
/// damage ratio 0.99): the middle of the fast range, with margin to both sides. On a
/// linear specimen any β converges at once (the first drive `H⁺·y` is already within the
/// FRF's error), so the gain only matters where the rig is not linear.
pub const DEFAULT_GAIN: f64 = 0.7;

impl IterationOptions {
    /// Defaults for a rig at `dt_s` with these drive limits: identification and inverse band
    /// 0.5 Hz to min(50 Hz, 0.4/dt), random drive RMS a fiftieth of the smallest stroke, 4 s
    /// FRF segments (the next power of two), β = [`DEFAULT_GAIN`], at most 6 iterations,
    /// RMS error ≤ 5 %, damage ratio 0.9–1.1, Basquin exponent 5, seed 1.
    pub fn new(dt_s: f64, limits: Vec<DriveLimits>) -> Self {
        let hi = (0.4 / dt_s).min(50.0);
        let band = (0.5, hi);
        let stroke = limits
            .iter()
            .map(|l| l.stroke_m)
            .fold(f64::INFINITY, f64::min);
        let segment_len = ((8.0 / dt_s).round().max(16.0) as usize).next_power_of_two();
        Self {
            dt_s,
            limits,
            drive_names: Vec::new(),
            response_names: Vec::new(),
            identification: IdentificationOptions {
                band_hz: band,
                rms_m: 0.02 * stroke,
                n_samples: None,
                segment_len,
                fade_s: 0.5,
                seed: 1,
            },
            inverse: InverseOptions::new(band),
            gain: DEFAULT_GAIN,
            max_iterations: 6,
            rms_tolerance: 0.05,
            damage_ratio_range: (0.9, 1.1),
            basquin_exponent: 5.0,
            initial_drive: None,
            start_from_initial_drive: false,
        }
    }
}

/// Where an iteration's drive came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum DriveSource {
    /// The caller's initial drive, played as given.
    Initial,
    /// `H⁺·y_target` (scaled into the limits if needed).
    Inverse,
    /// The previous drive plus `β·H⁺·(y_target − y)`.
    Correction,
}

/// A limit scaling applied to a drive update.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LimitScale {
    /// The factor the update was multiplied with (< 1).
    pub factor: f64,
    /// The drive channel whose limit bound.
    pub channel: String,
    pub limit: LimitKind,
}

/// One played drive and how its response compares with the target.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IterationRecord {
    /// 0: the caller's initial drive; 1, 2, …: the computed drives in order.
    pub iteration: usize,
    pub source: DriveSource,
    /// Per response channel: `RMS(target − response)/RMS(target)`.
    pub rms_error: Vec<f64>,
    /// Per response channel: `D(response)/D(target)`.
    pub damage_ratio: Vec<f64>,
    /// The scaling of the update that made this drive, if a limit bound.
    pub scale: Option<LimitScale>,
    /// Per drive channel: the largest |x| (m).
    pub drive_peak_m: Vec<f64>,
    pub converged: bool,
}

/// The identification run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IdentificationRecord {
    pub n_samples: usize,
    /// RMS of each played random drive channel (m).
    pub rms_m: Vec<f64>,
    /// The limit scaling applied to the random drive, if any.
    pub scale: Option<LimitScale>,
    pub seed: u64,
}

/// Everything [`iterate`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationReport {
    pub frf: Frf,
    pub inverse: InverseFrf,
    pub identification: IdentificationRecord,
    pub iterations: Vec<IterationRecord>,
    pub converged: bool,
    /// The last played drive and its response.
    pub drive: Channels,
    pub response: Channels,
    pub drive_names: Vec<String>,
    pub response_names: Vec<String>,
}

fn check_names(
    what: &'static str,
    kind: &str,
    names: &[String],
    n: usize,
) -> Result<Vec<String>, IterationError> {
    if names.is_empty() {
        return Ok((0..n).map(|i| format!("{kind} {i}")).collect());
    }
    if names.len() != n {
        return Err(bad_option(
            what,
            names,
            &format!("{n} names, one per channel"),
        ));
    }
    Ok(names.to_vec())
}

fn check_options(o: &IterationOptions, n_target: usize) -> Result<(), IterationError> {
    check_step(o.dt_s)?;
    if o.limits.is_empty() {
        return Err(bad_option("limits", &o.limits, "one per drive channel"));
    }
    for l in &o.limits {
        if !allowed(l).iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(bad_option(
                "limits",
                l,
                "finite stroke, velocity and acceleration > 0",
            ));
        }
    }
    let id = &o.identification;
    check_band("identification band_hz", id.band_hz, o.dt_s)?;
    if !(id.rms_m.is_finite() && id.rms_m > 0.0) {
        return Err(bad_option(
            "identification rms_m",
            id.rms_m,
            "a finite RMS > 0 m",
        ));
    }
    if id.segment_len < signal::MIN_SEGMENT_LEN {
        return Err(bad_option(
            "identification segment_len",
            id.segment_len,
            &format!("at least {} samples", signal::MIN_SEGMENT_LEN),
        ));
    }
    if let Some(n) = id.n_samples
        && n < id.segment_len
    {
        return Err(bad_option(
            "identification n_samples",
            n,
            &format!("at least one segment ({} samples)", id.segment_len),
        ));
    }
    if !(o.gain.is_finite() && o.gain > 0.0 && o.gain <= 1.0) {
        return Err(bad_option("gain", o.gain, "0 < β <= 1"));
    }
    if o.max_iterations == 0 {
        return Err(bad_option("max_iterations", o.max_iterations, "at least 1"));
    }
    if !(o.rms_tolerance.is_finite() && o.rms_tolerance > 0.0) {
        return Err(bad_option(
            "rms_tolerance",
            o.rms_tolerance,
            "a finite fraction > 0",
        ));
    }
    let (lo, hi) = o.damage_ratio_range;
    if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= 1.0 && 1.0 <= hi) {
        return Err(bad_option(
            "damage_ratio_range",
            o.damage_ratio_range,
            "0 < lo <= 1 <= hi",
        ));
    }
    if !(o.basquin_exponent.is_finite() && o.basquin_exponent >= 1.0) {
        return Err(bad_option(
            "basquin_exponent",
            o.basquin_exponent,
            "a finite b >= 1",
        ));
    }
    if o.start_from_initial_drive && o.initial_drive.is_none() {
        return Err(bad_option(
            "start_from_initial_drive",
            true,
            "false unless an initial_drive is given",
        ));
    }
    if n_target < id.segment_len {
        return Err(IterationError::TooShort {
            what: "the target".into(),
            got: n_target,
            need: id.segment_len,
            why: "one FRF segment".into(),
        });
    }
    Ok(())
}

/// Plays `drive` and checks the response's shape: `n_out` finite channels as long as the drive.
fn play_checked<E: fmt::Display>(
    play: &mut impl FnMut(&[Vec<f64>]) -> Result<Channels, E>,
    drive: &[Vec<f64>],
    n_out: usize,
    stage: &str,
) -> Result<Channels, IterationError> {
    let y = play(drive).map_err(|e| IterationError::Play {
        stage: stage.into(),
        message: e.to_string(),
    })?;
    let n = drive[0].len();
    check_channels("response", &y, &[], Some(n_out), Some(n)).map_err(|e| {
        IterationError::BadResponse {
            stage: stage.into(),
            problem: e.to_string(),
        }
    })?;
    Ok(y)
}

struct Judge<'a> {
    target: &'a [Vec<f64>],
    target_damage: Vec<f64>,
    o: &'a IterationOptions,
}

impl Judge<'_> {
    fn record(
        &self,
        iteration: usize,
        source: DriveSource,
        drive: &[Vec<f64>],
        response: &[Vec<f64>],
        scale: Option<LimitScale>,
    ) -> IterationRecord {
        let b = self.o.basquin_exponent;
        let rms_error: Vec<f64> = self
            .target
            .iter()
            .zip(response)
            .map(|(t, y)| rms_error(t, y))
            .collect();
        let damage_ratio: Vec<f64> = response
            .iter()
            .zip(&self.target_damage)
            .map(|(y, d)| pseudo_damage(y, b) / d)
            .collect();
        let (lo, hi) = self.o.damage_ratio_range;
        let converged = rms_error.iter().all(|e| *e <= self.o.rms_tolerance)
            && damage_ratio.iter().all(|d| *d >= lo && *d <= hi);
        IterationRecord {
            iteration,
            source,
            rms_error,
            damage_ratio,
            scale,
            drive_peak_m: drive
                .iter()
                .map(|x| x.iter().fold(0.0, |m: f64, v| m.max(v.abs())))
                .collect(),
            converged,
        }
    }
}

/// Half-width (s) of the window over which an update is scaled down around a sample where
/// it would break a limit.
const LOCAL_SCALE_HALF_WIDTH_S: f64 = 0.25;
/// Rounds of local scaling before the global factor takes what is left.
const LOCAL_SCALE_ROUNDS: usize = 16;

/// The largest `s_i ∈ [0, 1]` per sample such that `drive + s_i·update` keeps every limit
/// at sample `i` (every channel), and the channel and limit binding there.
fn local_rooms(
    drive: &[Vec<f64>],
    update: &[Vec<f64>],
    dt_s: f64,
    limits: &[DriveLimits],
) -> (Vec<f64>, Vec<Option<(usize, LimitKind)>>) {
    let n = drive.first().map_or(0, |x| x.len());
    let mut room = vec![1.0f64; n];
    let mut why = vec![None; n];
    for (c, ((x, u), l)) in drive.iter().zip(update).zip(limits).enumerate() {
        let a = allowed(l);
        for i in 0..n {
            let (kx, ku) = (kinematics(x, i, dt_s), kinematics(u, i, dt_s));
            for q in 0..3 {
                if let (Some(av), Some(bv)) = (kx[q], ku[q])
                    && bv != 0.0
                {
                    let r = (a[q] - av * bv.signum()).max(0.0) / bv.abs();
                    if r < room[i] {
                        room[i] = r;
                        why[i] = Some((c, KINDS[q]));
                    }
                }
            }
        }
    }
    (room, why)
}

/// `drive + g·update` within every limit, the update scaled down only where it must be: a
/// gain `g(t) = min_i [1 − (1 − s_i)·w(t − t_i)]` over the samples `i` whose room `s_i < 1`,
/// `w` a raised cosine of half-width [`LOCAL_SCALE_HALF_WIDTH_S`], the same gain on every
/// channel (so the channels' relative phases stay as the inverse made them). A global
/// factor would let one isolated event that the rig cannot reproduce (a pothole beyond the
/// actuators' velocity) freeze every other sample's correction at zero. The gain varies
/// slowly, so it barely changes the update's rates; what it leaves is checked, and a few
/// rounds (then one global factor, [`limit_scale`]) make the result exactly admissible. The
/// scaling reported: the smallest gain, the channel and limit that set it.
fn step_within_limits(
    drive: &[Vec<f64>],
    update: &[Vec<f64>],
    o: &IterationOptions,
    names: &[String],
) -> (Channels, Option<LimitScale>) {
    let n = drive.first().map_or(0, |x| x.len());
    let half = ((LOCAL_SCALE_HALF_WIDTH_S / o.dt_s).round() as usize).max(1);
    let mut u: Channels = update.to_vec();
    let mut worst: Option<(f64, usize, LimitKind)> = None;
    for _ in 0..LOCAL_SCALE_ROUNDS {
        let (room, why) = local_rooms(drive, &u, o.dt_s, &o.limits);
        if room.iter().all(|r| *r >= 1.0) {
            break;
        }
        let mut g = vec![1.0f64; n];
        for i in 0..n {
            if room[i] >= 1.0 {
                continue;
            }
            // A hair inside, so that round-off cannot cross the limit.
            let s_i = room[i] * (1.0 - 1e-9);
            let (lo, hi) = (i.saturating_sub(half), (i + half).min(n - 1));
            for (k, gk) in g.iter_mut().enumerate().take(hi + 1).skip(lo) {
                let d = (k as f64 - i as f64) / half as f64;
                let w = 0.5 + 0.5 * libm::cos(PI * d);
                *gk = gk.min(1.0 - (1.0 - s_i) * w);
            }
            // Where the drive already sits on the limit, the window's smallest non-zero gains
            // beside the sample still move it: no update at all on the samples its
            // differences reach.
            if room[i] < 1e-3 {
                for gk in g
                    .iter_mut()
                    .take((i + 2).min(n - 1) + 1)
                    .skip(i.saturating_sub(2))
                {
                    *gk = 0.0;
                }
            }
            if worst.is_none_or(|w| s_i < w.0)
                && let Some((c, kind)) = why[i]
            {
                worst = Some((s_i, c, kind));
            }
        }
        for ch in u.iter_mut() {
            for (v, gk) in ch.iter_mut().zip(&g) {
                *v *= gk;
            }
        }
    }
    // Whatever rounding left: one global factor on the locally scaled update.
    let (s, binding) = limit_scale(drive, &u, o.dt_s, &o.limits);
    if s < 1.0 {
        for ch in u.iter_mut() {
            for v in ch.iter_mut() {
                *v *= s;
            }
        }
        if let Some((c, kind)) = binding {
            let f = worst.map_or(s, |w| w.0 * s);
            worst = Some((f, c, kind));
        }
    }
    let next = drive
        .iter()
        .zip(&u)
        .map(|(x, u)| x.iter().zip(u).map(|(a, b)| a + b).collect())
        .collect();
    let scale = worst.map(|(factor, c, limit)| LimitScale {
        factor,
        channel: names[c].clone(),
        limit,
    });
    (next, scale)
}

/// The identification alone (step 1 of [`iterate`]): plays the random drive of
/// `options.identification` (scaled into the limits if needed; `n_target` sets its default
/// length) through `play`, which must return `n_out` channels, and estimates the H1 FRF.
/// For a caller that identifies once and iterates several targets, or plots the FRF first.
pub fn identify<E: fmt::Display>(
    mut play: impl FnMut(&[Vec<f64>]) -> Result<Channels, E>,
    n_out: usize,
    n_target: usize,
    options: &IterationOptions,
) -> Result<(Frf, IdentificationRecord), IterationError> {
    check_options(options, n_target)?;
    let names = check_names(
        "drive_names",
        "drive",
        &options.drive_names,
        options.limits.len(),
    )?;
    identify_checked(&mut play, n_out, n_target, options, &names)
}

fn identify_checked<E: fmt::Display>(
    play: &mut impl FnMut(&[Vec<f64>]) -> Result<Channels, E>,
    n_out: usize,
    n_target: usize,
    o: &IterationOptions,
    drive_names: &[String],
) -> Result<(Frf, IdentificationRecord), IterationError> {
    let n_in = o.limits.len();
    let id = &o.identification;
    let n_id = id.n_samples.unwrap_or(n_target.max(16 * id.segment_len));
    let raw = random_drive(n_in, n_id, o.dt_s, id.band_hz, id.rms_m, id.fade_s, id.seed)?;
    let zero = vec![vec![0.0; n_id]; n_in];
    let (id_drive, id_scale) = step_within_limits(&zero, &raw, o, drive_names);
    let id_response = play_checked(play, &id_drive, n_out, "the identification drive")?;
    let frf = estimate_h1(&id_drive, &id_response, o.dt_s, id.segment_len)?;
    let record = IdentificationRecord {
        n_samples: n_id,
        rms_m: id_drive.iter().map(|x| signal::rms(x)).collect(),
        scale: id_scale,
        seed: id.seed,
    };
    Ok((frf, record))
}

/// The whole drive iteration (see the module docs): identification through `play`, H1,
/// the regularized inverse, then played drives until every target channel converges or
/// `max_iterations`. `target` is `n_out` channels at `options.dt_s`; the drives are
/// `options.limits.len()` channels as long as the target. Errors: bad targets or options,
/// an FRF singular in the band, a target beyond the stroke ([`IterationError::Unreachable`],
/// judged on the unscaled `H⁺·y_target`), or the rig's own error from `play`. `play` must
/// return the measured channels in the target's order (`n_out = target.len()`), as long as
/// the drive it was given; it is called once for identification, once for the initial
/// drive if one is given, and once per iteration.
pub fn iterate<E: fmt::Display>(
    mut play: impl FnMut(&[Vec<f64>]) -> Result<Channels, E>,
    target: &[Vec<f64>],
    options: &IterationOptions,
) -> Result<IterationReport, IterationError> {
    let o = options;
    let n_in = o.limits.len();
    let response_names = check_names(
        "response_names",
        "response",
        &o.response_names,
        target.len(),
    )?;
    let n = check_channels("target", target, &response_names, None, None)?;
    check_options(o, n)?;
    let n_out = target.len();
    let drive_names = check_names("drive_names", "drive", &o.drive_names, n_in)?;
    for (c, t) in target.iter().enumerate() {
        let mean = t.iter().sum::<f64>() / n as f64;
        if t.iter().all(|v| *v == mean) || pseudo_damage(t, o.basquin_exponent) <= 0.0 {
            return Err(IterationError::FlatTarget {
                channel: response_names[c].clone(),
            });
        }
    }
    if let Some(x) = &o.initial_drive {
        check_channels("initial drive", x, &drive_names, Some(n_in), Some(n))?;
        if let Some((c, limit, index, value, allowed)) = limit_violation(x, o.dt_s, &o.limits) {
            return Err(IterationError::InitialDriveBeyondLimits {
                channel: drive_names[c].clone(),
                limit,
                index,
                value,
                allowed,
            });
        }
    }

    // 1. Identification.
    let (frf, identification) = identify_checked(&mut play, n_out, n, o, &drive_names)?;

    // 2. The inverse, and whether the target is within the stroke at all.
    let inverse = invert(&frf, &o.inverse, &response_names)?;
    let full = inverse.apply(target)?;
    let worst = full
        .iter()
        .zip(&o.limits)
        .enumerate()
        .map(|(c, (x, l))| {
            let peak = x.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
            (c, peak, l.stroke_m)
        })
        .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)))
        .expect("at least one drive channel");
    if worst.1 > worst.2 {
        return Err(IterationError::Unreachable {
            channel: drive_names[worst.0].clone(),
            needed_m: worst.1,
            stroke_m: worst.2,
        });
    }

    // 3. Iterations.
    let judge = Judge {
        target,
        target_damage: target
            .iter()
            .map(|t| pseudo_damage(t, o.basquin_exponent))
            .collect(),
        o,
    };
    let mut iterations = Vec::new();
    let mut last: Option<(Channels, Channels)> = None;
    if let Some(x0) = &o.initial_drive {
        let y0 = play_checked(&mut play, x0, n_out, "the initial drive (iteration 0)")?;
        iterations.push(judge.record(0, DriveSource::Initial, x0, &y0, None));
        last = Some((x0.clone(), y0));
    }
    let mut converged = false;
    for k in 1..=o.max_iterations {
        let (drive, source, scale) = match (&last, k == 1 && !o.start_from_initial_drive) {
            (Some((x, y)), false) => {
                let e: Channels = target
                    .iter()
                    .zip(y)
                    .map(|(t, y)| t.iter().zip(y).map(|(a, b)| o.gain * (a - b)).collect())
                    .collect();
                let update = inverse.apply(&e)?;
                let (next, scale) = step_within_limits(x, &update, o, &drive_names);
                (next, DriveSource::Correction, scale)
            }
            _ => {
                let zero = vec![vec![0.0; n]; n_in];
                let (next, scale) = step_within_limits(&zero, &full, o, &drive_names);
                (next, DriveSource::Inverse, scale)
            }
        };
        let y = play_checked(&mut play, &drive, n_out, &format!("iteration {k}"))?;
        let r = judge.record(k, source, &drive, &y, scale);
        converged = r.converged;
        iterations.push(r);
        last = Some((drive, y));
        if converged {
            break;
        }
    }
    let (drive, response) = last.expect("at least one iteration ran");
    Ok(IterationReport {
        frf,
        inverse,
        identification,
        iterations,
        converged,
        drive,
        response,
        drive_names,
        response_names,
    })
}

/// A rig's records fade in and out over their first and last half second when band-limited
/// ([`band_limited`]): the rig starts and ends at rest.
pub const FADE_S: f64 = 0.5;

/// The outer fraction of each band edge's frequency over which [`band_limited`] tapers.
pub const BAND_TAPER: f64 = 0.1;

/// A record limited to the iteration band `band_hz` (zero phase, faded in and out: see
/// [`signal::band_limit`]): how target, responses and drives are compared and played.
pub fn band_limited(x: &[f64], dt_s: f64, band_hz: (f64, f64)) -> Vec<f64> {
    signal::band_limit(x, dt_s, band_hz.0, band_hz.1, BAND_TAPER, FADE_S)
}

/// The share of a record's RMS (about its mean) that lies outside the iteration band:
/// `RMS(raw − mean − in_band) / RMS(raw − mean)`, `in_band` being [`band_limited`]`(raw)`.
/// What of a road-load target the rig is not asked to reproduce.
pub fn rms_outside_band(raw: &[f64], in_band: &[f64]) -> f64 {
    let m = raw.iter().sum::<f64>() / raw.len() as f64;
    let r: Vec<f64> = raw.iter().map(|v| v - m).collect();
    let out: Vec<f64> = r.iter().zip(in_band).map(|(x, y)| x - y).collect();
    signal::rms(&out) / signal::rms(&r).max(1e-300)
}

/// A caller's initial drive (absolute actuator positions, per channel) as the iteration
/// plays its drives: relative to each actuator's `neutral_m`, band-limited, its mean kept.
pub fn initial_drive_in_band(
    drive: &[Vec<f64>],
    neutral_m: &[f64],
    dt_s: f64,
    band_hz: (f64, f64),
) -> Channels {
    drive
        .iter()
        .zip(neutral_m)
        .map(|(c, n0)| {
            let rel: Vec<f64> = c.iter().map(|v| v - n0).collect();
            let mean = rel.iter().sum::<f64>() / rel.len() as f64;
            band_limited(&rel, dt_s, band_hz)
                .into_iter()
                .map(|v| v + mean)
                .collect()
        })
        .collect()
}

/// The factor (≤ 1) that brings a drive within every channel's limits (peak stroke,
/// velocity and acceleration by differences, each kept to 0.999 of its limit), 1 when it
/// already keeps them: a raw road profile may ask more of the pans than the rig allows, and
/// is then played scaled, as a rig would have to.
pub fn scale_into_limits(drive: &[Vec<f64>], dt_s: f64, limits: &[DriveLimits]) -> f64 {
    let mut factor: f64 = 1.0;
    for (c, l) in drive.iter().zip(limits) {
        let peak = |f: &dyn Fn(usize) -> f64, from: usize| {
            (from..c.len()).map(f).fold(0.0f64, |m, v| m.max(v.abs()))
        };
        let px = peak(&|k| c[k], 0);
        let pv = peak(&|k| (c[k] - c[k - 1]) / dt_s, 1);
        let pa = peak(&|k| (c[k] - 2.0 * c[k - 1] + c[k - 2]) / (dt_s * dt_s), 2);
        for (p, lim) in [
            (px, l.stroke_m),
            (pv, l.velocity_mps),
            (pa, l.acceleration_mps2),
        ] {
            if p > lim {
                factor = factor.min(0.999 * lim / p);
            }
        }
    }
    factor
}

/// Per response, the lowest multiple coherence of the FRF within `band_hz` (1 when no line
/// lies in it): where the identification is weakest.
pub fn min_coherence_in_band(summary: &FrfSummary, band_hz: (f64, f64)) -> Vec<f64> {
    summary
        .coherence
        .iter()
        .map(|c| {
            c.iter()
                .zip(&summary.freq_hz)
                .filter(|(_, f)| **f >= band_hz.0 && **f <= band_hz.1)
                .map(|(v, _)| *v)
                .fold(1.0, f64::min)
        })
        .collect()
}

#[cfg(test)]
mod tests;
