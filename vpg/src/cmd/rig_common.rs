//! What the rig commands share: the tire and clock arguments, and the controller's bus
//! connection with the exit codes of its failures (`--bus loopback|socketcan:IFACE`,
//! `--inject SPEC`). Its own module so that `rig`, `rig_io`, `rig_play` and `rig_iterate`
//! import it and not each other.

use clap::ValueEnum;
use rig_io::bus::BusSpec;
use rig_io::rig::RigConfig;
use rig_io::runtime::{RigConnection, SharedInjectStats};
use rt_core::exec::ClockKind;
use rt_core::tire::TireKind;

use crate::cli::CliError;

pub const INJECT_HELP: &str = "Fault injection between the controller and the bus: RULE[;RULE...], \
RULE = KIND[:KEY=VALUE,...]; KIND drop|dup|delay|reorder|crc|counter|dlc|unknown|silence|errframe; \
keys id=COBID node=N from=CYCLE until=CYCLE every=N cycles=N (delay) by=N (counter) \
type=busoff|passive|warning|overflow (errframe). Cycles count SYNC frames. \
Example: crc:node=2,from=100,until=110;silence:node=3,from=500";

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum TireArg {
    /// Radial spring-damper under the rim centre (UA-Tire-like).
    Point,
    /// Rigid-ring belt on the tandem-cam effective road, MF longitudinal force.
    Ring,
    /// Flexible ring of belt segments with tread elements on the raw road.
    Flex,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ClockArg {
    /// Absolute 1 ms deadlines (clock_nanosleep), SCHED_FIFO when permitted.
    Realtime,
    /// Virtual clock: as fast as possible, bit-identical logs for the same inputs.
    Stepped,
}

/// The rt-core tire of a `--tire` argument.
pub fn tire_kind(t: TireArg) -> TireKind {
    match t {
        TireArg::Point => TireKind::Point,
        TireArg::Ring => TireKind::Ring,
        TireArg::Flex => TireKind::Flex,
    }
}

/// The rt-core clock of a `--clock` argument.
pub fn clock_kind(c: ClockArg) -> ClockKind {
    match c {
        ClockArg::Realtime => ClockKind::Realtime,
        ClockArg::Stepped => ClockKind::Stepped,
    }
}

pub fn parse_bus(s: &str) -> Result<BusSpec, CliError> {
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
