//! # components: the built-in parametric components of the seed's car
//!
//! The thesis's car (MacPherson front, twist-beam rear) has flexible control arms, struts,
//! subframe, tie rods, BiW and rear axle (Table 2.1). We cannot ship its Nastran models, so
//! these generators build steel components of the same kind and size: the lower control
//! arm as a solid (hexahedra, two bushing eyes and a ball-joint boss, mesh density from
//! about 2k to over 100k DOF), the others as Timoshenko beam structures. Interface nodes
//! are rigid-spider masters (solids) or beam nodes, named after the hard points.
//!
//! [`Fidelity::ThesisScale`] refines each component so that it has at least as many
//! interior DOFs as the mode count of Table 2.1, and [`table_2_1_modes`] gives those counts.
//!
//! ## Fitted to a car's hard points
//! Every component can be built where a vehicle config puts it, with its interface nodes
//! exactly on the hard points: [`lca::build_at`], [`subframe_at`] ([`SubframeGeometry`]),
//! [`twist_beam_at`] ([`TwistBeamGeometry`]) and [`biw_at`] ([`BiwGeometry`]) return a
//! [`Component`]; [`reduce_built`] turns it into a [`Superelement`] (Table 2.1 mode count by
//! default). [`superelement_at_with`] does both from a list of named hard points, as the
//! vehicle layout asks for them. Symmetric parts (subframe, BiW, rear axle) take left-side
//! points and carry both sides' interface nodes (`…_L`, `…_R`). Bodies that carry more
//! than steel (the BiW's trim, powertrain and occupants; a rear axle's wheel ends) take a
//! [`MassTarget`] or [`LumpedMass`]: the component's mass, CG and inertia then equal the
//! config's exactly. `Superelement::fe_dof` is the full model's DOF count (6 per beam node).
//!
//! ## From a mesh file
//! A part can also come from the analyst's own mesh (Abaqus `.inp`, Nastran `.bdf`):
//! [`mesh_part`] ties each hard point to a node set by an RBE2 or RBE3 spider and reduces it
//! the same way. The default car's LCA is such a part: a forged arm of 10-node tetrahedra
//! meshed by Gmsh (`vehicles/meshes/lca_forged.py`), embedded in the binary.

pub mod beams;
pub mod biw;
pub mod biw_study;
pub mod carried_mass;
pub mod lca;
pub mod mesh_part;
pub mod subframe;
pub mod twist_beam;

pub use biw::{BiwGeometry, biw_at};
pub use carried_mass::MassTarget;
pub use subframe::{SubframeGeometry, subframe_at};
pub use twist_beam::{LumpedMass, TwistBeamGeometry, twist_beam_at};

use crate::cb::component::{Component, ComponentError, ReduceOptions, reduce_component};
use crate::fe::{Beam, BeamSection, Material, Mesh};
use crate::superelement::Superelement;

/// How finely a component is meshed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fidelity {
    /// Fast to reduce; for tests and quick studies.
    Coarse,
    /// The recommended mesh.
    Standard,
    /// Enough DOFs to keep the seed's Table 2.1 mode counts.
    ThesisScale,
}

/// The built-in component kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Lca,
    Strut,
    Subframe,
    TieRod,
    Biw,
    RearAxle,
}

impl Kind {
    pub const ALL: [Kind; 6] = [
        Kind::Lca,
        Kind::Strut,
        Kind::Subframe,
        Kind::TieRod,
        Kind::Biw,
        Kind::RearAxle,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Lca => "lca",
            Kind::Strut => "strut",
            Kind::Subframe => "subframe",
            Kind::TieRod => "tie_rod",
            Kind::Biw => "biw",
            Kind::RearAxle => "rear_axle",
        }
    }

    /// Builds the component at the given fidelity.
    pub fn build(self, f: Fidelity) -> Component {
        match self {
            Kind::Lca => lca::build(&lca::LcaParams::for_fidelity(f)),
            Kind::Strut => beams::strut(f),
            Kind::Subframe => beams::subframe(f),
            Kind::TieRod => beams::tie_rod(f),
            Kind::Biw => biw::build(f),
            Kind::RearAxle => beams::twist_beam(f),
        }
    }
}

