//! From a study's trials to what it reports: per point and condition the summaries of every
//! metric and the learning curve's band, and per claim its test in each block, over all
//! blocks pooled, and its verdict.

use super::claims::{self, Claim, Test, Verdict};
use super::curve::{WINDOW, convergence_step};
use super::stats::{self, Comparison, Summary};
use super::{Condition, PointTrials, StudyPlan, TrialRecord};
use serde::Serialize;

/// The version of `study.json`'s layout.
pub const SCHEMA_VERSION: u32 = 2;

/// `study.json`.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    pub schema_version: u32,
    /// The design whose claims were tested (`paper`, `feedback`).
    pub design: String,
    pub steps: u64,
    pub trials_per_block: u64,
    /// `[first, last]` seed of each block.
    pub blocks: Vec<[u64; 2]>,
    /// The level below which a p-value counts.
    pub alpha: f64,
    /// `[first, last]` seed of the block that calibrates the matched controls.
    pub calibration_block: [u64; 2],
    /// The swept keys, in order (none without a sweep).
    pub sweep_keys: Vec<String>,
    pub points: Vec<PointReport>,
}

/// One sweep point.
#[derive(Debug, Clone, Serialize)]
pub struct PointReport {
    pub label: String,
    /// The swept keys' values at this point, as written.
    pub values: Vec<(String, String)>,
    /// The matched controls' scales, from the calibration block.
    pub matched_scales: Vec<ScaleReport>,
    /// The joints' names, with several joints.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<String>,
    pub conditions: Vec<ConditionReport>,
    pub claims: Vec<ClaimReport>,
}

/// A matched control's scale: the condition it is matched to, the mean reward sizes `|r|` of
/// its and the fixed reward's calibration trials, and their ratio (`reward.fixed_scale`).
#[derive(Debug, Clone, Serialize)]
pub struct ScaleReport {
    pub control: String,
    pub of: String,
    pub reward_size: f64,
    pub fixed_reward_size: f64,
    pub fixed_scale: f64,
}

/// One condition's trials (all blocks) summarized.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionReport {
    pub condition: String,
    /// One of the task's floors, not a learner.
    pub floor: bool,
    pub mae_all: Summary,
    pub mae_last10k: Summary,
    pub mae_last5k: Summary,
    pub convergence_step: Summary,
    /// The convergence step of the mean curve, whose windows are far less noisy than a trial's.
    pub mean_curve_convergence_step: u64,
    /// Presses per trial the learner received (0 where the reward ignores them; none for a
    /// floor).
    pub presses: Option<Summary>,
    pub positive_share: Option<Summary>,
    /// The mean size `|r|` of a trial's rewards (none for a floor).
    pub reward_size: Option<Summary>,
    pub curve: CurveBand,
    /// Each joint's MAEs, in the point's joint order, with several joints.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<JointMaes>,
}

/// One joint's MAEs over a condition's trials.
#[derive(Debug, Clone, Serialize)]
pub struct JointMaes {
    pub joint: String,
    pub mae_all: Summary,
    pub mae_last5k: Summary,
}

/// The learning curve's mean and 95% interval per window.
#[derive(Debug, Clone, Serialize)]
pub struct CurveBand {
    pub window_steps: u64,
    pub mean: Vec<f64>,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
}

/// A claim tested at one point.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimReport {
    pub id: String,
    pub claim: String,
    pub source: String,
    pub test: String,
    /// The test in each block, in block order.
    pub blocks: Vec<BlockTest>,
    /// The test on every block's trials together (for the effect's size; the verdict is per block).
    pub pooled: Comparison,
    pub verdict: Verdict,
}

/// A claim's test in one block.
#[derive(Debug, Clone, Serialize)]
pub struct BlockTest {
    pub block: u64,
    #[serde(flatten)]
    pub test: Comparison,
    pub verdict: Verdict,
}

