//! The actuator process's loop (`vpg rig actuators`): the virtual rig on its SocketCAN buses,
//! serving controllers test after test, as a rig's drives stay powered between tests.
//!
//! The drives are CiA 301 nodes: NMT Stop puts them in Stopped (no PDO, no SDO, heartbeat
//! with state 0x04), NMT Start or Enter Pre-operational brings them back, NMT Reset Node /
//! Reset Communication re-initialise them; none of these ends the process. It ends on
//! SIGINT/SIGTERM, or, when asked, after a time without any frame from a controller.

use super::VirtualRig;
use crate::bus::capture::{CaptureLog, Capturing};
use crate::bus::inject::{Inject, Rule};
use crate::bus::socketcan::SocketCanBus;
use crate::bus::{Bus, BusError};
use crate::canopen::{COB_HEARTBEAT, COB_NMT, COB_RPDO1, COB_SYNC, MASTER_NODE};
use crate::rig::RigConfig;
use std::time::{Duration, Instant};

/// How the actuator process runs.
#[derive(Debug, Clone, Copy)]
pub struct ServeOptions {
    /// The drives' period (the rig's cycle).
    pub period: Duration,
    /// Stepped drives: one period per SYNC, never from the wall clock (unless
    /// `sync_timeout`); realtime drives: one period per period of wall time.
    pub stepped: bool,
    /// Stepped only: after this long without SYNC the wall clock takes over the drives.
    pub sync_timeout: Option<Duration>,
    /// The heartbeat consumer of the controller: a silence this long is reported.
    pub controller_timeout: Duration,
    /// End after this long without a frame from any controller (`None`: never). Before
    /// the first controller it is a failure ([`ServeEnd::NoController`]), after one an
    /// ordinary end ([`ServeEnd::Idle`]).
    pub idle_timeout: Option<Duration>,
}

/// Why the loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServeEnd {
    /// SIGINT or SIGTERM.
    Signal,
    /// No controller frame for the idle timeout, after at least one controller.
    Idle,
    /// No controller appeared within the idle timeout.
    NoController,
}

impl ServeEnd {
    pub fn as_str(self) -> &'static str {
        match self {
            ServeEnd::Signal => "signal",
            ServeEnd::Idle => "idle",
            ServeEnd::NoController => "idle_timeout",
        }
    }
}

/// A silence of the controller's heartbeat (wall time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Silence {
    /// SYNCs seen when it began.
    pub after_syncs: u64,
    pub silent_s: f64,
}

/// What the loop tells its owner as it runs (for the operator; the loop never prints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ServeNote {
    /// The controller's heartbeat has been missing `timeout_s` after `after_syncs` SYNCs;
    /// `holding`: the stepped drives hold their state until SYNC resumes.
    ControllerSilent {
        after_syncs: u64,
        timeout_s: f64,
        holding: bool,
    },
    /// The controller's heartbeat is back after `silent_s`.
    ControllerBack { silent_s: f64 },
}

/// The loop's account of its run.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeReport {
    pub end: ServeEnd,
    /// Periods run from the wall clock (realtime drives, or stepped after a SYNC timeout).
    pub timer_ticks: u64,
    /// Times the loop fell more than 100 periods behind and resumed from now.
    pub late_resyncs: u64,
    pub silences: Vec<Silence>,
    pub controller_heartbeats: u64,
}

/// Why the loop failed.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("cannot install signal handlers: {0}")]
    Signal(std::io::Error),
}

/// Opens the rig's buses on the interfaces `ifaces` (one per `[[bus]]`, in order) with the
/// drives' receive filters, `rules` of fault injection between bus and drives, and every
/// frame recorded into `capture` when given.
pub fn open_buses(
    rig: &RigConfig,
    ifaces: &[&str],
    rules: &[Rule],
    capture: Option<&CaptureLog>,
) -> Result<Vec<Box<dyn Bus>>, BusError> {
    let mut buses: Vec<Box<dyn Bus>> = Vec::new();
    for (b, name) in rig.buses.iter().zip(ifaces) {
        let mut filters = vec![
            (COB_NMT, 0x7FF),
            (COB_SYNC, 0x7FF),
            (COB_HEARTBEAT + MASTER_NODE as u16, 0x7FF),
        ];
        for act in rig.actuators.iter().filter(|x| x.bus == b.name) {
            filters.push((COB_RPDO1 + act.node as u16, 0x7FF));
            // SDO requests: the drives answer any standard master's reads and writes.
            filters.push((crate::sdo::COB_SDO_RX + act.node as u16, 0x7FF));
        }
        let bus = SocketCanBus::open(name, b.fd, &filters)?;
        let bus: Box<dyn Bus> = if rules.is_empty() {
            Box::new(bus)
        } else {
            Box::new(Inject::new(bus, rules.to_vec()))
        };
        buses.push(match capture {
            Some(log) => Box::new(Capturing::new(bus, name, log.clone())),
            None => bus,
        });
    }
    Ok(buses)
}