/// Builds and reduces a built-in component: Craig-Bampton with `n_modes` fixed-interface
/// modes (None = the seed's Table 2.1 count), orthogonalized, with stress shapes.
pub fn superelement(
    kind: Kind,
    f: Fidelity,
    n_modes: Option<usize>,
) -> Result<Superelement, ComponentError> {
    let c = kind.build(f);
    let opts = ReduceOptions {
        n_modes: n_modes.unwrap_or_else(|| table_2_1_modes(kind)),
        ..Default::default()
    };
    reduce_component(&c, &opts)
}

/// Mesh preset names of vehicle configs: `coarse`, `standard` (default) or `thesis`.
pub fn fidelity(mesh: Option<&str>) -> Result<Fidelity, String> {
    match mesh.unwrap_or("standard") {
        "coarse" => Ok(Fidelity::Coarse),
        "standard" => Ok(Fidelity::Standard),
        "thesis" | "thesis-scale" => Ok(Fidelity::ThesisScale),
        other => Err(format!(
            "mesh {other:?}: expected coarse, standard or thesis"
        )),
    }
}

/// Reduces a built component with `n_modes` fixed-interface modes (None = the seed's
/// Table 2.1 count for `kind`), never more than the interior has DOFs.
pub fn reduce_built(
    c: &Component,
    kind: Kind,
    n_modes: Option<usize>,
) -> Result<Superelement, String> {
    let dofs = crate::fe::DofMap::new(&c.mesh).map_err(|e| e.to_string())?;
    let interior = dofs.n_dof().saturating_sub(6 * c.boundary.len());
    let opts = ReduceOptions {
        n_modes: n_modes
            .unwrap_or_else(|| table_2_1_modes(kind))
            .min(interior),
        ..Default::default()
    };
    reduce_component(c, &opts).map_err(|e| e.to_string())
}

/// What a built-in component carries besides its steel, and how the car tunes it (see
/// [`superelement_at_with`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Carried {
    /// The whole component's mass properties (subframe, BiW, rear axle): the difference
    /// to the structure is lumped on its nodes ([`carried_mass::carry`]).
    pub mass: Option<MassTarget>,
    /// Rear axle: hub, brake, wheel and tire at each wheel centre.
    pub wheel_end: Option<LumpedMass>,
    /// Rear axle: the cross beam's torsion rate (N·m/rad), see
    /// [`TwistBeamGeometry::beam_torsion_nmprad`].
    pub beam_torsion_nmprad: Option<f64>,
}

/// [`superelement_at_with`] with steel only.
pub fn superelement_at(
    kind: &str,
    hard_points: &[(&str, [f64; 3])],
    n_modes: Option<usize>,
    mesh: Option<&str>,
) -> Result<Superelement, String> {
    superelement_at_with(kind, hard_points, n_modes, mesh, &Carried::default())
        .map_err(|e| e.to_string())
}

/// Why the built-in library cannot supply a component.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LibraryError {
    /// A component that must carry given mass properties ([`Carried::mass`]) is heavier
    /// than them on its own: its FE structure (and a rear axle's lumped wheel ends) leave
    /// nothing, or less than nothing, to distribute.
    #[error(
        "the FE {component} alone weighs {structure_kg:.2} kg ({wheel_ends_kg:.2} kg of it lumped wheel ends), not less than the {target_kg:.2} kg it must weigh"
    )]
    StructureHeavier {
        component: &'static str,
        /// The FE structure's own mass, wheel ends included (kg).
        structure_kg: f64,
        /// Of which lumped wheel ends (kg; 0 but for the rear axle).
        wheel_ends_kg: f64,
        /// The mass the component must have (kg).
        target_kg: f64,
    },
    /// A part from a mesh file cannot be built: the message names the file or the key
    /// (`hard_points.x`, `surface_set`) at fault.
    #[error("{0}")]
    Mesh(String),
    /// Any other failure (geometry, reduction), described.
    #[error("{0}")]
    Other(String),
}

