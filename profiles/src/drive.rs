//! Four-poster rig drive files from a road: the wheel-pan displacements `FL FR RL RR` a
//! vehicle would see driving the road at constant speed.
//!
//! Steps, in order:
//! 1. Tracks: the left wheels run on `v = +track/2`, the right on `v = −track/2`
//!    (OpenCRG: v positive to the left), sampled along u at the road's spacing.
//! 2. Optional tire envelope: the tandem elliptical cam effective road of `rt-core`
//!    ([`rt_core::contact::envelope::TandemCam`], the same code the real-time tire uses).
//! 3. Time: the front axle starts at `u0 + wheelbase`, so the rear wheels start on the road;
//!    the rear tracks are the front tracks delayed by `wheelbase / speed`.
//! 4. Anti-aliasing and resampling: the spatial profile is low-passed (zero phase, FFT, a
//!    raised-cosine edge from 0.8 to 1.0 of the rig's Nyquist expressed in cycles/m,
//!    `rate / (2·speed)`) when the rig samples more coarsely than the road, then
//!    interpolated linearly at the wheel positions of each rig sample.
//! 5. Centring: the common mean of the four channels is removed (the rig works around
//!    mid-stroke; one mean for all four keeps the road's geometry between axles).
//! 6. Optional high-pass (zero phase, FFT, raised-cosine edge from 0.5 to 1.0 of the corner)
//!    to remove long waves that exceed the actuators' stroke; with `fit_stroke` the lowest
//!    corner that keeps the stroke is searched (log bisection).
//! 7. Cosine taper in and out (`0.5·(1 − cos(π·t/T))`), so the rig starts and ends at rest.
//! 8. Limits: peak displacement (vs. the actuator's travel either side of neutral),
//!    velocity and acceleration (central differences) of every channel are reported, with
//!    the limits they violate and the worst sample of each (value, index, time).

use crate::surface::Surface;
use realfft::RealFftPlanner;
use rt_core::contact::envelope::{CamParams, TandemCam};

/// Channel names in file order.
pub const CHANNELS: [&str; 4] = ["FL", "FR", "RL", "RR"];

/// Actuator limits of one rig channel, as the rig TOML states them (`stroke_m`,
/// `max_velocity_mps`, `max_acceleration_mps2` of an `[[actuator]]`). There is no default
/// here on purpose: the one set of default limits is the default rig's
/// (`rigs/road-4poster.toml`, embedded in `rig-io`), which `vpg road drive` and the rig
/// both use.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigLimits {
    /// Allowed travel either side of neutral (m): displacement must stay within ±travel.
    pub travel_m: f64,
    pub velocity_mps: f64,
    pub acceleration_mps2: f64,
}

/// Tire envelope option: free radius and contact half-length (m).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Envelope {
    pub radius_m: f64,
    pub contact_half_length_m: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DriveParams {
    pub speed_mps: f64,
    pub wheelbase_m: f64,
    pub track_m: f64,
    pub rate_hz: f64,
    pub taper_s: f64,
    pub highpass_hz: Option<f64>,
    /// When the stroke is exceeded, raise the high-pass corner until it is not.
    pub fit_stroke: bool,
    pub envelope: Option<Envelope>,
    /// Limits per channel, in [`CHANNELS`] order.
    pub limits: [RigLimits; 4],
}

/// Peak values of one channel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Peaks {
    pub displacement_m: f64,
    pub velocity_mps: f64,
    pub acceleration_mps2: f64,
}

/// A violated limit, with the worst sample of the channel for it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Violation {
    pub channel: String,
    /// `displacement` (m), `velocity` (m/s) or `acceleration` (m/s²).
    pub quantity: String,
    /// |value| of the worst sample.
    pub peak: f64,
    pub limit: f64,
    /// The worst sample's signed value, index and time (s).
    pub value: f64,
    pub sample: usize,
    pub time_s: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let unit = match self.quantity.as_str() {
            "displacement" => "m",
            "velocity" => "m/s",
            _ => "m/s²",
        };
        write!(
            f,
            "{} {} {:+.4} {unit} at t = {:.3} s (sample {}), limit ±{:.4} {unit}",
            self.channel, self.quantity, self.value, self.time_s, self.sample, self.limit
        )
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DriveFile {
    pub dt_s: f64,
    /// FL, FR, RL, RR wheel-pan displacement (m).
    pub channels: [Vec<f64>; 4],
    pub peaks: [Peaks; 4],
    pub violations: Vec<Violation>,
    /// The high-pass corner applied (given, or found by `fit_stroke`), Hz.
    pub highpass_hz: Option<f64>,
}

