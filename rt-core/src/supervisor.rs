//! The safety supervisor: the last word before a setpoint leaves the controller.
//!
//! It sits between the plant's output and the bus write, once per cycle, and is plain
//! allocation-free logic (no I/O, no clock, no panic), so it runs inside the loop and is
//! tested in isolation. It does three things:
//!
//! 1. **Limits** per channel: position (neutral ± stroke), velocity and acceleration, by rate
//!    limiting the demanded trajectory. A feasible demand passes unchanged; an infeasible one
//!    (a step, a target beyond the stroke) is followed as closely as the limits allow,
//!    braking early enough that the acceleration limit can still stop it at the stroke end.
//!    No setpoint outside the position and velocity limits ever leaves.
//! 2. **Watchdogs**: stale feedback, bursts of overruns, force beyond the load limit, a
//!    non-finite demand, operator E-stop, and the faults the bus layer reports (E2E error
//!    counts, heartbeat timeout, drive EMCY, bus-off).
//! 3. **Safe stop**: the first fault latches; every channel then ramps to neutral within its
//!    limits; when all are there (or a ramp timeout passes) the verdict is `Finished` and the
//!    rig side stops the nodes by NMT. An operator E-stop latches in the cycle it arrives.
//!
//! Every event (fault, limiter engaging and releasing, ramp start, neutral reached, end) is
//! recorded with its cycle number in a fixed-capacity queue that the logger drains; if the
//! queue is full the loss is counted, never hidden.
//!
//! ## Reaction times (the rig's default thresholds; the fault campaign asserts them)
//!
//! Detection, in cycles after the fault begins on the bus or in the loop:
//!
//! | fault | latched as | within |
//! |---|---|---|
//! | operator E-stop, non-finite demand | `operator_estop`, `plant_diverged` | the same cycle |
//! | bus-off error frame | `bus_off` | 2 |
//! | a drive's internal fault (EMCY) | `drive_emcy` | 2 |
//! | overrun burst (`overrun_limit` = 5 within 100 cycles) | `overrun_burst` | at the 5th overrun |
//! | feedback lost (dropped, silenced node, lost SYNC, delayed ≥ 7 cycles) | `stale_feedback` | `stale_feedback_cycles` + 4 = 9 |
//! | damaged feedback (bad CRC, wrong length, repeats) | `e2e_errors` | `e2e_error_limit` + 4 = 9 |
//! | counter jumps, reordered feedback | `e2e_errors` | 15 |
//! | setpoints lost or damaged (the drive's own watchdog: 20 periods, or 10 bad in a row) | `drive_emcy` (0x8250 / 0x8200) | 25 |
//! | heartbeats lost | `heartbeat_timeout` | `heartbeat_timeout_cycles` + one heartbeat period + 2 = 452 |
//!
//! Safe state: once a fault is latched, every channel is parked at neutral (verdict
//! `Finished`, then NMT stop) within ⌈(d + v²/2a)/v/Δt⌉ + 2⌈v/(a·Δt)⌉ + 2 cycles, where d is
//! the largest distance of an output from neutral at the latch and v, a the smallest velocity
//! and acceleration limits (brake a motion away from neutral, come back, brake again), and
//! never later than `ramp_timeout_cycles`.

// The event types are the hardware boundary's (its `Supervisor` trait hands them out);
// re-exported because they are what this supervisor records.
use crate::io::{
    CycleStatus, Fault, FaultKind, Feedback, MAX_CHANNELS, Setpoints, Supervisor, Verdict,
};
pub use crate::io::{Event, EventKind};
use crate::math::{abs, floor, sqrt};
use heapless::Deque;

/// Limits of one actuator channel (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelLimits {
    pub neutral_m: f64,
    /// Allowed travel either side of neutral.
    pub stroke_m: f64,
    pub max_velocity_mps: f64,
    pub max_acceleration_mps2: f64,
    /// Largest load-cell force magnitude before the rig trips.
    pub max_force_n: f64,
}

impl ChannelLimits {
    pub fn min_m(&self) -> f64 {
        self.neutral_m - self.stroke_m
    }
    pub fn max_m(&self) -> f64 {
        self.neutral_m + self.stroke_m
    }
    fn is_valid(&self) -> bool {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        self.neutral_m.is_finite()
            && pos(self.stroke_m)
            && pos(self.max_velocity_mps)
            && pos(self.max_acceleration_mps2)
            && pos(self.max_force_n)
    }
}

