//! `vpg road calibrate`: the road tuned until the virtual damage matches a measured damage
//! index (the seed's first key finding). One event of a campaign, a generated hybrid road,
//! is tuned in its irregularity `p` (eq. 4.20's Gaussian share), its roughness (a
//! continuous class level: the spectrum level `C = 1e-6·4^level` m³, A = 0 ... H = 7), or
//! both, so that the component's damage at a node (or its hot spot) equals the target.
//!
//! What is searched, and why it is well posed:
//! - `--search p` (the default): roughness at the event's class, `p` tuned to the damage.
//! - `--search class`: `p` given (the event's, or `--start-p`), the roughness level tuned.
//! - `--search p,class`: one damage value cannot fix two parameters (a rougher road with
//!   fewer irregularities gives the same damage as a smoother one with more: a curve of
//!   solutions). The second target is what the same strain gauge also measures: the
//!   standard deviation of its stress (`--target-stress-sd-pa`, at `--node`, on the
//!   critical plane). The hybrid road's variance does not depend on `p` (the jumps carry
//!   `1 − p²` of it, the Gaussian part `p²`), so the stress sd fixes the roughness and the
//!   damage, through the tails, fixes `p`: a triangular, well conditioned pair. Newton
//!   steps on (log damage, log sd) with a finite-difference Jacobian, updated by Broyden.
//!
//! Each evaluation is the event's campaign job on `K` road seeds (the same seeds at every
//! evaluation: common random numbers, so differences follow the parameters, not a new
//! realization), whose damages are averaged (Miner damage adds up). Each evaluation is an
//! ordinary campaign task in the campaign folder (found done when evaluated again).
//!
//! The 1-D searches march from the start towards more damage (smaller `p`, higher level) or
//! away from it, in bounded steps (secant-predicted), until the damage crosses the target,
//! then close the bracket by regula falsi (Illinois rule). A realization's damage is a
//! staircase in `p`, not a smooth curve: eq. 4.20 keeps the `N(p) = ⌈−2(L/ν)ln p⌉` largest
//! Laplace jumps of one sequence, so lowering `p` adds whole irregularities (damage steps
//! up) while the Gaussian part `p·W` shrinks between them (damage creeps down). Where the
//! dominant irregularities are all present, lowering `p` further leaves the damage flat: `p`
//! is identifiable from above only. The march therefore returns the first crossing met from
//! the start (from a smooth road: the largest `p` that reaches the damage) and the report
//! gives the range of evaluated values that match as well (`matching`).

use std::path::PathBuf;

use serde_json::{Value, json};

use super::spec::{self, CLASS_LEVEL_MAX, CLASS_LEVEL_MIN, GenerateSpec, Hasher, Job, RoadPlan};
use super::{Error, Progress, job};

/// What `vpg road calibrate` asks for (the flags, by the same names).
#[derive(Clone, Debug)]
pub struct Calibrate {
    /// The campaign whose event is calibrated (its first hybrid road unless --event).
    pub campaign: PathBuf,
    /// What is tuned: `p` (the hybrid road's irregularity, roughness at the event's class),
    /// `class` (the roughness as a continuous class level, A = 0 ... H = 7, p fixed) or
    /// `p,class` (both, to two targets: --target-damage and --target-stress-sd-pa at --node;
    /// one damage alone is met by a whole curve of (p, roughness)).
    pub search: String,
    /// The damage to match (one pass of the event; Palmgren-Miner sum).
    pub target_damage: Option<f64>,
    /// With --search p,class: the standard deviation of the stress normal to the critical
    /// plane at --node (Pa), what the strain gauge that measured the damage also reads.
    pub target_stress_sd_pa: Option<f64>,
    /// The component whose damage is matched.
    pub component: String,
    /// Match the damage at this node (0-based index of the component's nodes).
    pub node: Option<usize>,
    /// Match the damage at the component's hot spot, the default: the node with the largest
    /// seed-mean damage at the first evaluation, then kept (a gauge does not move).
    pub hot_spot: bool,
    /// Road seeds averaged per evaluation (1, 2, ... K added to the event's seed).
    pub seeds: u64,
    /// The event to calibrate (default: the campaign's first generated hybrid road).
    pub event: Option<String>,
    /// Starting p (default: the event's p); with --search class, the p used throughout.
    pub start_p: Option<f64>,
    /// Starting class level (default: the event's class_level, or its class: C = 2).
    pub start_class_level: Option<f64>,
    /// Evaluate at this p only (no search): how a target is made.
    pub at_p: Option<f64>,
    /// Evaluate at this class level only (no search; with --at-p or the event's p).
    pub at_class_level: Option<f64>,
    /// Stop when the bracket around p is narrower than this (or the damage is within 1 %).
    pub tol_p: f64,
    /// Stop when the bracket around the class level is narrower than this.
    pub tol_class_level: f64,
    /// Most evaluations.
    pub max_evaluations: usize,
    /// Worker threads (seeds run side by side).
    pub workers: usize,
    /// Campaign folder for the evaluations (created if missing).
    pub dir: PathBuf,
}

