//! Twist-beam rear axle fitted to a car's hard points: on each side a box trailing arm runs
//! from the body pivot bushing through the beam joint to the spindle, a stub spindle carries
//! the wheel centre, and an open U cross beam (stiff in bending, soft in torsion: J = Σ b t³/3)
//! joins the two arms at the beam station. Spring seats, damper mounts and any further point
//! are tied to the nearest arm nodes by brackets. Left-side points are given; the right side
//! is their mirror image. The hub, brake, wheel and tire can ride on the wheel centre as a
//! lumped mass (the wheel's spin is not a structural DOF, so leave its spin inertia out).
//! The U beam's shear centre offset is not modelled (beam elements act at the centroid).
//!
//! The beam's torsion rate is what makes a twist beam an anti-roll bar: a bare 4 mm open U
//! (J = Σ b t³/3) twists at only ~0.4 kN·m/rad over its length, far softer than production
//! axles, whose profiles are closed at the arm junctions or carry an inner torsion bar. With
//! [`TwistBeamGeometry::beam_torsion_nmprad`] set (the car's twist-beam rate, the relative
//! end rotation the rigid model's beam joint resists), the cross beam's torsion constant is
//! `J = k_t L / G` over its length `L`, so the flexible and the rigid axle are the same part;
//! bending and shear stay the U profile's.
//!
//! Boundary (interface) nodes sit exactly on the points, in this order: `pivot_L/R`,
//! `wheel_centre_L/R`, `spring_seat_L/R`, `damper_mount_L/R`, then each extra point
//! (`{name}_L`, `{name}_R`), all 6-DOF beam nodes.

use super::carried_mass::{MassTarget, carry};
use super::{Fidelity, Frame, GeometryError, check_points, mirror_y};
use crate::cb::component::Component;
use crate::fe::{BeamSection, Material, PointMass};

/// A lumped mass on a node (hub, brake, wheel and tire at the wheel centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LumpedMass {
    pub mass_kg: f64,
    /// Its own inertia about the node (kg·m², left side; mirrored for the right).
    pub inertia_kgm2: [[f64; 3]; 3],
}

/// The axle's hard points (left side, vehicle frame, m).
#[derive(Clone, Debug, PartialEq)]
pub struct TwistBeamGeometry {
    /// Trailing-arm pivot bushing (to the body).
    pub pivot_m: [f64; 3],
    pub wheel_centre_m: [f64; 3],
    /// Centre of the cross beam: its x and z set the beam station (y is ignored, the beam
    /// crosses the car's centre plane).
    pub beam_centre_m: [f64; 3],
    /// Lower spring seat and lower damper mount on the arm.
    pub spring_seat_m: [f64; 3],
    pub damper_mount_m: [f64; 3],
    /// Further named points on the axle.
    pub extra_points_m: Vec<(String, [f64; 3])>,
    /// Hub, brake, wheel and tire lumped at each wheel centre.
    pub wheel_end: Option<LumpedMass>,
    /// Torsion rate of the cross beam between its two ends (N·m/rad); None = the bare
    /// open U profile's own `G J / L`.
    pub beam_torsion_nmprad: Option<f64>,
    /// When given, non-structural mass is distributed over the structure so that the whole
    /// axle (wheel ends included) has exactly these mass properties.
    pub carried_mass: Option<MassTarget>,
}

impl TwistBeamGeometry {
    /// The reference axle of the fixed-geometry builder (component frame: x forward, pivots
    /// at x = 0).
    pub fn reference() -> Self {
        TwistBeamGeometry {
            pivot_m: [0.0, 0.62, 0.0],
            wheel_centre_m: [-0.45, 0.66, -0.03],
            beam_centre_m: [-0.15, 0.0, -0.02],
            spring_seat_m: [-0.30, 0.5704, -0.02],
            damper_mount_m: [-0.42, 0.589, 0.0],
            extra_points_m: vec![],
            wheel_end: None,
            beam_torsion_nmprad: None,
            carried_mass: None,
        }
    }

    fn points(&self) -> Vec<(String, [f64; 3])> {
        let mut v = vec![
            ("pivot".to_string(), self.pivot_m),
            ("wheel_centre".to_string(), self.wheel_centre_m),
            ("spring_seat".to_string(), self.spring_seat_m),
            ("damper_mount".to_string(), self.damper_mount_m),
        ];
        v.extend(self.extra_points_m.iter().cloned());
        v
    }
}

/// Target element length (m): the thesis-scale mesh has ≥ 360 interior modes' worth of DOFs.
fn element_length(f: Fidelity) -> f64 {
    match f {
        Fidelity::Coarse => 0.10,
        Fidelity::Standard => 0.04,
        Fidelity::ThesisScale => 0.02,
    }
}

/// The open U cross-beam section, ~100×80 mm, 4 mm wall (thin-walled formulas).
fn u_section() -> BeamSection {
    let (b, h, t) = (0.10_f64, 0.08_f64, 0.004_f64);
    BeamSection {
        area_m2: (b + 2.0 * h) * t,
        iy_m4: 2.0 * t * h.powi(3) / 12.0 + b * t * (h / 2.0).powi(2),
        iz_m4: t * b.powi(3) / 12.0 + 2.0 * h * t * (b / 2.0).powi(2),
        j_m4: (b + 2.0 * h) * t.powi(3) / 3.0,
        kappa_y: 0.4,
        kappa_z: 0.4,
        c_y_m: b / 2.0,
        c_z_m: h / 2.0,
        c_t_m: t,
    }
}

