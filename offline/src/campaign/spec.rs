//! The campaign file (`campaign.toml`) and its expansion into jobs.
//!
//! A durability schedule is events (a road, a speed or speed profile, a repeat count) driven
//! by vehicle variants on tire models; a job is one (variant, event, speed, tire) run with
//! its stress and damage. Each job's id is a hash of everything that decides its result (the
//! bytes of its input files and the vpg version included, not the repeat count or the
//! event's name), so an unchanged job is found done and never redone, and a changed input
//! makes a new job. Paths in the file are relative to the file's folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::Error;

/// The file as written.
#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    pub name: String,
    #[serde(default)]
    pub vehicle: VehicleSpec,
    #[serde(rename = "event")]
    pub events: Vec<EventSpec>,
    pub fatigue: FatigueSpec,
    /// Rig configuration (RIG.toml); default: the embedded 4-poster road rig.
    #[serde(default)]
    pub rig: Option<String>,
}

/// The vehicle: a model file, or a vehicle config (default: the embedded default car) with
/// variants whose `overrides` are merged over the config's TOML.
#[derive(Deserialize, Debug, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    pub model: Option<String>,
    pub config: Option<String>,
    #[serde(default, rename = "variant")]
    pub variants: Vec<VariantSpec>,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct VariantSpec {
    pub name: String,
    #[serde(default)]
    pub overrides: toml::Table,
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct EventSpec {
    pub name: String,
    /// Times the event is driven per schedule repeat (per speed).
    pub repeats: f64,
    pub road: RoadSpec,
    /// Constant speeds (km/h), one job each.
    #[serde(default)]
    pub speeds_kmh: Vec<f64>,
    /// A speed profile (CSV `t_s,v_mps`) instead of constant speeds.
    #[serde(default)]
    pub speed_profile: Option<String>,
    pub duration_s: f64,
    /// Tire models (`point`, `ring`, `flex`), one job each; default `ring`.
    #[serde(default = "default_tires")]
    pub tires: Vec<String>,
    #[serde(default)]
    pub start_m: f64,
}

fn default_tires() -> Vec<String> {
    vec!["ring".into()]
}

/// A road file, or a generated road.
#[derive(Deserialize, Serialize, Debug, Clone, PartialEq)]
#[serde(untagged)]
pub enum RoadSpec {
    File(String),
    Generate(GenerateSpec),
}

/// Generator parameters (the `vpg road generate` models a durability schedule uses). Unset
/// values are the thesis defaults.
#[derive(Deserialize, Serialize, Debug, Clone, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GenerateSpec {
    /// `hybrid`, `iso`, `pothole`, `curb` or `bump`.
    pub generate: String,
    #[serde(default)]
    pub class: Option<String>,
    /// The roughness as a continuous class level (A = 0, B = 1, ... H = 7): the spectrum's
    /// level `C = 1e-6·4^level` m³ at Ω0 = 1 rad/m (Table 4.2 at whole levels), for roads
    /// between the ISO classes (what `vpg road calibrate --search class` tunes). Overrides
    /// `class`. Left out of the serialized spec when unset, so the ids of roads that do not
    /// use it are unchanged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class_level: Option<f64>,
    /// Hybrid irregularity p (Gaussian share); default 0.6 (Table 4.1).
    #[serde(default)]
    pub p: Option<f64>,
    /// Excess kurtosis of the hybrid road's Laplace part; default 3.1.
    #[serde(default)]
    pub kurtosis: Option<f64>,
    pub length_m: f64,
    #[serde(default = "default_dx")]
    pub dx_m: f64,
    #[serde(default = "default_width")]
    pub width_m: f64,
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default)]
    pub position_m: Option<f64>,
    #[serde(default)]
    pub depth_m: Option<f64>,
    #[serde(default)]
    pub height_m: Option<f64>,
    #[serde(default)]
    pub obstacle_length_m: Option<f64>,
}

fn default_dx() -> f64 {
    0.02
}
fn default_width() -> f64 {
    3.0
}
fn default_seed() -> u64 {
    1
}

#[derive(Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct FatigueSpec {
    pub components: Vec<String>,
    /// Material TOML (keys of `offline::fatigue::Material`); default: the LCA steel.
    #[serde(default)]
    pub material: Option<String>,
    #[serde(default = "default_plane_step")]
    pub plane_step_deg: f64,
    #[serde(default = "default_hot_spots")]
    pub hot_spots: usize,
    /// Node-range shards per job (each a task of its own: an array index on Slurm).
    #[serde(default = "default_shards")]
    pub shards: usize,
    /// Nodes per parallel stress task (shard boundaries are multiples of it).
    #[serde(default = "default_block_nodes")]
    pub block_nodes: usize,
}

