//! The vehicle plant: the linear modal car integrated exactly per mode, with the nonlinear
//! elements (tires, damper tables, bump/rebound stops, forces fed back from a rig specimen)
//! entering as modal forces at their attachment rows.
//!
//! ## Coupling at 1 ms
//! The element forces of a step are evaluated once, from the state predicted at the
//! middle of the step (`q + h/2·q̇` for positions, `q̇` for velocities, the road at the
//! mid-step travel), and held over the step while the modes advance exactly. For a spring
//! acting on a mode this makes the one-step map area-preserving (determinant exactly 1,
//! like Störmer–Verlet; a plain "force from the start of the step" hold has determinant
//! `1 + (ω_k h)²/2` and pumps energy in). Stability holds while `ω_k h < 2` for the element
//! stiffness seen by a mode: 318 Hz at 1 ms. Stiffer element dynamics (the tire belts) are
//! sub-stepped inside the tire models.
//!
//! Dampers are the exception: their force is taken at the stroke rate it produces, the mean
//! rate over the step of the exact modal response to the held forces including the damper's
//! own, `F = T(v̄_free − c·F)` with `c` the step's stroke-rate compliance
//! ([`ModalStepper::mean_rate_compliance`]), solved exactly on the piecewise-linear table.
//! The work the damper does over the step is then `−F·v̄·h ≤ 0` for any passive table,
//! so a damper can only take energy out whatever its rate and the modes it acts on. A force
//! from the start-of-step rate is unstable where `c_d·sin(ωh)/(ω·m) > 1 + cos(ωh)` for a
//! mode of effective mass `m` at the damper (e.g. a 1 kg piston rod on its top mount at 250 Hz
//! with a 3 kN·s/m damper: the thesis-scale car blew up within 20 cycles), and for any
//! damping where `sin(ωh) < 0` (500–1000 Hz at 1 ms) beyond the modal damping's margin.
//!
//! ## Sub-stepping
//! [`PlantConfig::substeps`] plant steps of `DT_S / substeps` run inside each 1 ms cycle
//! (the seed's step-size study, Appendix A.4: 1, 0.5, 0.25 ms). Every element is evaluated
//! per sub-step as above; the wheel outputs of a cycle are their means over its sub-steps
//! (as the belts' own sub-steps are averaged), the setpoints follow the cycle's end state.
//! The work per cycle is `substeps` times one step's, fixed at configure time.
//!
//! ## Speed held as on a proving ground
//! The car's longitudinal motion is prescribed: its centre of mass follows the speed
//! profile. The held coordinate is the longitudinal displacement of the centre of mass,
//! `c = g·q` over the rigid modes: with `α` the rigid modal coordinates of a unit
//! translation of the whole car in x (least squares on every attachment row, exact for a
//! free car), `α_j = e_xᵀ M r_j` and the car's mass is `|α|²`, so `c = α·q / |α|²`. It is
//! held at its start-up value by a traction force `F_t` shared equally by the driven hubs,
//! the drive (or brake) torque `F_t·R` reacted through the drive shafts. Each step `F_t` is
//! the force that, with every other held force of the step, leaves `ċ_{k+1} = −ω_d c_{k+1}`
//! exactly (the modal step is exact, so `c` and `ċ` at the step's end are linear in `F_t`):
//! it cancels the tires' rolling resistance and obstacle forces within the step they act
//! (the momentum balance `F_t = −Σ F_x`), with no integrator wind-up and no step-to-step
//! alternation (a position deadbeat `c_{k+1} = 0` would flip `ċ`'s sign every step).
//! Internal forces (dampers, stops) do no work on rigid motions and do not enter; neither
//! does the body's pitch, which moves the hubs in x (they sit below the centre of mass) but
//! not the centre of mass: holding the hubs' x instead answered every pitching motion with
//! traction (−5.5 to +8.8 kN at a 90 mm curb on the point tire, which has no F_x). The
//! flexible modes (suspension compliance, wheel recession) stay free. The inertial load of
//! a speed *change* on the body is not applied (straight-line runs at constant speed are the
//! design case; a profile's acceleration moves the reference frame).
//!
//! ## Residual flexibility
//! A mode far above the loop's Nyquist rate cannot respond dynamically to forces sampled at
//! 1 kHz: integrated under a force held for 1 ms it gives its static deflection plus aliased
//! ringing, at the cost of two multiply-adds per row per step. Modes at or above
//! [`PlantConfig::dynamic_below_hz`] (default the model's, [`DEFAULT_DYNAMIC_BELOW_HZ`]) are
//! therefore not integrated (mode acceleration / static correction): the rows move by the
//! integrated modes plus `G·F`, with `G = Σ_high φ φᵀ / ω²` the residual flexibility of the
//! others on the plant's rows (`rows × rows`, configure time) and `F` every force the last
//! step held at the rows (tires, stops, dampers, traction; deviations from the preloads).
//! `G` is a sum over elastic modes only, so it exists for a free-floating car too (its
//! static flexibility does not; the rigid modes are always integrated). Taking `F` from
//! the last step makes the coupling explicit: an element of stiffness `k` seeing residual
//! flexibility `g` converges by the factor `k·g` per step; configure time refuses a cutoff
//! that leaves `k·g ≥ 0.5` at a tire (vertical stiffness) or a stop (first stiffness), where
//! the lag would become the dynamics. Velocities are the integrated modes' (the residual
//! response is static). The log carries the integrated coordinates and `F`
//! ([`Plant::row_forces`]); stress recovery rebuilds the other modes' quasi-static
//! coordinates `q_r = φ_rᵀ F / ω_r²` from them (`log::ParsedLog::system_modal_rows`), the
//! same deflection the plant added, so stresses lose nothing.
//!
//! ## State
//! Modal coordinates are deviations from static equilibrium; the element forces passed to
//! the modes are deviations from their static preloads. At start the plant solves the
//! static equilibrium on the road under the wheels (linearized tires) so that a road which
//! does not start at z = 0 under every wheel still starts at rest.
//!
//! Configure time allocates everything; [`Plant::step`] only borrows.

use alloc::vec;
use alloc::vec::Vec;

use crate::contact::envelope::TandemCam;
use crate::io::{ChannelRole, Feedback, MAX_CHANNELS, Setpoints};
use crate::modal::ModalStepper;
use crate::model::{Direction, Model, ModelError, StopKind};
use crate::road::RoadGrid;
use crate::tire::{RimMotion, Tire, TireKind, TireOutput, TreadRoad};

/// The fixed loop period (s): one cycle, [`PlantConfig::substeps`] plant steps.
pub const DT_S: f64 = 1e-3;
/// The default residual-flexibility cutoff (Hz): half the loop rate. A mode above the
/// loop's Nyquist rate cannot respond dynamically to forces sampled at 1 kHz; integrated, it
/// gives its static deflection plus aliased ringing.
pub const DEFAULT_DYNAMIC_BELOW_HZ: f64 = 0.5 / DT_S;
/// Most plant sub-steps per cycle.
pub const MAX_SUBSTEPS: usize = 16;
/// Bandwidth of the speed hold's return to the prescribed position (rad/s); it only acts
/// on a position error, and the exact per-step cancellation leaves none but round-off.
const DRIVER_OMEGA_RAD_S: f64 = 10.0;

/// Which wheels carry the traction force of the speed hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DrivenAxle {
    /// Front-wheel drive (a C-segment car's usual layout; the default).
    #[default]
    Front,
    Rear,
    All,
}

impl DrivenAxle {
    pub fn as_str(&self) -> &'static str {
        match self {
            DrivenAxle::Front => "front",
            DrivenAxle::Rear => "rear",
            DrivenAxle::All => "all",
        }
    }
}
/// Most wheels a model may have.
pub const MAX_WHEELS: usize = 8;
/// Most points of a speed profile.
pub const MAX_SPEED_POINTS: usize = 64;

/// Vehicle speed over time: piecewise linear in `(t_s, v_mps)`, constant beyond the ends.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedProfile {
    points: heapless::Vec<(f64, f64), MAX_SPEED_POINTS>,
}

impl SpeedProfile {
    pub fn constant(speed_mps: f64) -> Self {
        let mut points = heapless::Vec::new();
        let _ = points.push((0.0, speed_mps));
        Self { points }
    }

    /// From points with strictly ascending times; `None` if empty, too many, unsorted or
    /// not finite.
    pub fn from_points(p: &[(f64, f64)]) -> Option<Self> {
        if p.is_empty() || p.len() > MAX_SPEED_POINTS {
            return None;
        }
        if p.iter().any(|(t, v)| !t.is_finite() || !v.is_finite())
            || p.windows(2).any(|w| !(w[1].0 > w[0].0))
        {
            return None;
        }
        let mut points = heapless::Vec::new();
        for &x in p {
            let _ = points.push(x);
        }
        Some(Self { points })
    }

    #[inline]
    pub fn at(&self, t_s: f64) -> f64 {
        let p = &self.points;
        if t_s <= p[0].0 {
            return p[0].1;
        }
        for w in p.windows(2) {
            if t_s <= w[1].0 {
                let f = (t_s - w[0].0) / (w[1].0 - w[0].0);
                return w[0].1 + f * (w[1].1 - w[0].1);
            }
        }
        p[p.len() - 1].1
    }

    /// Distance (m) covered from t = 0 to `t_s` at this speed: the exact integral of the
    /// piecewise-linear profile (constant beyond its ends). The plant advances by the
    /// mid-step speed each period, which is this integral up to the steps straddling a
    /// corner of the profile (below speed change × period per corner).
    pub fn distance_m(&self, t_s: f64) -> f64 {
        let p = &self.points;
        let mut d = 0.0;
        // Before the first point: its speed, from t = 0.
        let t_first = p[0].0.clamp(0.0, t_s.max(0.0));
        d += p[0].1 * t_first;
        for w in p.windows(2) {
            let (a, b) = (w[0].0.max(0.0), w[1].0.min(t_s));
            if b > a {
                d += 0.5 * (self.at(a) + self.at(b)) * (b - a);
            }
        }
        let t_last = p[p.len() - 1].0.max(0.0);
        if t_s > t_last {
            d += p[p.len() - 1].1 * (t_s - t_last);
        }
        d
    }
}

