//! Body-in-white as a beam frame: rails, sills, pillars, roof rails, cross members and
//! shock towers of box sections, with the panels' mass smeared onto the members (no
//! windshields, no trim: the seed's Table 5.1 case). Sections are sized so that the first
//! global modes fall in Table 5.1's 30–66 Hz range. Interface nodes are the suspension
//! and subframe mounts. Axes: x rearward from the front bumper, y left, z up (m).

use super::{Fidelity, Frame};
use crate::cb::component::Component;
use crate::fe::{BeamSection, Material};

/// Target element length per fidelity (m).
fn element_length(f: Fidelity) -> f64 {
    match f {
        Fidelity::Coarse => 0.35,
        Fidelity::Standard => 0.15,
        Fidelity::ThesisScale => 0.08,
    }
}

/// Panel mass smeared on the frame: the frame's steel density is raised by this factor.
const PANEL_MASS_FACTOR: f64 = 2.2;

pub fn build(f: Fidelity) -> Component {
    let mut fr = Frame::default();
    let le = element_length(f);
    let mat = Material {
        density_kgm3: Material::STEEL.density_kgm3 * PANEL_MASS_FACTOR,
        ..Material::STEEL
    };
    let sill = BeamSection::box_section(0.10, 0.16, 0.0018);
    let rail = BeamSection::box_section(0.08, 0.12, 0.0018);
    let pillar = BeamSection::box_section(0.08, 0.12, 0.0015);
    let roof = BeamSection::box_section(0.07, 0.09, 0.0012);
    let cross = BeamSection::box_section(0.08, 0.08, 0.0012);
    let tower = BeamSection::box_section(0.07, 0.07, 0.0020);
    for (s, y) in [("l", 1.0), ("r", -1.0)] {
        let p = |x: f64, yy: f64, z: f64| [x, y * yy, z];
        let j = |n: &str| format!("{s}_{n}");
        fr.joint(&j("bumper"), p(0.15, 0.50, 0.45));
        fr.joint(&j("strut_rail"), p(0.75, 0.50, 0.45));
        fr.joint(&j("subframe_front"), p(0.55, 0.45, 0.35));
        fr.joint(&j("dash"), p(1.05, 0.50, 0.35));
        fr.joint(&j("subframe_rear"), p(1.25, 0.45, 0.25));
        fr.joint(&j("strut_top"), p(0.75, 0.55, 0.85));
        fr.joint(&j("sill_front"), p(1.05, 0.75, 0.25));
        fr.joint(&j("cowl"), p(1.10, 0.70, 0.95));
        fr.joint(&j("roof_front"), p(1.80, 0.65, 1.38));
        fr.joint(&j("sill_b"), p(2.30, 0.75, 0.25));
        fr.joint(&j("roof_b"), p(2.35, 0.68, 1.38));
        fr.joint(&j("roof_rear"), p(3.20, 0.65, 1.36));
        fr.joint(&j("sill_rear"), p(3.40, 0.75, 0.25));
        fr.joint(&j("c_base"), p(3.90, 0.72, 0.85));
        fr.joint(&j("axle_pivot"), p(3.35, 0.62, 0.30));
        fr.joint(&j("spring_seat"), p(3.75, 0.55, 0.35));
        fr.joint(&j("damper_top"), p(3.85, 0.58, 0.60));
        fr.joint(&j("rear_end"), p(4.30, 0.55, 0.45));
    }
    fr.joint("tunnel_front", [1.05, 0.0, 0.30]);
    fr.joint("tunnel_b", [2.30, 0.0, 0.30]);
    fr.joint("tunnel_rear", [3.40, 0.0, 0.30]);
    let up = [0.0, 0.0, 1.0];
    let side_members: [(&str, &str, BeamSection); 20] = [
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
    ];
    let cross_members: [(&str, &str, BeamSection); 13] = [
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
    ];
    let add = |fr: &mut Frame, a: &str, b: &str, s: BeamSection| {
        let (pa, pb) = (
            fr.mesh.nodes_m[fr.node_of(a)],
            fr.mesh.nodes_m[fr.node_of(b)],
        );
        let len =
            ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2) + (pb[2] - pa[2]).powi(2)).sqrt();
        fr.member(a, b, (len / le).ceil() as usize, s, up);
    };
    for s in ["l", "r"] {
        for (a, b, sec) in side_members {
            add(&mut fr, &format!("{s}_{a}"), &format!("{s}_{b}"), sec);
        }
        add(
            &mut fr,
            &format!("{s}_spring_seat"),
            &format!("{s}_damper_top"),
            tower,
        );
        add(
            &mut fr,
            &format!("{s}_damper_top"),
            &format!("{s}_c_base"),
            tower,
        );
    }
    for (a, b, sec) in cross_members {
        add(&mut fr, a, b, sec);
    }
    add(&mut fr, "tunnel_front", "tunnel_b", rail);
    add(&mut fr, "tunnel_b", "tunnel_rear", rail);
    for b in fr.mesh.beams.iter_mut() {
        b.material = mat;
    }
    let names = [
        "strut_top",
        "subframe_front",
        "subframe_rear",
        "axle_pivot",
        "spring_seat",
        "damper_top",
    ];
    let bnd: Vec<String> = ["l", "r"]
        .iter()
        .flat_map(|s| names.iter().map(move |n| format!("{s}_{n}")))
        .collect();
    let refs: Vec<&str> = bnd.iter().map(|s| s.as_str()).collect();
    fr.into_component("biw", &refs)
}
