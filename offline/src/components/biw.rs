//! Body-in-white as a beam frame fitted to a car's hard points: front rails, sills, A/B/C
//! pillars, roof rails, cross members, tunnel and shock towers of thin-walled box sections.
//!
//! The frame is a template of stations along the car (bumper, strut tower, dash, B pillar,
//! rear axle, rear end) mapped onto the car: the strut tops and the rear-axle pivot bushings
//! fix the two axle stations, the stretch between them scales, the overhangs keep their
//! length. The suspension's body points then replace template joints (strut tops on the
//! towers, frontmost and rearmost subframe mounts on the front rails, axle pivots, spring
//! and damper tops on the rear rails and towers); further points are tied to the nearest
//! frame nodes by brackets. Left-side points are given, the right side is their mirror.
//!
//! Mass: the panels' steel is smeared onto the members (density raised by
//! [`PANEL_MASS_FACTOR`]). In the car the body also carries trim, glazing, powertrain and
//! occupants: with [`BiwGeometry::carried_mass`] set to the config's sprung-body mass
//! properties, the difference is lumped on the frame nodes ([`super::carried_mass`]) so the
//! component's mass, CG and inertia equal the config's. Sections are sized so that the
//! first free global modes (torsion, bending) of the loaded body fall in the seed's
//! Table 5.1 range (30–66 Hz); the bare frame's lie higher.
//!
//! Boundary (interface) nodes sit exactly on the points, in this order: each subframe
//! mount (`subframe_mount{i}_L/R`), `strut_top_L/R`, `rear_pivot_L/R`,
//! `rear_spring_upper_L/R`, `rear_damper_upper_L/R`, then each extra point (`{name}_L/R`).

use super::carried_mass::{MassTarget, carry};
use super::{Fidelity, Frame, GeometryError, check_points, dist3, mirror_y};
use crate::cb::component::Component;
use crate::fe::{BeamSection, Material};

/// Panel mass smeared on the frame: the frame's steel density is raised by this factor.
pub const PANEL_MASS_FACTOR: f64 = 2.2;

/// Scale of the members' outer section dimensions: the stiffness (∝ scale³ at a given wall)
/// that keeps a body carrying its trim, powertrain and occupants (about 3× the bare frame's
/// mass) in Table 5.1's frequency range.
pub const SECTION_SCALE: f64 = 1.5;

/// The body's hard points (left side, vehicle frame: x forward, y left, z up; m).
#[derive(Clone, Debug, PartialEq)]
pub struct BiwGeometry {
    /// Subframe-to-body mounts (at least one).
    pub subframe_mounts_m: Vec<[f64; 3]>,
    /// Front strut top mounts.
    pub strut_top_m: [f64; 3],
    /// Rear-axle pivot bushings, upper spring seats and upper damper mounts.
    pub rear_pivot_m: [f64; 3],
    pub rear_spring_upper_m: [f64; 3],
    pub rear_damper_upper_m: [f64; 3],
    /// Further named points on the body (jack points, rig attachments), left side.
    pub extra_points_m: Vec<(String, [f64; 3])>,
    /// Sprung-body mass properties the flexible body must have (None: bare frame).
    pub carried_mass: Option<MassTarget>,
}

impl BiwGeometry {
    /// The reference body of the fixed-geometry builder: the default car's body points.
    pub fn reference() -> Self {
        BiwGeometry {
            subframe_mounts_m: vec![[0.25, 0.42, 0.25], [-0.40, 0.45, 0.26]],
            strut_top_m: [-0.020, 0.590, 0.790],
            rear_pivot_m: [-2.180, 0.650, 0.330],
            rear_spring_upper_m: [-2.560, 0.560, 0.450],
            rear_damper_upper_m: [-2.780, 0.620, 0.600],
            extra_points_m: vec![],
            carried_mass: None,
        }
    }

    /// Left-side interface points in boundary order.
    fn points(&self) -> Vec<(String, [f64; 3])> {
        let mut v: Vec<(String, [f64; 3])> = self
            .subframe_mounts_m
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("subframe_mount{i}"), *p))
            .collect();
        v.push(("strut_top".into(), self.strut_top_m));
        v.push(("rear_pivot".into(), self.rear_pivot_m));
        v.push(("rear_spring_upper".into(), self.rear_spring_upper_m));
        v.push(("rear_damper_upper".into(), self.rear_damper_upper_m));
        v.extend(self.extra_points_m.iter().cloned());
        v
    }
}

/// Target element length per fidelity (m).
fn element_length(f: Fidelity) -> f64 {
    match f {
        Fidelity::Coarse => 0.35,
        Fidelity::Standard => 0.15,
        Fidelity::ThesisScale => 0.08,
    }
}

