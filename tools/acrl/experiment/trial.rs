//! One trial of the paper's experiment in one process: the world (simulated person, EMG, arm,
//! teacher) and the learner, stepped tick by tick in exactly the order the multi-process
//! pipeline steps them, so both give the same numbers to the bit.

use acrl_arm::{ArmModel, Mae, TrackingError, Trajectory};
use acrl_emg::EmgAcquisition;
use acrl_features::TileCoder;
use acrl_feedback::{SeenAction, Sight, Teacher};
use acrl_learner::ActorCritic;
use acrl_reward::{HumanTrace, RewardSource};
use acrl_shared::Config;
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::world::{self, StateNormalizer, emg_acquisition, tick_time, tile_coder};

/// What one tick produced, for the figures.
#[derive(Debug, Clone, Copy)]
pub struct TickRecord {
    /// The joint angle.
    pub theta: f64,
    /// The target angle.
    pub target: f64,
    /// The reward of the tick.
    pub reward: f64,
    /// The action selected at the tick (before the arm clips it).
    pub a: f64,
    /// The policy mean.
    pub mu: f64,
    /// The policy standard deviation.
    pub sigma: f64,
    /// `H(s, a)` of the action, where the learner learns `H`.
    pub h: Option<f64>,
}

/// The outcome of a trial.
#[derive(Debug, Clone)]
pub struct TrialOutcome {
    /// The three MAEs.
    pub mae: Mae,
    /// The learner's digest.
    pub learner_digest: String,
}

/// The key presses delivered in a trial.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Presses {
    /// Presses of the positive key.
    pub positive: u64,
    /// Presses of the negative key.
    pub negative: u64,
}

impl Presses {
    fn count(&mut self, value: f64) {
        if value > 0.0 {
            self.positive += 1;
        } else {
            self.negative += 1;
        }
    }
}

/// The world and the learner of one trial, stepped tick by tick.
pub struct Trial<'a> {
    cfg: &'a Config,
    source: RewardSource,
    tiles: TileCoder,
    norm: StateNormalizer,
    traj: Trajectory,
    arm: ArmModel,
    emg: EmgAcquisition,
    teacher: Teacher,
    human: HumanTrace,
    learner: ActorCritic,
    /// Whether the learner learns: an unlearned policy acts from its initial weights.
    learns: bool,
    /// The action of the tick before, as the teacher sees it.
    seen: Option<SeenAction>,
    tracking: TrackingError,
    presses: Presses,
    /// The sum of the rewards' sizes `|r|`.
    reward_size: f64,
    k: u64,
}

impl<'a> Trial<'a> {
    /// A trial of `steps` ticks of `source`, every random stream derived from `seed`.
    pub fn new(cfg: &'a Config, source: RewardSource, seed: u64, steps: u64) -> Self {
        let tiles = tile_coder(cfg);
        let learner = world::learner(cfg, seed);
        Self {
            cfg,
            source,
            norm: StateNormalizer::new(cfg),
            traj: Trajectory::new(&cfg.target),
            arm: ArmModel::new(&cfg.arm, stream_seed(seed, Stream::Arm)),
            emg: emg_acquisition(cfg, seed),
            teacher: world::teacher(cfg, seed),
            human: HumanTrace::default(),
            learner,
            learns: true,
            seen: None,
            tracking: TrackingError::new(steps),
            tiles,
            presses: Presses::default(),
            reward_size: 0.0,
            k: 0,
        }
    }

    /// The same trial with a learner that never learns: the initial policy acts throughout
    /// (a floor of the study: what acting without learning scores).
    pub fn unlearned(cfg: &'a Config, seed: u64, steps: u64) -> Self {
        Self { learns: false, ..Self::new(cfg, RewardSource::Fixed, seed, steps) }
    }

    /// One tick: acquire EMG, sense, code the state, reward, learn and act, apply.
    pub fn step(&mut self) -> TickRecord {
        let (cfg, k) = (self.cfg, self.k);
        let rate = cfg.run.rate_hz;
        let s_emg = self.emg.through_tick(k);
        // Sense.
        let theta = self.arm.theta();
        let target = self.traj.target(tick_time(k, rate));
        self.tracking.record(k, theta - target);
        // Features.
        let (u_theta, u_emg) = self.norm.normalize(theta, s_emg);
        let x = self.tiles.encode(u_theta, u_emg);
        // Reward, with the presses due at this tick.
        let (presses, mut n) = (&mut self.presses, 0u32);
        let r_h = self
            .teacher
            .take_due(k)
            .inspect(|p| presses.count(p.value))
            .inspect(|_| n += 1)
            .map(|p| p.value)
            .sum();
        let h = self.human.tick(world::human_decay(cfg), r_h);
        let reward = self.source.reward(&cfg.reward, theta, target, h);
        self.reward_size += reward.total.abs();
        // Learn and act (Algorithm 1); the teacher sees this tick, moved to by the action of
        // the tick before; the arm moves.
        let (r, r_h) = cfg.learner.human_credit.split(reward.total, reward.env, reward.human, n);
        let act = if self.learns {
            self.learner.step_human(Some(r), r_h, &x).0[0]
        } else {
            self.learner.step(None, &x).0[0]
        };
        let model = self.learner.model_view();
        self.teacher.observe(&Sight { tick: k, theta, target, action: self.seen });
        self.seen = Some(world::seen_action(cfg, act.a, act.mu, model.map_or(0.0, |m| m.known)));
        self.arm.apply(act.a);
        self.k += 1;
        let h = model.map(|m| m.h);
        TickRecord { theta, target, reward: reward.total, a: act.a, mu: act.mu, sigma: act.sigma, h }
    }

    /// The outcome so far.
    pub fn outcome(&self) -> TrialOutcome {
        TrialOutcome { mae: self.tracking.mae(), learner_digest: self.learner.digest() }
    }

    /// The presses the teacher delivered so far (whether or not the condition uses them).
    pub fn presses(&self) -> Presses {
        self.presses
    }

    /// The mean size of the rewards so far, `mean |r|`.
    pub fn mean_reward_size(&self) -> f64 {
        self.reward_size / self.k.max(1) as f64
    }

    /// The teacher.
    pub fn teacher(&self) -> &Teacher {
        &self.teacher
    }

    /// The learner.
    pub fn learner(&self) -> &ActorCritic {
        &self.learner
    }
}

/// Runs `steps` ticks of `source` with `seed`; calls `each_tick` after every tick (for
/// progress and figures).
pub fn run_trial(
    cfg: &Config,
    source: RewardSource,
    seed: u64,
    steps: u64,
    mut each_tick: impl FnMut(u64, &TickRecord),
) -> TrialOutcome {
    let mut trial = Trial::new(cfg, source, seed, steps);
    for k in 0..steps {
        let tick = trial.step();
        each_tick(k, &tick);
    }
    trial.outcome()
}