/// How the plant is run.
#[derive(Clone, Debug)]
pub struct PlantConfig {
    pub tire: TireKind,
    pub speed: SpeedProfile,
    /// Road coordinate of the vehicle reference point at t = 0 (m).
    pub start_u_m: f64,
    /// Lateral position of the vehicle centre line on the road (m).
    pub lateral_offset_m: f64,
    /// Actuator channels and what they do.
    pub channels: heapless::Vec<ChannelRole, MAX_CHANNELS>,
    /// Plant steps per 1 ms cycle (1..=[`MAX_SUBSTEPS`]).
    pub substeps: usize,
    /// Wheels that carry the speed hold's traction force.
    pub driven: DrivenAxle,
    /// The residual-flexibility cutoff (Hz): modes at or above it are represented by their
    /// static response (module docs). `None`: the model's [`Model::dynamic_below_hz`];
    /// `Some(f64::INFINITY)`: every mode integrated (the exact reference).
    pub dynamic_below_hz: Option<f64>,
    /// The car stands on a rig's wheel pans instead of rolling on the road: each tire
    /// meets a flat pan at the height [`Plant::set_pans`] gives (the road is then a flat
    /// reference at z = 0 and the speed should be 0). A flat pan under a tire is the flat
    /// road shifted by the pan height, so the tire sees the rim's height above its pan.
    pub on_pans: bool,
}

impl PlantConfig {
    /// One plant step per cycle, front-wheel drive, no channels, from u = 0 on the centre line.
    pub fn new(tire: TireKind, speed: SpeedProfile) -> Self {
        Self {
            tire,
            speed,
            start_u_m: 0.0,
            lateral_offset_m: 0.0,
            channels: heapless::Vec::new(),
            substeps: 1,
            driven: DrivenAxle::Front,
            dynamic_below_hz: None,
            on_pans: false,
        }
    }
}

/// The speed hold (see the module docs): the centre of mass's longitudinal coordinate and
/// the response of its end-of-step value and rate to a unit traction force.
#[derive(Clone, Debug)]
struct Driver {
    /// Rigid modes in the car's longitudinal translation, and `g_j = α_j / |α|²`.
    rigid: Vec<(usize, f64)>,
    /// Generalized force of a unit traction force: the mean of the driven hubs' x rows.
    gd: Vec<f64>,
    /// Those rows (each carries `force_n / len` at the attachments, for the residual
    /// flexibility).
    rows: Vec<usize>,
    beta1: f64,
    beta2: f64,
    force_n: f64,
    /// The coordinate at the start-up equilibrium: the path is held from there (on a road
    /// that does not start level the equilibrium pitches the car, which moves the hubs in
    /// x; pulling them back to 0 took an 82 kN impulse in the first cycle).
    c_ref: f64,
}

#[derive(Clone, Debug)]
struct WheelEl {
    tire: Tire,
    cam: TandemCam,
    row_z: usize,
    row_x: usize,
    x_m: f64,
    y_m: f64,
    width_m: f64,
    lines: usize,
    static_load_n: f64,
    out: TireOutput,
    /// Sums of the outputs over the cycle's sub-steps.
    acc: TireOutput,
    pan_m: f64,
    /// Road coordinate of the wheel centre with its longitudinal deviation (m).
    u_m: f64,
    driven: bool,
    /// On a rig ([`PlantConfig::on_pans`]): the pan under this tire, its height (m) and
    /// rate (m/s) as last measured, and the plant time of that measurement (s).
    pan_in: (f64, f64, f64),
    /// Vertical velocity of the wheel centre at the end of the last cycle (m/s), and the
    /// cycle's mean vertical acceleration (m/s²): the spindle accelerometer.
    vz_end_mps: f64,
    az_mps2: f64,
}

/// A body accelerometer: its row, the row velocity at the end of the last cycle and the
/// cycle's mean acceleration (as the spindle accelerometers).
#[derive(Clone, Copy, Debug)]
struct AccelEl {
    row: usize,
    v_end: f64,
    a: f64,
}

#[derive(Clone, Debug)]
struct TwoPoint {
    rows_a: [usize; 3],
    rows_b: [usize; 3],
    axis: [f64; 3],
}

impl TwoPoint {
    /// Stroke (extension positive) and its rate from row displacements and velocities.
    #[inline]
    fn stroke(&self, y: &[f64], yd: &[f64]) -> (f64, f64) {
        let mut s = 0.0;
        let mut sd = 0.0;
        for k in 0..3 {
            s += self.axis[k] * (y[self.rows_a[k]] - y[self.rows_b[k]]);
            sd += self.axis[k] * (yd[self.rows_a[k]] - yd[self.rows_b[k]]);
        }
        (s, sd)
    }
    /// Adds a force `f` (positive pushing the ends apart) to the row forces.
    #[inline]
    fn apply(&self, f: f64, row_f: &mut [f64]) {
        for k in 0..3 {
            row_f[self.rows_a[k]] += f * self.axis[k];
            row_f[self.rows_b[k]] -= f * self.axis[k];
        }
    }
}

#[derive(Clone, Debug)]
struct DamperEl {
    geo: TwoPoint,
    /// The stroke in modal coordinates (`stroke = g·q`), `n` entries.
    g: Vec<f64>,
    /// Stroke-rate compliance over one step (m/s per N), see [`ModalStepper::mean_rate_compliance`].
    compliance: f64,
    v: Vec<f64>,
    f: Vec<f64>,
    force_n: f64,
    stroke_m: f64,
    stroke_rate_mps: f64,
}

#[derive(Clone, Debug)]
struct StopEl {
    geo: TwoPoint,
    kind: StopKind,
    gap_m: f64,
    k1: f64,
    k2: f64,
    force_n: f64,
}

/// Why a plant cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("plant: {0}")]
    Config(alloc::string::String),
}

/// The running vehicle.
#[derive(Clone, Debug)]
pub struct Plant {
    n: usize,
    stepper: ModalStepper,
    q: Vec<f64>,
    qd: Vec<f64>,
    f: Vec<f64>,
    n_rows: usize,
    rows: Vec<f64>,
    /// Indices of rows with a nonzero entry (an all-zero row, e.g. a direction a reduced
    /// model does not excite, costs nothing per step).
    live_rows: Vec<usize>,
    /// The other rows.
    dead_rows: Vec<usize>,
    /// The live rows again, mode-major (`rows_t[j·L + k]` = row `live_rows[k]`, mode `j`):
    /// `rows·q` becomes a sum of columns scaled by `q_j`, which vectorizes across the rows
    /// and adds in the same order as a row's dot product, so the bits are the same.
    rows_t: Vec<f64>,
    /// Scratch of `rows·q` and `rows·q̇` over the live rows.
    acc_y: Vec<f64>,
    acc_yd: Vec<f64>,
    y: Vec<f64>,
    yd: Vec<f64>,
    row_f: Vec<f64>,
    wheels: Vec<WheelEl>,
    dampers: Vec<DamperEl>,
    stops: Vec<StopEl>,
    /// The model's body accelerometers, in [`Model::accelerometers`] order.
    accels: Vec<AccelEl>,
    channels: heapless::Vec<ChannelRole, MAX_CHANNELS>,
    speed: SpeedProfile,
    lateral_offset_m: f64,
    t_s: f64,
    s_m: f64,
    speed_mps: f64,
    speed_override: Option<f64>,
    cycle: u64,
    substeps: usize,
    /// Plant step (s): `DT_S / substeps`.
    h_s: f64,
    driver: Option<Driver>,
    /// Mean traction force of the last cycle (N, forward).
    traction_n: f64,
    /// Model indices of the integrated modes, ascending; `q[k]` is mode `dynamic[k]`.
    dynamic: Vec<usize>,
    /// The cutoff in use (Hz; infinite: every mode integrated).
    dynamic_below_hz: f64,
    /// Residual flexibility of the modes not integrated, `n_rows × n_rows` row-major
    /// (`G = Σ_high φ φᵀ / ω²` on the plant's rows); empty when every mode is integrated.
    g_res: Vec<f64>,
    /// One (attachment, direction) per row, naming its mode-shape row for the log.
    row_keys: Vec<(usize, Direction)>,
    /// Every force the last step held at the rows (elements, dampers, traction; deviations
    /// from the static preloads), and the static deflection `G·F` it leaves at them.
    res_f: Vec<f64>,
    y_res: Vec<f64>,
    /// The car stands on wheel pans ([`PlantConfig::on_pans`]).
    on_pans: bool,
}

