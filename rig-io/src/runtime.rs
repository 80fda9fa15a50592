//! The rig runtime: what `vpg rig run` needs to put a rig between the plant and the wire.
//! From a rig configuration it builds the plant's channel roles, the safety supervisor with
//! the rig's limits and thresholds, and the controller's bus connection (in-process
//! loopback with the virtual rig, or SocketCAN interfaces), optionally behind fault
//! injection.

use crate::bus::inject::{Inject, InjectError, InjectStats, parse_spec};
use crate::bus::socketcan::SocketCanBus;
use crate::bus::{Bus, BusError, BusSpec};
use crate::clock_probe;
use crate::master::{CanRig, RigStats};
use crate::rig::{RigConfig, RigMode, SpecimenKind};
use crate::virtual_rig::LoopbackRig;
use rt_core::io::{ChannelRole, Fault, Feedback, MAX_CHANNELS, RigBus, Setpoints};
use rt_core::supervisor::{ChannelLimits, SafetySupervisor, WatchdogConfig};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Stepped runs over a real bus: how long the controller waits (wall time) for the
/// drives' feedback to each SYNC before it counts the feedback as lost.
pub const STEPPED_FEEDBACK_WAIT: Duration = Duration::from_secs(5);

/// Why a rig cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error(
        "rig {rig}: actuator {actuator} plays channel {channel:?}, but the model has no {what} of that name (it has: {have})"
    )]
    UnknownChannel {
        rig: String,
        actuator: String,
        channel: String,
        what: &'static str,
        have: String,
    },
    #[error("rig {rig}: {n} actuators, at most {MAX_CHANNELS} are supported")]
    TooManyChannels { rig: String, n: usize },
    #[error("rig {rig}: the supervisor refused the limits: {what}")]
    Supervisor { rig: String, what: String },
    #[error(
        "rig {rig} has {buses} buses but the bus spec names {ifaces} interface(s): use socketcan:IF1,IF2,... in [[bus]] order"
    )]
    BusCount {
        rig: String,
        buses: usize,
        ifaces: usize,
    },
    #[error("socketcan:{buses}: {what}")]
    ClockMismatch { buses: String, what: String },
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Inject(#[from] InjectError),
    #[error(transparent)]
    Budget(#[from] crate::budget::OverBudget),
    #[error("socketcan:{buses}: boot-up configuration: {source}")]
    Boot {
        buses: String,
        #[source]
        source: Box<crate::boot::BootError>,
    },
}

/// The model channel each actuator plays, in actuator order. Road mode: a wheel name
/// (wheel pan under that tire); hil mode: a damper name (its stroke imposed, the measured
/// force fed back in place of the model's damper).
pub fn channel_roles(
    rig: &RigConfig,
    wheels: &[&str],
    dampers: &[&str],
) -> Result<heapless::Vec<ChannelRole, MAX_CHANNELS>, RuntimeError> {
    let mut out = heapless::Vec::new();
    if rig.actuators.len() > MAX_CHANNELS {
        return Err(RuntimeError::TooManyChannels {
            rig: rig.rig.name.clone(),
            n: rig.actuators.len(),
        });
    }
    for a in &rig.actuators {
        let unknown = |what, have: &[&str]| RuntimeError::UnknownChannel {
            rig: rig.rig.name.clone(),
            actuator: a.name.clone(),
            channel: a.channel.clone(),
            what,
            have: have.join(", "),
        };
        let role = match (rig.rig.mode, a.specimen) {
            (RigMode::Hil, SpecimenKind::Damper) => {
                let d = dampers
                    .iter()
                    .position(|d| *d == a.channel)
                    .ok_or_else(|| unknown("damper", dampers))?;
                ChannelRole::DamperStroke {
                    damper: d,
                    force_feedback: true,
                }
            }
            _ => {
                let w = wheels
                    .iter()
                    .position(|w| *w == a.channel)
                    .ok_or_else(|| unknown("wheel", wheels))?;
                ChannelRole::WheelPan { wheel: w }
            }
        };
        let _ = out.push(role);
    }
    Ok(out)
}

/// The safety supervisor for a rig: its limits and watchdog thresholds.
pub fn supervisor_for(rig: &RigConfig) -> Result<SafetySupervisor, RuntimeError> {
    let limits: Vec<ChannelLimits> = rig
        .actuators
        .iter()
        .map(|a| ChannelLimits {
            neutral_m: a.neutral_m,
            stroke_m: a.stroke_m,
            max_velocity_mps: a.max_velocity_mps,
            max_acceleration_mps2: a.max_acceleration_mps2,
            max_force_n: a.max_force_n,
        })
        .collect();
    let start: Vec<f64> = rig.actuators.iter().map(|a| a.neutral_m).collect();
    let s = &rig.supervisor;
    let cfg = WatchdogConfig {
        stale_feedback_cycles: s.stale_feedback_cycles,
        startup_grace_cycles: 50,
        overrun_limit: s.overrun_limit.min(64),
        overrun_window_cycles: s.overrun_window_cycles,
        ramp_timeout_cycles: s.ramp_timeout_cycles,
        neutral_tolerance_m: s.neutral_tolerance_m,
    };
    SafetySupervisor::new(&limits, &start, cfg, rig.dt_s()).map_err(|e| RuntimeError::Supervisor {
        rig: rig.rig.name.clone(),
        what: format!("{e:?}"),
    })
}

/// Fault-injection statistics shared with the caller (the wrapped buses move into the RT
/// thread).
pub type SharedInjectStats = Arc<Mutex<Vec<InjectStats>>>;

/// A bus wrapper that publishes its injector's statistics when dropped.
struct Reporting {
    inner: Inject<Box<dyn Bus>>,
    slot: usize,
    shared: SharedInjectStats,
}

impl Bus for Reporting {
    fn send(&mut self, f: &crate::Frame) -> Result<(), BusError> {
        self.inner.send(f)
    }
    fn recv(&mut self) -> Result<Option<crate::bus::BusEvent>, BusError> {
        let ev = self.inner.recv()?;
        if ev.is_none() {
            // Once per drained cycle; never blocks the loop (a busy lock skips an update).
            self.publish();
        }
        Ok(ev)
    }
    fn wait(&mut self, t: Duration) -> Result<Option<crate::bus::BusEvent>, BusError> {
        self.inner.wait(t)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
}

impl Reporting {
    fn publish(&self) {
        if let Ok(mut v) = self.shared.try_lock()
            && self.slot < v.len()
        {
            v[self.slot] = self.inner.stats();
        }
    }
}

impl Drop for Reporting {
    fn drop(&mut self) {
        if let Ok(mut v) = self.shared.lock()
            && self.slot < v.len()
        {
            v[self.slot] = self.inner.stats();
        }
    }
}

/// The controller's connection to the rig.
pub enum RigConnection {
    /// In-process virtual rig over loopback buses.
    Loopback(Box<LoopbackRig>),
    /// SocketCAN interfaces (the virtual actuators run in another process, or real drives).
    Can(Box<CanRig>),
}

impl RigConnection {
    /// Opens the rig's buses per `spec`, with `inject` (the `--inject` grammar) between the
    /// controller and every bus. `stepped`: wait (bounded) for each cycle's feedback on
    /// SocketCAN so that two-process stepped runs are deterministic. Refuses a rig over its
    /// bus budget. On SocketCAN every node is reset (NMT Reset Node, [`crate::boot::reset_nodes`]),
    /// then, before NMT start, every drive is checked and configured over
    /// SDO ([`crate::boot`]; a wrong drive is refused naming node and object), then the
    /// drives' clock is probed ([`clock_probe`]).
    pub fn open(
        rig: &RigConfig,
        spec: &BusSpec,
        inject: Option<&str>,
        stepped: bool,
    ) -> Result<(Self, SharedInjectStats), RuntimeError> {
        crate::budget::check_budget(rig)?;
        let rules = match inject {
            Some(s) => parse_spec(s)?,
            None => Vec::new(),
        };
        let shared: SharedInjectStats =
            Arc::new(Mutex::new(vec![InjectStats::default(); rig.buses.len()]));
        let wrap = |i: usize, b: Box<dyn Bus>| -> Box<dyn Bus> {
            if rules.is_empty() {
                b
            } else {
                Box::new(Reporting {
                    inner: Inject::new(b, rules.clone()),
                    slot: i,
                    shared: shared.clone(),
                })
            }
        };
        let conn = match spec {
            BusSpec::Loopback => RigConnection::Loopback(Box::new(LoopbackRig::new(rig, wrap))),
            BusSpec::SocketCan(ifaces) => {
                let names: Vec<&str> = ifaces.split(',').collect();
                if names.len() != rig.buses.len() {
                    return Err(RuntimeError::BusCount {
                        rig: rig.rig.name.clone(),
                        buses: rig.buses.len(),
                        ifaces: names.len(),
                    });
                }
                let mut raw: Vec<Box<SocketCanBus>> = Vec::new();
                for (b, name) in rig.buses.iter().zip(&names) {
                    let filters = CanRig::filters_for(rig, &b.name);
                    raw.push(Box::new(SocketCanBus::open(name, b.fd, &filters)?));
                }
                // Every node reset to its boot state first (a test left them stopped),
                // then, before NMT start: every drive checked (type, identity) and configured
                // over SDO (PDOs, CSP mode, heartbeats, limits), at configure time.
                crate::boot::reset_nodes(rig, &mut raw, crate::boot::BOOT_UP_TIMEOUT)?;
                let boot = crate::boot::configure(rig, &mut raw, stepped, crate::boot::SDO_TIMEOUT)
                    .map_err(|source| RuntimeError::Boot {
                        buses: ifaces.clone(),
                        source: Box::new(source),
                    })?;
                // Then: the drives' clock must be the controller's. Long enough to hear the
                // slowest heartbeat producer of the rig.
                let hb = Duration::from_secs_f64(rig.heartbeat_period_s().1);
                let nodes = clock_probe::probe(rig, &mut raw, hb);
                let after_s = (hb.as_secs_f64() * clock_probe::AFTER_PERIODS).max(0.0);
                // Only our virtual drives have a clock the controller chooses (`vpg rig
                // actuators --clock`); any other drive keeps its own timer for heartbeats
                // whatever the controller does, so a mismatch is reported, not refused.
                let (ours, others): (Vec<_>, Vec<_>) = nodes
                    .into_iter()
                    .partition(|n| boot.iter().any(|b| b.node == n.node && b.virtual_drive));
                clock_probe::check(stepped, &ours, after_s).map_err(|what| {
                    RuntimeError::ClockMismatch {
                        buses: ifaces.clone(),
                        what,
                    }
                })?;
                let mut warnings = Vec::new();
                if let Err(what) = clock_probe::check(stepped, &others, after_s) {
                    warnings.push(format!(
                        "drives that are not vpg virtual drives: {what}; a {} run is as deterministic as their process data is tied to SYNC",
                        if stepped { "stepped" } else { "realtime" }
                    ));
                }
                let mut buses = Vec::new();
                for (i, bus) in raw.into_iter().enumerate() {
                    buses.push(wrap(i, bus as Box<dyn Bus>));
                }
                let mut m = CanRig::new(rig, buses).with_boot(boot, warnings);
                if stepped {
                    // Long enough for any stall of a loaded host (a stepped run must give
                    // the same bytes whatever the host does); a drive that stays silent
                    // this long is lost, and the run stops on stale feedback.
                    m = m.with_feedback_wait(STEPPED_FEEDBACK_WAIT);
                }
                RigConnection::Can(Box::new(m))
            }
        };
        Ok((conn, shared))
    }

    pub fn master(&self) -> &CanRig {
        match self {
            RigConnection::Loopback(l) => &l.master,
            RigConnection::Can(c) => c,
        }
    }
    pub fn master_mut(&mut self) -> &mut CanRig {
        match self {
            RigConnection::Loopback(l) => &mut l.master,
            RigConnection::Can(c) => c,
        }
    }
    pub fn stats(&self) -> RigStats {
        self.master().stats
    }
    /// NMT stop of every node (after the supervisor's `Finished`).
    pub fn stop_nodes(&mut self) {
        match self {
            RigConnection::Loopback(l) => {
                l.master.stop_nodes();
                let _ = l.rig.pump();
            }
            RigConnection::Can(c) => c.stop_nodes(),
        }
    }
}

impl RigBus for RigConnection {
    fn read(&mut self, cycle: u64, fb: &mut Feedback) {
        match self {
            RigConnection::Loopback(l) => l.read(cycle, fb),
            RigConnection::Can(c) => c.read(cycle, fb),
        }
    }
    fn write(&mut self, cycle: u64, sp: &Setpoints) {
        match self {
            RigConnection::Loopback(l) => l.write(cycle, sp),
            RigConnection::Can(c) => c.write(cycle, sp),
        }
    }
    fn poll_fault(&mut self) -> Option<Fault> {
        match self {
            RigConnection::Loopback(l) => l.poll_fault(),
            RigConnection::Can(c) => c.poll_fault(),
        }
    }
}
