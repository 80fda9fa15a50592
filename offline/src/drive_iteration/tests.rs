//! Tests on specimens whose FRF is known in closed form, simulated exactly in discrete time.
//!
//! The specimens are linear mass–spring–damper systems on actuator pans. The pan moves
//! linearly between drive samples (a first-order hold, as a rig's servo interpolates its
//! set-point), so with the pan velocity `v` as a piecewise-constant input the state
//! `[z, ż, u]` is propagated exactly by the matrix exponential of the augmented system. The
//! measured acceleration at a sample is the mean of its left and right limits (the damper
//! passes the pan's velocity step straight to the mass), which is the continuous system
//! sampled to second order in `f·dt`: 0.1 % at 35 Hz and 1 kHz.

use super::*;
use nalgebra::DMatrix;

const DT_S: f64 = 1e-3;

/// `M z̈ + C ż + K z = Cu u̇ + Ku u`, responses `z̈` of every mass.
struct Specimen {
    n: usize,
    n_in: usize,
    /// Step matrices of the state `[z; ż; u]` and the input `v = u̇`.
    phi: DMatrix<f64>,
    gam: DMatrix<f64>,
    /// `z̈ = A q + B v`.
    acc_q: DMatrix<f64>,
    acc_v: DMatrix<f64>,
    /// Static `z` per pan position: `K⁻¹ Ku`.
    statics: DMatrix<f64>,
}

impl Specimen {
    fn new(
        m: &[f64],
        k: DMatrix<f64>,
        c: DMatrix<f64>,
        ku: DMatrix<f64>,
        cu: DMatrix<f64>,
    ) -> Self {
        let (n, n_in) = (m.len(), ku.ncols());
        let minv = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            n,
            m.iter().map(|v| 1.0 / v),
        ));
        let ns = 2 * n + n_in;
        let mut e = DMatrix::<f64>::zeros(ns + n_in, ns + n_in);
        // ż
        for i in 0..n {
            e[(i, n + i)] = 1.0;
        }
        // z̈ rows
        let acc_z = -(&minv * &k);
        let acc_zd = -(&minv * &c);
        let acc_u = &minv * &ku;
        let acc_v = &minv * &cu;
        let mut acc_q = DMatrix::<f64>::zeros(n, ns);
        acc_q.view_mut((0, 0), (n, n)).copy_from(&acc_z);
        acc_q.view_mut((0, n), (n, n)).copy_from(&acc_zd);
        acc_q.view_mut((0, 2 * n), (n, n_in)).copy_from(&acc_u);
        e.view_mut((n, 0), (n, ns)).copy_from(&acc_q);
        e.view_mut((n, ns), (n, n_in)).copy_from(&acc_v);
        // u̇ = v
        for j in 0..n_in {
            e[(2 * n + j, ns + j)] = 1.0;
        }
        let ex = (e * DT_S).exp();
        let statics = k.clone().lu().solve(&ku).expect("K is regular");
        Self {
            n,
            n_in,
            phi: ex.view((0, 0), (ns, ns)).into_owned(),
            gam: ex.view((0, ns), (ns, n_in)).into_owned(),
            acc_q,
            acc_v,
            statics,
        }
    }

    /// One mass on one pan.
    fn corner(m: f64, k: f64, c: f64) -> Self {
        let one = |v| DMatrix::from_element(1, 1, v);
        Self::new(&[m], one(k), one(c), one(k), one(c))
    }

    /// Two masses, each on its own pan, coupled by a spring and a damper.
    fn coupled(m: f64, k: f64, c: f64, k12: f64, c12: f64) -> Self {
        let mat = |d: f64, o: f64| DMatrix::from_row_slice(2, 2, &[d + o, -o, -o, d + o]);
        let diag = |d: f64| DMatrix::from_row_slice(2, 2, &[d, 0.0, 0.0, d]);
        Self::new(&[m, m], mat(k, k12), mat(c, c12), diag(k), diag(c))
    }

    fn play(&self, drive: &[Vec<f64>]) -> Channels {
        let len = drive[0].len();
        let ns = 2 * self.n + self.n_in;
        let u0 = nalgebra::DVector::from_iterator(self.n_in, drive.iter().map(|x| x[0]));
        let mut q = nalgebra::DVector::<f64>::zeros(ns);
        q.rows_mut(0, self.n).copy_from(&(&self.statics * &u0));
        q.rows_mut(2 * self.n, self.n_in).copy_from(&u0);
        let vel = |i: usize| {
            let i = i.min(len - 2);
            nalgebra::DVector::from_iterator(
                self.n_in,
                drive.iter().map(|x| (x[i + 1] - x[i]) / DT_S),
            )
        };
        let mut out = vec![vec![0.0; len]; self.n];
        let mut v_prev = vel(0);
        for i in 0..len {
            let v = vel(i);
            let v_mean = (&v_prev + &v) * 0.5;
            let a = &self.acc_q * &q + &self.acc_v * &v_mean;
            for o in 0..self.n {
                out[o][i] = a[o];
            }
            q = &self.phi * &q + &self.gam * &v;
            v_prev = v;
        }
        out
    }
}

