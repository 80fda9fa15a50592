//! The linear structure of the car: parts (rigid bodies and Craig-Bampton superelements)
//! joined by linear elastic elements (springs, 6-DOF bushings, joints modelled as stiff
//! bushings, anti-roll bar, tire contact stiffness), linearized about the design position.
//!
//! Coordinates: each rigid part has 6 DOFs `[ux, uy, uz, rx, ry, rz]` of its centre of
//! gravity (m, rad, small rotations); each superelement has its Craig-Bampton coordinates
//! `[u_b; q]` (6 per boundary node, then the fixed-interface modal coordinates). Every
//! element is a set of scalar springs `½ k (r·x)²`, where `r` is a sparse row over the
//! system DOFs (the element's deformation measure), so assembly is `K = Σ k rᵀ r` and the
//! same rows give element forces, strain energies (modal damping) and output points.

use nalgebra::{DMatrix, DVector};

use crate::superelement::Superelement;

/// A sparse linear functional over the system DOFs: `value = Σ coeff · x[dof]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Row(pub Vec<(usize, f64)>);

impl Row {
    pub fn dot(&self, x: &[f64]) -> f64 {
        self.0.iter().map(|&(i, c)| c * x[i]).sum()
    }
    /// `a·self + b·other`, entries merged.
    pub fn combine(&self, a: f64, other: &Row, b: f64) -> Row {
        let mut out: Vec<(usize, f64)> = Vec::with_capacity(self.0.len() + other.0.len());
        for &(i, c) in &self.0 {
            out.push((i, a * c));
        }
        for &(i, c) in &other.0 {
            out.push((i, b * c));
        }
        out.sort_by_key(|e| e.0);
        let mut merged: Vec<(usize, f64)> = Vec::with_capacity(out.len());
        for (i, c) in out {
            match merged.last_mut() {
                Some(last) if last.0 == i => last.1 += c,
                _ => merged.push((i, c)),
            }
        }
        merged.retain(|e| e.1 != 0.0);
        Row(merged)
    }
    /// Projection of a direction-wise point kinematics onto a unit vector.
    pub fn along(rows: &[Row], dir: [f64; 3]) -> Row {
        let mut r = Row::default();
        for k in 0..3 {
            if dir[k] != 0.0 {
                r = r.combine(1.0, &rows[k], dir[k]);
            }
        }
        r
    }
}

/// The kinematics of a point on a part: rows of ux, uy, uz, rx, ry, rz.
pub type PointRows = [Row; 6];

/// How a part carries mass and stiffness.
#[derive(Clone, Debug)]
pub enum PartBody {
    Rigid {
        mass_kg: f64,
        cg_m: [f64; 3],
        /// Inertia tensor about the CG (kg·m²).
        inertia_kgm2: [[f64; 3]; 3],
    },
    /// A superelement already placed in the vehicle frame.
    Flexible(Box<Superelement>),
}

#[derive(Clone, Debug)]
pub struct Part {
    pub name: String,
    pub offset: usize,
    pub body: PartBody,
}

impl Part {
    pub fn n_dof(&self) -> usize {
        match &self.body {
            PartBody::Rigid { .. } => 6,
            PartBody::Flexible(se) => se.m_cb.nrows(),
        }
    }
    pub fn mass_kg(&self) -> f64 {
        match &self.body {
            PartBody::Rigid { mass_kg, .. } => *mass_kg,
            PartBody::Flexible(se) => se.mass_kg,
        }
    }
}

/// What an element is, for damping and reporting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    Rubber,
    Steel,
}

/// One scalar spring `½ k (row·x)²`.
#[derive(Clone, Debug)]
pub struct Element {
    /// e.g. "lca_front_bushing_FL.kx" or "spring_FL".
    pub name: String,
    pub k: f64,
    pub row: Row,
    pub material: Material,
}

/// Why the structure cannot be assembled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StructureError {
    #[error(
        "part `{part}`: no boundary node at {point_m:?} (nearest is `{nearest}` at {distance_m:.4} m); a flexible component must have an interface node at every hard point it connects"
    )]
    NoBoundaryNode {
        part: String,
        point_m: [f64; 3],
        nearest: String,
        distance_m: f64,
    },
    #[error(
        "part `{part}`: superelement matrices are {rows}x{cols}, expected {expected}x{expected} (6 per boundary node + modes)"
    )]
    BadSuperelement {
        part: String,
        rows: usize,
        cols: usize,
        expected: usize,
    },
    #[error("unknown part `{0}`")]
    UnknownPart(String),
}

