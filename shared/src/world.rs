//! Facts of the simulated world that several components need: the time of a tick and the
//! built pure cores of one configuration, for every joint of the run. The in-process trial and
//! the role processes build their cores here, so the two cannot differ but in transport.

use crate::Config;
use crate::devices::ArmBackend;
use crate::joints::JointTable;
use crate::seeds::{Stream, joint_seed, stream_seed};
use acrl_arm::{JointVec, SimArm, SimKind, Targets};
use acrl_emg::{EmgAcquisition, Intent};
use acrl_features::{Normalizer, StateCoder, TileCoder};
use acrl_feedback::{ArmTeacher, SeenAction};
use acrl_learner::{ArmLearner, CriticReward, HumanCredit};
use acrl_reward::{RewardParts, RewardScope};

/// The time, in seconds, at which tick `k` senses.
pub fn tick_time(k: u64, rate_hz: f64) -> f64 {
    k as f64 / rate_hz
}

/// The simulated person's EMG of a configuration: one intent and one channel group per joint,
/// the noise drawn from `seed`'s EMG stream.
pub fn emg_acquisition(cfg: &Config, seed: u64) -> EmgAcquisition {
    let joints = cfg.joints();
    let intents = joints.trajectories().iter().map(|t| Intent::of_target(t, &cfg.emg)).collect();
    EmgAcquisition::new(
        &cfg.emg,
        &joints.channel_groups(),
        intents,
        cfg.run.rate_hz,
        stream_seed(seed, Stream::Emg),
    )
}

/// The simulated arm of a configuration (its joints on their own, or the three-link arm), a
/// physical joint's noise drawn from `seed`'s arm stream of that joint.
pub fn sim_arm(cfg: &Config, seed: u64) -> SimArm {
    let arms = cfg.joints().arms();
    let seeds: Vec<u64> = (0..arms.len()).map(|j| joint_seed(seed, Stream::Arm, j)).collect();
    let kind = if cfg.devices.arm == ArmBackend::ThreeLink { SimKind::ThreeLink } else { SimKind::Joints };
    SimArm::new(kind, &arms, &seeds, 1.0 / cfg.run.rate_hz).expect("validated: the joints fit the arm")
}

/// Every joint's target trajectory.
pub fn targets(cfg: &Config) -> Targets {
    Targets::new(&cfg.joints().trajectories())
}

/// The state normalization of Section 4 for a configuration: each joint's range for its
/// `theta`, `[0, s_max]` for every `s_emg`.
#[derive(Debug, Clone, Copy)]
pub struct StateNormalizer {
    theta_min: JointVec,
    theta_max: JointVec,
    s_max: f64,
    joints: usize,
}

impl StateNormalizer {
    /// From a validated configuration.
    pub fn new(cfg: &Config) -> Self {
        let (mut theta_min, mut theta_max) = (JointVec::zeros(), JointVec::from_element(1.0));
        for (j, spec) in cfg.joints().iter().enumerate() {
            Normalizer::new(spec.arm.theta_min, spec.arm.theta_max).expect("validated");
            (theta_min[j], theta_max[j]) = (spec.arm.theta_min, spec.arm.theta_max);
        }
        Normalizer::new(0.0, cfg.emg.s_max).expect("validated");
        Self { theta_min, theta_max, s_max: cfg.emg.s_max, joints: cfg.joint_count() }
    }

    /// Every joint's `(theta, s_emg)` normalized to [0, 1] (the slots of no joint 0).
    pub fn normalize(&self, theta: &JointVec, s_emg: &JointVec) -> (JointVec, JointVec) {
        let (mut u_theta, mut u_emg) = (JointVec::zeros(), JointVec::zeros());
        for j in 0..self.joints {
            u_theta[j] = Normalizer::unit(theta[j], self.theta_min[j], self.theta_max[j]);
            u_emg[j] = Normalizer::unit(s_emg[j], 0.0, self.s_max);
        }
        (u_theta, u_emg)
    }
}

/// The paper's tile coder of a validated configuration (one joint's `<theta, s_emg>`).
pub fn tile_coder(cfg: &Config) -> TileCoder {
    TileCoder::new(&cfg.tiles).expect("validated")
}

/// The features of a validated configuration's state: one block per joint or one of the whole
/// state, as `tiles.state` says.
pub fn state_coder(cfg: &Config) -> StateCoder {
    StateCoder::new(&cfg.tiles, cfg.joint_count()).expect("validated")
}

/// The learner of a validated configuration: one actor per joint, a critic shared or one per
/// joint; joint `j`'s agent draws from `seed`'s learner stream of that joint. With window
/// credit or `H` its window is the reaction delays in ticks at `run.rate_hz`, and `H` sees the
/// actions as the arm clips them (each joint's `max_step`).
pub fn learner(cfg: &Config, seed: u64) -> ArmLearner {
    let coder = state_coder(cfg);
    let joints = cfg.joints();
    let seeds: Vec<u64> = (0..joints.len()).map(|j| joint_seed(seed, Stream::Learner, j)).collect();
    let max_steps: Vec<f64> = joints.iter().map(|j| j.arm.max_step).collect();
    let (n, m) = (coder.num_features(), coder.num_active());
    ArmLearner::new(&cfg.learner, n, m, joints.len(), coder.blocks(), &seeds)
        .expect("validated")
        .with_tick_rate(cfg.run.rate_hz)
        .with_action_bounds(&max_steps)
}