/// Runs the booted virtual rig `vr` until SIGINT/SIGTERM or the idle timeout: frames are
/// handled as they come, the drives' clock advances per `o`, the controller's heartbeat
/// is watched (silences reported through `note` and counted, never acted on).
pub fn serve(
    vr: &mut VirtualRig,
    o: &ServeOptions,
    note: &mut dyn FnMut(ServeNote),
) -> Result<ServeReport, ServeError> {
    crate::signal::install().map_err(ServeError::Signal)?;
    let period = o.period;
    let started = Instant::now();
    let mut next_tick = started + period;
    let mut last_sync = None::<Instant>;
    let mut syncs_seen = 0u64;
    let mut timer_ticks = 0u64;
    let mut late_resyncs = 0u64;
    let mut master_hb_seen = 0u64;
    let mut last_master_hb = None::<Instant>;
    let mut silent_since = None::<(Instant, u64)>;
    let mut silences = Vec::new();
    let mut frames_seen = vr.controller_frames;
    let mut last_frame = None::<Instant>;
    // SYNCs are counted per drive, and a power cycle starts the drives' counts afresh: the
    // loop counts the SYNCs it saw across power cycles.
    let mut syncs_before = 0u64;
    let mut cycles_seen = vr.power_cycles;
    let end = loop {
        if crate::signal::stop_requested() {
            // What already arrived is handled first (the controller's last NMT stop).
            vr.pump()?;
            break ServeEnd::Signal;
        }
        // Handle frames until the next period of the drives' clock is due.
        let slice = next_tick
            .saturating_duration_since(Instant::now())
            .clamp(Duration::from_micros(50), Duration::from_millis(5))
            / vr.bus_count() as u32;
        let syncs_then = max_syncs(vr);
        for b in 0..vr.bus_count() {
            vr.wait_one(b, slice)?;
            vr.pump()?;
        }
        let now = Instant::now();
        if vr.power_cycles != cycles_seen {
            cycles_seen = vr.power_cycles;
            syncs_before += syncs_then;
        }
        if vr.controller_frames != frames_seen {
            frames_seen = vr.controller_frames;
            last_frame = Some(now);
        }
        let syncs = syncs_before + max_syncs(vr);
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
                    || now.duration_since(t0).as_secs_f64() + o.controller_timeout.as_secs_f64(),
                    |t| now.duration_since(t).as_secs_f64(),
                );
                note(ServeNote::ControllerBack { silent_s });
                silences.push(Silence {
                    after_syncs: at,
                    silent_s,
                });
            }
        } else if silent_since.is_none()
            && !vr.all_stopped()
            && last_master_hb.is_some_and(|t| now.duration_since(t) > o.controller_timeout)
        {
            // Reported, never acted on by a stepped drive: its time is the controller's.
            silent_since = Some((now, syncs_seen));
            note(ServeNote::ControllerSilent {
                after_syncs: syncs_seen,
                timeout_s: o.controller_timeout.as_secs_f64(),
                holding: o.stepped && o.sync_timeout.is_none(),
            });
        }
        // Stepped: SYNC is the clock, the wall clock only when told (`sync_timeout`) after
        // that long a silence; before the first SYNC the heartbeat producers run on the
        // drives' own timer.
        let timer = !o.stepped
            || o.sync_timeout
                .is_some_and(|t| last_sync.is_some_and(|s| now.duration_since(s) > t));
        let mut n = 0;
        while now >= next_tick {
            if timer {
                vr.tick();
                timer_ticks += 1;
            } else {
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
        if let Some(idle) = o.idle_timeout {
            match last_frame {
                None if now.duration_since(started) > idle => break ServeEnd::NoController,
                Some(t) if now.duration_since(t) > idle => break ServeEnd::Idle,
                _ => {}
            }
        }
    };
    if let Some((t0, at)) = silent_since {
        silences.push(Silence {
            after_syncs: at,
            silent_s: Instant::now().duration_since(t0).as_secs_f64()
                + o.controller_timeout.as_secs_f64(),
        });
    }
    Ok(ServeReport {
        end,
        timer_ticks,
        late_resyncs,
        silences,
        controller_heartbeats: master_hb_seen,
    })
}

/// SYNCs so far (each drive sees every SYNC of its bus: the most any drive saw).
fn max_syncs(vr: &VirtualRig) -> u64 {
    vr.drives
        .iter()
        .map(|(_, d)| d.stats.syncs)
        .max()
        .unwrap_or(0)
}
