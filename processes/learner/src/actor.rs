//! One actor per joint (Section 3.1: "one set of actor parameters may be maintained for each
//! action"): the policy weights `w_mu`, `w_sigma` with their accumulating traces.

use crate::kernels::{self, ActorStep};
use crate::policy::{self, SigmaBounds};
use crate::sparse::SparseTraces;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// The Gaussian policy parameters of one joint and their eligibility traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Actor {
    /// Mean weights `w_mu`.
    pub w_mu: Vec<f64>,
    /// Standard-deviation weights `w_sigma`.
    pub w_sigma: Vec<f64>,
    /// The accumulating traces `[e_mu, e_sigma]`, stored where either is non-zero.
    pub e: SparseTraces<2>,
    threshold: f64,
}

impl Actor {
    /// Zero weights and traces over `n` features.
    pub fn new(n: usize, trace_threshold: f64) -> Self {
        Self {
            w_mu: vec![0.0; n],
            w_sigma: vec![0.0; n],
            e: SparseTraces::new(n),
            threshold: trace_threshold,
        }
    }

    /// Line 3.
    pub fn mu(&self, x: &ActiveFeatures) -> f64 {
        policy::mean(&self.w_mu, x)
    }

    /// Line 4, with the bounds of [`policy::std_dev`].
    pub fn sigma(&self, x: &ActiveFeatures, bounds: &SigmaBounds) -> f64 {
        policy::std_dev(&self.w_sigma, x, bounds)
    }

    /// `e_mu` as a dense vector.
    pub fn e_mu(&self) -> Vec<f64> {
        self.e.dense(0)
    }

    /// `e_sigma` as a dense vector.
    pub fn e_sigma(&self) -> Vec<f64> {
        self.e.dense(1)
    }

    /// Lines 10-13 for the action `a` taken in state `x` with
    /// policy `mu`, `sigma`:
    /// `e_mu <- lambda_w e_mu + (a - mu) x`, `w_mu <- w_mu + alpha_mu delta e_mu`,
    /// `e_sigma <- lambda_w e_sigma + [(a - mu)^2 - sigma^2] x`, `w_sigma <- w_sigma + alpha_sigma delta e_sigma`.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        delta: f64,
        x: &ActiveFeatures,
        a: f64,
        mu: f64,
        sigma: f64,
        alpha_mu: f64,
        alpha_sigma: f64,
        lambda_w: f64,
    ) {
        let step = ActorStep {
            lambda: lambda_w,
            g_mu: a - mu,
            g_sigma: (a - mu) * (a - mu) - sigma * sigma,
            step_mu: alpha_mu * delta,
            step_sigma: alpha_sigma * delta,
            threshold: self.threshold,
        };
        kernels::actor_update(&mut self.e, &mut self.w_mu, &mut self.w_sigma, x, step);
    }

    /// Sets `e_mu` and `e_sigma` to 0.
    pub fn clear_traces(&mut self) {
        self.e.clear();
    }

    /// How many features have a non-zero actor trace.
    pub fn live_traces(&self) -> usize {
        self.e.len()
    }
}