fn default_plane_step() -> f64 {
    10.0
}
fn default_hot_spots() -> usize {
    10
}
fn default_shards() -> usize {
    1
}
fn default_block_nodes() -> usize {
    32
}

/// The vehicle of one variant, resolved.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct VariantPlan {
    pub name: String,
    /// Hash of the model's inputs: the model file is `models/<hash>.vpgm` in the campaign
    /// folder.
    pub hash: String,
    /// `model`: a model file as given; `config`: a config (merged TOML text) to build.
    pub source: VehicleSource,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum VehicleSource {
    Model { path: PathBuf },
    Config { name: String, toml: String },
}

/// One job: a variant driving one event at one speed on one tire.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Job {
    pub index: usize,
    pub id: String,
    pub variant: String,
    pub event: String,
    /// Constant speed (km/h), or the profile's first point's speed for the log header.
    pub speed_kmh: f64,
    pub speed_profile: Option<PathBuf>,
    pub tire: String,
    pub repeats: f64,
    pub duration_s: f64,
    pub start_m: f64,
    pub road: RoadPlan,
}

#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RoadPlan {
    File { path: PathBuf },
    Generate { spec: GenerateSpec },
}

/// The expanded campaign: what `plan` prints and `run`/`submit` store as `plan.json`.
#[derive(Serialize, Deserialize, Debug, Clone, PartialEq)]
pub struct Plan {
    pub campaign: String,
    pub vpg_version: String,
    /// The campaign file (absolute), for the tasks that Slurm or Kubernetes start.
    pub file: PathBuf,
    pub variants: Vec<VariantPlan>,
    pub jobs: Vec<Job>,
    pub components: Vec<String>,
    pub material: Option<PathBuf>,
    pub plane_step_deg: f64,
    pub hot_spots: usize,
    pub shards: usize,
    pub block_nodes: usize,
    pub rig: Option<PathBuf>,
    /// Recover only this node of each component (road calibration at a node): the job's
    /// result then holds that node alone.
    #[serde(default)]
    pub only_node: Option<usize>,
}

impl Plan {
    /// Tasks: every job's shards, job-major (array index = job × shards + shard).
    pub fn n_tasks(&self) -> usize {
        self.jobs.len() * self.shards
    }

    /// The job and shard of task `index`.
    pub fn task(&self, index: usize) -> Option<(&Job, usize)> {
        (index < self.n_tasks()).then(|| (&self.jobs[index / self.shards], index % self.shards))
    }

    /// The folder name of a task: the job id, with the shard when the job is sharded.
    pub fn task_name(&self, job: &Job, shard: usize) -> String {
        if self.shards == 1 {
            job.id.clone()
        } else {
            format!("{}-s{}of{}", job.id, shard + 1, self.shards)
        }
    }

    pub fn variant(&self, name: &str) -> Option<&VariantPlan> {
        self.variants.iter().find(|v| v.name == name)
    }
}

/// FNV-1a, 64 bit, over a canonical byte stream: fixed and the same on every machine (ids
/// name folders that a cluster's nodes share).
pub struct Hasher(u64);

impl Default for Hasher {
    fn default() -> Self {
        Self::new()
    }
}

