//! Facts of the simulated world that several components need: the time of a tick and the
//! built pure cores of one configuration.

use crate::Config;
use crate::seeds::{Stream, stream_seed};
use acrl_emg::{EmgAcquisition, Intent};
use acrl_features::{Normalizer, TileCoder};
use acrl_feedback::{SeenAction, Teacher};
use acrl_learner::{ActorCritic, HumanCredit};

/// The time, in seconds, at which tick `k` senses.
pub fn tick_time(k: u64, rate_hz: f64) -> f64 {
    k as f64 / rate_hz
}

/// The simulated person's EMG of a configuration, its noise drawn from `seed`'s EMG stream.
pub fn emg_acquisition(cfg: &Config, seed: u64) -> EmgAcquisition {
    EmgAcquisition::new(
        &cfg.emg,
        Intent::of_target(&cfg.target, &cfg.emg),
        cfg.run.rate_hz,
        stream_seed(seed, Stream::Emg),
    )
}

/// The state normalization of Section 4 for a configuration: the joint range for `theta`,
/// `[0, s_max]` for `s_emg`.
#[derive(Debug, Clone, Copy)]
pub struct StateNormalizer {
    theta: Normalizer,
    s_emg: Normalizer,
}

impl StateNormalizer {
    /// From a validated configuration.
    pub fn new(cfg: &Config) -> Self {
        Self {
            theta: Normalizer::new(cfg.arm.theta_min, cfg.arm.theta_max).expect("validated"),
            s_emg: Normalizer::new(0.0, cfg.emg.s_max).expect("validated"),
        }
    }

    /// `(theta, s_emg)` normalized to [0, 1].
    pub fn normalize(&self, theta: f64, s_emg: f64) -> (f64, f64) {
        (self.theta.normalize(theta), self.s_emg.normalize(s_emg))
    }
}

/// The tile coder of a validated configuration.
pub fn tile_coder(cfg: &Config) -> TileCoder {
    TileCoder::new(&cfg.tiles).expect("validated")
}

/// The learner of a validated configuration for one joint, drawing from `seed`'s learner
/// stream; with window credit or `H` its window is the reaction delays in ticks at
/// `run.rate_hz`, and `H` sees the actions as the arm clips them (`arm.max_step`).
pub fn learner(cfg: &Config, seed: u64) -> ActorCritic {
    let tiles = tile_coder(cfg);
    ActorCritic::new(
        &cfg.learner,
        tiles.num_features(),
        tiles.num_active(),
        1,
        stream_seed(seed, Stream::Learner),
    )
    .expect("validated")
    .with_tick_rate(cfg.run.rate_hz)
    .with_action_bound(cfg.arm.max_step)
}

/// The simulated teacher of a configuration, deciding from `seed`'s teacher stream.
pub fn teacher(cfg: &Config, seed: u64) -> Teacher {
    Teacher::new(&cfg.feedback, cfg.run.rate_hz, cfg.arm.max_step, stream_seed(seed, Stream::Teacher))
}

/// The learner's action as the teacher sees it on the next tick: the action `a`, the mean `mu`
/// it was drawn from, and whether `H` is sure of it, by the credit of presses `h_known` its
/// state has had (0 without a model).
pub fn seen_action(cfg: &Config, a: f64, mu: f64, h_known: f64) -> SeenAction {
    SeenAction { a, mu, model_sure: h_known >= cfg.learner.model_known }
}

/// The decay of the human reward trace: the paper's for trace credit; 0 for every other credit,
/// where the learner takes each press itself and the reward's human part is the tick's raw
/// presses.
pub fn human_decay(cfg: &Config) -> f64 {
    match cfg.learner.human_credit {
        HumanCredit::Trace => cfg.reward.human_decay,
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_credit_takes_the_raw_presses_over_the_reaction_delays() {
        let trace = Config::paper();
        assert_eq!(human_decay(&trace), 0.01);
        assert!(learner(&trace, 1).credit_window().is_none());
        let window = Config::load(None, &["learner.human_credit=window".into()]).unwrap();
        assert_eq!(human_decay(&window), 0.0);
        let w = learner(&window, 1);
        let w = w.credit_window().expect("a window");
        // 0.2 s and 0.8 s at 33 Hz.
        assert_eq!((w.min_ticks(), w.max_ticks()), (7, 26));
        assert_eq!(learner(&trace, 1).digest(), learner(&window, 1).digest(), "both start at 0");
    }
}