/// Template stations: distance rearward from the front bumper (m) of the strut tower and
/// of the rear-axle pivot, between which the template stretches to fit the car.
const U_STRUT: f64 = 0.75;
const U_PIVOT: f64 = 3.35;

/// Template joints (left side): name, (u rearward from the bumper, y, z).
const JOINTS: [(&str, [f64; 3]); 18] = [
    ("bumper", [0.15, 0.50, 0.45]),
    ("strut_rail", [0.75, 0.50, 0.45]),
    ("subframe_front", [0.55, 0.45, 0.35]),
    ("dash", [1.05, 0.50, 0.35]),
    ("subframe_rear", [1.25, 0.45, 0.25]),
    ("strut_top", [0.75, 0.55, 0.85]),
    ("sill_front", [1.05, 0.75, 0.25]),
    ("cowl", [1.10, 0.70, 0.95]),
    ("roof_front", [1.80, 0.65, 1.38]),
    ("sill_b", [2.30, 0.75, 0.25]),
    ("roof_b", [2.35, 0.68, 1.38]),
    ("roof_rear", [3.20, 0.65, 1.36]),
    ("sill_rear", [3.40, 0.75, 0.25]),
    ("c_base", [3.90, 0.72, 0.85]),
    ("axle_pivot", [3.35, 0.62, 0.30]),
    ("spring_seat", [3.75, 0.55, 0.35]),
    ("damper_top", [3.85, 0.58, 0.60]),
    ("rear_end", [4.30, 0.55, 0.45]),
];

