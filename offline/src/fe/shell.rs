//! Flat shell elements for stamped parts and sheet-metal bodies: the 4-node MITC4 and the
//! 3-node MITC3.
//!
//! Each element is flat: its nodes are projected on its mean plane (a quad's nodes off it
//! by more than [`WARP_LIMIT`] are refused), and in that plane it is a Reissner–Mindlin
//! plate plus a membrane:
//! - bending: bilinear (quad) or linear (triangle) rotations, plate rigidity Et³/12(1−ν²);
//! - transverse shear by MITC tying (Bathe–Dvorkin 1985 for the quad, Lee–Bathe 2004 for
//!   the triangle): the covariant shear strains are sampled at the edge midpoints, where a
//!   Kirchhoff field has exactly zero shear, and interpolated from there, so thin plates do
//!   not shear-lock; shear correction 5/6;
//! - membrane: the quad is bilinear with Taylor-modified incompatible modes (as the brick
//!   in [`super::hex8`], so it bends in its plane and still passes the patch test), the
//!   triangle is the constant-strain triangle;
//! - drilling: a penalty (Hughes–Brezzi) on θz minus the membrane's own rotation
//!   ½(∂v/∂x − ∂u/∂y), so the 6-DOF node assembles with beams and other shells at an angle,
//!   rigid rotations cost nothing, and constant-strain states stay exact.
//!
//! A flat element meets no membrane locking (that is a curved element's trouble). MITC3 was
//! chosen over DKT for the triangle because it is the same Mindlin plate with the same
//! tying machinery, mass and stress recovery as MITC4 (one implementation), and it is
//! locking-free without DKT's Kirchhoff constraint (which has no transverse shear and no
//! consistent rotary inertia of its own).
//!
//! Mass is consistent, with rotary inertia ρt³/12 on all three rotations (on θz it is a
//! small fictitious inertia that keeps M definite; it adds ρt³A/12 to the inertia about
//! the normal, t²/(2a²) of the true value for a plate of size a).
//!
//! Stress: plane stress at the top (+t/2 along the element normal) and bottom (−t/2)
//! surfaces at the element nodes, in the global axes, which [`super::stress`] averages at
//! the nodes per surface.
//!
//! Local DOFs per node: u, v, w, θx, θy, θz in the element frame (e1, e2 in its plane, e3
//! its normal: right-handed by the node order); the global matrices are Tᵀ K T.

use super::Material;
use nalgebra::{DMatrix, Matrix3};

/// The shell element types.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ShellKind {
    /// 4-node MITC4 (Nastran CQUAD4, Abaqus S4/S4R).
    Quad4,
    /// 3-node MITC3 (Nastran CTRIA3, Abaqus S3/S3R).
    Tri3,
}

impl ShellKind {
    pub fn n_nodes(self) -> usize {
        match self {
            ShellKind::Quad4 => 4,
            ShellKind::Tri3 => 3,
        }
    }

    /// Short name used in messages and in `vpg model mesh` output.
    pub fn name(self) -> &'static str {
        match self {
            ShellKind::Quad4 => "quad4",
            ShellKind::Tri3 => "tri3",
        }
    }

    /// Natural coordinates of the nodes.
    fn node_xi(self) -> &'static [[f64; 2]] {
        match self {
            ShellKind::Quad4 => &[[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
            ShellKind::Tri3 => &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
        }
    }

    /// 2×2 Gauss (quad), the 3-point edge-interior rule of degree 2 (triangle): exact for
    /// the stiffness of straight-sided elements and for N_a N_b.
    fn rule(self) -> &'static [([f64; 2], f64)] {
        const G: f64 = 0.577_350_269_189_625_8;
        match self {
            ShellKind::Quad4 => &[
                ([-G, -G], 1.0),
                ([G, -G], 1.0),
                ([G, G], 1.0),
                ([-G, G], 1.0),
            ],
            ShellKind::Tri3 => &[
                ([1.0 / 6.0, 1.0 / 6.0], 1.0 / 6.0),
                ([2.0 / 3.0, 1.0 / 6.0], 1.0 / 6.0),
                ([1.0 / 6.0, 2.0 / 3.0], 1.0 / 6.0),
            ],
        }
    }

    /// Shape functions and their natural derivatives.
    fn shape(self, xi: [f64; 2]) -> ([f64; 4], [[f64; 2]; 4]) {
        match self {
            ShellKind::Quad4 => {
                let mut n = [0.0; 4];
                let mut d = [[0.0; 2]; 4];
                for (a, p) in self.node_xi().iter().enumerate() {
                    n[a] = 0.25 * (1.0 + p[0] * xi[0]) * (1.0 + p[1] * xi[1]);
                    d[a] = [
                        0.25 * p[0] * (1.0 + p[1] * xi[1]),
                        0.25 * p[1] * (1.0 + p[0] * xi[0]),
                    ];
                }
                (n, d)
            }
            ShellKind::Tri3 => (
                [1.0 - xi[0] - xi[1], xi[0], xi[1], 0.0],
                [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            ),
        }
    }
}

