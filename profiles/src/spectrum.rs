//! Road displacement spectra: ISO 8608 one-slope, MIRA/BSI two-slope and modified Matérn.
//!
//! All spectra here are **one-sided displacement PSDs in the angular spatial frequency
//! form** `Gd(Ω)` (Ω in rad/m, `Gd` in m²/(rad/m) = m³), as in the seed's eqs. 4.2–4.9, so
//! that the profile variance is `σ² = ∫₀^∞ Gd(Ω) dΩ`. The cyclic form used by ISO 8608's
//! class table is `Gd(n) = 2π·Gd(Ω)` at `Ω = 2πn` (n in cycles/m); both integrate to the
//! same variance. Mixing the two forms is the classic factor-2π defect, so every public
//! quantity carries its form in its name (`gd_n0_m3`, `gd_omega0_m3`).
//!
//! Each spectrum is zero outside its band (the thesis's "0, otherwise"), and
//! [`Spectrum::integral`] integrates it exactly (analytically for the power laws), which the
//! generators use to give each DFT cell exactly the variance the spectrum puts there.

use crate::error::RoadError;
use std::f64::consts::PI;

/// A spatial frequency band `[lo, hi]` in rad/m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Band {
    pub lo_rad_per_m: f64,
    pub hi_rad_per_m: f64,
}

impl Band {
    /// A band given in cycles/m (as the thesis writes `2π·[a, b]`).
    pub fn cycles(lo_cycles_per_m: f64, hi_cycles_per_m: f64) -> Self {
        Band {
            lo_rad_per_m: 2.0 * PI * lo_cycles_per_m,
            hi_rad_per_m: 2.0 * PI * hi_cycles_per_m,
        }
    }
}

/// ISO 8608 band of eq. 4.4: Ω ∈ 2π·[0.011, 2.83] rad/m.
pub const ISO_BAND_CYCLES_PER_M: (f64, f64) = (0.011, 2.83);
/// MIRA/BSI band of eqs. 4.5/4.6: Ω ∈ 2π·[0.01, 10] rad/m, slopes meeting at 2π·0.2.
pub const BSI_BAND_CYCLES_PER_M: (f64, f64) = (0.01, 10.0);
/// Break between the two slopes of eqs. 4.5/4.6 (cycles/m).
pub const BSI_BREAK_CYCLES_PER_M: f64 = 0.2;
/// ISO 8608 reference spatial frequency n0 (cycles/m).
pub const N0_CYCLES_PER_M: f64 = 0.1;
/// Reference angular spatial frequency Ω0 of the seed's Table 4.2 (rad/m).
pub const OMEGA0_RAD_PER_M: f64 = 1.0;

/// ISO 8608 road class A (very good) to H (very poor).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum IsoClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl IsoClass {
    pub const ALL: [IsoClass; 8] = [
        IsoClass::A,
        IsoClass::B,
        IsoClass::C,
        IsoClass::D,
        IsoClass::E,
        IsoClass::F,
        IsoClass::G,
        IsoClass::H,
    ];

    /// 0 for A … 7 for H.
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn letter(self) -> char {
        (b'A' + self as u8) as char
    }

    /// Parses "A".."H" (case-insensitive).
    pub fn parse(s: &str) -> Option<IsoClass> {
        let b = s.trim().to_ascii_uppercase();
        let c = b.as_bytes();
        if c.len() == 1 && (b'A'..=b'H').contains(&c[0]) {
            Some(IsoClass::ALL[(c[0] - b'A') as usize])
        } else {
            None
        }
    }

    /// Class mean of `Gd(Ω0)` at Ω0 = 1 rad/m (seed Table 4.2, m³): 1e-6·4^i.
    pub fn gd_omega0_m3(self) -> f64 {
        1e-6 * 4f64.powi(self.index() as i32)
    }

    /// ISO 8608 class mean of `Gd(n0)` at n0 = 0.1 cycles/m (m³): 16e-6·4^i.
    pub fn gd_n0_m3(self) -> f64 {
        16e-6 * 4f64.powi(self.index() as i32)
    }

    /// `(C_m, C_0)` of the seed's Table 4.3 (m³ at Ω0 = 1 rad/m): the split of the class
    /// roughness into the laterally uniform layer and the lateral disturbance layer of the
    /// multi-variate road. (The table's G row, 3842 + 256 = 4098, is a typo for 3840.)
    pub fn split_m3(self) -> (f64, f64) {
        let c0_e6 = [0.125, 0.5, 2.0, 4.0, 16.0, 64.0, 256.0, 1024.0][self.index()];
        let c = self.gd_omega0_m3();
        (c - c0_e6 * 1e-6, c0_e6 * 1e-6)
    }

    /// The class whose band holds `gd_n0_m3`: boundaries are the geometric means between
    /// class means (A/B at 32e-6 m³). Values below A are A, above H are H. `None` for
    /// non-finite or non-positive input.
    pub fn classify_gd_n0(gd_n0_m3: f64) -> Option<IsoClass> {
        if !(gd_n0_m3.is_finite() && gd_n0_m3 > 0.0) {
            return None;
        }
        let i = (libm::log(gd_n0_m3 / 16e-6) / libm::log(4f64)).round();
        Some(IsoClass::ALL[i.clamp(0.0, 7.0) as usize])
    }
}