/// `H(jω) = −ω²(k + jωc)/(k − mω² + jωc)`: mass acceleration per pan displacement.
fn corner_h(m: f64, k: f64, c: f64, f_hz: f64) -> C64 {
    let w = 2.0 * PI * f_hz;
    let num = C64::new(k, w * c) * (-w * w);
    num / C64::new(k - m * w * w, w * c)
}

/// A road-like drive: band-limited random (0.8–20 Hz), low-passed at 2 Hz (a road's
/// displacement spectrum falls with frequency), scaled to `rms_m`.
fn road_drive(n_ch: usize, n: usize, rms_m: f64, seed: u64) -> Channels {
    let mut x = random_drive(n_ch, n, DT_S, (0.8, 20.0), 1.0, 0.5, seed).unwrap();
    let alpha = 1.0 - (-2.0 * PI * 2.0 * DT_S).exp();
    for ch in &mut x {
        let mut y = 0.0;
        for v in ch.iter_mut() {
            y += alpha * (*v - y);
            *v = y;
        }
        let r = signal::rms(ch);
        for v in ch.iter_mut() {
            *v *= rms_m / r;
        }
    }
    x
}

fn rig_limits(n: usize) -> Vec<DriveLimits> {
    vec![
        DriveLimits {
            stroke_m: 0.1,
            velocity_mps: 2.0,
            acceleration_mps2: 400.0,
        };
        n
    ]
}

fn options(n_in: usize, n_out: usize) -> IterationOptions {
    let mut o = IterationOptions::new(DT_S, rig_limits(n_in));
    o.identification.band_hz = (0.5, 40.0);
    o.identification.rms_m = 0.002;
    o.identification.n_samples = Some(120_000);
    o.inverse = InverseOptions::new((0.5, 40.0));
    let corners = ["FL", "FR", "RL", "RR"];
    o.drive_names = (0..n_in).map(|i| format!("{}.pan", corners[i])).collect();
    o.response_names = (0..n_out)
        .map(|i| format!("{}.spindle_az_mps2", corners[i]))
        .collect();
    o
}

type NoErr = std::convert::Infallible;

fn table(r: &IterationReport) -> String {
    r.iterations
        .iter()
        .map(|it| {
            format!(
                "  {} {:?}: rms error {:?}, damage ratio {:?}, scale {:?}\n",
                it.iteration, it.source, it.rms_error, it.damage_ratio, it.scale
            )
        })
        .collect()
}

const M: f64 = 350.0;
const K: f64 = 25e3;
const C: f64 = 1.8e3;

#[test]
fn identified_frf_of_a_corner_matches_the_analytic_one() {
    let s = Specimen::corner(M, K, C);
    // 240 s of random drive, 16 s segments (df = 0.061 Hz, 28 averages). The segment must
    // be long against the resonance's decay time 1/(ζωn) = 0.39 s: part of each segment's
    // response comes from drive before it, a leakage error that is largest at the 1.3 Hz
    // resonance (measured there: 6.8 % with 4 s segments and 120 s, 3.6 % with 8 s and 240 s,
    // 1.1 % with 16 s and 240 s).
    let x = random_drive(1, 240_000, DT_S, (0.5, 40.0), 0.002, 0.5, 7).unwrap();
    let y = s.play(&x);
    let frf = estimate_h1(&x, &y, DT_S, 16384).unwrap();
    // The band edges are excluded: within two lines (the Hann main lobe) of 0.5 and 40 Hz a
    // line's windowed spectrum mixes excited and unexcited frequencies, so the H1 ratio is
    // biased there (and |H| ∝ ω² is smallest at the low edge, where leakage from above
    // weighs most). 1–35 Hz keeps clear of both; above 5 Hz the error is the simulation's
    // sampling (0.8 % at 35 Hz), not the estimator.
    let mut worst = (0.0f64, 0.0);
    for (k, &f) in frf.freq_hz.iter().enumerate() {
        if !(1.0..=35.0).contains(&f) {
            continue;
        }
        assert!(
            frf.coherence[0][k] > 0.98,
            "{f} Hz: γ² {}",
            frf.coherence[0][k]
        );
        let h = corner_h(M, K, C, f);
        let e = (frf.h[k][(0, 0)] - h).norm() / h.norm();
        if e > worst.0 {
            worst = (e, f);
        }
    }
    eprintln!(
        "corner FRF 1–35 Hz: largest complex relative error {:.3} % at {:.2} Hz ({} segments)",
        100.0 * worst.0,
        worst.1,
        frf.segments
    );
    // Complex error < 2 % bounds both the magnitude error and the phase error (< 0.02 rad).
    assert!(worst.0 < 0.02, "{worst:?}");
}

