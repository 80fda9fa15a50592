//! Tire models of three fidelities, as the seed compares them (Chapter 3, Section 5.2).
//!
//! All work per wheel in the wheel plane: the rim centre moves vertically (`z`) and
//! longitudinally (`x`) with the car, the road under the wheel is averaged over
//! [`TireParams::tread_lines`] lines across the tread width, and the rim spins at the
//! rolling speed `Ω = V / R_e` (wheel spin follows from rolling; drive/brake torque is not
//! modelled). Forces are returned as totals on the rim (vertical up, longitudinal forward);
//! the plant subtracts the static load that the modes already balance.
//!
//! - [`point`]: UA-Tire-like radial spring-damper on the road under the centre (seed eq. 3.3).
//! - [`ring`]: rigid-ring belt on sidewall springs, residual stiffness to the tandem-cam
//!   effective road, Magic-Formula longitudinal force with relaxation length (PAC2002 with
//!   belt dynamics, seed Section 3.3).
//! - [`flex`]: flexible ring of ≥ 50 belt segments with tread elements on the raw road
//!   (FTire-like, seed Section 3.2).

pub mod flex;
mod params;
pub mod point;
pub mod ring;

use alloc::boxed::Box;
use alloc::vec::Vec;

use crate::road::{LateralCell, RoadGrid};
pub use params::{FlexParams, MagicFormulaX, TireParams};

/// Most lines across the tread width used to average a 3D road.
pub const MAX_TREAD_LINES: usize = 9;

/// Which tire model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum TireKind {
    Point,
    Ring,
    Flex,
}

impl TireKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            TireKind::Point => "point",
            TireKind::Ring => "ring",
            TireKind::Flex => "flex",
        }
    }
}

/// Motion of the rim for one step, in road coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RimMotion {
    /// Road coordinate `u` under the rim centre (m) and the lateral line `v` (m).
    pub u_m: f64,
    pub v_m: f64,
    /// Forward speed (m/s).
    pub speed_mps: f64,
    /// Rim centre vertical and longitudinal displacement from its design (statically loaded
    /// on a road at z = 0) position (m), and velocities (m/s).
    pub z_m: f64,
    pub vz_mps: f64,
    pub x_m: f64,
    pub vx_mps: f64,
}

/// What a tire returns for one step (the mean over its internal sub-steps).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TireOutput {
    /// Total vertical force on the rim (N, up): what the plant applies to the wheel centre.
    /// For the point tire it equals the contact force; for the ring and flex tires the belt's
    /// inertia sits between road and rim, so the rim force can be negative while the belt is
    /// in the air (the belt's mass, swinging on its sidewalls, pulls the rim down).
    pub fz_n: f64,
    /// Vertical force of the road on the tire at the contact patch (N, up, ≥ 0; exactly 0
    /// when nothing touches the road): the quantity the tire models are compared by.
    pub contact_fz_n: f64,
    /// Longitudinal force on the rim (N, forward).
    pub fx_n: f64,
    /// Road height the tire responds to (m): raw for point, effective for ring, the mean
    /// contact height for flex.
    pub contact_height_m: f64,
    /// Radial deflection (m; negative: in the air).
    pub deflection_m: f64,
}

/// The road across the tread: the mean height of `n` lines spread over the tread width.
#[derive(Clone, Copy, Debug)]
pub struct TreadRoad<'r, 'a> {
    pub road: &'r RoadGrid<'a>,
    /// The lines' lateral cells, found once: a tread's lines keep them over a step.
    lines: [LateralCell; MAX_TREAD_LINES],
    n: usize,
}

impl<'r, 'a> TreadRoad<'r, 'a> {
    pub fn new(road: &'r RoadGrid<'a>, v_m: f64, width_m: f64, lines: usize) -> Self {
        let n = lines.clamp(1, MAX_TREAD_LINES);
        let mut v_lines = [v_m; MAX_TREAD_LINES];
        if n > 1 && road.nv > 1 {
            for (i, v) in v_lines.iter_mut().enumerate().take(n) {
                *v = v_m + width_m * (i as f64 / (n - 1) as f64 - 0.5);
            }
        }
        // A single track has no lateral variation: one line is exact.
        let n = if road.nv > 1 { n } else { 1 };
        Self {
            road,
            lines: v_lines.map(|v| road.lateral_cell(v)),
            n,
        }
    }
    #[inline]
    pub fn height_m(&self, u_m: f64) -> f64 {
        let uc = self.road.longitudinal_cell(u_m);
        let (r0, r1) = self.road.rows_of(&uc);
        let fu = uc.fraction();
        let mut s = 0.0;
        for lc in &self.lines[..self.n] {
            s += lc.height_between(r0, r1, fu);
        }
        s / self.n as f64
    }
}

impl TreadRoad<'_, '_> {
    /// The grid columns the tread's lines read.
    fn columns(&self) -> impl Iterator<Item = usize> + '_ {
        self.lines[..self.n].iter().flat_map(|lc| lc.columns())
    }
}

