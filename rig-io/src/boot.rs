//! Boot-up configuration of the rig's drives over SDO (CiA 301, CiA 402), before NMT start.
//! Runs at configure time on the controller's SocketCAN buses ([`crate::runtime`]), never in
//! the 1 kHz loop: the SDO client blocks on each response ([`crate::sdo::SdoClient`]).
//!
//! First every node of the rig is checked, so that no drive is written before a wrong one
//! anywhere is refused (each failure names node and object):
//! 1. 0x1000 device type: the rig's `device_type` exactly, or else profile 402 in the low
//!    16 bits; 0x1018 identity: every entry the rig names (vendor, product, revision,
//!    serial). 0x1008 (device name, optional) tells our own virtual drives from others, for
//!    the clock probe ([`crate::clock_probe`]) only.
//!
//! Then each node is configured:
//! 2. RPDO1 (0x1400/0x1600) and TPDO1 (0x1800/0x1A00) with the CiA 301 remap sequence:
//!    COB-ID with bit 31 set (PDO invalid), transmission type 1 (every SYNC), the RPDO's
//!    event timer 0x1400:05 (the deadline after which the drive faults, [`RPDO_DEADLINE_CYCLES`]
//!    as our virtual drives), mapping count 0, the mapped objects of the rig's mapping, the
//!    count, COB-ID valid.
//! 3. 0x6060 = 8 (cyclic synchronous position) and 0x6061 read back: a drive that does not
//!    report 8 is refused.
//! 4. 0x1017 heartbeat producer (the rig's `heartbeat_ms`), 0x1016:01 heartbeat consumer of
//!    the controller (node 127, three of its heartbeat periods; 0 = off in stepped runs,
//!    where the controller's heartbeat follows its SYNC, not the wall clock a drive's
//!    consumer runs on), 0x1019 SYNC counter overflow of the node's bus, 0x607D software
//!    position limits (the travel in increments, as the controller clamps its targets),
//!    0x6065 following-error window (increments).
//!
//! Position scaling stays the controller's (`increments_per_m` of the rig): nothing is
//! written to the drive's factor group (0x608F/0x6091/0x6092), whose meaning depends on the
//! drive's mechanics and which off-the-shelf drives often keep read-only.

use crate::bus::Bus;
use crate::canopen::{COB_RPDO1, COB_TPDO1, MASTER_NODE};
use crate::pdo::PdoCodec;
use crate::rig::{ActuatorConfig, RigConfig};
use crate::sdo::{SdoClient, SdoError};
use std::time::Duration;

/// CiA 402 in the low 16 bits of 0x1000.
pub const PROFILE_402: u32 = 402;
/// 0x6060 / 0x6061: cyclic synchronous position.
pub const MODE_CSP: i8 = 8;
/// RPDO deadline (0x1400:05) in cycles, as our virtual drives' default.
pub const RPDO_DEADLINE_CYCLES: u32 = 20;
/// Time allowed for each SDO response: CiA 301 leaves it to the master; 1 s is generous for
/// a drive (and for a python peer in an emulated guest).
pub const SDO_TIMEOUT: Duration = Duration::from_millis(1000);
/// Heartbeat consumer time of the drives (0x1016), in heartbeat periods of the controller.
pub const CONSUMER_PERIODS: u32 = 3;

/// Why a drive is refused or could not be configured.
#[derive(Debug, thiserror::Error)]
pub enum BootError {
    #[error(
        "node {node} ({name}): object 0x1000 (device type) is {got:#010x}, the rig expects {expected}"
    )]
    DeviceType {
        node: u8,
        name: String,
        got: u32,
        expected: String,
    },
    #[error(
        "node {node} ({name}): object 0x1018:{sub:02x} ({what}) is {got:#010x}, the rig expects {expected:#010x}"
    )]
    Identity {
        node: u8,
        name: String,
        sub: u8,
        what: &'static str,
        got: u32,
        expected: u32,
    },
    #[error(
        "node {node} ({name}): object 0x6061 (modes of operation display) is {got} after writing 0x6060 = 8: the drive does not run cyclic synchronous position"
    )]
    Mode { node: u8, name: String, got: i8 },
    #[error("node {node} ({name}): {step}: {source}")]
    Sdo {
        node: u8,
        name: String,
        step: String,
        #[source]
        source: SdoError,
    },
}

impl BootError {
    /// A refusal by the drive's type, identity or mode (a configuration problem), rather
    /// than a failed transfer (a drive that does not answer, or aborts a write).
    pub fn is_mismatch(&self) -> bool {
        !matches!(self, BootError::Sdo { .. })
    }
}

