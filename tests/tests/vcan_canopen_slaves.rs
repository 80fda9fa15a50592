//! Interop test 2 of issue 14: four python-canopen 2.4.1 `LocalNode` slaves built from a
//! vendor's CiA 402 EDS (`tests/python/cia402_csp_drive.eds`, written by hand, not by vpg),
//! with the small CiA 402 state machine of `tests/python/canopen_slaves.py`, on a real kernel
//! CAN interface. `vpg rig run --clock stepped` configures them over SDO (type and identity
//! checked, PDO remap, 0x6060 = 8 read back in 0x6061, heartbeat, 0x1019, 0x607D, 0x6065),
//! starts them, walks them to Operation enabled and streams setpoints for 2 s; every target
//! a slave received equals the setpoint in our log for that cycle within one increment. A
//! slave with the wrong identity, or the wrong device type, is refused before start (exit 2,
//! node and object named, no NMT start on the bus).
//!
//! The slaves count every SYNC they see, the one of the controller's clock probe before NMT
//! start included ([`PROBE_SYNCS`]): the target a slave received after `s` SYNCs is the
//! setpoint of log cycle `s - PROBE_SYNCS`.
//!
//! Needs `VPG_CAN_IFACE` (run through `scripts/with-vcan`) and python-canopen.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static BUS: Mutex<()> = Mutex::new(());

