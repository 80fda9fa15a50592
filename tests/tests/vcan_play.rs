//! `vpg rig play` over a real kernel CAN interface (issue 18): `vpg rig actuators` carries
//! the modal car on its pans in its own process (`specimen = "vehicle"`, stepped), the
//! controller plays a drive to it over SocketCAN, and the rig's DAQ module sends the
//! corners' sensors in its CAN FD frame. The response file is byte for byte the one of the
//! in-process loopback rig for the same inputs: the two-process rig is the same rig.
//!
//! Needs `VPG_CAN_IFACE` (run through `scripts/with-vcan`); skipped loudly otherwise.

use rig_io::bus::Bus;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn play_args(
    m: &Path,
    rig: &Path,
    drive: &Path,
    resp: &Path,
    log: &Path,
    bus: &str,
) -> Vec<String> {
    [
        "rig",
        "play",
        "--model",
        m.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--drive",
        drive.to_str().unwrap(),
        "--response",
        resp.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--clock",
        "stepped",
        "--tire",
        "point",
        "--ramp-s",
        "0.1",
        "--bus",
        bus,
        "--json",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

#[test]
fn a_drive_played_over_vcan_to_the_vehicle_gives_the_loopback_response() {
    let Some(iface) = tests::can_iface("vcan_play") else {
        return;
    };
    let d = tests::scratch_dir("vcan_play", "vehicle");
    let m = tests::write_small_car(&d);
    let rig = d.join("vehicle-4poster.toml");
    std::fs::write(&rig, rig_io::rig::VEHICLE_RIG).unwrap();
    // 0.3 s of a 5 Hz pitch-and-heave, 4 mm.
    let mut s = String::from("t_s,FL,FR,RL,RR\n");
    for k in 0..300 {
        let t = k as f64 * 1e-3;
        let x = |ph: f64| 0.004 * (2.0 * std::f64::consts::PI * 5.0 * t + ph).sin();
        s.push_str(&format!(
            "{t:.6},{},{},{},{}\n",
            x(0.0),
            x(0.0),
            x(1.0),
            x(1.0)
        ));
    }
    let drive = d.join("drive.csv");
    std::fs::write(&drive, s).unwrap();

    // The in-process rig.
    let (resp_lb, log_lb) = (d.join("loopback.rsp"), d.join("loopback.vpglog"));
    let out = Command::new(tests::vpg_bin())
        .args(play_args(&m, &rig, &drive, &resp_lb, &log_lb, "loopback"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "loopback play: {}",
        String::from_utf8_lossy(&out.stderr)
    );

    // The actuator process with the car on its pans.
    let mut hb = rig_io::bus::socketcan::SocketCanBus::open(&iface, false, &[(0x700, 0x780)])
        .expect("open the CAN interface");
    let mut act = Command::new(tests::vpg_bin())
        .args(["rig", "actuators", "--bus", &format!("socketcan:{iface}")])
        .args([
            "--rig",
            rig.to_str().unwrap(),
            "--model",
            m.to_str().unwrap(),
        ])
        .args([
            "--tire",
            "point",
            "--clock",
            "stepped",
            "--idle-timeout-s",
            "120",
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vpg rig actuators");
    let t0 = Instant::now();
    loop {
        if let Ok(Some(rig_io::bus::BusEvent::Frame(f))) = hb.wait(Duration::from_millis(50))
            && f.id() & !0x7F == 0x700
        {
            break;
        }
        assert!(
            act.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(30),
            "vpg rig actuators did not boot"
        );
    }
    // Count the DAQ module's frames on the wire (an independent listener).
    let mut daq = rig_io::bus::socketcan::SocketCanBus::open(&iface, true, &[(0x2C0, 0x7FF)])
        .expect("open the CAN interface");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let counter = std::thread::spawn(move || {
        let (mut n, mut bad) = (0usize, 0usize);
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(Some(rig_io::bus::BusEvent::Frame(f))) = daq.wait(Duration::from_millis(20)) {
                if f.data().len() == 32 {
                    n += 1;
                } else {
                    bad += 1;
                }
            }
        }
        (n, bad)
    });
    let (resp_can, log_can) = (d.join("vcan.rsp"), d.join("vcan.vpglog"));
    let out = Command::new(tests::vpg_bin())
        .args(play_args(
            &m,
            &rig,
            &drive,
            &resp_can,
            &log_can,
            &format!("socketcan:{iface}"),
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    // The play's NMT stop leaves the drives stopped, waiting for the next test.
    let a_out = tests::terminate(act);
    let a: serde_json::Value = serde_json::from_slice(&a_out.stdout).unwrap_or_default();
    assert_eq!(a["reason"], "signal", "{a}");
    assert_eq!(out.status.code(), Some(0), "vcan play: {err}");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (daq_frames, bad) = counter.join().unwrap();
    // Ramps 2 × 0.1 s + 0.3 s: one 32-byte frame for the four corners per SYNC.
    assert_eq!(bad, 0, "DAQ frames of another length than four corners'");
    assert!(daq_frames >= 500, "{daq_frames} DAQ frames seen");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["samples"], 300);
    assert_eq!(
        std::fs::read(&resp_can).unwrap(),
        std::fs::read(&resp_lb).unwrap(),
        "the response over vcan differs from the loopback rig's"
    );
}
