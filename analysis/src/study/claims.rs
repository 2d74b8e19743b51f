//! The paper's claims (Sections 4 and 5) as tests on a study's trials, what beating the task's
//! floors and the fixed reward at matched size says beyond them, and the hypotheses of the
//! feedback study (docs/study.md). A claim holds in a block when its difference has the claimed
//! sign at p < [`ALPHA`]; it holds when it does so in every block.

use super::Condition;
use super::design::{self, Design, Variant};
use super::floors::Floor;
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
    /// `a` takes fewer presses per trial than `b` (Welch's t).
    FewerPresses { a: Condition, b: Condition },
}

impl Test {
    /// The conditions the test needs.
    pub fn needs(&self) -> Vec<Condition> {
        match *self {
            Self::LowerMae { a, b } | Self::FewerPresses { a, b } => vec![a, b],
            Self::ConvergesBefore { a, .. } => vec![a],
        }
    }

    /// How the test reads, for tables.
    pub fn describe(&self) -> String {
        match self {
            Self::LowerMae { a, b } => format!("last-5k MAE: {a} − {b} < 0"),
            Self::ConvergesBefore { a, step } => format!("convergence step: {a} − {step:.0} < 0"),
            Self::FewerPresses { a, b } => format!("presses per trial: {a} − {b} < 0"),
        }
    }
}

/// A claim: an identifier, the paper's words (or ours) and its test.
#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    pub id: String,
    pub text: String,
    pub source: &'static str,
    pub test: Test,
}

impl Claim {
    fn new(id: impl Into<String>, text: impl Into<String>, source: &'static str, test: Test) -> Self {
        Self { id: id.into(), text: text.into(), source, test }
    }
}

const fn learner(v: &'static Variant) -> Condition {
    Condition::Learner(v)
}

const FIXED: Condition = learner(&design::FIXED);
const RELATIVE: Condition = learner(&design::RELATIVE);
const HUMAN: Condition = learner(&design::HUMAN);
const BOTH: Condition = learner(&design::FIXED_HUMAN);
const STILL: Condition = Condition::Floor(Floor::StillArm);
const UNLEARNED: Condition = Condition::Floor(Floor::Unlearned);

fn lower(a: Condition, b: Condition) -> Test {
    Test::LowerMae { a, b }
}

/// Every claim of `design`, in the order of its verdict table.
pub fn of(design: Design) -> Vec<Claim> {
    match design {
        Design::Paper => paper(),
        Design::Feedback => feedback(),
    }
}

/// The paper's claims, what beating the floors says beyond them, and the control of the
/// reward's size.
fn paper() -> Vec<Claim> {
    let mut claims = vec![
        Claim::new(
            "relative-beats-fixed",
            "relative error reward is superior to constant error reward",
            "Section 5",
            lower(RELATIVE, FIXED),
        ),
        Claim::new(
            "human-feedback-helps",
            "the MAE for constant reward is greater than when human feedback is included",
            "Section 5",
            lower(BOTH, FIXED),
        ),
        Claim::new(
            "human-alone-poorest-vs-fixed",
            "strictly human reward performs the poorest (against fixed)",
            "Section 5",
            lower(FIXED, HUMAN),
        ),
        Claim::new(
            "human-alone-poorest-vs-relative",
            "strictly human reward performs the poorest (against relative)",
            "Section 5",
            lower(RELATIVE, HUMAN),
        ),
        Claim::new(
            "human-alone-poorest-vs-fixed+human",
            "strictly human reward performs the poorest (against fixed + human)",
            "Section 5",
            lower(BOTH, HUMAN),
        ),
        Claim::new(
            "near-optimal-by-15k",
            "near optimal policy after ~15k time steps (fixed + human); read as settled before 20k",
            "Figure 2",
            Test::ConvergesBefore { a: BOTH, step: 20_000.0 },
        ),
        Claim::new(
            "human-feedback-beyond-size",
            "fixed + human beats the fixed reward at fixed + human's size of reward",
            "control (ours)",
            lower(BOTH, Condition::Matched(&design::FIXED_HUMAN)),
        ),
    ];
    let learns = [
        ("fixed-learns", "fixed reward learns: beats an arm that never moves", FIXED),
        ("relative-learns", "relative reward learns: beats an arm that never moves", RELATIVE),
        ("human-learns", "human reward alone learns: beats an arm that never moves", HUMAN),
        ("fixed+human-learns", "fixed + human learns: beats an arm that never moves", BOTH),
    ];
    claims.extend(
        learns.into_iter().map(|(id, text, a)| Claim::new(id, text, "floor (ours)", lower(a, STILL))),
    );
    claims.push(Claim::new(
        "human-learns-vs-unlearned",
        "human reward alone learns: beats the unlearned policy",
        "floor (ours)",
        lower(HUMAN, UNLEARNED),
    ));
    claims
}

