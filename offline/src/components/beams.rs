//! Beam-modelled components: tie rod, MacPherson strut with knuckle, front subframe and
//! twist-beam rear axle. Steel sections sized like a C-segment car's; frames in the
//! vehicle's axes (x forward, y left, z up; m), positions relative to each part.

use super::{Fidelity, Frame, per_member};
use crate::cb::component::Component;
use crate::fe::BeamSection;

const Z: [f64; 3] = [0.0, 0.0, 1.0];
const X: [f64; 3] = [1.0, 0.0, 0.0];

/// Steering tie rod: a solid 16 mm bar between the rack-end and outer ball joints.
pub fn tie_rod(f: Fidelity) -> Component {
    let mut fr = Frame::default();
    fr.joint("inner_ball_joint", [0.0, 0.0, 0.0]);
    fr.joint("outer_ball_joint", [-0.02, 0.34, 0.01]);
    fr.member(
        "inner_ball_joint",
        "outer_ball_joint",
        per_member(f, 8, 20, 60),
        BeamSection::tube(0.016, 0.008),
        Z,
    );
    fr.into_component("tie_rod", &["inner_ball_joint", "outer_ball_joint"])
}

/// MacPherson strut: damper tube from the top mount to the knuckle, knuckle arms to the
/// lower ball joint, the tie-rod arm and the wheel spindle.
pub fn strut(f: Fidelity) -> Component {
    let mut fr = Frame::default();
    let n = |c, s, t| per_member(f, c, s, t);
    fr.joint("top_mount", [0.0, -0.06, 0.62]);
    fr.joint("knuckle", [0.0, 0.0, 0.05]);
    fr.joint("lower_ball_joint", [0.0, 0.03, -0.12]);
    fr.joint("tie_rod_arm", [-0.13, 0.02, 0.0]);
    fr.joint("spindle", [0.0, 0.06, 0.0]);
    fr.joint("brake_caliper", [0.08, 0.03, 0.06]);
    fr.member(
        "top_mount",
        "knuckle",
        n(6, 14, 40),
        BeamSection::tube(0.05, 0.003),
        X,
    );
    let knuckle = BeamSection::rectangle(0.05, 0.04);
    fr.member("knuckle", "lower_ball_joint", n(2, 4, 10), knuckle, X);
    fr.member(
        "knuckle",
        "tie_rod_arm",
        n(2, 4, 10),
        BeamSection::rectangle(0.03, 0.025),
        Z,
    );
    fr.member(
        "knuckle",
        "spindle",
        n(1, 2, 6),
        BeamSection::tube(0.045, 0.0225),
        Z,
    );
    fr.member(
        "knuckle",
        "brake_caliper",
        n(1, 2, 6),
        BeamSection::rectangle(0.03, 0.03),
        Z,
    );
    fr.into_component(
        "strut",
        &["top_mount", "lower_ball_joint", "tie_rod_arm", "spindle"],
    )
}

/// Front subframe: two longitudinal box rails and two cross members, with the body mounts
/// at the rail ends and the LCA bushing brackets on the rails.
pub fn subframe(f: Fidelity) -> Component {
    let mut fr = Frame::default();
    let n = |c, s, t| per_member(f, c, s, t);
    for (side, y) in [("left", 0.42), ("right", -0.42)] {
        fr.joint(&format!("{side}_front_mount"), [0.25, y, 0.0]);
        fr.joint(&format!("{side}_lca_front"), [0.10, y, -0.02]);
        fr.joint(&format!("{side}_lca_rear"), [-0.25, y, -0.02]);
        fr.joint(&format!("{side}_rear_mount"), [-0.40, y * 0.9, 0.02]);
    }
    let rail = BeamSection::box_section(0.07, 0.08, 0.0025);
    let cross = BeamSection::box_section(0.08, 0.06, 0.002);
    for side in ["left", "right"] {
        let j = |s: &str| format!("{side}_{s}");
        fr.member(&j("front_mount"), &j("lca_front"), n(2, 4, 10), rail, Z);
        fr.member(&j("lca_front"), &j("lca_rear"), n(3, 8, 20), rail, Z);
        fr.member(&j("lca_rear"), &j("rear_mount"), n(2, 4, 10), rail, Z);
    }
    fr.member("left_lca_front", "right_lca_front", n(4, 10, 24), cross, Z);
    fr.member("left_lca_rear", "right_lca_rear", n(4, 10, 24), cross, Z);
    let b = [
        "left_front_mount",
        "right_front_mount",
        "left_rear_mount",
        "right_rear_mount",
        "left_lca_front",
        "left_lca_rear",
        "right_lca_front",
        "right_lca_rear",
    ];
    fr.into_component("subframe", &b)
}

/// Twist-beam rear axle: an open (U) cross beam, torsionally soft, welded to two trailing
/// arms that run from the body pivot bushings to the wheel spindles.
pub fn twist_beam(f: Fidelity) -> Component {
    let mut fr = Frame::default();
    let n = |c, s, t| per_member(f, c, s, t);
    // Open U section ~ 100×80 mm, 4 mm: J = Σ b t³/3 is tiny compared with a closed box.
    let (b, h, t) = (0.10_f64, 0.08_f64, 0.004_f64);
    let u = BeamSection {
        area_m2: (b + 2.0 * h) * t,
        iy_m4: 2.0 * t * h.powi(3) / 12.0 + b * t * (h / 2.0).powi(2),
        iz_m4: t * b.powi(3) / 12.0 + 2.0 * h * t * (b / 2.0).powi(2),
        j_m4: (b + 2.0 * h) * t.powi(3) / 3.0,
        kappa_y: 0.4,
        kappa_z: 0.4,
        c_y_m: b / 2.0,
        c_z_m: h / 2.0,
        c_t_m: t,
    };
    let arm = BeamSection::box_section(0.05, 0.07, 0.003);
    for (side, y) in [("left", 0.62), ("right", -0.62)] {
        let j = |s: &str| format!("{side}_{s}");
        fr.joint(&j("pivot"), [0.0, y, 0.0]);
        fr.joint(&j("beam_joint"), [-0.15, y, -0.02]);
        fr.joint(&j("spring_seat"), [-0.30, y * 0.92, -0.02]);
        fr.joint(&j("damper_mount"), [-0.42, y * 0.95, 0.0]);
        fr.joint(&j("spindle"), [-0.45, y + 0.04_f64.copysign(y), -0.03]);
        fr.member(&j("pivot"), &j("beam_joint"), n(2, 4, 10), arm, Z);
        fr.member(&j("beam_joint"), &j("spring_seat"), n(2, 4, 10), arm, Z);
        fr.member(&j("spring_seat"), &j("damper_mount"), n(1, 3, 8), arm, Z);
        fr.member(&j("damper_mount"), &j("spindle"), n(1, 2, 4), arm, Z);
    }
    fr.member("left_beam_joint", "right_beam_joint", n(8, 20, 40), u, Z);
    let bnd = [
        "left_pivot",
        "right_pivot",
        "left_spindle",
        "right_spindle",
        "left_spring_seat",
        "right_spring_seat",
        "left_damper_mount",
        "right_damper_mount",
    ];
    fr.into_component("rear_axle", &bnd)
}
