//! Tests of the vehicle model against statics, analytic vibration results and the model
//! file's own consistency.

use super::structure::{Material, Structure, bushing_axes, mirror_superelement};
use super::*;
use crate::superelement::{BoundaryNode, Superelement};

fn default_built() -> Built {
    build(&VehicleConfig::default_car(), &BuiltinComponents, "default").expect("default car builds")
}

/// The default car's flexible LCA as written in the embedded config: the keys that make it
/// the meshed forged arm (the rest of `[front.lca]` are its rigid mass properties).
const FLEX_LCA: [&str; 5] = [
    "model = \"flexible\"\n",
    "mesh = \"meshes/lca_forged.inp\"\n",
    "modes = 24\n",
    "hard_points = { lca_front = { set = \"FRONT_EYE\" }, lca_rear = { set = \"REAR_EYE\" }, ball_joint = { set = \"BALL_JOINT\" } }\n",
    "surface_set = \"SURFACE\"\n",
];

/// The default car with every part rigid (the LCAs with the config's rigid mass properties).
fn rigid_toml() -> String {
    with_lca(DEFAULT_TOML, "")
}

/// `toml` (the default car, changed elsewhere) with the LCA's flexible keys replaced by
/// `keys` (TOML lines in `[front.lca]`).
fn with_lca(toml: &str, keys: &str) -> String {
    let lca = toml.find("[front.lca]\n").expect("the LCA's table");
    let split = lca + "[front.lca]\n".len();
    let (head, mut tail) = (toml[..split].to_string(), toml[split..].to_string());
    for key in FLEX_LCA {
        assert!(tail.contains(key), "{key}");
        tail = tail.replacen(key, "", 1);
    }
    head + keys + &tail
}

fn rigid_built() -> Built {
    let cfg = VehicleConfig::from_toml(&rigid_toml(), "rigid.toml").unwrap();
    build(&cfg, &RigidOnly, "rigid.toml").expect("rigid car builds")
}

/// The on-tire mode where `dof` of `part` carries the largest kinetic-energy fraction,
/// among modes below `max_hz`: (frequency, fraction).
fn dominant(b: &Built, modes: &Modes, part: &str, dof: usize, max_hz: f64) -> (f64, f64) {
    let mut best = (0.0, -1.0);
    for i in 0..modes.omega2.len() {
        let f = modes.frequency_hz(i);
        if f == 0.0 || f > max_hz {
            continue;
        }
        let e = b.energy_by_part(modes.phi.column(i).as_slice());
        let frac: f64 = e
            .iter()
            .filter(|(n, _, _)| n == part)
            .map(|(_, _, d)| d[dof])
            .sum();
        if frac > best.1 {
            best = (f, frac);
        }
    }
    best
}

#[test]
fn default_car_is_a_c_segment_sedan() {
    let cfg = VehicleConfig::default_car();
    let b = default_built();
    assert!(
        (1300.0..=1450.0).contains(&b.total_mass_kg),
        "mass {}",
        b.total_mass_kg
    );
    assert!((b.layout.wheelbase_m - 2.64).abs() < 1e-12);
    assert!((1.50..=1.60).contains(&b.layout.track_front_m));
    assert_eq!(b.model.wheels.len(), 4);
    assert_eq!(b.model.dampers.len(), 4);
    assert_eq!(b.model.stops.len(), 8);
    assert_eq!(cfg.tire().unwrap().vertical_stiffness_npm, 230e3);
    // The front LCAs are flexible (the stress the demo and the tire study recover).
    let names: Vec<&str> = b.model.components.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["lca_FL", "lca_FR"]);
    // The total mass is that of the parts as built: the flexible LCA's FE mass, not the
    // config's rigid mass_kg.
    let s = &b.layout.structure;
    let parts: f64 = s.parts.iter().map(|p| p.mass_kg()).sum();
    assert_eq!(b.total_mass_kg, parts);
    assert_eq!(b.model.vehicle.mass_kg, parts);
}

#[test]
fn static_wheel_loads_sum_to_weight_and_split_by_lever_rule() {
    let b = default_built();
    let mg = b.total_mass_kg * b.gravity_mps2;
    let sum: f64 = b.wheel_loads_n.iter().sum();
    assert!(((sum - mg) / mg).abs() < 1e-3, "sum {sum} vs m g {mg}");
    // Tighter: the solve is exact to round-off.
    assert!(((sum - mg) / mg).abs() < 1e-9);
    // The axle split follows from the pitch moment balance alone (the car is symmetric):
    // F_front = m g (x_cg − x_rear) / wheelbase, with the CG of all parts as built (a
    // flexible part's mass and CG are its FE model's).
    let s = &b.layout.structure;
    let mut mx = 0.0;
    for p in &s.parts {
        let (mass_kg, cg_m) = match &p.body {
            PartBody::Rigid { mass_kg, cg_m, .. } => (*mass_kg, *cg_m),
            PartBody::Flexible(se) => (se.mass_kg, se.cg_m),
        };
        mx += mass_kg * cg_m[0];
    }
    let x_cg = mx / b.total_mass_kg;
    let x_rear = -b.layout.wheelbase_m;
    let front = mg * (x_cg - x_rear) / b.layout.wheelbase_m;
    let f_front = b.wheel_loads_n[0] + b.wheel_loads_n[1];
    // Within 5e-4, not exactly: the suspension's static deflection moves the wheel centres
    // fore and aft, the longitudinal contact springs resist it with a force pair, and the
    // front and rear contact points lie at their own loaded radii below the centres (0.298
    // / 0.304 m), so that pair has a small pitch moment (a few N of axle load).
    assert!((f_front / front - 1.0).abs() < 5e-4, "{f_front} vs {front}");
    // Left/right symmetric.
    assert!((b.wheel_loads_n[0] / b.wheel_loads_n[1] - 1.0).abs() < 1e-9);
    assert!((b.wheel_loads_n[2] / b.wheel_loads_n[3] - 1.0).abs() < 1e-9);
    // Front axle load share of a front-engined C-segment car: 58–64 %.
    assert!(
        (0.58..0.64).contains(&(f_front / mg)),
        "front share {}",
        f_front / mg
    );
    // The model carries them.
    for (w, l) in b.model.wheels.iter().zip(&b.wheel_loads_n) {
        assert_eq!(w.static_load_n, *l);
    }
    // Coil springs are compressed by the weight (negative = compression) and carry most
    // of the corner load: front spring force ≈ corner sprung load / motion ratio, 2.5–5 kN.
    let names: Vec<&str> = s.elements.iter().map(|e| e.name.as_str()).collect();
    let i = names.iter().position(|n| *n == "spring_FL").unwrap();
    let f = b.element_static_force_n[i];
    assert!(
        (-5000.0..-2500.0).contains(&f),
        "spring_FL static force {f}"
    );
}

#[test]
fn ride_modes_are_in_the_usual_ranges() {
    let b = default_built();
    let m = b.on_tire_modes().unwrap();
    let (bounce, fb) = dominant(&b, &m, "body", 2, 5.0);
    let (pitch, fp) = dominant(&b, &m, "body", 4, 5.0);
    let (roll, fr) = dominant(&b, &m, "body", 3, 5.0);
    let (hop_f, fh) = dominant(&b, &m, "knuckle_FL", 2, 40.0);
    let (hop_r, fhr) = dominant(&b, &m, "arm_RL", 2, 40.0);
    eprintln!(
        "bounce {bounce:.3} Hz ({fb:.2}), pitch {pitch:.3} Hz ({fp:.2}), roll {roll:.3} Hz ({fr:.2}), hop front {hop_f:.2} Hz ({fh:.2}), rear {hop_r:.2} Hz ({fhr:.2})"
    );
    assert!((1.0..=1.6).contains(&bounce), "bounce {bounce}");
    assert!((1.0..=1.8).contains(&pitch), "pitch {pitch}");
    assert!((1.0..=2.5).contains(&roll), "roll {roll}");
    assert!((10.0..=15.0).contains(&hop_f), "front wheel hop {hop_f}");
    assert!((10.0..=15.0).contains(&hop_r), "rear wheel hop {hop_r}");
    // Bounce and pitch are distinct modes, each dominated by its body motion.
    assert!(fb > 0.4 && fp > 0.4 && fr > 0.3);
    assert!((bounce - pitch).abs() > 0.01);
    // Quarter-car estimate of the front hop: sqrt((k_tire + wheel rate)/m_unsprung)/2π
    // lies within 20 % (the LCA, strut rod and the bushings' rates shift it a little).
    let mu: f64 = 33.0 + 0.5 * 3.8 + 0.5 * 1.2;
    let est = ((230e3 + 28e3) / mu).sqrt() / (2.0 * std::f64::consts::PI);
    assert!(
        (hop_f / est - 1.0).abs() < 0.2,
        "hop {hop_f} vs estimate {est}"
    );
}

