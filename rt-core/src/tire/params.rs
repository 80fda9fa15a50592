//! Parameters of one tire for all three fidelities, as a model file stores them per wheel
//! ([`crate::model::Wheel::tire`]), with their defaults and range checks.

use alloc::string::String;
use serde::{Deserialize, Serialize};

use crate::contact::envelope::CamParams;

/// Magic-Formula longitudinal force `F_x = D·sin(C·atan(Bκ − E(Bκ − atan Bκ)))`, `D = μ·F_z`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MagicFormulaX {
    pub b: f64,
    pub c: f64,
    /// Peak friction coefficient μ (D = μ F_z).
    pub mu: f64,
    pub e: f64,
    /// Longitudinal relaxation length σ_κ (m).
    pub relaxation_length_m: f64,
}

/// Flexible-ring (FTire-like) parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlexParams {
    /// Number of belt segments (≥ 50).
    pub segments: usize,
    /// Radial foundation (sidewall + inflation) stiffness per unit belt length (N/m²).
    pub radial_stiffness_npm2: f64,
    /// Radial foundation damping per unit belt length (N·s/m²).
    pub radial_damping_nspm2: f64,
    /// Tangential foundation stiffness per unit belt length (N/m²).
    pub tangential_stiffness_npm2: f64,
    pub tangential_damping_nspm2: f64,
    /// In-plane bending stiffness EI of the belt (N·m²).
    pub bending_stiffness_nm2: f64,
    /// Circumferential (membrane) stiffness EA of the belt (N).
    pub membrane_stiffness_n: f64,
    /// Radial stiffness of the tread elements of one segment (N/m) and their damping (N·s/m).
    pub tread_stiffness_npm: f64,
    pub tread_damping_nspm: f64,
    /// Tread rubber depth available before the belt itself touches (m).
    pub tread_depth_m: f64,
    /// Sliding friction coefficient of the tread on the road.
    pub friction: f64,
    /// Internal sub-steps per 1 ms plant step (≥ 4, i.e. ≤ 0.25 ms).
    pub substeps: usize,
}

/// Parameters of one tire for all three fidelities.
///
/// The [`Default`] is a 205/55 R16 passenger-car tire at 2.2 bar: free radius
/// 0.3166 m (16" rim + 55 % of 205 mm), vertical stiffness 230 kN/m (typical measured
/// 200–250 kN/m for this size), belt mass 7.2 kg whose vertical in-air mode on the sidewall
/// is 75 Hz, rotational belt mode ≈ 48 Hz; residual stiffness chosen so that sidewall and
/// residual stiffness in series give the same 230 kN/m; MF longitudinal coefficients of a
/// dry-road passenger tire (B 10, C 1.65, μ 1.0, E 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TireParams {
    pub free_radius_m: f64,
    pub width_m: f64,
    /// Spin inertia of rim, hub and brake disc (kg·m²): the flexible ring's wheel spins
    /// freely, driven only by the tire's own contact forces.
    pub wheel_inertia_kgm2: f64,
    /// Overall vertical stiffness k_z (N/m) and damping c_z (N·s/m) (point tire; the ring
    /// tire's series sidewall + residual stiffness equals k_z).
    pub vertical_stiffness_npm: f64,
    pub vertical_damping_nspm: f64,
    /// Number of lines across the tread width over which a 3D road is averaged (≥ 1).
    pub tread_lines: usize,
    // Rigid ring.
    pub belt_mass_kg: f64,
    pub belt_inertia_kgm2: f64,
    pub sidewall_stiffness_z_npm: f64,
    pub sidewall_damping_z_nspm: f64,
    pub sidewall_stiffness_x_npm: f64,
    pub sidewall_damping_x_nspm: f64,
    pub sidewall_stiffness_rot_nmprad: f64,
    pub sidewall_damping_rot_nmsprad: f64,
    pub residual_stiffness_npm: f64,
    pub residual_damping_nspm: f64,
    pub cam: CamParams,
    pub mf: MagicFormulaX,
    pub flex: FlexParams,
}

impl Default for TireParams {
    fn default() -> Self {
        let r0 = 0.3166;
        let kz = 230e3;
        let mb = 7.2;
        let kbz = mb * (2.0 * core::f64::consts::PI * 75.0) * (2.0 * core::f64::consts::PI * 75.0);
        let kres = 1.0 / (1.0 / kz - 1.0 / kbz);
        let ib = 0.55;
        let krot = 5.0e4;
        // Contact half-length at a 4 kN static load: a ≈ sqrt(2 R ρ) (circle chord).
        let rho = 4000.0 / kz;
        let a_contact = crate::math::sqrt(2.0 * r0 * rho);
        let ring_len = 2.0 * core::f64::consts::PI * r0;
        Self {
            free_radius_m: r0,
            width_m: 0.205,
            wheel_inertia_kgm2: 1.2,
            vertical_stiffness_npm: kz,
            vertical_damping_nspm: 150.0,
            tread_lines: 5,
            belt_mass_kg: mb,
            belt_inertia_kgm2: ib,
            sidewall_stiffness_z_npm: kbz,
            sidewall_damping_z_nspm: 2.0 * 0.05 * crate::math::sqrt(kbz * mb),
            sidewall_stiffness_x_npm: kbz,
            sidewall_damping_x_nspm: 2.0 * 0.05 * crate::math::sqrt(kbz * mb),
            sidewall_stiffness_rot_nmprad: krot,
            sidewall_damping_rot_nmsprad: 2.0 * 0.05 * crate::math::sqrt(krot * ib),
            residual_stiffness_npm: kres,
            residual_damping_nspm: 50.0,
            cam: CamParams::for_tire(r0, a_contact),
            mf: MagicFormulaX {
                b: 10.0,
                c: 1.65,
                mu: 1.0,
                e: 0.0,
                relaxation_length_m: 0.1,
            },
            flex: FlexParams {
                segments: 72,
                // A rigid translation of the ring loads the foundation by (k_r + k_t)·π·R:
                // 1.6 MN/m² in total puts the belt's vertical in-air mode at the same 75 Hz as
                // the rigid ring's; the local ring bending and the tread give the contact its
                // softness (overall stiffness checked against k_z in the tire tests).
                radial_stiffness_npm2: 1.0e6,
                radial_damping_nspm2: 2.0 * 0.05 * crate::math::sqrt(1.0e6 * mb / ring_len),
                tangential_stiffness_npm2: 0.6e6,
                tangential_damping_nspm2: 2.0 * 0.05 * crate::math::sqrt(0.6e6 * mb / ring_len),
                bending_stiffness_nm2: 8.0,
                // Moderated so that the membrane mode stays within the explicit sub-step.
                membrane_stiffness_n: 4.0e4,
                tread_stiffness_npm: 2.0e5,
                tread_damping_nspm: 30.0,
                tread_depth_m: 0.008,
                friction: 1.0,
                substeps: 8,
            },
        }
    }
}