impl Hasher {
    pub fn new() -> Self {
        Hasher(0xcbf2_9ce4_8422_2325)
    }
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        // Length first: ("ab","c") and ("a","bc") differ.
        for x in (b.len() as u64).to_le_bytes().iter().chain(b) {
            self.0 ^= *x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.bytes(s.as_bytes())
    }
    /// A file's content, or that it is missing (the job then fails alone, naming it).
    pub fn file(&mut self, p: &Path) -> &mut Self {
        match std::fs::read(p) {
            Ok(b) => self.str("file").bytes(&b),
            Err(e) => self.str("unreadable").str(&e.kind().to_string()),
        }
    }
    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

fn usage(file: &Path, msg: impl std::fmt::Display) -> Error {
    Error::Input(format!("{}: {msg}", file.display()))
}

const TIRES: [&str; 3] = ["point", "ring", "flex"];
const GENERATORS: [&str; 5] = ["hybrid", "iso", "pothole", "curb", "bump"];

/// Reads and expands a campaign file.
pub fn plan(path: &Path) -> Result<Plan, Error> {
    let bytes = super::read_input(path)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        usage(
            path,
            format!(
                "not UTF-8 text (byte offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    let f: CampaignFile =
        toml::from_str(&text).map_err(|e| usage(path, e.to_string().trim_end()))?;
    let file = std::path::absolute(path).map_err(|e| usage(path, e))?;
    let base = file.parent().unwrap_or(Path::new("/")).to_path_buf();
    let rel = |p: &str| base.join(p);
    let version = env!("CARGO_PKG_VERSION");

    if f.events.is_empty() {
        return Err(usage(path, "no [[event]]: a campaign needs at least one"));
    }
    let fat = &f.fatigue;
    if fat.components.is_empty() {
        return Err(usage(
            path,
            "fatigue.components: name at least one component",
        ));
    }
    if !(fat.plane_step_deg > 0.0 && fat.plane_step_deg <= 90.0) {
        return Err(usage(
            path,
            format!(
                "fatigue.plane_step_deg = {}: expected (0, 90]",
                fat.plane_step_deg
            ),
        ));
    }
    if !(1..=1024).contains(&fat.shards) || fat.block_nodes == 0 || fat.hot_spots == 0 {
        return Err(usage(
            path,
            "fatigue: shards 1..=1024, block_nodes >= 1 and hot_spots >= 1 expected",
        ));
    }
    let material = fat.material.as_deref().map(rel);
    let rig = f.rig.as_deref().map(rel);

    // Variants: each a model (file, or a config with overrides to build).
    let v = &f.vehicle;
    if v.model.is_some() && v.config.is_some() {
        return Err(usage(path, "vehicle: give `model` or `config`, not both"));
    }
    let variants_in: Vec<VariantSpec> = if v.variants.is_empty() {
        vec![VariantSpec {
            name: "base".into(),
            overrides: toml::Table::new(),
        }]
    } else {
        v.variants.clone()
    };
    let mut variants = Vec::new();
    for var in &variants_in {
        if variants.iter().any(|x: &VariantPlan| x.name == var.name) {
            return Err(usage(
                path,
                format!("vehicle.variant {:?}: named twice", var.name),
            ));
        }
        let mut h = Hasher::new();
        h.str(version).str(&var.name);
        let source = match &v.model {
            Some(m) => {
                if !var.overrides.is_empty() {
                    return Err(usage(
                        path,
                        format!(
                            "vehicle.variant {:?}: overrides need a vehicle `config` (a model file cannot be changed)",
                            var.name
                        ),
                    ));
                }
                let p = rel(m);
                h.str("model").file(&p);
                VehicleSource::Model { path: p }
            }
            None => {
                let (name, base_text) = match &v.config {
                    Some(c) => {
                        let p = rel(c);
                        let t = std::fs::read_to_string(&p).map_err(|e| {
                            usage(path, format!("vehicle.config {}: {e}", p.display()))
                        })?;
                        (p.display().to_string(), t)
                    }
                    None => (
                        "embedded default vehicle".to_string(),
                        crate::vehicle::config::DEFAULT_TOML.to_string(),
                    ),
                };
                let mut table: toml::Table = toml::from_str(&base_text)
                    .map_err(|e| usage(path, format!("vehicle config {name}: {e}")))?;
                merge(&mut table, &var.overrides);
                let merged = toml::to_string(&table).map_err(|e| usage(path, e))?;
                let label = format!("{name} + variant {}", var.name);
                // Refused here, at plan time: a variant whose overrides break the config.
                crate::vehicle::config::VehicleConfig::from_toml(&merged, &label)
                    .map_err(|e| usage(path, format!("vehicle.variant {:?}: {e}", var.name)))?;
                h.str("config").str(&merged);
                VehicleSource::Config {
                    name: label,
                    toml: merged,
                }
            }
        };
        variants.push(VariantPlan {
            name: var.name.clone(),
            hash: h.hex(),
            source,
        });
    }

    // What every job shares: fatigue settings, material and rig bytes.
    let mut common = Hasher::new();
    common.str(version);
    for c in &fat.components {
        common.str(c);
    }
    common
        .str(&fat.plane_step_deg.to_bits().to_string())
        .str(&fat.block_nodes.to_string())
        .str(&fat.shards.to_string())
        // The shards' node sets: blocks dealt round-robin (a folder of contiguous-range
        // shards from before has other ids, so its tasks are run again, never mixed).
        .str("shards: interleaved blocks");
    match &material {
        Some(p) => common.str("material").file(p),
        None => common.str("default material"),
    };
    match &rig {
        Some(p) => common.str("rig").file(p),
        None => common.str("default rig"),
    };

    let mut jobs = Vec::new();
    for (ei, e) in f.events.iter().enumerate() {
        let at = |what: &str| format!("event {:?} (#{}): {what}", e.name, ei + 1);
        if !(e.repeats.is_finite() && e.repeats >= 0.0) {
            return Err(usage(
                path,
                at(&format!("repeats = {}: expected >= 0", e.repeats)),
            ));
        }
        if !(e.duration_s.is_finite() && e.duration_s > 0.0 && e.duration_s <= 86_400.0) {
            return Err(usage(
                path,
                at(&format!(
                    "duration_s = {}: expected (0, 86400]",
                    e.duration_s
                )),
            ));
        }
        if !e.start_m.is_finite() {
            return Err(usage(path, at("start_m must be finite")));
        }
        if e.speed_profile.is_some() != e.speeds_kmh.is_empty() {
            return Err(usage(
                path,
                at("give either speeds_kmh (a list) or speed_profile (a CSV file)"),
            ));
        }
        for s in &e.speeds_kmh {
            if !(s.is_finite() && (0.0..=400.0).contains(s)) {
                return Err(usage(path, at(&format!("speed {s} km/h: expected 0..400"))));
            }
        }
        if e.tires.is_empty() {
            return Err(usage(path, at("tires: name at least one")));
        }
        for t in &e.tires {
            if !TIRES.contains(&t.as_str()) {
                return Err(usage(
                    path,
                    at(&format!("tire {t:?}: expected one of {}", TIRES.join(", "))),
                ));
            }
        }
        let road = match &e.road {
            RoadSpec::File(p) => RoadPlan::File { path: rel(p) },
            RoadSpec::Generate(g) => {
                check_generate(g).map_err(|m| usage(path, at(&format!("road: {m}"))))?;
                RoadPlan::Generate { spec: g.clone() }
            }
        };
        let profile = e.speed_profile.as_deref().map(rel);
        let speeds: Vec<f64> = if e.speeds_kmh.is_empty() {
            vec![0.0]
        } else {
            e.speeds_kmh.clone()
        };
        for var in &variants {
            for &speed in &speeds {
                for tire in &e.tires {
                    let mut h = Hasher::new();
                    h.str(&common.hex()).str(&var.hash);
                    match &road {
                        RoadPlan::File { path } => h.str("road file").file(path),
                        RoadPlan::Generate { spec } => h
                            .str("road generated")
                            .str(&serde_json::to_string(spec).unwrap_or_default()),
                    };
                    match &profile {
                        Some(p) => h.str("profile").file(p),
                        None => h.str(&speed.to_bits().to_string()),
                    };
                    h.str(tire)
                        .str(&e.duration_s.to_bits().to_string())
                        .str(&e.start_m.to_bits().to_string());
                    jobs.push(Job {
                        index: jobs.len(),
                        id: h.hex(),
                        variant: var.name.clone(),
                        event: e.name.clone(),
                        speed_kmh: speed,
                        speed_profile: profile.clone(),
                        tire: tire.clone(),
                        repeats: e.repeats,
                        duration_s: e.duration_s,
                        start_m: e.start_m,
                        road: road.clone(),
                    });
                }
            }
        }
    }
    Ok(Plan {
        campaign: f.name.clone(),
        vpg_version: version.into(),
        file,
        variants,
        jobs,
        components: fat.components.clone(),
        material,
        plane_step_deg: fat.plane_step_deg,
        hot_spots: fat.hot_spots,
        shards: fat.shards,
        block_nodes: fat.block_nodes,
        rig,
        only_node: None,
    })
}

/// Merges `over` into `base`: tables recursively, any other value replaced.
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn check_generate(g: &GenerateSpec) -> Result<(), String> {
    if !GENERATORS.contains(&g.generate.as_str()) {
        return Err(format!(
            "generate = {:?}: expected one of {}",
            g.generate,
            GENERATORS.join(", ")
        ));
    }
    if let Some(c) = &g.class
        && profiles::spectrum::IsoClass::parse(c).is_none()
    {
        return Err(format!("class = {c:?}: expected A..H"));
    }
    if let Some(l) = g.class_level
        && !(l.is_finite() && (CLASS_LEVEL_MIN..=CLASS_LEVEL_MAX).contains(&l))
    {
        return Err(format!(
            "class_level = {l}: expected {CLASS_LEVEL_MIN}..={CLASS_LEVEL_MAX} (A = 0 ... H = 7)"
        ));
    }
    if let Some(p) = g.p
        && !(p.is_finite() && p > 0.0 && p <= 1.0)
    {
        return Err(format!("p = {p}: expected (0, 1]"));
    }
    for (name, v) in [
        ("length_m", Some(g.length_m)),
        ("dx_m", Some(g.dx_m)),
        ("width_m", Some(g.width_m)),
        ("kurtosis", g.kurtosis),
        ("depth_m", g.depth_m),
        ("height_m", g.height_m),
        ("obstacle_length_m", g.obstacle_length_m),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(format!("{name} = {v}: expected a finite number > 0"));
        }
    }
    if let Some(v) = g.position_m
        && !v.is_finite()
    {
        return Err(format!("position_m = {v}: expected a finite number"));
    }
    Ok(())
}

/// The continuous class levels a road may have: A (0) to H (7).
pub const CLASS_LEVEL_MIN: f64 = 0.0;
pub const CLASS_LEVEL_MAX: f64 = 7.0;

/// The class level of a generator spec: `class_level`, else the class's index (C = 2 when
/// unset, the generators' default class).
pub fn class_level(g: &GenerateSpec) -> f64 {
    g.class_level.unwrap_or_else(|| {
        g.class
            .as_deref()
            .and_then(profiles::spectrum::IsoClass::parse)
            .unwrap_or(profiles::spectrum::IsoClass::C)
            .index() as f64
    })
}

/// The road model of a generator spec, with the road's grid.
pub fn road_model(g: &GenerateSpec) -> (profiles::generate::Model, profiles::generate::Grid) {
    use profiles::generate::Model;
    use profiles::obstacle::Obstacle;
    use profiles::rough::{Excitation, RoughRoad};
    use profiles::spectrum::IsoClass;
    let class = g
        .class
        .as_deref()
        .and_then(IsoClass::parse)
        .unwrap_or(IsoClass::C);
    // A continuous level scales the class's spectrum by 4^(level − index): at a whole level
    // it is that class's Table 4.2 value exactly.
    let scale = g
        .class_level
        .map(|l| libm::pow(4.0, l - class.index() as f64))
        .unwrap_or(1.0);
    let hybrid = |mut r: RoughRoad| {
        r.spectrum = r.spectrum.scaled(scale);
        r.excitation = Excitation::Hybrid {
            excess_kurtosis: g
                .kurtosis
                .unwrap_or(profiles::rough::THESIS_EXCESS_KURTOSIS),
            p: g.p.unwrap_or(profiles::rough::THESIS_P),
        };
        r
    };
    let pos = g.position_m.unwrap_or(10.0);
    let model = match g.generate.as_str() {
        "iso" => Model::Rough({
            let mut r = RoughRoad::iso(class);
            r.spectrum = r.spectrum.scaled(scale);
            r
        }),
        "pothole" => Model::Obstacle(match Obstacle::POTHOLE {
            Obstacle::Pothole {
                length_m,
                depth_m,
                count,
                spacing_m,
                ..
            } => Obstacle::Pothole {
                position_m: pos,
                length_m: g.obstacle_length_m.unwrap_or(length_m),
                depth_m: g.depth_m.unwrap_or(depth_m),
                count,
                spacing_m,
            },
            o => o,
        }),
        "curb" => Model::Obstacle(Obstacle::Curb {
            position_m: pos,
            height_m: g.height_m.unwrap_or(0.09),
            length_m: g.obstacle_length_m,
        }),
        "bump" => Model::Obstacle(match Obstacle::BUMP {
            Obstacle::Bump {
                height_m,
                top_length_m,
                ramp_length_m,
                ..
            } => Obstacle::Bump {
                position_m: pos,
                height_m: g.height_m.unwrap_or(height_m),
                top_length_m: g.obstacle_length_m.unwrap_or(top_length_m),
                ramp_length_m,
            },
            o => o,
        }),
        _ => Model::Rough(hybrid(RoughRoad::hybrid_thesis(class))),
    };
    let grid = profiles::generate::Grid {
        length_m: g.length_m,
        width_m: g.width_m,
        dx_m: g.dx_m,
        dv_m: 0.1f64.min(g.width_m),
    };
    (model, grid)
}

#[cfg(test)]
mod tests {
    use super::Hasher;

    #[test]
    fn hash_is_fnv1a_with_lengths_and_stable() {
        // FNV-1a 64 of the empty input is its offset basis; ids name shared folders, so the
        // function must never change silently.
        assert_eq!(Hasher::new().hex(), "cbf29ce484222325");
        let ab_c = Hasher::new().str("ab").str("c").hex();
        let a_bc = Hasher::new().str("a").str("bc").hex();
        assert_ne!(ab_c, a_bc, "lengths separate the fields");
        assert_eq!(ab_c, Hasher::new().str("ab").str("c").hex());
    }
}
