//! Two processes over a real kernel CAN interface: `vpg rig actuators` (the virtual rig)
//! and `vpg rig run --bus socketcan:$VPG_CAN_IFACE` (the controller), stepped, in both rig
//! modes. Each run completes; two stepped runs give identical logs; the actuators' capture
//! in candump format decodes with our DBC (parsed by can-dbc), every PDO with a valid CRC
//! and counter sequence.
//!
//! Needs `VPG_CAN_IFACE` (run through `scripts/with-vcan`); skipped loudly otherwise.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Duration;

use can_dbc::{Dbc, MessageId, ValueType};
use rig_io::canopen::Message;
use rig_io::pdo::{Direction, PdoRx};
use rig_io::rig::RigConfig;

/// The tests share one interface and the rig's COB-IDs: one at a time.
static BUS: Mutex<()> = Mutex::new(());

fn dir(name: &str) -> PathBuf {
    tests::scratch_dir("vcan-rig", name)
}

fn inputs(d: &Path) -> (PathBuf, PathBuf) {
    let m = tests::write_small_car(d);
    let r = tests::write_track(d, "bump.csv", 2000, |u| {
        if (5.0..5.5).contains(&u) { 0.03 } else { 0.0 }
    });
    (m, r)
}

struct Pair {
    run: serde_json::Value,
    actuators: serde_json::Value,
    log: Vec<u8>,
    capture: String,
}

