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
//! Periodic traffic per bus and cycle: one SYNC (1 byte, classic), and per actuator one
//! setpoint and one feedback PDO (8 bytes). Heartbeats: one per node every heartbeat period.
//! NMT and EMCY are event traffic and not budgeted.

use crate::canopen::PDO_LEN;
use crate::rig::RigConfig;

/// Heartbeat producer period of the virtual drives.
pub const HEARTBEAT_PERIOD_S: f64 = 0.1;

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
     ({frames_per_cycle} frames per cycle); use CAN FD or spread the actuators over more buses"
)]
pub struct OverBudget {
    pub bus: String,
    pub load_percent: f64,
    pub max_load_percent: f64,
    pub frames_per_cycle: u32,
}

/// The load of every bus of a rig.
pub fn bus_loads(rig: &RigConfig) -> Vec<BusLoad> {
    let cycle_hz = rig.rig.cycle_hz;
    rig.buses
        .iter()
        .map(|b| {
            let nodes = rig.actuators.iter().filter(|a| a.bus == b.name).count();
            let dr = b.data_bitrate_bps.unwrap_or(b.bitrate_bps);
            let sync_t = frame_time_s(1, false, false, b.bitrate_bps, dr);
            let pdo_t = frame_time_s(PDO_LEN, b.fd, b.fd, b.bitrate_bps, dr);
            let hb_t = frame_time_s(1, false, false, b.bitrate_bps, dr);
            let pdo_bits = if b.fd {
                let (a, d) = fd_frame_bits(PDO_LEN);
                a + d
            } else {
                classic_frame_bits(PDO_LEN)
            };
            let frames_per_cycle = 1 + 2 * nodes as u32;
            let hb_per_s = nodes as f64 / HEARTBEAT_PERIOD_S;
            let busy = cycle_hz * (sync_t + 2.0 * nodes as f64 * pdo_t) + hb_per_s * hb_t;
            let bits = cycle_hz
                * (classic_frame_bits(1) as f64 + 2.0 * nodes as f64 * pdo_bits as f64)
                + hb_per_s * classic_frame_bits(1) as f64;
            BusLoad {
                bus: b.name.clone(),
                fd: b.fd,
                nodes,
                frames_per_cycle,
                frames_per_s: cycle_hz * frames_per_cycle as f64 + hb_per_s,
                bits_per_s: bits,
                load_percent: 100.0 * busy,
                max_load_percent: b.max_load_percent,
            }
        })
        .collect()
}

/// Refuses a rig with any bus over its limit.
pub fn check_budget(rig: &RigConfig) -> Result<Vec<BusLoad>, OverBudget> {
    let loads = bus_loads(rig);
    if let Some(l) = loads.iter().find(|l| l.over_budget()) {
        return Err(OverBudget {
            bus: l.bus.clone(),
            load_percent: l.load_percent,
            max_load_percent: l.max_load_percent,
            frames_per_cycle: l.frames_per_cycle,
        });
    }
    Ok(loads)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::{DEFAULT_ROAD_RIG, RigConfig};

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
        let rig = RigConfig::from_toml(DEFAULT_ROAD_RIG, "d").unwrap();
        let loads = check_budget(&rig).unwrap();
        // 65 µs SYNC + 8 × 56.6 µs PDOs per ms, + 40 heartbeats/s × 65 µs.
        let expected = 100.0 * (1000.0 * (65e-6 + 8.0 * 56.6e-6) + 40.0 * 65e-6);
        assert!((loads[0].load_percent - expected).abs() < 1e-9);
        assert!((loads[0].load_percent - 52.04).abs() < 0.01);
        assert_eq!(loads[0].frames_per_cycle, 9);
        assert_eq!(loads[0].frames_per_s, 9040.0);

        let classic = DEFAULT_ROAD_RIG.replace("fd = true", "fd = false");
        let rig = RigConfig::from_toml(&classic, "c").unwrap();
        let e = check_budget(&rig).unwrap_err();
        // 65 + 8 × 135 = 1145 µs per ms: 114.5 % + 0.26 % heartbeats.
        assert!((e.load_percent - 114.76).abs() < 0.01, "{}", e.load_percent);

        // Two classic buses of two actuators each fit: 65 + 4 × 135 = 605 µs: 60.5 % (+0.13).
        let two = classic
            .replace(
                "max_load_percent = 70.0\n",
                "max_load_percent = 70.0\n\n[[bus]]\nname = \"can1\"\nbitrate_bps = 1000000\n",
            )
            .replacen("node = 3\nbus = \"can0\"", "node = 3\nbus = \"can1\"", 1)
            .replacen("node = 4\nbus = \"can0\"", "node = 4\nbus = \"can1\"", 1);
        let rig = RigConfig::from_toml(&two, "t").unwrap();
        let loads = check_budget(&rig).unwrap();
        assert_eq!(loads.len(), 2);
        for l in loads {
            assert!((l.load_percent - 60.63).abs() < 0.01, "{}", l.load_percent);
        }
    }
}
