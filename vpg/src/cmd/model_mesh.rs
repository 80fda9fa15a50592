//! `vpg model mesh FILE [--fix NSET] --modes N`: read a user's mesh (Nastran bulk data,
//! Abaqus input or Gmsh .msh), check it (unknown cards, missing properties, empty sets and inverted or
//! flat elements are refused, exit 2, naming file, line and card), and report its element
//! counts, mass and lowest modes, so that a mesh is known to be sound before it becomes a
//! component of a car.

use std::path::PathBuf;

use clap::Args;
use offline::mesh_io;
use serde_json::json;

use crate::cli::{CliError, GlobalArgs, print_json};

#[derive(Args)]
pub struct MeshArgs {
    /// Mesh file: Nastran bulk data (`.bdf`, `.dat`, `.nas`), Abaqus input (`.inp`) or
    /// Gmsh MSH 4.1 (`.msh`, steel); other names are sniffed from the content. Units must
    /// be SI (m, kg, Pa).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Node set held fixed (all components): an Abaqus NSET name, a Gmsh physical group,
    /// or a Nastran SET1/SET3 or case-control SET id. The file's own SPC1/SPC/GRID PS and *BOUNDARY always apply.
    #[arg(long, value_name = "NSET")]
    pub fix: Option<String>,
    /// Shell thickness (mm) of a Gmsh surface mesh, which holds none (Nastran and Abaqus
    /// shells carry theirs in PSHELL / *SHELL SECTION).
    #[arg(long, value_name = "MM")]
    pub thickness_mm: Option<f64>,
    /// Number of modes to compute (lowest first; a free part's 6 rigid modes included).
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub modes: usize,
}

pub fn run(a: MeshArgs, g: &GlobalArgs) -> Result<(), CliError> {
    if a.modes == 0 {
        return Err(CliError::Usage("--modes must be at least 1".into()));
    }
    let input = |e: mesh_io::MeshIoError| CliError::Input(e.to_string());
    if let Some(t) = a.thickness_mm
        && !(t.is_finite() && t > 0.0)
    {
        return Err(CliError::Input(format!(
            "--thickness-mm {t}: expected a thickness > 0"
        )));
    }
    let msh = mesh_io::gmsh::GmshOptions {
        shell_thickness_m: a.thickness_mm.map(|t| t * 1e-3),
        ..Default::default()
    };
    let model = mesh_io::read_with(&a.file, &msh).map_err(input)?;
    let fe = model.to_fe().map_err(input)?;
    // Abaqus names are case-insensitive (kept upper-case); Nastran set ids are numbers.
    let fix = a.fix.as_ref().map(|s| {
        if fe.node_sets.contains_key(s) {
            s.clone()
        } else {
            s.to_ascii_uppercase()
        }
    });
    let (_, modes) = mesh_io::modes(&fe, fix.as_deref(), a.modes).map_err(input)?;
    // Rigid modes: frequencies far below the first elastic one (the shift is −10 rad²/s²,
    // so round-off puts them well under 1e-3 Hz for any real part).
    let rigid = modes.frequencies_hz.iter().filter(|&&f| f < 1e-2).count();
    let n_elements: usize = fe.element_counts.values().sum();
    if g.json {
        let ignored: Vec<serde_json::Value> = model
            .ignored
            .iter()
            .map(|(f, l, c)| json!({"file": f, "line": l, "card": c}))
            .collect();
        print_json(&json!({
            "file": a.file.display().to_string(),
            "nodes": fe.mesh.nodes_m.len(),
            "elements": fe.element_counts,
            "dof": modes.n_dof,
            "fixed_dof": modes.fixed_dof,
            "fix": fix,
            "node_sets": fe.node_sets.iter().map(|(k, v)| (k.clone(), v.len())).collect::<std::collections::BTreeMap<_, _>>(),
            "rbe2": fe.mesh.spiders.len(),
            "point_masses": fe.mesh.point_masses.len() + fe.mesh.rbe3_masses.len(),
            "mass_kg": modes.mass_kg,
            "frequencies_hz": modes.frequencies_hz,
            "rigid_modes": rigid,
            "warnings": fe.warnings,
            "ignored": ignored,
        }));
    } else {
        println!(
            "{}: {} nodes, {} elements ({})",
            a.file.display(),
            fe.mesh.nodes_m.len(),
            n_elements,
            fe.element_counts
                .iter()
                .map(|(k, v)| format!("{v} {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "mass {:.6} kg; {} DOF, {} fixed{}",
            modes.mass_kg,
            modes.n_dof,
            modes.fixed_dof,
            fix.as_deref()
                .map(|s| format!(" (node set {s} and the file's constraints)"))
                .unwrap_or_default()
        );
        println!("modes (Hz):");
        for (i, f) in modes.frequencies_hz.iter().enumerate() {
            println!("  {:3}  {:12.4}", i + 1, f);
        }
        for w in &fe.warnings {
            eprintln!("vpg: warning: {w}");
        }
        for (f, l, c) in &model.ignored {
            eprintln!("vpg: note: {f}:{l}: {c} ignored (analysis control)");
        }
    }
    Ok(())
}
