//! Tire–road contact geometry.
//!
//! [`envelope`] is the tandem elliptical cam effective road of Schmeitz (MF-Swift, the
//! "3D enveloping contact" of the seed's Section 3.1.1): the one implementation used by the
//! ring tire in the loop and by the drive-file filter offline.

pub mod envelope {
    //! Tandem elliptical cam effective road (Schmeitz 2004).
    //!
    //! A cam is the lower half of a super-ellipse `(x/a)^c + (z/b)^c = 1` (half-length `a`,
    //! half-height `b`, order `c`): the tire contour near the contact. Placed at `x_c`, it
    //! rests on the road at the lowest height `w` for which it does not penetrate:
    //! `w(x_c) = max_{|x−x_c|≤a} [ z(x) − s(x − x_c) ]`, with the contour offset above its
    //! lowest point `s(d) = b − b·(1 − |d/a|^c)^{1/c}`. Two cams, `l_s` apart (front at
    //! `x + l_s/2`, rear at `x − l_s/2`), give the effective height `(w_f + w_r)/2` and the
    //! effective slope `(w_f − w_r)/l_s` that the tire sees instead of the raw road. On a flat
    //! road both equal the road (no bias); a step is "seen" smoothly over ~`a` before it.
    //!
    //! The contour is tabulated once at the sampling step `dx` (configure time), so the
    //! per-step evaluation is `2·(2K+1)` road samples and compares, with no allocation.

    use crate::math;

    /// Most contour samples per cam (`2K+1`): `a/dx` up to 512.
    pub const MAX_CAM_SAMPLES: usize = 1025;

