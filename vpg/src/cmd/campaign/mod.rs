//! `vpg campaign`: durability campaigns. A campaign file names a schedule (events × speeds
//! × tire models × vehicle variants, with repeat counts); `plan` expands it into jobs with
//! stable ids, `run` runs them on this machine (the local engine), `run-job` runs one (what
//! a Slurm array task or a Kubernetes pod calls), `submit` hands them to Slurm (an sbatch
//! array and a dependent merge job) or writes a Kubernetes Indexed Job, `status` says where
//! each task is, and `report` sums the damage. No scheduler of our own: the local engine is
//! a pool of threads over the task list, the rest is the cluster's.

pub mod calibrate;
pub mod job;
pub mod report;
pub mod slurm;
pub mod spec;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::{Args, Subcommand};
use serde_json::json;

use crate::cli::{CliError, GlobalArgs, print_json};
use spec::Plan;

#[derive(Subcommand)]
pub enum CampaignCommand {
    /// Expand a campaign file into its jobs (event × speed × tire × variant) with their ids.
    Plan(PlanArgs),
    /// Run every unfinished task of a campaign on this machine (N workers); finished tasks
    /// are never redone, so a killed run resumes where it stopped. Exit 1 names failed jobs.
    Run(RunArgs),
    /// Run one task (job or shard) of a campaign: what Slurm array tasks and Kubernetes
    /// Indexed Job pods call with their index.
    RunJob(RunJobArgs),
    /// Sum the finished jobs' damage over the schedule: life in schedule repeats, hot spots,
    /// each event's share (table, bar chart), a VTU of the summed damage.
    Report(DirArgs),
    /// Submit a campaign to Slurm (sbatch array + merge job) or write a Kubernetes Indexed Job.
    Submit(slurm::SubmitArgs),
    /// Per-task state: the campaign folder, and Slurm's squeue/sacct for submitted tasks.
    Status(DirArgs),
}

#[derive(Args)]
pub struct PlanArgs {
    /// The campaign file (campaign.toml).
    pub file: PathBuf,
}

#[derive(Args)]
pub struct RunArgs {
    /// The campaign file (campaign.toml).
    pub file: PathBuf,
    /// Worker threads.
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    pub workers: usize,
    /// Campaign folder (created if missing): plan, models, logs, job results, report.
    #[arg(long)]
    pub dir: PathBuf,
}

#[derive(Args)]
pub struct RunJobArgs {
    /// The campaign file (campaign.toml).
    pub file: PathBuf,
    /// Campaign folder (shared by every task).
    #[arg(long)]
    pub dir: PathBuf,
    /// Task index (0-based): job × shards + shard.
    #[arg(long)]
    pub index: usize,
}

#[derive(Args)]
pub struct DirArgs {
    /// Campaign folder.
    #[arg(long)]
    pub dir: PathBuf,
}

pub fn run(cmd: CampaignCommand, g: &GlobalArgs) -> Result<(), CliError> {
    match cmd {
        CampaignCommand::Plan(a) => plan_cmd(a, g),
        CampaignCommand::Run(a) => run_cmd(a, g),
        CampaignCommand::RunJob(a) => run_job_cmd(a, g),
        CampaignCommand::Report(a) => report_cmd(a, g),
        CampaignCommand::Submit(a) => slurm::submit(a, g),
        CampaignCommand::Status(a) => slurm::status(a, g),
    }
}

