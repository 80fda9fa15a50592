//! Body accelerometers at configured points (issue 18): `[[body_accelerometers]]` in the
//! vehicle TOML, their mode-shape rows in the model file, the plant's cycle-mean
//! acceleration logged as `body.<name>.a<x|y|z>_mps2` in road mode and on the rig.
//!
//! Checked against references that do not use the plant's own computation:
//! - the rigid-body kinematics written out here, `u_P = u_G + Θ × r` (ISO 8855: x forward,
//!   y left, z up; roll about x, pitch about y positive nose down), on the model's rows and
//!   in the logged accelerations (the body's rotations from the logged modal coordinates);
//! - the second finite difference of the point's displacement, rebuilt from the logged
//!   modal coordinates and the point's row;
//! - a bump under the front wheels: the body above the front axle accelerates upward first,
//!   the point above the rear axle (near the front axle's centre of percussion on this car)
//!   only when the rear wheels reach the bump, a wheelbase / speed later;
//! - a car with accelerometers logs every other channel bit for bit as the same car without.

use std::path::Path;

use rt_core::model::{Direction, Model};

const DT: f64 = 1e-3;

fn vpg_ok(args: &[&str]) -> String {
    let (code, out, err) = tests::run_vpg(args);
    assert_eq!(code, 0, "vpg {}: {err}", args.join(" "));
    out
}