impl Plant {
    /// Configure time: lays out the attachment rows used by elements, tabulates the cams,
    /// builds the tires in their static state, and solves the start-up equilibrium.
    pub fn new(model: &Model, cfg: &PlantConfig, road: &RoadGrid) -> Result<Self, PlantError> {
        model.validate()?;
        if !(1..=MAX_SUBSTEPS).contains(&cfg.substeps) {
            return Err(PlantError::Config(alloc::format!(
                "substeps {}: expected 1 to {MAX_SUBSTEPS} plant steps per cycle",
                cfg.substeps
            )));
        }
        let h_s = DT_S / cfg.substeps as f64;
        let cutoff_hz = cfg.dynamic_below_hz.unwrap_or(model.dynamic_below_hz);
        if !(cutoff_hz > 0.0) {
            return Err(PlantError::Config(alloc::format!(
                "dynamic_below_hz {cutoff_hz}: > 0 Hz expected (inf: every mode integrated)"
            )));
        }
        // Rigid modes (0 Hz) are always below a positive cutoff: the residual set is
        // elastic, so its flexibility Σ φφᵀ/ω² exists also for a free-floating car.
        let dynamic: Vec<usize> = (0..model.n_modes())
            .filter(|&j| model.modes[j].frequency_hz < cutoff_hz)
            .collect();
        if dynamic.is_empty() {
            return Err(PlantError::Config(alloc::format!(
                "dynamic_below_hz {cutoff_hz}: no mode of the model lies below it (lowest {} Hz)",
                model.modes[0].frequency_hz
            )));
        }
        // Rows are laid out over every mode first (rows are shared only if equal on all of
        // them), then split into the integrated columns and the residual flexibility.
        let n = model.n_modes();
        if model.wheels.len() > MAX_WHEELS {
            return Err(PlantError::Config(alloc::format!(
                "{} wheels, at most {MAX_WHEELS}",
                model.wheels.len()
            )));
        }
        let mut keys: Vec<(usize, Direction)> = Vec::new();
        let mut rows: Vec<f64> = Vec::new();
        // Row index per (attachment, direction); points that share a mode-shape row (the
        // same physical point listed twice, e.g. wheel centre and damper end) share one
        // row, so each distinct row costs its dot products once per step.
        let mut idx_of: Vec<usize> = Vec::new();
        let mut row_of = |att: usize, dir: Direction, rows: &mut Vec<f64>| -> usize {
            if let Some(i) = keys.iter().position(|&k| k == (att, dir)) {
                return idx_of[i];
            }
            // Validation guarantees the row exists.
            let r = model.attachments[att].row(dir, n).unwrap_or(&[]);
            let mut full = r.to_vec();
            full.resize(n, 0.0);
            let existing =
                (0..rows.len() / n.max(1)).find(|&k| rows[k * n..(k + 1) * n] == full[..]);
            let idx = match existing {
                Some(k) => k,
                None => {
                    rows.extend_from_slice(&full);
                    rows.len() / n - 1
                }
            };
            keys.push((att, dir));
            idx_of.push(idx);
            idx
        };
        let mut wheels = Vec::new();
        let x_mean =
            model.wheels.iter().map(|w| w.x_m).sum::<f64>() / model.wheels.len().max(1) as f64;
        for w in &model.wheels {
            let row_z = row_of(w.centre, Direction::Z, &mut rows);
            let row_x = row_of(w.centre, Direction::X, &mut rows);
            let cam = TandemCam::new(w.tire.cam, crate::tire::ring::CAM_DX_M)
                .map_err(|e| PlantError::Config(alloc::format!("wheel {}: {e}", w.name)))?;
            wheels.push(WheelEl {
                tire: Tire::new(cfg.tire, &w.tire, w.static_load_n),
                cam,
                row_z,
                row_x,
                x_m: w.x_m,
                y_m: w.y_m,
                width_m: w.tire.width_m,
                lines: w.tire.tread_lines,
                static_load_n: w.static_load_n,
                out: TireOutput::default(),
                acc: TireOutput::default(),
                pan_m: 0.0,
                pan_in: (0.0, 0.0, 0.0),
                vz_end_mps: 0.0,
                az_mps2: 0.0,
                u_m: 0.0,
                driven: match cfg.driven {
                    DrivenAxle::Front => w.x_m > x_mean,
                    DrivenAxle::Rear => w.x_m < x_mean,
                    DrivenAxle::All => true,
                },
            });
        }
        let xyz = [Direction::X, Direction::Y, Direction::Z];
        let mut two_point = |a: usize, b: usize, axis: [f64; 3], rows: &mut Vec<f64>| TwoPoint {
            rows_a: xyz.map(|d| row_of(a, d, rows)),
            rows_b: xyz.map(|d| row_of(b, d, rows)),
            axis,
        };
        let mut dampers = Vec::new();
        for d in &model.dampers {
            dampers.push(DamperEl {
                geo: two_point(d.a, d.b, d.axis, &mut rows),
                g: Vec::new(),
                compliance: 0.0,
                v: d.velocity_mps.clone(),
                f: d.force_n.clone(),
                force_n: 0.0,
                stroke_m: 0.0,
                stroke_rate_mps: 0.0,
            });
        }
        let mut stops = Vec::new();
        for s in &model.stops {
            stops.push(StopEl {
                geo: two_point(s.a, s.b, s.axis, &mut rows),
                kind: s.kind,
                gap_m: s.gap_m,
                k1: s.stiffness_npm,
                k2: s.stiffness2_npm2,
                force_n: 0.0,
            });
        }
        // Accelerometer rows last: they carry no force, so the other rows' residual
        // deflection and every element are as without them.
        let accels: Vec<AccelEl> = model
            .accelerometers()
            .map(|(att, _, dir)| AccelEl {
                row: row_of(att, dir, &mut rows),
                v_end: 0.0,
                a: 0.0,
            })
            .collect();
        for (c, role) in cfg.channels.iter().enumerate() {
            let ok = match *role {
                ChannelRole::WheelPan { wheel } => wheel < wheels.len(),
                ChannelRole::DamperStroke { damper, .. } => damper < dampers.len(),
            };
            if !ok {
                return Err(PlantError::Config(alloc::format!(
                    "channel {c}: {role:?} refers to a missing element"
                )));
            }
        }
        let n_rows = rows.len() / n.max(1);
        let mut row_keys = vec![(0, Direction::X); n_rows];
        for (k, &i) in keys.iter().zip(&idx_of) {
            row_keys[i] = *k;
        }
        let rows_full = rows;
        let omega2 = |j: usize| (2.0 * core::f64::consts::PI * model.modes[j].frequency_hz).powi(2);
        let mut g_res = Vec::new();
        if dynamic.len() < n {
            g_res = vec![0.0; n_rows * n_rows];
            let mut is_dyn = vec![false; n];
            for &j in &dynamic {
                is_dyn[j] = true;
            }
            for j in (0..n).filter(|&j| !is_dyn[j]) {
                let inv_w2 = 1.0 / omega2(j);
                for r in 0..n_rows {
                    let a = rows_full[r * n + j] * inv_w2;
                    if a != 0.0 {
                        for c in 0..n_rows {
                            g_res[r * n_rows + c] += a * rows_full[c * n + j];
                        }
                    }
                }
            }
        }
        // The integrated columns, each row contiguous in mode order (the loop streams them).
        let n = dynamic.len();
        let mut rows = Vec::with_capacity(n_rows * n);
        for r in 0..n_rows {
            rows.extend(dynamic.iter().map(|&j| rows_full[r * model.n_modes() + j]));
        }
        let live_rows: Vec<usize> = (0..n_rows)
            .filter(|&r| rows[r * n..(r + 1) * n].iter().any(|x| *x != 0.0))
            .collect();
        let dead_rows: Vec<usize> = (0..n_rows).filter(|r| !live_rows.contains(r)).collect();
        let mut rows_t = Vec::with_capacity(live_rows.len() * n);
        for j in 0..n {
            rows_t.extend(live_rows.iter().map(|&r| rows[r * n + j]));
        }
        let stepper = ModalStepper::new(
            dynamic.iter().map(|&j| {
                let m = &model.modes[j];
                (
                    2.0 * core::f64::consts::PI * m.frequency_hz,
                    m.damping_ratio,
                )
            }),
            h_s,
        );
        for d in dampers.iter_mut() {
            let mut g = vec![0.0; n];
            for k in 0..3 {
                let (ra, rb) = (d.geo.rows_a[k], d.geo.rows_b[k]);
                for (j, gj) in g.iter_mut().enumerate() {
                    *gj += d.geo.axis[k] * (rows[ra * n + j] - rows[rb * n + j]);
                }
            }
            d.compliance = stepper.mean_rate_compliance(&g);
            d.g = g;
        }
        let driver = Self::driver(model, &dynamic, &wheels, &rows, n, &stepper);
        let mut p = Self {
            n,
            stepper,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            f: vec![0.0; n],
            n_rows,
            rows,
            acc_y: vec![0.0; live_rows.len()],
            acc_yd: vec![0.0; live_rows.len()],
            live_rows,
            dead_rows,
            rows_t,
            y: vec![0.0; n_rows],
            yd: vec![0.0; n_rows],
            row_f: vec![0.0; n_rows],
            wheels,
            dampers,
            stops,
            accels,
            channels: cfg.channels.clone(),
            speed: cfg.speed.clone(),
            lateral_offset_m: cfg.lateral_offset_m,
            t_s: 0.0,
            s_m: cfg.start_u_m,
            speed_mps: cfg.speed.at(0.0),
            speed_override: None,
            cycle: 0,
            substeps: cfg.substeps,
            h_s,
            driver,
            traction_n: 0.0,
            dynamic,
            dynamic_below_hz: cutoff_hz,
            g_res,
            row_keys,
            res_f: vec![0.0; n_rows],
            y_res: vec![0.0; n_rows],
            on_pans: cfg.on_pans,
        };
        p.check_residual_coupling(model)?;
        for w in p.wheels.iter_mut() {
            w.tire.prepare_road(road, p.lateral_offset_m + w.y_m);
        }
        p.solve_static_equilibrium(model, &rows_full, road);
        if let Some(d) = p.driver.as_mut() {
            d.c_ref = d.rigid.iter().map(|&(j, g)| g * p.q[j]).sum();
        }
        Ok(p)
    }

    /// The speed hold's coordinate and response, or `None` when the car has no free
    /// longitudinal translation (a model held in x, or one without x rows).
    fn driver(
        model: &Model,
        dynamic: &[usize],
        wheels: &[WheelEl],
        rows: &[f64],
        n: usize,
        stepper: &ModalStepper,
    ) -> Option<Driver> {
        let driven: Vec<&WheelEl> = wheels.iter().filter(|w| w.driven).collect();
        if driven.is_empty() {
            return None;
        }
        let mut gd = vec![0.0; n];
        for w in &driven {
            for (j, g) in gd.iter_mut().enumerate() {
                *g += rows[w.row_x * n + j] / driven.len() as f64;
            }
        }
        // Rigid modes as plant indices (`k`) and as model indices (`dynamic[k]`).
        let rigid_modes: Vec<usize> = (0..n)
            .filter(|&k| {
                let w = 2.0 * core::f64::consts::PI * model.modes[dynamic[k]].frequency_hz;
                w * w < 1e-6
            })
            .collect();
        let rigid_model: Vec<usize> = rigid_modes.iter().map(|&k| dynamic[k]).collect();
        let alpha = unit_translation_x(model, &rigid_model)?;
        let mass_kg: f64 = alpha.iter().map(|a| a * a).sum();
        let scale = alpha.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let rigid: Vec<(usize, f64)> = rigid_modes
            .iter()
            .zip(&alpha)
            .filter(|&(_, a)| a.abs() > 1e-9 * scale)
            .map(|(&j, &a)| (j, a / mass_kg))
            .collect();
        let (mut beta1, mut beta2) = (0.0, 0.0);
        for &(j, g) in &rigid {
            let c = stepper.coefficients(j);
            beta1 += g * gd[j] * c.b1;
            beta2 += g * gd[j] * c.b2;
        }
        if rigid.is_empty() || !(beta2 > 0.0) {
            return None;
        }
        Some(Driver {
            rigid,
            gd,
            rows: driven.iter().map(|w| w.row_x).collect(),
            beta1,
            beta2,
            force_n: 0.0,
            c_ref: 0.0,
        })
    }

