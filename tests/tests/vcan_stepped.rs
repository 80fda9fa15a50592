//! Stepped means stepped, over a real kernel CAN interface (issue 16, item 1):
//!
//! - the in-process loopback rig is the same rig as the two-process one: a stepped
//!   `--bus loopback` run and a stepped pair (`vpg rig actuators --clock stepped --model`,
//!   `vpg rig run --bus socketcan:…`) of the same inputs log the same value in every
//!   channel, every cycle, and the same bytes;
//! - a stepped pair whose controller is stopped (SIGSTOP) for 2 s in the middle of the run,
//!   next to CPU hogs, completes, 10 times, each log byte-identical to the loopback run; the
//!   drives' heartbeat consumer reports the silence (wall time) and their physics never
//!   take time from the wall clock;
//! - the controller refuses realtime drives when it is stepped, naming what to start;
//! - realtime `vpg rig actuators` ends on NMT stop even when start and stop arrive together.
//!
//! Needs `VPG_CAN_IFACE` (run through `scripts/with-vcan`); skipped loudly otherwise.

use rig_io::bus::Bus;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The tests share one interface and the rig's COB-IDs: one at a time.
static BUS: Mutex<()> = Mutex::new(());

/// Rig time of each run (s): short, the guest emulates its CPU (and shares it with a hog).
const RUN_S: &str = "0.4";

/// Stopped (SIGSTOP 2 s) runs of the determinism test.
const STOPPED_RUNS: usize = 10;

fn inputs(d: &Path) -> (PathBuf, PathBuf) {
    let m = tests::write_small_car(d);
    let r = tests::write_track(d, "bump.csv", 2000, |u| {
        if (3.0..3.5).contains(&u) { 0.03 } else { 0.0 }
    });
    (m, r)
}