#[test]
fn corner_converges_within_three_iterations() {
    let s = Specimen::corner(M, K, C);
    let road = road_drive(1, 60_000, 0.005, 21);
    let target = s.play(&road);
    let mut o = options(1, 1);
    // Iteration 0: the road profile itself as the drive (what the table compares).
    o.initial_drive = Some(road.clone());
    let r = iterate(|d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d)), &target, &o).unwrap();
    eprintln!("corner:\n{}", table(&r));
    assert!(r.converged, "{}", table(&r));
    assert!(r.iterations.last().unwrap().iteration <= 3, "{}", table(&r));
    let last = r.iterations.last().unwrap();
    assert!(last.rms_error[0] <= 0.05 && (0.9..=1.1).contains(&last.damage_ratio[0]));
    // The raw road is the exact drive here (the target is its response), so iteration 0 is
    // near zero error: a check that the report measures iteration 0 on the caller's drive.
    assert_eq!(r.iterations[0].source, DriveSource::Initial);
    assert!(r.iterations[0].rms_error[0] < 1e-9);
    assert!(limit_violation(&r.drive, DT_S, &o.limits).is_none());
}

#[test]
fn same_inputs_give_bit_identical_drives() {
    let a = random_drive(2, 5000, DT_S, (0.5, 40.0), 0.003, 0.5, 42).unwrap();
    let b = random_drive(2, 5000, DT_S, (0.5, 40.0), 0.003, 0.5, 42).unwrap();
    let c = random_drive(2, 5000, DT_S, (0.5, 40.0), 0.003, 0.5, 43).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_ne!(a[0], a[1], "one stream per channel");
    for x in &a {
        assert!((signal::rms(x) / 0.003 - 1.0).abs() < 1e-12);
        assert_eq!(x[0], 0.0, "faded in: starts at rest");
        assert!(x[x.len() - 1].abs() < 1e-5 * 0.003, "faded out");
    }
    // And the drives are uncorrelated: |r| well below 1/√(samples·band fraction).
    assert!(signal::pearson(&a[0], &a[1]).abs() < 0.1);
}

/// The coupled pair: each mass on its pan, a spring and damper between them, so each pan
/// moves both masses.
fn coupled() -> Specimen {
    Specimen::coupled(M, K, C, 30e3, 1.5e3)
}

fn run_coupled(coupling: Coupling, max_iterations: usize, tol: f64) -> IterationReport {
    let s = coupled();
    let road = road_drive(2, 60_000, 0.005, 5);
    let target = s.play(&road);
    let mut o = options(2, 2);
    o.inverse.coupling = coupling;
    o.max_iterations = max_iterations;
    o.rms_tolerance = tol;
    iterate(|d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d)), &target, &o).unwrap()
}