    /// Start-up equilibrium on the road under the wheels, with linearized tires: the
    /// tire force deviations `u` and rigid-body coordinates satisfy
    /// `y_w = h_w − u_w/k_w` with `y = Σ_flex R R^T u / ω² + R_rig q_rig` and no net force
    /// on the rigid modes. A flat road at z = 0 gives exactly q = 0.
    ///
    /// `rows_full` are the plant's rows over every mode of the model: the modes not
    /// integrated take their share as the residual deflection `G·u` of the tire forces.
    fn solve_static_equilibrium(&mut self, model: &Model, rows_full: &[f64], road: &RoadGrid) {
        let nw = self.wheels.len();
        let heights: Vec<f64> = self
            .wheels
            .iter()
            .map(|w| self.road_under(w, road, 0.0))
            .collect();
        if nw == 0 || heights.iter().all(|h| *h == 0.0) {
            self.settle_tires(road);
            return;
        }
        let n = model.n_modes();
        let omega2: Vec<f64> = model
            .modes
            .iter()
            .map(|m| {
                let w = 2.0 * core::f64::consts::PI * m.frequency_hz;
                w * w
            })
            .collect();
        let rigid: Vec<usize> = (0..n)
            .filter(|&j| {
                omega2[j] < 1e-6
                    && self
                        .wheels
                        .iter()
                        .any(|w| rows_full[w.row_z * n + j].abs() > 1e-12)
            })
            .collect();
        let m = nw + rigid.len();
        let mut a = vec![0.0; m * m];
        let mut b = vec![0.0; m];
        for wi in 0..nw {
            let rw = &rows_full[self.wheels[wi].row_z * n..][..n];
            for vi in 0..nw {
                let rv = &rows_full[self.wheels[vi].row_z * n..][..n];
                let mut s = 0.0;
                for j in 0..n {
                    if omega2[j] >= 1e-6 {
                        s += rw[j] * rv[j] / omega2[j];
                    }
                }
                a[wi * m + vi] = s;
            }
            a[wi * m + wi] += 1.0 / self.wheels[wi].tire.vertical_stiffness_npm();
            for (r, &j) in rigid.iter().enumerate() {
                a[wi * m + nw + r] = rw[j];
                a[(nw + r) * m + wi] = rw[j];
            }
            b[wi] = heights[wi];
        }
        let x = solve_dense(&mut a, &mut b, m);
        // Integrated modes take their static coordinates; the others are the residual
        // deflection of the tire force deviations `u`, held as the first step's forces.
        let mut q = vec![0.0; n];
        for (j, qj) in q.iter_mut().enumerate() {
            if omega2[j] >= 1e-6 {
                for wi in 0..nw {
                    *qj += rows_full[self.wheels[wi].row_z * n + j] * x[wi] / omega2[j];
                }
            }
        }
        for (r, &j) in rigid.iter().enumerate() {
            q[j] = x[nw + r];
        }
        for (k, &j) in self.dynamic.iter().enumerate() {
            self.q[k] = q[j];
        }
        if !self.g_res.is_empty() {
            for wi in 0..nw {
                self.res_f[self.wheels[wi].row_z] += x[wi];
            }
            self.update_residual();
        }
        self.settle_tires(road);
    }

    fn settle_tires(&mut self, road: &RoadGrid) {
        self.update_rows(0.0);
        for i in 0..self.wheels.len() {
            let rim = self.rim_motion(i, 0.0);
            self.wheels[i].tire.settle(road, &rim);
        }
    }

    fn road_under(&self, w: &WheelEl, road: &RoadGrid, t_rel: f64) -> f64 {
        let v = self.lateral_offset_m + w.y_m;
        let tr = TreadRoad::with_strip(road, v, w.width_m, w.lines, w.tire.strip());
        tr.height_m(self.s_m + self.speed_mps * t_rel + w.x_m)
    }

    /// Row displacements at `q + dt_pred·q̇` plus the residual deflection of the last
    /// step's forces, and row velocities at `q̇` (the residual response is static).
    #[inline]
    fn update_rows(&mut self, dt_pred: f64) {
        let n = self.n;
        let nl = self.live_rows.len();
        let (s, sd) = (&mut self.acc_y[..nl], &mut self.acc_yd[..nl]);
        s.fill(0.0);
        sd.fill(0.0);
        if nl > 0 {
            for ((col, &qj), &qdj) in self
                .rows_t
                .chunks_exact(nl)
                .zip(&self.q[..n])
                .zip(&self.qd[..n])
            {
                for ((sk, sdk), &a) in s.iter_mut().zip(sd.iter_mut()).zip(col) {
                    *sk += a * qj;
                    *sdk += a * qdj;
                }
            }
        }
        for (k, &r) in self.live_rows.iter().enumerate() {
            self.y[r] = s[k] + dt_pred * sd[k] + self.y_res[r];
            self.yd[r] = sd[k];
        }
        // Rows without integrated content (all zero on the kept modes) move by the
        // residual alone.
        for &r in &self.dead_rows {
            self.y[r] = self.y_res[r];
        }
    }

    /// The static deflection `G·F` of the forces held over the last step at the rows.
    #[inline]
    fn update_residual(&mut self) {
        let m = self.n_rows;
        for (r, yr) in self.y_res.iter_mut().enumerate() {
            let g = &self.g_res[r * m..(r + 1) * m];
            let mut s = 0.0;
            for c in 0..m {
                s += g[c] * self.res_f[c];
            }
            *yr = s;
        }
    }

    /// Configure time: the residual deflection is that of the last step's forces (the
    /// forces of this step follow from it), a fixed-point lag that converges per step by the
    /// factor `k·g`, the element's stiffness times the residual flexibility it sees. A
    /// cutoff that leaves `k·g ≥ 0.5` at a tire or a stop would make that lag the
    /// dynamics: it is refused, naming the element (integrate more modes).
    fn check_residual_coupling(&self, model: &Model) -> Result<(), PlantError> {
        if self.g_res.is_empty() {
            return Ok(());
        }
        let m = self.n_rows;
        for (w, mw) in self.wheels.iter().zip(&model.wheels) {
            let g = self.g_res[w.row_z * m + w.row_z];
            let kg = mw.tire.vertical_stiffness_npm * g;
            if !(kg < 0.5) {
                return Err(PlantError::Config(alloc::format!(
                    "dynamic_below_hz {}: wheel {}: tire stiffness × residual flexibility = {kg:.3} ≥ 0.5; raise the cutoff",
                    self.dynamic_below_hz,
                    mw.name
                )));
            }
        }
        for (st, ms) in self.stops.iter().zip(&model.stops) {
            let mut g = 0.0;
            for a in 0..3 {
                for b in 0..3 {
                    let (ra, rb) = (st.geo.rows_a[a], st.geo.rows_b[a]);
                    let (ca, cb) = (st.geo.rows_a[b], st.geo.rows_b[b]);
                    let gab =
                        self.g_res[ra * m + ca] - self.g_res[ra * m + cb] - self.g_res[rb * m + ca]
                            + self.g_res[rb * m + cb];
                    g += st.geo.axis[a] * st.geo.axis[b] * gab;
                }
            }
            let kg = st.k1 * g;
            if !(kg < 0.5) {
                return Err(PlantError::Config(alloc::format!(
                    "dynamic_below_hz {}: stop {}: stiffness × residual flexibility = {kg:.3} ≥ 0.5; raise the cutoff",
                    self.dynamic_below_hz,
                    ms.name
                )));
            }
        }
        Ok(())
    }

    #[inline]
    fn rim_motion(&self, i: usize, t_rel: f64) -> RimMotion {
        let w = &self.wheels[i];
        // On a rig the tire meets its pan: the rim's motion relative to the pan, which
        // moves on from its last measurement at its measured rate.
        let (pan_z, pan_v) = if self.on_pans {
            let (z, v, t) = w.pan_in;
            (z + v * (self.t_s + t_rel - t), v)
        } else {
            (0.0, 0.0)
        };
        RimMotion {
            u_m: self.s_m + self.speed_mps * t_rel + w.x_m,
            v_m: self.lateral_offset_m + w.y_m,
            speed_mps: self.speed_mps,
            z_m: self.y[w.row_z] - pan_z,
            vz_mps: self.yd[w.row_z] - pan_v,
            x_m: self.y[w.row_x],
            vx_mps: self.yd[w.row_x],
        }
    }

    /// On a rig ([`PlantConfig::on_pans`]): the measured height (m) and rate (m/s) of the
    /// pan under each wheel, in wheel order, now. Extra entries are ignored, missing ones
    /// keep their last value. Ignored when the plant rolls on the road.
    pub fn set_pans(&mut self, heights_m: &[f64], rates_mps: &[f64]) {
        if !self.on_pans {
            return;
        }
        let t = self.t_s;
        for (i, w) in self.wheels.iter_mut().enumerate() {
            if let (Some(&z), Some(&v)) = (heights_m.get(i), rates_mps.get(i)) {
                w.pan_in = (z, v, t);
            }
        }
    }

    /// Overrides the speed profile from the next step (operator command).
    pub fn set_speed(&mut self, speed_mps: f64) {
        self.speed_override = Some(speed_mps);
    }

