//! The conditions a study can run, by name: the paper's four reward conditions as configured,
//! and the conditions of the feedback study (docs/study.md, "Human feedback that carries
//! information"), each a reward source with configuration overrides laid over the study's
//! configuration; and the two designs, which say which conditions run by default.

use super::StudyError;
use acrl_reward::RewardSource;

/// A learner condition: a reward source and the `key=value` overrides it runs with.
#[derive(Debug, PartialEq, Eq, Hash)]
pub struct Variant {
    /// The name in tables, CSV and JSON, and for `--conditions`.
    pub name: &'static str,
    pub source: RewardSource,
    /// Laid over the study's configuration (every point's).
    pub set: &'static [&'static str],
    /// What it is, for `--help` and the docs.
    pub about: &'static str,
}

impl Variant {
    /// The overrides as `--set` takes them.
    pub fn overrides(&self) -> Vec<String> {
        self.set.iter().map(|s| s.to_string()).collect()
    }
}

const fn paper(name: &'static str, source: RewardSource, about: &'static str) -> Variant {
    Variant { name, source, set: &[], about }
}

pub static FIXED: Variant = paper("fixed", RewardSource::Fixed, "Section 4's fixed reward");
pub static RELATIVE: Variant = paper("relative", RewardSource::Relative, "Section 4's relative reward");
pub static HUMAN: Variant = paper("human", RewardSource::Human, "the presses alone, as configured");
pub static FIXED_HUMAN: Variant =
    paper("fixed+human", RewardSource::FixedPlusHuman, "the fixed reward and the presses, as configured");

/// A fixed + human condition of the feedback study.
const fn fh(name: &'static str, set: &'static [&'static str], about: &'static str) -> Variant {
    Variant { name, source: RewardSource::FixedPlusHuman, set, about }
}

const DIRECTION: &str = "feedback.teacher.judge=direction";
const PROGRESS: &str = "feedback.teacher.lookback_s=0.5";

pub static FH_DIRECTION: Variant =
    fh("fh-direction", &[DIRECTION], "the direction teacher, the paper's trace");
pub static FH_EVENTS: Variant =
    fh("fh-events", &["feedback.teacher.judge=events"], "the event teacher, the paper's trace");
pub static FH_POLICY: Variant =
    fh("fh-policy", &["feedback.teacher.judge=policy"], "the policy (COACH) teacher, the paper's trace");
pub static FH_PROGRESS: Variant =
    fh("fh-progress", &[PROGRESS], "today's teacher with the 0.5 s progress rule, the paper's trace");
pub static FH_DIRECTION_WINDOW: Variant = fh(
    "fh-direction-window",
    &[DIRECTION, "learner.human_credit=window"],
    "the direction teacher, window credit",
);
pub static FH_DIRECTION_BASELINE: Variant = fh(
    "fh-direction-baseline",
    &[DIRECTION, "learner.human_credit=window", "learner.window_baseline=model"],
    "the direction teacher, window credit less H(s, mu)",
);
pub static FH_DIRECTION_SHAPING: Variant = fh(
    "fh-direction-shaping",
    &[DIRECTION, "learner.human_credit=shaping"],
    "the direction teacher, shaping by a potential of the state",
);
pub static FH_DIRECTION_ADVICE: Variant = fh(
    "fh-direction-advice",
    &[DIRECTION, "learner.human_credit=advice"],
    "the direction teacher, advice: a potential of state and action",
);
pub static FH_PROGRESS_WINDOW: Variant = fh(
    "fh-progress-window",
    &[PROGRESS, "learner.human_credit=window"],
    "the progress teacher, window credit of one action",
);
pub static FH_PROGRESS_SPAN: Variant = fh(
    "fh-progress-span",
    &[PROGRESS, "learner.human_credit=window", "learner.credit_span_s=0.5"],
    "the progress teacher, window credit of the 0.5 s it judges",
);
pub static FH_MODEL_SHAPING: Variant = fh(
    "fh-direction-model-shaping",
    &[DIRECTION, "learner.human_credit=model-shaping"],
    "the direction teacher, H by reward shaping",
);
pub static FH_MODEL_AUGMENT: Variant = fh(
    "fh-direction-model-augment",
    &[DIRECTION, "learner.human_credit=model-augment"],
    "the direction teacher, H by Q-augmentation",
);
pub static FH_MODEL_BIAS: Variant = fh(
    "fh-direction-model-bias",
    &[DIRECTION, "learner.human_credit=model-bias"],
    "the direction teacher, H by action biasing",
);
pub static FH_MODEL_CONTROL: Variant = fh(
    "fh-direction-model-control",
    &[DIRECTION, "learner.human_credit=model-control"],
    "the direction teacher, H by control sharing",
);
pub static FH_MODEL_BIAS_ASK: Variant = fh(
    "fh-direction-model-bias-ask",
    &[DIRECTION, "learner.human_credit=model-bias", "feedback.ask=uncertain"],
    "the direction teacher, H by action biasing, judging only where H is uncertain",
);
pub static HUMAN_DIRECTION: Variant = Variant {
    name: "human-direction",
    source: RewardSource::Human,
    set: &[DIRECTION],
    about: "the direction teacher's presses alone, the paper's trace",
};

/// Every condition, the paper's first.
pub static ALL: [&Variant; 20] = [
    &FIXED,
    &RELATIVE,
    &HUMAN,
    &FIXED_HUMAN,
    &FH_DIRECTION,
    &FH_EVENTS,
    &FH_POLICY,
    &FH_PROGRESS,
    &FH_DIRECTION_WINDOW,
    &FH_DIRECTION_BASELINE,
    &FH_DIRECTION_SHAPING,
    &FH_DIRECTION_ADVICE,
    &FH_PROGRESS_WINDOW,
    &FH_PROGRESS_SPAN,
    &FH_MODEL_SHAPING,
    &FH_MODEL_AUGMENT,
    &FH_MODEL_BIAS,
    &FH_MODEL_CONTROL,
    &FH_MODEL_BIAS_ASK,
    &HUMAN_DIRECTION,
];

/// The condition named `name`.
pub fn variant(name: &str) -> Result<&'static Variant, StudyError> {
    ALL.iter()
        .copied()
        .find(|v| v.name == name)
        .ok_or_else(|| StudyError::UnknownCondition { name: name.to_string() })
}

