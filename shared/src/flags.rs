//! The typed flags of the command line (`acrl run --mode --rate --steps ...`), each the value
//! of one configuration key, laid over a loaded configuration field by field. They come after
//! the file and the `--set` overrides, so they win over both, without going through TOML text.

use crate::config::{Config, HumanSource, Mode};
use crate::devices::{ArmBackend, EmgBackend};
use acrl_reward::RewardSource;
use std::net::SocketAddr;
use std::path::PathBuf;

/// The flags given, each named by the key it sets; `None` (or `false`): not given, the
/// configuration's own value stands.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Flags {
    /// `run.mode`.
    pub mode: Option<Mode>,
    /// `run.rate_hz`.
    pub rate_hz: Option<f64>,
    /// `run.steps`.
    pub steps: Option<u64>,
    /// `run.seed`.
    pub seed: Option<u64>,
    /// `run.reward`.
    pub reward: Option<RewardSource>,
    /// `run.human`.
    pub human: Option<HumanSource>,
    /// `devices.arm`.
    pub arm: Option<ArmBackend>,
    /// `devices.emg`.
    pub emg: Option<EmgBackend>,
    /// `record.live`.
    pub live: Option<SocketAddr>,
    /// `bridge.enabled = true`.
    pub bridge: bool,
    /// `bridge.zenoh_config`.
    pub zenoh_config: Option<PathBuf>,
}

impl Flags {
    /// The dotted keys of the flags given, for the loader to tell who set a key.
    pub fn keys(&self) -> Vec<&'static str> {
        [
            ("run.mode", self.mode.is_some()),
            ("run.rate_hz", self.rate_hz.is_some()),
            ("run.steps", self.steps.is_some()),
            ("run.seed", self.seed.is_some()),
            ("run.reward", self.reward.is_some()),
            ("run.human", self.human.is_some()),
            ("devices.arm", self.arm.is_some()),
            ("devices.emg", self.emg.is_some()),
            ("record.live", self.live.is_some()),
            ("bridge.enabled", self.bridge),
            ("bridge.zenoh_config", self.zenoh_config.is_some()),
        ]
        .into_iter()
        .filter_map(|(key, given)| given.then_some(key))
        .collect()
    }

    /// Sets the fields of `cfg` that the flags give; the caller validates the result.
    pub fn apply(&self, cfg: &mut Config) {
        fn lay<T: Clone>(field: &mut T, flag: &Option<T>) {
            if let Some(value) = flag {
                *field = value.clone();
            }
        }
        lay(&mut cfg.run.mode, &self.mode);
        lay(&mut cfg.run.rate_hz, &self.rate_hz);
        lay(&mut cfg.run.steps, &self.steps);
        lay(&mut cfg.run.seed, &self.seed);
        lay(&mut cfg.run.reward, &self.reward);
        lay(&mut cfg.run.human, &self.human);
        lay(&mut cfg.devices.arm, &self.arm);
        lay(&mut cfg.devices.emg, &self.emg);
        if self.live.is_some() {
            cfg.record.live = self.live;
        }
        if self.bridge {
            cfg.bridge.enabled = true;
        }
        if self.zenoh_config.is_some() {
            cfg.bridge.zenoh_config.clone_from(&self.zenoh_config);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_flags_given_change_and_name_their_keys() {
        let paper = Config::paper();
        let none = Flags::default();
        assert!(none.keys().is_empty());
        let mut c = paper.clone();
        none.apply(&mut c);
        assert_eq!(c, paper);
        let flags = Flags { rate_hz: Some(100.0), arm: Some(ArmBackend::ThreeLink), bridge: true, ..none };
        assert_eq!(flags.keys(), ["run.rate_hz", "devices.arm", "bridge.enabled"]);
        flags.apply(&mut c);
        assert_eq!((c.run.rate_hz, c.devices.arm, c.bridge.enabled), (100.0, ArmBackend::ThreeLink, true));
        assert_eq!((c.run.steps, &c.learner), (paper.run.steps, &paper.learner));
    }
}
