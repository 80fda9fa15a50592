//! `vpg stress`: stresses and fatigue damage of one flexible component after a run, from the
//! run log's modal coordinates and the model's stress shapes (what the seed does with FEMFAT
//! after ADAMS). Writes `stress.vtu` for ParaView, `damage.png` and `summary.json`.

use std::path::{Path, PathBuf};

use clap::Args;
use offline::fatigue::{self, Material};
use offline::stress::{self, RecoveryConfig};
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, outputs_in, print_json, read_input, refuse_output_over_input,
    write_atomic, write_atomic_with,
};

#[derive(Args)]
pub struct StressArgs {
    /// The model file the run used (`vpg model build`).
    #[arg(long)]
    pub model: PathBuf,
    /// The run log with modal coordinates (`vpg rig run --log`).
    #[arg(long)]
    pub log: PathBuf,
    /// The flexible component to evaluate (e.g. `lca_FL`; matched without regard to case); see `vpg model info`.
    #[arg(long)]
    pub component: String,
    /// Output folder (created if missing): stress.vtu, damage.png, summary.json.
    #[arg(short = 'o', long = "output", value_name = "DIR")]
    pub output: PathBuf,
    /// Fatigue material as TOML (keys of `offline::fatigue::Material`); default: the LCA
    /// steel (S420MC class, FKM values; see the README).
    #[arg(long, value_name = "TOML")]
    pub material: Option<PathBuf>,
    /// Largest angle between sampled critical planes (degrees, at most 10 recommended).
    #[arg(long, default_value_t = 10.0)]
    pub plane_step_deg: f64,
    /// Number of hot spots to list.
    #[arg(long, default_value_t = 10)]
    pub hot_spots: usize,
    /// Also run the quasi-static comparison (each mode without its inertia) and report the
    /// vibration share of the damage.
    #[arg(long)]
    pub quasi_static: bool,
    /// Nodes per parallel task (memory: 48·nodes·samples bytes per worker tile).
    #[arg(long, default_value_t = 32)]
    pub block_nodes: usize,
    /// Time samples per stress tile.
    #[arg(long, default_value_t = 1024)]
    pub block_samples: usize,
}

fn input_err(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Input(format!("{}: {e}", path.display()))
}

/// A refused model/log pair as an input error naming the file at fault.
pub fn history_err(model: &Path, log: &Path, e: stress::history::HistoryError) -> CliError {
    use stress::history::HistoryError as H;
    match e {
        H::Model(m) => input_err(model, m),
        H::Log(m) => input_err(log, m),
        H::NotOfModel(m) => CliError::Input(format!(
            "{}: does not belong to {}: {m}",
            log.display(),
            model.display()
        )),
    }
}

/// The files `vpg stress` writes into its output folder.
pub const OUTPUT_FILES: [&str; 3] = ["stress.vtu", "damage.png", "summary.json"];

