//! Deterministic roads of seed section 4.7: single events (pothole, curb, trapezoid bump,
//! cleat) and the periodic washboard, in phase or out of phase across the road.
//!
//! Events are square waves of the grid (eq. 4.25): a grid node is inside an event if its
//! index lies in `[round(position/dx), round((position + length)/dx))`, so depths and heights
//! are exact and lengths are exact multiples of dx. The bump's flanks are linear ramps. The
//! washboard is eq. 4.26, `A·sin(2π·u/λ + φ)`; out of phase, the left half of the road
//! (v > 0) has `φ` = the phase shift (π/2 in the thesis), the right half `φ = 0`, so two
//! tracks on either side correlate as `cos(φ)`.

use crate::error::RoadError;
use crate::surface::{Surface, lateral_positions};

/// A deterministic road feature. Lengths and positions along u (m), heights up (m).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Obstacle {
    /// `count` potholes of `length_m` × `depth_m`, `spacing_m` apart (start to start).
    Pothole {
        position_m: f64,
        length_m: f64,
        depth_m: f64,
        count: usize,
        spacing_m: f64,
    },
    /// A step up of `height_m` that lasts `length_m` (to the end of the road if `None`).
    Curb {
        position_m: f64,
        height_m: f64,
        length_m: Option<f64>,
    },
    /// A trapezoid: ramps of `ramp_length_m` each side of a flat top of `top_length_m`.
    Bump {
        position_m: f64,
        height_m: f64,
        top_length_m: f64,
        ramp_length_m: f64,
    },
    /// A rectangular cleat (tire test bar).
    Cleat {
        position_m: f64,
        height_m: f64,
        length_m: f64,
    },
    /// Sinusoidal washboard over the whole road.
    Washboard {
        amplitude_m: f64,
        wavelength_m: f64,
        out_of_phase: bool,
        phase_shift_rad: f64,
    },
}

impl Obstacle {
    /// Thesis pothole: 660 mm long, 70 mm deep, a series of three (5 m apart), from u = 10 m.
    pub const POTHOLE: Obstacle = Obstacle::Pothole {
        position_m: 10.0,
        length_m: 0.66,
        depth_m: 0.07,
        count: 3,
        spacing_m: 5.0,
    };
    /// Thesis curb: 90 mm, from u = 10 m to the end.
    pub const CURB: Obstacle = Obstacle::Curb {
        position_m: 10.0,
        height_m: 0.09,
        length_m: None,
    };
    pub const BUMP: Obstacle = Obstacle::Bump {
        position_m: 10.0,
        height_m: 0.075,
        top_length_m: 0.5,
        ramp_length_m: 0.3,
    };
    pub const CLEAT: Obstacle = Obstacle::Cleat {
        position_m: 10.0,
        height_m: 0.02,
        length_m: 0.05,
    };
    pub const WASHBOARD: Obstacle = Obstacle::Washboard {
        amplitude_m: 0.02,
        wavelength_m: 1.0,
        out_of_phase: false,
        phase_shift_rad: std::f64::consts::FRAC_PI_2,
    };

    fn validate(&self) -> Result<(), RoadError> {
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
        match *self {
            Obstacle::Pothole {
                position_m,
                length_m,
                depth_m,
                count,
                spacing_m,
            } => {
                fin("position", position_m)?;
                pos("obstacle length", length_m)?;
                pos("depth", depth_m)?;
                if count == 0 {
                    return Err(RoadError::Inconsistent(
                        "pothole count must be at least 1".into(),
                    ));
                }
                if count > 1 && !(spacing_m.is_finite() && spacing_m > length_m) {
                    return Err(RoadError::Inconsistent(format!(
                        "pothole spacing must exceed the pothole length {length_m}, got {spacing_m}"
                    )));
                }
                Ok(())
            }
            Obstacle::Curb {
                position_m,
                height_m,
                length_m,
            } => {
                fin("position", position_m)?;
                pos("height", height_m)?;
                length_m.map_or(Ok(()), |l| pos("obstacle length", l))
            }
            Obstacle::Bump {
                position_m,
                height_m,
                top_length_m,
                ramp_length_m,
            } => {
                fin("position", position_m)?;
                pos("height", height_m)?;
                pos("obstacle length", top_length_m)?;
                pos("ramp length", ramp_length_m)
            }
            Obstacle::Cleat {
                position_m,
                height_m,
                length_m,
            } => {
                fin("position", position_m)?;
                pos("height", height_m)?;
                pos("obstacle length", length_m)
            }
            Obstacle::Washboard {
                amplitude_m,
                wavelength_m,
                phase_shift_rad,
                ..
            } => {
                pos("amplitude", amplitude_m)?;
                pos("wavelength", wavelength_m)?;
                fin("phase shift", phase_shift_rad)
            }
        }
    }

