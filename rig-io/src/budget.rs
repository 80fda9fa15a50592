//! Bus load budget with worst-case bit stuffing: how much of each bus the rig's periodic
//! traffic occupies. A CAN bus near saturation delays low-priority frames unboundedly, so a
//! rig whose worst case exceeds the bus's limit (CiA guidance: about 70 %) is refused.
//!
//! Frame lengths (11-bit identifiers, worst-case stuffing, interframe space included):
//! - classic: 34 + 8n + 13 + ⌊(34 + 8n − 1)/4⌋ bits (135 bits for n = 8).
//! - CAN FD (ISO 11898-1:2015): arbitration phase SOF, ID, RRS, IDE, FDF, res, BRS = 17 bits
//!   with ⌊16/4⌋ = 4 stuff bits, and CRC delimiter, ACK, ACK delimiter, EOF, IFS = 13 bits, at
//!   the nominal rate; data phase ESI, DLC and data (5 + 8n bits) with the remaining dynamic
//!   stuff bits ⌊(21 + 8n)/4⌋ − 4, then the stuff count (4), CRC-17 (n ≤ 16) or CRC-21, and
//!   its fixed stuff bits (6 or 7), at the data rate when BRS is set. This is conservative.
//!
//! Periodic traffic per bus and cycle, as the rig maps it: one SYNC (classic; 0 bytes, or 1
//! with a counter), and per actuator its setpoint RPDO and feedback TPDO at the lengths its
//! mapping gives (standard CSP: 6 + 6 bytes; E2E: 8 + 8, more with a force object; classic
//! or FD as the bus is). Heartbeats: one per node every `heartbeat_ms`. NMT, SDO and EMCY are
//! event traffic and not budgeted.
//!
//! For each bus the budget also says how many nodes like the bus's own fit under its limit
//! (`max_nodes`), so that a rig over budget learns how many buses it needs.

use crate::rig::{ActuatorConfig, BusConfig, RigConfig};

/// Worst-case length in bits of a classic frame with `n` data bytes.
pub fn classic_frame_bits(n: usize) -> u32 {
    let n = n as u32;
    34 + 8 * n + 13 + (34 + 8 * n - 1) / 4
}

/// Worst-case bits of a CAN FD frame with `n` data bytes: (nominal-phase, data-phase).
pub fn fd_frame_bits(n: usize) -> (u32, u32) {
    let n = n as u32;
    let nominal = 17 + 4 + 13;
    let dyn_stuff_data = (21 + 8 * n) / 4 - 4;
    let (crc, fixed) = if n <= 16 { (17, 6) } else { (21, 7) };
    let data = 5 + 8 * n + dyn_stuff_data + 4 + crc + fixed;
    (nominal, data)
}

/// Worst-case time on the bus of one frame.
pub fn frame_time_s(n: usize, fd: bool, brs: bool, bitrate: f64, data_bitrate: f64) -> f64 {
    if fd {
        let (a, d) = fd_frame_bits(n);
        let rate = if brs { data_bitrate } else { bitrate };
        a as f64 / bitrate + d as f64 / rate
    } else {
        classic_frame_bits(n) as f64 / bitrate
    }
}

/// Load of one bus.
#[derive(Debug, Clone, PartialEq)]
pub struct BusLoad {
    pub bus: String,
    pub fd: bool,
    pub nodes: usize,
    pub frames_per_cycle: u32,
    pub frames_per_s: f64,
    /// Worst-case bits on the wire per second (both phases for CAN FD).
    pub bits_per_s: f64,
    /// Fraction of the time the bus is busy, in percent.
    pub load_percent: f64,
    pub max_load_percent: f64,
    /// Worst-case bits of the SYNC frame.
    pub sync_bits: u32,
    /// Per node: (RPDO bytes, TPDO bytes, load percent of its PDOs and heartbeat).
    pub node_pdo_bytes: Vec<(u8, usize, usize)>,
    /// Load of the SYNC alone, and of the busiest node of the bus, in percent.
    pub sync_percent: f64,
    pub node_percent: f64,
    /// Nodes like the busiest one that fit under the limit.
    pub max_nodes: usize,
}