/// One SDO download of the configuration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Write {
    pub index: u16,
    pub sub: u8,
    pub data: Vec<u8>,
    pub what: &'static str,
}

fn w(index: u16, sub: u8, data: &[u8], what: &'static str) -> Write {
    Write {
        index,
        sub,
        data: data.to_vec(),
        what,
    }
}

/// The PDO part of the configuration, with the CiA 301 remap sequence.
fn pdo_writes(out: &mut Vec<Write>, comm: u16, map: u16, codec: &PdoCodec, timer_ms: Option<u16>) {
    let cob = codec.cob_id as u32;
    out.push(w(
        comm,
        1,
        &(cob | 0x8000_0000).to_le_bytes(),
        "COB-ID, PDO invalid",
    ));
    out.push(w(comm, 2, &[1], "transmission type 1 (every SYNC)"));
    if let Some(t) = timer_ms {
        out.push(w(comm, 5, &t.to_le_bytes(), "event timer (RPDO deadline)"));
    }
    out.push(w(map, 0, &[0], "mapping count 0"));
    for (k, o) in codec.objects().iter().enumerate() {
        out.push(w(
            map,
            k as u8 + 1,
            &o.entry().to_le_bytes(),
            "mapped object",
        ));
    }
    out.push(w(map, 0, &[codec.objects().len() as u8], "mapping count"));
    out.push(w(comm, 1, &cob.to_le_bytes(), "COB-ID, PDO valid"));
}

/// The controller's heartbeat period in ms (as [`crate::master::CanRig`] produces it: the
/// most frequent heartbeat of the rig's drives, counted in cycles).
fn controller_heartbeat_ms(rig: &RigConfig) -> f64 {
    let every = ((rig.heartbeat_period_s().0 / rig.dt_s()).round()).max(1.0);
    every * rig.dt_s() * 1e3
}

/// Everything the controller writes to `a`'s drive, in order: the PDO part, and the rest
/// (the 0x6060 write and its read-back go between the two, [`configure_node`]).
/// `stepped`: the controller runs stepped (no wall-time heartbeat consumer).
pub fn plan(rig: &RigConfig, a: &ActuatorConfig, stepped: bool) -> (Vec<Write>, Vec<Write>) {
    let bus = &rig.buses[rig.bus_index(&a.bus).expect("validated rig")];
    let mut pdo = Vec::new();
    let rpdo = a.rpdo_codec(bus.fd).expect("validated rig");
    let tpdo = a.tpdo_codec(bus.fd).expect("validated rig");
    debug_assert_eq!(rpdo.cob_id, COB_RPDO1 + a.node as u16);
    debug_assert_eq!(tpdo.cob_id, COB_TPDO1 + a.node as u16);
    let deadline_ms = (RPDO_DEADLINE_CYCLES as f64 * 1e3 * rig.dt_s())
        .ceil()
        .clamp(1.0, 65535.0);
    pdo_writes(&mut pdo, 0x1400, 0x1600, &rpdo, Some(deadline_ms as u16));
    pdo_writes(&mut pdo, 0x1800, 0x1A00, &tpdo, None);
    let k = a.scaling();
    let fe = (a.following_error_window_m * a.increments_per_m)
        .round()
        .clamp(1.0, u32::MAX as f64);
    let consumer = if stepped {
        0
    } else {
        let ms = (CONSUMER_PERIODS as f64 * controller_heartbeat_ms(rig))
            .ceil()
            .clamp(1.0, 65535.0) as u32;
        (MASTER_NODE as u32) << 16 | ms
    };
    let rest = vec![
        w(
            0x1017,
            0,
            &a.heartbeat_ms.to_le_bytes(),
            "heartbeat producer time",
        ),
        w(
            0x1016,
            1,
            &consumer.to_le_bytes(),
            "heartbeat consumer of the controller",
        ),
        w(
            0x1019,
            0,
            &[bus.sync_counter_overflow],
            "SYNC counter overflow",
        ),
        w(
            0x607D,
            1,
            &k.min_inc.to_le_bytes(),
            "software position limit min",
        ),
        w(
            0x607D,
            2,
            &k.max_inc.to_le_bytes(),
            "software position limit max",
        ),
        w(
            0x6065,
            0,
            &(fe as u32).to_le_bytes(),
            "following error window",
        ),
    ];
    (pdo, rest)
}

