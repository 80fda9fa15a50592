//! From the vehicle config to the linear structure: the parts of a MacPherson front and a
//! twist-beam rear, the elastic elements between them, and the points where the nonlinear
//! elements (tires, dampers, stops) and the rig act.
//!
//! Topology (left side; the right is mirrored):
//! - body ←4 bushings→ subframe; subframe ←front and rear bushings→ LCA ←ball joint→ knuckle;
//!   body ←top mount→ strut rod ←rod guide (cylindrical joint)→ knuckle (strut tube);
//!   coil spring body (top mount) → lower seat on the knuckle; tie rod subframe → knuckle;
//!   anti-roll bar between the two knuckles' drop-link points, relative to the subframe.
//! - body ←pivot bushing→ trailing arm (with hub and wheel); the twist beam joins the two arms
//!   at the beam centre (stiff in bending, soft in torsion); coil spring body → arm.
//! - Tires are not in the free structure: they are the plant's nonlinear elements. Their
//!   linear contact stiffness is kept apart ([`Layout::tire_springs`]) for the static
//!   equilibrium (the car standing on its tires) and the on-tire modal analysis: vertical
//!   and lateral at the contact point, longitudinal at the wheel centre (the wheel spins on
//!   its bearing, so the carrier's pitch does not drag the contact patch).
//!
//! The wheel's spin is not a structural DOF (it follows from rolling in the plant); wheel,
//! tire and brake masses belong to the knuckle or trailing arm.

use super::config::{
    BushingConfig, BushingMaterial, ComponentModel, DamperTable, PartConfig, StopConfig,
    VehicleConfig,
};
use super::structure::{
    Element, Material, Row, Structure, StructureError, bushing_axes, mirror_superelement,
};
use crate::components::{Carried, LibraryError, LumpedMass, MassTarget};
use crate::superelement::Superelement;