#[test]
fn mimo_inverse_converges_and_a_diagonal_one_does_not() {
    let full = run_coupled(Coupling::Full, 6, 0.05);
    eprintln!("coupled, full inverse:\n{}", table(&full));
    assert!(full.converged, "{}", table(&full));
    assert!(full.iterations.last().unwrap().iteration <= 3);
    // The cross terms are large: the identified H₁₂ is a good fraction of H₁₁ at 1–3 Hz.
    let k = full.frf.freq_hz.iter().position(|f| *f >= 2.0).unwrap();
    let h = &full.frf.h[k];
    assert!(h[(0, 1)].norm() > 0.3 * h[(0, 0)].norm(), "{h}");
    // Negative control: one SISO inverse per actuator, same gain and count of iterations.
    let full3 = run_coupled(Coupling::Full, 3, 1e-9);
    let diag3 = run_coupled(Coupling::DiagonalOnly, 3, 1e-9);
    eprintln!("coupled, diagonal-only inverse:\n{}", table(&diag3));
    let worst = |r: &IterationReport| {
        r.iterations
            .last()
            .unwrap()
            .rms_error
            .iter()
            .copied()
            .fold(0.0, f64::max)
    };
    let (ef, ed) = (worst(&full3), worst(&diag3));
    assert!(ed > 0.05, "diagonal-only after 3 iterations: {ed}");
    assert!(ed > 5.0 * ef, "diagonal {ed} vs full {ef}");
}

#[test]
fn target_beyond_the_stroke_is_unreachable_and_names_the_channel() {
    let s = Specimen::corner(M, K, C);
    let road = road_drive(1, 30_000, 0.005, 3);
    let target = s.play(&road);
    let peak = road[0].iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    let mut o = options(1, 1);
    o.limits[0].stroke_m = 0.5 * peak;
    o.identification.rms_m = 0.1 * o.limits[0].stroke_m;
    o.identification.n_samples = Some(60_000);
    let e = iterate(|d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d)), &target, &o).unwrap_err();
    let IterationError::Unreachable {
        channel,
        needed_m,
        stroke_m,
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(channel, "FL.pan");
    assert!((needed_m / stroke_m - 2.0).abs() < 0.05, "{e}");
    assert!(e.to_string().contains("FL.pan would need"), "{e}");
}

#[test]
fn a_correction_beyond_the_velocity_limit_is_scaled_and_reported() {
    let s = Specimen::corner(M, K, C);
    let road = road_drive(1, 30_000, 0.005, 9);
    let target = s.play(&road);
    let peak_v = road[0]
        .windows(2)
        .map(|w| ((w[1] - w[0]) / DT_S).abs())
        .fold(0.0, f64::max);
    let mut o = options(1, 1);
    o.limits[0].velocity_mps = 0.8 * peak_v;
    o.identification.rms_m = 0.0005;
    o.identification.n_samples = Some(60_000);
    o.max_iterations = 3;
    let r = iterate(|d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d)), &target, &o).unwrap();
    eprintln!("velocity-limited:\n{}", table(&r));
    let first = r.iterations[0]
        .scale
        .as_ref()
        .expect("the first drive is scaled");
    assert_eq!(first.limit, LimitKind::Velocity);
    assert_eq!(first.channel, "FL.pan");
    assert!(first.factor > 0.7 && first.factor < 0.85, "{first:?}");
    // The update is scaled only around the samples that need it (a raised-cosine gain of
    // 0.25 s half-width), so the rest of the record is replicated: one global factor of 0.8
    // left this target at ~20 % RMS error, unconverged.
    assert!(r.converged, "{}", table(&r));
    assert!(limit_violation(&r.drive, DT_S, &o.limits).is_none());
    let v = r.drive[0]
        .windows(2)
        .map(|w| ((w[1] - w[0]) / DT_S).abs())
        .fold(0.0, f64::max);
    assert!(v <= o.limits[0].velocity_mps, "{v}");
}

#[test]
fn limit_scale_solves_each_limit() {
    let lim = [DriveLimits {
        stroke_m: 1.0,
        velocity_mps: 10.0,
        acceleration_mps2: 1e9,
    }];
    let x = vec![vec![0.5, 0.5, 0.5]];
    // Stroke: 0.5 + s·1 ≤ 1 → s = 0.5.
    let (s, b) = limit_scale(&x, &[vec![1.0, 1.0, 1.0]], 1.0, &lim);
    assert!((s - 0.5).abs() < 1e-8 && b == Some((0, LimitKind::Stroke)));
    // Velocity: the update's difference is 40 per step: s = 10/40.
    let (s, b) = limit_scale(&x, &[vec![0.0, 0.04, 0.0]], 0.001, &lim);
    assert!(
        (s - 0.25).abs() < 1e-8 && b == Some((0, LimitKind::Velocity)),
        "{s}"
    );
    let (s, b) = limit_scale(&x, &[vec![0.0, 0.0, 0.0]], 1.0, &lim);
    assert!(s == 1.0 && b.is_none());
}