/// A one-sided displacement spectrum `Gd(Ω)` (m³), zero outside its band.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Spectrum {
    /// ISO 8608 one-slope, eq. 4.2: `Gd(Ω) = gd_omega0·(Ω/Ω0)^−w`.
    OneSlope {
        gd_omega0_m3: f64,
        omega0_rad_per_m: f64,
        waviness: f64,
        band: Band,
    },
    /// Two-slope, eqs. 4.5 (MIRA, `c = 10^a0`, Ω0 = 2π·0.2) and 4.6 (BSI, Ω0 = 1 rad/m):
    /// `c·(Ω/Ω0)^−w1` below `omega_break`, `c·(Ω/Ω0)^−w2` above. Note that 4.6 as written is
    /// discontinuous at the break unless Ω0 equals it; we implement it as written.
    TwoSlope {
        c_m3: f64,
        omega0_rad_per_m: f64,
        w1: f64,
        w2: f64,
        omega_break_rad_per_m: f64,
        band: Band,
    },
    /// Modified Matérn, eq. 4.9:
    /// `C/(c² + (Ω/Ω0)²)^{w1/2} + C/(c² + (Ω/Ω0)²)^{w2/2}`.
    Matern {
        c_m3: f64,
        corner: f64,
        omega0_rad_per_m: f64,
        w1: f64,
        w2: f64,
        band: Band,
    },
}

impl Spectrum {
    /// ISO 8608 one-slope spectrum of eq. 4.4 for a class: w = 2, `C` from Table 4.2.
    pub fn iso(class: IsoClass) -> Self {
        Self::one_slope(class.gd_omega0_m3(), 2.0)
    }

    /// One-slope spectrum with `Gd(Ω0 = 1 rad/m) = gd_omega0_m3` over the ISO band.
    pub fn one_slope(gd_omega0_m3: f64, waviness: f64) -> Self {
        Spectrum::OneSlope {
            gd_omega0_m3,
            omega0_rad_per_m: OMEGA0_RAD_PER_M,
            waviness,
            band: Band::cycles(ISO_BAND_CYCLES_PER_M.0, ISO_BAND_CYCLES_PER_M.1),
        }
    }

    /// BSI two-slope spectrum of eq. 4.6 (`C·Ω^−w`, Ω0 = 1 rad/m).
    pub fn bsi(c_m3: f64, w1: f64, w2: f64) -> Self {
        Spectrum::TwoSlope {
            c_m3,
            omega0_rad_per_m: OMEGA0_RAD_PER_M,
            w1,
            w2,
            omega_break_rad_per_m: 2.0 * PI * BSI_BREAK_CYCLES_PER_M,
            band: Band::cycles(BSI_BAND_CYCLES_PER_M.0, BSI_BAND_CYCLES_PER_M.1),
        }
    }

