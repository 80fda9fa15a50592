//! Reference vehicles built from first principles, for tests, benchmarks and runs before a
//! model from the FE chain is at hand.
//!
//! [`full_car`] is the classic 7-DOF ride model of a C-segment car (body heave, pitch,
//! roll; four unsprung masses on linear suspension springs), turned into mass-normalized
//! modes by a Jacobi eigen-solution of `M^{-1/2} K M^{-1/2}`. Its three body modes are
//! rigid (0 Hz: the tires are external elements), the dampers and bump/rebound stops are
//! nonlinear model elements. Optionally it carries `extra_flexible_modes` synthetic
//! flexible-body modes (log-spaced 20–2000 Hz, 1 % damping, small pseudo-random
//! participation at every attachment, grouped into the seed's components of Table 2.1) so
//! that the plant can be timed at the thesis scale (3,276 flexible modes). They are a
//! size stand-in, not a car's measured flexibility.

use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;

use crate::model::*;

/// Parameters of the 7-DOF reference car (SI units).
#[derive(Clone, Debug)]
pub struct CarParams {
    pub body_mass_kg: f64,
    pub pitch_inertia_kgm2: f64,
    pub roll_inertia_kgm2: f64,
    /// CG to front and rear axle (m).
    pub a_front_m: f64,
    pub b_rear_m: f64,
    pub track_m: f64,
    pub unsprung_front_kg: f64,
    pub unsprung_rear_kg: f64,
    /// Suspension wheel rates (N/m).
    pub spring_front_npm: f64,
    pub spring_rear_npm: f64,
    /// Damper rates at low speed (N·s/m) in rebound (extension) and bump.
    pub damper_rebound_nspm: f64,
    pub damper_bump_nspm: f64,
    /// Bump stop gap (m) and stiffness (N/m).
    pub bump_gap_m: f64,
    pub bump_stiffness_npm: f64,
    pub gravity_mps2: f64,
}

impl Default for CarParams {
    fn default() -> Self {
        Self {
            body_mass_kg: 1150.0,
            pitch_inertia_kgm2: 1800.0,
            roll_inertia_kgm2: 450.0,
            a_front_m: 1.1,
            b_rear_m: 1.5,
            track_m: 1.5,
            unsprung_front_kg: 40.0,
            unsprung_rear_kg: 35.0,
            spring_front_npm: 25e3,
            spring_rear_npm: 22e3,
            damper_rebound_nspm: 3500.0,
            damper_bump_nspm: 1500.0,
            bump_gap_m: 0.06,
            bump_stiffness_npm: 2e5,
            gravity_mps2: 9.81,
        }
    }
}

