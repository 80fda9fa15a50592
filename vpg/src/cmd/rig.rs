//! `vpg rig`: the rig controller. `vpg rig run` loads a model and a road, builds the plant
//! with the chosen tire, and runs the 1 kHz loop against the rig's actuators, logging every
//! cycle; the other subcommands (rig configuration, bus budget, DBC, virtual actuators) come
//! from rig-io.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};
use rt_core::exec::{ClockKind, RunState};
use rt_core::model::Model;
use rt_core::plant::{DT_S, DrivenAxle, SpeedProfile};
use rt_core::road::RoadGrid;
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, print_json, read_input, refuse_output_over_input,
};
use crate::cmd::rig_common::{ClockArg, TireArg, clock_kind, open_connection, tire_kind};

#[derive(Subcommand)]
pub enum RigCommand {
    /// Run a model on a road against the rig (or its in-process stand-in) at 1 kHz.
    ///
    /// The vehicle drives the road at the given speed; per cycle the plant computes tire,
    /// damper and stop forces, the modal response and the actuator setpoints, the
    /// supervisor checks them, and the log receives every channel and the modal
    /// coordinates. Exit status 1 when the run ended in a safe stop.
    Run(RunArgs),
    /// The virtual actuators: a separate process playing the rig's drives on SocketCAN
    /// (CiA 402 drives, servo-hydraulic actuators, specimens) until SIGINT/SIGTERM or NMT stop.
    Actuators(crate::cmd::rig_io::ActuatorsArgs),
    /// Worst-case CAN bus load of the rig (bit stuffing included); exit 2 when over budget.
    Budget(crate::cmd::rig_io::BudgetArgs),
    /// Write a DBC file that decodes every frame the rig sends.
    Dbc(crate::cmd::rig_io::DbcArgs),
    /// Write the EDS (CiA 306) of the virtual drive at node N: every object its SDO server
    /// answers, for python-canopen, CANopen tools and masters.
    Eds(crate::cmd::rig_io::EdsArgs),
    /// Play a drive file (RPC III or CSV) to the actuators with the vehicle on the pans:
    /// ramp in, the drive --repeats times, ramp out to neutral, under the supervisor and
    /// limit detectors; writes the measured responses as an RPC III response file and the
    /// run's log. Exit status 1 when the run ended in a safe stop (no response written).
    Play(crate::cmd::rig_play::PlayArgs),
    /// Iterate a drive until the vehicle's responses on the rig replicate a target (MTS RPC
    /// / Siemens TWR): identify the rig-plus-vehicle FRF with random drives (H1, Welch),
    /// invert it (Tikhonov, band-limited), correct the drive x += β·H⁺·(target − response)
    /// until the RMS error and pseudo-damage ratio of every channel are within tolerance.
    /// Writes the final drive, the last response and a report (JSON, HTML, pictures).
    Iterate(crate::cmd::rig_iterate::IterateArgs),
}