/// Interface nodes of a flexible part are matched to hard points within this distance.
pub const NODE_TOLERANCE_M: f64 = 2e-3;

/// The assembled linear structure.
#[derive(Clone, Debug, Default)]
pub struct Structure {
    pub parts: Vec<Part>,
    pub elements: Vec<Element>,
    pub n_dof: usize,
}

/// Local axes of a bushing from its x axis: columns e1 (= axis), e2, e3, right-handed,
/// e3 as close to vehicle z as possible.
pub fn bushing_axes(axis: [f64; 3]) -> [[f64; 3]; 3] {
    let e1 = normalize(axis);
    let reference = if e1[2].abs() > 0.99 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let e2 = normalize(cross(reference, e1));
    let e3 = cross(e1, e2);
    [e1, e2, e3]
}

pub fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

impl Structure {
    /// Adds a rigid part; returns its index.
    pub fn add_rigid(
        &mut self,
        name: &str,
        mass_kg: f64,
        cg_m: [f64; 3],
        inertia_kgm2: [[f64; 3]; 3],
    ) -> usize {
        let offset = self.n_dof;
        self.parts.push(Part {
            name: name.to_string(),
            offset,
            body: PartBody::Rigid {
                mass_kg,
                cg_m,
                inertia_kgm2,
            },
        });
        self.n_dof += 6;
        self.parts.len() - 1
    }

    /// Adds a flexible part (a superelement in vehicle coordinates); returns its index.
    pub fn add_flexible(&mut self, se: Superelement) -> Result<usize, StructureError> {
        let expected = 6 * se.boundary.len() + se.n_interior_modes;
        for m in [&se.m_cb, &se.k_cb] {
            if m.nrows() != expected || m.ncols() != expected {
                return Err(StructureError::BadSuperelement {
                    part: se.name.clone(),
                    rows: m.nrows(),
                    cols: m.ncols(),
                    expected,
                });
            }
        }
        let offset = self.n_dof;
        self.n_dof += expected;
        self.parts.push(Part {
            name: se.name.clone(),
            offset,
            body: PartBody::Flexible(Box::new(se)),
        });
        Ok(self.parts.len() - 1)
    }