fn pair(iface: &str, d: &Path, rig: &Path, tag: &str) -> Pair {
    let (m, r) = inputs(d);
    let cap = d.join(format!("{tag}.candump"));
    let log = d.join(format!("{tag}.vpglog"));
    let bus = format!("socketcan:{iface}");
    let act = Command::new(tests::vpg_bin())
        .args([
            "rig",
            "actuators",
            "--bus",
            &bus,
            "--rig",
            rig.to_str().unwrap(),
        ])
        .args([
            "--capture",
            cap.to_str().unwrap(),
            "--idle-timeout-s",
            "120",
            "--clock",
            "stepped",
            "--json",
            "--quiet",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vpg rig actuators");
    // Let it open its sockets and boot before the controller's NMT start.
    std::thread::sleep(Duration::from_millis(500));
    let out = Command::new(tests::vpg_bin())
        .args([
            "rig",
            "run",
            "--model",
            m.to_str().unwrap(),
            "--road",
            r.to_str().unwrap(),
        ])
        .args([
            "--speed-kmh",
            "30",
            "--duration",
            "0.8",
            "--log",
            log.to_str().unwrap(),
        ])
        .args(["--tire", "point", "--clock", "stepped", "--bus", &bus])
        .args(["--rig", rig.to_str().unwrap(), "--json", "--quiet"])
        .output()
        .expect("run vpg rig run");
    let run_err = String::from_utf8_lossy(&out.stderr).to_string();
    let run: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("rig run printed no JSON; stderr: {run_err}"));
    // The controller's NMT stop leaves the drives stopped; the operator ends the process.
    let a_out = tests::terminate(act);
    assert!(
        a_out.status.success(),
        "actuators: {}",
        String::from_utf8_lossy(&a_out.stderr)
    );
    let actuators: serde_json::Value = serde_json::from_slice(&a_out.stdout).unwrap();
    assert_eq!(out.status.code(), Some(0), "rig run: {run_err}\n{run}");
    Pair {
        run,
        actuators,
        log: std::fs::read(&log).unwrap(),
        capture: std::fs::read_to_string(&cap).unwrap(),
    }
}

fn signal(data: &[u8], s: &can_dbc::Signal) -> f64 {
    let mut w = [0u8; 16];
    w[..data.len().min(16)].copy_from_slice(&data[..data.len().min(16)]);
    let raw = (u128::from_le_bytes(w) >> s.start_bit) as u64 & ((1u64 << s.size) - 1);
    let v = if s.value_type == ValueType::Signed && raw >> (s.size - 1) & 1 == 1 {
        raw as i64 - (1i64 << s.size)
    } else {
        raw as i64
    };
    v as f64 * s.factor + s.offset
}

/// Every captured frame is a message of the DBC; PDOs decode by the rig's mapping (with E2E:
/// CRCs and counters valid); the DBC's signals give the values our decoder gives.
fn check_capture(capture: &str, dbc_text: &str, rig: &RigConfig) -> usize {
    let dbc = Dbc::try_from(dbc_text).expect("our DBC parses");
    let lines = rig_io::candump::parse(capture).expect("candump format");
    assert!(lines.len() > 100, "{} frames captured", lines.len());
    let mut rx: std::collections::HashMap<u16, PdoRx> = Default::default();
    let mut pdos = 0;
    for l in &lines {
        let f = &l.frame;
        let msg = dbc
            .messages
            .iter()
            .find(|m| m.id == MessageId::Standard(f.id()))
            .unwrap_or_else(|| panic!("frame {:?} has no DBC message", f));
        assert_eq!(msg.size as usize, f.len(), "{}", msg.name);
        let sig = |suffix: &str| {
            msg.signals
                .iter()
                .find(|s| s.name.ends_with(suffix))
                .unwrap_or_else(|| panic!("{}: no signal {suffix}", msg.name))
        };
        let node = rig.actuators.iter().find(|a| {
            f.id() == rig_io::canopen::COB_RPDO1 + a.node as u16
                || f.id() == rig_io::canopen::COB_TPDO1 + a.node as u16
        });
        let Some(a) = node else {
            Message::decode(f).unwrap_or_else(|e| panic!("{e}: {f:?}"));
            continue;
        };
        let fd = rig.buses[rig.bus_index(&a.bus).unwrap()].fd;
        let (rc, tc) = (a.rpdo_codec(fd).unwrap(), a.tpdo_codec(fd).unwrap());
        let codec = if f.id() == rc.cob_id { &rc } else { &tc };
        rx.entry(f.id())
            .or_insert_with(|| PdoRx::new(1))
            .check(codec, f)
            .expect("PDO check");
        if codec.dir == Direction::Rpdo {
            let v = rc.decode_rpdo(f).unwrap();
            let x = a.scaling().metres(v.target_inc);
            assert!((signal(f.data(), sig("_PositionSetpoint")) - x).abs() < 1e-9);
        } else {
            let v = tc.decode_tpdo(f).unwrap();
            let x = a.scaling().metres(v.position_inc);
            assert!((signal(f.data(), sig("_Position")) - x).abs() < 1e-9);
            if let Some(force) = v.force_n {
                assert!((signal(f.data(), sig("_Force")) - force).abs() < 1e-6);
            }
        }
        pdos += 1;
    }
    pdos
}

fn check_mode(tag: &str, rig_text: &str, nodes: usize) {
    let Some(iface) = tests::can_iface(&format!("vcan_rig {tag}")) else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir(tag);
    let rig = d.join("rig.toml");
    std::fs::write(&rig, rig_text).unwrap();
    let a = pair(&iface, &d, &rig, "a");
    assert_eq!(a.run["state"], "completed", "{}", a.run);
    assert_eq!(a.actuators["reason"], "signal", "{}", a.actuators);
    for n in a.actuators["nodes"].as_array().unwrap() {
        assert_eq!(n["nmt"], "Stopped", "the controller's NMT stop: {n}");
    }
    assert_eq!(a.actuators["nodes"].as_array().unwrap().len(), nodes);
    let cycles = a.run["cycles"].as_u64().unwrap();
    assert!(cycles >= 800);
    assert_eq!(a.run["bus"]["bad_crc"], 0);
    assert_eq!(a.run["bus"]["feedback_timeouts"], 0, "{}", a.run);
    // Every drive saw every SYNC: the run's, and the clock probe's one before NMT start.
    for n in a.actuators["nodes"].as_array().unwrap() {
        assert_eq!(n["syncs"].as_u64().unwrap(), cycles + 1, "{n}");
        assert_eq!(n["bad_frames"], 0);
    }
    let dbc_path = d.join("rig.dbc");
    let st = Command::new(tests::vpg_bin())
        .args([
            "rig",
            "dbc",
            "--rig",
            rig.to_str().unwrap(),
            "-o",
            dbc_path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(st.status.success());
    let cfg = RigConfig::from_toml(rig_text, "rig.toml").unwrap();
    let pdos = check_capture(
        &a.capture,
        &std::fs::read_to_string(&dbc_path).unwrap(),
        &cfg,
    );
    assert_eq!(pdos as u64, 2 * nodes as u64 * cycles);
    // Stepped: a second pair of processes writes the same log, byte for byte.
    let b = pair(&iface, &d, &rig, "b");
    assert_eq!(b.run["cycles"], a.run["cycles"]);
    assert!(a.log == b.log, "stepped two-process logs differ");
}

#[test]
fn road_mode_two_processes() {
    check_mode("road", rig_io::rig::DEFAULT_ROAD_RIG, 4);
}

/// The same 4-poster with the standard CiA 402 CSP mapping (no E2E objects, no force) and
/// SYNC without counter: both vpg nodes interoperate in it too.
#[test]
fn road_mode_two_processes_standard_mapping() {
    check_mode(
        "road-std",
        &tests::standard_mapping(rig_io::rig::DEFAULT_ROAD_RIG),
        4,
    );
}

#[test]
fn hil_mode_two_processes() {
    let rig = rig_io::rig::DEFAULT_HIL_RIG.replace("\"damper_FL\"", "\"FL_damper\"");
    check_mode("hil", &rig, 1);
}

/// The controller goes silent mid-run (its own injector drops every SYNC, setpoint and NMT
/// frame it sends from cycle 300 on): the stepped actuator process, told to
/// (`--sync-timeout-s 0.5`), lets its own timer take over after 0.5 s without SYNC, each
/// drive's RPDO watchdog faults it (EMCY 0x8250)
/// and the fault reaction ramps it to neutral; SIGTERM then ends the process, which reports
/// every drive in Fault at neutral, never stopped by NMT.
#[test]
fn silent_controller_faults_the_drives() {
    let Some(iface) = tests::can_iface("vcan_rig silent controller") else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = dir("silent");
    let (m, r) = inputs(&d);
    let bus = format!("socketcan:{iface}");
    let act = Command::new(tests::vpg_bin())
        .args(["rig", "actuators", "--bus", &bus, "--idle-timeout-s", "120"])
        .args([
            "--clock",
            "stepped",
            "--sync-timeout-s",
            "0.5",
            "--json",
            "--quiet",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vpg rig actuators");
    std::thread::sleep(Duration::from_millis(500));
    let mut silence = Vec::new();
    for id in ["0x0", "0x80", "0x201", "0x202", "0x203", "0x204"] {
        silence.push(format!("drop:id={id},from=300"));
    }
    let log = d.join("silent.vpglog");
    let out = Command::new(tests::vpg_bin())
        .args(["rig", "run", "--model", m.to_str().unwrap()])
        .args(["--road", r.to_str().unwrap(), "--speed-kmh", "30"])
        .args(["--duration", "1.5", "--log", log.to_str().unwrap()])
        .args(["--tire", "point", "--clock", "stepped", "--bus", &bus])
        .args(["--inject", &silence.join(";"), "--json", "--quiet"])
        .output()
        .expect("run vpg rig run");
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    // The controller itself stops on stale feedback (its SYNCs go nowhere).
    assert_eq!(run["state"], "safe_stop", "{run}");
    assert!(run["cycles"].as_u64().unwrap() > 300, "{run}");
    // 0.5 s until the timer takes over, 20 ms to notice, at most 0.125 m / 50 mm/s = 2.5 s
    // to park.
    std::thread::sleep(Duration::from_secs(4));
    let st = Command::new("kill")
        .args(["-TERM", &act.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let a_out = act.wait_with_output().unwrap();
    let j: serde_json::Value = serde_json::from_slice(&a_out.stdout).unwrap_or_else(|_| {
        panic!(
            "actuators printed no JSON: {}",
            String::from_utf8_lossy(&a_out.stderr)
        )
    });
    assert_eq!(j["reason"], "signal", "{j}");
    assert_eq!(j["clock"], "stepped");
    assert!(j["timer_ticks"].as_u64().unwrap() > 1000, "{j}");
    for n in j["nodes"].as_array().unwrap() {
        assert_eq!(n["nmt"], "Operational", "never stopped by NMT: {n}");
        assert_eq!(n["drive"], "Fault", "{n}");
        assert_eq!(n["fault_code"], 0x8250, "{n}");
        assert!(n["position_m"].as_f64().unwrap().abs() < 1e-3, "{n}");
        // Its clock kept running after the last SYNC.
        assert!(
            n["ticks"].as_u64().unwrap() > n["syncs"].as_u64().unwrap() + 1000,
            "{n}"
        );
    }
}
