//! Which clock the drives run, told from their heartbeat pattern before the run starts.
//!
//! A realtime drive (`vpg rig actuators --clock realtime`, or any real drive) produces its
//! heartbeat (0x1017) from its own timer, SYNC or not. A stepped drive counts heartbeat
//! periods on SYNC once it has seen one, and before its first SYNC on its own timer (so it
//! is heard from before the controller starts). So the controller, before NMT start,
//! listens for a while (both kinds are heard), sends one SYNC, and listens again: a stepped
//! drive falls silent (at most one heartbeat, the one that SYNC may complete), a realtime one
//! goes on. A drive heard in neither window has no heartbeat producer; its clock cannot be
//! told and it is not refused here (its heartbeat timeout is the supervisor's business).
//!
//! Runs at configure time, outside the loop, over the raw buses (before fault injection,
//! so that the injector's cycle count is the run's SYNC count).

use crate::bus::{Bus, BusEvent};
use crate::canopen::{COB_HEARTBEAT, Message};
use crate::rig::RigConfig;
use std::time::{Duration, Instant};

/// How long the controller listens before its probing SYNC, in heartbeat periods.
pub const BEFORE_PERIODS: f64 = 2.5;
/// How long it listens after it, in heartbeat periods: a realtime drive sends at least 3.
pub const AFTER_PERIODS: f64 = 3.5;

/// When the two windows tell a mix (the one outcome that refuses a run), how much longer the
/// controller listens before it believes it, in heartbeat periods: a realtime drive on a
/// starved host (a loaded machine, an emulated guest) can miss the short window, and it
/// catches up within this; a stepped drive stays silent without another SYNC.
pub const MIX_RECHECK_PERIODS: f64 = 15.0;

/// A drive's clock as its heartbeats tell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveClock {
    Realtime,
    Stepped,
    /// No heartbeat heard: cannot tell.
    Unknown,
}

/// What the probe heard from one node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeClock {
    pub node: u8,
    pub actuator: String,
    /// Heartbeats before and after the probing SYNC.
    pub before: u32,
    pub after: u32,
    pub clock: DriveClock,
}

/// Classifies one node from its heartbeat counts in the two windows.
pub fn classify(before: u32, after: u32) -> DriveClock {
    if after >= 2 {
        DriveClock::Realtime
    } else if before >= 2 {
        DriveClock::Stepped
    } else {
        DriveClock::Unknown
    }
}

