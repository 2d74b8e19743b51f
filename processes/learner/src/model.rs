//! `H(s, a)`, a model of the person's presses (Knox and Stone's TAMER), and `Phi(s, a)`, a
//! potential over state and action learned from them (Harutyunyan et al. 2015's advice): not in
//! the paper, whose conclusion names modelling the person's feedback as the next step.
//!
//! Both are linear in the tile features times `[1, u, u^2]`, `u` the action the person saw,
//! `clip(a, -max_step, max_step) / max_step` in `[-1, 1]`: a quadratic in the action at each
//! state, whose best action has a closed form, and whose three features are of one size so that
//! one step size fits them. A press judges the motion the person saw, which is the clipped
//! increment, so the model is of that; with several joints each has its block of weights and
//! the model is their sum.

use crate::credit::CreditWindow;
use crate::policy::JointAction;
use crate::traces::TracedWeights;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};

/// The features of the action `u`: `[1, u, u^2]`.
#[inline]
fn powers(u: f64) -> [f64; 3] {
    [1.0, u, u * u]
}

/// The action seen, `clip(a) / max_step`, in `[-1, 1]`.
#[inline]
pub fn seen(a: f64, max_step: f64) -> f64 {
    (a / max_step).clamp(-1.0, 1.0)
}

/// `c . [1, u, u^2]`.
#[inline]
fn at(c: [f64; 3], u: f64) -> f64 {
    c[0] + c[1] * u + c[2] * u * u
}

/// The `u` in `[-1, 1]` that maximizes `c . [1, u, u^2]`; `tie` where every `u` is as good
/// (a model that has learned nothing of the action there).
fn argmax(c: [f64; 3], tie: f64) -> f64 {
    if c[2] < 0.0 {
        return (-c[1] / (2.0 * c[2])).clamp(-1.0, 1.0);
    }
    // Convex or linear: an end, the better one.
    let (low, high) = (at(c, -1.0), at(c, 1.0));
    if high > low {
        1.0
    } else if low > high {
        -1.0
    } else {
        tie
    }
}

/// `H(s, a)`: the person's press the learner expects for action `a` in state `s`, learned by
/// normalized least mean squares from each press credited over the reaction-delay window.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HumanModel {
    /// Per joint, per feature, the weights of `[1, u, u^2]`.
    w: Vec<Vec<[f64; 3]>>,
    /// Per feature, the credit of presses it has received.
    known: Vec<f64>,
    /// The largest increment, by which actions are scaled to `u`.
    max_step: f64,
    /// Presses learned from.
    presses: u64,
    /// The credited features of one press, summed: a dense scratch and the features touched,
    /// cleared after each press (not state: rebuilt on the first press after a restore).
    #[serde(skip)]
    scratch: Vec<Vec<[f64; 3]>>,
    #[serde(skip)]
    touched: Vec<u32>,
}

impl PartialEq for HumanModel {
    /// The learned state alike; the scratch is empty between presses.
    fn eq(&self, other: &Self) -> bool {
        (&self.w, &self.known, self.max_step, self.presses)
            == (&other.w, &other.known, other.max_step, other.presses)
    }
}

/// What `H` says of an action: the press it expects and how much credit of presses its
/// state has had.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelView {
    /// `H(s, a)`.
    pub h: f64,
    /// The least credit of presses any of the state's features has had.
    pub known: f64,
}

impl HumanModel {
    /// A model that expects 0 everywhere, over `n` features, for `joints` joints whose largest
    /// increment is `max_step`.
    pub fn new(n: usize, joints: usize, max_step: f64) -> Self {
        Self {
            w: vec![vec![[0.0; 3]; n]; joints.max(1)],
            known: vec![0.0; n],
            max_step,
            presses: 0,
            scratch: Vec::new(),
            touched: Vec::new(),
        }
    }

    /// The coefficients of `[1, u, u^2]` of joint `j` at `x`: `H_j(s, u) = c . [1, u, u^2]`.
    #[inline]
    fn coefficients(&self, j: usize, x: &ActiveFeatures) -> [f64; 3] {
        let w = &self.w[j];
        let mut c = [0.0; 3];
        for &i in x.as_slice() {
            let wi = w[i as usize];
            c[0] += wi[0];
            c[1] += wi[1];
            c[2] += wi[2];
        }
        c
    }

