//! The road as the real-time core sees it: a borrowed, regular grid of heights.
//!
//! Road files (OpenCRG, CSV tracks, generated surfaces) are parsed elsewhere (`profiles`)
//! into an owned buffer at configure time; the loop only borrows it through [`RoadGrid`].
//!
//! Coordinates follow OpenCRG: `u` along the road (the direction of travel, m), `v` across it
//! (positive to the left, m), `z` up (m).
//!
//! **Layout**: `z_m[iu * nv + iv]` is the height at `u = u0_m + iu·du_m`, `v = v0_m + iv·dv_m`
//! (u-major: each longitudinal station stores its `nv` lateral values contiguously, as an
//! OpenCRG file streams them). `nv == 1` is a single longitudinal track whose height does
//! not depend on `v` (then `dv_m` is ignored).
//!
//! **Outside the grid** the height is continued constantly from the nearest edge (the
//! coordinate is clamped to the grid), so a tire rolling off the end sees a flat road at the
//! last height instead of a cliff; callers that care check [`RoadGrid::contains_u`].

/// Why a road grid cannot be built from the given data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RoadError {
    #[error("road grid: {field} must be finite and positive, got {value}")]
    BadSpacing { field: &'static str, value: f64 },
    #[error("road grid: {field} must be finite, got {value}")]
    BadOrigin { field: &'static str, value: f64 },
    #[error("road grid: nu and nv must be at least 1 (nu = {nu}, nv = {nv})")]
    Empty { nu: usize, nv: usize },
    #[error("road grid: z_m has {len} values, expected nu*nv = {nu}*{nv}")]
    Length { len: usize, nu: usize, nv: usize },
    #[error("road grid: height at index {index} (iu {iu}, iv {iv}) is not finite")]
    NonFinite { index: usize, iu: usize, iv: usize },
}

/// A borrowed regular height grid with bilinear interpolation. See the module docs for
/// the layout and the behaviour outside the grid.
#[derive(Clone, Copy, Debug)]
pub struct RoadGrid<'a> {
    pub u0_m: f64,
    pub du_m: f64,
    pub nu: usize,
    pub v0_m: f64,
    pub dv_m: f64,
    pub nv: usize,
    z_m: &'a [f32],
}

impl<'a> RoadGrid<'a> {
    /// Checks the dimensions and that every height is finite (configure time, O(n)).
    pub fn new(
        u0_m: f64,
        du_m: f64,
        nu: usize,
        v0_m: f64,
        dv_m: f64,
        nv: usize,
        z_m: &'a [f32],
    ) -> Result<Self, RoadError> {
        if !(du_m.is_finite() && du_m > 0.0) {
            return Err(RoadError::BadSpacing {
                field: "du_m",
                value: du_m,
            });
        }
        if nv > 1 && !(dv_m.is_finite() && dv_m > 0.0) {
            return Err(RoadError::BadSpacing {
                field: "dv_m",
                value: dv_m,
            });
        }
        if !u0_m.is_finite() {
            return Err(RoadError::BadOrigin {
                field: "u0_m",
                value: u0_m,
            });
        }
        if !v0_m.is_finite() {
            return Err(RoadError::BadOrigin {
                field: "v0_m",
                value: v0_m,
            });
        }
        if nu == 0 || nv == 0 {
            return Err(RoadError::Empty { nu, nv });
        }
        if nu.checked_mul(nv) != Some(z_m.len()) {
            return Err(RoadError::Length {
                len: z_m.len(),
                nu,
                nv,
            });
        }
        if let Some(index) = z_m.iter().position(|z| !z.is_finite()) {
            return Err(RoadError::NonFinite {
                index,
                iu: index / nv,
                iv: index % nv,
            });
        }
        Ok(Self {
            u0_m,
            du_m,
            nu,
            v0_m,
            dv_m: if nv > 1 { dv_m } else { 1.0 },
            nv,
            z_m,
        })
    }

    /// A single longitudinal track (`nv = 1`).
    pub fn track(u0_m: f64, du_m: f64, z_m: &'a [f32]) -> Result<Self, RoadError> {
        Self::new(u0_m, du_m, z_m.len(), 0.0, 1.0, 1, z_m)
    }