    pub fn part_index(&self, name: &str) -> Result<usize, StructureError> {
        self.parts
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| StructureError::UnknownPart(name.to_string()))
    }

    /// Kinematics of the material point at `p_m` of part `part` (small displacements).
    pub fn point_rows(&self, part: usize, p_m: [f64; 3]) -> Result<PointRows, StructureError> {
        self.point_rows_via(part, p_m, p_m)
    }

    /// Kinematics of the point `p_m` held rigidly by the part's material point at
    /// `anchor_m`: on a flexible part, the interface node there (within
    /// [`NODE_TOLERANCE_M`]) carries `p_m` on a rigid lever; on a rigid part the anchor
    /// does not matter.
    pub fn point_rows_via(
        &self,
        part: usize,
        p_m: [f64; 3],
        anchor_m: [f64; 3],
    ) -> Result<PointRows, StructureError> {
        let pt = &self.parts[part];
        let (base, r) = match &pt.body {
            PartBody::Rigid { cg_m, .. } => (pt.offset, sub(p_m, *cg_m)),
            PartBody::Flexible(se) => {
                let mut best = (f64::INFINITY, 0usize);
                for (i, n) in se.boundary.iter().enumerate() {
                    let d = norm(sub(anchor_m, n.position_m));
                    if d < best.0 {
                        best = (d, i);
                    }
                }
                if se.boundary.is_empty() || best.0 > NODE_TOLERANCE_M {
                    return Err(StructureError::NoBoundaryNode {
                        part: pt.name.clone(),
                        point_m: anchor_m,
                        nearest: se
                            .boundary
                            .get(best.1)
                            .map(|n| n.name.clone())
                            .unwrap_or_default(),
                        distance_m: best.0,
                    });
                }
                let node = &se.boundary[best.1];
                (pt.offset + 6 * best.1, sub(p_m, node.position_m))
            }
        };
        // u_P = u + θ × r
        let t = |i: usize| base + 3 + i;
        let mut rows: PointRows = Default::default();
        rows[0] = Row(vec![(base, 1.0), (t(1), r[2]), (t(2), -r[1])]);
        rows[1] = Row(vec![(base + 1, 1.0), (t(2), r[0]), (t(0), -r[2])]);
        rows[2] = Row(vec![(base + 2, 1.0), (t(0), r[1]), (t(1), -r[0])]);
        for k in 0..3 {
            rows[k].0.retain(|e| e.1 != 0.0);
            rows[k].0.sort_by_key(|e| e.0);
            rows[3 + k] = Row(vec![(t(k), 1.0)]);
        }
        Ok(rows)
    }

    /// A 6-DOF bushing between the same point `p_m` on parts `a` and `b` (`b = None`: the
    /// ground). Zero stiffnesses are left out (free directions).
    pub fn add_bushing(
        &mut self,
        name: &str,
        a: usize,
        b: Option<usize>,
        p_m: [f64; 3],
        axes: [[f64; 3]; 3],
        k_trans: [f64; 3],
        k_rot: [f64; 3],
        material: Material,
    ) -> Result<(), StructureError> {
        let ra = self.point_rows(a, p_m)?;
        let rb = match b {
            Some(b) => Some(self.point_rows(b, p_m)?),
            None => None,
        };
        // relative motion b − a
        let rel: Vec<Row> = (0..6)
            .map(|j| match &rb {
                Some(rb) => rb[j].combine(1.0, &ra[j], -1.0),
                None => ra[j].combine(-1.0, &Row::default(), 0.0),
            })
            .collect();
        const LABEL: [&str; 6] = ["kx", "ky", "kz", "krx", "kry", "krz"];
        for i in 0..3 {
            for (kind, k) in [(0usize, k_trans[i]), (1, k_rot[i])] {
                if k == 0.0 {
                    continue;
                }
                let row = Row::along(&rel[3 * kind..3 * kind + 3], axes[i]);
                self.elements.push(Element {
                    name: format!("{name}.{}", LABEL[3 * kind + i]),
                    k,
                    row,
                    material,
                });
            }
        }
        Ok(())
    }

    /// A two-point axial spring (coil spring, link) from `pa` on `a` to `pb` on `b`; its
    /// row is the elongation. Returns the unit axis from a to b.
    pub fn add_axial(
        &mut self,
        name: &str,
        a: usize,
        pa: [f64; 3],
        b: usize,
        pb: [f64; 3],
        k: f64,
        material: Material,
    ) -> Result<[f64; 3], StructureError> {
        let (row, n) = self.axial_row(a, pa, b, pb)?;
        self.elements.push(Element {
            name: name.to_string(),
            k,
            row,
            material,
        });
        Ok(n)
    }

    /// The elongation row of a two-point element and its unit axis (a → b).
    pub fn axial_row(
        &self,
        a: usize,
        pa: [f64; 3],
        b: usize,
        pb: [f64; 3],
    ) -> Result<(Row, [f64; 3]), StructureError> {
        let n = normalize(sub(pb, pa));
        let ra = Row::along(&self.point_rows(a, pa)?[..3], n);
        let rb = Row::along(&self.point_rows(b, pb)?[..3], n);
        Ok((rb.combine(1.0, &ra, -1.0), n))
    }

    /// A scalar spring on an arbitrary row.
    pub fn add_scalar(&mut self, name: &str, row: Row, k: f64, material: Material) {
        self.elements.push(Element {
            name: name.to_string(),
            k,
            row,
            material,
        });
    }

    /// Mass matrix (dense).
    pub fn mass(&self) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n_dof, self.n_dof);
        for p in &self.parts {
            let o = p.offset;
            match &p.body {
                PartBody::Rigid {
                    mass_kg,
                    inertia_kgm2,
                    ..
                } => {
                    for i in 0..3 {
                        m[(o + i, o + i)] = *mass_kg;
                        for j in 0..3 {
                            m[(o + 3 + i, o + 3 + j)] = inertia_kgm2[i][j];
                        }
                    }
                }
                PartBody::Flexible(se) => {
                    let n = se.m_cb.nrows();
                    m.view_mut((o, o), (n, n)).copy_from(&se.m_cb);
                }
            }
        }
        m
    }

    /// Stiffness matrix (dense): the superelements' K_cb plus every element's `k rᵀ r`.
    pub fn stiffness(&self) -> DMatrix<f64> {
        let mut k = DMatrix::zeros(self.n_dof, self.n_dof);
        for p in &self.parts {
            if let PartBody::Flexible(se) = &p.body {
                let n = se.k_cb.nrows();
                let mut v = k.view_mut((p.offset, p.offset), (n, n));
                v += &se.k_cb;
            }
        }
        for e in &self.elements {
            for &(i, ci) in &e.row.0 {
                for &(j, cj) in &e.row.0 {
                    k[(i, j)] += e.k * ci * cj;
                }
            }
        }
        k
    }

    /// The gravity load vector (N, N·m) for gravity `g` pointing down −z.
    pub fn gravity_load(&self, g_mps2: f64) -> DVector<f64> {
        let mut f = DVector::zeros(self.n_dof);
        for p in &self.parts {
            match &p.body {
                PartBody::Rigid { mass_kg, .. } => f[p.offset + 2] = -mass_kg * g_mps2,
                PartBody::Flexible(se) => {
                    // A rigid translation in z: every boundary node moves uz = 1 and the
                    // fixed-interface coordinates stay zero (the constraint modes carry
                    // the interior along rigidly). Load = −g · M_cb · r_z.
                    let n = se.m_cb.nrows();
                    let mut rz = DVector::zeros(n);
                    for b in 0..se.boundary.len() {
                        rz[6 * b + 2] = 1.0;
                    }
                    let load = &se.m_cb * rz * (-g_mps2);
                    for i in 0..n {
                        f[p.offset + i] += load[i];
                    }
                }
            }
        }
        f
    }

    /// The six rigid-body motions of the whole assembly (columns: translations x, y, z and
    /// rotations about the vehicle axes through the origin), exact: rigid parts move their
    /// CG, superelements their boundary nodes, fixed-interface coordinates stay zero.
    pub fn rigid_body_modes(&self) -> DMatrix<f64> {
        let mut r = DMatrix::zeros(self.n_dof, 6);
        let mut put = |base: usize, p: [f64; 3]| {
            for k in 0..3 {
                r[(base + k, k)] = 1.0;
                r[(base + 3 + k, 3 + k)] = 1.0;
            }
            // u = θ × p for a unit rotation θ = e_k.
            for k in 0..3 {
                let mut e = [0.0; 3];
                e[k] = 1.0;
                let u = cross(e, p);
                for i in 0..3 {
                    r[(base + i, 3 + k)] = u[i];
                }
            }
        };
        for part in &self.parts {
            match &part.body {
                PartBody::Rigid { cg_m, .. } => put(part.offset, *cg_m),
                PartBody::Flexible(se) => {
                    for (b, node) in se.boundary.iter().enumerate() {
                        put(part.offset + 6 * b, node.position_m);
                    }
                }
            }
        }
        r
    }

    /// Total mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.parts.iter().map(|p| p.mass_kg()).sum()
    }
}

