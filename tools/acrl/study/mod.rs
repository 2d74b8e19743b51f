//! `acrl study`: the paper's experiment with statistics. Each reward condition runs N trials in
//! each of several independent seed blocks, beside the task's floors; every claim of the paper
//! is tested per block (Welch's t, effect size, 95% interval) and given a verdict; a sweep
//! repeats all of it over configuration values. Runs in one process, in parallel over the cores.

pub mod analysis;
pub mod claims;
pub mod curve;
pub mod floors;
pub mod output;
pub mod stats;
pub mod sweep;

use crate::experiment::parallel;
use crate::experiment::progress_bar;
use crate::experiment::trial::{Presses, Trial};
use acrl_arm::{Mae, TrackingError};
use acrl_reward::RewardSource;
use acrl_shared::Config;
use curve::{LearningCurve, convergence_step};
use floors::{Floor, run_floor};
use sweep::Point;

/// Seeds between the first trials of two blocks: block b's trial i uses `seed + b * 1000 + i`.
pub const BLOCK_STRIDE: u64 = 1000;

/// What a trial runs: a reward condition of the learner, or one of the floors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Condition {
    Reward(RewardSource),
    Floor(Floor),
}

impl Condition {
    /// The name in tables, CSV and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reward(s) => s.name(),
            Self::Floor(f) => f.name(),
        }
    }
}

impl std::fmt::Display for Condition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct StudyPlan {
    /// The learner's conditions, in order; the floors are always run beside them.
    pub conditions: Vec<RewardSource>,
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
    pub fn validate(&self) -> Result<(), String> {
        if self.trials == 0 || self.blocks == 0 || self.steps == 0 {
            return Err("--trials, --blocks and --steps must each be at least 1".into());
        }
        if self.trials > BLOCK_STRIDE {
            return Err(format!(
                "--trials {} is more than {BLOCK_STRIDE}: blocks would share seeds",
                self.trials
            ));
        }
        if self.conditions.is_empty() {
            return Err("--conditions names no condition".into());
        }
        Ok(())
    }

    /// The conditions run at each point: the learner's, then the floors.
    pub fn all_conditions(&self) -> Vec<Condition> {
        let floors = Floor::ALL.into_iter().map(Condition::Floor);
        self.conditions.iter().map(|&s| Condition::Reward(s)).chain(floors).collect()
    }
}

/// One trial's measures.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRecord {
    pub condition: Condition,
    pub block: u64,
    pub seed: u64,
    pub mae: Mae,
    /// The MAE of each window of [`curve::WINDOW`] steps.
    pub curve: Vec<f64>,
    /// The step after which the windowed MAE stays within 10% of its final value.
    pub convergence_step: u64,
    /// The presses delivered, for a condition that uses them.
    pub presses: Option<Presses>,
    /// The learner's digest (not for a floor).
    pub learner_digest: Option<String>,
}

/// The trials of one sweep point, in condition, block, seed order.
#[derive(Debug, Clone)]
pub struct PointTrials {
    pub point: Point,
    pub trials: Vec<TrialRecord>,
}

/// Runs every condition of `plan` at each point (with its configuration) and returns the trials.
pub fn run(points: &[(Point, Config)], plan: &StudyPlan) -> Vec<PointTrials> {
    let conditions = plan.all_conditions();
    let jobs: Vec<(usize, Condition, u64, u64)> = (0..points.len())
        .flat_map(|p| {
            conditions.iter().flat_map(move |&c| {
                (0..plan.blocks).flat_map(move |b| (0..plan.trials).map(move |i| (p, c, b, i)))
            })
        })
        .collect();
    let learner_jobs = jobs.iter().filter(|j| matches!(j.1, Condition::Reward(_))).count();
    let bar = progress_bar(learner_jobs as u64 * plan.steps, plan.progress);
    let records = parallel::map(&jobs, plan.jobs, |&(p, condition, block, i)| {
        let cfg = &points[p].1;
        let record = run_one(cfg, condition, block, plan.seed_of(block, i), plan.steps);
        if matches!(condition, Condition::Reward(_)) {
            bar.inc(plan.steps);
        }
        record
    });
    bar.finish_and_clear();
    let mut out: Vec<PointTrials> =
        points.iter().map(|(point, _)| PointTrials { point: point.clone(), trials: Vec::new() }).collect();
    for (job, record) in jobs.iter().zip(records) {
        out[job.0].trials.push(record);
    }
    out
}

/// One trial of `condition` with `seed`.
fn run_one(cfg: &Config, condition: Condition, block: u64, seed: u64, steps: u64) -> TrialRecord {
    let mut curve = LearningCurve::new(steps);
    let mut tracking = TrackingError::new(steps);
    let mut record = |k, error| {
        curve.record(k, error);
        tracking.record(k, error);
    };
    let (presses, learner_digest) = match condition {
        Condition::Reward(source) => {
            let mut trial = Trial::new(cfg, source, seed, steps);
            for k in 0..steps {
                let t = trial.step();
                record(k, t.arm_error());
            }
            (source.uses_human().then(|| trial.presses()), Some(trial.learner().digest()))
        }
        Condition::Floor(floor) => {
            run_floor(cfg, floor, seed, steps, record);
            (None, None)
        }
    };
    let curve = curve.maes();
    TrialRecord {
        condition,
        block,
        seed,
        mae: tracking.mae(),
        convergence_step: convergence_step(&curve),
        curve,
        presses,
        learner_digest,
    }
}
