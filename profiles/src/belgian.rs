//! The Belgian block (cobblestone) road of seed section 4.6.2 and Table 4.4.
//!
//! The road is laid in rows ("columns" in the thesis) across the road: each row is one block
//! length `L_c` = 0.18 m long, followed by a gap `l_s` = 0.02 m (pitch 0.20 m along u). Along
//! a row, blocks of widths drawn at random from `W_c` ∈ {0.07, 0.15, 0.22} m are separated by
//! gaps `w_s` = 0.02 m; the last block of a row is cut at the road edge. So the number of
//! blocks per row (`N_Cn`) varies from row to row, and joints are staggered.
//!
//! Heights (steps 1–3 of the thesis):
//! 1. a longitudinal hybrid profile `Z(X)` (Table 4.4: C = 16e-6, w1 = 1.5, w2 = 3, p = 0.8, …)
//!    gives every block its surface roughness (the block top follows `Z(X)` along u);
//! 2. a lateral hybrid profile `Z(Y)` (C = 4e-6) over the road width, evaluated at each
//!    block's centre, shifts each block as a whole (the thesis's interpolation of `Z(Y)` to
//!    the row's `N_Cn` cells);
//! 3. joints lie `d_s` = 0.04 m below the local road `Z(X) + Z(Y)`.
//!
//! Block plan form: an elongated hexagon, with straight leading and trailing edges across the
//! road (what a tire strikes) and pointed ends towards the joints along the row, the tip
//! length `min(W_c, L_c)/4`. Grid points outside every hexagon are joint.

use crate::error::RoadError;
use crate::moving_average::KernelShape;
use crate::rough::{Excitation, RoughRoad};
use crate::spectrum::Spectrum;
use crate::surface::Surface;
use rand::{Rng, RngExt};

/// Table 4.4 parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BelgianParams {
    pub length_m: f64,
    pub width_m: f64,
    pub dx_m: f64,
    pub block_length_m: f64,
    pub block_widths_m: Vec<f64>,
    pub gap_length_m: f64,
    pub gap_width_m: f64,
    pub gap_depth_m: f64,
    /// Hybrid model of the longitudinal profile Z(X).
    pub longitudinal: RoughRoad,
    /// Hybrid model of the lateral profile Z(Y).
    pub lateral: RoughRoad,
}

impl Default for BelgianParams {
    fn default() -> Self {
        let hybrid = |c: f64| RoughRoad {
            spectrum: Spectrum::bsi(c, 1.5, 3.0),
            shape: KernelShape::THESIS,
            excitation: Excitation::Hybrid {
                excess_kurtosis: 3.1,
                p: 0.8,
            },
        };
        BelgianParams {
            length_m: 50.0,
            width_m: 3.0,
            dx_m: 0.01,
            block_length_m: 0.18,
            block_widths_m: vec![0.07, 0.15, 0.22],
            gap_length_m: 0.02,
            gap_width_m: 0.02,
            gap_depth_m: 0.04,
            longitudinal: hybrid(16e-6),
            lateral: hybrid(4e-6),
        }
    }
}

impl BelgianParams {
    fn validate(&self) -> Result<(), RoadError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RoadError::not_positive(name, v))
            }
        };
        pos("length", self.length_m)?;
        pos("width", self.width_m)?;
        pos("dx", self.dx_m)?;
        pos("block length", self.block_length_m)?;
        pos("gap length", self.gap_length_m)?;
        pos("gap width", self.gap_width_m)?;
        if !(self.gap_depth_m.is_finite() && self.gap_depth_m >= 0.0) {
            return Err(RoadError::out_of_range(
                "gap depth",
                self.gap_depth_m,
                "finite and >= 0",
            ));
        }
        if self.block_widths_m.is_empty() {
            return Err(RoadError::Inconsistent(
                "at least one block width is needed".into(),
            ));
        }
        for w in &self.block_widths_m {
            pos("block width", *w)?;
        }
        if self.length_m / self.dx_m > 2e7 || self.width_m / self.dx_m > 1e5 {
            return Err(RoadError::TooLarge(
                "Belgian road grid too large for dx".into(),
            ));
        }
        Ok(())
    }
}

/// One block of a row: lateral extent.
#[derive(Clone, Copy, Debug)]
struct Block {
    v_lo: f64,
    v_hi: f64,
    shift_m: f64,
}

