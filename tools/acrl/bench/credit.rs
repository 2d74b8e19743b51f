//! The learner step of each way of crediting the human's presses (the paper's one joint),
//! side by side with the paper's trace: every option steps the same 40,000 recorded ticks (states, rewards and the
//! teacher's presses of a fixed + human trial), in turns, round after round, so that a ratio
//! compares figures measured in the same minutes of the same machine. The time is the
//! thread's own CPU time, which a machine shared with other work does not lengthen by
//! preempting the thread.

use super::stats::{SampleStats, Samples, human_ns};
use crate::experiment::trial::Trial;
use acrl_features::ActiveFeatures;
use acrl_learner::{CriticReward, HumanCredit};
use acrl_reward::RewardSource;
use acrl_shared::Config;
use acrl_shared::world::{self, StateNormalizer, tile_coder};
use serde::{Deserialize, Serialize};
use std::hint::black_box;

/// The CPU time this thread has used, ns.
fn thread_ns() -> f64 {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    t.tv_sec as f64 * 1e9 + t.tv_nsec as f64
}

/// Ticks timed together.
const BATCH: usize = 1000;

/// The options measured: a name and their overrides. The trace first: the others' ratios are to it.
const OPTIONS: [(&str, &[&str]); 11] = [
    ("trace (the paper's)", &[]),
    ("trace + H", &["learner.model=true"]),
    ("window", &["learner.human_credit=window"]),
    ("window, H's baseline", &["learner.human_credit=window", "learner.window_baseline=model"]),
    ("window, 0.5 s span", &["learner.human_credit=window", "learner.credit_span_s=0.5"]),
    ("shaping", &["learner.human_credit=shaping"]),
    ("advice", &["learner.human_credit=advice"]),
    ("model-shaping", &["learner.human_credit=model-shaping"]),
    ("model-augment", &["learner.human_credit=model-augment"]),
    ("model-bias", &["learner.human_credit=model-bias"]),
    ("model-control", &["learner.human_credit=model-control"]),
];

/// One tick's inputs as the learner takes them.
pub struct Tick {
    x: ActiveFeatures,
    /// The reward with the paper's trace in it, the environment's part, the trace, the raw
    /// presses and how many there were.
    total: f64,
    env: f64,
    trace: f64,
    r_h: f64,
    presses: u32,
}

/// Each option's step (ns, per batch of ticks) and its ratio to the trace's, one ratio a round.
pub struct CreditBench {
    rows: Vec<(&'static str, Samples, Samples)>,
    rounds: usize,
}

/// An option's step in `bench.json`: its name, the step's figures (ns), and the ratio of its
/// mean step to the trace's in the same round (median, 10th and 90th percentile over the
/// rounds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CreditStep {
    pub credit: String,
    pub step_ns: SampleStats,
    pub ratio: SampleStats,
}

/// The ticks of a fixed + human trial with the paper's parameters and `seed`.
pub fn record(cfg: &Config, seed: u64) -> Vec<Tick> {
    let steps = cfg.run.steps;
    let (tiles, norm) = (tile_coder(cfg), StateNormalizer::new(cfg));
    let mut trial = Trial::new(cfg, RewardSource::FixedPlusHuman, seed, steps);
    let decay = cfg.reward.human_decay;
    let fixed = |theta, target| RewardSource::Fixed.reward(&cfg.reward, theta, target, 0.0).env;
    let mut trace = 0.0f64;
    let mut seen = trial.presses();
    (0..steps)
        .map(|_| {
            let t = trial.step();
            let now = trial.presses();
            let presses = (now.positive + now.negative - seen.positive - seen.negative) as u32;
            let positive = (now.positive - seen.positive) as f64;
            let r_h = positive * cfg.feedback.positive + (presses as f64 - positive) * cfg.feedback.negative;
            seen = now;
            trace = decay * trace + r_h;
            // The target stands in for the EMG, which the trial does not report: the step's
            // cost does not depend on which states it sees.
            let (u_theta, u_emg) = norm.normalize(&t.theta, &t.target);
            let env = fixed(t.theta[0], t.target[0]);
            Tick { x: tiles.encode(u_theta[0], u_emg[0]), total: t.reward, env, trace, r_h, presses }
        })
        .collect()
}

/// Steps every option over the same recorded ticks, `rounds` times in turns.
pub fn run(rounds: usize) -> CreditBench {
    let base = Config::paper();
    let ticks = record(&base, 99);
    let configs: Vec<Config> = OPTIONS
        .iter()
        .map(|(_, sets)| base.with(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>()).expect("valid"))
        .collect();
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); OPTIONS.len()];
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); OPTIONS.len()];
    for _ in 0..rounds {
        let mut round = Vec::with_capacity(OPTIONS.len());
        for (cfg, out) in configs.iter().zip(&mut samples) {
            let t_round = thread_ns();
            let credit = cfg.learner.human_credit;
            let mut learner = world::learner(cfg, 99);
            for chunk in ticks.chunks(BATCH) {
                let t0 = thread_ns();
                for t in chunk {
                    // The trace's human part is in its reward; every other credit takes the
                    // environment's reward and the raw presses.
                    let (r, r_h) = match credit {
                        HumanCredit::Trace => credit.split(t.total, t.env, t.trace, t.presses),
                        _ => credit.split(t.env + t.r_h, t.env, t.r_h, t.presses),
                    };
                    black_box(learner.step(&[CriticReward { r: Some(r), r_h }], std::slice::from_ref(&t.x)));
                }
                out.push((thread_ns() - t0) / chunk.len() as f64);
            }
            round.push(thread_ns() - t_round);
            black_box(learner.digest());
        }
        for (r, t) in ratios.iter_mut().zip(&round) {
            r.push(t / round[0]);
        }
    }
    let rows = OPTIONS
        .iter()
        .zip(samples.into_iter().zip(ratios))
        .map(|((n, _), (s, r))| (*n, Samples::new(s), Samples::new(r)))
        .collect();
    CreditBench { rows, rounds }
}

impl CreditBench {
    /// The rows as a table.
    pub fn table(&self) -> String {
        let mut t = format!(
            "Learner step by human credit (the same 40,000 ticks, in turns, {} rounds; the ratio to the trace in the same round):\n",
            self.rounds
        );
        for (name, s, r) in &self.rows {
            t += &format!(
                "  {name:<24} median {:>9}   p10 {:>9}   p90 {:>9}   {:.2}x the trace ({:.2}-{:.2})\n",
                human_ns(s.median()),
                human_ns(s.quantile(0.1)),
                human_ns(s.quantile(0.9)),
                r.median(),
                r.quantile(0.1),
                r.quantile(0.9)
            );
        }
        t
    }

    /// The rows for `bench.json`.
    pub fn report(&self) -> Vec<CreditStep> {
        self.rows
            .iter()
            .map(|(name, s, r)| CreditStep { credit: name.to_string(), step_ns: s.stats(), ratio: r.stats() })
            .collect()
    }
}