#[test]
fn bad_targets_are_typed_errors_that_name_the_problem() {
    let s = Specimen::corner(M, K, C);
    let play = |d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d));
    let o = options(1, 1);
    let mut t = s.play(&road_drive(1, 20_000, 0.005, 1));
    t[0][1234] = f64::NAN;
    let e = iterate(play, &t, &o).unwrap_err();
    assert!(
        matches!(&e, IterationError::NonFinite { channel, index: 1234, .. } if channel == "FL.spindle_az_mps2"),
        "{e}"
    );
    // Too short for one FRF segment (8192 samples at 1 kHz by default).
    let e = iterate(play, &[vec![1.0, 2.0, 0.0, 3.0]], &o).unwrap_err();
    assert!(
        matches!(
            e,
            IterationError::TooShort {
                got: 4,
                need: 8192,
                ..
            }
        ),
        "{e}"
    );
    // Empty.
    let e = iterate(play, &[Vec::<f64>::new()], &o).unwrap_err();
    assert!(matches!(e, IterationError::Empty { .. }), "{e}");
    // Two target channels, but the rig measures one.
    let t2 = vec![
        t[0].iter()
            .map(|v| if v.is_nan() { 0.0 } else { *v })
            .collect::<Vec<_>>();
        2
    ];
    let mut o2 = options(1, 2);
    o2.identification.n_samples = Some(20_000);
    let e = iterate(play, &t2, &o2).unwrap_err();
    assert!(
        matches!(&e, IterationError::BadResponse { problem, .. } if problem.contains("has 1 channels, expected 2")),
        "{e}"
    );
    // An initial drive with the wrong channel count.
    let mut o3 = options(1, 1);
    o3.initial_drive = Some(vec![vec![0.0; 20_000]; 2]);
    let e = iterate(play, &t2[..1], &o3).unwrap_err();
    assert!(
        matches!(
            e,
            IterationError::ChannelCount {
                got: 2,
                expected: 1,
                ..
            }
        ),
        "{e}"
    );
    // A rig that fails.
    let e = iterate(|_: &[Vec<f64>]| Err::<Channels, _>("E-stop"), &t2[..1], &o).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the rig failed playing the identification drive: E-stop"
    );
}

#[test]
fn a_response_that_does_not_respond_is_a_singular_frf_naming_the_band() {
    let s = Specimen::corner(M, K, C);
    let n = 30_000;
    let target_y = s.play(&road_drive(1, n, 0.005, 2));
    // Channel 2 is a sensor that measures only its own noise.
    let noise =
        |len: usize, seed: u64| random_drive(1, len, DT_S, (0.1, 200.0), 1.0, 0.0, seed).unwrap();
    let target = vec![target_y[0].clone(), noise(n, 77)[0].clone()];
    let mut o = options(1, 2);
    o.identification.n_samples = Some(60_000);
    o.response_names = vec!["FL.spindle_az_mps2".into(), "RR.body_az_mps2".into()];
    let mut seed = 100;
    let play = |d: &[Vec<f64>]| {
        seed += 1;
        let y = s.play(d);
        Ok::<_, NoErr>(vec![y[0].clone(), noise(d[0].len(), seed)[0].clone()])
    };
    let e = iterate(play, &target, &o).unwrap_err();
    let IterationError::Singular {
        channel,
        lo_hz,
        hi_hz,
        ..
    } = &e
    else {
        panic!("{e}");
    };
    assert_eq!(channel, "RR.body_az_mps2");
    assert!(*lo_hz < 5.0 && *hi_hz > 30.0, "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with("FRF singular: coherence below 0.5 from"),
        "{msg}"
    );
    assert!(
        msg.contains("raise the identification level or narrow the band"),
        "{msg}"
    );
}