/// What a search sees of an evaluation: its index, ln mean damage, ln pooled stress sd.
#[derive(Clone, Copy)]
struct Point {
    index: usize,
    log_damage: f64,
    log_sd: Option<f64>,
}

/// One evaluation: the parameters, each seed's damage (and gauge sd at a node), their mean.
struct Eval {
    p: f64,
    level: f64,
    damage: Vec<f64>,
    sd_pa: Vec<f64>,
    /// ln of the seeds' mean damage.
    log_mean: f64,
    /// ln of the seeds' pooled stress sd (root of the mean variance), when measured.
    log_sd: Option<f64>,
}

impl Eval {
    fn json(&self) -> serde_json::Value {
        json!({"p": self.p, "class_level": self.level, "damage": self.log_mean.exp(),
            "damage_per_seed": self.damage,
            "stress_sd_pa": self.log_sd.map(f64::exp),
            "stress_sd_pa_per_seed": self.sd_pa})
    }
}

const P_MIN: f64 = 0.01;
const P_MAX: f64 = 1.0;
/// A match: damage within 1 % of the target (in log damage).
const MATCH: f64 = 0.01;
/// Converged enough to report as a fit: within 5 % (log).
const FIT: f64 = 0.05;

/// One tuned parameter of the 1-D searches.
#[derive(Clone, Copy, PartialEq)]
enum Param {
    P,
    Level,
}

impl Param {
    fn name(self) -> &'static str {
        match self {
            Param::P => "p",
            Param::Level => "class_level",
        }
    }
    fn bounds(self) -> (f64, f64) {
        match self {
            Param::P => (P_MIN, P_MAX),
            Param::Level => (CLASS_LEVEL_MIN, CLASS_LEVEL_MAX),
        }
    }
    /// The direction in which damage grows: more irregular (smaller p), rougher (higher
    /// level).
    fn more_damage(self) -> f64 {
        match self {
            Param::P => -1.0,
            Param::Level => 1.0,
        }
    }
    /// Largest step of the march (p: a tenth; level: a class is ×4 in spectrum).
    fn max_step(self) -> f64 {
        match self {
            Param::P => 0.1,
            Param::Level => 1.0,
        }
    }
    fn get(self, e: &Eval) -> f64 {
        match self {
            Param::P => e.p,
            Param::Level => e.level,
        }
    }
}

fn usage(msg: String) -> Error {
    Error::Usage(msg)
}

/// What [`run`] found: the JSON report of `vpg road calibrate`, and whether the search
/// matched (a search that did not is an error after the report).
pub struct Calibration {
    pub json: Value,
    pub outcome: Result<(), Error>,
}

