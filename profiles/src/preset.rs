//! The named road types of `vpg road generate` with their defaults: which [`Model`] each
//! is, on which [`Grid`], with the seed thesis's parameters (Table 4.1 for the stochastic
//! roads, section 4.6 for the 3D and Belgian ones) wherever a caller leaves one open.

use crate::belgian::BelgianParams;
use crate::moving_average::KernelShape;
use crate::multivariate::{self, Coherence};
use crate::obstacle::Obstacle;
use crate::rough::{self, Excitation, RoughRoad};
use crate::spectrum::{IsoClass, Spectrum};
use crate::{Grid, Model};

/// A road type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Gaussian road with the ISO 8608 one-slope spectrum (eq. 4.4).
    Iso,
    /// Gaussian moving average with the asymmetric Matérn kernel.
    Gaussian,
    /// Laplace moving average (eqs. 4.17-4.20).
    Lma,
    /// Hybrid Gaussian + LMA road (eqs. 4.21-4.22, Table 4.1).
    Hybrid,
    /// Hybrid multi-variate road with a lateral coherence (section 4.6.1.2).
    Hybrid3d,
    /// Belgian block road (section 4.6.2, Table 4.4).
    Belgian,
    Pothole,
    Curb,
    Bump,
    Cleat,
    Washboard,
}

/// The spectrum of the gaussian, lma, hybrid and hybrid-3d roads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpectrumShape {
    /// BSI two-slope, eq. 4.6.
    Bsi,
    /// MIRA two-slope, eq. 4.5 (level `log10` of the roughness).
    Mira,
    /// Modified Matérn, eq. 4.9.
    Matern,
    /// ISO 8608 one-slope, eq. 4.2.
    Iso,
}

/// Lateral coherence of the hybrid-3d road.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LateralCoherence {
    /// Kamash & Robson isotropic surface.
    Isotropic,
    /// The thesis's layers (Table 4.3) for the road's ISO class.
    Layered,
}

/// What a caller sets; `None` takes the road type's default (named per field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PresetParams {
    pub class: IsoClass,
    /// Roughness C = Gd(Ω0 = 1 rad/m) (m³). Default: the class's (belgian: 16e-6).
    pub roughness_m3: Option<f64>,
    /// Default: 500 m (stochastic), 200 m (hybrid-3d), 50 m (belgian), 30 m (obstacles).
    pub length_m: Option<f64>,
    pub width_m: f64,
    pub dx_m: f64,
    /// Spacing of long sections across the road. Default: 0.1 m (belgian: dx).
    pub dv_m: Option<f64>,
    pub spectrum: SpectrumShape,
    /// Wavinesses. Default: Table 4.1 (2.6, 2.1), hybrid-3d (2.9, 2.3), belgian (1.5, 3).
    pub w1: Option<f64>,
    pub w2: Option<f64>,
    /// Waviness of the one-slope spectrum.
    pub waviness: f64,
    /// Corner c of the Matérn spectrum.
    pub matern_c: f64,
    /// The kernel (q, L_r, c~) of the moving-average roads.
    pub shape: KernelShape,
    /// Excess kurtosis of the Laplace part.
    pub excess_kurtosis: f64,
    /// Irregularity p of the hybrid roads. Default: 0.6 (Table 4.1), belgian 0.8.
    pub p: Option<f64>,
    /// Block length of the non-homogeneous Laplace road. Default: dx (the LMA).
    pub laplace_block_m: Option<f64>,
    pub coherence: LateralCoherence,
    /// Obstacle height. Default: curb 0.09 m, bump 0.075 m, cleat 0.02 m.
    pub height_m: Option<f64>,
    /// Pothole depth (default 0.07 m), Belgian joint depth (default the Belgian road's).
    pub depth_m: Option<f64>,
    /// Obstacle length. Default: pothole 0.66 m, bump top 0.5 m, cleat 0.05 m, curb to the end.
    pub obstacle_length_m: Option<f64>,
    pub position_m: f64,
    pub count: usize,
    pub spacing_m: f64,
    pub ramp_length_m: f64,
    pub amplitude_m: f64,
    pub wavelength_m: f64,
    pub out_of_phase: bool,
    pub phase_shift_rad: f64,
}

