//! Interop test 1 of issue 14: python-canopen (the stack rig integrators script with) as the
//! CANopen master of `vpg rig actuators` on a real kernel CAN interface.
//!
//! The master (`tests/python/canopen_master.py`) reads 0x1000 / 0x1018 / 0x6041 by SDO,
//! the 36-byte device name 0x1008 by segmented upload, uploads every readable object of the
//! EDS that `vpg rig eds` wrote and compares it with python-canopen's reading of that EDS,
//! gets the CiA 301 abort codes for the error cases, writes a string by segmented download,
//! reads the PDO configuration back (`tpdo.read()`), walks CiA 402 to OPERATION ENABLED with
//! `BaseNode402` over SDO, and streams 1000 CSP setpoints (a 2 mm, 2 Hz sine) in stepped mode
//! (RPDO + SYNC per cycle, python-canopen's PDO codec). This test asserts the numbers.
//!
//! Needs `VPG_CAN_IFACE` (run through `scripts/with-vcan`) and python-canopen; skipped
//! loudly otherwise.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;

const CYCLES: usize = 1000;

static BUS: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

fn u(v: &Value, k: &str) -> u64 {
    v[k].as_u64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

/// The (index, sub-index) of every entry of an EDS (CiA 306) that SDO can read: each
/// `[XXXX]` / `[XXXXsubY]` section whose AccessType is ro, rw, rwr, rww or const. A record's
/// own `[XXXX]` section has no AccessType and is not an entry. Read from the text here, apart
/// from both EDS readers under test; our writer uses no CompactSubObj (asserted).
fn readable_entries(eds: &str) -> BTreeSet<(u64, u64)> {
    let mut out = BTreeSet::new();
    let mut section: Option<(u64, u64)> = None;
    for line in eds.lines() {
        let line = line.split(';').next().unwrap().trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            let (idx, sub) = match name.to_ascii_lowercase().split_once("sub") {
                Some((i, s)) => (i.to_string(), Some(s.to_string())),
                None => (name.to_string(), None),
            };
            section = match (u64::from_str_radix(&idx, 16), sub) {
                (Ok(i), None) if idx.len() == 4 => Some((i, 0)),
                (Ok(i), Some(s)) if idx.len() == 4 => {
                    Some((i, u64::from_str_radix(&s, 16).expect("sub-index in hex")))
                }
                _ => None,
            };
            continue;
        }
        let Some((key, value)) = line.split_once('=') else {
            continue;
        };
        let key = key.trim().to_ascii_lowercase();
        assert_ne!(key, "compactsubobj", "CompactSubObj in our EDS");
        if let (Some(entry), "accesstype") = (section, key.as_str()) {
            let access = value.trim().to_ascii_lowercase();
            if ["ro", "rw", "rwr", "rww", "const"].contains(&access.as_str()) {
                out.insert(entry);
            }
        }
    }
    out
}

#[test]
fn python_canopen_master_drives_our_virtual_drive() {
    master_against("vcan_canopen_master", "master", None);
}

/// The same against the standard CiA 402 CSP mapping on a classic bus, as off-the-shelf
/// drives ship (no E2E objects, no force object, SYNC without counter, 6-byte PDOs): the road
/// rig on one classic bus (vcan has no bit timing: the load limit is raised to carry the
/// 97.8 % a real 1 Mbit/s bus could not).
#[test]
fn python_canopen_master_drives_our_virtual_drive_in_the_standard_classic_mapping() {
    let text = tests::standard_mapping(rig_io::rig::DEFAULT_ROAD_RIG)
        .replace("fd = true", "fd = false")
        .replace("max_load_percent = 70.0", "max_load_percent = 99.0");
    master_against("vcan_canopen_master standard", "standard", Some(text));
}