#[test]
fn free_modes_are_mass_normalized_and_six_are_rigid() {
    let b = default_built();
    let fm = &b.free_modes;
    let rigid = fm.omega2.iter().filter(|&&w| w == 0.0).count();
    assert_eq!(rigid, 6);
    let n = fm.phi.ncols();
    let mm = fm.phi.transpose() * &b.mass * &fm.phi;
    let kk = fm.phi.transpose() * &b.stiffness_free * &fm.phi;
    let kmax = fm.omega2.iter().cloned().fold(0.0, f64::max);
    for i in 0..n {
        for j in 0..n {
            let e = if i == j { 1.0 } else { 0.0 };
            assert!((mm[(i, j)] - e).abs() < 1e-9, "M[{i},{j}] = {}", mm[(i, j)]);
            let ke = if i == j { fm.omega2[i] } else { 0.0 };
            assert!(
                (kk[(i, j)] - ke).abs() < 1e-9 * kmax,
                "K[{i},{j}] = {} vs {ke}, kmax {kmax}, w_i {} w_j {}, M {}",
                kk[(i, j)],
                fm.omega2[i],
                fm.omega2[j],
                mm[(i, j)]
            );
        }
    }
    // The rigid-body modes span exactly the six rigid motions of the assembly.
    let r = b.layout.structure.rigid_body_modes();
    let rig = fm.phi.columns(0, 6);
    let proj = rig * (rig.transpose() * &b.mass * &r);
    let perr = (proj - &r).amax();
    assert!(
        perr < 1e-9 * r.amax(),
        "rigid span error {perr} of {}",
        r.amax()
    );
    assert!(
        (&b.stiffness_free * &r).amax() < 1e-6,
        "rigid motion strains the structure"
    );
    // Strain energy of the elements and the superelements' own K_cb equals ω² for each
    // elastic mode (assembly consistency).
    for i in 6..n {
        let phi = fm.phi.column(i);
        let mut u: f64 = b
            .layout
            .structure
            .elements
            .iter()
            .map(|e| {
                let d = e.row.dot(phi.as_slice());
                e.k * d * d
            })
            .sum();
        for p in &b.layout.structure.parts {
            if let PartBody::Flexible(se) = &p.body {
                let x = phi.rows(p.offset, se.k_cb.nrows());
                u += (x.transpose() * &se.k_cb * x)[(0, 0)];
            }
        }
        assert!(
            (u / fm.omega2[i] - 1.0).abs() < 1e-7,
            "mode {i}: {u} vs {}",
            fm.omega2[i]
        );
    }
    // The first elastic mode of the free car is a suspension mode of a few Hz (no tires).
    assert!(fm.frequency_hz(6) > 0.5);
    // Modal damping is a strain-energy mean of the element ratios.
    for (i, z) in b.damping_ratios.iter().enumerate() {
        if i < 6 {
            assert_eq!(*z, 0.0);
        } else {
            assert!((0.002 - 1e-12..=0.05 + 1e-12).contains(z), "ζ[{i}] = {z}");
        }
    }
}

/// The model file's rows alone rebuild the car on its tires: adding the linear tire springs
/// at the contact rows to diag(ω²) must give the on-tire ride frequencies of the full
/// assembly (mode truncation at 400 Hz costs a little static flexibility).
#[test]
fn model_rows_reproduce_on_tire_modes() {
    let b = default_built();
    let m = &b.model;
    let n = m.n_modes();
    let mut k = DMatrix::<f64>::zeros(n, n);
    for (j, mode) in m.modes.iter().enumerate() {
        let w = 2.0 * std::f64::consts::PI * mode.frequency_hz;
        k[(j, j)] = w * w;
    }
    let cfg = VehicleConfig::default_car();
    let kz = cfg.tire().unwrap().vertical_stiffness_npm;
    for a in m.attachments.iter() {
        let springs: &[(rtm::Direction, f64)] = match a.kind {
            rtm::AttachmentKind::TireContact => &[
                (rtm::Direction::Y, cfg.tire_contact.lateral_stiffness_npm),
                (rtm::Direction::Z, kz),
            ],
            rtm::AttachmentKind::WheelCentre => &[(
                rtm::Direction::X,
                cfg.tire_contact.longitudinal_stiffness_npm,
            )],
            _ => &[],
        };
        for &(dir, kk) in springs {
            let r = a.row(dir, n).unwrap();
            for i in 0..n {
                for j in 0..n {
                    k[(i, j)] += kk * r[i] * r[j];
                }
            }
        }
    }
    let reduced = modes::solve_modes(&k, &DMatrix::identity(n, n), 1e-6).unwrap();
    let full = b.on_tire_modes().unwrap();
    let mut checked = 0;
    for i in 0..n {
        let f_full = full.frequency_hz(i);
        if f_full > 30.0 {
            break;
        }
        let f_red = reduced.frequency_hz(i);
        assert!(
            (f_red / f_full - 1.0).abs() < 0.01,
            "mode {i}: {f_red} vs {f_full}"
        );
        checked += 1;
    }
    assert!(checked >= 10, "only {checked} modes below 30 Hz");
    // `on_tire_frequencies` (what `vpg model build` and `info` print) is this computation.
    let fi = on_tire_frequencies(m, 1000).unwrap();
    for i in 0..n {
        let f = reduced.frequency_hz(i);
        assert!(
            (fi[i] - f).abs() <= 1e-9 * f.max(1.0),
            "mode {i}: {} vs {f}",
            fi[i]
        );
    }
}

#[test]
fn model_file_round_trips_and_refuses_corruption() {
    let b = default_built();
    let bytes = b.model.encode().unwrap();
    let back = rtm::Model::decode(&bytes).unwrap();
    assert_eq!(back, b.model);
    let mut bad = bytes.clone();
    let k = bad.len() / 2;
    bad[k] ^= 0x40;
    assert!(matches!(
        rtm::Model::decode(&bad),
        Err(rtm::ModelError::Checksum { .. })
    ));
    let mut other = bytes.clone();
    other[8] = other[8].wrapping_add(1);
    assert!(matches!(
        rtm::Model::decode(&other),
        Err(rtm::ModelError::Version { .. })
    ));
    assert!(rtm::Model::decode(&bytes[..bytes.len() - 3]).is_err());
    // Same config, same bytes.
    assert_eq!(default_built().model.encode().unwrap(), bytes);
}

#[test]
fn dampers_and_stops_are_oriented_and_tabulated() {
    let b = default_built();
    let m = &b.model;
    for d in &m.dampers {
        // Upper end above the lower one: the axis from lower to upper points up.
        assert!(d.axis[2] > 0.9, "{} axis {:?}", d.name, d.axis);
        // Signed table through zero, extension positive and larger than compression (a
        // passenger-car damper has about 2–3 times more rebound than bound force).
        let i0 = d.velocity_mps.iter().position(|&v| v == 0.0).unwrap();
        assert_eq!(d.force_n[i0], 0.0);
        let last = d.force_n.len() - 1;
        assert!(d.force_n[last] > 0.0 && d.force_n[0] < 0.0);
        assert!(d.force_n[last] > 1.5 * -d.force_n[0]);
    }
    // Damper stroke row of mode j: n·(φ_upper − φ_lower); a unit stroke relative velocity.
    // Rebound stops have larger gaps than bump stops on this car.
    assert!(m.stops.iter().all(|s| s.gap_m > 0.04));
    // Front dampers on the strut: the upper end on the rod; the lower end on the knuckle.
    assert_eq!(m.attachments[m.dampers[0].a].name, "damper_upper_FL");
    assert_eq!(m.attachments[m.dampers[0].b].name, "damper_lower_FL");
    assert_eq!(m.rig_points.len(), 4);
}

#[test]
fn config_errors_name_the_field() {
    let bad = DEFAULT_TOML.replace("mass_kg = 1260.0", "mass_kg = -5.0");
    let e = VehicleConfig::from_toml(&bad, "car.toml").unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("car.toml") && msg.contains("body.mass_kg"),
        "{msg}"
    );
    let bad = DEFAULT_TOML.replace("spring_rate_npm = 20000.0", "spring_rate_npm = nan");
    let msg = VehicleConfig::from_toml(&bad, "car.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("front.spring_rate_npm"), "{msg}");
    let bad = DEFAULT_TOML.replace("gravity_mps2 = 9.81", "gravity_mps2 = 9.81\ngravity = 1");
    let msg = VehicleConfig::from_toml(&bad, "car.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("line") && msg.contains("gravity"), "{msg}");
    let bad = DEFAULT_TOML.replace("belt_mass_kg = 7.2", "belt_mass_kg = 7.2\nbelt_mas = 1.0");
    let msg = VehicleConfig::from_toml(&bad, "car.toml")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("tire.belt_mas") && msg.contains("unknown"),
        "{msg}"
    );
    let bad = DEFAULT_TOML.replace("belt_mass_kg = 7.2", "belt_mass_kg = \"heavy\"");
    let msg = VehicleConfig::from_toml(&bad, "car.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("tire.belt_mass_kg"), "{msg}");
    // Integers are accepted for floats.
    let ok = DEFAULT_TOML.replace("belt_mass_kg = 7.2", "belt_mass_kg = 7");
    assert_eq!(
        VehicleConfig::from_toml(&ok, "car.toml")
            .unwrap()
            .tire()
            .unwrap()
            .belt_mass_kg,
        7.0
    );
    // A hard point on the wrong side.
    let bad = DEFAULT_TOML.replace(
        "ball_joint_m = [0.0, 0.720, 0.160]",
        "ball_joint_m = [0.0, -0.720, 0.160]",
    );
    let msg = VehicleConfig::from_toml(&bad, "car.toml")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("front.ball_joint_m"), "{msg}");
    // A flexible part without a library is refused with the field named.
    let cfg = VehicleConfig::from_toml(DEFAULT_TOML, "car.toml").unwrap();
    let msg = build(&cfg, &RigidOnly, "car.toml").unwrap_err().to_string();
    assert!(msg.contains("front.lca.model"), "{msg}");
}

#[test]
fn a_mechanism_is_reported() {
    // Free the LCA rear bushing and the front bushing's rotations: the LCA can then spin
    // about the line through its front bushing and ball joint, rigid or flexible: one
    // mechanism per side, 6 + 2 zero modes.
    for (toml, lib) in [
        (rigid_toml(), &RigidOnly as &dyn ComponentLibrary),
        (DEFAULT_TOML.to_string(), &BuiltinComponents),
    ] {
        mechanism_is_reported(&toml, lib);
    }
}

fn mechanism_is_reported(toml: &str, lib: &dyn ComponentLibrary) {
    let bad = toml
        .replace(
            "lca_rear_bushing = { k_trans_npm = [1.0e6, 2.5e6, 2.5e6], k_rot_nmprad = [300.0, 300.0, 300.0]",
            "lca_rear_bushing = { k_trans_npm = [0.0, 0.0, 0.0], k_rot_nmprad = [0.0, 0.0, 0.0]",
        )
        .replace(
            "k_rot_nmprad = [300.0, 400.0, 400.0], axis = [1.0, 0.0, 0.0]",
            "k_rot_nmprad = [0.0, 0.0, 0.0], axis = [1.0, 0.0, 0.0]",
        );
    assert_ne!(bad, toml);
    let cfg = VehicleConfig::from_toml(&bad, "car.toml").unwrap();
    let e = build(&cfg, lib, "car.toml").unwrap_err();
    assert!(matches!(e, BuildError::Mechanism { count: 8, .. }), "{e}");
}