    /// `H(s, a)` for the actions of every joint.
    pub fn predict(&self, x: &ActiveFeatures, actions: &[JointAction]) -> f64 {
        let seen = |a| seen(a, self.max_step);
        actions.iter().enumerate().map(|(j, act)| at(self.coefficients(j, x), seen(act.a))).sum()
    }

    /// `H(s, mu)`: the press expected of the policy's mean actions, which stands for the
    /// policy's own.
    pub fn predict_mean(&self, x: &ActiveFeatures, actions: &[JointAction]) -> f64 {
        let seen = |a| seen(a, self.max_step);
        actions.iter().enumerate().map(|(j, act)| at(self.coefficients(j, x), seen(act.mu))).sum()
    }

    /// Joint `j`'s part of `H(s, a) - H(s, mu)`.
    pub fn advantage(&self, j: usize, x: &ActiveFeatures, act: &JointAction) -> f64 {
        let c = self.coefficients(j, x);
        at(c, seen(act.a, self.max_step)) - at(c, seen(act.mu, self.max_step))
    }

    /// Joint `j`'s best action at `x` by `H`, as an increment; `mu` where `H` prefers none.
    pub fn best(&self, j: usize, x: &ActiveFeatures, mu: f64) -> f64 {
        argmax(self.coefficients(j, x), seen(mu, self.max_step)) * self.max_step
    }

    /// The least credit of presses any of `x`'s features has had: a state is known where
    /// every one of its tiles has been taught (the baseline unit, active everywhere, and the
    /// coarse tiles know much sooner than the fine ones; a mean would call a state never seen
    /// known).
    pub fn known(&self, x: &ActiveFeatures) -> f64 {
        x.as_slice().iter().map(|&i| self.known[i as usize]).fold(f64::INFINITY, f64::min).min(f64::MAX)
    }

    /// What `H` says of the actions selected in `x`.
    pub fn view(&self, x: &ActiveFeatures, actions: &[JointAction]) -> ModelView {
        ModelView { h: self.predict(x, actions), known: self.known(x) }
    }

    /// Presses learned from.
    pub fn presses(&self) -> u64 {
        self.presses
    }

    /// Learns a press of value `r_h` due at the tick about to be stepped, as TAMER does: the
    /// features of the ticks `window` credits it to, summed with their weights,
    /// `f = sum_j c_j phi(s_j, a_j)`, are the input, `r_h` the label, and
    /// `w <- w + alpha (r_h - w . f) f / |f|^2`: the prediction for `f` moves the share
    /// `alpha` of the way to the press.
    pub fn learn(&mut self, r_h: f64, window: &CreditWindow, alpha: f64) {
        let joints = self.w.len();
        if self.scratch.len() != joints {
            self.scratch = vec![vec![[0.0; 3]; self.known.len()]; joints];
        }
        for (c, x, actions) in window.credited() {
            for (j, act) in actions.iter().enumerate().take(joints) {
                let phi = powers(seen(act.a, self.max_step));
                let f = &mut self.scratch[j];
                for &i in x.as_slice() {
                    let fi = &mut f[i as usize];
                    if j == 0 && fi[0] == 0.0 {
                        self.touched.push(i);
                    }
                    for (fi, p) in fi.iter_mut().zip(phi) {
                        *fi += c * p;
                    }
                }
            }
        }
        if self.touched.is_empty() {
            return;
        }
        let (mut prediction, mut norm) = (0.0, 0.0);
        for (w, f) in self.w.iter().zip(&self.scratch) {
            for &i in &self.touched {
                let (wi, fi) = (w[i as usize], f[i as usize]);
                prediction += wi[0] * fi[0] + wi[1] * fi[1] + wi[2] * fi[2];
                norm += fi[0] * fi[0] + fi[1] * fi[1] + fi[2] * fi[2];
            }
        }
        let step = alpha * (r_h - prediction) / norm;
        for (j, (w, f)) in self.w.iter_mut().zip(&mut self.scratch).enumerate() {
            for &i in &self.touched {
                let (wi, fi) = (&mut w[i as usize], &mut f[i as usize]);
                for (wi, fi) in wi.iter_mut().zip(fi.iter()) {
                    *wi += step * fi;
                }
                if j == 0 {
                    // The first feature's sum is the credit the feature received.
                    self.known[i as usize] += fi[0];
                }
                *fi = [0.0; 3];
            }
        }
        self.touched.clear();
        self.presses += 1;
    }

