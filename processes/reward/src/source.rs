//! The four reward conditions of Section 4.

use crate::RewardParams;
use serde::{Deserialize, Serialize};

/// Which reward the learner receives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RewardSource {
    /// 1) `r_fixed`: `on_target` within the threshold, else `fixed_off_target`, each times
    ///    `fixed_scale`.
    #[serde(rename = "fixed")]
    Fixed,
    /// 2) `r_relative`: `on_target` within the threshold, else `-|theta - theta_t|`.
    #[serde(rename = "relative")]
    Relative,
    /// 3) strictly human-delivered reward.
    #[serde(rename = "human")]
    Human,
    /// 4) `r_total = r_fixed + r_h`.
    #[serde(rename = "fixed+human")]
    FixedPlusHuman,
}

/// A reward-source name that is not one of the four.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownSource(pub String);

impl std::fmt::Display for UnknownSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "unknown reward source '{}' (expected one of: fixed, relative, human, fixed+human)", self.0)
    }
}

impl std::error::Error for UnknownSource {}

impl std::str::FromStr for RewardSource {
    type Err = UnknownSource;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL.into_iter().find(|r| r.name() == s).ok_or_else(|| UnknownSource(s.to_string()))
    }
}

impl std::fmt::Display for RewardSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A tick's reward and what it is made of.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardParts {
    /// What the learner receives.
    pub total: f64,
    /// The environment's part (0 for the human condition).
    pub env: f64,
    /// The human part (0 for the fixed and relative conditions).
    pub human: f64,
}

impl RewardParts {
    /// The whole arm's reward: the mean of the joints' (one joint's own, to the bit).
    pub fn mean_of(joints: &[RewardParts]) -> RewardParts {
        if let [one] = joints {
            return *one;
        }
        let n = joints.len().max(1) as f64;
        let mean = |f: fn(&RewardParts) -> f64| {
            let mut values = joints.iter().map(f);
            let first = values.next().unwrap_or(0.0);
            values.fold(first, |s, v| s + v) / n
        };
        RewardParts { total: mean(|r| r.total), env: mean(|r| r.env), human: mean(|r| r.human) }
    }
}

impl RewardSource {
    /// The four conditions, in the paper's order.
    pub const ALL: [Self; 4] = [Self::Fixed, Self::Relative, Self::Human, Self::FixedPlusHuman];

    /// The name used in configuration, on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fixed => "fixed",
            Self::Relative => "relative",
            Self::Human => "human",
            Self::FixedPlusHuman => "fixed+human",
        }
    }

    /// A small stable number for messages and recordings.
    pub fn code(self) -> u8 {
        match self {
            Self::Fixed => 0,
            Self::Relative => 1,
            Self::Human => 2,
            Self::FixedPlusHuman => 3,
        }
    }

    /// The inverse of [`RewardSource::code`].
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.code() == code)
    }

    /// Whether this condition uses human feedback.
    pub fn uses_human(self) -> bool {
        matches!(self, Self::Human | Self::FixedPlusHuman)
    }

    /// The reward for the joint at `theta` with the target at `target`, given the human reward
    /// `human` of the tick (the [`crate::HumanTrace`] value).
    pub fn reward(self, p: &RewardParams, theta: f64, target: f64, human: f64) -> RewardParts {
        let error = (theta - target).abs();
        let on_target = error <= p.threshold;
        let fixed = if on_target { p.on_target } else { p.fixed_off_target } * p.fixed_scale;
        let (env, human) = match self {
            Self::Fixed => (fixed, 0.0),
            Self::Relative => (if on_target { p.on_target } else { -error }, 0.0),
            Self::Human => (0.0, human),
            Self::FixedPlusHuman => (fixed, human),
        };
        RewardParts { total: env + human, env, human }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_four_conditions_as_in_section_4() {
        let p = RewardParams::paper();
        let r = |s: RewardSource, theta, h| s.reward(&p, theta, 1.0, h).total;
        assert_eq!(r(RewardSource::Fixed, 1.05, 0.0), 1.0);
        assert_eq!(r(RewardSource::Fixed, 1.3, 0.0), -0.5);
        assert_eq!(r(RewardSource::Relative, 0.95, 0.0), 1.0);
        assert!((r(RewardSource::Relative, 1.3, 0.0) + 0.3).abs() < 1e-12);
        assert_eq!(r(RewardSource::Human, 1.3, 0.7), 0.7);
        assert_eq!(r(RewardSource::Human, 1.0, 0.0), 0.0, "no press, no reward");
        assert_eq!(r(RewardSource::FixedPlusHuman, 1.3, 1.0), 0.5);
        assert_eq!(r(RewardSource::FixedPlusHuman, 1.0, -0.5), 0.5);
        assert_eq!(r(RewardSource::Fixed, 1.3, 5.0), -0.5, "fixed ignores presses");
        let scaled = RewardParams { fixed_scale: 1.25, ..RewardParams::paper() };
        assert_eq!(RewardSource::Fixed.reward(&scaled, 1.05, 1.0, 0.0).total, 1.25);
        assert_eq!(RewardSource::FixedPlusHuman.reward(&scaled, 1.3, 1.0, 1.0).total, 1.0 - 0.625);
        let relative = |p: &RewardParams| RewardSource::Relative.reward(p, 1.3, 1.0, 0.0).total;
        assert_eq!(relative(&scaled), relative(&p), "the fixed reward only");
    }

    #[test]
    fn the_arm_reward_is_the_mean_and_one_joint_its_own() {
        let p = RewardParams::paper();
        let one = RewardSource::FixedPlusHuman.reward(&p, 1.3, 1.0, 0.7);
        assert_eq!(RewardParts::mean_of(&[one]), one);
        let other = RewardSource::FixedPlusHuman.reward(&p, 1.0, 1.0, 0.0);
        let arm = RewardParts::mean_of(&[one, other]);
        assert_eq!((arm.total, arm.env, arm.human), ((0.2 + 1.0) / 2.0, 0.25, 0.35));
    }

    #[test]
    fn names_and_codes_round_trip() {
        for s in RewardSource::ALL {
            assert_eq!(s.name().parse::<RewardSource>(), Ok(s));
            assert_eq!(RewardSource::from_code(s.code()), Some(s));
        }
        assert!("fixed+relative".parse::<RewardSource>().is_err());
    }

    #[test]
    fn bad_params_are_refused() {
        let p = RewardParams { threshold: 0.0, ..RewardParams::paper() };
        assert_eq!(p.validate().unwrap_err().key, "threshold");
        let p = RewardParams { human_decay: 1.0, ..RewardParams::paper() };
        assert_eq!(p.validate().unwrap_err().key, "human_decay");
    }
}