/// Supplies Craig-Bampton superelements for components marked `model = "flexible"`.
pub trait ComponentLibrary {
    /// A superelement for the LEFT-side component `kind` ("lca", "subframe", ...) with
    /// boundary nodes at the given named hard points (vehicle frame, m).
    fn superelement(&self, request: &ComponentRequest<'_>) -> Result<Superelement, LibraryError>;
}

/// What the layout asks of the component library.
#[derive(Clone, Debug)]
pub struct ComponentRequest<'a> {
    pub kind: &'a str,
    pub hard_points: Vec<(&'static str, [f64; 3])>,
    pub modes: Option<usize>,
    pub mesh: Option<&'a str>,
    /// The part is built from this mesh file instead of the built-in generator.
    pub mesh_part: Option<crate::components::mesh_part::MeshPart<'a>>,
    /// Mass properties the whole component must have in the car (body, subframe, rear
    /// axle: the config's, carried as non-structural mass); `None` = steel only.
    pub mass: Option<MassTarget>,
    /// A twist-beam axle's wheel end (hub, brake, wheel, tire) lumped at each wheel centre.
    pub wheel_end: Option<LumpedMass>,
    /// A twist-beam axle's beam torsion rate (N·m/rad): the rigid model's beam-joint rate.
    pub beam_torsion_nmprad: Option<f64>,
}

/// The built-in FE components (`offline::components`): LCA, strut rod, tie rod, subframe,
/// BiW and twist-beam axle meshed at the requested hard points, Craig-Bampton reduced and
/// orthogonalized.
#[derive(Clone, Copy, Debug, Default)]
pub struct BuiltinComponents;

impl ComponentLibrary for BuiltinComponents {
    fn superelement(&self, request: &ComponentRequest<'_>) -> Result<Superelement, LibraryError> {
        if let Some(part) = &request.mesh_part {
            // The body and the subframe carry the config's mass properties on the mesh as
            // they do on the built-in structure. The twist-beam axle is built to the rigid
            // model's beam-joint torsion rate and carries the wheel ends; a mesh brings its
            // own torsion stiffness, and which of its nodes the wheel end sits on is not
            // said by the config, so a mesh axle is still refused.
            if request.wheel_end.is_some() || request.beam_torsion_nmprad.is_some() {
                return Err(LibraryError::Other(format!(
                    "`{}` from a mesh file: this part is tuned to the config's beam torsion rate and carries its wheel ends on the FE structure, which a mesh part does not do (its torsion stiffness is the mesh's own); mesh files are for lca, tie_rod, strut_rod, subframe and body",
                    request.kind
                )));
            }
            return crate::components::mesh_part::superelement_from_mesh_with(
                request.kind,
                &request.hard_points,
                request.modes,
                part,
                request.mass.as_ref(),
            )
            .map_err(LibraryError::Mesh);
        }
        crate::components::superelement_at_with(
            request.kind,
            &request.hard_points,
            request.modes,
            request.mesh,
            &crate::components::Carried {
                mass: request.mass,
                wheel_end: request.wheel_end,
                beam_torsion_nmprad: request.beam_torsion_nmprad,
            },
        )
    }
}

/// A library that has no flexible components: every component must be rigid.
#[derive(Clone, Copy, Debug, Default)]
pub struct RigidOnly;

impl ComponentLibrary for RigidOnly {
    fn superelement(&self, request: &ComponentRequest<'_>) -> Result<Superelement, LibraryError> {
        Err(LibraryError::Other(format!(
            "no flexible `{}` component is available in this build; set model = \"rigid\"",
            request.kind
        )))
    }
}

/// Why the layout cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    #[error("{field}: {message}")]
    Component { field: String, message: String },
    #[error(transparent)]
    Structure(#[from] StructureError),
    #[error(transparent)]
    MassBelowStructure(#[from] MassBelowStructure),
}

/// A flexible part must weigh what the config says (the BiW, subframe and twist-beam axle
/// carry the difference to their FE structure as distributed mass), but its FE structure
/// alone is heavier: the config's mass is below the part as built.
#[derive(Debug, Clone, PartialEq)]
pub struct MassBelowStructure {
    /// The config's part (`body`, `subframe`, `rear.arm`); its `mass_kg` is what to change.
    pub part_field: String,
    /// The FE component ("subframe", "body-in-white", "rear axle").
    pub component: &'static str,
    /// `{part_field}.mass_kg` (kg).
    pub config_kg: f64,
    /// What the whole FE component must weigh: `config_kg`, or both arms for the axle (kg).
    pub target_kg: f64,
    /// The FE component's own mass, wheel ends included (kg).
    pub structure_kg: f64,
    /// Of which the rear axle's two lumped wheel ends (kg; 0 for the others).
    pub wheel_ends_kg: f64,
}

impl std::fmt::Display for MassBelowStructure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let field = format!("{}.mass_kg", self.part_field);
        let model = format!("{}.model", self.part_field);
        if self.wheel_ends_kg > 0.0 {
            write!(
                f,
                "{field} {:.1} kg (both arms: {:.1} kg) is below the FE {}'s own {:.1} kg ({:.1} kg of steel and two wheel ends of rear.wheel_end_mass_kg {:.1} kg); raise {field} above {:.1} kg, lower rear.wheel_end_mass_kg, or set {model} = \"rigid\"",
                self.config_kg,
                self.target_kg,
                self.component,
                self.structure_kg,
                self.structure_kg - self.wheel_ends_kg,
                0.5 * self.wheel_ends_kg,
                self.config_kg * self.structure_kg / self.target_kg,
            )
        } else {
            write!(
                f,
                "{field} {:.1} kg is below the FE {}'s own steel {:.1} kg (the flexible part carries the difference as distributed mass); raise {field} above {:.1} kg or set {model} = \"rigid\"",
                self.config_kg, self.component, self.structure_kg, self.structure_kg,
            )
        }
    }
}

impl std::error::Error for MassBelowStructure {}

/// Kind of an output point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    WheelCentre,
    TireContact,
    DamperEnd,
    Actuator,
    Other,
    /// A body accelerometer sensing along the direction.
    Accelerometer(rt_core::model::Direction),
}

/// A named material point of a part.
#[derive(Clone, Debug)]
pub struct OutputPoint {
    pub name: String,
    pub kind: PointKind,
    pub part: usize,
    pub position_m: [f64; 3],
    /// Where the point is held on a flexible part: the interface node it moves rigidly
    /// with (the tire contact point with its wheel centre); the point itself otherwise.
    pub anchor_m: [f64; 3],
}

/// A wheel of the car.
#[derive(Clone, Debug)]
pub struct WheelInfo {
    pub name: String,
    /// Index into [`Layout::points`] of the wheel centre and of the tire contact point.
    pub centre: usize,
    pub contact: usize,
}

/// A damper (with its stops) between two output points.
#[derive(Clone, Debug)]
pub struct DamperInfo {
    pub name: String,
    /// Upper (body side) and lower (wheel side) end: indices into [`Layout::points`].
    pub upper: usize,
    pub lower: usize,
    /// Unit axis from lower to upper.
    pub axis: [f64; 3],
    pub table: DamperTable,
    pub bump: StopConfig,
    pub rebound: StopConfig,
}