/// What was found on, and written to, a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeBoot {
    pub node: u8,
    pub actuator: String,
    pub device_type: u32,
    /// 0x1018 entries read (sub-index, value).
    pub identity: Vec<(u8, u32)>,
    /// 0x1008 names our virtual drive (`vpg rig actuators`).
    pub virtual_drive: bool,
    /// SDO downloads done.
    pub writes: usize,
}

fn sdo_err(node: u8, name: &str, step: String) -> impl FnOnce(SdoError) -> BootError {
    let name = name.to_string();
    move |source| BootError::Sdo {
        node,
        name,
        step,
        source,
    }
}

/// Step 1: device type and identity (and whether the node is our virtual drive).
pub fn check_node(client: &mut SdoClient<'_>, a: &ActuatorConfig) -> Result<NodeBoot, BootError> {
    let (node, name) = (a.node, a.name.as_str());
    let device_type = client.upload_u32(node, 0x1000, 0).map_err(sdo_err(
        node,
        name,
        "reading 0x1000 (device type)".into(),
    ))?;
    let ok = match a.device_type {
        Some(t) => device_type == t,
        None => device_type & 0xFFFF == PROFILE_402,
    };
    if !ok {
        return Err(BootError::DeviceType {
            node,
            name: name.into(),
            got: device_type,
            expected: match a.device_type {
                Some(t) => format!("{t:#010x}"),
                None => "profile 402 (0x0192) in the low 16 bits".into(),
            },
        });
    }
    let mut identity = Vec::new();
    for (sub, what, expected) in a.identity.entries() {
        let got = client.upload_u32(node, 0x1018, sub).map_err(sdo_err(
            node,
            name,
            format!("reading 0x1018:{sub:02x} ({what})"),
        ))?;
        identity.push((sub, got));
        if got != expected {
            return Err(BootError::Identity {
                node,
                name: name.into(),
                sub,
                what,
                got,
                expected,
            });
        }
    }
    // Optional object: an abort (most drives' answer) or no answer means not ours.
    let virtual_drive = client
        .upload_string(node, 0x1008, 0)
        .is_ok_and(|s| s == crate::drive_od::DEVICE_NAME);
    Ok(NodeBoot {
        node,
        actuator: name.into(),
        device_type,
        identity,
        virtual_drive,
        writes: 0,
    })
}

/// Steps 2 to 4 on a node that passed [`check_node`] (it must be pre-operational).
pub fn configure_node(
    client: &mut SdoClient<'_>,
    rig: &RigConfig,
    a: &ActuatorConfig,
    stepped: bool,
) -> Result<usize, BootError> {
    let (node, name) = (a.node, a.name.as_str());
    let (pdo, rest) = plan(rig, a, stepped);
    let mut writes = 0;
    let mut put = |client: &mut SdoClient<'_>, x: &Write| {
        writes += 1;
        client
            .download(node, x.index, x.sub, &x.data)
            .map_err(sdo_err(
                node,
                name,
                format!("writing {:#06x}:{:02x} ({})", x.index, x.sub, x.what),
            ))
    };
    for x in &pdo {
        put(client, x)?;
    }
    put(
        client,
        &w(
            0x6060,
            0,
            &MODE_CSP.to_le_bytes(),
            "modes of operation = 8 (CSP)",
        ),
    )?;
    let mode = client.upload_i8(node, 0x6061, 0).map_err(sdo_err(
        node,
        name,
        "reading 0x6061 (modes of operation display)".into(),
    ))?;
    if mode != MODE_CSP {
        return Err(BootError::Mode {
            node,
            name: name.into(),
            got: mode,
        });
    }
    for x in &rest {
        put(client, x)?;
    }
    Ok(writes)
}

/// Time allowed for every node's boot-up message after the NMT reset ([`reset_nodes`]).
pub const BOOT_UP_TIMEOUT: Duration = Duration::from_millis(2000);