impl From<String> for LibraryError {
    fn from(s: String) -> Self {
        LibraryError::Other(s)
    }
}

/// Refuses, with the numbers, a mass target the bare component (`target` unset while it was
/// built) already outweighs: [`carried_mass::carry`] would refuse it too, but only in words.
fn check_lighter_than(
    component: &'static str,
    bare: &Component,
    target: Option<&MassTarget>,
    wheel_ends_kg: f64,
) -> Result<(), LibraryError> {
    let Some(t) = target else { return Ok(()) };
    let asm = crate::fe::assembly::assemble(&bare.mesh).map_err(|e| e.to_string())?;
    let own = crate::fe::mass_props::mass_properties(&asm, &bare.mesh.nodes_m);
    if own.mass_kg >= t.mass_kg * (1.0 - 1e-6) {
        return Err(LibraryError::StructureHeavier {
            component,
            structure_kg: own.mass_kg,
            wheel_ends_kg,
            target_kg: t.mass_kg,
        });
    }
    Ok(())
}

/// A built-in flexible component whose interface nodes sit exactly at the given hard points
/// (vehicle frame, m; left side for the symmetric parts, whose right-side nodes are the
/// mirror images), reduced with `n_modes` (None = Table 2.1), orthogonalized, with stress
/// shapes. `mesh` is `coarse`, `standard` (default) or `thesis`. Kinds and hard-point names:
/// - `lca`: `lca_front`, `lca_rear`, `ball_joint` (a hexahedral solid, see [`lca`]).
/// - `tie_rod`, `strut_rod`: exactly two points (16 mm bar, 22 mm piston rod).
/// - `subframe`: `mount` (one or more), `lca_front`, `lca_rear`; any other name is an extra
///   point on a bracket (e.g. `tie_rod_inner`, `arb_bearing`). See [`subframe::subframe_at`].
/// - `biw`: `subframe_mount` (one or more), `strut_top`, `rear_pivot`, `rear_spring_upper`,
///   `rear_damper_upper`; others are extra points. See [`biw::biw_at`].
/// - `rear_axle` (or `twist_beam`): `pivot`, `wheel_centre`, `beam_centre`, `spring_lower`
///   (or `spring_seat`), `damper_lower` (or `damper_mount`); others are extra points.
///   See [`twist_beam::twist_beam_at`].
///
/// Boundary nodes are named `{point}_L` / `{point}_R` (repeated names get an index) for the
/// symmetric parts, and keep the caller's names for the others.
pub fn superelement_at_with(
    kind: &str,
    hard_points: &[(&str, [f64; 3])],
    n_modes: Option<usize>,
    mesh: Option<&str>,
    carried: &Carried,
) -> Result<Superelement, LibraryError> {
    let f = fidelity(mesh)?;
    let point = |name: &str| {
        hard_points
            .iter()
            .find(|(n, _)| *n == name)
            .map(|p| p.1)
            .ok_or_else(|| format!("component `{kind}` needs hard point `{name}`"))
    };
    let all = |name: &str| -> Vec<[f64; 3]> {
        hard_points
            .iter()
            .filter(|(n, _)| *n == name)
            .map(|p| p.1)
            .collect()
    };
    let extras = |known: &[&str]| -> Vec<(String, [f64; 3])> {
        hard_points
            .iter()
            .filter(|(n, _)| !known.contains(n))
            .map(|(n, p)| (n.to_string(), *p))
            .collect()
    };
    let (comp, table) = match kind {
        "lca" => {
            let names = ["lca_front", "lca_rear", "ball_joint"];
            let c = lca::build_at(
                &lca::LcaParams::for_fidelity(f),
                point(names[0])?,
                point(names[1])?,
                point(names[2])?,
                names,
            )?;
            (c, Kind::Lca)
        }
        "tie_rod" | "strut_rod" => {
            if hard_points.len() != 2 {
                return Err(format!(
                    "component `{kind}` takes exactly two hard points, got {}",
                    hard_points.len()
                )
                .into());
            }
            let section = if kind == "tie_rod" {
                BeamSection::tube(0.016, 0.008)
            } else {
                BeamSection::tube(0.022, 0.011)
            };
            let mut fr = Frame::default();
            fr.joint(hard_points[0].0, hard_points[0].1);
            fr.joint(hard_points[1].0, hard_points[1].1);
            fr.member(
                hard_points[0].0,
                hard_points[1].0,
                per_member(f, 8, 20, 60),
                section,
                [0.0, 0.0, 1.0],
            );
            (
                fr.into_component(kind, &[hard_points[0].0, hard_points[1].0]),
                Kind::TieRod,
            )
        }
        "subframe" => {
            let g = subframe::SubframeGeometry {
                body_mounts_m: all("mount"),
                lca_front_m: point("lca_front")?,
                lca_rear_m: point("lca_rear")?,
                extra_points_m: extras(&["mount", "lca_front", "lca_rear"]),
                carried_mass: None,
            };
            let bare = subframe::subframe_at(&g, f).map_err(|e| e.to_string())?;
            check_lighter_than("subframe", &bare, carried.mass.as_ref(), 0.0)?;
            let g = subframe::SubframeGeometry {
                carried_mass: carried.mass,
                ..g
            };
            (
                subframe::subframe_at(&g, f).map_err(|e| e.to_string())?,
                Kind::Subframe,
            )
        }
        "biw" => {
            let g = biw::BiwGeometry {
                subframe_mounts_m: all("subframe_mount"),
                strut_top_m: point("strut_top")?,
                rear_pivot_m: point("rear_pivot")?,
                rear_spring_upper_m: point("rear_spring_upper")?,
                rear_damper_upper_m: point("rear_damper_upper")?,
                extra_points_m: extras(&[
                    "subframe_mount",
                    "strut_top",
                    "rear_pivot",
                    "rear_spring_upper",
                    "rear_damper_upper",
                ]),
                // The car's body (a mass target given) is glazed and carries its masses;
                // without a target it is the bare BiW.
                glazing: carried.mass.is_some(),
                carried_mass: None,
            };
            let bare = biw::biw_at(&g, f).map_err(|e| e.to_string())?;
            check_lighter_than("body-in-white", &bare, carried.mass.as_ref(), 0.0)?;
            let g = biw::BiwGeometry {
                carried_mass: carried.mass,
                ..g
            };
            (biw::biw_at(&g, f).map_err(|e| e.to_string())?, Kind::Biw)
        }
        "rear_axle" | "twist_beam" => {
            let either = |a: &str, b: &str| point(a).or_else(|_| point(b));
            let g = twist_beam::TwistBeamGeometry {
                pivot_m: point("pivot")?,
                wheel_centre_m: point("wheel_centre")?,
                beam_centre_m: point("beam_centre")?,
                spring_seat_m: either("spring_lower", "spring_seat")?,
                damper_mount_m: either("damper_lower", "damper_mount")?,
                extra_points_m: extras(&[
                    "pivot",
                    "wheel_centre",
                    "beam_centre",
                    "spring_lower",
                    "spring_seat",
                    "damper_lower",
                    "damper_mount",
                ]),
                wheel_end: carried.wheel_end,
                beam_torsion_nmprad: carried.beam_torsion_nmprad,
                carried_mass: None,
            };
            let bare = twist_beam::twist_beam_at(&g, f).map_err(|e| e.to_string())?;
            let wheel_ends_kg = 2.0 * carried.wheel_end.map_or(0.0, |w| w.mass_kg);
            check_lighter_than("rear axle", &bare, carried.mass.as_ref(), wheel_ends_kg)?;
            let g = twist_beam::TwistBeamGeometry {
                carried_mass: carried.mass,
                ..g
            };
            (
                twist_beam::twist_beam_at(&g, f).map_err(|e| e.to_string())?,
                Kind::RearAxle,
            )
        }
        other => {
            return Err(format!(
                "no built-in flexible `{other}` at arbitrary hard points (available: lca, tie_rod, strut_rod, subframe, biw, rear_axle); set model = \"rigid\""
            )
            .into());
        }
    };
    Ok(reduce_built(&comp, table, n_modes)?)
}

