//! The agent: Algorithm 1's loop body, run once per control tick.
//!
//! A tick brings the reward `r` and the new state `s'` that followed the previous action; the
//! agent computes `delta` (line 7), updates critic and actors (lines 8-13), moves on to `s'`
//! (line 14) and selects the next action there (lines 3-5). The first tick only selects.
//!
//! With window credit ([`HumanCredit::Window`]) a tick also brings the human's presses `r_h`,
//! which the agent credits over the actions of the last ticks before it updates; with shaping
//! ([`HumanCredit::Shaping`]) they teach a potential whose difference is added to the reward,
//! with advice ([`HumanCredit::Advice`]) a potential over state and action; the `model-*`
//! credits learn `H` ([`crate::model`]) from them and combine it with the update (shaping,
//! Q-augmentation) or the choice of action (action biasing, control sharing).

use crate::actor::Actor;
use crate::credit::{CreditWindow, HumanCredit, WindowBaseline};
use crate::critic::TdCritic;
use crate::model::{Advice, HumanModel, ModelView};
use crate::params::{LearnerParams, LearnerParamsError};
use crate::policy::{self, JointAction, SigmaBounds};
use acrl_features::ActiveFeatures;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// What a tick did to the weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum UpdateOutcome {
    /// The first tick: nothing to learn from yet.
    FirstTick,
    /// Lines 7-13 ran with this TD error.
    Updated {
        /// The TD error `delta` of line 7.
        delta: f64,
    },
    /// No (finite) reward arrived for this tick: the update was skipped, the action selected.
    SkippedNoReward,
}

/// The continuous actor-critic learner of Algorithm 1, with one actor per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActorCritic {
    params: LearnerParams,
    /// The bounds of `sigma`, from `params`.
    sigma_bounds: SigmaBounds,
    /// `m`, the number of active features, by which the step sizes are divided.
    m: f64,
    critic: TdCritic,
    actors: Vec<Actor>,
    rng: Xoshiro256PlusPlus,
    /// `x(s)` of the previous tick, which the update of lines 7-13 refers to.
    previous: Option<ActiveFeatures>,
    actions: Vec<JointAction>,
    updates: u64,
    skipped: u64,
    /// The last ticks' states and actions, for window credit; `None` with the trace.
    credit: Option<CreditWindow>,
    /// `phi`, the learned value of the presses, for shaping; `None` otherwise.
    potential: Option<TdCritic>,
    /// `H`, the model of the presses, where an option uses it.
    model: Option<HumanModel>,
    /// `Phi(s, a)`, the advice potential, for advice.
    advice: Option<Advice>,
    /// `beta`, the weight of `H` in the `model-*` credits, and its decay per tick.
    beta: f64,
    beta_decay: f64,
}

impl ActorCritic {
    /// A learner over `num_features` features of which `m` are active at a time, for `joints`
    /// joints, drawing its actions from the stream seeded by `seed`. All weights and traces
    /// start at 0 (Section 4). Window credit turns its reaction delays into ticks, so it needs
    /// [`ActorCritic::with_tick_rate`] as well; `H` and advice scale the actions by the arm's
    /// largest increment, so they need [`ActorCritic::with_action_bound`].
    pub fn new(
        params: &LearnerParams,
        num_features: usize,
        m: usize,
        joints: usize,
        seed: u64,
    ) -> Result<Self, LearnerParamsError> {
        params.validate()?;
        let joints = joints.max(1);
        let t = params.trace_threshold;
        Ok(Self {
            params: params.clone(),
            sigma_bounds: SigmaBounds::new(params.sigma_min, params.log_sigma_max),
            m: m.max(1) as f64,
            critic: TdCritic::new(num_features, t),
            actors: (0..joints).map(|_| Actor::new(num_features, t)).collect(),
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
            previous: None,
            actions: vec![JointAction { a: 0.0, mu: 0.0, sigma: 0.0 }; joints],
            updates: 0,
            skipped: 0,
            credit: None,
            potential: (params.human_credit == HumanCredit::Shaping).then(|| TdCritic::new(num_features, t)),
            model: None,
            advice: None,
            beta: params.model_weight,
            beta_decay: 1.0,
        })
    }

    /// The learner for ticks at `rate_hz` per second: with window credit, its window is the
    /// configured reaction delays in ticks, `round(delay * rate_hz)`. With the trace it is the
    /// learner as it was.
    pub fn with_tick_rate(mut self, rate_hz: f64) -> Self {
        let p = &self.params;
        self.credit = p.credits_window().then(|| {
            CreditWindow::from_delays(
                p.credit_delay_min_s,
                p.credit_delay_max_s,
                p.credit_span_s,
                rate_hz,
                self.actors.len(),
            )
        });
        if p.human_credit.uses_model() {
            // `beta` halves every `model_halflife_s` of ticks.
            self.beta_decay = 0.5f64.powf(1.0 / (p.model_halflife_s * rate_hz));
        }
        self
    }

