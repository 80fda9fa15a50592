//! The physics of the virtual rig hardware: a servo-hydraulic actuator and the specimen it
//! drives.
//!
//! **Actuator.** A servo valve meters oil into a double-acting cylinder. With a stiff oil
//! column the rod velocity follows the valve opening u ∈ [−1, 1] through the orifice
//! equation, v = v_max·u·√(1 − sign(u)·F/F_stall): a load F pushing back slows the stroke it
//! opposes and stalls it at F_stall = p_supply·A. The valve spool is a first-order lag with a
//! rate limit (the spool cannot move faster than its pilot stage allows). A proportional
//! position loop with velocity feed-forward closes around it; its gain is chosen so the
//! small-signal closed loop ω/(s(τs + 1) + ω) has its −3 dB point at the configured
//! bandwidth (about 50 Hz): ω = −a + √(2a² + Ω²), a = τΩ². Mechanical end stops limit the
//! stroke. The model integrates at 10 sub-steps per 1 ms cycle.
//!
//! **Specimens.** The force the load cell measures, positive pushing on the specimen:
//! - `corner`: a quarter car (sprung and unsprung mass, suspension spring and damper, tire
//!   spring and damper) standing on the wheel pan; the tire lifts off (force exactly 0) when
//!   the pan drops away faster than the wheel follows. Static force (m_s + m_u)·g.
//! - `damper`: a physical damper between the rod and a fixed crosshead, position = damper
//!   extension; digressive bilinear characteristic (stiffer in rebound), gas force pushing
//!   the rod out.

use crate::rig::SpecimenKind;

pub const G_MPS2: f64 = 9.80665;

/// Servo-hydraulic actuator parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    /// Closed-loop −3 dB bandwidth of the position loop.
    pub bandwidth_hz: f64,
    /// Valve spool bandwidth (first-order lag).
    pub valve_bandwidth_hz: f64,
    /// Largest spool speed, full openings per second.
    pub valve_rate_per_s: f64,
    /// Rod speed at full opening and no load.
    pub max_velocity_mps: f64,
    /// Supply pressure times piston area.
    pub stall_force_n: f64,
    /// Mechanical end stops, either side of the actuator's zero.
    pub end_stop_m: f64,
}

impl ServoParams {
    /// The servo of a rig actuator: its configured loop bandwidth, a 250 Hz valve, and
    /// hardware margins beyond the supervisor's limits (rod speed 1.25×, stall force 2.5×,
    /// end stops 10 % past the stroke), so the supervisor, not the hardware, limits first.
    pub fn for_actuator(a: &crate::rig::ActuatorConfig) -> Self {
        Self {
            bandwidth_hz: a.bandwidth_hz,
            valve_bandwidth_hz: 250.0,
            valve_rate_per_s: 400.0,
            max_velocity_mps: 1.25 * a.max_velocity_mps,
            stall_force_n: 2.5 * a.max_force_n,
            end_stop_m: a.neutral_m.abs() + 1.1 * a.stroke_m,
        }
    }

    /// Time constant of the valve spool lag (s).
    pub fn valve_tau_s(&self) -> f64 {
        1.0 / (2.0 * core::f64::consts::PI * self.valve_bandwidth_hz)
    }

    /// Loop gain (1/s) giving the configured −3 dB bandwidth with the valve lag.
    pub fn loop_gain_per_s(&self) -> f64 {
        let w = 2.0 * core::f64::consts::PI * self.bandwidth_hz;
        let tau = 1.0 / (2.0 * core::f64::consts::PI * self.valve_bandwidth_hz);
        let a = tau * w * w;
        -a + (2.0 * a * a + w * w).sqrt()
    }
}

/// State of one actuator.
#[derive(Debug, Clone, Copy)]
pub struct ServoActuator {
    pub p: ServoParams,
    pub x_m: f64,
    pub v_mps: f64,
    /// Spool opening, −1..=1.
    pub spool: f64,
    kp: f64,
    /// The rod hit an end stop in the last step.
    pub at_end_stop: bool,
}

/// Sub-steps per cycle of the actuator and specimen models.
pub const SUBSTEPS: usize = 10;

impl ServoActuator {
    pub fn new(p: ServoParams, x0_m: f64) -> Self {
        Self {
            kp: p.loop_gain_per_s(),
            p,
            x_m: x0_m,
            v_mps: 0.0,
            spool: 0.0,
            at_end_stop: false,
        }
    }