/// Number of modes of each flexible body in the seed's vehicle model (Table 2.1).
pub fn table_2_1_modes(kind: Kind) -> usize {
    match kind {
        Kind::Lca => 318,
        Kind::Strut => 330,
        Kind::Subframe => 426,
        Kind::TieRod => 318,
        Kind::Biw => 558,
        Kind::RearAxle => 360,
    }
}

/// Beam-structure builder: named joints, straight members split into elements.
#[derive(Debug, Default)]
pub(crate) struct Frame {
    pub mesh: Mesh,
    pub joints: Vec<(String, usize)>,
}

impl Frame {
    pub fn joint(&mut self, name: &str, p: [f64; 3]) -> usize {
        let n = self.mesh.add_node(p);
        self.joints.push((name.to_string(), n));
        n
    }

    pub fn node_of(&self, name: &str) -> usize {
        self.joints
            .iter()
            .find(|(n, _)| n == name)
            .map(|j| j.1)
            .expect("joint defined before use")
    }

    /// A member between two joints in `n_el` elements; `up` orients local y.
    pub fn member(&mut self, a: &str, b: &str, n_el: usize, section: BeamSection, up: [f64; 3]) {
        let (na, nb) = (self.node_of(a), self.node_of(b));
        let (pa, pb) = (self.mesh.nodes_m[na], self.mesh.nodes_m[nb]);
        let n_el = n_el.max(1);
        let axis = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
        let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        // An orientation that is not along the axis.
        let dot = (up[0] * axis[0] + up[1] * axis[1] + up[2] * axis[2]).abs() / len;
        let orient = if dot > 0.99 { [1.0, 0.0, 0.0] } else { up };
        let orient = if dot > 0.99 && axis[0].abs() / len > 0.9 {
            [0.0, 1.0, 0.0]
        } else {
            orient
        };
        let mut prev = na;
        for e in 1..=n_el {
            let next = if e == n_el {
                nb
            } else {
                let s = e as f64 / n_el as f64;
                self.mesh.add_node([
                    pa[0] + s * axis[0],
                    pa[1] + s * axis[1],
                    pa[2] + s * axis[2],
                ])
            };
            self.mesh.beams.push(Beam {
                nodes: [prev, next],
                section,
                material: Material::STEEL,
                orientation: orient,
            });
            prev = next;
        }
    }

