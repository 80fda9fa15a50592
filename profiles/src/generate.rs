//! One entry point for every road model: `generate(model, grid, seed) -> Surface`.
//!
//! Randomness comes only from a `ChaCha20Rng` seeded with `seed`, and every generator draws
//! in a fixed order, so the same model, grid and seed give the same surface bit for bit on
//! any machine.

use crate::belgian::{self, BelgianParams};
use crate::error::RoadError;
use crate::multivariate::{self, Coherence};
use crate::obstacle::{self, Obstacle};
use crate::rough::RoughRoad;
use crate::surface::{Surface, lateral_positions};
use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;

/// The road's extent and sampling.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    pub length_m: f64,
    pub width_m: f64,
    /// Spacing along the road.
    pub dx_m: f64,
    /// Spacing across the road.
    pub dv_m: f64,
}

impl Grid {
    fn validate(&self) -> Result<(usize, usize), RoadError> {
        for (name, v) in [
            ("length", self.length_m),
            ("width", self.width_m),
            ("dx", self.dx_m),
            ("dv", self.dv_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(RoadError::not_positive(name, v));
            }
        }
        let nu = (self.length_m / self.dx_m).round() + 1.0;
        let nv = (self.width_m / self.dv_m).round() + 1.0;
        if nu > 1e8 || nv > 1e5 || nu * nv > 4e8 {
            return Err(RoadError::TooLarge(format!(
                "grid of {nu} × {nv} nodes is too large"
            )));
        }
        Ok((nu as usize, nv as usize))
    }
}

/// A road model with its parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Model {
    /// A uni-variate stochastic road (ISO Gaussian, Gaussian MA, LMA, hybrid): one
    /// longitudinal profile, the same across the width (seed Fig. 4.8).
    Rough(RoughRoad),
    /// The multi-variate road: long sections coupled by a lateral coherence.
    Rough3d {
        road: RoughRoad,
        coherence: Coherence,
    },
    /// The Belgian block road (its own grid spacing is the grid's dx in both directions).
    Belgian(BelgianParams),
    /// A deterministic road.
    Obstacle(Obstacle),
}

/// Generates the surface of `model` on `grid` with randomness from `seed`.
pub fn generate(model: &Model, grid: &Grid, seed: u64) -> Result<Surface, RoadError> {
    let (nu, nv) = grid.validate()?;
    let mut rng = ChaCha20Rng::seed_from_u64(seed);
    match model {
        Model::Rough(road) => {
            let z = road.profile(nu, grid.dx_m, &mut rng)?;
            Ok(Surface::from_track(grid.dx_m, &z, grid.width_m, nv))
        }
        Model::Rough3d { road, coherence } => {
            let v_m = lateral_positions(grid.width_m, nv);
            let sections = multivariate::sections(road, *coherence, &v_m, nu, grid.dx_m, &mut rng)?;
            let mut z_m = Vec::with_capacity(nu * nv);
            for iu in 0..nu {
                for s in &sections {
                    z_m.push(s[iu] as f32);
                }
            }
            Ok(Surface {
                u0_m: 0.0,
                du_m: grid.dx_m,
                nu,
                v_m,
                z_m,
            })
        }
        Model::Belgian(p) => {
            let p = BelgianParams {
                length_m: grid.length_m,
                width_m: grid.width_m,
                dx_m: grid.dx_m,
                ..p.clone()
            };
            belgian::generate(&p, &mut rng)
        }
        Model::Obstacle(o) => {
            obstacle::generate(o, grid.length_m, grid.width_m, grid.dx_m, grid.dv_m)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::IsoClass;

    #[test]
    fn same_seed_same_surface_other_seed_other_surface() {
        let grid = Grid {
            length_m: 30.0,
            width_m: 1.0,
            dx_m: 0.05,
            dv_m: 0.5,
        };
        let m = Model::Rough3d {
            road: RoughRoad::hybrid_thesis(IsoClass::C),
            coherence: Coherence::Isotropic,
        };
        let a = generate(&m, &grid, 1).unwrap();
        let b = generate(&m, &grid, 1).unwrap();
        let c = generate(&m, &grid, 2).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!((a.nu, a.nv()), (601, 3));
        let bad = Grid { dx_m: 0.0, ..grid };
        assert!(
            generate(&m, &bad, 1)
                .unwrap_err()
                .to_string()
                .contains("dx")
        );
    }
}
