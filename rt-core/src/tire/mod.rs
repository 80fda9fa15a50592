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
///
/// A height is the mean over the lines of each grid row's lateral interpolation, then
/// linear along between the two rows: the order a [`TreadStrip`] can precompute, so that
/// a lookup through a strip and one through the lines give the same bits.
#[derive(Clone, Copy, Debug)]
pub struct TreadRoad<'r, 'a> {
    pub road: &'r RoadGrid<'a>,
    /// The lines' lateral cells, found once: a tread's lines keep them over a step.
    lines: [LateralCell; MAX_TREAD_LINES],
    n: usize,
    /// The precomputed tread heights of this strip, when the tire has them for this road
    /// and line ([`TreadRoad::with_strip`]).
    strip: Option<&'r TreadStrip>,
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
            strip: None,
        }
    }

    /// [`TreadRoad::new`], reading its heights from `strip` when the strip was built for
    /// exactly this road, line, width and line count (otherwise from the grid, as before:
    /// the results are the same bits either way).
    pub fn with_strip(
        road: &'r RoadGrid<'a>,
        v_m: f64,
        width_m: f64,
        lines: usize,
        strip: Option<&'r TreadStrip>,
    ) -> Self {
        let mut t = Self::new(road, v_m, width_m, lines);
        t.strip = strip.filter(|s| s.fits(road, v_m, width_m, lines));
        t
    }

    /// The strip this tread reads, if any (its upper bound lets a tire skip lookups).
    #[inline]
    pub fn strip(&self) -> Option<&'r TreadStrip> {
        self.strip
    }

    // Always inlined: the cams call it hundreds of times per wheel and cycle.
    #[inline(always)]
    pub fn height_m(&self, u_m: f64) -> f64 {
        let uc = self.road.longitudinal_cell(u_m);
        let fu = uc.fraction();
        let (p0, p1) = match self.strip {
            Some(s) => {
                let (i0, i1) = uc.rows();
                (s.profile_m[i0], s.profile_m[i1])
            }
            None => {
                let (r0, r1) = self.road.rows_of(&uc);
                (self.across(r0), self.across(r1))
            }
        };
        p0 + fu * (p1 - p0)
    }

    /// The mean over the tread's lines of one grid row's heights.
    #[inline]
    fn across(&self, row: &[f32]) -> f64 {
        let mut s = 0.0;
        for lc in &self.lines[..self.n] {
            s += lc.height_across(row);
        }
        s / self.n as f64
    }
}

