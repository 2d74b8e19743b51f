//! Eligibility traces over the binary features `x(s)` (Section 3.1): replacing traces for the
//! critic (line 8) and accumulating traces for the actor (lines 10 and 12), one entry at a time.
//!
//! As RLPark's traces do, an entry that decays to `threshold` or below is set to exactly 0:
//! it stops the entry from lingering through the slow subnormal range of floating point, and
//! the amount dropped is far below the weights' resolution. A threshold of 0 keeps every
//! entry until it underflows, which is the update exactly as written.
//!
//! The loops over the sparse traces in [`crate::kernels`] apply [`decay`] to every stored
//! entry and then add `x` where it is 1; [`replacing`] and [`accumulating`] are the per-entry
//! definitions they must equal, bit for bit (the kernels' test holds them to it).

/// `lambda * e`, or 0 once it has decayed to `threshold` or below.
#[inline(always)]
pub fn decay(e: f64, lambda: f64, threshold: f64) -> f64 {
    let d = lambda * e;
    if d.abs() > threshold { d } else { 0.0 }
}

/// Line 8, one entry: `min(1, lambda_v gamma e_v + x)`; `x` is 0 or 1.
#[inline(always)]
pub fn replacing(e: f64, lambda_gamma: f64, x: f64, threshold: f64) -> f64 {
    (decay(e, lambda_gamma, threshold) + x).min(1.0)
}

/// Lines 10 and 12, one entry: `lambda_w e + g x`; `x` is 0 or 1.
#[inline(always)]
pub fn accumulating(e: f64, lambda: f64, g: f64, x: f64, threshold: f64) -> f64 {
    decay(e, lambda, threshold) + g * x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replacing_trace_is_bounded_by_one() {
        let mut e = 0.0;
        for _ in 0..10 {
            e = replacing(e, 0.63, 1.0, 0.0);
        }
        assert_eq!(e, 1.0);
        assert_eq!(replacing(e, 0.63, 0.0, 0.0), 0.63);
    }

    #[test]
    fn accumulating_trace_sums_decayed_contributions() {
        let e = accumulating(0.0, 0.3, 2.0, 1.0, 0.0);
        let e = accumulating(e, 0.3, -1.0, 1.0, 0.0);
        assert_eq!(e, 0.3 * 2.0 - 1.0);
        assert_eq!(accumulating(e, 0.3, 5.0, 0.0, 0.0), 0.3 * e, "inactive: decay only");
    }

    #[test]
    fn entries_at_or_below_the_threshold_become_zero() {
        let mut e = 1.0;
        let mut steps = 0;
        while e != 0.0 {
            e = accumulating(e, 0.5, 0.0, 0.0, 1e-3);
            steps += 1;
        }
        assert_eq!(steps, 10, "0.5^9 = 0.00195 is kept, 0.5^10 is dropped");
        // Without a threshold the entry only vanishes by underflow, after ~1075 halvings.
        let (mut e, mut steps) = (1.0f64, 0);
        while e != 0.0 {
            e = accumulating(e, 0.5, 0.0, 0.0, 0.0);
            steps += 1;
        }
        assert!(steps > 1000);
    }
}