fn run_args(m: &Path, r: &Path, log: &Path, bus: &str) -> Vec<String> {
    [
        "rig",
        "run",
        "--model",
        m.to_str().unwrap(),
        "--road",
        r.to_str().unwrap(),
        "--speed-kmh",
        "30",
        "--duration",
        RUN_S,
        "--log",
        log.to_str().unwrap(),
        "--tire",
        "point",
        "--clock",
        "stepped",
        "--bus",
        bus,
        "--json",
        "--quiet",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// A stepped loopback run of the inputs: its log bytes.
fn loopback_log(d: &Path, m: &Path, r: &Path) -> Vec<u8> {
    let log = d.join("loopback.vpglog");
    let out = Command::new(tests::vpg_bin())
        .args(run_args(m, r, &log, "loopback"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "loopback run: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read(&log).unwrap()
}

fn start_actuators(iface: &str, m: Option<&Path>, clock: &str) -> Child {
    let mut c = Command::new(tests::vpg_bin());
    c.args(["rig", "actuators", "--bus", &format!("socketcan:{iface}")])
        .args(["--idle-timeout-s", "120", "--clock", clock, "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(m) = m {
        c.args(["--model", m.to_str().unwrap()]);
    }
    // Ready when its drives' boot-up heartbeats are on the bus (a loaded guest may take
    // a while to start a process).
    let mut hb = rig_io::bus::socketcan::SocketCanBus::open(iface, false, &[(0x700, 0x780)])
        .expect("open the CAN interface");
    let mut child = c.spawn().expect("start vpg rig actuators");
    let t0 = Instant::now();
    loop {
        if let Ok(Some(rig_io::bus::BusEvent::Frame(f))) = hb.wait(Duration::from_millis(50))
            && f.id() & !0x7F == 0x700
        {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(30),
            "vpg rig actuators did not boot"
        );
    }
    child
}

/// Ends the actuator process (SIGTERM, after the controller's NMT stop left its drives
/// stopped) and returns its JSON report and stderr.
fn finish_actuators(act: Child) -> (serde_json::Value, String) {
    let out = tests::terminate(act);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "actuators: {err}");
    (
        serde_json::from_slice(&out.stdout).unwrap_or_else(|_| panic!("actuators JSON: {err}")),
        err,
    )
}

struct Pair {
    run: serde_json::Value,
    actuators: serde_json::Value,
    actuators_err: String,
    log: Vec<u8>,
    log_path: PathBuf,
    /// Wall time of the controller process.
    controller_s: f64,
}

/// One stepped two-process run; `sigstop_after_syncs`: stop the controller for 2 s once it
/// has sent this many SYNCs (seen on the bus), so the stop lands inside the run proper
/// whatever the start-up takes, between two of the controller's heartbeats.
fn pair(
    iface: &str,
    d: &Path,
    m: &Path,
    r: &Path,
    tag: &str,
    sigstop_after_syncs: Option<u64>,
) -> Pair {
    let act = start_actuators(iface, Some(m), "stepped");
    let log = d.join(format!("{tag}.vpglog"));
    let mut syncs = sigstop_after_syncs.map(|_| {
        rig_io::bus::socketcan::SocketCanBus::open(iface, false, &[(0x080, 0x7FF)])
            .expect("open the CAN interface")
    });
    let t0 = Instant::now();
    let mut ctl = Command::new(tests::vpg_bin())
        .args(run_args(m, r, &log, &format!("socketcan:{iface}")))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vpg rig run");
    if let (Some(k), Some(bus)) = (sigstop_after_syncs, syncs.as_mut()) {
        let mut seen = 0u64;
        while seen < k {
            if let Ok(Some(rig_io::bus::BusEvent::Frame(f))) = bus.wait(Duration::from_millis(50))
                && f.id() == 0x080
            {
                seen += 1;
            }
            assert!(
                ctl.try_wait().unwrap().is_none() && t0.elapsed() < Duration::from_secs(120),
                "rig run {tag} ended or stalled before SYNC {k} ({seen} seen)"
            );
        }
        let pid = ctl.id().to_string();
        assert!(
            Command::new("kill")
                .args(["-STOP", &pid])
                .status()
                .unwrap()
                .success()
        );
        std::thread::sleep(Duration::from_secs(2));
        assert!(
            Command::new("kill")
                .args(["-CONT", &pid])
                .status()
                .unwrap()
                .success()
        );
    }
    let out = ctl.wait_with_output().unwrap();
    let controller_s = t0.elapsed().as_secs_f64();
    let run_err = String::from_utf8_lossy(&out.stderr).to_string();
    let run: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|_| panic!("rig run printed no JSON; stderr: {run_err}"));
    let (actuators, actuators_err) = finish_actuators(act);
    assert_eq!(
        out.status.code(),
        Some(0),
        "rig run {tag}: {run_err}\n{run}"
    );
    Pair {
        run,
        actuators,
        actuators_err,
        log: std::fs::read(&log).unwrap(),
        log_path: log,
        controller_s,
    }
}

/// `vpg log export --format csv`: channel names and rows.
fn channels(log: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let csv = log.with_extension("csv");
    let (code, _, err) = tests::run_vpg(&[
        "log",
        "export",
        log.to_str().unwrap(),
        "--format",
        "csv",
        "-o",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let names = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (names, rows)
}

/// Every channel of two logs, cycle by cycle: the worst difference of each channel that
/// differs (empty when they agree everywhere).
fn channel_differences(a: &Path, b: &Path) -> Vec<String> {
    let (na, ra) = channels(a);
    let (nb, rb) = channels(b);
    assert_eq!(na, nb, "channel lists differ");
    assert_eq!(ra.len(), rb.len(), "cycle counts differ");
    let mut out = Vec::new();
    for (j, name) in na.iter().enumerate() {
        let mut worst = (0.0f64, 0usize);
        for (k, (x, y)) in ra.iter().zip(&rb).enumerate() {
            let dv = (x[j] - y[j]).abs();
            if dv > worst.0 || (x[j].to_bits() != y[j].to_bits() && worst.0 == 0.0) {
                worst = (dv.max(f64::MIN_POSITIVE), k);
            }
        }
        if worst.0 > 0.0 {
            out.push(format!("{name}: up to {:e} (row {})", worst.0, worst.1));
        }
    }
    out
}

fn check_drives_stepped(p: &Pair) {
    let cycles = p.run["cycles"].as_u64().unwrap();
    assert_eq!(p.actuators["reason"], "signal", "{}", p.actuators);
    // Never a period from the wall clock: one tick per SYNC.
    assert_eq!(p.actuators["timer_ticks"], 0, "{}", p.actuators);
    for n in p.actuators["nodes"].as_array().unwrap() {
        // Every SYNC of the run, and the one of the controller's clock probe before it.
        assert_eq!(n["syncs"].as_u64().unwrap(), cycles + 1, "{n}");
        assert_eq!(n["ticks"].as_u64().unwrap(), cycles, "{n}");
        assert_eq!(n["fault_code"], 0, "{n}");
    }
    assert_eq!(p.run["bus"]["feedback_timeouts"], 0, "{}", p.run);
}

#[test]
fn loopback_rig_predicts_the_two_process_rig_in_every_channel() {
    let Some(iface) = tests::can_iface("vcan_stepped loopback == vcan") else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = tests::scratch_dir("vcan-stepped", "same-rig");
    let (m, r) = inputs(&d);
    let lb = loopback_log(&d, &m, &r);
    let p = pair(&iface, &d, &m, &r, "vcan", None);
    check_drives_stepped(&p);
    assert_eq!(p.run["state"], "completed", "{}", p.run);
    let diffs = channel_differences(&d.join("loopback.vpglog"), &p.log_path);
    assert!(diffs.is_empty(), "channels differ:\n{}", diffs.join("\n"));
    assert!(
        p.log == lb,
        "logs differ in bytes but not in any channel value"
    );
}

/// CPU hogs beside the runs, killed when dropped.
struct Hogs(Vec<Child>);

impl Hogs {
    fn start() -> Self {
        // One busy loop per CPU but one, at a lower priority: the guest emulates its CPUs,
        // and a full-priority hog per CPU slows a run a hundredfold.
        let n =
            std::thread::available_parallelism().map_or(1, |n| n.get().saturating_sub(1).max(1));
        Hogs(
            (0..n)
                .map(|_| {
                    Command::new("nice")
                        .args(["-n", "10", "sh", "-c", "while :; do :; done"])
                        .spawn()
                        .expect("start a CPU hog")
                })
                .collect(),
        )
    }
}

impl Drop for Hogs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn stepped_pair_is_deterministic_under_sigstop_and_cpu_load() {
    let Some(iface) = tests::can_iface("vcan_stepped SIGSTOP and CPU hog") else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let t_test = Instant::now();
    let d = tests::scratch_dir("vcan-stepped", "sigstop");
    let (m, r) = inputs(&d);
    let lb = loopback_log(&d, &m, &r);
    let hogs = Hogs::start();
    let n_hogs = hogs.0.len();
    // One run without a stop: the reference for the stopped runs' timing.
    let cal = pair(&iface, &d, &m, &r, "calibration", None);
    check_drives_stepped(&cal);
    assert!(cal.log == lb, "calibration run differs from loopback");
    let cycles = cal.run["cycles"].as_u64().unwrap();
    let mut times = Vec::new();
    for k in 0..STOPPED_RUNS {
        let t = Instant::now();
        // Stopped half-way through the run proper (the clock probe's SYNC comes before it).
        let p = pair(&iface, &d, &m, &r, &format!("run{k}"), Some(cycles / 2));
        times.push(t.elapsed().as_secs_f64());
        assert_eq!(p.run["state"], "completed", "run {k}: {}", p.run);
        check_drives_stepped(&p);
        if p.log != lb {
            let diffs = channel_differences(&d.join("loopback.vpglog"), &p.log_path);
            panic!("run {k}: log differs from loopback:\n{}", diffs.join("\n"));
        }
        // The drives' heartbeat consumer reports the stop as a silence of about 2 s after
        // the SYNC it fell behind, in wall time, and says so on stderr.
        let s = p.actuators["controller_silences"].as_array().unwrap();
        let stop = s
            .iter()
            .find(|x| x["silent_s"].as_f64().unwrap() >= 1.9)
            .unwrap_or_else(|| panic!("run {k}: the 2 s stop was not reported: {s:?}"));
        let after = stop["after_syncs"].as_u64().unwrap();
        // The drives may lag the controller's SYNCs by what their socket holds.
        assert!(
            after > 0 && after < cycles,
            "run {k}: stopped after SYNC {} but reported after SYNC {after} of {cycles}",
            cycles / 2
        );
        assert!(
            p.actuators_err.contains("controller is silent"),
            "{}",
            p.actuators_err
        );
    }
    drop(hogs);
    eprintln!(
        "vcan_stepped: {STOPPED_RUNS} stopped runs of {RUN_S} s rig time with {n_hogs} CPU hog(s): {:.1} s each \
         (controller {:.2} s unstopped), whole test {:.1} s",
        times.iter().sum::<f64>() / times.len() as f64,
        cal.controller_s,
        t_test.elapsed().as_secs_f64()
    );
}

#[test]
fn stepped_controller_refuses_realtime_drives() {
    let Some(iface) = tests::can_iface("vcan_stepped clock mix") else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let d = tests::scratch_dir("vcan-stepped", "mix");
    let (m, r) = inputs(&d);
    let mut act = start_actuators(&iface, None, "realtime");
    let log = d.join("mix.vpglog");
    let out = Command::new(tests::vpg_bin())
        .args(run_args(&m, &r, &log, &format!("socketcan:{iface}")))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("realtime drives"), "{err}");
    assert!(err.contains("vpg rig actuators --clock stepped"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    // The drives were never started: they are still waiting.
    assert!(act.try_wait().unwrap().is_none());
    let _ = act.kill();
    let _ = act.wait();
}

#[test]
fn realtime_actuators_count_an_nmt_stop_right_after_start() {
    use rig_io::canopen::{Message, NmtCommand};
    let Some(iface) = tests::can_iface("vcan_stepped NMT start+stop") else {
        return;
    };
    let _one = BUS.lock().unwrap_or_else(|e| e.into_inner());
    let act = start_actuators(&iface, None, "realtime");
    let mut bus = rig_io::bus::socketcan::SocketCanBus::open(&iface, false, &[]).unwrap();
    // Start and stop back to back: the process handles both in one pass of its loop.
    for command in [NmtCommand::Start, NmtCommand::Stop] {
        let f = Message::Nmt { command, node: 0 }.encode(false).unwrap();
        bus.send(&f).unwrap();
    }
    let (j, _) = finish_actuators(act);
    assert_eq!(j["nodes"][0]["syncs"], 0, "{j}");
    assert_eq!(j["reason"], "signal", "{j}");
    for n in j["nodes"].as_array().unwrap() {
        assert_eq!(n["nmt"], "Stopped", "{n}");
    }
}