    /// The component with the listed joints as interface nodes.
    pub fn into_component(self, name: &str, boundary: &[&str]) -> Component {
        let b = boundary
            .iter()
            .map(|n| (n.to_string(), self.node_of(n)))
            .collect();
        Component {
            name: name.to_string(),
            mesh: self.mesh,
            boundary: b,
        }
    }
}

impl Frame {
    /// A member between two joints split into elements no longer than `le_m`.
    pub fn member_le(&mut self, a: &str, b: &str, le_m: f64, section: BeamSection, up: [f64; 3]) {
        let (pa, pb) = (
            self.mesh.nodes_m[self.node_of(a)],
            self.mesh.nodes_m[self.node_of(b)],
        );
        let n_el = (dist3(pa, pb) / le_m).ceil().max(1.0) as usize;
        self.member(a, b, n_el, section, up);
    }

    /// Ties a hard point that lies off the frame to it: a joint exactly at `p` and bracket
    /// members (a welded or bolted bracket, `section`) to the nearest frame node and to the
    /// next nearest one that does not lie on the same line through `p`, so the bracket is a
    /// triangle with the frame, not a cantilever. A point on a node reuses it. Returns the node.
    pub fn attach(&mut self, name: &str, p: [f64; 3], le_m: f64, section: BeamSection) -> usize {
        let candidates: Vec<usize> = (0..self.mesh.nodes_m.len()).collect();
        let by_dist = |fr: &Frame| {
            let mut c: Vec<(f64, usize)> = candidates
                .iter()
                .map(|&i| (dist3(p, fr.mesh.nodes_m[i]), i))
                .collect();
            c.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            c
        };
        let near = by_dist(self);
        if let Some(&(d, i)) = near.first()
            && d < 1e-9
        {
            self.joints.push((name.to_string(), i));
            return i;
        }
        let n = self.joint(name, p);
        let Some(&(_, first)) = near.first() else {
            return n;
        };
        let anchor_name = format!("{name}~bracket0");
        self.joints.push((anchor_name.clone(), first));
        self.member_le(&anchor_name, name, le_m, section, [0.0, 0.0, 1.0]);
        let d1 = sub3(self.mesh.nodes_m[first], p);
        let second = near.iter().skip(1).find(|&&(d, i)| {
            let d2 = sub3(self.mesh.nodes_m[i], p);
            let c = dot3(d1, d2) / (norm3(d1) * d);
            // Not on the line through p and the first anchor, and not much farther than
            // needed (a long bracket would be a soft spring, not a bracket).
            c.abs() < 0.94 && d < 4.0 * norm3(d1) + 0.1
        });
        if let Some(&(_, second)) = second {
            let anchor_name = format!("{name}~bracket1");
            self.joints.push((anchor_name.clone(), second));
            self.member_le(&anchor_name, name, le_m, section, [0.0, 0.0, 1.0]);
        }
        n
    }