fn plan_cmd(a: PlanArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let plan = spec::plan(&a.file)?;
    if g.json {
        print_json(&json!({
            "campaign": plan.campaign,
            "vpg_version": plan.vpg_version,
            "variants": plan.variants.iter().map(|v| json!({"name": v.name, "model_hash": v.hash})).collect::<Vec<_>>(),
            "components": plan.components,
            "shards": plan.shards,
            "tasks": plan.n_tasks(),
            "jobs": plan.jobs.iter().map(job_json).collect::<Vec<_>>(),
        }));
    } else {
        use std::fmt::Write as _;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "campaign {}: {} jobs ({} tasks), components {}",
            plan.campaign,
            plan.jobs.len(),
            plan.n_tasks(),
            plan.components.join(", ")
        );
        let _ = writeln!(
            t,
            "{:>5}  {:16}  {:10}  {:16}  {:>9}  {:5}  {:>8}  {:>10}",
            "index", "id", "variant", "event", "speed", "tire", "time", "repeats"
        );
        for j in &plan.jobs {
            let speed = match &j.speed_profile {
                Some(_) => "profile".to_string(),
                None => format!("{} km/h", j.speed_kmh),
            };
            let _ = writeln!(
                t,
                "{:>5}  {:16}  {:10}  {:16}  {:>9}  {:5}  {:>6} s  {:>10}",
                j.index, j.id, j.variant, j.event, speed, j.tire, j.duration_s, j.repeats
            );
        }
        // A closed stdout (`| head`) is not an error worth a panic.
        use std::io::Write as _;
        let _ = std::io::stdout().lock().write_all(t.as_bytes());
    }
    Ok(())
}

fn job_json(j: &spec::Job) -> serde_json::Value {
    json!({
        "index": j.index, "id": j.id, "variant": j.variant, "event": j.event,
        "speed_kmh": if j.speed_profile.is_some() { json!(null) } else { json!(j.speed_kmh) },
        "speed_profile": j.speed_profile, "tire": j.tire, "repeats": j.repeats,
        "duration_s": j.duration_s,
        "road": match &j.road {
            spec::RoadPlan::File { path } => json!({"file": path}),
            spec::RoadPlan::Generate { spec } => serde_json::to_value(spec).unwrap_or_default(),
        },
    })
}

/// Writes the plan into the campaign folder (what `report` and `status` read).
pub fn store_plan(dir: &Path, plan: &Plan) -> Result<(), CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::Input(format!("--dir {}: cannot create: {e}", dir.display())))?;
    let text = serde_json::to_vec_pretty(plan).map_err(|e| CliError::Failed(e.to_string()))?;
    let p = dir.join("plan.json");
    if std::fs::read(&p).is_ok_and(|b| b == text) {
        return Ok(());
    }
    crate::cli::write_atomic(&p, &text)
}

/// Reads the plan a campaign folder holds.
pub fn load_plan(dir: &Path) -> Result<Plan, CliError> {
    let p = dir.join("plan.json");
    let b = std::fs::read(&p).map_err(|e| {
        CliError::Input(format!(
            "{}: {e} (is --dir a campaign folder? `vpg campaign run` or `submit` makes one)",
            p.display()
        ))
    })?;
    serde_json::from_slice(&b).map_err(|e| CliError::Input(format!("{}: {e}", p.display())))
}

/// The failures as one error naming each failed job (exit 1).
fn failed_error(plan: &Plan, failed: &[job::Failure]) -> CliError {
    let names: Vec<String> = failed
        .iter()
        .map(|f| {
            format!(
                "{} (index {}, event {:?}): {}",
                f.task, f.index, f.event, f.message
            )
        })
        .collect();
    CliError::Failed(format!(
        "{} of {} tasks failed: {}",
        failed.len(),
        plan.n_tasks(),
        names.join("; ")
    ))
}

fn run_cmd(a: RunArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if a.workers == 0 || a.workers > 256 {
        return Err(CliError::Usage(format!(
            "-j {}: expected 1..=256",
            a.workers
        )));
    }
    let plan = spec::plan(&a.file)?;
    store_plan(&a.dir, &plan)?;
    let summary = run_local(&a.dir, &plan, a.workers, g.quiet);
    if g.json {
        print_json(&json!({
            "tasks": plan.n_tasks(), "ran": summary.ran, "already_done": summary.already_done,
            "failed": summary.failed.iter().map(|f| json!({"task": f.task, "index": f.index, "event": f.event, "message": f.message})).collect::<Vec<_>>(),
            "elapsed_s": summary.elapsed_s, "dir": a.dir,
        }));
    } else {
        println!(
            "campaign {}: {} tasks, {} run, {} already done, {} failed in {:.1} s",
            plan.campaign,
            plan.n_tasks(),
            summary.ran,
            summary.already_done,
            summary.failed.len(),
            summary.elapsed_s
        );
    }
    if summary.failed.is_empty() {
        Ok(())
    } else {
        Err(failed_error(&plan, &summary.failed))
    }
}

