//! The TD critic of Algorithm 1: the value weights `v` with the replacing trace `e_v`.

use crate::kernels;
use crate::policy::dot;
use crate::sparse::SparseTraces;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// State-value estimate `v^T x(s)`, learned by TD(lambda) with replacing traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TdCritic {
    /// Value weights `v`.
    pub v: Vec<f64>,
    /// Replacing eligibility trace `e_v`, stored where non-zero.
    pub e_v: SparseTraces<1>,
    threshold: f64,
}

impl TdCritic {
    /// Zero weights and traces over `n` features (Section 4: "initialized to 0").
    pub fn new(n: usize, trace_threshold: f64) -> Self {
        Self { v: vec![0.0; n], e_v: SparseTraces::new(n), threshold: trace_threshold }
    }

    /// `v^T x(s)`.
    pub fn value(&self, x: &ActiveFeatures) -> f64 {
        dot(&self.v, x)
    }

    /// Lines 8-9: `e_v <- min(1, lambda_v gamma e_v + x(s))`, `v <- v + alpha_v delta e_v`.
    pub fn update(&mut self, delta: f64, x: &ActiveFeatures, alpha_v: f64, lambda_v_gamma: f64) {
        kernels::critic_update(
            &mut self.e_v,
            &mut self.v,
            x,
            lambda_v_gamma,
            alpha_v * delta,
            self.threshold,
        );
    }

    /// Sets `e_v` to 0.
    pub fn clear_traces(&mut self) {
        self.e_v.clear();
    }

    /// How many entries of `e_v` are non-zero.
    pub fn live_traces(&self) -> usize {
        self.e_v.len()
    }
}
