//! `vpg rig actuators`, `vpg rig budget`, `vpg rig dbc`, `vpg rig eds`: the rig-io side of `vpg rig`, and
//! the bus connection that `vpg rig run` uses (`--bus loopback|socketcan:IFACE`,
//! `--inject SPEC`).

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use rig_io::budget::{buses_needed, check_budget};
use rig_io::bus::BusSpec;
use rig_io::canopen::MASTER_NODE;
use rig_io::rig::RigConfig;
use rig_io::runtime::{RigConnection, SharedInjectStats};
use rig_io::virtual_rig::VirtualRig;
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, print_json, refuse_output_over_input, write_atomic,
};
use crate::cmd::rig_common::{ClockArg, INJECT_HELP, TireArg, bus_error, parse_bus, tire_kind};

fn load_rig(path: &Option<PathBuf>) -> Result<RigConfig, CliError> {
    RigConfig::load(path.as_deref()).map_err(|e| CliError::Input(e.to_string()))
}

/// Bus statistics of a finished run, for the JSON report.
pub fn connection_report(conn: &RigConnection, inject: &SharedInjectStats) -> serde_json::Value {
    let s = conn.stats();
    let inj: Vec<serde_json::Value> = inject
        .lock()
        .map(|v| {
            v.iter()
                .map(|i| {
                    json!({"dropped": i.dropped, "duplicated": i.duplicated, "delayed": i.delayed,
                    "reordered": i.reordered, "crc_corrupted": i.crc_corrupted,
                    "counter_jumps": i.counter_jumps, "truncated": i.truncated,
                    "silenced": i.silenced, "injected_frames": i.injected_frames,
                    "error_frames": i.error_frames})
                })
                .collect()
        })
        .unwrap_or_default();
    json!({
        "frames_tx": s.frames_tx, "frames_rx": s.frames_rx, "tx_errors": s.tx_errors,
        "feedback_ok": s.feedback_ok, "bad_crc": s.bad_crc, "counter_jumps": s.counter_jumps,
        "repeated": s.repeated, "wrong_dlc": s.wrong_dlc, "unknown_id": s.unknown_id,
        "heartbeats": s.heartbeats, "emcys": s.emcys, "error_frames": s.error_frames,
        "error_passive": s.error_passive, "bus_off": s.bus_off,
        "feedback_timeouts": s.feedback_timeouts, "inject": inj,
    })
}

#[derive(Args)]
pub struct BudgetArgs {
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// The vehicle on a vehicle rig's pans: its body accelerometers ride in the DAQ frame
    /// after the corners (4 bytes each) and count against the budget.
    #[arg(long, value_name = "MODEL")]
    pub model: Option<PathBuf>,
}

