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

pub mod beams;
pub mod biw;
pub mod lca;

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

/// A built-in flexible component whose interface nodes sit at the given hard points
/// (vehicle frame, m), reduced with `n_modes` (None = Table 2.1). Supported: `lca`
/// (hard points `lca_front`, `lca_rear`, `ball_joint`), and the two-point members
/// `tie_rod` and `strut_rod` (a 16 mm solid bar and a 22 mm piston rod). `mesh` is
/// `coarse`, `standard` (default) or `thesis`.
pub fn superelement_at(
    kind: &str,
    hard_points: &[(&str, [f64; 3])],
    n_modes: Option<usize>,
    mesh: Option<&str>,
) -> Result<Superelement, String> {
    let f = match mesh.unwrap_or("standard") {
        "coarse" => Fidelity::Coarse,
        "standard" => Fidelity::Standard,
        "thesis" | "thesis-scale" => Fidelity::ThesisScale,
        other => {
            return Err(format!(
                "mesh {other:?}: expected coarse, standard or thesis"
            ));
        }
    };
    let point = |name: &str| {
        hard_points
            .iter()
            .find(|(n, _)| *n == name)
            .map(|p| p.1)
            .ok_or_else(|| format!("component `{kind}` needs hard point `{name}`"))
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
            (c, table_2_1_modes(Kind::Lca))
        }
        "tie_rod" | "strut_rod" => {
            if hard_points.len() != 2 {
                return Err(format!(
                    "component `{kind}` takes exactly two hard points, got {}",
                    hard_points.len()
                ));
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
                table_2_1_modes(Kind::TieRod),
            )
        }
        other => {
            return Err(format!(
                "no built-in flexible `{other}` at arbitrary hard points (available: lca, tie_rod, strut_rod); set model = \"rigid\""
            ));
        }
    };
    let asm_dof = comp.mesh.nodes_m.len() * 6;
    let wanted = n_modes.unwrap_or(table).min(asm_dof);
    let opts = ReduceOptions {
        n_modes: wanted,
        ..Default::default()
    };
    reduce_component(&comp, &opts).map_err(|e| e.to_string())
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