/// A 3- or 4-node shell; `nodes[..kind.n_nodes()]` are used, counter-clockwise seen from
/// the top surface.
#[derive(Clone, Copy, Debug)]
pub struct Shell {
    pub kind: ShellKind,
    pub nodes: [usize; 4],
    pub material: Material,
    pub thickness_m: f64,
}

impl Shell {
    /// An element from its node list; None when the count does not match the kind.
    pub fn new(
        kind: ShellKind,
        nodes: &[usize],
        material: Material,
        thickness_m: f64,
    ) -> Option<Shell> {
        (nodes.len() == kind.n_nodes()).then(|| {
            let mut a = [0; 4];
            a[..nodes.len()].copy_from_slice(nodes);
            Shell {
                kind,
                nodes: a,
                material,
                thickness_m,
            }
        })
    }

    pub fn nodes(&self) -> &[usize] {
        &self.nodes[..self.kind.n_nodes()]
    }
}

/// Shear correction factor of a homogeneous plate.
pub const SHEAR_FACTOR: f64 = 5.0 / 6.0;

/// Drilling penalty as a fraction of G·t: small enough not to stiffen the membrane's
/// in-plane bending noticeably, large enough that θz is well conditioned.
pub const DRILL_FACTOR: f64 = 1e-3;

/// Largest distance of a quad's nodes from its mean plane, over √area, accepted. A flat
/// element on a warped quad misses the out-of-plane offset; beyond 5 % the error is no
/// longer small (MSC Nastran's geometry check uses the same 0.05 for its warp test).
pub const WARP_LIMIT: f64 = 0.05;

/// Smallest area over the longest edge squared (and smallest det J over the mean det J)
/// below which an element counts as collapsed.
pub const DEGENERATE_RATIO: f64 = 1e-6;

/// Why a shell's geometry or property is refused.
#[derive(Clone, Debug, PartialEq)]
pub enum ShellFault {
    RepeatedNode(usize),
    /// Zero or vanishing area (collinear nodes, collapsed edge).
    Degenerate {
        ratio: f64,
    },
    /// det J ≤ 0 at a corner: a concave or bow-tie quad.
    Inverted {
        det_j: f64,
    },
    Warped {
        ratio: f64,
    },
    Thickness(f64),
}

impl std::fmt::Display for ShellFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ShellFault::RepeatedNode(a) => write!(f, "node {a} appears twice (degenerate element)"),
            ShellFault::Degenerate { ratio } => write!(
                f,
                "degenerate: area {ratio:.1e} of its longest edge squared (zero-area element)"
            ),
            ShellFault::Inverted { det_j } => write!(
                f,
                "inverted: Jacobian determinant {det_j:.3e} <= 0 at a corner (concave or crossed quad)"
            ),
            ShellFault::Warped { ratio } => write!(
                f,
                "warped: nodes {ratio:.3} of sqrt(area) off the mean plane (limit {WARP_LIMIT}); split it into triangles or refine"
            ),
            ShellFault::Thickness(t) => {
                write!(f, "thickness {t} m: expected a finite thickness > 0")
            }
        }
    }
}

