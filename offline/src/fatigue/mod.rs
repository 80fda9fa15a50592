//! Fatigue damage from stress histories: rainflow counting, S-N curves, mean-stress
//! correction, Palmgren-Miner summation and the critical-plane search (seed section 2.4,
//! where FEMFAT does this job).
//!
//! Damage `D = Σ nᵢ / Nᵢ` over the counted cycles; `D = 1` is the predicted failure, so one
//! event (a road, a rig run) repeated `1 / D` times is the predicted life.

pub mod critical_plane;
pub mod material;
pub mod rainflow;
pub mod signal_file;
pub mod sn;

pub use material::Material;
pub use rainflow::{Cycle, Rainflow};
pub use sn::{MeanStressCorrection, PreparedSn, SnCurve};

/// A fatigue parameter or input that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FatigueError {
    #[error("{name} = {value}: expected {expected}")]
    Parameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("sample {index} of the signal is {value}: expected a finite number")]
    NonFinite { index: usize, value: f64 },
}

/// Palmgren-Miner damage contributed by one counted cycle.
#[inline]
pub fn cycle_damage(
    sn: &PreparedSn,
    msc: &MeanStressCorrection,
    range: f64,
    mean: f64,
    count: f64,
) -> f64 {
    let s = msc.equivalent_range(range, mean);
    if s == f64::INFINITY {
        return f64::INFINITY;
    }
    count / sn.cycles_to_failure(s)
}

/// Palmgren-Miner damage of a set of cycles.
pub fn miner_damage(cycles: &[Cycle], sn: &SnCurve, msc: &MeanStressCorrection) -> f64 {
    let sn = PreparedSn::new(*sn);
    cycles
        .iter()
        .map(|c| cycle_damage(&sn, msc, c.range, c.mean, c.count))
        .sum()
}

/// Rainflow-counts a signal and sums its damage; refuses non-finite samples.
pub fn signal_damage(
    signal: &[f64],
    sn: &SnCurve,
    msc: &MeanStressCorrection,
) -> Result<f64, FatigueError> {
    check_finite(signal)?;
    Ok(miner_damage(&rainflow::count(signal), sn, msc))
}

/// Errors on the first NaN or infinite sample.
pub fn check_finite(signal: &[f64]) -> Result<(), FatigueError> {
    match signal.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(FatigueError::NonFinite {
            index,
            value: signal[index],
        }),
        None => Ok(()),
    }
}

/// Repeats of the event to failure (`1 / D`), infinite for zero damage.
pub fn life_repeats(damage: f64) -> f64 {
    if damage > 0.0 {
        1.0 / damage
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn miner_equals_closed_form() {
        let sn = SnCurve::basquin(4.0, 2e6, 300e6).unwrap();
        let none = MeanStressCorrection::None;
        // Constant amplitude: n cycles of range S give n / (N_c (S_c/S)^m).
        let n = 1000;
        let s = 150e6;
        let sig: Vec<f64> = (0..=2 * n)
            .map(|i| if i % 2 == 0 { 0.0 } else { s })
            .collect();
        let d = signal_damage(&sig, &sn, &none).unwrap();
        // 2n ranges between reversals: n − 0.5 full cycles plus two half cycles = n cycles.
        let closed = n as f64 / (2e6 * (300e6f64 / s).powi(4));
        assert!((d / closed - 1.0).abs() < 1e-12, "{d} vs {closed}");
        // Two blocks of amplitudes: D = Σ nᵢ Sᵢ^m / (N_c S_c^m).
        let cycles = [
            Cycle {
                range: 100e6,
                mean: 0.0,
                count: 5000.0,
            },
            Cycle {
                range: 250e6,
                mean: 0.0,
                count: 30.5,
            },
        ];
        let closed =
            (5000.0 * 100e6f64.powi(4) + 30.5 * 250e6f64.powi(4)) / (2e6 * 300e6f64.powi(4));
        assert!((miner_damage(&cycles, &sn, &none) / closed - 1.0).abs() < 1e-12);
        assert_eq!(life_repeats(0.25), 4.0);
        assert_eq!(life_repeats(0.0), f64::INFINITY);
        assert!(matches!(
            signal_damage(&[0.0, f64::NAN], &sn, &none),
            Err(FatigueError::NonFinite { index: 1, .. })
        ));
    }
}
