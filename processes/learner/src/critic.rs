//! The TD critic of Algorithm 1: the value weights `v` with the replacing trace `e_v`.

use crate::traces::TracedWeights;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// State-value estimate `v^T x(s)`, learned by TD(lambda) with replacing traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TdCritic {
    /// `v` and `e_v`.
    v: TracedWeights<1>,
}

impl TdCritic {
    /// Zero weights and traces over `n` features (Section 4: "initialized to 0").
    pub fn new(n: usize, trace_threshold: f64) -> Self {
        Self { v: TracedWeights::new(n, trace_threshold) }
    }

    /// `v^T x(s)`.
    #[inline]
    pub fn value(&self, x: &ActiveFeatures) -> f64 {
        self.v.dot(x)[0]
    }

    /// Lines 7-9 for the transition `x -> x_next` with reward `r`: `delta = r + gamma v^T x(s')
    /// - v^T x(s)`, `e_v <- min(1, lambda_v gamma e_v + x(s))`, `v <- v + alpha_v delta e_v`.
    /// Returns `delta`.
    #[inline]
    pub fn update(
        &mut self,
        r: f64,
        gamma: f64,
        x: &ActiveFeatures,
        x_next: &ActiveFeatures,
        alpha_v: f64,
        lambda_v: f64,
    ) -> f64 {
        // Line 8. `e_v` stays in [0, 1] and `lambda_v gamma <= 1`: an active entry, decayed and
        // plus 1, is at least 1, so the `min` sets it to 1; an inactive entry is only decayed.
        // Changing the traces leaves `v` as it was, so the same pass reads line 7's `v^T x(s)`.
        self.v.decay(lambda_v * gamma);
        let v_x = self.v.set(x, [1.0])[0];
        // Line 7.
        let delta = r + gamma * self.value(x_next) - v_x;
        // Line 9.
        self.v.step([alpha_v * delta]);
        delta
    }

    /// Sets `e_v` to 0.
    pub fn clear_traces(&mut self) {
        self.v.clear_traces();
    }

    /// `v` over all features.
    pub fn v(&self) -> Vec<f64> {
        self.v.weights(0)
    }

    /// `e_v` over all features.
    pub fn e_v(&self) -> Vec<f64> {
        self.v.traces(0)
    }

    /// How many features `v` has.
    pub fn num_features(&self) -> usize {
        self.v.num_features()
    }

    /// How many entries of `e_v` may be non-zero.
    pub fn live_traces(&self) -> usize {
        self.v.live()
    }
}
