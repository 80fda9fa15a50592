//! `damage.png`: the component's outer surface coloured by fatigue damage on a logarithmic
//! scale, blue (harmless) to red (critical), hot spots numbered, in the look of the seed's
//! Fig. 5.14 (the LCA coloured by its FEMFAT result).
//!
//! The picture is an orthographic view: face on to the plane of the component's two largest
//! extents (a flat part such as an LCA is seen from above), tilted by [`TILT_DEG`] so its
//! thickness shows. The boundary faces of the hexahedra are painted far to near (painter's
//! algorithm) with light shading by their normal; beams are drawn as thick lines. A mesh
//! without cells (imported matrices) is drawn as coloured points.

use super::vtu::Cells;
use super::{PlotError, write_png};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Tilt of the view out of the component's main plane (degrees).
pub const TILT_DEG: f64 = 30.0;

/// Colour of `t` in [0, 1] on a blue–cyan–green–yellow–red scale.
pub fn heat_colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let stops = [
        (0.0, (0, 0, 200)),
        (0.25, (0, 190, 230)),
        (0.5, (0, 200, 60)),
        (0.75, (240, 220, 0)),
        (1.0, (220, 0, 0)),
    ];
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
            return RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2));
        }
    }
    RGBColor(220, 0, 0)
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The orthographic camera: screen axes `u` (right), `v` (up), depth `d` toward the viewer,
/// and the map to pixels with equal scale on both screen axes.
#[derive(Clone, Copy, Debug)]
pub struct View {
    pub e_u: [f64; 3],
    pub e_v: [f64; 3],
    pub e_d: [f64; 3],
    centre: [f64; 3],
    px_per_m: f64,
    px_centre: (f64, f64),
    /// Names of the world axes along `e_u` and (mostly) `e_v`.
    pub axes: (usize, usize),
}

impl View {
    /// A view of `points` fitted into a `size` pixel area with `margin` pixels around.
    pub fn fit(points: &[[f64; 3]], size: (u32, u32), margin: f64) -> View {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let ext: [f64; 3] = std::array::from_fn(|a| hi[a] - lo[a]);
        let drop = (0..3)
            .min_by(|&a, &b| ext[a].total_cmp(&ext[b]).then(b.cmp(&a)))
            .unwrap_or(2);
        let (ax, ay) = match drop {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let unit = |a: usize| std::array::from_fn(|i| if i == a { 1.0 } else { 0.0 });
        let e_u: [f64; 3] = unit(ax);
        // The third axis, signed so that (e_u, e_ay, e_az) is right-handed.
        let e_az = cross(e_u, unit(ay));
        let th = TILT_DEG.to_radians();
        let e_v: [f64; 3] = std::array::from_fn(|i| th.cos() * unit(ay)[i] + th.sin() * e_az[i]);
        let e_d = cross(e_u, e_v);
        let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
        let (mut umax, mut vmax) = (0.0f64, 0.0f64);
        for p in points {
            let r = sub(*p, centre);
            umax = umax.max(dot(r, e_u).abs());
            vmax = vmax.max(dot(r, e_v).abs());
        }
        let w = (size.0 as f64 - 2.0 * margin).max(1.0);
        let h = (size.1 as f64 - 2.0 * margin).max(1.0);
        let px_per_m = (0.5 * w / umax.max(1e-9)).min(0.5 * h / vmax.max(1e-9));
        View {
            e_u,
            e_v,
            e_d,
            centre,
            px_per_m,
            px_centre: (0.5 * size.0 as f64, 0.5 * size.1 as f64),
            axes: (ax, ay),
        }
    }

    /// Pixel position of a point (pixel rows grow downward).
    pub fn px(&self, p: [f64; 3]) -> (i32, i32) {
        let r = sub(p, self.centre);
        (
            (self.px_centre.0 + self.px_per_m * dot(r, self.e_u)).round() as i32,
            (self.px_centre.1 - self.px_per_m * dot(r, self.e_v)).round() as i32,
        )
    }

    /// Distance toward the viewer.
    pub fn depth(&self, p: [f64; 3]) -> f64 {
        dot(sub(p, self.centre), self.e_d)
    }
}

/// Log-scale mapping of damage to [0, 1]: the largest damage down 6 decades (or to the
/// smallest positive value, at least one decade).
#[derive(Clone, Copy, Debug)]
pub struct LogScale {
    pub lo: f64,
    pub hi: f64,
}

impl LogScale {
    pub fn of(damage: &[f64]) -> LogScale {
        let dmax = damage.iter().copied().fold(0.0f64, f64::max);
        let dmin_pos = damage
            .iter()
            .copied()
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min);
        if dmax > 0.0 {
            let hi = dmax.log10();
            LogScale {
                lo: dmin_pos.log10().max(hi - 6.0).min(hi - 1.0),
                hi,
            }
        } else {
            LogScale { lo: -1.0, hi: 0.0 }
        }
    }