/// `vpg rig budget`: worst-case load of every bus; exit 2 when a bus is over its limit.
pub fn budget(a: BudgetArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let rig = load_rig(&a.rig)?;
    let body = match &a.model {
        Some(p) => {
            let bytes = crate::cli::read_input(p)?;
            rt_core::model::Model::decode(&bytes)
                .map_err(|e| CliError::Input(format!("{}: {e}", p.display())))?
                .accelerometers()
                .count()
        }
        None => 0,
    };
    let loads = rig_io::budget::bus_loads_with_body(&rig, body);
    let total = rig.actuators.len();
    // Buses the rig needs: per over-budget bus, its nodes spread over buses of its kind.
    let needed: usize = loads
        .iter()
        .map(|l| {
            if l.over_budget() {
                buses_needed(l, l.nodes)
            } else {
                1
            }
        })
        .sum();
    if g.json {
        let buses: Vec<serde_json::Value> = loads
            .iter()
            .map(|l| {
                let pdos: Vec<serde_json::Value> = l
                    .node_pdo_bytes
                    .iter()
                    .map(|(n, r, t)| json!({"node": n, "rpdo_bytes": r, "tpdo_bytes": t}))
                    .collect();
                json!({"bus": l.bus, "fd": l.fd, "nodes": l.nodes,
                "frames_per_cycle": l.frames_per_cycle, "frames_per_s": l.frames_per_s,
                "bits_per_s": l.bits_per_s, "load_percent": l.load_percent,
                "max_load_percent": l.max_load_percent, "over_budget": l.over_budget(),
                "sync_bits": l.sync_bits, "sync_load_percent": l.sync_percent,
                "node_load_percent": l.node_percent, "max_nodes": l.max_nodes,
                "pdos": pdos})
            })
            .collect();
        print_json(&json!({
            "rig": rig.rig.name,
            "cycle_hz": rig.rig.cycle_hz,
            "buses": buses,
            "nodes": total,
            "load_percent": loads.iter().map(|l| l.load_percent).fold(0.0, f64::max),
            "within_budget": loads.iter().all(|l| !l.over_budget()),
            "buses_needed": needed,
        }));
    } else {
        println!(
            "rig {} at {} Hz (worst-case bit stuffing):",
            rig.rig.name, rig.rig.cycle_hz
        );
        for l in &loads {
            println!(
                "  bus {:6} {:7} {} nodes, {} frames/cycle, {:.0} frames/s, {:.0} bit/s, load {:.1} % (limit {:.0} %){}",
                l.bus,
                if l.fd { "CAN FD" } else { "classic" },
                l.nodes,
                l.frames_per_cycle,
                l.frames_per_s,
                l.bits_per_s,
                l.load_percent,
                l.max_load_percent,
                if l.over_budget() { "  OVER BUDGET" } else { "" }
            );
            println!(
                "    SYNC {} bit ({:.1} %), per node up to {:.1} % (PDO bytes {}): at most {} such nodes per bus",
                l.sync_bits,
                l.sync_percent,
                l.node_percent,
                l.node_pdo_bytes
                    .iter()
                    .map(|(n, r, t)| format!("node {n} {r}+{t}"))
                    .collect::<Vec<_>>()
                    .join(", "),
                l.max_nodes
            );
        }
        if loads.iter().any(|l| l.over_budget()) {
            println!("  the rig's {total} nodes need {needed} buses");
        }
    }
    check_budget(&rig).map_err(|e| CliError::Input(e.to_string()))?;
    Ok(())
}

#[derive(Args)]
pub struct DbcArgs {
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Output DBC file.
    #[arg(short = 'o', long = "output", value_name = "rig.dbc")]
    pub output: PathBuf,
}

/// `vpg rig dbc`: a DBC that decodes every frame the rig sends.
pub fn dbc(a: DbcArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let inputs: Vec<NamedPath> = a.rig.as_deref().map(|p| ("--rig", p)).into_iter().collect();
    refuse_output_over_input(&inputs, &[("-o", &a.output)])?;
    let rig = load_rig(&a.rig)?;
    let text = rig_io::dbc::rig_dbc(&rig);
    write_atomic(&a.output, text.as_bytes())?;
    // Counted in the text: NMT, SYNC, the controller's heartbeat, and per node RPDO1,
    // TPDO1, SDO request and response, heartbeat, EMCY.
    let messages = text.lines().filter(|l| l.starts_with("BO_ ")).count();
    if g.json {
        print_json(
            &json!({"dbc": a.output.display().to_string(), "messages": messages,
            "nodes": rig.actuators.len()}),
        );
    } else {
        println!("wrote {} ({messages} messages)", a.output.display());
    }
    Ok(())
}

#[derive(Args)]
pub struct EdsArgs {
    /// Node ID of the drive (an actuator of the rig).
    #[arg(long)]
    pub node: u8,
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    /// Output EDS file.
    #[arg(short = 'o', long = "output", value_name = "drive.eds")]
    pub output: PathBuf,
}