    /// The learner for an arm whose increment is clipped to `max_step`: `H` and the advice
    /// potential model the action as the person saw it. Without them it is the learner as it
    /// was.
    pub fn with_action_bound(mut self, max_step: f64) -> Self {
        let (p, n, joints) = (&self.params, self.critic.num_features(), self.actors.len());
        self.model = p.learns_model().then(|| HumanModel::new(n, joints, max_step));
        self.advice = (p.human_credit == HumanCredit::Advice)
            .then(|| Advice::new(n, joints, max_step, p.trace_threshold));
        self
    }

    /// One tick: learn from `reward` for the transition into `x_next` (lines 6-14), then select
    /// the actions in `x_next` (lines 3-5). A missing or non-finite reward skips the update.
    /// The same as [`ActorCritic::step_human`] without presses.
    pub fn step(&mut self, reward: Option<f64>, x_next: &ActiveFeatures) -> (&[JointAction], UpdateOutcome) {
        self.step_human(reward, 0.0, x_next)
    }

    /// One tick with the human's presses of total value `r_h` due at it. With window credit
    /// they are first credited to the actions of the last ticks ([`CreditWindow::credit`]), and
    /// `H` learns them ([`HumanModel::learn`]); then the tick is a [`ActorCritic::step`] on
    /// `reward`, the environment's reward, and the new state and actions join the window. With
    /// shaping, `reward` plus `gamma phi(s') - phi(s)` is line 7's reward and `phi` learns
    /// `r_h`; with advice, plus `gamma Phi(s', mu') - Phi(s, a)`; with `model-shaping`, plus
    /// `beta H(s, a)`. With the trace the presses are in `reward`: `r_h` is learned by `H`
    /// only, where it is learned. A non-finite `r_h` is ignored.
    ///
    /// # Panics
    ///
    /// With window credit or `H`, if the learner was built without
    /// [`ActorCritic::with_tick_rate`]; with `H` or advice, without
    /// [`ActorCritic::with_action_bound`].
    pub fn step_human(
        &mut self,
        reward: Option<f64>,
        r_h: f64,
        x_next: &ActiveFeatures,
    ) -> (&[JointAction], UpdateOutcome) {
        let credit = self.params.human_credit;
        match &self.credit {
            Some(window) if r_h != 0.0 && r_h.is_finite() => {
                if credit == HumanCredit::Window {
                    let (am, asg) = (self.params.alpha_mu / self.m, self.params.alpha_sigma / self.m);
                    match (&self.model, self.params.window_baseline) {
                        (Some(h), WindowBaseline::Model) => {
                            window.credit(r_h, am, asg, &mut self.actors, |x, acts| h.predict_mean(x, acts))
                        }
                        _ => window.credit(r_h, am, asg, &mut self.actors, |_, _| 0.0),
                    }
                }
                if let Some(h) = &mut self.model {
                    h.learn(r_h, window, self.params.alpha_h);
                }
            }
            None if self.params.credits_window() => {
                panic!("window credit needs the tick rate: build the learner with `with_tick_rate`")
            }
            _ => {}
        }
        if self.model.is_none() && self.params.learns_model()
            || self.advice.is_none() && credit == HumanCredit::Advice
        {
            panic!(
                "H and advice need the arm's largest increment: build the learner with `with_action_bound`"
            )
        }
        let shapes = self.potential.is_some() || self.advice.is_some() || credit == HumanCredit::ModelShaping;
        let reward = match (self.previous, reward) {
            (Some(x), Some(r)) if shapes && r.is_finite() => Some(self.shaped(r, r_h, &x, x_next)),
            _ => reward,
        };
        let outcome = self.learn_and_select(reward, x_next);
        if self.model.is_some() {
            self.beta *= self.beta_decay;
        }
        if let Some(window) = &mut self.credit {
            window.push(x_next, &self.actions);
        }
        (&self.actions, outcome)
    }

    /// Line 7's reward for the transition `x -> x_next` of the environment's reward `r`:
    /// `r` itself, or with the shaping term of the credit.
    fn shaped(&mut self, r: f64, r_h: f64, x: &ActiveFeatures, x_next: &ActiveFeatures) -> f64 {
        let p = &self.params;
        let r_h = if r_h.is_finite() { r_h } else { 0.0 };
        if let Some(phi) = &mut self.potential {
            // `gamma phi(s') - phi(s)` with `phi` as it was, then `phi` learns this tick's
            // presses by TD(lambda_v), as the critic learns the reward (lines 7-9).
            let shaping = p.gamma * phi.value(x_next) - phi.value(x);
            phi.update(r_h, p.gamma, x, x_next, p.alpha_v / self.m, p.lambda_v);
            return r + shaping;
        }
        if let Some(advice) = &mut self.advice {
            let (actors, bounds) = (&self.actors, &self.sigma_bounds);
            let mu_next = |j: usize| actors[j].policy(x_next, bounds).0;
            let (alpha, lambda) = (p.alpha_v / self.m, p.lambda_v);
            return r + advice.shape_and_learn(
                r_h,
                x,
                &self.actions,
                x_next,
                mu_next,
                p.gamma,
                alpha,
                lambda,
            );
        }
        match (&self.model, p.human_credit) {
            (Some(h), HumanCredit::ModelShaping) => r + self.beta * h.predict(x, &self.actions),
            _ => r,
        }
    }

