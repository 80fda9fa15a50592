//! `vpg rig iterate`: drive iteration (MTS RPC / Siemens TWR) on the vehicle rig. Each
//! identification and iteration drive is a `vpg rig play` of the rig (`rig_play`), the
//! mathematics is `offline::drive_iteration`; this file parses, wires and reports.
//!
//! Target and response are compared in the iteration band (`--band-hz`): the part of a
//! road-load target that the actuators can be driven to reproduce. The report says how much
//! of the target's RMS lies outside it.

use std::path::PathBuf;

use clap::Args;
use offline::drive_iteration::{self as di, DriveLimits, IterationOptions};
use rt_core::model::Model;
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, print_json, read_input, refuse_output_over_input, write_atomic,
};
use crate::cmd::rig_common::{ClockArg, TireArg};
use crate::cmd::rig_play::{load_vehicle_rig, play_to_log, read_drive};
use rig_io::playback::response_names;

#[derive(Args)]
pub struct IterateArgs {
    /// The vehicle standing on the pans (`vpg model build`).
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
    /// Target responses: RPC III at the rig's rate, channels named as the rig measures them
    /// (`FL.spindle_az_mps2`, `FL.force_n`, `FL.damper_stroke_m`, ...), e.g. from a road run
    /// with `vpg log export --format rpc3 --channels ...`.
    #[arg(long, value_name = "TARGET.rsp")]
    pub target: PathBuf,
    /// The final drive (RPC III, TIME_TYPE DRIVE, one channel per actuator).
    #[arg(short = 'o', long = "output", value_name = "DRIVE.rsp")]
    pub output: PathBuf,
    /// Report directory: report.json, report.html with its pictures, the last response
    /// (response.rsp) and the log of every played drive.
    #[arg(long, value_name = "DIR")]
    pub report: PathBuf,
    /// A drive to play first as iteration 0 (e.g. the raw road profile under each wheel,
    /// `vpg log export --channels FL.pan_m,...` of the road run); band-limited like the
    /// iterations' drives. Reported for comparison; the iteration starts from H⁺·target.
    #[arg(long, value_name = "DRIVE")]
    pub initial_drive: Option<PathBuf>,
    /// Iteration band (Hz): identification, inverse and comparison, `LO,HI`. The default
    /// is the rig's servo bandwidth (50 Hz) above 2 Hz: below it a spindle acceleration
    /// target has little content while its inverse (1/ω² to a displacement) is large, and an
    /// error there walks the drive into its stroke.
    #[arg(
        long,
        value_name = "LO,HI",
        default_value = "2,50",
        value_delimiter = ','
    )]
    pub band_hz: Vec<f64>,
    /// Gain β of the correction x += β·H⁺·(target − response).
    #[arg(long, default_value_t = di::DEFAULT_GAIN)]
    pub gain: f64,
    /// Most iterations after identification.
    #[arg(long, default_value_t = 6)]
    pub max_iterations: usize,
    /// Converged when every channel's RMS error (fraction of the target's RMS) is at most this.
    #[arg(long, default_value_t = 0.05)]
    pub rms_tolerance: f64,
    /// … and its relative pseudo-damage (rainflow, Σ n·S^b) within this range, `LO,HI`.
    #[arg(
        long,
        value_name = "LO,HI",
        default_value = "0.9,1.1",
        value_delimiter = ','
    )]
    pub damage_range: Vec<f64>,
    /// Basquin exponent b of the pseudo-damage.
    #[arg(long, default_value_t = 5.0)]
    pub basquin_exponent: f64,
    /// RMS of each identification random drive (mm).
    #[arg(long, default_value_t = 1.0)]
    pub id_rms_mm: f64,
    /// Length of the identification's random drive (s); default: the target's length or
    /// 16 FRF segments (31 Welch averages), whichever is longer.
    #[arg(long, value_name = "S")]
    pub id_duration: Option<f64>,
    /// Line spacing of the identified FRF (Hz): its Welch segment is the next power of two
    /// of 1/(df·dt) samples, and the target must be at least one segment long. Default
    /// 0.125 Hz (8.192 s segments at 1 kHz).
    #[arg(long, value_name = "HZ", default_value_t = 0.125)]
    pub resolution_hz: f64,
    /// Seed of the identification drives.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Rig configuration; default: the embedded vehicle 4-poster.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// `loopback` (the in-process rig) or `socketcan:IFACE` (`vpg rig actuators --clock
    /// stepped` carrying the vehicle: every play is one test of that process).
    #[arg(long, default_value = "loopback")]
    pub bus: String,
    /// Drive iteration is deterministic on the stepped clock (the same inputs, the same
    /// drive bytes).
    #[arg(long, value_enum, default_value = "stepped")]
    pub clock: ClockArg,
    /// Tire model of the vehicle on the pans (loopback; `vpg rig actuators --tire` over
    /// SocketCAN). The point tire by default: the
    /// ring tire's longitudinal model standing still on a pan makes the rig's response
    /// non-linear near 30 Hz (multiple coherence ≈ 0.1 on the default car), and the FRF
    /// cannot be inverted there.
    #[arg(long, value_enum, default_value = "point")]
    pub tire: TireArg,
}

