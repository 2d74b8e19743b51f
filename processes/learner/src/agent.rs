//! The agent: Algorithm 1's loop body, run once per control tick.
//!
//! A tick brings the reward `r` and the new state `s'` that followed the previous action; the
//! agent computes `delta` (line 7), updates critic and actors (lines 8-13), moves on to `s'`
//! (line 14) and selects the next action there (lines 3-5). The first tick only selects.
//!
//! With window credit ([`HumanCredit::Window`]) a tick also brings the human's presses `r_h`,
//! which the agent credits over the actions of the last ticks before it updates; with shaping
//! ([`HumanCredit::Shaping`]) they teach a potential whose difference is added to the reward.

use crate::actor::Actor;
use crate::credit::{CreditWindow, HumanCredit};
use crate::critic::TdCritic;
use crate::params::{LearnerParams, LearnerParamsError};
use crate::policy::{self, SigmaBounds};
use acrl_features::ActiveFeatures;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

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
}

impl ActorCritic {
    /// A learner over `num_features` features of which `m` are active at a time, for `joints`
    /// joints, drawing its actions from the stream seeded by `seed`. All weights and traces
    /// start at 0 (Section 4). Window credit turns its reaction delays into ticks, so it needs
    /// [`ActorCritic::with_tick_rate`] as well.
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
        })
    }

    /// The learner for ticks at `rate_hz` per second: with window credit, its window is the
    /// configured reaction delays in ticks, `round(delay * rate_hz)`. With the trace it is the
    /// learner as it was.
    pub fn with_tick_rate(mut self, rate_hz: f64) -> Self {
        let p = &self.params;
        self.credit = match p.human_credit {
            HumanCredit::Trace | HumanCredit::Shaping => None,
            HumanCredit::Window => Some(CreditWindow::from_delays(
                p.credit_delay_min_s,
                p.credit_delay_max_s,
                rate_hz,
                self.actors.len(),
            )),
        };
        self
    }

    /// One tick: learn from `reward` for the transition into `x_next` (lines 6-14), then select
    /// the actions in `x_next` (lines 3-5). A missing or non-finite reward skips the update.
    /// The same as [`ActorCritic::step_human`] without presses.
    pub fn step(&mut self, reward: Option<f64>, x_next: &ActiveFeatures) -> (&[JointAction], UpdateOutcome) {
        self.step_human(reward, 0.0, x_next)
    }

    /// One tick with the human's presses of total value `r_h` due at it. With window credit
    /// they are first credited to the actions of the last ticks ([`CreditWindow::credit`]),
    /// then the tick is a [`ActorCritic::step`] on `reward`, the environment's reward, and the
    /// new state and actions join the window. With shaping, `reward` plus `gamma phi(s') -
    /// phi(s)` is line 7's reward and `phi` learns `r_h`. With the trace `r_h` is not used: the
    /// presses are in `reward`. A non-finite `r_h` is ignored.
    ///
    /// # Panics
    ///
    /// With window credit, if the learner was built without [`ActorCritic::with_tick_rate`].
    pub fn step_human(
        &mut self,
        reward: Option<f64>,
        r_h: f64,
        x_next: &ActiveFeatures,
    ) -> (&[JointAction], UpdateOutcome) {
        match &self.credit {
            Some(window) if r_h != 0.0 && r_h.is_finite() => {
                let (am, asg) = (self.params.alpha_mu / self.m, self.params.alpha_sigma / self.m);
                window.credit(r_h, am, asg, &mut self.actors);
            }
            None if self.params.human_credit == HumanCredit::Window => {
                panic!("window credit needs the tick rate: build the learner with `with_tick_rate`")
            }
            _ => {}
        }
        let reward = match (&mut self.potential, self.previous.as_ref(), reward) {
            (Some(phi), Some(x), Some(r)) if r.is_finite() => {
                // `gamma phi(s') - phi(s)` with `phi` as it was, then `phi` learns this tick's
                // presses by TD(lambda_v), as the critic learns the reward (lines 7-9).
                let p = &self.params;
                let shaping = p.gamma * phi.value(x_next) - phi.value(x);
                let r_h = if r_h.is_finite() { r_h } else { 0.0 };
                phi.update(r_h, p.gamma, x, x_next, p.alpha_v / self.m, p.lambda_v);
                Some(r + shaping)
            }
            _ => reward,
        };
        let outcome = self.learn_and_select(reward, x_next);
        if let Some(window) = &mut self.credit {
            window.push(x_next, &self.actions);
        }
        (&self.actions, outcome)
    }

    /// Lines 3-14 of one tick; the actions selected are left in `self.actions`.
    #[inline]
    fn learn_and_select(&mut self, reward: Option<f64>, x_next: &ActiveFeatures) -> UpdateOutcome {
        // `x(s)` is borrowed where it is, not copied out: the copy's reads of what the copy had
        // just written waited for its stores.
        let Self { params: p, m, critic, actors, actions, previous, .. } = self;
        let outcome = match (previous.as_ref(), reward) {
            (None, _) => UpdateOutcome::FirstTick,
            (Some(x), Some(r)) if r.is_finite() => {
                // Lines 7-9.
                let delta = critic.update(r, p.gamma, x, x_next, p.alpha_v / *m, p.lambda_v);
                // Lines 10-13, once per joint.
                for (actor, act) in actors.iter_mut().zip(actions.iter()) {
                    let (am, asg) = (p.alpha_mu / *m, p.alpha_sigma / *m);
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
        for (actor, out) in self.actors.iter().zip(self.actions.iter_mut()) {
            let (mu, sigma) = actor.policy(x_next, &self.sigma_bounds);
            let a = policy::sample(mu, sigma, &mut self.rng);
            *out = JointAction { a, mu, sigma };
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

    /// The credit window, with window credit.
    pub fn credit_window(&self) -> Option<&CreditWindow> {
        self.credit.as_ref()
    }

    /// A SHA-256 of the learned weights (`v`, then `w_mu` and `w_sigma` of each joint, then
    /// with shaping the potential's, as little-endian f64), in hex: equal digests mean
    /// bit-identical learning.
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

    #[test]
    fn more_joints_get_their_own_actors() {
        let tc = TileCoder::new(&TileParams::paper()).unwrap();
        let mut ac = ActorCritic::new(&LearnerParams::paper(), 491, 16, 3, 9).unwrap();
        let (acts, _) = ac.step(None, &tc.encode(0.1, 0.1));
        assert_eq!(acts.len(), 3);
        assert_eq!(ac.actors().len(), 3);
    }
}