    /// Every weight, joint by joint, feature by feature, for the learner's digest.
    pub fn weights(&self) -> impl Iterator<Item = f64> + '_ {
        self.w.iter().flat_map(|w| w.iter().flatten().copied())
    }
}

/// `Phi(s, a) = sum_j Phi_j(s, a_j)`, a potential over state and action learned as the value
/// of `-r_h` by expected SARSA(lambda) (Harutyunyan et al. 2015's advice, with the next action's
/// value taken at the policy's mean): shaping with `gamma Phi(s', mu') - Phi(s, a)` adds, in
/// expectation, the presses themselves to the reward, and says which action earned them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Advice {
    /// Per joint, the weights of `[1, u, u^2]` with their accumulating traces.
    phi: Vec<TracedWeights<3>>,
    max_step: f64,
}

impl Advice {
    /// A potential of 0 over `n` features for `joints` joints.
    pub fn new(n: usize, joints: usize, max_step: f64, trace_threshold: f64) -> Self {
        Self { phi: (0..joints.max(1)).map(|_| TracedWeights::new(n, trace_threshold)).collect(), max_step }
    }

    /// `Phi(s, a)` of the actions.
    pub fn value(&self, x: &ActiveFeatures, actions: &[JointAction]) -> f64 {
        self.phi.iter().zip(actions).map(|(phi, act)| at(phi.dot(x), seen(act.a, self.max_step))).sum()
    }

    /// The shaping term of the transition from `x` (actions `acts`) to `x_next` (joint `j`'s
    /// policy mean there `mu_next(j)`), `gamma Phi(s', mu') - Phi(s, a)` with `Phi` as it was;
    /// then `Phi` learns
    /// `-r_h` for the transition: `delta = -r_h + gamma Phi(s', mu') - Phi(s, a)`,
    /// `e <- gamma lambda e + [1, u, u^2] x(s)`, `w <- w + alpha delta e`.
    #[allow(clippy::too_many_arguments)]
    pub fn shape_and_learn(
        &mut self,
        r_h: f64,
        x: &ActiveFeatures,
        acts: &[JointAction],
        x_next: &ActiveFeatures,
        mu_next: impl Fn(usize) -> f64,
        gamma: f64,
        alpha: f64,
        lambda: f64,
    ) -> f64 {
        let next: f64 = self
            .phi
            .iter()
            .enumerate()
            .map(|(j, phi)| at(phi.dot(x_next), seen(mu_next(j), self.max_step)))
            .sum();
        let shaping = gamma * next - self.value(x, acts);
        let delta = -r_h + shaping;
        for (phi, act) in self.phi.iter_mut().zip(acts) {
            phi.decay(gamma * lambda);
            phi.add(x, powers(seen(act.a, self.max_step)));
            phi.step([alpha * delta; 3]);
        }
        shaping
    }

    /// Sets the traces to 0.
    pub fn clear_traces(&mut self) {
        for phi in &mut self.phi {
            phi.clear_traces();
        }
    }