    /// The raw heights in the documented layout.
    pub fn heights(&self) -> &'a [f32] {
        self.z_m
    }

    /// Last grid station along `u` (m).
    pub fn u_end_m(&self) -> f64 {
        self.u0_m + (self.nu - 1) as f64 * self.du_m
    }

    /// Lateral extent `(v_min, v_max)` (m); a track reports `(v0, v0)`.
    pub fn v_range_m(&self) -> (f64, f64) {
        (self.v0_m, self.v0_m + (self.nv - 1) as f64 * self.dv_m)
    }

    /// Whether `u` lies within the grid's stations.
    pub fn contains_u(&self, u_m: f64) -> bool {
        u_m >= self.u0_m && u_m <= self.u_end_m()
    }

    /// Height (m) at `(u, v)`: bilinear between the four surrounding nodes, clamped to the
    /// grid outside it. No allocation; NaN coordinates give the height at the grid origin.
    #[inline]
    pub fn height_m(&self, u_m: f64, v_m: f64) -> f64 {
        self.height_on(u_m, &self.lateral_cell(v_m))
    }

    /// The lateral cell of `v_m` (clamped to the grid), for many lookups along one line.
    #[inline]
    pub fn lateral_cell(&self, v_m: f64) -> LateralCell {
        if self.nv == 1 {
            return LateralCell {
                iv: 0,
                iv1: 0,
                fv: 0.0,
            };
        }
        let (iv, fv) = cell(v_m, self.v0_m, self.dv_m, self.nv);
        LateralCell {
            iv,
            iv1: (iv + 1).min(self.nv - 1),
            fv,
        }
    }

    /// The longitudinal cell of `u_m` (clamped to the grid).
    #[inline]
    pub fn longitudinal_cell(&self, u_m: f64) -> LongitudinalCell {
        let (iu, fu) = cell(u_m, self.u0_m, self.du_m, self.nu);
        LongitudinalCell {
            iu,
            iu1: (iu + 1).min(self.nu - 1),
            fu,
        }
    }

    /// Bilinear height at `u_m` on the line whose lateral cell is `lc`
    /// ([`RoadGrid::lateral_cell`]): the arithmetic of [`RoadGrid::height_m`], without
    /// finding the lateral cell again (a tread's lines keep theirs over a whole step).
    #[inline]
    pub fn height_on(&self, u_m: f64, lc: &LateralCell) -> f64 {
        self.height_in(&self.longitudinal_cell(u_m), lc)
    }

    /// Bilinear height in the cell (`uc`, `lc`): several lines at one `u` share `uc`.
    #[inline]
    pub fn height_in(&self, uc: &LongitudinalCell, lc: &LateralCell) -> f64 {
        let (r0, r1) = self.rows_of(uc);
        lc.height_between(r0, r1, uc.fu)
    }

    /// The two grid rows a lookup in `uc` reads (each `nv` long).
    #[inline]
    pub fn rows_of(&self, uc: &LongitudinalCell) -> (&'a [f32], &'a [f32]) {
        let nv = self.nv;
        (
            &self.z_m[uc.iu * nv..(uc.iu + 1) * nv],
            &self.z_m[uc.iu1 * nv..(uc.iu1 + 1) * nv],
        )
    }
}

/// Where a longitudinal position falls between the grid's rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LongitudinalCell {
    iu: usize,
    iu1: usize,
    fu: f64,
}

impl LongitudinalCell {
    /// The lower of the two grid rows a lookup in this cell reads.
    pub fn row(&self) -> usize {
        self.iu
    }

    /// The two grid rows a lookup in this cell reads (equal at the grid's ends).
    pub fn rows(&self) -> (usize, usize) {
        (self.iu, self.iu1)
    }

    /// Where in the cell (0 ≤ fu < 1).
    pub fn fraction(&self) -> f64 {
        self.fu
    }
}

/// Where a lateral position falls between the grid's lines (see [`RoadGrid::lateral_cell`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LateralCell {
    iv: usize,
    iv1: usize,
    fv: f64,
}