pub fn run(a: StressArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if !(a.plane_step_deg > 0.0 && a.plane_step_deg <= 90.0) {
        return Err(CliError::Usage(format!(
            "--plane-step-deg {}: expected an angle in (0, 90]",
            a.plane_step_deg
        )));
    }
    if a.block_nodes == 0 || a.block_samples == 0 {
        return Err(CliError::Usage(
            "--block-nodes and --block-samples must be at least 1".into(),
        ));
    }
    let mut inputs: Vec<NamedPath> = vec![("--model", &a.model), ("--log", &a.log)];
    inputs.extend(a.material.as_deref().map(|p| ("--material", p)));
    let outputs = outputs_in(&a.output, &OUTPUT_FILES);
    let outputs: Vec<NamedPath> = outputs.iter().map(|p| ("-o", p.as_path())).collect();
    refuse_output_over_input(&inputs, &outputs)?;
    let material = match &a.material {
        None => Material::lca_steel(),
        Some(p) => {
            let text =
                String::from_utf8(read_input(p)?).map_err(|_| input_err(p, "not UTF-8 text"))?;
            Material::from_toml(&text).map_err(|e| input_err(p, e))?
        }
    };
    let model_bytes = read_input(&a.model)?;
    let model = rt_core::model::Model::decode(&model_bytes).map_err(|e| input_err(&a.model, e))?;
    let model_crc32 = rt_core::model::file_crc32(&model_bytes)
        .ok_or_else(|| input_err(&a.model, "no model file header"))?;
    let log = rt_core::log::parse(&read_input(&a.log)?).map_err(|e| input_err(&a.log, e))?;
    let whole = crate::cmd::log::completeness(&a.log, &log);

    let ch = stress::history::component_history(&model, model_crc32, &log, &a.component)
        .map_err(|e| history_err(&a.model, &a.log, e))?;
    let (comp, shapes, history, points) = (ch.component, &ch.shapes, &ch.history, &ch.points);
    let candidates = ch.candidates();

    // Fatigue runs at the surface nodes, on both surfaces of a shell node (`ch.recover`).
    let cfg = RecoveryConfig {
        block_nodes: a.block_nodes,
        block_samples: a.block_samples,
        plane_step_deg: a.plane_step_deg,
        material: material.clone(),
        fatigue_nodes: None,
    };
    let n_nodes = shapes.n_nodes;
    let per_pass = n_nodes + ch.shell_nodes();
    let bar = progress_bar(g, per_pass * if a.quasi_static { 2 } else { 1 });
    let t0 = std::time::Instant::now();
    let tick = |offset: usize| {
        let bar = bar.clone();
        move |d: usize| {
            if let Some(b) = &bar {
                b.set_position((offset + d) as u64);
            }
        }
    };
    let dynamic = ch
        .recover(history, 0..n_nodes, &cfg, &tick(0))
        .map_err(|e| CliError::Input(e.to_string()))?;
    let qs = if a.quasi_static {
        let qh = history
            .quasi_static(&comp.frequencies_hz, 0.5)
            .map_err(|e| input_err(&a.model, e))?;
        Some(
            ch.recover(&qh, 0..n_nodes, &cfg, &tick(per_pass))
                .map_err(|e| CliError::Input(e.to_string()))?
                .recovery,
        )
    } else {
        None
    };
    let (rec, node_surface) = (&dynamic.recovery, &dynamic.surface);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let elapsed_s = t0.elapsed().as_secs_f64();

    let hot = rec.hot_spots(&candidates, a.hot_spots);
    let max_vm = rec.max_von_mises_pa();
    let max_damage = rec.max_damage();
    let duration_s = history.n_samples() as f64 * history.dt_s;

    std::fs::create_dir_all(&a.output)
        .map_err(|e| input_err(&a.output, format!("cannot create: {e}")))?;
    let nf = stress::NodeFields::new(rec, qs.as_ref(), &candidates).with_surfaces(node_surface);
    let fields = nf.point_fields();
    let (damage, vm) = (&nf.damage, &nf.max_von_mises_pa);
    let cells = offline::report::vtu::Cells {
        hex8: &comp.mesh.hex8,
        line2: &comp.mesh.beam2,
        tri3: &comp.mesh.tri3,
    };
    write_atomic_with(&a.output.join("stress.vtu"), |w| {
        offline::report::vtu::write_vtu(w, points, cells, &fields)
    })?;
    let title = format!(
        "{}: fatigue damage, {:.1} s event ({} nodes)",
        comp.name,
        duration_s,
        points.len()
    );
    let caption = damage_caption(&material, &a.log, duration_s, hot.len());
    offline::report::damage::draw_damage_png(
        &a.output.join("damage.png"),
        &title,
        &caption,
        points,
        cells,
        damage,
        &hot,
    )
    .map_err(|e| CliError::Failed(e.to_string()))?;

    let hot_json: Vec<serde_json::Value> = hot
        .iter()
        .map(|&k| {
            json!({"node": k, "x_m": points[k][0], "y_m": points[k][1], "z_m": points[k][2],
                   "damage": damage[k], "von_mises_pa": vm[k],
                   "critical_plane_normal": rec.nodes[k].critical_normal,
                   "surface": node_surface[k].name()})
        })
        .collect();
    let life_max = fatigue::life_repeats(max_damage);
    let qs_json = qs.as_ref().map(|r| {
        let (d, v) = (r.max_damage(), r.max_von_mises_pa());
        json!({"max_von_mises_pa": v, "max_damage": d,
               "dynamic_over_quasi_static_damage": if d > 0.0 { json!(max_damage / d) } else { json!(null) }})
    });
    let summary = json!({
        "component": comp.name,
        "nodes": points.len(),
        "surface_nodes": candidates.len(),
        "shell_nodes": ch.shell_nodes(),
        "cells": {
            "hex8": comp.mesh.hex8.len() / 8,
            "beam2": comp.mesh.beam2.len() / 2,
            "tri3": comp.mesh.tri3.len() / 3,
        },
        "modes": comp.modes,
        "samples": history.n_samples(),
        "duration_s": duration_s,
        "max_von_mises_pa": max_vm,
        "max_damage": max_damage,
        "life_repeats": if life_max.is_finite() { json!(life_max) } else { json!(null) },
        "hot_spots": hot_json,
        "planes": rec.planes,
        "material": material.name,
        "quasi_static": qs_json,
        "memory": {"workers": rec.memory.workers, "working_bytes": rec.memory.working_bytes(),
                   "input_bytes": rec.memory.input_bytes},
        "elapsed_s": elapsed_s,
        "files": {"vtu": a.output.join("stress.vtu"), "png": a.output.join("damage.png")},
        "log": crate::cmd::log::with_completeness(json!({"path": a.log}), &whole),
        "complete": whole["complete"],
        "cycles_lost": whole["cycles_lost"],
    });
    let text =
        serde_json::to_string_pretty(&summary).map_err(|e| CliError::Failed(e.to_string()))?;
    write_atomic(&a.output.join("summary.json"), text.as_bytes())?;
    if g.json {
        print_json(&summary);
    } else {
        println!(
            "{}: {} nodes, {} modes, {:.2} s of log ({} samples) in {:.2} s",
            comp.name,
            points.len(),
            comp.modes,
            duration_s,
            history.n_samples(),
            elapsed_s
        );
        println!(
            "max von Mises {:.1} MPa, max damage {:.3e} ({} repeats to failure)",
            max_vm / 1e6,
            max_damage,
            if life_max.is_finite() {
                format!("{life_max:.3e}")
            } else {
                "infinite".into()
            }
        );
        for (rank, &k) in hot.iter().enumerate().take(5) {
            println!(
                "  hot spot {}: node {k}{} at ({:.4}, {:.4}, {:.4}) m, damage {:.3e}, von Mises {:.1} MPa",
                rank + 1,
                node_surface[k]
                    .name()
                    .map(|n| format!(" ({n} surface)"))
                    .unwrap_or_default(),
                points[k][0],
                points[k][1],
                points[k][2],
                damage[k],
                vm[k] / 1e6
            );
        }
        println!("wrote {}", a.output.display());
    }
    Ok(())
}

