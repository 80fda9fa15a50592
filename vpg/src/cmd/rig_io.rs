//! `vpg rig actuators`, `vpg rig budget`, `vpg rig dbc`, `vpg rig eds`: the rig-io side of `vpg rig`, and
//! the bus connection that `vpg rig run` uses (`--bus loopback|socketcan:IFACE`,
//! `--inject SPEC`).

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use rig_io::budget::{bus_loads, buses_needed, check_budget};
use rig_io::bus::socketcan::SocketCanBus;
use rig_io::bus::{Bus, BusSpec};
use rig_io::candump;
use rig_io::canopen::{COB_HEARTBEAT, COB_NMT, COB_RPDO1, COB_SYNC, MASTER_NODE};
use rig_io::rig::RigConfig;
use rig_io::runtime::{RigConnection, SharedInjectStats};
use rig_io::virtual_rig::VirtualRig;
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, print_json, refuse_output_over_input, write_atomic,
};

const INJECT_HELP: &str = "Fault injection between the controller and the bus: RULE[;RULE...], \
RULE = KIND[:KEY=VALUE,...]; KIND drop|dup|delay|reorder|crc|counter|dlc|unknown|silence|errframe; \
keys id=COBID node=N from=CYCLE until=CYCLE every=N cycles=N (delay) by=N (counter) \
type=busoff|passive|warning|overflow (errframe). Cycles count SYNC frames. \
Example: crc:node=2,from=100,until=110;silence:node=3,from=500";

fn load_rig(path: &Option<PathBuf>) -> Result<RigConfig, CliError> {
    RigConfig::load(path.as_deref()).map_err(|e| CliError::Input(e.to_string()))
}

fn parse_bus(s: &str) -> Result<BusSpec, CliError> {
    s.parse::<BusSpec>()
        .map_err(|e| CliError::Usage(format!("--bus: {e}")))
}

/// The controller's rig connection for `vpg rig run`: checks the budget, opens the buses,
/// wraps them with `--inject`.
pub fn open_connection(
    rig: &RigConfig,
    bus: &str,
    inject: Option<&str>,
    stepped: bool,
) -> Result<(RigConnection, SharedInjectStats), CliError> {
    let spec = parse_bus(bus)?;
    RigConnection::open(rig, &spec, inject, stepped).map_err(|e| match e {
        rig_io::runtime::RuntimeError::Inject(e) => CliError::Usage(e.to_string()),
        rig_io::runtime::RuntimeError::Bus(e) => bus_error(e),
        // A drive that does not answer, or refuses a write, is a failed start (1); a drive
        // of the wrong type, identity or mode is the wrong rig for the config (2).
        e @ rig_io::runtime::RuntimeError::Boot { .. } => match &e {
            rig_io::runtime::RuntimeError::Boot { source, .. } if !source.is_mismatch() => {
                CliError::Failed(e.to_string())
            }
            _ => CliError::Input(e.to_string()),
        },
        e => CliError::Input(e.to_string()),
    })
}

/// A bus failure as a command error: an interface that cannot be opened is bad input (the
/// `--bus` names what is not there, exit 2), with the way to get a virtual one; a bus that
/// fails once open is a failed job (exit 1).
pub fn bus_error(e: rig_io::bus::BusError) -> CliError {
    match e {
        rig_io::bus::BusError::Open { .. } => CliError::Input(format!(
            "{e} (check `ip link show`; for a virtual CAN bus run the command under \
             `scripts/with-vcan`, which brings up vcan0, or `ip link add dev vcan0 type vcan && \
             ip link set up vcan0` where the kernel has the vcan module)"
        )),
        e => CliError::Failed(e.to_string()),
    }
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
}

/// `vpg rig budget`: worst-case load of every bus; exit 2 when a bus is over its limit.
pub fn budget(a: BudgetArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let rig = load_rig(&a.rig)?;
    let loads = bus_loads(&rig);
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
    /// Give up when no controller appears within this many seconds (0: wait forever).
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
    pub clock: crate::cmd::rig::ClockArg,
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
    pub tire: crate::cmd::rig::TireArg,
}

