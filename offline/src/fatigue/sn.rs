//! S-N (Wöhler) curves and mean-stress correction: how many cycles of a given stress range a
//! material survives, and how a cycle's mean stress shifts that.
//!
//! The S-N curve is Basquin's power law on stress *ranges* at R = −1,
//! `N = N_c · (S_c / S)^m`, with an optional knee at `N_k` cycles: below the knee stress
//! either infinite life (a classical endurance limit) or a second slope `m₂` (Haibach's
//! modification, usually `2m − 1`, so that small cycles still damage a part that has been
//! loaded above the knee). Mean-stress corrections map a cycle (range, mean) to the range of
//! the fully reversed cycle that does the same damage.

use super::FatigueError;
use serde::{Deserialize, Serialize};

/// A Basquin S-N curve on stress ranges (Pa), optionally with a knee.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnCurve {
    /// Basquin slope `m` (the exponent of `N ∝ S^−m`).
    pub slope_m: f64,
    /// Reference point of the curve: `ref_cycles` at `ref_range_pa`.
    pub ref_cycles: f64,
    pub ref_range_pa: f64,
    /// Knee (cycles). `None`: pure Basquin everywhere.
    #[serde(default)]
    pub knee_cycles: Option<f64>,
    /// Slope below the knee; `None` with a knee: infinite life below it (endurance limit).
    #[serde(default)]
    pub slope_after_knee: Option<f64>,
}

impl SnCurve {
    /// Pure Basquin, no knee.
    pub fn basquin(slope_m: f64, ref_cycles: f64, ref_range_pa: f64) -> Result<Self, FatigueError> {
        let c = SnCurve {
            slope_m,
            ref_cycles,
            ref_range_pa,
            knee_cycles: None,
            slope_after_knee: None,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks that every parameter is finite and positive, and that a second slope is at
    /// least the first (the curve flattens below the knee).
    pub fn validate(&self) -> Result<(), FatigueError> {
        let pos = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(FatigueError::Parameter {
                    name,
                    value: v,
                    expected: "a finite number > 0",
                })
            }
        };
        pos("sn.slope_m", self.slope_m)?;
        pos("sn.ref_cycles", self.ref_cycles)?;
        pos("sn.ref_range_pa", self.ref_range_pa)?;
        if let Some(k) = self.knee_cycles {
            pos("sn.knee_cycles", k)?;
        }
        if let Some(m2) = self.slope_after_knee {
            pos("sn.slope_after_knee", m2)?;
            if self.knee_cycles.is_none() {
                return Err(FatigueError::Parameter {
                    name: "sn.slope_after_knee",
                    value: m2,
                    expected: "to be given together with sn.knee_cycles",
                });
            }
            if m2 < self.slope_m {
                return Err(FatigueError::Parameter {
                    name: "sn.slope_after_knee",
                    value: m2,
                    expected: "a slope >= sn.slope_m (the curve flattens below the knee)",
                });
            }
        }
        Ok(())
    }

    /// Stress range at the knee (Pa), if there is a knee.
    pub fn knee_range_pa(&self) -> Option<f64> {
        self.knee_cycles
            .map(|nk| self.ref_range_pa * (self.ref_cycles / nk).powf(1.0 / self.slope_m))
    }

    /// Cycles to failure at a stress range (Pa); infinite for zero range or below an
    /// endurance limit. For many cycles, prepare the curve once ([`PreparedSn`]).
    #[inline]
    pub fn cycles_to_failure(&self, range_pa: f64) -> f64 {
        PreparedSn::new(*self).cycles_to_failure(range_pa)
    }
}

/// An S-N curve prepared for judging many cycles (a rainflow count per plane and node):
/// the knee's stress range is computed once instead of for every cycle below the knee, and a
/// cycle clearly below the knee goes straight to the second slope (or to infinite life)
/// without evaluating Basquin's power above the knee first. The numbers are the curve's
/// formula's, bit for bit: the same powers of the same operands; only powers whose result
/// was thrown away are skipped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedSn {
    curve: SnCurve,
    /// Stress range at the knee (Pa); unused without a knee.
    knee_range_pa: f64,
    /// Ranges below this (Pa) are below the knee by a margin no rounding of
    /// `N(S) > knee_cycles` can undo: `(1 − δ)^−m ≥ 1 + m·δ = 1 + 10⁻⁹`, against the few
    /// units of 10⁻¹⁶ of the powers' rounding. Zero without a knee.
    surely_below_knee_pa: f64,
}

impl PreparedSn {
    pub fn new(curve: SnCurve) -> Self {
        let (knee_range_pa, surely_below_knee_pa) = match curve.knee_range_pa() {
            Some(sk) => {
                let delta = (1e-9 / curve.slope_m).min(0.5);
                (sk, sk * (1.0 - delta))
            }
            None => (f64::NAN, 0.0),
        };
        PreparedSn {
            curve,
            knee_range_pa,
            surely_below_knee_pa,
        }
    }

