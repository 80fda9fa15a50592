//! The campaign report: damage summed over the schedule, `Σ repeats × damage per node`, per
//! vehicle variant, tire model and component; the life in schedule repeats (1 / the largest
//! summed damage); the hot spots; each event's share of the damage at the worst hot spot
//! (table and bar chart); and a VTU of the summed damage. It reads only the campaign folder
//! (`plan.json`, the task folders, the models), in plan order, so it is the same bytes
//! whichever engine ran the tasks, and on whatever path the folder lies.

use std::path::Path;

use serde_json::{Value, json};

use super::job::{self, Failure};
use super::spec::Plan;
use super::{Error, write_atomic, write_atomic_with};

/// The state of every task: done, failed (with its message) or not run.
pub struct Tasks {
    pub done: Vec<usize>,
    pub failed: Vec<Failure>,
    pub missing: Vec<usize>,
}

pub fn tasks(dir: &Path, plan: &Plan) -> Tasks {
    let mut t = Tasks {
        done: Vec::new(),
        failed: Vec::new(),
        missing: Vec::new(),
    };
    for i in 0..plan.n_tasks() {
        if job::is_done(dir, plan, i) {
            t.done.push(i);
            continue;
        }
        let Some((j, s)) = plan.task(i) else { continue };
        let name = plan.task_name(j, s);
        match std::fs::read(job::failure_path(dir, &name))
            .ok()
            .and_then(|b| serde_json::from_slice::<Failure>(&b).ok())
        {
            Some(f) => t.failed.push(f),
            None => t.missing.push(i),
        }
    }
    t
}