fn pair(v: &[f64], flag: &str) -> Result<(f64, f64), CliError> {
    match v {
        [a, b] if a.is_finite() && b.is_finite() && a < b => Ok((*a, *b)),
        _ => Err(CliError::Usage(format!(
            "{flag}: expected LO,HI with LO < HI, got {v:?}"
        ))),
    }
}

/// `vpg rig iterate`.
pub fn iterate(a: IterateArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let band = pair(&a.band_hz, "--band-hz")?;
    let damage = pair(&a.damage_range, "--damage-range")?;
    if band.0 <= 0.0 {
        return Err(CliError::Usage("--band-hz: LO must be > 0 Hz".into()));
    }
    if !(a.gain.is_finite() && a.gain > 0.0 && a.gain <= 1.0) {
        return Err(CliError::Usage(format!(
            "--gain {}: expected 0 < β ≤ 1",
            a.gain
        )));
    }
    if !(1..=50).contains(&a.max_iterations) {
        return Err(CliError::Usage(format!(
            "--max-iterations {}: expected 1 to 50",
            a.max_iterations
        )));
    }
    if !(a.rms_tolerance.is_finite() && a.rms_tolerance > 0.0) {
        return Err(CliError::Usage(
            "--rms-tolerance: expected a fraction > 0".into(),
        ));
    }
    if !(a.resolution_hz.is_finite() && a.resolution_hz > 0.0 && a.resolution_hz <= 10.0) {
        return Err(CliError::Usage(format!(
            "--resolution-hz {}: expected a line spacing in (0, 10] Hz",
            a.resolution_hz
        )));
    }
    if !(a.id_rms_mm.is_finite() && a.id_rms_mm > 0.0) {
        return Err(CliError::Usage(
            "--id-rms-mm: expected a level > 0 mm".into(),
        ));
    }
    // The bus is checked before any work (each play opens it again: over SocketCAN the
    // controller resets the nodes for every play, `vpg rig actuators` serves them all).
    let bus_spec = a
        .bus
        .parse::<rig_io::bus::BusSpec>()
        .map_err(|e| CliError::Usage(format!("--bus: {e}")))?;
    let mut inputs: Vec<NamedPath> = vec![("--model", &a.model), ("--target", &a.target)];
    inputs.extend(a.rig.as_deref().map(|p| ("--rig", p)));
    inputs.extend(a.initial_drive.as_deref().map(|p| ("--initial-drive", p)));
    refuse_output_over_input(&inputs, &[("-o", &a.output), ("--report", &a.report)])?;
    let model_bytes = read_input(&a.model)?;
    let model = Model::decode(&model_bytes)
        .map_err(|e| CliError::Input(format!("{}: {e}", a.model.display())))?;
    let crc = rt_core::model::file_crc32(&model_bytes).unwrap_or(0);
    let rig = load_vehicle_rig(&a.rig)?;
    crate::cmd::rig_play::check_body_budget(&rig, &model, &a.model)?;
    if let rig_io::bus::BusSpec::SocketCan(ifaces) = &bus_spec {
        // An interface that is not there is refused before the report folder is made.
        for (name, b) in ifaces.split(',').zip(&rig.buses) {
            rig_io::bus::socketcan::SocketCanBus::open(name, b.fd, &[])
                .map_err(crate::cmd::rig_common::bus_error)?;
        }
    }
    let dt = rig.dt_s();
    if band.1 > 0.45 / dt {
        return Err(CliError::Usage(format!(
            "--band-hz: HI {} Hz is beyond 0.45 × the rig's rate ({:.0} Hz)",
            band.1,
            0.45 / dt
        )));
    }

    // The target: the rig's rate, channels the rig measures, finite.
    let tbytes = read_input(&a.target)?;
    let th = profiles::rpc3::read(&tbytes)
        .map_err(|e| CliError::Input(format!("{}: RPC III: {e}", a.target.display())))?;
    if (th.dt_s - dt).abs() > 1e-6 * dt {
        return Err(CliError::Input(format!(
            "{}: sampled at {:.3} Hz; the rig runs at {:.3} Hz: resample the target to the rig's rate",
            a.target.display(),
            1.0 / th.dt_s,
            1.0 / dt
        )));
    }
    let (measured, _) = response_names(&rig, &model);
    for n in &th.names {
        if !measured.contains(n) {
            return Err(CliError::Input(format!(
                "{}: target channel {n:?} is not measured by rig {} (it measures: {})",
                a.target.display(),
                rig.rig.name,
                measured.join(", ")
            )));
        }
    }
    for (c, x) in th.data.iter().enumerate() {
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(CliError::Input(format!(
                "{}: target channel {}, sample {k}: not a finite value",
                a.target.display(),
                th.names[c]
            )));
        }
    }
    let n = th.data.first().map_or(0, |c| c.len());
    // One Welch segment of the FRF (the default: 8192 samples, 8.192 s at 1 kHz).
    let segment_len =
        ((1.0 / (a.resolution_hz * dt)).round().max(16.0) as usize).next_power_of_two();
    let min_len = segment_len;
    if n < min_len {
        return Err(CliError::Input(format!(
            "{}: {n} samples; drive iteration needs at least {} s of target (one FRF segment at --resolution-hz {})",
            a.target.display(),
            min_len as f64 * dt,
            a.resolution_hz
        )));
    }
    let id_samples = match a.id_duration {
        Some(s) => {
            let k = (s / dt).round() as usize;
            if !(s.is_finite() && k >= segment_len) {
                return Err(CliError::Usage(format!(
                    "--id-duration {s}: expected at least one FRF segment ({} s)",
                    segment_len as f64 * dt
                )));
            }
            Some(k)
        }
        None => None,
    };
    let target: Vec<Vec<f64>> = th
        .data
        .iter()
        .map(|x| di::band_limited(x, dt, band))
        .collect();
    let outside: Vec<f64> = th
        .data
        .iter()
        .zip(&target)
        .map(|(raw, bl)| di::rms_outside_band(raw, bl))
        .collect();

    std::fs::create_dir_all(&a.report)
        .map_err(|e| CliError::Input(format!("{}: cannot create: {e}", a.report.display())))?;
    let neutral: Vec<f64> = rig.actuators.iter().map(|x| x.neutral_m).collect();
    let limits: Vec<DriveLimits> = rig
        .actuators
        .iter()
        .map(|x| DriveLimits {
            stroke_m: x.stroke_m,
            velocity_mps: x.max_velocity_mps,
            acceleration_mps2: x.max_acceleration_mps2,
        })
        .collect();
    let mut o = IterationOptions::new(dt, limits);
    o.drive_names = rig.actuators.iter().map(|x| x.channel.clone()).collect();
    o.response_names = th.names.clone();
    // Identified beyond the inverse band on both sides, so that its edges are excited as
    // well as its middle (the random drive's own band edges are tapered).
    o.identification.band_hz = (0.5 * band.0, (1.25 * band.1).min(0.45 / dt));
    o.identification.rms_m = a.id_rms_mm * 1e-3;
    o.identification.segment_len = segment_len;
    o.identification.n_samples = id_samples;
    o.identification.seed = a.seed;
    o.inverse = di::InverseOptions::new(band);
    o.gain = a.gain;
    o.max_iterations = a.max_iterations;
    o.rms_tolerance = a.rms_tolerance;
    o.damage_ratio_range = damage;
    o.basquin_exponent = a.basquin_exponent;
    let mut initial_scale: Option<f64> = None;
    if let Some(p) = &a.initial_drive {
        let d = read_drive(p, &rig)?;
        if d.channels[0].len() != n {
            return Err(CliError::Input(format!(
                "{}: {} samples, the target {n}",
                p.display(),
                d.channels[0].len()
            )));
        }
        // Relative to neutral and band-limited like every drive the iteration plays, and
        // scaled into the rig's limits if it asks more of the pans (the report says so).
        let x = di::initial_drive_in_band(&d.channels, &neutral, dt, band);
        let factor = di::scale_into_limits(&x, dt, &o.limits);
        initial_scale = (factor < 1.0).then_some(factor);
        o.initial_drive = Some(
            x.into_iter()
                .map(|c| c.into_iter().map(|v| v * factor).collect())
                .collect(),
        );
    }

    // Each play: a stepped run of the rig with the car, its log kept in the report folder.
    let mut plays = 0usize;
    let names = th.names.clone();
    let report_dir = a.report.clone();
    // Wall-clock start and end of each play (the identification's share and each
    // iteration's, for the report's timing; nothing depends on them).
    let mut play_times: Vec<(std::time::Instant, std::time::Instant)> = Vec::new();
    let play = |drive: &[Vec<f64>]| -> Result<Vec<Vec<f64>>, String> {
        let started = std::time::Instant::now();
        let abs: Vec<Vec<f64>> = drive
            .iter()
            .zip(&neutral)
            .map(|(c, n0)| c.iter().map(|v| v + n0).collect())
            .collect();
        let log = report_dir.join(format!("play-{plays:02}.vpglog"));
        plays += 1;
        let p = play_to_log(
            &rig, &model, crc, &abs, 1, 0.5, a.clock, a.tire, a.seed, &a.bus, &log,
        )
        .map_err(|e| e.to_string())?;
        if let Some(stop) = p.stop {
            return Err(format!("the rig stopped: {stop} (log {})", log.display()));
        }
        let y = crate::cmd::rig_play::responses_of(&log, &names).map_err(|e| e.to_string())?;
        play_times.push((started, std::time::Instant::now()));
        Ok(y.iter().map(|c| di::band_limited(c, dt, band)).collect())
    };
    let t0 = std::time::Instant::now();
    let rep = di::iterate(play, &target, &o).map_err(|e| match e {
        di::IterationError::Play { .. } => CliError::Failed(e.to_string()),
        e => CliError::Input(format!("{}: {e}", a.target.display())),
    })?;
    let wall_s = t0.elapsed().as_secs_f64();
    // Identification: from the start to the first drive's play (the random drive's play,
    // the FRF, the inverse, the initial drive); each iteration: its play and the
    // correction computed after it.
    let starts: Vec<f64> = play_times
        .iter()
        .map(|(s, _)| s.duration_since(t0).as_secs_f64())
        .collect();
    let identification_s = starts.get(1).copied().unwrap_or(wall_s);
    let iteration_s: Vec<f64> = (1..starts.len())
        .map(|k| starts.get(k + 1).copied().unwrap_or(wall_s) - starts[k])
        .collect();
    let play_s: Vec<f64> = play_times
        .iter()
        .map(|(s, e)| e.duration_since(*s).as_secs_f64())
        .collect();

    // Outputs: the final drive (absolute positions), the last response, the report.
    let drive_th = profiles::rpc3::TimeHistory {
        dt_s: dt,
        time_type: "DRIVE".into(),
        names: rep.drive_names.clone(),
        units: vec!["m".into(); rep.drive.len()],
        data: rep
            .drive
            .iter()
            .zip(&neutral)
            .map(|(c, n0)| c.iter().map(|v| v + n0).collect())
            .collect(),
    };
    let bytes = profiles::rpc3::write(&drive_th, profiles::rpc3::DataType::FloatingPoint)
        .map_err(|e| CliError::Failed(format!("{}: RPC III: {e}", a.output.display())))?;
    let resp_th = profiles::rpc3::TimeHistory {
        dt_s: dt,
        time_type: "RESPONSE".into(),
        names: rep.response_names.clone(),
        units: rep
            .response_names
            .iter()
            .map(|n| rt_core::log_export::unit_of(n).to_string())
            .collect(),
        data: rep.response.clone(),
    };
    let rbytes = profiles::rpc3::write(&resp_th, profiles::rpc3::DataType::FloatingPoint)
        .map_err(|e| CliError::Failed(format!("response: RPC III: {e}")))?;
    write_atomic(&a.report.join("response.rsp"), &rbytes)?;
    let iterations: Vec<serde_json::Value> = rep
        .iterations
        .iter()
        .map(|it| {
            json!({
                "iteration": it.iteration,
                "source": it.source,
                "rms_error": it.rms_error,
                "damage_ratio": it.damage_ratio,
                "scale": it.scale,
                "drive_peak_m": it.drive_peak_m,
                "converged": it.converged,
            })
        })
        .collect();
    let min_coh = di::min_coherence_in_band(&rep.frf.summary(), band);
    let report = json!({
        "converged": rep.converged,
        "iterations": iterations,
        "channels": rep.response_names,
        "drives": rep.drive_names,
        "band_hz": [band.0, band.1],
        "target_rms_outside_band": outside,
        // The initial drive scaled into the rig's limits (null: played as given).
        "initial_drive_scale": initial_scale,
        "gain": a.gain,
        "rms_tolerance": a.rms_tolerance,
        "damage_range": [damage.0, damage.1],
        "basquin_exponent": a.basquin_exponent,
        "identification": rep.identification,
        "min_coherence_in_band": min_coh,
        "frf_df_hz": rep.frf.df_hz,
        "plays": plays,
        "wall_s": wall_s,
        "timing_s": {"identification": identification_s, "iterations": iteration_s,
            "plays": play_s},
        "drive": a.output.display().to_string(),
        "report": a.report.display().to_string(),
    });
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| CliError::Failed(format!("report: {e}")))?;
    write_atomic(&a.report.join("report.json"), text.as_bytes())?;
    offline::report::drive_iteration::write(&a.report, &rep, &target, band)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    // The drive last: a drive file exists only for a finished iteration.
    write_atomic(&a.output, &bytes)?;
    if g.json {
        print_json(&report);
    } else {
        println!(
            "rig iterate: {} after {} iteration(s) ({} plays, {:.1} s)",
            if rep.converged {
                "converged"
            } else {
                "not converged"
            },
            rep.iterations.len(),
            plays,
            wall_s
        );
        for it in &rep.iterations {
            let worst = it.rms_error.iter().cloned().fold(0.0, f64::max);
            let (dlo, dhi) = it
                .damage_ratio
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
            println!(
                "  iteration {}: RMS error ≤ {:.1} %, damage ratio {:.2}–{:.2}{}",
                it.iteration,
                100.0 * worst,
                dlo,
                dhi,
                it.scale
                    .as_ref()
                    .map(|s| format!(
                        " (update scaled ×{:.2}: {} {})",
                        s.factor, s.channel, s.limit
                    ))
                    .unwrap_or_default()
            );
        }
        println!(
            "  drive {}, report {}",
            a.output.display(),
            a.report.display()
        );
    }
    if !rep.converged {
        return Err(CliError::Failed(format!(
            "not converged within {} iterations (see {}/report.json); the drive of the last iteration is written",
            a.max_iterations,
            a.report.display()
        )));
    }
    Ok(())
}
