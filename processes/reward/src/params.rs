//! The reward parameters of Section 4.

use serde::{Deserialize, Serialize};

/// Threshold and values of the goal-based rewards, and the decay of the human-reward trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardParams {
    /// `Delta theta_max`: within this distance of the target the joint is on target (paper: 0.1 rad).
    pub threshold: f64,
    /// Reward on target, for the fixed and relative conditions (paper: 1).
    pub on_target: f64,
    /// Fixed reward off target (paper: -0.5).
    pub fixed_off_target: f64,
    /// The fixed reward's scale: both its values are multiplied by it (paper: 1; the study's
    /// control at the scale of fixed + human sets it).
    pub fixed_scale: f64,
    /// Decay of the human trace `r(t+1) = decay * r(t) + r_h` (paper: 0.01).
    pub human_decay: f64,
    /// With several joints, whether each joint learns from its own reward or every joint from
    /// the whole arm's (the mean of the joints' rewards). One joint: the same.
    #[serde(default)]
    pub scope: RewardScope,
}

/// Whose reward a joint's learner takes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RewardScope {
    /// The whole arm's: the mean of the joints' rewards.
    #[default]
    #[serde(rename = "arm")]
    Arm,
    /// Each joint its own (a critic per joint learns it).
    #[serde(rename = "joint")]
    Joint,
}

/// A parameter at fault: its key below `reward` and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardParamsError {
    /// The key.
    pub key: &'static str,
    /// What is wrong with its value.
    pub problem: String,
}

impl std::fmt::Display for RewardParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

impl std::error::Error for RewardParamsError {}

impl RewardParams {
    /// The values of Section 4.
    pub fn paper() -> Self {
        Self {
            threshold: 0.1,
            on_target: 1.0,
            fixed_off_target: -0.5,
            fixed_scale: 1.0,
            human_decay: 0.01,
            scope: RewardScope::Arm,
        }
    }

    /// Refuses a non-positive threshold, non-finite rewards and a decay outside [0, 1).
    pub fn validate(&self) -> Result<(), RewardParamsError> {
        if !(self.threshold.is_finite() && self.threshold > 0.0) {
            return Err(RewardParamsError {
                key: "threshold",
                problem: format!("{} must be > 0", self.threshold),
            });
        }
        for (key, v) in [("on_target", self.on_target), ("fixed_off_target", self.fixed_off_target)] {
            if !v.is_finite() {
                return Err(RewardParamsError { key, problem: format!("{v} must be finite") });
            }
        }
        if !(self.fixed_scale.is_finite() && self.fixed_scale > 0.0) {
            return Err(RewardParamsError {
                key: "fixed_scale",
                problem: format!("{} must be > 0", self.fixed_scale),
            });
        }
        if !(0.0..1.0).contains(&self.human_decay) {
            return Err(RewardParamsError {
                key: "human_decay",
                problem: format!("{} must be in [0, 1)", self.human_decay),
            });
        }
        Ok(())
    }
}