/// `vpg rig eds`: the EDS (CiA 306) of the virtual drive at node N, the dictionary its SDO
/// server answers from.
pub fn eds(a: EdsArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let rig = load_rig(&a.rig)?;
    let Some(act) = rig.actuators.iter().find(|x| x.node == a.node) else {
        let nodes: Vec<String> = rig.actuators.iter().map(|x| x.node.to_string()).collect();
        return Err(CliError::Usage(format!(
            "--node {}: rig {} has no actuator with that node (nodes: {})",
            a.node,
            rig.rig.name,
            nodes.join(", ")
        )));
    };
    let b = rig.bus_index(&act.bus).expect("validated rig");
    let drive = rig_io::drive::VirtualDrive::for_actuator(act, rig.dt_s(), rig.buses[b].fd);
    let eds = rig_io::drive_od::eds(drive.od());
    let text = rig_io::eds::write_eds(&eds).map_err(|e| CliError::Failed(e.to_string()))?;
    write_atomic(&a.output, text.as_bytes())?;
    let objects = drive.od().objects().len();
    let entries = drive.od().len();
    if g.json {
        print_json(
            &json!({"eds": a.output.display().to_string(), "node": a.node,
            "actuator": act.name, "objects": objects, "entries": entries}),
        );
    } else {
        println!(
            "wrote {} (node {}, actuator {}: {objects} objects, {entries} entries)",
            a.output.display(),
            a.node,
            act.name
        );
    }
    Ok(())
}

#[derive(Args)]
pub struct ActuatorsArgs {
    /// Bus: `socketcan:IFACE` (several buses: `socketcan:IF1,IF2` in [[bus]] order).
    #[arg(long)]
    pub bus: String,
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[arg(long, value_name = "RIG.toml")]
    pub rig: Option<PathBuf>,
    #[arg(long, value_name = "SPEC", help = INJECT_HELP)]
    pub inject: Option<String>,
    /// Write every frame the actuators receive and send to FILE in candump log format.
    #[arg(long, value_name = "FILE")]
    pub capture: Option<PathBuf>,
    /// End after this many seconds without a frame from any controller (0: never; the
    /// process then ends on SIGINT/SIGTERM only). With no controller at all in that time
    /// it is a failure (exit 1); after one or more tests an ordinary end. NMT stop does not
    /// end it: the drives wait stopped for the next test, as a rig's do.
    #[arg(long, default_value_t = 0.0)]
    pub idle_timeout_s: f64,
    /// The drives' clock. `realtime`: their physics, watchdogs and heartbeats advance every
    /// cycle period of wall time, SYNC only latches setpoints and samples feedback.
    /// `stepped` (for a `vpg rig run --clock stepped` controller): one period per SYNC and
    /// never from the wall clock (unless `--sync-timeout-s`), so a two-process run is
    /// deterministic however the host stalls; heartbeats count on SYNC, before the first
    /// SYNC on the drives' own timer.
    #[arg(
        long,
        value_enum,
        default_value = "realtime",
        hide_possible_values = true
    )]
    pub clock: ClockArg,
    /// Stepped clock only: after this many seconds without SYNC the wall clock takes over
    /// the drives (their watchdogs then fault a silent controller's drives). Off by default:
    /// a stepped drive waits for SYNC however long it takes.
    #[arg(long, value_name = "S")]
    pub sync_timeout_s: Option<f64>,
    /// Heartbeat consumer: report a controller whose heartbeat has been missing this long
    /// (wall time, s). Reported only: it never advances a stepped drive.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub controller_timeout_s: f64,
    /// The model of the car standing on the wheel pans (as `vpg rig run --model`): each
    /// road-mode drive carries its corner, as the in-process rig of `--bus loopback` does.
    /// Without it the drives carry a default corner. A rig whose actuators carry a vehicle
    /// (`specimen = "vehicle"`, rigs/vehicle-4poster.toml) puts the whole modal car on the
    /// pans and needs it.
    #[arg(long, value_name = "MODEL")]
    pub model: Option<PathBuf>,
    /// Tire model of the vehicle on the pans (`specimen = "vehicle"`); the point tire as
    /// for `vpg rig play` and `vpg rig iterate`.
    #[arg(long, value_enum, default_value = "point")]
    pub tire: TireArg,
}