/// An upper bound of the tread's road height along one wheel's strip, per block of grid
/// rows: where a tread element is above it, it cannot touch the road, and the tire need
/// not look the road up (the lookups are most of a flexible tire's work). Built at
/// configure time for the road and lateral position the wheel runs on; a step on another
/// road or line does without it. The bound is exact, not a tolerance: a bilinear height and
/// the mean over lines never exceed the largest node value they read, so skipping a lookup
/// changes no result.
#[derive(Clone, Debug)]
pub struct StripEnvelope {
    /// Identifies the road and line the envelope was built for.
    key: EnvelopeKey,
    rows_per_block: usize,
    /// `max_m[b]`: the largest height in rows `b·B ..= (b + 1)·B` of the strip's columns
    /// (one row of overlap: a lookup in row `i` also reads row `i + 1`).
    max_m: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct EnvelopeKey {
    z_ptr: usize,
    z_len: usize,
    u0_m: f64,
    du_m: f64,
    nv: usize,
    v0_m: f64,
    dv_m: f64,
    v_m: f64,
    width_m: f64,
    lines: usize,
}

impl EnvelopeKey {
    fn of(road: &RoadGrid, v_m: f64, width_m: f64, lines: usize) -> Self {
        Self {
            z_ptr: road.heights().as_ptr() as usize,
            z_len: road.heights().len(),
            u0_m: road.u0_m,
            du_m: road.du_m,
            nv: road.nv,
            v0_m: road.v0_m,
            dv_m: road.dv_m,
            v_m,
            width_m,
            lines,
        }
    }
}

/// Block length of a [`StripEnvelope`] (m): short enough that the bound is close to the
/// road under the contact patch, long enough to cost little memory.
const ENVELOPE_BLOCK_M: f64 = 0.02;

impl StripEnvelope {
    /// The envelope of the strip that `TreadRoad::new(road, v_m, width_m, lines)` reads.
    pub fn new(road: &RoadGrid, v_m: f64, width_m: f64, lines: usize) -> Self {
        let tr = TreadRoad::new(road, v_m, width_m, lines);
        let b = ((ENVELOPE_BLOCK_M / road.du_m) as usize).max(1);
        let z = road.heights();
        let n_blocks = road.nu.div_ceil(b);
        let mut max_m = Vec::with_capacity(n_blocks);
        for k in 0..n_blocks {
            let last = ((k + 1) * b).min(road.nu - 1);
            let mut m = f64::NEG_INFINITY;
            for row in k * b..=last {
                for col in tr.columns() {
                    m = m.max(z[row * road.nv + col] as f64);
                }
            }
            max_m.push(m);
        }
        Self {
            key: EnvelopeKey::of(road, v_m, width_m, lines),
            rows_per_block: b,
            max_m,
        }
    }

    /// Whether this envelope bounds `TreadRoad::new(road, v_m, width_m, lines)`.
    pub fn fits(&self, road: &RoadGrid, v_m: f64, width_m: f64, lines: usize) -> bool {
        self.key == EnvelopeKey::of(road, v_m, width_m, lines)
    }

    /// An upper bound of the strip's tread height at `u_m` (m).
    #[inline]
    pub fn max_height_m(&self, road: &RoadGrid, u_m: f64) -> f64 {
        self.max_m[road.longitudinal_cell(u_m).row() / self.rows_per_block]
    }
}

/// One wheel's tire, of any fidelity. Each is boxed (configure-time allocation): the
/// flexible ring is large, and the point and ring tires carry a cam table.
#[derive(Clone, Debug)]
pub enum Tire {
    Point(Box<point::PointTire>),
    Ring(Box<ring::RingTire>),
    Flex(Box<flex::FlexTire>),
}

impl Tire {
    /// Builds the tire statically loaded with `static_load_n` on a flat road at z = 0.
    pub fn new(kind: TireKind, params: &TireParams, static_load_n: f64) -> Self {
        match kind {
            TireKind::Point => Tire::Point(Box::new(point::PointTire::new(params, static_load_n))),
            TireKind::Ring => Tire::Ring(Box::new(ring::RingTire::new(params, static_load_n))),
            TireKind::Flex => Tire::Flex(Box::new(flex::FlexTire::new(params, static_load_n))),
        }
    }

    pub fn kind(&self) -> TireKind {
        match self {
            Tire::Point(_) => TireKind::Point,
            Tire::Ring(_) => TireKind::Ring,
            Tire::Flex(_) => TireKind::Flex,
        }
    }

    /// Advances the tire over one plant step of `dt_s`; `rim` is the rim motion at the
    /// middle of the step.
    #[inline]
    pub fn step(&mut self, road: &RoadGrid, rim: &RimMotion, dt_s: f64) -> TireOutput {
        match self {
            Tire::Point(t) => t.step(road, rim, dt_s),
            Tire::Ring(t) => t.step(road, rim, dt_s),
            Tire::Flex(t) => t.step(road, rim, dt_s),
        }
    }

    /// Configure time: the road the tire will run on at lateral position `v_m` (the flexible
    /// tire builds its [`StripEnvelope`] from it; the others need nothing).
    pub fn prepare_road(&mut self, road: &RoadGrid, v_m: f64) {
        if let Tire::Flex(t) = self {
            t.prepare_road(road, v_m);
        }
    }

    /// Places the tire's internal state at rest on the road at the start position (static
    /// equilibrium for the given rim position).
    pub fn settle(&mut self, road: &RoadGrid, rim: &RimMotion) {
        match self {
            Tire::Point(t) => t.settle(road, rim),
            Tire::Ring(t) => t.settle(road, rim),
            Tire::Flex(t) => t.settle(road, rim),
        }
    }

    /// Linearized vertical stiffness (N/m), used for the start-up static solve.
    pub fn vertical_stiffness_npm(&self) -> f64 {
        match self {
            Tire::Point(t) => t.params().vertical_stiffness_npm,
            Tire::Ring(t) => t.params().vertical_stiffness_npm,
            Tire::Flex(t) => t.static_stiffness_npm(),
        }
    }
}
