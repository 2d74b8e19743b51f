//! A simulated person giving feedback: each tick, if attentive, they may decide to judge the
//! arm (at `rate_hz` on average), press the positive key when it is within `tolerance` of the
//! target or visibly getting closer, and the negative key otherwise (sometimes the wrong one);
//! the press lands a reaction delay later. Attention comes and goes in stretches.

use crate::FeedbackParams;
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

/// The simulated teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Teacher {
    positive: f64,
    negative: f64,
    tolerance: f64,
    progress: f64,
    /// The errors of the last `lookback` ticks, a ring written at `next`.
    recent: Vec<f64>,
    next: usize,
    seen: usize,
    lookback: usize,
    press_prob: f64,
    lapse_prob: f64,
    recover_prob: f64,
    delay_ticks: (f64, f64),
    wrong_key_prob: f64,
    attentive: bool,
    pending: Vec<Press>,
    dropped: u64,
    rng: Xoshiro256PlusPlus,
}

impl Teacher {
    /// A teacher watching a loop that ticks at `control_rate_hz`, deciding from the stream
    /// seeded by `seed`. Starts attentive.
    pub fn new(p: &FeedbackParams, control_rate_hz: f64, seed: u64) -> Self {
        let t = &p.teacher;
        let dt = 1.0 / control_rate_hz;
        Self {
            positive: p.positive,
            negative: p.negative,
            tolerance: t.tolerance,
            progress: t.progress,
            recent: vec![0.0; (t.lookback_s * control_rate_hz).round() as usize],
            next: 0,
            seen: 0,
            lookback: (t.lookback_s * control_rate_hz).round() as usize,
            press_prob: (t.rate_hz * dt).min(1.0),
            lapse_prob: if t.lapse_s > 0.0 { (dt / t.attention_s).min(1.0) } else { 0.0 },
            recover_prob: if t.lapse_s > 0.0 { (dt / t.lapse_s).min(1.0) } else { 1.0 },
            delay_ticks: (t.delay_min_s * control_rate_hz, t.delay_max_s * control_rate_hz),
            wrong_key_prob: t.wrong_key_prob,
            attentive: true,
            pending: Vec::with_capacity(PENDING),
            dropped: 0,
            rng: Xoshiro256PlusPlus::seed_from_u64(seed),
        }
    }

    /// The teacher sees tick `tick` with the arm `error` rad off target, and may decide to
    /// press; a press is due at least one tick later.
    pub fn observe(&mut self, tick: u64, error: f64) {
        let error = error.abs();
        let then = self.remember(error);
        let switch = self.rng.random::<f64>();
        self.attentive = if self.attentive { switch >= self.lapse_prob } else { switch < self.recover_prob };
        let decide = self.rng.random::<f64>();
        if !self.attentive || decide >= self.press_prob {
            return;
        }
        let closer = self.lookback > 0 && then.is_some_and(|e| e - error >= self.progress);
        let mut good = error <= self.tolerance || closer;
        if self.rng.random::<f64>() < self.wrong_key_prob {
            good = !good;
        }
        let (lo, hi) = self.delay_ticks;
        let delay = lo + (hi - lo) * self.rng.random::<f64>();
        let due_tick = tick + (delay.round() as u64).max(1);
        let value = if good { self.positive } else { self.negative };
        if self.pending.len() < PENDING {
            self.pending.push(Press { due_tick, seen_tick: tick, value });
        } else {
            self.dropped += 1;
        }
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{KeyParams, TeacherParams};

    fn params() -> FeedbackParams {
        FeedbackParams {
            positive: 1.0,
            negative: -0.5,
            teacher: TeacherParams {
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

    fn run(p: &FeedbackParams, ticks: u64, error: impl Fn(u64) -> f64) -> Vec<Press> {
        let mut t = Teacher::new(p, 33.0, 1);
        let mut out = Vec::new();
        for k in 0..ticks {
            out.extend(t.take_due(k));
            t.observe(k, error(k));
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
        let mut on_time = Teacher::new(&p, 33.0, 4);
        let mut ahead = Teacher::new(&p, 33.0, 4);
        let lead = ahead.lead();
        assert_eq!(lead, 7, "0.2 s at 33 Hz");
        let mut early: Vec<Vec<Press>> = (0..lead).map(|t| ahead.take_due(t).collect()).collect();
        let mut pressed = 0;
        for k in 0..5_000 {
            let due = on_time.take_due(k).collect::<Vec<_>>();
            pressed += due.len();
            assert_eq!(due, early[k as usize], "tick {k}");
            on_time.observe(k, error(k));
            ahead.observe(k, error(k));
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