    /// Cam geometry. See [`CamParams::for_tire`] for the documented defaults.
    #[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct CamParams {
        /// Half-length `a` of each cam (m).
        pub half_length_m: f64,
        /// Half-height `b` of each cam (m).
        pub half_height_m: f64,
        /// Super-ellipse order `c` (2 = ellipse; MF-Swift's typical 1.8).
        pub order: f64,
        /// Tandem base `l_s` between front and rear cam (m).
        pub base_m: f64,
    }

    impl CamParams {
        /// MF-Swift-style defaults for a tire of free radius `r0_m` with contact half-length
        /// `contact_half_length_m`: `a = b = r0` (ELLIPS_LENGTH = ELLIPS_HEIGHT = 1),
        /// `c = 1.8` (ELLIPS_ORDER), `l_s = 0.8 · 2·a_contact` (ELLIPS_SHIFT = 0.8).
        pub fn for_tire(r0_m: f64, contact_half_length_m: f64) -> Self {
            Self {
                half_length_m: r0_m,
                half_height_m: r0_m,
                order: 1.8,
                base_m: 0.8 * 2.0 * contact_half_length_m,
            }
        }
    }

    /// Why a cam cannot be built.
    #[derive(Debug, Clone, PartialEq, thiserror::Error)]
    pub enum EnvelopeError {
        #[error("tandem cam: {field} must be finite and positive, got {value}")]
        BadParameter { field: &'static str, value: f64 },
        #[error(
            "tandem cam: half-length / dx = {ratio:.0} needs more than {max} samples; use a larger dx"
        )]
        TooFine { ratio: f64, max: usize },
        #[error("tandem cam: output slices have {got} values, the profile {expected}")]
        Length { got: usize, expected: usize },
        #[error("tandem cam: profile value {index} is not finite")]
        NonFinite { index: usize },
    }

    /// Effective road under a wheel.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct Effective {
        /// Effective road height (m).
        pub height_m: f64,
        /// Effective slope dz/dx (rad, small-angle), positive uphill in the travel direction.
        pub slope: f64,
    }

    /// A tandem cam tabulated at a fixed sampling step.
    #[derive(Clone, Debug)]
    pub struct TandemCam {
        params: CamParams,
        dx_m: f64,
        k_half: usize,
        /// `shape[k] = s((k − K)·dx)` for `k = 0..=2K`.
        shape: [f64; MAX_CAM_SAMPLES],
    }

    impl TandemCam {
        /// Tabulates the cam contour at step `dx_m` (configure time).
        pub fn new(params: CamParams, dx_m: f64) -> Result<Self, EnvelopeError> {
            let check = |field, value: f64| {
                if value.is_finite() && value > 0.0 {
                    Ok(())
                } else {
                    Err(EnvelopeError::BadParameter { field, value })
                }
            };
            check("half_length_m", params.half_length_m)?;
            check("half_height_m", params.half_height_m)?;
            check("order", params.order)?;
            check("base_m", params.base_m)?;
            check("dx_m", dx_m)?;
            let ratio = params.half_length_m / dx_m;
            if !(ratio < ((MAX_CAM_SAMPLES - 1) / 2) as f64) {
                return Err(EnvelopeError::TooFine {
                    ratio,
                    max: MAX_CAM_SAMPLES,
                });
            }
            let k_half = math::floor(ratio) as usize;
            let mut shape = [0.0; MAX_CAM_SAMPLES];
            let (a, b, c) = (params.half_length_m, params.half_height_m, params.order);
            for k in 0..=2 * k_half {
                let d = (k as f64 - k_half as f64) * dx_m;
                let r = math::abs(d / a);
                let inner = 1.0 - math::powf(r, c);
                shape[k] = if inner <= 0.0 {
                    b
                } else {
                    b - b * math::powf(inner, 1.0 / c)
                };
            }
            Ok(Self {
                params,
                dx_m,
                k_half,
                shape,
            })
        }

        pub fn params(&self) -> &CamParams {
            &self.params
        }

        pub fn dx_m(&self) -> f64 {
            self.dx_m
        }

        /// Resting height of one cam centred at `x_c` on the road `z(x)`.
        #[inline]
        pub fn cam_height<F: Fn(f64) -> f64>(&self, road: &F, x_c_m: f64) -> f64 {
            let mut w = f64::NEG_INFINITY;
            let x_start = x_c_m - self.k_half as f64 * self.dx_m;
            for k in 0..=2 * self.k_half {
                let z = road(x_start + k as f64 * self.dx_m) - self.shape[k];
                if z > w {
                    w = z;
                }
            }
            w
        }

        /// The per-step form: effective height and slope for a wheel at `x_m` on `z(x)`.
        #[inline]
        pub fn at<F: Fn(f64) -> f64>(&self, road: &F, x_m: f64) -> Effective {
            let h = 0.5 * self.params.base_m;
            let wf = self.cam_height(road, x_m + h);
            let wr = self.cam_height(road, x_m - h);
            Effective {
                height_m: 0.5 * (wf + wr),
                slope: (wf - wr) / self.params.base_m,
            }
        }

        /// The whole-profile form (offline): `z` sampled at this cam's `dx` from `x = 0`,
        /// effective height and slope written for every sample. Outside the profile the road
        /// continues at its edge values. No allocation.
        pub fn filter_profile(
            &self,
            z_m: &[f64],
            height_m: &mut [f64],
            slope: &mut [f64],
        ) -> Result<(), EnvelopeError> {
            for out in [height_m.len(), slope.len()] {
                if out != z_m.len() {
                    return Err(EnvelopeError::Length {
                        got: out,
                        expected: z_m.len(),
                    });
                }
            }
            if let Some(index) = z_m.iter().position(|z| !z.is_finite()) {
                return Err(EnvelopeError::NonFinite { index });
            }
            if z_m.is_empty() {
                return Ok(());
            }
            let n = z_m.len();
            let last = (n - 1) as f64;
            let road = |x: f64| {
                // Linear interpolation between samples, clamped at the ends.
                let s = x / self.dx_m;
                if !(s > 0.0) {
                    return z_m[0];
                }
                if s >= last {
                    return z_m[n - 1];
                }
                let i = math::floor(s) as usize;
                let f = s - i as f64;
                z_m[i] + f * (z_m[i + 1] - z_m[i])
            };
            for i in 0..n {
                let e = self.at(&road, i as f64 * self.dx_m);
                height_m[i] = e.height_m;
                slope[i] = e.slope;
            }
            Ok(())
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        fn cam() -> TandemCam {
            TandemCam::new(
                CamParams {
                    half_length_m: 0.3,
                    half_height_m: 0.3,
                    order: 2.0,
                    base_m: 0.1,
                },
                0.001,
            )
            .unwrap()
        }

        #[test]
        fn flat_and_inclined_roads_pass_unchanged() {
            let c = cam();
            let e = c.at(&|_| 0.05, 1.0);
            assert!((e.height_m - 0.05).abs() < 1e-15 && e.slope.abs() < 1e-15);
            // On a constant slope every contour point lies above the plane except its lowest
            // point only when the slope is small compared with the contour's curvature; for
            // 1 % the cam touches near its bottom: height within a few µm of the road.
            let e = c.at(&|x| 0.01 * x, 2.0);
            assert!((e.height_m - 0.02).abs() < 2e-5, "{}", e.height_m);
            assert!((e.slope - 0.01).abs() < 1e-9, "{}", e.slope);
        }

        #[test]
        fn circle_cam_on_a_step_matches_geometry() {
            // A circular cam (c = 2, a = b = R) centred a horizontal distance d before a step
            // of height h < R touches the step's corner: w = h − (R − sqrt(R² − d²)).
            let r = 0.3;
            let c = TandemCam::new(
                CamParams {
                    half_length_m: r,
                    half_height_m: r,
                    order: 2.0,
                    base_m: 0.1,
                },
                0.001,
            )
            .unwrap();
            let h = 0.02;
            let road = |x: f64| if x >= 0.0 { h } else { 0.0 };
            for d in [0.05, 0.1, 0.15] {
                let w = c.cam_height(&road, -d);
                let expect = (h - (r - (r * r - d * d).sqrt())).max(0.0);
                // The sampled contour touches at the first sample on the step (≤ dx after
                // the corner): never higher than the exact cam, lower by ≤ slope · dx.
                let tol = d / (r * r - d * d).sqrt() * 0.001 + 1e-12;
                assert!(
                    w <= expect + 1e-12 && expect - w <= tol,
                    "d {d}: {w} vs {expect}"
                );
            }
            // Far before the step: flat road; beyond: the step height.
            assert!(c.cam_height(&road, -0.5).abs() < 1e-15);
            assert!((c.cam_height(&road, 0.5) - h).abs() < 1e-15);
        }

        #[test]
        fn profile_form_equals_per_step_form() {
            let c = cam();
            let z: std::vec::Vec<f64> = (0..2000)
                .map(|i| if (800..900).contains(&i) { -0.05 } else { 0.0 })
                .collect();
            let mut h = std::vec![0.0; z.len()];
            let mut s = std::vec![0.0; z.len()];
            c.filter_profile(&z, &mut h, &mut s).unwrap();
            // The cam bridges the 0.1 m pothole: it never reaches the bottom.
            let min = h.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!(min > -0.05 + 0.01, "{min}");
            let road = |x: f64| {
                if (0.8..0.9).contains(&(x + 1e-12)) {
                    -0.05
                } else {
                    0.0
                }
            };
            let e = c.at(&road, 0.85);
            assert!((e.height_m - h[850]).abs() < 1e-9);
            let mut short = std::vec![0.0; 3];
            assert!(matches!(
                c.filter_profile(&z, &mut short, &mut s),
                Err(EnvelopeError::Length { .. })
            ));
        }

        #[test]
        fn bad_parameters_are_refused() {
            let p = CamParams {
                half_length_m: 0.3,
                half_height_m: 0.3,
                order: 1.8,
                base_m: 0.1,
            };
            assert!(matches!(
                TandemCam::new(p, 0.0),
                Err(EnvelopeError::BadParameter { field: "dx_m", .. })
            ));
            assert!(matches!(
                TandemCam::new(p, 1e-5),
                Err(EnvelopeError::TooFine { .. })
            ));
            let p = CamParams {
                order: f64::NAN,
                ..p
            };
            assert!(matches!(
                TandemCam::new(p, 0.005),
                Err(EnvelopeError::BadParameter { field: "order", .. })
            ));
        }
    }
}