impl DriveFile {
    /// Samples per channel.
    pub fn samples(&self) -> usize {
        self.channels[0].len()
    }

    /// The violations as a file written despite them carries them in its header, one line
    /// each, for whoever loads it on a rig.
    pub fn violation_flags(&self) -> Vec<String> {
        self.violations.iter().map(|v| v.to_string()).collect()
    }

    /// The CSV drive file: `#` lines naming any violations (the note says the file was
    /// written with vpg's `--allow-violations`, the only way to get one), then the header
    /// `t_s,FL,FR,RL,RR` and one row per sample (s, m; 6 and 9 decimals).
    pub fn to_csv(&self) -> String {
        use std::fmt::Write;
        let flags = self.violation_flags();
        let mut s = String::with_capacity(self.samples() * 64);
        if !flags.is_empty() {
            let _ = writeln!(
                s,
                "# DRIVE LIMITS VIOLATED: {} violation(s), written with --allow-violations",
                flags.len()
            );
            for f in &flags {
                let _ = writeln!(s, "# violation: {f}");
            }
        }
        s.push_str("t_s,FL,FR,RL,RR\n");
        for i in 0..self.samples() {
            let _ = writeln!(
                s,
                "{:.6},{:.9},{:.9},{:.9},{:.9}",
                i as f64 * self.dt_s,
                self.channels[0][i],
                self.channels[1][i],
                self.channels[2][i],
                self.channels[3][i]
            );
        }
        s
    }

    /// The RPC III drive file (time type `DRIVE`, channels in [`CHANNELS`] order, metres),
    /// with any violations as header records `DRIVE_LIMIT_VIOLATIONS` (the count) and
    /// `DRIVE_LIMIT_VIOLATION_n`.
    pub fn to_rpc3(
        &self,
        data_type: crate::rpc3::DataType,
    ) -> Result<Vec<u8>, crate::rpc3::Rpc3Error> {
        use crate::rpc3;
        let th = rpc3::TimeHistory {
            dt_s: self.dt_s,
            time_type: "DRIVE".into(),
            names: CHANNELS.iter().map(|c| c.to_string()).collect(),
            units: vec!["m".into(); 4],
            data: self.channels.to_vec(),
        };
        let flags = self.violation_flags();
        let mut extra = Vec::new();
        if !flags.is_empty() {
            extra.push((
                "DRIVE_LIMIT_VIOLATIONS".to_string(),
                flags.len().to_string(),
            ));
            for (i, f) in flags.iter().enumerate() {
                // Header values are ASCII (readers decode them as Latin-1); a record's
                // value holds 96 bytes, the text is at most ~90.
                let f: String = f.replace('±', "+/-").replace('²', "^2");
                let f: String = f.chars().filter(|c| c.is_ascii()).take(96).collect();
                extra.push((format!("DRIVE_LIMIT_VIOLATION_{}", i + 1), f));
            }
        }
        rpc3::write_with_records(&th, data_type, &extra)
    }
}

/// Why a drive file cannot be built from a road.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DriveError {
    /// A parameter (`speed`, `FL travel`, …) out of range.
    #[error("{name} must be finite and > 0, got {value}")]
    NotPositive { name: String, value: f64 },
    #[error("taper must be finite and >= 0, got {taper_s}")]
    Taper { taper_s: f64 },
    #[error("the road ({road_m:.3} m) must be longer than the wheelbase ({wheelbase_m} m)")]
    RoadTooShort { road_m: f64, wheelbase_m: f64 },
    #[error("drive file of {samples} samples is out of range")]
    Samples { samples: usize },
    #[error("{side} track has no height at u = {u_m:.3} m (missing data)")]
    MissingHeight { side: &'static str, u_m: f64 },
    /// The tire envelope cannot be built or applied (its message names the cam).
    #[error(transparent)]
    Envelope(#[from] rt_core::contact::envelope::EnvelopeError),
}

fn positive(name: &str, value: f64) -> Result<(), DriveError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DriveError::NotPositive {
            name: name.into(),
            value,
        })
    }
}