/// A corner with a progressive spring (`k·d + k3·d³`) and an asymmetric damper (rebound
/// 1.4× bump), simulated by RK4 at 4 sub-steps per sample with the pan linear in between.
fn nonlinear_corner_play(drive: &[Vec<f64>]) -> Channels {
    const K3: f64 = 1e7;
    const C_BUMP: f64 = 1.5e3;
    const C_REBOUND: f64 = 2.1e3;
    let u = &drive[0];
    let n = u.len();
    let force = |z: f64, zd: f64, u: f64, v: f64| {
        let (d, dv) = (z - u, zd - v);
        let c = if dv > 0.0 { C_REBOUND } else { C_BUMP };
        -K * d - K3 * d * d * d - c * dv
    };
    let (mut z, mut zd) = (u[0], 0.0);
    let sub = 4;
    let h = DT_S / sub as f64;
    let vel = |i: usize| {
        let i = i.min(n - 2);
        (u[i + 1] - u[i]) / DT_S
    };
    let mut out = vec![0.0; n];
    for i in 0..n {
        let (v_prev, v) = (vel(i.saturating_sub(1)), vel(i));
        out[i] = 0.5 * (force(z, zd, u[i], v_prev) + force(z, zd, u[i], v)) / M;
        if i + 1 == n {
            break;
        }
        for s in 0..sub {
            let ua = |t: f64| u[i] + v * (s as f64 * h + t);
            let f = |t: f64, z: f64, zd: f64| (zd, force(z, zd, ua(t), v) / M);
            let k1 = f(0.0, z, zd);
            let k2 = f(0.5 * h, z + 0.5 * h * k1.0, zd + 0.5 * h * k1.1);
            let k3 = f(0.5 * h, z + 0.5 * h * k2.0, zd + 0.5 * h * k2.1);
            let k4 = f(h, z + h * k3.0, zd + h * k3.1);
            z += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            zd += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
    }
    vec![out]
}

/// How [`DEFAULT_GAIN`] was chosen: on the nonlinear corner, identified at 2 mm RMS and
/// iterated to a target at 8 mm RMS (the spring 36 % stiffer at 30 mm than at 0), count the
/// iterations to RMS error ≤ 5 % and damage ratio 0.9–1.1 for β = 0.5 … 1.0; run with
/// `--nocapture` for the table. The default must converge and be within one iteration of
/// the fastest gain. Measured (rms error/damage ratio per iteration): β = 0.5: 3 iterations
/// (0.256/2.27, 0.082/1.20, 0.041/1.04); 0.6: 3 (…, 0.034/1.01); 0.7: 3 (…, 0.106/1.05,
/// 0.029/0.99); 0.8: 3 (…, 0.038/0.99); 0.9: 4; 1.0: 5 (overshoot: the first drive, identified
/// at a lower level, misses the stiffened spring, and a full correction swings past).
#[test]
fn gain_choice_on_a_nonlinear_specimen() {
    let road = road_drive(1, 60_000, 0.008, 31);
    let target = nonlinear_corner_play(&road);
    let mut counts = Vec::new();
    for gain in [0.5, 0.6, 0.7, 0.8, 0.9, 1.0] {
        let mut o = options(1, 1);
        o.gain = gain;
        o.max_iterations = 10;
        // Acceleration per displacement falls as ω² towards 0 Hz, where the damper's
        // rectified force (incoherent with the drive) dominates: invert from 1 Hz only.
        o.inverse.band_hz = (0.5, 40.0);
        o.inverse.min_coherence = 0.1;
        let r = iterate(
            |d: &[Vec<f64>]| Ok::<_, NoErr>(nonlinear_corner_play(d)),
            &target,
            &o,
        )
        .unwrap();
        let errors: Vec<String> = r
            .iterations
            .iter()
            .map(|it| format!("{:.4}/{:.3}", it.rms_error[0], it.damage_ratio[0]))
            .collect();
        let count = if r.converged { r.iterations.len() } else { 11 };
        eprintln!("β = {gain}: {count} iterations; rms error/damage ratio {errors:?}");
        counts.push((gain, count));
    }
    let best = counts.iter().map(|c| c.1).min().unwrap();
    let default = counts.iter().find(|c| c.0 == DEFAULT_GAIN).unwrap().1;
    assert!(default <= 10 && default <= best + 1, "{counts:?}");
}

/// The size: 60 s at 1 kHz, 4 drives, 8 responses (four coupled corners and four
/// combinations of them). Run with `--ignored --nocapture` for the times.
#[test]
#[ignore = "timing, not a check"]
fn timing_of_identification_and_inversion_60_s_4_by_8() {
    use std::time::Instant;
    let n = 60_000;
    let ring = |d: f64, o: f64| {
        DMatrix::from_fn(4, 4, |r, c| {
            if r == c {
                d + 2.0 * o
            } else if (r + 1) % 4 == c || (c + 1) % 4 == r {
                -o
            } else {
                0.0
            }
        })
    };
    let diag = |d: f64| DMatrix::from_diagonal_element(4, 4, d);
    let s = Specimen::new(&[M; 4], ring(K, 10e3), ring(C, 500.0), diag(K), diag(C));
    let play8 = |d: &[Vec<f64>]| {
        let a = s.play(d);
        let mut y = a.clone();
        for j in 0..4 {
            y.push(
                a[j].iter()
                    .zip(&a[(j + 1) % 4])
                    .map(|(p, q)| p - 0.5 * q)
                    .collect(),
            );
        }
        y
    };
    let x = random_drive(4, n, DT_S, (0.5, 40.0), 0.002, 0.5, 1).unwrap();
    let y = play8(&x);
    let t = Instant::now();
    let frf = estimate_h1(&x, &y, DT_S, 8192).unwrap();
    let t_h1 = t.elapsed();
    let t = Instant::now();
    let mut io = InverseOptions::new((0.5, 40.0));
    io.min_coherence = 0.0;
    let inv = invert(&frf, &io, &[]).unwrap();
    let t_inv = t.elapsed();
    let t = Instant::now();
    let d = inv.apply(&y).unwrap();
    let t_apply = t.elapsed();
    assert_eq!((d.len(), d[0].len()), (4, n));
    eprintln!(
        "60 s, 4 in x 8 out at 1 kHz: H1 {:.3} s, inverse {:.3} s, apply {:.3} s",
        t_h1.as_secs_f64(),
        t_inv.as_secs_f64(),
        t_apply.as_secs_f64()
    );
}

#[test]
fn identify_alone_gives_the_frf_iterate_uses() {
    let s = Specimen::corner(M, K, C);
    let target = s.play(&road_drive(1, 20_000, 0.005, 4));
    let mut o = options(1, 1);
    o.identification.n_samples = Some(40_000);
    o.max_iterations = 1;
    let play = |d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d));
    let (frf, rec) = identify(play, 1, target[0].len(), &o).unwrap();
    let r = iterate(play, &target, &o).unwrap();
    // Deterministic: the same inputs give the same drive, bit for bit.
    let again = iterate(play, &target, &o).unwrap();
    assert!(
        r.drive[0]
            .iter()
            .zip(&again.drive[0])
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
    assert_eq!(frf, r.frf);
    assert_eq!(rec, r.identification);
    assert!(rec.scale.is_none());
    assert!((rec.rms_m[0] / 0.002 - 1.0).abs() < 1e-12);
    let summary = frf.summary();
    assert_eq!(summary.magnitude[0][0].len(), frf.freq_hz.len());
}

