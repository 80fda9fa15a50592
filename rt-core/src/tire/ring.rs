//! The rigid-ring tire (PAC2002 / MF-Swift with belt dynamics, seed Section 3.3).
//!
//! The belt is a rigid ring of mass `m_b` and inertia `I_b` on the rim through sidewall
//! springs and dampers in z, x and rotation; a residual spring-damper connects it to the
//! effective road that the tandem elliptical cams give ([`crate::contact::envelope`]), so
//! short obstacles are enveloped instead of felt as a point. The series of sidewall and
//! residual stiffness equals the tire's overall `k_z`. Longitudinally the contact carries
//! the Magic-Formula slip force `μ F_z sin(C atan(Bκ − E(Bκ − atan Bκ)))` with the slip `κ`
//! relaxed over the relaxation length `σ` (`σ κ̇ + V κ = −V_sx`), plus the component of the
//! normal force along the effective road slope (what pushes the wheel back at a curb).
//!
//! The belt (≈ 80 Hz in contact) is integrated with four symplectic-Euler sub-steps per
//! millisecond; the cam effective road is evaluated once per step at the rim position.

use super::{RimMotion, TireOutput, TireParams, TreadRoad, TreadStrip};
use crate::contact::envelope::TandemCam;
use crate::math;
use crate::road::RoadGrid;

/// Sampling step of the cam contour on the road (m).
pub const CAM_DX_M: f64 = 0.005;
const SUBSTEPS: usize = 4;
/// Lowest speed used in the slip equations (m/s), so standing still stays well defined.
const V_MIN_MPS: f64 = 1.0;

/// The tire's tandem cam at [`CAM_DX_M`]. Cam parameters are validated with the model; a
/// tire built from unvalidated parameters falls back to a circle cam.
pub(crate) fn cam_or_circle(p: &TireParams) -> TandemCam {
    TandemCam::new(p.cam, CAM_DX_M).unwrap_or_else(|_| {
        TandemCam::new(
            crate::contact::envelope::CamParams::for_tire(0.3, 0.05),
            CAM_DX_M,
        )
        .expect("fallback cam is valid")
    })
}

#[derive(Clone, Debug)]
pub struct RingTire {
    p: TireParams,
    cam: TandemCam,
    static_load_n: f64,
    residual_static_m: f64,
    rolling_radius_m: f64,
    zb: f64,
    vzb: f64,
    xb: f64,
    vxb: f64,
    phi: f64,
    wphi: f64,
    kappa: f64,
    prev_h: f64,
    started: bool,
    /// The road along this wheel's strip ([`RingTire::prepare_road`]).
    pub(super) strip: Option<TreadStrip>,
}

impl RingTire {
    pub fn new(p: &TireParams, static_load_n: f64) -> Self {
        let cam = cam_or_circle(p);
        let rho = static_load_n / p.vertical_stiffness_npm;
        Self {
            p: *p,
            cam,
            static_load_n,
            residual_static_m: static_load_n / p.residual_stiffness_npm,
            rolling_radius_m: p.free_radius_m - rho / 3.0,
            zb: 0.0,
            vzb: 0.0,
            xb: 0.0,
            vxb: 0.0,
            phi: 0.0,
            wphi: 0.0,
            kappa: 0.0,
            prev_h: 0.0,
            started: false,
            strip: None,
        }
    }

    /// Configure time: the road this tire will run on at lateral position `v_m`, its
    /// tread's heights precomputed ([`TreadStrip`]; the same bits with or without).
    pub fn prepare_road(&mut self, road: &RoadGrid, v_m: f64) {
        self.strip = Some(TreadStrip::new(
            road,
            v_m,
            self.p.width_m,
            self.p.tread_lines,
        ));
    }

    /// The strip [`Self::prepare_road`] built, if any.
    pub fn strip(&self) -> Option<&TreadStrip> {
        self.strip.as_ref()
    }