    /// Position of `d` on the scale; zero damage sits at the bottom.
    pub fn t(&self, d: f64) -> f64 {
        if d > 0.0 {
            ((d.log10() - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

fn shade(c: RGBColor, f: f64) -> RGBColor {
    let m = |x: u8| (x as f64 * f).round().clamp(0.0, 255.0) as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// Size of the component picture (pixels); the colour bar and the hot-spot table are to its
/// right, the caption below.
const MAIN: (u32, u32) = (960, 760);
const TITLE_PX: u32 = 40;
const BAR_PX: u32 = 130;
const TABLE_PX: u32 = 330;
const CAPTION_LINE_PX: u32 = 20;
/// Faces are painted as `SUBDIV`² bilinear sub-quads (triangles: `SUBDIV`² sub-triangles), each
/// coloured by the damage interpolated at its centre, so a hot node shows its own colour
/// near it instead of being averaged away with the face's cooler corners.
const SUBDIV: usize = 3;

/// Which side of the component's main plane the camera is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Above,
    Below,
}

impl Side {
    fn name(self) -> &'static str {
        match self {
            Side::Above => "seen from above",
            Side::Below => "seen from below",
        }
    }
}

/// A surface polygon: 3 or 4 node indices.
#[derive(Clone, Copy, Debug)]
struct Poly {
    nodes: [usize; 4],
    n: usize,
}

impl Poly {
    fn nodes(&self) -> &[usize] {
        &self.nodes[..self.n]
    }
}

/// The surface the camera sees: the boundary faces of the hexahedra and the surface
/// triangles (of tetrahedra, wedges and shells) the cells carry.
fn surface_polys(cells: Cells) -> Vec<Poly> {
    let hexes: Vec<[usize; 8]> = cells
        .hex8
        .chunks_exact(8)
        .map(|c| std::array::from_fn(|i| c[i] as usize))
        .collect();
    let mut polys: Vec<Poly> = crate::cb::component::boundary_faces(&hexes)
        .into_iter()
        .map(|f| Poly { nodes: f, n: 4 })
        .collect();
    polys.extend(cells.tri3.chunks_exact(3).map(|t| Poly {
        nodes: [t[0] as usize, t[1] as usize, t[2] as usize, 0],
        n: 3,
    }));
    polys
}

fn point_in_polygon(p: (f64, f64), poly: &[(f64, f64)]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (xi, yi) = poly[i];
        let (xj, yj) = poly[j];
        if (yi > p.1) != (yj > p.1) && p.0 < (xj - xi) * (p.1 - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

impl View {
    /// As [`View::fit`], from `side` of the component's main plane: `Below` turns the camera
    /// half a turn about the screen's horizontal axis.
    pub fn fit_from(points: &[[f64; 3]], size: (u32, u32), margin: f64, side: Side) -> View {
        let mut v = View::fit(points, size, margin);
        if side == Side::Below {
            v.e_v = v.e_v.map(|x| -x);
            v.e_d = v.e_d.map(|x| -x);
        }
        v
    }

    /// Whether node `k` is seen: no surface polygon without it covers its pixel from nearer.
    fn sees(&self, points: &[[f64; 3]], polys: &[Poly], k: usize, eps_m: f64) -> bool {
        let pk = points[k];
        let (xk, yk) = (
            dot(sub(pk, self.centre), self.e_u),
            dot(sub(pk, self.centre), self.e_v),
        );
        let dk = self.depth(pk);
        !polys.iter().any(|p| {
            if p.nodes().contains(&k) {
                return false;
            }
            let mean_d = p
                .nodes()
                .iter()
                .map(|&a| self.depth(points[a]))
                .sum::<f64>()
                / p.n as f64;
            if mean_d <= dk + eps_m {
                return false;
            }
            let sc: Vec<(f64, f64)> = p
                .nodes()
                .iter()
                .map(|&a| {
                    let r = sub(points[a], self.centre);
                    (dot(r, self.e_u), dot(r, self.e_v))
                })
                .collect();
            point_in_polygon((xk, yk), &sc)
        })
    }
}

/// The views to draw: the side that sees the hottest spot (and most of the others), and the
/// other side too when it sees hot spots the first does not. Returns (side, seen per hot spot).
fn choose_views(
    points: &[[f64; 3]],
    polys: &[Poly],
    hot_spots: &[usize],
    size: (u32, u32),
) -> Vec<(Side, Vec<bool>)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let diag = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
    let eps = 1e-3 * diag.max(1e-9);
    let seen = |side| -> Vec<bool> {
        let v = View::fit_from(points, size, 40.0, side);
        hot_spots
            .iter()
            .map(|&k| v.sees(points, polys, k, eps))
            .collect()
    };
    let above = seen(Side::Above);
    if polys.is_empty() || hot_spots.is_empty() {
        return vec![(Side::Above, above)];
    }
    let below = seen(Side::Below);
    let score = |s: &[bool]| {
        s.iter()
            .enumerate()
            .map(|(i, &v)| if v { if i == 0 { 100 } else { 1 } } else { 0 })
            .sum::<usize>()
    };
    let (first, second) = if score(&below) > score(&above) {
        ((Side::Below, below), (Side::Above, above))
    } else {
        ((Side::Above, above), (Side::Below, below))
    };
    let adds = first.1.iter().zip(&second.1).any(|(a, b)| !a && *b);
    if adds {
        vec![first, second]
    } else {
        vec![first]
    }
}

/// Paints the component into `area` from `side` and returns the view. Hot spots whose
/// `seen` flag is set get their numbered marker.
fn render_component(
    area: &DrawingArea<BitMapBackend, Shift>,
    points: &[[f64; 3]],
    cells: Cells,
    damage: &[f64],
    hot_spots: &[usize],
    scale: LogScale,
    side: Side,
    seen: &[bool],
) -> Result<View, PlotError> {
    let what = "damage.png";
    let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
    let (w, h) = area.dim_in_pixel();
    let view = View::fit_from(points, (w, h), 40.0, side);
    let polys = surface_polys(cells);
    enum Prim {
        Face(Poly),
        Line([usize; 2]),
        Point(usize),
    }
    let mut prims: Vec<(f64, Prim)> = Vec::with_capacity(polys.len() + cells.line2.len() / 2);
    for f in polys {
        let d = f
            .nodes()
            .iter()
            .map(|&a| view.depth(points[a]))
            .sum::<f64>()
            / f.n as f64;
        prims.push((d, Prim::Face(f)));
    }
    for l in cells.line2.chunks_exact(2) {
        let l = [l[0] as usize, l[1] as usize];
        let d = 0.5 * (view.depth(points[l[0]]) + view.depth(points[l[1]]));
        prims.push((d, Prim::Line(l)));
    }
    if prims.is_empty() {
        for k in 0..points.len() {
            prims.push((view.depth(points[k]), Prim::Point(k)));
        }
    }
    // Far to near; ties in input order (deterministic).
    prims.sort_by(|a, b| a.0.total_cmp(&b.0));
    let outline = prims.len() <= 6000;
    let radius = if points.len() > 20000 {
        2
    } else if points.len() > 2000 {
        3
    } else {
        4
    };
    // Light from the viewer's upper left.
    let light = {
        let l: [f64; 3] =
            std::array::from_fn(|i| 0.8 * view.e_d[i] + 0.4 * view.e_v[i] - 0.3 * view.e_u[i]);
        let n = dot(l, l).sqrt();
        l.map(|x| x / n)
    };
    let mean_t = |nodes: &[usize]| {
        nodes.iter().map(|&a| scale.t(damage[a])).sum::<f64>() / nodes.len() as f64
    };
    let lerp3 = |a: [f64; 3], b: [f64; 3], t: f64| -> [f64; 3] {
        std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
    };
    for (_, p) in &prims {
        match p {
            Prim::Face(f) => {
                let q: Vec<[f64; 3]> = f.nodes().iter().map(|&a| points[a]).collect();
                let t: Vec<f64> = f.nodes().iter().map(|&a| scale.t(damage[a])).collect();
                let n = if f.n == 4 {
                    cross(sub(q[2], q[0]), sub(q[3], q[1]))
                } else {
                    cross(sub(q[1], q[0]), sub(q[2], q[0]))
                };
                let nn = dot(n, n).sqrt();
                let lambert = if nn > 0.0 {
                    dot(n, light).abs() / nn
                } else {
                    1.0
                };
                let light_f = 0.55 + 0.45 * lambert;
                let m = SUBDIV as f64;
                if f.n == 4 {
                    // Bilinear sub-quads in the face's natural coordinates (r, s) ∈ [0, 1]².
                    let at = |r: f64, s: f64| {
                        let a = lerp3(q[0], q[1], r);
                        let b = lerp3(q[3], q[2], r);
                        lerp3(a, b, s)
                    };
                    let t_at = |r: f64, s: f64| {
                        (1.0 - r) * (1.0 - s) * t[0]
                            + r * (1.0 - s) * t[1]
                            + r * s * t[2]
                            + (1.0 - r) * s * t[3]
                    };
                    for i in 0..SUBDIV {
                        for j in 0..SUBDIV {
                            let (r0, r1) = (i as f64 / m, (i + 1) as f64 / m);
                            let (s0, s1) = (j as f64 / m, (j + 1) as f64 / m);
                            let c =
                                shade(heat_colour(t_at(0.5 * (r0 + r1), 0.5 * (s0 + s1))), light_f);
                            let poly: Vec<(i32, i32)> = [(r0, s0), (r1, s0), (r1, s1), (r0, s1)]
                                .iter()
                                .map(|&(r, s)| view.px(at(r, s)))
                                .collect();
                            area.draw(&Polygon::new(poly, c.filled()))
                                .map_err(|e| err(&e))?;
                        }
                    }
                } else {
                    // Sub-triangles of a barycentric grid, SUBDIV per edge.
                    let at = |i: usize, j: usize| {
                        let (b1, b2) = (i as f64 / m, j as f64 / m);
                        let b0 = 1.0 - b1 - b2;
                        let p: [f64; 3] =
                            std::array::from_fn(|k| b0 * q[0][k] + b1 * q[1][k] + b2 * q[2][k]);
                        (p, b0 * t[0] + b1 * t[1] + b2 * t[2])
                    };
                    for i in 0..SUBDIV {
                        for j in 0..SUBDIV - i {
                            let mut tris = vec![[at(i, j), at(i + 1, j), at(i, j + 1)]];
                            if i + j + 1 < SUBDIV {
                                tris.push([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]);
                            }
                            for tri in tris {
                                let tc = (tri[0].1 + tri[1].1 + tri[2].1) / 3.0;
                                let c = shade(heat_colour(tc), light_f);
                                let poly: Vec<(i32, i32)> =
                                    tri.iter().map(|(p, _)| view.px(*p)).collect();
                                area.draw(&Polygon::new(poly, c.filled()))
                                    .map_err(|e| err(&e))?;
                            }
                        }
                    }
                }
                if outline {
                    let c = shade(heat_colour(mean_t(f.nodes())), light_f);
                    let mut ring: Vec<(i32, i32)> = q.iter().map(|&x| view.px(x)).collect();
                    ring.push(ring[0]);
                    area.draw(&PathElement::new(ring, shade(c, 0.6).stroke_width(1)))
                        .map_err(|e| err(&e))?;
                }
            }
            Prim::Line(l) => {
                let c = heat_colour(mean_t(l));
                let seg = vec![view.px(points[l[0]]), view.px(points[l[1]])];
                area.draw(&PathElement::new(seg, c.stroke_width(6)))
                    .map_err(|e| err(&e))?;
            }
            Prim::Point(k) => {
                let c = if damage[*k] > 0.0 {
                    heat_colour(scale.t(damage[*k]))
                } else {
                    RGBColor(190, 190, 190)
                };
                area.draw(&Circle::new(view.px(points[*k]), radius, c.filled()))
                    .map_err(|e| err(&e))?;
            }
        }
    }
    draw_markers(area, &view, points, hot_spots, seen, |k| {
        heat_colour(scale.t(damage[k]))
    })?;
    // Axis triad in the lower left corner, and the side the camera is on.
    let names = ["x", "y", "z"];
    let o = (50, h as i32 - 50);
    for (a, name) in names.iter().enumerate() {
        let e: [f64; 3] = std::array::from_fn(|i| if i == a { 1.0 } else { 0.0 });
        let tip = (
            o.0 + (35.0 * dot(e, view.e_u)).round() as i32,
            o.1 - (35.0 * dot(e, view.e_v)).round() as i32,
        );
        if tip == o {
            continue;
        }
        area.draw(&PathElement::new(vec![o, tip], BLACK.stroke_width(2)))
            .map_err(|e| err(&e))?;
        area.draw(&Text::new(
            name.to_string(),
            (tip.0 + 3, tip.1 - 8),
            ("sans-serif", 15).into_font().color(&BLACK),
        ))
        .map_err(|e| err(&e))?;
    }
    area.draw(&Text::new(
        side.name().to_string(),
        (100, h as i32 - 30),
        ("sans-serif", 15).into_font().color(&BLACK),
    ))
    .map_err(|e| err(&e))?;
    Ok(view)
}

/// Numbered hot-spot markers: a ring on the node and its number in a white box, placed
/// clear of the numbers already drawn (hot spots cluster), with a leader line when moved
/// away from the ring.
fn draw_markers(
    area: &DrawingArea<BitMapBackend, Shift>,
    view: &View,
    points: &[[f64; 3]],
    hot_spots: &[usize],
    seen: &[bool],
    node_colour: impl Fn(usize) -> RGBColor,
) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError::new("damage.png", e);
    let (w, h) = area.dim_in_pixel();
    let font = ("sans-serif", 16).into_font().color(&BLACK);
    let rings: Vec<(i32, i32)> = hot_spots
        .iter()
        .zip(seen)
        .filter(|(_, s)| **s)
        .map(|(&k, _)| view.px(points[k]))
        .collect();
    let mut boxes: Vec<(i32, i32, i32, i32)> = Vec::new();
    let overlaps = |b: (i32, i32, i32, i32), o: (i32, i32, i32, i32)| {
        b.0 < o.2 && o.0 < b.2 && b.1 < o.3 && o.1 < b.3
    };
    for (rank, (&k, &s)) in hot_spots.iter().zip(seen).enumerate() {
        if !s {
            continue;
        }
        let p = view.px(points[k]);
        // The node's own colour inside the ring: a hot node among cooler neighbours shows
        // the colour bar's top, which the interpolated faces around it do not reach.
        area.draw(&Circle::new(p, 6, node_colour(k).filled()))
            .map_err(|e| err(&e))?;
        area.draw(&Circle::new(p, 7, BLACK.stroke_width(2)))
            .map_err(|e| err(&e))?;
        let label = format!("{}", rank + 1);
        let (tw, th) = area
            .estimate_text_size(&label, &font)
            .map_err(|e| err(&e))?;
        let (bw, bh) = (tw as i32 + 6, th as i32 + 4);
        let mut placed = None;
        'search: for r in [16, 26, 38, 52, 70, 90] {
            for a in 0..12 {
                // Up-right first, then round the clock.
                let ang = std::f64::consts::FRAC_PI_4 - a as f64 * std::f64::consts::PI / 6.0;
                let cx = p.0 + (r as f64 * ang.cos()).round() as i32;
                let cy = p.1 - (r as f64 * ang.sin()).round() as i32;
                let b = (cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2);
                let inside = b.0 >= 2 && b.1 >= 2 && b.2 < w as i32 - 2 && b.3 < h as i32 - 2;
                let clear = !boxes.iter().any(|o| overlaps(b, *o))
                    && !rings
                        .iter()
                        .any(|q| overlaps(b, (q.0 - 8, q.1 - 8, q.0 + 8, q.1 + 8)));
                if inside && clear {
                    placed = Some((b, r));
                    break 'search;
                }
            }
        }
        // Crowded beyond all candidates: up-right of the ring, as before.
        let (b, r) = placed.unwrap_or(((p.0 + 10, p.1 - 26, p.0 + 10 + bw, p.1 - 26 + bh), 16));
        if r > 16 {
            let c = ((b.0 + b.2) / 2, (b.1 + b.3) / 2);
            area.draw(&PathElement::new(vec![p, c], BLACK.stroke_width(1)))
                .map_err(|e| err(&e))?;
        }
        area.draw(&Rectangle::new([(b.0, b.1), (b.2, b.3)], WHITE.filled()))
            .map_err(|e| err(&e))?;
        area.draw(&Rectangle::new(
            [(b.0, b.1), (b.2, b.3)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(&e))?;
        area.draw(&Text::new(label, (b.0 + 3, b.1 + 2), font.clone()))
            .map_err(|e| err(&e))?;
        boxes.push(b);
    }
    Ok(())
}

/// Draws the damage picture. `cells` are the component's FE cells (may be empty);
/// `hot_spots` are node indices, most damaged first; `caption` lines (material, S-N curve,
/// event) are printed under the picture.
pub fn draw_damage_png(
    path: &Path,
    title: &str,
    caption: &[String],
    points: &[[f64; 3]],
    cells: Cells,
    damage: &[f64],
    hot_spots: &[usize],
) -> Result<(), PlotError> {
    let what = "damage.png";
    if points.is_empty() || points.len() != damage.len() {
        return Err(PlotError::new(
            what,
            format!(
                "{} points with {} damage values",
                points.len(),
                damage.len()
            ),
        ));
    }
    let n = points.len();
    if !cells.hex8.len().is_multiple_of(8)
        || !cells.line2.len().is_multiple_of(2)
        || !cells.tri3.len().is_multiple_of(3)
        || cells
            .hex8
            .iter()
            .chain(cells.line2)
            .chain(cells.tri3)
            .any(|&a| a as usize >= n)
        || hot_spots.iter().any(|&k| k >= n)
    {
        return Err(PlotError::new(
            what,
            format!("cells or hot spots refer to nodes outside 0..{n}"),
        ));
    }
    let scale = LogScale::of(damage);
    let polys = surface_polys(cells);
    let body_size = (MAIN.0, MAIN.1 - TITLE_PX);
    let views = choose_views(points, &polys, hot_spots, body_size);
    let caption_px =
        CAPTION_LINE_PX * caption.len() as u32 + if caption.is_empty() { 0 } else { 12 };
    // Each view gets a full-size panel: a second view makes the picture taller, not smaller.
    let panel_px = MAIN.1 - TITLE_PX;
    let top_px = TITLE_PX + panel_px * views.len() as u32;
    let size = (MAIN.0 + BAR_PX + TABLE_PX, top_px + caption_px);
    write_png(path, size, what, |root| {
        let err = |e: &dyn std::fmt::Display| PlotError::new(what, e);
        let (top, foot) = root.split_vertically(top_px);
        let (main, right) = top.split_horizontally(MAIN.0);
        let (bar, table) = right.split_horizontally(BAR_PX);
        let (head, body) = main.split_vertically(TITLE_PX);
        head.draw(&Text::new(
            title.to_string(),
            (16, 10),
            ("sans-serif", 22).into_font().color(&BLACK),
        ))
        .map_err(|e| err(&e))?;
        // One view, or two stacked when the second side sees hot spots the first does not.
        let panels: Vec<DrawingArea<BitMapBackend, Shift>> = if views.len() == 2 {
            let (a, b) = body.split_vertically(panel_px);
            vec![a, b]
        } else {
            vec![body]
        };
        for (i, (panel, (side, seen))) in panels.iter().zip(&views).enumerate() {
            // A hot spot seen in both views is marked in the first only.
            let seen_here: Vec<bool> = if i == 0 {
                seen.clone()
            } else {
                seen.iter()
                    .zip(&views[0].1)
                    .map(|(s, f)| *s && !f)
                    .collect()
            };
            render_component(
                panel, points, cells, damage, hot_spots, scale, *side, &seen_here,
            )?;
        }
        // Colour bar: log10 damage.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(50)
            .margin_bottom(52)
            .margin_right(8)
            .y_label_area_size(70)
            .caption("log10 D", ("sans-serif", 16))
            .build_cartesian_2d(0.0..1.0, scale.lo..scale.hi)
            .map_err(|e| err(&e))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(7)
            .y_label_style(("sans-serif", 15))
            .y_label_formatter(&|v| format!("{v:.1}"))
            .draw()
            .map_err(|e| err(&e))?;
        let steps = 100;
        let (lo, hi) = (scale.lo, scale.hi);
        cb.draw_series((0..steps).map(|i| {
            let a = lo + (hi - lo) * i as f64 / steps as f64;
            let b = lo + (hi - lo) * (i + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                heat_colour((i as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
        // The hot-spot table: rank, node, log10 D, position, and where it is seen.
        let font = ("sans-serif", 14).into_font().color(&BLACK);
        let bold = ("sans-serif", 15).into_font().color(&BLACK);
        table
            .draw(&Text::new("hot spots", (8, 50), bold))
            .map_err(|e| err(&e))?;
        let header = "#   node   log10 D   x, y, z (mm)";
        table
            .draw(&Text::new(header, (8, 74), font.clone()))
            .map_err(|e| err(&e))?;
        for (rank, &k) in hot_spots.iter().enumerate() {
            let y = 96 + 19 * rank as i32;
            if y > MAIN.1 as i32 - 40 {
                break;
            }
            let where_seen = views
                .iter()
                .position(|(_, s)| s[rank])
                .map(|i| if views.len() == 2 { ["", "*"][i] } else { "" })
                .unwrap_or("(hidden)");
            let ld = if damage[k] > 0.0 {
                format!("{:.2}", damage[k].log10())
            } else {
                "-inf".into()
            };
            let row = format!(
                "{:<3} {:<6} {:<7}  {:.0}, {:.0}, {:.0} {}",
                rank + 1,
                k,
                ld,
                1e3 * points[k][0],
                1e3 * points[k][1],
                1e3 * points[k][2],
                where_seen
            );
            table
                .draw(&Text::new(row, (8, y), font.clone()))
                .map_err(|e| err(&e))?;
        }
        let mut y = (96 + 19 * hot_spots.len().min(30) as i32 + 8).min(MAIN.1 as i32 - 50);
        if views.len() == 2 {
            table
                .draw(&Text::new(
                    format!("* marked in the lower view ({})", views[1].0.name()),
                    (8, y),
                    font.clone(),
                ))
                .map_err(|e| err(&e))?;
            y += 19;
        }
        if (0..hot_spots.len()).any(|r| views.iter().all(|v| !v.1[r])) {
            table
                .draw(&Text::new(
                    "(hidden): on a face neither view shows",
                    (8, y),
                    font.clone(),
                ))
                .map_err(|e| err(&e))?;
        }
        for (i, line) in caption.iter().enumerate() {
            foot.draw(&Text::new(
                line.clone(),
                (16, 4 + (CAPTION_LINE_PX * i as u32) as i32),
                ("sans-serif", 15).into_font().color(&BLACK),
            ))
            .map_err(|e| err(&e))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A structured block of `n` hexahedra on the box [0, size], flat `hex8` indices.
    fn block(n: [usize; 3], size: [f64; 3]) -> (Vec<[f64; 3]>, Vec<u32>) {
        let mut pts = Vec::new();
        for k in 0..=n[2] {
            for j in 0..=n[1] {
                for i in 0..=n[0] {
                    pts.push([
                        size[0] * i as f64 / n[0] as f64,
                        size[1] * j as f64 / n[1] as f64,
                        size[2] * k as f64 / n[2] as f64,
                    ]);
                }
            }
        }
        let id = |i: usize, j: usize, k: usize| (i + (n[0] + 1) * (j + (n[1] + 1) * k)) as u32;
        let mut hex = Vec::new();
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    hex.extend([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        (pts, hex)
    }

    #[test]
    fn colour_scale_ends_and_log_mapping() {
        assert_eq!(heat_colour(0.0), RGBColor(0, 0, 200));
        assert_eq!(heat_colour(1.0), RGBColor(220, 0, 0));
        assert_eq!(heat_colour(2.0), RGBColor(220, 0, 0));
        let s = LogScale::of(&[0.0, 1e-9, 1e-3, 1e-2]);
        assert!((s.hi + 2.0).abs() < 1e-12 && (s.lo + 8.0).abs() < 1e-12);
        assert!((s.t(1e-5) - 0.5).abs() < 1e-12);
        assert_eq!(s.t(0.0), 0.0);
    }

    #[test]
    fn view_is_face_on_to_the_two_largest_extents_and_right_handed() {
        // A plate 0.4 × 0.2 × 0.02 m: seen from +z (tilted), x to the right.
        let (pts, _) = block([4, 2, 1], [0.4, 0.2, 0.02]);
        let v = View::fit(&pts, (800, 600), 40.0);
        assert_eq!(v.axes, (0, 1));
        assert_eq!(v.e_u, [1.0, 0.0, 0.0]);
        assert!((cross(v.e_u, v.e_v)[0] - v.e_d[0]).abs() < 1e-15);
        assert!(v.e_d[2] > 0.8 && v.e_d[1] < -0.4, "{:?}", v.e_d);
        // Equal scale: the plate's x extent spans 720 px (the binding direction).
        let (a, b) = (v.px([0.0, 0.1, 0.01]), v.px([0.4, 0.1, 0.01]));
        assert_eq!(b.0 - a.0, 720);
        assert_eq!(a.1, b.1);
        // The +y edge is higher in the picture than the −y edge.
        assert!(v.px([0.2, 0.2, 0.0]).1 < v.px([0.2, 0.0, 0.0]).1);
    }

    #[test]
    fn surface_is_painted_by_damage_where_the_view_puts_it() {
        // Damage rises 6 decades from x = 0 to x = 0.4: blue at the left end, red at the right.
        let (pts, hex) = block([8, 4, 1], [0.4, 0.2, 0.02]);
        let dmg: Vec<f64> = pts.iter().map(|p| 1e-8 * 10f64.powf(15.0 * p[0])).collect();
        let (w, h) = (MAIN.0, MAIN.1 - TITLE_PX);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        let view = {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            super::super::ensure_font();
            let cells = Cells {
                hex8: &hex,
                line2: &[],
                tri3: &[],
            };
            let v = render_component(
                &root,
                &pts,
                cells,
                &dmg,
                &[],
                LogScale::of(&dmg),
                Side::Above,
                &[],
            )
            .unwrap();
            root.present().unwrap();
            v
        };
        let pixel = |p: [f64; 3]| {
            let (x, y) = view.px(p);
            let i = 3 * (y as usize * w as usize + x as usize);
            (buf[i], buf[i + 1], buf[i + 2])
        };
        // Top face centre near each end (inside an element, away from outlines).
        let cold = pixel([0.025, 0.125, 0.02]);
        let hot = pixel([0.375, 0.125, 0.02]);
        assert!(cold.2 > 120 && cold.0 < 60, "{cold:?}");
        assert!(hot.0 > 120 && hot.2 < 60, "{hot:?}");
        // Outside the part: background.
        assert_eq!(pixel([0.2, 0.25, 0.01]), (255, 255, 255));
    }

    #[test]
    fn png_is_written_and_bad_input_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("vpg-damage-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("damage.png");
        let (pts, hex) = block([6, 3, 2], [0.3, 0.1, 0.03]);
        let dmg: Vec<f64> = (0..pts.len()).map(|i| 1e-9 * (i as f64).powi(3)).collect();
        let line = [0u32, 5];
        let cells = Cells {
            hex8: &hex,
            line2: &line,
            tri3: &[],
        };
        draw_damage_png(
            &p,
            "LCA damage",
            &["material: test steel".into()],
            &pts,
            cells,
            &dmg,
            &[pts.len() - 1, 3],
        )
        .unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000);
        // Points only (no cells) also draw.
        draw_damage_png(&p, "points", &[], &pts, Cells::default(), &dmg, &[]).unwrap();
        let x = dir.join("x.png");
        assert!(draw_damage_png(&x, "t", &[], &pts, cells, &dmg[..10], &[]).is_err());
        assert!(draw_damage_png(&x, "t", &[], &pts, cells, &dmg, &[pts.len()]).is_err());
        let bad = [0u32, 9999];
        let bad_cells = Cells {
            hex8: &[],
            line2: &bad,
            tri3: &[],
        };
        assert!(draw_damage_png(&x, "t", &[], &pts, bad_cells, &dmg, &[]).is_err());
        assert!(!x.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_camera_goes_to_the_side_that_sees_the_hottest_spot() {
        let (pts, hex) = block([8, 4, 2], [0.4, 0.2, 0.04]);
        let cells = Cells {
            hex8: &hex,
            line2: &[],
            tri3: &[],
        };
        let polys = surface_polys(cells);
        let find = |p: [f64; 3]| {
            pts.iter()
                .position(|q| (0..3).all(|a| (q[a] - p[a]).abs() < 1e-12))
                .unwrap()
        };
        let bottom = find([0.2, 0.1, 0.0]);
        let top = find([0.2, 0.1, 0.04]);
        let size = (960, 720);
        let v = choose_views(&pts, &polys, &[bottom], size);
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].0, v[0].1.clone()), (Side::Below, vec![true]));
        let v = choose_views(&pts, &polys, &[top], size);
        assert_eq!((v[0].0, v[0].1.clone()), (Side::Above, vec![true]));
        // From above, the bottom node is behind the plate.
        let above = View::fit_from(&pts, size, 40.0, Side::Above);
        assert!(!above.sees(&pts, &polys, bottom, 1e-6));
        assert!(above.sees(&pts, &polys, top, 1e-6));
        // Hottest on top, the second below: both views, each seeing its own.
        let v = choose_views(&pts, &polys, &[top, bottom], size);
        assert_eq!(v.len(), 2);
        assert_eq!((v[0].0, v[1].0), (Side::Above, Side::Below));
        assert_eq!(v[0].1, vec![true, false]);
        assert_eq!(v[1].1, vec![false, true]);
    }
}