/// Watchdog thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatchdogConfig {
    /// A channel whose feedback has not been fresh for more than this many cycles trips.
    pub stale_feedback_cycles: u32,
    /// Cycles after start in which missing feedback is tolerated (drives enabling).
    pub startup_grace_cycles: u32,
    /// `overrun_limit` overruns within `overrun_window_cycles` trip.
    pub overrun_limit: u32,
    pub overrun_window_cycles: u32,
    /// A ramp to neutral that has not finished after this many cycles ends anyway.
    pub ramp_timeout_cycles: u32,
    /// Distance from neutral (and speed × one cycle) at which a channel counts as parked.
    pub neutral_tolerance_m: f64,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self {
            stale_feedback_cycles: 5,
            startup_grace_cycles: 50,
            overrun_limit: 5,
            overrun_window_cycles: 100,
            ramp_timeout_cycles: 3000,
            neutral_tolerance_m: 0.0005,
        }
    }
}

/// Most overruns the burst detector remembers.
const MAX_OVERRUN_LIMIT: usize = 64;
/// Capacity of the event queue between drains.
pub const EVENT_CAPACITY: usize = 256;

/// Which limit made the limiter alter a demand in a cycle. The values index
/// [`ClipCounts::cycles`] (and equal the position in [`LimitKind::ALL`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LimitKind {
    /// The demand lies beyond the stroke, or reaching it would need braking harder than
    /// the acceleration limit allows before the stroke end.
    Stroke = 0,
    /// The demand moves faster than the velocity limit.
    Velocity = 1,
    /// The demand changes speed faster than the acceleration limit (or would overshoot).
    Acceleration = 2,
}

impl LimitKind {
    pub const ALL: [LimitKind; 3] = [
        LimitKind::Stroke,
        LimitKind::Velocity,
        LimitKind::Acceleration,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            LimitKind::Stroke => "stroke",
            LimitKind::Velocity => "velocity",
            LimitKind::Acceleration => "acceleration",
        }
    }
}

/// Cycles in which the limiter altered a channel's demand while running (not in the
/// ramp-down, which overrides the demand by design), by the limit that did it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClipCounts {
    /// Indexed like [`LimitKind::ALL`].
    pub cycles: [u64; 3],
}

impl ClipCounts {
    pub fn get(&self, k: LimitKind) -> u64 {
        self.cycles[k as usize]
    }
    pub fn total(&self) -> u64 {
        self.cycles.iter().sum()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Running,
    Ramping { since: u64 },
    Finished,
}

#[derive(Clone, Copy, Debug, Default)]
struct ChannelState {
    x_m: f64,
    v_mps: f64,
    last_target_m: f64,
    limiting: bool,
    clipped: ClipCounts,
    stale_cycles: u32,
    stale_reported: bool,
    ever_fresh: bool,
}

/// Why a supervisor cannot be configured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    TooManyChannels,
    /// Channel `0` has a non-finite or non-positive limit.
    BadLimits(usize),
    BadCycleTime,
    OverrunLimitTooLarge,
}

/// The rig's safety supervisor (see the module documentation).
#[derive(Debug)]
pub struct SafetySupervisor {
    n: usize,
    dt_s: f64,
    limits: [ChannelLimits; MAX_CHANNELS],
    cfg: WatchdogConfig,
    ch: [ChannelState; MAX_CHANNELS],
    mode: Mode,
    latched: Option<Fault>,
    overrun_cycles: [u64; MAX_OVERRUN_LIMIT],
    overrun_head: usize,
    overrun_count: u64,
    last_overruns: u64,
    events: Deque<Event, EVENT_CAPACITY>,
    events_lost: u64,
    started_at: Option<u64>,
}

/// Fastest speed from which braking at `a` stops within `d`, for the discrete sequence the
/// limiter runs (x += v·dt after v −= a·dt). With u = a·dt² and v = (M + f)·a·dt, 0 ≤ f < 1,
/// the distance is u·(M + 1)·(M/2 + f); solving for the largest v keeps the recursion
/// exact: after one step the remaining distance is again the braking distance of v − a·dt,
/// so the stroke end is met at rest without exceeding the acceleration limit.
fn brake_speed(a: f64, d: f64, dt: f64) -> f64 {
    if !(d > 0.0) {
        return 0.0;
    }
    let u = a * dt * dt;
    let m = floor(0.5 * (-1.0 + sqrt(1.0 + 8.0 * d / u)));
    let f = clamp(d / u / (m + 1.0) - 0.5 * m, 0.0, 1.0);
    (m + f) * a * dt
}

fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

impl SafetySupervisor {
    /// A supervisor for `limits.len()` channels, each starting at its current position
    /// `start_m[i]` (normally neutral) at rest.
    pub fn new(
        limits: &[ChannelLimits],
        start_m: &[f64],
        cfg: WatchdogConfig,
        dt_s: f64,
    ) -> Result<Self, ConfigError> {
        if limits.len() > MAX_CHANNELS || start_m.len() != limits.len() {
            return Err(ConfigError::TooManyChannels);
        }
        if !(dt_s > 0.0) || !dt_s.is_finite() {
            return Err(ConfigError::BadCycleTime);
        }
        if cfg.overrun_limit as usize > MAX_OVERRUN_LIMIT || cfg.overrun_limit == 0 {
            return Err(ConfigError::OverrunLimitTooLarge);
        }
        let mut l = [limits.first().copied().unwrap_or(ChannelLimits {
            neutral_m: 0.0,
            stroke_m: 1.0,
            max_velocity_mps: 1.0,
            max_acceleration_mps2: 1.0,
            max_force_n: 1.0,
        }); MAX_CHANNELS];
        let mut ch = [ChannelState::default(); MAX_CHANNELS];
        for (i, lim) in limits.iter().enumerate() {
            if !lim.is_valid() {
                return Err(ConfigError::BadLimits(i));
            }
            l[i] = *lim;
            let x = if start_m[i].is_finite() {
                clamp(start_m[i], lim.min_m(), lim.max_m())
            } else {
                lim.neutral_m
            };
            ch[i].x_m = x;
            ch[i].last_target_m = x;
        }
        Ok(Self {
            n: limits.len(),
            dt_s,
            limits: l,
            cfg,
            ch,
            mode: Mode::Running,
            latched: None,
            overrun_cycles: [0; MAX_OVERRUN_LIMIT],
            overrun_head: 0,
            overrun_count: 0,
            last_overruns: 0,
            events: Deque::new(),
            events_lost: 0,
            started_at: None,
        })
    }

