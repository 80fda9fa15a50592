//! Checks of the MITC4 and MITC3 shells against independent references: membrane and
//! bending patch tests on distorted, inclined patches; Leissa's free square plate; the
//! Navier series for a simply supported plate at a/h = 100 and 1000 (shear locking would
//! stiffen the thin one by orders of magnitude); a box beam of shells meeting at right angles
//! against beam theory; mass and rotary inertia of a plate;
//! refusal of bad geometry.

use super::assembly::assemble;
use super::mass_props::mass_properties;
use super::shell::{self, Shell, ShellFault, ShellKind};
use super::statics::solve_clamped;
use super::stress::nodal_surface_stress;
use super::*;
use crate::eigen::lanczos::{LanczosOptions, lowest_modes};

const STEEL: Material = Material::STEEL;

/// MacNeal & Harder's (1985) distorted patch: 0.24 × 0.12 with four interior nodes.
const PATCH_XY: [[f64; 2]; 8] = [
    [0.0, 0.0],
    [0.24, 0.0],
    [0.24, 0.12],
    [0.0, 0.12],
    [0.04, 0.02],
    [0.18, 0.03],
    [0.16, 0.08],
    [0.08, 0.08],
];
const PATCH_QUADS: [[usize; 4]; 5] = [
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
    [4, 5, 6, 7],
];

/// An inclined plane: point (x, y) of the patch is at O + x a1 + y a2; a3 the normal.
struct Plane {
    o: [f64; 3],
    a: [[f64; 3]; 3],
}

fn inclined() -> Plane {
    // Rotations about z by 30° then about the new x by 40°: a generic orientation.
    let (c1, s1) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let (c2, s2) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
    let a1 = [c1, s1, 0.0];
    let a2 = [-s1 * c2, c1 * c2, s2];
    let a3 = [s1 * s2, -c1 * s2, c2];
    Plane {
        o: [0.3, -0.2, 0.5],
        a: [a1, a2, a3],
    }
}

impl Plane {
    fn at(&self, x: f64, y: f64) -> [f64; 3] {
        std::array::from_fn(|k| self.o[k] + x * self.a[0][k] + y * self.a[1][k])
    }
    /// Global vector of local components.
    fn vec(&self, l: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| (0..3).map(|i| l[i] * self.a[i][k]).sum())
    }
}

fn patch_mesh(kind: ShellKind, plane: &Plane, t: f64) -> Mesh {
    let mut mesh = Mesh::default();
    for p in PATCH_XY {
        mesh.add_node(plane.at(p[0], p[1]));
    }
    for q in PATCH_QUADS {
        let elems: Vec<Vec<usize>> = match kind {
            ShellKind::Quad4 => vec![q.to_vec()],
            ShellKind::Tri3 => vec![vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]],
        };
        for e in elems {
            mesh.shells
                .push(Shell::new(kind, &e, STEEL, t).expect("node count"));
        }
    }
    mesh
}

/// Prescribes `field` (local (u, v, w), local rotation (θx, θy, θz)) at the boundary
/// nodes, solves for the interior ones, and checks that they carry the field exactly;
/// returns the full displacement vector.
fn patch_solve(
    mesh: &Mesh,
    plane: &Plane,
    field: impl Fn(f64, f64) -> ([f64; 3], [f64; 3]),
    what: &str,
) -> (Assembled, Vec<f64>) {
    let asm = assemble(mesh).unwrap();
    let n = asm.dofs.n_dof();
    let mut u = vec![0.0; n];
    let mut fixed = Vec::new();
    let exact = |a: usize| -> [f64; 6] {
        let (d, r) = field(PATCH_XY[a][0], PATCH_XY[a][1]);
        let (d, r) = (plane.vec(d), plane.vec(r));
        [d[0], d[1], d[2], r[0], r[1], r[2]]
    };
    for a in 0..4 {
        let f = asm.dofs.node_first[a].unwrap();
        let v = exact(a);
        for c in 0..6 {
            u[f + c] = v[c];
            fixed.push(f + c);
        }
    }
    let mut rhs = vec![0.0; n];
    sparse::matvec_add(&asm.k, &u, &mut rhs, -1.0);
    let ui = solve_clamped(&asm.k, &rhs, &fixed).unwrap();
    let scale = (0..4).flat_map(&exact).fold(0.0f64, |m, v| m.max(v.abs()));
    for a in 4..8 {
        let f = asm.dofs.node_first[a].unwrap();
        let v = exact(a);
        for c in 0..6 {
            assert!(
                (ui[f + c] - v[c]).abs() < 1e-9 * scale,
                "{what}: interior node {a} dof {c}: {} vs {}",
                ui[f + c],
                v[c]
            );
            u[f + c] = ui[f + c];
        }
    }
    (asm, u)
}