/// Reflects a superelement in the vehicle's x-z plane (y → −y), for the right-hand copy of
/// a left-side component: translations uy and rotations rx, rz of every boundary node change
/// sign, the modal coordinates keep theirs (each interior mode becomes its mirror image);
/// shear stresses τxy and τyz change sign.
pub fn mirror_superelement(se: &Superelement, name: &str) -> Superelement {
    let n = se.m_cb.nrows();
    let mut s = vec![1.0; n];
    for b in 0..se.boundary.len() {
        s[6 * b + 1] = -1.0;
        s[6 * b + 3] = -1.0;
        s[6 * b + 5] = -1.0;
    }
    let flip = |m: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| s[i] * s[j] * m[(i, j)]);
    let mut out = se.clone();
    out.name = name.to_string();
    out.m_cb = flip(&se.m_cb);
    out.k_cb = flip(&se.k_cb);
    out.t_orth = DMatrix::from_fn(se.t_orth.nrows(), se.t_orth.ncols(), |i, j| {
        s[i] * se.t_orth[(i, j)]
    });
    for b in &mut out.boundary {
        b.position_m[1] = -b.position_m[1];
    }
    for p in &mut out.nodes_m {
        p[1] = -p[1];
    }
    // A reflection turns every hexahedron inside out; swapping the order of both faces'
    // nodes keeps its Jacobian positive (VTK draws it the right way out).
    for h in &mut out.hex8 {
        *h = [h[0], h[3], h[2], h[1], h[4], h[7], h[6], h[5]];
    }
    // Surface triangles likewise keep facing outwards.
    for t in &mut out.tri3 {
        *t = [t[0], t[2], t[1]];
    }
    for mode in out
        .stress_shapes
        .iter_mut()
        .chain(out.stress_shapes_bottom.iter_mut())
    {
        for st in mode.iter_mut() {
            st[3] = -st[3];
            st[4] = -st[4];
        }
    }
    out.cg_m[1] = -out.cg_m[1];
    // Inertia: products with exactly one y index change sign.
    out.inertia_kgm2[0][1] = -out.inertia_kgm2[0][1];
    out.inertia_kgm2[1][0] = -out.inertia_kgm2[1][0];
    out.inertia_kgm2[1][2] = -out.inertia_kgm2[1][2];
    out.inertia_kgm2[2][1] = -out.inertia_kgm2[2][1];
    out
}
