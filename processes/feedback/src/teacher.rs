//! A simulated person giving feedback: each tick, if attentive, they may decide to judge the
//! arm (at `rate_hz` on average) and press the positive or the negative key (sometimes the
//! wrong one); the press lands a reaction delay later. Attention comes and goes in stretches.
//! What they judge is the teacher's [`Judge`]: the error against the task's tolerance (the
//! default, which is the fixed reward's own test), the direction of the last motion, events
//! (arriving in the band, leaving it, overshooting), or the motion against what the policy
//! would have done on average (COACH). With [`Ask::Uncertain`] they judge only the actions
//! that `H`, the learner's model of their presses, is not yet sure of.

use crate::FeedbackParams;
use crate::params::{Ask, Judge};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Presses waiting for their reaction delay to pass, at most.
const PENDING: usize = 32;

/// One key press.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Press {
    /// The tick whose reward carries the press.
    pub due_tick: u64,
    /// The tick whose error the teacher judged.
    pub seen_tick: u64,
    /// `r_h`: the key's value.
    pub value: f64,
}

/// The learner's action that moved the arm to the tick the teacher sees (that of the tick
/// before), as far as the teacher can know it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeenAction {
    /// The action `a` (before the arm clips it).
    pub a: f64,
    /// The policy's mean `mu` it was drawn from.
    pub mu: f64,
    /// Whether `H` is sure of this action (its state has had the credit of enough presses).
    pub model_sure: bool,
}

/// What the teacher sees at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sight {
    /// The tick.
    pub tick: u64,
    /// The joint angle, rad.
    pub theta: f64,
    /// The target, rad.
    pub target: f64,
    /// The action of the tick before, where it is known.
    pub action: Option<SeenAction>,
}

/// The simulated teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Teacher {
    positive: f64,
    negative: f64,
    judge: Judge,
    ask: Ask,
    tolerance: f64,
    progress: f64,
    /// The arm's largest increment, for the policy judge.
    max_step: f64,
    /// The errors of the last `lookback` ticks, a ring written at `next`.
    recent: Vec<f64>,
    next: usize,
    seen: usize,
    lookback: usize,
    /// The angle and target of the tick seen before.
    last: Option<(f64, f64)>,
    press_prob: f64,
    /// The fewest ticks between two presses of the event judge.
    refractory: u64,
    last_press: Option<u64>,
    lapse_prob: f64,
    recover_prob: f64,
    delay_ticks: (f64, f64),
    wrong_key_prob: f64,
    attentive: bool,
    pending: Vec<Press>,
    dropped: u64,
    /// Judgements not made because `H` was sure of the action.
    spared: u64,
    rng: Xoshiro256PlusPlus,
}

