//! The small campaign through a real Slurm (`scripts/with-slurm`: slurmctld, slurmd and
//! munged on this machine): `vpg campaign submit --slurm` runs the sbatch array and the
//! merge job, and the merged report equals the local engine's byte for byte; `vpg campaign
//! status` sees the array queued (node drained), then done, and says that this cluster keeps
//! no job accounting (sacct refuses), so its states are squeue's and the task folders'; a
//! second `submit --wait` finds every task done and only merges again. Outside
//! `with-slurm` (no `VPG_SLURM`) it prints SKIPPED and returns, as the CAN tests do.

use std::path::{Path, PathBuf};

use serde_json::Value;
use tests::{run_vpg, scratch_dir};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn report_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir.join("report"))
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn slurm_campaign_equals_the_local_engine_byte_for_byte() {
    if std::env::var("VPG_SLURM").as_deref() != Ok("1") {
        tests::say_skipped(
            "slurm_campaign_equals_the_local_engine_byte_for_byte: VPG_SLURM is not set \
             (run it through scripts/with-slurm, which starts a single-node Slurm)",
        );
        return;
    }
    let campaign: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .join("campaigns/small.toml");
    let d = scratch_dir("campaign", "slurm");
    let (local, slurm) = (d.join("local"), d.join("slurm"));
    // The node drained first, so that the whole array is seen queued (no race with tasks
    // of a second each); this cluster keeps no job accounting (accounting_storage/none: on
    // Slurm 22.05 sacct needs slurmdbd and its database), so status must say so and take the
    // states from squeue and the task folders.
    let host = String::from_utf8(
        std::process::Command::new("hostname")
            .arg("-s")
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap()
    .trim()
    .to_string();
    let scontrol = |state: &str| {
        let ok = std::process::Command::new("scontrol")
            .args([
                "update",
                &format!("nodename={host}"),
                &format!("state={state}"),
            ])
            .args(if state == "drain" {
                vec!["reason=vpg test: hold the array"]
            } else {
                vec![]
            })
            .status()
            .unwrap()
            .success();
        assert!(ok, "scontrol update state={state}");
    };
    scontrol("drain");
    let (code, _, err) = run_vpg(&[
        "campaign",
        "submit",
        s(&campaign),
        "--slurm",
        "--dir",
        s(&slurm),
        "--max-parallel",
        "2",
        "--quiet",
    ]);
    if code != 0 {
        scontrol("resume");
    }
    assert_eq!(code, 0, "submit: {err}");
    let status = || {
        let (code, out, err) = run_vpg(&["campaign", "status", "--dir", s(&slurm), "--json"]);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str::<Value>(&out).unwrap()
    };
    let st = status();
    scontrol("resume");
    assert_eq!(st["done"], 0, "{st}");
    let tasks = st["tasks"].as_array().unwrap();
    assert_eq!(tasks.len(), 6);
    assert!(tasks.iter().all(|t| t["state"] == "pending"), "{st}");
    assert_eq!(st["accounting"]["sacct"], false, "{st}");
    let why = st["accounting"]["why"].as_str().unwrap();
    assert!(why.contains("accounting"), "sacct's own words: {why}");
    assert!(
        st["accounting"]["states_from"]
            .as_str()
            .unwrap()
            .starts_with("squeue and the task folders"),
        "{st}"
    );
    let ids: Value =
        serde_json::from_slice(&std::fs::read(slurm.join("slurm/jobs.json")).unwrap()).unwrap();
    assert!(ids["array_job_id"].as_str().is_some() && ids["merge_job_id"].as_str().is_some());
    let script = std::fs::read_to_string(slurm.join("slurm/array.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-5%2"), "{script}");
    assert!(
        script.contains("--index \"$SLURM_ARRAY_TASK_ID\""),
        "{script}"
    );
    // Resumed: every task runs under Slurm, then the merge (polled here through status).
    let t0 = std::time::Instant::now();
    let st = loop {
        let st = status();
        if st["merge_state"] == "COMPLETED" || st["merge_state"] == "FAILED" {
            break st;
        }
        assert!(
            t0.elapsed().as_secs() < 600,
            "merge not done after 600 s: {st}"
        );
        std::thread::sleep(std::time::Duration::from_secs(1));
    };
    assert_eq!(st["done"], 6, "{st}");
    assert_eq!(st["merge_state"], "COMPLETED", "{st}");
    assert!(
        st["tasks"]
            .as_array()
            .unwrap()
            .iter()
            .all(|t| t["state"] == "done"),
        "{st}"
    );
    let records = || -> Vec<std::time::SystemTime> {
        let mut v: Vec<_> = std::fs::read_dir(slurm.join("jobs"))
            .unwrap()
            .flatten()
            .map(|e| {
                std::fs::metadata(e.path().join("record.json"))
                    .unwrap()
                    .modified()
                    .unwrap()
            })
            .collect();
        v.sort();
        v
    };
    let before = records();
    let (code, _, err) = run_vpg(&[
        "campaign",
        "submit",
        s(&campaign),
        "--slurm",
        "--dir",
        s(&slurm),
        "--max-parallel",
        "2",
        "--wait",
        "--wait-timeout-s",
        "600",
        "--quiet",
    ]);
    assert_eq!(code, 0, "submit --wait again: {err}");
    assert_eq!(records(), before, "a finished task was run again");

    let (code, _, err) = run_vpg(&[
        "campaign",
        "run",
        s(&campaign),
        "-j",
        "2",
        "--dir",
        s(&local),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run_vpg(&["campaign", "report", "--dir", s(&local), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (report_files(&local), report_files(&slurm));
    assert_eq!(a.len(), 3);
    assert_eq!(a.len(), b.len());
    for ((na, ba), (nb, bb)) in a.iter().zip(&b) {
        assert_eq!(na, nb);
        assert!(
            ba == bb,
            "{na}: the Slurm merge differs from the local engine's"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