/// `vpg rig actuators`: the virtual rig hardware as its own process, serving one test after
/// another ([`rig_io::virtual_rig::serve`]) until SIGINT/SIGTERM or the idle timeout.
pub fn actuators(a: ActuatorsArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if let (Some(rig), Some(capture)) = (&a.rig, &a.capture) {
        refuse_output_over_input(&[("--rig", rig)], &[("--capture", capture)])?;
    }
    let rig = load_rig(&a.rig)?;
    check_budget(&rig).map_err(|e| CliError::Input(e.to_string()))?;
    let spec = parse_bus(&a.bus)?;
    let BusSpec::SocketCan(ifaces) = spec else {
        return Err(CliError::Usage(
            "--bus: the actuator process needs socketcan:IFACE (loopback runs in-process with `vpg rig run --bus loopback`)".into(),
        ));
    };
    if !(a.idle_timeout_s.is_finite() && a.idle_timeout_s >= 0.0) {
        return Err(CliError::Usage(
            "--idle-timeout-s: expected a number >= 0".into(),
        ));
    }
    let stepped = matches!(a.clock, ClockArg::Stepped);
    let sync_timeout = match a.sync_timeout_s {
        None => None,
        Some(_) if !stepped => {
            return Err(CliError::Usage(
                "--sync-timeout-s applies to --clock stepped only (realtime drives always run on the wall clock)".into(),
            ));
        }
        // The controller's clock probe listens 0.35 s after one SYNC: a shorter timeout
        // would pass the drives for realtime ones.
        Some(t) if t.is_finite() && t >= 0.5 => Some(Duration::from_secs_f64(t)),
        Some(t) => {
            return Err(CliError::Usage(format!(
                "--sync-timeout-s {t}: expected at least 0.5 s (the controller tells stepped drives by their silence for 0.35 s after a SYNC)"
            )));
        }
    };
    if !(a.controller_timeout_s.is_finite() && a.controller_timeout_s > 0.0) {
        return Err(CliError::Usage(
            "--controller-timeout-s: expected a positive number of seconds".into(),
        ));
    }
    let controller_timeout = Duration::from_secs_f64(a.controller_timeout_s);
    if a.model.is_none()
        && rig
            .actuators
            .iter()
            .any(|x| x.specimen == rig_io::rig::SpecimenKind::Vehicle)
    {
        return Err(CliError::Usage(format!(
            "rig {}: its actuators carry a vehicle (specimen = \"vehicle\"): give the car with --model MODEL",
            rig.rig.name
        )));
    }
    // The car on the pans, mapped like the controller maps it.
    let carried = match &a.model {
        None => None,
        Some(path) => {
            let bytes = crate::cli::read_input(path)?;
            let model = rt_core::model::Model::decode(&bytes)
                .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
            let wheels: Vec<&str> = model.wheels.iter().map(|w| w.name.as_str()).collect();
            let dampers: Vec<&str> = model.dampers.iter().map(|d| d.name.as_str()).collect();
            let roles = rig_io::runtime::channel_roles(&rig, &wheels, &dampers)
                .map_err(|e| CliError::Input(e.to_string()))?;
            Some((model, roles))
        }
    };
    let names: Vec<&str> = ifaces.split(',').collect();
    if names.len() != rig.buses.len() {
        return Err(CliError::Usage(format!(
            "--bus names {} interface(s) but the rig has {} bus(es)",
            names.len(),
            rig.buses.len()
        )));
    }
    let rules = match &a.inject {
        Some(s) => {
            rig_io::bus::inject::parse_spec(s).map_err(|e| CliError::Usage(e.to_string()))?
        }
        None => Vec::new(),
    };
    let capture_log: rig_io::bus::capture::CaptureLog = Default::default();
    let buses = rig_io::virtual_rig::open_buses(
        &rig,
        &names,
        &rules,
        a.capture.as_ref().map(|_| &capture_log),
    )
    .map_err(bus_error)?;
    let mut vr = VirtualRig::new(&rig, buses).tick_on_sync(stepped);
    if let Some((model, roles)) = &carried {
        vr.carry(model, roles, tire_kind(a.tire))
            .map_err(|e| CliError::Input(e.to_string()))?;
    }
    vr.boot();
    if !g.quiet && !g.json {
        eprintln!(
            "vpg rig actuators: {} node(s) of rig {} on {} ({} clock); serving controllers until SIGINT/SIGTERM{}",
            rig.actuators.len(),
            rig.rig.name,
            ifaces,
            if stepped { "stepped" } else { "realtime" },
            if a.idle_timeout_s > 0.0 {
                format!(" or {} s without a controller frame", a.idle_timeout_s)
            } else {
                String::new()
            }
        );
    }
    let opts = rig_io::virtual_rig::ServeOptions {
        period: Duration::from_secs_f64(rig.dt_s()),
        stepped,
        sync_timeout,
        controller_timeout,
        idle_timeout: (a.idle_timeout_s > 0.0).then(|| Duration::from_secs_f64(a.idle_timeout_s)),
    };
    let quiet = g.quiet;
    let served = rig_io::virtual_rig::serve(&mut vr, &opts, &mut |n| {
        if quiet {
            return;
        }
        match n {
            rig_io::virtual_rig::ServeNote::ControllerSilent {
                after_syncs,
                timeout_s,
                holding,
            } => eprintln!(
                "vpg rig actuators: the controller is silent: no heartbeat (node {MASTER_NODE}) for {timeout_s:.2} s of wall time after {after_syncs} SYNCs{}",
                if holding {
                    "; the stepped drives hold their state until SYNC resumes"
                } else {
                    ""
                }
            ),
            rig_io::virtual_rig::ServeNote::ControllerBack { silent_s } => eprintln!(
                "vpg rig actuators: the controller is back after {silent_s:.2} s without heartbeat (wall time)"
            ),
        }
    })
    .map_err(|e| match e {
        rig_io::virtual_rig::ServeError::Bus(e) => CliError::Failed(e.to_string()),
        e => CliError::Failed(e.to_string()),
    })?;
    let reason = served.end.as_str();
    let silences: Vec<serde_json::Value> = served
        .silences
        .iter()
        .map(|s| json!({"after_syncs": s.after_syncs, "silent_s": s.silent_s}))
        .collect();
    let (timer_ticks, late_resyncs, master_hb_seen) = (
        served.timer_ticks,
        served.late_resyncs,
        served.controller_heartbeats,
    );
    // Captured frames (the wrappers are inside the virtual rig): write them now.
    let mut capture_lines = 0usize;
    if let Some(path) = &a.capture {
        let mut text = String::new();
        let lines = capture_log
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        for line in lines {
            text.push_str(&line);
            text.push('\n');
            capture_lines += 1;
        }
        write_atomic(path, text.as_bytes())?;
    }
    let nodes: Vec<serde_json::Value> = vr
        .drives
        .iter()
        .map(|(_, d)| {
            json!({"node": d.cfg.node, "nmt": format!("{:?}", d.nmt_state()),
            "drive": format!("{:?}", d.drive_state()), "syncs": d.stats.syncs,
            "ticks": d.stats.ticks,
            "setpoints": d.stats.setpoints, "bad_frames": d.stats.bad_frames,
            "emcys": d.stats.emcys, "position_m": d.position_m(), "force_n": d.force_n(),
            "fault_code": d.fault_code(), "actuator_name": d.actuator_name(),
            "sdo_aborts": d.sdo_aborts()})
        })
        .collect();
    if g.json {
        print_json(
            &json!({"reason": reason, "nodes": nodes, "capture_frames": capture_lines,
            "clock": if stepped { "stepped" } else { "realtime" }, "timer_ticks": timer_ticks,
            "late_resyncs": late_resyncs, "controller_silences": silences,
            "controller_heartbeats": master_hb_seen, "power_cycles": vr.power_cycles,
            "sync_timeout_s": a.sync_timeout_s}),
        );
    } else {
        println!("vpg rig actuators: stopped ({reason})");
        for (_, d) in &vr.drives {
            println!(
                "  node {}: {:?}/{:?}, {} SYNCs, {} setpoints, {} bad frames, {} EMCYs, at {:.4} m, {:.0} N",
                d.cfg.node,
                d.nmt_state(),
                d.drive_state(),
                d.stats.syncs,
                d.stats.setpoints,
                d.stats.bad_frames,
                d.stats.emcys,
                d.position_m(),
                d.force_n()
            );
        }
    }
    if served.end == rig_io::virtual_rig::ServeEnd::NoController {
        return Err(CliError::Failed(format!(
            "no controller appeared within {} s",
            a.idle_timeout_s
        )));
    }
    Ok(())
}