/// Plane-stress σ (local xx, yy, xy) → global tensor (xx, yy, zz, xy, yz, zx).
fn global_stress(plane: &Plane, s: [f64; 3]) -> [f64; 6] {
    let a = nalgebra::Matrix3::from_columns(&[
        nalgebra::Vector3::from(plane.a[0]),
        nalgebra::Vector3::from(plane.a[1]),
        nalgebra::Vector3::from(plane.a[2]),
    ]);
    let sl = nalgebra::Matrix3::new(s[0], s[2], 0.0, s[2], s[1], 0.0, 0.0, 0.0, 0.0);
    let g = a * sl * a.transpose();
    [
        g[(0, 0)],
        g[(1, 1)],
        g[(2, 2)],
        g[(0, 1)],
        g[(1, 2)],
        g[(2, 0)],
    ]
}

fn plane_stress(eps: [f64; 3]) -> [f64; 3] {
    let (e, nu) = (STEEL.youngs_pa, STEEL.poisson);
    let c = e / (1.0 - nu * nu);
    [
        c * (eps[0] + nu * eps[1]),
        c * (nu * eps[0] + eps[1]),
        c * 0.5 * (1.0 - nu) * eps[2],
    ]
}

#[test]
fn membrane_patch_test_quad4_tri3_inclined_and_distorted() {
    let plane = inclined();
    // u = u0 + a x + b y, v = v0 + c x + d y; θz = ½(c − b) (the drilling rotation).
    let (a, b, c, d) = (1e-3, 4e-4, -2e-4, -6e-4);
    let field = |x: f64, y: f64| {
        (
            [2e-4 + a * x + b * y, -1e-4 + c * x + d * y, 0.0],
            [0.0, 0.0, 0.5 * (c - b)],
        )
    };
    let sig = global_stress(&plane, plane_stress([a, d, b + c]));
    for kind in [ShellKind::Quad4, ShellKind::Tri3] {
        let mesh = patch_mesh(kind, &plane, 0.01);
        let what = format!("{} membrane", kind.name());
        let (asm, u) = patch_solve(&mesh, &plane, field, &what);
        let s = nodal_surface_stress(&mesh, &asm.dofs, &[&u]);
        for (node, surf) in s[0].iter().enumerate() {
            for (sf, st) in surf.iter().enumerate() {
                for q in 0..6 {
                    // ~2e8 Pa: 1e-7 relative.
                    assert!(
                        (st[q] - sig[q]).abs() < 20.0,
                        "{what}: node {node} surface {sf} comp {q}: {} vs {}",
                        st[q],
                        sig[q]
                    );
                }
            }
        }
    }
}