    /// The first latched fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.latched
    }
    /// Whether the supervisor is ramping down or finished.
    pub fn is_stopping(&self) -> bool {
        self.mode != Mode::Running
    }
    /// Removes and returns the oldest logged event.
    pub fn pop_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }
    /// Events that did not fit the queue (the logger drained too slowly).
    pub fn events_lost(&self) -> u64 {
        self.events_lost
    }
    /// The last position sent on a channel.
    pub fn output_m(&self, ch: usize) -> f64 {
        self.ch[ch].x_m
    }
    /// Cycles in which channel `ch`'s demand was altered by a limit, by limit.
    pub fn clip_counts(&self, ch: usize) -> ClipCounts {
        self.ch[ch].clipped
    }

    fn log(&mut self, cycle: u64, channel: Option<u8>, kind: EventKind) {
        if self
            .events
            .push_back(Event {
                cycle,
                channel,
                kind,
            })
            .is_err()
        {
            self.events_lost += 1;
        }
    }

    fn latch(&mut self, f: Fault) {
        self.log(f.cycle, f.channel, EventKind::Fault(f));
        if self.latched.is_none() {
            self.latched = Some(f);
        }
        if self.mode == Mode::Running {
            self.mode = Mode::Ramping { since: f.cycle };
            self.log(f.cycle, None, EventKind::RampStarted);
        }
    }

    /// One limiter step of channel `i` toward `target` (m). Returns the limit that made it
    /// alter the demand, if it had to.
    fn limit(&mut self, i: usize, target: f64) -> Option<LimitKind> {
        let lim = self.limits[i];
        let dt = self.dt_s;
        let a = lim.max_acceleration_mps2;
        let s = self.ch[i];
        let (lo, hi) = (lim.min_m(), lim.max_m());
        let v_target = (target - s.last_target_m) / dt;
        let e = target - s.x_m;
        // The demand as it is, if every limit allows it.
        let v_exact = e / dt;
        let feasible = target >= lo
            && target <= hi
            && abs(v_exact) <= lim.max_velocity_mps
            && abs(v_exact - s.v_mps) <= a * dt * (1.0 + 1e-9)
            // Arriving on the target faster than it moves, by more than one step of braking,
            // would carry the output past it (a fixed target, e.g. neutral in the ramp:
            // overshoot and ringing, found by the fault campaign).
            && abs(v_exact - v_target) <= a * dt * (1.0 + 1e-9)
            && v_exact <= brake_speed(a, hi - s.x_m, dt)
            && v_exact >= -brake_speed(a, s.x_m - lo, dt);
        let mut v_des = if feasible {
            v_exact
        } else {
            // Approach the (moving) target with a braking profile relative to its speed.
            let tgt = clamp(target, lo, hi);
            let e = tgt - s.x_m;
            let vt = if target >= lo && target <= hi {
                v_target
            } else {
                0.0
            };
            let vb = brake_speed(a, abs(e), dt);
            let v = vt + if e >= 0.0 { vb } else { -vb };
            // Never past the target in one step.
            if e >= 0.0 {
                v.min(e / dt + vt.max(0.0))
            } else {
                v.max(e / dt + vt.min(0.0))
            }
        };
        v_des = clamp(v_des, -lim.max_velocity_mps, lim.max_velocity_mps);
        // Brake early enough for the stroke ends.
        v_des = v_des.min(brake_speed(a, hi - s.x_m, dt));
        v_des = v_des.max(-brake_speed(a, s.x_m - lo, dt));
        let mut v = clamp(v_des, s.v_mps - a * dt, s.v_mps + a * dt);
        // The hard backstops: velocity, then position.
        v = clamp(v, -lim.max_velocity_mps, lim.max_velocity_mps);
        let mut x = s.x_m + v * dt;
        if x > hi || x < lo {
            x = clamp(x, lo, hi);
            v = (x - s.x_m) / dt;
        }
        let st = &mut self.ch[i];
        st.x_m = x;
        st.v_mps = v;
        st.last_target_m = if target.is_finite() {
            target
        } else {
            st.last_target_m
        };
        if feasible && x == target {
            return None;
        }
        // What the demand itself asked for beyond a limit: a position beyond the stroke (or
        // a speed toward its end that no braking could stop), a speed beyond the velocity
        // limit; else its acceleration, or the output catching up with it after a clip, is
        // what the acceleration limit held back.
        let kind = if !(target >= lo && target <= hi)
            || v_target > brake_speed(a, hi - target, dt)
            || v_target < -brake_speed(a, target - lo, dt)
        {
            LimitKind::Stroke
        } else if abs(v_target) > lim.max_velocity_mps {
            LimitKind::Velocity
        } else {
            LimitKind::Acceleration
        };
        Some(kind)
    }

    fn watchdogs(&mut self, status: &CycleStatus, fb: &Feedback, bus_fault: Option<Fault>) {
        let cycle = status.cycle;
        let start = *self.started_at.get_or_insert(cycle);
        if status.estop {
            self.latch(Fault {
                kind: FaultKind::OperatorEStop,
                channel: None,
                cycle,
                detail: 0,
            });
        }
        if let Some(f) = bus_fault {
            self.latch(f);
        }
        // Overrun bursts: remember the cycles of the last `overrun_limit` overruns.
        let new_overruns = status.overruns.saturating_sub(self.last_overruns);
        self.last_overruns = status.overruns;
        let lim = self.cfg.overrun_limit as usize;
        for _ in 0..new_overruns.min(lim as u64) {
            self.overrun_cycles[self.overrun_head] = cycle;
            self.overrun_head = (self.overrun_head + 1) % lim;
            self.overrun_count += 1;
        }
        if new_overruns > 0 && self.overrun_count >= lim as u64 {
            // The oldest of the last `lim` overruns is at the head.
            let oldest = self.overrun_cycles[self.overrun_head];
            if cycle - oldest < self.cfg.overrun_window_cycles as u64 {
                self.latch(Fault {
                    kind: FaultKind::OverrunBurst,
                    channel: None,
                    cycle,
                    detail: lim as u32,
                });
            }
        }
        let in_grace = cycle - start < self.cfg.startup_grace_cycles as u64;
        for i in 0..self.n.min(fb.n) {
            let c = fb.ch[i];
            let st = &mut self.ch[i];
            if c.fresh {
                st.stale_cycles = 0;
                st.ever_fresh = true;
            } else {
                st.stale_cycles = st.stale_cycles.saturating_add(1);
            }
            let stale =
                st.stale_cycles > self.cfg.stale_feedback_cycles && (st.ever_fresh || !in_grace);
            if c.fresh {
                st.stale_reported = false;
            }
            if stale && !st.stale_reported {
                st.stale_reported = true;
                let detail = st.stale_cycles;
                self.latch(Fault {
                    kind: FaultKind::StaleFeedback,
                    channel: Some(i as u8),
                    cycle,
                    detail,
                });
            }
            if c.fresh && !(abs(c.force_n) <= self.limits[i].max_force_n) {
                self.latch(Fault {
                    kind: FaultKind::LimitViolation,
                    channel: Some(i as u8),
                    cycle,
                    detail: if c.force_n.is_finite() {
                        abs(c.force_n) as u32
                    } else {
                        u32::MAX
                    },
                });
            }
        }
    }
}

