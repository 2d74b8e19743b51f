//! Facts of the simulated world that several components need: the time of a tick, the
//! simulated person's intent at each EMG sample, and the built pure cores of one configuration.

use crate::Config;
use acrl_arm::{Trajectory, TrajectoryParams};
use acrl_features::{Normalizer, TileCoder};

/// The time, in seconds, at which tick `k` senses.
pub fn tick_time(k: u64, rate_hz: f64) -> f64 {
    k as f64 / rate_hz
}

/// The simulated person's intent, sample by sample: how far into the reach they are when EMG
/// sample `n` is taken (at `n / rate_hz` seconds), following the demonstration `delay_s` late.
#[derive(Debug, Clone)]
pub struct Intent {
    traj: Trajectory,
    rate_hz: f64,
    delay_s: f64,
}

impl Intent {
    /// The intent behind samples taken at `rate_hz` by a person `delay_s` behind `target`.
    pub fn new(target: &TrajectoryParams, rate_hz: f64, delay_s: f64) -> Self {
        Self { traj: Trajectory::new(target), rate_hz, delay_s }
    }

    /// The intent behind the EMG of a configuration.
    pub fn of(cfg: &Config) -> Self {
        Self::new(&cfg.target, cfg.emg.sample_rate_hz, cfg.emg.sim.delay_s)
    }

    /// The reach (0 retracted, 1 reached) when sample `n` is taken.
    #[inline]
    pub fn reach(&self, n: u64) -> f64 {
        // A sample index is far below 2^63, and signed integers convert in one instruction on
        // baseline x86-64 (unsigned ones take five): the same time to the bit.
        self.traj.reach(n as i64 as f64 / self.rate_hz - self.delay_s)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_intent_of_sample_n_is_the_demonstration_delay_late() {
        let cfg = Config::paper();
        let (intent, traj) = (Intent::of(&cfg), Trajectory::new(&cfg.target));
        let (rate, delay) = (cfg.emg.sample_rate_hz, cfg.emg.sim.delay_s);
        for n in (0..10_000).chain([u64::from(u32::MAX), 1 << 53]) {
            assert_eq!(intent.reach(n), traj.reach(n as f64 / rate - delay), "sample {n}");
        }
        assert_eq!(intent.reach(0), 0.0, "retracted before the demonstration starts");
    }
}