pub struct LocalSummary {
    pub ran: usize,
    pub already_done: usize,
    pub failed: Vec<job::Failure>,
    pub elapsed_s: f64,
}

/// The local engine: `workers` threads take the tasks in index order; a progress line
/// (tasks done, ETA) goes to stderr after each task.
pub fn run_local(dir: &Path, plan: &Plan, workers: usize, quiet: bool) -> LocalSummary {
    let t0 = std::time::Instant::now();
    // Models first, once each, so that workers do not build the same model side by side
    // (a variant that cannot be built fails its jobs, each with the message).
    for v in &plan.variants {
        let _ = job::ensure_model(dir, plan, &v.name);
    }
    let n = plan.n_tasks();
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let ran = AtomicUsize::new(0);
    let skipped = AtomicUsize::new(0);
    let failed = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..workers.min(n.max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let (job, shard) = plan.task(i).expect("index below n_tasks");
                    let name = plan.task_name(job, shard);
                    let outcome = job::run_task(dir, plan, i);
                    match &outcome {
                        Ok(job::Outcome::AlreadyDone) => {
                            skipped.fetch_add(1, Ordering::Relaxed);
                        }
                        Ok(job::Outcome::Ran { .. }) => {
                            ran.fetch_add(1, Ordering::Relaxed);
                        }
                        Err(m) => {
                            if let Ok(mut f) = failed.lock() {
                                f.push(job::Failure {
                                    task: name.clone(),
                                    index: i,
                                    event: job.event.clone(),
                                    message: m.clone(),
                                });
                            }
                        }
                    }
                    let done = finished.fetch_add(1, Ordering::Relaxed) + 1;
                    if !quiet {
                        let run_so_far = done - skipped.load(Ordering::Relaxed);
                        let el = t0.elapsed().as_secs_f64();
                        let eta = if run_so_far > 0 {
                            format!("ETA {:.0} s", el / run_so_far as f64 * (n - done) as f64)
                        } else {
                            "ETA -".into()
                        };
                        let what = match &outcome {
                            Ok(job::Outcome::AlreadyDone) => "already done".to_string(),
                            Ok(job::Outcome::Ran { elapsed_s }) => format!("{elapsed_s:.1} s"),
                            Err(_) => "FAILED".to_string(),
                        };
                        eprintln!(
                            "campaign: {done}/{n} tasks done, {} failed, {eta} (task {i} {name} {}: {what})",
                            failed.lock().map(|f| f.len()).unwrap_or(0),
                            job.event,
                        );
                    }
                }
            });
        }
    });
    let mut failed = failed.into_inner().unwrap_or_default();
    failed.sort_by_key(|f| f.index);
    LocalSummary {
        ran: ran.into_inner(),
        already_done: skipped.into_inner(),
        failed,
        elapsed_s: t0.elapsed().as_secs_f64(),
    }
}

