//! The paper's claims (Sections 4 and 5) as tests on a study's trials, and what beating the
//! task's floors says beyond them. A claim holds in a block when its difference has the claimed
//! sign at p < [`ALPHA`]; it holds when it does so in every block.

use super::Condition;
use super::floors::Floor;
use acrl_reward::RewardSource;
use serde::Serialize;

/// The significance level of every verdict.
pub const ALPHA: f64 = 0.01;

/// What a claim's test compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Test {
    /// `a`'s last-5k MAE is below `b`'s (Welch's t).
    LowerMae { a: Condition, b: Condition },
    /// `a`'s convergence step is below `step` (one-sample t).
    ConvergesBefore { a: Condition, step: f64 },
}

impl Test {
    /// The conditions the test needs.
    pub fn needs(&self) -> Vec<Condition> {
        match *self {
            Self::LowerMae { a, b } => vec![a, b],
            Self::ConvergesBefore { a, .. } => vec![a],
        }
    }

    /// How the test reads, for tables.
    pub fn describe(&self) -> String {
        match self {
            Self::LowerMae { a, b } => format!("last-5k MAE: {a} − {b} < 0"),
            Self::ConvergesBefore { a, step } => format!("convergence step: {a} − {step:.0} < 0"),
        }
    }
}

/// A claim: an identifier, the paper's words (or ours, for a floor) and its test.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    pub id: &'static str,
    pub text: &'static str,
    pub source: &'static str,
    pub test: Test,
}

const FIXED: Condition = Condition::Reward(RewardSource::Fixed);
const RELATIVE: Condition = Condition::Reward(RewardSource::Relative);
const HUMAN: Condition = Condition::Reward(RewardSource::Human);
const BOTH: Condition = Condition::Reward(RewardSource::FixedPlusHuman);
const STILL: Condition = Condition::Floor(Floor::StillArm);

/// Every claim, in the order of the verdict table.
pub fn all() -> Vec<Claim> {
    let lower = |a, b| Test::LowerMae { a, b };
    let mut claims = vec![
        Claim {
            id: "relative-beats-fixed",
            text: "relative error reward is superior to constant error reward",
            source: "Section 5",
            test: lower(RELATIVE, FIXED),
        },
        Claim {
            id: "human-feedback-helps",
            text: "the MAE for constant reward is greater than when human feedback is included",
            source: "Section 5",
            test: lower(BOTH, FIXED),
        },
        Claim {
            id: "human-alone-poorest-vs-fixed",
            text: "strictly human reward performs the poorest (against fixed)",
            source: "Section 5",
            test: lower(FIXED, HUMAN),
        },
        Claim {
            id: "human-alone-poorest-vs-relative",
            text: "strictly human reward performs the poorest (against relative)",
            source: "Section 5",
            test: lower(RELATIVE, HUMAN),
        },
        Claim {
            id: "human-alone-poorest-vs-fixed+human",
            text: "strictly human reward performs the poorest (against fixed + human)",
            source: "Section 5",
            test: lower(BOTH, HUMAN),
        },
        Claim {
            id: "near-optimal-by-15k",
            text: "near optimal policy after ~15k time steps (fixed + human); read as settled before 20k",
            source: "Figure 2",
            test: Test::ConvergesBefore { a: BOTH, step: 20_000.0 },
        },
    ];
    let learns = [
        ("fixed-learns", "fixed reward learns: beats an arm that never moves", FIXED),
        ("relative-learns", "relative reward learns: beats an arm that never moves", RELATIVE),
        ("human-learns", "human reward alone learns: beats an arm that never moves", HUMAN),
        ("fixed+human-learns", "fixed + human learns: beats an arm that never moves", BOTH),
    ];
    claims.extend(learns.into_iter().map(|(id, text, a)| Claim {
        id,
        text,
        source: "floor (ours)",
        test: lower(a, STILL),
    }));
    claims
}

/// A claim's verdict in one block or over all of them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The claimed sign at p < ALPHA (in every block).
    Holds,
    /// The opposite sign at p < ALPHA (in every block).
    Contradicted,
    /// Neither (in some block).
    NotShown,
}

impl Verdict {
    /// The verdict of a difference `diff` (claimed negative) with p-value `p`.
    pub fn of(diff: f64, p: f64) -> Self {
        match (p < ALPHA, diff < 0.0) {
            (true, true) => Self::Holds,
            (true, false) if diff > 0.0 => Self::Contradicted,
            _ => Self::NotShown,
        }
    }

    /// The verdict over blocks: holds (or is contradicted) only if it is so in every block.
    pub fn over(blocks: &[Self]) -> Self {
        match blocks.first() {
            Some(&v) if blocks.iter().all(|&b| b == v) => v,
            _ => Self::NotShown,
        }
    }

    /// As written in tables.
    pub fn name(self) -> &'static str {
        match self {
            Self::Holds => "holds",
            Self::Contradicted => "contradicted",
            Self::NotShown => "not shown",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_need_the_sign_and_the_level_in_every_block() {
        assert_eq!(Verdict::of(-0.1, 0.001), Verdict::Holds);
        assert_eq!(Verdict::of(-0.1, 0.02), Verdict::NotShown);
        assert_eq!(Verdict::of(0.1, 0.001), Verdict::Contradicted);
        assert_eq!(Verdict::of(0.0, 0.0), Verdict::NotShown);
        let (h, n) = (Verdict::Holds, Verdict::NotShown);
        assert_eq!(Verdict::over(&[h, h, h]), h);
        assert_eq!(Verdict::over(&[h, n, h]), n);
        assert_eq!(Verdict::over(&[]), n);
    }

    #[test]
    fn every_claim_has_a_unique_id() {
        let claims = all();
        for (i, c) in claims.iter().enumerate() {
            assert!(claims[..i].iter().all(|d| d.id != c.id), "{} twice", c.id);
        }
    }
}
