//! In-process benchmarks of the learning core: one full step of the trial (EMG simulation,
//! arm, tile coding, reward, learner update), a 40k-step trial, tile coding alone, the learner
//! step alone, and resident memory across a long run (it must stay constant: ACRL keeps no
//! samples).

use super::BenchPlan;
use super::credit::{self, CreditBench, CreditStep};
use super::stats::{SampleStats, Samples, human_ns};
use crate::experiment::trial::Trial;
use acrl_reward::RewardSource;
use acrl_shared::Config;
use acrl_shared::process::rss_kib;
use acrl_shared::world::emg_acquisition;
use acrl_shared::world::tile_coder;
use serde::{Deserialize, Serialize};
use std::hint::black_box;
use std::time::Instant;

/// The in-process figures.
pub struct InProcess {
    step: Samples,
    trial: Samples,
    tiles: Samples,
    emg: Samples,
    learner: Samples,
    credits: CreditBench,
    rss_start_kib: u64,
    rss_end_kib: u64,
    memory_steps: u64,
    trial_steps: u64,
}

/// Ticks timed together, so the clock's own cost is negligible.
const BATCH: u64 = 1000;

/// Runs the in-process benchmarks with the paper's configuration.
pub fn run(plan: &BenchPlan) -> InProcess {
    let cfg = Config::paper();
    let steps = cfg.run.steps;
    let trials = if plan.quick { 5 } else { 21 };
    let source = RewardSource::FixedPlusHuman;

    // Whole 40k-step trials, and within them batches of full steps.
    let mut trial_ns = Vec::new();
    let mut step_ns = Vec::new();
    for i in 0..trials {
        let mut trial = Trial::new(&cfg, source, 1 + i, steps);
        let t0 = Instant::now();
        let mut b0 = t0;
        for k in 0..steps {
            black_box(trial.step());
            if (k + 1) % BATCH == 0 {
                let now = Instant::now();
                step_ns.push((now - b0).as_nanos() as f64 / BATCH as f64);
                b0 = now;
            }
        }
        trial_ns.push(t0.elapsed().as_nanos() as f64);
        black_box(trial.outcome());
    }

    // Tile coding alone, over a sweep of states.
    let tiles = tile_coder(&cfg);
    let mut tiles_ns = Vec::new();
    for rep in 0..200 {
        let t0 = Instant::now();
        for j in 0..BATCH {
            let u = ((j * 7919 + rep) % 1000) as f64 / 1000.0;
            black_box(tiles.encode(black_box(u), black_box(1.0 - u)));
        }
        tiles_ns.push(t0.elapsed().as_nanos() as f64 / BATCH as f64);
    }

    // The EMG acquisition of a tick alone: the simulated samples it takes, conditioned.
    let mut emg_ns = Vec::new();
    let mut emg = emg_acquisition(&cfg, 5);
    for batch in 0..steps / BATCH {
        let t0 = Instant::now();
        for k in batch * BATCH..(batch + 1) * BATCH {
            black_box(emg.through_tick(k));
        }
        emg_ns.push(t0.elapsed().as_nanos() as f64 / BATCH as f64);
    }

    // The learner step alone (update and action selection), on the states of a real trial.
    let mut trial = Trial::new(&cfg, source, 99, steps);
    let mut states = Vec::with_capacity(steps as usize);
    let norm = acrl_shared::world::StateNormalizer::new(&cfg);
    for _ in 0..steps {
        let t = trial.step();
        let (a, b) = norm.normalize(&t.theta, &t.target);
        states.push((tiles.encode(a[0], b[0]), t.reward));
    }
    let mut learner = acrl_shared::world::learner(&cfg, 99);
    let mut learner_ns = Vec::new();
    for chunk in states.chunks(BATCH as usize) {
        let t0 = Instant::now();
        for (x, r) in chunk {
            let reward = [acrl_learner::CriticReward { r: Some(*r), r_h: 0.0 }];
            black_box(learner.step(&reward, std::slice::from_ref(x)));
        }
        learner_ns.push(t0.elapsed().as_nanos() as f64 / chunk.len() as f64);
    }

    // The learner step of every human credit, side by side.
    let credits = credit::run(if plan.quick { 5 } else { 21 });

    // Resident memory across a long trial.
    let memory_steps = if plan.quick { 200_000 } else { 1_000_000 };
    let mut trial = Trial::new(&cfg, source, 7, memory_steps);
    for _ in 0..10_000 {
        trial.step();
    }
    let rss_start_kib = rss_kib();
    for _ in 10_000..memory_steps {
        black_box(trial.step());
    }
    let rss_end_kib = rss_kib();

    InProcess {
        step: Samples::new(step_ns),
        trial: Samples::new(trial_ns),
        tiles: Samples::new(tiles_ns),
        emg: Samples::new(emg_ns),
        learner: Samples::new(learner_ns),
        credits,
        rss_start_kib,
        rss_end_kib,
        memory_steps,
        trial_steps: steps,
    }
}

impl InProcess {
    /// The median full step, ns.
    pub fn full_step_ns(&self) -> f64 {
        self.step.median()
    }

    /// The figures as a table.
    pub fn table(&self) -> String {
        let row = |name: &str, s: &Samples| {
            format!(
                "  {name:<34} median {:>10}   p10 {:>10}   p90 {:>10}\n",
                human_ns(s.median()),
                human_ns(s.quantile(0.1)),
                human_ns(s.quantile(0.9))
            )
        };
        let mut t = String::from("In-process (one thread, paper parameters, fixed+human):\n");
        t += &row("full step (EMG, arm, tiles, reward, learner)", &self.step);
        t += &row(&format!("trial of {} steps", self.trial_steps), &self.trial);
        t += &row("tile coding", &self.tiles);
        t += &row("EMG acquisition (a tick's samples)", &self.emg);
        t += &row("learner step (update + action)", &self.learner);
        let growth = self.rss_end_kib as f64 / self.rss_start_kib.max(1) as f64 - 1.0;
        t += &format!(
            "  resident memory over {} steps: {} KiB -> {} KiB ({:+.2}%)\n",
            self.memory_steps,
            self.rss_start_kib,
            self.rss_end_kib,
            growth * 100.0
        );
        t + "\n" + &self.credits.table()
    }

    /// The figures for `bench.json`.
    pub fn report(&self) -> InProcessReport {
        InProcessReport {
            full_step_ns: self.step.stats(),
            trial_ns: self.trial.stats(),
            trial_steps: self.trial_steps,
            tile_coding_ns: self.tiles.stats(),
            emg_tick_ns: self.emg.stats(),
            learner_step_ns: self.learner.stats(),
            learner_step_by_credit: self.credits.report(),
            memory: InProcessMemory {
                steps: self.memory_steps,
                rss_start_kib: self.rss_start_kib,
                rss_end_kib: self.rss_end_kib,
            },
        }
    }
}

/// The in-process figures in `bench.json` (ns).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InProcessReport {
    pub full_step_ns: SampleStats,
    pub trial_ns: SampleStats,
    pub trial_steps: u64,
    pub tile_coding_ns: SampleStats,
    pub emg_tick_ns: SampleStats,
    pub learner_step_ns: SampleStats,
    /// The learner step of each human credit, measured in turns, with its ratio to the trace's.
    #[serde(default)]
    pub learner_step_by_credit: Vec<CreditStep>,
    pub memory: InProcessMemory,
}

/// Resident memory of the process across a long in-process run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InProcessMemory {
    pub steps: u64,
    pub rss_start_kib: u64,
    pub rss_end_kib: u64,
}
