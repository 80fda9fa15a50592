//! Front lower control arm (A-arm) as a solid: two arms from the inboard bushing eyes to
//! the outboard ball-joint boss, meshed with hexahedra on a regular grid (cells whose
//! centre lies in the arm outline), the boss taller than the arms. Each eye and the boss
//! bore carries a rigid spider to its interface node, as a bushing sleeve or a pressed-in
//! ball joint acts on the arm. Grid spacing sets the density: about 2k DOF at 13 mm,
//! over 100k at 2.5 mm.

use crate::cb::component::Component;
use crate::components::Fidelity;
use crate::fe::{Hex8, Material, Mesh, Rbe2};
use std::collections::HashMap;

/// Geometry (component frame: x forward, y outboard, z up; m) and mesh density.
#[derive(Clone, Debug)]
pub struct LcaParams {
    pub front_eye_m: [f64; 2],
    pub rear_eye_m: [f64; 2],
    pub ball_joint_m: [f64; 2],
    pub arm_width_m: f64,
    pub thickness_m: f64,
    pub eye_outer_radius_m: f64,
    pub eye_bore_radius_m: f64,
    pub boss_outer_radius_m: f64,
    pub boss_bore_radius_m: f64,
    pub boss_height_m: f64,
    /// In-plane grid spacing (m).
    pub mesh_size_m: f64,
    /// Element layers through the arm thickness.
    pub layers: usize,
    pub material: Material,
}

impl Default for LcaParams {
    fn default() -> Self {
        LcaParams {
            front_eye_m: [0.16, 0.0],
            rear_eye_m: [-0.20, 0.02],
            ball_joint_m: [0.05, 0.34],
            arm_width_m: 0.036,
            thickness_m: 0.018,
            eye_outer_radius_m: 0.032,
            eye_bore_radius_m: 0.018,
            boss_outer_radius_m: 0.036,
            boss_bore_radius_m: 0.014,
            boss_height_m: 0.04,
            mesh_size_m: 0.005,
            layers: 4,
            material: Material::STEEL,
        }
    }
}

impl LcaParams {
    pub fn for_fidelity(f: Fidelity) -> Self {
        match f {
            Fidelity::Coarse => LcaParams {
                mesh_size_m: 0.013,
                layers: 2,
                ..Default::default()
            },
            Fidelity::Standard => LcaParams::default(),
            Fidelity::ThesisScale => LcaParams {
                mesh_size_m: 0.004,
                layers: 4,
                ..Default::default()
            },
        }
    }