impl StudyReport {
    /// Analyses the trials of every point.
    pub fn new(plan: &StudyPlan, points: &[PointTrials]) -> Self {
        let blocks =
            (0..plan.blocks).map(|b| [plan.seed_of(b, 0), plan.seed_of(b, plan.trials - 1)]).collect();
        let mut keys: Vec<String> = Vec::new();
        for p in points {
            for (k, _) in &p.point.values {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        let c = super::CALIBRATION_BLOCK;
        Self {
            schema_version: SCHEMA_VERSION,
            design: plan.design.name().to_string(),
            steps: plan.steps,
            trials_per_block: plan.trials,
            blocks,
            alpha: claims::ALPHA,
            calibration_block: [plan.seed_of(c, 0), plan.seed_of(c, plan.trials - 1)],
            sweep_keys: keys,
            points: points.iter().map(|p| PointReport::new(plan, p)).collect(),
        }
    }
}

impl PointReport {
    fn new(plan: &StudyPlan, p: &PointTrials) -> Self {
        let ran = plan.all_conditions();
        let conditions = ran.iter().map(|&c| ConditionReport::new(c, &of(p, c, None), &p.joints)).collect();
        let claims = claims::of(plan.design)
            .into_iter()
            .filter(|c| c.test.needs().iter().all(|n| ran.contains(n)))
            .map(|c| ClaimReport::new(plan, p, &c))
            .collect();
        let matched_scales = p
            .scales
            .iter()
            .map(|s| ScaleReport {
                control: super::Condition::Matched(s.of).name(),
                of: s.of.name.to_string(),
                reward_size: s.sizes[0],
                fixed_reward_size: s.sizes[1],
                fixed_scale: s.scale,
            })
            .collect();
        Self {
            label: p.point.label(),
            values: p.point.values.clone(),
            matched_scales,
            joints: p.joints.clone(),
            conditions,
            claims,
        }
    }

    /// The summary of `condition`, if it ran.
    pub fn condition(&self, name: &str) -> Option<&ConditionReport> {
        self.conditions.iter().find(|c| c.condition == name)
    }

    /// The test of claim `id`, if its conditions ran.
    pub fn claim(&self, id: &str) -> Option<&ClaimReport> {
        self.claims.iter().find(|c| c.id == id)
    }
}

/// The trials of `condition` at a point, of one block or all.
fn of(p: &PointTrials, condition: Condition, block: Option<u64>) -> Vec<&TrialRecord> {
    p.trials.iter().filter(|t| t.condition == condition && block.is_none_or(|b| t.block == b)).collect()
}

fn column(trials: &[&TrialRecord], f: impl Fn(&TrialRecord) -> f64) -> Vec<f64> {
    trials.iter().map(|t| f(t)).collect()
}

impl ConditionReport {
    fn new(condition: Condition, trials: &[&TrialRecord], joints: &[String]) -> Self {
        let presses: Vec<_> = trials.iter().filter_map(|t| t.presses).collect();
        let sizes: Vec<f64> = trials.iter().filter_map(|t| t.reward_size).collect();
        let windows = trials.first().map_or(0, |t| t.curve.len());
        let per_window: Vec<Summary> =
            (0..windows).map(|w| stats::summarize(&column(trials, |t| t.curve[w]))).collect();
        let mean: Vec<f64> = per_window.iter().map(|s| s.mean).collect();
        Self {
            condition: condition.name(),
            floor: condition.is_floor(),
            mae_all: stats::summarize(&column(trials, |t| t.mae.mae_all)),
            mae_last10k: stats::summarize(&column(trials, |t| t.mae.mae_last10k)),
            mae_last5k: stats::summarize(&column(trials, |t| t.mae.mae_last5k)),
            convergence_step: stats::summarize(&column(trials, |t| t.convergence_step as f64)),
            mean_curve_convergence_step: convergence_step(&mean),
            presses: (!presses.is_empty()).then(|| {
                stats::summarize(
                    &presses.iter().map(|p| (p.positive + p.negative) as f64).collect::<Vec<_>>(),
                )
            }),
            positive_share: (!presses.is_empty()).then(|| {
                let share = |p: &crate::experiment::trial::Presses| {
                    p.positive as f64 / (p.positive + p.negative).max(1) as f64
                };
                stats::summarize(&presses.iter().map(share).collect::<Vec<_>>())
            }),
            reward_size: (!sizes.is_empty()).then(|| stats::summarize(&sizes)),
            joints: (joints.iter().enumerate())
                .map(|(j, name)| JointMaes {
                    joint: name.clone(),
                    mae_all: stats::summarize(&column(trials, |t| t.joint_maes[j].mae_all)),
                    mae_last5k: stats::summarize(&column(trials, |t| t.joint_maes[j].mae_last5k)),
                })
                .collect(),
            curve: CurveBand {
                window_steps: WINDOW,
                mean,
                low: per_window.iter().map(|s| s.ci95[0]).collect(),
                high: per_window.iter().map(|s| s.ci95[1]).collect(),
            },
        }
    }
}

impl ClaimReport {
    fn new(plan: &StudyPlan, p: &PointTrials, claim: &Claim) -> Self {
        let test = |block: Option<u64>| match claim.test {
            Test::LowerMae { a, b } => {
                let last5k = |c| column(&of(p, c, block), |t| t.mae.mae_last5k);
                stats::welch(&last5k(a), &last5k(b))
            }
            Test::ConvergesBefore { a, step } => {
                stats::one_sample(&column(&of(p, a, block), |t| t.convergence_step as f64), step)
            }
            Test::FewerPresses { a, b } => {
                let presses = |c| {
                    column(&of(p, c, block), |t| {
                        t.presses.map_or(f64::NAN, |p| (p.positive + p.negative) as f64)
                    })
                };
                stats::welch(&presses(a), &presses(b))
            }
        };
        let blocks: Vec<BlockTest> = (0..plan.blocks)
            .map(|b| {
                let t = test(Some(b));
                BlockTest { block: b, test: t, verdict: Verdict::of(t.diff, t.p) }
            })
            .collect();
        let verdict = Verdict::over(&blocks.iter().map(|b| b.verdict).collect::<Vec<_>>());
        Self {
            id: claim.id.clone(),
            claim: claim.text.clone(),
            source: claim.source.to_string(),
            test: claim.test.describe(),
            blocks,
            pooled: test(None),
            verdict,
        }
    }
}
