//! The isoparametric solid elements other than the 8-node brick (which has incompatible
//! modes and its own module, [`super::hex8`]): 4- and 10-node tetrahedra and the 6-node
//! wedge. One implementation of stiffness, consistent mass, nodal stress and the element
//! quality check, over each element's shape functions and integration rules.

use super::quadrature::{self, Point};
use super::{Material, hex8, tet4, tet10, wedge6};

/// The element types this module assembles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SolidKind {
    Tet4,
    Tet10,
    Wedge6,
}

/// Most nodes of any kind here (the 10-node tet).
pub const MAX_NODES: usize = 10;

impl SolidKind {
    pub fn n_nodes(self) -> usize {
        match self {
            SolidKind::Tet4 => tet4::N,
            SolidKind::Tet10 => tet10::N,
            SolidKind::Wedge6 => wedge6::N,
        }
    }

    /// Short name used in messages and in `vpg model mesh` output.
    pub fn name(self) -> &'static str {
        match self {
            SolidKind::Tet4 => "tet4",
            SolidKind::Tet10 => "tet10",
            SolidKind::Wedge6 => "wedge6",
        }
    }

    fn node_xi(self) -> &'static [[f64; 3]] {
        match self {
            SolidKind::Tet4 => &tet4::NODE_XI,
            SolidKind::Tet10 => &tet10::NODE_XI,
            SolidKind::Wedge6 => &wedge6::NODE_XI,
        }
    }

    /// Stiffness rule: exact for B constant (tet4), B linear (tet10), and the prism's
    /// bilinear B; the mass rule: exact for N_a N_b of straight-sided elements.
    fn rules(self) -> (&'static [Point], &'static [Point]) {
        match self {
            SolidKind::Tet4 => (&quadrature::TET_1, &quadrature::TET_4),
            SolidKind::Tet10 => (&quadrature::TET_4, &quadrature::TET_14),
            SolidKind::Wedge6 => (&quadrature::WEDGE_6, &quadrature::WEDGE_6),
        }
    }

    /// Shape functions N (first n_nodes entries) and dN/dξ at ξ.
    fn shape(self, xi: [f64; 3]) -> ([f64; MAX_NODES], [[f64; 3]; MAX_NODES]) {
        let mut n = [0.0; MAX_NODES];
        let mut d = [[0.0; 3]; MAX_NODES];
        fn put<const K: usize>(
            (a, b): ([f64; K], [[f64; 3]; K]),
            n: &mut [f64; MAX_NODES],
            d: &mut [[f64; 3]; MAX_NODES],
        ) {
            n[..K].copy_from_slice(&a);
            d[..K].copy_from_slice(&b);
        }
        match self {
            SolidKind::Tet4 => put(tet4::shape(xi), &mut n, &mut d),
            SolidKind::Tet10 => put(tet10::shape(xi), &mut n, &mut d),
            SolidKind::Wedge6 => put(wedge6::shape(xi), &mut n, &mut d),
        }
        (n, d)
    }
}

/// A tetrahedron or wedge; `nodes[..kind.n_nodes()]` are used (node order in each
/// element's module).
#[derive(Clone, Copy, Debug)]
pub struct Solid {
    pub kind: SolidKind,
    pub nodes: [usize; MAX_NODES],
    pub material: Material,
}

impl Solid {
    /// An element from its node list; None when the count does not match the kind.
    pub fn new(kind: SolidKind, nodes: &[usize], material: Material) -> Option<Solid> {
        (nodes.len() == kind.n_nodes()).then(|| {
            let mut a = [0; MAX_NODES];
            a[..nodes.len()].copy_from_slice(nodes);
            Solid {
                kind,
                nodes: a,
                material,
            }
        })
    }

    pub fn nodes(&self) -> &[usize] {
        &self.nodes[..self.kind.n_nodes()]
    }
}

