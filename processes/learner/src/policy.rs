//! The Gaussian policy of Algorithm 1, lines 4-5: `sigma = exp(w_sigma^T x(s))` bounded below
//! by `sigma_min`, and `a ~ N(mu, sigma^2)`. The sums `w^T x(s)` of line 3-4 are
//! [`crate::traces::TracedWeights::dot`].

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The action of one joint and the policy it was drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointAction {
    /// The sampled action `a` (an angular increment, before the arm clips it).
    pub a: f64,
    /// The policy mean `mu`.
    pub mu: f64,
    /// The policy standard deviation `sigma`.
    pub sigma: f64,
}

/// The bounds of line 4's `sigma`: at least `sigma_min` (Section 4), and an exponent of at
/// most `log_sigma_max`, so that `sigma` is always finite. `ln sigma_min` is taken once here,
/// not on every tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SigmaBounds {
    min: f64,
    ln_min: f64,
    ln_max: f64,
}

impl SigmaBounds {
    /// `sigma` in `[sigma_min, exp(log_sigma_max)]`.
    pub fn new(sigma_min: f64, log_sigma_max: f64) -> Self {
        Self { min: sigma_min, ln_min: sigma_min.ln(), ln_max: log_sigma_max }
    }
}

/// Line 4: `sigma = exp(z)` for the exponent `z = w_sigma^T x(s)`, bounded below by `sigma_min`
/// (Section 4).
///
/// The exponent is bounded to `[ln sigma_min, log_sigma_max]` first, so `sigma` is always finite
/// and positive; a NaN exponent (which finite weights cannot produce) falls back to `sigma_min`.
#[inline]
pub fn std_dev(z: f64, b: &SigmaBounds) -> f64 {
    if z.is_nan() || z <= b.ln_min { b.min } else { z.min(b.ln_max).exp().max(b.min) }
}

/// Line 5: `a ~ N(mu, sigma^2)`.
pub fn sample<R: Rng + ?Sized>(mu: f64, sigma: f64, rng: &mut R) -> f64 {
    let z: f64 = StandardNormal.sample(rng);
    mu + sigma * z
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn sigma_is_bounded_below_and_never_infinite_or_nan() {
        let b = SigmaBounds::new(0.01, 10.0);
        assert_eq!(std_dev(0.0, &b), 1.0);
        assert_eq!(std_dev(-100.0, &b), 0.01);
        let huge = std_dev(2e300, &b);
        assert!(huge.is_finite() && (huge - 10f64.exp()).abs() < 1e-9);
        assert_eq!(std_dev(f64::INFINITY + f64::NEG_INFINITY, &b), 0.01, "NaN");
    }

    #[test]
    fn samples_have_the_policy_mean_and_spread() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 100_000;
        let draws: Vec<f64> = (0..n).map(|_| sample(0.3, 0.2, &mut rng)).collect();
        let m = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|a| (a - m) * (a - m)).sum::<f64>() / n as f64;
        assert!((m - 0.3).abs() < 0.005, "mean {m}");
        assert!((var.sqrt() - 0.2).abs() < 0.005, "sd {}", var.sqrt());
    }
}