/// Listens, sends one SYNC (counter 1) on every bus, listens again; `heartbeat_period`:
/// the drives' heartbeat producer period. Blocks for `(BEFORE + AFTER) × period`.
pub fn probe<B: Bus + ?Sized>(
    rig: &RigConfig,
    buses: &mut [Box<B>],
    heartbeat_period: Duration,
) -> Vec<NodeClock> {
    let mut before = vec![0u32; rig.actuators.len()];
    let mut after = vec![0u32; rig.actuators.len()];
    let count = |counts: &mut [u32], b: usize, f: &crate::frame::Frame| {
        if f.id() & !0x7F != COB_HEARTBEAT {
            return;
        }
        if let Ok(Message::Heartbeat { node, .. }) = Message::decode(f)
            && let Some(k) = rig
                .actuators
                .iter()
                .position(|a| a.node == node && rig.bus_index(&a.bus) == Some(b))
        {
            counts[k] += 1;
        }
    };
    let listen = |buses: &mut [Box<B>], counts: &mut [u32], d: Duration| {
        let end = Instant::now() + d;
        loop {
            let now = Instant::now();
            if now >= end {
                break;
            }
            let mut any = false;
            for (b, bus) in buses.iter_mut().enumerate() {
                let slice = (end - now).min(Duration::from_millis(2));
                if let Ok(Some(BusEvent::Frame(f))) = bus.wait(slice) {
                    any = true;
                    count(counts, b, &f);
                }
            }
            if !any {
                std::hint::spin_loop();
            }
        }
    };
    listen(buses, &mut before, heartbeat_period.mul_f64(BEFORE_PERIODS));
    // What the sockets already hold was sent before the SYNC: a controller descheduled at
    // the window's end would otherwise read it after the SYNC and take a stepped drive's
    // last timer heartbeats for a realtime drive's.
    for (b, bus) in buses.iter_mut().enumerate() {
        while let Ok(Some(ev)) = bus.recv() {
            if let BusEvent::Frame(f) = ev {
                count(&mut before, b, &f);
            }
        }
    }
    for (b, bus) in buses.iter_mut().enumerate() {
        // The SYNC the bus's 0x1019 asks for (counter 1, or DLC 0 without a counter).
        let counter = u8::from(rig.buses[b].sync_counter_overflow != 0);
        if let Ok(f) = (Message::Sync { counter }).encode(rig.buses[b].fd) {
            let _ = bus.send(&f);
        }
    }
    listen(buses, &mut after, heartbeat_period.mul_f64(AFTER_PERIODS));
    let kinds = |after: &[u32]| -> (bool, bool) {
        let c: Vec<DriveClock> = before
            .iter()
            .zip(after)
            .map(|(&b, &a)| classify(b, a))
            .collect();
        (
            c.contains(&DriveClock::Stepped),
            c.contains(&DriveClock::Realtime),
        )
    };
    if kinds(&after) == (true, true) {
        // Listen on in short slices until the mix resolves or the recheck time is over.
        let slices = 5;
        for _ in 0..slices {
            listen(
                buses,
                &mut after,
                heartbeat_period.mul_f64(MIX_RECHECK_PERIODS / slices as f64),
            );
            if kinds(&after) != (true, true) {
                break;
            }
        }
    }
    rig.actuators
        .iter()
        .enumerate()
        .map(|(k, a)| NodeClock {
            node: a.node,
            actuator: a.name.clone(),
            before: before[k],
            after: after[k],
            clock: classify(before[k], after[k]),
        })
        .collect()
}

