//! Special functions the road models need: Γ, digamma/trigamma (bias of log-averaged
//! periodograms) and the modified Bessel function K_ν of real order (isotropic coherence).

/// Γ(x) (libm's `tgamma`, the same bits on every platform).
pub fn gamma(x: f64) -> f64 {
    libm::tgamma(x)
}

/// Digamma ψ(x) for x > 0: recurrence up to x ≥ 12, then the asymptotic series.
pub fn digamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < 12.0 {
        r -= 1.0 / x;
        x += 1.0;
    }
    let f = 1.0 / (x * x);
    r + libm::log(x)
        - 0.5 / x
        - f * (1.0 / 12.0 - f * (1.0 / 120.0 - f * (1.0 / 252.0 - f * (1.0 / 240.0 - f / 132.0))))
}

/// Trigamma ψ'(x) for x > 0.
pub fn trigamma(mut x: f64) -> f64 {
    let mut r = 0.0;
    while x < 12.0 {
        r += 1.0 / (x * x);
        x += 1.0;
    }
    let f = 1.0 / (x * x);
    r + 1.0 / x + f / 2.0 + f / x * (1.0 / 6.0 - f * (1.0 / 30.0 - f * (1.0 / 42.0 - f / 30.0)))
}

/// `2 (x/2)^ν K_ν(x) / Γ(ν)`, the normalised Matérn correlation, for x ≥ 0, ν > 0.
/// Equals 1 at x = 0 and decays monotonically. Computed from the integral
/// `K_ν(x) = ∫₀^∞ exp(−x cosh t) cosh(νt) dt` with the trapezoidal rule, which converges
/// exponentially for this analytic, rapidly decaying integrand (checked against closed forms
/// for ν = 1/2, 3/2 and tabulated K₁ in the tests).
pub fn matern_correlation(nu: f64, x: f64) -> f64 {
    if x.is_nan() || x <= 1e-10 {
        return 1.0;
    }
    // Scale out exp(−x) to avoid underflow for large x: K_ν(x) e^x = ∫ e^{−x(cosh t − 1)} cosh νt dt.
    let t_max = (1.0 + 745.0 / x).acosh().min(40.0);
    let n = 800usize;
    let h = t_max / n as f64;
    let mut s = 0.5;
    for i in 1..=n {
        let t = i as f64 * h;
        let w = if i == n { 0.5 } else { 1.0 };
        s += w * libm::exp(-x * (libm::cosh(t) - 1.0)) * libm::cosh(nu * t);
    }
    let k_scaled = s * h;
    let log = std::f64::consts::LN_2 + nu * libm::log(0.5 * x) + libm::log(k_scaled)
        - x
        - libm::lgamma(nu);
    libm::exp(log).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digamma_and_trigamma_known_values() {
        let euler = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + euler).abs() < 1e-12);
        assert!((digamma(0.5) + euler + 2.0 * 2f64.ln()).abs() < 1e-12);
        let pi2_6 = std::f64::consts::PI.powi(2) / 6.0;
        assert!((trigamma(1.0) - pi2_6).abs() < 1e-12);
        assert!((gamma(5.0) - 24.0).abs() < 1e-12);
    }

    #[test]
    fn matern_correlation_matches_closed_forms() {
        // ν = 1/2: exp(−x); ν = 3/2: (1 + x) exp(−x).
        for &x in &[0.01, 0.3, 1.0, 4.0, 20.0] {
            let a = matern_correlation(0.5, x);
            assert!((a - (-x).exp()).abs() < 1e-10, "nu=1/2 x={x}: {a}");
            let b = matern_correlation(1.5, x);
            assert!(
                (b - (1.0 + x) * (-x).exp()).abs() < 1e-10,
                "nu=3/2 x={x}: {b}"
            );
        }
        // ν = 1: x K1(x); K1(1) = 0.6019072302 (Abramowitz & Stegun Table 9.8).
        assert!((matern_correlation(1.0, 1.0) - 0.601_907_230_2).abs() < 1e-9);
        assert_eq!(matern_correlation(1.0, 0.0), 1.0);
    }
}