/// `vpg rig actuators`: the virtual rig hardware as its own process, until SIGINT/SIGTERM
/// or an NMT stop of every node.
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
    let stepped = matches!(a.clock, crate::cmd::rig::ClockArg::Stepped);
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
    let capture_log: CaptureLog = Default::default();
    let mut buses: Vec<Box<dyn Bus>> = Vec::new();
    for (b, name) in rig.buses.iter().zip(&names) {
        let mut filters = vec![
            (COB_NMT, 0x7FF),
            (COB_SYNC, 0x7FF),
            (COB_HEARTBEAT + MASTER_NODE as u16, 0x7FF),
        ];
        for act in rig.actuators.iter().filter(|x| x.bus == b.name) {
            filters.push((COB_RPDO1 + act.node as u16, 0x7FF));
            // SDO requests: the drives answer any standard master's reads and writes.
            filters.push((rig_io::sdo::COB_SDO_RX + act.node as u16, 0x7FF));
        }
        let bus = SocketCanBus::open(name, b.fd, &filters).map_err(bus_error)?;
        let bus: Box<dyn Bus> = if rules.is_empty() {
            Box::new(bus)
        } else {
            Box::new(rig_io::bus::inject::Inject::new(bus, rules.clone()))
        };
        let bus: Box<dyn Bus> = match &a.capture {
            Some(_) => Box::new(Capturing::new(bus, name, capture_log.clone())),
            None => bus,
        };
        buses.push(bus);
    }
    rig_io::signal::install()
        .map_err(|e| CliError::Failed(format!("cannot install signal handlers: {e}")))?;
    let mut vr = VirtualRig::new(&rig, buses).tick_on_sync(stepped);
    if let Some((model, roles)) = &carried {
        vr.carry(model, roles, crate::cmd::rig::tire_kind(a.tire))
            .map_err(|e| CliError::Input(e.to_string()))?;
    }
    vr.boot();
    if !g.quiet && !g.json {
        eprintln!(
            "vpg rig actuators: {} node(s) of rig {} on {} ({} clock); waiting for the controller (SIGINT/SIGTERM or NMT stop ends)",
            rig.actuators.len(),
            rig.rig.name,
            ifaces,
            if stepped { "stepped" } else { "realtime" }
        );
    }
    let period = Duration::from_secs_f64(rig.dt_s());
    let started = Instant::now();
    let mut next_tick = started + period;
    let mut last_sync = None::<Instant>;
    let mut syncs_seen = 0u64;
    let mut timer_ticks = 0u64;
    let mut late_resyncs = 0u64;
    // Heartbeat consumer of the controller's heartbeat, in wall time.
    let mut master_hb_seen = 0u64;
    let mut last_master_hb = None::<Instant>;
    let mut silent_since = None::<(Instant, u64)>;
    let mut silences: Vec<serde_json::Value> = Vec::new();
    let reason = loop {
        if rig_io::signal::stop_requested() {
            break "signal";
        }
        // Handle frames until the next period of the drives' clock is due.
        let slice = next_tick
            .saturating_duration_since(Instant::now())
            .clamp(Duration::from_micros(50), Duration::from_millis(5))
            / vr.bus_count() as u32;
        for b in 0..vr.bus_count() {
            vr.wait_one(b, slice)
                .map_err(|e| CliError::Failed(e.to_string()))?;
            vr.pump().map_err(|e| CliError::Failed(e.to_string()))?;
        }
        let now = Instant::now();
        // SYNCs so far (each drive sees every SYNC of its bus: the most any drive saw).
        let syncs = vr
            .drives
            .iter()
            .map(|(_, d)| d.stats.syncs)
            .max()
            .unwrap_or(0);
        if syncs > syncs_seen {
            syncs_seen = syncs;
            last_sync = Some(now);
        }
        if vr.master_heartbeats > master_hb_seen {
            master_hb_seen = vr.master_heartbeats;
            let previous_hb = last_master_hb.replace(now);
            if let Some((t0, at)) = silent_since.take() {
                // The whole gap between the two heartbeats: a loaded host may notice the
                // silence late, so the time since the notice undercounts it.
                let silent_s = previous_hb.map_or_else(
                    || now.duration_since(t0).as_secs_f64() + a.controller_timeout_s,
                    |t| now.duration_since(t).as_secs_f64(),
                );
                if !g.quiet {
                    eprintln!(
                        "vpg rig actuators: the controller is back after {silent_s:.2} s without heartbeat (wall time)"
                    );
                }
                silences.push(json!({"after_syncs": at, "silent_s": silent_s}));
            }
        } else if silent_since.is_none()
            && !vr.all_stopped()
            && last_master_hb.is_some_and(|t| now.duration_since(t) > controller_timeout)
        {
            // Reported, never acted on by a stepped drive: its time is the controller's.
            silent_since = Some((now, syncs_seen));
            if !g.quiet {
                eprintln!(
                    "vpg rig actuators: the controller is silent: no heartbeat (node {MASTER_NODE}) for {:.2} s of wall time after {syncs_seen} SYNCs{}",
                    a.controller_timeout_s,
                    if stepped && sync_timeout.is_none() {
                        "; the stepped drives hold their state until SYNC resumes"
                    } else {
                        ""
                    }
                );
            }
        }
        // Stepped: SYNC is the clock, the wall clock only when told (`--sync-timeout-s`)
        // after that long a silence; before the first SYNC the heartbeat producers run on
        // the drives' own timer.
        let timer = !stepped
            || sync_timeout.is_some_and(|t| last_sync.is_some_and(|s| now.duration_since(s) > t));
        let mut n = 0;
        while now >= next_tick {
            if timer {
                vr.tick();
                timer_ticks += 1;
            } else if stepped {
                vr.tick_unsynced_heartbeats();
            }
            next_tick += period;
            n += 1;
            if n > 100 {
                // Far behind (a stalled machine): resume from now, counted.
                late_resyncs += 1;
                next_tick = now + period;
                break;
            }
        }
        if vr.stopped_after_start() {
            break "nmt_stop";
        }
        let seen_operational = vr.drives.iter().any(|(_, d)| d.stats.nmt_starts > 0);
        if a.idle_timeout_s > 0.0
            && !seen_operational
            && now.duration_since(started).as_secs_f64() > a.idle_timeout_s
        {
            break "idle_timeout";
        }
    };
    if let Some((t0, at)) = silent_since {
        silences.push(json!({"after_syncs": at,
            "silent_s": Instant::now().duration_since(t0).as_secs_f64() + a.controller_timeout_s}));
    }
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
            "controller_heartbeats": master_hb_seen,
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
    if reason == "idle_timeout" {
        return Err(CliError::Failed(format!(
            "no controller appeared within {} s",
            a.idle_timeout_s
        )));
    }
    Ok(())
}