/// The element's plane: rows e1, e2, e3 of `r` (local = r · global), node coordinates in
/// it, relative to the centroid.
struct Frame {
    r: Matrix3<f64>,
    xy: [[f64; 2]; 4],
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Checks an element (repeated nodes, area, convexity, warp, thickness) and returns its
/// frame. `x` are the node coordinates in element order.
fn frame(kind: ShellKind, nodes: &[usize], x: &[[f64; 3]], t: f64) -> Result<Frame, ShellFault> {
    for (i, a) in nodes.iter().enumerate() {
        if nodes[..i].contains(a) {
            return Err(ShellFault::RepeatedNode(*a));
        }
    }
    if !(t.is_finite() && t > 0.0) {
        return Err(ShellFault::Thickness(t));
    }
    let nn = kind.n_nodes();
    let n_raw = match kind {
        ShellKind::Quad4 => cross(sub(x[2], x[0]), sub(x[3], x[1])),
        ShellKind::Tri3 => cross(sub(x[1], x[0]), sub(x[2], x[0])),
    };
    // Both are twice the (projected) area.
    let area = 0.5 * norm(n_raw);
    let mut h2: f64 = 0.0;
    for a in 0..nn {
        h2 = h2.max(dot(sub(x[(a + 1) % nn], x[a]), sub(x[(a + 1) % nn], x[a])));
    }
    let ratio = area / h2;
    if ratio.is_nan() || ratio < DEGENERATE_RATIO {
        return Err(ShellFault::Degenerate { ratio });
    }
    let e3 = n_raw.map(|v| v / (2.0 * area));
    let c: [f64; 3] =
        std::array::from_fn(|k| x[..nn].iter().map(|p| p[k]).sum::<f64>() / nn as f64);
    let side = sub(x[1], x[0]);
    let along = dot(side, e3);
    let e1 = {
        let v: [f64; 3] = std::array::from_fn(|k| side[k] - along * e3[k]);
        let l = norm(v);
        v.map(|q| q / l)
    };
    let e2 = cross(e3, e1);
    let mut xy = [[0.0; 2]; 4];
    let mut warp: f64 = 0.0;
    for a in 0..nn {
        let d = sub(x[a], c);
        xy[a] = [dot(d, e1), dot(d, e2)];
        warp = warp.max(dot(d, e3).abs());
    }
    let warp = warp / area.sqrt();
    if warp.is_nan() || warp > WARP_LIMIT {
        return Err(ShellFault::Warped { ratio: warp });
    }
    let f = Frame {
        r: Matrix3::new(
            e1[0], e1[1], e1[2], e2[0], e2[1], e2[2], e3[0], e3[1], e3[2],
        ),
        xy,
    };
    if kind == ShellKind::Quad4 {
        let mean = area / 4.0;
        for &xi in kind.node_xi() {
            let det = jacobian(kind, &f.xy, xi).1;
            if det.is_nan() || det <= 0.0 {
                return Err(ShellFault::Inverted { det_j: det });
            }
            if det / mean < DEGENERATE_RATIO {
                return Err(ShellFault::Degenerate { ratio: det / mean });
            }
        }
    }
    Ok(f)
}

/// Checks an element's geometry and thickness.
pub fn check(kind: ShellKind, nodes: &[usize], x: &[[f64; 3]], t: f64) -> Result<(), ShellFault> {
    frame(kind, nodes, x, t).map(|_| ())
}

/// J (rows ∂(x, y)/∂ξ, ∂(x, y)/∂η), det J, N, and ∂N/∂(x, y) at a point.
type Jac = ([[f64; 2]; 2], f64, [f64; 4], [[f64; 2]; 4]);

/// In-plane Jacobian J (rows ∂(x, y)/∂ξ, ∂(x, y)/∂η), det J and the shape-function
/// gradients in the element plane.
fn jacobian(kind: ShellKind, xy: &[[f64; 2]; 4], xi: [f64; 2]) -> Jac {
    let (n, d) = kind.shape(xi);
    let mut j = [[0.0; 2]; 2];
    for a in 0..kind.n_nodes() {
        for i in 0..2 {
            for k in 0..2 {
                j[i][k] += d[a][i] * xy[a][k];
            }
        }
    }
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let inv = [
        [j[1][1] / det, -j[0][1] / det],
        [-j[1][0] / det, j[0][0] / det],
    ];
    let mut g = [[0.0; 2]; 4];
    for a in 0..kind.n_nodes() {
        // ∂N/∂x = J⁻¹ ∂N/∂ξ
        g[a] = [
            inv[0][0] * d[a][0] + inv[0][1] * d[a][1],
            inv[1][0] * d[a][0] + inv[1][1] * d[a][1],
        ];
    }
    (j, det, n, g)
}

// Local DOF columns of node a.
const U: usize = 0;
const V: usize = 1;
const W: usize = 2;
const RX: usize = 3;
const RY: usize = 4;
const RZ: usize = 5;

/// Membrane strains (εxx, εyy, γxy) of the compatible field, 3 × 6n.
fn b_membrane(nn: usize, g: &[[f64; 2]; 4]) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(3, 6 * nn);
    for a in 0..nn {
        b[(0, 6 * a + U)] = g[a][0];
        b[(1, 6 * a + V)] = g[a][1];
        b[(2, 6 * a + U)] = g[a][1];
        b[(2, 6 * a + V)] = g[a][0];
    }
    b
}

