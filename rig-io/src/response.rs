//! The response check: each rig point's measured feedback against the response the model
//! predicts for it, so a rig that no longer does what the model asks (a tired servo valve, a
//! miscalibrated transducer, a delayed bus, a specimen that is not the modelled car) is seen
//! while it runs, not in the post-processing.
//!
//! **Position.** The vehicle model demands the wheel-pan (road mode) or stroke (hil mode)
//! trajectory r(t); the actuator is specified by its closed position loop (RIG.toml
//! `bandwidth_hz`, the valve lag of [`ServoParams`]), whose small-signal response is
//! X/R = ω/(τs² + s + ω) (see `actuator`). The predicted position is r passed through that
//! loop, integrated with the same sub-steps as the drive, and delayed by the CANopen
//! synchronous-PDO latency [`crate::drive::FEEDBACK_DELAY_CYCLES`]. On a healthy rig the
//! residual is only the loop's nonlinearity (valve rate limit, load on the orifice).
//!
//! **Force** (road mode, corner specimens). The model's tire force under that wheel is the
//! wheel-pan load it predicts; the load cell measures it. Both are compared as dynamic
//! loads (each tared when the drive is enabled: load cells are zeroed with the car standing
//! on the pans, and the model's static load comes from its own equilibrium), and the model
//! force is passed through the same loop response as the position (the pan it stands on
//! lags the demand by that much).
//!
//! Per channel and quantity the check keeps the RMS and peak of the error over the run, the
//! correlation of predicted and measured signals, and an exponentially weighted mean square
//! of the error with a time constant of `window_cycles`: when its root leaves the
//! configured tolerance, a warning event is logged (or, with `action = "fault"`, a
//! `tracking_error` fault is latched). The event re-arms when the moving RMS falls below half
//! the tolerance. Everything here is fixed-size and allocation-free after construction.

use crate::actuator::{SUBSTEPS, ServoParams};
use crate::rig::{ResponseAction, RigConfig, RigMode, SpecimenKind};
use heapless::Deque;
use rt_core::io::{ChannelFeedback, ChannelSetpoint, Fault, FaultKind};

/// Capacity of the warning-event queue (further events are counted as lost).
pub const EVENT_CAPACITY: usize = 64;
const HIST: usize = 8;

/// Which signal of a rig point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Position,
    Force,
}

impl Quantity {
    pub fn as_str(self) -> &'static str {
        match self {
            Quantity::Position => "position",
            Quantity::Force => "force",
        }
    }
}

/// The moving RMS of a channel's error left its tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResponseEvent {
    pub cycle: u64,
    pub channel: u8,
    pub quantity: Quantity,
    /// Moving RMS of the error at that cycle (m or N).
    pub rms: f64,
    pub tolerance: f64,
    /// Whether it was latched as a fault (`action = "fault"`) rather than a warning.
    pub fault: bool,
}

/// The nominal closed position loop: dv/dt = (ω(r − x) − v)/τ, dx/dt = v.
#[derive(Debug, Clone, Copy)]
struct LoopModel {
    omega: f64,
    tau: f64,
    x: f64,
    v: f64,
}

impl LoopModel {
    fn step(&mut self, r: f64, dt: f64) -> f64 {
        let h = dt / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            // Semi-implicit, in the drive's order: spool (velocity) first, then the rod.
            self.v += h * (self.omega * (r - self.x) - self.v) / self.tau;
            self.x += self.v * h;
        }
        self.x
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct ErrStats {
    n: u64,
    sum_e2: f64,
    peak: f64,
    sp: f64,
    sm: f64,
    spp: f64,
    smm: f64,
    spm: f64,
    ms: f64,
    armed_off: bool,
    crossings: u64,
    peak_cycle: u64,
    max_ms: f64,
    beyond: u64,
}

impl ErrStats {
    /// Adds one sample of `cycle`; returns the moving RMS when it just crossed `tol`.
    fn add(&mut self, cycle: u64, pred: f64, meas: f64, alpha: f64, tol: f64) -> Option<f64> {
        let e = meas - pred;
        self.n += 1;
        self.sum_e2 += e * e;
        if e.abs() > self.peak {
            self.peak = e.abs();
            self.peak_cycle = cycle;
        }
        self.beyond += u64::from(e.abs() > tol);
        self.sp += pred;
        self.sm += meas;
        self.spp += pred * pred;
        self.smm += meas * meas;
        self.spm += pred * meas;
        self.ms += alpha * (e * e - self.ms);
        if !self.ms.is_finite() {
            self.ms = f64::MAX;
        }
        self.max_ms = self.max_ms.max(self.ms);
        if !self.armed_off && self.ms > tol * tol {
            self.armed_off = true;
            self.crossings += 1;
            return Some(self.ms.sqrt());
        }
        if self.armed_off && self.ms < 0.25 * tol * tol {
            self.armed_off = false;
        }
        None
    }