/// Builds the drive file of `surface` for `p`.
pub fn drive(surface: &Surface, p: &DriveParams) -> Result<DriveFile, DriveError> {
    positive("speed", p.speed_mps)?;
    positive("wheelbase", p.wheelbase_m)?;
    positive("track", p.track_m)?;
    positive("rate", p.rate_hz)?;
    for (c, l) in CHANNELS.iter().zip(&p.limits) {
        positive(&format!("{c} travel"), l.travel_m)?;
        positive(&format!("{c} velocity limit"), l.velocity_mps)?;
        positive(&format!("{c} acceleration limit"), l.acceleration_mps2)?;
    }
    if !(p.taper_s.is_finite() && p.taper_s >= 0.0) {
        return Err(DriveError::Taper { taper_s: p.taper_s });
    }
    if let Some(h) = p.highpass_hz {
        positive("high-pass frequency", h)?;
    }
    let du = surface.du_m;
    let road_len = surface.u_end_m() - surface.u0_m;
    if road_len <= p.wheelbase_m {
        return Err(DriveError::RoadTooShort {
            road_m: road_len,
            wheelbase_m: p.wheelbase_m,
        });
    }
    let duration = (road_len - p.wheelbase_m) / p.speed_mps;
    let dt = 1.0 / p.rate_hz;
    let n_t = (duration / dt).floor() as usize + 1;
    if !(2..=200_000_000).contains(&n_t) {
        return Err(DriveError::Samples { samples: n_t });
    }
    let (v_left, v_right) = (0.5 * p.track_m, -0.5 * p.track_m);
    let track = |v: f64| -> Vec<f64> {
        (0..surface.nu)
            .map(|iu| surface.height_m(surface.u0_m + iu as f64 * du, v))
            .collect()
    };
    let mut left = track(v_left);
    let mut right = track(v_right);
    for (name, t) in [("left", &left), ("right", &right)] {
        if let Some(i) = t.iter().position(|z| !z.is_finite()) {
            return Err(DriveError::MissingHeight {
                side: name,
                u_m: surface.u0_m + i as f64 * du,
            });
        }
    }
    if let Some(e) = p.envelope {
        let cam = TandemCam::new(CamParams::for_tire(e.radius_m, e.contact_half_length_m), du)?;
        for t in [&mut left, &mut right] {
            let mut h = vec![0.0; t.len()];
            let mut s = vec![0.0; t.len()];
            cam.filter_profile(t, &mut h, &mut s)?;
            *t = h;
        }
    }
    // Anti-aliasing: the rig's Nyquist in cycles/m.
    let n_nyq_rig = p.rate_hz / (2.0 * p.speed_mps);
    let n_nyq_road = 1.0 / (2.0 * du);
    if n_nyq_rig < n_nyq_road {
        for t in [&mut left, &mut right] {
            fft_filter(t, du, |n| lowpass_gain(n, n_nyq_rig));
        }
    }
    let at = |t: &[f64], u: f64| -> f64 {
        let s = ((u - surface.u0_m) / du).clamp(0.0, (t.len() - 1) as f64);
        let i = (s.floor() as usize).min(t.len() - 2);
        let f = s - i as f64;
        t[i] + f * (t[i + 1] - t[i])
    };
    let mut ch: [Vec<f64>; 4] = Default::default();
    for k in 0..n_t {
        let u_front = surface.u0_m + p.wheelbase_m + k as f64 * dt * p.speed_mps;
        let u_rear = u_front - p.wheelbase_m;
        ch[0].push(at(&left, u_front));
        ch[1].push(at(&right, u_front));
        ch[2].push(at(&left, u_rear));
        ch[3].push(at(&right, u_rear));
    }
    let mean = ch.iter().map(|c| c.iter().sum::<f64>()).sum::<f64>() / (4 * n_t) as f64;
    for c in &mut ch {
        c.iter_mut().for_each(|x| *x -= mean);
    }
    let finish = |fc: Option<f64>| -> ([Vec<f64>; 4], [Worst; 4]) {
        let mut ch = ch.clone();
        if let Some(fc) = fc {
            for c in &mut ch {
                fft_filter(c, dt, |f| highpass_gain(f, fc));
            }
        }
        let n_taper = ((p.taper_s / dt).round() as usize).min(n_t / 2);
        for c in &mut ch {
            for i in 0..n_taper {
                let w = 0.5 * (1.0 - libm::cos(std::f64::consts::PI * i as f64 / n_taper as f64));
                c[i] *= w;
                c[n_t - 1 - i] *= w;
            }
        }
        let pk = [0, 1, 2, 3].map(|i| worst(&ch[i], dt));
        (ch, pk)
    };
    let fits = |pk: &[Worst; 4]| {
        pk.iter()
            .zip(&p.limits)
            .all(|(k, l)| k[0].0.abs() <= l.travel_m)
    };
    let (mut ch, mut worst_samples) = finish(p.highpass_hz);
    let mut highpass_hz = p.highpass_hz;
    if p.fit_stroke && !fits(&worst_samples) {
        // The lowest corner (log bisection, 1 % resolution) that keeps the stroke.
        let (mut lo, mut hi) = (highpass_hz.unwrap_or(0.01), 0.25 * p.rate_hz);
        let (hc, hp) = finish(Some(hi));
        if fits(&hp) {
            let mut best = (hi, hc, hp);
            while hi / lo > 1.01 {
                let mid = (lo * hi).sqrt();
                let (mc, mp) = finish(Some(mid));
                if fits(&mp) {
                    hi = mid;
                    best = (mid, mc, mp);
                } else {
                    lo = mid;
                }
            }
            highpass_hz = Some(best.0);
            ch = best.1;
            worst_samples = best.2;
        }
    }
    let mut violations = Vec::new();
    for (i, (w, l)) in worst_samples.iter().zip(&p.limits).enumerate() {
        for (q, (value, k), limit) in [
            ("displacement", w[0], l.travel_m),
            ("velocity", w[1], l.velocity_mps),
            ("acceleration", w[2], l.acceleration_mps2),
        ] {
            if value.abs() > limit {
                violations.push(Violation {
                    channel: CHANNELS[i].to_string(),
                    quantity: q.into(),
                    peak: value.abs(),
                    limit,
                    value,
                    sample: k,
                    time_s: k as f64 * dt,
                });
            }
        }
    }
    let peaks = worst_samples.map(|w| Peaks {
        displacement_m: w[0].0.abs(),
        velocity_mps: w[1].0.abs(),
        acceleration_mps2: w[2].0.abs(),
    });
    Ok(DriveFile {
        dt_s: dt,
        channels: ch,
        peaks,
        violations,
        highpass_hz,
    })
}