/// A rigid box on four vertical ground springs: heave √(4k/m), pitch √(k·Σx²/Iyy),
/// roll √(k·Σy²/Ixx).
#[test]
fn rigid_body_on_springs_matches_analytic() {
    let mut s = Structure::default();
    let (m, ixx, iyy) = (1000.0, 400.0, 1600.0);
    let body = s.add_rigid(
        "body",
        m,
        [0.0, 0.0, 0.5],
        [[ixx, 0.0, 0.0], [0.0, iyy, 0.0], [0.0, 0.0, 1800.0]],
    );
    let k = 20_000.0;
    for (x, y) in [(1.2, 0.75), (1.2, -0.75), (-1.3, 0.75), (-1.3, -0.75)] {
        s.add_bushing(
            "corner",
            body,
            None,
            [x, y, 0.5],
            bushing_axes([1.0, 0.0, 0.0]),
            [5.0e4, 5.0e4, k],
            [0.0, 0.0, 0.0],
            Material::Steel,
        )
        .unwrap();
    }
    let modes = modes::solve_modes(&s.stiffness(), &s.mass(), 1e-6).unwrap();
    let f: Vec<f64> = modes.frequencies_hz();
    let two_pi = 2.0 * std::f64::consts::PI;
    let heave = (4.0 * k / m).sqrt() / two_pi;
    // Springs at x = 1.2 and −1.3 about the CG: heave and pitch couple (k·Σx = −0.2k·2);
    // solve the 2×2 exactly.
    let sx: f64 = 2.0 * (1.2 - 1.3);
    let sxx: f64 = 2.0 * (1.2f64.powi(2) + 1.3f64.powi(2));
    let (a, bb, c) = (4.0 * k / m, -k * sx / (m * iyy).sqrt(), k * sxx / iyy);
    let mean = 0.5 * (a + c);
    let d = (0.25 * (a - c).powi(2) + bb * bb).sqrt();
    let (l1, l2) = (mean - d, mean + d);
    let roll = (k * 4.0 * 0.75f64.powi(2) / ixx).sqrt() / two_pi;
    for target in [l1.sqrt() / two_pi, l2.sqrt() / two_pi, roll] {
        assert!(
            f.iter().any(|&x| (x / target - 1.0).abs() < 1e-9),
            "{target} not in {f:?} (heave alone {heave})"
        );
    }
    // Static: the weight is carried by the springs.
    let u = modes::solve_static(&s.stiffness(), &s.gravity_load(9.81)).unwrap();
    let load: f64 = s
        .elements
        .iter()
        .filter(|e| e.name.ends_with(".kz"))
        .map(|e| e.k * e.row.dot(u.as_slice()))
        .sum();
    // Ground springs' rows measure ground minus body: compressed by the weight.
    assert!((load / (m * 9.81) - 1.0).abs() < 1e-10, "{load}");
}

/// The rigid-body mass matrix of a body about a reference point (6×6 [u; θ] at the point).
fn rigid_mass_about(m: f64, inertia_cg: [[f64; 3]; 3], r_cg: [f64; 3]) -> DMatrix<f64> {
    // u_cg = u + θ × r  =>  T = [I, −[r]×; 0, I]; M = Tᵀ diag(m, I_cg) T.
    let mut t = DMatrix::<f64>::identity(6, 6);
    let [rx, ry, rz] = r_cg;
    let skew = [[0.0, -rz, ry], [rz, 0.0, -rx], [-ry, rx, 0.0]];
    for i in 0..3 {
        for j in 0..3 {
            t[(i, 3 + j)] = -skew[i][j];
        }
    }
    let mut d = DMatrix::<f64>::zeros(6, 6);
    for i in 0..3 {
        d[(i, i)] = m;
        for j in 0..3 {
            d[(3 + i, 3 + j)] = inertia_cg[i][j];
        }
    }
    t.transpose() * d * t
}

/// A superelement with one boundary node and one interior mode built by hand from a rigid
/// carrier with an internal mass on a vertical spring (Craig-Bampton by hand: the
/// constraint mode carries the mass rigidly, the fixed-interface mode has ω² = k/m₂).
fn hand_superelement(node: [f64; 3]) -> (Superelement, f64, f64) {
    let (m1, m2, k) = (10.0, 2.0, 8.0e4);
    let inertia = [[0.3, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 0.5]];
    let cg = [node[0] + 0.1, node[1] + 0.05, node[2] - 0.02];
    let r = [cg[0] - node[0], cg[1] - node[1], cg[2] - node[2]];
    // Carrier + internal point mass m2 at the CG moving rigidly with the carrier.
    let mut mbb = rigid_mass_about(m1, inertia, r);
    mbb += rigid_mass_about(m2, [[0.0; 3]; 3], r);
    let mut m_cb = DMatrix::<f64>::zeros(7, 7);
    m_cb.view_mut((0, 0), (6, 6)).copy_from(&mbb);
    // Coupling: interior displacement z = (rigid z at the CG) + φ q, φ = 1/√m2.
    let phi = 1.0 / m2.sqrt();
    // Rigid z at the CG: uz + θx r_y − θy r_x.
    let rz_row = [0.0, 0.0, 1.0, r[1], -r[0], 0.0];
    for i in 0..6 {
        m_cb[(i, 6)] = m2 * phi * rz_row[i];
        m_cb[(6, i)] = m_cb[(i, 6)];
    }
    m_cb[(6, 6)] = 1.0;
    let mut k_cb = DMatrix::<f64>::zeros(7, 7);
    k_cb[(6, 6)] = k / m2;
    let se = Superelement {
        name: "carrier".into(),
        boundary: vec![BoundaryNode {
            name: "hub".into(),
            position_m: node,
        }],
        n_interior_modes: 1,
        m_cb,
        k_cb,
        t_orth: DMatrix::identity(7, 7),
        orth_hz: vec![0.0; 7],
        rigid_modes: 6,
        nodes_m: vec![],
        fe_dof: 0,
        stress_shapes: vec![],
        shell_nodes: vec![],
        stress_shapes_bottom: vec![],
        surface_nodes: vec![],
        hex8: vec![],
        beam2: vec![],
        tri3: vec![],
        mass_kg: m1 + m2,
        cg_m: cg,
        inertia_kgm2: inertia,
    };
    (se, m2, k)
}

#[test]
fn superelement_matches_equivalent_rigid_assembly() {
    let node = [0.3, 0.6, 0.4];
    let (se, m2, k) = hand_superelement(node);
    let ground = |s: &mut Structure, part: usize| {
        s.add_bushing(
            "mount",
            part,
            None,
            node,
            bushing_axes([1.0, 0.0, 0.0]),
            [1e5, 2e5, 3e5],
            [1e3, 2e3, 3e3],
            Material::Rubber,
        )
        .unwrap();
    };
    // Flexible version.
    let mut a = Structure::default();
    let p = a.add_flexible(se.clone()).unwrap();
    ground(&mut a, p);
    // Rigid version: carrier and the internal mass as a tiny-inertia body on a z spring.
    let mut b = Structure::default();
    let cg = se.cg_m;
    let carrier = b.add_rigid(
        "carrier",
        10.0,
        cg,
        [[0.3, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 0.5]],
    );
    ground(&mut b, carrier);
    // The internal mass only moves in z relative to the carrier: stiff x, y and rotations.
    let inner = b.add_rigid(
        "inner",
        m2,
        cg,
        [[1e-9, 0.0, 0.0], [0.0, 1e-9, 0.0], [0.0, 0.0, 1e-9]],
    );
    b.add_bushing(
        "inner",
        carrier,
        Some(inner),
        cg,
        bushing_axes([1.0, 0.0, 0.0]),
        [1e12, 1e12, k],
        [0.0, 0.0, 0.0],
        Material::Steel,
    )
    .unwrap();
    let fa = modes::solve_modes(&a.stiffness(), &a.mass(), 1e-6)
        .unwrap()
        .frequencies_hz();
    let fb = modes::solve_modes(&b.stiffness(), &b.mass(), 1e-6)
        .unwrap()
        .frequencies_hz();
    // The rigid version has 5 more (spurious, very high or zero-inertia) DOFs; the 7
    // physical modes below 1 kHz must agree.
    let fb: Vec<f64> = fb.into_iter().filter(|&f| f > 0.1 && f < 1e3).collect();
    assert_eq!(fa.len(), 7);
    assert_eq!(fb.len(), 7, "{fb:?}");
    for (x, y) in fa.iter().zip(&fb) {
        assert!((x / y - 1.0).abs() < 1e-5, "{fa:?} vs {fb:?}");
    }
    // Gravity on the superelement: total vertical load m g.
    let g = a.gravity_load(9.81);
    let rz = {
        let mut v = DVector::zeros(7);
        v[2] = 1.0;
        v
    };
    assert!(((g.transpose() * rz)[(0, 0)] + 12.0 * 9.81).abs() < 1e-12);
}

#[test]
fn mirrored_superelement_has_mirrored_frequencies_and_positions() {
    let node = [0.3, 0.6, 0.4];
    let (se, _, _) = hand_superelement(node);
    let right = mirror_superelement(&se, "carrier_R");
    assert_eq!(right.boundary[0].position_m, [0.3, -0.6, 0.4]);
    let mount = |s: &mut Structure, part: usize, p: [f64; 3], axis: [f64; 3]| {
        s.add_bushing(
            "mount",
            part,
            None,
            p,
            bushing_axes(axis),
            [1e5, 2e5, 3e5],
            [1e3, 2e3, 3e3],
            Material::Rubber,
        )
        .unwrap();
    };
    let mut a = Structure::default();
    let pa = a.add_flexible(se).unwrap();
    mount(&mut a, pa, node, [1.0, 0.3, 0.2]);
    let mut b = Structure::default();
    let pb = b.add_flexible(right).unwrap();
    mount(&mut b, pb, [0.3, -0.6, 0.4], [1.0, -0.3, 0.2]);
    let fa = modes::solve_modes(&a.stiffness(), &a.mass(), 1e-6)
        .unwrap()
        .frequencies_hz();
    let fb = modes::solve_modes(&b.stiffness(), &b.mass(), 1e-6)
        .unwrap()
        .frequencies_hz();
    for (x, y) in fa.iter().zip(&fb) {
        assert!((x / y - 1.0).abs() < 1e-9, "{fa:?} vs {fb:?}");
    }
}

