//! `acrl study`: the paper's experiment with statistics. Each reward condition runs N trials in
//! each of several independent seed blocks, beside the task's floors; every claim of the paper
//! is tested per block (Welch's t, effect size, 95% interval) and given a verdict; a sweep
//! repeats all of it over configuration values. The feedback design tests the teachers, credit
//! and combinations with `H` of docs/study.md the same way. Runs in one process, in parallel
//! over the cores.

pub mod analysis;
pub mod claims;
pub mod curve;
pub mod design;
pub mod error;
pub mod floors;
pub mod output;
pub mod stats;
pub mod sweep;

use crate::experiment::parallel;
use crate::experiment::progress_bar;
use crate::experiment::trial::{Presses, Trial};
use acrl_arm::{Mae, TrackingError};
use acrl_shared::Config;
use curve::{LearningCurve, convergence_step};
use design::{Design, Variant};
pub use error::StudyError;
use floors::{Floor, run_floor};
use sweep::Point;

/// Seeds between the first trials of two blocks: block b's trial i uses `seed + b * 1000 + i`.
pub const BLOCK_STRIDE: u64 = 1000;

/// The block whose trials set the scale of the matched controls (seeds from `seed + 9000`):
/// none of the blocks a claim is tested on.
pub const CALIBRATION_BLOCK: u64 = 9;

/// What a trial runs: a learner condition, the fixed reward at the size of one's rewards, or
/// one of the floors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Condition {
    Learner(&'static Variant),
    /// The fixed reward at the mean size `|r|` of this condition's rewards, measured on the
    /// calibration block (`reward.fixed_scale`): what the reward's size alone gives.
    Matched(&'static Variant),
    Floor(Floor),
}

impl Condition {
    /// The name in tables, CSV and JSON.
    pub fn name(self) -> String {
        match self {
            Self::Learner(v) => v.name.to_string(),
            Self::Matched(v) => format!("fixed@{}", v.name),
            Self::Floor(f) => f.name().to_string(),
        }
    }

    /// Whether it is one of the floors, not a learner.
    pub fn is_floor(self) -> bool {
        matches!(self, Self::Floor(_))
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct StudyPlan {
    /// The design whose claims are tested.
    pub design: Design,
    /// The learner's conditions, in order; the matched controls the design's claims need and
    /// the floors are run beside them.
    pub conditions: Vec<&'static Variant>,
    /// Trials per condition and block.
    pub trials: u64,
    /// Independent seed blocks.
    pub blocks: u64,
    /// Ticks per trial.
    pub steps: u64,
    /// The first trial's seed.
    pub seed: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Show a progress bar.
    pub progress: bool,
}

impl StudyPlan {
    /// The seed of trial `i` of block `b`.
    pub fn seed_of(&self, block: u64, i: u64) -> u64 {
        self.seed + block * BLOCK_STRIDE + i
    }

    /// Refuses plans whose blocks would share seeds, or that run nothing.
    pub fn validate(&self) -> Result<(), StudyError> {
        if self.trials == 0 || self.blocks == 0 || self.steps == 0 {
            return Err(StudyError::NothingToRun);
        }
        if self.trials > BLOCK_STRIDE {
            return Err(StudyError::TooManyTrials { trials: self.trials });
        }
        if self.blocks > CALIBRATION_BLOCK {
            return Err(StudyError::TooManyBlocks { blocks: self.blocks });
        }
        if self.conditions.is_empty() {
            return Err(StudyError::NoCondition);
        }
        Ok(())
    }

    /// The conditions run at each point: the learner's, the matched controls that a claim of
    /// the design needs beside them, then the floors.
    pub fn all_conditions(&self) -> Vec<Condition> {
        let mut all: Vec<Condition> = self.conditions.iter().map(|&v| Condition::Learner(v)).collect();
        for claim in claims::of(self.design) {
            let needs = claim.test.needs();
            let learners_ran = needs.iter().all(|c| !matches!(c, Condition::Learner(_)) || all.contains(c));
            for c in needs {
                if matches!(c, Condition::Matched(_)) && learners_ran && !all.contains(&c) {
                    all.push(c);
                }
            }
        }
        all.extend(Floor::ALL.into_iter().map(Condition::Floor));
        all
    }

    /// The conditions whose reward size a matched control is calibrated to.
    fn matched(&self) -> Vec<&'static Variant> {
        let matched = self.all_conditions().into_iter().filter_map(|c| match c {
            Condition::Matched(v) => Some(v),
            _ => None,
        });
        matched.collect()
    }
}

/// One trial's measures.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRecord {
    pub condition: Condition,
    pub block: u64,
    pub seed: u64,
    /// The arm's MAEs: of the mean over the joints of `|theta - target|`.
    pub mae: Mae,
    /// Each joint's MAEs, with several joints.
    pub joint_maes: Vec<Mae>,
    /// The MAE of each window of [`curve::WINDOW`] steps.
    pub curve: Vec<f64>,
    /// The step after which the windowed MAE stays within 10% of its final value.
    pub convergence_step: u64,
    /// The presses the learner received (none for a condition whose reward ignores them; not
    /// for a floor).
    pub presses: Option<Presses>,
    /// The mean size `|r|` of the rewards (not for a floor).
    pub reward_size: Option<f64>,
    /// The learner's digest (not for a floor).
    pub learner_digest: Option<String>,
}

/// The scale of a matched control at a point: the ratio of the mean reward sizes of its
/// condition and of the fixed reward over the calibration block's trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    pub of: &'static Variant,
    /// `mean |r|` of the condition's trials and of the fixed reward's.
    pub sizes: [f64; 2],
    /// Their ratio: `reward.fixed_scale` of the control.
    pub scale: f64,
}