    /// Height (m) of the longitudinal profile at node `i` (u = i·dx), lateral position `v`.
    fn height(&self, i: usize, dx: f64, v: f64) -> f64 {
        let idx = |x: f64| (x / dx).round() as i64;
        let i = i as i64;
        let within = |start: f64, len: f64| {
            let a = idx(start);
            i >= a && i < a + idx(len).max(1)
        };
        match *self {
            Obstacle::Pothole {
                position_m,
                length_m,
                depth_m,
                count,
                spacing_m,
            } => {
                if (0..count).any(|k| within(position_m + k as f64 * spacing_m, length_m)) {
                    -depth_m
                } else {
                    0.0
                }
            }
            Obstacle::Curb {
                position_m,
                height_m,
                length_m,
            } => {
                let a = idx(position_m);
                let inside = i >= a && length_m.is_none_or(|l| i < a + idx(l).max(1));
                if inside { height_m } else { 0.0 }
            }
            Obstacle::Bump {
                position_m,
                height_m,
                top_length_m,
                ramp_length_m,
            } => {
                let u = i as f64 * dx - position_m;
                let (r, t) = (ramp_length_m, top_length_m);
                if u <= 0.0 || u >= 2.0 * r + t {
                    0.0
                } else if u < r {
                    height_m * u / r
                } else if u <= r + t {
                    height_m
                } else {
                    height_m * (2.0 * r + t - u) / r
                }
            }
            Obstacle::Cleat {
                position_m,
                height_m,
                length_m,
            } => {
                if within(position_m, length_m) {
                    height_m
                } else {
                    0.0
                }
            }
            Obstacle::Washboard {
                amplitude_m,
                wavelength_m,
                out_of_phase,
                phase_shift_rad,
            } => {
                let phi = if out_of_phase && v > 0.0 {
                    phase_shift_rad
                } else {
                    0.0
                };
                amplitude_m
                    * libm::sin(2.0 * std::f64::consts::PI * i as f64 * dx / wavelength_m + phi)
            }
        }
    }
}