    /// Advances one 1 ms cycle: [`PlantConfig::substeps`] plant steps (element forces at
    /// the predicted mid-step state, the speed hold, exact modal step), then this cycle's
    /// setpoints. No allocation; the work is fixed at configure time.
    pub fn step(&mut self, road: &RoadGrid, feedback: &Feedback, setpoints: &mut Setpoints) {
        for w in self.wheels.iter_mut() {
            w.acc = TireOutput::default();
        }
        let mut traction = 0.0;
        for k in 0..self.substeps {
            self.substep(road, feedback, k + 1 == self.substeps);
            traction += self.driver.as_ref().map_or(0.0, |d| d.force_n);
        }
        let inv = 1.0 / self.substeps as f64;
        self.traction_n = traction * inv;
        for w in self.wheels.iter_mut() {
            w.out = TireOutput {
                fz_n: w.acc.fz_n * inv,
                contact_fz_n: w.acc.contact_fz_n * inv,
                fx_n: w.acc.fx_n * inv,
                // Heights and deflections: the cycle's last sub-step.
                contact_height_m: w.acc.contact_height_m,
                deflection_m: w.acc.deflection_m,
            };
        }
        // The spindle accelerometers: each wheel centre's mean vertical acceleration over
        // the cycle, from its velocity at the cycle's ends (the integrated modes').
        let n = self.n;
        for w in self.wheels.iter_mut() {
            let row = &self.rows[w.row_z * n..(w.row_z + 1) * n];
            let vz: f64 = row.iter().zip(&self.qd).map(|(r, v)| r * v).sum();
            w.az_mps2 = (vz - w.vz_end_mps) / DT_S;
            w.vz_end_mps = vz;
        }
        // The body accelerometers, the same way: a point's velocity is its row (rigid body:
        // the rigid kinematics, see `Plant::accelerometer_mps2`) times q̇.
        for a in self.accels.iter_mut() {
            let row = &self.rows[a.row * n..(a.row + 1) * n];
            let v: f64 = row.iter().zip(&self.qd).map(|(r, v)| r * v).sum();
            a.a = (v - a.v_end) / DT_S;
            a.v_end = v;
        }
        self.cycle += 1;
        let h = DT_S;
        // Setpoints from the new state.
        setpoints.cycle = self.cycle;
        setpoints.n = self.channels.len();
        for (c, role) in self.channels.iter().enumerate() {
            let sp = &mut setpoints.ch[c];
            match *role {
                ChannelRole::WheelPan { wheel } => {
                    let w = &self.wheels[wheel];
                    sp.velocity_mps = (w.pan_m - sp.position_m) / h;
                    sp.position_m = w.pan_m;
                    sp.force_n = w.out.fz_n;
                }
                ChannelRole::DamperStroke { damper, .. } => {
                    let d = &self.dampers[damper];
                    sp.position_m = d.stroke_m;
                    sp.velocity_mps = d.stroke_rate_mps;
                    sp.force_n = d.force_n;
                }
            }
        }
    }

    /// One plant step of `h_s`; `last`: the cycle's last sub-step (the wheel pans are
    /// evaluated there only, they are a per-cycle setpoint).
    fn substep(&mut self, road: &RoadGrid, feedback: &Feedback, last: bool) {
        let h = self.h_s;
        self.speed_mps = match self.speed_override {
            Some(v) => v,
            None => self.speed.at(self.t_s + 0.5 * h),
        };
        self.update_rows(0.5 * h);
        self.row_f.fill(0.0);
        // Tires.
        for i in 0..self.wheels.len() {
            let rim = self.rim_motion(i, 0.5 * h);
            let w = &mut self.wheels[i];
            let o = w.tire.step(road, &rim, h);
            w.acc.fz_n += o.fz_n;
            w.acc.contact_fz_n += o.contact_fz_n;
            w.acc.fx_n += o.fx_n;
            w.acc.contact_height_m = o.contact_height_m;
            w.acc.deflection_m = o.deflection_m;
            w.u_m = rim.u_m + rim.x_m;
            self.row_f[w.row_z] += o.fz_n - w.static_load_n;
            self.row_f[w.row_x] += o.fx_n;
            if last {
                w.pan_m = if self.on_pans {
                    w.pan_in.0
                } else {
                    // The wheel's own strip: the same heights its tire reads.
                    let tr =
                        TreadRoad::with_strip(road, rim.v_m, w.width_m, w.lines, w.tire.strip());
                    w.cam.at(&|u| tr.height_m(u), rim.u_m).height_m
                };
            }
        }
        for st in self.stops.iter_mut() {
            let (s, _) = st.geo.stroke(&self.y, &self.yd);
            let pen = match st.kind {
                StopKind::Bump => -s - st.gap_m,
                StopKind::Rebound => s - st.gap_m,
            };
            st.force_n = if pen > 0.0 {
                st.k1 * pen + st.k2 * pen * pen
            } else {
                0.0
            };
            let push = match st.kind {
                StopKind::Bump => st.force_n,
                StopKind::Rebound => -st.force_n,
            };
            st.geo.apply(push, &mut self.row_f);
        }
        // Generalized forces f = Σ_r rowᵣ · Fᵣ.
        let n = self.n;
        self.f.fill(0.0);
        for &r in &self.live_rows {
            let fr = self.row_f[r];
            if fr != 0.0 {
                let row = &self.rows[r * n..(r + 1) * n];
                for j in 0..n {
                    self.f[j] += fr * row[j];
                }
            }
        }
        // Speed hold (module docs): the traction force that leaves the driven hubs' rigid
        // longitudinal coordinate on its prescribed path at the end of this step.
        if let Some(d) = self.driver.as_mut() {
            let (mut c0, mut cd0) = (0.0, 0.0);
            for &(j, g) in &d.rigid {
                let m = self.stepper.coefficients(j);
                c0 += g * (m.a11 * self.q[j] + m.a12 * self.qd[j] + m.b1 * self.f[j]);
                cd0 += g * (m.a21 * self.q[j] + m.a22 * self.qd[j] + m.b2 * self.f[j]);
            }
            let w = DRIVER_OMEGA_RAD_S;
            d.force_n = -(cd0 + w * (c0 - d.c_ref)) / (d.beta2 + w * d.beta1);
            for (fj, gj) in self.f.iter_mut().zip(&d.gd) {
                *fj += d.force_n * gj;
            }
        }
        let residual = !self.g_res.is_empty();
        if residual {
            self.res_f.copy_from_slice(&self.row_f);
            if let Some(d) = self.driver.as_ref() {
                let share = d.force_n / d.rows.len() as f64;
                for &r in &d.rows {
                    self.res_f[r] += share;
                }
            }
        }
        // Dampers, after every other force is known: the table force at the mean stroke rate
        // it leaves over the step (see the module docs), or the specimen's measured force in
        // the loop. One pass in order: a damper sees the forces of those before it.
        for (di, d) in self.dampers.iter_mut().enumerate() {
            let (s, _) = d.geo.stroke(&self.y, &self.yd);
            let v_free = self.stepper.mean_rate(&d.g, &self.q, &self.qd, &self.f);
            let mut measured = None;
            for (c, role) in self.channels.iter().enumerate() {
                if let ChannelRole::DamperStroke {
                    damper,
                    force_feedback: true,
                } = *role
                    && damper == di
                    && c < feedback.n
                {
                    measured = Some(feedback.ch[c].force_n);
                }
            }
            let force = match measured {
                Some(f) => f,
                None => table_implicit(&d.v, &d.f, v_free, d.compliance),
            };
            d.stroke_m = s;
            d.stroke_rate_mps = v_free - d.compliance * force;
            d.force_n = force;
            // The damper resists extension: on the ends it pulls them together.
            for (fj, gj) in self.f.iter_mut().zip(&d.g) {
                *fj -= force * gj;
            }
            if residual {
                d.geo.apply(-force, &mut self.res_f);
            }
        }
        self.stepper.step(&mut self.q, &mut self.qd, &self.f);
        if residual {
            self.update_residual();
        }
        self.s_m += self.speed_mps * h;
        self.t_s += h;
    }