fn build(cfg: &Path, out: &Path) {
    vpg_ok(&[
        "model",
        "build",
        cfg.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
}

fn parse(p: &Path) -> rt_core::log::ParsedLog {
    rt_core::log::parse(&std::fs::read(p).unwrap()).unwrap()
}

fn column(log: &rt_core::log::ParsedLog, rows: &[(u64, Vec<f64>)], name: &str) -> Vec<f64> {
    let i = log
        .header
        .channels
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no channel {name}"));
    rows.iter().map(|(_, r)| r[i]).collect()
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// `a·b` over the model's modes for the integrated modes `dynamic` and their logged `q`.
fn dot_dyn(row: &[f64], dynamic: &[u32], q: &[f32]) -> f64 {
    dynamic
        .iter()
        .zip(q)
        .map(|(&j, &x)| row[j as usize] * x as f64)
        .sum()
}

/// The second central difference of `x` at sample `k`, aligned with the cycle-mean
/// accelerations of cycles `k` and `k + 1` (`(a_k + a_{k+1}) / 2`).
fn fd2(x: &[f64], k: usize) -> f64 {
    (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (DT * DT)
}

fn att<'a>(m: &'a Model, name: &str) -> &'a rt_core::model::Attachment {
    m.attachments
        .iter()
        .find(|a| a.name == name)
        .unwrap_or_else(|| panic!("no attachment {name}"))
}

#[test]
fn body_accelerometers_follow_the_rigid_body_and_their_own_displacement() {
    let d = tests::scratch_dir("body_accel", "road");
    let with = tests::write_car_with_body_sensors(&d);
    let plain_cfg = tests::write_default_car_toml(&d, "car.toml", "");
    let plain = d.join("car.vpgm");
    build(&plain_cfg, &plain);
    let model = Model::decode(&std::fs::read(&with).unwrap()).unwrap();
    let n = model.n_modes();

    // 1. The model's rows are the rigid body's: every sensor against the one at the body's
    //    centre of gravity, u_P = u_G + Θ × r, on every mode.
    let g = att(&model, "cg");
    let gp = g.position_m;
    let row = |a: &rt_core::model::Attachment, d: Direction| a.row(d, n).unwrap().to_vec();
    let mut worst: f64 = 0.0;
    for (name, p, axis) in tests::BODY_SENSORS {
        let a = att(&model, name);
        assert_eq!(a.position_m, p);
        let r = [p[0] - gp[0], p[1] - gp[1], p[2] - gp[2]];
        let (dir, expect): (Direction, Vec<f64>) = match axis {
            // z: z_G + r_y·θx − r_x·θy
            "z" => (
                Direction::Z,
                (0..n)
                    .map(|j| {
                        row(g, Direction::Z)[j] + r[1] * row(g, Direction::Rx)[j]
                            - r[0] * row(g, Direction::Ry)[j]
                    })
                    .collect(),
            ),
            // x: x_G + r_z·θy − r_y·θz
            "x" => (
                Direction::X,
                (0..n)
                    .map(|j| {
                        row(g, Direction::X)[j] + r[2] * row(g, Direction::Ry)[j]
                            - r[1] * row(g, Direction::Rz)[j]
                    })
                    .collect(),
            ),
            _ => unreachable!(),
        };
        let got = row(a, dir);
        let scale = got.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..n {
            worst = worst.max((got[j] - expect[j]).abs() / scale);
        }
    }
    assert!(
        worst < 1e-9,
        "rows off the rigid-body kinematics by {worst:e}"
    );
    let names = model.accelerometer_channels();
    assert_eq!(
        names,
        [
            "body.seat_rail_FL.az_mps2",
            "body.seat_rail_RR.az_mps2",
            "body.cg.az_mps2",
            "body.above_front_axle.az_mps2",
            "body.above_rear_axle.az_mps2",
            "body.tunnel.ax_mps2",
        ]
    );

    let info: serde_json::Value = serde_json::from_str(&vpg_ok(&[
        "model",
        "info",
        with.to_str().unwrap(),
        "--json",
    ]))
    .unwrap();
    let acc = info["accelerometers"].as_array().unwrap();
    assert_eq!(acc.len(), names.len());
    assert_eq!(acc[5]["channel"], "body.tunnel.ax_mps2");
    assert_eq!(acc[0]["position_m"][0], -1.25);

    // 2. A road run with and without the sensors.
    let road = d.join("road.crg");
    vpg_ok(&[
        "road",
        "generate",
        "iso",
        "--class",
        "C",
        "--length",
        "120",
        "--seed",
        "3",
        "-o",
        road.to_str().unwrap(),
        "--quiet",
    ]);
    let run = |m: &Path, log: &Path| {
        let (code, j, err) = tests::RigRun::new(m, &road, log)
            .speed_kmh(50.0)
            .duration_s(5.0)
            .tire("point")
            .stepped()
            .arg("--quiet")
            .run_json();
        assert_eq!(code, 0, "{err}");
        assert_eq!(j["state"], "completed", "{j}");
    };
    let (log_w, log_p) = (d.join("with.vpglog"), d.join("plain.vpglog"));
    run(&with, &log_w);
    run(&plain, &log_p);
    let (lw, lp) = (parse(&log_w), parse(&log_p));
    let (rw, rp) = (lw.rows(), lp.rows());
    assert_eq!(rw.len(), rp.len());
    // The sensors come last and change nothing else.
    let nch = lp.header.channels.len();
    assert_eq!(lw.header.channels[..nch], lp.header.channels[..]);
    assert_eq!(lw.header.channels[nch..], names[..]);
    for ((cw, vw), (cp, vp)) in rw.iter().zip(&rp) {
        assert_eq!(cw, cp);
        for k in 0..nch {
            assert_eq!(
                vw[k].to_bits(),
                vp[k].to_bits(),
                "cycle {cw}: {} differs with the sensors",
                lp.header.channels[k]
            );
        }
    }
    // `vpg log export --channels` gives them as RPC III responses (targets of iterate).
    let rsp = d.join("body.rsp");
    vpg_ok(&[
        "log",
        "export",
        log_w.to_str().unwrap(),
        "--format",
        "rpc3",
        "--channels",
        "body.seat_rail_FL.az_mps2,body.tunnel.ax_mps2",
        "-o",
        rsp.to_str().unwrap(),
    ]);
    let th = profiles::rpc3::read(&std::fs::read(&rsp).unwrap()).unwrap();
    assert_eq!(
        th.names,
        ["body.seat_rail_FL.az_mps2", "body.tunnel.ax_mps2"]
    );
    assert_eq!(th.units, ["m/s^2", "m/s^2"]);
    let seat = column(&lw, &rw, "body.seat_rail_FL.az_mps2");
    for (a, b) in th.data[0].iter().zip(&seat) {
        assert_eq!(*a as f32, *b as f32);
    }

    // 3. Against the point's own displacement, twice differentiated, and against the rigid
    //    body's motion (from the logged modal coordinates).
    // The integrated modes (every mode of this car: none lies above the 500 Hz cutoff).
    let dynamic: Vec<u32> = match lw.header.residual.as_ref() {
        Some(r) => r.dynamic.clone(),
        None => (0..n as u32).collect(),
    };
    assert_eq!(lw.header.modes as usize, dynamic.len());
    let modal = lw.modal_rows();
    let qs: Vec<(u64, Vec<f32>)> = modal.iter().map(|(c, q)| (c, q.to_vec())).collect();
    assert_eq!(qs.len(), rw.len());
    for ((cq, _), (cr, _)) in qs.iter().zip(&rw) {
        assert_eq!(cq, cr, "modal record and channels of the same cycles");
    }
    let disp = |a: &rt_core::model::Attachment, d: Direction| -> Vec<f64> {
        let r = a.row(d, n).unwrap();
        qs.iter().map(|(_, q)| dot_dyn(r, &dynamic, q)).collect()
    };
    let from = 500; // after the start-up second half
    let k_end = rw.len() - 2;
    let (tx, ty, tz) = (
        disp(g, Direction::Rx),
        disp(g, Direction::Ry),
        disp(g, Direction::Rz),
    );
    let xg = disp(g, Direction::X);
    let a_cg = column(&lw, &rw, "body.cg.az_mps2");
    for (name, p, axis) in tests::BODY_SENSORS {
        let a = att(&model, name);
        let dir = if axis == "z" {
            Direction::Z
        } else {
            Direction::X
        };
        let ch = rt_core::model::accelerometer_channel(name, dir);
        let acc = column(&lw, &rw, &ch);
        let z = disp(a, dir);
        // (a) finite differences of the point's displacement.
        let (mut e, mut e_early, mut e_late, mut sig) = (vec![], vec![], vec![], vec![]);
        for k in from..k_end {
            let fd = fd2(&z, k);
            let mid = 0.5 * (acc[k] + acc[k + 1]);
            e.push(mid - fd);
            // The same with the sensor read one cycle early or late.
            e_early.push(0.5 * (acc[k - 1] + acc[k]) - fd);
            e_late.push(0.5 * (acc[k + 1] + acc[k + 2]) - fd);
            sig.push(fd);
        }
        let (re, ree, rel, rs) = (rms(&e), rms(&e_early), rms(&e_late), rms(&sig));
        println!(
            "{ch}: rms {rs:.4} m/s^2; vs d2z/dt2: {:.3} % (one cycle early {:.1} %, late {:.1} %)",
            100.0 * re / rs,
            100.0 * ree / rs,
            100.0 * rel / rs
        );
        assert!(rs > 0.05, "{ch}: {rs} m/s^2 RMS is no response");
        assert!(
            re < 0.01 * rs,
            "{ch}: {re} vs the displacement's second difference"
        );
        assert!(
            ree > 5.0 * re && rel > 5.0 * re,
            "{ch}: a one-cycle shift must show"
        );
        // (b) the rigid body: a_P − a_G from the body's rotations.
        if axis == "z" {
            let r = [p[0] - gp[0], p[1] - gp[1]];
            let (mut e, mut sig) = (vec![], vec![]);
            for k in from..k_end {
                let rel_meas = 0.5 * (acc[k] + acc[k + 1]) - 0.5 * (a_cg[k] + a_cg[k + 1]);
                let rel_rigid = r[1] * fd2(&tx, k) - r[0] * fd2(&ty, k);
                e.push(rel_meas - rel_rigid);
                sig.push(rel_rigid);
            }
            if name != "cg" {
                let (re, rs) = (rms(&e), rms(&sig));
                println!(
                    "{ch}: a_P - a_G rms {rs:.4} m/s^2, off r_y*phi'' - r_x*theta'' by {:.3} %",
                    100.0 * re / rs
                );
                assert!(re < 0.01 * rs, "{ch}: off the rigid-body formula");
            }
        } else {
            // a_x = ẍ_G + r_z·θ̈ − r_y·ψ̈ (r_y = 0 here).
            let r = [p[0] - gp[0], p[1] - gp[1], p[2] - gp[2]];
            let (mut e, mut sig) = (vec![], vec![]);
            for k in from..k_end {
                let rigid = fd2(&xg, k) + r[2] * fd2(&ty, k) - r[1] * fd2(&tz, k);
                e.push(0.5 * (acc[k] + acc[k + 1]) - rigid);
                sig.push(rigid);
            }
            let (re, rs) = (rms(&e), rms(&sig));
            println!("{ch}: off x''_G + r_z*theta'' by {:.3} %", 100.0 * re / rs);
            assert!(re < 0.01 * rs, "{ch}: off the rigid-body formula");
        }
    }
}

#[test]
fn a_front_bump_lifts_the_front_of_the_body_first() {
    let d = tests::scratch_dir("body_accel", "bump");
    let m = tests::write_car_with_body_sensors(&d);
    // A 30 mm raised-cosine bump, 0.5 m long, 20 m down a flat track.
    let road = tests::write_track(&d, "bump.csv", 6000, |u| {
        let x = (u - 20.0) / 0.5;
        if (0.0..=1.0).contains(&x) {
            0.015 * (1.0 - (2.0 * std::f64::consts::PI * x).cos())
        } else {
            0.0
        }
    });
    let log = d.join("bump.vpglog");
    let v = 10.0;
    let (code, j, err) = tests::RigRun::new(&m, &road, &log)
        .speed_kmh(v * 3.6)
        .duration_s(3.0)
        .tire("point")
        .stepped()
        .arg("--quiet")
        .run_json();
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["state"], "completed", "{j}");
    let l = parse(&log);
    let rows = l.rows();
    let first_above = |x: &[f64], lim: f64| x.iter().position(|v| v.abs() > lim).unwrap();
    let t_f = first_above(&column(&l, &rows, "FL.road_m"), 1e-3);
    let t_r = first_above(&column(&l, &rows, "RL.road_m"), 1e-3);
    let wheelbase = 2.64;
    let delay = (t_r - t_f) as f64 * DT;
    println!(
        "bump under the front wheels at {:.3} s, the rear {:.3} s later",
        t_f as f64 * DT,
        delay
    );
    assert!((delay - wheelbase / v).abs() < 0.01, "{delay} s");
    let front = column(&l, &rows, "body.above_front_axle.az_mps2");
    let rear = column(&l, &rows, "body.above_rear_axle.az_mps2");
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (pf, pr) = (peak(&front), peak(&rear));
    let kf = first_above(&front, 0.2 * pf);
    let kr = first_above(&rear, 0.2 * pr);
    println!(
        "front point: peak {pf:.2} m/s^2, first 20 % at {:+.3} s from the front wheels' bump, {:+.2} m/s^2; \
         rear point: peak {pr:.2} m/s^2, first 20 % at {:+.3} s from the rear wheels' bump, {:+.2} m/s^2",
        (kf as f64 - t_f as f64) * DT,
        front[kf],
        (kr as f64 - t_r as f64) * DT,
        rear[kr]
    );
    assert!(front[kf] > 0.0, "the front of the body is pushed up first");
    assert!(
        kf >= t_f && kf < t_f + 60,
        "front response at cycle {kf}, bump {t_f}"
    );
    assert!(rear[kr] > 0.0, "the rear of the body is pushed up first");
    assert!(
        kr + 30 >= t_r && kr < t_r + 60,
        "rear response at cycle {kr}, its wheels' bump at {t_r}"
    );
    // While only the front wheels are on the bump the point above the rear axle, near
    // their centre of percussion, hardly moves.
    let pr_early = peak(&rear[t_f..t_r]);
    let pf_early = peak(&front[t_f..t_r]);
    println!("before the rear wheels' bump: front {pf_early:.2}, rear {pr_early:.2} m/s^2");
    assert!(pr_early < 0.25 * pf_early, "{pr_early} vs {pf_early}");
}

#[test]
fn bad_body_accelerometers_are_refused_with_exit_2() {
    let d = tests::scratch_dir("body_accel", "bad");
    for (i, (extra, expect)) in [
        (
            "[[body_accelerometers]]\nname = \"seat\"\nposition_m = [nan, 0.0, 0.3]\n",
            "body_accelerometers[0].position_m",
        ),
        (
            "[[body_accelerometers]]\nname = \"seat.rail\"\nposition_m = [-1.0, 0.0, 0.3]\n",
            "body_accelerometers[0].name",
        ),
        (
            "[[body_accelerometers]]\nname = \"seat\"\nposition_m = [-1.0, 0.0, 0.3]\n\
             [[body_accelerometers]]\nname = \"seat\"\nposition_m = [-2.0, 0.0, 0.3]\n",
            "body_accelerometers[1].name",
        ),
        (
            "[[body_accelerometers]]\nname = \"seat\"\nposition_m = [-1.0, 0.0, 0.3]\ndirection = \"w\"\n",
            "direction",
        ),
        (
            "[[body_accelerometers]]\nname = \"seat\"\nposition = [-1.0, 0.0, 0.3]\n",
            "position",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let cfg = tests::write_default_car_toml(&d, &format!("bad{i}.toml"), extra);
        let out = d.join(format!("bad{i}.vpgm"));
        let (code, _, err) = tests::run_vpg(&[
            "model",
            "build",
            cfg.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 2, "case {i}: {err}");
        assert!(err.contains(expect), "case {i}: {err}");
        assert!(!out.exists(), "case {i}: no model file");
    }
}

#[test]
fn the_rig_measures_the_body_accelerometers_of_the_car_on_its_pans() {
    let d = tests::scratch_dir("body_accel", "rig");
    let m = tests::write_small_car_with_body_sensors(&d);
    // The front pans rise 10 mm in a raised cosine over 0.2 s, the rear stay.
    let n = 1500;
    let step = |k: usize| {
        let t = k as f64 * DT - 0.3;
        0.005 * (1.0 - (std::f64::consts::PI * (t / 0.2).clamp(0.0, 1.0)).cos())
    };
    let mut csv = String::from("t_s,FL,FR,RL,RR\n");
    for k in 0..n {
        let z = step(k);
        csv.push_str(&format!("{},{z},{z},0,0\n", k as f64 * DT));
    }
    let drive = d.join("drive.csv");
    std::fs::write(&drive, csv).unwrap();
    let (resp, log) = (d.join("resp.rsp"), d.join("play.vpglog"));
    let out = vpg_ok(&[
        "rig",
        "play",
        "--model",
        m.to_str().unwrap(),
        "--drive",
        drive.to_str().unwrap(),
        "--response",
        resp.to_str().unwrap(),
        "--log",
        log.to_str().unwrap(),
        "--clock",
        "stepped",
        "--json",
        "--quiet",
    ]);
    let _: serde_json::Value = serde_json::from_str(&out).unwrap();
    let th = profiles::rpc3::read(&std::fs::read(&resp).unwrap()).unwrap();
    let idx = |name: &str| th.names.iter().position(|c| c == name).unwrap();
    let (fl, rr) = (idx("body.FL_tower.az_mps2"), idx("body.RR_tower.az_mps2"));
    assert_eq!(th.units[fl], "m/s^2");
    let (a_f, a_r) = (&th.data[fl], &th.data[rr]);
    let peak = |x: &[f64]| x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (pf, pr) = (peak(a_f), peak(a_r));
    let kf = a_f.iter().position(|v| v.abs() > 0.2 * pf).unwrap();
    let kr = a_r.iter().position(|v| v.abs() > 0.2 * pf).unwrap_or(n);
    println!(
        "front pans up: FL tower first at {:.3} s ({:+.2} m/s^2, peak {pf:.2}), RR tower at {:.3} s (peak {pr:.2})",
        kf as f64 * DT,
        a_f[kf],
        kr as f64 * DT
    );
    assert!(a_f[kf] > 0.0, "the front tower accelerates up first");
    assert!((300..420).contains(&kf), "{kf}");
    assert!(kr > kf, "the rear tower follows");
    // Twice integrated over the step, the front tower has risen about as the pans (the car
    // settles on its springs: between half and the whole of 10 mm).
    let mut v = 0.0;
    let mut z = 0.0;
    for a in a_f.iter().take(1000) {
        v += a * DT;
        z += v * DT;
    }
    println!("FL tower risen {:.2} mm after 1 s", 1e3 * z);
    assert!(z > 0.004 && z < 0.013, "{z} m");
}

#[test]
fn rig_iterate_takes_body_accelerometers_as_targets() {
    let d = tests::scratch_dir("body_accel", "iterate");
    // Four sensors: the most the vehicle rig's DAQ frame carries within its bus budget.
    let m = tests::write_car_with_first_body_sensors(&d, 4);
    let road = d.join("road.crg");
    let log = d.join("road.vpglog");
    vpg_ok(&[
        "road",
        "generate",
        "iso",
        "--class",
        "C",
        "--length",
        "100",
        "--seed",
        "5",
        "-o",
        road.to_str().unwrap(),
        "--quiet",
    ]);
    let (code, j, err) = tests::RigRun::new(&m, &road, &log)
        .speed_kmh(50.0)
        .duration_s(4.0)
        .tire("point")
        .stepped()
        .args(&["--no-modes", "--quiet"])
        .run_json();
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["state"], "completed");
    let (target, raw, bad) = (d.join("target.rsp"), d.join("raw.rsp"), d.join("bad.rsp"));
    for (channels, out) in [
        (
            "FL.spindle_az_mps2,FR.spindle_az_mps2,RL.spindle_az_mps2,RR.spindle_az_mps2,body.seat_rail_FL.az_mps2",
            &target,
        ),
        ("FL.pan_m,FR.pan_m,RL.pan_m,RR.pan_m", &raw),
    ] {
        vpg_ok(&[
            "log",
            "export",
            log.to_str().unwrap(),
            "--format",
            "rpc3",
            "--channels",
            channels,
            "-o",
            out.to_str().unwrap(),
        ]);
    }
    // A sensor the car does not have: refused by name by the export...
    let (code, _, err) = tests::run_vpg(&[
        "log",
        "export",
        log.to_str().unwrap(),
        "--format",
        "rpc3",
        "--channels",
        "body.nope.az_mps2",
        "-o",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("no channel \"body.nope.az_mps2\""), "{err}");
    // ... and by iterate, for a target the rig's car does not measure (the plain small car).
    let plain = tests::write_small_car(&d);
    let args = |model: &Path, out: &str| -> Vec<String> {
        [
            "rig",
            "iterate",
            "--model",
            model.to_str().unwrap(),
            "--target",
            target.to_str().unwrap(),
            "--initial-drive",
            raw.to_str().unwrap(),
            "-o",
            d.join(out).to_str().unwrap(),
            "--report",
            d.join(format!("{out}.d")).to_str().unwrap(),
            "--max-iterations",
            "3",
            "--resolution-hz",
            "1",
            "--id-duration",
            "16",
            "--id-rms-mm",
            "2",
            "--band-hz",
            "4,30",
            "--json",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let a: Vec<String> = args(&plain, "plain.rsp");
    let (code, _, err) = tests::run_vpg(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("body.seat_rail_FL.az_mps2") && err.contains("not measured"),
        "{err}"
    );
    // Six sensors: a 64-byte DAQ frame, over the bus's 70 %: refused before anything moves.
    let six = tests::write_car_with_body_sensors(&d);
    let a: Vec<String> = args(&six, "six.rsp");
    let (code, _, err) = tests::run_vpg(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("6 body accelerometers") && err.contains("64 bytes instead of 32"),
        "{err}"
    );
    assert!(
        !d.join("six.rsp.d").exists(),
        "no report folder for refused input"
    );
    let a: Vec<String> = args(&m, "drive.rsp");
    let (code, _, err) = tests::run_vpg(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    assert!(code == 0 || code == 1, "{err}");
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("drive.rsp.d/report.json")).unwrap()).unwrap();
    let its = j["iterations"].as_array().unwrap();
    // The default car: spindles 48 % -> 6-12 %, the seat rail 40 % -> 22 %.
    for c in 0..5 {
        let e = |i: usize| its[i]["rms_error"][c].as_f64().unwrap();
        println!(
            "target {c}: rms error {:.3} -> {:.3}",
            e(0),
            e(its.len() - 1)
        );
        assert!(e(its.len() - 1) < 0.7 * e(0), "target {c}");
    }
    let resp =
        profiles::rpc3::read(&std::fs::read(d.join("drive.rsp.d/response.rsp")).unwrap()).unwrap();
    assert!(
        resp.names.iter().any(|n| n == "body.seat_rail_FL.az_mps2"),
        "{:?}",
        resp.names
    );
}

/// On a flexible body a sensor is a node of the BiW, which is built from left-side points
/// and their mirror images: a pair mirrored across the centre line (the seat rails left and
/// right) is one interface point and its image. It used to be refused at model build (the
/// same point asked for twice). The pair's rows are mirror images: over the model's modes
/// Σ φ_L² = Σ φ_R² (the mirror maps the mode set onto itself), and they are different rows
/// (the roll modes move the two sides apart).
#[test]
fn a_mirrored_sensor_pair_on_a_flexible_body_shares_its_node() {
    let d = tests::scratch_dir("body_accel", "flexbiw");
    let toml = offline::vehicle::config::DEFAULT_TOML;
    let flexible = toml.replacen(
        "[body]\nmodel = \"rigid\"",
        "[body]\nmodel = \"flexible\"",
        1,
    );
    assert_ne!(
        flexible, toml,
        "the default body is rigid in the embedded config"
    );
    let sensors = "[[body_accelerometers]]\nname = \"seat_l\"\nposition_m = [-1.2, 0.4, 0.35]\n\
                   [[body_accelerometers]]\nname = \"seat_r\"\nposition_m = [-1.2, -0.4, 0.35]\n";
    tests::write_default_car_meshes(&d);
    let cfg = d.join("car.toml");
    std::fs::write(&cfg, format!("{flexible}\n{sensors}")).unwrap();
    let out = d.join("car.vpgm");
    build(&cfg, &out);
    let model = Model::decode(&std::fs::read(&out).unwrap()).unwrap();
    let n = model.n_modes();
    let (l, r) = (att(&model, "seat_l"), att(&model, "seat_r"));
    assert_eq!(l.position_m, [-1.2, 0.4, 0.35]);
    assert_eq!(r.position_m, [-1.2, -0.4, 0.35]);
    let (lz, rz) = (
        l.row(Direction::Z, n).unwrap(),
        r.row(Direction::Z, n).unwrap(),
    );
    let sq = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
    let (sl, sr) = (sq(lz), sq(rz));
    assert!(
        (sl - sr).abs() < 1e-6 * sl,
        "Σφ² left {sl:e} vs right {sr:e}"
    );
    let diff = lz
        .iter()
        .zip(rz)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let scale = lz.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    assert!(
        diff > 0.1 * scale,
        "the two rows are the same: {diff:e} of {scale:e}"
    );
    assert_eq!(
        model.accelerometer_channels(),
        ["body.seat_l.az_mps2", "body.seat_r.az_mps2"]
    );
}