    /// The benchmark mesh: at least 100k DOF.
    pub fn fine() -> Self {
        LcaParams {
            mesh_size_m: 0.0025,
            layers: 6,
            ..Default::default()
        }
    }
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

fn dist(p: [f64; 2], a: [f64; 2]) -> f64 {
    ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt()
}

/// Builds the arm in the plane of three hard points (vehicle frame, m): the eyes and the
/// boss are centred on them, the bores' axes along the plane normal, and the interface
/// nodes sit exactly on the points (named `names`: front eye, rear eye, ball joint).
/// Err when the points are (nearly) collinear or too close for the eyes to fit.
pub fn build_at(
    p: &LcaParams,
    front: [f64; 3],
    rear: [f64; 3],
    ball: [f64; 3],
    names: [&str; 3],
) -> Result<Component, String> {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let unit = |a: [f64; 3]| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let fr = sub(rear, front);
    let fb = sub(ball, front);
    let span = dot(fr, fr).sqrt();
    let nrm = cross(fr, fb);
    if [front, rear, ball].iter().flatten().any(|v| !v.is_finite()) {
        return Err("hard point coordinates must be finite".into());
    }
    let min_gap = 2.0 * p.eye_outer_radius_m.max(p.boss_outer_radius_m);
    if span < min_gap
        || dot(fb, fb).sqrt() < min_gap
        || dot(sub(ball, rear), sub(ball, rear)).sqrt() < min_gap
    {
        return Err(format!(
            "hard points closer than {min_gap} m: the eyes and the boss do not fit"
        ));
    }
    if dot(nrm, nrm).sqrt() < 1e-3 * span * dot(fb, fb).sqrt() {
        return Err("the two bushing points and the ball joint are collinear".into());
    }
    let (e1, n) = (unit(fr), unit(nrm));
    let e2 = cross(n, e1);
    let local = LcaParams {
        front_eye_m: [0.0, 0.0],
        rear_eye_m: [span, 0.0],
        ball_joint_m: [dot(fb, e1), dot(fb, e2)],
        ..p.clone()
    };
    let mut c = build(&local);
    for x in c.mesh.nodes_m.iter_mut() {
        let (u, v, w) = (x[0], x[1], x[2]);
        *x = std::array::from_fn(|i| front[i] + u * e1[i] + v * e2[i] + w * n[i]);
    }
    for (b, name) in c.boundary.iter_mut().zip(names) {
        b.0 = name.to_string();
    }
    Ok(c)
}

/// Builds the meshed arm with interface nodes `front_bushing`, `rear_bushing`, `ball_joint`.
pub fn build(p: &LcaParams) -> Component {
    let h = p.mesh_size_m;
    let dz = p.thickness_m / p.layers.max(1) as f64;
    let extra = (((p.boss_height_m - p.thickness_m) / 2.0) / dz)
        .round()
        .max(0.0) as i64;
    let eyes = [p.front_eye_m, p.rear_eye_m];
    let pts = [p.front_eye_m, p.rear_eye_m, p.ball_joint_m];
    let pad = p.eye_outer_radius_m.max(p.boss_outer_radius_m) + h;
    let xmin = pts.iter().map(|q| q[0]).fold(f64::MAX, f64::min) - pad;
    let ymin = pts.iter().map(|q| q[1]).fold(f64::MAX, f64::min) - pad;
    let xmax = pts.iter().map(|q| q[0]).fold(f64::MIN, f64::max) + pad;
    let ymax = pts.iter().map(|q| q[1]).fold(f64::MIN, f64::max) + pad;
    let (ni, nj) = (
        ((xmax - xmin) / h).ceil() as i64,
        ((ymax - ymin) / h).ceil() as i64,
    );
    let mut mesh = Mesh::default();
    let mut ids: HashMap<(i64, i64, i64), usize> = HashMap::new();
    let z0 = -p.thickness_m / 2.0;
    let mut node = |mesh: &mut Mesh, i: i64, j: i64, k: i64| -> usize {
        *ids.entry((i, j, k)).or_insert_with(|| {
            mesh.add_node([xmin + i as f64 * h, ymin + j as f64 * h, z0 + k as f64 * dz])
        })
    };
    for j in 0..nj {
        for i in 0..ni {
            let c = [xmin + (i as f64 + 0.5) * h, ymin + (j as f64 + 0.5) * h];
            let in_bore = eyes.iter().any(|e| dist(c, *e) < p.eye_bore_radius_m)
                || dist(c, p.ball_joint_m) < p.boss_bore_radius_m;
            if in_bore {
                continue;
            }
            let in_boss = dist(c, p.ball_joint_m) < p.boss_outer_radius_m;
            let in_arm = seg_dist(c, p.front_eye_m, p.ball_joint_m) < p.arm_width_m / 2.0
                || seg_dist(c, p.rear_eye_m, p.ball_joint_m) < p.arm_width_m / 2.0
                || eyes.iter().any(|e| dist(c, *e) < p.eye_outer_radius_m);
            if !(in_boss || in_arm) {
                continue;
            }
            let (k0, k1) = if in_boss {
                (-extra, p.layers as i64 + extra)
            } else {
                (0, p.layers as i64)
            };
            for k in k0..k1 {
                let nodes = [
                    node(&mut mesh, i, j, k),
                    node(&mut mesh, i + 1, j, k),
                    node(&mut mesh, i + 1, j + 1, k),
                    node(&mut mesh, i, j + 1, k),
                    node(&mut mesh, i, j, k + 1),
                    node(&mut mesh, i + 1, j, k + 1),
                    node(&mut mesh, i + 1, j + 1, k + 1),
                    node(&mut mesh, i, j + 1, k + 1),
                ];
                mesh.hexes.push(Hex8 {
                    nodes,
                    material: p.material,
                });
            }
        }
    }
    // Spiders: nodes on each bore surface (within a cell of the bore radius).
    let mut boundary = Vec::new();
    let n_solid = mesh.nodes_m.len();
    for (name, c, r) in [
        ("front_bushing", p.front_eye_m, p.eye_bore_radius_m),
        ("rear_bushing", p.rear_eye_m, p.eye_bore_radius_m),
        ("ball_joint", p.ball_joint_m, p.boss_bore_radius_m),
    ] {
        let slaves: Vec<usize> = (0..n_solid)
            .filter(|&a| dist([mesh.nodes_m[a][0], mesh.nodes_m[a][1]], c) < r + 0.75 * h)
            .collect();
        let master = mesh.add_node([c[0], c[1], 0.0]);
        mesh.spiders.push(Rbe2 { master, slaves });
        boundary.push((name.to_string(), master));
    }
    Component {
        name: "lca".into(),
        mesh,
        boundary,
    }
}