#[test]
fn bending_patch_test_quad4_tri3_inclined_and_distorted() {
    let plane = inclined();
    // w = ½(A x² + B y²) + C x y; Kirchhoff rotations θx = ∂w/∂y, θy = −∂w/∂x (no shear).
    let (ca, cb, cc) = (0.02, -0.03, 0.015);
    let field = |x: f64, y: f64| {
        let w = 0.5 * (ca * x * x + cb * y * y) + cc * x * y;
        let (wx, wy) = (ca * x + cc * y, cb * y + cc * x);
        ([0.0, 0.0, w], [wy, -wx, 0.0])
    };
    let t = 0.002;
    // κ = (βx,x, βy,y, βx,y + βy,x) with β = −∇w; top surface at +t/2.
    let kappa = [-ca, -cb, -2.0 * cc];
    let top = plane_stress(kappa.map(|k| 0.5 * t * k));
    for kind in [ShellKind::Quad4, ShellKind::Tri3] {
        let mesh = patch_mesh(kind, &plane, t);
        let what = format!("{} bending", kind.name());
        let (asm, u) = patch_solve(&mesh, &plane, field, &what);
        let s = nodal_surface_stress(&mesh, &asm.dofs, &[&u]);
        for (sf, sign) in [(0, 1.0), (1, -1.0)] {
            let sig = global_stress(&plane, top.map(|v| sign * v));
            for (node, surf) in s[0].iter().enumerate() {
                for q in 0..6 {
                    // ~1e7 Pa: 1e-7 relative.
                    assert!(
                        (surf[sf][q] - sig[q]).abs() < 1.0,
                        "{what}: node {node} surface {sf} comp {q}: {} vs {}",
                        surf[sf][q],
                        sig[q]
                    );
                }
            }
        }
    }
}

/// An n × n grid of quads (or of triangles, two per quad with alternating diagonals) on
/// the square [0, a]² in the x–y plane. Node (i, j) is i + (n + 1) j.
fn plate(kind: ShellKind, n: usize, a: f64, t: f64) -> Mesh {
    let mut mesh = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            mesh.add_node([a * i as f64 / n as f64, a * j as f64 / n as f64, 0.0]);
        }
    }
    let id = |i: usize, j: usize| i + (n + 1) * j;
    for j in 0..n {
        for i in 0..n {
            let q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
            let elems: Vec<Vec<usize>> = match kind {
                ShellKind::Quad4 => vec![q.to_vec()],
                ShellKind::Tri3 if (i + j) % 2 == 0 => {
                    vec![vec![q[0], q[1], q[2]], vec![q[0], q[2], q[3]]]
                }
                ShellKind::Tri3 => vec![vec![q[0], q[1], q[3]], vec![q[1], q[2], q[3]]],
            };
            for e in elems {
                mesh.shells.push(Shell::new(kind, &e, STEEL, t).unwrap());
            }
        }
    }
    mesh
}

fn rigidity(t: f64) -> f64 {
    STEEL.youngs_pa * t.powi(3) / (12.0 * (1.0 - STEEL.poisson.powi(2)))
}

