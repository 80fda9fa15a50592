//! The flexible-ring tire (FTire-like, seed Section 3.2).
//!
//! The belt is a ring of `N ≥ 50` segments (point masses) on the rim. Each segment has a
//! radial deviation `w` (outward) and a tangential deviation `v` from its place on the
//! undeformed belt of radius `R_b = R₀ − tread depth`, and feels
//! - the radial and tangential elastic foundation (sidewall and inflation), stiffness and
//!   damping per unit belt length;
//! - the belt's extensional (membrane) stiffness EA through the strain
//!   `ε = Δv/ℓ + w̄/R_b` between neighbours (linear ring theory);
//! - in-plane bending EI through the curvature change `κ = Δ²w/ℓ² + w/R_b²` of three
//!   consecutive segments;
//! - a massless radial tread element (free length = tread depth) that touches the *raw*
//!   road (no pre-filtering; averaged only across the tread width), with a tangential
//!   bristle deflection limited by sliding friction `μ F_n`;
//! - the inertial force of the accelerating rim frame.
//!
//! The forces on the rim are the foundation reactions summed over the ring; they are the
//! means over `substeps` symplectic-Euler sub-steps (at least 4, i.e. ≤ 0.25 ms). The belt
//! material rotates at the rolling speed. Because the ring's structure carries load around
//! the circumference, its rim force does not drop to zero the moment the contact patch
//! bridges a pothole, and the belt resolves several hundred Hz.

use super::{RimMotion, TireOutput, TireParams, TreadRoad, TreadStrip};
use crate::math;
use crate::road::RoadGrid;
use core::f64::consts::PI;

/// Most belt segments.
pub const MAX_SEGMENTS: usize = 128;
/// Beyond this tread compression the belt itself bottoms out (stiffness × 10).
const BOTTOMING_FACTOR: f64 = 10.0;
/// Lateral/tangential tread (bristle) stiffness relative to the radial one.
const TANGENTIAL_TREAD_RATIO: f64 = 0.5;

/// The belt's segments, a structure of arrays: the elastic loops of a sub-step run over
/// every segment with no branch, and in this layout they compile to vector instructions
/// (SSE2, the x86-64 baseline: the same bits on every machine, as the scalar loops gave).
#[derive(Clone, Copy, Debug)]
struct Belt {
    /// Radial deviation (m, outward) and its rate.
    w: [f64; MAX_SEGMENTS],
    wd: [f64; MAX_SEGMENTS],
    /// Tangential deviation (m, forward in φ) and its rate.
    v: [f64; MAX_SEGMENTS],
    vd: [f64; MAX_SEGMENTS],
}

impl Default for Belt {
    fn default() -> Self {
        Self {
            w: [0.0; MAX_SEGMENTS],
            wd: [0.0; MAX_SEGMENTS],
            v: [0.0; MAX_SEGMENTS],
            vd: [0.0; MAX_SEGMENTS],
        }
    }
}

/// A segment's tread element: the state of its contact with the road.
#[derive(Clone, Copy, Debug, Default)]
struct Tread {
    /// Tangential bristle deflection of the tread element (m).
    bristle: f64,
    /// Penetration of the tread into the road at the previous sub-step (m, ≤ 0 free).
    pen_prev: f64,
    /// Global x of the tread tip at the previous sub-step (m).
    x_tip_prev: f64,
}

