//! A trial's learning curve: the MAE per window of 1,000 steps, and the convergence step after
//! which the windowed MAE stays within 10% of its final value (the paper's "near optimal
//! policy after ~15k time steps" made measurable).

/// Steps per window of the curve.
pub const WINDOW: u64 = 1000;
/// How close to its final value the windowed MAE must stay, as a share of it.
pub const SETTLED_SHARE: f64 = 0.10;
/// The windows whose mean is the final value: the last 5k steps, as the paper's late MAE.
pub const FINAL_WINDOWS: usize = 5;

/// Sums `|theta - target|` per window.
#[derive(Debug, Clone, Default)]
pub struct LearningCurve {
    sums: Vec<f64>,
    counts: Vec<u64>,
}

impl LearningCurve {
    /// A curve for a trial of `steps` ticks.
    pub fn new(steps: u64) -> Self {
        let n = steps.div_ceil(WINDOW) as usize;
        Self { sums: vec![0.0; n], counts: vec![0; n] }
    }

    /// Records the error of tick `k`.
    pub fn record(&mut self, k: u64, error: f64) {
        let w = (k / WINDOW) as usize;
        if let (Some(s), Some(c)) = (self.sums.get_mut(w), self.counts.get_mut(w)) {
            *s += error.abs();
            *c += 1;
        }
    }

    /// The MAE of each window.
    pub fn maes(&self) -> Vec<f64> {
        self.sums.iter().zip(&self.counts).map(|(s, &c)| s / c.max(1) as f64).collect()
    }
}

/// The first step after which every window's MAE is within [`SETTLED_SHARE`] of the mean of the
/// last [`FINAL_WINDOWS`] windows: the end of the last window outside that band, 0 if none is.
pub fn convergence_step(maes: &[f64]) -> u64 {
    let tail = &maes[maes.len().saturating_sub(FINAL_WINDOWS)..];
    let settled = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    let band = SETTLED_SHARE * settled;
    maes.iter().rposition(|m| (m - settled).abs() > band).map_or(0, |w| (w as u64 + 1) * WINDOW)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_and_the_step_after_which_the_curve_stays_settled() {
        let mut c = LearningCurve::new(2500);
        for k in 0..2500 {
            c.record(k, if k < 1000 { -0.5 } else { 0.25 });
        }
        assert_eq!(c.maes(), [0.5, 0.25, 0.25], "binary fractions add exactly");
        // Falls from 1.0 to 0.1 by 15k steps and stays within 10% of 0.1 from then on.
        let mut maes: Vec<f64> = (0..15).map(|w| 1.0 - 0.06 * w as f64).collect();
        maes.extend([0.105, 0.095, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]);
        assert_eq!(convergence_step(&maes), 15_000);
        // A late excursion postpones it.
        maes[18] = 0.2;
        assert_eq!(convergence_step(&maes), 19_000);
        assert_eq!(convergence_step(&[0.3; 10]), 0, "flat from the start");
    }
}