impl TireParams {
    /// Checks that every parameter is finite and in range: the field that is not (relative
    /// to the tire, `mf.e`) and why. [`crate::model::Model::validate`] names the wheel.
    pub(crate) fn validate(&self) -> Result<(), (&'static str, String)> {
        let t = self;
        let pos = [
            ("free_radius_m", t.free_radius_m),
            ("width_m", t.width_m),
            ("wheel_inertia_kgm2", t.wheel_inertia_kgm2),
            ("vertical_stiffness_npm", t.vertical_stiffness_npm),
            ("belt_mass_kg", t.belt_mass_kg),
            ("belt_inertia_kgm2", t.belt_inertia_kgm2),
            ("sidewall_stiffness_z_npm", t.sidewall_stiffness_z_npm),
            ("sidewall_stiffness_x_npm", t.sidewall_stiffness_x_npm),
            (
                "sidewall_stiffness_rot_nmprad",
                t.sidewall_stiffness_rot_nmprad,
            ),
            ("residual_stiffness_npm", t.residual_stiffness_npm),
            ("mf.relaxation_length_m", t.mf.relaxation_length_m),
            ("mf.b", t.mf.b),
            ("mf.c", t.mf.c),
            ("cam.half_length_m", t.cam.half_length_m),
            ("cam.half_height_m", t.cam.half_height_m),
            ("cam.order", t.cam.order),
            ("flex.radial_stiffness_npm2", t.flex.radial_stiffness_npm2),
            (
                "flex.tangential_stiffness_npm2",
                t.flex.tangential_stiffness_npm2,
            ),
            ("flex.tread_stiffness_npm", t.flex.tread_stiffness_npm),
            ("flex.membrane_stiffness_n", t.flex.membrane_stiffness_n),
        ];
        for (f, x) in pos {
            if !(x.is_finite() && x > 0.0) {
                return Err((f, alloc::format!("finite and > 0 expected, got {x}")));
            }
        }
        let nonneg = [
            ("vertical_damping_nspm", t.vertical_damping_nspm),
            ("sidewall_damping_z_nspm", t.sidewall_damping_z_nspm),
            ("sidewall_damping_x_nspm", t.sidewall_damping_x_nspm),
            (
                "sidewall_damping_rot_nmsprad",
                t.sidewall_damping_rot_nmsprad,
            ),
            ("residual_damping_nspm", t.residual_damping_nspm),
            ("flex.radial_damping_nspm2", t.flex.radial_damping_nspm2),
            (
                "flex.tangential_damping_nspm2",
                t.flex.tangential_damping_nspm2,
            ),
            ("flex.bending_stiffness_nm2", t.flex.bending_stiffness_nm2),
            ("flex.tread_damping_nspm", t.flex.tread_damping_nspm),
            ("flex.tread_depth_m", t.flex.tread_depth_m),
            ("flex.friction", t.flex.friction),
            ("mf.mu", t.mf.mu),
            ("cam.base_m", t.cam.base_m),
        ];
        for (f, x) in nonneg {
            if !(x.is_finite() && x >= 0.0) {
                return Err((f, alloc::format!("finite and ≥ 0 expected, got {x}")));
            }
        }
        // Pacejka's curvature factor: E ≤ 1 keeps the force curve single-valued; NaN would reach
        // F_x in the loop (found by fuzzing the model reader).
        if !(t.mf.e.is_finite() && t.mf.e <= 1.0) {
            return Err((
                "mf.e",
                alloc::format!("finite and ≤ 1 expected, got {}", t.mf.e),
            ));
        }
        if t.tread_lines == 0 || t.tread_lines > super::MAX_TREAD_LINES {
            return Err((
                "tread_lines",
                alloc::format!(
                    "1..={} expected, got {}",
                    super::MAX_TREAD_LINES,
                    t.tread_lines
                ),
            ));
        }
        if t.flex.segments < 50 || t.flex.segments > super::flex::MAX_SEGMENTS {
            return Err((
                "flex.segments",
                alloc::format!(
                    "50..={} expected, got {}",
                    super::flex::MAX_SEGMENTS,
                    t.flex.segments
                ),
            ));
        }
        if t.flex.substeps < 4 || t.flex.substeps > 64 {
            return Err((
                "flex.substeps",
                alloc::format!(
                    "4..=64 expected (sub-step ≤ 0.25 ms), got {}",
                    t.flex.substeps
                ),
            ));
        }
        Ok(())
    }
}