/// Spindle stub length inboard of the wheel centre (m).
const SPINDLE_M: f64 = 0.06;

/// Builds the twist-beam axle at the given hard points.
pub fn twist_beam_at(g: &TwistBeamGeometry, f: Fidelity) -> Result<Component, GeometryError> {
    const NAME: &str = "rear_axle";
    let pts = g.points();
    check_points(NAME, &pts, true, 0.01)?;
    let (p, w, b) = (g.pivot_m, g.wheel_centre_m, g.beam_centre_m);
    if b.iter().any(|v| !v.is_finite()) {
        return Err(GeometryError::new(
            NAME,
            "beam_centre_m",
            format!("{b:?}: coordinates must be finite"),
        ));
    }
    let base = [w[0], w[1] - SPINDLE_M, w[2]];
    if base[1] < 0.05 {
        return Err(GeometryError::new(
            NAME,
            "wheel_centre_m",
            "the wheel centre is too close to the centre plane for a spindle",
        ));
    }
    let s = (b[0] - p[0]) / (base[0] - p[0]);
    if !(0.05..=0.95).contains(&s) {
        return Err(GeometryError::new(
            NAME,
            "beam_centre_m",
            format!(
                "x = {} m: the beam station must lie between the pivot (x = {}) and the wheel centre (x = {})",
                b[0], p[0], w[0]
            ),
        ));
    }
    let joint = [b[0], p[1] + s * (base[1] - p[1]), b[2]];
    let le = element_length(f);
    let arm = BeamSection::box_section(0.05, 0.07, 0.003);
    let spindle = BeamSection::tube(0.045, 0.0225);
    let bracket = BeamSection::box_section(0.05, 0.05, 0.003);
    let up = [0.0, 0.0, 1.0];
    let mut fr = Frame::default();
    for (sd, right) in [("L", false), ("R", true)] {
        let side = |q: [f64; 3]| if right { mirror_y(q) } else { q };
        let j = |n: &str| format!("{n}_{sd}");
        fr.joint(&j("pivot"), side(p));
        fr.joint(&j("beam_joint"), side(joint));
        fr.joint(&j("spindle_base"), side(base));
        fr.joint(&j("wheel_centre"), side(w));
        fr.member_le(&j("pivot"), &j("beam_joint"), le, arm, up);
        fr.member_le(&j("beam_joint"), &j("spindle_base"), le, arm, up);
        fr.member_le(&j("spindle_base"), &j("wheel_centre"), le, spindle, up);
    }
    let mut beam = u_section();
    if let Some(k_t) = g.beam_torsion_nmprad {
        if !(k_t.is_finite() && k_t > 0.0) {
            return Err(GeometryError::new(
                NAME,
                "beam_torsion_nmprad",
                format!("{k_t}: expected a finite torsion rate > 0 N·m/rad"),
            ));
        }
        let m = Material::STEEL;
        let shear_pa = m.youngs_pa / (2.0 * (1.0 + m.poisson));
        beam.j_m4 = k_t * 2.0 * joint[1] / shear_pa;
    }
    fr.member_le("beam_joint_L", "beam_joint_R", le, beam, up);
    for (n, q) in &pts[2..] {
        for (sd, right) in [("L", false), ("R", true)] {
            let q = if right { mirror_y(*q) } else { *q };
            fr.attach(&format!("{n}_{sd}"), q, le, bracket);
        }
    }
    let structure = fr.beam_nodes();
    if let Some(we) = &g.wheel_end {
        let i = we.inertia_kgm2;
        let ok = we.mass_kg.is_finite()
            && we.mass_kg >= 0.0
            && i.iter().flatten().all(|v| v.is_finite());
        if !ok {
            return Err(GeometryError::new(
                NAME,
                "wheel_end",
                format!(
                    "mass {} kg, inertia {i:?}: expected finite, mass >= 0",
                    we.mass_kg
                ),
            ));
        }
        for (sd, right) in [("L", false), ("R", true)] {
            // Mirroring flips the products with one y index.
            let sgn = |a: usize, b: usize| {
                if right && ((a == 1) ^ (b == 1)) {
                    -1.0
                } else {
                    1.0
                }
            };
            fr.mesh.point_masses.push(PointMass {
                node: fr.node_of(&format!("wheel_centre_{sd}")),
                mass_kg: we.mass_kg,
                inertia_kgm2: std::array::from_fn(|a| std::array::from_fn(|b| sgn(a, b) * i[a][b])),
            });
        }
    }
    if let Some(t) = &g.carried_mass {
        carry(NAME, &mut fr.mesh, &structure, t)?;
    }
    let names: Vec<String> = pts
        .iter()
        .flat_map(|(n, _)| [format!("{n}_L"), format!("{n}_R")])
        .collect();
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    Ok(fr.into_component(NAME, &refs))
}
