//! The small campaign through a real Slurm (`scripts/with-slurm`: slurmctld, slurmd and
//! munged on this machine): `vpg campaign submit --slurm --wait` runs the sbatch array and
//! the merge job, and the merged report equals the local engine's byte for byte. Outside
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
    assert_eq!(code, 0, "submit --wait: {err}");
    let ids: Value =
        serde_json::from_slice(&std::fs::read(slurm.join("slurm/jobs.json")).unwrap()).unwrap();
    assert!(ids["array_job_id"].as_str().is_some() && ids["merge_job_id"].as_str().is_some());
    let script = std::fs::read_to_string(slurm.join("slurm/array.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-5%2"), "{script}");
    assert!(
        script.contains("--index \"$SLURM_ARRAY_TASK_ID\""),
        "{script}"
    );
    // Every task ran under Slurm (its record says which process: not this one's engine).
    let (code, out, err) = run_vpg(&["campaign", "status", "--dir", s(&slurm), "--json"]);
    assert_eq!(code, 0, "{err}");
    let st: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(st["done"], 6, "{st}");
    assert_eq!(st["merge_state"], "COMPLETED", "{st}");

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
