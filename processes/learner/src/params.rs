//! The learning parameters of Section 4.

use crate::credit::{HumanCredit, WindowBaseline};
use serde::{Deserialize, Serialize};

/// Step sizes, discount and trace decays of Algorithm 1.
///
/// The step sizes are given as the paper writes them before the division by `m`, the number of
/// active features: the paper's `alpha_v = 0.01/m` is `alpha_v = 0.01` here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerParams {
    /// Critic step size, divided by `m` at use (paper: 0.01).
    pub alpha_v: f64,
    /// Actor mean step size, divided by `m` at use (paper: 0.005).
    pub alpha_mu: f64,
    /// Actor standard-deviation step size, divided by `m` at use (paper: equal to `alpha_mu`).
    pub alpha_sigma: f64,
    /// Discount `gamma` (paper: 0.9).
    pub gamma: f64,
    /// Actor trace decay `lambda_w` (paper: 0.3).
    pub lambda_w: f64,
    /// Critic trace decay `lambda_v` (paper: 0.7).
    pub lambda_v: f64,
    /// Lower bound on `sigma` (paper: 0.01).
    pub sigma_min: f64,
    /// Upper bound on `w_sigma^T x`, so `sigma = exp(..)` stays finite (not in the paper).
    pub log_sigma_max: f64,
    /// Trace entries whose magnitude decays below this are set to 0 (not in the paper; see
    /// [`crate::traces`]); 0 keeps every entry.
    pub trace_threshold: f64,
    /// How the human's presses are credited (paper: the decayed trace in the reward; see
    /// [`crate::credit`]).
    pub human_credit: HumanCredit,
    /// The shortest human reaction delay that window credit assumes, seconds (not in the
    /// paper; human-feedback studies report about 0.2 to 0.8 s).
    pub credit_delay_min_s: f64,
    /// The longest such delay, seconds.
    pub credit_delay_max_s: f64,
    /// The span of motion a press judges, seconds: each press credits the actions of this span
    /// before each tick its reaction delay points at (0: the one action that moved the arm
    /// the person saw).
    pub credit_span_s: f64,
    /// What window credit subtracts from a press before it stands for `delta`.
    pub window_baseline: WindowBaseline,
    /// Learn `H` (the model of the person's presses, [`crate::model`]) beside any credit;
    /// the `model-*` credits and the `model` baseline learn it whatever this says.
    pub model: bool,
    /// The step size of `H`'s normalized regression: the share of its error that one press
    /// corrects at the ticks it is credited to.
    pub alpha_h: f64,
    /// `beta_0`, the weight of `H` in the `model-*` credits at the start (decays).
    pub model_weight: f64,
    /// The time in which that weight halves, seconds.
    pub model_halflife_s: f64,
    /// `H` is sure of a state each of whose features has received at least this much credit
    /// of presses (a press credits 1 in all); elsewhere it is uncertain.
    pub model_known: f64,
    /// With several joints, one critic for the whole arm or one per joint (see
    /// [`crate::arm`]). One joint: the same.
    #[serde(default)]
    pub critic: CriticLayout,
}

/// Whose value a critic learns when the arm has several joints.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CriticLayout {
    /// One critic of the whole arm's state and reward; one actor per joint (Section 3.1: "one
    /// set of actor parameters may be maintained for each action").
    #[serde(rename = "shared")]
    Shared,
    /// A critic per joint, each with its joint's actor: one agent per joint, as Pilarski et
    /// al.'s two-joint experiment (ICRA 2011) runs them.
    #[default]
    #[serde(rename = "per_joint")]
    PerJoint,
}

/// A parameter outside its valid range: the field's name, its value and what it must be.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerParamsError {
    /// The field at fault.
    pub field: &'static str,
    /// Its value, as written.
    pub value: String,
    /// What the value must be.
    pub expected: &'static str,
}

impl std::fmt::Display for LearnerParamsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} = {} must be {}", self.field, self.value, self.expected)
    }
}

impl std::error::Error for LearnerParamsError {}

impl LearnerParams {
    /// The values of Section 4.
    pub fn paper() -> Self {
        Self {
            alpha_v: 0.01,
            alpha_mu: 0.005,
            alpha_sigma: 0.005,
            gamma: 0.9,
            lambda_w: 0.3,
            lambda_v: 0.7,
            sigma_min: 0.01,
            log_sigma_max: 10.0,
            trace_threshold: 1e-8,
            human_credit: HumanCredit::Trace,
            credit_delay_min_s: 0.2,
            credit_delay_max_s: 0.8,
            critic: CriticLayout::PerJoint,
            credit_span_s: 0.0,
            window_baseline: WindowBaseline::None,
            model: false,
            alpha_h: 0.2,
            model_weight: 1.0,
            model_halflife_s: 150.0,
            model_known: 5.0,
        }
    }

    /// Whether the learner keeps `H`, the model of the person's presses.
    pub fn learns_model(&self) -> bool {
        self.model || self.human_credit.uses_model() || self.window_baseline == WindowBaseline::Model
    }

    /// Whether presses are credited over the reaction-delay window: by window credit, or to
    /// `H`.
    pub fn credits_window(&self) -> bool {
        self.human_credit == HumanCredit::Window || self.learns_model()
    }