/// The linear structure with everything the model file needs to know about it.
#[derive(Clone, Debug)]
pub struct Layout {
    pub structure: Structure,
    /// Linear tire contact springs (vertical, longitudinal, lateral per wheel).
    pub tire_springs: Vec<Element>,
    pub points: Vec<OutputPoint>,
    pub wheels: Vec<WheelInfo>,
    pub dampers: Vec<DamperInfo>,
    /// Indices of flexible parts.
    pub flexible_parts: Vec<usize>,
    pub wheelbase_m: f64,
    pub track_front_m: f64,
    pub track_rear_m: f64,
}

fn mirror(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[1], p[2]]
}

fn inertia_tensor(p: &PartConfig, right: bool) -> [[f64; 3]; 3] {
    let [ixx, iyy, izz] = p.inertia_kgm2;
    let [mut ixy, mut iyz, izx] = p.products_kgm2;
    if right {
        ixy = -ixy;
        iyz = -iyz;
    }
    [[ixx, -ixy, -izx], [-ixy, iyy, -iyz], [-izx, -iyz, izz]]
}

/// The config's mass properties of a part (left side).
fn mass_target(p: &PartConfig) -> MassTarget {
    MassTarget {
        mass_kg: p.mass_kg,
        cg_m: p.cg_m,
        inertia_kgm2: inertia_tensor(p, false),
    }
}

/// The mass properties of a left-side part and its mirror image together (the two
/// trailing arms of a twist-beam axle as one part): CG on the centre plane, inertia about it
/// by the parallel-axis theorem.
pub(crate) fn pair_mass_target(p: &PartConfig) -> MassTarget {
    let m = p.mass_kg;
    let [x, y, z] = p.cg_m;
    let l = inertia_tensor(p, false);
    let r = inertia_tensor(p, true);
    // Offsets ±y of each half's CG from the pair's CG [x, 0, z].
    let mut i = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let d = [0.0, y, 0.0];
            let shift = m * (if a == b { y * y } else { 0.0 } - d[a] * d[b]);
            i[a][b] = l[a][b] + r[a][b] + 2.0 * shift;
        }
    }
    MassTarget {
        mass_kg: 2.0 * m,
        cg_m: [x, 0.0, z],
        inertia_kgm2: i,
    }
}

/// The config's extra attachment points on part `part`, as extra hard points of a flexible
/// part (each gets an interface node).
fn attachment_points(cfg: &VehicleConfig, part: &str) -> Vec<(&'static str, [f64; 3])> {
    cfg.attachments
        .iter()
        .filter(|a| a.part == part)
        .map(|a| ("attachment", a.position_m))
        .collect()
}

fn material(b: &BushingConfig) -> Material {
    match b.material {
        BushingMaterial::Rubber => Material::Rubber,
        BushingMaterial::Steel => Material::Steel,
    }
}

struct Builder<'a> {
    s: Structure,
    lib: &'a dyn ComponentLibrary,
    flexible: Vec<usize>,
    points: Vec<OutputPoint>,
    /// Left-side superelements by config field, mirrored for the right side instead of
    /// being reduced twice.
    cache: std::collections::HashMap<String, Superelement>,
    /// Where the config's mesh files are (None: embedded meshes only).
    mesh_dir: Option<&'a std::path::Path>,
}