impl Supervisor for SafetySupervisor {
    fn supervise(
        &mut self,
        status: &CycleStatus,
        feedback: &Feedback,
        setpoints: &mut Setpoints,
        bus_fault: Option<Fault>,
    ) -> Verdict {
        let cycle = status.cycle;
        if self.mode == Mode::Finished {
            for i in 0..self.n.min(setpoints.n) {
                setpoints.ch[i].position_m = self.ch[i].x_m;
                setpoints.ch[i].velocity_mps = 0.0;
            }
            return Verdict::Finished {
                fault: self.latched,
            };
        }
        self.watchdogs(status, feedback, bus_fault);
        if self.mode == Mode::Running {
            for i in 0..self.n.min(setpoints.n) {
                if !setpoints.ch[i].position_m.is_finite() {
                    self.latch(Fault {
                        kind: FaultKind::PlantDiverged,
                        channel: Some(i as u8),
                        cycle,
                        detail: 0,
                    });
                    break;
                }
            }
        }
        if self.mode == Mode::Running && status.stop_requested {
            self.mode = Mode::Ramping { since: cycle };
            self.log(cycle, None, EventKind::RampStarted);
        }
        let ramping = matches!(self.mode, Mode::Ramping { .. });
        let mut parked = true;
        for i in 0..self.n.min(setpoints.n) {
            let target = if ramping {
                self.limits[i].neutral_m
            } else {
                setpoints.ch[i].position_m
            };
            let clipped = self.limit(i, target);
            let altered = clipped.is_some();
            if let (false, Some(k)) = (ramping, clipped) {
                self.ch[i].clipped.cycles[k as usize] += 1;
            }
            if !ramping && altered != self.ch[i].limiting {
                self.ch[i].limiting = altered;
                let kind = if altered {
                    EventKind::LimitEngaged
                } else {
                    EventKind::LimitReleased
                };
                self.log(cycle, Some(i as u8), kind);
            }
            let st = self.ch[i];
            setpoints.ch[i].position_m = st.x_m;
            setpoints.ch[i].velocity_mps = st.v_mps;
            let tol = self.cfg.neutral_tolerance_m;
            // Parked: within the tolerance of neutral and slower than tolerance per 0.1 s.
            parked &= abs(st.x_m - self.limits[i].neutral_m) <= tol && abs(st.v_mps) * 0.1 <= tol;
        }
        match self.mode {
            Mode::Running => Verdict::Run,
            Mode::Ramping { since } => {
                let timed_out = cycle - since >= self.cfg.ramp_timeout_cycles as u64;
                if parked || timed_out {
                    self.log(
                        cycle,
                        None,
                        if parked {
                            EventKind::NeutralReached
                        } else {
                            EventKind::RampTimeout
                        },
                    );
                    self.log(cycle, None, EventKind::Finished);
                    self.mode = Mode::Finished;
                    Verdict::Finished {
                        fault: self.latched,
                    }
                } else {
                    Verdict::RampingDown
                }
            }
            Mode::Finished => Verdict::Finished {
                fault: self.latched,
            },
        }
    }
    fn next_event(&mut self) -> Option<Event> {
        self.pop_event()
    }
    fn events_lost(&self) -> u64 {
        self.events_lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{CycleStatus, Feedback, Setpoints};

    const DT: f64 = 1e-3;
    fn lim() -> ChannelLimits {
        ChannelLimits {
            neutral_m: 0.0,
            stroke_m: 0.1,
            max_velocity_mps: 1.2,
            max_acceleration_mps2: 80.0,
            max_force_n: 20_000.0,
        }
    }
    fn sup(n: usize) -> SafetySupervisor {
        let l = [lim(); 4];
        SafetySupervisor::new(&l[..n], &[0.0; 4][..n], WatchdogConfig::default(), DT).unwrap()
    }
    fn fresh_fb(n: usize) -> Feedback {
        let mut fb = Feedback::new(n);
        for c in fb.ch[..n].iter_mut() {
            c.fresh = true;
        }
        fb
    }
    fn status(cycle: u64) -> CycleStatus {
        CycleStatus {
            cycle,
            ..Default::default()
        }
    }

    #[test]
    fn feasible_demand_passes_unchanged() {
        let mut s = sup(1);
        let fb = fresh_fb(1);
        let w = 2.0 * core::f64::consts::PI * 2.0;
        for k in 0..2000u64 {
            let t = k as f64 * DT;
            let mut sp = Setpoints::new(1);
            // 50 mm at 2 Hz: 0.63 m/s, 7.9 m/s², starting at rest at neutral.
            let x = 0.05 * (1.0 - (w * t).cos());
            sp.ch[0].position_m = x;
            assert_eq!(s.supervise(&status(k), &fb, &mut sp, None), Verdict::Run);
            assert_eq!(sp.ch[0].position_m, x, "cycle {k}");
        }
        assert!(
            s.pop_event().is_none(),
            "no limiter events for a feasible demand"
        );
    }

    #[test]
    fn limits_hold_for_any_demand() {
        let mut s = sup(1);
        let fb = fresh_fb(1);
        let l = lim();
        let (mut x0, mut v0) = (0.0f64, 0.0f64);
        let mut rng = 12345u64;
        let mut max_x = 0.0f64;
        for k in 0..20_000u64 {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Targets jump anywhere in ±0.3 m (three times the stroke) every 50 cycles.
            let r = ((rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.6;
            let mut sp = Setpoints::new(1);
            sp.ch[0].position_m = if k % 50 < 25 { r } else { -r };
            s.supervise(&status(k), &fb, &mut sp, None);
            let x = sp.ch[0].position_m;
            let v = (x - x0) / DT;
            assert!(x >= l.min_m() && x <= l.max_m(), "cycle {k}: x = {x}");
            assert!(
                v.abs() <= l.max_velocity_mps * (1.0 + 1e-9),
                "cycle {k}: v = {v}"
            );
            let a = (v - v0) / DT;
            assert!(
                a.abs() <= l.max_acceleration_mps2 * (1.0 + 1e-6),
                "cycle {k}: a = {a}"
            );
            assert!((sp.ch[0].velocity_mps - v).abs() < 1e-9);
            max_x = max_x.max(x.abs());
            x0 = x;
            v0 = v;
        }
        // The limiter used the stroke (it is not just stuck at neutral).
        assert!(max_x > 0.09, "{max_x}");
    }

    /// Clip counts: a demand parked beyond the stroke is a stroke clip every cycle; a sine
    /// within the stroke whose peak speed (1.5 m/s) exceeds the 1.2 m/s limit is a velocity
    /// clip where |cos ωt| > 0.8, i.e. 2·acos(0.8)/π = 41.0 % of the time, and the total is
    /// exactly the number of cycles whose output differs from the demand.
    #[test]
    fn limit_kinds_index_clip_counts_in_all_order() {
        for (i, k) in LimitKind::ALL.into_iter().enumerate() {
            assert_eq!(k as usize, i, "{}", k.as_str());
        }
    }

    #[test]
    fn clip_counts_by_limit() {
        let mut s = sup(2);
        let fb = fresh_fb(2);
        let n = 20_000u64;
        let w = 30.0;
        let mut altered = 0u64;
        for k in 0..n {
            let mut sp = Setpoints::new(2);
            sp.ch[0].position_m = 0.5;
            let demand = 0.05 * libm::sin(w * k as f64 * DT);
            sp.ch[1].position_m = demand;
            s.supervise(&status(k), &fb, &mut sp, None);
            altered += u64::from(sp.ch[1].position_m != demand);
        }
        let c0 = s.clip_counts(0);
        assert_eq!(c0.get(LimitKind::Stroke), n);
        assert_eq!(c0.total(), n);
        let c1 = s.clip_counts(1);
        assert_eq!(c1.get(LimitKind::Stroke), 0);
        let share = c1.get(LimitKind::Velocity) as f64 / n as f64;
        let expected = 2.0 * libm::acos(0.8) / core::f64::consts::PI;
        assert!((share - expected).abs() < 0.01, "{share} vs {expected}");
        assert!(
            c1.get(LimitKind::Acceleration) > 0,
            "catching up after the clips"
        );
        assert_eq!(c1.total(), altered);
    }

    #[test]
    fn step_beyond_stroke_settles_at_the_end_without_overshoot() {
        let mut s = sup(1);
        let fb = fresh_fb(1);
        let mut last = 0.0;
        for k in 0..300u64 {
            let mut sp = Setpoints::new(1);
            sp.ch[0].position_m = 0.5;
            s.supervise(&status(k), &fb, &mut sp, None);
            assert!(sp.ch[0].position_m >= last - 1e-15, "monotone");
            last = sp.ch[0].position_m;
        }
        assert!((last - 0.1).abs() < 1e-3, "{last}");
        let mut kinds = 0;
        while let Some(e) = s.pop_event() {
            assert_eq!(e.kind, EventKind::LimitEngaged);
            assert_eq!(e.cycle, 0);
            kinds += 1;
        }
        assert_eq!(kinds, 1);
    }

    fn run_to_neutral(s: &mut SafetySupervisor, from: u64, estop_at: u64) -> (u64, Option<Fault>) {
        let fb = fresh_fb(1);
        for k in from..from + 10_000 {
            let mut sp = Setpoints::new(1);
            sp.ch[0].position_m = 0.08;
            let mut st = status(k);
            st.estop = k == estop_at;
            if let Verdict::Finished { fault } = s.supervise(&st, &fb, &mut sp, None) {
                return (k, fault);
            }
        }
        panic!("never finished")
    }

    #[test]
    fn estop_latches_at_once_and_ramps_to_neutral_within_limits() {
        let mut s = sup(1);
        let (end, fault) = run_to_neutral(&mut s, 0, 400);
        let f = fault.unwrap();
        assert_eq!((f.kind, f.cycle), (FaultKind::OperatorEStop, 400));
        // From 80 mm at rest: accelerate to 1.2 m/s (15 cycles, 9.6 mm), cruise 62 mm
        // (52 cycles), brake (15 cycles): 82 cycles to neutral, the fastest the limits
        // allow; parked within the 0.5 mm tolerance one cycle earlier.
        let took = end - 400;
        assert!((81..=90).contains(&took), "took {took} cycles");
        assert!(s.output_m(0).abs() <= 0.0005);
        let mut log = [None; 8];
        let mut i = 0;
        while let Some(e) = s.pop_event() {
            if !matches!(e.kind, EventKind::LimitEngaged | EventKind::LimitReleased) {
                log[i] = Some((e.cycle, e.kind));
                i += 1;
            }
        }
        assert_eq!(log[0], Some((400, EventKind::Fault(f))));
        assert_eq!(log[1], Some((400, EventKind::RampStarted)));
        assert_eq!(log[2], Some((end, EventKind::NeutralReached)));
        assert_eq!(log[3], Some((end, EventKind::Finished)));
        // Finished stays finished and keeps the output parked.
        let mut sp = Setpoints::new(1);
        sp.ch[0].position_m = 0.09;
        assert!(matches!(
            s.supervise(&status(end + 1), &fresh_fb(1), &mut sp, None),
            Verdict::Finished { .. }
        ));
        assert_eq!(sp.ch[0].position_m, s.output_m(0));
    }

    #[test]
    fn normal_stop_ends_without_fault() {
        let mut s = sup(1);
        let fb = fresh_fb(1);
        let mut k = 0;
        let verdict = loop {
            let mut sp = Setpoints::new(1);
            sp.ch[0].position_m = 0.02;
            let mut st = status(k);
            st.stop_requested = k >= 100;
            let v = s.supervise(&st, &fb, &mut sp, None);
            if matches!(v, Verdict::Finished { .. }) || k > 1000 {
                break v;
            }
            k += 1;
        };
        assert_eq!(verdict, Verdict::Finished { fault: None });
    }

    #[test]
    fn stale_feedback_trips_after_the_threshold() {
        let mut s = sup(2);
        let mut fb = fresh_fb(2);
        let mut tripped = None;
        for k in 0..200u64 {
            fb.ch[1].fresh = k < 100;
            let mut sp = Setpoints::new(2);
            s.supervise(&status(k), &fb, &mut sp, None);
            if tripped.is_none() {
                tripped = s.fault();
            }
        }
        let f = tripped.unwrap();
        // Last fresh in cycle 99; stale in 100..=105 is 6 cycles > 5.
        assert_eq!(
            (f.kind, f.channel, f.cycle),
            (FaultKind::StaleFeedback, Some(1), 105)
        );
    }

    #[test]
    fn missing_feedback_at_start_trips_after_grace() {
        let mut s = sup(1);
        let fb = Feedback::new(1);
        for k in 0..100u64 {
            let mut sp = Setpoints::new(1);
            s.supervise(&status(k), &fb, &mut sp, None);
        }
        let f = s.fault().unwrap();
        assert_eq!((f.kind, f.cycle), (FaultKind::StaleFeedback, 50));
    }

    #[test]
    fn overrun_bursts_trip_isolated_overruns_do_not() {
        let run = |every: u64| {
            let mut s = sup(1);
            let fb = fresh_fb(1);
            let mut overruns = 0;
            for k in 0..1000u64 {
                if k > 0 && k % every == 0 {
                    overruns += 1;
                }
                let mut st = status(k);
                st.overruns = overruns;
                let mut sp = Setpoints::new(1);
                s.supervise(&st, &fb, &mut sp, None);
                if let Some(f) = s.fault() {
                    return Some(f);
                }
            }
            None
        };
        // One overrun every 30 cycles: 5 within 120 cycles > window 100: no trip.
        assert_eq!(run(30), None);
        // Every 20 cycles: the 5th overrun (cycle 100) is 80 cycles after the 1st: trip.
        let f = run(20).unwrap();
        assert_eq!((f.kind, f.cycle), (FaultKind::OverrunBurst, 100));
    }

    #[test]
    fn force_limit_bus_faults_and_nan_demands_latch() {
        let mut s = sup(1);
        let mut fb = fresh_fb(1);
        fb.ch[0].force_n = -25_000.0;
        let mut sp = Setpoints::new(1);
        s.supervise(&status(7), &fb, &mut sp, None);
        let f = s.fault().unwrap();
        assert_eq!(
            (f.kind, f.channel, f.detail),
            (FaultKind::LimitViolation, Some(0), 25_000)
        );

        let l = [lim()];
        let mut s = SafetySupervisor::new(&l, &[0.05], WatchdogConfig::default(), DT).unwrap();
        let bus = Fault {
            kind: FaultKind::BusOff,
            channel: None,
            cycle: 3,
            detail: 0,
        };
        let mut sp = Setpoints::new(1);
        assert_eq!(
            s.supervise(&status(3), &fresh_fb(1), &mut sp, Some(bus)),
            Verdict::RampingDown
        );
        assert_eq!(s.fault(), Some(bus));
        // A later fault is logged but does not replace the first.
        let later = Fault {
            kind: FaultKind::HeartbeatTimeout,
            cycle: 4,
            ..bus
        };
        s.supervise(&status(4), &fresh_fb(1), &mut sp, Some(later));
        assert_eq!(s.fault(), Some(bus));

        let mut s = sup(1);
        let mut sp = Setpoints::new(1);
        sp.ch[0].position_m = f64::NAN;
        s.supervise(&status(0), &fresh_fb(1), &mut sp, None);
        assert_eq!(s.fault().unwrap().kind, FaultKind::PlantDiverged);
        assert!(sp.ch[0].position_m.is_finite());
    }

    #[test]
    fn bad_configuration_is_refused() {
        let mut l = lim();
        l.stroke_m = f64::NAN;
        assert_eq!(
            SafetySupervisor::new(&[l], &[0.0], WatchdogConfig::default(), DT).unwrap_err(),
            ConfigError::BadLimits(0)
        );
        assert!(SafetySupervisor::new(&[lim()], &[0.0], WatchdogConfig::default(), 0.0).is_err());
        assert!(
            SafetySupervisor::new(&[lim(); 17], &[0.0; 17], WatchdogConfig::default(), DT).is_err()
        );
    }
}