    /// Lines 3-14 of one tick; the actions selected are left in `self.actions`.
    #[inline]
    fn learn_and_select(&mut self, reward: Option<f64>, x_next: &ActiveFeatures) -> UpdateOutcome {
        // `x(s)` is borrowed where it is, not copied out: the copy's reads of what the copy had
        // just written waited for its stores.
        let Self { params: p, m, critic, actors, actions, previous, model, beta, .. } = self;
        let outcome = match (previous.as_ref(), reward) {
            (None, _) => UpdateOutcome::FirstTick,
            (Some(x), Some(r)) if r.is_finite() => {
                // Lines 7-9.
                let delta = critic.update(r, p.gamma, x, x_next, p.alpha_v / *m, p.lambda_v);
                let augment = model.as_ref().filter(|_| p.human_credit == HumanCredit::ModelAugment);
                // Lines 10-13, once per joint.
                for (j, (actor, act)) in actors.iter_mut().zip(actions.iter()).enumerate() {
                    let (am, asg) = (p.alpha_mu / *m, p.alpha_sigma / *m);
                    let delta = match augment {
                        Some(h) => delta + *beta * h.advantage(j, x, act),
                        None => delta,
                    };
                    actor.update(delta, x, act.a, act.mu, act.sigma, am, asg, p.lambda_w);
                }
                self.updates += 1;
                UpdateOutcome::Updated { delta }
            }
            (Some(_), _) => {
                self.skipped += 1;
                UpdateOutcome::SkippedNoReward
            }
        };
        // Line 14: s <- s'; then lines 3-5 in the new state.
        self.previous = Some(*x_next);
        // Action biasing and control sharing act on `H` only where it has been taught.
        let steer = match (&self.model, p.human_credit) {
            (Some(h), c @ (HumanCredit::ModelBias | HumanCredit::ModelControl))
                if h.known(x_next) >= p.model_known =>
            {
                Some((h, c))
            }
            _ => None,
        };
        for (j, (actor, out)) in self.actors.iter().zip(self.actions.iter_mut()).enumerate() {
            let (mu, sigma) = actor.policy(x_next, &self.sigma_bounds);
            *out = match steer {
                None => JointAction { a: policy::sample(mu, sigma, &mut self.rng), mu, sigma },
                Some((h, HumanCredit::ModelBias)) => {
                    let mu = mu + self.beta * (h.best(j, x_next, mu) - mu);
                    JointAction { a: policy::sample(mu, sigma, &mut self.rng), mu, sigma }
                }
                Some((h, _)) => {
                    let a = if self.rng.random::<f64>() < self.beta {
                        h.best(j, x_next, mu)
                    } else {
                        policy::sample(mu, sigma, &mut self.rng)
                    };
                    JointAction { a, mu, sigma }
                }
            };
        }
        outcome
    }

    /// Forgets the previous state, clears the eligibility traces and the credit window, so
    /// that no update and no press's credit spans a gap in the ticks (the loop was
    /// interrupted); the weights are kept.
    pub fn interrupt(&mut self) {
        self.previous = None;
        if let Some(window) = &mut self.credit {
            window.clear();
        }
        self.critic.clear_traces();
        if let Some(phi) = &mut self.potential {
            phi.clear_traces();
        }
        if let Some(advice) = &mut self.advice {
            advice.clear_traces();
        }
        for actor in &mut self.actors {
            actor.clear_traces();
        }
    }

    /// The actions selected on the last tick.
    pub fn actions(&self) -> &[JointAction] {
        &self.actions
    }

    /// Ticks on which lines 7-13 ran.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Ticks on which the update was skipped for want of a reward.
    pub fn skipped_updates(&self) -> u64 {
        self.skipped
    }

    /// How many features the weights have: every index of a state's features must be below.
    pub fn num_features(&self) -> usize {
        self.critic.num_features()
    }

    /// The critic.
    pub fn critic(&self) -> &TdCritic {
        &self.critic
    }

    /// The actors, one per joint.
    pub fn actors(&self) -> &[Actor] {
        &self.actors
    }

    /// The credit window, with window credit or `H`.
    pub fn credit_window(&self) -> Option<&CreditWindow> {
        self.credit.as_ref()
    }

    /// `H`, where an option learns it.
    pub fn model(&self) -> Option<&HumanModel> {
        self.model.as_ref()
    }

    /// What `H` says of the actions selected on the last tick, where it is learned.
    pub fn model_view(&self) -> Option<ModelView> {
        self.model.as_ref().zip(self.previous.as_ref()).map(|(h, x)| h.view(x, &self.actions))
    }

    /// `beta`, the weight of `H` in the `model-*` credits now.
    pub fn model_weight(&self) -> f64 {
        self.beta
    }