/// Cartesian shape-function gradients dN_a/dx_j at ξ and det J (J_ij = ∂x_j/∂ξ_i).
fn gradients(
    kind: SolidKind,
    x: &[[f64; 3]],
    xi: [f64; 3],
) -> ([f64; MAX_NODES], Vec<[f64; 3]>, f64) {
    let (n, d) = kind.shape(xi);
    let nn = kind.n_nodes();
    let mut j = nalgebra::Matrix3::<f64>::zeros();
    for a in 0..nn {
        for i in 0..3 {
            for k in 0..3 {
                j[(i, k)] += d[a][i] * x[a][k];
            }
        }
    }
    let det = j.determinant();
    let inv = j.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
    let g = (0..nn)
        .map(|a| {
            let v = inv * nalgebra::Vector3::from(d[a]);
            [v[0], v[1], v[2]]
        })
        .collect();
    (n, g, det)
}

/// Why an element's geometry is refused.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    /// Two of its nodes are the same node.
    RepeatedNode(usize),
    /// det J ≤ 0 somewhere: the node order is mirrored, or a node is on the wrong side.
    Inverted { det_j: f64 },
    /// Volume (locally) vanishingly small against the element's size: a flat element.
    Degenerate { ratio: f64 },
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fault::RepeatedNode(a) => write!(f, "node {a} appears twice (degenerate element)"),
            Fault::Inverted { det_j } => write!(
                f,
                "inverted: Jacobian determinant {det_j:.3e} <= 0 (node order mirrored, or a node on the wrong side)"
            ),
            Fault::Degenerate { ratio } => write!(
                f,
                "degenerate: local volume {ratio:.1e} of its size cubed (flat or collapsed element)"
            ),
        }
    }
}

/// Smallest det J, relative to the largest edge of the corner nodes cubed, below which an
/// element counts as flat (a regular tet has about 0.7 in these terms, the reference
/// volume not included).
pub const DEGENERATE_RATIO: f64 = 1e-6;

/// Checks an element's geometry: repeated nodes, det J at the integration points of both
/// rules and at the nodes. `x` are the node coordinates in element order.
pub fn check(kind: SolidKind, nodes: &[usize], x: &[[f64; 3]]) -> Result<(), Fault> {
    let points: Vec<[f64; 3]> = {
        let (k, m) = kind.rules();
        k.iter()
            .chain(m)
            .map(|p| p.0)
            .chain(kind.node_xi().iter().copied())
            .collect()
    };
    check_points(nodes, x, &points, |xi| gradients(kind, x, xi).2)
}

/// The same check for an 8-node brick (corners and the 2×2×2 points).
pub fn check_hex8(nodes: &[usize], x: &[[f64; 3]; 8]) -> Result<(), Fault> {
    let g = 0.577_350_269_189_625_8;
    let mut points: Vec<[f64; 3]> = hex8::NODE_XI.to_vec();
    for p in hex8::NODE_XI {
        points.push([p[0] * g, p[1] * g, p[2] * g]);
    }
    check_points(nodes, x, &points, |xi| hex8::det_j(x, xi))
}

fn check_points(
    nodes: &[usize],
    x: &[[f64; 3]],
    points: &[[f64; 3]],
    det: impl Fn([f64; 3]) -> f64,
) -> Result<(), Fault> {
    for (i, a) in nodes.iter().enumerate() {
        if nodes[..i].contains(a) {
            return Err(Fault::RepeatedNode(*a));
        }
    }
    let corners = &x[..x.len().min(8)];
    let mut h: f64 = 0.0;
    for p in corners {
        for q in corners {
            let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
            h = h.max(d2.sqrt());
        }
    }
    let scale = h.powi(3);
    for &xi in points {
        let d = det(xi);
        if d.is_nan() || d <= 0.0 {
            return Err(Fault::Inverted { det_j: d });
        }
        let ratio = d / scale;
        // NaN (an infinite size) counts as degenerate too.
        if ratio.is_nan() || ratio < DEGENERATE_RATIO {
            return Err(Fault::Degenerate { ratio });
        }
    }
    Ok(())
}

