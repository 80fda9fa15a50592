//! Writes the README tour's example component, `examples/K.op4`, `examples/M.op4` and
//! `examples/dofs.txt`: a steel cantilever 0.5 m long, 20 × 20 mm solid square section, as
//! 20 Euler-Bernoulli beam elements along x (21 nodes × 6 DOF = 126 DOF, node 0 first). The
//! boundary is node 0's six DOFs, so the Craig-Bampton fixed-interface modes are the
//! cantilever's: first bending 1.8751² / (2π L²) · sqrt(EI / ρA) = 66.8 Hz (twice, y and z).
//!
//!     cargo run -p offline --example tour_matrices -- examples

use offline::fe::Material;
use offline::fe::beam::{BeamSection, local_mass, local_stiffness};
use offline::matrix_io::CscMatrix;
use offline::matrix_io::op4::{Op4Layout, write_ascii};

fn main() -> std::io::Result<()> {
    let dir =
        std::path::PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "examples".into()));
    let (length_m, elements) = (0.5, 20usize);
    let section = BeamSection {
        kappa_y: 0.0,
        kappa_z: 0.0,
        ..BeamSection::rectangle(0.02, 0.02)
    };
    let le = length_m / elements as f64;
    // Local axes are the global ones for a beam along x: no transformation.
    let ke = local_stiffness(&section, &Material::STEEL, le);
    let me = local_mass(&section, &Material::STEEL, le);
    let n = 6 * (elements + 1);
    let (mut k, mut m) = (Vec::new(), Vec::new());
    for e in 0..elements {
        for i in 0..12 {
            for j in 0..12 {
                let (r, c) = (6 * e + i, 6 * e + j);
                k.push((r, c, ke[(i, j)]));
                m.push((r, c, me[(i, j)]));
            }
        }
    }
    let (k, m) = (
        CscMatrix::from_triplets(n, n, k),
        CscMatrix::from_triplets(n, n, m),
    );
    std::fs::create_dir_all(&dir)?;
    let mut f = std::fs::File::create(dir.join("K.op4"))?;
    write_ascii(&mut f, &[("KAA", &k)], Op4Layout::Dense)?;
    let mut f = std::fs::File::create(dir.join("M.op4"))?;
    write_ascii(&mut f, &[("MAA", &m)], Op4Layout::Dense)?;
    std::fs::write(
        dir.join("dofs.txt"),
        "# boundary DOFs (0-based): node 0, the clamped end, x y z rx ry rz\n0\n1\n2\n3\n4\n5\n",
    )?;
    Ok(())
}