    /// Advances by `dt` with the position demand `x_sp` (None: pressure off, valve closed)
    /// and velocity feed-forward `v_ff`, against the load force `load_n`.
    pub fn step(&mut self, dt: f64, x_sp: Option<f64>, v_ff: f64, load_n: f64) {
        let p = &self.p;
        let cmd = match x_sp {
            Some(x) => ((self.kp * (x - self.x_m) + v_ff) / p.max_velocity_mps).clamp(-1.0, 1.0),
            None => 0.0,
        };
        let tau = 1.0 / (2.0 * core::f64::consts::PI * p.valve_bandwidth_hz);
        let rate = ((cmd - self.spool) / tau).clamp(-p.valve_rate_per_s, p.valve_rate_per_s);
        self.spool = (self.spool + rate * dt).clamp(-1.0, 1.0);
        let u = self.spool;
        let load = (1.0 - u.signum() * load_n / p.stall_force_n).max(0.0);
        let mut v = p.max_velocity_mps * u * load.sqrt();
        let mut x = self.x_m + v * dt;
        self.at_end_stop = false;
        if x.abs() > p.end_stop_m {
            x = x.clamp(-p.end_stop_m, p.end_stop_m);
            v = 0.0;
            self.at_end_stop = true;
        }
        self.x_m = x;
        self.v_mps = v;
    }
}

/// The specimen on an actuator.
#[derive(Debug, Clone, Copy)]
pub enum Specimen {
    Corner(QuarterCar),
    Damper(TestDamper),
    /// One wheel of a vehicle standing on the pans: the force comes from the vehicle model,
    /// stepped once per cycle by the rig after every drive has moved
    /// ([`crate::virtual_rig::VirtualRig::carry_vehicle`]), and is held over the next cycle.
    Vehicle {
        force_n: f64,
        static_force_n: f64,
    },
}

impl Specimen {
    pub fn default_for(kind: SpecimenKind) -> Self {
        match kind {
            SpecimenKind::Corner => Specimen::Corner(QuarterCar::new(QuarterCarParams::default())),
            SpecimenKind::Damper => Specimen::Damper(TestDamper::default()),
            // Until a vehicle is put on the pans: the default corner.
            SpecimenKind::Vehicle => Specimen::Corner(QuarterCar::new(QuarterCarParams::default())),
        }
    }
    /// Advances by `dt` with the rod at `x_m`, `v_mps`; returns the load-cell force.
    pub fn step(&mut self, dt: f64, x_m: f64, v_mps: f64) -> f64 {
        match self {
            Specimen::Corner(q) => q.step(dt, x_m, v_mps),
            Specimen::Damper(d) => d.force(v_mps),
            Specimen::Vehicle { force_n, .. } => *force_n,
        }
    }
    /// The force at rest in the starting position.
    pub fn static_force_n(&self) -> f64 {
        match self {
            Specimen::Corner(q) => (q.p.sprung_kg + q.p.unsprung_kg) * G_MPS2,
            Specimen::Damper(d) => d.gas_force_n,
            Specimen::Vehicle { static_force_n, .. } => *static_force_n,
        }
    }
}

/// Quarter-car parameters (a mid-size car's front corner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuarterCarParams {
    pub sprung_kg: f64,
    pub unsprung_kg: f64,
    pub spring_npm: f64,
    pub damper_nspm: f64,
    pub tire_npm: f64,
    pub tire_nspm: f64,
}

impl Default for QuarterCarParams {
    fn default() -> Self {
        Self {
            sprung_kg: 350.0,
            unsprung_kg: 40.0,
            spring_npm: 25_000.0,
            damper_nspm: 1_800.0,
            tire_npm: 200_000.0,
            tire_nspm: 50.0,
        }
    }
}

impl QuarterCarParams {
    /// The corner of a modelled car: its static wheel load and tire, the default
    /// unsprung mass and suspension rates (a quarter car cannot carry the full car's
    /// pitch and roll; what it can match is the load and the tire).
    pub fn for_corner(static_load_n: f64, tire_npm: f64, tire_nspm: f64) -> Self {
        let d = Self::default();
        let total_kg = static_load_n / G_MPS2;
        Self {
            sprung_kg: (total_kg - d.unsprung_kg).max(0.5 * total_kg),
            unsprung_kg: d.unsprung_kg.min(0.5 * total_kg),
            tire_npm,
            tire_nspm,
            ..d
        }
    }
}