/// The hypotheses of the feedback study, as docs/study.md registers them: each new teacher,
/// credit and combination against the fixed reward, the fixed reward at its teacher's size of
/// reward, and fixed + human with today's teacher and trace (and a credit against the same
/// teacher with the trace); then the secondary ones.
fn feedback() -> Vec<Claim> {
    let mut claims = Vec::new();
    let mut against = |x: &'static Variant, teacher: &'static Variant, what: &str| {
        let c = learner(x);
        let refs: [(&str, Condition, String); 3] = [
            ("fixed", FIXED, format!("{what} beats the fixed reward")),
            (
                "matched",
                Condition::Matched(teacher),
                format!("{what} beats the fixed reward at its size of reward"),
            ),
            ("trace", BOTH, format!("{what} beats fixed + human with today's teacher and trace")),
        ];
        for (r, b, text) in refs {
            claims.push(Claim::new(format!("{}-vs-{r}", x.name), text, "H1-H3 (ours)", lower(c, b)));
        }
        if !std::ptr::eq(x, teacher) {
            let text = format!("{what} beats the same teacher with the paper's trace");
            claims.push(Claim::new(
                format!("{}-vs-{}", x.name, teacher.name),
                text,
                "H2-H3 (ours)",
                lower(c, learner(teacher)),
            ));
        }
    };
    against(&design::FH_DIRECTION, &design::FH_DIRECTION, "the direction teacher");
    against(&design::FH_EVENTS, &design::FH_EVENTS, "the event teacher");
    against(&design::FH_POLICY, &design::FH_POLICY, "the policy (COACH) teacher");
    for (x, what) in [
        (&design::FH_DIRECTION_WINDOW, "window credit (direction teacher)"),
        (&design::FH_DIRECTION_BASELINE, "window credit with H's baseline (direction teacher)"),
        (&design::FH_DIRECTION_SHAPING, "shaping by a state potential (direction teacher)"),
        (&design::FH_DIRECTION_ADVICE, "advice, a state-action potential (direction teacher)"),
        (&design::FH_MODEL_SHAPING, "H by reward shaping (direction teacher)"),
        (&design::FH_MODEL_AUGMENT, "H by Q-augmentation (direction teacher)"),
        (&design::FH_MODEL_BIAS, "H by action biasing (direction teacher)"),
        (&design::FH_MODEL_CONTROL, "H by control sharing (direction teacher)"),
        (
            &design::FH_MODEL_BIAS_ASK,
            "H by action biasing, asked only where H is uncertain (direction teacher)",
        ),
    ] {
        against(x, &design::FH_DIRECTION, what);
    }
    against(
        &design::FH_PROGRESS_WINDOW,
        &design::FH_PROGRESS,
        "window credit of one action (progress teacher)",
    );
    against(
        &design::FH_PROGRESS_SPAN,
        &design::FH_PROGRESS,
        "window credit of the span judged (progress teacher)",
    );
    let span = learner(&design::FH_PROGRESS_SPAN);
    let ask = learner(&design::FH_MODEL_BIAS_ASK);
    let bias = learner(&design::FH_MODEL_BIAS);
    let alone = learner(&design::HUMAN_DIRECTION);
    claims.extend([
        Claim::new(
            "span-beats-one-action",
            "crediting the span judged beats crediting one action (progress teacher, window credit)",
            "H4 (ours)",
            lower(span, learner(&design::FH_PROGRESS_WINDOW)),
        ),
        Claim::new(
            "human-direction-learns",
            "the direction teacher's presses alone learn: beat an arm that never moves",
            "H5 (ours)",
            lower(alone, STILL),
        ),
        Claim::new(
            "human-direction-learns-vs-unlearned",
            "the direction teacher's presses alone beat the unlearned policy",
            "H5 (ours)",
            lower(alone, UNLEARNED),
        ),
        Claim::new(
            "human-direction-beats-human",
            "the direction teacher's presses alone beat today's teacher's alone",
            "H5 (ours)",
            lower(alone, HUMAN),
        ),
        Claim::new(
            "ask-fewer-presses",
            "asking only where H is uncertain takes fewer presses (H by action biasing)",
            "H6 (ours)",
            Test::FewerPresses { a: ask, b: bias },
        ),
        Claim::new(
            "ask-same-accuracy",
            "asking only where H is uncertain does better than asking everywhere (H by action biasing); contradicted if it does worse",
            "H6 (ours)",
            lower(ask, bias),
        ),
    ]);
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
    fn every_claim_has_a_unique_id_and_runs_in_its_design() {
        for design in [Design::Paper, Design::Feedback] {
            let claims = of(design);
            let ran = design.conditions();
            for (i, c) in claims.iter().enumerate() {
                assert!(claims[..i].iter().all(|d| d.id != c.id), "{} twice", c.id);
                for n in c.test.needs() {
                    if let Condition::Learner(v) | Condition::Matched(v) = n {
                        assert!(ran.contains(&v), "{}: {} does not run in {}", c.id, v.name, design.name());
                    }
                }
            }
        }
        assert_eq!(of(Design::Feedback).len(), 3 * 3 + 9 * 4 + 2 * 4 + 6);
    }
}
