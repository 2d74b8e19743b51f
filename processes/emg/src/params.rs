//! Parameters of the EMG conditioning (Section 3.1) and of the simulated EMG (our model: the
//! paper only says it "was derived from a noisy estimation of the target signal").

use crate::CHANNELS;
use serde::{Deserialize, Serialize};

/// The conditioning of Section 3.1 and the normalization of `s_emg` (Section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmgParams {
    /// EMG sample rate (the Myo's 200 Hz).
    pub sample_rate_hz: f64,
    /// Averaging constant `tau` of `s(t+1) = (1 - tau) s(t) + tau |s_raw(t)|` (paper: 0.05).
    pub tau: f64,
    /// Channels over the forearm flexors.
    pub flexors: Vec<usize>,
    /// Channels over the forearm extensors.
    pub extensors: Vec<usize>,
    /// The largest `s_emg` expected; `[0, s_max]` is normalized to [0, 1].
    pub s_max: f64,
    /// The simulated source.
    pub sim: EmgSimParams,
}

/// The simulated raw EMG: band-limited noise whose amplitude follows the person's intent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmgSimParams {
    /// How far the person's muscle activity lags the demonstrated target, in seconds.
    pub delay_s: f64,
    /// Noise amplitude (standard deviation) on the flexor channels at full reach.
    pub flexor_gain: f64,
    /// Noise amplitude on the extensor channels at full retract.
    pub extensor_gain: f64,
    /// Amplitude on every channel at rest.
    pub rest: f64,
    /// Centre frequency of the EMG band.
    pub center_hz: f64,
    /// Quality factor of the band (lower is wider).
    pub q: f64,
}

/// The channels of one control signal (Section 3.1): its flexor and its extensor channels.
/// With several joints each joint has its own group; one joint has `[emg]`'s.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelGroup {
    /// Channels over the flexors that drive the joint.
    pub flexors: Vec<usize>,
    /// Channels over the extensors.
    pub extensors: Vec<usize>,
}

impl ChannelGroup {
    /// Refuses an empty set, a channel that does not exist and a channel in both sets; the
    /// key at fault is `flexors` or `extensors`.
    pub fn validate(&self) -> Result<(), EmgParamsError> {
        let err = |key, problem: String| Err(EmgParamsError { key, problem });
        for (key, set) in [("flexors", &self.flexors), ("extensors", &self.extensors)] {
            if set.is_empty() {
                return err(key, "at least one channel is needed".into());
            }
            if let Some(c) = set.iter().find(|&&c| c >= CHANNELS) {
                return err(key, format!("channel {c} does not exist (0..{CHANNELS})"));
            }
        }
        if let Some(c) = self.flexors.iter().find(|c| self.extensors.contains(c)) {
            return err("extensors", format!("channel {c} is also a flexor"));
        }
        Ok(())
    }
}

/// A parameter at fault: its key below `emg` and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct EmgParamsError {
    /// The key, e.g. `sim.q`.
    pub key: &'static str,
    /// What is wrong with its value.
    pub problem: String,
}

impl std::fmt::Display for EmgParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for EmgParamsError {}

impl EmgParams {
    /// Checks ranges and the channel assignment.
    pub fn validate(&self) -> Result<(), EmgParamsError> {
        let err = |key, problem: String| Err(EmgParamsError { key, problem });
        let positive = [
            ("sample_rate_hz", self.sample_rate_hz),
            ("s_max", self.s_max),
            ("sim.center_hz", self.sim.center_hz),
            ("sim.q", self.sim.q),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return err(key, format!("{v} must be > 0"));
            }
        }
        let non_negative = [
            ("sim.delay_s", self.sim.delay_s),
            ("sim.flexor_gain", self.sim.flexor_gain),
            ("sim.extensor_gain", self.sim.extensor_gain),
            ("sim.rest", self.sim.rest),
        ];
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return err(key, format!("{v} must be >= 0"));
            }
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return err("tau", format!("{} must be in (0, 1]", self.tau));
        }
        if self.sim.center_hz >= self.sample_rate_hz / 2.0 {
            return err(
                "sim.center_hz",
                format!("{} must be below half the sample rate", self.sim.center_hz),
            );
        }
        self.group().validate()
    }

    /// The one joint's channels: `flexors` and `extensors`.
    pub fn group(&self) -> ChannelGroup {
        ChannelGroup { flexors: self.flexors.clone(), extensors: self.extensors.clone() }
    }
}