impl Teacher {
    /// A teacher watching a loop that ticks at `control_rate_hz`, of an arm whose increment is
    /// clipped to `max_step`, deciding from the stream seeded by `seed`. Starts attentive.
    pub fn new(p: &FeedbackParams, control_rate_hz: f64, max_step: f64, seed: u64) -> Self {
        let t = &p.teacher;
        let dt = 1.0 / control_rate_hz;
        Self {
            positive: p.positive,
            negative: p.negative,
            judge: t.judge,
            ask: p.ask,
            tolerance: t.tolerance,
            progress: t.progress,
            max_step,
            recent: vec![0.0; (t.lookback_s * control_rate_hz).round() as usize],
            next: 0,
            seen: 0,
            lookback: (t.lookback_s * control_rate_hz).round() as usize,
            last: None,
            press_prob: (t.rate_hz * dt).min(1.0),
            refractory: (control_rate_hz / t.rate_hz).round() as u64,
            last_press: None,
            lapse_prob: if t.lapse_s > 0.0 { (dt / t.attention_s).min(1.0) } else { 0.0 },
            recover_prob: if t.lapse_s > 0.0 { (dt / t.lapse_s).min(1.0) } else { 1.0 },
            delay_ticks: (t.delay_min_s * control_rate_hz, t.delay_max_s * control_rate_hz),
            wrong_key_prob: t.wrong_key_prob,
            attentive: true,
            pending: Vec::with_capacity(PENDING),
            dropped: 0,
            spared: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The teacher sees tick `s.tick`, and may decide to press; a press is due at least one
    /// tick later.
    pub fn observe(&mut self, s: &Sight) {
        let error = (s.theta - s.target).abs();
        let then = self.remember(error);
        let before = self.last.replace((s.theta, s.target));
        let switch = self.rng.random::<f64>();
        self.attentive = if self.attentive { switch >= self.lapse_prob } else { switch < self.recover_prob };
        let good = match self.judge {
            Judge::Events => {
                let event = before.and_then(|b| self.event(b, s));
                let rested = self.last_press.is_none_or(|t| s.tick >= t + self.refractory);
                match event {
                    Some(good) if self.attentive && rested => good,
                    _ => return,
                }
            }
            judge => {
                let decide = self.rng.random::<f64>();
                if !self.attentive || decide >= self.press_prob {
                    return;
                }
                let judged = match judge {
                    Judge::Direction => before.and_then(|b| self.direction(b, s)),
                    Judge::Policy => before.zip(s.action).and_then(|(b, act)| self.against_policy(b, s, act)),
                    _ => {
                        let closer = self.lookback > 0 && then.is_some_and(|e| e - error >= self.progress);
                        Some(error <= self.tolerance || closer)
                    }
                };
                let Some(good) = judged else { return };
                good
            }
        };
        if self.ask == Ask::Uncertain && s.action.is_some_and(|a| a.model_sure) {
            self.spared += 1;
            return;
        }
        self.press(s.tick, good);
    }

    /// Presses the key for `good` (or, by mistake, the other) after a reaction delay.
    fn press(&mut self, tick: u64, mut good: bool) {
        if self.rng.random::<f64>() < self.wrong_key_prob {
            good = !good;
        }
        let (lo, hi) = self.delay_ticks;
        let delay = lo + (hi - lo) * self.rng.random::<f64>();
        let due_tick = tick + (delay.round() as u64).max(1);
        let value = if good { self.positive } else { self.negative };
        self.last_press = Some(tick);
        if self.pending.len() < PENDING {
            self.pending.push(Press { due_tick, seen_tick: tick, value });
        } else {
            self.dropped += 1;
        }
    }

    /// The direction judge: did the last motion bring the joint closer to where the target is
    /// now (good) or take it farther (bad)? No motion, no judgement.
    fn direction(&self, (theta0, _): (f64, f64), s: &Sight) -> Option<bool> {
        let (now, was) = ((s.target - s.theta).abs(), (s.target - theta0).abs());
        (now != was).then_some(now < was)
    }

    /// The event judge: the joint arrived in the band (good), left it or overshot the target
    /// out of it (bad); between events, nothing.
    fn event(&self, (theta0, target0): (f64, f64), s: &Sight) -> Option<bool> {
        let (e0, e) = (theta0 - target0, s.theta - s.target);
        let (inside0, inside) = (e0.abs() <= self.tolerance, e.abs() <= self.tolerance);
        match (inside0, inside) {
            (false, true) => Some(true),
            (true, false) => Some(false),
            (false, false) if e0 * e < 0.0 => Some(false),
            _ => None,
        }
    }

    /// The policy judge (COACH's person, whose feedback depends on the learner's policy): did
    /// the action bring the joint closer to the target than the policy's mean action would
    /// have (good) or less close (bad)? Alike, nothing.
    fn against_policy(&self, (theta0, _): (f64, f64), s: &Sight, act: SeenAction) -> Option<bool> {
        let expected = theta0 + act.mu.clamp(-self.max_step, self.max_step);
        let (now, usual) = ((s.target - s.theta).abs(), (s.target - expected).abs());
        (now != usual).then_some(now < usual)
    }

    /// Keeps `error` and returns the error of `lookback` ticks ago, once there is one.
    fn remember(&mut self, error: f64) -> Option<f64> {
        if self.lookback == 0 {
            return None;
        }
        let then = (self.seen >= self.lookback).then(|| self.recent[self.next]);
        self.recent[self.next] = error;
        // A wrap, not `%`: no division on every tick.
        self.next = if self.next + 1 == self.lookback { 0 } else { self.next + 1 };
        self.seen += 1;
        then
    }

    /// Removes and returns the earliest-decided press due at or before `tick`, if any.
    pub fn next_due(&mut self, tick: u64) -> Option<Press> {
        let k = self.pending.iter().position(|p| p.due_tick <= tick)?;
        Some(self.pending.remove(k))
    }

    /// Removes and yields the presses due at or before `tick`, in the order they were decided
    /// (the sum of their values is the tick's `r_h`).
    pub fn take_due(&mut self, tick: u64) -> impl Iterator<Item = Press> + '_ {
        std::iter::from_fn(move || self.next_due(tick))
    }

    /// The fewest ticks between seeing a tick and a press due from it: after
    /// [`Teacher::observe`] of tick `k`, every press due at or before `k + lead` is known.
    pub fn lead(&self) -> u64 {
        (self.delay_ticks.0.round() as u64).max(1)
    }

    /// Whether the teacher is paying attention now.
    pub fn attentive(&self) -> bool {
        self.attentive
    }

    /// Presses lost because too many were waiting at once.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Judgements not made because `H` was sure of the action ([`Ask::Uncertain`]).
    pub fn spared(&self) -> u64 {
        self.spared
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{KeyParams, TeacherParams};

    pub(crate) fn params() -> FeedbackParams {
        FeedbackParams {
            positive: 1.0,
            negative: -0.5,
            ask: Ask::Always,
            scope: crate::Scope::Arm,
            teacher: TeacherParams {
                judge: Judge::Error,
                rate_hz: 2.0,
                delay_min_s: 0.2,
                delay_max_s: 0.8,
                tolerance: 0.1,
                lookback_s: 0.0,
                progress: 0.02,
                wrong_key_prob: 0.0,
                attention_s: 30.0,
                lapse_s: 0.0,
            },
            keys: KeyParams {
                positive: vec!["+".into(), "Up".into()],
                negative: vec!["-".into(), "Down".into()],
                quit: vec!["q".into()],
            },
        }
    }

    /// The arm at `error` rad from a target at 0.
    fn at(tick: u64, error: f64) -> Sight {
        Sight { tick, theta: error, target: 0.0, action: None }
    }

    fn run(p: &FeedbackParams, ticks: u64, error: impl Fn(u64) -> f64) -> Vec<Press> {
        let mut t = Teacher::new(p, 33.0, 0.05, 1);
        let mut out = Vec::new();
        for k in 0..ticks {
            out.extend(t.take_due(k));
            t.observe(&at(k, error(k)));
        }
        out
    }

    #[test]
    fn presses_at_the_rate_with_reaction_delays_in_range() {
        let presses = run(&params(), 33_000, |_| 0.0);
        let rate = presses.len() as f64 / 1000.0;
        assert!((rate - 2.0).abs() < 0.15, "rate {rate}/s");
        for p in &presses {
            let delay = (p.due_tick - p.seen_tick) as f64 / 33.0;
            assert!((0.19..=0.82).contains(&delay), "delay {delay}");
        }
    }

    #[test]
    fn taking_presses_lead_ticks_ahead_gives_each_tick_the_same_presses() {
        let mut p = params();
        p.teacher.rate_hz = 10.0;
        let error = |k: u64| (k % 50) as f64 / 100.0;
        let mut on_time = Teacher::new(&p, 33.0, 0.05, 4);
        let mut ahead = Teacher::new(&p, 33.0, 0.05, 4);
        let lead = ahead.lead();
        assert_eq!(lead, 7, "0.2 s at 33 Hz");
        let mut early: Vec<Vec<Press>> = (0..lead).map(|t| ahead.take_due(t).collect()).collect();
        let mut pressed = 0;
        for k in 0..5_000 {
            let due = on_time.take_due(k).collect::<Vec<_>>();
            pressed += due.len();
            assert_eq!(due, early[k as usize], "tick {k}");
            on_time.observe(&at(k, error(k)));
            ahead.observe(&at(k, error(k)));
            early.push(ahead.take_due(k + lead).collect());
        }
        assert!(pressed > 1000, "{pressed} presses");
    }

    #[test]
    fn judges_the_error_and_sometimes_presses_the_wrong_key() {
        let good = run(&params(), 10_000, |_| 0.05);
        assert!(good.iter().all(|p| p.value == 1.0));
        let bad = run(&params(), 10_000, |_| 0.5);
        assert!(bad.iter().all(|p| p.value == -0.5));
        let mut p = params();
        p.teacher.wrong_key_prob = 0.2;
        let noisy = run(&p, 33_000, |_| 0.05);
        let wrong = noisy.iter().filter(|p| p.value < 0.0).count() as f64 / noisy.len() as f64;
        assert!((wrong - 0.2).abs() < 0.05, "wrong-key share {wrong}");
    }

    #[test]
    fn rewards_progress_toward_the_target_when_asked_to() {
        let mut p = params();
        p.teacher.lookback_s = 0.3;
        // Far off target but closing in by 0.01 rad per tick: 0.1 rad per 0.3 s.
        let closing = run(&p, 10_000, |k| 5.0 - 0.01 * k as f64 % 4.0);
        let good = closing.iter().filter(|p| p.value > 0.0).count() as f64 / closing.len() as f64;
        assert!(good > 0.9, "share of positive presses {good}");
        let leaving = run(&p, 10_000, |k| 1.0 + 0.01 * k as f64 % 4.0);
        assert!(leaving.iter().filter(|p| p.value > 0.0).count() * 10 < leaving.len());
    }

    #[test]
    fn lapses_of_attention_reduce_the_presses() {
        let mut p = params();
        p.teacher.attention_s = 10.0;
        p.teacher.lapse_s = 10.0;
        let rate = run(&p, 66_000, |_| 0.0).len() as f64 / 2000.0;
        assert!((rate - 1.0).abs() < 0.25, "half the time attentive: {rate}/s");
    }

    #[test]
    fn same_seed_same_presses() {
        assert_eq!(
            run(&params(), 5000, |k| (k % 50) as f64 / 100.0),
            run(&params(), 5000, |k| (k % 50) as f64 / 100.0)
        );
    }

    /// Runs a teacher of `judge` over `sights`, every judgement without lapses or wrong keys.
    fn judged(judge: Judge, ask: Ask, sights: impl Iterator<Item = Sight>) -> (Vec<Press>, Teacher) {
        let mut p = params();
        p.teacher.judge = judge;
        p.ask = ask;
        p.teacher.rate_hz = 33.0;
        let mut t = Teacher::new(&p, 33.0, 0.05, 2);
        let mut out = Vec::new();
        for s in sights {
            out.extend(t.take_due(s.tick));
            t.observe(&s);
        }
        out.extend(t.take_due(u64::MAX));
        (out, t)
    }

    #[test]
    fn the_direction_judge_presses_for_motion_toward_the_target() {
        let toward =
            (0..300).map(|k| Sight { tick: k, theta: 0.5 + 0.001 * k as f64, target: 1.0, action: None });
        let (presses, _) = judged(Judge::Direction, Ask::Always, toward);
        assert!(presses.len() > 250 && presses.iter().all(|p| p.value == 1.0), "{}", presses.len());
        // Away from the target, even within the tolerance: bad.
        let away =
            (0..300).map(|k| Sight { tick: k, theta: 1.0 + 0.0001 * k as f64, target: 1.0, action: None });
        let (presses, _) = judged(Judge::Direction, Ask::Always, away);
        assert!(presses.len() > 250 && presses.iter().all(|p| p.value == -0.5));
        // No motion, no judgement: not even off target.
        let still = (0..300).map(|k| Sight { tick: k, theta: 0.5, target: 1.0, action: None });
        assert_eq!(judged(Judge::Direction, Ask::Always, still).0, []);
    }

    #[test]
    fn the_event_judge_presses_at_arriving_leaving_and_overshooting_only() {
        // Approach, arrive (tick 8, 0.1 rad off), hold, leave (tick 40), cross the target out of
        // the band to the other side (ticks 60 and 80), hold far off.
        let theta = |k: u64| match k {
            0..10 => 0.5 + 0.05 * k as f64,
            10..40 => 1.0,
            40..60 => 1.3,
            60..80 => 0.7,
            _ => 1.3,
        };
        let sights = (0..200).map(|k| Sight { tick: k, theta: theta(k), target: 1.0, action: None });
        let (presses, _) = judged(Judge::Events, Ask::Always, sights);
        let seen: Vec<(u64, f64)> = presses.iter().map(|p| (p.seen_tick, p.value)).collect();
        assert_eq!(seen, [(8, 1.0), (40, -0.5), (60, -0.5), (80, -0.5)]);
    }

    #[test]
    fn the_policy_judge_compares_the_action_with_the_policys_mean() {
        // The arm moves by the action 0.02 toward the target; the mean would have moved it by
        // -0.01 (better than the mean: good) or by 0.03 (worse: bad).
        let sights = |mu: f64| {
            (0..300).map(move |k| Sight {
                tick: k,
                theta: 0.5 + 0.02 * k as f64,
                target: 20.0,
                action: (k > 0).then_some(SeenAction { a: 0.02, mu, model_sure: false }),
            })
        };
        let (better, _) = judged(Judge::Policy, Ask::Always, sights(-0.01));
        assert!(better.len() > 250 && better.iter().all(|p| p.value == 1.0));
        let (worse, _) = judged(Judge::Policy, Ask::Always, sights(0.03));
        assert!(worse.len() > 250 && worse.iter().all(|p| p.value == -0.5));
        // A mean beyond the clip moves the arm as the clipped action does: nothing to tell.
        assert_eq!(
            judged(Judge::Policy, Ask::Always, sights(0.2)).0.len(),
            better.len(),
            "0.2 is clipped to 0.05"
        );
        let blind = (0..300).map(|k| Sight { tick: k, theta: 0.5, target: 1.0, action: None });
        assert_eq!(judged(Judge::Policy, Ask::Always, blind).0, [], "without the action, nothing");
    }

    #[test]
    fn asked_only_where_the_model_is_uncertain_the_teacher_spares_the_rest() {
        let sights = |sure: fn(u64) -> bool| {
            (0..1000).map(move |k| Sight {
                tick: k,
                theta: 0.5 + 0.001 * k as f64,
                target: 2.0,
                action: Some(SeenAction { a: 0.001, mu: 0.0, model_sure: sure(k) }),
            })
        };
        let (always, _) = judged(Judge::Direction, Ask::Always, sights(|_| true));
        let (asked, t) = judged(Judge::Direction, Ask::Uncertain, sights(|k| k >= 500));
        assert!(asked.iter().all(|p| p.seen_tick < 500), "no press where H is sure");
        assert!(asked.len() * 2 > always.len() - 20 && asked.len() * 2 < always.len() + 20);
        assert_eq!(t.spared() as usize, always.len() - asked.len(), "every judgement not made is counted");
    }

    #[test]
    fn bad_params_are_refused() {
        let mut p = params();
        p.teacher.delay_max_s = 0.1;
        assert_eq!(p.validate().unwrap_err().key, "teacher.delay_max_s");
        let mut p = params();
        p.negative = 0.5;
        assert_eq!(p.validate().unwrap_err().key, "negative");
    }
}