/// Which conditions a study runs by default, and so which claims it tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Design {
    /// The paper's four conditions and claims, with the floors and the matched-scale control.
    Paper,
    /// The feedback study: teachers with information, credit, H and its combinations.
    Feedback,
}

impl Design {
    /// The learner conditions it runs unless `--conditions` names others.
    pub fn conditions(self) -> Vec<&'static Variant> {
        match self {
            Self::Paper => vec![&FIXED, &RELATIVE, &HUMAN, &FIXED_HUMAN],
            Self::Feedback => vec![
                &FIXED,
                &FIXED_HUMAN,
                &HUMAN,
                &FH_DIRECTION,
                &FH_EVENTS,
                &FH_POLICY,
                &FH_PROGRESS,
                &FH_DIRECTION_WINDOW,
                &FH_DIRECTION_BASELINE,
                &FH_DIRECTION_SHAPING,
                &FH_DIRECTION_ADVICE,
                &FH_PROGRESS_WINDOW,
                &FH_PROGRESS_SPAN,
                &FH_MODEL_SHAPING,
                &FH_MODEL_AUGMENT,
                &FH_MODEL_BIAS,
                &FH_MODEL_CONTROL,
                &FH_MODEL_BIAS_ASK,
                &HUMAN_DIRECTION,
            ],
        }
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Feedback => "feedback",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_shared::Config;

    #[test]
    fn every_condition_has_a_unique_name_and_a_valid_configuration() {
        let cfg = Config::paper();
        for (i, v) in ALL.iter().enumerate() {
            assert!(ALL[..i].iter().all(|w| w.name != v.name), "{} twice", v.name);
            cfg.with(&v.overrides()).unwrap_or_else(|e| panic!("{}: {e}", v.name));
        }
        for design in [Design::Paper, Design::Feedback] {
            for v in design.conditions() {
                assert_eq!(variant(v.name), Ok(v));
            }
        }
        assert!(variant("fixed+humane").unwrap_err().to_string().contains("fh-direction"));
    }
}