fn progress_bar(g: &GlobalArgs, total: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if g.quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(total as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("stress {bar:40} {pos}/{len} nodes {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(b)
}

/// The damage picture's caption: what the colours were computed with (material, S-N curve,
/// mean-stress correction) and from which event, so the picture can be read on its own.
fn damage_caption(material: &Material, log: &Path, duration_s: f64, hot: usize) -> Vec<String> {
    use offline::fatigue::MeanStressCorrection as Msc;
    let sn = &material.sn;
    let knee = match (sn.knee_cycles, sn.slope_after_knee) {
        (Some(k), Some(m2)) => format!(", slope {m2} after the knee at {k:.0e} cycles"),
        (Some(k), None) => format!(", endurance limit at {k:.0e} cycles"),
        _ => String::new(),
    };
    let mean = match material.mean_stress {
        Msc::None => "none".to_string(),
        Msc::Goodman { ultimate_pa } => format!("Goodman, Rm = {:.0} MPa", ultimate_pa / 1e6),
        Msc::Fkm { sensitivity_m } => format!("FKM, M = {sensitivity_m:.3}"),
    };
    vec![
        format!(
            "Material: {}. S-N: Basquin slope {}, {:.0e} cycles at a range of {:.0} MPa{knee}; mean stress: {mean}.",
            material.name,
            sn.slope_m,
            sn.ref_cycles,
            sn.ref_range_pa / 1e6
        ),
        format!(
            "Event: {} ({duration_s:.1} s). Damage: critical-plane rainflow, Palmgren-Miner, one pass of the event; \
             numbered: the {hot} most damaged surface nodes.",
            log.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
    ]
}
