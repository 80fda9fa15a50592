//! `vpg road calibrate`: the road tuned until the virtual damage matches a measured damage
//! index (the seed's first key finding). The hybrid road's irregularity `p` of one event of a
//! campaign is searched so that the component's damage (at a node, or its hot spot) equals
//! the target: a secant search on log damage, kept bracketed once the target is enclosed
//! (Illinois rule), each evaluation the event's campaign job on `K` road seeds whose
//! damages are averaged, so the search follows the road model and not one realization.
//! Each evaluation is an ordinary campaign task in the campaign folder (found done when
//! evaluated again).

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::job;
use super::spec::{self, Hasher, Job, Plan, RoadPlan};
use crate::cli::{CliError, GlobalArgs, print_json};

#[derive(Args)]
pub struct CalibrateArgs {
    /// The campaign whose event is calibrated (its first hybrid road unless --event).
    #[arg(long, value_name = "FILE")]
    pub campaign: PathBuf,
    /// The damage to match (one pass of the event; Palmgren-Miner sum).
    #[arg(long, value_name = "D")]
    pub target_damage: f64,
    /// The component whose damage is matched.
    #[arg(long)]
    pub component: String,
    /// Match the damage at this node (0-based index of the component's nodes).
    #[arg(long, conflicts_with = "hot_spot")]
    pub node: Option<usize>,
    /// Match the damage at the component's hot spot (its most damaged node), the default.
    #[arg(long)]
    pub hot_spot: bool,
    /// Road seeds averaged per evaluation (1, 2, ... K added to the event's seed).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// The event to calibrate (default: the campaign's first generated hybrid road).
    #[arg(long)]
    pub event: Option<String>,
    /// Starting p (default: the event's p).
    #[arg(long)]
    pub start_p: Option<f64>,
    /// Evaluate the damage at this p only (no search): how a target is made.
    #[arg(long, value_name = "P")]
    pub at_p: Option<f64>,
    /// Stop when the bracket around p is narrower than this (or the damage is within 1 %).
    #[arg(long, default_value_t = 0.005)]
    pub tol_p: f64,
    /// Most evaluations.
    #[arg(long, default_value_t = 16)]
    pub max_evaluations: usize,
    /// Worker threads (seeds run side by side).
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    pub workers: usize,
    /// Campaign folder for the evaluations (created if missing).
    #[arg(long)]
    pub dir: PathBuf,
}

/// One evaluation: p, each seed's damage, and their log-mean.
struct Eval {
    p: f64,
    damage: Vec<f64>,
    log_mean: f64,
}

const P_MIN: f64 = 0.01;
/// A match: damage within 1 % of the target (in log damage).
const MATCH: f64 = 0.01;
const P_MAX: f64 = 1.0;

