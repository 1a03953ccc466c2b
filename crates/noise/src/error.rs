//! Typed errors for bad parameters.

use thiserror::Error;

/// Everything that can be wrong with the parameters handed to this crate.
///
/// Each variant names the parameter, the value received and what was
/// expected, so the caller can report it against its own scenario key.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum NoiseError {
    /// A parameter is NaN or infinite.
    #[error("{name} = {value}: expected a finite number")]
    NonFinite {
        /// Parameter name.
        name: &'static str,
        /// Value received.
        value: f64,
    },
    /// A parameter that must be strictly positive is not.
    #[error("{name} = {value}: expected > 0")]
    NonPositive {
        /// Parameter name.
        name: &'static str,
        /// Value received.
        value: f64,
    },
    /// A frequency is at or above the Nyquist frequency `fs_hz / 2`.
    #[error("{name} = {value_hz} Hz: expected below the Nyquist frequency {nyquist_hz} Hz")]
    AboveNyquist {
        /// Parameter name.
        name: &'static str,
        /// Value received, in Hz.
        value_hz: f64,
        /// Nyquist frequency, in Hz.
        nyquist_hz: f64,
    },
    /// The low-frequency flattening limit is not below the corner.
    #[error("f_low_hz = {f_low_hz} Hz: expected below corner_hz = {corner_hz} Hz")]
    LowLimitAboveCorner {
        /// Flattening frequency received, in Hz.
        f_low_hz: f64,
        /// Corner frequency, in Hz.
        corner_hz: f64,
    },
    /// The slope exponent is not one this crate realises.
    #[error("slope = {value}: expected 0 (white), 0.5, 1 or 2")]
    UnsupportedSlope {
        /// Exponent received.
        value: f64,
    },
    /// A length or count parameter is out of range.
    #[error("{name} = {value}: expected {expected}")]
    BadLength {
        /// Parameter name.
        name: &'static str,
        /// Value received.
        value: usize,
        /// Human-readable description of the accepted range.
        expected: String,
    },
    /// A fraction or probability is out of range.
    #[error("{name} = {value}: expected {expected}")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// Value received.
        value: f64,
        /// Human-readable description of the accepted range.
        expected: &'static str,
    },
    /// An option the estimator does not offer.
    #[error("{name}: {reason}")]
    Unsupported {
        /// Parameter name.
        name: &'static str,
        /// What is supported instead.
        reason: &'static str,
    },
}

/// Check that `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, NoiseError> {
    if !value.is_finite() {
        Err(NoiseError::NonFinite { name, value })
    } else if value <= 0.0 {
        Err(NoiseError::NonPositive { name, value })
    } else {
        Ok(value)
    }
}