impl BusLoad {
    pub fn over_budget(&self) -> bool {
        self.load_percent > self.max_load_percent
    }
}

/// A rig whose traffic exceeds a bus's limit.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "bus {bus}: worst-case load {load_percent:.1} % exceeds its limit of {max_load_percent:.1} % \
     ({nodes} nodes, {frames_per_cycle} frames per cycle: SYNC {sync_percent:.1} % + \
     {node_percent:.1} % per node); at most {max_nodes} such nodes fit on one bus, so the \
     rig's {total_nodes} nodes need {buses_needed} buses of this kind{fd_hint}"
)]
pub struct OverBudget {
    pub bus: String,
    pub load_percent: f64,
    pub max_load_percent: f64,
    pub frames_per_cycle: u32,
    pub nodes: usize,
    pub sync_percent: f64,
    pub node_percent: f64,
    pub max_nodes: usize,
    pub total_nodes: usize,
    pub buses_needed: usize,
    pub fd_hint: &'static str,
}

fn time_s(bus: &BusConfig, n: usize, fd: bool) -> f64 {
    let dr = bus.data_bitrate_bps.unwrap_or(bus.bitrate_bps);
    frame_time_s(n, fd, fd, bus.bitrate_bps, dr)
}

fn bits(n: usize, fd: bool) -> u32 {
    if fd {
        let (a, d) = fd_frame_bits(n);
        a + d
    } else {
        classic_frame_bits(n)
    }
}

/// Busy time per second and bits per second of one node: its PDOs every cycle and its
/// heartbeat.
fn node_traffic(a: &ActuatorConfig, bus: &BusConfig, cycle_hz: f64) -> (usize, usize, f64, f64) {
    let (r, t) = match (a.rpdo_codec(bus.fd), a.tpdo_codec(bus.fd)) {
        (Ok(r), Ok(t)) => (r.frame_len(), t.frame_len()),
        // A mapping that does not fit the bus (validation refuses it): the largest frame.
        _ => (64, 64),
    };
    let hb_per_s = 1000.0 / a.heartbeat_ms.max(1) as f64;
    let busy = cycle_hz * (time_s(bus, r, bus.fd) + time_s(bus, t, bus.fd))
        + hb_per_s * time_s(bus, 1, false);
    let b = cycle_hz * (bits(r, bus.fd) + bits(t, bus.fd)) as f64
        + hb_per_s * classic_frame_bits(1) as f64;
    (r, t, busy, b)
}

/// The load of every bus of a rig.
pub fn bus_loads(rig: &RigConfig) -> Vec<BusLoad> {
    bus_loads_with_body(rig, 0)
}