/// Builds the body at the given hard points.
pub fn biw_at(g: &BiwGeometry, f: Fidelity) -> Result<Component, GeometryError> {
    const NAME: &str = "biw";
    if g.subframe_mounts_m.is_empty() {
        return Err(GeometryError::new(
            NAME,
            "subframe_mounts_m",
            "at least one subframe mount is needed",
        ));
    }
    let pts = g.points();
    check_points(NAME, &pts, true, 0.01)?;
    let (xs, xp) = (g.strut_top_m[0], g.rear_pivot_m[0]);
    if xs - xp < 1.0 {
        return Err(GeometryError::new(
            NAME,
            "rear_pivot_m",
            format!("x = {xp} m is not at least 1 m behind the strut top (x = {xs} m)"),
        ));
    }
    // u (rearward from the bumper) → vehicle x: overhangs keep their length, the stretch
    // between the axle stations scales.
    let map_x = |u: f64| {
        if u <= U_STRUT {
            xs + (U_STRUT - u)
        } else if u >= U_PIVOT {
            xp - (u - U_PIVOT)
        } else {
            xs + (u - U_STRUT) / (U_PIVOT - U_STRUT) * (xp - xs)
        }
    };
    // The suspension points that take over template joints.
    let mut mounts: Vec<usize> = (0..g.subframe_mounts_m.len()).collect();
    mounts.sort_by(|&a, &b| g.subframe_mounts_m[b][0].total_cmp(&g.subframe_mounts_m[a][0]));
    let mut replaced: Vec<(&str, String)> = vec![
        ("strut_top", "strut_top".into()),
        ("axle_pivot", "rear_pivot".into()),
        ("spring_seat", "rear_spring_upper".into()),
        ("damper_top", "rear_damper_upper".into()),
        ("subframe_front", format!("subframe_mount{}", mounts[0])),
    ];
    if mounts.len() > 1 {
        replaced.push((
            "subframe_rear",
            format!("subframe_mount{}", mounts[mounts.len() - 1]),
        ));
    }
    let le = element_length(f);
    let mat = Material {
        density_kgm3: Material::STEEL.density_kgm3 * PANEL_MASS_FACTOR,
        ..Material::STEEL
    };
    // Outer dimensions scaled by SECTION_SCALE, walls as drawn: a member stands for its
    // panel's closed section, sized for a loaded body.
    let boxs =
        |b: f64, h: f64, t: f64| BeamSection::box_section(SECTION_SCALE * b, SECTION_SCALE * h, t);
    let sill = boxs(0.10, 0.16, 0.0018);
    let rail = boxs(0.08, 0.12, 0.0018);
    let pillar = boxs(0.08, 0.12, 0.0015);
    let roof = boxs(0.07, 0.09, 0.0012);
    let cross = boxs(0.08, 0.08, 0.0012);
    let tower = boxs(0.07, 0.07, 0.0020);
    let bracket = BeamSection::box_section(0.06, 0.06, 0.0020);
    let mut fr = Frame::default();
    let mut taken: Vec<String> = Vec::new();
    for (s, right) in [("l", false), ("r", true)] {
        let side = |p: [f64; 3]| if right { mirror_y(p) } else { p };
        for (name, [u, y, z]) in JOINTS {
            let p = match replaced.iter().find(|r| r.0 == name) {
                Some((_, hp)) => {
                    let q = pts.iter().find(|(n, _)| n == hp).expect("named point").1;
                    if !right {
                        taken.push(hp.clone());
                    }
                    side(q)
                }
                None => side([map_x(u), y, z]),
            };
            fr.joint(&format!("{s}_{name}"), p);
        }
    }
    for c in ["tunnel_front", "tunnel_b", "tunnel_rear"] {
        let u = match c {
            "tunnel_front" => 1.05,
            "tunnel_b" => 2.30,
            _ => 3.40,
        };
        fr.joint(c, [map_x(u), 0.0, 0.30]);
    }
    // Template joints displaced onto hard points must stay apart from the others.
    for (i, (na, a)) in fr.joints.iter().enumerate() {
        for (nb, b) in &fr.joints[i + 1..] {
            if dist3(fr.mesh.nodes_m[*a], fr.mesh.nodes_m[*b]) < 0.02 {
                return Err(GeometryError::new(
                    NAME,
                    "hard points",
                    format!(
                        "frame joints `{na}` and `{nb}` fall within 20 mm of each other: the hard points do not fit the body template"
                    ),
                ));
            }
        }
    }
    let side_members: [(&str, &str, BeamSection); 22] = [
        ("bumper", "subframe_front", rail),
        ("subframe_front", "strut_rail", rail),
        ("strut_rail", "dash", rail),
        ("dash", "subframe_rear", rail),
        ("subframe_rear", "sill_b", rail),
        ("dash", "sill_front", rail),
        ("strut_rail", "strut_top", tower),
        ("strut_top", "cowl", tower),
        ("sill_front", "cowl", pillar),
        ("cowl", "roof_front", pillar),
        ("sill_front", "sill_b", sill),
        ("sill_b", "sill_rear", sill),
        ("sill_b", "roof_b", pillar),
        ("roof_front", "roof_b", roof),
        ("roof_b", "roof_rear", roof),
        ("roof_rear", "c_base", pillar),
        ("sill_rear", "c_base", pillar),
        ("sill_rear", "axle_pivot", rail),
        ("axle_pivot", "spring_seat", rail),
        ("spring_seat", "rear_end", rail),
        ("spring_seat", "damper_top", tower),
        ("damper_top", "c_base", tower),
    ];
    let cross_members: [(&str, &str, BeamSection); 15] = [
        ("l_bumper", "r_bumper", cross),
        ("l_cowl", "r_cowl", cross),
        ("l_roof_front", "r_roof_front", roof),
        ("l_roof_b", "r_roof_b", roof),
        ("l_roof_rear", "r_roof_rear", roof),
        ("l_c_base", "r_c_base", cross),
        ("l_rear_end", "r_rear_end", cross),
        ("l_sill_front", "tunnel_front", cross),
        ("tunnel_front", "r_sill_front", cross),
        ("l_sill_b", "tunnel_b", cross),
        ("tunnel_b", "r_sill_b", cross),
        ("l_sill_rear", "tunnel_rear", cross),
        ("tunnel_rear", "r_sill_rear", cross),
        ("tunnel_front", "tunnel_b", rail),
        ("tunnel_b", "tunnel_rear", rail),
    ];
    let up = [0.0, 0.0, 1.0];
    for s in ["l", "r"] {
        for (a, b, sec) in side_members {
            fr.member_le(&format!("{s}_{a}"), &format!("{s}_{b}"), le, sec, up);
        }
    }
    for (a, b, sec) in cross_members {
        fr.member_le(a, b, le, sec, up);
    }
    // Interface names: template joints that took a hard point, brackets for the rest.
    let mut names = Vec::new();
    for (n, p) in &pts {
        for (s, right) in [("l", false), ("r", true)] {
            let iface = format!("{n}_{}", if right { "R" } else { "L" });
            if taken.contains(n) {
                let tj = replaced.iter().find(|r| &r.1 == n).expect("taken").0;
                let node = fr.node_of(&format!("{s}_{tj}"));
                fr.joints.push((iface.clone(), node));
            } else {
                let q = if right { mirror_y(*p) } else { *p };
                fr.attach(&iface, q, le, bracket);
            }
            names.push(iface);
        }
    }
    for beam in fr.mesh.beams.iter_mut() {
        beam.material = mat;
    }
    let structure = fr.beam_nodes();
    if let Some(t) = &g.carried_mass {
        carry(NAME, &mut fr.mesh, &structure, t)?;
    }
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    Ok(fr.into_component(NAME, &refs))
}

/// The reference body (bare frame) at a fidelity.
pub fn build(f: Fidelity) -> Component {
    biw_at(&BiwGeometry::reference(), f).expect("the reference body geometry is valid")
}