type CaptureLog = std::sync::Arc<std::sync::Mutex<Vec<String>>>;

/// A bus that records every frame in candump log format (outside any real-time loop).
struct Capturing {
    inner: Box<dyn Bus>,
    iface: String,
    t0: Instant,
    lines: CaptureLog,
}

impl Capturing {
    fn new(inner: Box<dyn Bus>, iface: &str, lines: CaptureLog) -> Self {
        Self {
            inner,
            iface: iface.to_string(),
            t0: Instant::now(),
            lines,
        }
    }
    fn record(&self, f: &rig_io::Frame) {
        let t = self.t0.elapsed().as_secs_f64();
        if let Ok(mut l) = self.lines.lock() {
            l.push(candump::format_line(t, &self.iface, f));
        }
    }
}

impl Bus for Capturing {
    fn send(&mut self, f: &rig_io::Frame) -> Result<(), rig_io::bus::BusError> {
        self.record(f);
        self.inner.send(f)
    }
    fn recv(&mut self) -> Result<Option<rig_io::bus::BusEvent>, rig_io::bus::BusError> {
        let ev = self.inner.recv()?;
        if let Some(rig_io::bus::BusEvent::Frame(f)) = &ev {
            self.record(f);
        }
        Ok(ev)
    }
    fn wait(
        &mut self,
        t: Duration,
    ) -> Result<Option<rig_io::bus::BusEvent>, rig_io::bus::BusError> {
        let ev = self.inner.wait(t)?;
        if let Some(rig_io::bus::BusEvent::Frame(f)) = &ev {
            self.record(f);
        }
        Ok(ev)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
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