    pub fn curve(&self) -> &SnCurve {
        &self.curve
    }

    /// Cycles to failure at a stress range (Pa), as [`SnCurve::cycles_to_failure`] says.
    #[inline]
    pub fn cycles_to_failure(&self, range_pa: f64) -> f64 {
        if range_pa <= 0.0 {
            return f64::INFINITY;
        }
        let c = &self.curve;
        if range_pa >= self.surely_below_knee_pa {
            let n = c.ref_cycles * (c.ref_range_pa / range_pa).powf(c.slope_m);
            match c.knee_cycles {
                Some(nk) if n > nk => {}
                _ => return n,
            }
        }
        // Below the knee (a knee exists: without one, `surely_below_knee_pa` is 0).
        match (c.knee_cycles, c.slope_after_knee) {
            (Some(nk), Some(m2)) => nk * (self.knee_range_pa / range_pa).powf(m2),
            _ => f64::INFINITY,
        }
    }
}

/// Mean-stress correction: the fully reversed (R = −1) range equivalent to a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum MeanStressCorrection {
    /// Ranges are used as counted.
    None,
    /// Goodman: `S_a,eq = S_a / (1 − S_m / R_m)` for tensile means; compressive means get no
    /// credit (`S_a,eq = S_a`), the usual conservative practice.
    Goodman { ultimate_pa: f64 },
    /// FKM guideline's piecewise-linear Haigh diagram with mean-stress sensitivity `M`
    /// (steel: `M = 0.35·10⁻³·R_m[MPa] − 0.1`): regions R > 1, −∞ ≤ R ≤ 0, 0 < R < 0.5,
    /// R ≥ 0.5 with slopes 0, M, M/3, 0.
    Fkm { sensitivity_m: f64 },
}

impl MeanStressCorrection {
    pub fn validate(&self) -> Result<(), FatigueError> {
        match *self {
            MeanStressCorrection::None => Ok(()),
            MeanStressCorrection::Goodman { ultimate_pa }
                if ultimate_pa.is_finite() && ultimate_pa > 0.0 =>
            {
                Ok(())
            }
            MeanStressCorrection::Goodman { ultimate_pa } => Err(FatigueError::Parameter {
                name: "mean_stress.ultimate_pa",
                value: ultimate_pa,
                expected: "a finite number > 0",
            }),
            MeanStressCorrection::Fkm { sensitivity_m } if (0.0..1.0).contains(&sensitivity_m) => {
                Ok(())
            }
            MeanStressCorrection::Fkm { sensitivity_m } => Err(FatigueError::Parameter {
                name: "mean_stress.sensitivity_m",
                value: sensitivity_m,
                expected: "a number in [0, 1)",
            }),
        }
    }