    /// MIRA two-slope spectrum of eq. 4.5 (`10^a0·(Ω/Ω0)^−w`, Ω0 = 2π·0.2 rad/m).
    pub fn mira(a0: f64, w1: f64, w2: f64) -> Self {
        let omega_break = 2.0 * PI * BSI_BREAK_CYCLES_PER_M;
        Spectrum::TwoSlope {
            c_m3: libm::pow(10f64, a0),
            omega0_rad_per_m: omega_break,
            w1,
            w2,
            omega_break_rad_per_m: omega_break,
            band: Band::cycles(BSI_BAND_CYCLES_PER_M.0, BSI_BAND_CYCLES_PER_M.1),
        }
    }

    /// Modified Matérn spectrum of eq. 4.9 over the BSI band, Ω0 = 1 rad/m.
    pub fn matern(c_m3: f64, corner: f64, w1: f64, w2: f64) -> Self {
        Spectrum::Matern {
            c_m3,
            corner,
            omega0_rad_per_m: OMEGA0_RAD_PER_M,
            w1,
            w2,
            band: Band::cycles(BSI_BAND_CYCLES_PER_M.0, BSI_BAND_CYCLES_PER_M.1),
        }
    }

    pub fn band(&self) -> Band {
        match *self {
            Spectrum::OneSlope { band, .. }
            | Spectrum::TwoSlope { band, .. }
            | Spectrum::Matern { band, .. } => band,
        }
    }

    /// The same spectrum scaled by `factor` (variance × factor).
    pub fn scaled(&self, factor: f64) -> Self {
        let mut s = *self;
        match &mut s {
            Spectrum::OneSlope { gd_omega0_m3, .. } => *gd_omega0_m3 *= factor,
            Spectrum::TwoSlope { c_m3, .. } | Spectrum::Matern { c_m3, .. } => *c_m3 *= factor,
        }
        s
    }