/// The trials of one sweep point, in condition, block, seed order.
#[derive(Debug, Clone)]
pub struct PointTrials {
    pub point: Point,
    /// The matched controls' scales.
    pub scales: Vec<Scale>,
    /// The joints' names, with several joints (their MAEs are in [`TrialRecord::joint_maes`]).
    pub joints: Vec<String>,
    pub trials: Vec<TrialRecord>,
}

/// The configuration each learner condition runs with at a point.
fn configure(cfg: &Config, condition: Condition, scales: &[Scale]) -> Result<Config, StudyError> {
    let cfg = match condition {
        Condition::Learner(v) => cfg.with(&v.overrides()),
        Condition::Matched(v) => {
            let scale = scales.iter().find(|s| std::ptr::eq(s.of, v)).map_or(1.0, |s| s.scale);
            cfg.with(&[format!("reward.fixed_scale={scale:?}")])
        }
        Condition::Floor(_) => Ok(cfg.clone()),
    };
    cfg.map_err(|source| StudyError::Condition { condition, source })
}

/// Checks that every condition of `plan` can be configured at every point, before anything
/// runs.
pub fn check(points: &[(Point, Config)], plan: &StudyPlan) -> Result<(), StudyError> {
    for (point, cfg) in points {
        for c in plan.all_conditions() {
            configure(cfg, c, &[])
                .map_err(|e| StudyError::Point { point: point.clone(), source: Box::new(e) })?;
        }
    }
    Ok(())
}

/// Runs every condition of `plan` at each point (with its configuration) and returns the
/// trials: first the calibration block of the matched controls, then the blocks.
pub fn run(points: &[(Point, Config)], plan: &StudyPlan) -> Result<Vec<PointTrials>, StudyError> {
    let scales = calibrate(points, plan)?;
    let conditions = plan.all_conditions();
    let configs: Vec<Vec<Config>> = points
        .iter()
        .zip(&scales)
        .map(|((_, cfg), s)| conditions.iter().map(|&c| configure(cfg, c, s)).collect())
        .collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, usize, u64, u64)> = (0..points.len())
        .flat_map(|p| {
            (0..conditions.len()).flat_map(move |c| {
                (0..plan.blocks).flat_map(move |b| (0..plan.trials).map(move |i| (p, c, b, i)))
            })
        })
        .collect();
    let learner_jobs = jobs.iter().filter(|j| !conditions[j.1].is_floor()).count();
    let bar = progress_bar(learner_jobs as u64 * plan.steps, plan.progress);
    let records = parallel::map(&jobs, plan.jobs, |&(p, c, block, i)| {
        let condition = conditions[c];
        let record = run_one(&configs[p][c], condition, block, plan.seed_of(block, i), plan.steps);
        if !condition.is_floor() {
            bar.inc(plan.steps);
        }
        record
    });
    bar.finish_and_clear();
    let mut out: Vec<PointTrials> = points
        .iter()
        .zip(scales)
        .map(|((point, cfg), scales)| {
            let names = cfg.joints().iter().map(|j| j.name.clone()).collect::<Vec<_>>();
            let joints = if names.len() > 1 { names } else { Vec::new() };
            PointTrials { point: point.clone(), scales, joints, trials: Vec::new() }
        })
        .collect();
    for (job, record) in jobs.iter().zip(records) {
        out[job.0].trials.push(record);
    }
    Ok(out)
}