#[test]
fn flexible_component_map_recovers_component_coordinates() {
    // A library that supplies the hand-made superelement as the LCA, with its boundary
    // nodes at the LCA hard points: three nodes, rigidly tied, plus one interior mode.
    struct Lib;
    impl ComponentLibrary for Lib {
        fn superelement(
            &self,
            req: &ComponentRequest<'_>,
        ) -> Result<Superelement, crate::components::LibraryError> {
            assert_eq!(req.kind, "lca");
            Ok(three_node_lca(&req.hard_points))
        }
    }
    let flex = DEFAULT_TOML.replace("lca = { mass_kg", "lca = { model = \"flexible\", mass_kg");
    let cfg = VehicleConfig::from_toml(&flex, "car.toml").unwrap();
    let b = build(&cfg, &Lib, "car.toml").unwrap();
    assert_eq!(b.model.components.len(), 2);
    let c = &b.model.components[0];
    assert_eq!(c.name, "lca_FL");
    let n = b.model.n_modes();
    assert_eq!(c.map.len(), c.modes * n);
    // For each kept system mode j: η = map[:, j] must equal Tᵀ M_cb φ_part,j, and
    // the component's CB coordinates rebuilt from η (with its rigid part) give φ back.
    let s = &b.layout.structure;
    let pi = s.part_index("lca_FL").unwrap();
    let p = &s.parts[pi];
    let PartBody::Flexible(se) = &p.body else {
        panic!()
    };
    let ncb = se.m_cb.nrows();
    for j in [6usize, 10, n - 1] {
        let x = b.free_modes.phi.column(j).rows(p.offset, ncb).into_owned();
        let eta_all = se.t_orth.transpose() * &se.m_cb * &x;
        let back = &se.t_orth * &eta_all;
        assert!((back - &x).amax() < 1e-9 * x.amax().max(1e-12));
        for r in 0..c.modes {
            let v = c.map[r * n + j];
            assert!((v - eta_all[se.rigid_modes + r]).abs() < 1e-12);
        }
    }
    // The flexible LCA car's ride modes stay in range (the LCA's mode is far above).
    let m = b.on_tire_modes().unwrap();
    let (hop, _) = dominant(&b, &m, "knuckle_FL", 2, 40.0);
    assert!((10.0..=15.0).contains(&hop), "{hop}");
    // Model round trip with the component.
    let back = rtm::Model::decode(&b.model.encode().unwrap()).unwrap();
    assert_eq!(back.components[1].name, "lca_FR");
}