/// [`bus_loads`] with `body` body accelerometers of the vehicle on the pans in the DAQ
/// frame after the corners (4 bytes each, [`crate::daq`]): the frame grows from 32 to 48
/// bytes with 1–4 of them and to 64 with 5–8.
pub fn bus_loads_with_body(rig: &RigConfig, body: usize) -> Vec<BusLoad> {
    let cycle_hz = rig.rig.cycle_hz;
    rig.buses
        .iter()
        .map(|b| {
            let acts: Vec<&ActuatorConfig> =
                rig.actuators.iter().filter(|a| a.bus == b.name).collect();
            let nodes = acts.len();
            let sync_len = usize::from(b.sync_counter_overflow != 0);
            let sync_t = time_s(b, sync_len, false);
            let mut busy = cycle_hz * sync_t;
            let mut bits_s = cycle_hz * classic_frame_bits(sync_len) as f64;
            let mut hb_per_s = 0.0;
            let mut node_busy_max: f64 = 0.0;
            let mut per_node = Vec::new();
            for a in &acts {
                let (r, t, nb, nbits) = node_traffic(a, b, cycle_hz);
                busy += nb;
                bits_s += nbits;
                hb_per_s += 1000.0 / a.heartbeat_ms.max(1) as f64;
                node_busy_max = node_busy_max.max(nb);
                per_node.push((a.node, r, t));
            }
            // A bus without nodes yet: size one node of the rig's first actuator.
            if acts.is_empty()
                && let Some(a) = rig.actuators.first()
            {
                node_busy_max = node_traffic(a, b, cycle_hz).2;
            }
            let limit = b.max_load_percent / 100.0;
            let max_nodes = if node_busy_max > 0.0 && limit > cycle_hz * sync_t {
                ((limit - cycle_hz * sync_t) / node_busy_max).floor() as usize
            } else {
                0
            };
            // The DAQ module's frame (crate::daq), once per cycle on its bus.
            let vehicle: Vec<&ActuatorConfig> = rig
                .actuators
                .iter()
                .filter(|a| a.specimen == crate::rig::SpecimenKind::Vehicle)
                .collect();
            let daq = vehicle.first().is_some_and(|a| a.bus == b.name);
            if daq {
                let n = crate::daq::frame_len_with(vehicle.len(), body);
                busy += cycle_hz * time_s(b, n, true);
                bits_s += cycle_hz * bits(n, true) as f64;
            }
            let frames_per_cycle = 1 + 2 * nodes as u32 + u32::from(daq);
            BusLoad {
                bus: b.name.clone(),
                fd: b.fd,
                nodes,
                frames_per_cycle,
                frames_per_s: cycle_hz * frames_per_cycle as f64 + hb_per_s,
                bits_per_s: bits_s,
                load_percent: 100.0 * busy,
                max_load_percent: b.max_load_percent,
                sync_bits: classic_frame_bits(sync_len),
                node_pdo_bytes: per_node,
                sync_percent: 100.0 * cycle_hz * sync_t,
                node_percent: 100.0 * node_busy_max,
                max_nodes,
            }
        })
        .collect()
}

/// Buses of the kind of `l` that the rig's `total_nodes` need (0: no node fits at all).
pub fn buses_needed(l: &BusLoad, total_nodes: usize) -> usize {
    if l.max_nodes == 0 {
        0
    } else {
        total_nodes.div_ceil(l.max_nodes)
    }
}

/// Refuses a rig with any bus over its limit, saying how many nodes fit per bus.
pub fn check_budget(rig: &RigConfig) -> Result<Vec<BusLoad>, OverBudget> {
    check_budget_with_body(rig, 0)
}

/// [`check_budget`] with the body accelerometers of the vehicle on the pans
/// ([`bus_loads_with_body`]).
pub fn check_budget_with_body(rig: &RigConfig, body: usize) -> Result<Vec<BusLoad>, OverBudget> {
    let loads = bus_loads_with_body(rig, body);
    if let Some(l) = loads.iter().find(|l| l.over_budget()) {
        let total = rig.actuators.len();
        return Err(OverBudget {
            bus: l.bus.clone(),
            load_percent: l.load_percent,
            max_load_percent: l.max_load_percent,
            frames_per_cycle: l.frames_per_cycle,
            nodes: l.nodes,
            sync_percent: l.sync_percent,
            node_percent: l.node_percent,
            max_nodes: l.max_nodes,
            total_nodes: total,
            buses_needed: buses_needed(l, total),
            fd_hint: if l.fd { "" } else { " (or use CAN FD)" },
        });
    }
    Ok(loads)
}

/// A vehicle whose body accelerometers would push the rig's DAQ frame over the bus budget.
#[derive(Debug, Clone, thiserror::Error)]
#[error(
    "its {accelerometers} body accelerometers ride in the rig's DAQ frame after the {corners} corners ({frame_bytes} bytes instead of {corner_frame_bytes}), and then {source}; give the car fewer (each 4 bytes) or the rig a faster bus"
)]
pub struct BodyOverBudget {
    pub accelerometers: usize,
    /// Actuators carrying the vehicle (one DAQ corner each).
    pub corners: usize,
    pub frame_bytes: usize,
    pub corner_frame_bytes: usize,
    pub source: Box<OverBudget>,
}

