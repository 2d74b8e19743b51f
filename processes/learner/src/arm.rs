//! The learner of an arm of several joints: Algorithm 1 with one actor per joint (Section 3.1:
//! "one set of actor parameters may be maintained for each action") and a critic shared by
//! the joints ([`CriticLayout::Shared`]) or one per joint ([`CriticLayout::PerJoint`], one
//! agent per joint as Pilarski et al.'s two-joint experiment runs them). Each agent reads the
//! block of the state's features that is its joint's (`tiles.state = "per_joint"`) or the
//! whole state's one block. One joint is the paper's learner, to the bit.

use crate::agent::{ActorCritic, UpdateOutcome, hex};
use crate::model::ModelView;
use crate::params::{CriticLayout, LearnerParams, LearnerParamsError};
use crate::policy::JointAction;
use acrl_features::ActiveFeatures;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// What one critic learns from on a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticReward {
    /// Line 7's `r`; `None` when no usable reward came (the update is skipped).
    pub r: Option<f64>,
    /// The human's presses to credit (window credit, shaping), 0 with the trace.
    pub r_h: f64,
}

/// Why an arm's learner cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmLearnerError {
    /// A parameter out of its range.
    Params(LearnerParamsError),
    /// A shared critic over a block of features per joint.
    SharedOverBlocks {
        /// The blocks.
        blocks: usize,
    },
}

impl std::fmt::Display for ArmLearnerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Params(e) => e.fmt(f),
            Self::SharedOverBlocks { blocks } => write!(
                f,
                "a shared critic needs one state for the whole arm, not {blocks} blocks of features: \
                 set tiles.state = \"whole\" or learner.critic = \"per_joint\""
            ),
        }
    }
}

impl std::error::Error for ArmLearnerError {}

impl From<LearnerParamsError> for ArmLearnerError {
    fn from(e: LearnerParamsError) -> Self {
        Self::Params(e)
    }
}

/// The learner of every joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmLearner {
    layout: CriticLayout,
    /// One agent with an actor per joint, or one agent per joint.
    agents: Vec<ActorCritic>,
    /// The block of the state's features each agent reads.
    blocks: Vec<usize>,
    /// Every joint's action of the last tick.
    actions: Vec<JointAction>,
    /// Each critic's outcome of the last tick.
    outcomes: Vec<UpdateOutcome>,
}

impl ArmLearner {
    /// The learner of `joints` joints over states of `blocks` feature blocks (one per joint, or
    /// one of the whole state), each of `num_features` features of which `m` are active; the
    /// agent of joint `j` (or the one shared agent) draws from the stream seeded by
    /// `seeds[j]`. A shared critic over a block per joint is refused: its state is the
    /// blocks together, which the paper's coding does not give (use `tiles.state = "whole"`).
    pub fn new(
        params: &LearnerParams,
        num_features: usize,
        m: usize,
        joints: usize,
        blocks: usize,
        seeds: &[u64],
    ) -> Result<Self, ArmLearnerError> {
        let joints = joints.max(1);
        let per_joint = params.critic == CriticLayout::PerJoint && joints > 1;
        if !per_joint && joints > 1 && blocks > 1 {
            return Err(ArmLearnerError::SharedOverBlocks { blocks });
        }
        let block_of = |j: usize| if blocks > 1 { j } else { 0 };
        let (agents, block_list) = if per_joint {
            let agents = (0..joints)
                .map(|j| ActorCritic::new(params, num_features, m, 1, seeds[j]))
                .collect::<Result<Vec<_>, _>>()?;
            (agents, (0..joints).map(block_of).collect())
        } else {
            (vec![ActorCritic::new(params, num_features, m, joints, seeds[0])?], vec![0])
        };
        let critics = agents.len();
        Ok(Self {
            layout: if per_joint { CriticLayout::PerJoint } else { CriticLayout::Shared },
            agents,
            blocks: block_list,
            actions: vec![JointAction { a: 0.0, mu: 0.0, sigma: 0.0 }; joints],
            outcomes: vec![UpdateOutcome::FirstTick; critics],
        })
    }