fn list(nodes: &[&NodeClock]) -> String {
    nodes
        .iter()
        .map(|n| format!("{} ({})", n.node, n.actuator))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Refuses a stepped/realtime mix: a controller whose clock differs from any drive's, or
/// drives of both kinds. The message says what to start instead.
pub fn check(controller_stepped: bool, nodes: &[NodeClock], after_s: f64) -> Result<(), String> {
    let stepped: Vec<&NodeClock> = nodes
        .iter()
        .filter(|n| n.clock == DriveClock::Stepped)
        .collect();
    let realtime: Vec<&NodeClock> = nodes
        .iter()
        .filter(|n| n.clock == DriveClock::Realtime)
        .collect();
    if !stepped.is_empty() && !realtime.is_empty() {
        return Err(format!(
            "the drives mix clocks: node(s) {} run stepped (silent for {after_s:.2} s after a SYNC), node(s) {} realtime (heartbeats on their own timer); start every drive with the controller's clock (`vpg rig actuators --clock {}`)",
            list(&stepped),
            list(&realtime),
            if controller_stepped {
                "stepped"
            } else {
                "realtime"
            }
        ));
    }
    if controller_stepped && !realtime.is_empty() {
        return Err(format!(
            "a stepped controller next to realtime drives: node(s) {} kept sending heartbeats on their own timer ({} in {after_s:.2} s after a SYNC), so their physics run on wall time and the run could not be deterministic; start the drives with `vpg rig actuators --clock stepped`, or run this controller with `--clock realtime`",
            list(&realtime),
            realtime[0].after
        ));
    }
    if !controller_stepped && !stepped.is_empty() {
        return Err(format!(
            "a realtime controller next to stepped drives: node(s) {} fell silent after a SYNC (their clock is the controller's SYNC, not wall time); restart the drives with `vpg rig actuators --clock realtime`, or run this controller with `--clock stepped`",
            list(&stepped)
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::loopback::Loopback;
    use crate::rig::RigMode;
    use crate::virtual_rig::VirtualRig;

    #[test]
    fn classification_of_heartbeat_counts() {
        assert_eq!(classify(3, 4), DriveClock::Realtime);
        assert_eq!(classify(0, 3), DriveClock::Realtime);
        // A stepped drive: heard before, at most the one heartbeat the SYNC completes after.
        assert_eq!(classify(2, 0), DriveClock::Stepped);
        assert_eq!(classify(3, 1), DriveClock::Stepped);
        assert_eq!(classify(0, 0), DriveClock::Unknown);
        assert_eq!(classify(1, 1), DriveClock::Unknown);
    }

    fn nodes(clocks: &[DriveClock]) -> Vec<NodeClock> {
        clocks
            .iter()
            .enumerate()
            .map(|(i, &clock)| NodeClock {
                node: i as u8 + 1,
                actuator: format!("A{i}"),
                before: 3,
                after: if clock == DriveClock::Realtime { 4 } else { 0 },
                clock,
            })
            .collect()
    }

    #[test]
    fn a_mix_is_refused_with_what_to_start() {
        use DriveClock::*;
        let e = check(true, &nodes(&[Realtime, Realtime]), 0.35).unwrap_err();
        assert!(e.contains("vpg rig actuators --clock stepped"), "{e}");
        assert!(e.contains("--clock realtime"), "{e}");
        assert!(e.contains("1 (A0), 2 (A1)"), "{e}");
        let e = check(false, &nodes(&[Stepped]), 0.35).unwrap_err();
        assert!(e.contains("vpg rig actuators --clock realtime"), "{e}");
        let e = check(true, &nodes(&[Stepped, Realtime]), 0.35).unwrap_err();
        assert!(e.contains("mix clocks"), "{e}");
        assert!(check(true, &nodes(&[Stepped, Stepped]), 0.35).is_ok());
        assert!(check(false, &nodes(&[Realtime, Unknown]), 0.35).is_ok());
        assert!(check(true, &nodes(&[Unknown]), 0.35).is_ok());
    }

    /// Stepped virtual drives, ticked by their owner as `vpg rig actuators --clock stepped`
    /// does (own timer before the first SYNC, SYNC after), fall silent after the probe's
    /// SYNC; realtime ones (ticked every period) do not.
    #[test]
    fn virtual_drives_are_told_apart_by_their_heartbeats() {
        let rig = RigConfig::default_for(RigMode::Road);
        let period = Duration::from_millis(20);
        for stepped in [true, false] {
            let mut buses = Vec::new();
            let mut rig_buses: Vec<Box<dyn Bus>> = Vec::new();
            for _ in &rig.buses {
                let mut lb = Loopback::new(2, 4096);
                buses.push(Box::new(lb.endpoint().unwrap()));
                rig_buses.push(Box::new(lb.endpoint().unwrap()));
            }
            let mut vr = VirtualRig::new(&rig, rig_buses).tick_on_sync(stepped);
            for (_, d) in vr.drives.iter_mut() {
                // Heartbeat every 2 ms of the drives' timer below.
                d.cfg.heartbeat_every_cycles = 2;
            }
            vr.boot();
            let done = std::sync::atomic::AtomicBool::new(false);
            let result = std::thread::scope(|s| {
                let h = s.spawn(|| probe(&rig, &mut buses, period));
                // The drives' owner: a 1 ms timer, frames handled as they come.
                while !done.load(std::sync::atomic::Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(1));
                    vr.pump().unwrap();
                    if stepped {
                        vr.tick_unsynced_heartbeats();
                    } else {
                        vr.tick();
                    }
                    if h.is_finished() {
                        done.store(true, std::sync::atomic::Ordering::Relaxed);
                    }
                }
                h.join().unwrap()
            });
            for n in &result {
                let want = if stepped {
                    DriveClock::Stepped
                } else {
                    DriveClock::Realtime
                };
                assert_eq!(n.clock, want, "{n:?}");
            }
        }
    }
}