/// A quarter car on a wheel pan; displacements from static equilibrium with the pan at 0.
#[derive(Debug, Clone, Copy)]
pub struct QuarterCar {
    pub p: QuarterCarParams,
    pub zs_m: f64,
    pub vs_mps: f64,
    pub zu_m: f64,
    pub vu_mps: f64,
}

impl QuarterCar {
    pub fn new(p: QuarterCarParams) -> Self {
        Self {
            p,
            zs_m: 0.0,
            vs_mps: 0.0,
            zu_m: 0.0,
            vu_mps: 0.0,
        }
    }

    /// Tire force for the pan at `x`, `v` (≥ 0: a tire cannot pull the pan).
    pub fn tire_force(&self, x: f64, v: f64) -> f64 {
        let p = &self.p;
        let static_defl = (p.sprung_kg + p.unsprung_kg) * G_MPS2 / p.tire_npm;
        let defl = x - self.zu_m + static_defl;
        if defl <= 0.0 {
            return 0.0;
        }
        (p.tire_npm * defl + p.tire_nspm * (v - self.vu_mps)).max(0.0)
    }

    /// Semi-implicit Euler step; returns the tire (load-cell) force.
    pub fn step(&mut self, dt: f64, x: f64, v: f64) -> f64 {
        let p = self.p;
        let ft = self.tire_force(x, v);
        let fs = p.spring_npm * (self.zu_m - self.zs_m)
            + p.damper_nspm * (self.vu_mps - self.vs_mps)
            + p.sprung_kg * G_MPS2;
        let au = (ft - fs - p.unsprung_kg * G_MPS2) / p.unsprung_kg;
        let as_ = (fs - p.sprung_kg * G_MPS2) / p.sprung_kg;
        self.vu_mps += au * dt;
        self.vs_mps += as_ * dt;
        self.zu_m += self.vu_mps * dt;
        self.zs_m += self.vs_mps * dt;
        ft
    }
}

/// A twin-tube damper with a digressive bilinear characteristic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestDamper {
    pub rebound_nspm: f64,
    pub compression_nspm: f64,
    /// Above this speed the valves open and the slope drops to `blowoff_ratio`.
    pub knee_mps: f64,
    pub blowoff_ratio: f64,
    pub gas_force_n: f64,
}

impl Default for TestDamper {
    fn default() -> Self {
        Self {
            rebound_nspm: 4_000.0,
            compression_nspm: 1_500.0,
            knee_mps: 0.13,
            blowoff_ratio: 0.35,
            gas_force_n: 200.0,
        }
    }
}