    /// Every agent for ticks at `rate_hz` per second (see [`ActorCritic::with_tick_rate`]).
    pub fn with_tick_rate(mut self, rate_hz: f64) -> Self {
        self.agents = self.agents.into_iter().map(|a| a.with_tick_rate(rate_hz)).collect();
        self
    }

    /// Every agent with the largest increments its joints take, `max_steps[j]` for joint `j`
    /// (see [`ActorCritic::with_action_bound`]); the shared agent's `H` scales by the largest.
    pub fn with_action_bounds(mut self, max_steps: &[f64]) -> Self {
        let per_joint = self.layout == CriticLayout::PerJoint;
        let largest = max_steps.iter().copied().fold(f64::MIN, f64::max);
        self.agents = (self.agents.into_iter().enumerate())
            .map(|(j, a)| a.with_action_bound(if per_joint { max_steps[j] } else { largest }))
            .collect();
        self
    }

    /// What `H` says of joint `j`'s action of the last tick, where it is learned: the shared
    /// agent's view (of every joint's action), or joint `j`'s agent's.
    pub fn model_view(&self, j: usize) -> Option<ModelView> {
        match self.layout {
            CriticLayout::PerJoint => self.agents.get(j)?.model_view(),
            CriticLayout::Shared => self.agents[0].model_view(),
        }
    }

    /// How many critics learn: one shared, or one per joint. [`ArmLearner::step`] takes one
    /// reward per critic.
    pub fn critics(&self) -> usize {
        self.agents.len()
    }

    /// The critics' layout in use (one joint: shared).
    pub fn layout(&self) -> CriticLayout {
        self.layout
    }

    /// One tick of every agent: each learns from its critic's reward for the transition into
    /// its block of `x_next` (lines 6-14) and selects its joints' actions there (lines 3-5).
    /// Gives every joint's action and each critic's outcome.
    pub fn step(
        &mut self,
        rewards: &[CriticReward],
        x_next: &[ActiveFeatures],
    ) -> (&[JointAction], &[UpdateOutcome]) {
        assert_eq!(rewards.len(), self.agents.len(), "one reward per critic");
        for (i, agent) in self.agents.iter_mut().enumerate() {
            let CriticReward { r, r_h } = rewards[i];
            let (acts, outcome) = agent.step_human(r, r_h, &x_next[self.blocks[i]]);
            self.outcomes[i] = outcome;
            // The shared agent acts for every joint; an agent of its own for its joint.
            let first = if self.layout == CriticLayout::PerJoint { i } else { 0 };
            self.actions[first..first + acts.len()].copy_from_slice(acts);
        }
        (&self.actions, &self.outcomes)
    }

    /// Forgets the previous state of every agent (see [`ActorCritic::interrupt`]).
    pub fn interrupt(&mut self) {
        for agent in &mut self.agents {
            agent.interrupt();
        }
    }

    /// Every joint's action of the last tick.
    pub fn actions(&self) -> &[JointAction] {
        &self.actions
    }

    /// The agents: one, or one per joint.
    pub fn agents(&self) -> &[ActorCritic] {
        &self.agents
    }

    /// Ticks on which the (first) critic's update ran.
    pub fn updates(&self) -> u64 {
        self.agents[0].updates()
    }

    /// Ticks on which the (first) critic's update was skipped for want of a reward.
    pub fn skipped_updates(&self) -> u64 {
        self.agents[0].skipped_updates()
    }

    /// How many features a block has: every index of a block must be below.
    pub fn num_features(&self) -> usize {
        self.agents[0].num_features()
    }