    /// Every weight, joint by joint, for the learner's digest.
    pub fn weights(&self) -> Vec<f64> {
        self.phi.iter().flat_map(|phi| (0..3).flat_map(move |w| phi.weights(w))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn x_of(t: u32) -> ActiveFeatures {
        ActiveFeatures::from_slice(&[2 * t, 2 * t + 1]).unwrap()
    }

    fn act(a: f64) -> JointAction {
        JointAction { a, mu: 0.0, sigma: 0.01 }
    }

    #[test]
    fn the_best_action_has_its_closed_form() {
        assert_eq!(argmax([0.0, 0.5, -1.0], 9.0), 0.25, "-b / 2c");
        assert_eq!(argmax([0.0, 4.0, -1.0], 9.0), 1.0, "clipped to the range");
        assert_eq!(argmax([0.0, -1.0, 0.5], 9.0), -1.0, "convex: the better end");
        assert_eq!(argmax([3.0, 0.0, 0.0], 0.3), 0.3, "flat: the tie");
        assert_eq!(seen(0.2, 0.05), 1.0);
        assert_eq!(seen(-0.025, 0.05), -0.5);
    }

    #[test]
    fn one_press_moves_the_prediction_of_its_window_the_step_size_of_the_way() {
        // Delays of 1 to 2 ticks: a press due at tick 10 credits ticks 8 and 7 by half.
        let mut window = CreditWindow::new(1, 2, 1);
        for t in 0..10 {
            window.push(&x_of(t), &[act(0.05 * (t as f64 - 8.0))]);
        }
        let mut h = HumanModel::new(20, 1, 0.05);
        let credited: Vec<_> = window.credited().map(|(c, x, a)| (c, *x, a[0])).collect();
        let before: f64 = credited.iter().map(|(c, x, a)| c * h.predict(x, &[*a])).sum();
        assert_eq!(before, 0.0);
        h.learn(1.0, &window, 0.5);
        let after: f64 = credited.iter().map(|(c, x, a)| c * h.predict(x, &[*a])).sum();
        assert!((after - 0.5).abs() < 1e-12, "half the way to the press: {after}");
        // Every feature of the credited ticks has half a press of credit; the rest none.
        assert_eq!(h.known(&x_of(8)), 0.5);
        assert_eq!(h.known(&x_of(7)), 0.5);
        assert_eq!(h.known(&x_of(6)), 0.0);
        assert_eq!(h.presses(), 1);
        assert!(h.scratch[0].iter().all(|f| *f == [0.0; 3]) && h.touched.is_empty(), "scratch cleared");
    }

    #[test]
    fn presses_that_favour_an_action_make_it_the_best() {
        // At one state the person's presses fall off with the distance of the action from
        // 0.02, `1 - (u - 0.4)^2` on average, with noise of +-0.25.
        let mut h = HumanModel::new(4, 1, 0.05);
        let x = ActiveFeatures::from_slice(&[1, 3]).unwrap();
        let mut window = CreditWindow::new(0, 0, 1);
        let mut lcg = 7u64;
        for _ in 0..4000 {
            lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let a = ((lcg >> 33) % 1000) as f64 / 1000.0 * 0.1 - 0.05;
            window.push(&x, &[act(a)]);
            let u = a / 0.05;
            let noise = if lcg >> 63 == 0 { 0.25 } else { -0.25 };
            h.learn(1.0 - (u - 0.4) * (u - 0.4) + noise, &window, 0.1);
        }
        let best = h.best(0, &x, 0.0);
        assert!((best - 0.02).abs() < 0.003, "best action {best}");
        assert!(h.predict(&x, &[act(0.02)]) > h.predict(&x, &[act(-0.04)]));
        assert_eq!(h.best(0, &ActiveFeatures::from_slice(&[0]).unwrap(), 0.03), 0.03, "unknown: the mean");
    }

    #[test]
    fn a_restored_model_learns_on_to_the_bit() {
        let mut window = CreditWindow::new(1, 3, 1);
        let mut a = HumanModel::new(30, 1, 0.05);
        for t in 0..14 {
            window.push(&x_of(t), &[act(0.01 * t as f64 - 0.05)]);
            if t % 3 == 2 {
                a.learn(if t % 2 == 0 { 1.0 } else { -0.5 }, &window, 0.2);
            }
        }
        let mut b: HumanModel = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        assert_eq!(a, b);
        a.learn(1.0, &window, 0.2);
        b.learn(1.0, &window, 0.2);
        assert_eq!(a, b);
        assert!(a.weights().zip(b.weights()).all(|(p, q)| p.to_bits() == q.to_bits()));
    }

    #[test]
    fn the_advice_potential_turns_the_presses_into_a_shaping_term_of_their_size() {
        // One state, one action, a press of 1 on every tick: Phi learns -1 / (1 - gamma) and
        // the shaping term gamma Phi - Phi tends to the press.
        let x = ActiveFeatures::from_slice(&[0]).unwrap();
        let mut advice = Advice::new(1, 1, 0.05, 0.0);
        let acts = [JointAction { a: 0.0, mu: 0.0, sigma: 0.01 }];
        let mut shaping = 0.0;
        for _ in 0..20_000 {
            shaping = advice.shape_and_learn(1.0, &x, &acts, &x, |_| 0.0, 0.9, 0.05, 0.0);
        }
        assert!((shaping - 1.0).abs() < 1e-6, "{shaping}");
        assert!((advice.value(&x, &acts) + 10.0).abs() < 1e-4);
    }
}