/// A file-name-safe form of a name (VTU field names and file names).
fn safe(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The per-node damage of one job for one component, from its shards.
fn job_damage(
    dir: &Path,
    plan: &Plan,
    job_index: usize,
    comp: &str,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let job = &plan.jobs[job_index];
    let mut damage = Vec::new();
    let mut vm = Vec::new();
    let mut covered: Vec<bool> = Vec::new();
    for s in 0..plan.shards {
        let r = job::read_result(dir, &plan.task_name(job, s)).map_err(|e| e.0)?;
        let c = r
            .components
            .iter()
            .find(|c| c.name.eq_ignore_ascii_case(comp))
            .ok_or_else(|| format!("task {}: no result for component {comp}", r.task))?;
        if covered.is_empty() {
            damage = vec![0.0; c.nodes];
            vm = vec![0.0; c.nodes];
            covered = vec![false; c.nodes];
        }
        let total: usize = c.ranges.iter().map(|[a, b]| b.saturating_sub(*a)).sum();
        if c.nodes != covered.len()
            || total != c.damage.len()
            || c.max_von_mises_pa.len() != c.damage.len()
        {
            return Err(format!(
                "task {}: shard ranges {:?} do not fit its {} values of {} nodes",
                r.task,
                c.ranges,
                c.damage.len(),
                covered.len()
            ));
        }
        let mut k = 0;
        for &[a, b] in &c.ranges {
            if a > b || b > covered.len() || covered[a..b].iter().any(|&x| x) {
                return Err(format!(
                    "task {}: shard range {a}..{b} overlaps another shard's or leaves the component",
                    r.task
                ));
            }
            covered[a..b].iter_mut().for_each(|x| *x = true);
            damage[a..b].copy_from_slice(&c.damage[k..k + b - a]);
            vm[a..b].copy_from_slice(&c.max_von_mises_pa[k..k + b - a]);
            k += b - a;
        }
    }
    if let Some(n) = covered.iter().position(|&x| !x) {
        return Err(format!(
            "job {}: component {comp}: node {n} is in no shard's result",
            job.id
        ));
    }
    Ok((damage, vm))
}

/// Builds the report into `DIR/report/` and returns its JSON (also `report.json`).
pub fn build(dir: &Path, plan: &Plan) -> Result<(Value, Tasks), Error> {
    let t = tasks(dir, plan);
    let out = dir.join("report");
    std::fs::create_dir_all(&out)
        .map_err(|e| Error::Input(format!("{}: cannot create: {e}", out.display())))?;
    let task_done = |ji: usize| (0..plan.shards).all(|s| t.done.contains(&(ji * plan.shards + s)));
    // Groups: one schedule per variant and tire model (tire models are alternatives, not
    // parts of one schedule), in plan order.
    let mut groups: Vec<(String, String)> = Vec::new();
    for j in &plan.jobs {
        let g = (j.variant.clone(), j.tire.clone());
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let mut groups_json = Vec::new();
    for (variant, tire) in &groups {
        let jobs: Vec<usize> = plan
            .jobs
            .iter()
            .filter(|j| &j.variant == variant && &j.tire == tire)
            .map(|j| j.index)
            .filter(|&i| task_done(i))
            .collect();
        let model_path = dir.join("models").join(format!(
            "{}.vpgm",
            plan.variant(variant).map(|v| v.hash.as_str()).unwrap_or("")
        ));
        let mut comps_json = Vec::new();
        if jobs.is_empty() {
            groups_json
                .push(json!({"variant": variant, "tire": tire, "jobs_done": 0, "components": []}));
            continue;
        }
        let model_bytes = std::fs::read(&model_path)
            .map_err(|e| Error::Input(format!("{}: {e}", model_path.display())))?;
        let model = rt_core::model::Model::decode(&model_bytes)
            .map_err(|e| Error::Input(format!("{}: {e}", model_path.display())))?;
        for comp_name in &plan.components {
            let comp = crate::stress::history::find_component(&model, comp_name)
                .map_err(|e| Error::Input(format!("{}: {e}", model_path.display())))?;
            let n = comp.nodes_m.len() / 3;
            let mut sum = vec![0.0f64; n];
            let mut vm_max = vec![0.0f64; n];
            let mut per_job: Vec<(usize, Vec<f64>)> = Vec::new();
            for &ji in &jobs {
                let (d, vm) = job_damage(dir, plan, ji, &comp.name).map_err(Error::Input)?;
                if d.len() != n {
                    return Err(Error::Input(format!(
                        "job {}: {} nodes of {}, the model has {n}",
                        plan.jobs[ji].id,
                        d.len(),
                        comp.name
                    )));
                }
                let r = plan.jobs[ji].repeats;
                for k in 0..n {
                    sum[k] += r * d[k];
                    vm_max[k] = vm_max[k].max(vm[k]);
                }
                per_job.push((ji, d));
            }
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&x, &y| {
                sum[y]
                    .total_cmp(&sum[x])
                    .then(vm_max[y].total_cmp(&vm_max[x]))
                    .then(x.cmp(&y))
            });
            let hot: Vec<usize> = order.iter().copied().take(plan.hot_spots).collect();
            let worst = hot[0];
            let max_damage = sum[worst];
            let total_sum: f64 = sum.iter().sum();
            // Each event's share of the damage at the worst hot spot, events in plan order.
            let mut events: Vec<String> = Vec::new();
            for (ji, _) in &per_job {
                let e = &plan.jobs[*ji].event;
                if !events.contains(e) {
                    events.push(e.clone());
                }
            }
            let mut event_rows = Vec::new();
            let mut shares = Vec::new();
            let mut event_fields: Vec<(String, Vec<f64>)> = Vec::new();
            for e in &events {
                let mut at_hot = 0.0;
                let mut field = vec![0.0; n];
                for (ji, d) in per_job.iter().filter(|(ji, _)| &plan.jobs[*ji].event == e) {
                    let r = plan.jobs[*ji].repeats;
                    at_hot += r * d[worst];
                    for k in 0..n {
                        field[k] += r * d[k];
                    }
                }
                let share = if max_damage > 0.0 {
                    at_hot / max_damage
                } else {
                    0.0
                };
                let sum_share = if total_sum > 0.0 {
                    field.iter().sum::<f64>() / total_sum
                } else {
                    0.0
                };
                shares.push(share);
                let jobs_of: Vec<Value> = per_job
                    .iter()
                    .filter(|(ji, _)| &plan.jobs[*ji].event == e)
                    .map(|(ji, d)| {
                        let j = &plan.jobs[*ji];
                        json!({"job": j.id, "speed_kmh": j.speed_kmh, "repeats": j.repeats,
                               "damage_per_pass_at_hot_spot": d[worst]})
                    })
                    .collect();
                event_rows.push(json!({"event": e, "damage_at_hot_spot": at_hot,
                    "share_at_hot_spot": share, "share_of_damage_sum": sum_share, "jobs": jobs_of}));
                event_fields.push((format!("damage_{}", safe(e)), field));
            }
            let stem = format!("{}_{}_{}", safe(variant), safe(tire), safe(&comp.name));
            let points: Vec<[f64; 3]> =
                comp.nodes_m.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
            let life: Vec<f64> = sum
                .iter()
                .map(|d| crate::fatigue::life_repeats(*d).min(1e30))
                .collect();
            let mut fields = vec![
                crate::report::vtu::PointField {
                    name: "damage",
                    components: 1,
                    values: &sum,
                },
                crate::report::vtu::PointField {
                    name: "life_repeats",
                    components: 1,
                    values: &life,
                },
                crate::report::vtu::PointField {
                    name: "max_von_mises_pa",
                    components: 1,
                    values: &vm_max,
                },
            ];
            for (name, f) in &event_fields {
                fields.push(crate::report::vtu::PointField {
                    name,
                    components: 1,
                    values: f,
                });
            }
            let cells = crate::report::vtu::Cells {
                hex8: &comp.mesh.hex8,
                line2: &comp.mesh.beam2,
                tri3: &comp.mesh.tri3,
            };
            let vtu = format!("{stem}.vtu");
            write_atomic_with(&out.join(&vtu), |w| {
                crate::report::vtu::write_vtu(w, &points, cells, &fields)
            })?;
            let png = format!("{stem}_shares.png");
            let title = format!(
                "{} ({variant}, {tire} tire): event shares at node {worst}",
                comp.name
            );
            crate::report::chart::bar_chart(
                &out.join(&png),
                &crate::report::chart::Bars {
                    title: &title,
                    y_label: "share of the damage at the hot spot",
                    labels: &events,
                    values: &shares,
                },
            )
            .map_err(|e| Error::Failed(e.to_string()))?;
            let life_max = crate::fatigue::life_repeats(max_damage);
            comps_json.push(json!({
                "component": comp.name,
                "nodes": n,
                "max_damage": max_damage,
                "life_repeats": if life_max.is_finite() { json!(life_max) } else { json!(null) },
                "hot_spots": hot.iter().map(|&k| json!({"node": k, "x_m": points[k][0], "y_m": points[k][1],
                    "z_m": points[k][2], "damage": sum[k], "max_von_mises_pa": vm_max[k]})).collect::<Vec<_>>(),
                "events": event_rows,
                "files": {"vtu": vtu, "png": png},
            }));
        }
        groups_json.push(
            json!({"variant": variant, "tire": tire, "jobs_done": jobs.len(),
            "components": comps_json}),
        );
    }
    let report = json!({
        "campaign": plan.campaign,
        "vpg_version": plan.vpg_version,
        "jobs": plan.jobs.len(),
        "tasks": plan.n_tasks(),
        "tasks_done": t.done.len(),
        "failed": t.failed.iter().map(|f| json!({"task": f.task, "index": f.index, "event": f.event, "message": f.message})).collect::<Vec<_>>(),
        "not_run": t.missing.iter().map(|&i| {
            let (j, s) = plan.task(i).expect("index in range");
            json!({"task": plan.task_name(j, s), "index": i, "event": j.event})
        }).collect::<Vec<_>>(),
        "groups": groups_json,
    });
    let text = serde_json::to_string_pretty(&report).map_err(|e| Error::Failed(e.to_string()))?;
    write_atomic(&out.join("report.json"), text.as_bytes())?;
    Ok((report, t))
}