fn run_job_cmd(a: RunJobArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let plan = spec::plan(&a.file)?;
    if a.index >= plan.n_tasks() {
        return Err(CliError::Usage(format!(
            "--index {}: the campaign has {} tasks (0..{})",
            a.index,
            plan.n_tasks(),
            plan.n_tasks().saturating_sub(1)
        )));
    }
    store_plan(&a.dir, &plan)?;
    let (job, shard) = plan.task(a.index).expect("index checked");
    let name = plan.task_name(job, shard);
    let r = job::run_task(&a.dir, &plan, a.index);
    if g.json {
        print_json(&json!({
            "index": a.index, "task": name, "event": job.event,
            "state": match &r { Ok(job::Outcome::AlreadyDone) => "already_done", Ok(_) => "done", Err(_) => "failed" },
            "elapsed_s": match &r { Ok(job::Outcome::Ran { elapsed_s }) => json!(elapsed_s), _ => json!(null) },
            "message": r.as_ref().err(),
        }));
    } else if !g.quiet {
        match &r {
            Ok(job::Outcome::AlreadyDone) => println!("task {} {name}: already done", a.index),
            Ok(job::Outcome::Ran { elapsed_s }) => {
                println!("task {} {name}: done in {elapsed_s:.1} s", a.index)
            }
            Err(_) => {}
        }
    }
    r.map(|_| ()).map_err(|m| {
        CliError::Failed(format!(
            "task {} {name} (event {:?}) failed: {m}",
            a.index, job.event
        ))
    })
}

fn report_cmd(a: DirArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let plan = load_plan(&a.dir)?;
    let (rep, t) = report::build(&a.dir, &plan)?;
    if g.json {
        print_json(&rep);
    } else {
        println!(
            "campaign {}: {} of {} tasks done, {} failed, {} not run",
            plan.campaign,
            t.done.len(),
            plan.n_tasks(),
            t.failed.len(),
            t.missing.len()
        );
        for gr in rep["groups"].as_array().into_iter().flatten() {
            for c in gr["components"].as_array().into_iter().flatten() {
                println!(
                    "\n{} (variant {}, {} tire): max damage {:.4e} per schedule, life {} schedule repeats",
                    c["component"].as_str().unwrap_or("?"),
                    gr["variant"].as_str().unwrap_or("?"),
                    gr["tire"].as_str().unwrap_or("?"),
                    c["max_damage"].as_f64().unwrap_or(0.0),
                    c["life_repeats"]
                        .as_f64()
                        .map(|l| format!("{l:.4e}"))
                        .unwrap_or_else(|| "infinite".into())
                );
                println!(
                    "  {:20} {:>14} {:>8} {:>8}",
                    "event", "damage at hot", "share", "of sum"
                );
                for e in c["events"].as_array().into_iter().flatten() {
                    println!(
                        "  {:20} {:>14.4e} {:>7.1}% {:>7.1}%",
                        e["event"].as_str().unwrap_or("?"),
                        e["damage_at_hot_spot"].as_f64().unwrap_or(0.0),
                        100.0 * e["share_at_hot_spot"].as_f64().unwrap_or(0.0),
                        100.0 * e["share_of_damage_sum"].as_f64().unwrap_or(0.0),
                    );
                }
                for (r, h) in c["hot_spots"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .enumerate()
                    .take(5)
                {
                    println!(
                        "  hot spot {}: node {} at ({:.4}, {:.4}, {:.4}) m, damage {:.4e}",
                        r + 1,
                        h["node"],
                        h["x_m"].as_f64().unwrap_or(0.0),
                        h["y_m"].as_f64().unwrap_or(0.0),
                        h["z_m"].as_f64().unwrap_or(0.0),
                        h["damage"].as_f64().unwrap_or(0.0)
                    );
                }
            }
        }
        for f in &t.failed {
            println!(
                "failed: {} (index {}, event {:?}): {}",
                f.task, f.index, f.event, f.message
            );
        }
        println!("wrote {}", a.dir.join("report").display());
    }
    if !t.failed.is_empty() {
        return Err(failed_error(&plan, &t.failed));
    }
    if !t.missing.is_empty() {
        return Err(CliError::Failed(format!(
            "{} of {} tasks have not run yet (indices {:?}); the report covers the finished ones",
            t.missing.len(),
            plan.n_tasks(),
            t.missing
        )));
    }
    Ok(())
}