/// One wheel's strip of road, precomputed at configure time for the road and lateral
/// position the wheel runs on: the tread's mean height at every grid row (a lookup then
/// reads two numbers instead of two per line and row), and an upper bound of it per block
/// of rows. Where a tread element is above the bound it cannot touch the road, and the
/// tire need not look the road up (the lookups are most of a flexible tire's work). The
/// bound is exact, not a tolerance: a height interpolated between two rows never exceeds
/// the larger of them by more than rounding, which the bound's margin covers, so skipping a
/// lookup changes no result.
#[derive(Clone, Debug)]
pub struct TreadStrip {
    /// Identifies the road and line the strip was built for.
    key: StripKey,
    rows_per_block: usize,
    /// The tread's mean height at each grid row (m), as [`TreadRoad`] computes it.
    profile_m: Vec<f64>,
    /// `max_m[b]`: the largest of `profile_m` over rows `b·B ..= (b + 1)·B` plus
    /// [`BOUND_MARGIN_M`] (one row of overlap: a lookup in row `i` also reads row `i + 1`).
    max_m: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct StripKey {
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

impl StripKey {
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

/// Block length of a [`TreadStrip`]'s bound (m): short enough that the bound is close to
/// the road under the contact patch, long enough to cost little memory.
const BOUND_BLOCK_M: f64 = 0.02;

/// What the bound adds to the largest row height: far above the rounding of one linear
/// interpolation between two heights (≈ 1e-16 m on roads of metres), far below any
/// physical penetration.
const BOUND_MARGIN_M: f64 = 1e-9;

impl TreadStrip {
    /// The strip that `TreadRoad::new(road, v_m, width_m, lines)` reads.
    pub fn new(road: &RoadGrid, v_m: f64, width_m: f64, lines: usize) -> Self {
        let tr = TreadRoad::new(road, v_m, width_m, lines);
        let nv = road.nv;
        let z = road.heights();
        let profile_m: Vec<f64> = (0..road.nu)
            .map(|r| tr.across(&z[r * nv..(r + 1) * nv]))
            .collect();
        let b = ((BOUND_BLOCK_M / road.du_m) as usize).max(1);
        let n_blocks = road.nu.div_ceil(b);
        let max_m = (0..n_blocks)
            .map(|k| {
                let last = ((k + 1) * b).min(road.nu - 1);
                profile_m[k * b..=last]
                    .iter()
                    .fold(f64::NEG_INFINITY, |m, &p| m.max(p))
                    + BOUND_MARGIN_M
            })
            .collect();
        Self {
            key: StripKey::of(road, v_m, width_m, lines),
            rows_per_block: b,
            profile_m,
            max_m,
        }
    }

    /// Whether this strip is `TreadRoad::new(road, v_m, width_m, lines)`'s.
    pub fn fits(&self, road: &RoadGrid, v_m: f64, width_m: f64, lines: usize) -> bool {
        self.key == StripKey::of(road, v_m, width_m, lines)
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

    /// Configure time: the road the tire will run on at lateral position `v_m` (each tire
    /// precomputes its [`TreadStrip`] from it).
    pub fn prepare_road(&mut self, road: &RoadGrid, v_m: f64) {
        match self {
            Tire::Point(t) => t.prepare_road(road, v_m),
            Tire::Ring(t) => t.prepare_road(road, v_m),
            Tire::Flex(t) => t.prepare_road(road, v_m),
        }
    }

    /// The strip [`Tire::prepare_road`] built, for other lookups along the same strip.
    pub fn strip(&self) -> Option<&TreadStrip> {
        match self {
            Tire::Point(t) => t.strip(),
            Tire::Ring(t) => t.strip(),
            Tire::Flex(t) => t.strip(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math;

    /// A rough 3D road: 30 m at 1 cm, 7 lines 0.2 m apart, with steps every 1.5 m.
    fn rough_road_heights() -> Vec<f32> {
        let (nu, nv) = (3001, 7);
        let mut z = alloc::vec![0.0f32; nu * nv];
        for iu in 0..nu {
            for iv in 0..nv {
                let u = iu as f64 * 0.01;
                let h = 0.012 * math::sin(7.1 * u + 0.3 * iv as f64)
                    + 0.006 * math::sin(23.7 * u + 0.9 * iv as f64)
                    + if (iu / 150) % 7 == 3 { 0.03 } else { 0.0 };
                z[iu * nv + iv] = h as f32;
            }
        }
        z
    }

    /// Every tire kind gives the same bits with its prepared strip as without, on a 3D
    /// road where the lines differ (so the strip's mean over lines is what is read), and
    /// the flex tire's skipped lookups (above the strip's bound) change no bit either.
    #[test]
    fn every_tire_gives_the_same_bits_with_and_without_its_strip() {
        let z = rough_road_heights();
        let road = RoadGrid::new(-5.0, 0.01, 3001, -0.6, 0.2, 7, &z).unwrap();
        let p = TireParams::default();
        for kind in [TireKind::Point, TireKind::Ring, TireKind::Flex] {
            let plain = Tire::new(kind, &p, 4000.0);
            let mut with = plain.clone();
            with.prepare_road(&road, 0.13);
            assert!(with.strip().is_some() && plain.strip().is_none());
            let run = |mut t: Tire| {
                let mut rim = RimMotion {
                    speed_mps: 13.9,
                    v_m: 0.13,
                    ..Default::default()
                };
                t.settle(&road, &rim);
                let mut out = Vec::new();
                for k in 0..1500 {
                    let tk = k as f64 * 1e-3;
                    rim.u_m = 13.9 * tk;
                    rim.z_m = 0.01 * math::sin(40.0 * tk);
                    rim.vz_mps = 0.4 * math::cos(40.0 * tk);
                    let o = t.step(&road, &rim, 1e-3);
                    out.push(
                        [o.fz_n, o.fx_n, o.contact_fz_n, o.contact_height_m].map(f64::to_bits),
                    );
                }
                out
            };
            let (a, b) = (run(plain), run(with.clone()));
            assert!(a == b, "{kind:?}: the strip changed a result");
            // The negative control: a strip whose heights are 5 mm too high changes the
            // results, so the strip is what the tire reads.
            let mut raised = with.clone();
            let s = match &mut raised {
                Tire::Point(t) => t.strip.as_mut(),
                Tire::Ring(t) => t.strip.as_mut(),
                Tire::Flex(t) => t.strip.as_mut(),
            }
            .unwrap();
            s.profile_m.iter_mut().for_each(|h| *h += 0.005);
            s.max_m.iter_mut().for_each(|h| *h += 0.005);
            let c = run(raised);
            let differ = a.iter().zip(&c).filter(|(x, y)| x != y).count();
            assert!(
                differ > 1000,
                "{kind:?}: a raised strip changed {differ} steps"
            );
            // The flex tire also skips the lookups of tread elements above the strip's bound:
            // a bound 3 cm too low changes its forces, so the skipping path is taken.
            if let Tire::Flex(mut t) = with.clone() {
                t.strip
                    .as_mut()
                    .unwrap()
                    .max_m
                    .iter_mut()
                    .for_each(|m| *m -= 0.03);
                let c = run(Tire::Flex(t));
                let differ = a.iter().zip(&c).filter(|(x, y)| x != y).count();
                assert!(differ > 100, "a too-low bound changed only {differ} steps");
            }
            // A strip for another line is not used (the key check), so the results stay.
            let mut other = with;
            other.prepare_road(&road, -0.2);
            assert!(
                run(other) == a,
                "{kind:?}: a strip of another line was read"
            );
        }
    }

    /// The strip's heights are the mean over the tread's lines of the grid's bilinear
    /// heights, i.e. the road itself: on a plane z = a·u + b·v every lookup is the plane
    /// at the line's mean v (exact to rounding), between grid rows too.
    #[test]
    fn the_strip_reads_the_plane_under_the_tread() {
        let (nu, nv) = (101, 5);
        let mut z = alloc::vec![0.0f32; nu * nv];
        for iu in 0..nu {
            for iv in 0..nv {
                z[iu * nv + iv] =
                    (0.01 * (iu as f64 * 0.1) + 0.03 * (-0.5 + 0.25 * iv as f64)) as f32;
            }
        }
        let road = RoadGrid::new(0.0, 0.1, nu, -0.5, 0.25, nv, &z).unwrap();
        let strip = TreadStrip::new(&road, 0.1, 0.2, 5);
        let tr = TreadRoad::with_strip(&road, 0.1, 0.2, 5, Some(&strip));
        assert!(tr.strip().is_some());
        for k in 0..97 {
            let u = 0.37 + 0.1 * k as f64;
            let want = 0.01 * u + 0.03 * 0.1;
            let got = tr.height_m(u);
            assert!((got - want).abs() < 1e-7, "u {u}: {got} vs {want}");
            assert!(strip.max_height_m(&road, u) >= got);
        }
    }
}