/// Curvatures (κxx, κyy, κxy) with βx = θy, βy = −θx (ux = z βx, uy = z βy), 3 × 6n.
fn b_bending(nn: usize, g: &[[f64; 2]; 4]) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(3, 6 * nn);
    for a in 0..nn {
        b[(0, 6 * a + RY)] = g[a][0];
        b[(1, 6 * a + RX)] = -g[a][1];
        b[(2, 6 * a + RY)] = g[a][1];
        b[(2, 6 * a + RX)] = -g[a][0];
    }
    b
}

/// Covariant transverse shear strain along natural direction `dir` at ξ, evaluated
/// directly from the interpolation: γ_ξ = ∂w/∂ξ + βx ∂x/∂ξ + βy ∂y/∂ξ. 1 × 6n.
fn covariant_shear(kind: ShellKind, xy: &[[f64; 2]; 4], xi: [f64; 2], dir: usize) -> Vec<f64> {
    let nn = kind.n_nodes();
    let (j, _, n, _) = jacobian(kind, xy, xi);
    let (_, d) = kind.shape(xi);
    let mut row = vec![0.0; 6 * nn];
    for a in 0..nn {
        row[6 * a + W] = d[a][dir];
        row[6 * a + RY] = n[a] * j[dir][0];
        row[6 * a + RX] = -n[a] * j[dir][1];
    }
    row
}

/// Assumed (MITC) Cartesian transverse shear strains (γxz, γyz) at ξ, 2 × 6n.
fn b_shear(kind: ShellKind, xy: &[[f64; 2]; 4], xi: [f64; 2]) -> DMatrix<f64> {
    let nn = kind.n_nodes();
    let cov = |p: [f64; 2], dir| covariant_shear(kind, xy, p, dir);
    let (e_r, e_s): (Vec<f64>, Vec<f64>) = match kind {
        ShellKind::Quad4 => {
            // Bathe–Dvorkin: γ_ξ from the midpoints of the edges η = ±1, γ_η from ξ = ±1.
            let (a, c) = (cov([0.0, 1.0], 0), cov([0.0, -1.0], 0));
            let (dd, b) = (cov([1.0, 0.0], 1), cov([-1.0, 0.0], 1));
            (
                (0..6 * nn)
                    .map(|k| 0.5 * (1.0 + xi[1]) * a[k] + 0.5 * (1.0 - xi[1]) * c[k])
                    .collect(),
                (0..6 * nn)
                    .map(|k| 0.5 * (1.0 + xi[0]) * dd[k] + 0.5 * (1.0 - xi[0]) * b[k])
                    .collect(),
            )
        }
        ShellKind::Tri3 => {
            // Lee–Bathe MITC3: e_rt from (½, 0), e_st from (0, ½), and the hypotenuse's
            // tangential strain from (½, ½) through c.
            let e1r = cov([0.5, 0.0], 0);
            let e2s = cov([0.0, 0.5], 1);
            let e3r = cov([0.5, 0.5], 0);
            let e3s = cov([0.5, 0.5], 1);
            let c: Vec<f64> = (0..6 * nn)
                .map(|k| e2s[k] - e1r[k] - e3s[k] + e3r[k])
                .collect();
            (
                (0..6 * nn).map(|k| e1r[k] + c[k] * xi[1]).collect(),
                (0..6 * nn).map(|k| e2s[k] - c[k] * xi[0]).collect(),
            )
        }
    };
    // [γ_ξ, γ_η] = J [γxz, γyz].
    let (j, det, _, _) = jacobian(kind, xy, xi);
    let inv = [
        [j[1][1] / det, -j[0][1] / det],
        [-j[1][0] / det, j[0][0] / det],
    ];
    let mut b = DMatrix::zeros(2, 6 * nn);
    for k in 0..6 * nn {
        b[(0, k)] = inv[0][0] * e_r[k] + inv[0][1] * e_s[k];
        b[(1, k)] = inv[1][0] * e_r[k] + inv[1][1] * e_s[k];
    }
    b
}

/// θz − ½(∂v/∂x − ∂u/∂y), 1 × 6n.
fn b_drill(nn: usize, n: &[f64; 4], g: &[[f64; 2]; 4]) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(1, 6 * nn);
    for a in 0..nn {
        b[(0, 6 * a + RZ)] = n[a];
        b[(0, 6 * a + V)] = -0.5 * g[a][0];
        b[(0, 6 * a + U)] = 0.5 * g[a][1];
    }
    b
}