    fn report(&self, tolerance: f64) -> QuantityReport {
        let n = self.n as f64;
        let correlation = if self.n >= 2 {
            let cov = self.spm / n - (self.sp / n) * (self.sm / n);
            let vp = self.spp / n - (self.sp / n).powi(2);
            let vm = self.smm / n - (self.sm / n).powi(2);
            (vp > 0.0 && vm > 0.0).then(|| (cov / (vp * vm).sqrt()).clamp(-1.0, 1.0))
        } else {
            None
        };
        QuantityReport {
            samples: self.n,
            rms: if self.n > 0 {
                (self.sum_e2 / n).sqrt()
            } else {
                0.0
            },
            peak: self.peak,
            correlation,
            tolerance,
            moving_rms: self.ms.sqrt(),
            crossings: self.crossings,
            peak_cycle: self.peak_cycle,
            max_moving_rms: self.max_ms.sqrt(),
            samples_beyond_tolerance: self.beyond,
        }
    }
}

/// The check of one quantity of one channel over the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuantityReport {
    /// Fresh feedback samples compared.
    pub samples: u64,
    /// RMS and peak of measured − predicted (m or N).
    pub rms: f64,
    pub peak: f64,
    /// Pearson correlation of predicted and measured (None: a constant signal).
    pub correlation: Option<f64>,
    pub tolerance: f64,
    /// The moving RMS at the end of the run.
    pub moving_rms: f64,
    /// How often the moving RMS left the tolerance.
    pub crossings: u64,
    /// The cycle of the peak error.
    pub peak_cycle: u64,
    /// The largest moving RMS of the run (what the tolerance is compared with).
    pub max_moving_rms: f64,
    /// Samples whose own error exceeded the tolerance (a peak the moving RMS may smooth).
    pub samples_beyond_tolerance: u64,
}

/// The check of one rig point.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelReport {
    pub channel: String,
    pub position: QuantityReport,
    /// Road mode with a corner specimen only.
    pub force: Option<QuantityReport>,
}

#[derive(Debug, Clone)]
struct Chan {
    name: String,
    compare_force: bool,
    active: bool,
    writes: u64,
    pos: LoopModel,
    force: LoopModel,
    pos_hist: [f64; HIST],
    force_hist: [f64; HIST],
    force_tare_pred: f64,
    force_tare_meas: Option<f64>,
    pos_stats: ErrStats,
    force_stats: ErrStats,
}

/// The response check of every channel of a rig (see the module documentation).
#[derive(Debug, Clone)]
pub struct ResponseMonitor {
    chans: Vec<Chan>,
    dt_s: f64,
    alpha: f64,
    lag: usize,
    position_tolerance_m: f64,
    force_tolerance_n: f64,
    action: ResponseAction,
    events: Deque<ResponseEvent, EVENT_CAPACITY>,
    events_lost: u64,
}

impl ResponseMonitor {
    /// The check for `rig`, with predictions compared `lag` cycles after the write that
    /// produced them (≥ 1: feedback read in cycle k + lag answers the setpoint of cycle k).
    pub fn new(rig: &RigConfig, lag: usize) -> Self {
        let lag = lag.clamp(1, HIST);
        let chans = rig
            .actuators
            .iter()
            .map(|a| {
                let servo = ServoParams::for_actuator(a);
                let m = LoopModel {
                    omega: servo.loop_gain_per_s(),
                    tau: servo.valve_tau_s(),
                    x: a.neutral_m,
                    v: 0.0,
                };
                Chan {
                    name: a.channel.clone(),
                    // Only where the TPDO maps a force object: a drive without one
                    // reports no force to compare.
                    compare_force: rig.rig.mode == RigMode::Road
                        && a.specimen == SpecimenKind::Corner
                        && a.force.is_some(),
                    active: false,
                    writes: 0,
                    pos: m,
                    force: m,
                    pos_hist: [0.0; HIST],
                    force_hist: [0.0; HIST],
                    force_tare_pred: 0.0,
                    force_tare_meas: None,
                    pos_stats: ErrStats::default(),
                    force_stats: ErrStats::default(),
                }
            })
            .collect();
        let r = &rig.response;
        Self {
            chans,
            dt_s: rig.dt_s(),
            alpha: 1.0 / r.window_cycles.max(1) as f64,
            lag,
            position_tolerance_m: r.position_tolerance_m,
            force_tolerance_n: r.force_tolerance_n,
            action: r.action,
            events: Deque::new(),
            events_lost: 0,
        }
    }