/// The worst (largest |value|) sample of displacement, velocity and acceleration (central
/// differences) of a channel: (signed value, sample index).
type Worst = [(f64, usize); 3];

fn worst(x: &[f64], dt: f64) -> Worst {
    let mut w: Worst = [(0.0, 0); 3];
    let mut keep = |q: usize, v: f64, i: usize| {
        // A NaN must never hide: it is the worst sample there is.
        if !w[q].0.is_nan() && (v.is_nan() || v.abs() > w[q].0.abs()) {
            w[q] = (v, i);
        }
    };
    for i in 0..x.len() {
        keep(0, x[i], i);
        if i > 0 && i + 1 < x.len() {
            keep(1, (x[i + 1] - x[i - 1]) / (2.0 * dt), i);
            keep(2, (x[i + 1] - 2.0 * x[i] + x[i - 1]) / (dt * dt), i);
        }
    }
    w
}

/// Raised-cosine low-pass: 1 below 0.8·fc, 0 above fc.
fn lowpass_gain(f: f64, fc: f64) -> f64 {
    let a = 0.8 * fc;
    if f <= a {
        1.0
    } else if f >= fc {
        0.0
    } else {
        0.5 * (1.0 + libm::cos(std::f64::consts::PI * (f - a) / (fc - a)))
    }
}