/// The quad's incompatible membrane modes (1 − ξ², 1 − η²) for u and v: strains 3 × 4,
/// Taylor-modified (gradients through the centre Jacobian, scaled by det J₀ / det J) so
/// that a constant strain state makes them vanish (the patch test).
fn b_incompatible(xy: &[[f64; 2]; 4], xi: [f64; 2]) -> DMatrix<f64> {
    let kind = ShellKind::Quad4;
    let (j0, det0, _, _) = jacobian(kind, xy, [0.0, 0.0]);
    let (_, det, _, _) = jacobian(kind, xy, xi);
    let inv0 = [
        [j0[1][1] / det0, -j0[0][1] / det0],
        [-j0[1][0] / det0, j0[0][0] / det0],
    ];
    let s = det0 / det;
    let dp = [[-2.0 * xi[0], 0.0], [0.0, -2.0 * xi[1]]];
    let mut b = DMatrix::zeros(3, 4);
    for (m, d) in dp.iter().enumerate() {
        let gx = s * (inv0[0][0] * d[0] + inv0[0][1] * d[1]);
        let gy = s * (inv0[1][0] * d[0] + inv0[1][1] * d[1]);
        b[(0, 2 * m)] = gx;
        b[(1, 2 * m + 1)] = gy;
        b[(2, 2 * m)] = gy;
        b[(2, 2 * m + 1)] = gx;
    }
    b
}

/// Plane-stress elasticity (σxx, σyy, τxy from εxx, εyy, γxy).
fn plane_stress(mat: &Material) -> DMatrix<f64> {
    let (e, nu) = (mat.youngs_pa, mat.poisson);
    let c = e / (1.0 - nu * nu);
    DMatrix::from_row_slice(
        3,
        3,
        &[
            c,
            c * nu,
            0.0,
            c * nu,
            c,
            0.0,
            0.0,
            0.0,
            c * 0.5 * (1.0 - nu),
        ],
    )
}

/// Local element matrices, and the membrane recovery of the incompatible modes (α = R u).
struct LocalMatrices {
    k: DMatrix<f64>,
    m: DMatrix<f64>,
    recover: Option<DMatrix<f64>>,
}

fn local_matrices(kind: ShellKind, f: &Frame, mat: &Material, t: f64) -> LocalMatrices {
    let nn = kind.n_nodes();
    let nc = 6 * nn;
    let dps = plane_stress(mat);
    let dm = &dps * t;
    let db = &dps * (t * t * t / 12.0);
    let ds = SHEAR_FACTOR * mat.shear_pa() * t;
    let dd = DRILL_FACTOR * mat.shear_pa() * t;
    let mut k = DMatrix::zeros(nc, nc);
    let mut m = DMatrix::zeros(nc, nc);
    let mut kaa = DMatrix::<f64>::zeros(4, 4);
    let mut kau = DMatrix::<f64>::zeros(4, nc);
    let rot = mat.density_kgm3 * t * t * t / 12.0;
    for &(xi, w) in kind.rule() {
        let (_, det, n, g) = jacobian(kind, &f.xy, xi);
        let dv = w * det;
        let bm = b_membrane(nn, &g);
        let bb = b_bending(nn, &g);
        let bs = b_shear(kind, &f.xy, xi);
        let bd = b_drill(nn, &n, &g);
        k += (bm.transpose() * &dm * &bm) * dv;
        k += (bb.transpose() * &db * &bb) * dv;
        k += (bs.transpose() * &bs) * (ds * dv);
        k += (bd.transpose() * &bd) * (dd * dv);
        if kind == ShellKind::Quad4 {
            let bi = b_incompatible(&f.xy, xi);
            kaa += (bi.transpose() * &dm * &bi) * dv;
            kau += (bi.transpose() * &dm * &bm) * dv;
        }
        for a in 0..nn {
            for b in 0..nn {
                let nab = n[a] * n[b] * dv;
                for c in 0..3 {
                    m[(6 * a + c, 6 * b + c)] += mat.density_kgm3 * t * nab;
                    m[(6 * a + 3 + c, 6 * b + 3 + c)] += rot * nab;
                }
            }
        }
    }
    let mut recover = None;
    if kind == ShellKind::Quad4 {
        // Static condensation of the internal modes: K ← K − Kuaᵀ Kaa⁻¹ Kau.
        let inv = kaa.try_inverse().unwrap_or_else(|| DMatrix::zeros(4, 4));
        let r = -(&inv * &kau);
        k += kau.transpose() * &r;
        recover = Some(r);
    }
    let k = (&k + k.transpose()) * 0.5;
    LocalMatrices { k, m, recover }
}