    /// Checks that every parameter is finite and in range, naming the first bad one.
    pub fn validate(&self) -> Result<(), RoadError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(RoadError::not_positive(name, v))
            }
        };
        let fin = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(RoadError::not_finite(name, v))
            }
        };
        let b = self.band();
        pos("band low", b.lo_rad_per_m)?;
        pos("band high", b.hi_rad_per_m)?;
        if b.hi_rad_per_m <= b.lo_rad_per_m {
            return Err(RoadError::Inconsistent(
                "band high must exceed band low".into(),
            ));
        }
        match *self {
            Spectrum::OneSlope {
                gd_omega0_m3,
                omega0_rad_per_m,
                waviness,
                ..
            } => {
                if !(gd_omega0_m3.is_finite() && gd_omega0_m3 >= 0.0) {
                    return Err(RoadError::out_of_range(
                        "roughness C",
                        gd_omega0_m3,
                        "finite and >= 0",
                    ));
                }
                pos("Omega0", omega0_rad_per_m)?;
                fin("waviness w", waviness)
            }
            Spectrum::TwoSlope {
                c_m3,
                omega0_rad_per_m,
                w1,
                w2,
                omega_break_rad_per_m,
                ..
            } => {
                if !(c_m3.is_finite() && c_m3 >= 0.0) {
                    return Err(RoadError::out_of_range(
                        "roughness C",
                        c_m3,
                        "finite and >= 0",
                    ));
                }
                pos("Omega0", omega0_rad_per_m)?;
                pos("break frequency", omega_break_rad_per_m)?;
                fin("w1", w1)?;
                fin("w2", w2)
            }
            Spectrum::Matern {
                c_m3,
                corner,
                omega0_rad_per_m,
                w1,
                w2,
                ..
            } => {
                if !(c_m3.is_finite() && c_m3 >= 0.0) {
                    return Err(RoadError::out_of_range(
                        "roughness C",
                        c_m3,
                        "finite and >= 0",
                    ));
                }
                pos("Matérn corner c", corner)?;
                pos("Omega0", omega0_rad_per_m)?;
                pos("w1", w1)?;
                pos("w2", w2)
            }
        }
    }

    /// `Gd(Ω)` (m³) at `omega` (rad/m); 0 outside the band.
    pub fn gd(&self, omega_rad_per_m: f64) -> f64 {
        let b = self.band();
        if !(omega_rad_per_m >= b.lo_rad_per_m && omega_rad_per_m <= b.hi_rad_per_m) {
            return 0.0;
        }
        match *self {
            Spectrum::OneSlope {
                gd_omega0_m3,
                omega0_rad_per_m,
                waviness,
                ..
            } => gd_omega0_m3 * libm::pow(omega_rad_per_m / omega0_rad_per_m, -waviness),
            Spectrum::TwoSlope {
                c_m3,
                omega0_rad_per_m,
                w1,
                w2,
                omega_break_rad_per_m,
                ..
            } => {
                let w = if omega_rad_per_m < omega_break_rad_per_m {
                    w1
                } else {
                    w2
                };
                c_m3 * libm::pow(omega_rad_per_m / omega0_rad_per_m, -w)
            }
            Spectrum::Matern {
                c_m3,
                corner,
                omega0_rad_per_m,
                w1,
                w2,
                ..
            } => {
                let r = omega_rad_per_m / omega0_rad_per_m;
                let d = corner * corner + r * r;
                c_m3 * (libm::pow(d, -0.5 * w1) + libm::pow(d, -0.5 * w2))
            }
        }
    }

    /// The waviness (log-log slope magnitude) in force at `omega`, used by the isotropic
    /// coherence model. For the Matérn spectrum it is the local slope.
    pub fn local_waviness(&self, omega_rad_per_m: f64) -> f64 {
        match *self {
            Spectrum::OneSlope { waviness, .. } => waviness,
            Spectrum::TwoSlope {
                w1,
                w2,
                omega_break_rad_per_m,
                ..
            } => {
                if omega_rad_per_m < omega_break_rad_per_m {
                    w1
                } else {
                    w2
                }
            }
            Spectrum::Matern { .. } => {
                let h = 1e-3;
                let a = self.gd(omega_rad_per_m * (1.0 - h));
                let b = self.gd(omega_rad_per_m * (1.0 + h));
                if a > 0.0 && b > 0.0 {
                    -libm::log(b / a) / libm::log((1.0 + h) / (1.0 - h))
                } else {
                    2.0
                }
            }
        }
    }

    /// `∫_a^b Gd(Ω) dΩ` (m²): exact for the power laws, 8-point Gauss–Legendre on
    /// log-spaced pieces (relative error < 1e-10 for these smooth integrands) for Matérn.
    pub fn integral(&self, a_rad_per_m: f64, b_rad_per_m: f64) -> f64 {
        let band = self.band();
        let a = a_rad_per_m.max(band.lo_rad_per_m);
        let b = b_rad_per_m.min(band.hi_rad_per_m);
        if b.is_nan() || a.is_nan() || b <= a {
            return 0.0;
        }
        match *self {
            Spectrum::OneSlope {
                gd_omega0_m3,
                omega0_rad_per_m,
                waviness,
                ..
            } => power_integral(gd_omega0_m3, omega0_rad_per_m, waviness, a, b),
            Spectrum::TwoSlope {
                c_m3,
                omega0_rad_per_m,
                w1,
                w2,
                omega_break_rad_per_m: wb,
                ..
            } => {
                let mut s = 0.0;
                if a < wb {
                    s += power_integral(c_m3, omega0_rad_per_m, w1, a, b.min(wb));
                }
                if b > wb {
                    s += power_integral(c_m3, omega0_rad_per_m, w2, a.max(wb), b);
                }
                s
            }
            Spectrum::Matern { .. } => {
                let pieces = (libm::log(b / a) / libm::log(1.2f64)).ceil().max(1.0) as usize;
                let r = libm::pow(b / a, 1.0 / pieces as f64);
                let mut s = 0.0;
                let mut lo = a;
                for _ in 0..pieces {
                    let hi = lo * r;
                    s += gauss_legendre8(|x| self.gd(x), lo, hi.min(b));
                    lo = hi;
                }
                s
            }
        }
    }

    /// The variance (m²) of a profile with this spectrum: its integral over the band.
    pub fn variance_m2(&self) -> f64 {
        let b = self.band();
        self.integral(b.lo_rad_per_m, b.hi_rad_per_m)
    }
}

