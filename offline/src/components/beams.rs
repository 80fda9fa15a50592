//! Beam-modelled components at fixed reference geometry: tie rod, MacPherson strut with
//! knuckle, and the reference front subframe and twist-beam rear axle (built by
//! [`subframe_at`] and [`twist_beam_at`]). Steel sections sized like a C-segment car's;
//! frames in the vehicle's axes (x forward, y left, z up; m), positions relative to each part.

use super::subframe::{SubframeGeometry, subframe_at};
use super::twist_beam::{TwistBeamGeometry, twist_beam_at};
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

/// Front subframe at the reference hard points ([`SubframeGeometry::reference`]).
pub fn subframe(f: Fidelity) -> Component {
    subframe_at(&SubframeGeometry::reference(), f)
        .expect("the reference subframe geometry is valid")
}

/// Twist-beam rear axle at the reference hard points ([`TwistBeamGeometry::reference`]).
pub fn twist_beam(f: Fidelity) -> Component {
    twist_beam_at(&TwistBeamGeometry::reference(), f).expect("the reference axle geometry is valid")
}