/// Eigen-decomposition of a symmetric `m × m` matrix (row-major) by cyclic Jacobi:
/// returns eigenvalues and eigenvectors as columns of `v` (row-major). Small and exact
/// enough for the 7-DOF car; not a general solver (offline has those).
fn jacobi_eigen(a: &mut [f64], m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut v = vec![0.0; m * m];
    for i in 0..m {
        v[i * m + i] = 1.0;
    }
    for _sweep in 0..100 {
        let mut off = 0.0;
        for i in 0..m {
            for j in i + 1..m {
                off += a[i * m + j] * a[i * m + j];
            }
        }
        if off < 1e-30 {
            break;
        }
        for p in 0..m {
            for q in p + 1..m {
                let apq = a[p * m + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * m + q] - a[p * m + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + crate::math::sqrt(theta * theta + 1.0));
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / crate::math::sqrt(t * t + 1.0);
                let s = t * c;
                for k in 0..m {
                    let akp = a[k * m + p];
                    let akq = a[k * m + q];
                    a[k * m + p] = c * akp - s * akq;
                    a[k * m + q] = s * akp + c * akq;
                }
                for k in 0..m {
                    let apk = a[p * m + k];
                    let aqk = a[q * m + k];
                    a[p * m + k] = c * apk - s * aqk;
                    a[q * m + k] = s * apk + c * aqk;
                }
                for k in 0..m {
                    let vkp = v[k * m + p];
                    let vkq = v[k * m + q];
                    v[k * m + p] = c * vkp - s * vkq;
                    v[k * m + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..m).map(|i| a[i * m + i]).collect(), v)
}

/// SplitMix64: a tiny portable generator so synthetic models are the same everywhere.
struct SplitMix(u64);
impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Names and shares of the seed's flexible components (Table 2.1).
pub const THESIS_COMPONENTS: [(&str, usize); 6] = [
    ("lca", 318),
    ("strut", 330),
    ("subframe", 426),
    ("tierod", 318),
    ("biw", 558),
    ("rear_axle", 360),
];

/// The 7-DOF reference car with `extra_flexible_modes` synthetic flexible modes. With
/// `component_maps`, each component carries its (identity-block) map from the system modes.
pub fn full_car(
    p: &CarParams,
    tire: &TireParams,
    extra_flexible_modes: usize,
    component_maps: bool,
    seed: u64,
) -> Model {
    let nd = 7;
    let wheel_xy = [
        ("FL", p.a_front_m, 0.5 * p.track_m),
        ("FR", p.a_front_m, -0.5 * p.track_m),
        ("RL", -p.b_rear_m, 0.5 * p.track_m),
        ("RR", -p.b_rear_m, -0.5 * p.track_m),
    ];
    let mass = [
        p.body_mass_kg,
        p.pitch_inertia_kgm2,
        p.roll_inertia_kgm2,
        p.unsprung_front_kg,
        p.unsprung_front_kg,
        p.unsprung_rear_kg,
        p.unsprung_rear_kg,
    ];
    let mut k = vec![0.0; nd * nd];
    for (i, &(_, x, y)) in wheel_xy.iter().enumerate() {
        let ks = if i < 2 {
            p.spring_front_npm
        } else {
            p.spring_rear_npm
        };
        // Body point above the wheel: z = z_b + x θ_p + y θ_r.
        let mut g = [0.0; 7];
        g[0] = 1.0;
        g[1] = x;
        g[2] = y;
        g[3 + i] = -1.0;
        for r in 0..nd {
            for c in 0..nd {
                k[r * nd + c] += ks * g[r] * g[c];
            }
        }
    }
    let mut kt = vec![0.0; nd * nd];
    for r in 0..nd {
        for c in 0..nd {
            kt[r * nd + c] = k[r * nd + c] / crate::math::sqrt(mass[r] * mass[c]);
        }
    }
    let (lam, v) = jacobi_eigen(&mut kt, nd);
    let mut order: Vec<usize> = (0..nd).collect();
    order.sort_by(|&a, &b| lam[a].total_cmp(&lam[b]));
    let lmax = lam.iter().fold(0.0f64, |m, x| m.max(*x));
    let mut modes = Vec::new();
    // phi[dof][mode]
    let n_rigid_flex = nd;
    let n = n_rigid_flex + extra_flexible_modes;
    let mut phi = vec![vec![0.0; n]; nd];
    for (jj, &j) in order.iter().enumerate() {
        let l = if lam[j] < 1e-9 * lmax { 0.0 } else { lam[j] };
        modes.push(Mode {
            frequency_hz: crate::math::sqrt(l) / (2.0 * core::f64::consts::PI),
            damping_ratio: 0.0,
        });
        for d in 0..nd {
            phi[d][jj] = v[d * nd + j] / crate::math::sqrt(mass[d]);
        }
    }
    let mut rng = SplitMix(seed ^ 0x5EED);
    let mut extra_f = Vec::new();
    for e in 0..extra_flexible_modes {
        let frac = if extra_flexible_modes > 1 {
            e as f64 / (extra_flexible_modes - 1) as f64
        } else {
            0.0
        };
        let f = 20.0 * crate::math::powf(100.0, frac);
        extra_f.push(f);
        modes.push(Mode {
            frequency_hz: f,
            damping_ratio: 0.01,
        });
    }
    // Participation of the flexible modes at a point: small, falling with frequency.
    let flex_row = |rng: &mut SplitMix| -> Vec<f64> {
        extra_f
            .iter()
            .map(|f| (rng.next_f64() - 0.5) * 2e-3 * (20.0 / f))
            .collect::<Vec<f64>>()
    };
    let dirs_xz = vec![Direction::X, Direction::Z];
    let dirs_xyz = vec![Direction::X, Direction::Y, Direction::Z];
    let mut attachments = Vec::new();
    let mut wheels = Vec::new();
    let mut dampers = Vec::new();
    let mut stops = Vec::new();
    let mut rig_points = Vec::new();
    let g = p.gravity_mps2;
    let l = p.a_front_m + p.b_rear_m;
    for (i, &(name, x, y)) in wheel_xy.iter().enumerate() {
        let zrow: Vec<f64> = (0..n)
            .map(|j| if j < nd { phi[3 + i][j] } else { 0.0 })
            .collect();
        let mut zrow = zrow;
        let fr = flex_row(&mut rng);
        for (e, v) in fr.iter().enumerate() {
            zrow[nd + e] = *v;
        }
        let zero = vec![0.0; n];
        let mut centre_shape = zero.clone();
        centre_shape.extend_from_slice(&zrow);
        let centre = attachments.len();
        attachments.push(Attachment {
            name: alloc::format!("{name}_wheel_centre"),
            kind: AttachmentKind::WheelCentre,
            position_m: [x, y, 0.3],
            directions: dirs_xz.clone(),
            shape: centre_shape,
        });
        // Wheel centre again with all three directions for the two-point elements.
        let hub = attachments.len();
        let mut hub_shape = zero.clone();
        hub_shape.extend_from_slice(&zero);
        hub_shape.extend_from_slice(&zrow);
        attachments.push(Attachment {
            name: alloc::format!("{name}_hub"),
            kind: AttachmentKind::DamperEnd,
            position_m: [x, y, 0.3],
            directions: dirs_xyz.clone(),
            shape: hub_shape,
        });
        let mut brow: Vec<f64> = (0..n)
            .map(|j| {
                if j < nd {
                    phi[0][j] + x * phi[1][j] + y * phi[2][j]
                } else {
                    0.0
                }
            })
            .collect();
        let fr = flex_row(&mut rng);
        for (e, v) in fr.iter().enumerate() {
            brow[nd + e] = *v;
        }
        let top = attachments.len();
        let mut top_shape = zero.clone();
        top_shape.extend_from_slice(&zero);
        top_shape.extend_from_slice(&brow);
        attachments.push(Attachment {
            name: alloc::format!("{name}_strut_top"),
            kind: AttachmentKind::DamperEnd,
            position_m: [x, y, 0.75],
            directions: dirs_xyz.clone(),
            shape: top_shape,
        });
        let (axle_share, mu) = if i < 2 {
            (p.b_rear_m / l, p.unsprung_front_kg)
        } else {
            (p.a_front_m / l, p.unsprung_rear_kg)
        };
        let static_load = 0.5 * p.body_mass_kg * g * axle_share + mu * g;
        wheels.push(Wheel {
            name: name.into(),
            centre,
            x_m: x,
            y_m: y,
            static_load_n: static_load,
            tire: *tire,
            contact_springs: None,
        });
        let (cr, cb) = (p.damper_rebound_nspm, p.damper_bump_nspm);
        dampers.push(Damper {
            name: alloc::format!("{name}_damper"),
            a: top,
            b: hub,
            axis: [0.0, 0.0, 1.0],
            // Digressive above 0.13 m/s (blow-off), as production dampers.
            velocity_mps: vec![-1.5, -0.13, 0.0, 0.13, 1.5],
            force_n: vec![
                -cb * 0.13 - cb * 0.35 * 1.37,
                -cb * 0.13,
                0.0,
                cr * 0.13,
                cr * 0.13 + cr * 0.35 * 1.37,
            ],
            static_force_n: 0.0,
        });
        stops.push(Stop {
            name: alloc::format!("{name}_bump_stop"),
            kind: StopKind::Bump,
            a: top,
            b: hub,
            axis: [0.0, 0.0, 1.0],
            gap_m: p.bump_gap_m,
            stiffness_npm: p.bump_stiffness_npm,
            stiffness2_npm2: 20.0 * p.bump_stiffness_npm,
        });
        rig_points.push(RigPoint {
            name: alloc::format!("{name}_pan"),
            attachment: centre,
            direction: Direction::Z,
        });
    }
    let mut components = Vec::new();
    if extra_flexible_modes > 0 {
        let total: usize = THESIS_COMPONENTS.iter().map(|c| c.1).sum();
        let mut start = nd;
        let mut left = extra_flexible_modes;
        for (ci, &(name, share)) in THESIS_COMPONENTS.iter().enumerate() {
            let cnt = if ci + 1 == THESIS_COMPONENTS.len() {
                left
            } else {
                (extra_flexible_modes * share / total).min(left)
            };
            left -= cnt;
            let mut map = Vec::new();
            if component_maps {
                map = vec![0.0; cnt * n];
                for r in 0..cnt {
                    map[r * n + start + r] = 1.0;
                }
            }
            components.push(Component {
                name: String::from(name),
                modes: if component_maps { cnt } else { 0 },
                frequencies_hz: if component_maps {
                    extra_f[start - nd..start - nd + cnt].to_vec()
                } else {
                    Vec::new()
                },
                map,
                dof: 0,
                nodes_m: Vec::new(),
                stress_shapes: Vec::new(),
                shell_bottom: Default::default(),
                mesh: Default::default(),
            });
            start += cnt;
        }
    }
    Model {
        name: alloc::format!(
            "reference C-segment car, 7 DOF + {extra_flexible_modes} flexible modes"
        ),
        vehicle: VehicleData {
            mass_kg: p.body_mass_kg + 2.0 * (p.unsprung_front_kg + p.unsprung_rear_kg),
            wheelbase_m: l,
            track_m: p.track_m,
            gravity_mps2: g,
        },
        modes,
        attachments,
        wheels,
        dampers,
        stops,
        rig_points,
        components,
        dynamic_below_hz: f64::INFINITY,
    }
}

/// One rigid mass `mass_kg` on one tire (the vertical natural frequency is
/// `sqrt(k_z / m) / 2π` for a point tire).
pub fn mass_on_tire(mass_kg: f64, tire: &TireParams, gravity_mps2: f64) -> Model {
    let s = 1.0 / crate::math::sqrt(mass_kg);
    Model {
        name: "mass on tire".into(),
        vehicle: VehicleData {
            mass_kg,
            wheelbase_m: 0.0,
            track_m: 0.0,
            gravity_mps2,
        },
        modes: vec![Mode {
            frequency_hz: 0.0,
            damping_ratio: 0.0,
        }],
        attachments: vec![Attachment {
            name: "centre".into(),
            kind: AttachmentKind::WheelCentre,
            position_m: [0.0; 3],
            directions: vec![Direction::X, Direction::Z],
            shape: vec![0.0, s],
        }],
        wheels: vec![Wheel {
            name: "W".into(),
            centre: 0,
            x_m: 0.0,
            y_m: 0.0,
            static_load_n: mass_kg * gravity_mps2,
            tire: *tire,
            contact_springs: None,
        }],
        dampers: vec![],
        stops: vec![],
        rig_points: vec![],
        components: vec![],
        dynamic_below_hz: f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_car_modes_are_physical() {
        let m = full_car(&CarParams::default(), &TireParams::default(), 0, false, 1);
        m.validate().unwrap();
        let f: Vec<f64> = m.modes.iter().map(|x| x.frequency_hz).collect();
        // Three rigid body modes, then four wheel-hop modes near sqrt(k_s (1/m_u + …)).
        assert!(f[..3].iter().all(|x| *x == 0.0), "{f:?}");
        for x in &f[3..] {
            assert!((3.5..6.0).contains(x), "{f:?}");
        }
        // Static loads carry the weight.
        let total: f64 = m.wheels.iter().map(|w| w.static_load_n).sum();
        assert!((total - m.vehicle.mass_kg * 9.81).abs() < 1e-6);
    }
}