/// The start of a CiA 301 master: NMT Reset Node to all nodes of every bus, then each
/// rig node's boot-up message (heartbeat with state 0) awaited, `timeout` in all. Whatever
/// a node was left in (stopped by the previous test, operational under a controller that
/// died), it is then pre-operational with its defaults and answers SDO (a stopped node
/// does not), so every test starts from the same known state. Returns the nodes that sent
/// no boot-up in time (a node that is not there is named by the SDO check that follows).
pub fn reset_nodes<B: Bus + ?Sized>(
    rig: &RigConfig,
    buses: &mut [Box<B>],
    timeout: Duration,
) -> Result<Vec<u8>, crate::bus::BusError> {
    use crate::bus::BusEvent;
    use crate::canopen::{COB_HEARTBEAT, Message, NmtCommand};
    for (b, bus) in buses.iter_mut().enumerate() {
        // A stale frame from before the reset must not count as its boot-up.
        while bus.recv()?.is_some() {}
        let f = Message::Nmt {
            command: NmtCommand::ResetNode,
            node: 0,
        }
        .encode(rig.buses[b].fd)
        .expect("an NMT command encodes");
        bus.send(&f)?;
    }
    let mut waiting: Vec<(usize, u8)> = rig
        .actuators
        .iter()
        .map(|a| (rig.bus_index(&a.bus).expect("validated rig"), a.node))
        .collect();
    let deadline = std::time::Instant::now() + timeout;
    while !waiting.is_empty() {
        let now = std::time::Instant::now();
        if now >= deadline {
            break;
        }
        let slice = (deadline - now).min(Duration::from_millis(20)) / buses.len().max(1) as u32;
        for (b, bus) in buses.iter_mut().enumerate() {
            if let Some(BusEvent::Frame(f)) = bus.wait(slice)?
                && f.id() > COB_HEARTBEAT
                && f.id() <= COB_HEARTBEAT + 127
                && f.data().first() == Some(&0)
            {
                let node = (f.id() - COB_HEARTBEAT) as u8;
                waiting.retain(|&(wb, n)| !(wb == b && n == node));
            }
        }
    }
    Ok(waiting.into_iter().map(|(_, n)| n).collect())
}