#[derive(Clone, Debug)]
pub struct FlexTire {
    p: TireParams,
    n: usize,
    belt_radius_m: f64,
    seg_len_m: f64,
    seg_mass_kg: f64,
    cos0: [f64; MAX_SEGMENTS],
    sin0: [f64; MAX_SEGMENTS],
    belt: Belt,
    tread: [Tread; MAX_SEGMENTS],
    static_belt: Belt,
    static_tread: [Tread; MAX_SEGMENTS],
    static_load_n: f64,
    /// Rim centre height above a road at z = 0 at static equilibrium (m).
    static_height_m: f64,
    static_stiffness_npm: f64,
    rolling_radius_m: f64,
    theta: f64,
    /// Wheel spin rate Ω (rad/s, forward rolling positive).
    spin_rad_s: f64,
    prev_vz: f64,
    prev_vx: f64,
    started: bool,
    damping_scale: f64,
    // Scratch, sized at configure time.
    tension: [f64; MAX_SEGMENTS],
    kappa: [f64; MAX_SEGMENTS],
    fw: [f64; MAX_SEGMENTS],
    fv: [f64; MAX_SEGMENTS],
    found_w: [f64; MAX_SEGMENTS],
    found_v: [f64; MAX_SEGMENTS],
    cos_now: [f64; MAX_SEGMENTS],
    sin_now: [f64; MAX_SEGMENTS],
    /// The road along this wheel's strip ([`FlexTire::prepare_road`]).
    pub(super) strip: Option<TreadStrip>,
}

/// Rim force of one sub-step (N, on the rim, global x forward and z up).
#[derive(Clone, Copy, Debug, Default)]
struct SubOut {
    fx: f64,
    fz: f64,
    /// Moment of the foundation on the rim about the axle, in the +φ sense (N·m).
    torque: f64,
    /// Vertical force of the road on the tread elements (N, up).
    contact_fz: f64,
    contact_z_sum: f64,
    contacts: usize,
}

impl FlexTire {
    /// Builds the ring and finds its static equilibrium under `static_load_n` on a flat road
    /// (a damped settling of the ring at Ω = 0 inside a secant iteration on the rim height).
    pub fn new(p: &TireParams, static_load_n: f64) -> Self {
        let n = p.flex.segments.clamp(50, MAX_SEGMENTS);
        let belt_radius_m = p.free_radius_m - p.flex.tread_depth_m;
        let seg_len_m = 2.0 * PI * belt_radius_m / n as f64;
        let mut cos0 = [0.0; MAX_SEGMENTS];
        let mut sin0 = [0.0; MAX_SEGMENTS];
        for i in 0..n {
            let phi = 2.0 * PI * i as f64 / n as f64;
            cos0[i] = math::cos(phi);
            sin0[i] = math::sin(phi);
        }
        let mut t = Self {
            p: *p,
            n,
            belt_radius_m,
            seg_len_m,
            seg_mass_kg: p.belt_mass_kg / n as f64,
            cos0,
            sin0,
            belt: Belt::default(),
            tread: [Tread::default(); MAX_SEGMENTS],
            static_belt: Belt::default(),
            static_tread: [Tread::default(); MAX_SEGMENTS],
            static_load_n,
            static_height_m: p.free_radius_m,
            static_stiffness_npm: p.vertical_stiffness_npm,
            rolling_radius_m: p.free_radius_m,
            theta: 0.0,
            spin_rad_s: 0.0,
            prev_vz: 0.0,
            prev_vx: 0.0,
            started: false,
            damping_scale: 1.0,
            tension: [0.0; MAX_SEGMENTS],
            kappa: [0.0; MAX_SEGMENTS],
            fw: [0.0; MAX_SEGMENTS],
            fv: [0.0; MAX_SEGMENTS],
            found_w: [0.0; MAX_SEGMENTS],
            found_v: [0.0; MAX_SEGMENTS],
            cos_now: [0.0; MAX_SEGMENTS],
            sin_now: [0.0; MAX_SEGMENTS],
            strip: None,
        };
        t.find_static_equilibrium();
        t
    }

    /// The strip [`Self::prepare_road`] built, if any.
    pub fn strip(&self) -> Option<&TreadStrip> {
        self.strip.as_ref()
    }

    pub fn params(&self) -> &TireParams {
        &self.p
    }

    /// Configure time: the road this tire will run on at lateral position `v_m`, so that
    /// its steps read the tread's heights precomputed and skip the road lookups of tread
    /// elements that cannot touch it ([`TreadStrip`]; the results are the same bits with
    /// or without).
    pub fn prepare_road(&mut self, road: &RoadGrid, v_m: f64) {
        self.strip = Some(TreadStrip::new(
            road,
            v_m,
            self.p.width_m,
            self.p.tread_lines,
        ));
    }

    pub fn segments(&self) -> usize {
        self.n
    }