    /// A SHA-256 of the learned weights (`v`, then `w_mu` and `w_sigma` of each joint, then
    /// with shaping the potential's, then `H`'s and the advice potential's where they are
    /// learned, as little-endian f64), in hex: equal digests mean bit-identical learning.
    pub fn digest(&self) -> String {
        let mut h = Sha256::new();
        self.hash_weights(&mut h);
        hex(h)
    }

    /// Feeds the learned weights to `h`, in the order [`ActorCritic::digest`] gives.
    pub fn hash_weights(&self, h: &mut Sha256) {
        let mut feed = |w: &[f64]| {
            for x in w {
                h.update(x.to_le_bytes());
            }
        };
        feed(&self.critic.v());
        for actor in &self.actors {
            feed(&actor.w_mu());
            feed(&actor.w_sigma());
        }
        if let Some(phi) = &self.potential {
            feed(&phi.v());
        }
        if let Some(model) = &self.model {
            feed(&model.weights().collect::<Vec<f64>>());
        }
        if let Some(advice) = &self.advice {
            feed(&advice.weights());
        }
    }
}

/// A finished SHA-256 in hex.
pub(crate) fn hex(h: Sha256) -> String {
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_features::{TileCoder, TileParams};

    fn paper_agent(seed: u64) -> (ActorCritic, TileCoder) {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let ac = ActorCritic::new(&LearnerParams::paper(), tc.num_features(), 16, 1, seed).unwrap();
        (ac, tc)
    }

    #[test]
    fn starts_at_zero_with_unit_sigma() {
        let (mut ac, tc) = paper_agent(1);
        let (acts, outcome) = ac.step(None, &tc.encode(0.5, 0.5));
        assert_eq!(outcome, UpdateOutcome::FirstTick);
        assert_eq!(acts[0].mu, 0.0);
        assert_eq!(acts[0].sigma, 1.0, "exp(0)");
    }

    #[test]
    fn first_update_follows_lines_7_to_13_by_hand() {
        let (mut ac, tc) = paper_agent(3);
        let x0 = tc.encode(0.2, 0.8);
        let x1 = tc.encode(0.25, 0.8);
        let a0 = ac.step(None, &x0).0[0];
        let (_, outcome) = ac.step(Some(1.0), &x1);
        // v = 0, so delta = r.
        assert_eq!(outcome, UpdateOutcome::Updated { delta: 1.0 });
        let m = 16.0;
        let (v, w_mu, w_sigma) = (ac.critic().v(), ac.actors()[0].w_mu(), ac.actors()[0].w_sigma());
        let close =
            |got: f64, want: f64| assert!((got - want).abs() <= 1e-15 * want.abs(), "{got} != {want}");
        // e_v = x0, v = alpha_v/m * 1 * x0.
        for &i in x0.as_slice() {
            close(v[i as usize], 0.01 / m);
            close(w_mu[i as usize], 0.005 / m * (a0.a - a0.mu));
            let g = (a0.a - a0.mu).powi(2) - a0.sigma.powi(2);
            close(w_sigma[i as usize], 0.005 / m * g);
        }
        let untouched = (0..491u32).find(|i| !x0.as_slice().contains(i)).unwrap();
        assert_eq!(v[untouched as usize], 0.0);
    }

    #[test]
    fn missing_or_nan_reward_skips_the_update_but_still_acts() {
        let (mut ac, tc) = paper_agent(4);
        let x = tc.encode(0.5, 0.1);
        ac.step(None, &x);
        let before = ac.digest();
        assert_eq!(ac.step(None, &x).1, UpdateOutcome::SkippedNoReward);
        assert_eq!(ac.step(Some(f64::NAN), &x).1, UpdateOutcome::SkippedNoReward);
        assert_eq!(ac.digest(), before);
        assert_eq!(ac.skipped_updates(), 2);
    }

    #[test]
    fn same_seed_same_learning_different_seed_different() {
        let run = |seed| {
            let (mut ac, tc) = paper_agent(seed);
            let mut theta: f64 = 0.5;
            for k in 0..2000 {
                let target = if (k / 100) % 2 == 0 { 0.3 } else { 0.7 };
                let x = tc.encode(theta, target);
                let r = if (theta - target).abs() < 0.07 { 1.0 } else { -0.5 };
                let a = ac.step(Some(r), &x).0[0].a;
                theta = (theta + a.clamp(-0.03, 0.03)).clamp(0.0, 1.0);
            }
            ac.digest()
        };
        assert_eq!(run(11), run(11));
        assert_ne!(run(11), run(12));
    }

    #[test]
    fn learns_to_move_toward_reward_in_a_toy_task() {
        // State = target level only; reward is relative: the policy mean must learn the sign
        // of the needed increment for each level.
        let (mut ac, tc) = paper_agent(5);
        let mut theta: f64 = 0.5;
        let mut late_error = 0.0;
        let steps = 30_000;
        for k in 0..steps {
            let target = if (k / 200) % 2 == 0 { 0.25 } else { 0.75 };
            let x = tc.encode(theta, target);
            let err = (theta - target).abs();
            let r = if err < 0.05 { 1.0 } else { -err };
            let a = ac.step(Some(r), &x).0[0].a;
            theta = (theta + a.clamp(-0.03, 0.03)).clamp(0.0, 1.0);
            if k >= steps - 5000 {
                late_error += err / 5000.0;
            }
        }
        assert!(late_error < 0.12, "late MAE {late_error}");
    }

    #[test]
    fn sigma_stays_finite_under_extreme_rewards() {
        let (mut ac, tc) = paper_agent(6);
        for k in 0..5000 {
            let x = tc.encode((k % 7) as f64 / 7.0, (k % 11) as f64 / 11.0);
            let r = if k % 2 == 0 { 1e6 } else { -1e6 };
            let act = ac.step(Some(r), &x).0[0];
            assert!(act.sigma.is_finite() && act.sigma >= 0.01);
        }
    }

    /// A learner with window credit for delays of 2 to 4 ticks (0.2 to 0.4 s at 10 Hz), over
    /// 40 features of which 2 are active: tick `t` has features `2t` and `2t + 1`, shared with
    /// no other tick.
    fn window_agent(seed: u64) -> ActorCritic {
        let p = LearnerParams {
            human_credit: HumanCredit::Window,
            credit_delay_min_s: 0.2,
            credit_delay_max_s: 0.4,
            ..LearnerParams::paper()
        };
        ActorCritic::new(&p, 40, 2, 1, seed).unwrap().with_tick_rate(10.0)
    }

    fn x_of(t: u32) -> ActiveFeatures {
        ActiveFeatures::from_slice(&[2 * t, 2 * t + 1]).unwrap()
    }

    #[test]
    fn a_press_credits_the_actions_of_the_window_by_hand() {
        let mut ac = window_agent(21);
        let w = ac.credit_window().unwrap();
        assert_eq!((w.min_ticks(), w.max_ticks()), (2, 4));
        // Ticks 0..10 without a reward: no update, every weight still 0, every action kept.
        let acts: Vec<JointAction> = (0..10).map(|t| ac.step_human(None, 0.0, &x_of(t)).0[0]).collect();
        assert_eq!(ac.digest(), window_agent(21).digest(), "nothing learned yet");
        // A press due at tick 10 credits ticks 10 - d - 1 for d in 2..=4: ticks 7, 6 and 5.
        let r_h = 1.0;
        ac.step_human(None, r_h, &x_of(10));
        let (w_mu, w_sigma) = (ac.actors()[0].w_mu(), ac.actors()[0].w_sigma());
        let (alpha_mu, alpha_sigma, c) = (0.005 / 2.0, 0.005 / 2.0, 1.0 / 3.0);
        for (t, j) in acts.iter().enumerate() {
            let credited = (5..=7).contains(&t);
            let g = (j.a - j.mu) * (j.a - j.mu) - j.sigma * j.sigma;
            let want_mu = if credited { alpha_mu * (c * r_h) * (j.a - j.mu) } else { 0.0 };
            let want_sigma = if credited { alpha_sigma * (c * r_h) * g } else { 0.0 };
            for &i in x_of(t as u32).as_slice() {
                assert_eq!(w_mu[i as usize], want_mu, "w_mu of tick {t}");
                assert_eq!(w_sigma[i as usize], want_sigma, "w_sigma of tick {t}");
            }
        }
        assert!(w_mu[20..].iter().all(|&v| v == 0.0), "ticks 10 on are not credited");
        // The critic learns from the environment only, and the traces are untouched.
        assert!(ac.critic().v().iter().all(|&v| v == 0.0));
        assert_eq!(ac.actors()[0].live_traces(), 0);
    }

    #[test]
    fn shaping_adds_the_potentials_difference_to_the_reward_and_the_potential_learns_the_presses() {
        // The shaping learner against a trace learner fed `r + gamma phi(s') - phi(s)` by hand,
        // with `phi` a critic of its own learning the presses.
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let shaping = LearnerParams { human_credit: HumanCredit::Shaping, ..LearnerParams::paper() };
        let p = LearnerParams::paper();
        let mut ac = ActorCritic::new(&shaping, tc.num_features(), 16, 1, 8).unwrap();
        let mut by_hand = ActorCritic::new(&p, tc.num_features(), 16, 1, 8).unwrap();
        let mut phi = TdCritic::new(tc.num_features(), p.trace_threshold);
        let mut previous = None;
        for k in 0..3000u32 {
            let x = tc.encode((k % 13) as f64 / 13.0, (k % 29) as f64 / 29.0);
            let r = if k % 3 == 0 { 1.0 } else { -0.5 };
            let r_h = [0.0, 0.0, 1.0, 0.0, -0.5][k as usize % 5];
            ac.step_human(Some(r), r_h, &x);
            let shaped = previous.map_or(r, |x0| {
                let f = p.gamma * phi.value(&x) - phi.value(&x0);
                phi.update(r_h, p.gamma, &x0, &x, p.alpha_v / 16.0, p.lambda_v);
                r + f
            });
            by_hand.step(Some(shaped), &x);
            previous = Some(x);
        }
        assert_eq!(ac.critic().v(), by_hand.critic().v());
        assert_eq!(ac.actors()[0].w_mu(), by_hand.actors()[0].w_mu());
        assert_eq!(ac.potential.as_ref().unwrap().v(), phi.v());
        assert!(phi.v().iter().any(|&v| v != 0.0), "the potential learned");
        assert_ne!(ac.digest(), by_hand.digest(), "the digest covers the potential");
    }

    #[test]
    fn with_the_trace_presses_are_not_credited_and_nothing_changes() {
        let run = |presses: bool| {
            let (mut ac, tc) = paper_agent(22);
            let ac_rate = ac.clone().with_tick_rate(33.0);
            assert_eq!(ac_rate, ac, "the trace needs no window");
            for k in 0..3000 {
                let x = tc.encode((k % 13) as f64 / 13.0, (k % 17) as f64 / 17.0);
                let r_h = if presses && k % 40 == 0 { 1.0 } else { 0.0 };
                ac.step_human(Some(-0.5), r_h, &x);
            }
            ac.digest()
        };
        assert_eq!(run(true), run(false));
    }

    #[test]
    fn window_credit_without_presses_learns_as_the_trace() {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let window = LearnerParams { human_credit: HumanCredit::Window, ..LearnerParams::paper() };
        let run = |p: &LearnerParams, r_h: f64| {
            let mut ac = ActorCritic::new(p, tc.num_features(), 16, 1, 23).unwrap().with_tick_rate(33.0);
            for k in 0..3000 {
                let x = tc.encode((k % 13) as f64 / 13.0, (k % 17) as f64 / 17.0);
                let r = if k % 3 == 0 { 1.0 } else { -0.5 };
                ac.step_human(Some(r), if k % 50 == 49 { r_h } else { 0.0 }, &x);
            }
            ac.digest()
        };
        let trace = run(&LearnerParams::paper(), 0.0);
        assert_eq!(run(&window, 0.0), trace, "the TD update is the trace's");
        assert_eq!(run(&window, f64::NAN), trace, "a non-finite r_h is ignored");
        assert_ne!(run(&window, 1.0), trace, "presses are credited");
    }

    #[test]
    fn an_interruption_forgets_the_window() {
        let mut ac = window_agent(24);
        for t in 0..10 {
            ac.step_human(None, 0.0, &x_of(t));
        }
        ac.interrupt();
        assert!(ac.credit_window().unwrap().is_empty());
        ac.step_human(None, 1.0, &x_of(10));
        assert_eq!(ac.digest(), window_agent(24).digest(), "no tick before the gap is credited");
        // Ticks after the gap are held and credited again.
        for t in 11..14 {
            ac.step_human(None, 0.0, &x_of(t));
        }
        ac.step_human(None, 1.0, &x_of(14));
        let w_mu = ac.actors()[0].w_mu();
        assert!(w_mu[2 * 11] != 0.0 && w_mu[2 * 10] != 0.0, "ticks 11 and 10 (2 and 3 back)");
        assert!(w_mu[..20].iter().all(|&v| v == 0.0), "nothing before the gap");
    }

    #[test]
    fn a_restored_learner_with_a_window_carries_on_to_the_bit() {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let p = LearnerParams { human_credit: HumanCredit::Window, ..LearnerParams::paper() };
        let mut a = ActorCritic::new(&p, tc.num_features(), 16, 1, 25).unwrap().with_tick_rate(33.0);
        let tick = |ac: &mut ActorCritic, k: u64| {
            let x = tc.encode((k % 13) as f64 / 13.0, (k % 17) as f64 / 17.0);
            let r_h = if k.is_multiple_of(37) {
                1.0
            } else if k.is_multiple_of(53) {
                -0.5
            } else {
                0.0
            };
            ac.step_human(Some(if k.is_multiple_of(3) { 1.0 } else { -0.5 }), r_h, &x);
        };
        for k in 0..500 {
            tick(&mut a, k);
        }
        assert_eq!(a.credit_window().unwrap().len(), 27, "0.8 s at 33 Hz, and the tick before");
        let mut b: ActorCritic = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
        assert_eq!(a, b);
        for k in 500..1000 {
            tick(&mut a, k);
            tick(&mut b, k);
        }
        assert_eq!(a.digest(), b.digest());
        assert_eq!(a, b);
    }

    #[test]
    #[should_panic(expected = "with_tick_rate")]
    fn window_credit_without_a_tick_rate_is_a_mistake_caught_at_once() {
        let p = LearnerParams { human_credit: HumanCredit::Window, ..LearnerParams::paper() };
        let mut ac = ActorCritic::new(&p, 40, 2, 1, 26).unwrap();
        ac.step(None, &x_of(0));
    }

    #[test]
    fn bad_credit_delays_are_refused_naming_the_field() {
        let p = LearnerParams { credit_delay_max_s: 0.1, ..LearnerParams::paper() };
        assert_eq!(ActorCritic::new(&p, 40, 2, 1, 27).unwrap_err().field, "credit_delay_max_s");
    }

    /// A learner of the paper's tiles with `credit`, at 33 Hz for an arm clipped to 0.05 rad.
    fn credit_agent(credit: HumanCredit, seed: u64) -> (ActorCritic, TileCoder) {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let p = LearnerParams { human_credit: credit, ..LearnerParams::paper() };
        let ac = ActorCritic::new(&p, tc.num_features(), 16, 1, seed)
            .unwrap()
            .with_tick_rate(33.0)
            .with_action_bound(0.05);
        (ac, tc)
    }

    /// Tick `k` of a toy world: its state, the environment's reward and the presses.
    fn toy(tc: &TileCoder, k: u32) -> (ActiveFeatures, f64, f64) {
        let x = tc.encode((k % 13) as f64 / 13.0, (k % 29) as f64 / 29.0);
        let r = if k.is_multiple_of(3) { 1.0 } else { -0.5 };
        (x, r, [0.0, 0.0, 1.0, 0.0, 0.0, -0.5, 0.0][k as usize % 7])
    }

    const MODEL_CREDITS: [HumanCredit; 4] = [
        HumanCredit::ModelShaping,
        HumanCredit::ModelAugment,
        HumanCredit::ModelBias,
        HumanCredit::ModelControl,
    ];

    #[test]
    fn without_presses_every_model_option_learns_as_the_paper_on_the_environments_reward() {
        let run = |credit| {
            let (mut ac, tc) = credit_agent(credit, 30);
            for k in 0..3000 {
                let (x, r, _) = toy(&tc, k);
                ac.step_human(Some(r), 0.0, &x);
            }
            (ac.critic().v(), ac.actors()[0].w_mu(), ac.model().map(|h| h.presses()))
        };
        let (v, w_mu, _) = run(HumanCredit::Trace);
        for credit in MODEL_CREDITS.into_iter().chain([HumanCredit::Advice]) {
            let (cv, cw, presses) = run(credit);
            assert_eq!((cv, cw), (v.clone(), w_mu.clone()), "{credit}");
            assert_eq!(presses, credit.uses_model().then_some(0), "{credit}");
        }
    }

    #[test]
    fn model_shaping_adds_beta_h_of_the_action_taken_to_the_reward() {
        // The shaping learner's critic against a paper learner fed `r + beta H(s, a)` by hand,
        // `H` followed on a copy that learns each tick's presses first.
        let (mut ac, tc) = credit_agent(HumanCredit::ModelShaping, 31);
        let mut by_hand = ActorCritic::new(&LearnerParams::paper(), tc.num_features(), 16, 1, 31).unwrap();
        let mut previous: Option<(ActiveFeatures, Vec<JointAction>)> = None;
        for k in 0..3000 {
            let (x, r, r_h) = toy(&tc, k);
            let mut h = ac.model().unwrap().clone();
            if r_h != 0.0 {
                h.learn(r_h, ac.credit_window().unwrap(), ac.params.alpha_h);
            }
            let shaped =
                previous.as_ref().map_or(r, |(x0, acts)| r + ac.model_weight() * h.predict(x0, acts));
            ac.step_human(Some(r), r_h, &x);
            by_hand.step(Some(shaped), &x);
            previous = Some((x, ac.actions().to_vec()));
        }
        assert_eq!(ac.critic().v(), by_hand.critic().v());
        assert!(ac.model().unwrap().presses() > 800, "H learned every press");
        assert!(ac.model_weight() < 1.0 && ac.model_weight() > 0.5, "beta decays: {}", ac.model_weight());
    }

    #[test]
    fn q_augmentation_changes_the_actors_and_leaves_the_critic_the_environments() {
        let (mut aug, tc) = credit_agent(HumanCredit::ModelAugment, 32);
        let (mut paper, _) = credit_agent(HumanCredit::Trace, 32);
        for k in 0..3000 {
            let (x, r, r_h) = toy(&tc, k);
            aug.step_human(Some(r), r_h, &x);
            paper.step_human(Some(r), 0.0, &x);
        }
        assert_eq!(aug.critic().v(), paper.critic().v(), "the critic learns the environment's value");
        assert_ne!(aug.actors()[0].w_mu(), paper.actors()[0].w_mu(), "the actors learn H's advantage");
    }

    #[test]
    fn biasing_and_control_sharing_act_on_h_only_where_it_is_sure() {
        for credit in [HumanCredit::ModelBias, HumanCredit::ModelControl] {
            let (mut ac, tc) = credit_agent(credit, 33);
            let bounds = SigmaBounds::new(ac.params.sigma_min, ac.params.log_sigma_max);
            // Presses at one state teach H there, for most of the time; another state, visited
            // in stretches far from any press's window, stays unknown.
            let (taught, unknown) = (tc.encode(0.2, 0.2), tc.encode(0.9, 0.9));
            let (mut on_best, mut steered) = (0, 0);
            for k in 0..4000u32 {
                let away = k % 200 >= 150;
                let x = if away { unknown } else { taught };
                let r_h = match (away, k % 4) {
                    (false, 0) if (30..120).contains(&(k % 200)) => {
                        if ac.actions()[0].a > 0.0 {
                            1.0
                        } else {
                            -0.5
                        }
                    }
                    _ => 0.0,
                };
                let act = ac.step_human(Some(-0.5), r_h, &x).0[0];
                // The actor and H as they were when the action was selected, after the update.
                let mu = ac.actors()[0].policy(&x, &bounds).0;
                let h = ac.model().unwrap();
                let sure = h.known(&x) >= ac.params.model_known;
                let best = h.best(0, &x, mu);
                if !sure {
                    assert_eq!(act.mu, mu, "{credit}: tick {k}: no steering where H is unsure");
                    continue;
                }
                assert_eq!(x, taught, "tick {k}: the untaught state is not sure");
                steered += 1;
                match credit {
                    HumanCredit::ModelBias => {
                        // beta has decayed once since the selection (undone here to an ulp).
                        let beta = ac.model_weight() / ac.beta_decay;
                        let want = mu + beta * (best - mu);
                        assert!((act.mu - want).abs() < 1e-12, "tick {k}: {} != {want}", act.mu);
                        on_best += usize::from((act.mu - mu).abs() > 1e-3);
                    }
                    _ => on_best += usize::from(act.a == best),
                }
            }
            assert!(steered > 1000, "{credit}: H became sure of the taught state: {steered}");
            // Half the weight is gone after 150 s of 33 Hz ticks, nearly 5,000: most actions are
            // H's best, most means moved toward it.
            assert!(
                on_best * 10 > steered * 6,
                "{credit}: {on_best} of {steered} steered to H's best action"
            );
        }
    }

    #[test]
    fn the_advice_potential_shapes_the_reward_by_hand() {
        let (mut ac, tc) = credit_agent(HumanCredit::Advice, 34);
        let mut by_hand = ActorCritic::new(&LearnerParams::paper(), tc.num_features(), 16, 1, 34).unwrap();
        let bounds = SigmaBounds::new(ac.params.sigma_min, ac.params.log_sigma_max);
        let mut previous: Option<(ActiveFeatures, Vec<JointAction>)> = None;
        for k in 0..3000 {
            let (x, r, r_h) = toy(&tc, k);
            let shaped = previous.as_ref().map_or(r, |(x0, acts)| {
                let mut phi = ac.advice.clone().unwrap();
                let mu_next = |_| ac.actors()[0].policy(&x, &bounds).0;
                let p = &ac.params;
                r + phi.shape_and_learn(r_h, x0, acts, &x, mu_next, p.gamma, p.alpha_v / 16.0, p.lambda_v)
            });
            ac.step_human(Some(r), r_h, &x);
            by_hand.step(Some(shaped), &x);
            previous = Some((x, ac.actions().to_vec()));
        }
        assert_eq!(ac.critic().v(), by_hand.critic().v());
        assert!(ac.advice.as_ref().unwrap().weights().iter().any(|&w| w != 0.0), "Phi learned");
    }

    #[test]
    fn a_restored_learner_with_h_carries_on_to_the_bit() {
        for credit in MODEL_CREDITS.into_iter().chain([HumanCredit::Advice]) {
            let (mut a, tc) = credit_agent(credit, 35);
            for k in 0..700 {
                let (x, r, r_h) = toy(&tc, k);
                a.step_human(Some(r), r_h, &x);
            }
            let mut b: ActorCritic = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
            assert_eq!(a, b, "{credit}");
            for k in 700..1400 {
                let (x, r, r_h) = toy(&tc, k);
                a.step_human(Some(r), r_h, &x);
                b.step_human(Some(r), r_h, &x);
            }
            assert_eq!(a.digest(), b.digest(), "{credit}");
            assert_eq!(a, b, "{credit}");
        }
    }

    #[test]
    fn the_model_is_seen_only_where_it_is_learned_and_in_the_digest() {
        let (mut paper, tc) = credit_agent(HumanCredit::Trace, 36);
        let mut unwatched = paper.clone();
        unwatched.step(None, &tc.encode(0.1, 0.1));
        assert_eq!(unwatched.model_view(), None);
        let p = LearnerParams { model: true, ..LearnerParams::paper() };
        let mut watched = ActorCritic::new(&p, tc.num_features(), 16, 1, 36)
            .unwrap()
            .with_tick_rate(33.0)
            .with_action_bound(0.05);
        for k in 0..2000 {
            let (x, r, r_h) = toy(&tc, k);
            watched.step_human(Some(r), r_h, &x);
            paper.step_human(Some(r), r_h, &x);
        }
        assert_eq!(watched.critic().v(), paper.critic().v(), "H beside the trace changes nothing learned");
        let view = watched.model_view().unwrap();
        assert!(view.h != 0.0 && view.known > 0.0, "{view:?}");
        assert_ne!(watched.digest(), paper.digest(), "the digest covers H");
    }

    #[test]
    fn more_joints_get_their_own_actors() {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let mut ac = ActorCritic::new(&LearnerParams::paper(), 491, 16, 3, 9).unwrap();
        let (acts, _) = ac.step(None, &tc.encode(0.1, 0.1));
        assert_eq!(acts.len(), 3);
        assert_eq!(ac.actors().len(), 3);
    }
}
