//! `acrl experiment`: the paper's experiment (Section 4, Figures 2 and 3) in one process: each
//! reward condition for N trials, in parallel over the cores, with the results written as
//! `results.json`, `figure2.png` and `figure3.png`.

pub mod error;
pub mod parallel;
pub mod results;
pub mod trial;

use crate::plots;
use acrl_reward::RewardSource;
use acrl_shared::Config;
pub use error::ExperimentError;
use indicatif::{ProgressBar, ProgressStyle};
use results::{ConditionResults, Results, TrialResult};
use std::path::Path;
use std::sync::Mutex;
use trial::{TickRecord, run_trial};

/// What to run.
pub struct ExperimentPlan {
    /// The conditions, in order.
    pub conditions: Vec<RewardSource>,
    /// Trials per condition; trial i uses seed `seed + i`.
    pub trials: u64,
    /// Ticks per trial.
    pub steps: u64,
    /// The first trial's seed.
    pub seed: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Show a progress bar.
    pub progress: bool,
}

/// Runs the plan and returns the results, with the ticks of the figure-2 trial (the first
/// fixed + human trial, or the first trial of the first condition).
pub fn run(cfg: &Config, plan: &ExperimentPlan) -> (Results, Vec<TickRecord>) {
    let jobs: Vec<(usize, RewardSource, u64)> = plan
        .conditions
        .iter()
        .enumerate()
        .flat_map(|(c, &s)| (0..plan.trials).map(move |i| (c, s, i)))
        .collect();
    let figure_condition =
        plan.conditions.iter().position(|&s| s == RewardSource::FixedPlusHuman).unwrap_or(0);
    let bar = progress_bar(jobs.len() as u64 * plan.steps, plan.progress);
    let figure: Mutex<Vec<TickRecord>> = Mutex::new(Vec::new());
    let outcomes = parallel::map(&jobs, plan.jobs, |&(c, source, i)| {
        let seed = plan.seed + i;
        let keep = c == figure_condition && i == 0;
        let mut ticks = Vec::with_capacity(if keep { plan.steps as usize } else { 0 });
        let outcome = run_trial(cfg, source, seed, plan.steps, |k, t| {
            if keep {
                ticks.push(*t);
            }
            if (k + 1) % 1000 == 0 {
                bar.inc(1000);
            }
        });
        bar.inc(plan.steps % 1000);
        if keep {
            *figure.lock().expect("no panics while held") = ticks;
        }
        TrialResult {
            seed,
            mae_all: outcome.mae.mae_all,
            mae_last10k: outcome.mae.mae_last10k,
            mae_last5k: outcome.mae.mae_last5k,
            learner_digest: outcome.learner_digest,
        }
    });
    bar.finish_and_clear();
    let mut results = Results::new(plan.steps);
    for (c, &source) in plan.conditions.iter().enumerate() {
        let trials: Vec<TrialResult> =
            jobs.iter().zip(&outcomes).filter(|((jc, _, _), _)| *jc == c).map(|(_, o)| o.clone()).collect();
        results.insert(source, ConditionResults::from_trials(trials));
    }
    (results, figure.into_inner().expect("no panics while held"))
}

/// A bar over `steps` simulated steps, hidden unless `show`.
pub fn progress_bar(steps: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(steps);
    let template = "{bar:40} {percent:>3}% {human_pos}/{human_len} steps  {per_sec}  eta {eta}";
    bar.set_style(ProgressStyle::with_template(template).expect("a valid template"));
    bar
}

/// Writes `results.json`, `figure3.png` and `figure2.png` into `out`.
pub fn write(
    out: &Path,
    results: &Results,
    figure2: &[TickRecord],
    cfg: &Config,
) -> Result<Vec<std::path::PathBuf>, ExperimentError> {
    let io = |path: &Path, what| {
        let path = path.to_path_buf();
        move |source| ExperimentError::Io { path, what, source }
    };
    std::fs::create_dir_all(out).map_err(io(out, "cannot create"))?;
    let json = out.join("results.json");
    std::fs::write(&json, results.to_json()).map_err(io(&json, "cannot write"))?;
    let fig3 = out.join("figure3.png");
    let title = format!("Mean absolute angle error ({} steps per trial)", results.steps);
    let bars: Vec<plots::Bars> = results
        .conditions()
        .iter()
        .map(|(source, r)| {
            let mean = [r.mean.mae_all, r.mean.mae_last10k, r.mean.mae_last5k];
            let sd = [r.sd.mae_all, r.sd.mae_last10k, r.sd.mae_last5k];
            plots::Bars {
                label: format!("{} (n = {})", source.name(), r.trials.len()),
                mean,
                low: std::array::from_fn(|w| mean[w] - sd[w]),
                high: std::array::from_fn(|w| mean[w] + sd[w]),
            }
        })
        .collect();
    plots::figure3(&fig3, &title, &bars, "one standard deviation")?;
    let mut written = vec![json, fig3];
    if !figure2.is_empty() {
        let fig2 = out.join("figure2.png");
        let names: Vec<String> = cfg.joints().iter().map(|j| j.name.clone()).collect();
        plots::figure2(&fig2, figure2, cfg.reward.threshold, &names)?;
        written.push(fig2);
    }
    Ok(written)
}