    /// Refuses step sizes that are not positive, decays or discounts outside [0, 1], reaction
    /// delays that are not a finite range from 0 up, and options that do not go together.
    pub fn validate(&self) -> Result<(), LearnerParamsError> {
        let positive = [
            ("alpha_v", self.alpha_v),
            ("alpha_mu", self.alpha_mu),
            ("alpha_sigma", self.alpha_sigma),
            ("sigma_min", self.sigma_min),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(LearnerParamsError { field, value: value.to_string(), expected: "> 0" });
            }
        }
        let unit = [("gamma", self.gamma), ("lambda_w", self.lambda_w), ("lambda_v", self.lambda_v)];
        for (field, value) in unit {
            if !(0.0..=1.0).contains(&value) {
                return Err(LearnerParamsError { field, value: value.to_string(), expected: "in [0, 1]" });
            }
        }
        if !(self.log_sigma_max.is_finite() && self.log_sigma_max.exp() > self.sigma_min) {
            return Err(LearnerParamsError {
                field: "log_sigma_max",
                value: self.log_sigma_max.to_string(),
                expected: "finite, with exp(log_sigma_max) > sigma_min",
            });
        }
        if !self.log_sigma_max.exp().is_finite() || self.log_sigma_max > 300.0 {
            return Err(LearnerParamsError {
                field: "log_sigma_max",
                value: self.log_sigma_max.to_string(),
                expected: "<= 300 so that sigma^2 stays finite",
            });
        }
        if !(self.trace_threshold.is_finite() && self.trace_threshold >= 0.0) {
            return Err(LearnerParamsError {
                field: "trace_threshold",
                value: self.trace_threshold.to_string(),
                expected: ">= 0",
            });
        }
        let (min, max) = (self.credit_delay_min_s, self.credit_delay_max_s);
        if !(min.is_finite() && min >= 0.0) {
            return Err(LearnerParamsError {
                field: "credit_delay_min_s",
                value: min.to_string(),
                expected: "finite and >= 0",
            });
        }
        if !(max.is_finite() && max > min) {
            return Err(LearnerParamsError {
                field: "credit_delay_max_s",
                value: max.to_string(),
                expected: "finite and > credit_delay_min_s",
            });
        }
        let span = self.credit_span_s;
        if !(span.is_finite() && span >= 0.0) {
            return Err(LearnerParamsError {
                field: "credit_span_s",
                value: span.to_string(),
                expected: ">= 0",
            });
        }
        if span > 0.0 && !self.credits_window() {
            return Err(LearnerParamsError {
                field: "credit_span_s",
                value: span.to_string(),
                expected: "0 unless presses are credited over the window (human_credit \"window\" or \"model-*\", or model = true)",
            });
        }
        if self.window_baseline == WindowBaseline::Model && self.human_credit != HumanCredit::Window {
            return Err(LearnerParamsError {
                field: "window_baseline",
                value: self.window_baseline.name().to_string(),
                expected: "\"none\" unless human_credit = \"window\" (the baseline is window credit's)",
            });
        }
        for (field, value) in [("alpha_h", self.alpha_h), ("model_halflife_s", self.model_halflife_s)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LearnerParamsError { field, value: value.to_string(), expected: "> 0" });
            }
        }
        if !(0.0..=1.0).contains(&self.model_weight) {
            return Err(LearnerParamsError {
                field: "model_weight",
                value: self.model_weight.to_string(),
                expected: "in [0, 1]",
            });
        }
        if !(self.model_known.is_finite() && self.model_known >= 0.0) {
            return Err(LearnerParamsError {
                field: "model_known",
                value: self.model_known.to_string(),
                expected: ">= 0",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_values_are_valid() {
        assert_eq!(LearnerParams::paper().validate(), Ok(()));
    }

    #[test]
    fn refuses_bad_values_naming_the_field() {
        let bad = LearnerParams { alpha_mu: 0.0, ..LearnerParams::paper() };
        assert_eq!(bad.validate().unwrap_err().field, "alpha_mu");
        let bad = LearnerParams { alpha_v: -1.0, ..LearnerParams::paper() };
        assert_eq!(bad.validate().unwrap_err().field, "alpha_v");
        let bad = LearnerParams { gamma: 1.5, ..LearnerParams::paper() };
        assert_eq!(bad.validate().unwrap_err().field, "gamma");
        let bad = LearnerParams { log_sigma_max: 1000.0, ..LearnerParams::paper() };
        assert_eq!(bad.validate().unwrap_err().field, "log_sigma_max");
    }

    #[test]
    fn refuses_reaction_delays_that_are_no_range_naming_the_field_and_value() {
        let delays = |min, max| LearnerParams {
            human_credit: HumanCredit::Window,
            credit_delay_min_s: min,
            credit_delay_max_s: max,
            ..LearnerParams::paper()
        };
        assert_eq!(delays(0.0, 0.1).validate(), Ok(()));
        for (min, max, field, value) in [
            (-0.1, 0.8, "credit_delay_min_s", "-0.1"),
            (f64::NAN, 0.8, "credit_delay_min_s", "NaN"),
            (0.5, 0.5, "credit_delay_max_s", "0.5"),
            (0.5, 0.2, "credit_delay_max_s", "0.2"),
            (0.2, f64::INFINITY, "credit_delay_max_s", "inf"),
        ] {
            let e = delays(min, max).validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().starts_with(&format!("{field} = {value} must be")), "{e}");
        }
    }
}
