//! The point tire (UA-Tire-like, seed eq. 3.3): a radial spring-damper at the road point
//! under the rim centre, `F_z = k_z ρ + c_z ρ̇`. When the deflection `ρ ≤ 0` the tire is in
//! the air and the force is exactly zero; in contact the force is also never negative (a
//! tire cannot pull the road).
//!
//! The spring acts on the raw road under the centre. The damper acts on the rate of the
//! tandem-cam effective road ([`crate::contact::envelope`], the seed's 3D enveloping that
//! feeds the UA-Tire, Section 3.4): a step in the raw road would make `ρ̇` a Dirac pulse,
//! i.e. one sample of `c_z·Δh/Δt` whose size is set by the step size (13.5 kN at a 90 mm
//! curb at 1 ms, 54 kN at 0.25 ms); the cam climbs a step over a finite length, so its
//! rate is bounded (at most `V` times the cam's contact slope) and the force converges as
//! the step shrinks.

use super::{RimMotion, TireOutput, TireParams, TreadRoad, TreadStrip};
use crate::contact::envelope::TandemCam;
use crate::road::RoadGrid;

#[derive(Clone, Debug)]
pub struct PointTire {
    p: TireParams,
    cam: TandemCam,
    static_deflection_m: f64,
    /// Effective (enveloped) road height at the previous step (m).
    prev_env_m: f64,
    started: bool,
    /// The road along this wheel's strip ([`PointTire::prepare_road`]).
    pub(super) strip: Option<TreadStrip>,
}

impl PointTire {
    pub fn new(p: &TireParams, static_load_n: f64) -> Self {
        Self {
            p: *p,
            cam: super::ring::cam_or_circle(p),
            static_deflection_m: static_load_n / p.vertical_stiffness_npm,
            prev_env_m: 0.0,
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

    /// The tread on `road` at `v_m`, reading the prepared strip when it is this one's.
    fn tread<'r, 'a>(&'r self, road: &'r RoadGrid<'a>, v_m: f64) -> TreadRoad<'r, 'a> {
        let (w, n) = (self.p.width_m, self.p.tread_lines);
        TreadRoad::with_strip(road, v_m, w, n, self.strip.as_ref())
    }

    fn enveloped_m(&self, tr: &TreadRoad, u_m: f64) -> f64 {
        self.cam.at(&|u| tr.height_m(u), u_m).height_m
    }

    /// The strip [`Self::prepare_road`] built, if any.
    pub fn strip(&self) -> Option<&TreadStrip> {
        self.strip.as_ref()
    }

    pub fn params(&self) -> &TireParams {
        &self.p
    }

    pub fn static_deflection_m(&self) -> f64 {
        self.static_deflection_m
    }

    pub fn settle(&mut self, road: &RoadGrid, rim: &RimMotion) {
        let tr = self.tread(road, rim.v_m);
        self.prev_env_m = self.enveloped_m(&tr, rim.u_m + rim.x_m);
        self.started = true;
    }

    #[inline]
    pub fn step(&mut self, road: &RoadGrid, rim: &RimMotion, dt_s: f64) -> TireOutput {
        let tr = self.tread(road, rim.v_m);
        let u = rim.u_m + rim.x_m;
        let h = tr.height_m(u);
        let env = self.enveloped_m(&tr, u);
        if !self.started {
            self.prev_env_m = env;
            self.started = true;
        }
        let road_rate = (env - self.prev_env_m) / dt_s;
        self.prev_env_m = env;
        let rho = self.static_deflection_m + h - rim.z_m;
        let fz = if rho > 0.0 {
            let rho_dot = road_rate - rim.vz_mps;
            let f = self.p.vertical_stiffness_npm * rho + self.p.vertical_damping_nspm * rho_dot;
            if f > 0.0 { f } else { 0.0 }
        } else {
            0.0
        };
        TireOutput {
            fz_n: fz,
            contact_fz_n: fz,
            fx_n: 0.0,
            contact_height_m: h,
            deflection_m: rho,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_deflection_and_exact_zero_in_the_air() {
        let p = TireParams::default();
        let z = [0.0f32; 4];
        let road = RoadGrid::track(-10.0, 10.0, &z).unwrap();
        let mut t = PointTire::new(&p, 4000.0);
        let rim = RimMotion {
            u_m: 0.0,
            ..Default::default()
        };
        t.settle(&road, &rim);
        let out = t.step(&road, &rim, 1e-3);
        assert!((out.fz_n - 4000.0).abs() < 1e-9);
        assert!((t.static_deflection_m() - 4000.0 / 230e3).abs() < 1e-15);
        // Lifted by exactly the static deflection plus 1 µm: in the air, force exactly 0.
        let air = RimMotion {
            z_m: t.static_deflection_m() + 1e-6,
            vz_mps: -3.0,
            ..rim
        };
        assert_eq!(t.step(&road, &air, 1e-3).fz_n, 0.0);
        // Touching with a large separating velocity: never a pulling force.
        let sep = RimMotion {
            z_m: t.static_deflection_m() - 1e-6,
            vz_mps: 5.0,
            ..rim
        };
        assert_eq!(t.step(&road, &sep, 1e-3).fz_n, 0.0);
    }

    /// Peak force over a 90 mm step at 50 km/h with the rim held at its design height, at
    /// step `dt_s` (the road rate alone; the rim does not move).
    fn step_peak(dt_s: f64) -> f64 {
        let z: std::vec::Vec<f32> = (0..4000)
            .map(|i| if i as f64 * 0.005 >= 10.0 { 0.09 } else { 0.0 })
            .collect();
        let road = RoadGrid::track(0.0, 0.005, &z).unwrap();
        let p = TireParams::default();
        let mut t = PointTire::new(&p, 4000.0);
        let v = 50.0 / 3.6;
        let mut rim = RimMotion {
            u_m: 9.0,
            speed_mps: v,
            ..Default::default()
        };
        t.settle(&road, &rim);
        let mut peak: f64 = 0.0;
        let n = (0.15 / dt_s) as usize;
        for k in 0..n {
            rim.u_m = 9.0 + v * (k as f64 + 0.5) * dt_s;
            peak = peak.max(t.step(&road, &rim, dt_s).fz_n);
        }
        peak
    }

    #[test]
    fn a_road_step_gives_a_force_that_converges_with_the_step_size() {
        // Spring alone: k_z (ρ_s + 0.09) = 4000 + 20700 N. A damper on the raw road's rate
        // adds c_z·0.09/Δt for one sample: 13.5 kN at 1 ms, 54 kN at 0.25 ms (what this
        // test caught before the damper moved onto the enveloped road).
        let p = TireParams::default();
        let spring = 4000.0 + p.vertical_stiffness_npm * 0.09;
        let (a, b) = (step_peak(1e-3), step_peak(0.25e-3));
        assert!(
            (b / a - 1.0).abs() < 0.02,
            "peak {a} N at 1 ms, {b} N at 0.25 ms"
        );
        // The cam's rate is bounded: at most V·slope (slope ≲ 1.5 here), i.e. a damping
        // force of a few kN at most, never the 13.5 kN sample.
        let v = 50.0 / 3.6;
        assert!(
            a > spring && a < spring + p.vertical_damping_nspm * v * 1.5,
            "{a}"
        );
    }
}