    /// Number of integrated modes (the length of [`Plant::q`]).
    pub fn n_modes(&self) -> usize {
        self.n
    }
    /// Model indices of the integrated modes, ascending (`q()[k]` is mode `dynamic_modes()[k]`).
    pub fn dynamic_modes(&self) -> &[usize] {
        &self.dynamic
    }
    /// The residual-flexibility cutoff in use (Hz; infinite: every mode integrated).
    pub fn dynamic_below_hz(&self) -> f64 {
        self.dynamic_below_hz
    }
    /// Whether modes are represented by residual flexibility (some are not integrated).
    pub fn has_residual(&self) -> bool {
        !self.g_res.is_empty()
    }
    /// The plant's rows, each named by one (attachment, direction) whose mode-shape row it is.
    pub fn row_keys(&self) -> &[(usize, Direction)] {
        &self.row_keys
    }
    /// The forces the last step held at the rows (N; deviations from the static preloads),
    /// zeros when every mode is integrated: with the model's mode shapes at these rows they
    /// give the quasi-static coordinates of the modes not integrated, `q_r = φ_rᵀF / ω_r²`.
    pub fn row_forces(&self) -> &[f64] {
        &self.res_f
    }
    /// Attachment rows laid out for the elements, and how many of them are nonzero
    /// (the per-step cost is about `2 · live · n_modes` multiply-adds).
    pub fn rows(&self) -> (usize, usize) {
        (self.n_rows, self.live_rows.len())
    }
    /// Number of actuator channels configured.
    pub fn n_channels(&self) -> usize {
        self.channels.len()
    }
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }
    /// Mutable state access, for tests that start from a given modal state.
    pub fn state_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.q, &mut self.qd)
    }
    pub fn time_s(&self) -> f64 {
        self.t_s
    }
    pub fn distance_m(&self) -> f64 {
        self.s_m
    }
    pub fn speed_mps(&self) -> f64 {
        self.speed_mps
    }
    pub fn cycle(&self) -> u64 {
        self.cycle
    }
    /// Plant steps per cycle and the plant step (s).
    pub fn substeps(&self) -> (usize, f64) {
        (self.substeps, self.h_s)
    }
    /// Traction force of the speed hold over the last cycle (N, forward, the sum over the
    /// driven wheels; negative: braking), 0 when the model has no free longitudinal motion.
    pub fn traction_n(&self) -> f64 {
        self.traction_n
    }
    /// Whether the speed hold acts (the model has a rigid longitudinal motion at the
    /// driven hubs).
    pub fn holds_speed(&self) -> bool {
        self.driver.is_some()
    }
    /// Whether wheel `i` is driven.
    pub fn wheel_driven(&self, i: usize) -> bool {
        self.wheels[i].driven
    }
    /// Road coordinate of wheel `i`'s centre, its longitudinal deviation included (m).
    pub fn wheel_u_m(&self, i: usize) -> f64 {
        self.wheels[i].u_m
    }
    pub fn n_wheels(&self) -> usize {
        self.wheels.len()
    }
    /// Tire output of wheel `i` over the last cycle (forces: means over its sub-steps).
    pub fn wheel(&self, i: usize) -> &TireOutput {
        &self.wheels[i].out
    }
    /// Wheel-pan (effective road) height under wheel `i` (m).
    /// Wheel `i`'s spindle vertical acceleration (m/s², up): the mean over the last cycle.
    pub fn spindle_az_mps2(&self, i: usize) -> f64 {
        self.wheels[i].az_mps2
    }
    /// Body accelerometers of the model ([`Model::accelerometers`]).
    pub fn n_accelerometers(&self) -> usize {
        self.accels.len()
    }
    /// Body accelerometer `i`'s acceleration (m/s², along its axis): the mean over the last
    /// cycle, `(φ·q̇(t) − φ·q̇(t − T))/T` with `φ` the point's mode-shape row in its
    /// direction. On a rigid body (small angles, ISO 8855: x forward, y left, z up; roll
    /// `φ` about x positive right side down, pitch `θ` about y positive nose down) the row
    /// is the body reference's `u_P = u_G + Θ × r` with `r = P − G`, so
    /// `a_z = z̈_G + r_y·φ̈ − r_x·θ̈`, `a_x = ẍ_G + r_z·θ̈ − r_y·ψ̈`,
    /// `a_y = ÿ_G + r_x·ψ̈ − r_z·φ̈` (ψ yaw about z): gravity and the centripetal terms are
    /// not included (a linear model about the static equilibrium; an accelerometer's 1 g
    /// offset is tared).
    pub fn accelerometer_mps2(&self, i: usize) -> f64 {
        self.accels[i].a
    }
    /// True when the car stands on wheel pans ([`PlantConfig::on_pans`]).
    pub fn on_pans(&self) -> bool {
        self.on_pans
    }
    pub fn pan_height_m(&self, i: usize) -> f64 {
        self.wheels[i].pan_m
    }
    pub fn n_dampers(&self) -> usize {
        self.dampers.len()
    }
    /// Damper force (N, resisting extension) and stroke (m) of damper `i`.
    pub fn damper(&self, i: usize) -> (f64, f64) {
        (self.dampers[i].force_n, self.dampers[i].stroke_m)
    }
    pub fn n_stops(&self) -> usize {
        self.stops.len()
    }
    pub fn stop_force_n(&self, i: usize) -> f64 {
        self.stops[i].force_n
    }
    /// Whether every modal coordinate is finite (a diverged plant is a fault, not a panic).
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.qd.iter()).all(|x| x.is_finite())
    }
    /// Component modal coordinates `η = map · q` (for logs or checks; `out` has the
    /// component's mode count).
    /// The map is over every system mode; the modes not integrated contribute nothing here
    /// (their quasi-static part follows offline from [`Plant::row_forces`]).
    pub fn component_coordinates(&self, map: &[f64], out: &mut [f64]) {
        let n_sys = map.len() / out.len().max(1);
        for (k, o) in out.iter_mut().enumerate() {
            let row = &map[k * n_sys..(k + 1) * n_sys];
            let mut s = 0.0;
            for (j, &m) in self.dynamic.iter().enumerate() {
                s += row[m] * self.q[j];
            }
            *o = s;
        }
    }
}

/// The coordinates `α` on the rigid modes `rigid` of a unit translation of the whole car in
/// x: every attachment's x row 1, its y, z and rotation rows 0, in least squares over all
/// attachments (configure time). `None` when no rigid mode or the fit is not a translation
/// (relative residual above 1e-6: the car is not free in x).
fn unit_translation_x(model: &Model, rigid: &[usize]) -> Option<Vec<f64>> {
    let (n, m) = (model.n_modes(), rigid.len());
    if m == 0 {
        return None;
    }
    // Normal equations AᵀA α = Aᵀb over every row of every attachment.
    let mut ata = vec![0.0; m * m];
    let mut atb = vec![0.0; m];
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    // Sensors are left out: a car with accelerometers holds its speed exactly as without.
    for a in model
        .attachments
        .iter()
        .filter(|a| !matches!(a.kind, crate::model::AttachmentKind::Accelerometer { .. }))
    {
        for (d, &dir) in a.directions.iter().enumerate() {
            let Some(row) = a.shape.get(d * n..(d + 1) * n) else {
                continue;
            };
            let r: Vec<f64> = rigid.iter().map(|&j| row[j]).collect();
            let b = if dir == Direction::X { 1.0 } else { 0.0 };
            for i in 0..m {
                atb[i] += r[i] * b;
                for k in 0..m {
                    ata[i * m + k] += r[i] * r[k];
                }
            }
            rows.push((r, b));
        }
    }
    let alpha = solve_dense(&mut ata, &mut atb, m);
    let (mut res, mut tot) = (0.0, 0.0);
    for (r, b) in &rows {
        let e: f64 = r.iter().zip(&alpha).map(|(x, a)| x * a).sum::<f64>() - b;
        res += e * e;
        tot += b * b;
    }
    (tot > 0.0 && res <= 1e-6 * tot).then_some(alpha)
}

/// Linear interpolation in an ascending table, slope-extrapolated beyond the ends.
#[inline]
/// The force `F = T(v0 − c·F)` of the piecewise-linear table `T` (linear beyond its ends):
/// the point where `v + c·T(v) = v0`, found segment by segment (exact, at most one pass
/// over the table). A segment falling steeply enough that `1 + c·slope ≤ 0` (an active,
/// non-physical table) has no such point; if none is found the table is read at `v0`.
fn table_implicit(x: &[f64], y: &[f64], v0: f64, c: f64) -> f64 {
    let n = x.len();
    if !(c > 0.0) || n < 2 {
        return table(x, y, v0);
    }
    for j in 0..n - 1 {
        let k = (y[j + 1] - y[j]) / (x[j + 1] - x[j]);
        let den = 1.0 + c * k;
        if !(den > 0.0) {
            continue;
        }
        let v = (v0 - c * (y[j] - k * x[j])) / den;
        if (j == 0 || v >= x[j]) && (j == n - 2 || v <= x[j + 1]) {
            return y[j] + k * (v - x[j]);
        }
    }
    table(x, y, v0)
}

fn table(x: &[f64], y: &[f64], v: f64) -> f64 {
    let n = x.len();
    // Binary search for the segment.
    let (mut lo, mut hi) = (0usize, n - 1);
    if v <= x[1] {
        lo = 0;
        hi = 1;
    } else if v >= x[n - 2] {
        lo = n - 2;
        hi = n - 1;
    } else {
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if x[mid] <= v { lo = mid } else { hi = mid }
        }
    }
    y[lo] + (v - x[lo]) * (y[hi] - y[lo]) / (x[hi] - x[lo])
}

