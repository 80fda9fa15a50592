//! The point tire (UA-Tire-like, seed eq. 3.3): a radial spring-damper at the road point
//! under the rim centre, `F_z = k_z ρ + c_z ρ̇`. When the deflection `ρ ≤ 0` the tire is in
//! the air and the force is exactly zero; in contact the force is also never negative (a
//! tire cannot pull the road).

use super::{RimMotion, TireOutput, TireParams, TreadRoad};
use crate::road::RoadGrid;

#[derive(Clone, Debug)]
pub struct PointTire {
    p: TireParams,
    static_deflection_m: f64,
    prev_road_m: f64,
    started: bool,
}

impl PointTire {
    pub fn new(p: &TireParams, static_load_n: f64) -> Self {
        Self {
            p: *p,
            static_deflection_m: static_load_n / p.vertical_stiffness_npm,
            prev_road_m: 0.0,
            started: false,
        }
    }

    pub fn params(&self) -> &TireParams {
        &self.p
    }

    pub fn static_deflection_m(&self) -> f64 {
        self.static_deflection_m
    }

    pub fn settle(&mut self, road: &RoadGrid, rim: &RimMotion) {
        let tr = TreadRoad::new(road, rim.v_m, self.p.width_m, self.p.tread_lines);
        self.prev_road_m = tr.height_m(rim.u_m);
        self.started = true;
    }

    #[inline]
    pub fn step(&mut self, road: &RoadGrid, rim: &RimMotion, dt_s: f64) -> TireOutput {
        let tr = TreadRoad::new(road, rim.v_m, self.p.width_m, self.p.tread_lines);
        let h = tr.height_m(rim.u_m + rim.x_m);
        if !self.started {
            self.prev_road_m = h;
            self.started = true;
        }
        let road_rate = (h - self.prev_road_m) / dt_s;
        self.prev_road_m = h;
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
}
