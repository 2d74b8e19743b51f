//! Normalization of a state component to [0, 1] "according to their maximum and minimum possible
//! values prior to use in function approximation" (Section 4).

use serde::{Deserialize, Serialize};

/// Maps `[min, max]` linearly onto `[0, 1]`, clamping values outside the range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Normalizer {
    min: f64,
    max: f64,
}

/// Why a range cannot be used for normalization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeError {
    /// The lower end that was given.
    pub min: f64,
    /// The upper end that was given.
    pub max: f64,
}

impl std::fmt::Display for RangeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "range [{}, {}] is empty or reversed", self.min, self.max)
    }
}

impl std::error::Error for RangeError {}

impl Normalizer {
    /// A normalizer for values in `[min, max]`; refuses an empty, reversed or non-finite range.
    pub fn new(min: f64, max: f64) -> Result<Self, RangeError> {
        if min.is_finite() && max.is_finite() && min < max {
            Ok(Self { min, max })
        } else {
            Err(RangeError { min, max })
        }
    }

    /// `value` mapped to [0, 1]; a NaN maps to 0 so that it can never index out of range.
    pub fn normalize(&self, value: f64) -> f64 {
        Self::unit(value, self.min, self.max)
    }

    /// `value` of the range `[min, max]` mapped to [0, 1] (see [`Normalizer::normalize`]), for
    /// ranges applied lane by lane.
    #[inline]
    pub fn unit(value: f64, min: f64, max: f64) -> f64 {
        let u = (value - min) / (max - min);
        if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_ends_and_clamps() {
        let n = Normalizer::new(0.0349, 1.5446).unwrap();
        assert_eq!(n.normalize(0.0349), 0.0);
        assert_eq!(n.normalize(1.5446), 1.0);
        assert_eq!(n.normalize(-3.0), 0.0);
        assert_eq!(n.normalize(9.0), 1.0);
        assert_eq!(n.normalize(f64::NAN), 0.0);
        assert!((n.normalize((0.0349 + 1.5446) / 2.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn refuses_reversed_or_empty_ranges() {
        assert!(Normalizer::new(1.0, 0.0).is_err());
        assert!(Normalizer::new(1.0, 1.0).is_err());
        assert!(Normalizer::new(f64::NAN, 1.0).is_err());
    }
}