/// What each of `critics` critics learns from on a tick whose joints' rewards are `joints`
/// and that carries `presses` presses: one shared critic the whole arm's (the mean of the
/// joints'); a critic per joint its joint's (`reward.scope = "joint"`) or the arm's. Each is
/// split as `learner.human_credit` says: the reward for line 7 and the presses to credit. A
/// reward or a part to credit that is not a finite number is none ([`CriticReward::r`]
/// `None`, `r_h` 0): such a tick is not learned from.
pub fn critic_rewards(
    cfg: &Config,
    critics: usize,
    joints: &[RewardParts],
    presses: u32,
    out: &mut [CriticReward],
) {
    let split = |p: &RewardParts| {
        let (r, r_h) = cfg.learner.human_credit.split(p.total, p.env, p.human, presses);
        CriticReward { r: r.is_finite().then_some(r), r_h: if r_h.is_finite() { r_h } else { 0.0 } }
    };
    if critics == 1 || cfg.reward.scope == RewardScope::Arm {
        let arm = split(&RewardParts::mean_of(joints));
        out[..critics].fill(arm);
    } else {
        for (o, p) in out[..critics].iter_mut().zip(joints) {
            *o = split(p);
        }
    }
}

/// The simulated teacher of a configuration (one, or one per joint as `feedback.scope`
/// says), teacher `j` deciding from `seed`'s teacher stream of joint `j`.
pub fn teacher(cfg: &Config, seed: u64) -> ArmTeacher {
    let joints = cfg.joints();
    let max_steps: Vec<f64> = joints.iter().map(|j| j.arm.max_step).collect();
    let seeds: Vec<u64> = (0..joints.len()).map(|j| joint_seed(seed, Stream::Teacher, j)).collect();
    ArmTeacher::new(&cfg.feedback, cfg.run.rate_hz, &max_steps, &seeds)
}

/// The learner's action as the teacher sees it on the next tick: the action `a`, the mean `mu`
/// it was drawn from, and whether `H` is sure of it, by the credit of presses `h_known` its
/// state has had (0 without a model).
pub fn seen_action(cfg: &Config, a: f64, mu: f64, h_known: f64) -> SeenAction {
    SeenAction { a, mu, model_sure: h_known >= cfg.learner.model_known }
}

/// The decay of the human reward trace: the paper's for trace credit; 0 for every other credit,
/// where the learner takes each press itself and the reward's human part is the tick's raw
/// presses.
pub fn human_decay(cfg: &Config) -> f64 {
    match cfg.learner.human_credit {
        HumanCredit::Trace => cfg.reward.human_decay,
        _ => 0.0,
    }
}

/// In realtime, how long after a tick's features the learner waits for a late reward before
/// it acts without an update: a quarter of the deadline, ours, so the action still leaves in time.
pub fn reward_grace_ns(cfg: &Config) -> u64 {
    (cfg.run.deadline_ms * 1e6 * 0.25) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_credit_takes_the_raw_presses_over_the_reaction_delays() {
        let trace = Config::paper();
        assert_eq!(human_decay(&trace), 0.01);
        assert!(learner(&trace, 1).agents()[0].credit_window().is_none());
        let window = Config::load(None, &["learner.human_credit=window".into()]).unwrap();
        assert_eq!(human_decay(&window), 0.0);
        let w = learner(&window, 1);
        let w = w.agents()[0].credit_window().expect("a window");
        // 0.2 s and 0.8 s at 33 Hz.
        assert_eq!((w.min_ticks(), w.max_ticks()), (7, 26));
        assert_eq!(learner(&trace, 1).digest(), learner(&window, 1).digest(), "both start at 0");
    }

    /// Every pure core a role keeps in its state file, for the paper's joint, two joints and
    /// the three-link arm, through the state files' binary encoding (postcard: no optional
    /// fields, no self-description) and back.
    #[test]
    fn every_core_a_role_saves_comes_back_from_the_state_encoding() {
        fn back<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(v: &T) {
            let bytes = postcard::to_stdvec(v).unwrap();
            assert_eq!(&postcard::from_bytes::<T>(&bytes).unwrap(), v);
        }
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        for file in [None, Some(dir.join("two_joints.toml")), Some(dir.join("three_link.toml"))] {
            let cfg = Config::load(file.as_deref(), &[]).unwrap();
            let mut arm = sim_arm(&cfg, 3);
            arm.apply(&JointVec::from_element(0.01));
            back(&arm);
            back(&targets(&cfg));
            back(&learner(&cfg, 3));
            let mut emg = emg_acquisition(&cfg, 3);
            emg.through_tick(50);
            let bytes = postcard::to_stdvec(&emg).unwrap();
            let restored: EmgAcquisition = postcard::from_bytes(&bytes).unwrap();
            assert_eq!(restored.s_emg(), emg.s_emg(), "{file:?}");
        }
    }

    #[test]
    fn each_joint_is_normalized_by_its_own_range() {
        let cfg = Config::paper();
        let norm = StateNormalizer::new(&cfg);
        let one = Normalizer::new(cfg.arm.theta_min, cfg.arm.theta_max).unwrap();
        let (mut theta, mut s) = (JointVec::zeros(), JointVec::zeros());
        for (t, e) in [(0.5, 0.3), (-1.0, 2.0), (f64::NAN, 0.5), (1.2, f64::NAN)] {
            (theta[0], s[0]) = (t, e);
            let (u, v) = norm.normalize(&theta, &s);
            assert_eq!(u[0].to_bits(), one.normalize(t).to_bits(), "{t}");
            assert_eq!(v[0].to_bits(), Normalizer::new(0.0, 1.0).unwrap().normalize(e).to_bits());
        }
    }
}
