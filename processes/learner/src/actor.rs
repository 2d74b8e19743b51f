//! One actor per joint (Section 3.1: "one set of actor parameters may be maintained for each
//! action"): the policy weights `w_mu`, `w_sigma` with their accumulating traces.

use crate::policy::{self, SigmaBounds};
use crate::traces::TracedWeights;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// Index of `w_mu`, `e_mu` in [`Actor::w`].
const MU: usize = 0;
/// Index of `w_sigma`, `e_sigma` in [`Actor::w`].
const SIGMA: usize = 1;

/// The Gaussian policy parameters of one joint and their eligibility traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Actor {
    /// `[w_mu, w_sigma]` with `[e_mu, e_sigma]`: both traces decay by `lambda_w`.
    w: TracedWeights<2>,
}

impl Actor {
    /// Zero weights and traces over `n` features.
    pub fn new(n: usize, trace_threshold: f64) -> Self {
        Self { w: TracedWeights::new(n, trace_threshold) }
    }

    /// Lines 3-4: `mu = w_mu^T x(s)` and `sigma = exp(w_sigma^T x(s))`, within `bounds`.
    #[inline]
    pub fn policy(&self, x: &ActiveFeatures, bounds: &SigmaBounds) -> (f64, f64) {
        let z = self.w.dot(x);
        (z[MU], policy::std_dev(z[SIGMA], bounds))
    }

    /// Lines 10-13 for the action `a` taken in state `x` with policy `mu`, `sigma`:
    /// `e_mu <- lambda_w e_mu + (a - mu) x(s)`, `w_mu <- w_mu + alpha_mu delta e_mu`,
    /// `e_sigma <- lambda_w e_sigma + [(a - mu)^2 - sigma^2] x(s)`,
    /// `w_sigma <- w_sigma + alpha_sigma delta e_sigma`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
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
        self.w.decay(lambda_w);
        self.w.add(x, [a - mu, (a - mu) * (a - mu) - sigma * sigma]);
        self.w.step([alpha_mu * delta, alpha_sigma * delta]);
    }

    /// Lines 11 and 13 without the traces, for credit given to an action after the fact (see
    /// [`crate::credit`]): `w_mu <- w_mu + step_mu (a - mu) x(s)`,
    /// `w_sigma <- w_sigma + step_sigma [(a - mu)^2 - sigma^2] x(s)`, with `step` the step size
    /// times what stands for `delta`. `e_mu` and `e_sigma` are left as they were.
    #[inline]
    pub fn credit(&mut self, x: &ActiveFeatures, a: f64, mu: f64, sigma: f64, step_mu: f64, step_sigma: f64) {
        self.w.add_weights(x, [step_mu * (a - mu), step_sigma * ((a - mu) * (a - mu) - sigma * sigma)]);
    }

    /// Sets `e_mu` and `e_sigma` to 0.
    pub fn clear_traces(&mut self) {
        self.w.clear_traces();
    }

    /// `w_mu` over all features.
    pub fn w_mu(&self) -> Vec<f64> {
        self.w.weights(MU)
    }

    /// `w_sigma` over all features.
    pub fn w_sigma(&self) -> Vec<f64> {
        self.w.weights(SIGMA)
    }

    /// `e_mu` over all features.
    pub fn e_mu(&self) -> Vec<f64> {
        self.w.traces(MU)
    }

    /// `e_sigma` over all features.
    pub fn e_sigma(&self) -> Vec<f64> {
        self.w.traces(SIGMA)
    }

    /// How many features have an actor trace entry that may be non-zero.
    pub fn live_traces(&self) -> usize {
        self.w.live()
    }
}