    /// Equivalent fully reversed range (Pa) of a cycle with `range_pa` and `mean_pa`.
    /// Infinite when a Goodman mean reaches the ultimate strength (static failure).
    #[inline]
    pub fn equivalent_range(&self, range_pa: f64, mean_pa: f64) -> f64 {
        let sa = 0.5 * range_pa;
        let sa_eq = match *self {
            MeanStressCorrection::None => sa,
            MeanStressCorrection::Goodman { ultimate_pa } => {
                if mean_pa <= 0.0 {
                    sa
                } else if mean_pa >= ultimate_pa {
                    f64::INFINITY
                } else {
                    sa / (1.0 - mean_pa / ultimate_pa)
                }
            }
            MeanStressCorrection::Fkm { sensitivity_m: m } => {
                let sm = mean_pa;
                if sa <= 0.0 {
                    0.0
                } else if sm < -sa {
                    // Region I (R > 1, fully compressive): constant amplitude.
                    sa * (1.0 - m)
                } else if sm <= sa {
                    // Region II (−∞ ≤ R ≤ 0).
                    sa + m * sm
                } else if sm < 3.0 * sa {
                    // Region III (0 < R < 0.5).
                    (1.0 + m) / (1.0 + m / 3.0) * (sa + m / 3.0 * sm)
                } else {
                    // Region IV (R ≥ 0.5): constant amplitude.
                    sa * (1.0 + m) * (1.0 + m) / (1.0 + m / 3.0)
                }
            }
        };
        2.0 * sa_eq
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basquin_and_knees() {
        let c = SnCurve::basquin(5.0, 1e6, 400e6).unwrap();
        assert_eq!(c.cycles_to_failure(400e6), 1e6);
        assert!((c.cycles_to_failure(200e6) / 32e6 - 1.0).abs() < 1e-12);
        assert_eq!(c.cycles_to_failure(0.0), f64::INFINITY);
        let e = SnCurve {
            knee_cycles: Some(2e6),
            ..c
        };
        let sk = e.knee_range_pa().unwrap();
        assert!((sk - 400e6 * 0.5f64.powf(0.2)).abs() < 1.0);
        assert_eq!(e.cycles_to_failure(sk * 0.999), f64::INFINITY);
        assert!((e.cycles_to_failure(sk * 1.001) / 2e6 - 1.001f64.powf(-5.0)).abs() < 1e-9);
        let h = SnCurve {
            slope_after_knee: Some(9.0),
            ..e
        };
        // Continuous at the knee; slope 9 below it.
        assert!((h.cycles_to_failure(sk) / 2e6 - 1.0).abs() < 1e-12);
        assert!((h.cycles_to_failure(sk / 2.0) / (2e6 * 512.0) - 1.0).abs() < 1e-12);
        assert!(SnCurve::basquin(-5.0, 1e6, 1.0).is_err());
        assert!(SnCurve::basquin(5.0, f64::NAN, 1.0).is_err());
        assert!(
            SnCurve {
                slope_after_knee: Some(3.0),
                ..e
            }
            .validate()
            .is_err()
        );
    }

    /// The curve's formula as written before [`PreparedSn`]: Basquin first, the knee's range
    /// recomputed below the knee.
    fn reference_cycles_to_failure(c: &SnCurve, range_pa: f64) -> f64 {
        if range_pa <= 0.0 {
            return f64::INFINITY;
        }
        let n = c.ref_cycles * (c.ref_range_pa / range_pa).powf(c.slope_m);
        match c.knee_cycles {
            Some(nk) if n > nk => match c.slope_after_knee {
                None => f64::INFINITY,
                Some(m2) => {
                    let sk = c.ref_range_pa * (c.ref_cycles / nk).powf(1.0 / c.slope_m);
                    nk * (sk / range_pa).powf(m2)
                }
            },
            _ => n,
        }
    }

    #[test]
    fn prepared_curve_gives_the_formula_bit_for_bit_around_the_knee() {
        let base = SnCurve::basquin(5.0, 1e6, 477e6).unwrap();
        let curves = [
            base,
            SnCurve {
                knee_cycles: Some(1e6),
                slope_after_knee: Some(9.0),
                ..base
            },
            SnCurve {
                knee_cycles: Some(2e6),
                ..base
            },
            SnCurve {
                slope_m: 3.7,
                knee_cycles: Some(5e6),
                slope_after_knee: Some(6.4),
                ..base
            },
        ];
        for c in curves {
            let p = PreparedSn::new(c);
            let sk = c.knee_range_pa().unwrap_or(300e6);
            let mut ranges = vec![0.0, -1.0, 1e-3, 1e3, 1e6, 50e6, 477e6, 2e9, f64::INFINITY];
            // Densely around the knee, down to single units in the last place.
            for i in -2000..=2000 {
                ranges.push(sk * (1.0 + i as f64 * 1e-12));
                ranges.push(sk * (1.0 + i as f64 * 1e-6));
                ranges.push(f64::from_bits((sk.to_bits() as i64 + i) as u64));
            }
            for r in ranges {
                let (a, b) = (p.cycles_to_failure(r), reference_cycles_to_failure(&c, r));
                assert_eq!(a.to_bits(), b.to_bits(), "{c:?} at {r}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn goodman() {
        let g = MeanStressCorrection::Goodman { ultimate_pa: 500e6 };
        assert_eq!(g.equivalent_range(100e6, 0.0), 100e6);
        assert!((g.equivalent_range(100e6, 250e6) - 200e6).abs() < 1e-6);
        assert_eq!(g.equivalent_range(100e6, -250e6), 100e6);
        assert_eq!(g.equivalent_range(100e6, 500e6), f64::INFINITY);
    }

    #[test]
    fn fkm_haigh_diagram_is_continuous_with_the_right_slopes() {
        let m = 0.2;
        let f = MeanStressCorrection::Fkm { sensitivity_m: m };
        let sa = 50.0;
        let eq = |sm: f64| 0.5 * f.equivalent_range(2.0 * sa, sm);
        assert_eq!(eq(0.0), sa); // R = −1 unchanged
        assert!((eq(sa) - sa * (1.0 + m)).abs() < 1e-12); // R = 0
        for b in [-sa, sa, 3.0 * sa] {
            assert!((eq(b - 1e-9) - eq(b + 1e-9)).abs() < 1e-6, "jump at {b}");
        }
        // Slopes d(S_aeq)/d(S_m): 0, M, M(1+M)/(1+M/3)... per region.
        let slope = |a: f64, b: f64| (eq(b) - eq(a)) / (b - a);
        assert!(slope(-200.0, -100.0).abs() < 1e-12);
        assert!((slope(-20.0, 20.0) - m).abs() < 1e-12);
        assert!((slope(60.0, 140.0) - (1.0 + m) / (1.0 + m / 3.0) * m / 3.0).abs() < 1e-12);
        assert!(slope(200.0, 400.0).abs() < 1e-12);
        assert!(
            MeanStressCorrection::Fkm { sensitivity_m: 1.5 }
                .validate()
                .is_err()
        );
    }
}