#[test]
fn free_square_plate_matches_leissa() {
    // Free-free square steel plate, 1 m × 1 m × 10 mm (a/h = 100), 20 × 20 MITC4.
    // λ = ω a² √(ρh/D), ν = 0.3. Leissa, J. Sound Vib. 31(3) (1973) 257–293, Table for
    // the FFFF square plate (a/b = 1), ν = 0.3: 13.468, 19.596, 24.270, 34.801, 34.801.
    // Leissa, Vibration of Plates, NASA SP-160 (1969), free square plate, ν = 0.3, gives
    // 13.49, 19.79, 24.43, 35.02, 35.02 (as quoted in Code_Aster validation test SDLS01,
    // doc V2.03.001); both sets are checked at 2 %.
    let (a, t) = (1.0, 0.01);
    let mesh = plate(ShellKind::Quad4, 20, a, t);
    let asm = assemble(&mesh).unwrap();
    let opts = LanczosOptions {
        sigma: -10.0,
        ..Default::default()
    };
    let modes = lowest_modes(&asm.k, &asm.m, 11, &opts).unwrap();
    let hz = modes.hz();
    let to_lambda = |f: f64| {
        2.0 * std::f64::consts::PI * f * a * a * (STEEL.density_kgm3 * t / rigidity(t)).sqrt()
    };
    // Six rigid modes (a free plate), then the elastic ones.
    assert!(hz[5] < 0.5, "rigid modes: {:?}", &hz[..6]);
    let lambda: Vec<f64> = hz[6..11].iter().map(|&f| to_lambda(f)).collect();
    eprintln!("free plate, 20 x 20 MITC4: lambda {lambda:.3?}");
    let jsv = [13.468, 19.596, 24.270, 34.801, 34.801];
    let sp160 = [13.49, 19.79, 24.43, 35.02, 35.02];
    for k in 0..5 {
        for (name, r) in [("Leissa 1973", jsv[k]), ("NASA SP-160", sp160[k])] {
            let err = lambda[k] / r - 1.0;
            assert!(
                err.abs() < 0.02,
                "mode {}: lambda {:.3} vs {name} {r} ({:+.2} %); all {lambda:?}",
                k + 1,
                lambda[k],
                100.0 * err
            );
        }
    }
}

/// Centre deflection of a simply supported square plate under uniform pressure q
/// (Navier's double series, Kirchhoff theory): w = 16 q a⁴/(π⁶ D) Σ_{m,n odd}
/// (−1)^((m+n)/2 − 1) / (m n (m² + n²)²).
fn navier_centre(q: f64, a: f64, d: f64) -> f64 {
    let mut s = 0.0;
    for m in (1..400).step_by(2) {
        for n in (1..400).step_by(2) {
            let sign = if ((m + n) / 2 - 1) % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            let (m, n) = (m as f64, n as f64);
            s += sign / (m * n * (m * m + n * n).powi(2));
        }
    }
    16.0 * q * a.powi(4) / (std::f64::consts::PI.powi(6) * d) * s
}

/// Centre deflection of the simply supported ("hard": w and the tangential rotation held)
/// plate under uniform pressure, in the FE model.
fn ss_plate_centre(kind: ShellKind, n: usize, a: f64, t: f64, q: f64) -> f64 {
    let mesh = plate(kind, n, a, t);
    let asm = assemble(&mesh).unwrap();
    let nd = asm.dofs.n_dof();
    let mut fixed = Vec::new();
    let mut f = vec![0.0; nd];
    let on = |c: f64| c.abs() < 1e-12 || (c - a).abs() < 1e-12;
    for (node, p) in mesh.nodes_m.iter().enumerate() {
        let d0 = asm.dofs.node_first[node].unwrap();
        // In-plane DOFs are not loaded: hold them (the membrane is decoupled).
        fixed.extend([d0, d0 + 1, d0 + 5]);
        if on(p[0]) {
            fixed.extend([d0 + 2, d0 + 3]);
        }
        if on(p[1]) {
            fixed.extend([d0 + 2, d0 + 4]);
        }
    }
    fixed.sort_unstable();
    fixed.dedup();
    // Consistent load q ∫ N_a dA (a third or a quarter of each element's area per node).
    for e in &mesh.shells {
        let x: Vec<[f64; 3]> = e.nodes().iter().map(|&a| mesh.nodes_m[a]).collect();
        let share = q * shell::area(e.kind, &x) / e.nodes().len() as f64;
        for &a in e.nodes() {
            f[asm.dofs.node_first[a].unwrap() + 2] += share;
        }
    }
    let u = solve_clamped(&asm.k, &f, &fixed).unwrap();
    let centre = n / 2 + (n + 1) * (n / 2);
    u[asm.dofs.node_first[centre].unwrap() + 2]
}