    /// The setpoint sent on channel `i` this cycle. `enabled`: the drive follows setpoints
    /// (Operation enabled); `measured_m`: the last measured position, where the prediction
    /// starts when the drive has just been enabled.
    pub fn on_write(&mut self, i: usize, enabled: bool, sp: &ChannelSetpoint, measured_m: f64) {
        let dt = self.dt_s;
        let Some(c) = self.chans.get_mut(i) else {
            return;
        };
        if !enabled || !sp.position_m.is_finite() || !sp.force_n.is_finite() {
            c.active = false;
            return;
        }
        if !c.active {
            c.active = true;
            c.writes = 0;
            c.pos.x = measured_m;
            c.pos.v = 0.0;
            c.force.x = sp.force_n;
            c.force.v = 0.0;
            c.force_tare_pred = sp.force_n;
            c.force_tare_meas = None;
        }
        c.pos_hist.copy_within(0..HIST - 1, 1);
        c.force_hist.copy_within(0..HIST - 1, 1);
        c.pos_hist[0] = c.pos.step(sp.position_m, dt);
        c.force_hist[0] = c.force.step(sp.force_n, dt) - c.force_tare_pred;
        c.writes += 1;
    }

    /// Fresh feedback of channel `i` read in `cycle`: compares it with the prediction.
    /// Returns a fault to latch when the action is `fault` and a tolerance was just left.
    pub fn on_feedback(&mut self, i: usize, cycle: u64, fb: &ChannelFeedback) -> Option<Fault> {
        let (alpha, lag) = (self.alpha, self.lag);
        let (tol_x, tol_f) = (self.position_tolerance_m, self.force_tolerance_n);
        let c = self.chans.get_mut(i)?;
        if !c.active || c.writes < lag as u64 || !fb.fresh {
            return None;
        }
        let mut crossed = [None, None];
        crossed[0] = c
            .pos_stats
            .add(cycle, c.pos_hist[lag - 1], fb.position_m, alpha, tol_x)
            .map(|rms| (Quantity::Position, rms, tol_x));
        if c.compare_force {
            let tare = *c.force_tare_meas.get_or_insert(fb.force_n);
            crossed[1] = c
                .force_stats
                .add(
                    cycle,
                    c.force_hist[lag - 1],
                    fb.force_n - tare,
                    alpha,
                    tol_f,
                )
                .map(|rms| (Quantity::Force, rms, tol_f));
        }
        let mut fault = None;
        for (quantity, rms, tolerance) in crossed.into_iter().flatten() {
            let is_fault = self.action == ResponseAction::Fault;
            let ev = ResponseEvent {
                cycle,
                channel: i as u8,
                quantity,
                rms,
                tolerance,
                fault: is_fault,
            };
            if self.events.push_back(ev).is_err() {
                self.events_lost += 1;
            }
            if is_fault && fault.is_none() {
                fault = Some(Fault {
                    kind: FaultKind::TrackingError,
                    channel: Some(i as u8),
                    cycle,
                    // µm for position, N for force.
                    detail: match quantity {
                        Quantity::Position => (rms * 1e6).min(u32::MAX as f64) as u32,
                        Quantity::Force => rms.min(u32::MAX as f64) as u32,
                    },
                });
            }
        }
        fault
    }

    /// Removes and returns the oldest tolerance event.
    pub fn pop_event(&mut self) -> Option<ResponseEvent> {
        self.events.pop_front()
    }

    /// Events that did not fit the queue.
    pub fn events_lost(&self) -> u64 {
        self.events_lost
    }

    pub fn action(&self) -> ResponseAction {
        self.action
    }

