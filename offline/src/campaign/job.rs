//! One task of a campaign: a job's stepped rig run on the loopback rig (through
//! `rig_io::run`, the run `vpg rig run` makes), then stress and critical-plane damage per
//! node of each component (through `offline::stress`, as `vpg stress`), for one node-range
//! shard. Tasks are pure functions of their inputs, so any engine (threads here, Slurm
//! array tasks, Kubernetes pods) may run any task, any number of times, with the same bytes.
//!
//! Layout of the campaign folder:
//! - `plan.json`: the expanded plan (what the tasks and the report read);
//! - `models/<hash>.vpgm`: each variant's model, built once;
//! - `logs/<job id>.vpglog`: each job's run log (shared by its shards);
//! - `jobs/<task>/`: a finished task, `record.json` and `result.json`, made complete in a
//!   temporary folder and renamed into place (a task folder that exists is finished);
//! - `failed/<task>.json`: why a task failed (removed when it later succeeds).

use std::path::{Path, PathBuf};

use crate::fatigue::Material;
use crate::stress::{self, RecoveryConfig};
use rig_io::bus::BusSpec;
use rig_io::runtime::RigConnection;
use rt_core::exec::{ClockKind, RunState};
use rt_core::plant::{DrivenAxle, SpeedProfile};
use rt_core::tire::TireKind;
use serde::{Deserialize, Serialize};

use super::spec::{Job, Plan, RoadPlan, VehicleSource};

/// Why a task (or a step of it: its model, its result file, its material) failed; the
/// message names the input or step, and is what `failed/<task>.json` and the report say.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct JobError(pub String);

/// A task's result: per component, the damage of one pass of the event at each node of the
/// shard's range (0 off the surface), and the peak von Mises stress.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct TaskResult {
    pub task: String,
    pub job: String,
    pub shard: usize,
    pub shards: usize,
    pub cycles: u64,
    pub components: Vec<ComponentResult>,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct ComponentResult {
    pub name: String,
    /// Nodes of the whole component.
    pub nodes: usize,
    /// The shard's node ranges `[start, end)`, ascending; `damage` and `max_von_mises_pa`
    /// are their nodes in that order.
    pub ranges: Vec<[usize; 2]>,
    #[serde(with = "f64_bits")]
    pub damage: Vec<f64>,
    #[serde(with = "f64_bits")]
    pub max_von_mises_pa: Vec<f64>,
    /// With one node recovered (road calibration at a node): the standard deviation of the
    /// stress normal to its critical plane (Pa), what a strain gauge laid along the critical
    /// direction there reads. Absent otherwise (and from campaign results).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_stress_sd_pa: Option<f64>,
}

/// Numbers stored as their IEEE bit patterns: a decimal round trip through serde_json's
/// default float parser may move the last bit, and the merge must be exact.
mod f64_bits {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|x| x.to_bits()))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<u64>::deserialize(d)?
            .into_iter()
            .map(f64::from_bits)
            .collect())
    }
}

/// What a finished task's folder says about its run (not part of any report: times vary).
#[derive(Serialize, Deserialize, Debug, Clone)]
pub struct Record {
    pub task: String,
    pub index: usize,
    /// The hash of the task's inputs (the job id; shards add their range).
    pub inputs_hash: String,
    pub job: Job,
    pub shard: usize,
    pub vpg_version: String,
    pub elapsed_s: f64,
    pub pid: u32,
}

/// A failed task's message, kept for the report and `status`.
#[derive(Serialize, Deserialize, Debug, Clone)]
pub struct Failure {
    pub task: String,
    pub index: usize,
    pub event: String,
    pub message: String,
}

pub fn task_dir(dir: &Path, task: &str) -> PathBuf {
    dir.join("jobs").join(task)
}

pub fn failure_path(dir: &Path, task: &str) -> PathBuf {
    dir.join("failed").join(format!("{task}.json"))
}