#[test]
fn thin_plates_do_not_lock_mitc4_and_mitc3() {
    let (a, q) = (1.0, 1e3);
    for (kind, n, tol) in [(ShellKind::Quad4, 16, 0.01), (ShellKind::Tri3, 24, 0.015)] {
        for slender in [100.0, 1000.0] {
            let t = a / slender;
            let w = ss_plate_centre(kind, n, a, t, q);
            let exact = navier_centre(q, a, rigidity(t));
            let err = w / exact - 1.0;
            eprintln!(
                "{} a/h = {slender}: centre deflection {:+.3} % from Navier",
                kind.name(),
                100.0 * err
            );
            assert!(
                err.abs() < tol,
                "{} a/h = {slender}: centre deflection {w:.4e} vs Navier {exact:.4e} ({:+.2} %)",
                kind.name(),
                100.0 * err
            );
        }
    }
}

#[test]
fn plate_mass_and_rotary_inertia() {
    let (a, t) = (0.6, 0.02);
    for kind in [ShellKind::Quad4, ShellKind::Tri3] {
        let mesh = plate(kind, 4, a, t);
        let asm = assemble(&mesh).unwrap();
        let mp = mass_properties(&asm, &mesh.nodes_m);
        let m = STEEL.density_kgm3 * a * a * t;
        assert!((mp.mass_kg / m - 1.0).abs() < 1e-12, "{mp:?}");
        assert!((mp.cg_m[0] - a / 2.0).abs() < 1e-12 && mp.cg_m[2].abs() < 1e-12);
        // About an in-plane axis a box has m(a² + t²)/12: the t² part is the shell's
        // rotary inertia. About the normal the drilling inertia adds m t²/12 (documented).
        let ixx = m * (a * a + t * t) / 12.0;
        let izz = m * (2.0 * a * a + t * t) / 12.0;
        assert!((mp.inertia_kgm2[0][0] / ixx - 1.0).abs() < 1e-12, "{mp:?}");
        assert!((mp.inertia_kgm2[1][1] / ixx - 1.0).abs() < 1e-12, "{mp:?}");
        assert!((mp.inertia_kgm2[2][2] / izz - 1.0).abs() < 1e-12, "{mp:?}");
    }
}

#[test]
fn bad_shells_are_refused() {
    let sq = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let ok = shell::check(ShellKind::Quad4, &[0, 1, 2, 3], &sq, 0.01);
    assert_eq!(ok, Ok(()));
    // Warped: one corner dz up puts each node about dz/4 off the mean plane; the limit is
    // 0.05 of √area, so dz = 0.16 is accepted and 0.24 refused.
    for (dz, refused) in [(0.16, false), (0.24, true)] {
        let mut w = sq;
        w[2][2] = dz;
        let r = shell::check(ShellKind::Quad4, &[0, 1, 2, 3], &w, 0.01);
        assert_eq!(
            matches!(r, Err(ShellFault::Warped { .. })),
            refused,
            "{dz}: {r:?}"
        );
    }
    // Bow-tie (nodes 3 and 4 swapped): inverted.
    let bow = [sq[0], sq[1], sq[3], sq[2]];
    assert!(matches!(
        shell::check(ShellKind::Quad4, &[0, 1, 2, 3], &bow, 0.01),
        Err(ShellFault::Degenerate { .. } | ShellFault::Inverted { .. })
    ));
    // Concave quad: inverted at the re-entrant corner.
    let concave = [sq[0], sq[1], [0.3, 0.3, 0.0], sq[3]];
    assert!(matches!(
        shell::check(ShellKind::Quad4, &[0, 1, 2, 3], &concave, 0.01),
        Err(ShellFault::Inverted { .. })
    ));
    // Zero-area triangle (collinear), repeated node, zero and NaN thickness.
    let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    assert!(matches!(
        shell::check(ShellKind::Tri3, &[0, 1, 2], &line, 0.01),
        Err(ShellFault::Degenerate { .. })
    ));
    assert_eq!(
        shell::check(ShellKind::Tri3, &[0, 1, 1], &sq[..3], 0.01),
        Err(ShellFault::RepeatedNode(1))
    );
    for t in [0.0, f64::NAN, -1.0] {
        assert!(matches!(
            shell::check(ShellKind::Tri3, &[0, 1, 2], &sq[..3], t),
            Err(ShellFault::Thickness(_))
        ));
    }
    // In a mesh the assembly names the element.
    let mut mesh = plate(ShellKind::Quad4, 2, 1.0, 0.01);
    mesh.nodes_m[4] = [0.5, 0.5, 0.3];
    let e = assemble(&mesh).unwrap_err().to_string();
    assert!(
        e.contains("quad4 shell element 0") && e.contains("warped"),
        "{e}"
    );
}