pub fn run(a: CalibrateArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if !(a.target_damage.is_finite() && a.target_damage > 0.0) && a.at_p.is_none() {
        return Err(CliError::Usage(format!(
            "--target-damage {}: expected a finite damage > 0",
            a.target_damage
        )));
    }
    if a.seeds == 0 || a.seeds > 64 {
        return Err(CliError::Usage(format!(
            "--seeds {}: expected 1..=64",
            a.seeds
        )));
    }
    if a.workers == 0 || a.workers > 256 {
        return Err(CliError::Usage(format!(
            "-j {}: expected 1..=256",
            a.workers
        )));
    }
    for (flag, p) in [("--start-p", a.start_p), ("--at-p", a.at_p)] {
        if let Some(p) = p
            && !(p.is_finite() && (P_MIN..=P_MAX).contains(&p))
        {
            return Err(CliError::Usage(format!(
                "{flag} {p}: expected {P_MIN}..={P_MAX}"
            )));
        }
    }
    if !(a.tol_p.is_finite() && a.tol_p > 0.0) || a.max_evaluations < 2 {
        return Err(CliError::Usage(
            "--tol-p must be > 0 and --max-evaluations at least 2".into(),
        ));
    }
    let mut plan = spec::plan(&a.campaign)?;
    let name = a.campaign.display().to_string();
    let base = plan
        .jobs
        .iter()
        .find(|j| match (&a.event, &j.road) {
            (Some(e), _) => &j.event == e,
            (None, RoadPlan::Generate { spec }) => spec.generate == "hybrid",
            _ => false,
        })
        .cloned()
        .ok_or_else(|| {
            CliError::Input(match &a.event {
                Some(e) => format!("{name}: no event {e:?}"),
                None => format!("{name}: no event with a generated hybrid road (road = {{ generate = \"hybrid\", ... }})"),
            })
        })?;
    let RoadPlan::Generate { spec: road } = &base.road else {
        return Err(CliError::Input(format!(
            "{name}: event {:?} reads a road file; calibration needs a generated hybrid road",
            base.event
        )));
    };
    if road.generate != "hybrid" {
        return Err(CliError::Input(format!(
            "{name}: event {:?} is a {} road; p is the hybrid road's parameter",
            base.event, road.generate
        )));
    }
    let comp = offline::stress::history::find_component(
        &rt_core::model::Model::decode(
            &std::fs::read(
                job::ensure_model(&a.dir, &plan, &base.variant).map_err(CliError::Input)?,
            )
            .map_err(|e| CliError::Input(e.to_string()))?,
        )
        .map_err(|e| CliError::Input(e.to_string()))?,
        &a.component,
    )
    .map_err(|e| CliError::Input(format!("{name}: {e}")))?
    .name
    .clone();
    // The evaluations' plan: the campaign's settings, this component, one shard per job.
    plan.components = vec![comp.clone()];
    plan.shards = 1;
    plan.only_node = a.node;
    plan.jobs.clear();

    let evaluate = |p: f64| -> Result<Eval, CliError> {
        let mut eplan = plan.clone();
        eplan.jobs = (1..=a.seeds)
            .map(|s| {
                let mut j: Job = base.clone();
                let mut r = road.clone();
                r.p = Some(p);
                r.seed = road.seed.wrapping_add(s);
                let mut h = Hasher::new();
                h.str(&base.id)
                    .str("calibration")
                    .str(&comp)
                    .str(&format!("{:?}", a.node))
                    .str(&p.to_bits().to_string())
                    .str(&r.seed.to_string());
                j.id = h.hex();
                j.index = (s - 1) as usize;
                j.road = RoadPlan::Generate { spec: r };
                j
            })
            .collect();
        let summary = super::run_local(&a.dir, &eplan, a.workers, true);
        if let Some(f) = summary.failed.first() {
            return Err(CliError::Failed(format!(
                "evaluation at p = {p}: seed {} failed: {}",
                f.index + 1,
                f.message
            )));
        }
        let damage = eplan
            .jobs
            .iter()
            .map(|j| damage_of(&a, &eplan, j))
            .collect::<Result<Vec<f64>, CliError>>()?;
        if let Some(i) = damage.iter().position(|d| !d.is_finite() || *d <= 0.0) {
            return Err(CliError::Failed(format!(
                "evaluation at p = {p}: seed {} gives zero damage at the chosen node; log damage is undefined (choose another node or a rougher road)",
                i + 1
            )));
        }
        // Miner damage adds up, so the damage expected of the road model is the seeds' mean
        // (a mean of logs would let a seed whose largest irregularity happens to miss the
        // wheel path weigh as much as the ones that carry the damage).
        let log_mean = (damage.iter().sum::<f64>() / damage.len() as f64).ln();
        if !g.quiet {
            eprintln!(
                "calibrate: p = {p:.4}: damage {:.4e} (mean over {} seeds)",
                log_mean.exp(),
                damage.len()
            );
        }
        Ok(Eval {
            p,
            damage,
            log_mean,
        })
    };

    if let Some(p) = a.at_p {
        let e = evaluate(p)?;
        if g.json {
            print_json(
                &json!({"p": p, "damage": e.log_mean.exp(), "damage_per_seed": e.damage,
                "seeds": a.seeds, "component": comp, "event": base.event}),
            );
        } else {
            println!(
                "p = {p}: damage {:.6e} (mean of {} seeds)",
                e.log_mean.exp(),
                a.seeds
            );
        }
        return Ok(());
    }

    let target = a.target_damage.ln();
    let f = |e: &Eval| e.log_mean - target;
    let p0 = a.start_p.or(road.p).unwrap_or(profiles::rough::THESIS_P);
    let mut evals: Vec<Eval> = vec![evaluate(p0)?];
    let p1 = if p0 - 0.1 >= P_MIN {
        p0 - 0.1
    } else {
        p0 + 0.1
    };
    evals.push(evaluate(p1)?);
    // Secant on (a, b), the last two iterates, until f changes sign; from then on a and b
    // bracket the root (regula falsi with the Illinois rule: an end kept twice has its
    // value halved, so it is left in time).
    let (mut pa, mut fa) = (evals[0].p, f(&evals[0]));
    let (mut pb, mut fb) = (evals[1].p, f(&evals[1]));
    let mut bracketed = fa.signum() != fb.signum();
    let mut converged = fb.abs() < MATCH;
    while !converged && evals.len() < a.max_evaluations {
        let slope = (fb - fa) / (pb - pa);
        let mut p = if slope.is_finite() && slope != 0.0 {
            pb - fb / slope
        } else {
            pb - 0.1
        };
        if bracketed {
            let (lo, hi) = (pa.min(pb), pa.max(pb));
            if !(p > lo && p < hi) {
                p = 0.5 * (lo + hi);
            }
        } else {
            // Not enclosed yet: at most 0.3 per step.
            p = p.clamp(pb - 0.3, pb + 0.3);
        }
        p = p.clamp(P_MIN, P_MAX);
        // Done when the bracket is narrower than the tolerance (outside a bracket: when the
        // step is).
        let width = if bracketed {
            (pa - pb).abs()
        } else {
            (p - pb).abs()
        };
        if width < a.tol_p {
            converged = true;
            break;
        }
        let e = evaluate(p)?;
        let fc = f(&e);
        evals.push(e);
        if bracketed {
            if fc.signum() != fb.signum() {
                (pa, fa) = (pb, fb);
            } else {
                fa *= 0.5;
            }
        } else {
            bracketed = fc.signum() != fb.signum();
            (pa, fa) = (pb, fb);
        }
        (pb, fb) = (p, fc);
        converged = fc.abs() < MATCH;
    }
    // The fit: the evaluation nearest the target; each seed's own p from its local slope.
    let best = evals
        .iter()
        .enumerate()
        .min_by(|x, y| f(x.1).abs().total_cmp(&f(y.1).abs()))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let eb = &evals[best];
    // Each seed's own p: where that seed's damage alone crosses the target between two
    // evaluated p (log-linear in between), the crossing nearest the fit; none if it never does.
    let mut by_p: Vec<&Eval> = evals.iter().collect();
    by_p.sort_by(|x, y| x.p.total_cmp(&y.p));
    let per_seed_p: Vec<Option<f64>> = (0..a.seeds as usize)
        .map(|s| {
            by_p.windows(2)
                .filter_map(|w| {
                    let (g0, g1) = (w[0].damage[s].ln() - target, w[1].damage[s].ln() - target);
                    (g0.signum() != g1.signum())
                        .then(|| w[0].p + (w[1].p - w[0].p) * g0 / (g0 - g1))
                })
                .min_by(|x, y| (x - eb.p).abs().total_cmp(&(y - eb.p).abs()))
        })
        .collect();
    let ps: Vec<f64> = per_seed_p.iter().flatten().copied().collect();
    let mean_p = ps.iter().sum::<f64>() / ps.len().max(1) as f64;
    let sd_p = if ps.len() > 1 {
        (ps.iter().map(|p| (p - mean_p).powi(2)).sum::<f64>() / (ps.len() - 1) as f64).sqrt()
    } else {
        0.0
    };
    let logs: Vec<f64> = eb.damage.iter().map(|d| d.log10()).collect();
    let ml = logs.iter().sum::<f64>() / logs.len() as f64;
    let sd_log10 = if logs.len() > 1 {
        (logs.iter().map(|l| (l - ml).powi(2)).sum::<f64>() / (logs.len() - 1) as f64).sqrt()
    } else {
        0.0
    };
    let out = json!({
        "event": base.event,
        "component": comp,
        "node": a.node,
        "target_damage": a.target_damage,
        "p": eb.p,
        "damage": eb.log_mean.exp(),
        "log_error": f(eb),
        "converged": converged || f(eb).abs() < 0.05,
        "seeds": a.seeds,
        "damage_per_seed": eb.damage,
        "spread": {"log10_damage_sd": sd_log10, "p_per_seed": per_seed_p, "p_sd": sd_p},
        "evaluations": evals.iter().map(|e| json!({"p": e.p, "damage": e.log_mean.exp(), "damage_per_seed": e.damage})).collect::<Vec<_>>(),
    });
    if g.json {
        print_json(&out);
    } else {
        println!(
            "{}: p = {:.4} gives damage {:.4e} at {} of {} (target {:.4e}, {} evaluations of {} seeds)",
            base.event,
            eb.p,
            eb.log_mean.exp(),
            a.node
                .map(|n| format!("node {n}"))
                .unwrap_or_else(|| "the hot spot".into()),
            comp,
            a.target_damage,
            evals.len(),
            a.seeds
        );
        println!(
            "  spread over seeds: log10 damage sd {sd_log10:.3}; p per seed {:?} (sd {sd_p:.4})",
            per_seed_p
        );
    }
    if !(converged || f(eb).abs() < 0.05) {
        return Err(CliError::Failed(format!(
            "no p in {P_MIN}..{P_MAX} matched the target within {} evaluations (best p = {:.4}, damage {:.4e} vs {:.4e})",
            evals.len(),
            eb.p,
            eb.log_mean.exp(),
            a.target_damage
        )));
    }
    Ok(())
}

/// The damage of `job` at the chosen node (or the component's hot spot).
fn damage_of(a: &CalibrateArgs, plan: &Plan, j: &Job) -> Result<f64, CliError> {
    let r = job::read_result(&a.dir, &plan.task_name(j, 0)).map_err(CliError::Failed)?;
    let c = r
        .components
        .first()
        .ok_or_else(|| CliError::Failed("an evaluation without a component".into()))?;
    match a.node {
        // The job recovered that node alone (its range is [n, n + 1)).
        Some(n) => c
            .damage
            .first()
            .copied()
            .filter(|_| c.range[0] == n)
            .ok_or_else(|| {
                CliError::Usage(format!("--node {n}: {} has {} nodes", c.name, c.nodes))
            }),
        None => Ok(c.damage.iter().copied().fold(0.0, f64::max)),
    }
}