    /// The check of every channel so far (allocates: for reports, outside the loop).
    pub fn report(&self) -> Vec<ChannelReport> {
        self.chans
            .iter()
            .map(|c| ChannelReport {
                channel: c.name.clone(),
                position: c.pos_stats.report(self.position_tolerance_m),
                force: c
                    .compare_force
                    .then(|| c.force_stats.report(self.force_tolerance_n)),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuator::ServoActuator;
    use crate::rig::RigConfig;

    fn rig() -> RigConfig {
        RigConfig::default_for(RigMode::Road)
    }

    /// The reference loop is the actuator's small-signal response: a 5 mm, 10 Hz sine
    /// through the unloaded servo model and through the prediction agree to within 2 %
    /// of the amplitude, while the demand itself is 20 % away (the loop's lag).
    #[test]
    fn prediction_matches_the_servo_loop() {
        let r = rig();
        let a = &r.actuators[0];
        let servo = ServoParams::for_actuator(a);
        let mut act = ServoActuator::new(servo, 0.0);
        let mut m = ResponseMonitor::new(&r, 1);
        let dt = 1e-3;
        let (mut worst, mut demand_err) = (0.0f64, 0.0f64);
        for k in 0..1000u64 {
            let x = 0.005 * (2.0 * core::f64::consts::PI * 10.0 * k as f64 * dt).sin();
            let sp = ChannelSetpoint {
                position_m: x,
                velocity_mps: 0.0,
                force_n: 0.0,
            };
            m.on_write(0, true, &sp, act.x_m);
            for _ in 0..SUBSTEPS {
                act.step(dt / SUBSTEPS as f64, Some(x), 0.0, 0.0);
            }
            if k > 200 {
                worst = worst.max((m.chans[0].pos_hist[0] - act.x_m).abs());
                demand_err = demand_err.max((x - act.x_m).abs());
            }
        }
        assert!(worst < 0.02 * 0.005, "{worst}");
        assert!(demand_err > 0.15 * 0.005, "{demand_err}");
    }

    #[test]
    fn statistics_and_tolerance_events() {
        let mut r = rig();
        r.response.window_cycles = 10;
        r.response.position_tolerance_m = 0.001;
        r.response.action = ResponseAction::Fault;
        let mut m = ResponseMonitor::new(&r, 1);
        let sp = ChannelSetpoint::default();
        let mut fault = None;
        for k in 0..200u64 {
            m.on_write(0, true, &sp, 0.0);
            // Measured 2 mm off from cycle 100: the moving RMS crosses 1 mm after
            // ln(1 − 1/4)/ln(1 − 1/10) = 2.7, i.e. in the third sample.
            let fb = ChannelFeedback {
                position_m: if k >= 100 { 0.002 } else { 0.0 },
                fresh: true,
                ..Default::default()
            };
            if let Some(f) = m.on_feedback(0, k, &fb) {
                fault.get_or_insert(f);
            }
        }
        let f = fault.unwrap();
        assert_eq!(
            (f.kind, f.channel, f.cycle),
            (FaultKind::TrackingError, Some(0), 102)
        );
        let ev = m.pop_event().unwrap();
        assert_eq!(
            (ev.cycle, ev.quantity, ev.fault),
            (102, Quantity::Position, true)
        );
        assert!(m.pop_event().is_none());
        let rep = &m.report()[0];
        // Every cycle compared (lag 1: the write answered by the next read), 100 off.
        assert_eq!(rep.position.samples, 200);
        let rms = (100.0 * 0.002f64.powi(2) / 200.0).sqrt();
        assert!((rep.position.rms - rms).abs() < 1e-12, "{rep:?}");
        assert_eq!(rep.position.peak, 0.002);
        // Prediction constant: no correlation defined.
        assert_eq!(rep.position.correlation, None);
        assert_eq!(rep.position.crossings, 1);
        // Corner channels in road mode compare the force too; it stayed at the tare.
        assert_eq!(rep.force.unwrap().rms, 0.0);
    }

    #[test]
    fn inactive_drives_are_not_compared() {
        let mut m = ResponseMonitor::new(&rig(), 1);
        let sp = ChannelSetpoint::default();
        let fb = ChannelFeedback {
            position_m: 0.05,
            fresh: true,
            ..Default::default()
        };
        for k in 0..100 {
            m.on_write(0, false, &sp, 0.0);
            assert!(m.on_feedback(0, k, &fb).is_none());
        }
        assert_eq!(m.report()[0].position.samples, 0);
        assert!(m.pop_event().is_none());
    }
}