impl LateralCell {
    /// The two grid columns a lookup on this line reads.
    pub fn columns(&self) -> [usize; 2] {
        [self.iv, self.iv1]
    }

    /// The bilinear height between rows `r0` and `r1` ([`RoadGrid::rows_of`]) at the
    /// longitudinal fraction `fu`: across first, then along (a single-line grid has one
    /// column, and `fv = 0` makes it linear along).
    #[inline]
    pub fn height_between(&self, r0: &[f32], r1: &[f32], fu: f64) -> f64 {
        let z0 = self.height_across(r0);
        let z1 = self.height_across(r1);
        z0 + fu * (z1 - z0)
    }

    /// The height on this line in one grid row (`nv` long): linear across.
    #[inline]
    pub fn height_across(&self, row: &[f32]) -> f64 {
        if row.len() == 1 {
            return row[0] as f64;
        }
        let z0 = row[self.iv] as f64;
        let z1 = row[self.iv1] as f64;
        z0 + self.fv * (z1 - z0)
    }
}

#[inline]
fn cell(x: f64, x0: f64, dx: f64, n: usize) -> (usize, f64) {
    let s = (x - x0) / dx;
    // `!(s > 0)` also catches NaN.
    if !(s > 0.0) || n == 1 {
        return (0, 0.0);
    }
    let last = (n - 1) as f64;
    if s >= last {
        return (n - 1, 0.0);
    }
    // 0 < s < n − 1 here: truncation is the floor, exactly (and far cheaper than a
    // general floor, on the hottest path of the tires).
    let i = s as usize;
    (i, s - i as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_reproduces_a_plane_and_clamps() {
        // z = 0.01 u + 0.02 v on a 5 x 3 grid, u0 = 1, du = 0.5, v0 = -1, dv = 1.
        let (nu, nv) = (5, 3);
        let mut z = [0f32; 15];
        for iu in 0..nu {
            for iv in 0..nv {
                let u = 1.0 + 0.5 * iu as f64;
                let v = -1.0 + iv as f64;
                z[iu * nv + iv] = (0.01 * u + 0.02 * v) as f32;
            }
        }
        let g = RoadGrid::new(1.0, 0.5, nu, -1.0, 1.0, nv, &z).unwrap();
        let h = g.height_m(2.3, 0.4);
        assert!((h - (0.023 + 0.008)).abs() < 1e-7, "{h}");
        // Outside: clamped to the edge (u = 3, v = 1).
        let h = g.height_m(10.0, 5.0);
        assert!((h - (0.03 + 0.02)).abs() < 1e-7, "{h}");
        let h = g.height_m(-10.0, -5.0);
        assert!((h - (0.01 - 0.02)).abs() < 1e-7, "{h}");
        assert_eq!(g.u_end_m(), 3.0);
        assert_eq!(g.v_range_m(), (-1.0, 1.0));
    }

    #[test]
    fn track_ignores_v() {
        let z = [0.0f32, 0.1, 0.2];
        let g = RoadGrid::track(0.0, 1.0, &z).unwrap();
        assert!((g.height_m(1.5, 123.0) - 0.15).abs() < 1e-7);
        assert!((g.height_m(2.0, -1.0) - 0.2).abs() < 1e-7);
    }

    #[test]
    fn bad_grids_are_refused() {
        let z = [0.0f32; 6];
        assert!(matches!(
            RoadGrid::new(0.0, 0.0, 3, 0.0, 1.0, 2, &z),
            Err(RoadError::BadSpacing { .. })
        ));
        assert!(matches!(
            RoadGrid::new(0.0, 1.0, 4, 0.0, 1.0, 2, &z),
            Err(RoadError::Length { .. })
        ));
        let zn = [0.0f32, 0.0, f32::NAN, 0.0, 0.0, 0.0];
        assert_eq!(
            RoadGrid::new(0.0, 1.0, 3, 0.0, 1.0, 2, &zn).unwrap_err(),
            RoadError::NonFinite {
                index: 2,
                iu: 1,
                iv: 0
            }
        );
    }
}
