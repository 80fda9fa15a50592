//! `vpg model reduce`: Craig-Bampton reduction of a user's component (K and M from Matrix
//! Market or Nastran OP4, a boundary DOF list) to the boundary DOFs plus N fixed-interface
//! modes, then orthogonalization (seed eqs. 2.11–2.18). Writes the reduced pair and the
//! orthogonalization basis; prints fixed-interface and orthogonal frequencies.

use std::path::{Path, PathBuf};

use clap::Args;
use offline::cb::{self, CbError};
use offline::eigen::lanczos::LanczosOptions;
use offline::fe::sparse::Csc;
use offline::matrix_io::{self, CscMatrix, op4};
use serde_json::json;

use crate::cli::{
    CliError, GlobalArgs, NamedPath, outputs_in, print_json, refuse_output_over_input,
    write_atomic_with,
};

#[derive(Args)]
pub struct ReduceArgs {
    /// Stiffness matrix K (`.mtx` Matrix Market or `.op4` Nastran OP4, ASCII or binary).
    #[arg(long, value_name = "K")]
    pub stiffness: PathBuf,
    /// Mass matrix M (same formats; may be the same OP4 file as K with `--m-name`).
    #[arg(long, value_name = "M")]
    pub mass: PathBuf,
    /// Text file of 0-based boundary (interface) DOF indices.
    #[arg(long, value_name = "DOFS")]
    pub boundary: PathBuf,
    /// Number of fixed-interface normal modes to keep.
    #[arg(long, value_name = "N")]
    pub modes: usize,
    /// Output: `.op4` (ASCII OP4 with matrices KCB, MCB, TORTH) or `.json` (the same
    /// matrices as row arrays plus the frequencies).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: PathBuf,
    /// Name of K in a multi-matrix OP4 file.
    #[arg(long, value_name = "NAME")]
    pub k_name: Option<String>,
    /// Name of M in a multi-matrix OP4 file.
    #[arg(long, value_name = "NAME")]
    pub m_name: Option<String>,
    /// Also write `mcb.mtx` and `kcb.mtx` (Matrix Market) into this directory.
    #[arg(long, value_name = "DIR")]
    pub export_mtx: Option<PathBuf>,
    /// Seed of the eigen-solver's start block (results agree to solver tolerance for any
    /// seed; the same seed gives the same bytes).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

fn read(path: &Path, name: Option<&str>, what: &str) -> Result<CscMatrix, CliError> {
    matrix_io::read_symmetric_matrix(path, name, what).map_err(|e| CliError::Input(e.to_string()))
}

fn to_faer(m: &CscMatrix) -> Csc {
    offline::fe::sparse::from_coo(m.nrows, m.ncols, m.triplets())
}

pub fn run(a: ReduceArgs, g: &GlobalArgs) -> Result<(), CliError> {
    let inputs = [
        ("--stiffness", a.stiffness.as_path()),
        ("--mass", a.mass.as_path()),
        ("--boundary", a.boundary.as_path()),
    ];
    let mtx = a
        .export_mtx
        .as_deref()
        .map(|d| outputs_in(d, &["mcb.mtx", "kcb.mtx"]))
        .unwrap_or_default();
    let mut outputs: Vec<NamedPath> = vec![("-o", &a.output)];
    outputs.extend(mtx.iter().map(|p| ("--export-mtx", p.as_path())));
    refuse_output_over_input(&inputs, &outputs)?;
    let ext = a
        .output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext != "op4" && ext != "json" {
        return Err(CliError::Usage(format!(
            "-o {}: expected a file ending .op4 or .json",
            a.output.display()
        )));
    }
    let k = read(&a.stiffness, a.k_name.as_deref(), "K")?;
    let m = read(&a.mass, a.m_name.as_deref(), "M")?;
    if k.nrows != m.nrows {
        return Err(CliError::Input(format!(
            "{}: M is {}x{} but K ({}) is {}x{}",
            a.mass.display(),
            m.nrows,
            m.ncols,
            a.stiffness.display(),
            k.nrows,
            k.ncols
        )));
    }
    let n = k.nrows;
    let boundary = matrix_io::read_boundary_dofs(&a.boundary, Some(n))
        .map_err(|e| CliError::Input(e.to_string()))?;
    if a.modes > n - boundary.len() {
        return Err(CliError::Usage(format!(
            "--modes {}: the interior has only {} DOFs",
            a.modes,
            n - boundary.len()
        )));
    }
    let opts = LanczosOptions {
        seed: a.seed,
        ..Default::default()
    };
    let red =
        cb::reduce(&to_faer(&k), &to_faer(&m), &boundary, a.modes, &opts).map_err(|e| match e {
            CbError::Unconstrained => CliError::Input(format!("{}: {e}", a.boundary.display())),
            e => CliError::Failed(e.to_string()),
        })?;
    let orth = cb::orthogonalize(&red.m_cb, &red.k_cb, red.fixed_lambda.first().copied())
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let fixed_hz: Vec<f64> = red
        .fixed_lambda
        .iter()
        .map(|&l| offline::eigen::lambda_to_hz(l))
        .collect();
    let orth_hz = orth.hz();

    let kcb = CscMatrix::from_dense(&red.k_cb);
    let mcb = CscMatrix::from_dense(&red.m_cb);
    let tor = CscMatrix::from_dense(&orth.t);
    if ext == "op4" {
        write_atomic_with(&a.output, |w| {
            op4::write_ascii(
                w,
                &[("KCB", &kcb), ("MCB", &mcb), ("TORTH", &tor)],
                op4::Op4Layout::Dense,
            )
        })?;
    } else {
        let rows = |d: &cb::Dense| -> Vec<Vec<f64>> {
            d.row_iter().map(|r| r.iter().copied().collect()).collect()
        };
        let doc = json!({
            "boundary_dof": boundary,
            "fixed_interface_hz": fixed_hz,
            "orthogonal_hz": orth_hz,
            "rigid_modes": orth.rigid_modes,
            "k_cb": rows(&red.k_cb),
            "m_cb": rows(&red.m_cb),
            "t_orth": rows(&orth.t),
        });
        write_atomic_with(&a.output, |w| {
            serde_json::to_writer(&mut *w, &doc).map_err(std::io::Error::other)
        })?;
    }
    if let Some(dir) = &a.export_mtx {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::Input(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
        write_atomic_with(&dir.join("mcb.mtx"), |w| {
            matrix_io::mtx::write(w, &mcb, true)
        })?;
        write_atomic_with(&dir.join("kcb.mtx"), |w| {
            matrix_io::mtx::write(w, &kcb, true)
        })?;
    }
    if g.json {
        print_json(&json!({
            "fixed_interface_hz": fixed_hz,
            "orthogonal_hz": orth_hz,
            "rigid_modes": orth.rigid_modes,
            "boundary_dof": boundary,
            "output": a.output.display().to_string(),
        }));
    } else {
        println!(
            "reduced {n} DOFs to {} boundary DOFs + {} fixed-interface modes -> {}",
            boundary.len(),
            fixed_hz.len(),
            a.output.display()
        );
        let show = |v: &[f64]| {
            v.iter()
                .take(12)
                .map(|f| format!("{f:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "fixed-interface modes (Hz): {}{}",
            show(&fixed_hz),
            if fixed_hz.len() > 12 { ", ..." } else { "" }
        );
        println!(
            "orthogonalized modes (Hz): {}{}",
            show(&orth_hz),
            if orth_hz.len() > 12 { ", ..." } else { "" }
        );
        println!("rigid-body modes: {}", orth.rigid_modes);
    }
    Ok(())
}
