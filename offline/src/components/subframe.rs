//! Front subframe (engine cradle) fitted to a car's hard points: on each side a box rail
//! runs through the body mounts and the two lower-control-arm bushing points (in x order),
//! two cross members join the rails at the LCA bushings, and every further point the
//! subframe carries (tie-rod inner joints on the rack, anti-roll-bar bearings, engine mounts)
//! is tied to the nearest rail nodes by a bracket. Left-side points are given; the right
//! side is their mirror image (y → −y). Steel; sections sized like a C-segment cradle.
//!
//! Boundary (interface) nodes sit exactly on the points, in this order: each body mount
//! (`mount{i}_L`, `mount{i}_R`), `lca_front_L/R`, `lca_rear_L/R`, then each extra point
//! (`{name}_L`, `{name}_R`), all 6-DOF beam nodes.

use super::carried_mass::{MassTarget, carry};
use super::{Fidelity, Frame, GeometryError, check_points, mirror_y};
use crate::cb::component::Component;
use crate::fe::BeamSection;

/// The subframe's hard points (left side, vehicle frame, m).
#[derive(Clone, Debug, PartialEq)]
pub struct SubframeGeometry {
    /// Body mounts (bushings to the body), at least one.
    pub body_mounts_m: Vec<[f64; 3]>,
    /// Lower control arm front and rear bushings.
    pub lca_front_m: [f64; 3],
    pub lca_rear_m: [f64; 3],
    /// Further named points on the subframe (e.g. "tie_rod_inner", "arb_bearing").
    pub extra_points_m: Vec<(String, [f64; 3])>,
    /// When given, non-structural mass (rack, brackets, anti-roll bar) is added so that the
    /// component has exactly these mass properties; None = steel structure only.
    pub carried_mass: Option<MassTarget>,
}

impl SubframeGeometry {
    /// The reference subframe of the fixed-geometry builder (component frame).
    pub fn reference() -> Self {
        SubframeGeometry {
            body_mounts_m: vec![[0.25, 0.42, 0.0], [-0.40, 0.378, 0.02]],
            lca_front_m: [0.10, 0.42, -0.02],
            lca_rear_m: [-0.25, 0.42, -0.02],
            extra_points_m: vec![],
            carried_mass: None,
        }
    }

    /// Left-side interface points in boundary order (before mirroring).
    fn points(&self) -> Vec<(String, [f64; 3])> {
        let mut v: Vec<(String, [f64; 3])> = self
            .body_mounts_m
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("mount{i}"), *p))
            .collect();
        v.push(("lca_front".into(), self.lca_front_m));
        v.push(("lca_rear".into(), self.lca_rear_m));
        v.extend(self.extra_points_m.iter().cloned());
        v
    }
}

/// Target element length (m): the thesis-scale mesh has ≥ 426 interior modes' worth of DOFs.
fn element_length(f: Fidelity) -> f64 {
    match f {
        Fidelity::Coarse => 0.10,
        Fidelity::Standard => 0.04,
        Fidelity::ThesisScale => 0.02,
    }
}

/// Builds the subframe at the given hard points.
pub fn subframe_at(g: &SubframeGeometry, f: Fidelity) -> Result<Component, GeometryError> {
    const NAME: &str = "subframe";
    if g.body_mounts_m.is_empty() {
        return Err(GeometryError::new(
            NAME,
            "body_mounts_m",
            "at least one body mount is needed",
        ));
    }
    let pts = g.points();
    check_points(NAME, &pts, true, 0.01)?;
    let le = element_length(f);
    let rail = BeamSection::box_section(0.07, 0.08, 0.0025);
    let cross = BeamSection::box_section(0.08, 0.06, 0.002);
    let bracket = BeamSection::box_section(0.05, 0.05, 0.003);
    let up = [0.0, 0.0, 1.0];
    let mut fr = Frame::default();
    let n_rail = g.body_mounts_m.len() + 2;
    for (s, right) in [("L", false), ("R", true)] {
        let side = |p: [f64; 3]| if right { mirror_y(p) } else { p };
        // Rail stations: mounts and LCA bushings, front to rear.
        let mut stations: Vec<(String, [f64; 3])> = pts[..n_rail]
            .iter()
            .map(|(n, p)| (format!("{n}_{s}"), side(*p)))
            .collect();
        stations.sort_by(|a, b| b.1[0].total_cmp(&a.1[0]));
        for (n, p) in &stations {
            fr.joint(n, *p);
        }
        for w in stations.windows(2) {
            fr.member_le(&w[0].0, &w[1].0, le, rail, up);
        }
    }
    fr.member_le("lca_front_L", "lca_front_R", le, cross, up);
    fr.member_le("lca_rear_L", "lca_rear_R", le, cross, up);
    for (n, p) in &pts[n_rail..] {
        for (s, right) in [("L", false), ("R", true)] {
            let p = if right { mirror_y(*p) } else { *p };
            fr.attach(&format!("{n}_{s}"), p, le, bracket);
        }
    }
    let names: Vec<String> = pts
        .iter()
        .flat_map(|(n, _)| [format!("{n}_L"), format!("{n}_R")])
        .collect();
    let structure = fr.beam_nodes();
    if let Some(t) = &g.carried_mass {
        carry(NAME, &mut fr.mesh, &structure, t)?;
    }
    let refs: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    Ok(fr.into_component(NAME, &refs))
}