impl TestDamper {
    /// Load-cell force (positive compressing the damper) at extension speed `v`.
    pub fn force(&self, v: f64) -> f64 {
        let c = if v > 0.0 {
            self.rebound_nspm
        } else {
            self.compression_nspm
        };
        let s = v.abs();
        let f = if s <= self.knee_mps {
            c * s
        } else {
            c * self.knee_mps + c * self.blowoff_ratio * (s - self.knee_mps)
        };
        // Extending: the damper resists in tension, the actuator pulls (negative).
        self.gas_force_n - v.signum() * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo(bw: f64) -> ServoParams {
        ServoParams {
            bandwidth_hz: bw,
            valve_bandwidth_hz: 250.0,
            valve_rate_per_s: 400.0,
            max_velocity_mps: 1.5,
            stall_force_n: 60_000.0,
            end_stop_m: 0.15,
        }
    }

    /// Amplitude ratio of a small sine through the actuator (no load, no feed-forward).
    fn gain_at(f_hz: f64, bw: f64) -> f64 {
        let mut a = ServoActuator::new(servo(bw), 0.0);
        let dt = 1e-4;
        let amp = 1e-4;
        let w = 2.0 * core::f64::consts::PI * f_hz;
        let n = (20.0 / f_hz / dt) as usize;
        let mut peak = 0.0f64;
        for k in 0..n {
            let t = k as f64 * dt;
            a.step(dt, Some(amp * (w * t).sin()), 0.0, 0.0);
            if t > 10.0 / f_hz {
                peak = peak.max(a.x_m.abs());
            }
        }
        peak / amp
    }

    #[test]
    fn position_loop_has_the_configured_bandwidth() {
        let g = |f| gain_at(f, 50.0);
        let db = |x: f64| 20.0 * x.log10();
        assert!(db(g(5.0)).abs() < 0.1, "{}", db(g(5.0)));
        // −3 dB at 50 Hz, within the sub-step discretisation.
        assert!((db(g(50.0)) + 3.01).abs() < 0.3, "{}", db(g(50.0)));
        assert!(db(g(150.0)) < -8.0);
        // The bandwidth scales: a 20 Hz loop is −3 dB at 20 Hz.
        assert!((db(gain_at(20.0, 20.0)) + 3.01).abs() < 0.3);
    }

    #[test]
    fn load_slows_and_stalls_the_rod() {
        let mut free = ServoActuator::new(servo(50.0), 0.0);
        let mut loaded = ServoActuator::new(servo(50.0), 0.0);
        let mut stalled = ServoActuator::new(servo(50.0), 0.0);
        for _ in 0..200 {
            free.step(1e-4, Some(0.1), 0.0, 0.0);
            loaded.step(1e-4, Some(0.1), 0.0, 45_000.0);
            stalled.step(1e-4, Some(0.1), 0.0, 60_000.0);
        }
        // Full opening: v = v_max·√(1 − F/F_stall) = 1.5·√0.25 = 0.75 m/s.
        assert!((free.v_mps - 1.5).abs() < 1e-9, "{}", free.v_mps);
        assert!((loaded.v_mps - 0.75).abs() < 1e-9, "{}", loaded.v_mps);
        assert_eq!(stalled.v_mps, 0.0);
    }

    #[test]
    fn end_stops_hold() {
        let mut a = ServoActuator::new(servo(50.0), 0.0);
        for _ in 0..5000 {
            a.step(1e-4, Some(1.0), 0.0, 0.0);
        }
        assert_eq!(a.x_m, 0.15);
        assert!(a.at_end_stop);
    }

    #[test]
    fn quarter_car_statics_and_body_frequency() {
        let p = QuarterCarParams::default();
        let mut q = QuarterCar::new(p);
        let f0 = q.step(1e-4, 0.0, 0.0);
        assert!((f0 - 390.0 * G_MPS2).abs() < 1e-9);
        // Free vibration after a 10 mm pan step: the body mode at
        // √(k_s k_t/(k_s + k_t)/m_s)/2π = 1.35 Hz (damping 0.3: damped 1.29 Hz).
        let mut zc = Vec::new();
        let dt = 1e-4;
        let mut prev = 0.0;
        for k in 0..100_000 {
            q.step(dt, 0.01, 0.0);
            let e = q.zs_m - 0.01;
            if prev < 0.0 && e >= 0.0 {
                zc.push(k as f64 * dt);
            }
            prev = e;
        }
        let ks = p.spring_npm * p.tire_npm / (p.spring_npm + p.tire_npm);
        let wn = (ks / p.sprung_kg).sqrt();
        let zeta = p.damper_nspm / (2.0 * (ks * p.sprung_kg).sqrt());
        let fd = wn * (1.0 - zeta * zeta).sqrt() / (2.0 * core::f64::consts::PI);
        assert!(zc.len() >= 2, "{zc:?}");
        let f = 1.0 / (zc[1] - zc[0]);
        assert!((f - fd).abs() / fd < 0.05, "{f} vs {fd}");
    }

    #[test]
    fn tire_lifts_off_to_exactly_zero() {
        let mut q = QuarterCar::new(QuarterCarParams::default());
        // Drop the pan 50 mm at once: the tire unloads completely.
        let f = q.step(1e-4, -0.05, -2.0);
        assert_eq!(f, 0.0);
    }

    #[test]
    fn damper_characteristic() {
        let d = TestDamper::default();
        assert_eq!(d.force(0.0), 200.0);
        assert!((d.force(0.1) - (200.0 - 400.0)).abs() < 1e-9);
        assert!((d.force(-0.1) - (200.0 + 150.0)).abs() < 1e-9);
        // Beyond the knee the slope drops to 35 %.
        let above = d.force(0.23) - d.force(0.13);
        assert!((above + 4000.0 * 0.35 * 0.1).abs() < 1e-9);
    }
}
