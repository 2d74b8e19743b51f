//! How the cost of a tick grows with the joints: the in-process full step and the lockstep
//! pipeline's steps/s for 1, 2, 4 and 6 joints, measured side by side in one run, each as a
//! ratio to one joint's. Every arm is the paper's joint repeated (its range and target, each
//! joint a third of a period after the one before, on two Myo channels of its own where there
//! are enough), learned as `config/paper.toml` lays several joints out (a critic per joint,
//! the features per joint).

use super::BenchPlan;
use super::pipeline::{PipelineError, run_acrl};
use super::stats::{SampleStats, Samples, human_ns};
use crate::experiment::trial::Trial;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use acrl_shared::config::ConfigError;
use serde::{Deserialize, Serialize};
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The arms measured, by their joint count.
pub const JOINTS: [usize; 4] = [1, 2, 4, 6];

/// Ticks timed together in process.
const BATCH: u64 = 1000;

/// The configuration of an arm of `n` of the paper's joints, as a file to lay over the
/// paper's; `None` for one joint (the paper's own configuration).
fn arm_toml(n: usize) -> Option<String> {
    (n > 1).then(|| {
        let mut t = String::from("# acrl bench: the paper's joint, repeated.\n");
        for j in 0..n {
            t += &format!(
                "\n[[joints]]\nname = \"joint{j}\"\nflexors = [{}]\nextensors = [{}]\n\
                 target = {{ phase_s = {:.1} }}\n",
                j % 4,
                4 + j % 4,
                4.0 * j as f64
            );
        }
        t
    })
}

/// Why the joints part could not measure an arm.
#[derive(Debug, thiserror::Error)]
pub enum JointsError {
    /// An arm's configuration file could not be written.
    #[error("{path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    /// An arm's configuration does not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An arm's lockstep run failed.
    #[error(transparent)]
    Run(#[from] PipelineError),
    /// An arm's run has no throughput in its summary.
    #[error("{dir}: no steps_per_second")]
    NoThroughput { dir: PathBuf },
}

/// One arm's figures.
pub struct ArmCost {
    joints: usize,
    step: Samples,
    lockstep: Samples,
}

/// The figures of every arm.
pub struct JointsCost {
    arms: Vec<ArmCost>,
}

/// Writes each arm's configuration into `out` and measures it.
pub fn run(out: &Path, plan: &BenchPlan) -> Result<JointsCost, JointsError> {
    let (trial_steps, runs, run_steps) = if plan.quick { (10_000, 1, 5_000) } else { (40_000, 3, 20_000) };
    let mut arms = Vec::new();
    for n in JOINTS {
        let file: Option<PathBuf> = match arm_toml(n) {
            None => None,
            Some(text) => {
                let path = out.join(format!("joints-{n}.toml"));
                std::fs::write(&path, text)
                    .map_err(|source| JointsError::Write { path: path.clone(), source })?;
                Some(path)
            }
        };
        let cfg = Config::load(file.as_deref(), &[])?;
        let mut step_ns = Vec::new();
        let mut trial = Trial::new(&cfg, RewardSource::FixedPlusHuman, 1, trial_steps);
        for _ in 0..trial_steps / BATCH {
            let t0 = Instant::now();
            for _ in 0..BATCH {
                black_box(trial.step());
            }
            step_ns.push(t0.elapsed().as_nanos() as f64 / BATCH as f64);
        }
        let mut sps = Vec::new();
        for r in 0..runs {
            let mut args = vec!["--mode".into(), "lockstep".into(), "--steps".into(), run_steps.to_string()];
            if let Some(f) = &file {
                args.extend(["--config".to_string(), f.display().to_string()]);
            }
            let (dir, s) = run_acrl(out, &format!("joints-{n}-{r}"), &args)?;
            let v = s.steps_per_second.ok_or(JointsError::NoThroughput { dir })?;
            sps.push(v);
        }
        eprintln!(
            "  {n} joint(s): step {}, lockstep {:.0} steps/s",
            human_ns(Samples::new(step_ns.clone()).median()),
            Samples::new(sps.clone()).median()
        );
        arms.push(ArmCost { joints: n, step: Samples::new(step_ns), lockstep: Samples::new(sps) });
    }
    Ok(JointsCost { arms })
}

/// One arm in `bench.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmCostReport {
    pub joints: usize,
    /// The in-process full step, ns.
    pub step_ns: SampleStats,
    /// The step's median over one joint's.
    pub step_ratio: f64,
    /// The lockstep pipeline's steps per second.
    pub lockstep_steps_per_second: SampleStats,
    /// One joint's median steps/s over this arm's.
    pub lockstep_cost_ratio: f64,
}

/// The `joints` part of `bench.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointsReport {
    pub arms: Vec<ArmCostReport>,
}

impl JointsCost {
    fn one(&self) -> &ArmCost {
        &self.arms[0]
    }

    /// The table printed.
    pub fn table(&self) -> String {
        let mut t = String::from(
            "Joints (the paper's joint repeated; a critic and features per joint; side by side):\n\
             \x20 joints   full step (median, p90)   x one joint   lockstep steps/s (median)   cost x one joint\n",
        );
        for a in &self.arms {
            t += &format!(
                "  {:>6}   {:>10} {:>10}   {:>11.2}   {:>25.0}   {:>16.2}\n",
                a.joints,
                human_ns(a.step.median()),
                human_ns(a.step.quantile(0.9)),
                a.step.median() / self.one().step.median(),
                a.lockstep.median(),
                self.one().lockstep.median() / a.lockstep.median()
            );
        }
        t
    }

    /// The figures for `bench.json`.
    pub fn report(&self) -> JointsReport {
        JointsReport {
            arms: self
                .arms
                .iter()
                .map(|a| ArmCostReport {
                    joints: a.joints,
                    step_ns: a.step.stats(),
                    step_ratio: a.step.median() / self.one().step.median(),
                    lockstep_steps_per_second: a.lockstep.stats(),
                    lockstep_cost_ratio: self.one().lockstep.median() / a.lockstep.median(),
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_arm_is_a_valid_configuration_of_its_joints() {
        for n in JOINTS {
            let file =
                std::env::temp_dir().join(format!("acrl-bench-joints-{}-{n}.toml", std::process::id()));
            if let Some(text) = arm_toml(n) {
                std::fs::write(&file, text).unwrap();
            }
            let cfg = Config::load((n > 1).then_some(file.as_path()), &[]).unwrap();
            let _ = std::fs::remove_file(&file);
            assert_eq!(cfg.joint_count(), n);
            let joints = cfg.joints();
            assert!(joints.windows(2).all(|w| w[0].target.phase_s < w[1].target.phase_s), "{n}");
        }
    }
}
