//! `vpg rig play` and `vpg rig iterate`: a rig engineer's 4-poster day. A drive file is
//! played to the actuators under the supervisor (ramp in, `--repeats` blocks, ramp out),
//! the rig's measured channels come back as an RPC III response file; drive iteration
//! (RPC / TWR) repeats that until the responses replicate a target. The run assembly is
//! `rig_io::run::play`; the iteration's mathematics is `offline::drive_iteration`.

use std::path::{Path, PathBuf};

use clap::Args;
use rt_core::exec::RunState;
use rt_core::model::Model;
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, print_json, read_input, refuse_output_over_input, write_atomic,
};
use crate::cmd::rig_common::{ClockArg, TireArg, clock_kind, open_connection, tire_kind};

#[derive(Args)]
pub struct PlayArgs {
    /// The vehicle standing on the pans (`vpg model build`): carried by the in-process rig
    /// of `--bus loopback`; over SocketCAN `vpg rig actuators --model` carries it.
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
    /// Drive file: RPC III (.rsp/.rpc/.drv, TIME_TYPE DRIVE) or CSV (`t_s,FL,FR,RL,RR`, as
    /// `vpg road drive` writes), at the rig's rate. Channels map to actuators by name (`FL`
    /// or `FL.<anything>`), or in order when no name matches.
    #[arg(long, value_name = "DRIVE")]
    pub drive: PathBuf,
    /// Times the drive is played back to back (a durability schedule's block count).
    #[arg(long, default_value_t = 1)]
    pub repeats: u32,
    /// Response file to write: RPC III, TIME_TYPE RESPONSE, per corner the spindle vertical
    /// acceleration, wheel (load-cell) force, actuator position and damper stroke of every
    /// played sample (ramps excluded).
    #[arg(long, value_name = "OUT.rsp")]
    pub response: PathBuf,
    /// Log file of the whole run (ramps included).
    #[arg(long, value_name = "RUN.vpglog")]
    pub log: PathBuf,
    /// Rig configuration; default: the embedded vehicle 4-poster (rigs/vehicle-4poster.toml).
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// `loopback` (the virtual rig in-process) or `socketcan:IFACE`.
    #[arg(long, default_value = "loopback")]
    pub bus: String,
    #[arg(long, value_enum, default_value = "realtime")]
    pub clock: ClockArg,
    /// Tire model of the vehicle on the pans (loopback); the point tire as for `vpg rig
    /// iterate`.
    #[arg(long, value_enum, default_value = "point")]
    pub tire: TireArg,
    /// Ramp-in and ramp-out time (s).
    #[arg(long, default_value_t = 1.0)]
    pub ramp_s: f64,
    /// Seed recorded with the run.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Reads a drive file (RPC III or CSV) and maps its channels onto `rig`'s actuators.
pub fn read_drive(
    path: &Path,
    rig: &rig_io::rig::RigConfig,
) -> Result<rig_io::playback::MappedDrive, CliError> {
    let th = profiles::drive::read_file(path).map_err(|e| CliError::Input(e.to_string()))?;
    rig_io::playback::map_drive(&th.names, th.dt_s, &th.data, &th.time_type, rig)
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// Refuses (exit 2, before anything moves) a car whose body accelerometers would grow the
/// DAQ frame beyond the bus budget.
pub fn check_body_budget(
    rig: &rig_io::rig::RigConfig,
    model: &Model,
    path: &Path,
) -> Result<(), CliError> {
    rig_io::budget::check_vehicle_body(rig, model.accelerometers().count())
        .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// Loads the rig of `--rig`, or the embedded vehicle 4-poster.
pub fn load_vehicle_rig(path: &Option<PathBuf>) -> Result<rig_io::rig::RigConfig, CliError> {
    rig_io::rig::RigConfig::load_vehicle(path.as_deref())
        .map_err(|e| CliError::Input(e.to_string()))
}

/// What one playback gives back.
pub struct Played {
    pub report: rt_core::exec::RunReport,
    pub log_bytes: u64,
    /// The run's stop reason when it ended in a safe stop.
    pub stop: Option<String>,
}

/// Plays `drive` on the rig over `bus` ([`rig_io::run::play`]) and writes the log to `log`
/// (in place: crash-safe, framed, footer last). A bad drive (shape, limits) is refused
/// before any bus is opened.
#[allow(clippy::too_many_arguments)]
pub fn play_to_log(
    rig: &rig_io::rig::RigConfig,
    model: &Model,
    model_crc32: u32,
    drive: &[Vec<f64>],
    repeats: u32,
    ramp_s: f64,
    clock: ClockArg,
    tire: TireArg,
    seed: u64,
    bus: &str,
    log: &Path,
) -> Result<Played, CliError> {
    let spec = rig_io::run::PlaySpec {
        drive: drive.to_vec(),
        repeats,
        ramp_s,
        clock: clock_kind(clock),
        tire: tire_kind(tire),
        seed,
    };
    let refused = |e: rig_io::run::RunError| match e {
        rig_io::run::RunError::DriveLimit(e) => CliError::Input(format!(
            "the drive breaks the rig's limits: {e}; scale or filter it (`vpg road drive --fit-stroke`)"
        )),
        e => CliError::Input(e.to_string()),
    };
    rig_io::run::check_play(rig, &spec).map_err(refused)?;
    let (mut conn, _) = open_connection(rig, bus, None, matches!(clock, ClockArg::Stepped))?;
    let file = std::fs::File::create(log)
        .map_err(|e| CliError::Input(format!("{}: cannot create: {e}", log.display())))?;
    let w = std::io::BufWriter::with_capacity(1 << 20, file);
    let (finished, _) = rig_io::run::play(rig, Some((model, model_crc32)), &spec, &mut conn, w)
        .map_err(|e| match e {
            rig_io::run::RunError::Log(e) => {
                CliError::Failed(format!("{}: writing the log failed: {e}", log.display()))
            }
            e => CliError::Input(e.to_string()),
        })?;
    if let Ok(f) = finished.writer.into_inner() {
        let _ = f.sync_all();
    }
    let rep = finished.report;
    let stop = match rep.state {
        RunState::SafeStop => rig_io::fault_reason::first_fault(&rep.faults).map(|f| {
            rig_io::fault_reason::explain(
                rig,
                f,
                matches!(clock, ClockArg::Stepped) && bus != "loopback",
            )
            .line()
        }),
        RunState::Completed => None,
    };
    Ok(Played {
        report: rep,
        log_bytes: finished.stats.bytes,
        stop,
    })
}

/// Reads a playback log back and cuts the played samples of `names`.
pub fn responses_of(log: &Path, names: &[String]) -> Result<Vec<Vec<f64>>, CliError> {
    let bytes = read_input(log)?;
    let p = rt_core::log::parse(&bytes)
        .map_err(|e| CliError::Failed(format!("{}: {e}", log.display())))?;
    rig_io::playback::played_channels(&p, names)
        .map_err(|e| CliError::Failed(format!("{}: {e}", log.display())))
}

/// `vpg rig play`.
pub fn play(a: PlayArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if a.repeats == 0 || a.repeats > 1_000_000 {
        return Err(CliError::Usage(format!(
            "--repeats {}: expected 1 to 1000000",
            a.repeats
        )));
    }
    if !(a.ramp_s.is_finite() && (0.01..=60.0).contains(&a.ramp_s)) {
        return Err(CliError::Usage(format!(
            "--ramp-s {}: expected 0.01 to 60 s",
            a.ramp_s
        )));
    }
    let mut inputs: Vec<NamedPath> = vec![("--model", &a.model), ("--drive", &a.drive)];
    inputs.extend(a.rig.as_deref().map(|p| ("--rig", p)));
    refuse_output_over_input(&inputs, &[("--log", &a.log), ("--response", &a.response)])?;
    if a.log == a.response {
        return Err(CliError::Usage(
            "--log and --response name the same file".into(),
        ));
    }
    let ext = a
        .response
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if !matches!(ext.as_str(), "rsp" | "rpc") {
        return Err(CliError::Usage(format!(
            "--response {}: an RPC III file (.rsp or .rpc)",
            a.response.display()
        )));
    }
    let model_bytes = read_input(&a.model)?;
    let model = Model::decode(&model_bytes)
        .map_err(|e| CliError::Input(format!("{}: {e}", a.model.display())))?;
    let crc = rt_core::model::file_crc32(&model_bytes).unwrap_or(0);
    let rig = load_vehicle_rig(&a.rig)?;
    check_body_budget(&rig, &model, &a.model)?;
    let drive = read_drive(&a.drive, &rig)?;
    let mut warnings = Vec::new();
    if !drive.time_type.eq_ignore_ascii_case("DRIVE") {
        warnings.push(format!(
            "{}: TIME_TYPE {} (not DRIVE): played as a drive",
            a.drive.display(),
            drive.time_type
        ));
    }
    let played = play_to_log(
        &rig,
        &model,
        crc,
        &drive.channels,
        a.repeats,
        a.ramp_s,
        a.clock,
        a.tire,
        a.seed,
        &a.bus,
        &a.log,
    )?;
    let rep = &played.report;
    warnings.extend(rep.warnings.iter().cloned());
    if let Some(stop) = &played.stop {
        return Err(CliError::Failed(format!(
            "the playback ended in a safe stop after {} cycles; {stop}; no response file written (the log {} has the run)",
            rep.cycles,
            a.log.display()
        )));
    }
    let (names, units) = rig_io::playback::response_names(&rig, &model);
    let data = responses_of(&a.log, &names)?;
    let samples = data.first().map_or(0, |c| c.len());
    let expected = drive.channels[0].len() * a.repeats as usize;
    if samples != expected {
        return Err(CliError::Failed(format!(
            "the log holds {samples} played samples, the schedule {expected}: no response file written"
        )));
    }
    let th = profiles::rpc3::TimeHistory {
        dt_s: rig.dt_s(),
        time_type: "RESPONSE".into(),
        names: names.clone(),
        units,
        data,
    };
    let bytes = profiles::rpc3::write(&th, profiles::rpc3::DataType::FloatingPoint)
        .map_err(|e| CliError::Failed(format!("{}: RPC III: {e}", a.response.display())))?;
    write_atomic(&a.response, &bytes)?;
    for w in &warnings {
        if !g.quiet {
            eprintln!("vpg: warning: {w}");
        }
    }
    let rms: serde_json::Map<String, serde_json::Value> = names
        .iter()
        .zip(&th.data)
        .map(|(n, d)| {
            let m = d.iter().sum::<f64>() / d.len().max(1) as f64;
            let r =
                (d.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / d.len().max(1) as f64).sqrt();
            (n.clone(), json!(r))
        })
        .collect();
    if g.json {
        print_json(&json!({
            "cycles": rep.cycles,
            "state": rep.state.as_str(),
            "overruns": rep.overruns,
            "samples": samples,
            "repeats": a.repeats,
            "drive_mapping": drive.mapping,
            "response": a.response.display().to_string(),
            "log": a.log.display().to_string(),
            "log_bytes": played.log_bytes,
            "channels": names,
            "response_rms": rms,
            "step_us": {"p50": rep.step_us.p50, "p99": rep.step_us.p99, "p999": rep.step_us.p999, "max": rep.step_us.max},
            "warnings": warnings,
        }));
    } else {
        println!(
            "rig play: {} samples × {} repeat(s) played ({} cycles with the ramps, {} clock), state {}",
            drive.channels[0].len(),
            a.repeats,
            rep.cycles,
            clock_kind(a.clock).as_str(),
            rep.state.as_str()
        );
        println!(
            "  response {} ({} channels), log {}",
            a.response.display(),
            names.len(),
            a.log.display()
        );
    }
    Ok(())
}