/// `∫_a^b c·(Ω/Ω0)^−w dΩ`.
fn power_integral(c: f64, omega0: f64, w: f64, a: f64, b: f64) -> f64 {
    if (w - 1.0).abs() < 1e-12 {
        c * omega0 * libm::log(b / a)
    } else {
        let e = 1.0 - w;
        c * libm::pow(omega0, w) * (libm::pow(b, e) - libm::pow(a, e)) / e
    }
}

fn gauss_legendre8(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let m = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let mut s = 0.0;
    for i in 0..4 {
        s += W[i] * (f(m - h * X[i]) + f(m + h * X[i]));
    }
    s * h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_table_matches_iso_and_seed() {
        assert_eq!(IsoClass::A.gd_n0_m3(), 16e-6);
        assert_eq!(IsoClass::C.gd_omega0_m3(), 16e-6);
        assert!((IsoClass::H.gd_omega0_m3() - 16384e-6).abs() < 1e-15);
        // Boundary A/B is the geometric mean 32e-6 (n-form).
        assert_eq!(IsoClass::classify_gd_n0(31.9e-6), Some(IsoClass::A));
        assert_eq!(IsoClass::classify_gd_n0(32.1e-6), Some(IsoClass::B));
        assert_eq!(IsoClass::classify_gd_n0(1.0), Some(IsoClass::H));
        assert_eq!(IsoClass::classify_gd_n0(f64::NAN), None);
        assert_eq!(IsoClass::parse("c"), Some(IsoClass::C));
        assert_eq!(IsoClass::parse("I"), None);
        let (cm, c0) = IsoClass::D.split_m3();
        assert!((cm - 60e-6).abs() < 1e-15 && (c0 - 4e-6).abs() < 1e-15);
    }

    #[test]
    fn iso_variance_is_the_closed_form_integral() {
        // ∫ C Ω^-2 dΩ over 2π[0.011, 2.83] = C (1/a − 1/b).
        let s = Spectrum::iso(IsoClass::C);
        let (a, b) = (2.0 * PI * 0.011, 2.0 * PI * 2.83);
        let expect = 16e-6 * (1.0 / a - 1.0 / b);
        assert!((s.variance_m2() / expect - 1.0).abs() < 1e-12);
        // σ ≈ 15.3 mm for class C: a familiar figure.
        assert!((expect.sqrt() - 0.01525).abs() < 1e-4, "{}", expect.sqrt());
        assert_eq!(s.gd(0.01), 0.0);
        assert_eq!(s.gd(1.0), 16e-6);
    }

    #[test]
    fn numeric_and_analytic_integrals_agree() {
        // A Matérn spectrum with a tiny corner is a sum of two power laws: compare with them.
        let m = Spectrum::matern(1e-6, 1e-9, 2.6, 2.1);
        let p1 = Spectrum::TwoSlope {
            c_m3: 1e-6,
            omega0_rad_per_m: 1.0,
            w1: 2.6,
            w2: 2.6,
            omega_break_rad_per_m: 1.0,
            band: m.band(),
        };
        let p2 = Spectrum::TwoSlope {
            c_m3: 1e-6,
            omega0_rad_per_m: 1.0,
            w1: 2.1,
            w2: 2.1,
            omega_break_rad_per_m: 1.0,
            band: m.band(),
        };
        let expect = p1.variance_m2() + p2.variance_m2();
        assert!((m.variance_m2() / expect - 1.0).abs() < 1e-9);
        // Two-slope split at the break.
        let s = Spectrum::bsi(16e-6, 2.6, 2.1);
        let wb = 2.0 * PI * 0.2;
        let whole = s.integral(0.0, 100.0);
        let parts = s.integral(0.0, wb) + s.integral(wb, 100.0);
        assert!((whole / parts - 1.0).abs() < 1e-12);
        assert_eq!(s.local_waviness(0.5), 2.6);
        assert_eq!(s.local_waviness(5.0), 2.1);
    }
}