/// The event log of a run (each fault and supervisor action with its cycle, as the
/// executive logged them), for the JSON report.
pub fn events_json(events: &[rt_core::log::LogEvent], lost: u64) -> serde_json::Value {
    let events: Vec<serde_json::Value> = events
        .iter()
        .map(|e| {
            let (event, fault) = if e.is_fault() {
                ("fault", Some(e.name()))
            } else {
                (e.name(), None)
            };
            let channel = u8::try_from(e.channel).ok();
            json!({"cycle": e.cycle, "channel": channel, "event": event, "fault": fault, "detail": e.detail})
        })
        .collect();
    json!({"events": events, "lost": lost})
}

/// The response check of a run (measured feedback against the model-predicted response,
/// per channel), for the JSON report, and its tolerance events.
pub fn response_report(conn: &mut RigConnection) -> serde_json::Value {
    let q = |r: &rig_io::response::QuantityReport| {
        json!({"samples": r.samples, "rms": r.rms, "peak": r.peak,
        "correlation": r.correlation, "tolerance": r.tolerance, "moving_rms": r.moving_rms,
        "crossings": r.crossings, "peak_cycle": r.peak_cycle, "max_moving_rms": r.max_moving_rms,
        "samples_beyond_tolerance": r.samples_beyond_tolerance})
    };
    let m = conn.master_mut().response_mut();
    let channels: Vec<serde_json::Value> = m
        .report()
        .iter()
        .map(|c| json!({"channel": c.channel, "position_m": q(&c.position), "force_n": c.force.as_ref().map(q)}))
        .collect();
    let mut events = Vec::new();
    while let Some(e) = m.pop_event() {
        events.push(json!({"cycle": e.cycle, "channel": e.channel,
            "quantity": e.quantity.as_str(), "rms": e.rms, "tolerance": e.tolerance,
            "event": if e.fault { "fault" } else { "warning" }}));
    }
    let action = match m.action() {
        rig_io::rig::ResponseAction::Warn => "warn",
        rig_io::rig::ResponseAction::Fault => "fault",
    };
    json!({"action": action, "channels": channels, "events": events, "events_lost": m.events_lost()})
}