/// Test 1 against the virtual drive of node 1 of `rig_text` (None: the default rig).
fn master_against(test: &str, tag: &str, rig_text: Option<String>) {
    let Some(iface) = tests::can_iface(test) else {
        return;
    };
    if !tests::python_peer(test, "canopen") {
        return;
    }
    // One test at a time on the interface (the same node IDs).
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = tests::scratch_dir("vcan-canopen", tag);
    let mut rig_args: Vec<String> = Vec::new();
    let rig = match &rig_text {
        None => rig_io::rig::RigConfig::load(None).unwrap(),
        Some(t) => {
            let p = d.join("rig.toml");
            std::fs::write(&p, t).unwrap();
            rig_args = vec!["--rig".into(), p.to_str().unwrap().into()];
            rig_io::rig::RigConfig::from_toml(t, "rig.toml").unwrap()
        }
    };
    let rig_args: Vec<&str> = rig_args.iter().map(|s| s.as_str()).collect();
    let eds = d.join("drive.eds");
    let mut eds_args = vec!["rig", "eds", "--node", "1", "-o", eds.to_str().unwrap()];
    eds_args.extend(&rig_args);
    let (code, _, err) = tests::run_vpg(&eds_args);
    assert_eq!(code, 0, "vpg rig eds: {err}");
    // The default rig's bus is CAN FD: the drive's TPDOs are FD frames.
    let fd = rig.buses[0].fd;
    let bus = format!("socketcan:{iface}");
    let act = Command::new(tests::vpg_bin())
        .args(["rig", "actuators", "--bus", &bus, "--clock", "stepped"])
        .args(["--idle-timeout-s", "1000", "--json", "--quiet"])
        .args(&rig_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vpg rig actuators");
    // Let it open its socket and boot (pre-operational) before the master talks.
    std::thread::sleep(Duration::from_millis(500));
    let mut py = Command::new("python3");
    py.arg(repo().join("tests/python/canopen_master.py"))
        .args([
            "--iface",
            &iface,
            "--eds",
            eds.to_str().unwrap(),
            "--node",
            "1",
        ])
        .args(["--cycles", &CYCLES.to_string()]);
    if fd {
        py.arg("--fd");
    }
    let out = py.output().expect("run python3");
    let py_err = String::from_utf8_lossy(&out.stderr).to_string();
    // The master's NMT stop leaves the drive stopped; the operator ends the process.
    let a_out = tests::terminate(act);
    assert!(out.status.success(), "master failed: {py_err}");
    let r: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("master printed no JSON; stderr: {py_err}"));
    let actuators: Value = serde_json::from_slice(&a_out.stdout).unwrap_or_else(|_| {
        panic!(
            "actuators printed no JSON: {}",
            String::from_utf8_lossy(&a_out.stderr)
        )
    });

    // 1. Identity by SDO, against what python-canopen read in our EDS.
    assert_eq!(u(&r, "device_type"), 0x0002_0192, "CiA 402 servo drive");
    assert_eq!(u(&r, "device_type") & 0xFFFF, 402);
    let id: Vec<u64> = r["identity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(id[0], u(&r, "eds_vendor"));
    assert_eq!(id[1], u(&r, "eds_product"));
    assert_eq!(id[3], 1, "serial number = node");
    assert_eq!(
        u(&r, "statusword") & 0x4F,
        0x40,
        "switch on disabled after boot"
    );
    assert_eq!(r["device_name"], "vpg virtual servo-hydraulic actuator");

    // 2. Every readable object of the EDS, uploaded, equals the EDS. Which entries are
    // readable is read here from the EDS text the drive wrote, not from python-canopen's
    // parse: an entry it skipped (or one our writer put in an unreadable form) would show.
    let readable = readable_entries(&std::fs::read_to_string(&eds).unwrap());
    let uploaded: Vec<(u64, u64)> = r["uploaded"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e[0].as_u64().unwrap(), e[1].as_u64().unwrap()))
        .collect();
    let uploaded_set: BTreeSet<(u64, u64)> = uploaded.iter().copied().collect();
    assert_eq!(
        uploaded.len(),
        uploaded_set.len(),
        "an entry uploaded twice"
    );
    let hex = |s: &BTreeSet<(u64, u64)>| -> Vec<String> {
        s.iter().map(|(i, s)| format!("{i:04X}sub{s}")).collect()
    };
    assert_eq!(
        hex(&uploaded_set),
        hex(&readable),
        "uploaded entries vs the readable entries of the EDS"
    );
    let (compared, process) = (u(&r, "compared"), u(&r, "process_values"));
    eprintln!(
        "SDO uploads: {} readable EDS entries, {compared} compared by value, {process} process values by size",
        readable.len()
    );
    assert_eq!(compared + process, readable.len() as u64);
    // The CiA 402 process values the stream below relies on are among them.
    for idx in [0x6041, 0x6064] {
        assert!(
            readable.contains(&(idx, 0)),
            "{idx:04X} not readable in the EDS"
        );
    }
    assert_eq!(
        r["mismatches"],
        serde_json::json!([]),
        "uploads differing from the EDS"
    );

    // 3. Abort codes of CiA 301.
    assert_eq!(u(&r, "abort_write_read_only"), 0x0601_0002);
    assert_eq!(u(&r, "abort_unknown_index"), 0x0602_0000);
    assert_eq!(u(&r, "abort_unknown_sub"), 0x0609_0011);
    assert_eq!(u(&r, "abort_wrong_length"), 0x0607_0010);
    assert_eq!(u(&r, "abort_out_of_range"), 0x0609_0030);
    // 4. Segmented download read back.
    assert_eq!(r["segmented_download"], true);

    // 5. The PDO configuration read back: TPDO1 on 0x181 and RPDO1 on 0x201, every SYNC,
    // carrying the statusword and controlword + target position.
    let tpdo = &r["tpdo"][0];
    let rpdo = &r["rpdo"][0];
    assert_eq!(
        (u(tpdo, "cob_id"), tpdo["enabled"].as_bool()),
        (0x181, Some(true))
    );
    assert_eq!(
        (u(rpdo, "cob_id"), rpdo["enabled"].as_bool()),
        (0x201, Some(true))
    );
    assert_eq!((u(tpdo, "trans_type"), u(rpdo, "trans_type")), (1, 1));
    let has = |m: &Value, idx: u64, bits: u64| {
        m["map"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e[0].as_u64() == Some(idx) && e[2].as_u64() == Some(bits))
    };
    assert!(has(tpdo, 0x6041, 16), "{tpdo}");
    assert!(has(rpdo, 0x6040, 16) && has(rpdo, 0x607A, 32), "{rpdo}");
    // Read back by SDO, each mapping is the one the rig configures for node 1 (the default
    // road rig: E2E CRC + counter in front, the load cell's force in the TPDO; the standard
    // one: 0x6040 + 0x607A, 0x6041 + 0x6064), and fits the bus's frame: 8 bytes classic,
    // 64 bytes FD.
    let act = &rig.actuators[0];
    let drive_cfg = rig_io::drive::DriveConfig::from_actuator(act, rig.dt_s(), fd);
    let configured = |dir, force| -> Vec<Vec<u64>> {
        rig_io::pdo::builtin_mapping(drive_cfg.pdo_mapping, dir, force)
            .iter()
            .map(|o| {
                let e = o.entry() as u64;
                vec![e >> 16, (e >> 8) & 0xFF, e & 0xFF]
            })
            .collect()
    };
    let read_back = |m: &Value| -> Vec<Vec<u64>> {
        m["map"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| (0..3).map(|k| e[k].as_u64().unwrap()).collect())
            .collect()
    };
    use rig_io::pdo::Direction;
    assert_eq!(
        read_back(tpdo),
        configured(Direction::Tpdo, drive_cfg.force.as_ref()),
        "TPDO1 mapping"
    );
    assert_eq!(
        read_back(rpdo),
        configured(Direction::Rpdo, None),
        "RPDO1 mapping"
    );
    for m in [tpdo, rpdo] {
        let bits: u64 = read_back(m).iter().map(|e| e[2]).sum();
        assert!(bits <= if fd { 512 } else { 64 }, "{m}");
    }

    // 6. CiA 402 walked by SDO: the statusword of each state.
    assert_eq!(r["op_mode"], "CYCLIC SYNCHRONOUS POSITION");
    let walk = r["walk"].as_array().unwrap();
    let sw: Vec<u64> = walk.iter().map(|w| w[1].as_u64().unwrap() & 0x6F).collect();
    assert_eq!(sw, [0x21, 0x23, 0x27], "{walk:?}");
    assert_eq!(r["state"], "OPERATION ENABLED");

    // 7. The stepped CSP stream: every SYNC answered, the drive stays enabled, and the rod
    // follows the 2 mm sine with a lag of a few cycles (one for the SYNC latch, about 3 ms
    // of the 50 Hz position loop).
    assert_eq!(u(&r, "missed_tpdo"), 0);
    let sp: Vec<f64> = r["setpoints_inc"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let fb: Vec<f64> = r["feedback_inc"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(sp.len(), CYCLES);
    assert!(
        r["statuswords"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s.as_u64().unwrap() & 0x6F == 0x27)
    );
    let x0 = r["x0"].as_f64().unwrap();
    let rms = |lag: usize| {
        let n = (100..CYCLES).count() as f64;
        ((100..CYCLES)
            .map(|k| (fb[k] - sp[k - lag]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let (lag, err) = (0..20)
        .map(|l| (l, rms(l)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let swing =
        fb.iter().cloned().fold(f64::MIN, f64::max) - fb.iter().cloned().fold(f64::MAX, f64::min);
    eprintln!(
        "CSP stream: best lag {lag} cycles, RMS error {err:.1} µm, swing {swing:.0} µm (x0 {x0})"
    );
    assert!((2..=6).contains(&lag), "lag {lag}");
    // 10 µm feedback resolution and a sub-cycle phase remainder: well under 30 µm.
    assert!(err < 30.0, "RMS tracking error {err} µm");
    assert!(
        (swing - 4000.0).abs() < 100.0,
        "swing {swing} µm of a 4000 µm peak-to-peak sine"
    );

    // 8. NMT stop, then start (CiA 301): stopped, the node answered no SYNC with a TPDO
    // and no SDO, and its heartbeat went on saying Stopped (0x04), as python-canopen
    // decodes it; started again, every SYNC is answered, the rod follows the new stream
    // from where it stood, and the heartbeat says Operational (0x05).
    assert_eq!(u(&r, "stopped_tpdos"), 0, "TPDOs from a stopped node");
    assert_eq!(r["stopped_sdo"], "timeout", "a stopped node answered SDO");
    let hbs = |k: &str| -> Vec<u64> {
        r[k].as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect()
    };
    let stopped_hb = hbs("stopped_heartbeats");
    // 300 SYNCs at the rig's 100 ms heartbeat: at least two heartbeats, all "stopped".
    assert!(stopped_hb.len() >= 2, "{stopped_hb:?}");
    assert!(stopped_hb.iter().all(|&s| s == 0x04), "{stopped_hb:?}");
    let resumed_hb = hbs("resumed_heartbeats");
    assert!(
        !resumed_hb.is_empty() && resumed_hb.iter().all(|&s| s == 0x05),
        "{resumed_hb:?}"
    );
    assert_eq!(u(&r, "resumed_missed_tpdo"), 0);
    assert_eq!(
        u(&r, "resumed_statusword") & 0x6F,
        0x27,
        "still operation enabled"
    );
    let sp2: Vec<f64> = serde_json::from_value(r["resumed_setpoints_inc"].clone()).unwrap();
    let fb2: Vec<f64> = serde_json::from_value(r["resumed_feedback_inc"].clone()).unwrap();
    assert_eq!(sp2.len(), 200);
    // A 0.5 mm, 5 Hz sine after the stop: the rod follows within the tracking error of
    // the first stream (plus the lag's share of a faster sine) from where it stood.
    let err2 = ((50..200)
        .map(|k| (fb2[k] - sp2[k - lag]).powi(2))
        .sum::<f64>()
        / 150.0)
        .sqrt();
    assert!(err2 < 60.0, "resumed RMS tracking error {err2} µm");
    let swing2 =
        fb2.iter().cloned().fold(f64::MIN, f64::max) - fb2.iter().cloned().fold(f64::MAX, f64::min);
    assert!((swing2 - 1000.0).abs() < 100.0, "resumed swing {swing2} µm");

    // The drive's own account.
    let n1 = &actuators["nodes"][0];
    assert_eq!(n1["nmt"], "Stopped", "{n1}");
    assert_eq!(actuators["reason"], "signal", "{actuators}");
    assert_eq!(u(n1, "node"), 1);
    assert_eq!(n1["drive"], "OperationEnabled", "{n1}");
    assert_eq!(u(n1, "bad_frames"), 0, "{n1}");
    assert_eq!(u(n1, "fault_code"), 0, "{n1}");
    // The stream's setpoints and the resumed ones; none while stopped.
    assert_eq!(u(n1, "setpoints"), CYCLES as u64 + 200, "{n1}");
    assert_eq!(n1["actuator_name"], "left front wheel pan, 25 kN");
    assert!(u(n1, "sdo_aborts") >= 5, "{n1}");
}