/// Raised-cosine high-pass: 0 below fc/2, 1 above fc.
fn highpass_gain(f: f64, fc: f64) -> f64 {
    let a = 0.5 * fc;
    if f <= a {
        0.0
    } else if f >= fc {
        1.0
    } else {
        0.5 * (1.0 - libm::cos(std::f64::consts::PI * (f - a) / (fc - a)))
    }
}

/// Zero-phase filter of `x` (spacing `d`) by a real gain over frequency (1/unit of d).
/// The record is mirrored (even extension) so the ends do not wrap into each other.
fn fft_filter(x: &mut [f64], d: f64, gain: impl Fn(f64) -> f64) {
    let n = x.len();
    if n < 4 {
        return;
    }
    let m = crate::moving_average::fft_size(2 * n);
    let mut buf = vec![0.0; m];
    buf[..n].copy_from_slice(x);
    for i in n..m {
        // Mirror, then hold the first value in any remaining pad.
        buf[i] = if i < 2 * n { x[2 * n - 1 - i] } else { x[0] };
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(m);
    let inv = planner.plan_fft_inverse(m);
    let mut spec = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec).expect("plan sizes");
    for (k, s) in spec.iter_mut().enumerate() {
        *s *= gain(k as f64 / (m as f64 * d));
    }
    spec[0].im = 0.0;
    if m.is_multiple_of(2) {
        spec[m / 2].im = 0.0;
    }
    let mut out = inv.make_output_vec();
    inv.process(&mut spec, &mut out).expect("plan sizes");
    for i in 0..n {
        x[i] = out[i] / m as f64;
    }
}

/// Why a drive file cannot be read; the message names the file.
#[derive(Debug, thiserror::Error)]
pub enum DriveReadError {
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// RPC III that does not parse.
    #[error("{}: RPC III: {source}", path.display())]
    Rpc3 {
        path: std::path::PathBuf,
        #[source]
        source: crate::rpc3::Rpc3Error,
    },
    /// A CSV drive that does not parse (`why` names the line).
    #[error("{}: {why}", path.display())]
    Csv {
        path: std::path::PathBuf,
        why: String,
    },
}