    /// Vertical stiffness at the static load (N/m), from the static solve.
    pub fn static_stiffness_npm(&self) -> f64 {
        self.static_stiffness_npm
    }

    /// Static deflection: free radius minus the loaded rim height (m).
    pub fn static_deflection_m(&self) -> f64 {
        self.p.free_radius_m - self.static_height_m
    }

    /// Radial deviation of segment `i` (m), for tests.
    pub fn radial_deviation_m(&self, i: usize) -> f64 {
        self.belt.w[i % self.n]
    }

    fn settle_force(&mut self, height_m: f64, duration_s: f64) -> f64 {
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-100.0, 200.0, &z).expect("flat road");
        let hs = 1e-3 / self.p.flex.substeps as f64;
        let steps = (duration_s / hs) as usize;
        self.damping_scale = 10.0;
        let mut f = 0.0;
        let tr = TreadRoad::new(&road, 0.0, self.p.width_m, 1);
        for k in 0..steps {
            let o = self.substep(&tr, 0.0, height_m, 0.0, 0.0, 0.0, 0.0, hs);
            if k + 200 >= steps {
                f += o.fz / 200.0;
            }
        }
        self.damping_scale = 1.0;
        f
    }

    fn find_static_equilibrium(&mut self) {
        let f_s = self.static_load_n;
        let kz = self.p.vertical_stiffness_npm;
        // Secant on the rim height H: F(H) = F_s.
        let mut h0 = self.p.free_radius_m - f_s / kz;
        let mut f0 = self.settle_force(h0, 0.15);
        let mut h1 = h0 - 0.002;
        let mut f1 = self.settle_force(h1, 0.1);
        for _ in 0..12 {
            let slope = (f1 - f0) / (h1 - h0);
            if !(slope < 0.0) || !slope.is_finite() {
                break;
            }
            let h2 = h1 + (f_s - f1) / slope;
            let f2 = self.settle_force(h2, 0.1);
            h0 = h1;
            f0 = f1;
            h1 = h2;
            f1 = f2;
            if (f1 - f_s).abs() < 1e-3 * f_s.max(100.0) {
                break;
            }
        }
        let slope = (f1 - f0) / (h1 - h0);
        self.static_stiffness_npm = if slope < 0.0 && slope.is_finite() {
            -slope
        } else {
            kz
        };
        self.static_height_m = h1;
        self.static_belt = self.belt;
        self.static_tread = self.tread;
        self.rolling_radius_m = self.p.free_radius_m - self.static_deflection_m() / 3.0;
    }

    pub fn settle(&mut self, road: &RoadGrid, rim: &RimMotion) {
        self.belt = self.static_belt;
        self.tread = self.static_tread;
        self.theta = 0.0;
        self.spin_rad_s = rim.speed_mps / self.rolling_radius_m;
        self.prev_vz = rim.vz_mps;
        self.prev_vx = rim.vx_mps;
        // Tread tips: positions of this instant, no penetration history (first contact).
        let tr = TreadRoad::new(road, rim.v_m, self.p.width_m, self.p.tread_lines);
        let zc = self.static_height_m + rim.z_m;
        let xc = rim.u_m + rim.x_m;
        for i in 0..self.n {
            let (c, s) = (self.cos0[i], self.sin0[i]);
            let r_tip = self.belt_radius_m + self.belt.w[i] + self.p.flex.tread_depth_m;
            let x = xc + r_tip * s + self.belt.v[i] * c;
            let z = zc - r_tip * c + self.belt.v[i] * s;
            self.tread[i].x_tip_prev = x;
            self.tread[i].pen_prev = if c > 0.0 { tr.height_m(x) - z } else { -1.0 };
        }
        self.started = true;
    }

    /// One sub-step with the rim centre at (`xc`, `zc`) moving at (`vxc`, `vzc`), rim frame
    /// acceleration (`ax`, `az`), and the rim turned by `self.theta`.
    #[allow(clippy::too_many_arguments)]
    fn substep(
        &mut self,
        tr: &TreadRoad,
        xc: f64,
        zc: f64,
        _vxc: f64,
        _vzc: f64,
        ax: f64,
        az: f64,
        hs: f64,
    ) -> SubOut {
        let n = self.n;
        let fp = self.p.flex;
        let (l, r, m) = (self.seg_len_m, self.belt_radius_m, self.seg_mass_kg);
        let ds = self.damping_scale;
        let (ct, st) = (math::cos(self.theta), math::sin(self.theta));
        let kr = fp.radial_stiffness_npm2 * l;
        let cr = fp.radial_damping_nspm2 * l * ds;
        let kt = fp.tangential_stiffness_npm2 * l;
        let ctd = fp.tangential_damping_nspm2 * l * ds;
        let ea = fp.membrane_stiffness_n;
        let ei = fp.bending_stiffness_nm2;
        let k_tread = fp.tread_stiffness_npm;
        let c_tread = fp.tread_damping_nspm * ds;
        let k_tt = TANGENTIAL_TREAD_RATIO * k_tread;
        let d = fp.tread_depth_m;
        // Reciprocals once per sub-step: a division costs several multiplications, and the
        // segment loops below would otherwise do nine per segment.
        let (inv_l, inv_r) = (1.0 / l, 1.0 / r);
        let (inv_l2, inv_r2, half_inv_r) = (1.0 / (l * l), 1.0 / (r * r), 0.5 / r);
        let (inv_hs, hs_per_m) = (1.0 / hs, hs / m);
        // Membrane tension and curvature change (ring closes on itself): the ends wrap,
        // the interior runs over shifted slices (no index arithmetic, no bounds checks).
        let b = &mut self.belt;
        let (w, v) = (&b.w[..n], &b.v[..n]);
        let strain =
            |vi: f64, vj: f64, wi: f64, wj: f64| (vj - vi) * inv_l + 0.5 * (wi + wj) * inv_r;
        let curvature = |wh: f64, wi: f64, wj: f64| (wh - 2.0 * wi + wj) * inv_l2 + wi * inv_r2;
        {
            let t = &mut self.tension[..n];
            for (ti, ((vi, vj), (wi, wj))) in t[..n - 1].iter_mut().zip(
                v[..n - 1]
                    .iter()
                    .zip(&v[1..])
                    .zip(w[..n - 1].iter().zip(&w[1..])),
            ) {
                *ti = ea * strain(*vi, *vj, *wi, *wj);
            }
            t[n - 1] = ea * strain(v[n - 1], v[0], w[n - 1], w[0]);
            let k = &mut self.kappa[..n];
            k[0] = curvature(w[n - 1], w[0], w[1]);
            for (ki, ((wh, wi), wj)) in k[1..n - 1]
                .iter_mut()
                .zip(w[..n - 2].iter().zip(&w[1..n - 1]).zip(&w[2..]))
            {
                *ki = curvature(*wh, *wi, *wj);
            }
            k[n - 1] = curvature(w[n - 2], w[n - 1], w[0]);
        }
        // The elastic and inertial forces on every segment, and the foundation's reaction
        // on the rim. `c`, `s`: the current angle φ = φ₀ − θ from the downward vertical,
        // positive forward.
        let (t, k) = (&self.tension[..n], &self.kappa[..n]);
        let (cos_a, sin_a) = (&mut self.cos_now[..n], &mut self.sin_now[..n]);
        let (fnd_w, fnd_v) = (&mut self.found_w[..n], &mut self.found_v[..n]);
        let (fw, fv) = (&mut self.fw[..n], &mut self.fv[..n]);
        let (cos0, sin0) = (&self.cos0[..n], &self.sin0[..n]);
        let (bw, bwd, bv, bvd) = (&b.w[..n], &b.wd[..n], &b.v[..n], &b.vd[..n]);
        // One segment's forces from its own state and its neighbours' tension and curvature
        // (`h` before, `j` after): a macro, not a closure, so that the interior loop inlines
        // it and vectorizes; the wrapped ends use the same expressions.
        macro_rules! forces {
            ($c0:expr, $s0:expr, $w:expr, $wd:expr, $v:expr, $vd:expr,
             $ti:expr, $th:expr, $kh:expr, $ki:expr, $kj:expr) => {{
                let c = $c0 * ct + $s0 * st;
                let s = $s0 * ct - $c0 * st;
                let found_w = kr * $w + cr * $wd;
                let found_v = kt * $v + ctd * $vd;
                let fwi = -found_w
                    - l * ($ti + $th) * half_inv_r
                    - ei * l * (($kh - 2.0 * $ki + $kj) * inv_l2 + $ki * inv_r2);
                let fvi = -found_v + $ti - $th;
                // Inertial force of the rim frame: −m a projected on e_r = (s, −c),
                // e_t = (c, s).
                (
                    c,
                    s,
                    found_w,
                    found_v,
                    fwi - m * (ax * s - az * c),
                    fvi - m * (ax * c + az * s),
                )
            }};
        }
        macro_rules! at {
            ($i:expr, $h:expr, $j:expr) => {{
                let (i, h, j) = ($i, $h, $j);
                (cos_a[i], sin_a[i], fnd_w[i], fnd_v[i], fw[i], fv[i]) = forces!(
                    cos0[i], sin0[i], bw[i], bwd[i], bv[i], bvd[i], t[i], t[h], k[h], k[i], k[j]
                );
            }};
        }
        at!(0, n - 1, 1);
        at!(n - 1, n - 2, 0);
        // The interior, over slices of one length (so no bounds checks remain in the loop).
        {
            let len = n - 2;
            let (c0, s0) = (&cos0[1..n - 1], &sin0[1..n - 1]);
            let (w1, wd1, v1, vd1) = (&bw[1..n - 1], &bwd[1..n - 1], &bv[1..n - 1], &bvd[1..n - 1]);
            let (th, ti) = (&t[..len], &t[1..n - 1]);
            let (kh, ki, kj) = (&k[..len], &k[1..n - 1], &k[2..n]);
            let (oc, os) = (&mut cos_a[1..n - 1], &mut sin_a[1..n - 1]);
            let (ow, ov) = (&mut fnd_w[1..n - 1], &mut fnd_v[1..n - 1]);
            let (ofw, ofv) = (&mut fw[1..n - 1], &mut fv[1..n - 1]);
            // `forces!` in four passes of few streams each: each pass vectorizes (SSE2),
            // the expressions and so the bits are the macro's.
            for x in 0..len {
                oc[x] = c0[x] * ct + s0[x] * st;
                os[x] = s0[x] * ct - c0[x] * st;
            }
            for x in 0..len {
                ow[x] = kr * w1[x] + cr * wd1[x];
                ov[x] = kt * v1[x] + ctd * vd1[x];
            }
            for x in 0..len {
                let fwi = -ow[x]
                    - l * (ti[x] + th[x]) * half_inv_r
                    - ei * l * ((kh[x] - 2.0 * ki[x] + kj[x]) * inv_l2 + ki[x] * inv_r2);
                ofw[x] = fwi - m * (ax * os[x] - az * oc[x]);
            }
            for x in 0..len {
                let fvi = -ov[x] + ti[x] - th[x];
                ofv[x] = fvi - m * (ax * oc[x] + az * os[x]);
            }
        }
        let mut out = SubOut::default();
        // Reaction on the rim (global): foundation force along e_r and e_t, summed in
        // segment order.
        for i in 0..n {
            let (c, s) = (cos_a[i], sin_a[i]);
            out.fx += fnd_w[i] * s + fnd_v[i] * c;
            out.fz += -fnd_w[i] * c + fnd_v[i] * s;
            out.torque += fnd_v[i] * r;
        }
        // Tread elements on the raw road (lower half of the ring only).
        for i in 0..n {
            let (c, s) = (cos_a[i], sin_a[i]);
            let seg = &mut self.tread[i];
            if !(c > 0.2) {
                seg.pen_prev = -1.0;
                seg.bristle = 0.0;
                continue;
            }
            let r_tip = r + b.w[i] + d;
            let x = xc + r_tip * s + b.v[i] * c;
            let z = zc - r_tip * c + b.v[i] * s;
            if let Some(e) = tr.strip()
                && z > e.max_height_m(tr.road, x)
            {
                // Above every road height it could read: no contact, as the lookup
                // would have found (any penetration ≤ 0 is "free" for the next step).
                seg.x_tip_prev = x;
                seg.pen_prev = -1.0;
                seg.bristle = 0.0;
                continue;
            }
            let hx = tr.height_m(x);
            let pen = hx - z;
            let v_slide = (x - seg.x_tip_prev) * inv_hs;
            seg.x_tip_prev = x;
            if pen > 0.0 {
                let mut fnorm = k_tread * pen;
                if pen > d {
                    fnorm += (BOTTOMING_FACTOR - 1.0) * k_tread * (pen - d);
                }
                if seg.pen_prev > 0.0 {
                    fnorm += c_tread * (pen - seg.pen_prev) * inv_hs;
                }
                if fnorm < 0.0 {
                    fnorm = 0.0;
                }
                let slope = (tr.height_m(x + 0.005) - tr.height_m(x - 0.005)) / 0.01;
                let inv = 1.0 / math::sqrt(1.0 + slope * slope);
                // Bristle: sticks with the road, slides beyond μ F_n.
                seg.bristle += v_slide * hs;
                let cap = fp.friction * fnorm / k_tt;
                if seg.bristle > cap {
                    seg.bristle = cap;
                } else if seg.bristle < -cap {
                    seg.bristle = -cap;
                }
                let ff = -k_tt * seg.bristle;
                let gx = (-slope * fnorm + ff) * inv;
                let gz = (fnorm + slope * ff) * inv;
                fw[i] += gx * s - gz * c;
                fv[i] += gx * c + gz * s;
                out.contact_fz += gz;
                out.contact_z_sum += hx;
                out.contacts += 1;
            } else {
                seg.bristle = 0.0;
            }
            seg.pen_prev = pen;
        }
        // Symplectic Euler.
        let (wd, vd) = (&mut b.wd[..n], &mut b.vd[..n]);
        for (wdi, fwi) in wd.iter_mut().zip(fw.iter()) {
            *wdi += hs_per_m * fwi;
        }
        for (vdi, fvi) in vd.iter_mut().zip(fv.iter()) {
            *vdi += hs_per_m * fvi;
        }
        for (wi, wdi) in b.w[..n].iter_mut().zip(wd.iter()) {
            *wi += hs * wdi;
        }
        for (vi, vdi) in b.v[..n].iter_mut().zip(vd.iter()) {
            *vi += hs * vdi;
        }
        out
    }

    pub fn step(&mut self, road: &RoadGrid, rim: &RimMotion, dt_s: f64) -> TireOutput {
        if !self.started {
            self.settle(road, rim);
        }
        // Moved out and back (no allocation): the sub-steps borrow self mutably.
        let strip = self.strip.take();
        let tr = TreadRoad::with_strip(
            road,
            rim.v_m,
            self.p.width_m,
            self.p.tread_lines,
            strip.as_ref(),
        );
        let ns = self.p.flex.substeps.max(4);
        let hs = dt_s / ns as f64;
        let az = (rim.vz_mps - self.prev_vz) / dt_s;
        let ax = (rim.vx_mps - self.prev_vx) / dt_s;
        self.prev_vz = rim.vz_mps;
        self.prev_vx = rim.vx_mps;
        let (mut fx, mut fz, mut fc, mut cz, mut nc) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for k in 0..ns {
            let t_rel = (k as f64 + 0.5) * hs - 0.5 * dt_s;
            let zc = self.static_height_m + rim.z_m + rim.vz_mps * t_rel;
            let xc = rim.u_m + rim.x_m + (rim.speed_mps + rim.vx_mps) * t_rel;
            let o = self.substep(
                &tr,
                xc,
                zc,
                rim.speed_mps + rim.vx_mps,
                rim.vz_mps,
                ax,
                az,
                hs,
            );
            // Free wheel spin: the foundation's moment turns the rim (θ grows forward, the
            // +φ sense is backward), so the wheel finds its free-rolling speed itself.
            self.spin_rad_s -= hs * o.torque / self.p.wheel_inertia_kgm2;
            self.theta += self.spin_rad_s * hs;
            if self.theta > 2.0 * PI {
                self.theta -= 2.0 * PI;
            } else if self.theta < -2.0 * PI {
                self.theta += 2.0 * PI;
            }
            fx += o.fx;
            fz += o.fz;
            fc += o.contact_fz;
            cz += o.contact_z_sum;
            nc += o.contacts;
        }
        let inv = 1.0 / ns as f64;
        let contact = if nc > 0 {
            cz / nc as f64
        } else {
            tr.height_m(rim.u_m + rim.x_m)
        };
        self.strip = strip;
        TireOutput {
            fz_n: fz * inv,
            contact_fz_n: fc * inv,
            fx_n: fx * inv,
            contact_height_m: contact,
            deflection_m: self.p.free_radius_m - (self.static_height_m + rim.z_m - contact),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn static_equilibrium_carries_the_load_with_a_tire_like_stiffness() {
        let p = TireParams::default();
        let t = FlexTire::new(&p, 4000.0);
        assert!(t.segments() >= 50);
        let k = t.static_stiffness_npm();
        // Emergent from foundation, bending and tread: within ±30 % of the 230 kN/m class.
        assert!((160e3..300e3).contains(&k), "flex static stiffness {k}");
        let defl = t.static_deflection_m();
        assert!(defl > 0.01 && defl < 0.03, "{defl}");
        // Rolling at 50 km/h on a flat road keeps the static load within 5 % (the rotating
        // ring is slightly softer than the standing one; no centrifugal stiffening is
        // modelled), and the free-spinning wheel sees only a rolling resistance
        // (|F_x| < 1.5 % of F_z) instead of a drive or brake force.
        let z = [0.0f32; 2];
        let road = RoadGrid::track(-100.0, 500.0, &z).unwrap();
        let mut t = t;
        let mut rim = RimMotion {
            speed_mps: 13.9,
            ..Default::default()
        };
        t.settle(&road, &rim);
        let (mut f, mut fx) = (0.0, 0.0);
        for k in 0..400 {
            rim.u_m = 13.9 * k as f64 * 1e-3;
            let o = t.step(&road, &rim, 1e-3);
            if k >= 200 {
                f += o.fz_n / 200.0;
                fx += o.fx_n / 200.0;
            }
        }
        assert!((f - 4000.0).abs() < 0.05 * 4000.0, "rolling mean {f}");
        assert!(fx < 0.0 && fx.abs() < 0.015 * f, "rolling resistance {fx}");
    }

    #[test]
    fn vertical_belt_mode_in_the_air_is_as_parameterized() {
        // Rigid translation of the ring loads the foundation with (k_r + k_t)·π·R_b.
        let p = TireParams::default();
        let mut t = FlexTire::new(&p, 0.0);
        let z = [-1.0f32; 2];
        let road = RoadGrid::track(-100.0, 200.0, &z).unwrap();
        let rim = RimMotion::default();
        t.settle(&road, &rim);
        for i in 0..t.n {
            // Displace the ring downward by 1 mm: w = 1e-3·cos φ, v = −1e-3·sin φ.
            t.belt.w[i] = 1e-3 * t.cos0[i];
            t.belt.v[i] = -1e-3 * t.sin0[i];
            t.belt.wd[i] = 0.0;
            t.belt.vd[i] = 0.0;
        }
        let mut fz = [0.0f64; 300];
        for f in fz.iter_mut() {
            *f = t.step(&road, &rim, 1e-3).fz_n;
        }
        let crossings = fz
            .windows(2)
            .filter(|w| w[0].signum() != w[1].signum())
            .count();
        let f_meas = crossings as f64 / 2.0 / 0.3;
        let rb = t.belt_radius_m;
        let k = (p.flex.radial_stiffness_npm2 + p.flex.tangential_stiffness_npm2) * PI * rb;
        let f_exp = (k / p.belt_mass_kg).sqrt() / (2.0 * PI);
        assert!((f_meas - f_exp).abs() < 0.05 * f_exp, "{f_meas} vs {f_exp}");
    }
}
