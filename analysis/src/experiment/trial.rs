//! One trial of the paper's experiment in one process: the world (simulated person, EMG, arm,
//! teacher) and the learner, stepped tick by tick in exactly the order the multi-process
//! pipeline steps them, so both give the same numbers to the bit.

use acrl_arm::{ArmTracking, JointVec, Mae, SimArm, Targets};
use acrl_emg::EmgAcquisition;
use acrl_features::{ActiveFeatures, StateCoder};
use acrl_feedback::{ArmTeacher, SeenAction, Sight};
use acrl_learner::{ArmLearner, CriticReward};
use acrl_reward::{HumanTrace, RewardParts, RewardSource};
use acrl_shared::Config;
use acrl_shared::messages::MAX_JOINTS;
use acrl_shared::world::{self, StateNormalizer, emg_acquisition, tick_time};

pub use crate::plots::TickRecord;

/// The outcome of a trial.
#[derive(Debug, Clone)]
pub struct TrialOutcome {
    /// The whole arm's three MAEs (the mean of the joints').
    pub mae: Mae,
    /// Each joint's MAEs.
    pub joints: Vec<Mae>,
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
    coder: StateCoder,
    norm: StateNormalizer,
    targets: Targets,
    arm: SimArm,
    emg: EmgAcquisition,
    teacher: ArmTeacher,
    /// One human trace per joint.
    human: Vec<HumanTrace>,
    learner: ArmLearner,
    /// Whether the learner learns: an unlearned policy acts from its initial weights.
    learns: bool,
    /// Each joint's action of the tick before, as the teacher sees it.
    seen: Option<[SeenAction; MAX_JOINTS]>,
    /// The tick's feature blocks and the teacher's view of each joint, kept from tick to tick
    /// so that a tick of few joints does not clear room for all of them.
    x: [ActiveFeatures; MAX_JOINTS],
    sights: Vec<Sight>,
    tracking: ArmTracking,
    presses: Presses,
    /// The sum of the rewards' sizes `|r|`.
    reward_size: f64,
    joints: usize,
    k: u64,
}

impl<'a> Trial<'a> {
    /// A trial of `steps` ticks of `source`, every random stream derived from `seed`.
    pub fn new(cfg: &'a Config, source: RewardSource, seed: u64, steps: u64) -> Self {
        let joints = cfg.joint_count();
        Self {
            cfg,
            source,
            coder: world::state_coder(cfg),
            norm: StateNormalizer::new(cfg),
            targets: world::targets(cfg),
            arm: world::sim_arm(cfg, seed),
            emg: emg_acquisition(cfg, seed),
            teacher: world::teacher(cfg, seed),
            human: vec![HumanTrace::default(); joints],
            learner: world::learner(cfg, seed),
            learns: true,
            seen: None,
            x: [ActiveFeatures::EMPTY; MAX_JOINTS],
            sights: Vec::with_capacity(MAX_JOINTS),
            tracking: ArmTracking::new(joints, steps),
            presses: Presses::default(),
            reward_size: 0.0,
            joints,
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
        let n = self.joints;
        let s_emg = self.emg.through_tick(k);
        // Sense.
        let theta = self.arm.theta();
        let target = self.targets.at(tick_time(k, rate));
        self.tracking.record(k, &(theta - target));
        // Features.
        let (u_theta, u_emg) = self.norm.normalize(&theta, &s_emg);
        let x = &mut self.x;
        self.coder.encode(&u_theta.as_slice()[..n], &u_emg.as_slice()[..n], x);
        // Reward, with the presses due at this tick, each for its joint or for every joint, as
        // the reward process sums them.
        let (mut r_h, mut count) = (JointVec::zeros(), 0u32);
        for p in self.teacher.take_due(k) {
            self.presses.count(p.press.value);
            count += 1;
            for (j, r) in r_h.iter_mut().enumerate().take(n) {
                if p.joint.is_none_or(|to| to == j) {
                    *r += p.press.value;
                }
            }
        }
        let mut parts = [RewardParts { total: 0.0, env: 0.0, human: 0.0 }; MAX_JOINTS];
        for j in 0..n {
            let h = self.human[j].tick(world::human_decay(cfg), r_h[j]);
            parts[j] = self.source.reward(&cfg.reward, theta[j], target[j], h);
        }
        let reward = RewardParts::mean_of(&parts[..n]);
        self.reward_size += reward.total.abs();
        // Learn and act (Algorithm 1); the teacher sees this tick, moved to by the action of
        // the tick before; the arm moves. An unlearned policy gets no reward to learn from.
        let critics = self.learner.critics();
        let mut rewards = [CriticReward { r: None, r_h: 0.0 }; MAX_JOINTS];
        if self.learns {
            world::critic_rewards(cfg, critics, &parts[..n], count, &mut rewards);
        }
        let acts = self.learner.step(&rewards[..critics], &x[..self.coder.blocks()]).0;
        let (mut a, mut mu, mut sigma) = (JointVec::zeros(), JointVec::zeros(), JointVec::zeros());
        for (j, act) in acts.iter().enumerate() {
            (a[j], mu[j], sigma[j]) = (act.a, act.mu, act.sigma);
        }
        let learner = &self.learner;
        let h = learner.model_view(0).is_some().then(|| {
            JointVec::from_fn(|j, _| if j < n { learner.model_view(j).map_or(0.0, |m| m.h) } else { 0.0 })
        });
        self.sights.clear();
        let seen = self.seen.as_ref();
        self.sights.extend((0..n).map(|j| Sight {
            tick: k,
            theta: theta[j],
            target: target[j],
            action: seen.map(|seen| seen[j]),
        }));
        self.teacher.observe(&self.sights);
        let unseen = SeenAction { a: 0.0, mu: 0.0, model_sure: false };
        let seen = self.seen.get_or_insert([unseen; MAX_JOINTS]);
        for (j, s) in seen.iter_mut().enumerate().take(n) {
            let known = self.learner.model_view(j).map_or(0.0, |m| m.known);
            *s = world::seen_action(cfg, a[j], mu[j], known);
        }
        self.arm.apply(&a);
        self.k += 1;
        TickRecord { theta, target, reward: reward.total, a, mu, sigma, h, joints: n }
    }

    /// The outcome so far.
    pub fn outcome(&self) -> TrialOutcome {
        TrialOutcome {
            mae: self.tracking.mae(),
            joints: self.tracking.per_joint(),
            learner_digest: self.learner.digest(),
        }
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
    pub fn teacher(&self) -> &ArmTeacher {
        &self.teacher
    }

    /// The learner.
    pub fn learner(&self) -> &ArmLearner {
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