/// Evaluates (`at_p` / `at_class_level`) or searches the event's road parameters.
pub fn run(a: &Calibrate, progress: Progress) -> Result<Calibration, Error> {
    let evaluate_only = a.at_p.is_some() || a.at_class_level.is_some();
    let two_d = a.search == "p,class";
    if !evaluate_only {
        match a.target_damage {
            Some(d) if d.is_finite() && d > 0.0 => {}
            Some(d) => {
                return Err(usage(format!(
                    "--target-damage {d}: expected a finite damage > 0"
                )));
            }
            None => {
                return Err(usage(
                    "--target-damage D is needed (or --at-p / --at-class-level to evaluate only)"
                        .into(),
                ));
            }
        }
        if two_d {
            match a.target_stress_sd_pa {
                Some(s) if s.is_finite() && s > 0.0 => {}
                Some(s) => return Err(usage(format!("--target-stress-sd-pa {s}: expected a finite stress > 0"))),
                None => return Err(usage("--search p,class needs a second target, --target-stress-sd-pa (one damage is met by a whole curve of p and roughness)".into())),
            }
        } else if a.target_stress_sd_pa.is_some() {
            return Err(usage(format!(
                "--target-stress-sd-pa is the second target of --search p,class, not of --search {}",
                a.search
            )));
        }
    }
    if (two_d || a.target_stress_sd_pa.is_some()) && a.node.is_none() {
        return Err(usage(
            "--search p,class matches the stress sd of a gauge: give its --node".into(),
        ));
    }
    if a.seeds == 0 || a.seeds > 64 {
        return Err(usage(format!("--seeds {}: expected 1..=64", a.seeds)));
    }
    if a.workers == 0 || a.workers > 256 {
        return Err(usage(format!("-j {}: expected 1..=256", a.workers)));
    }
    for (flag, p) in [("--start-p", a.start_p), ("--at-p", a.at_p)] {
        if let Some(p) = p
            && !(p.is_finite() && (P_MIN..=P_MAX).contains(&p))
        {
            return Err(usage(format!("{flag} {p}: expected {P_MIN}..={P_MAX}")));
        }
    }
    for (flag, l) in [
        ("--start-class-level", a.start_class_level),
        ("--at-class-level", a.at_class_level),
    ] {
        if let Some(l) = l
            && !(l.is_finite() && (CLASS_LEVEL_MIN..=CLASS_LEVEL_MAX).contains(&l))
        {
            return Err(usage(format!(
                "{flag} {l}: expected {CLASS_LEVEL_MIN}..={CLASS_LEVEL_MAX} (A = 0 ... H = 7)"
            )));
        }
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !positive(a.tol_p) || !positive(a.tol_class_level) || a.max_evaluations < 2 {
        return Err(usage(
            "--tol-p and --tol-class-level must be > 0 and --max-evaluations at least 2".into(),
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
            Error::Input(match &a.event {
                Some(e) => format!("{name}: no event {e:?}"),
                None => format!("{name}: no event with a generated hybrid road (road = {{ generate = \"hybrid\", ... }})"),
            })
        })?;
    let RoadPlan::Generate { spec: road } = &base.road else {
        return Err(Error::Input(format!(
            "{name}: event {:?} reads a road file; calibration needs a generated hybrid road",
            base.event
        )));
    };
    if road.generate != "hybrid" {
        return Err(Error::Input(format!(
            "{name}: event {:?} is a {} road; p is the hybrid road's parameter",
            base.event, road.generate
        )));
    }
    let comp = crate::stress::history::find_component(
        &rt_core::model::Model::decode(
            &std::fs::read(
                job::ensure_model(&a.dir, &plan, &base.variant).map_err(|e| Error::Input(e.0))?,
            )
            .map_err(|e| Error::Input(e.to_string()))?,
        )
        .map_err(|e| Error::Input(e.to_string()))?,
        &a.component,
    )
    .map_err(|e| Error::Input(format!("{name}: {e}")))?
    .name
    .clone();
    // The evaluations' plan: the campaign's settings, this component, one shard per job.
    plan.components = vec![comp.clone()];
    plan.shards = 1;
    plan.jobs.clear();

    // The node: given, or the hot spot picked at the first evaluation and then kept.
    let mut node: Option<usize> = a.node;
    let mut evals: Vec<Eval> = Vec::new();
    let mut evaluate = |p: f64, level: f64| -> Result<Point, Error> {
        let mut eplan = plan.clone();
        eplan.only_node = node;
        eplan.jobs = (1..=a.seeds)
            .map(|s| {
                let mut j: Job = base.clone();
                let mut r: GenerateSpec = road.clone();
                r.p = Some(p);
                r.class_level = Some(level);
                r.seed = road.seed.wrapping_add(s);
                let mut h = Hasher::new();
                h.str(&base.id)
                    .str("calibration v2")
                    .str(&comp)
                    .str(&format!("{node:?}"))
                    .str(&serde_json::to_string(&r).unwrap_or_default());
                j.id = h.hex();
                j.index = (s - 1) as usize;
                j.road = RoadPlan::Generate { spec: r };
                j
            })
            .collect();
        let summary = super::run_local(&a.dir, &eplan, a.workers, &super::quiet);
        if let Some(f) = summary.failed.first() {
            return Err(Error::Failed(format!(
                "evaluation at p = {p}, class level {level}: seed {} failed: {}",
                f.index + 1,
                f.message
            )));
        }
        let results = eplan
            .jobs
            .iter()
            .map(|j| {
                let r = job::read_result(&a.dir, &eplan.task_name(j, 0))
                    .map_err(|e| Error::Failed(e.0))?;
                r.components
                    .into_iter()
                    .next()
                    .ok_or_else(|| Error::Failed("an evaluation without a component".into()))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        let at = match node {
            Some(n) => {
                if let Some(c) = results
                    .iter()
                    .find(|c| c.ranges.first().map(|r| r[0]) != Some(n) || c.damage.len() != 1)
                {
                    return Err(usage(format!(
                        "--node {n}: {} has {} nodes",
                        c.name, c.nodes
                    )));
                }
                0
            }
            None => {
                // The hot spot: the node of the largest mean damage over the seeds.
                let n = results[0].damage.len();
                let hot = (0..n)
                    .max_by(|&x, &y| {
                        let m = |k: usize| results.iter().map(|c| c.damage[k]).sum::<f64>();
                        m(x).total_cmp(&m(y))
                    })
                    .unwrap_or(0);
                // One shard: its one range starts at node 0.
                node = Some(results[0].ranges.first().map_or(0, |r| r[0]) + hot);
                hot
            }
        };
        let damage: Vec<f64> = results.iter().map(|c| c.damage[at]).collect();
        if let Some(i) = damage.iter().position(|d| !d.is_finite() || *d <= 0.0) {
            return Err(Error::Failed(format!(
                "evaluation at p = {p}, class level {level}: seed {} gives zero damage at the chosen node; log damage is undefined (choose another node or a rougher road)",
                i + 1
            )));
        }
        let sd_pa: Vec<f64> = results
            .iter()
            .filter_map(|c| c.normal_stress_sd_pa)
            .collect();
        let log_sd = (sd_pa.len() == damage.len() && sd_pa.iter().all(|s| *s > 0.0))
            .then(|| 0.5 * (sd_pa.iter().map(|s| s * s).sum::<f64>() / sd_pa.len() as f64).ln());
        // Miner damage adds up, so the damage expected of the road model is the seeds' mean
        // (a mean of logs would let a seed whose largest irregularity happens to miss the
        // wheel path weigh as much as the ones that carry the damage).
        let log_mean = (damage.iter().sum::<f64>() / damage.len() as f64).ln();
        progress(&format!(
            "calibrate: p = {p:.4}, class level {level:.3}: damage {:.4e}{} (mean over {} seeds)",
            log_mean.exp(),
            log_sd
                .map(|s| format!(", stress sd {:.4e} Pa", s.exp()))
                .unwrap_or_default(),
            damage.len()
        ));
        evals.push(Eval {
            p,
            level,
            damage,
            sd_pa,
            log_mean,
            log_sd,
        });
        Ok(Point {
            index: evals.len() - 1,
            log_damage: log_mean,
            log_sd,
        })
    };

    let p0 = a.start_p.or(road.p).unwrap_or(profiles::rough::THESIS_P);
    let l0 = a
        .start_class_level
        .unwrap_or_else(|| spec::class_level(road));
    if evaluate_only {
        let p = a.at_p.unwrap_or(p0);
        let l = a.at_class_level.unwrap_or(l0);
        let i = evaluate(p, l)?.index;
        let mut v = evals[i].json();
        v["seeds"] = json!(a.seeds);
        v["component"] = json!(comp);
        v["event"] = json!(base.event);
        v["node"] = json!(node);
        return Ok(Calibration {
            json: v,
            outcome: Ok(()),
        });
    }
    let target = a.target_damage.unwrap_or(1.0).ln();
    let target_sd = a.target_stress_sd_pa.map(f64::ln);

    let (converged, best) = if two_d {
        search_2d(a, &mut evaluate, p0, l0, target, target_sd.unwrap_or(0.0))?
    } else {
        let param = if a.search == "class" {
            Param::Level
        } else {
            Param::P
        };
        search_1d(a, param, &mut evaluate, p0, l0, target)?
    };
    let f = |e: &Eval| e.log_mean - target;
    let f_sd = |e: &Eval| match (e.log_sd, target_sd) {
        (Some(s), Some(t)) => s - t,
        _ => 0.0,
    };
    let eb = &evals[best];
    // The spread over seeds at the fit: of log damage, and each seed's own p (1-D on p:
    // where that seed's damage alone crosses the target between evaluated p, log-linear in
    // between, the crossing nearest the fit).
    let logs: Vec<f64> = eb.damage.iter().map(|d| d.log10()).collect();
    let sd_log10 = sample_sd(&logs);
    let mut spread = json!({"log10_damage_sd": sd_log10});
    if !two_d {
        let param = if a.search == "class" {
            Param::Level
        } else {
            Param::P
        };
        let mut by_x: Vec<&Eval> = evals.iter().collect();
        by_x.sort_by(|x, y| param.get(x).total_cmp(&param.get(y)));
        let xb = param.get(eb);
        let per_seed: Vec<Option<f64>> = (0..a.seeds as usize)
            .map(|s| {
                by_x.windows(2)
                    .filter_map(|w| {
                        let (g0, g1) = (w[0].damage[s].ln() - target, w[1].damage[s].ln() - target);
                        let (x0, x1) = (param.get(w[0]), param.get(w[1]));
                        (g0.signum() != g1.signum()).then(|| x0 + (x1 - x0) * g0 / (g0 - g1))
                    })
                    .min_by(|x, y| (x - xb).abs().total_cmp(&(y - xb).abs()))
            })
            .collect();
        let xs: Vec<f64> = per_seed.iter().flatten().copied().collect();
        spread[format!("{}_per_seed", param.name())] = json!(per_seed);
        spread[format!("{}_sd", param.name())] = json!(sample_sd(&xs));
        // The identifiability: every evaluated value whose damage matched within 5 %.
        let m: Vec<f64> = evals
            .iter()
            .filter(|e| f(e).abs() < FIT)
            .map(|e| param.get(e))
            .collect();
        spread["matching"] = json!({
            "tolerance_log": FIT,
            "min": m.iter().copied().fold(f64::INFINITY, f64::min),
            "max": m.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            "evaluations": m.len()});
    } else {
        let sds: Vec<f64> = eb.sd_pa.iter().map(|s| s.log10()).collect();
        spread["log10_stress_sd_sd"] = json!(sample_sd(&sds));
    }
    let fit_ok = f(eb).abs() < FIT && f_sd(eb).abs() < FIT;
    let (lo_class, gd) = (
        profiles::spectrum::IsoClass::ALL[eb.level.round().clamp(0.0, 7.0) as usize].letter(),
        1e-6 * libm::pow(4.0, eb.level),
    );
    let out = json!({
        "event": base.event,
        "component": comp,
        "node": node,
        "search": a.search,
        "target_damage": a.target_damage,
        "target_stress_sd_pa": a.target_stress_sd_pa,
        "p": eb.p,
        "class_level": eb.level,
        "iso_class": lo_class.to_string(),
        "spectrum_level_m3": gd,
        "damage": eb.log_mean.exp(),
        "stress_sd_pa": eb.log_sd.map(f64::exp),
        "log_error": f(eb),
        "log_error_stress_sd": target_sd.map(|_| f_sd(eb)),
        "converged": converged || fit_ok,
        "seeds": a.seeds,
        "damage_per_seed": eb.damage,
        "spread": spread,
        "evaluations": evals.iter().map(Eval::json).collect::<Vec<_>>(),
    });
    let outcome = if converged || fit_ok {
        Ok(())
    } else {
        Err(Error::Failed(format!(
            "--search {}: no match within {} evaluations (best p = {:.4}, class level {:.3}: damage {:.4e} vs {:.4e})",
            a.search,
            evals.len(),
            eb.p,
            eb.level,
            eb.log_mean.exp(),
            target.exp()
        )))
    };
    Ok(Calibration { json: out, outcome })
}

fn sample_sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// The 1-D search on `param` (the other parameter fixed at its start): a march from the
/// start in bounded, secant-predicted steps until the damage crosses the target, then
/// regula falsi (Illinois) in that first bracket. Returns (converged, index of the fit).
fn search_1d(
    a: &Calibrate,
    param: Param,
    evaluate: &mut dyn FnMut(f64, f64) -> Result<Point, Error>,
    p0: f64,
    l0: f64,
    target: f64,
) -> Result<(bool, usize), Error> {
    let (lo, hi) = param.bounds();
    let tol = match param {
        Param::P => a.tol_p,
        Param::Level => a.tol_class_level,
    };
    let mut f = |x: f64| -> Result<(f64, usize), Error> {
        let (p, l) = match param {
            Param::P => (x, l0),
            Param::Level => (p0, x),
        };
        let pt = evaluate(p, l)?;
        Ok((pt.log_damage - target, pt.index))
    };
    let x0 = match param {
        Param::P => p0,
        Param::Level => l0,
    };
    let (f0, i0) = f(x0)?;
    let mut n = 1;
    let mut best = (f0.abs(), i0);
    let keep = |fx: f64, i: usize, best: &mut (f64, usize)| {
        if fx.abs() < best.0 {
            *best = (fx.abs(), i);
        }
    };
    if f0.abs() < MATCH {
        return Ok((true, i0));
    }
    // The march: towards more damage when below the target (smaller p, higher level), away
    // from it when above, never turning: near p = 1 the Gaussian part alone makes damage
    // grow with p again (measured: 3.9e-19 at 0.85, 1.2e-18 at 1.0 on a class C road), and a
    // secant followed there would leave the jumps' branch. Steps: the secant's when it
    // points on, between a quarter and one whole max step.
    let dir = if f0 < 0.0 {
        param.more_damage()
    } else {
        -param.more_damage()
    };
    let max_step = param.max_step();
    let (mut xa, mut fa) = (x0, f0);
    let mut prev: Option<(f64, f64)> = None;
    let (mut xb, mut fb);
    loop {
        let step = match prev {
            Some((xp, fp)) if fa != fp => {
                let s = -fa * (xa - xp) / (fa - fp);
                if s * dir > 0.0 {
                    s.abs().clamp(0.25 * max_step, max_step)
                } else {
                    max_step
                }
            }
            Some(_) => max_step,
            None => 0.5 * max_step,
        };
        let x = (xa + dir * step).clamp(lo, hi);
        if (x - xa).abs() < 1e-12 || n >= a.max_evaluations {
            // At a bound (or out of evaluations) without crossing: the nearest is the fit.
            return Ok((false, best.1));
        }
        let (fx, ix) = f(x)?;
        n += 1;
        keep(fx, ix, &mut best);
        if fx.abs() < MATCH {
            return Ok((true, ix));
        }
        if fx.signum() != fa.signum() {
            (xb, fb) = (x, fx);
            break;
        }
        prev = Some((xa, fa));
        (xa, fa) = (x, fx);
    }
    // Regula falsi with the Illinois rule in [xa, xb] (an end kept twice has its value
    // halved, so it is left in time), until the bracket is narrower than the tolerance.
    let mut side = 0;
    while (xb - xa).abs() >= tol && n < a.max_evaluations {
        let mut x = xb - fb * (xb - xa) / (fb - fa);
        let (l, h) = (xa.min(xb), xa.max(xb));
        if !(x > l && x < h) {
            x = 0.5 * (l + h);
        }
        let (fx, ix) = f(x)?;
        n += 1;
        keep(fx, ix, &mut best);
        if fx.abs() < MATCH {
            return Ok((true, ix));
        }
        if fx.signum() == fb.signum() {
            (xb, fb) = (x, fx);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            (xa, fa) = (x, fx);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    Ok(((xb - xa).abs() < tol, best.1))
}

/// The 2-D search on (p, class level) to (damage, stress sd): Newton steps on the two log
/// residuals with a forward-difference Jacobian at the start, then Broyden's update, each
/// step bounded (p by 0.1, level by 1) and kept in range. Returns (converged, fit index).
fn search_2d(
    a: &Calibrate,
    evaluate: &mut dyn FnMut(f64, f64) -> Result<Point, Error>,
    p0: f64,
    l0: f64,
    target: f64,
    target_sd: f64,
) -> Result<(bool, usize), Error> {
    let mut r = |x: [f64; 2]| -> Result<([f64; 2], usize), Error> {
        let pt = evaluate(x[0], x[1])?;
        let sd = pt.log_sd.ok_or_else(|| {
            Error::Failed(format!(
                "evaluation at p = {}, class level {}: no stress sd at the node (it is off the surface: no critical plane)",
                x[0], x[1]
            ))
        })?;
        Ok(([pt.log_damage - target, sd - target_sd], pt.index))
    };
    let norm = |v: [f64; 2]| v[0].abs().max(v[1].abs());
    let clamp = |x: [f64; 2]| {
        [
            x[0].clamp(P_MIN, P_MAX),
            x[1].clamp(CLASS_LEVEL_MIN, CLASS_LEVEL_MAX),
        ]
    };
    let mut x = [p0, l0];
    let (mut rx, i0) = r(x)?;
    let mut best = (norm(rx), i0);
    let mut n = 1;
    if norm(rx) < MATCH {
        return Ok((true, i0));
    }
    // The Jacobian by forward differences (towards the middle of the range).
    let h = [
        if p0 - 0.1 >= P_MIN { -0.1 } else { 0.1 },
        if l0 + 0.5 <= CLASS_LEVEL_MAX {
            0.5
        } else {
            -0.5
        },
    ];
    let mut jac = [[0.0; 2]; 2];
    for k in 0..2 {
        let mut xk = x;
        xk[k] += h[k];
        let (rk, ik) = r(xk)?;
        n += 1;
        if norm(rk) < best.0 {
            best = (norm(rk), ik);
        }
        for row in 0..2 {
            jac[row][k] = (rk[row] - rx[row]) / h[k];
        }
    }
    while n < a.max_evaluations {
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if !(det.is_finite() && det.abs() > 1e-12) {
            return Err(Error::Failed(format!(
                "--search p,class: damage and stress sd do not separate p from the roughness here (Jacobian {jac:?}); calibrate one of them"
            )));
        }
        let mut dx = [
            -(jac[1][1] * rx[0] - jac[0][1] * rx[1]) / det,
            -(-jac[1][0] * rx[0] + jac[0][0] * rx[1]) / det,
        ];
        // Bounded steps, the same shrink on both (the Newton direction is kept).
        let s = (dx[0].abs() / 0.1).max(dx[1].abs() / 1.0).max(1.0);
        dx = [dx[0] / s, dx[1] / s];
        let xn = clamp([x[0] + dx[0], x[1] + dx[1]]);
        let dx = [xn[0] - x[0], xn[1] - x[1]];
        if dx[0].abs() < a.tol_p && dx[1].abs() < a.tol_class_level {
            return Ok((norm(rx) < FIT, best.1));
        }
        let (rn, i) = r(xn)?;
        n += 1;
        if norm(rn) < best.0 {
            best = (norm(rn), i);
        }
        if norm(rn) < MATCH {
            return Ok((true, i));
        }
        // Broyden's (good) update: J += (Δr − J·Δx)·Δxᵀ / (Δx·Δx).
        let dd = dx[0] * dx[0] + dx[1] * dx[1];
        for row in 0..2 {
            let jd = jac[row][0] * dx[0] + jac[row][1] * dx[1];
            let u = (rn[row] - rx[row] - jd) / dd;
            jac[row][0] += u * dx[0];
            jac[row][1] += u * dx[1];
        }
        (x, rx) = (xn, rn);
    }
    Ok((false, best.1))
}