/// The quarter car: body (350 kg) on the suspension (25 kN/m, 1.8 kN·s/m) on the wheel
/// (40 kg) on the tire (250 kN/m, 50 N·s/m) on the pan; responses: body and spindle
/// vertical acceleration. Body mode at 1.2 Hz, wheel hop at 13 Hz.
fn quarter_car() -> (Specimen, [DMatrix<f64>; 5]) {
    let (ks, cs, kt, ct) = (K, C, 250e3, 50.0);
    let k = DMatrix::from_row_slice(2, 2, &[ks, -ks, -ks, ks + kt]);
    let c = DMatrix::from_row_slice(2, 2, &[cs, -cs, -cs, cs + ct]);
    let ku = DMatrix::from_row_slice(2, 1, &[0.0, kt]);
    let cu = DMatrix::from_row_slice(2, 1, &[0.0, ct]);
    let m = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[M, 40.0]));
    let s = Specimen::new(&[M, 40.0], k.clone(), c.clone(), ku.clone(), cu.clone());
    (s, [m, k, c, ku, cu])
}

/// `H(jω) = −ω²·(K − ω²M + jωC)⁻¹·(Ku + jωCu)`.
fn mdof_h(mats: &[DMatrix<f64>; 5], f_hz: f64) -> DMatrix<C64> {
    let w = 2.0 * PI * f_hz;
    let cx = |a: &DMatrix<f64>| a.map(|v| C64::new(v, 0.0));
    let [m, k, c, ku, cu] = mats;
    let j = C64::new(0.0, w);
    let z = cx(k) - cx(m) * C64::new(w * w, 0.0) + cx(c) * j;
    let rhs = cx(ku) + cx(cu) * j;
    z.lu().solve(&rhs).expect("regular off resonance") * C64::new(-w * w, 0.0)
}