/// The model and grid of road type `preset` with the parameters `a`.
pub fn model(preset: Preset, a: &PresetParams) -> (Model, Grid) {
    let c = a.roughness_m3.unwrap_or(a.class.gd_omega0_m3());
    let shape = a.shape;
    let (w1_default, w2_default) = match preset {
        Preset::Hybrid3d => (multivariate::THESIS_3D_W1, multivariate::THESIS_3D_W2),
        Preset::Belgian => (1.5, 3.0),
        _ => (rough::THESIS_W1, rough::THESIS_W2),
    };
    let (w1, w2) = (a.w1.unwrap_or(w1_default), a.w2.unwrap_or(w2_default));
    let spectrum = match a.spectrum {
        SpectrumShape::Bsi => Spectrum::bsi(c, w1, w2),
        SpectrumShape::Mira => Spectrum::mira(c.log10(), w1, w2),
        SpectrumShape::Matern => Spectrum::matern(c, a.matern_c, w1, w2),
        SpectrumShape::Iso => Spectrum::one_slope(c, a.waviness),
    };
    let p = a.p.unwrap_or(if preset == Preset::Belgian {
        0.8
    } else {
        rough::THESIS_P
    });
    let hybrid = Excitation::Hybrid {
        excess_kurtosis: a.excess_kurtosis,
        p,
    };
    let default_len = match preset {
        Preset::Iso | Preset::Gaussian | Preset::Lma | Preset::Hybrid => 500.0,
        Preset::Hybrid3d => 200.0,
        Preset::Belgian => 50.0,
        _ => 30.0,
    };
    let grid = Grid {
        length_m: a.length_m.unwrap_or(default_len),
        width_m: a.width_m,
        dx_m: a.dx_m,
        dv_m: a.dv_m.unwrap_or(if preset == Preset::Belgian {
            a.dx_m
        } else {
            0.1
        }),
    };
    let obstacle_len = |d: f64| a.obstacle_length_m.unwrap_or(d);
    let model = match preset {
        Preset::Iso => Model::Rough(RoughRoad {
            spectrum: Spectrum::one_slope(c, a.waviness),
            shape: KernelShape::SYMMETRIC,
            excitation: Excitation::Gaussian,
        }),
        Preset::Gaussian => Model::Rough(RoughRoad {
            spectrum,
            shape,
            excitation: Excitation::Gaussian,
        }),
        Preset::Lma => Model::Rough(RoughRoad {
            spectrum,
            shape,
            excitation: Excitation::Laplace {
                excess_kurtosis: a.excess_kurtosis,
                block_length_m: a.laplace_block_m.unwrap_or(a.dx_m),
            },
        }),
        Preset::Hybrid => Model::Rough(RoughRoad {
            spectrum,
            shape,
            excitation: hybrid,
        }),
        Preset::Hybrid3d => Model::Rough3d {
            road: RoughRoad {
                spectrum,
                shape,
                excitation: hybrid,
            },
            coherence: match a.coherence {
                LateralCoherence::Isotropic => Coherence::Isotropic,
                LateralCoherence::Layered => Coherence::thesis_layered(a.class),
            },
        },
        Preset::Belgian => {
            let mut b = BelgianParams::default();
            let lateral_c = b.lateral.spectrum;
            b.longitudinal = RoughRoad {
                spectrum: Spectrum::bsi(a.roughness_m3.unwrap_or(16e-6), w1, w2),
                shape,
                excitation: hybrid,
            };
            b.lateral = RoughRoad {
                spectrum: match lateral_c {
                    Spectrum::TwoSlope { c_m3, .. } => Spectrum::bsi(c_m3, w1, w2),
                    other => other,
                },
                shape,
                excitation: hybrid,
            };
            if let Some(d) = a.depth_m {
                b.gap_depth_m = d;
            }
            Model::Belgian(b)
        }
        Preset::Pothole => Model::Obstacle(Obstacle::Pothole {
            position_m: a.position_m,
            length_m: obstacle_len(0.66),
            depth_m: a.depth_m.unwrap_or(0.07),
            count: a.count,
            spacing_m: a.spacing_m,
        }),
        Preset::Curb => Model::Obstacle(Obstacle::Curb {
            position_m: a.position_m,
            height_m: a.height_m.unwrap_or(0.09),
            length_m: a.obstacle_length_m,
        }),
        Preset::Bump => Model::Obstacle(Obstacle::Bump {
            position_m: a.position_m,
            height_m: a.height_m.unwrap_or(0.075),
            top_length_m: obstacle_len(0.5),
            ramp_length_m: a.ramp_length_m,
        }),
        Preset::Cleat => Model::Obstacle(Obstacle::Cleat {
            position_m: a.position_m,
            height_m: a.height_m.unwrap_or(0.02),
            length_m: obstacle_len(0.05),
        }),
        Preset::Washboard => Model::Obstacle(Obstacle::Washboard {
            amplitude_m: a.amplitude_m,
            wavelength_m: a.wavelength_m,
            out_of_phase: a.out_of_phase,
            phase_shift_rad: a.phase_shift_rad,
        }),
    };
    (model, grid)
}
