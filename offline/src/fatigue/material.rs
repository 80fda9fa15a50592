//! Fatigue material data, as read from the `[fatigue.material]` table of a config, with
//! documented defaults for the steel of the front lower control arm (LCA).
//!
//! Default: a hot-rolled high-strength steel of the S420MC class, as used for pressed
//! control arms: R_m = 530 MPa (EN 10149-2: 480–620 MPa), R_e = 420 MPa. Fatigue values follow
//! the FKM guideline for unnotched steel: fully reversed fatigue strength
//! σ_W = f_W,σ · R_m = 0.45 · 530 = 238.5 MPa amplitude (477 MPa range) at the knee
//! N_D = 10⁶ cycles, slope k = 5 above the knee, Haibach's 2k − 1 = 9 below it, and the
//! FKM mean-stress sensitivity M_σ = 0.35·10⁻³·R_m[MPa] − 0.1 = 0.0855. These are material
//! (specimen) values: surface, size and notch factors of a real part are the analyst's
//! to apply through the config.

use super::{FatigueError, MeanStressCorrection, SnCurve};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    pub name: String,
    pub ultimate_pa: f64,
    pub yield_pa: f64,
    pub sn: SnCurve,
    pub mean_stress: MeanStressCorrection,
}

impl Default for Material {
    fn default() -> Self {
        Self::lca_steel()
    }
}

impl Material {
    /// The LCA steel defaults (see the module documentation for their sources).
    pub fn lca_steel() -> Self {
        let rm = 530e6;
        Material {
            name: "S420MC (LCA steel, FKM unnotched)".into(),
            ultimate_pa: rm,
            yield_pa: 420e6,
            sn: SnCurve {
                slope_m: 5.0,
                ref_cycles: 1e6,
                ref_range_pa: 2.0 * 0.45 * rm,
                knee_cycles: Some(1e6),
                slope_after_knee: Some(9.0),
            },
            mean_stress: MeanStressCorrection::Fkm {
                sensitivity_m: 0.35e-3 * (rm / 1e6) - 0.1,
            },
        }
    }

    /// Parses a material from TOML (the keys of this struct) and validates it.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let m: Material = toml::from_str(text).map_err(|e| e.to_string())?;
        m.validate().map_err(|e| e.to_string())?;
        Ok(m)
    }

    pub fn validate(&self) -> Result<(), FatigueError> {
        for (name, v) in [
            ("material.ultimate_pa", self.ultimate_pa),
            ("material.yield_pa", self.yield_pa),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FatigueError::Parameter {
                    name,
                    value: v,
                    expected: "a finite number > 0",
                });
            }
        }
        self.sn.validate()?;
        self.mean_stress.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lca_defaults_and_toml() {
        let m = Material::lca_steel();
        m.validate().unwrap();
        assert!((m.sn.ref_range_pa - 477e6).abs() < 1.0);
        match m.mean_stress {
            MeanStressCorrection::Fkm { sensitivity_m } => {
                assert!((sensitivity_m - 0.0855).abs() < 1e-12)
            }
            _ => panic!("FKM expected"),
        }
        let t = toml::to_string(&m).unwrap();
        let back: Material = toml::from_str(&t).unwrap();
        assert_eq!(back, m);
        let custom: Material = toml::from_str(
            "name = \"x\"\nultimate_pa = 6e8\nyield_pa = 4e8\n[sn]\nslope_m = 3.0\nref_cycles = 2e6\nref_range_pa = 9e7\n[mean_stress]\nkind = \"goodman\"\nultimate_pa = 6e8\n",
        )
        .unwrap();
        custom.validate().unwrap();
        assert_eq!(custom.sn.knee_cycles, None);
    }
}