/// Generates a deterministic road `length_m` × `width_m` at `dx_m` along and `dv_m` across.
pub fn generate(
    obstacle: &Obstacle,
    length_m: f64,
    width_m: f64,
    dx_m: f64,
    dv_m: f64,
) -> Result<Surface, RoadError> {
    obstacle.validate()?;
    for (name, v) in [
        ("length", length_m),
        ("width", width_m),
        ("dx", dx_m),
        ("dv", dv_m),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(RoadError::not_positive(name, v));
        }
    }
    if length_m / dx_m > 5e7 || width_m / dv_m > 1e5 {
        return Err(RoadError::TooLarge("road grid too large for dx/dv".into()));
    }
    let nu = (length_m / dx_m).round() as usize + 1;
    let nv = (width_m / dv_m).round() as usize + 1;
    let v_m = lateral_positions(width_m, nv);
    let mut z_m = Vec::with_capacity(nu * v_m.len());
    for i in 0..nu {
        for v in &v_m {
            z_m.push(obstacle.height(i, dx_m, *v) as f32);
        }
    }
    Ok(Surface {
        u0_m: 0.0,
        du_m: dx_m,
        nu,
        v_m,
        z_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pothole_series_depth_and_length_are_exact() {
        let s = generate(&Obstacle::POTHOLE, 30.0, 3.0, 0.01, 0.5).unwrap();
        let track = s.long_section(3);
        let deep: Vec<usize> = (0..s.nu)
            .filter(|&i| (track[i] + 0.07).abs() < 1e-7)
            .collect();
        assert_eq!(deep.len(), 3 * 66, "three potholes of 0.66 m at 1 cm");
        assert!(track.iter().all(|z| *z == 0.0 || (z + 0.07).abs() < 1e-7));
        assert_eq!(deep[0], 1000);
        assert_eq!(deep[66], 1500);
        assert_eq!(*deep.last().unwrap(), 2000 + 65);
    }

    #[test]
    fn curb_bump_and_cleat_heights() {
        let c = generate(&Obstacle::CURB, 20.0, 1.0, 0.01, 1.0).unwrap();
        assert_eq!(c.at(999, 0), 0.0);
        assert!((c.at(1000, 0) - 0.09).abs() < 1e-7 && (c.at(2000, 1) - 0.09).abs() < 1e-7);
        let b = generate(&Obstacle::BUMP, 20.0, 1.0, 0.01, 1.0).unwrap();
        // Ramp midpoint at half height; top flat at 75 mm for 0.5 m.
        assert!((b.height_m(10.15, 0.0) - 0.0375).abs() < 1e-6);
        assert!((b.height_m(10.55, 0.0) - 0.075).abs() < 1e-6);
        assert_eq!(b.height_m(11.2, 0.0), 0.0);
        let cl = generate(&Obstacle::CLEAT, 20.0, 1.0, 0.01, 1.0).unwrap();
        let n = cl.long_section(0).iter().filter(|z| **z > 0.0).count();
        assert_eq!(n, 5);
    }

    #[test]
    fn washboard_wavelength_and_left_right_correlation() {
        for (out, expect) in [(false, 1.0), (true, 0.0)] {
            let w = Obstacle::Washboard {
                amplitude_m: 0.02,
                wavelength_m: 1.0,
                out_of_phase: out,
                phase_shift_rad: std::f64::consts::FRAC_PI_2,
            };
            let s = generate(&w, 10.0, 2.0, 0.01, 0.5).unwrap();
            let (r, l) = (s.long_section(0), s.long_section(4));
            let n = s.nu - 1; // whole periods
            let dot: f64 = (0..n).map(|i| r[i] * l[i]).sum();
            let rr: f64 = (0..n).map(|i| r[i] * r[i]).sum();
            let ll: f64 = (0..n).map(|i| l[i] * l[i]).sum();
            assert!((dot / (rr * ll).sqrt() - expect).abs() < 1e-6);
            // Wavelength: upward zero crossings every 1.0 m.
            let ups: Vec<usize> = (1..s.nu)
                .filter(|&i| r[i - 1] < 0.0 && r[i] >= 0.0)
                .collect();
            assert_eq!(ups[1] - ups[0], 100);
            let peak = r.iter().fold(0.0f64, |a, v| a.max(*v));
            assert!((peak - 0.02).abs() < 1e-7);
        }
        // A general shift φ correlates as cos φ.
        let w = Obstacle::Washboard {
            amplitude_m: 0.01,
            wavelength_m: 0.5,
            out_of_phase: true,
            phase_shift_rad: 1.0,
        };
        let s = generate(&w, 5.0, 1.0, 0.01, 1.0).unwrap();
        let (r, l) = (s.long_section(0), s.long_section(1));
        let n = s.nu - 1;
        let dot: f64 = (0..n).map(|i| r[i] * l[i]).sum();
        let rr: f64 = (0..n).map(|i| r[i] * r[i]).sum();
        assert!((dot / rr - 1f64.cos()).abs() < 1e-6);
    }

    #[test]
    fn bad_geometry_is_refused() {
        let bad = Obstacle::Pothole {
            position_m: 1.0,
            length_m: 1.0,
            depth_m: 0.1,
            count: 2,
            spacing_m: 0.5,
        };
        assert!(
            generate(&bad, 10.0, 1.0, 0.01, 0.1)
                .unwrap_err()
                .to_string()
                .contains("spacing")
        );
        assert!(generate(&Obstacle::CURB, f64::NAN, 1.0, 0.01, 0.1).is_err());
    }
}