/// Generates the Belgian block surface (u from 0, v centred on 0, spacing dx both ways).
pub fn generate(p: &BelgianParams, rng: &mut impl Rng) -> Result<Surface, RoadError> {
    p.validate()?;
    let dx = p.dx_m;
    let nu = (p.length_m / dx).round() as usize + 1;
    let nv = (p.width_m / dx).round() as usize + 1;
    let zx = p.longitudinal.profile(nu, dx, rng)?;
    let zy = p.lateral.profile(nv, dx, rng)?;
    let v_m = crate::surface::lateral_positions(p.width_m, nv);
    let v_left = -0.5 * p.width_m;
    let lateral_at = |v: f64| -> f64 {
        let s = ((v - v_left) / dx).clamp(0.0, (nv - 1) as f64);
        let i = (s.floor() as usize).min(nv.saturating_sub(2));
        let f = s - i as f64;
        zy[i] + f * (zy[(i + 1).min(nv - 1)] - zy[i])
    };
    let pitch = p.block_length_m + p.gap_length_m;
    let rows = (p.length_m / pitch).ceil() as usize + 1;
    // Lay the blocks row by row (random widths), with the lateral shift of each block.
    let mut layout: Vec<Vec<Block>> = Vec::with_capacity(rows);
    for _ in 0..rows {
        let mut row = Vec::new();
        let mut v = v_left;
        let right = 0.5 * p.width_m;
        while v < right {
            let k = rng.random_range(0..p.block_widths_m.len() as u64) as usize;
            let w = p.block_widths_m[k];
            let v_hi = (v + w).min(right);
            row.push(Block {
                v_lo: v,
                v_hi,
                shift_m: lateral_at(0.5 * (v + v_hi)),
            });
            v = v_hi + p.gap_width_m;
        }
        layout.push(row);
    }
    let mut z_m = Vec::with_capacity(nu * nv);
    for (iu, zxu) in zx.iter().enumerate() {
        let u = iu as f64 * dx;
        let r = ((u / pitch).floor() as usize).min(rows - 1);
        let du = u - r as f64 * pitch; // position within the row's pitch
        let in_row = du < p.block_length_m - 1e-9;
        let row = &layout[r];
        let mut b = 0usize;
        for &v in &v_m {
            let mut z = zxu + lateral_at(v) - p.gap_depth_m;
            if in_row {
                while b + 1 < row.len() && row[b].v_hi < v - 1e-9 {
                    b += 1;
                }
                let blk = row[b];
                if inside_hexagon(du, v, p.block_length_m, &blk) {
                    z = zxu + blk.shift_m;
                }
            }
            z_m.push(z as f32);
        }
    }
    Ok(Surface {
        u0_m: 0.0,
        du_m: dx,
        nu,
        v_m,
        z_m,
    })
}

/// Whether `(du, v)` (du from the row start) lies on the hexagonal block.
fn inside_hexagon(du: f64, v: f64, length: f64, b: &Block) -> bool {
    let eps = 1e-9;
    if v < b.v_lo - eps || v > b.v_hi + eps || du < -eps || du > length + eps {
        return false;
    }
    let width = b.v_hi - b.v_lo;
    let tip = 0.25 * width.min(length);
    if tip <= 0.0 {
        return true;
    }
    // Distance into the block from its nearer lateral end, and from the row's centre line.
    let from_end = (v - b.v_lo).min(b.v_hi - v);
    let half = 0.5 * length;
    let off = (du - half).abs();
    // At the very end the block is a point on the centre line; full length after `tip`.
    from_end >= tip || off <= half * (from_end / tip) + eps
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn flat() -> BelgianParams {
        let mut p = BelgianParams {
            length_m: 4.0,
            width_m: 1.0,
            ..BelgianParams::default()
        };
        p.longitudinal.spectrum = p.longitudinal.spectrum.scaled(0.0);
        p.lateral.spectrum = p.lateral.spectrum.scaled(0.0);
        p
    }

    #[test]
    fn block_pitch_and_gap_depth_are_exact() {
        let p = flat();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let s = generate(&p, &mut rng).unwrap();
        assert_eq!(s.nu, 401);
        assert_eq!(s.nv(), 101);
        // Without roughness there are two levels only: block tops and 4 cm deep joints.
        let mut levels = std::collections::BTreeSet::new();
        for z in &s.z_m {
            levels.insert((z * 1e6).round() as i64);
        }
        assert_eq!(levels.into_iter().collect::<Vec<_>>(), vec![-40_000, 0]);
        // Every u in [k·0.2 + 0.18, (k+1)·0.2) is joint across the whole width.
        for iu in 0..s.nu {
            let u = iu as f64 * 0.01;
            let ph = u - (u / 0.2).floor() * 0.2;
            let all_joint = (0..s.nv()).all(|iv| s.at(iu, iv) < -0.039);
            if ph > 0.1805 && ph < 0.1995 {
                assert!(all_joint, "u = {u}");
            }
            if ph > 0.005 && ph < 0.175 {
                assert!(!all_joint, "u = {u}: no block");
            }
        }
        // Each row of blocks starts exactly at a multiple of the 0.20 m pitch and covers
        // 18 nodes (0.18 m at 1 cm) along u.
        let has_block: Vec<bool> = (0..s.nu)
            .map(|iu| (0..s.nv()).any(|iv| s.at(iu, iv) == 0.0))
            .collect();
        for row in 0..19 {
            let first = row * 20;
            assert!(first == 0 || !has_block[first - 1], "row {row}");
            assert!((first..first + 18).all(|i| has_block[i]), "row {row}");
            assert!(
                !has_block[first + 18] && !has_block[first + 19],
                "row {row}"
            );
        }
    }

    #[test]
    fn default_road_is_3_by_50_and_rough() {
        let p = BelgianParams {
            length_m: 10.0,
            ..BelgianParams::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let s = generate(&p, &mut rng).unwrap();
        assert_eq!(s.nv(), 301);
        assert!((s.v_m[0] + 1.5).abs() < 1e-12 && (s.v_m[300] - 1.5).abs() < 1e-12);
        let d = BelgianParams::default();
        assert_eq!((d.length_m, d.width_m), (50.0, 3.0));
        // Gaps are 4 cm below the neighbouring block tops (up to the roughness between them).
        let iv = 150;
        let mut depths = Vec::new();
        for iu in 1..s.nu - 1 {
            let (a, b) = (s.at(iu - 1, iv), s.at(iu, iv));
            if a - b > 0.03 {
                depths.push((a - b) as f64);
            }
        }
        assert!(!depths.is_empty());
        let mean = depths.iter().sum::<f64>() / depths.len() as f64;
        assert!((mean - 0.04).abs() < 0.01, "{mean}");
    }
}
