//! Facts of the simulated world that several components need: the time of a tick and the
//! built pure cores of one configuration.

use crate::Config;
use crate::seeds::{Stream, stream_seed};
use acrl_emg::{EmgAcquisition, Intent};
use acrl_features::{Normalizer, TileCoder};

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