/// SYNCs before the controller's first cycle: the one its clock probe sends
/// (`rig_io::clock_probe`), after the SDO configuration, before NMT start.
const PROBE_SYNCS: u64 = 1;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The CSP 4-poster of the shipped rigs on one classic bus (vcan has no bit timing: the limit
/// is raised to carry the 97.8 % a real 1 Mbit/s bus could not), the fixture's identity.
fn rig_text() -> String {
    let csp = std::fs::read_to_string(repo().join("rigs/csp-4poster.toml")).unwrap();
    let one_bus = csp
        .replace("bus = \"can1\"", "bus = \"can0\"")
        .replace(
            "[[bus]]\nname = \"can1\"\nfd = false\nbitrate_bps = 1000000\nmax_load_percent = 70.0\nsync_counter_overflow = 0\n",
            "",
        )
        .replace("max_load_percent = 70.0", "max_load_percent = 99.0")
        // The slaves report position only (the fixture's TPDO has no 0x6077).
        .lines()
        .filter(|l| !l.starts_with("force = {"))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(!one_bus.contains("can1"), "{one_bus}");
    one_bus
}

struct Slaves {
    child: Child,
    out: PathBuf,
}

fn start_slaves(iface: &str, d: &Path, extra: &[&str], timeout_s: u32) -> Slaves {
    let out = d.join("slaves.json");
    let ready = d.join("slaves.ready");
    let _ = std::fs::remove_file(&out);
    let _ = std::fs::remove_file(&ready);
    let child = Command::new("python3")
        .arg(repo().join("tests/python/canopen_slaves.py"))
        .args(["--iface", iface, "--nodes", "1,2,3,4", "--eds"])
        .arg(repo().join("tests/python/cia402_csp_drive.eds"))
        .arg("--out")
        .arg(&out)
        .arg("--ready")
        .arg(&ready)
        .args(["--timeout-s", &timeout_s.to_string()])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let t0 = Instant::now();
    while !ready.exists() {
        assert!(
            // python3 importing canopen in an emulated guest of a loaded host is slow.
            t0.elapsed() < Duration::from_secs(180),
            "the python slaves did not come up"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    Slaves { child, out }
}

fn finish(s: Slaves) -> serde_json::Value {
    let o = s.child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "slaves: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&s.out).unwrap()).unwrap()
}

fn run_rig(iface: &str, d: &Path, duration_s: f64) -> (i32, serde_json::Value, String, PathBuf) {
    let m = tests::write_small_car(d);
    let r = tests::write_track(d, "bump.csv", 2000, |u| {
        if (4.0..4.5).contains(&u) { 0.03 } else { 0.0 }
    });
    let rig = d.join("rig.toml");
    std::fs::write(&rig, rig_text()).unwrap();
    let log = d.join("run.vpglog");
    let (code, j, err) = tests::RigRun::new(&m, &r, &log)
        .speed_kmh(20.0)
        .duration_s(duration_s)
        .tire("point")
        .stepped()
        .args(&["--rig", rig.to_str().unwrap()])
        .args(&["--bus", &format!("socketcan:{iface}")])
        .run_json();
    (code, j, err, log)
}

#[test]
fn python_canopen_slaves_are_configured_enabled_and_follow() {
    let test = "vcan_canopen_slaves";
    let Some(iface) = tests::can_iface(test) else {
        return;
    };
    if !tests::python_peer(test, "canopen") {
        return;
    }
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = tests::scratch_dir("vcan-slaves", "run");
    let slaves = start_slaves(&iface, &d, &[], 300);
    let (code, j, err, log) = run_rig(&iface, &d, 2.0);
    let s = finish(slaves);
    assert_eq!(code, 0, "rig run: {err}\n{j}");
    assert_eq!(j["state"], "completed", "{j}");
    assert!(s["stopped_by_nmt"].as_bool().unwrap(), "{s}");
    let cycles = j["cycles"].as_u64().unwrap();
    assert!(cycles >= 2000, "{cycles} cycles");
    // What the boot-up configuration found: the fixture's identity, not our virtual drive.
    let boot = j["boot"].as_array().unwrap();
    assert_eq!(boot.len(), 4, "{j}");
    for b in boot {
        assert_eq!(b["device_type"], 0x0002_0192, "{b}");
        assert_eq!(b["identity"]["1"], 0xABCD, "{b}");
        assert_eq!(b["identity"]["2"], 0x4020, "{b}");
        assert_eq!(b["virtual_drive"], false, "{b}");
        // RPDO remap 8 writes (COB-ID, type, timer, count 0, 2 entries, count, COB-ID), TPDO
        // 7 (no timer), 0x6060, then six: 0x1017, 0x1016, 0x1019, 0x607D:01/02, 0x6065.
        assert_eq!(b["sdo_writes"], 8 + 7 + 1 + 6, "{b}");
    }
    // Their heartbeat runs on their own timer (python-canopen's): a stepped controller
    // says so, and runs (they are not our virtual drives, whose clock it would refuse).
    assert!(
        j["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains("not vpg virtual drives")),
        "{}",
        j["warnings"]
    );

    // Our log's setpoints, per cycle, in increments (1 µm per increment).
    let csv = d.join("run.csv");
    let (c, _, e) = tests::run_vpg(&[
        "log",
        "export",
        log.to_str().unwrap(),
        "--format",
        "csv",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(c, 0, "{e}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let cyc = col("cycle");
    let sp: Vec<usize> = (0..4)
        .map(|i| col(&format!("ch{i}.sp_position_m")))
        .collect();
    let mut setpoints = std::collections::HashMap::new();
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        let k: u64 = v[cyc].parse().unwrap();
        let x: Vec<f64> = sp.iter().map(|&c| v[c].parse().unwrap()).collect();
        setpoints.insert(k, x);
    }

    let rig = rig_io::rig::RigConfig::from_toml(&rig_text(), "rig.toml").unwrap();
    let mut moving = 0usize;
    for (i, a) in rig.actuators.iter().enumerate() {
        let n = &s["nodes"][a.node.to_string()];
        // Configured over SDO by the master, as the rig says.
        assert_eq!(n["nmt_state"], "STOPPED", "node {}: {n}", a.node);
        assert_eq!(n["bad_rpdo"], 0);
        let map = |k: &str| -> Vec<Vec<u64>> { serde_json::from_value(n[k].clone()).unwrap() };
        assert_eq!(map("rpdo_mapping"), [[0x6040, 0, 16], [0x607A, 0, 32]]);
        assert_eq!(map("tpdo_mapping"), [[0x6041, 0, 16], [0x6064, 0, 32]]);
        assert_eq!(n["tpdo_type"], 1);
        assert_eq!(n["rpdo_cob"], 0x200 + a.node as u64);
        assert_eq!(n["tpdo_cob"], 0x180 + a.node as u64);
        assert_eq!(n["mode_display"], 8);
        assert_eq!(n["heartbeat_ms"], 100);
        assert_eq!(n["sync_overflow"], 0);
        assert_eq!(n["sw_limits"], serde_json::json!([-125000, 125000]));
        assert_eq!(n["following_error_window"], 20000);
        // Walked to Operation enabled, then received a target every cycle.
        let received: Vec<(u64, i64)> = serde_json::from_value(n["received"].clone()).unwrap();
        assert!(
            received.len() as u64 >= cycles - 20,
            "node {}: {} targets in {cycles} cycles",
            a.node,
            received.len()
        );
        let k = a.scaling();
        let mut span = (i64::MAX, i64::MIN);
        for &(syncs, target) in &received {
            let cycle = syncs - PROBE_SYNCS;
            let x = setpoints
                .get(&cycle)
                .unwrap_or_else(|| panic!("node {}: no log row for cycle {cycle}", a.node))[i];
            let expected = (x * a.increments_per_m).round() as i64;
            assert!(
                (target - expected).abs() <= 1,
                "node {} cycle {cycle}: slave received {target} increments, our log says {x} m ({expected})",
                a.node
            );
            assert!((k.min_inc as i64..=k.max_inc as i64).contains(&target));
            span = (span.0.min(target), span.1.max(target));
        }
        // The bump moved the pans: the comparison covered a real stream, not a constant.
        if span.1 - span.0 > 1000 {
            moving += 1;
        }
    }
    assert!(moving >= 2, "no pan moved by more than 1 mm");
    // The controller saw the slaves' feedback every cycle (TPDO on every SYNC).
    assert!(
        j["bus"]["feedback_ok"].as_u64().unwrap() >= 4 * (cycles - 2),
        "{}",
        j["bus"]
    );
}

fn refused(extra: &[&str], object: &str) {
    let test = "vcan_canopen_slaves refused";
    let Some(iface) = tests::can_iface(test) else {
        return;
    };
    if !tests::python_peer(test, "canopen") {
        return;
    }
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = tests::scratch_dir("vcan-slaves", &extra[0].replace('-', ""));
    let slaves = start_slaves(&iface, &d, extra, 20);
    let (code, j, err, _) = run_rig(&iface, &d, 0.5);
    let s = finish(slaves);
    assert_eq!(code, 2, "{err}\n{j}");
    assert!(err.contains("node 3") && err.contains(object), "{err}");
    // Refused before start: no NMT start reached the bus, every slave still pre-operational.
    let nmt: Vec<Vec<u8>> = serde_json::from_value(s["nmt"].clone()).unwrap();
    assert!(nmt.iter().all(|c| c[0] != 0x01), "NMT start sent: {nmt:?}");
    for n in 1..=4 {
        assert_eq!(s["nodes"][n.to_string()]["nmt_state"], "PRE-OPERATIONAL");
        assert!(
            s["nodes"][n.to_string()]["sdo_writes"]
                .as_array()
                .unwrap()
                .is_empty(),
            "node {n} was written before the refusal"
        );
    }
}

#[test]
fn a_slave_with_the_wrong_identity_is_refused_before_start() {
    refused(&["--wrong-product", "3"], "0x1018:02");
}

#[test]
fn a_slave_with_the_wrong_device_type_is_refused_before_start() {
    refused(&["--wrong-device-type", "3"], "0x1000");
}