/// Reads a drive file as a time history: CSV (`.csv`, as [`DriveFile::to_csv`] writes it)
/// or RPC III (any other extension: `.rsp`, `.rpc`, `.drv`).
pub fn read_file(path: &std::path::Path) -> Result<crate::rpc3::TimeHistory, DriveReadError> {
    let bytes = std::fs::read(path).map_err(|source| DriveReadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if ext == "csv" {
        read_csv(&bytes).map_err(|why| DriveReadError::Csv {
            path: path.to_path_buf(),
            why,
        })
    } else {
        crate::rpc3::read(&bytes).map_err(|source| DriveReadError::Rpc3 {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// A CSV drive: `#` comment lines, a header `t_s,NAME,...`, equally spaced rows. The error
/// says which line is wrong and why.
pub fn read_csv(bytes: &[u8]) -> Result<crate::rpc3::TimeHistory, String> {
    let text = std::str::from_utf8(bytes).map_err(|_| "not UTF-8 text".to_string())?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, head) = lines.next().ok_or("no header line")?;
    let names: Vec<String> = head.split(',').map(|s| s.trim().to_string()).collect();
    if names.len() < 2 || names[0] != "t_s" {
        return Err(format!(
            "header {head:?}: expected t_s followed by one column per channel"
        ));
    }
    let n = names.len() - 1;
    let mut t = Vec::new();
    let mut data = vec![Vec::new(); n];
    for (i, l) in lines {
        let v: Vec<&str> = l.split(',').collect();
        if v.len() != n + 1 {
            return Err(format!(
                "line {}: {} values, expected {}",
                i + 1,
                v.len(),
                n + 1
            ));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("line {}: {s:?} is not a finite number", i + 1))
        };
        t.push(num(v[0])?);
        for c in 0..n {
            data[c].push(num(v[c + 1])?);
        }
    }
    if t.len() < 2 {
        return Err("fewer than two samples".into());
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    if dt.is_nan()
        || dt <= 0.0
        || t.windows(2)
            .any(|w| ((w[1] - w[0]) - dt).abs() > 1e-3 * dt + 1e-9)
    {
        return Err("t_s is not equally spaced and ascending".into());
    }
    Ok(crate::rpc3::TimeHistory {
        dt_s: dt,
        time_type: "DRIVE".into(),
        names: names[1..].to_vec(),
        units: vec!["m".into(); n],
        data,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacle::{self, Obstacle};

    fn params() -> DriveParams {
        DriveParams {
            speed_mps: 10.0,
            wheelbase_m: 2.7,
            track_m: 1.5,
            rate_hz: 500.0,
            taper_s: 0.0,
            highpass_hz: None,
            fit_stroke: false,
            envelope: None,
            // A road-simulator class rig, well beyond these events (the tests below set
            // their own limits where they test them).
            limits: [RigLimits {
                travel_m: 0.125,
                velocity_mps: 2.5,
                acceleration_mps2: 250.0,
            }; 4],
        }
    }

    /// The CSV layout is what rigs and scripts read: pinned to the byte.
    #[test]
    fn csv_drive_files_are_written_as_before() {
        let peaks = Peaks {
            displacement_m: 0.0,
            velocity_mps: 0.0,
            acceleration_mps2: 0.0,
        };
        let mut d = DriveFile {
            dt_s: 0.5,
            channels: [
                vec![0.0, 0.001],
                vec![0.0, -0.002],
                vec![0.0, 1.0 / 3.0],
                vec![0.0, 0.0],
            ],
            peaks: [peaks; 4],
            violations: vec![],
            highpass_hz: None,
        };
        assert_eq!(
            d.to_csv(),
            "t_s,FL,FR,RL,RR\n0.000000,0.000000000,0.000000000,0.000000000,0.000000000\n\
             0.500000,0.001000000,-0.002000000,0.333333333,0.000000000\n"
        );
        d.violations.push(Violation {
            channel: "RL".into(),
            quantity: "displacement".into(),
            peak: 1.0 / 3.0,
            limit: 0.1,
            value: 1.0 / 3.0,
            sample: 1,
            time_s: 0.5,
        });
        assert!(d.to_csv().starts_with(
            "# DRIVE LIMITS VIOLATED: 1 violation(s), written with --allow-violations\n\
             # violation: RL displacement +0.3333 m at t = 0.500 s (sample 1), limit ±0.1000 m\n\
             t_s,FL,FR,RL,RR\n"
        ));
    }

    #[test]
    fn bad_parameters_are_refused_saying_which() {
        let s = obstacle::generate(&Obstacle::CLEAT, 30.0, 2.0, 0.01, 0.5).unwrap();
        let mut p = params();
        p.limits[2].travel_m = f64::NAN;
        let e = drive(&s, &p).unwrap_err();
        assert!(matches!(&e, DriveError::NotPositive { name, .. } if name == "RL travel"));
        assert_eq!(e.to_string(), "RL travel must be finite and > 0, got NaN");
        let p = DriveParams {
            wheelbase_m: 40.0,
            ..params()
        };
        assert!(matches!(
            drive(&s, &p),
            Err(DriveError::RoadTooShort { wheelbase_m, .. }) if wheelbase_m == 40.0
        ));
    }

    #[test]
    fn rear_is_front_delayed_by_wheelbase_over_speed() {
        let s = obstacle::generate(&Obstacle::CLEAT, 30.0, 2.0, 0.01, 0.5).unwrap();
        let p = params();
        let d = drive(&s, &p).unwrap();
        let argmax = |c: &[f64]| (0..c.len()).max_by(|&a, &b| c[a].total_cmp(&c[b])).unwrap();
        let f = argmax(&d.channels[0]);
        let r = argmax(&d.channels[2]);
        let delay_s = (r - f) as f64 * d.dt_s;
        assert!((delay_s - 2.7 / 10.0).abs() <= d.dt_s, "{delay_s}");
        // Front hits the cleat at u = 10 m: t = (10 − 2.7)/10 s.
        assert!(((f as f64 * d.dt_s) - 0.73).abs() < 0.01);
        // Left and right identical on a cleat across the road.
        assert_eq!(d.channels[0], d.channels[1]);
        // Duration: (30 − 2.7)/10 s at 500 Hz.
        assert_eq!(
            d.channels[0].len(),
            (27.3f64 / 10.0 * 500.0).floor() as usize + 1
        );
    }

    #[test]
    fn washboard_out_of_phase_reaches_left_and_right_tracks_shifted() {
        let w = Obstacle::Washboard {
            amplitude_m: 0.01,
            wavelength_m: 2.0,
            out_of_phase: true,
            phase_shift_rad: std::f64::consts::FRAC_PI_2,
        };
        let s = obstacle::generate(&w, 40.0, 2.0, 0.01, 0.1).unwrap();
        let d = drive(
            &s,
            &DriveParams {
                taper_s: 0.5,
                ..params()
            },
        )
        .unwrap();
        // 5 Hz at 10 m/s; the left leads by a quarter period; taper brings both ends to 0.
        let (l, r) = (&d.channels[0], &d.channels[1]);
        let dot: f64 = l.iter().zip(r).map(|(a, b)| a * b).sum();
        let ll: f64 = l.iter().map(|a| a * a).sum();
        assert!((dot / ll).abs() < 0.05, "{}", dot / ll);
        assert_eq!(l[0], 0.0);
        assert!(l.last().unwrap().abs() < 1e-12);
        // Peak velocity of A·sin(2π·5t): 2π·5·A.
        let pk = d.peaks[0];
        assert!((pk.velocity_mps / (2.0 * std::f64::consts::PI * 5.0 * 0.01) - 1.0).abs() < 0.02);
    }

    #[test]
    fn limits_high_pass_and_anti_aliasing() {
        // A 90 mm curb at 20 m/s violates acceleration; the stroke limit of 50 mm is violated
        // by the step itself, and a high-pass brings the end back to zero.
        let s = obstacle::generate(&Obstacle::CURB, 30.0, 2.0, 0.01, 0.5).unwrap();
        let mut p = DriveParams {
            speed_mps: 20.0,
            ..params()
        };
        for l in &mut p.limits {
            l.travel_m = 0.025;
        }
        let d = drive(&s, &p).unwrap();
        assert!(d.violations.iter().any(|v| v.quantity == "displacement"));
        assert!(d.violations.iter().any(|v| v.quantity == "acceleration"));
        // Each violation names its worst sample: the value there, its time and index.
        for v in &d.violations {
            let c = CHANNELS.iter().position(|c| *c == v.channel).unwrap();
            let x = &d.channels[c];
            let k = v.sample;
            let at = match v.quantity.as_str() {
                "displacement" => x[k],
                "velocity" => (x[k + 1] - x[k - 1]) / (2.0 * d.dt_s),
                _ => (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (d.dt_s * d.dt_s),
            };
            assert_eq!(at, v.value, "{v}");
            assert!(v.peak > v.limit && (v.time_s - k as f64 * d.dt_s).abs() < 1e-12);
        }
        // The curb is 90 mm: the worst displacement is the step less the common mean.
        let disp = d
            .violations
            .iter()
            .find(|v| v.channel == "FL" && v.quantity == "displacement")
            .unwrap();
        assert!(disp.peak > 0.025 && disp.peak < 0.09, "{disp}");
        let hp = drive(
            &s,
            &DriveParams {
                highpass_hz: Some(1.0),
                taper_s: 0.1,
                ..p
            },
        )
        .unwrap();
        assert!(hp.peaks[0].displacement_m < d.peaks[0].displacement_m);
        // Anti-aliasing: a 1 cm-wavelength-scale road (washboard λ = 4 cm) at 20 m/s is 500 Hz,
        // above the 100 Hz rig's Nyquist: it must vanish, not alias.
        let w = Obstacle::Washboard {
            amplitude_m: 0.01,
            wavelength_m: 0.04,
            out_of_phase: false,
            phase_shift_rad: 0.0,
        };
        let s = obstacle::generate(&w, 100.0, 2.0, 0.01, 0.5).unwrap();
        let d = drive(
            &s,
            &DriveParams {
                rate_hz: 100.0,
                speed_mps: 20.0,
                ..params()
            },
        )
        .unwrap();
        // Away from the record's ends (where the road starts abruptly) nothing is left.
        let c = &d.channels[0];
        let mid = c[50..c.len() - 50]
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(mid < 1e-4, "{mid}");
        assert!(
            drive(
                &s,
                &DriveParams {
                    wheelbase_m: 140.0,
                    ..params()
                }
            )
            .is_err()
        );
        assert!(
            drive(
                &s,
                &DriveParams {
                    speed_mps: -1.0,
                    ..params()
                }
            )
            .is_err()
        );
    }

    #[test]
    fn envelope_smooths_a_cleat() {
        let s = obstacle::generate(&Obstacle::CLEAT, 30.0, 2.0, 0.01, 0.5).unwrap();
        let p = DriveParams {
            envelope: Some(Envelope {
                radius_m: 0.3,
                contact_half_length_m: 0.08,
            }),
            ..params()
        };
        let raw = drive(&s, &params()).unwrap();
        let env = drive(&s, &p).unwrap();
        // The tire swallows a 5 cm cleat: a longer, gentler event, never above the cleat.
        let width = |c: &[f64]| c.iter().filter(|x| **x > 0.002).count();
        assert!(width(&env.channels[0]) > width(&raw.channels[0]));
        assert!(env.peaks[0].acceleration_mps2 < raw.peaks[0].acceleration_mps2);
        assert!(env.peaks[0].displacement_m <= raw.peaks[0].displacement_m + 1e-9);
    }

    #[test]
    fn csv_drives_read_back_as_written() {
        let s = obstacle::generate(&Obstacle::CLEAT, 30.0, 2.0, 0.01, 0.5).unwrap();
        let d = drive(&s, &params()).unwrap();
        let th = read_csv(d.to_csv().as_bytes()).unwrap();
        assert_eq!(th.names, CHANNELS);
        assert_eq!(th.time_type, "DRIVE");
        // t_s is written to 1 µs, so dt comes back to that over the record.
        assert!(
            (th.dt_s - d.dt_s).abs() < 1e-6 / d.samples() as f64 + 1e-12,
            "{}",
            th.dt_s
        );
        for (got, want) in th.data.iter().zip(&d.channels) {
            assert_eq!(got.len(), want.len());
            // 9 decimals written: 0.5 nm.
            let worst = got
                .iter()
                .zip(want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst <= 5e-10 + 1e-15, "{worst}");
        }
        // Through a file, by extension; errors name the file and the line.
        let dir = std::env::temp_dir().join(format!("profiles-drive-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.csv");
        std::fs::write(&bad, "# c\nt_s,FL\n0,0\n0.001,x\n").unwrap();
        let e = read_file(&bad).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: line 4: \"x\" is not a finite number", bad.display())
        );
        let uneven = b"t_s,FL\n0,0\n0.001,0\n0.003,0\n";
        assert_eq!(
            read_csv(uneven).unwrap_err(),
            "t_s is not equally spaced and ascending"
        );
        let rsp = dir.join("d.rsp");
        std::fs::write(
            &rsp,
            d.to_rpc3(crate::rpc3::DataType::FloatingPoint).unwrap(),
        )
        .unwrap();
        assert_eq!(read_file(&rsp).unwrap().names, CHANNELS);
        std::fs::write(&rsp, b"not rpc").unwrap();
        assert!(matches!(read_file(&rsp), Err(DriveReadError::Rpc3 { .. })));
        let missing = dir.join("missing.rsp");
        assert!(matches!(
            read_file(&missing),
            Err(DriveReadError::Read { .. })
        ));
    }
}