    /// Structural nodes (every node that carries a beam).
    pub fn beam_nodes(&self) -> Vec<usize> {
        let mut on = vec![false; self.mesh.nodes_m.len()];
        for b in &self.mesh.beams {
            b.nodes.iter().for_each(|&a| on[a] = true);
        }
        (0..on.len()).filter(|&a| on[a]).collect()
    }
}

pub(crate) fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}
pub(crate) fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm3(sub3(a, b))
}
pub(crate) fn mirror_y(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[1], p[2]]
}

/// A hard-point geometry a component cannot be built from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{component} geometry: `{field}`: {message}")]
pub struct GeometryError {
    pub component: &'static str,
    pub field: String,
    pub message: String,
}

impl GeometryError {
    pub(crate) fn new(
        component: &'static str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        GeometryError {
            component,
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Checks a set of named hard points: finite, left-side ones at y > `min_y`, and no two
/// closer than `min_gap_m` (two interface nodes at one place cannot be told apart).
pub(crate) fn check_points(
    component: &'static str,
    pts: &[(String, [f64; 3])],
    left_side: bool,
    min_gap_m: f64,
) -> Result<(), GeometryError> {
    for (name, p) in pts {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(GeometryError::new(
                component,
                name.clone(),
                format!("{p:?}: coordinates must be finite"),
            ));
        }
        if left_side && p[1] < 0.02 {
            return Err(GeometryError::new(
                component,
                name.clone(),
                format!(
                    "y = {} m: left-side hard points need y >= 0.02 m (the right side is their mirror image)",
                    p[1]
                ),
            ));
        }
    }
    for (i, (na, pa)) in pts.iter().enumerate() {
        for (nb, pb) in &pts[i + 1..] {
            let d = dist3(*pa, *pb);
            if d < min_gap_m {
                return Err(GeometryError::new(
                    component,
                    nb.clone(),
                    format!(
                        "{d:.4} m from `{na}`: interface points must be at least {min_gap_m} m apart"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Elements per member for a fidelity (coarse, standard, thesis-scale).
pub(crate) fn per_member(f: Fidelity, c: usize, s: usize, t: usize) -> usize {
    match f {
        Fidelity::Coarse => c,
        Fidelity::Standard => s,
        Fidelity::ThesisScale => t,
    }
}

#[cfg(test)]
mod tests;