/// Whether task `task` is finished (its folder holds a readable record with its hash).
pub fn is_done(dir: &Path, plan: &Plan, index: usize) -> bool {
    let Some((job, shard)) = plan.task(index) else {
        return false;
    };
    let name = plan.task_name(job, shard);
    read_record(dir, &name).is_some_and(|r| r.inputs_hash == job.id && r.shard == shard)
}

pub fn read_record(dir: &Path, task: &str) -> Option<Record> {
    let b = std::fs::read(task_dir(dir, task).join("record.json")).ok()?;
    serde_json::from_slice(&b).ok()
}

pub fn read_result(dir: &Path, task: &str) -> Result<TaskResult, JobError> {
    read_result_inner(dir, task).map_err(JobError)
}

fn read_result_inner(dir: &Path, task: &str) -> Result<TaskResult, String> {
    let p = task_dir(dir, task).join("result.json");
    let b = std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    serde_json::from_slice(&b).map_err(|e| format!("{}: {e}", p.display()))
}

/// How a task ended.
pub enum Outcome {
    /// Found finished (never redone).
    AlreadyDone,
    Ran {
        elapsed_s: f64,
    },
}

/// Runs task `index` unless it is finished. A failure is recorded in `failed/` and returned.
pub fn run_task(dir: &Path, plan: &Plan, index: usize) -> Result<Outcome, JobError> {
    run_task_inner(dir, plan, index).map_err(JobError)
}

fn run_task_inner(dir: &Path, plan: &Plan, index: usize) -> Result<Outcome, String> {
    let (job, shard) = plan
        .task(index)
        .ok_or_else(|| format!("--index {index}: the campaign has {} tasks", plan.n_tasks()))?;
    let name = plan.task_name(job, shard);
    if is_done(dir, plan, index) {
        return Ok(Outcome::AlreadyDone);
    }
    let t0 = std::time::Instant::now();
    let result = execute(dir, plan, job, shard, &name).and_then(|r| {
        let record = Record {
            task: name.clone(),
            index,
            inputs_hash: job.id.clone(),
            job: job.clone(),
            shard,
            vpg_version: plan.vpg_version.clone(),
            elapsed_s: t0.elapsed().as_secs_f64(),
            pid: std::process::id(),
        };
        commit(dir, &name, &record, &r).map_err(|e| format!("writing {name}: {e}"))
    });
    match result {
        Ok(()) => {
            let _ = std::fs::remove_file(failure_path(dir, &name));
            Ok(Outcome::Ran {
                elapsed_s: t0.elapsed().as_secs_f64(),
            })
        }
        Err(message) => {
            let f = Failure {
                task: name.clone(),
                index,
                event: job.event.clone(),
                message: message.clone(),
            };
            let p = failure_path(dir, &name);
            let _ = std::fs::create_dir_all(p.parent().unwrap_or(dir));
            let text = serde_json::to_vec_pretty(&f).unwrap_or_default();
            let _ = crate::atomic::write_via(&p, |tmp| std::fs::write(tmp, &text));
            Err(message)
        }
    }
}