    pub fn params(&self) -> &TireParams {
        &self.p
    }

    /// Belt vertical deviation (m), for tests and logs.
    pub fn belt_z_m(&self) -> f64 {
        self.zb
    }

    fn effective(&self, road: &RoadGrid, rim: &RimMotion) -> crate::contact::envelope::Effective {
        let (w, n) = (self.p.width_m, self.p.tread_lines);
        let tr = TreadRoad::with_strip(road, rim.v_m, w, n, self.strip.as_ref());
        self.cam.at(&|u| tr.height_m(u), rim.u_m + rim.x_m)
    }

    pub fn settle(&mut self, road: &RoadGrid, rim: &RimMotion) {
        let h = self.effective(road, rim).height_m;
        let (kb, kr) = (
            self.p.sidewall_stiffness_z_npm,
            self.p.residual_stiffness_npm,
        );
        self.zb = (kr * h + kb * rim.z_m) / (kr + kb);
        self.vzb = 0.0;
        self.xb = rim.x_m;
        self.vxb = 0.0;
        self.phi = 0.0;
        self.wphi = 0.0;
        self.kappa = 0.0;
        self.prev_h = h;
        self.started = true;
    }

    pub fn step(&mut self, road: &RoadGrid, rim: &RimMotion, dt_s: f64) -> TireOutput {
        let eff = self.effective(road, rim);
        if !self.started {
            self.settle(road, rim);
        }
        let p = &self.p;
        let h_rate = (eff.height_m - self.prev_h) / dt_s;
        let h0 = self.prev_h;
        self.prev_h = eff.height_m;
        let hs = dt_s / SUBSTEPS as f64;
        let v = if rim.speed_mps.abs() > V_MIN_MPS {
            rim.speed_mps.abs()
        } else {
            V_MIN_MPS
        };
        let (mut fz_sum, mut fx_sum, mut rho_sum, mut fc_sum) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..SUBSTEPS {
            let t_rel = (k as f64 + 0.5) * hs - 0.5 * dt_s;
            let zr = rim.z_m + rim.vz_mps * t_rel;
            let xr = rim.x_m + rim.vx_mps * t_rel;
            let h = h0 + h_rate * (k as f64 + 0.5) * hs;
            // Residual spring to the effective road.
            let rho = self.residual_static_m + h - self.zb;
            let f_res = if rho > 0.0 {
                let f =
                    p.residual_stiffness_npm * rho + p.residual_damping_nspm * (h_rate - self.vzb);
                if f > 0.0 { f } else { 0.0 }
            } else {
                0.0
            };
            // Longitudinal slip and its relaxation.
            let v_sx = self.vxb - self.wphi * self.rolling_radius_m;
            self.kappa += hs * (-v_sx - v * self.kappa) / p.mf.relaxation_length_m;
            let bk = p.mf.b * self.kappa;
            let fx_slip = p.mf.mu
                * f_res
                * math::sin(p.mf.c * math::atan(bk - p.mf.e * (bk - math::atan(bk))));
            let fx_contact = fx_slip - f_res * eff.slope;
            // Sidewall forces on the belt (deviation from the static preload).
            let fsz = p.sidewall_stiffness_z_npm * (self.zb - zr)
                + p.sidewall_damping_z_nspm * (self.vzb - rim.vz_mps);
            let fsx = p.sidewall_stiffness_x_npm * (self.xb - xr)
                + p.sidewall_damping_x_nspm * (self.vxb - rim.vx_mps);
            let msr = p.sidewall_stiffness_rot_nmprad * self.phi
                + p.sidewall_damping_rot_nmsprad * self.wphi;
            // Symplectic Euler: velocities from the forces, then positions from the velocities.
            self.vzb += hs * ((f_res - self.static_load_n) - fsz) / p.belt_mass_kg;
            self.vxb += hs * (fx_contact - fsx) / p.belt_mass_kg;
            self.wphi += hs * (-self.rolling_radius_m * fx_slip - msr) / p.belt_inertia_kgm2;
            self.zb += hs * self.vzb;
            self.xb += hs * self.vxb;
            self.phi += hs * self.wphi;
            fz_sum += self.static_load_n + fsz;
            fx_sum += fsx;
            rho_sum += rho;
            fc_sum += f_res;
        }
        let n = SUBSTEPS as f64;
        TireOutput {
            fz_n: fz_sum / n,
            // The residual spring is the contact: its force (≥ 0, exactly 0 off the road)
            // is the road's push on the belt, normal to the effective road (small slope:
            // vertical).
            contact_fz_n: fc_sum / n,
            fx_n: fx_sum / n,
            contact_height_m: eff.height_m,
            deflection_m: rho_sum / n + (self.static_load_n / p.sidewall_stiffness_z_npm),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn flat() -> [f32; 4] {
        [0.0; 4]
    }

    #[test]
    fn static_load_and_overall_stiffness_equal_the_parameters() {
        let p = TireParams::default();
        let z = flat();
        let road = RoadGrid::track(-10.0, 10.0, &z).unwrap();
        let mut t = RingTire::new(&p, 4000.0);
        let rim = RimMotion {
            speed_mps: 10.0,
            ..Default::default()
        };
        t.settle(&road, &rim);
        let out = t.step(&road, &rim, 1e-3);
        assert!((out.fz_n - 4000.0).abs() < 1e-9, "{}", out.fz_n);
        // Press the rim 2 mm down and let the belt settle: ΔF = k_z · 2 mm (series springs).
        let pressed = RimMotion { z_m: -0.002, ..rim };
        let mut f = 0.0;
        for _ in 0..3000 {
            f = t.step(&road, &pressed, 1e-3).fz_n;
        }
        assert!(((f - 4000.0) - 230e3 * 0.002).abs() < 1e-3 * 460.0, "{f}");
    }

    #[test]
    fn belt_vertical_mode_in_the_air_is_as_parameterized() {
        // Rim held, road far below: the belt oscillates at sqrt(k_bz / m_b) = 75 Hz (ζ = 5 %).
        let p = TireParams::default();
        let z = [-1.0f32; 4];
        let road = RoadGrid::track(-10.0, 10.0, &z).unwrap();
        let mut t = RingTire::new(&p, 0.0);
        t.started = true;
        t.prev_h = -1.0;
        t.zb = 1e-3;
        let rim = RimMotion {
            speed_mps: 10.0,
            ..Default::default()
        };
        let mut zs = [0.0f64; 400];
        for z in zs.iter_mut() {
            t.step(&road, &rim, 1e-3);
            *z = t.belt_z_m();
        }
        // Count zero crossings over 0.4 s → frequency.
        let crossings = zs
            .windows(2)
            .filter(|w| w[0].signum() != w[1].signum())
            .count();
        let f_meas = crossings as f64 / 2.0 / 0.4;
        let wn = 2.0 * PI * 75.0;
        let fd = wn * (1.0f64 - 0.05 * 0.05).sqrt() / (2.0 * PI);
        assert!((f_meas - fd).abs() < 2.0, "{f_meas} vs {fd}");
    }

    #[test]
    fn cam_envelopes_a_short_pothole() {
        // A 60 mm long, 70 mm deep pothole (seed 5.2.2): the ring never drops into it.
        let mut z = [0.0f32; 2001];
        for (i, zi) in z.iter_mut().enumerate() {
            let u = i as f64 * 0.001;
            if (1.0..1.06).contains(&u) {
                *zi = -0.07;
            }
        }
        let road = RoadGrid::track(0.0, 0.001, &z).unwrap();
        let t = RingTire::new(&TireParams::default(), 4000.0);
        let rim = RimMotion {
            u_m: 1.03,
            ..Default::default()
        };
        let e = t.effective(&road, &rim);
        assert!(e.height_m > -0.02, "{}", e.height_m);
    }
}