/// Human-readable lines of [`response_report`].
pub fn response_lines(r: &serde_json::Value) -> Vec<String> {
    let mut out = Vec::new();
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let corr = |v: &serde_json::Value| {
        v.as_f64()
            .map(|c| format!("{c:.3}"))
            .unwrap_or_else(|| "-".into())
    };
    for c in r["channels"].as_array().into_iter().flatten() {
        let p = &c["position_m"];
        let mut line = format!(
            "  response {}: position error rms/peak {:.3}/{:.3} mm (corr {}, tol {:.3} mm)",
            c["channel"].as_str().unwrap_or("?"),
            1e3 * f(&p["rms"]),
            1e3 * f(&p["peak"]),
            corr(&p["correlation"]),
            1e3 * f(&p["tolerance"])
        );
        let fo = &c["force_n"];
        if !fo.is_null() {
            line.push_str(&format!(
                ", force error rms/peak {:.0}/{:.0} N (corr {}, tol {:.0} N)",
                f(&fo["rms"]),
                f(&fo["peak"]),
                corr(&fo["correlation"]),
                f(&fo["tolerance"])
            ));
        }
        out.push(line);
    }
    for e in r["events"].as_array().into_iter().flatten() {
        out.push(format!(
            "  {}: channel {} {} response error {:.4} beyond tolerance {:.4} at cycle {}",
            e["event"].as_str().unwrap_or("?"),
            e["channel"],
            e["quantity"].as_str().unwrap_or("?"),
            f(&e["rms"]),
            f(&e["tolerance"]),
            e["cycle"]
        ));
    }
    out
}