#[test]
fn quarter_car_frf_and_convergence() {
    let (s, mats) = quarter_car();
    // 8 min of random drive in 33 s segments (df = 0.03 Hz, 28 averages): the body mode's
    // H near 1.1 Hz is the hard part (measured worst error: 1.9 % with 16 s segments and
    // 4 min, 2.8 % with 16 s and 8 min, 0.9 % with 33 s and 8 min): the leakage bias
    // falls with the segment length, not with more averages.
    let x = random_drive(1, 480_000, DT_S, (0.5, 40.0), 0.002, 0.5, 8).unwrap();
    let y = s.play(&x);
    let frf = estimate_h1(&x, &y, DT_S, 32768).unwrap();
    let mut worst = [(0.0f64, 0.0); 2];
    for (k, &f) in frf.freq_hz.iter().enumerate() {
        if !(1.0..=35.0).contains(&f) {
            continue;
        }
        let h = mdof_h(&mats, f);
        for o in 0..2 {
            let e = (frf.h[k][(o, 0)] - h[(o, 0)]).norm() / h[(o, 0)].norm();
            if e > worst[o].0 {
                worst[o] = (e, f);
            }
        }
    }
    eprintln!(
        "quarter car FRF 1–35 Hz: worst complex error body {:?}, spindle {:?}",
        worst[0], worst[1]
    );
    assert!(worst.iter().all(|w| w.0 < 0.02), "{worst:?}");
    // Iterate both responses (body and spindle) from the one pan: a 1-in, 2-out least-squares
    // inverse; the targets come from one drive, so they are consistent and reachable.
    let road = road_drive(1, 60_000, 0.005, 13);
    let target = s.play(&road);
    let mut o = options(1, 2);
    o.response_names = vec!["FL.body_az_mps2".into(), "FL.spindle_az_mps2".into()];
    let r = iterate(|d: &[Vec<f64>]| Ok::<_, NoErr>(s.play(d)), &target, &o).unwrap();
    eprintln!("quarter car:\n{}", table(&r));
    assert!(r.converged && r.iterations.len() <= 3, "{}", table(&r));
}

#[test]
fn an_initial_drive_is_scaled_into_the_limit_that_binds() {
    // x = A·sin(2π f t): peaks A, A·ω, A·ω² (to O((ω dt)²) by differences).
    let (amp, f) = (0.01, 5.0);
    let w = 2.0 * PI * f;
    let x: Vec<f64> = (0..2000)
        .map(|k| amp * (w * k as f64 * DT_S).sin())
        .collect();
    let lim = |stroke_m, velocity_mps, acceleration_mps2| DriveLimits {
        stroke_m,
        velocity_mps,
        acceleration_mps2,
    };
    let d = [x];
    assert_eq!(scale_into_limits(&d, DT_S, &[lim(1.0, 10.0, 100.0)]), 1.0);
    // Acceleration binds: A ω² = 9.87 m/s² against 5.
    let s = scale_into_limits(&d, DT_S, &[lim(1.0, 10.0, 5.0)]);
    assert!((s - 0.999 * 5.0 / (amp * w * w)).abs() < 1e-3 * s, "{s}");
    // Stroke binds.
    let s = scale_into_limits(&d, DT_S, &[lim(0.004, 10.0, 100.0)]);
    assert!((s - 0.999 * 0.4).abs() < 1e-6, "{s}");
}

#[test]
fn what_lies_outside_the_band_is_reported_as_a_share_of_rms() {
    // Equal sines at 10 Hz (in the 2-50 Hz band) and 200 Hz (out of it): half the
    // variance outside, 1/√2 of the RMS (the fades shave a little of the in-band part).
    let x: Vec<f64> = (0..20_000)
        .map(|k| {
            let t = k as f64 * DT_S;
            0.3 + (2.0 * PI * 10.0 * t).sin() + (2.0 * PI * 200.0 * t).sin()
        })
        .collect();
    let bl = band_limited(&x, DT_S, (2.0, 50.0));
    let share = rms_outside_band(&x, &bl);
    assert!((share - 0.5f64.sqrt()).abs() < 0.02, "{share}");
    // An initial drive about neutral keeps its offset from neutral as its mean.
    let drive = vec![x.iter().map(|v| v + 0.1).collect::<Vec<f64>>()];
    let rel = initial_drive_in_band(&drive, &[0.1], DT_S, (2.0, 50.0));
    let mean = rel[0].iter().sum::<f64>() / rel[0].len() as f64;
    let want = bl.iter().sum::<f64>() / bl.len() as f64 + 0.3;
    assert!((mean - want).abs() < 1e-9, "{mean} vs {want}");
}
