//! 3D Timoshenko beam (Przemieniecki's shear-flexible stiffness) with consistent mass.
//!
//! Local axes: x along the beam from node 1 to node 2, y in the plane of the orientation
//! vector, z = x × y. DOFs per node (u, v, w, θx, θy, θz). Bending about z (v, θz) uses
//! I_z, bending about y (w, θy) uses I_y; shear flexibility enters through
//! Φ = 12EI/(κGAL²). Mass: consistent translational (Euler–Bernoulli cubic shapes), axial
//! and torsional (polar inertia), which is exact enough for slender members and converges.

use super::Material;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

pub type Mat12 = SMatrix<f64, 12, 12>;

/// Cross-section properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamSection {
    pub area_m2: f64,
    /// Second moments about local y and z (m⁴).
    pub iy_m4: f64,
    pub iz_m4: f64,
    /// Saint-Venant torsion constant (m⁴).
    pub j_m4: f64,
    /// Shear correction factors κ for shear along y and z (0 = shear-rigid, Euler–Bernoulli).
    pub kappa_y: f64,
    pub kappa_z: f64,
    /// Outer-fibre distances for stress output (m): stress is reported at local (c_y, c_z),
    /// torsional shear at radius `c_t`.
    pub c_y_m: f64,
    pub c_z_m: f64,
    pub c_t_m: f64,
}

impl BeamSection {
    /// Solid rectangle, `b` along local y, `h` along local z.
    pub fn rectangle(b_m: f64, h_m: f64) -> Self {
        let (a, c) = if b_m >= h_m { (b_m, h_m) } else { (h_m, b_m) };
        // Roark: J = a c³ (1/3 − 0.21 (c/a)(1 − c⁴/(12 a⁴))).
        let j =
            a * c.powi(3) * (1.0 / 3.0 - 0.21 * (c / a) * (1.0 - c.powi(4) / (12.0 * a.powi(4))));
        BeamSection {
            area_m2: b_m * h_m,
            iy_m4: b_m * h_m.powi(3) / 12.0,
            iz_m4: h_m * b_m.powi(3) / 12.0,
            j_m4: j,
            kappa_y: 5.0 / 6.0,
            kappa_z: 5.0 / 6.0,
            c_y_m: b_m / 2.0,
            c_z_m: h_m / 2.0,
            c_t_m: c / 2.0,
        }
    }

    /// Circular tube of outer diameter `d` and wall `t` (solid bar when t ≥ d/2).
    pub fn tube(d_m: f64, t_m: f64) -> Self {
        let ro = d_m / 2.0;
        let ri = (ro - t_m).max(0.0);
        let area = std::f64::consts::PI * (ro * ro - ri * ri);
        let i = std::f64::consts::PI / 4.0 * (ro.powi(4) - ri.powi(4));
        let kappa = if ri == 0.0 { 0.9 } else { 0.5 };
        let c = ro * std::f64::consts::FRAC_1_SQRT_2;
        BeamSection {
            area_m2: area,
            iy_m4: i,
            iz_m4: i,
            j_m4: 2.0 * i,
            kappa_y: kappa,
            kappa_z: kappa,
            c_y_m: c,
            c_z_m: c,
            c_t_m: ro,
        }
    }

    /// Thin-walled rectangular box, outer `b` (local y) × `h` (local z), wall `t`.
    pub fn box_section(b_m: f64, h_m: f64, t_m: f64) -> Self {
        let bi = (b_m - 2.0 * t_m).max(0.0);
        let hi = (h_m - 2.0 * t_m).max(0.0);
        let area = b_m * h_m - bi * hi;
        let iy = (b_m * h_m.powi(3) - bi * hi.powi(3)) / 12.0;
        let iz = (h_m * b_m.powi(3) - hi * bi.powi(3)) / 12.0;
        // Bredt: J = 4 A_m² t / perimeter of the mid-line.
        let (bm, hm) = (b_m - t_m, h_m - t_m);
        let j = 4.0 * (bm * hm).powi(2) * t_m / (2.0 * (bm + hm));
        BeamSection {
            area_m2: area,
            iy_m4: iy,
            iz_m4: iz,
            j_m4: j,
            kappa_y: 0.44,
            kappa_z: 0.44,
            c_y_m: b_m / 2.0,
            c_z_m: h_m / 2.0,
            c_t_m: 0.5 * b_m.min(h_m),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        let pos = [self.area_m2, self.iy_m4, self.iz_m4, self.j_m4];
        if pos.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(format!(
                "section A = {}, Iy = {}, Iz = {}, J = {} (expected finite and > 0)",
                self.area_m2, self.iy_m4, self.iz_m4, self.j_m4
            ));
        }
        if [self.kappa_y, self.kappa_z]
            .iter()
            .any(|k| !k.is_finite() || *k < 0.0)
        {
            return Err("shear factor must be finite and >= 0".into());
        }
        Ok(())
    }
}

