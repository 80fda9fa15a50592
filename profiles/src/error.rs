//! Why a road cannot be generated: the one error of the road models (spectra, kernels,
//! excitations, Belgian blocks, obstacles, grids). Every message names the parameter and
//! the value it was given, as the CLI prints it.

/// A road model's parameters or grid refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RoadError {
    #[error("{name} must be finite and > 0, got {value}")]
    NotPositive { name: String, value: f64 },
    #[error("{name} must be finite, got {value}")]
    NotFinite { name: String, value: f64 },
    /// A parameter outside its range; `expected` says the range ("in [0.5, 1]", "finite
    /// and >= 0", …).
    #[error("{name} must be {expected}, got {value}")]
    OutOfRange {
        name: String,
        value: f64,
        expected: &'static str,
    },
    /// More samples or nodes than a road may take.
    #[error("{0}")]
    TooLarge(String),
    /// Parameters that contradict each other or the grid.
    #[error("{0}")]
    Inconsistent(String),
}

impl RoadError {
    pub(crate) fn not_positive(name: &str, value: f64) -> Self {
        RoadError::NotPositive {
            name: name.into(),
            value,
        }
    }
    pub(crate) fn not_finite(name: &str, value: f64) -> Self {
        RoadError::NotFinite {
            name: name.into(),
            value,
        }
    }
    pub(crate) fn out_of_range(name: &str, value: f64, expected: &'static str) -> Self {
        RoadError::OutOfRange {
            name: name.into(),
            value,
            expected,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RoadError;
    use crate::moving_average::KernelShape;
    use crate::spectrum::Spectrum;

    /// The messages are the ones the road models gave as strings before they were typed.
    #[test]
    fn messages_name_the_parameter_and_its_value() {
        let q = KernelShape {
            q: 0.2,
            ..KernelShape::THESIS
        };
        let e = q.validate().unwrap_err();
        assert!(matches!(&e, RoadError::OutOfRange { name, .. } if name == "q"));
        assert_eq!(e.to_string(), "q must be in [0.5, 1], got 0.2");
        let c = Spectrum::one_slope(-1.0, 2.0).validate().unwrap_err();
        assert_eq!(c.to_string(), "roughness C must be finite and >= 0, got -1");
        let c_tilde = KernelShape {
            c_tilde: f64::NAN,
            ..KernelShape::THESIS
        };
        assert_eq!(
            c_tilde.validate().unwrap_err().to_string(),
            "c~ must be finite and > 0, got NaN"
        );
    }
}