/// A clamped square box beam of MITC4 walls (side b on the wall mid-lines, wall t, length
/// L = 20 b): walls meet at right angles, so each wall's drilling rotation is its
/// neighbour's bending rotation. First bending frequency against Euler–Bernoulli with the
/// thin-walled I = (2/3) t b³, A = 4 b t; Timoshenko's shear correction (shear carried by
/// the two webs) lowers it by about ½·1.875²·EI/(G·2bt·L²) ≈ 0.4 %.
#[test]
fn box_beam_of_shells_bends_as_beam_theory() {
    let (b, t, l) = (0.1, 0.002, 2.0);
    let (nw, nl) = (4, 40);
    let mut mesh = Mesh::default();
    // Ring of 4 nw points around the section at each station.
    let ring: Vec<[f64; 2]> = (0..4 * nw)
        .map(|k| {
            let (side, s) = (k / nw, (k % nw) as f64 / nw as f64 * b);
            match side {
                0 => [-b / 2.0 + s, -b / 2.0],
                1 => [b / 2.0, -b / 2.0 + s],
                2 => [b / 2.0 - s, b / 2.0],
                _ => [-b / 2.0, b / 2.0 - s],
            }
        })
        .collect();
    let nr = ring.len();
    for i in 0..=nl {
        for p in &ring {
            mesh.add_node([l * i as f64 / nl as f64, p[0], p[1]]);
        }
    }
    for i in 0..nl {
        for k in 0..nr {
            let (a, c) = (i * nr + k, i * nr + (k + 1) % nr);
            let q = [a, a + nr, c + nr, c];
            mesh.shells
                .push(Shell::new(ShellKind::Quad4, &q, STEEL, t).unwrap());
        }
    }
    let asm = assemble(&mesh).unwrap();
    let n = asm.dofs.n_dof();
    let mut map = vec![None; n];
    let mut free = 0;
    for (node, p) in mesh.nodes_m.iter().enumerate() {
        let f0 = asm.dofs.node_first[node].unwrap();
        if p[0] > 1e-12 {
            for c in 0..6 {
                map[f0 + c] = Some(free);
                free += 1;
            }
        }
    }
    let kf = sparse::extract(&asm.k, &map, &map, free, free);
    let mf = sparse::extract(&asm.m, &map, &map, free, free);
    let opts = LanczosOptions {
        sigma: 0.0,
        ..Default::default()
    };
    let hz = lowest_modes(&kf, &mf, 2, &opts).unwrap().hz();
    let (i, a) = (2.0 / 3.0 * t * b.powi(3), 4.0 * b * t);
    let eb = 1.875_104_f64.powi(2) / (2.0 * std::f64::consts::PI * l * l)
        * (STEEL.youngs_pa * i / (STEEL.density_kgm3 * a)).sqrt();
    eprintln!("box beam of shells: {hz:.3?} Hz, Euler-Bernoulli {eb:.3} Hz");
    // The two bending modes (y and z) are equal by symmetry.
    assert!((hz[1] / hz[0] - 1.0).abs() < 1e-6, "{hz:?}");
    assert!((hz[0] / eb - 1.0).abs() < 0.01, "{hz:?} vs {eb}");
}
