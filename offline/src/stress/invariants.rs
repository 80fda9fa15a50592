//! Scalar measures of a stress tensor that engineers read: von Mises (yield, FE post
//! processing), signed von Mises (von Mises with the sign of the dominant principal stress,
//! so tension and compression are told apart in fatigue), and principal stresses.
//!
//! Tensors are `[σxx, σyy, σzz, τxy, τyz, τzx]` (Pa).

/// Von Mises equivalent stress.
#[inline]
pub fn von_mises(s: &[f64; 6]) -> f64 {
    let (a, b, c) = (s[0] - s[1], s[1] - s[2], s[2] - s[0]);
    (0.5 * (a * a + b * b + c * c) + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5])).sqrt()
}

/// Principal stresses, descending (σ1 ≥ σ2 ≥ σ3), by the closed-form trigonometric
/// solution of the characteristic cubic (Smith 1961), exact for symmetric 3×3 tensors.
#[inline]
pub fn principal(s: &[f64; 6]) -> [f64; 3] {
    let p1 = s[3] * s[3] + s[4] * s[4] + s[5] * s[5];
    let q = (s[0] + s[1] + s[2]) / 3.0;
    let (d0, d1, d2) = (s[0] - q, s[1] - q, s[2] - q);
    let p2 = d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1;
    if p2 <= 1e-30 * q * q || p2 == 0.0 {
        return [q, q, q];
    }
    let p = (p2 / 6.0).sqrt();
    // det of B = (A − qI)/p
    let (b0, b1, b2, b3, b4, b5) = (d0 / p, d1 / p, d2 / p, s[3] / p, s[4] / p, s[5] / p);
    // A = [[b0 b3 b5] [b3 b1 b4] [b5 b4 b2]]
    let det = b0 * (b1 * b2 - b4 * b4) - b3 * (b3 * b2 - b4 * b5) + b5 * (b3 * b4 - b1 * b5);
    let r = (0.5 * det).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let e2 = 3.0 * q - e1 - e3;
    [e1, e2, e3]
}

/// Von Mises with the sign of the principal stress of largest magnitude.
#[inline]
pub fn signed_von_mises(s: &[f64; 6]) -> f64 {
    let p = principal(s);
    let dominant = if p[0].abs() >= p[2].abs() { p[0] } else { p[2] };
    von_mises(s).copysign(if dominant == 0.0 { 1.0 } else { dominant })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Vector3};
    use rand::{RngExt, SeedableRng};

    fn to_m(s: &[f64; 6]) -> Matrix3<f64> {
        Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2])
    }
    fn from_m(m: &Matrix3<f64>) -> [f64; 6] {
        [
            m[(0, 0)],
            m[(1, 1)],
            m[(2, 2)],
            m[(0, 1)],
            m[(1, 2)],
            m[(2, 0)],
        ]
    }

    #[test]
    fn known_states() {
        // Uniaxial σ: von Mises σ; pure shear τ: √3 τ, principal ±τ.
        assert_eq!(von_mises(&[100.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 100.0);
        assert!((von_mises(&[0.0, 0.0, 0.0, 50.0, 0.0, 0.0]) - 50.0 * 3f64.sqrt()).abs() < 1e-12);
        let p = principal(&[0.0, 0.0, 0.0, 50.0, 0.0, 0.0]);
        assert!(
            (p[0] - 50.0).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] + 50.0).abs() < 1e-12,
            "{p:?}"
        );
        // Hydrostatic: no von Mises, equal principals.
        assert!(von_mises(&[7.0, 7.0, 7.0, 0.0, 0.0, 0.0]).abs() < 1e-12);
        assert_eq!(principal(&[7.0, 7.0, 7.0, 0.0, 0.0, 0.0]), [7.0, 7.0, 7.0]);
        assert_eq!(signed_von_mises(&[-100.0, 0.0, 0.0, 0.0, 0.0, 0.0]), -100.0);
        assert_eq!(
            signed_von_mises(&[100.0, -20.0, 0.0, 0.0, 0.0, 0.0]),
            von_mises(&[100.0, -20.0, 0.0, 0.0, 0.0, 0.0])
        );
    }

    #[test]
    fn invariant_under_rotation_and_equal_to_eigenvalues() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..500 {
            let s: [f64; 6] = std::array::from_fn(|_| rng.random_range(-300e6..300e6));
            let axis = Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let rot = Rotation3::new(axis * rng.random_range(0.1..3.0)).into_inner();
            let r = from_m(&(rot * to_m(&s) * rot.transpose()));
            let scale = 300e6;
            assert!((von_mises(&s) - von_mises(&r)).abs() < 1e-9 * scale);
            assert!((signed_von_mises(&s) - signed_von_mises(&r)).abs() < 1e-9 * scale);
            let (p, pr) = (principal(&s), principal(&r));
            let mut ev: Vec<f64> = to_m(&s).symmetric_eigenvalues().iter().copied().collect();
            ev.sort_by(|a, b| b.total_cmp(a));
            for k in 0..3 {
                assert!((p[k] - pr[k]).abs() < 1e-8 * scale, "{p:?} {pr:?}");
                assert!((p[k] - ev[k]).abs() < 1e-8 * scale, "{p:?} {ev:?}");
            }
            // Von Mises from principals.
            let vm = (0.5
                * ((p[0] - p[1]).powi(2) + (p[1] - p[2]).powi(2) + (p[2] - p[0]).powi(2)))
            .sqrt();
            assert!((vm - von_mises(&s)).abs() < 1e-8 * scale);
        }
    }
}