/// A three-node "LCA" superelement: a rigid arm (mass 3.8 kg) whose three hard points are
/// tied by stiff elastic links, reduced to CB form by hand (all interior DOFs are boundary
/// nodes, so the reduction is exact) plus one fixed-interface mode of an internal mass.
fn three_node_lca(hard: &[(&'static str, [f64; 3])]) -> Superelement {
    // Build with a Structure of three small rigid bodies joined by stiff bushings, then
    // take its M and K as the CB matrices of a 3-node superelement (rotations and
    // translations of each node are the physical boundary DOFs).
    let mut s = Structure::default();
    let mut ids = Vec::new();
    for (_, p) in hard {
        ids.push(s.add_rigid(
            "n",
            1.2,
            *p,
            [[1e-3, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]],
        ));
    }
    for a in 0..3 {
        let b = (a + 1) % 3;
        let pa = hard[a].1;
        let pb = hard[b].1;
        let mid = [
            (pa[0] + pb[0]) / 2.0,
            (pa[1] + pb[1]) / 2.0,
            (pa[2] + pb[2]) / 2.0,
        ];
        s.add_bushing(
            "arm",
            ids[a],
            Some(ids[b]),
            mid,
            bushing_axes([1.0, 0.0, 0.0]),
            [2e8, 2e8, 2e8],
            [2e5, 2e5, 2e5],
            Material::Steel,
        )
        .unwrap();
    }
    let m_b = s.mass();
    let k_b = s.stiffness();
    let nb = 18;
    let mut m_cb = DMatrix::<f64>::zeros(nb + 1, nb + 1);
    let mut k_cb = DMatrix::<f64>::zeros(nb + 1, nb + 1);
    m_cb.view_mut((0, 0), (nb, nb)).copy_from(&m_b);
    k_cb.view_mut((0, 0), (nb, nb)).copy_from(&k_b);
    // Interior mode: an internal 0.2 kg mass on a 1e6 N/m spring at node 0 (ω² = 5e6).
    m_cb[(nb, nb)] = 1.0;
    k_cb[(nb, nb)] = 5e6;
    let mi: f64 = 0.2;
    let phi = 1.0 / mi.sqrt();
    m_cb[(2, nb)] = mi * phi;
    m_cb[(nb, 2)] = mi * phi;
    m_cb[(2, 2)] += mi;
    let modes = modes::solve_modes(&k_cb, &m_cb, 1e-3).unwrap();
    let rigid = modes.omega2.iter().filter(|&&w| w == 0.0).count();
    Superelement {
        name: "lca".into(),
        boundary: hard
            .iter()
            .map(|(n, p)| BoundaryNode {
                name: n.to_string(),
                position_m: *p,
            })
            .collect(),
        n_interior_modes: 1,
        orth_hz: modes.frequencies_hz(),
        t_orth: modes.phi,
        rigid_modes: rigid,
        m_cb,
        k_cb,
        nodes_m: vec![],
        fe_dof: 0,
        stress_shapes: vec![],
        shell_nodes: vec![],
        stress_shapes_bottom: vec![],
        surface_nodes: vec![],
        hex8: vec![],
        beam2: vec![],
        tri3: vec![],
        mass_kg: 3.6 + mi,
        cg_m: hard[0].1,
        inertia_kgm2: [[0.03, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.07]],
    }
}

/// `vpg model info`'s ride frequencies from the model file alone are the build's: the
/// file's modes with the same tire springs the build stood the car on (vertical and lateral
/// at the contact point, longitudinal at the wheel centre). Against the full assembly on
/// those springs they differ only by the modes left out above the 400 Hz cut-off.
#[test]
fn on_tire_frequencies_from_the_model_file() {
    let b = default_built();
    let f = on_tire_frequencies(&b.model, 1000).unwrap();
    // Every wheel carries its contact springs, so the car is held in all six directions.
    for w in &b.model.wheels {
        let c = w.contact_springs.unwrap();
        assert_eq!(
            b.model.attachments[c.contact].name,
            format!("tire_contact_{}", w.name)
        );
        assert_eq!(c.longitudinal_stiffness_npm, 250e3);
        assert_eq!(c.lateral_stiffness_npm, 150e3);
    }
    assert_eq!(f.iter().filter(|&&x| x == 0.0).count(), 0, "{:?}", &f[..8]);
    let full = b.on_tire_modes().unwrap().frequencies_hz();
    let mut checked = 0;
    for (x, y) in f.iter().zip(&full) {
        if *y > 30.0 {
            break;
        }
        assert!((x / y - 1.0).abs() < 2e-4, "{x} vs {y}");
        checked += 1;
    }
    eprintln!(
        "model file {:?}\nassembly   {:?}",
        &f[..checked],
        &full[..checked]
    );
    assert!(checked >= 10);
    // The wheel hops (10–16 Hz) are the assembly's within 5·10⁻⁵: the rear hop used to read
    // 15.97 Hz from the file (vertical springs only) against the build's 15.09 Hz.
    let hops: Vec<(f64, f64)> = f
        .iter()
        .zip(&full)
        .filter(|(_, y)| (10.0..16.0).contains(*y))
        .map(|(x, y)| (*x, *y))
        .collect();
    assert_eq!(hops.len(), 4, "{hops:?}");
    for (x, y) in hops {
        assert!((x / y - 1.0).abs() < 5e-5, "{x} vs {y}");
    }
    assert!(on_tire_frequencies(&b.model, 10).is_none());
    // Without contact springs (a model of the old kind): vertical springs at the wheel
    // centres only, surge, sway and yaw free.
    let mut m = b.model.clone();
    for w in &mut m.wheels {
        w.contact_springs = None;
    }
    let f = on_tire_frequencies(&m, 1000).unwrap();
    assert_eq!(f.iter().filter(|&&x| x == 0.0).count(), 3, "{:?}", &f[..8]);
}

/// The default car's flexible LCAs (the built-in FE solid, coarse mesh), reduced and
/// assembled: each component's orthogonalized elastic modes (6·3 boundary DOFs + 24
/// fixed-interface modes − 6 rigid) appear with their stress shapes, its mass properties are
/// the FE model's, and the car's ride modes barely move against the all-rigid car.
#[test]
fn default_car_flexible_lcas_assemble() {
    let t0 = std::time::Instant::now();
    let b = default_built();
    eprintln!("built in {:.2} s", t0.elapsed().as_secs_f64());
    let m = &b.model;
    assert_eq!(m.components.len(), 2);
    for c in &m.components {
        assert_eq!(c.modes, 18 + 24 - 6, "{}", c.name);
        assert_eq!(c.map.len(), c.modes * m.n_modes());
        let nn = c.nodes_m.len() / 3;
        assert!(nn > 100);
        assert_eq!(c.stress_shapes.len(), c.modes * nn * 6);
        // Elastic modes of a free steel arm: well above the suspension's ride range.
        assert!(c.frequencies_hz[0] > 100.0, "{:?}", &c.frequencies_hz[..3]);
    }
    // Right-hand arm is the mirror image of the left one.
    let (l, r) = (&m.components[0], &m.components[1]);
    assert_eq!(l.frequencies_hz, r.frequencies_hz);
    assert!((l.nodes_m[1] + r.nodes_m[1]).abs() < 1e-12);
    // The config's rigid LCA mass properties are those of the FE arm (within 5 %), so the
    // rigid and the flexible car are the same car.
    let s = &b.layout.structure;
    let PartBody::Flexible(se) = &s.parts[s.part_index("lca_FL").unwrap()].body else {
        panic!("lca_FL is flexible")
    };
    let cfg = VehicleConfig::default_car();
    eprintln!(
        "FE LCA: {} kg, CG {:?}, inertia {:?}",
        se.mass_kg, se.cg_m, se.inertia_kgm2
    );
    assert!((se.mass_kg / cfg.front.lca.mass_kg - 1.0).abs() < 0.05);
    for k in 0..3 {
        assert!(
            (se.cg_m[k] - cfg.front.lca.cg_m[k]).abs() < 0.01,
            "CG {:?}",
            se.cg_m
        );
        let i_fe = se.inertia_kgm2[k][k];
        assert!(
            (i_fe / cfg.front.lca.inertia_kgm2[k] - 1.0).abs() < 0.05,
            "I {i_fe}"
        );
    }
    let sum: f64 = b.wheel_loads_n.iter().sum();
    let mg = b.total_mass_kg * b.gravity_mps2;
    assert!((sum / mg - 1.0).abs() < 1e-9);
    assert_eq!(b.free_modes.omega2.iter().filter(|&&w| w == 0.0).count(), 6);
    // Ride modes against the rigid car: bounce, pitch, roll within 0.5 %, wheel hop
    // within 2 % (the arm's own compliance is in series with the tire and the spring).
    let rb = rigid_built();
    let (on, onr) = (b.on_tire_modes().unwrap(), rb.on_tire_modes().unwrap());
    for (part, dof, max_hz, tol) in [
        ("body", 2, 5.0, 0.005),
        ("body", 4, 5.0, 0.005),
        ("body", 3, 5.0, 0.005),
        ("knuckle_FL", 2, 40.0, 0.02),
        ("arm_RL", 2, 40.0, 0.02),
    ] {
        let (f, _) = dominant(&b, &on, part, dof, max_hz);
        let (fr, _) = dominant(&rb, &onr, part, dof, max_hz);
        eprintln!("{part}[{dof}]: flexible {f:.4} Hz, rigid {fr:.4} Hz");
        assert!(
            (f / fr - 1.0).abs() < tol,
            "{part}[{dof}]: {f} vs rigid {fr}"
        );
    }
}

/// The thesis-scale example parses; its flexible parts are those the FE library meshes at
/// hard points, with the seed's Table 2.1 mode counts. (Building it is a minutes-long job
/// for `vpg model build`, not a unit test.)
#[test]
fn thesis_scale_config_parses() {
    let text = include_str!("../../../vehicles/thesis_scale.toml");
    let cfg = VehicleConfig::from_toml(text, "thesis_scale.toml").unwrap();
    let f = &cfg.front;
    let tie = f.tie_rod.as_ref().unwrap();
    let parts = [
        (&f.lca, 318),
        (&f.strut_rod, 330),
        (tie, 318),
        (&cfg.subframe.part, 426),
        (&cfg.body, 558),
        (&cfg.rear.arm, 360),
    ];
    for (p, n) in parts {
        assert_eq!(p.model, config::ComponentModel::Flexible);
        assert_eq!(p.modes, Some(n));
        assert_eq!(p.mesh.as_deref(), Some("thesis"));
    }
    // Table 2.1: 318·2 + 330·2 + 426 + 318·2 + 558 + 360 = 3276 component modes.
    let per_side = [true, true, true, false, false, false];
    let total: usize = parts
        .iter()
        .zip(per_side)
        .map(|((_, n), two)| if two { 2 * n } else { *n })
        .sum();
    assert_eq!(total, 3276);
    // Everything else equals the default car.
    let d = VehicleConfig::default_car();
    assert_eq!(cfg.body.mass_kg, d.body.mass_kg);
    assert_eq!(cfg.subframe.part.mass_kg, d.subframe.part.mass_kg);
    // (The LCA differs: the thesis-scale car keeps the built-in hexahedral arm, meshed
    // finely enough for Table 2.1's 318 modes, with its own mass properties; the default
    // car's is the forged tet10 arm.)
    assert_eq!(d.front.lca.mesh.as_deref(), Some("meshes/lca_forged.inp"));
    assert_eq!(cfg.front.spring_rate_npm, d.front.spring_rate_npm);
    let e = build(&cfg, &RigidOnly, "thesis_scale.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("body.model"), "{e}");
}

/// The default car with its body (BiW), subframe and twist-beam axle flexible too (coarse
/// meshes, a few dozen modes each): the built-in FE library fits them to the hard points.
fn full_flex_toml(biw_modes: usize, sub_modes: usize, axle_modes: usize) -> String {
    let t = DEFAULT_TOML
        .replace(
            "[body]\nmodel = \"rigid\"",
            &format!("[body]\nmodel = \"flexible\"\nmesh = \"standard\"\nmodes = {biw_modes}"),
        )
        .replace(
            "model = \"rigid\"\nmass_kg = 28.0",
            &format!(
                "model = \"flexible\"\nmesh = \"coarse\"\nmodes = {sub_modes}\nmass_kg = 28.0"
            ),
        )
        .replace(
            "arm = { mass_kg",
            &format!(
                "arm = {{ model = \"flexible\", mesh = \"coarse\", modes = {axle_modes}, mass_kg"
            ),
        );
    let cfg = VehicleConfig::from_toml(&t, "flex.toml").unwrap();
    for p in [&cfg.body, &cfg.subframe.part, &cfg.rear.arm, &cfg.front.lca] {
        assert_eq!(p.model, config::ComponentModel::Flexible);
    }
    t
}

/// A car with flexible BiW, subframe and twist-beam axle besides the LCAs: the FE library
/// fits them to the hard points, the BiW, subframe and axle carry the config's mass properties,
/// the static wheel loads sum to the weight of the parts as built, the ride modes stay in
/// their ranges, and the loaded BiW's global modes are system modes.
#[test]
fn flexible_body_subframe_and_twist_beam_assemble() {
    let cfg = VehicleConfig::from_toml(&full_flex_toml(40, 20, 20), "flex.toml").unwrap();
    let b = build(&cfg, &BuiltinComponents, "flex.toml").unwrap();
    let names: Vec<&str> = b.model.components.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["body", "subframe", "lca_FL", "lca_FR", "rear_axle"]);
    let s = &b.layout.structure;
    let part = |n: &str| &s.parts[s.part_index(n).unwrap()];
    // Body, subframe and axle: exactly the config's mass (the axle: both rigid arms').
    assert!((part("body").mass_kg() / cfg.body.mass_kg - 1.0).abs() < 1e-9);
    assert!((part("subframe").mass_kg() / cfg.subframe.part.mass_kg - 1.0).abs() < 1e-9);
    let axle = part("rear_axle").mass_kg();
    assert!(
        (axle / (2.0 * cfg.rear.arm.mass_kg) - 1.0).abs() < 1e-9,
        "axle {axle} kg"
    );
    let total: f64 = s.parts.iter().map(|p| p.mass_kg()).sum();
    assert_eq!(b.total_mass_kg, total);
    let mg = total * b.gravity_mps2;
    let sum: f64 = b.wheel_loads_n.iter().sum();
    assert!((sum / mg - 1.0).abs() < 1e-9, "{sum} vs {mg}");
    assert!((b.wheel_loads_n[0] / b.wheel_loads_n[1] - 1.0).abs() < 1e-9);
    assert!((b.wheel_loads_n[2] / b.wheel_loads_n[3] - 1.0).abs() < 1e-9);
    assert_eq!(b.free_modes.omega2.iter().filter(|&&w| w == 0.0).count(), 6);
    // On the tires: bounce and pitch within 1 % of the rigid car's (the sprung mass and
    // springs are the same), the three body modes in 1–2.5 Hz, four wheel hops in 10–15 Hz.
    let on = b.on_tire_modes().unwrap().frequencies_hz();
    let onr = rigid_built().on_tire_modes().unwrap().frequencies_hz();
    let on: Vec<f64> = on.into_iter().filter(|&f| f > 0.0).collect();
    let onr: Vec<f64> = onr.into_iter().filter(|&f| f > 0.0).collect();
    eprintln!("on tires: flexible {:?}", &on[..10]);
    eprintln!("on tires: rigid    {:?}", &onr[..10]);
    for k in 0..2 {
        assert!(
            (on[k] / onr[k] - 1.0).abs() < 0.01,
            "{} vs {}",
            on[k],
            onr[k]
        );
    }
    assert!(on[..3].iter().all(|f| (1.0..2.5).contains(f)), "{on:?}");
    assert!(on[3] > 2.5);
    // The four wheel hops, each within 5 % of the rigid car's; the glazed BiW on its RBE3
    // masses (first free mode 13.9 Hz) adds a body mode of its own in this band.
    let hops_rigid: Vec<f64> = onr
        .iter()
        .copied()
        .filter(|f| (10.0..15.0).contains(f))
        .collect();
    assert_eq!(hops_rigid.len(), 4, "{onr:?}");
    for h in &hops_rigid {
        assert!(
            on.iter().any(|f| (f / h - 1.0).abs() < 0.05),
            "wheel hop {h} Hz of the rigid car has no counterpart: {on:?}"
        );
    }
    // BiW global modes: free system modes in 12–66 Hz that are mostly body motion (the
    // glazed BiW carrying 860 kg of trim, powertrain and occupants on RBE3 connections:
    // its first free mode is 13.9 Hz, the bare BiW's 29.0 Hz, see biw_study).
    let fm = &b.free_modes;
    let global: Vec<f64> = (0..fm.omega2.len())
        .filter(|&i| (12.0..=66.0).contains(&fm.frequency_hz(i)))
        .filter(|&i| {
            let e = b.energy_by_part(fm.phi.column(i).as_slice());
            e.iter().find(|x| x.0 == "body").unwrap().1 > 0.8
        })
        .map(|i| fm.frequency_hz(i))
        .collect();
    eprintln!("BiW global system modes {global:?} Hz");
    assert!(global.len() >= 4, "{global:?}");
    let first = b.model.components[0].frequencies_hz[0];
    assert!(
        (13.0..16.0).contains(&first),
        "BiW first free mode {first} Hz"
    );
}

/// A mid-size stand-in for the thesis-scale car: LCAs, strut rods and tie rods flexible with
/// every system mode kept, so the spectrum runs from the rigid-body modes to the MHz modes of
/// the beam and spider interface nodes. The ride modes on the tires must still match the
/// rigid car's (flexibility of these stiff parts barely moves them): no spurious sub-hertz
/// mode from round-off (the thesis-scale build once printed a 0.6 Hz one).
#[test]
fn wide_spectrum_car_keeps_its_ride_modes() {
    // The built-in hexahedral arm (coarse): its spider masters are the stiff end of the
    // spectrum this test is about, and it reduces in a fraction of the meshed arm's time.
    let t = with_lca(
        DEFAULT_TOML,
        "model = \"flexible\"\nmesh = \"coarse\"\nmodes = 60\n",
    )
    .replace("max_frequency_hz = 400.0", "max_frequency_hz = 1.0e9")
    .replace(
            "strut_rod = { mass_kg",
            "strut_rod = { model = \"flexible\", mesh = \"coarse\", modes = 30, mass_kg",
        )
        .replace(
            "tie_rod_stiffness_npm = 2.0e7",
            "tie_rod_stiffness_npm = 2.0e7\ntie_rod = { model = \"flexible\", mesh = \"coarse\", modes = 30, mass_kg = 0.9, cg_m = [-0.135, 0.510, 0.285], inertia_kgm2 = [0.01, 0.0001, 0.01] }",
        );
    let cfg = VehicleConfig::from_toml(&t, "wide.toml").unwrap();
    let b = build(&cfg, &BuiltinComponents, "wide.toml").unwrap();
    assert_eq!(b.model.components.len(), 6);
    let n = b.free_modes.omega2.len();
    assert_eq!(b.kept_modes, n, "every mode kept");
    let top = b.free_modes.frequency_hz(n - 1);
    eprintln!("{n} system modes, top {top:.3e} Hz");
    assert!(top > 1e5, "top mode {top} Hz: not a wide spectrum");
    assert_eq!(b.free_modes.omega2.iter().filter(|&&w| w == 0.0).count(), 6);
    let on: Vec<f64> = b
        .on_tire_modes()
        .unwrap()
        .frequencies_hz()
        .into_iter()
        .filter(|&f| f > 0.0)
        .collect();
    let onr: Vec<f64> = rigid_built()
        .on_tire_modes()
        .unwrap()
        .frequencies_hz()
        .into_iter()
        .filter(|&f| f > 0.0)
        .collect();
    eprintln!("on tires: wide  {:?}", &on[..10]);
    eprintln!("on tires: rigid {:?}", &onr[..10]);
    // The body modes (pitch, bounce, roll, below 2.5 Hz) within 0.5 %; the suspension
    // modes at 3.5–4 Hz and the four wheel hops within 2 % (the flexible tie rod is softer
    // than the rigid car's 2·10⁷ N/m link).
    for k in 0..10 {
        let tol = if onr[k] < 2.5 { 0.005 } else { 0.02 };
        assert!(
            (on[k] / onr[k] - 1.0).abs() < tol,
            "mode {k}: {} vs {}",
            on[k],
            onr[k]
        );
    }
    // The model file's own on-tire analysis (modal basis, all modes) agrees too.
    let fi: Vec<f64> = on_tire_frequencies(&b.model, 5000)
        .unwrap()
        .into_iter()
        .filter(|&f| f > 0.0)
        .collect();
    assert!(fi[0] > 1.0, "{:?}", &fi[..4]);
}

/// Compliance of the rear axle at the two wheel centres with the body held: rows
/// [x, y, z, rx, ry, rz] of the left and right wheel centres.
fn axle_compliance(b: &Built) -> DMatrix<f64> {
    let s = &b.layout.structure;
    let parts: Vec<usize> = ["arm_RL", "arm_RR", "rear_axle"]
        .iter()
        .filter_map(|n| s.part_index(n).ok())
        .collect();
    let mut dofs = Vec::new();
    for &p in &parts {
        let pt = &s.parts[p];
        dofs.extend(pt.offset..pt.offset + pt.n_dof());
    }
    let k = s.stiffness();
    let n = dofs.len();
    let kaa = DMatrix::from_fn(n, n, |i, j| k[(dofs[i], dofs[j])]);
    let pos = |d: usize| dofs.iter().position(|&x| x == d).unwrap();
    let mut rows = Vec::new();
    for w in &b.layout.wheels[2..] {
        let c = &b.layout.points[w.centre];
        let r = s.point_rows(c.part, c.position_m).unwrap();
        for row in r.iter() {
            let mut v = DVector::zeros(n);
            for &(i, cc) in &row.0 {
                v[pos(i)] += cc;
            }
            rows.push(v);
        }
    }
    let r = DMatrix::from_columns(&rows);
    let x = kaa.clone().cholesky().unwrap().solve(&r);
    r.transpose() * x
}

/// The default car with only the twist-beam axle flexible (coarse FE, 20 modes).
fn flexible_axle_built() -> Built {
    let t = rigid_toml().replace(
        "arm = { mass_kg",
        "arm = { model = \"flexible\", mesh = \"coarse\", modes = 20, mass_kg",
    );
    let cfg = VehicleConfig::from_toml(&t, "axle.toml").unwrap();
    assert_eq!(cfg.rear.arm.model, config::ComponentModel::Flexible);
    build(&cfg, &BuiltinComponents, "axle.toml").unwrap()
}

/// The flexible twist-beam axle is the rigid one: the FE axle (steel, two wheel ends and the
/// carried rest) has the two rigid arms' mass, CG and inertia, its beam twists at the beam
/// joint's rate, so the car's ride modes and the axle's own rates at the wheel centres (body
/// held) agree with the rigid car's.
#[test]
fn flexible_twist_beam_axle_is_the_rigid_axle() {
    let b = flexible_axle_built();
    let rb = rigid_built();
    let cfg = VehicleConfig::default_car();
    let s = &b.layout.structure;
    let PartBody::Flexible(se) = &s.parts[s.part_index("rear_axle").unwrap()].body else {
        panic!("rear_axle is flexible")
    };
    // Mass properties: the two arms of the rigid car combined (parallel axis by hand).
    let arm = &cfg.rear.arm;
    let (m, y) = (arm.mass_kg, arm.cg_m[1]);
    assert!(
        (se.mass_kg / (2.0 * m) - 1.0).abs() < 1e-9,
        "{}",
        se.mass_kg
    );
    assert!((se.cg_m[0] - arm.cg_m[0]).abs() < 1e-9 && se.cg_m[1].abs() < 1e-9);
    assert!((se.cg_m[2] - arm.cg_m[2]).abs() < 1e-9);
    let [ixx, iyy, izz] = arm.inertia_kgm2;
    let want = [2.0 * (ixx + m * y * y), 2.0 * iyy, 2.0 * (izz + m * y * y)];
    for k in 0..3 {
        assert!(
            (se.inertia_kgm2[k][k] / want[k] - 1.0).abs() < 1e-6,
            "I[{k}] {} vs {}",
            se.inertia_kgm2[k][k],
            want[k]
        );
    }
    assert_eq!(b.total_mass_kg, rb.total_mass_kg);
    let mg = b.total_mass_kg * b.gravity_mps2;
    let sum: f64 = b.wheel_loads_n.iter().sum();
    assert!((sum / mg - 1.0).abs() < 1e-9, "{sum} vs {mg}");
    for k in 0..4 {
        assert!(
            (b.wheel_loads_n[k] / rb.wheel_loads_n[k] - 1.0).abs() < 1e-3,
            "wheel {k}: {} vs {}",
            b.wheel_loads_n[k],
            rb.wheel_loads_n[k]
        );
    }
    // Ride modes on the tires: bounce, pitch and roll (the body mode with most of its
    // z, ry, rx energy) within 1 %, the four wheel hops within 1 %.
    let (on, onr) = (b.on_tire_modes().unwrap(), rb.on_tire_modes().unwrap());
    // (Bounce, the front end's ride, 1.26 Hz since the front spring went to 20 kN/m.)
    for (dof, lo, hi) in [(2, 1.2, 1.5), (4, 1.25, 1.45), (3, 1.55, 1.85)] {
        let (f, _) = dominant(&b, &on, "body", dof, 5.0);
        let (fr, _) = dominant(&rb, &onr, "body", dof, 5.0);
        eprintln!("body[{dof}]: flexible axle {f:.4} Hz, rigid {fr:.4} Hz");
        assert!(
            (f / fr - 1.0).abs() < 0.01,
            "body[{dof}]: {f} vs rigid {fr}"
        );
        assert!((lo..hi).contains(&fr), "body[{dof}]: {fr} Hz");
    }
    let hops = |m: &Modes| -> Vec<f64> {
        m.frequencies_hz()
            .into_iter()
            .filter(|f| (10.0..16.0).contains(f))
            .collect()
    };
    let (h, hr) = (hops(&on), hops(&onr));
    eprintln!("wheel hops: flexible axle {h:?}, rigid {hr:?}");
    assert_eq!(h.len(), 4);
    assert_eq!(hr.len(), 4);
    for (x, y) in h.iter().zip(&hr) {
        assert!((x / y - 1.0).abs() < 0.01, "{h:?} vs {hr:?}");
    }
    // The axle's rates at the wheel centres with the body held: bounce (both wheels up)
    // and roll (opposite travel: springs plus the beam's twist) within 2 %, and roll is
    // stiffer than bounce by the beam's torsion (a twist beam is an anti-roll bar).
    let (c, cr) = (axle_compliance(&b), axle_compliance(&rb));
    let rate = |c: &DMatrix<f64>, sgn: f64| -> f64 {
        let mut f = DVector::zeros(12);
        f[2] = 1.0;
        f[8] = sgn;
        1.0 / (c * &f)[2]
    };
    for (what, sgn) in [("bounce", 1.0), ("roll", -1.0)] {
        let (k, kr) = (rate(&c, sgn), rate(&cr, sgn));
        eprintln!("{what} wheel rate: flexible axle {k:.0} N/m, rigid {kr:.0} N/m");
        assert!((k / kr - 1.0).abs() < 0.02, "{what}: {k} vs {kr}");
    }
    assert!(rate(&cr, -1.0) > 1.5 * rate(&cr, 1.0));
}

/// A flexible BiW, subframe or axle whose config mass is below its own FE structure's is
/// refused with the numbers and what to change (the flexible part carries the difference
/// between the two as distributed mass, so it cannot be negative).
#[test]
fn config_mass_below_the_fe_structure_is_refused_with_the_numbers() {
    let flex = full_flex_toml(40, 20, 20);
    let cases = [
        ("body", "mass_kg = 1260.0", "mass_kg = 150.0", 150.0, 0.0),
        ("subframe", "mass_kg = 28.0", "mass_kg = 18.9", 18.9, 0.0),
        ("rear.arm", "mass_kg = 41.0", "mass_kg = 30.0", 30.0, 54.0),
    ];
    for (part, from, to, config_kg, wheel_ends_kg) in cases {
        assert_eq!(flex.matches(from).count(), 1, "{from}");
        let t = flex.replace(from, to);
        let cfg = VehicleConfig::from_toml(&t, "light.toml").unwrap();
        let e = build(&cfg, &BuiltinComponents, "light.toml").unwrap_err();
        let msg = e.to_string();
        eprintln!("{msg}");
        let BuildError::Layout {
            error: LayoutError::MassBelowStructure(m),
            ..
        } = &e
        else {
            panic!("{part}: {e:?}")
        };
        assert_eq!(m.part_field, part);
        assert_eq!(m.config_kg, config_kg);
        assert_eq!(m.wheel_ends_kg, wheel_ends_kg);
        let per_side = if part == "rear.arm" { 2.0 } else { 1.0 };
        assert_eq!(m.target_kg, per_side * config_kg);
        assert!(m.structure_kg > m.target_kg, "{m:?}");
        let field = format!("{part}.mass_kg");
        assert!(msg.starts_with("light.toml: "), "{msg}");
        assert!(
            msg.contains(&format!("{field} {config_kg:.1} kg")) && msg.contains("raise"),
            "{msg}"
        );
        assert!(msg.contains(&format!("{part}.model = \"rigid\"")), "{msg}");
    }
    // The numbers: the subframe's steel and the axle's steel plus wheel ends as the FE
    // library builds them (coarse meshes here), the body's frame with its panels.
    let t = flex.replace("mass_kg = 28.0", "mass_kg = 18.9");
    let e = build(
        &VehicleConfig::from_toml(&t, "light.toml").unwrap(),
        &BuiltinComponents,
        "light.toml",
    )
    .unwrap_err();
    let BuildError::Layout {
        error: LayoutError::MassBelowStructure(m),
        ..
    } = &e
    else {
        panic!()
    };
    assert!((20.0..27.0).contains(&m.structure_kg), "{m:?}");
    assert!(
        e.to_string().contains(&format!(
            "subframe.mass_kg 18.9 kg is below the FE subframe's own steel {:.1} kg",
            m.structure_kg
        )),
        "{e}"
    );
}

/// The default car's rigid arms (both together) are mass properties the FE axle can carry at
/// every mesh: the non-structural rest is a non-negative distribution over its nodes. (The
/// axle's own height spread J_zz, ~0.04 kg·m², varies by ~10 % between meshes with the
/// brackets' discretization, so the config's values leave the carried 5 kg room in height.)
#[test]
fn rigid_arm_mass_properties_are_reachable_by_the_fe_axle_at_every_mesh() {
    use crate::components::{Fidelity, LumpedMass, TwistBeamGeometry, twist_beam_at};
    let cfg = VehicleConfig::default_car();
    let r = &cfg.rear;
    let [a, bb, c] = r.wheel_end_inertia_kgm2;
    for f in [Fidelity::Coarse, Fidelity::Standard, Fidelity::ThesisScale] {
        let g = TwistBeamGeometry {
            pivot_m: r.pivot_m,
            wheel_centre_m: r.wheel_centre_m,
            beam_centre_m: r.beam_centre_m,
            spring_seat_m: r.spring_lower_m,
            damper_mount_m: r.damper_lower_m,
            extra_points_m: vec![],
            wheel_end: Some(LumpedMass {
                mass_kg: r.wheel_end_mass_kg,
                inertia_kgm2: [[a, 0.0, 0.0], [0.0, bb, 0.0], [0.0, 0.0, c]],
            }),
            beam_torsion_nmprad: Some(r.beam_joint.k_rot_nmprad[0]),
            carried_mass: Some(layout::pair_mass_target(&r.arm)),
        };
        if let Err(e) = twist_beam_at(&g, f) {
            panic!("{f:?}: {e}");
        }
    }
}

/// The damper tables linearized at zero stroke rate on their stroke rows (the damper's
/// axis and motion ratio from the mode shapes, as the plant applies it), with the structure's
/// modal damping and the tire's: the default car's bounce and pitch are damped as a
/// passenger car's body (ζ 0.25–0.4) and its wheel hops near 0.3 (0.2–0.4). Before the
/// damper retune the body read ζ ≈ 0.7–1.1 at the front and 2–3.4 at the rear (overdamped:
/// the rear crept back from a bump in 0.74 s), the wheel hops 0.8–1.2.
#[test]
fn default_car_is_damped_like_a_passenger_car() {
    let b = default_built();
    let m = b.on_tire_modes().unwrap();
    let an = on_tire_analysis(&b.model, 5000).unwrap();
    for d in &an.dampers {
        eprintln!("{d:?}");
    }
    let ride = an.modes;
    let zeta_at = |f: f64| {
        let r = ride
            .iter()
            .min_by(|x, y| {
                (x.frequency_hz - f)
                    .abs()
                    .total_cmp(&(y.frequency_hz - f).abs())
            })
            .unwrap();
        assert!((r.frequency_hz / f - 1.0).abs() < 1e-3, "{f} Hz vs {r:?}");
        r.damping_ratio.unwrap()
    };
    let (bounce, _) = dominant(&b, &m, "body", 2, 5.0);
    let (pitch, _) = dominant(&b, &m, "body", 4, 5.0);
    let (roll, _) = dominant(&b, &m, "body", 3, 5.0);
    let hops: Vec<(String, f64)> = ["knuckle_FL", "knuckle_FR", "arm_RL", "arm_RR"]
        .iter()
        .map(|p| (p.to_string(), dominant(&b, &m, p, 2, 40.0).0))
        .collect();
    let zb = zeta_at(bounce);
    let zp = zeta_at(pitch);
    let zr = zeta_at(roll);
    eprintln!(
        "bounce {bounce:.3} Hz ζ {zb:.3}, pitch {pitch:.3} Hz ζ {zp:.3}, roll {roll:.3} Hz ζ {zr:.3}"
    );
    for r in ride.iter().filter(|r| r.frequency_hz <= 30.0) {
        eprintln!("  {r:?}");
    }
    assert!((0.25..=0.4).contains(&zb), "bounce ζ {zb}");
    assert!((0.25..=0.4).contains(&zp), "pitch ζ {zp}");
    // Roll has the anti-roll bar's and the beam's stiffness besides the springs, so the
    // same dampers damp it less.
    assert!((0.1..=0.4).contains(&zr), "roll ζ {zr}");
    for (p, f) in &hops {
        let z = zeta_at(*f);
        eprintln!("hop {p} {f:.2} Hz ζ {z:.3}");
        assert!((0.2..=0.4).contains(&z), "{p} wheel hop at {f} Hz: ζ {z}");
    }
    // The complex modes against the classical diagonal estimate φᵀCφ/2ω: both are the
    // same linear damping, so for these lightly coupled modes they agree within 15 %.
    for r in ride
        .iter()
        .filter(|r| r.frequency_hz > 0.5 && r.frequency_hz <= 20.0)
    {
        let (z, zm) = (r.damping_ratio.unwrap(), r.modal_damping_ratio.unwrap());
        assert!((z / zm - 1.0).abs() < 0.15, "{r:?}");
    }
}

/// The first-order linear solve of `on_tire_modes` against the quarter car's closed form:
/// one mode `q̈ + 2ζω q̇ + ω² q = 0` on a tire spring and damper gives back ζ and the
/// damped frequency `ω√(1−ζ²)`, and an overdamped one `ζ > 1` from its two real roots.
#[test]
fn on_tire_damping_of_a_single_mode_is_the_closed_form() {
    let b = default_built();
    for zeta in [0.05, 0.3, 0.7, 1.6] {
        let mut m = b.model.clone();
        m.modes.truncate(1);
        m.modes[0] = rtm::Mode {
            frequency_hz: 0.0,
            damping_ratio: 0.0,
        };
        m.dampers.clear();
        for a in &mut m.attachments {
            let nd = a.directions.len();
            a.shape = vec![0.0; nd];
        }
        let w = &m.wheels[0];
        let (centre, contact) = (w.centre, w.contact_springs.unwrap().contact);
        for at in [centre, contact] {
            let a = &mut m.attachments[at];
            let d = a
                .directions
                .iter()
                .position(|&d| d == rtm::Direction::Z)
                .unwrap();
            a.shape[d] = 0.1; // 0.1 m per unit q: modal mass 1, physical mass 100 kg
        }
        let k = m.wheels[0].tire.vertical_stiffness_npm * 0.01;
        let omega = k.sqrt();
        let c = 2.0 * zeta * omega;
        for (i, wh) in m.wheels.iter_mut().enumerate() {
            wh.tire.vertical_damping_nspm = if i == 0 { c / 0.01 } else { 0.0 };
            wh.tire.vertical_stiffness_npm = if i == 0 {
                wh.tire.vertical_stiffness_npm
            } else {
                0.0
            };
            if let Some(cs) = &mut wh.contact_springs {
                cs.longitudinal_stiffness_npm = 0.0;
                cs.lateral_stiffness_npm = 0.0;
            }
        }
        let r = on_tire_modes(&m, 10).unwrap();
        assert_eq!(r.len(), 1);
        let r = r[0];
        assert!((r.frequency_hz * 2.0 * std::f64::consts::PI / omega - 1.0).abs() < 1e-9);
        let z = r.damping_ratio.unwrap();
        assert!((z / zeta - 1.0).abs() < 1e-6, "ζ {z} vs {zeta}");
        let fd = if zeta < 1.0 {
            omega * (1.0 - zeta * zeta).sqrt() / (2.0 * std::f64::consts::PI)
        } else {
            0.0
        };
        assert!((r.damped_frequency_hz - fd).abs() < 1e-6 * omega, "{r:?}");
    }
}

/// The linearized rate of a bilinear asymmetric table is the mean of its slopes at zero:
/// the linear damper that takes the same energy out of a small sinusoidal stroke.
#[test]
fn damper_linear_rate_is_the_mean_of_bound_and_rebound_slopes() {
    let d = rtm::Damper {
        name: "d".into(),
        a: 0,
        b: 1,
        axis: [0.0, 0.0, 1.0],
        velocity_mps: vec![-1.0, -0.1, 0.0, 0.1, 1.0],
        force_n: vec![-300.0, -100.0, 0.0, 250.0, 700.0],
        static_force_n: 0.0,
    };
    assert_eq!(ride::damper_slopes_nspm(&d), (1000.0, 2500.0));
    assert_eq!(damper_linear_rate_nspm(&d), 1750.0);
    // Energy per cycle of x = X sin ωt through the table, small X (inside the knees),
    // against π ω X² c_lin.
    let (x0, w) = (0.005, 10.0);
    let n = 100_000;
    let mut e = 0.0;
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64 * 2.0 * std::f64::consts::PI / w;
        let v = x0 * w * (w * t).cos();
        let f = if v >= 0.0 { 2500.0 * v } else { 1000.0 * v };
        e += f * v * (2.0 * std::f64::consts::PI / w) / n as f64;
    }
    let lin = std::f64::consts::PI * w * x0 * x0 * 1750.0;
    assert!((e / lin - 1.0).abs() < 1e-6, "{e} vs {lin}");
}

/// The tire contact points lie the loaded radius below the wheel centres: the free radius
/// less the static deflection under the wheel's static load, per axle (18.5 mm front, 12.4
/// mm rear on the default car). Before, every contact point was on z = 0 under a 0.300 m
/// wheel centre: 16.6 mm of deflection at both axles, against the loads' 18.4 and 12.5 mm.
#[test]
fn loaded_radius_follows_the_static_loads() {
    let b = default_built();
    let tire = VehicleConfig::default_car().tire().unwrap();
    let mut defl = Vec::new();
    for (w, &load) in b.layout.wheels.iter().zip(&b.wheel_loads_n) {
        let h = b.layout.points[w.centre].position_m[2] - b.layout.points[w.contact].position_m[2];
        let r = loaded_radius_m(&tire, load);
        assert!((h - r).abs() < 5e-5, "{}: {h} vs {r}", w.name);
        defl.push(tire.free_radius_m - h);
    }
    eprintln!("static deflections {defl:?}");
    assert!((defl[0] - load_defl(&b, 0, &tire)).abs() < 5e-5);
    assert!((0.0180..0.0190).contains(&defl[0]), "{defl:?}");
    assert!((0.0120..0.0130).contains(&defl[2]), "{defl:?}");
    // A config whose contact would not carry its load is refused by name.
    let mut layout = b.layout.clone();
    let c = layout.wheels[2].contact;
    layout.points[c].position_m[2] -= 0.002;
    let (field, msg) = check_loaded_radius(&layout, &b.wheel_loads_n, &tire).unwrap_err();
    assert_eq!(field, "rear.wheel_centre_m");
    assert!(msg.contains("loaded radius"), "{msg}");
}

fn load_defl(b: &Built, i: usize, tire: &rtm::TireParams) -> f64 {
    b.wheel_loads_n[i] / tire.vertical_stiffness_npm
}

/// The rolling car (`vpg model info`'s `rolling`: vertical tire springs on the wheel
/// centres, as the plant runs it) against the standing car (`on_tires`: contact springs in
/// the road plane too), and which spring makes the difference. An independent half car
/// (scripts/check_halfcar.py) found the front-end bounce at 1.144 Hz against the reported
/// 1.256: it is the lateral contact spring, through the MacPherson front's track change
/// (the contact point moves sideways as the wheel travels), a spring the rolling plant does
/// not have. Dropping it alone takes the bounce from 1.256 to 1.131 Hz (rolling: 1.139);
/// dropping the longitudinal spring alone moves it the other way, to 1.266 Hz; dropping both
/// gives the rolling modes to 1e-3 (the row the vertical spring acts on, contact point or
/// centre, does not matter).
#[test]
fn rolling_ride_modes_differ_from_standing_by_the_lateral_contact_spring() {
    use ride::{Contact, ride_analysis};
    let b = default_built();
    let ride = |m: &rtm::Model, c: Contact| -> Vec<(f64, f64)> {
        ride_analysis(m, 1000, c)
            .unwrap()
            .modes
            .iter()
            .filter(|x| x.frequency_hz > 0.5 && x.frequency_hz < 20.0)
            .map(|x| (x.frequency_hz, x.damping_ratio.unwrap()))
            .collect()
    };
    let standing = ride(&b.model, Contact::Standing);
    let rolling = ride(&b.model, Contact::Rolling);
    eprintln!("standing {standing:?}\nrolling  {rolling:?}");
    // Standing: bounce 1.26, pitch 1.34, roll 1.64, sway/yaw/surge on the contact springs
    // (3–4.2 Hz), four wheel hops. Rolling: surge, sway and yaw at 0 Hz, so three body modes
    // and four hops.
    assert_eq!(standing.len(), 10, "{standing:?}");
    assert_eq!(rolling.len(), 7, "{rolling:?}");
    assert!((standing[0].0 - 1.256).abs() < 0.005, "{standing:?}");
    assert!((rolling[0].0 - 1.139).abs() < 0.005, "{rolling:?}");
    // Pitch is mostly the twist-beam rear, which has almost no track change.
    assert!((rolling[1].0 / standing[1].0 - 1.0).abs() < 0.01);
    // The softer front end on the same dampers: ζ up from 0.26 to 0.30.
    assert!(rolling[0].1 > standing[0].1 + 0.03, "{rolling:?}");
    let without = |lat: bool, lon: bool| {
        let mut m = b.model.clone();
        for w in &mut m.wheels {
            let c = w.contact_springs.as_mut().unwrap();
            if lat {
                c.lateral_stiffness_npm = 0.0;
            }
            if lon {
                c.longitudinal_stiffness_npm = 0.0;
            }
        }
        ride(&m, Contact::Standing)
    };
    let no_lat = without(true, false);
    let no_lon = without(false, true);
    let none = without(true, true);
    eprintln!("no lateral {no_lat:?}\nno longitudinal {no_lon:?}\nneither {none:?}");
    assert!(
        (no_lat[0].0 / rolling[0].0 - 1.0).abs() < 0.01,
        "{no_lat:?}"
    );
    assert!(
        (no_lon[0].0 / standing[0].0 - 1.0).abs() < 0.01,
        "{no_lon:?}"
    );
    // Neither spring: the standing analysis is the rolling one but for the vertical spring's
    // row (contact point instead of the wheel centre).
    for (x, y) in none.iter().zip(&rolling) {
        assert!((x.0 / y.0 - 1.0).abs() < 1e-3, "{none:?} vs {rolling:?}");
    }
}

/// The reduced ride basis that large models are solved in (the thesis car's 3,564 modes:
/// system modes up to a cut-off plus the ride rows' residual-flexibility vectors) against
/// the full space, on the default car with the cut-off pulled down to 60 Hz, so that all
/// but the lowest few dozen system modes enter only through their static response. The
/// ride modes (body and wheel hops, ≤ 20 Hz) and their damping must agree to well below
/// what a user reads from `vpg model info` (0.2 % in frequency, 1 % in ζ).
#[test]
fn reduced_ride_basis_matches_the_full_space() {
    use ride::{Contact, ride_analysis_in};
    let b = default_built();
    let n = b.model.n_modes();
    for contact in [Contact::Standing, Contact::Rolling] {
        let ride = |keep: Option<f64>| -> Vec<(f64, f64)> {
            ride_analysis_in(&b.model, 5000, contact, keep)
                .unwrap()
                .modes
                .iter()
                .filter(|x| x.frequency_hz > 0.5 && x.frequency_hz < 20.0)
                .map(|x| (x.frequency_hz, x.damping_ratio.unwrap()))
                .collect()
        };
        let full = ride(None);
        let kept = b
            .model
            .modes
            .iter()
            .filter(|m| m.frequency_hz <= 60.0)
            .count();
        assert!(
            kept < n / 2,
            "{kept} of {n} modes kept: the test would not reduce"
        );
        let reduced = ride(Some(60.0));
        assert_eq!(full.len(), reduced.len(), "{full:?}\n{reduced:?}");
        for (f, r) in full.iter().zip(&reduced) {
            assert!(
                (r.0 / f.0 - 1.0).abs() < 2e-3,
                "{contact:?}: {f:?} vs {r:?}"
            );
            assert!(
                (r.1 - f.1).abs() < 0.01 * f.1 + 1e-3,
                "{contact:?}: {f:?} vs {r:?}"
            );
        }
        // Above RITZ_MIN_MODES the default choice is the reduced basis; below it, the full.
        assert!(n <= ride::RITZ_MIN_MODES);
        assert_eq!(
            ride::ride_analysis(&b.model, 5000, contact),
            ride_analysis_in(&b.model, 5000, contact, None)
        );
    }
}