/// Puts gradient `g` of node-column `col` into a row-major 6 × ncols strain matrix.
fn put_b(b: &mut [f64], ncols: usize, col: usize, g: [f64; 3]) {
    b[col] = g[0];
    b[ncols + col + 1] = g[1];
    b[2 * ncols + col + 2] = g[2];
    b[3 * ncols + col] = g[1];
    b[3 * ncols + col + 1] = g[0];
    b[4 * ncols + col + 1] = g[2];
    b[4 * ncols + col + 2] = g[1];
    b[5 * ncols + col] = g[2];
    b[5 * ncols + col + 2] = g[0];
}

fn strain_matrix(g: &[[f64; 3]]) -> Vec<f64> {
    let nc = 3 * g.len();
    let mut b = vec![0.0; 6 * nc];
    for (a, ga) in g.iter().enumerate() {
        put_b(&mut b, nc, 3 * a, *ga);
    }
    b
}

/// Element stiffness and consistent mass, row-major (3n × 3n, node-major DOFs ux, uy, uz).
/// Err(fault) when the geometry is refused by [`check`].
pub fn matrices(
    kind: SolidKind,
    nodes: &[usize],
    x: &[[f64; 3]],
    mat: &Material,
) -> Result<(Vec<f64>, Vec<f64>), Fault> {
    check(kind, nodes, x)?;
    let nn = kind.n_nodes();
    let nc = 3 * nn;
    let d = mat.d_matrix();
    let (k_rule, m_rule) = kind.rules();
    let mut k = vec![0.0; nc * nc];
    let mut db = vec![0.0; 6 * nc];
    for &(xi, w) in k_rule {
        let (_, g, det) = gradients(kind, x, xi);
        let b = strain_matrix(&g);
        for i in 0..6 {
            for c in 0..nc {
                db[i * nc + c] = (0..6).map(|j| d[i][j] * b[j * nc + c]).sum::<f64>() * w * det;
            }
        }
        for r in 0..nc {
            for c in 0..nc {
                k[r * nc + c] += (0..6).map(|i| b[i * nc + r] * db[i * nc + c]).sum::<f64>();
            }
        }
    }
    // Exact symmetry for the assembled matrix.
    for r in 0..nc {
        for c in 0..r {
            let v = 0.5 * (k[r * nc + c] + k[c * nc + r]);
            k[r * nc + c] = v;
            k[c * nc + r] = v;
        }
    }
    let mut m = vec![0.0; nc * nc];
    for &(xi, w) in m_rule {
        let (n, _, det) = gradients(kind, x, xi);
        let s = mat.density_kgm3 * w * det;
        for a in 0..nn {
            for b in 0..nn {
                let v = s * n[a] * n[b];
                for i in 0..3 {
                    m[(3 * a + i) * nc + 3 * b + i] += v;
                }
            }
        }
    }
    Ok((k, m))
}

/// Nodal stress operator, row-major (6n × 3n): rows 6a..6a+6 give (σxx, σyy, σzz, τxy,
/// τyz, τzx) at element node a from the element displacements. The strain field of these
/// elements is polynomial up to the nodes, so it is evaluated there directly.
pub fn stress_operator(kind: SolidKind, x: &[[f64; 3]], mat: &Material) -> Vec<f64> {
    let nn = kind.n_nodes();
    let nc = 3 * nn;
    let d = mat.d_matrix();
    let mut s = vec![0.0; 6 * nn * nc];
    for (a, &xi) in kind.node_xi().iter().enumerate() {
        let (_, g, _) = gradients(kind, x, xi);
        let b = strain_matrix(&g);
        for i in 0..6 {
            for c in 0..nc {
                s[(6 * a + i) * nc + c] = (0..6).map(|j| d[i][j] * b[j * nc + c]).sum();
            }
        }
    }
    s
}

/// Element volume (m³), by the stiffness rule (exact for straight-sided elements).
pub fn volume(kind: SolidKind, x: &[[f64; 3]]) -> f64 {
    kind.rules()
        .1
        .iter()
        .map(|&(xi, w)| w * gradients(kind, x, xi).2)
        .sum()
}