/// Rotation from global to local axes (rows = local x, y, z in global coordinates) and
/// the length; Err(reason) for a zero-length beam or an orientation along the axis.
pub fn local_axes(
    p1: [f64; 3],
    p2: [f64; 3],
    orient: [f64; 3],
) -> Result<(Matrix3<f64>, f64), String> {
    let ex = Vector3::from(p2) - Vector3::from(p1);
    let l = ex.norm();
    if l.is_nan() || l <= 0.0 {
        return Err("zero length".into());
    }
    let ex = ex / l;
    let v = Vector3::from(orient);
    let ez = ex.cross(&v);
    if ez.norm() < 1e-9 * v.norm().max(1e-300) || v.norm() == 0.0 {
        return Err("orientation vector parallel to the beam axis".into());
    }
    let ez = ez.normalize();
    let ey = ez.cross(&ex);
    Ok((
        Matrix3::from_rows(&[ex.transpose(), ey.transpose(), ez.transpose()]),
        l,
    ))
}

fn transform(lam: &Matrix3<f64>) -> Mat12 {
    let mut t = Mat12::zeros();
    for b in 0..4 {
        t.fixed_view_mut::<3, 3>(3 * b, 3 * b).copy_from(lam);
    }
    t
}

/// Local stiffness (Przemieniecki, shear-flexible).
pub fn local_stiffness(s: &BeamSection, m: &Material, l: f64) -> Mat12 {
    let e = m.youngs_pa;
    let g = m.shear_pa();
    let mut k = Mat12::zeros();
    let ea = e * s.area_m2 / l;
    k[(0, 0)] = ea;
    k[(6, 6)] = ea;
    k[(0, 6)] = -ea;
    k[(6, 0)] = -ea;
    let gj = g * s.j_m4 / l;
    k[(3, 3)] = gj;
    k[(9, 9)] = gj;
    k[(3, 9)] = -gj;
    k[(9, 3)] = -gj;
    let phi = |i: f64, kappa: f64| {
        if kappa > 0.0 {
            12.0 * e * i / (kappa * g * s.area_m2 * l * l)
        } else {
            0.0
        }
    };
    // Bending in the local x–y plane: (v1, θz1, v2, θz2) = DOFs (1, 5, 7, 11).
    let py = phi(s.iz_m4, s.kappa_y);
    let c = e * s.iz_m4 / ((1.0 + py) * l.powi(3));
    let kb = [
        [12.0, 6.0 * l, -12.0, 6.0 * l],
        [6.0 * l, (4.0 + py) * l * l, -6.0 * l, (2.0 - py) * l * l],
        [-12.0, -6.0 * l, 12.0, -6.0 * l],
        [6.0 * l, (2.0 - py) * l * l, -6.0 * l, (4.0 + py) * l * l],
    ];
    let idx = [1, 5, 7, 11];
    for i in 0..4 {
        for j in 0..4 {
            k[(idx[i], idx[j])] += c * kb[i][j];
        }
    }
    // Bending in the local x–z plane: (w1, θy1, w2, θy2) = DOFs (2, 4, 8, 10); θy = −w'.
    let pz = phi(s.iy_m4, s.kappa_z);
    let c = e * s.iy_m4 / ((1.0 + pz) * l.powi(3));
    let kb = [
        [12.0, -6.0 * l, -12.0, -6.0 * l],
        [-6.0 * l, (4.0 + pz) * l * l, 6.0 * l, (2.0 - pz) * l * l],
        [-12.0, 6.0 * l, 12.0, 6.0 * l],
        [-6.0 * l, (2.0 - pz) * l * l, 6.0 * l, (4.0 + pz) * l * l],
    ];
    let idx = [2, 4, 8, 10];
    for i in 0..4 {
        for j in 0..4 {
            k[(idx[i], idx[j])] += c * kb[i][j];
        }
    }
    k
}