/// Checks, before anything moves, that a vehicle with `accelerometers` body accelerometers
/// on `rig`'s pans keeps every bus within budget: they ride in the DAQ frame
/// ([`crate::daq`], 4 bytes each after the corners). A rig carrying no vehicle, or a car
/// without accelerometers, passes.
pub fn check_vehicle_body(rig: &RigConfig, accelerometers: usize) -> Result<(), BodyOverBudget> {
    let corners = rig
        .actuators
        .iter()
        .filter(|a| a.specimen == crate::rig::SpecimenKind::Vehicle)
        .count();
    if corners == 0 || accelerometers == 0 {
        return Ok(());
    }
    check_budget_with_body(rig, accelerometers)
        .map(|_| ())
        .map_err(|source| BodyOverBudget {
            accelerometers,
            corners,
            frame_bytes: crate::daq::frame_len_with(corners, accelerometers),
            corner_frame_bytes: crate::daq::frame_len(corners),
            source: Box::new(source),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{DEFAULT_ROAD_RIG, RigConfig};

    #[test]
    fn body_accelerometers_grow_the_daq_frame() {
        let rig = RigConfig::from_toml(crate::rig::VEHICLE_RIG, "vehicle").unwrap();
        let load = |n: usize| bus_loads_with_body(&rig, n)[0].load_percent;
        let (l0, l4, l8) = (load(0), load(4), load(8));
        println!("vehicle rig: {l0:.2} % (32-byte DAQ frame), {l4:.2} % (48), {l8:.2} % (64)");
        assert_eq!(l0, bus_loads(&rig)[0].load_percent);
        // 16 more bytes in the 5 Mbit/s data phase, once per 1 ms cycle: 128 bits = 25.6 µs
        // (2.56 %), plus their stuff bits.
        for d in [l4 - l0, l8 - l4] {
            assert!((2.56..3.3).contains(&d), "{d}");
        }
        assert_eq!(load(1), l4, "1 to 4 sensors: one 48-byte frame");
        assert!(check_budget_with_body(&rig, 4).is_ok());
        assert!(
            check_budget_with_body(&rig, 8).is_err(),
            "64-byte frame over 70 %"
        );
    }

    #[test]
    fn classic_worst_case_lengths() {
        // Field notes: 135 bits for 8 bytes; 1 byte: 34+8+13+10 = 65; 0 bytes: 55.
        assert_eq!(classic_frame_bits(8), 135);
        assert_eq!(classic_frame_bits(1), 65);
        assert_eq!(classic_frame_bits(0), 55);
        // One 8-byte frame per cycle at 1 kHz and 1 Mbit/s is 13.5 % load.
        let t = frame_time_s(8, false, false, 1e6, 1e6);
        assert!((t * 1000.0 * 100.0 - 13.5).abs() < 1e-9);
    }

    #[test]
    fn fd_lengths() {
        // 8 bytes: nominal 34; data 5+64 + (85/4-4 = 17) + 4 + 17 + 6 = 113.
        assert_eq!(fd_frame_bits(8), (34, 113));
        // 64 bytes switch to CRC-21 with 7 fixed stuff bits: 5+512+(533/4-4=129)+4+21+7.
        assert_eq!(fd_frame_bits(64), (34, 678));
        // Without BRS an FD frame with 8 bytes is longer than a classic one (more overhead).
        assert!(frame_time_s(8, true, false, 1e6, 1e6) > frame_time_s(8, false, false, 1e6, 1e6));
        // With BRS at 5 Mbit/s: 34 µs + 22.6 µs.
        let t = frame_time_s(8, true, true, 1e6, 5e6);
        assert!((t - 56.6e-6).abs() < 1e-12, "{t}");
    }

    #[test]
    fn default_rig_fits_classic_4_poster_does_not() {
        // The default 4-poster: E2E mapping on CAN FD (RPDO 8 bytes, TPDO 12 with the load
        // cell), SYNC with a counter byte.
        let rig = RigConfig::from_toml(DEFAULT_ROAD_RIG, "d").unwrap();
        let loads = check_budget(&rig).unwrap();
        let t8 = frame_time_s(8, true, true, 1e6, 5e6);
        let t12 = frame_time_s(12, true, true, 1e6, 5e6);
        // FD 12 bytes: nominal 34, data 5 + 96 + (117/4 - 4 = 25) + 4 + 17 + 6 = 153.
        assert_eq!(fd_frame_bits(12), (34, 153));
        let expected = 100.0 * (1000.0 * (65e-6 + 4.0 * (t8 + t12)) + 40.0 * 65e-6);
        assert!((loads[0].load_percent - expected).abs() < 1e-9);
        assert!(
            (loads[0].load_percent - 55.24).abs() < 0.01,
            "{}",
            loads[0].load_percent
        );
        assert_eq!(loads[0].frames_per_cycle, 9);
        assert_eq!(loads[0].frames_per_s, 9040.0);
        assert_eq!(
            loads[0].node_pdo_bytes,
            [(1, 8, 12), (2, 8, 12), (3, 8, 12), (4, 8, 12)]
        );

        // The same four drives with the standard CSP mapping on one classic bus, SYNC DLC 0:
        // 55 + 4 × (115 + 115) = 975 bits per 1 ms cycle = 97.5 %, + 4 × 10 × 65 bits/s.
        let classic = DEFAULT_ROAD_RIG
            .replace("fd = true", "fd = false")
            .replace("pdo_mapping = \"e2e\"", "pdo_mapping = \"standard\"")
            .replace("sync_counter_overflow = 240", "sync_counter_overflow = 0")
            .replace(
                "force = { object = \"0x2011:00\", bits = 16, n_per_unit = 1.0 }   # load cell, i16 in N",
                "",
            );
        let rig = RigConfig::from_toml(&classic, "c").unwrap();
        let e = check_budget(&rig).unwrap_err();
        assert_eq!(classic_frame_bits(6), 115);
        assert!((e.load_percent - 97.76).abs() < 1e-9, "{}", e.load_percent);
        // Per node 23.065 %: (70 - 5.5) / 23.065 = 2.8, so two nodes per bus, two buses.
        assert!((e.node_percent - 23.065).abs() < 1e-9, "{}", e.node_percent);
        assert_eq!((e.max_nodes, e.buses_needed), (2, 2));
        let msg = e.to_string();
        assert!(
            msg.contains("at most 2 such nodes") && msg.contains("need 2 buses"),
            "{msg}"
        );

        // Two classic buses of two actuators each fit: 55 + 2 × 230 = 515 µs: 51.5 % (+0.13).
        let two = classic
            .replace(
                "[supervisor]",
                "[[bus]]\nname = \"can1\"\nbitrate_bps = 1000000\n\n[supervisor]",
            )
            .replacen("node = 3\nbus = \"can0\"", "node = 3\nbus = \"can1\"", 1)
            .replacen("node = 4\nbus = \"can0\"", "node = 4\nbus = \"can1\"", 1);
        let rig = RigConfig::from_toml(&two, "t").unwrap();
        let loads = check_budget(&rig).unwrap();
        assert_eq!(loads.len(), 2);
        for l in loads {
            assert!((l.load_percent - 51.63).abs() < 1e-9, "{}", l.load_percent);
        }
    }

    #[test]
    fn shipped_csp_rig_needs_its_two_buses() {
        // rigs/csp-4poster.toml: TPDO with 0x6077 (8 bytes): 55 + 2 × (115 + 135) = 555 bits.
        let rig = RigConfig::from_toml(crate::rig::CSP_4POSTER_RIG, "csp").unwrap();
        let loads = check_budget(&rig).unwrap();
        for l in &loads {
            assert_eq!(l.nodes, 2);
            assert!(
                (l.load_percent - (55.5 + 0.13)).abs() < 1e-9,
                "{}",
                l.load_percent
            );
            assert_eq!(l.max_nodes, 2);
        }
    }
}