/// Checks every drive of the rig, then configures each, on its bus (`buses` in `[[bus]]`
/// order, the raw buses before any fault injection).
pub fn configure<B: Bus + ?Sized>(
    rig: &RigConfig,
    buses: &mut [Box<B>],
    stepped: bool,
    timeout: Duration,
) -> Result<Vec<NodeBoot>, BootError> {
    let mut out = Vec::new();
    for a in &rig.actuators {
        let b = rig.bus_index(&a.bus).expect("validated rig");
        let bus: &mut dyn Bus = &mut buses[b];
        out.push(check_node(&mut SdoClient::new(bus, timeout), a)?);
    }
    for (a, n) in rig.actuators.iter().zip(out.iter_mut()) {
        let b = rig.bus_index(&a.bus).expect("validated rig");
        let bus: &mut dyn Bus = &mut buses[b];
        n.writes = configure_node(&mut SdoClient::new(bus, timeout), rig, a, stepped)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::loopback::Loopback;
    use crate::rig::{DEFAULT_ROAD_RIG, RigMode};
    use crate::sdo::SdoAbort;
    use crate::virtual_rig::VirtualRig;
    use std::sync::atomic::{AtomicBool, Ordering};

    /// Runs `f` as the controller over loopback buses against the virtual drives of
    /// `drives_rig`, served from another thread (as `vpg rig actuators` serves them).
    fn with_drives<T: Send>(
        rig: &RigConfig,
        drives_rig: &RigConfig,
        f: impl FnOnce(&mut [Box<dyn Bus>]) -> T + Send,
    ) -> (T, VirtualRig) {
        let mut ctl: Vec<Box<dyn Bus>> = Vec::new();
        let mut drv: Vec<Box<dyn Bus>> = Vec::new();
        for _ in &rig.buses {
            let mut lb = Loopback::new(2, 4096);
            ctl.push(Box::new(lb.endpoint().unwrap()));
            drv.push(Box::new(lb.endpoint().unwrap()));
        }
        let mut vr = VirtualRig::new(drives_rig, drv);
        vr.boot();
        let done = AtomicBool::new(false);
        let out = std::thread::scope(|s| {
            let h = s.spawn(|| {
                let r = f(&mut ctl);
                done.store(true, Ordering::Release);
                r
            });
            while !done.load(Ordering::Acquire) {
                for b in 0..vr.bus_count() {
                    let _ = vr.wait_one(b, Duration::from_micros(200));
                }
            }
            h.join().unwrap()
        });
        (out, vr)
    }

    fn map_entries(d: &crate::drive::VirtualDrive, index: u16) -> Vec<u32> {
        let od = d.od();
        let n = od.int_at(od.id(index, 0).unwrap()) as u8;
        (1..=n)
            .map(|s| od.int_at(od.id(index, s).unwrap()) as u32)
            .collect()
    }

    /// The master configures our virtual drives in both mappings: every write accepted, the
    /// drives' dictionaries hold what the rig asked (mapping, limits, heartbeat, 0x1019),
    /// and the PDO codecs they run are the rig's.
    #[test]
    fn virtual_drives_accept_the_configuration_in_both_mappings() {
        let standard = DEFAULT_ROAD_RIG
            .lines()
            .filter(|l| !l.trim_start().starts_with("force = {"))
            .collect::<Vec<_>>()
            .join("\n")
            .replace("pdo_mapping = \"e2e\"", "pdo_mapping = \"standard\"")
            .replace("sync_counter_overflow = 240", "sync_counter_overflow = 0");
        for text in [DEFAULT_ROAD_RIG.to_string(), standard] {
            let rig = RigConfig::from_toml(&text, "r.toml").unwrap();
            let (r, vr) = with_drives(&rig, &rig, |b| {
                configure(&rig, b, false, Duration::from_secs(2))
            });
            let nodes = r.unwrap();
            assert_eq!(nodes.len(), 4);
            for (a, n) in rig.actuators.iter().zip(&nodes) {
                assert!(n.virtual_drive, "{n:?}");
                assert_eq!(n.device_type, crate::drive_od::DEVICE_TYPE);
                let (pdo, rest) = plan(&rig, a, false);
                assert_eq!(n.writes, pdo.len() + 1 + rest.len());
            }
            for ((_, d), a) in vr.drives.iter().zip(&rig.actuators) {
                let fd = rig.buses[rig.bus_index(&a.bus).unwrap()].fd;
                let want_r: Vec<u32> = a
                    .rpdo_codec(fd)
                    .unwrap()
                    .objects()
                    .iter()
                    .map(|o| o.entry())
                    .collect();
                let want_t: Vec<u32> = a
                    .tpdo_codec(fd)
                    .unwrap()
                    .objects()
                    .iter()
                    .map(|o| o.entry())
                    .collect();
                assert_eq!(map_entries(d, 0x1600), want_r);
                assert_eq!(map_entries(d, 0x1A00), want_t);
                let (r, t) = d.codecs();
                assert_eq!(r, &a.rpdo_codec(fd).unwrap());
                assert_eq!(t, &a.tpdo_codec(fd).unwrap());
                let od = d.od();
                let v = |i, s| od.int_at(od.id(i, s).unwrap());
                let k = a.scaling();
                assert_eq!(v(0x607D, 1), k.min_inc as i128);
                assert_eq!(v(0x607D, 2), k.max_inc as i128);
                assert_eq!(v(0x6065, 0), 20_000);
                assert_eq!(v(0x1017, 0), 100);
                assert_eq!(v(0x1019, 0), rig.buses[0].sync_counter_overflow as i128);
                // Realtime controller: its heartbeat every 100 ms, watched for 300 ms.
                assert_eq!(v(0x1016, 1), (127 << 16 | 300) as i128);
                assert_eq!(v(0x1400, 1), 0x200 + a.node as i128);
                assert_eq!(v(0x1800, 1), 0x180 + a.node as i128);
                assert_eq!(v(0x1400, 5), 20);
                assert_eq!(d.sdo_aborts(), 0);
            }
        }
    }

    #[test]
    fn a_wrong_identity_or_type_is_refused_naming_node_and_object() {
        let rig = RigConfig::default_for(RigMode::Road);
        let mut wrong = rig.clone();
        wrong.actuators[2].identity.product_code = Some(0x4021);
        // What a configuration would write differs from the drives' power-up values.
        for a in &mut wrong.actuators {
            a.following_error_window_m = 0.01;
        }
        let (r, vr) = with_drives(&wrong, &rig, |b| {
            configure(&wrong, b, false, Duration::from_secs(2))
        });
        let e = r.unwrap_err();
        assert!(e.is_mismatch());
        let m = e.to_string();
        assert!(
            m.contains("node 3 (RL)") && m.contains("0x1018:02") && m.contains("0x00004021"),
            "{m}"
        );
        // Checked before anything is written: every drive keeps its power-up values.
        for (_, d) in &vr.drives {
            let od = d.od();
            assert_eq!(od.int_at(od.id(0x6065, 0).unwrap()), 20_000);
        }
        let mut wrong = rig.clone();
        wrong.actuators[0].device_type = Some(0x0002_0191);
        let (r, _) = with_drives(&wrong, &rig, |b| {
            configure(&wrong, b, false, Duration::from_secs(2))
        });
        let m = r.unwrap_err().to_string();
        assert!(m.contains("node 1 (FL)") && m.contains("0x1000"), "{m}");
        // The drives play the identity the rig names for them (csp-4poster).
        let csp = RigConfig::from_toml(crate::rig::CSP_4POSTER_RIG, "csp").unwrap();
        let (r, _) = with_drives(&csp, &csp, |b| {
            configure(&csp, b, true, Duration::from_secs(2))
        });
        let nodes = r.unwrap();
        assert_eq!(nodes[3].identity, vec![(1, 0xABCD), (2, 0x4020)]);
    }

    /// A node that does not answer: a transfer error (not a mismatch) naming node and
    /// object, after the timeout.
    #[test]
    fn a_silent_node_times_out_naming_it() {
        let rig = RigConfig::default_for(RigMode::Road);
        let mut lb = Loopback::new(2, 64);
        let mut ctl: Vec<Box<dyn Bus>> = vec![Box::new(lb.endpoint().unwrap())];
        let t0 = std::time::Instant::now();
        let e = configure(&rig, &mut ctl, false, Duration::from_millis(50)).unwrap_err();
        assert!(t0.elapsed() < Duration::from_secs(1));
        assert!(!e.is_mismatch());
        let m = e.to_string();
        assert!(m.contains("node 1 (FL)") && m.contains("0x1000"), "{m}");
    }

    /// CiA 301 remap rules of our drive: mapping writable only with the PDO invalid and
    /// count 0; objects it cannot carry are refused; enabling needs a runnable mapping.
    #[test]
    fn virtual_drive_remap_rules() {
        let rig = RigConfig::default_for(RigMode::Road);
        let r = with_drives(&rig, &rig, |b| {
            let mut c = SdoClient::new(&mut b[0], Duration::from_secs(2));
            let abort = |r: Result<(), SdoError>| r.unwrap_err().abort_code().unwrap();
            let mut got = Vec::new();
            // PDO valid: the mapping is locked.
            got.push(abort(c.download_u8(1, 0x1600, 0, 0)));
            got.push(abort(c.download_u32(1, 0x1600, 1, 0x6040_0010)));
            // Another COB-ID.
            got.push(abort(c.download_u32(1, 0x1400, 1, 0x8000_0202)));
            c.download_u32(1, 0x1400, 1, 0x8000_0201).unwrap();
            // Count not 0: entries locked.
            got.push(abort(c.download_u32(1, 0x1600, 1, 0x6040_0010)));
            c.download_u8(1, 0x1600, 0, 0).unwrap();
            // Objects the RPDO cannot carry, or with the wrong size.
            got.push(abort(c.download_u32(1, 0x1600, 1, 0x6041_0010)));
            got.push(abort(c.download_u32(1, 0x1600, 1, 0x6040_0020)));
            got.push(abort(c.download_u32(1, 0x1600, 1, 0x5FFF_0010)));
            // The standard mapping (no E2E): accepted and run.
            c.download_u32(1, 0x1600, 1, 0x6040_0010).unwrap();
            c.download_u32(1, 0x1600, 2, 0x607A_0020).unwrap();
            // Count 3 maps the E2E mapping's old entry 3 (0x6040) twice: refused.
            got.push(abort(c.download_u8(1, 0x1600, 0, 3)));
            // Enabling with count 0: no runnable mapping.
            got.push(abort(c.download_u32(1, 0x1400, 1, 0x201)));
            c.download_u8(1, 0x1600, 0, 2).unwrap();
            c.download_u32(1, 0x1400, 1, 0x201).unwrap();
            got
        });
        assert_eq!(
            r.0.iter().map(|a| a.code()).collect::<Vec<_>>(),
            [
                SdoAbort::UNSUPPORTED_ACCESS,
                SdoAbort::UNSUPPORTED_ACCESS,
                SdoAbort::VALUE_OUT_OF_RANGE,
                SdoAbort::UNSUPPORTED_ACCESS,
                SdoAbort::CANNOT_MAP,
                SdoAbort::CANNOT_MAP,
                // The server's generic check of CiA 301 (0x06040041 for unknown objects too).
                SdoAbort::CANNOT_MAP,
                SdoAbort::GENERAL_PARAMETER_INCOMPATIBILITY,
                SdoAbort::GENERAL_PARAMETER_INCOMPATIBILITY,
            ]
            .map(|a| a.code())
        );
        let (rpdo, _) = r.1.drives[0].1.codecs();
        assert!(!rpdo.is_e2e());
        assert_eq!(rpdo.frame_len(), 6);
    }
}