    /// A SHA-256 of every agent's weights in joint order, in hex: one agent's is its own
    /// ([`ActorCritic::digest`]).
    pub fn digest(&self) -> String {
        if let [one] = self.agents.as_slice() {
            return one.digest();
        }
        let mut h = Sha256::new();
        for agent in &self.agents {
            agent.hash_weights(&mut h);
        }
        hex(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_features::{TileCoder, TileParams};

    fn coder() -> TileCoder {
        TileCoder::new(&TileParams::paper()).unwrap()
    }

    fn rewards(n: usize, k: u32) -> Vec<CriticReward> {
        (0..n)
            .map(|j| CriticReward {
                r: Some(if (k + j as u32).is_multiple_of(3) { 1.0 } else { -0.5 }),
                r_h: 0.0,
            })
            .collect()
    }

    #[test]
    fn one_joint_is_the_paper_learner_to_the_bit() {
        let tc = coder();
        for layout in [CriticLayout::Shared, CriticLayout::PerJoint] {
            let p = LearnerParams { critic: layout, ..LearnerParams::paper() };
            let mut arm = ArmLearner::new(&p, tc.num_features(), 16, 1, 1, &[7]).unwrap();
            let mut one = ActorCritic::new(&LearnerParams::paper(), tc.num_features(), 16, 1, 7).unwrap();
            for k in 0..2000u32 {
                let x = tc.encode((k % 13) as f64 / 13.0, (k % 29) as f64 / 29.0);
                let r = rewards(1, k);
                let a = arm.step(&r, &[x]).0[0];
                let b = one.step(r[0].r, &x).0[0];
                assert_eq!(a, b, "tick {k}");
            }
            assert_eq!(arm.digest(), one.digest(), "{layout:?}");
            assert_eq!(arm.critics(), 1);
        }
    }

    #[test]
    fn a_critic_per_joint_is_one_agent_per_joint_on_its_own_block() {
        let tc = coder();
        let p = LearnerParams { critic: CriticLayout::PerJoint, ..LearnerParams::paper() };
        let mut arm = ArmLearner::new(&p, tc.num_features(), 16, 2, 2, &[3, 4]).unwrap();
        let mut alone: Vec<ActorCritic> = [3, 4]
            .iter()
            .map(|&s| ActorCritic::new(&LearnerParams::paper(), tc.num_features(), 16, 1, s).unwrap())
            .collect();
        for k in 0..1000u32 {
            let x = [tc.encode((k % 7) as f64 / 7.0, 0.2), tc.encode(0.9, (k % 11) as f64 / 11.0)];
            let r = rewards(2, k);
            let acts = arm.step(&r, &x).0.to_vec();
            for j in 0..2 {
                assert_eq!(acts[j], alone[j].step(r[j].r, &x[j]).0[0], "joint {j}, tick {k}");
            }
        }
        assert_eq!(arm.critics(), 2);
        assert_ne!(arm.digest(), alone[0].digest(), "the digest covers both joints");
    }

    #[test]
    fn a_shared_critic_over_the_whole_state_drives_an_actor_per_joint() {
        let tc = coder();
        let p = LearnerParams { critic: CriticLayout::Shared, ..LearnerParams::paper() };
        let mut arm = ArmLearner::new(&p, tc.num_features(), 16, 3, 1, &[5, 6, 7]).unwrap();
        let mut one = ActorCritic::new(&p, tc.num_features(), 16, 3, 5).unwrap();
        for k in 0..500u32 {
            let x = tc.encode((k % 7) as f64 / 7.0, (k % 5) as f64 / 5.0);
            let r = rewards(1, k);
            assert_eq!(arm.step(&r, &[x]).0, one.step(r[0].r, &x).0, "tick {k}");
        }
        assert_eq!(arm.digest(), one.digest());
    }

    #[test]
    fn a_shared_critic_over_a_block_per_joint_is_refused() {
        let p = LearnerParams { critic: CriticLayout::Shared, ..LearnerParams::paper() };
        let e = ArmLearner::new(&p, 491, 16, 2, 2, &[1, 2]).unwrap_err();
        assert_eq!(e, ArmLearnerError::SharedOverBlocks { blocks: 2 });
        assert!(e.to_string().contains("tiles.state = \"whole\""), "{e}");
    }
}