/// Writes the task folder complete under a temporary name, then renames it into place.
fn commit(dir: &Path, name: &str, record: &Record, result: &TaskResult) -> std::io::Result<()> {
    let jobs = dir.join("jobs");
    std::fs::create_dir_all(&jobs)?;
    let tmp = jobs.join(format!(".tmp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp)?;
    let write = |file: &str, bytes: Vec<u8>| -> std::io::Result<()> {
        let p = tmp.join(file);
        std::fs::write(&p, bytes)?;
        std::fs::File::open(&p)?.sync_all()
    };
    write("result.json", serde_json::to_vec(result)?)?;
    write("record.json", serde_json::to_vec_pretty(record)?)?;
    let target = task_dir(dir, name);
    // A folder of the same name is the same task (same inputs): another engine's copy.
    let _ = std::fs::remove_dir_all(&target);
    std::fs::rename(&tmp, &target)
}

/// The model file of `variant` in the campaign folder, built (or copied) once.
pub fn ensure_model(dir: &Path, plan: &Plan, variant: &str) -> Result<PathBuf, JobError> {
    ensure_model_inner(dir, plan, variant).map_err(JobError)
}

fn ensure_model_inner(dir: &Path, plan: &Plan, variant: &str) -> Result<PathBuf, String> {
    let v = plan
        .variant(variant)
        .ok_or_else(|| format!("variant {variant:?} is not in the plan"))?;
    let path = dir.join("models").join(format!("{}.vpgm", v.hash));
    if path.exists() {
        return Ok(path);
    }
    std::fs::create_dir_all(dir.join("models")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let _lock = lock(&dir.join("models").join(format!(".{}.lock", v.hash)))?;
    if path.exists() {
        return Ok(path);
    }
    let bytes = match &v.source {
        VehicleSource::Model { path: src } => {
            std::fs::read(src).map_err(|e| format!("vehicle model {}: {e}", src.display()))?
        }
        VehicleSource::Config { name, toml } => {
            let cfg =
                crate::vehicle::VehicleConfig::from_toml(toml, name).map_err(|e| e.to_string())?;
            let built = crate::vehicle::build(&cfg, &crate::vehicle::BuiltinComponents, name)
                .map_err(|e| e.to_string())?;
            built.model.encode().map_err(|e| format!("{name}: {e}"))?
        }
    };
    crate::atomic::write_via(&path, |tmp| std::fs::write(tmp, &bytes))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path)
}

/// Holds an exclusive lock on `path` (created if missing) until dropped.
fn lock(path: &Path) -> Result<std::fs::File, String> {
    let f = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    f.lock()
        .map_err(|e| format!("{}: cannot lock: {e}", path.display()))?;
    Ok(f)
}

fn tire_kind(s: &str) -> TireKind {
    match s {
        "point" => TireKind::Point,
        "flex" => TireKind::Flex,
        _ => TireKind::Ring,
    }
}

/// The job's run log: `logs/<job id>.vpglog`, run once (shards share it).
fn ensure_log(
    dir: &Path,
    job: &Job,
    model: &rt_core::model::Model,
    model_bytes: &[u8],
    rig: &rig_io::rig::RigConfig,
) -> Result<Vec<u8>, String> {
    let path = dir.join("logs").join(format!("{}.vpglog", job.id));
    // The shards of a job share its log: one runs it while the others wait (an exclusive
    // lock on a file beside it, across threads and processes alike), then they read it.
    std::fs::create_dir_all(dir.join("logs")).map_err(|e| format!("{}: {e}", dir.display()))?;
    let _lock = lock(&dir.join("logs").join(format!(".{}.lock", job.id)))?;
    if let Ok(b) = std::fs::read(&path)
        && rt_core::log::parse(&b).is_ok_and(|l| l.completeness().complete)
    {
        return Ok(b);
    }
    let surface = match &job.road {
        RoadPlan::File { path } => {
            profiles::road_file::load_road_with(path, profiles::crg::ReadOptions { sanity: true })
                .map_err(|e| format!("road: {e}"))?
        }
        RoadPlan::Generate { spec } => {
            let (m, grid) = super::spec::road_model(spec);
            profiles::generate::generate(&m, &grid, spec.seed)
                .map_err(|e| format!("road generator {:?}: {e}", spec.generate))?
        }
    };
    let road_name = match &job.road {
        RoadPlan::File { path } => path.clone(),
        RoadPlan::Generate { spec } => PathBuf::from(format!("<generated {}>", spec.generate)),
    };
    let road = surface
        .road_grid()
        .map_err(|e| format!("road {}: {e}", road_name.display()))?;
    let speed = match &job.speed_profile {
        None => SpeedProfile::constant(job.speed_kmh / 3.6),
        Some(p) => rig_io::run::read_speed_profile(p).map_err(|e| e.to_string())?,
    };
    let cycles = (job.duration_s * 1000.0).round() as u64;
    let oa = rig_io::run::OffRoad {
        road: &road_name,
        start_m: job.start_m,
        speed_kmh: job.speed_kmh,
        speed_profile: job.speed_profile.as_deref(),
    };
    if let Some(why) = rig_io::run::off_road(
        &oa,
        model,
        &road,
        &speed,
        cycles as f64 * rt_core::plant::DT_S,
    ) {
        return Err(why);
    }
    let spec = rig_io::run::RunSpec {
        tire: tire_kind(&job.tire),
        speed,
        header_speed_mps: job.speed_kmh / 3.6,
        start_u_m: job.start_m,
        substeps: 1,
        driven: DrivenAxle::Front,
        clock: ClockKind::Stepped,
        cycles,
        seed: 1,
        log_modes: true,
        dynamic_below_hz: None,
    };
    let mut prepared = rig_io::run::prepare(model, &road, rig, &spec).map_err(|e| e.to_string())?;
    let (mut conn, _) = RigConnection::open(rig, &BusSpec::Loopback, None, true)
        .map_err(|e| format!("loopback rig: {e}"))?;
    let crc = rt_core::model::file_crc32(model_bytes).unwrap_or(0);
    let finished = prepared
        .run(&road, &mut conn, crc, Vec::with_capacity(1 << 20))
        .map_err(|e| format!("run log: {e}"))?;
    if finished.report.state == RunState::SafeStop {
        let why = rig_io::fault_reason::first_fault(&finished.report.faults)
            .map(|f| rig_io::fault_reason::explain(rig, f, false).line())
            .unwrap_or_else(|| "no fault was recorded".into());
        return Err(format!(
            "the run ended in a safe stop after {} cycles: {why}",
            finished.report.cycles
        ));
    }
    let bytes = finished.writer;
    crate::atomic::write_via(&path, |tmp| std::fs::write(tmp, &bytes))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(bytes)
}

/// The node ranges of shard `shard` of `shards` over `n` nodes: whole blocks of `block`
/// nodes (so each shard's tiles are the whole's, bit for bit), dealt round-robin (block k
/// to shard k mod `shards`), adjacent ones joined. Interleaved, not one range each: a
/// node's cost is its fatigue, which depends on its stress (and a mesh numbers its nodes
/// by region), so equal contiguous ranges are unequal work; dealt blocks sample the whole
/// part evenly.
pub fn shard_ranges(n: usize, block: usize, shard: usize, shards: usize) -> Vec<[usize; 2]> {
    let (block, shards) = (block.max(1), shards.max(1));
    let mut out: Vec<[usize; 2]> = Vec::new();
    for k in (shard..n.div_ceil(block)).step_by(shards) {
        let (a, b) = (k * block, ((k + 1) * block).min(n));
        match out.last_mut() {
            Some(last) if last[1] == a => last[1] = b,
            _ => out.push([a, b]),
        }
    }
    out
}

/// The material of the plan (default: the LCA steel).
pub fn material(plan: &Plan) -> Result<Material, JobError> {
    material_inner(plan).map_err(JobError)
}

fn material_inner(plan: &Plan) -> Result<Material, String> {
    match &plan.material {
        None => Ok(Material::lca_steel()),
        Some(p) => {
            let t =
                std::fs::read_to_string(p).map_err(|e| format!("material {}: {e}", p.display()))?;
            Material::from_toml(&t).map_err(|e| format!("material {}: {e}", p.display()))
        }
    }
}

fn execute(
    dir: &Path,
    plan: &Plan,
    job: &Job,
    shard: usize,
    name: &str,
) -> Result<TaskResult, String> {
    let model_path = ensure_model_inner(dir, plan, &job.variant)?;
    let model_bytes =
        std::fs::read(&model_path).map_err(|e| format!("{}: {e}", model_path.display()))?;
    let model = rt_core::model::Model::decode(&model_bytes).map_err(|e| {
        let from = match plan.variant(&job.variant).map(|v| &v.source) {
            Some(VehicleSource::Model { path }) => path.display().to_string(),
            _ => model_path.display().to_string(),
        };
        format!("vehicle model {from} (variant {:?}): {e}", job.variant)
    })?;
    let rig = rig_io::rig::RigConfig::load(plan.rig.as_deref()).map_err(|e| e.to_string())?;
    let material = material_inner(plan)?;
    let log_bytes = ensure_log(dir, job, &model, &model_bytes, &rig)?;
    let log = rt_core::log::parse(&log_bytes).map_err(|e| format!("run log: {e}"))?;
    let crc = rt_core::model::file_crc32(&model_bytes).unwrap_or(0);
    let mut components = Vec::new();
    for c in &plan.components {
        let ch = stress::history::component_history(&model, crc, &log, c)
            .map_err(|e| format!("component {c:?}: {e}"))?;
        let n = ch.points.len();
        let ranges = match plan.only_node {
            Some(k) if k < n => vec![[k, k + 1]],
            Some(k) => return Err(format!("node {k}: component {c} has {n} nodes")),
            None => shard_ranges(n, plan.block_nodes, shard, plan.shards),
        };
        // Both surfaces of shell nodes, the worse kept, as `vpg stress` does.
        let cfg = RecoveryConfig {
            block_nodes: plan.block_nodes,
            block_samples: 1024,
            plane_step_deg: plan.plane_step_deg,
            material: material.clone(),
            fatigue_nodes: None,
        };
        let (mut damage, mut vm, mut sd) = (Vec::new(), Vec::new(), None);
        for &[a, b] in &ranges {
            let rec = ch
                .recover(&ch.history, a..b, &cfg, &|_| {})
                .map_err(|e| format!("component {c:?}: {e}"))?
                .recovery;
            // At a single node, the gauge reading on the plane that carries the damage (a
            // node off the surface has no critical plane, and no reading).
            if let (Some(_), Some(r)) = (plan.only_node, rec.nodes.first())
                && r.critical_normal != [0.0; 3]
            {
                let shapes = ch.shapes.node_range(a..b);
                sd = Some(shapes.normal_stress_sd_pa(0, r.critical_normal, &ch.history));
            }
            damage.extend(rec.nodes.iter().map(|r| r.damage));
            vm.extend(rec.nodes.iter().map(|r| r.max_von_mises_pa));
        }
        components.push(ComponentResult {
            name: ch.component.name.clone(),
            nodes: n,
            ranges,
            damage,
            max_von_mises_pa: vm,
            normal_stress_sd_pa: sd,
        });
    }
    Ok(TaskResult {
        task: name.to_string(),
        job: job.id.clone(),
        shard,
        shards: plan.shards,
        cycles: log.modal_rows().len() as u64,
        components,
    })
}

#[cfg(test)]
mod tests {
    use super::shard_ranges;

    #[test]
    fn shards_cover_every_node_once_in_whole_blocks() {
        for (n, block, shards) in [
            (948, 32, 2),
            (948, 32, 7),
            (10, 32, 3),
            (64, 32, 2),
            (1, 1, 1),
        ] {
            let mut owner = vec![usize::MAX; n];
            for s in 0..shards {
                let rs = shard_ranges(n, block, s, shards);
                for w in rs.windows(2) {
                    assert!(w[0][1] < w[1][0], "{rs:?}: ascending and joined");
                }
                for [a, b] in rs {
                    assert!(
                        a % block == 0 && (b % block == 0 || b == n),
                        "{a}..{b}: whole blocks"
                    );
                    for o in &mut owner[a..b] {
                        assert_eq!(*o, usize::MAX, "n {n} shard {s}: a node twice");
                        *o = s;
                    }
                }
            }
            assert!(
                owner.iter().all(|&o| o != usize::MAX),
                "n {n}: a node in no shard"
            );
        }
        // Dealt round-robin: block k to shard k mod 2; one shard covers all as one range.
        assert_eq!(shard_ranges(100, 32, 0, 2), vec![[0, 32], [64, 96]]);
        assert_eq!(shard_ranges(100, 32, 1, 2), vec![[32, 64], [96, 100]]);
        assert_eq!(shard_ranges(948, 32, 0, 1), vec![[0, 948]]);
        assert!(shard_ranges(10, 32, 2, 3).is_empty());
    }
}