/// The 6n × 6n rotation from global to local DOFs.
fn transform(nn: usize, r: &Matrix3<f64>) -> DMatrix<f64> {
    let mut t = DMatrix::zeros(6 * nn, 6 * nn);
    for blk in 0..2 * nn {
        for i in 0..3 {
            for j in 0..3 {
                t[(3 * blk + i, 3 * blk + j)] = r[(i, j)];
            }
        }
    }
    t
}

/// Element stiffness and consistent mass in the global axes, row-major (6n × 6n,
/// node-major DOFs ux, uy, uz, rx, ry, rz). Err(fault) when the element is refused.
pub fn matrices(
    kind: ShellKind,
    nodes: &[usize],
    x: &[[f64; 3]],
    mat: &Material,
    t: f64,
) -> Result<(Vec<f64>, Vec<f64>), ShellFault> {
    let f = frame(kind, nodes, x, t)?;
    let lm = local_matrices(kind, &f, mat, t);
    let tr = transform(kind.n_nodes(), &f.r);
    let k = tr.transpose() * lm.k * &tr;
    let m = tr.transpose() * lm.m * &tr;
    // Exactly symmetric, so the column-major storage reads as row-major.
    let k = (&k + k.transpose()) * 0.5;
    let m = (&m + m.transpose()) * 0.5;
    Ok((k.as_slice().to_vec(), m.as_slice().to_vec()))
}

/// Surface stress operator, row-major (12n × 6n): rows 6(2a + s)..+6 give (σxx, σyy, σzz,
/// τxy, τyz, τzx) in the global axes at element node a on surface s (0 top, +t/2 along
/// the normal; 1 bottom) from the element's global displacements. None when the element
/// is refused.
pub fn stress_operator(
    kind: ShellKind,
    nodes: &[usize],
    x: &[[f64; 3]],
    mat: &Material,
    t: f64,
) -> Option<Vec<f64>> {
    let f = frame(kind, nodes, x, t).ok()?;
    let nn = kind.n_nodes();
    let nc = 6 * nn;
    let lm = local_matrices(kind, &f, mat, t);
    let tr = transform(nn, &f.r);
    let dps = plane_stress(mat);
    let r = f.r;
    let mut out = vec![0.0; 12 * nn * nc];
    for (a, &xi) in kind.node_xi().iter().enumerate() {
        let (_, _, _, g) = jacobian(kind, &f.xy, xi);
        let mut bm = b_membrane(nn, &g);
        if let Some(rec) = &lm.recover {
            bm += b_incompatible(&f.xy, xi) * rec;
        }
        let bb = b_bending(nn, &g);
        for s in 0..2 {
            let z = if s == 0 { 0.5 * t } else { -0.5 * t };
            // Local plane stress (σxx, σyy, τxy) from global DOFs.
            let sl = &dps * (&bm + &bb * z) * &tr;
            for c in 0..nc {
                let (sxx, syy, sxy) = (sl[(0, c)], sl[(1, c)], sl[(2, c)]);
                // σ_g = Rᵀ σ_l R with σ_l in the e1–e2 plane.
                let comp = |i: usize, j: usize| {
                    r[(0, i)] * r[(0, j)] * sxx
                        + r[(1, i)] * r[(1, j)] * syy
                        + (r[(0, i)] * r[(1, j)] + r[(1, i)] * r[(0, j)]) * sxy
                };
                let v = [
                    comp(0, 0),
                    comp(1, 1),
                    comp(2, 2),
                    comp(0, 1),
                    comp(1, 2),
                    comp(2, 0),
                ];
                for (q, val) in v.iter().enumerate() {
                    out[(6 * (2 * a + s) + q) * nc + c] = *val;
                }
            }
        }
    }
    Some(out)
}

/// Mid-surface area (m²) of the flat element.
pub fn area(kind: ShellKind, x: &[[f64; 3]]) -> f64 {
    let n_raw = match kind {
        ShellKind::Quad4 => cross(sub(x[2], x[0]), sub(x[3], x[1])),
        ShellKind::Tri3 => cross(sub(x[1], x[0]), sub(x[2], x[0])),
    };
    0.5 * norm(n_raw)
}