#[derive(Args)]
pub struct RunArgs {
    /// Model file (`vpg model build`).
    #[arg(long, value_name = "MODEL")]
    pub model: PathBuf,
    /// Road: an OpenCRG file (`.crg`) or a CSV track (`.csv`, columns `u_m,z_m`).
    #[arg(long, value_name = "ROAD")]
    pub road: PathBuf,
    /// Read the road as stored even when its values are beyond any road (|z| > 10 m).
    #[arg(long)]
    pub no_sanity: bool,
    /// Vehicle speed (km/h).
    #[arg(long, value_name = "V")]
    pub speed_kmh: f64,
    /// Speed profile instead of a constant speed: a CSV file with columns `t_s,v_mps`
    /// (ascending times, at most 64 points; linear in between, constant beyond the ends).
    /// `--speed-kmh` is then the speed recorded in the log header only.
    #[arg(long, value_name = "FILE.csv")]
    pub speed_profile: Option<PathBuf>,
    /// Duration of the run (s); the run proper is duration × 1000 cycles.
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// Log file to write (crash-safe framed records; read with `vpg log`).
    #[arg(long, value_name = "RUN.vpglog")]
    pub log: PathBuf,
    /// Tire model of every wheel.
    #[arg(long, value_enum, default_value = "ring")]
    pub tire: TireArg,
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Bus to the actuators: `loopback` (the virtual rig in-process: CiA 402 drives,
    /// servo-hydraulic actuators and specimens over an in-process CAN bus) or
    /// `socketcan:IFACE` (`vpg rig actuators` or real drives on a SocketCAN interface).
    #[arg(long, default_value = "loopback")]
    pub bus: String,
    /// Fault injection between the controller and the bus (see `vpg rig actuators --help`).
    #[arg(long, value_name = "SPEC")]
    pub inject: Option<String>,
    /// Clock pacing the loop.
    #[arg(long, value_enum, default_value = "realtime")]
    pub clock: ClockArg,
    /// Seed recorded with the run (runs are deterministic for the same inputs and seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Road coordinate u (m) of the vehicle reference at the start.
    #[arg(long, default_value_t = 0.0)]
    pub start_m: f64,
    /// Do not log the system modal coordinates (smaller logs; no stress recovery).
    #[arg(long)]
    pub no_modes: bool,
    /// Plant integration step (ms): 1 ms divided by a whole number of sub-steps (1, 0.5,
    /// 0.25, ... down to 1/16 ms), sub-stepped inside each 1 kHz cycle.
    #[arg(long, value_name = "MS", default_value_t = 1.0)]
    pub plant_step_ms: f64,
    /// Wheels that carry the speed hold's traction force (logged as `traction_n`).
    #[arg(long, value_enum, default_value = "front")]
    pub driven: DrivenArg,
    /// Run even when the run starts off the road or outlasts it (the road is held at its
    /// end heights beyond it); reported as a warning. Without it such a run is refused.
    #[arg(long)]
    pub allow_off_road: bool,
    /// Residual-flexibility cutoff (Hz) instead of the model's (`vpg model build
    /// --dynamic-below-hz`): modes at or above it enter as their static response at the
    /// plant's rows; `inf` integrates every mode (the exact reference).
    #[arg(long, value_name = "HZ")]
    pub dynamic_below_hz: Option<f64>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum DrivenArg {
    /// Front-wheel drive.
    Front,
    /// Rear-wheel drive.
    Rear,
    /// All wheels.
    All,
}

/// Sub-steps per 1 ms cycle for a plant step of `ms` (a whole divisor of 1 ms, at most
/// [`rt_core::plant::MAX_SUBSTEPS`]).
pub fn substeps_for(ms: f64) -> Result<usize, CliError> {
    let n = (1.0 / ms).round();
    let whole_divisor = ms.is_finite()
        && ms > 0.0
        && (1.0..=rt_core::plant::MAX_SUBSTEPS as f64).contains(&n)
        && (n * ms - 1.0).abs() <= 1e-9;
    if !whole_divisor {
        return Err(CliError::Usage(format!(
            "--plant-step-ms {ms}: expected 1 ms divided by a whole number 1..={} (1, 0.5, 0.25, ...)",
            rt_core::plant::MAX_SUBSTEPS
        )));
    }
    Ok(n as usize)
}

pub fn run(cmd: RigCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        RigCommand::Run(a) => run_rig(a, g),
        RigCommand::Actuators(a) => crate::cmd::rig_io::actuators(a, g),
        RigCommand::Budget(a) => crate::cmd::rig_io::budget(a, g),
        RigCommand::Dbc(a) => crate::cmd::rig_io::dbc(a, g),
        RigCommand::Eds(a) => crate::cmd::rig_io::eds(a, g),
        RigCommand::Play(a) => crate::cmd::rig_play::play(a, g),
        RigCommand::Iterate(a) => crate::cmd::rig_iterate::iterate(a, g),
    }
}

fn run_rig(a: RunArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if !(a.speed_kmh.is_finite() && (0.0..=400.0).contains(&a.speed_kmh)) {
        return Err(CliError::Usage(format!(
            "--speed-kmh {}: expected 0..400",
            a.speed_kmh
        )));
    }
    if !(a.duration.is_finite() && a.duration > 0.0 && a.duration <= 86_400.0) {
        return Err(CliError::Usage(format!(
            "--duration {}: expected a positive number of seconds up to 86400",
            a.duration
        )));
    }
    if let Some(hz) = a.dynamic_below_hz
        && (hz.is_nan() || hz <= 0.0)
    {
        return Err(CliError::Usage(format!(
            "--dynamic-below-hz {hz}: expected a frequency > 0 Hz (inf: every mode integrated)"
        )));
    }
    if !a.start_m.is_finite() {
        return Err(CliError::Usage("--start-m must be finite".into()));
    }
    let substeps = substeps_for(a.plant_step_ms)?;
    let mut inputs: Vec<NamedPath> = vec![("--model", &a.model), ("--road", &a.road)];
    inputs.extend(a.speed_profile.as_deref().map(|p| ("--speed-profile", p)));
    inputs.extend(a.rig.as_deref().map(|p| ("--rig", p)));
    refuse_output_over_input(&inputs, &[("--log", &a.log)])?;
    let model_bytes = read_input(&a.model)?;
    let model = Model::decode(&model_bytes)
        .map_err(|e| CliError::Input(format!("{}: {e}", a.model.display())))?;
    let surface =
        profiles::road_file::load_road_with(&a.road, super::road::read_options(a.no_sanity))
            .map_err(|e| CliError::Input(e.to_string()))?;
    let road: RoadGrid = surface
        .road_grid()
        .map_err(|e| CliError::Input(format!("{}: {e}", a.road.display())))?;
    let rig = rig_io::rig::RigConfig::load(a.rig.as_deref())
        .map_err(|e| CliError::Input(e.to_string()))?;
    let tire = tire_kind(a.tire);
    let speed_mps = a.speed_kmh / 3.6;
    let speed = match &a.speed_profile {
        None => SpeedProfile::constant(speed_mps),
        Some(p) => rig_io::run::read_speed_profile(p).map_err(|e| CliError::Input(e.0))?,
    };
    let cycles = (a.duration * 1000.0).round() as u64;
    let mut warnings: Vec<String> = Vec::new();
    let oa = rig_io::run::OffRoad {
        road: &a.road,
        start_m: a.start_m,
        speed_kmh: a.speed_kmh,
        speed_profile: a.speed_profile.as_deref(),
    };
    if let Some(why) = rig_io::run::off_road(&oa, &model, &road, &speed, cycles as f64 * DT_S) {
        if !a.allow_off_road {
            return Err(CliError::Usage(format!(
                "{why}; shorten the run or move --start-m onto the road, or pass --allow-off-road to run on the road held flat beyond its ends"
            )));
        }
        warnings.push(format!("off road (--allow-off-road): {why}"));
    }
    let spec = rig_io::run::RunSpec {
        tire,
        speed,
        header_speed_mps: speed_mps,
        start_u_m: a.start_m,
        substeps,
        driven: match a.driven {
            DrivenArg::Front => DrivenAxle::Front,
            DrivenArg::Rear => DrivenAxle::Rear,
            DrivenArg::All => DrivenAxle::All,
        },
        clock: clock_kind(a.clock),
        cycles,
        seed: a.seed,
        log_modes: !a.no_modes,
        dynamic_below_hz: a.dynamic_below_hz,
    };
    let clock = spec.clock;
    let mut prepared = rig_io::run::prepare(&model, &road, &rig, &spec).map_err(|e| match e {
        rig_io::run::RunError::Plant(e) => CliError::Input(format!("{}: {e}", a.model.display())),
        e => CliError::Input(e.to_string()),
    })?;
    let (mut conn, inject_stats) = open_connection(
        &rig,
        &a.bus,
        a.inject.as_deref(),
        matches!(a.clock, ClockArg::Stepped),
    )?;
    // The log is written in place: it is crash-safe by construction (framed, checksummed,
    // footer last), so a killed run leaves a log that `vpg log info` reports as incomplete.
    let file = std::fs::File::create(&a.log)
        .map_err(|e| CliError::Input(format!("{}: cannot create: {e}", a.log.display())))?;
    let w = std::io::BufWriter::with_capacity(1 << 20, file);
    // Decode verified it: the checksum of every byte of the model.
    let model_crc32 = rt_core::model::file_crc32(&model_bytes).unwrap_or(0);
    let finished = prepared
        .run(&road, &mut conn, model_crc32, w)
        .map_err(|e| {
            CliError::Failed(format!("{}: writing the log failed: {e}", a.log.display()))
        })?;
    let (rep, stats, w) = (finished.report, finished.stats, finished.writer);
    let supervisor = &prepared.supervisor;
    let plant = &prepared.plant;
    let pcfg = &prepared.plant_config;
    let bus_report = crate::cmd::rig_io::connection_report(&conn, &inject_stats);
    let response = crate::cmd::rig_io::response_report(&mut conn);
    let supervisor_events = crate::cmd::rig_io::events_json(&rep.events, rep.events_lost);
    let limits = limit_report(supervisor, &rig, &rep.events);
    // The connection's set-up warnings first (they were true before the run began).
    warnings.splice(0..0, conn.master().setup_warnings().iter().cloned());
    warnings.extend(rep.warnings.iter().cloned());
    warnings.extend(limit_warnings(&limits));
    warnings.extend(response_warnings(&response, &rig));
    for w in &warnings {
        if !g.quiet {
            eprintln!("vpg: warning: {w}");
        }
    }
    let boot: Vec<serde_json::Value> = conn
        .master()
        .boot_report()
        .iter()
        .map(|b| {
            let identity: serde_json::Map<String, serde_json::Value> = b
                .identity
                .iter()
                .map(|(sub, v)| (format!("{sub}"), json!(v)))
                .collect();
            json!({"node": b.node, "actuator": b.actuator, "device_type": b.device_type,
                "identity": identity, "virtual_drive": b.virtual_drive, "sdo_writes": b.writes})
        })
        .collect();
    if let Ok(f) = w.into_inner() {
        let _ = f.sync_all();
    }
    let faults: Vec<serde_json::Value> = rep
        .faults
        .iter()
        .map(|f| {
            let mut j = json!({"kind": f.kind.as_str(), "channel": f.channel, "cycle": f.cycle, "detail": f.detail});
            // A drive's EMCY by name (the kind stays drive_emcy: a contract name).
            if let Some(m) = rig_io::fault_reason::emcy_of(f) {
                j["emcy"] = json!({"code": m.code, "name": m.name, "class": m.class});
            }
            j
        })
        .collect();
    // Why the run stopped, if it did: the first fault in words (kind, node, cycle, meaning,
    // remedy), for the one stderr line and the JSON.
    let stop_reason = match rep.state {
        RunState::SafeStop => rig_io::fault_reason::first_fault(&rep.faults).map(|f| {
            rig_io::fault_reason::explain(
                &rig,
                f,
                matches!(a.clock, ClockArg::Stepped) && a.bus != "loopback",
            )
        }),
        RunState::Completed => None,
    };
    let pct = |p: &rt_core::hist::Percentiles| json!({"p50": p.p50, "p99": p.p99, "p999": p.p999, "max": p.max});
    let hist = |h: &rt_core::hist::Histogram| json!({"bin_us": rt_core::hist::Histogram::BIN_US, "counts": h.counts(), "overflow": h.overflow()});
    if g.json {
        print_json(&json!({
            "cycles": rep.cycles,
            "overruns": rep.overruns,
            "state": rep.state.as_str(),
            "faults": faults,
            "latency_us": pct(&rep.latency_us),
            "step_us": pct(&rep.step_us),
            // The plant's own step in the same cycles, and the mean per stage (µs).
            "plant_step_us": pct(&rep.plant_us),
            "stages_mean_us": rep.stages.mean_us().iter().map(|(k, v)| ((*k).to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
            "latency_hist_us": hist(&rep.latency_hist),
            "step_hist_us": hist(&rep.step_hist),
            "log": a.log.display().to_string(),
            "log_dropped": stats.dropped,
            "log_bytes": stats.bytes,
            "tire": tire.as_str(),
            "plant_step_ms": 1e3 * plant.substeps().1,
            // JSON has no infinity: null means every mode integrated.
            "dynamic_below_hz": Some(plant.dynamic_below_hz()).filter(|x| x.is_finite()),
            "dynamic_modes": plant.n_modes(),
            "model_modes": model.n_modes(),
            "driven": pcfg.driven.as_str(),
            "holds_speed": plant.holds_speed(),
            "clock": clock.as_str(),
            "thread": rep.thread_name,
            "warnings": warnings,
            "limits": limits,
            "boot": boot,
            "bus": bus_report,
            "response": response,
            "supervisor_events": supervisor_events,
            "stop_reason": stop_reason.as_ref().map(stop_reason_json),
        }));
    } else {
        println!(
            "rig run: {} cycles ({} tire, {} clock), state {}",
            rep.cycles,
            tire.as_str(),
            clock.as_str(),
            rep.state.as_str()
        );
        println!(
            "  overruns {}, step time p50/p99/p99.9/max {:.1}/{:.1}/{:.1}/{:.1} µs",
            rep.overruns, rep.step_us.p50, rep.step_us.p99, rep.step_us.p999, rep.step_us.max
        );
        if clock == ClockKind::Realtime {
            println!(
                "  wake-up latency p50/p99/p99.9/max {:.1}/{:.1}/{:.1}/{:.1} µs",
                rep.latency_us.p50, rep.latency_us.p99, rep.latency_us.p999, rep.latency_us.max
            );
        }
        println!(
            "  log {} ({} bytes, {} messages dropped)",
            a.log.display(),
            stats.bytes,
            stats.dropped
        );
        for line in crate::cmd::rig_io::response_lines(&response) {
            println!("{line}");
        }
        for line in limit_warnings(&limits) {
            println!("  limits: {line}");
        }
        for f in &rep.faults {
            println!(
                "  fault: {} at cycle {}{}",
                f.kind.as_str(),
                f.cycle,
                f.channel
                    .map(|c| format!(" (channel {c})"))
                    .unwrap_or_default()
            );
        }
    }
    if rep.state == RunState::SafeStop {
        return Err(CliError::Failed(format!(
            "the run ended in a safe stop after {} cycles; {}",
            rep.cycles,
            stop_reason
                .map(|r| r.line())
                .unwrap_or_else(|| "safe stop: no fault was recorded".into())
        )));
    }
    Ok(())
}

/// The JSON of a run's stop reason (`stop_reason` of `vpg rig run --json`).
fn stop_reason_json(r: &rig_io::fault_reason::FaultReason) -> serde_json::Value {
    json!({
        "kind": r.kind, "channel": r.channel, "node": r.node, "actuator": r.actuator,
        "cycle": r.cycle, "detail": r.detail,
        "emcy_code": r.emcy_code.map(|c| format!("{c:#06x}")),
        "meaning": r.meaning, "remedy": r.remedy, "line": r.line(),
    })
}

/// Per actuator channel: in how many cycles of the run proper the supervisor's limiter
/// altered the demand, by limit (stroke, velocity, acceleration), and how often limiting
/// began (the `limit_engaged` events).
fn limit_report(
    sup: &rt_core::supervisor::SafetySupervisor,
    rig: &rig_io::rig::RigConfig,
    events: &[rt_core::log::LogEvent],
) -> Vec<serde_json::Value> {
    use rt_core::supervisor::LimitKind;
    rig.actuators
        .iter()
        .enumerate()
        .map(|(i, act)| {
            let c = sup.clip_counts(i);
            let engaged = events
                .iter()
                .filter(|e| {
                    e.code == rt_core::log::event_code::LIMIT_ENGAGED && e.channel == i as i16
                })
                .count();
            let by: serde_json::Map<String, serde_json::Value> = LimitKind::ALL
                .iter()
                .map(|&k| (k.as_str().to_string(), json!(c.get(k))))
                .collect();
            json!({"channel": act.channel, "actuator": act.name, "clipped_cycles": c.total(),
                   "by_limit": by, "engaged": engaged})
        })
        .collect()
}

/// One warning per channel the limiter clipped.
fn limit_warnings(limits: &[serde_json::Value]) -> Vec<String> {
    limits
        .iter()
        .filter(|l| l["clipped_cycles"].as_u64().unwrap_or(0) > 0)
        .map(|l| {
            let by = &l["by_limit"];
            format!(
                "channel {} ({}): demand clipped by the limits in {} cycles (stroke {}, velocity {}, acceleration {}; limiting began {} times)",
                l["channel"].as_str().unwrap_or("?"),
                l["actuator"].as_str().unwrap_or("?"),
                l["clipped_cycles"],
                by["stroke"],
                by["velocity"],
                by["acceleration"],
                l["engaged"]
            )
        })
        .collect()
}

/// One warning per response-tolerance breach: each time the moving RMS of a channel's
/// error left its tolerance (the monitor's events, and a count of those its queue could not
/// hold), and per channel and quantity whose error itself went beyond the tolerance, with
/// its peak and cycle (the moving RMS may smooth a short excursion below the tolerance).
fn response_warnings(response: &serde_json::Value, rig: &rig_io::rig::RigConfig) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for c in response["channels"].as_array().into_iter().flatten() {
        for (key, quantity, unit, scale) in [
            ("position_m", "position", "mm", 1e3),
            ("force_n", "force", "N", 1.0),
        ] {
            let q = &c[key];
            let n = q["samples_beyond_tolerance"].as_u64().unwrap_or(0);
            if n == 0 {
                continue;
            }
            let f = |k: &str| scale * q[k].as_f64().unwrap_or(f64::NAN);
            out.push(format!(
                "channel {}: {quantity} response error peaked at {:.3} {unit} at cycle {}, beyond its tolerance {:.3} {unit} ({n} samples beyond it; its moving RMS peaked at {:.3} {unit})",
                c["channel"].as_str().unwrap_or("?"),
                f("peak"),
                q["peak_cycle"],
                f("tolerance"),
                f("max_moving_rms"),
            ));
        }
    }
    out.extend(response["events"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|e| {
            let ch = e["channel"]
                .as_u64()
                .and_then(|i| rig.actuators.get(i as usize))
                .map(|a| a.channel.clone())
                .unwrap_or_else(|| e["channel"].to_string());
            let (unit, scale) = match e["quantity"].as_str() {
                Some("force") => ("N", 1.0),
                _ => ("mm", 1e3),
            };
            format!(
                "channel {ch}: {} response error (moving RMS) {:.3} {unit} beyond its tolerance {:.3} {unit} at cycle {}{}",
                e["quantity"].as_str().unwrap_or("?"),
                scale * e["rms"].as_f64().unwrap_or(f64::NAN),
                scale * e["tolerance"].as_f64().unwrap_or(f64::NAN),
                e["cycle"],
                if e["event"] == "fault" { " (fault)" } else { "" }
            )
        }));
    let lost = response["events_lost"].as_u64().unwrap_or(0);
    if lost > 0 {
        out.push(format!(
            "{lost} more response-tolerance breaches than the monitor could record"
        ));
    }
    out
}