impl Builder<'_> {
    /// Adds a part, rigid or flexible. `hard_points` are left-side positions.
    fn part(
        &mut self,
        field: &str,
        name: &str,
        kind: &str,
        cfg: &PartConfig,
        right: bool,
        hard_points: Vec<(&'static str, [f64; 3])>,
    ) -> Result<usize, LayoutError> {
        self.part_with(
            field,
            name,
            kind,
            cfg,
            right,
            hard_points,
            Carried::default(),
        )
    }

    /// [`Builder::part`] for a flexible component that carries more than its steel (or is
    /// tuned by the car, the twist beam's torsion rate).
    fn part_with(
        &mut self,
        field: &str,
        name: &str,
        kind: &str,
        cfg: &PartConfig,
        right: bool,
        hard_points: Vec<(&'static str, [f64; 3])>,
        carried: Carried,
    ) -> Result<usize, LayoutError> {
        let side = |p: [f64; 3]| if right { mirror(p) } else { p };
        match cfg.model {
            ComponentModel::Rigid => Ok(self.s.add_rigid(
                name,
                cfg.mass_kg,
                side(cfg.cg_m),
                inertia_tensor(cfg, right),
            )),
            ComponentModel::Flexible => {
                let left = match self.cache.get(field) {
                    Some(se) => se.clone(),
                    None => {
                        let mesh_part = match cfg.mesh.as_deref() {
                            Some(m) if crate::components::mesh_part::is_mesh_file(m) => {
                                let source =
                                    crate::components::mesh_part::resolve(m, self.mesh_dir)
                                        .map_err(|message| LayoutError::Component {
                                            field: format!("{field}.mesh"),
                                            message,
                                        })?;
                                Some(crate::components::mesh_part::MeshPart {
                                    source,
                                    material: cfg.material,
                                    hard_points: &cfg.hard_points,
                                    surface_set: cfg.surface_set.as_deref(),
                                })
                            }
                            _ => None,
                        };
                        let req = ComponentRequest {
                            kind,
                            hard_points,
                            modes: cfg.modes,
                            mesh: cfg.mesh.as_deref(),
                            mesh_part,
                            mass: carried.mass,
                            wheel_end: carried.wheel_end,
                            beam_torsion_nmprad: carried.beam_torsion_nmprad,
                        };
                        let se = self.lib.superelement(&req).map_err(|e| match e {
                            LibraryError::StructureHeavier {
                                component,
                                structure_kg,
                                wheel_ends_kg,
                                target_kg,
                            } => LayoutError::MassBelowStructure(MassBelowStructure {
                                part_field: field.to_string(),
                                component,
                                config_kg: cfg.mass_kg,
                                target_kg,
                                structure_kg,
                                wheel_ends_kg,
                            }),
                            LibraryError::Other(message) => LayoutError::Component {
                                field: format!("{field}.model"),
                                message,
                            },
                            // A mesh part's error names its key itself (`hard_points.x`,
                            // the file): under the part, not under its `model`.
                            LibraryError::Mesh(message) => LayoutError::Component {
                                field: field.to_string(),
                                message,
                            },
                        })?;
                        self.cache.insert(field.to_string(), se.clone());
                        se
                    }
                };
                let se = if right {
                    mirror_superelement(&left, name)
                } else {
                    let mut se = left;
                    se.name = name.to_string();
                    se
                };
                let idx = self.s.add_flexible(se)?;
                self.flexible.push(idx);
                Ok(idx)
            }
        }
    }

    fn bushing(
        &mut self,
        name: &str,
        a: usize,
        b: usize,
        p: [f64; 3],
        cfg: &BushingConfig,
        right: bool,
    ) -> Result<(), LayoutError> {
        let axis = cfg.axis.unwrap_or([1.0, 0.0, 0.0]);
        let axis = if right { mirror(axis) } else { axis };
        let p = if right { mirror(p) } else { p };
        self.s.add_bushing(
            name,
            a,
            Some(b),
            p,
            bushing_axes(axis),
            cfg.k_trans_npm,
            cfg.k_rot_nmprad,
            material(cfg),
        )?;
        Ok(())
    }

    fn point(&mut self, name: String, kind: PointKind, part: usize, p: [f64; 3]) -> usize {
        self.point_via(name, kind, part, p, p)
    }

    /// A point moving rigidly with the part's node at `anchor` (the tire contact patch with
    /// the wheel centre: wheel and tire are rigid in the structure).
    fn point_via(
        &mut self,
        name: String,
        kind: PointKind,
        part: usize,
        p: [f64; 3],
        anchor: [f64; 3],
    ) -> usize {
        self.points.push(OutputPoint {
            name,
            kind,
            part,
            position_m: p,
            anchor_m: anchor,
        });
        self.points.len() - 1
    }
}

/// Tie-rod ends: stiff ball joints with a little friction torque, so that a flexible tie
/// rod's spin about its own axis is held.
fn default_tie_rod_joint() -> BushingConfig {
    BushingConfig {
        k_trans_npm: [5.0e7, 5.0e7, 5.0e7],
        k_rot_nmprad: [5.0, 5.0, 5.0],
        axis: None,
        material: BushingMaterial::Steel,
    }
}

/// Builds the structure of the car in `cfg`, with flexible components from `lib`.
pub fn build_layout(
    cfg: &VehicleConfig,
    lib: &dyn ComponentLibrary,
) -> Result<Layout, LayoutError> {
    let mut b = Builder {
        s: Structure::default(),
        lib,
        flexible: Vec::new(),
        points: Vec::new(),
        cache: Default::default(),
        mesh_dir: cfg.mesh_dir.as_deref(),
    };
    let f = &cfg.front;
    let r = &cfg.rear;
    let mut body_points: Vec<(&'static str, [f64; 3])> = Vec::new();
    for (i, m) in cfg.subframe.mounts_m.iter().enumerate() {
        let _ = i;
        body_points.push(("subframe_mount", *m));
    }
    body_points.extend([
        ("strut_top", f.strut_top_m),
        ("rear_pivot", r.pivot_m),
        ("rear_spring_upper", r.spring_upper_m),
        ("rear_damper_upper", r.damper_upper_m),
    ]);
    body_points.extend(attachment_points(cfg, "body"));
    // The body accelerometers: on a flexible body each is an interface node of the BiW
    // (the sensor's mounting pad), so the point moves with the structure's modes. The BiW
    // is built from left-side hard points and their mirror images, so a point on the right
    // asks for its mirror (whose image is the point), and one on the centre line has no
    // node of its own.
    if cfg.body.model == ComponentModel::Flexible {
        for (i, a) in cfg.body_accelerometers.iter().enumerate() {
            let [x, y, z] = a.position_m;
            if y.abs() < 0.02 {
                return Err(LayoutError::Component {
                    field: format!("body_accelerometers[{i}].position_m"),
                    message: format!(
                        "y = {y} m: on a flexible body an accelerometer is a node of the BiW, which has none within 0.02 m of the centre line; move it to |y| >= 0.02 m"
                    ),
                });
            }
            // A sensor pair mirrored across the centre line (a left and a right seat rail),
            // or a sensor on a hard point, shares that node: it is one interface point.
            let p = [x, y.abs(), z];
            let same = |q: &[f64; 3]| (0..3).all(|k| (q[k] - p[k]).abs() < 1e-9);
            if !body_points.iter().any(|(_, q)| same(q)) {
                body_points.push(("accelerometer", p));
            }
        }
    }
    // A flexible body is the BiW frame carrying the sprung mass (trim, powertrain,
    // occupants) so that its mass, CG and inertia are the config's.
    let body = b.part_with(
        "body",
        "body",
        "biw",
        &cfg.body,
        false,
        body_points,
        Carried {
            mass: Some(mass_target(&cfg.body)),
            ..Default::default()
        },
    )?;
    let mut sub_points: Vec<(&'static str, [f64; 3])> = cfg
        .subframe
        .mounts_m
        .iter()
        .map(|m| ("mount", *m))
        .collect();
    sub_points.extend([
        ("lca_front", f.lca_front_m),
        ("lca_rear", f.lca_rear_m),
        ("tie_rod_inner", f.tie_rod_inner_m),
        ("arb_bearing", f.arb_link_m),
    ]);
    sub_points.extend(attachment_points(cfg, "subframe"));
    let subframe = b.part_with(
        "subframe",
        "subframe",
        "subframe",
        &cfg.subframe.part,
        false,
        sub_points,
        Carried {
            mass: Some(mass_target(&cfg.subframe.part)),
            ..Default::default()
        },
    )?;
    for &m in &cfg.subframe.mounts_m {
        for right in [false, true] {
            let side = if right { "R" } else { "L" };
            let name = format!("subframe_mount_{side}_{:.0}", m[0] * 1000.0);
            b.bushing(&name, body, subframe, m, &cfg.subframe.mount_bushing, right)?;
        }
    }

    let mut wheels = Vec::new();
    let mut dampers = Vec::new();
    let mut arb_rows: Vec<Row> = Vec::new();
    for right in [false, true] {
        let c = if right { "FR" } else { "FL" };
        let side = |p: [f64; 3]| if right { mirror(p) } else { p };
        let knuckle = b.part(
            "front.knuckle",
            &format!("knuckle_{c}"),
            "knuckle",
            &f.knuckle,
            right,
            vec![
                ("ball_joint", f.ball_joint_m),
                ("strut_guide", f.strut_guide_m),
                ("spring_seat", f.spring_seat_m),
                ("tie_rod_outer", f.tie_rod_outer_m),
                ("arb_link", f.arb_link_m),
                ("wheel_centre", f.wheel_centre_m),
            ],
        )?;
        let lca = b.part(
            "front.lca",
            &format!("lca_{c}"),
            "lca",
            &f.lca,
            right,
            vec![
                ("lca_front", f.lca_front_m),
                ("lca_rear", f.lca_rear_m),
                ("ball_joint", f.ball_joint_m),
            ],
        )?;
        let rod = b.part(
            "front.strut_rod",
            &format!("strut_rod_{c}"),
            "strut_rod",
            &f.strut_rod,
            right,
            vec![
                ("strut_top", f.strut_top_m),
                ("strut_guide", f.strut_guide_m),
            ],
        )?;
        b.bushing(
            &format!("lca_front_bushing_{c}"),
            subframe,
            lca,
            f.lca_front_m,
            &f.lca_front_bushing,
            right,
        )?;
        b.bushing(
            &format!("lca_rear_bushing_{c}"),
            subframe,
            lca,
            f.lca_rear_m,
            &f.lca_rear_bushing,
            right,
        )?;
        b.bushing(
            &format!("ball_joint_{c}"),
            lca,
            knuckle,
            f.ball_joint_m,
            &f.ball_joint,
            right,
        )?;
        b.bushing(
            &format!("top_mount_{c}"),
            body,
            rod,
            f.strut_top_m,
            &f.top_mount,
            right,
        )?;
        b.bushing(
            &format!("strut_guide_{c}"),
            rod,
            knuckle,
            f.strut_guide_m,
            &f.strut_guide,
            right,
        )?;
        b.s.add_axial(
            &format!("spring_{c}"),
            knuckle,
            side(f.spring_seat_m),
            body,
            side(f.strut_top_m),
            f.spring_rate_npm,
            Material::Steel,
        )?;
        match &f.tie_rod {
            Some(tr) if tr.model == ComponentModel::Flexible => {
                // A flexible tie rod between two ball joints.
                let rod = b.part(
                    "front.tie_rod",
                    &format!("tie_rod_{c}"),
                    "tie_rod",
                    tr,
                    right,
                    vec![
                        ("tie_rod_inner", f.tie_rod_inner_m),
                        ("tie_rod_outer", f.tie_rod_outer_m),
                    ],
                )?;
                let joint = f
                    .tie_rod_joint
                    .clone()
                    .unwrap_or_else(default_tie_rod_joint);
                b.bushing(
                    &format!("tie_rod_inner_joint_{c}"),
                    subframe,
                    rod,
                    f.tie_rod_inner_m,
                    &joint,
                    right,
                )?;
                b.bushing(
                    &format!("tie_rod_outer_joint_{c}"),
                    rod,
                    knuckle,
                    f.tie_rod_outer_m,
                    &joint,
                    right,
                )?;
            }
            _ => {
                b.s.add_axial(
                    &format!("tie_rod_{c}"),
                    subframe,
                    side(f.tie_rod_inner_m),
                    knuckle,
                    side(f.tie_rod_outer_m),
                    f.tie_rod_stiffness_npm,
                    Material::Steel,
                )?;
            }
        }
        // ARB: vertical travel of the drop-link point relative to the subframe.
        let lk = b.s.point_rows(knuckle, side(f.arb_link_m))?;
        let ls = b.s.point_rows(subframe, side(f.arb_link_m))?;
        arb_rows.push(lk[2].combine(1.0, &ls[2], -1.0));
        // Wheel, damper and stop points.
        let wc = side(f.wheel_centre_m);
        let centre = b.point(
            format!("wheel_centre_{c}"),
            PointKind::WheelCentre,
            knuckle,
            wc,
        );
        let contact = b.point_via(
            format!("tire_contact_{c}"),
            PointKind::TireContact,
            knuckle,
            [wc[0], wc[1], 0.0],
            wc,
        );
        wheels.push(WheelInfo {
            name: c.to_string(),
            centre,
            contact,
        });
        let upper = b.point(
            format!("damper_upper_{c}"),
            PointKind::DamperEnd,
            rod,
            side(f.strut_top_m),
        );
        let lower = b.point(
            format!("damper_lower_{c}"),
            PointKind::DamperEnd,
            knuckle,
            side(f.strut_guide_m),
        );
        let axis = super::structure::normalize(super::structure::sub(
            side(f.strut_top_m),
            side(f.strut_guide_m),
        ));
        dampers.push(DamperInfo {
            name: format!("damper_{c}"),
            upper,
            lower,
            axis,
            table: cfg.dampers.front.clone(),
            bump: f.bump_stop.clone(),
            rebound: f.rebound_stop.clone(),
        });
    }
    if f.arb_rate_npm > 0.0 {
        let row = arb_rows[0].combine(1.0, &arb_rows[1], -1.0);
        b.s.add_scalar("anti_roll_bar_front", row, f.arb_rate_npm, Material::Steel);
    }

    // Twist-beam rear: two rigid trailing arms joined by the beam as a 6-DOF element at the
    // beam centre, or the whole axle (both arms and the beam, FE steel) as one superelement
    // with the wheel ends lumped at the wheel centres, its beam twisting at the beam joint's
    // torsion rate and non-structural mass carried so that the axle's mass, CG and inertia
    // are those of the two rigid arms: the same part either way.
    let flexible_axle = r.arm.model == ComponentModel::Flexible;
    let axle = if flexible_axle {
        let mut pts = vec![
            ("pivot", r.pivot_m),
            ("wheel_centre", r.wheel_centre_m),
            ("beam_centre", r.beam_centre_m),
            ("spring_lower", r.spring_lower_m),
            ("damper_lower", r.damper_lower_m),
        ];
        pts.extend(attachment_points(cfg, "rear_axle"));
        let [a, bb, c] = r.wheel_end_inertia_kgm2;
        Some(b.part_with(
            "rear.arm",
            "rear_axle",
            "rear_axle",
            &r.arm,
            false,
            pts,
            Carried {
                mass: Some(pair_mass_target(&r.arm)),
                wheel_end: Some(LumpedMass {
                    mass_kg: r.wheel_end_mass_kg,
                    inertia_kgm2: [[a, 0.0, 0.0], [0.0, bb, 0.0], [0.0, 0.0, c]],
                }),
                beam_torsion_nmprad: Some(r.beam_joint.k_rot_nmprad[0]),
            },
        )?)
    } else {
        None
    };
    let mut arms = Vec::new();
    for right in [false, true] {
        let c = if right { "RR" } else { "RL" };
        let side = |p: [f64; 3]| if right { mirror(p) } else { p };
        let arm = match axle {
            Some(a) => a,
            None => b.part(
                "rear.arm",
                &format!("arm_{c}"),
                "trailing_arm",
                &r.arm,
                right,
                vec![],
            )?,
        };
        b.bushing(
            &format!("pivot_bushing_{c}"),
            body,
            arm,
            r.pivot_m,
            &r.pivot_bushing,
            right,
        )?;
        b.s.add_axial(
            &format!("spring_{c}"),
            arm,
            side(r.spring_lower_m),
            body,
            side(r.spring_upper_m),
            r.spring_rate_npm,
            Material::Steel,
        )?;
        let wc = side(r.wheel_centre_m);
        let centre = b.point(format!("wheel_centre_{c}"), PointKind::WheelCentre, arm, wc);
        let contact = b.point_via(
            format!("tire_contact_{c}"),
            PointKind::TireContact,
            arm,
            [wc[0], wc[1], 0.0],
            wc,
        );
        wheels.push(WheelInfo {
            name: c.to_string(),
            centre,
            contact,
        });
        let upper = b.point(
            format!("damper_upper_{c}"),
            PointKind::DamperEnd,
            body,
            side(r.damper_upper_m),
        );
        let lower = b.point(
            format!("damper_lower_{c}"),
            PointKind::DamperEnd,
            arm,
            side(r.damper_lower_m),
        );
        let axis = super::structure::normalize(super::structure::sub(
            side(r.damper_upper_m),
            side(r.damper_lower_m),
        ));
        dampers.push(DamperInfo {
            name: format!("damper_{c}"),
            upper,
            lower,
            axis,
            table: cfg.dampers.rear.clone(),
            bump: r.bump_stop.clone(),
            rebound: r.rebound_stop.clone(),
        });
        arms.push(arm);
    }
    if !flexible_axle {
        b.bushing(
            "twist_beam",
            arms[0],
            arms[1],
            r.beam_centre_m,
            &r.beam_joint,
            false,
        )?;
    }

    // Tire contact stiffness (standing car), kept apart from the free structure.
    let tire = cfg
        .tire()
        .map_err(|(field, message)| LayoutError::Component { field, message })?;
    let tire_kz = tire.vertical_stiffness_npm;
    // The contact points lie the loaded radius below the wheel centres: the free radius less
    // the static deflection under each axle's share of the weight (lever rule over the
    // parts' mass centres; the build's static solve agrees within a few newtons, which it
    // checks), so the geometry and the tire models (deflection from the load) describe one car.
    let (mut m_tot, mut mx) = (0.0, 0.0);
    for p in &b.s.parts {
        let (mass_kg, cg_m) = match &p.body {
            super::structure::PartBody::Rigid { mass_kg, cg_m, .. } => (*mass_kg, *cg_m),
            super::structure::PartBody::Flexible(se) => (se.mass_kg, se.cg_m),
        };
        m_tot += mass_kg;
        mx += mass_kg * cg_m[0];
    }
    let x_cg = mx / m_tot;
    let (xf, xr) = (f.wheel_centre_m[0], r.wheel_centre_m[0]);
    let weight = m_tot * cfg.gravity_mps2;
    let axle_load = [
        weight * (x_cg - xr) / (xf - xr),
        weight * (xf - x_cg) / (xf - xr),
    ];
    for w in &wheels {
        let front = b.points[w.centre].position_m[0] > 0.5 * (xf + xr);
        let per_wheel = 0.5 * axle_load[if front { 0 } else { 1 }];
        let loaded = tire.free_radius_m - per_wheel / tire_kz;
        let zc = b.points[w.centre].position_m[2];
        b.points[w.contact].position_m[2] = zc - loaded;
    }
    let mut tire_springs = Vec::new();
    for w in &wheels {
        let p = &b.points[w.contact];
        let rows = b.s.point_rows_via(p.part, p.position_m, p.anchor_m)?;
        // The wheel spins on its bearing, so the longitudinal contact force reaches the
        // carrier at the wheel centre (the carrier's pitch does not drag the contact patch);
        // lateral and vertical forces act at the contact point.
        let c = &b.points[w.centre];
        let centre_rows = b.s.point_rows(c.part, c.position_m)?;
        for (dir, k, row) in [
            (
                0usize,
                cfg.tire_contact.longitudinal_stiffness_npm,
                &centre_rows[0],
            ),
            (1, cfg.tire_contact.lateral_stiffness_npm, &rows[1]),
            (2, tire_kz, &rows[2]),
        ] {
            tire_springs.push(Element {
                name: format!("tire_{}.{}", w.name, ["kx", "ky", "kz"][dir]),
                k,
                row: row.clone(),
                material: Material::Steel,
            });
        }
    }
    // Extra attachments from the config.
    for a in &cfg.attachments {
        let part = b.s.part_index(&a.part)?;
        // Validate now that the point exists on the part (flexible parts need a node).
        b.s.point_rows(part, a.position_m)?;
        b.point(a.name.clone(), PointKind::Actuator, part, a.position_m);
    }
    // Body accelerometers (the config checked names and positions).
    for a in &cfg.body_accelerometers {
        b.s.point_rows(body, a.position_m)?;
        b.point(
            a.name.clone(),
            PointKind::Accelerometer(a.direction.direction()),
            body,
            a.position_m,
        );
    }
    let track_front_m = 2.0 * f.wheel_centre_m[1];
    let track_rear_m = 2.0 * r.wheel_centre_m[1];
    Ok(Layout {
        structure: b.s,
        tire_springs,
        points: b.points,
        wheels,
        dampers,
        flexible_parts: b.flexible,
        wheelbase_m: f.wheel_centre_m[0] - r.wheel_centre_m[0],
        track_front_m,
        track_rear_m,
    })
}

/// What the BiW study (`vpg model biw-study`) needs of a car: its body's hard points (as
/// the car's flexible body would be built at them), the sprung body's mass properties (the
/// third variant's masses make the body weigh them) and the body's mesh preset.
pub fn biw_study_inputs(
    cfg: &VehicleConfig,
) -> Result<
    (
        crate::components::BiwGeometry,
        MassTarget,
        crate::components::Fidelity,
    ),
    String,
> {
    let extra: Vec<(String, [f64; 3])> = attachment_points(cfg, "body")
        .into_iter()
        .enumerate()
        .map(|(i, (n, p))| (format!("{n}{i}"), p))
        .collect();
    let g = crate::components::BiwGeometry {
        subframe_mounts_m: cfg.subframe.mounts_m.clone(),
        strut_top_m: cfg.front.strut_top_m,
        rear_pivot_m: cfg.rear.pivot_m,
        rear_spring_upper_m: cfg.rear.spring_upper_m,
        rear_damper_upper_m: cfg.rear.damper_upper_m,
        extra_points_m: extra,
        glazing: false,
        carried_mass: None,
    };
    let f = crate::components::fidelity(cfg.body.mesh.as_deref())
        .map_err(|e| format!("body.mesh: {e}"))?;
    Ok((g, mass_target(&cfg.body), f))
}