/// Gaussian elimination with full pivoting; unknowns whose pivot vanishes are set to 0.
fn solve_dense(a: &mut [f64], b: &mut [f64], m: usize) -> Vec<f64> {
    let mut perm: Vec<usize> = (0..m).collect();
    let scale = a.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-300);
    let mut rank = m;
    for k in 0..m {
        let (mut pi, mut pj, mut best) = (k, k, 0.0);
        for i in k..m {
            for j in k..m {
                if a[i * m + j].abs() > best {
                    best = a[i * m + j].abs();
                    pi = i;
                    pj = j;
                }
            }
        }
        if best <= 1e-12 * scale {
            rank = k;
            break;
        }
        for j in 0..m {
            a.swap(k * m + j, pi * m + j);
        }
        b.swap(k, pi);
        for i in 0..m {
            a.swap(i * m + k, i * m + pj);
        }
        perm.swap(k, pj);
        for i in k + 1..m {
            let f = a[i * m + k] / a[k * m + k];
            if f != 0.0 {
                for j in k..m {
                    a[i * m + j] -= f * a[k * m + j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    let mut y = vec![0.0; m];
    for k in (0..rank).rev() {
        let mut s = b[k];
        for j in k + 1..rank {
            s -= a[k * m + j] * y[j];
        }
        y[k] = s / a[k * m + k];
    }
    let mut x = vec![0.0; m];
    for k in 0..m {
        x[perm[k]] = y[k];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::TireParams;
    use crate::synth;
    use core::f64::consts::PI;

    /// The profile's distance is its integral by hand (areas of the trapezoids), and the
    /// plant's own per-step advance over the same time agrees with it to a period's change.
    #[test]
    fn speed_profile_distance_is_the_integral() {
        let p = SpeedProfile::from_points(&[(1.0, 10.0), (3.0, 30.0)]).unwrap();
        // 10 m/s for 1 s, then the ramp 10 -> 20 m/s over 1 s.
        assert!((p.distance_m(2.0) - 25.0).abs() < 1e-12);
        // 10·1 + (10 + 30)/2·2 + 30·2.
        assert!((p.distance_m(5.0) - 110.0).abs() < 1e-12);
        assert_eq!(SpeedProfile::constant(13.9).distance_m(100.0), 1390.0);
        let steps: f64 = (0..5000)
            .map(|k| p.at((k as f64 + 0.5) * DT_S) * DT_S)
            .sum();
        assert!((steps - 110.0).abs() < 1e-6, "{steps}");
    }

    fn cfg(tire: TireKind, v: f64) -> PlantConfig {
        PlantConfig::new(tire, SpeedProfile::constant(v))
    }

    fn zero_crossing_hz(x: &[f64], dt: f64) -> f64 {
        let idx: Vec<usize> = (1..x.len())
            .filter(|&i| x[i - 1] < 0.0 && x[i] >= 0.0)
            .collect();
        (idx.len() - 1) as f64 / ((idx[idx.len() - 1] - idx[0]) as f64 * dt)
    }

    /// The speed hold's coordinate on a planar rigid body (x, z, pitch) whose three
    /// mass-normalized rigid modes are mixed by a rotation, as an eigensolver may return
    /// them: `|α|²` is the body's mass, and a pitch about the centre of mass moves the held
    /// coordinate by nothing while it moves a hub 0.2 m below the centre of mass (the old
    /// held coordinate) by 0.2 m per rad.
    #[test]
    fn the_held_coordinate_is_the_centre_of_mass_not_the_hubs() {
        let (m, i_c, c) = (1400.0f64, 2100.0f64, [-1.05f64, 0.5f64]);
        // Mode shapes at the centre of mass: translation x, translation z, pitch.
        let (sm, si) = (1.0 / m.sqrt(), 1.0 / i_c.sqrt());
        // Rotation mixing the three modes (angles 0.4 about one axis, 0.9 about another).
        let (a, b) = (0.4f64, 0.9f64);
        let q1 = [
            [a.cos(), -a.sin(), 0.0],
            [a.sin(), a.cos(), 0.0],
            [0.0, 0.0, 1.0],
        ];
        let q2 = [
            [1.0, 0.0, 0.0],
            [0.0, b.cos(), -b.sin()],
            [0.0, b.sin(), b.cos()],
        ];
        let mut q = [[0.0; 3]; 3];
        for r in 0..3 {
            for k in 0..3 {
                q[r][k] = (0..3).map(|j| q1[r][j] * q2[j][k]).sum();
            }
        }
        // Displacement (x, z) at point p of pure mode k (before mixing), pitch θ positive
        // nose up: δx = θ (p_z − c_z), δz = −θ (p_x − c_x).
        let pure = |p: [f64; 2], k: usize| -> [f64; 2] {
            match k {
                0 => [sm, 0.0],
                1 => [0.0, sm],
                _ => [si * (p[1] - c[1]), -si * (p[0] - c[0])],
            }
        };
        let points = [[0.0, 0.3], [-2.64, 0.3], [-1.0, 0.9]];
        let mut attachments = Vec::new();
        for (n, p) in points.iter().enumerate() {
            let mut shape = vec![0.0; 6];
            for j in 0..3 {
                // Mixed mode j = Σ_k pure_k q[k][j].
                for k in 0..3 {
                    let d = pure(*p, k);
                    shape[j] += d[0] * q[k][j];
                    shape[3 + j] += d[1] * q[k][j];
                }
            }
            attachments.push(crate::model::Attachment {
                name: alloc::format!("p{n}"),
                kind: crate::model::AttachmentKind::DamperEnd,
                position_m: [p[0], 0.0, p[1]],
                directions: vec![Direction::X, Direction::Z],
                shape,
            });
        }
        let model = Model {
            name: "planar body".into(),
            vehicle: crate::model::VehicleData {
                mass_kg: m,
                wheelbase_m: 2.64,
                track_m: 0.0,
                gravity_mps2: 9.81,
            },
            modes: vec![
                crate::model::Mode {
                    frequency_hz: 0.0,
                    damping_ratio: 0.0,
                };
                3
            ],
            attachments,
            wheels: vec![],
            dampers: vec![],
            stops: vec![],
            rig_points: vec![],
            components: vec![],
            dynamic_below_hz: f64::INFINITY,
        };
        let alpha = unit_translation_x(&model, &[0, 1, 2]).unwrap();
        let mass: f64 = alpha.iter().map(|x| x * x).sum();
        assert!((mass / m - 1.0).abs() < 1e-9, "|α|² = {mass}");
        // Pitch about the centre of mass by 0.01 rad: pure coordinates (0, 0, 0.01 √I),
        // mixed q_j = Σ_k q[k][j] pure_k.
        let theta = 0.01;
        let qm: Vec<f64> = (0..3).map(|j| q[2][j] * theta * i_c.sqrt()).collect();
        let held: f64 = alpha.iter().zip(&qm).map(|(a, x)| a * x).sum::<f64>() / mass;
        let hub_x: f64 = (0..3).map(|j| model.attachments[0].shape[j] * qm[j]).sum();
        assert!(held.abs() < 1e-12, "centre of mass moved {held} m");
        assert!((hub_x - theta * (0.3 - 0.5)).abs() < 1e-12, "hub x {hub_x}");
        // A unit x translation reads 1 m.
        let qx: Vec<f64> = (0..3).map(|j| q[0][j] * m.sqrt()).collect();
        let held_x: f64 = alpha.iter().zip(&qx).map(|(a, x)| a * x).sum::<f64>() / mass;
        assert!((held_x - 1.0).abs() < 1e-12, "{held_x}");
        // A body held in x (no x rows moving): no hold.
        let mut held_model = model.clone();
        for a in &mut held_model.attachments {
            a.shape[..3].fill(0.0);
        }
        assert!(unit_translation_x(&held_model, &[0, 1, 2]).is_none());
    }

    #[test]
    fn mass_on_point_tire_rings_at_sqrt_k_over_m_and_conserves_energy() {
        let tp = TireParams {
            vertical_damping_nspm: 0.0,
            ..Default::default()
        };
        let m_kg = 400.0;
        let model = synth::mass_on_tire(m_kg, &tp, 9.81);
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-1e3, 2e3, &z).unwrap();
        let mut p = Plant::new(&model, &cfg(TireKind::Point, 0.0), &road).unwrap();
        // 2 mm below equilibrium (q = y·sqrt(m)), released at rest: stays in contact.
        p.state_mut().0[0] = -0.002 * m_kg.sqrt();
        let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
        let k = tp.vertical_stiffness_npm;
        let energy = |p: &Plant| {
            let y = p.q()[0] / m_kg.sqrt();
            0.5 * p.qd()[0] * p.qd()[0] + 0.5 * k * y * y
        };
        let e0 = energy(&p);
        let mut ys = Vec::new();
        let mut worst: f64 = 0.0;
        for _ in 0..100_000 {
            p.step(&road, &fb, &mut sp);
            ys.push(p.q()[0]);
            worst = worst.max(((energy(&p) - e0) / e0).abs());
        }
        let f = zero_crossing_hz(&ys, DT_S);
        let f_exact = (k / m_kg).sqrt() / (2.0 * PI);
        assert!((f - f_exact).abs() < 1e-3 * f_exact, "{f} vs {f_exact}");
        // Midpoint-predicted force hold: the energy oscillates by about (ωh)²/4 within each
        // period (the shadow energy of a symplectic map) and never drifts over 1e5 steps.
        let wh = 2.0 * PI * f_exact * DT_S;
        assert!(worst < wh * wh / 2.0, "energy error {worst:e}");
        // The same run with the naive start-of-step force hold would grow energy by
        // (1 + (ωh)²/2)^(steps/2): here that is a factor > 10.
        assert!((1.0 + wh * wh / 2.0f64).powf(50_000.0) > 10.0);
    }

    /// A mass on its tire standing on a rig's pan is a base-excited single-degree-of-freedom
    /// system with the analytic receptance `a/z = −ω²(k + iωc)/(k − mω² + iωc)`: driven by a
    /// sinusoidal pan through resonance, the spindle accelerometer's steady-state amplitude
    /// and phase match it; a pan raised and held lifts the mass by as much, at its static
    /// load. (A 2π, a sign or a one-cycle lag in the pan coupling would each fail this.)
    #[test]
    fn mass_on_a_pan_follows_the_base_excited_oscillator() {
        // ζ ≈ 0.08, so that 16 s of settling leaves no transient (the default tire's 150
        // N·s/m would ring for tens of seconds).
        let tp = TireParams {
            vertical_damping_nspm: 1500.0,
            ..Default::default()
        };
        let (k, c) = (tp.vertical_stiffness_npm, tp.vertical_damping_nspm);
        let m_kg = 400.0;
        let model = synth::mass_on_tire(m_kg, &tp, 9.81);
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-1e3, 2e3, &z).unwrap();
        let mut pcfg = cfg(TireKind::Point, 0.0);
        pcfg.on_pans = true;
        let f_n = (k / m_kg).sqrt() / (2.0 * PI);
        for (f_hz, amp_m) in [(1.0, 0.005), (f_n, 0.0002), (2.5 * f_n, 0.001)] {
            let mut p = Plant::new(&model, &pcfg, &road).unwrap();
            let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
            let w = 2.0 * PI * f_hz;
            // Settle (1/(ζω) ≤ 0.6 s), then fit the last 4 s.
            let n = 20_000;
            let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..n {
                let t = i as f64 * DT_S;
                p.set_pans(&[amp_m * (w * t).sin()], &[amp_m * w * (w * t).cos()]);
                p.step(&road, &fb, &mut sp);
                if i >= n - 4000 {
                    // The cycle-mean acceleration over [t, t + h] is centred at t + h/2.
                    let tm = t + 0.5 * DT_S;
                    let (s_, c_) = ((w * tm).sin(), (w * tm).cos());
                    let a = p.spindle_az_mps2(0);
                    ss += s_ * s_;
                    sc += s_ * c_;
                    cc += c_ * c_;
                    ys += a * s_;
                    yc += a * c_;
                }
            }
            let det = ss * cc - sc * sc;
            let (a_s, a_c) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
            // Analytic: H = −ω²(k + iωc)/(k − mω² + iωc) on z = A sin ωt.
            let (nr, ni) = (k, w * c);
            let (dr, di) = (k - m_kg * w * w, w * c);
            let d2 = dr * dr + di * di;
            let (hr, hi) = (
                -w * w * (nr * dr + ni * di) / d2,
                -w * w * (ni * dr - nr * di) / d2,
            );
            // A·Im(H e^{iωt}) = A(hr sin + hi cos); the mean over the cycle of a sinusoid
            // shrinks it by sinc(ωh/2).
            let sinc = (0.5 * w * DT_S).sin() / (0.5 * w * DT_S);
            let (want_s, want_c) = (amp_m * hr * sinc, amp_m * hi * sinc);
            let mag = (want_s * want_s + want_c * want_c).sqrt();
            let err = ((a_s - want_s).powi(2) + (a_c - want_c).powi(2)).sqrt() / mag;
            assert!(
                err < 0.02,
                "{f_hz:.2} Hz: got ({a_s:.4}, {a_c:.4}) m/s², analytic ({want_s:.4}, {want_c:.4})"
            );
        }
        // A pan raised by 5 mm and held: the mass rises by 5 mm at its static load.
        let mut p = Plant::new(&model, &pcfg, &road).unwrap();
        let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
        for _ in 0..20_000 {
            p.set_pans(&[0.005], &[0.0]);
            p.step(&road, &fb, &mut sp);
        }
        let y = p.q()[0] / m_kg.sqrt();
        assert!((y - 0.005).abs() < 1e-5, "mass at {y} m");
        assert!((p.wheel(0).contact_fz_n - m_kg * 9.81).abs() < 1e-3 * m_kg * 9.81);
        assert_eq!(p.pan_height_m(0), 0.005);
        // A rolling plant ignores pans.
        let mut p = Plant::new(&model, &cfg(TireKind::Point, 0.0), &road).unwrap();
        p.set_pans(&[0.005], &[0.0]);
        p.step(&road, &fb, &mut sp);
        assert!(p.q()[0].abs() < 1e-9);
    }

    #[test]
    fn mass_on_ring_tire_rings_at_the_series_stiffness() {
        let tp = TireParams {
            vertical_damping_nspm: 0.0,
            residual_damping_nspm: 0.0,
            ..Default::default()
        };
        let m_kg = 400.0;
        let model = synth::mass_on_tire(m_kg, &tp, 9.81);
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-1e3, 2e3, &z).unwrap();
        let mut p = Plant::new(&model, &cfg(TireKind::Ring, 10.0), &road).unwrap();
        p.state_mut().0[0] = -0.002 * m_kg.sqrt();
        let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
        let mut ys = Vec::new();
        for _ in 0..3000 {
            p.step(&road, &fb, &mut sp);
            ys.push(p.q()[0]);
        }
        let f = zero_crossing_hz(&ys, DT_S);
        // Two-mass system (M on the sidewall spring, belt on the residual spring): the lower
        // frequency from the 2×2 eigenproblem.
        let (kb, kr, mb) = (
            tp.sidewall_stiffness_z_npm,
            tp.residual_stiffness_npm,
            tp.belt_mass_kg,
        );
        let (a, b, c) = (m_kg * mb, -(kb * mb + (kb + kr) * m_kg), kb * kr);
        let w2 = (-b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
        let f_exact = w2.sqrt() / (2.0 * PI);
        assert!((f - f_exact).abs() < 0.01 * f_exact, "{f} vs {f_exact}");
        assert!((f_exact - (230e3 / m_kg).sqrt() / (2.0 * PI)).abs() < 0.05 * f_exact);
    }

    #[test]
    fn full_car_rests_exactly_on_a_flat_road_and_settles_on_an_uneven_start() {
        let model = synth::full_car(
            &synth::CarParams::default(),
            &TireParams::default(),
            0,
            false,
            1,
        );
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-1e3, 2e3, &z).unwrap();
        let mut p = Plant::new(&model, &cfg(TireKind::Point, 0.0), &road).unwrap();
        let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
        for _ in 0..2000 {
            p.step(&road, &fb, &mut sp);
        }
        assert!(p.q().iter().all(|x| *x == 0.0), "{:?}", p.q());
        // A 3D road, raised 20 mm and cross-sloped 2 %: the start-up solve puts the car at
        // rest (wheel-centre velocities stay below 0.1 mm/s with the dampers inert).
        let (nu, nv) = (3, 3);
        let mut zz = [0f32; 9];
        for iu in 0..nu {
            for iv in 0..nv {
                zz[iu * nv + iv] = (0.02 + 0.02 * (iv as f64 - 1.0)) as f32;
            }
        }
        let road = RoadGrid::new(-100.0, 100.0, nu, -1.0, 1.0, nv, &zz).unwrap();
        let mut p = Plant::new(&model, &cfg(TireKind::Point, 0.0), &road).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..1000 {
            p.step(&road, &fb, &mut sp);
            for i in 0..4 {
                worst = worst.max((p.wheel(i).fz_n - model.wheels[i].static_load_n).abs());
            }
        }
        assert!(worst < 1.0, "tire force deviation {worst} N");
    }

    /// One mode (mass `m_kg` on a spring at `f_hz`, undamped) with a linear damper `c` from
    /// its point to the ground; no tires.
    fn mass_spring_damper(m_kg: f64, f_hz: f64, c_nspm: f64) -> Model {
        use crate::model::{Attachment, AttachmentKind, Damper, Mode, VehicleData};
        let s = 1.0 / m_kg.sqrt();
        let xyz = vec![Direction::X, Direction::Y, Direction::Z];
        let att = |name: &str, z: f64| Attachment {
            name: name.into(),
            kind: AttachmentKind::DamperEnd,
            position_m: [0.0; 3],
            directions: xyz.clone(),
            shape: vec![0.0, 0.0, z],
        };
        Model {
            name: "mass, spring, damper".into(),
            vehicle: VehicleData {
                mass_kg: m_kg,
                wheelbase_m: 0.0,
                track_m: 0.0,
                gravity_mps2: 9.81,
            },
            modes: vec![Mode {
                frequency_hz: f_hz,
                damping_ratio: 0.0,
            }],
            attachments: vec![att("mass", s), att("ground", 0.0)],
            wheels: vec![],
            dampers: vec![Damper {
                name: "d".into(),
                a: 0,
                b: 1,
                axis: [0.0, 0.0, 1.0],
                velocity_mps: vec![-1.0, 0.0, 1.0],
                force_n: vec![-c_nspm, 0.0, c_nspm],
                static_force_n: 0.0,
            }],
            stops: vec![],
            rig_points: vec![],
            components: vec![],
            dynamic_below_hz: f64::INFINITY,
        }
    }

    /// Runs `steps` from 1 mm at rest; returns the displacement (m) after each step and the
    /// largest energy increase over one step (J).
    fn release(model: &Model, m_kg: f64, steps: usize) -> (Vec<f64>, f64) {
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-1e3, 2e3, &z).unwrap();
        let mut p = Plant::new(model, &cfg(TireKind::Point, 0.0), &road).unwrap();
        p.state_mut().0[0] = 1e-3 * m_kg.sqrt();
        let w = 2.0 * PI * model.modes[0].frequency_hz;
        let energy = |p: &Plant| 0.5 * (p.qd()[0].powi(2) + (w * p.q()[0]).powi(2));
        let (fb, mut sp) = (Feedback::new(0), Setpoints::new(0));
        let (mut xs, mut rise) = (Vec::new(), f64::NEG_INFINITY);
        for _ in 0..steps {
            let e0 = energy(&p);
            p.step(&road, &fb, &mut sp);
            rise = rise.max(energy(&p) - e0);
            xs.push(p.q()[0] / m_kg.sqrt());
        }
        (xs, rise)
    }

    /// A light mode under a heavy damper (1 kg at 250 Hz, 3 kN·s/m: a piston rod on its top
    /// mount, ωh = 1.57): the damper only takes energy out, every step, and the motion dies
    /// as the near-critical damping (ζ = 0.95) says. A force from the start-of-step stroke
    /// rate diverges here: its one-step map is stable only while c·sin(ωh)/(ωm) < 1 + cos(ωh),
    /// and that is 1.91 against 1.00 (the thesis-scale car's front dampers blew up so).
    #[test]
    fn a_heavy_damper_on_a_light_mode_only_takes_energy_out() {
        let (m, f, c) = (1.0, 250.0, 3000.0);
        let w = 2.0 * PI * f;
        let wh = w * DT_S;
        assert!(c * wh.sin() / (w * m) > 1.0 + wh.cos() + 0.5);
        let (xs, rise) = release(&mass_spring_damper(m, f, c), m, 200);
        assert!(rise <= 1e-18, "energy rose by {rise:e} J in a step");
        // ζω = c/2m = 1500 /s: e^(−30) of the start after 20 ms.
        assert!(xs[19].abs() < 1e-9, "{:e} m after 20 ms", xs[19]);
        assert!(xs.iter().all(|x| x.is_finite()));
    }

    /// A resolved case (100 kg at 2 Hz, ζ = 0.2): the logarithmic decrement over ten periods
    /// is the analytic 2πζ/√(1−ζ²) to 0.5 %, and the period is the damped one.
    #[test]
    fn a_damper_on_a_resolved_mode_gives_the_analytic_decay() {
        let (m, f) = (100.0, 2.0);
        let w = 2.0 * PI * f;
        let zeta = 0.2;
        let c = 2.0 * zeta * m * w;
        let (xs, _) = release(&mass_spring_damper(m, f, c), m, 6000);
        // Peaks of the displacement (local maxima).
        let peaks: Vec<(usize, f64)> = (1..xs.len() - 1)
            .filter(|&i| xs[i] > xs[i - 1] && xs[i] >= xs[i + 1] && xs[i] > 0.0)
            .map(|i| (i, xs[i]))
            .collect();
        assert!(peaks.len() >= 4, "{peaks:?}");
        let (i0, x0) = peaks[0];
        let (i3, x3) = peaks[3];
        let dec = (x0 / x3).ln() / 3.0;
        let want = 2.0 * PI * zeta / (1.0 - zeta * zeta).sqrt();
        assert!((dec / want - 1.0).abs() < 5e-3, "decrement {dec} vs {want}");
        let period_s = (i3 - i0) as f64 * DT_S / 3.0;
        let want_s = 1.0 / (f * (1.0 - zeta * zeta).sqrt());
        assert!(
            (period_s / want_s - 1.0).abs() < 2e-3,
            "{period_s} vs {want_s}"
        );
    }
}