/// The scales of the matched controls at each point, from the calibration block's trials of
/// their conditions and of the fixed reward.
fn calibrate(points: &[(Point, Config)], plan: &StudyPlan) -> Result<Vec<Vec<Scale>>, StudyError> {
    let matched = plan.matched();
    if matched.is_empty() {
        return Ok(vec![Vec::new(); points.len()]);
    }
    let measured: Vec<Condition> =
        std::iter::once(&design::FIXED).chain(matched.iter().copied()).map(Condition::Learner).collect();
    let configs: Vec<Vec<Config>> = points
        .iter()
        .map(|(_, cfg)| measured.iter().map(|&c| configure(cfg, c, &[])).collect())
        .collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, usize, u64)> = (0..points.len())
        .flat_map(|p| (0..measured.len()).flat_map(move |c| (0..plan.trials).map(move |i| (p, c, i))))
        .collect();
    let bar = progress_bar(jobs.len() as u64 * plan.steps, plan.progress);
    let sizes = parallel::map(&jobs, plan.jobs, |&(p, c, i)| {
        let seed = plan.seed_of(CALIBRATION_BLOCK, i);
        let r = run_one(&configs[p][c], measured[c], CALIBRATION_BLOCK, seed, plan.steps);
        bar.inc(plan.steps);
        r.reward_size.expect("a learner's")
    });
    bar.finish_and_clear();
    let mean = |p: usize, c: usize| {
        let of: Vec<f64> = jobs
            .iter()
            .zip(&sizes)
            .filter(|((jp, jc, _), _)| (*jp, *jc) == (p, c))
            .map(|(_, s)| *s)
            .collect();
        of.iter().sum::<f64>() / of.len() as f64
    };
    Ok((0..points.len())
        .map(|p| {
            let fixed = mean(p, 0);
            let scale = |(c, &of): (usize, &&'static Variant)| {
                let size = mean(p, c + 1);
                Scale { of, sizes: [size, fixed], scale: size / fixed }
            };
            matched.iter().enumerate().map(scale).collect()
        })
        .collect())
}

/// One trial of `condition` with `seed`, under its configuration `cfg`.
fn run_one(cfg: &Config, condition: Condition, block: u64, seed: u64, steps: u64) -> TrialRecord {
    let mut curve = LearningCurve::new(steps);
    let mut tracking = TrackingError::new(steps);
    let joints = cfg.joint_count();
    let mut each_joint = vec![TrackingError::new(steps); if joints > 1 { joints } else { 0 }];
    // The arm's error is the mean of its joints' (one joint: its own, to the bit).
    let mut record = |k, errors: &[f64]| {
        let error = errors.iter().sum::<f64>() / errors.len() as f64;
        curve.record(k, error);
        tracking.record(k, error);
        for (t, &e) in each_joint.iter_mut().zip(errors) {
            t.record(k, e);
        }
    };
    let source = match condition {
        Condition::Learner(v) => v.source,
        Condition::Matched(_) => acrl_reward::RewardSource::Fixed,
        Condition::Floor(floor) => {
            run_floor(cfg, floor, seed, steps, &mut record);
            acrl_reward::RewardSource::Fixed
        }
    };
    let mut learner = (!condition.is_floor()).then(|| Trial::new(cfg, source, seed, steps));
    if let Some(trial) = &mut learner {
        for k in 0..steps {
            let t = trial.step();
            record(k, (t.theta - t.target).abs().rows(0, joints).as_slice());
        }
    }
    let presses = learner.as_ref().map(|t| match condition {
        Condition::Learner(v) if v.source.uses_human() => t.presses(),
        _ => Presses::default(),
    });
    let curve = curve.maes();
    TrialRecord {
        condition,
        block,
        seed,
        mae: tracking.mae(),
        joint_maes: each_joint.iter().map(TrackingError::mae).collect(),
        convergence_step: convergence_step(&curve),
        curve,
        presses,
        reward_size: learner.as_ref().map(Trial::mean_reward_size),
        learner_digest: learner.as_ref().map(|t| t.learner().digest()),
    }
}