/// Local consistent mass.
pub fn local_mass(s: &BeamSection, m: &Material, l: f64) -> Mat12 {
    let rho = m.density_kgm3;
    let mut mm = Mat12::zeros();
    let ma = rho * s.area_m2 * l;
    for (a, b, v) in [(0, 0, 2.0), (6, 6, 2.0), (0, 6, 1.0), (6, 0, 1.0)] {
        mm[(a, b)] = ma * v / 6.0;
    }
    let mt = rho * (s.iy_m4 + s.iz_m4) * l;
    for (a, b, v) in [(3, 3, 2.0), (9, 9, 2.0), (3, 9, 1.0), (9, 3, 1.0)] {
        mm[(a, b)] = mt * v / 6.0;
    }
    let c = ma / 420.0;
    let mb = [
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
    ];
    let idx = [1, 5, 7, 11];
    for i in 0..4 {
        for j in 0..4 {
            mm[(idx[i], idx[j])] += c * mb[i][j];
        }
    }
    // x–z plane: the rotation–translation coupling terms change sign (θy = −w').
    let sign = [1.0, -1.0, 1.0, -1.0];
    let idx = [2, 4, 8, 10];
    for i in 0..4 {
        for j in 0..4 {
            mm[(idx[i], idx[j])] += c * mb[i][j] * sign[i] * sign[j];
        }
    }
    mm
}

/// Global stiffness and mass of a beam.
pub fn matrices(
    p1: [f64; 3],
    p2: [f64; 3],
    orient: [f64; 3],
    s: &BeamSection,
    m: &Material,
) -> Result<(Mat12, Mat12), String> {
    let (lam, l) = local_axes(p1, p2, orient)?;
    let t = transform(&lam);
    let k = t.transpose() * local_stiffness(s, m, l) * t;
    let mm = t.transpose() * local_mass(s, m, l) * t;
    Ok((k, mm))
}

/// Stress tensors (global axes) at the two end nodes at the section's report fibre, from
/// element end forces: σx = N/A − M_z c_y/I_z + M_y c_z/I_y, τ_xt = T c_t/J.
pub fn nodal_stress(
    p1: [f64; 3],
    p2: [f64; 3],
    orient: [f64; 3],
    s: &BeamSection,
    m: &Material,
    u_global: &[f64; 12],
) -> [[f64; 6]; 2] {
    let Ok((lam, l)) = local_axes(p1, p2, orient) else {
        return [[0.0; 6]; 2];
    };
    let t = transform(&lam);
    let f = local_stiffness(s, m, l) * (t * SVector::<f64, 12>::from_column_slice(u_global));
    let mut out = [[0.0; 6]; 2];
    for (end, base, sign) in [(0usize, 0usize, -1.0), (1, 6, 1.0)] {
        // Section resultants acting on the positive face: at node 1 they are minus the
        // end forces, at node 2 the end forces.
        let n = sign * f[base];
        let tq = sign * f[base + 3];
        let my = sign * f[base + 4];
        let mz = sign * f[base + 5];
        let sx = n / s.area_m2 - mz * s.c_y_m / s.iz_m4 + my * s.c_z_m / s.iy_m4;
        let tau = tq * s.c_t_m / s.j_m4;
        // Local tensor: σxx = sx, shear τ in the x–z plane (at the +y-ish fibre).
        let sl = Matrix3::new(sx, 0.0, tau, 0.0, 0.0, 0.0, tau, 0.0, 0.0);
        let sg = lam.transpose() * sl * lam;
        out[end] = [
            sg[(0, 0)],
            sg[(1, 1)],
            sg[(2, 2)],
            sg[(0, 1)],
            sg[(1, 2)],
            sg[(2, 0)],
        ];
    }
    out
}
