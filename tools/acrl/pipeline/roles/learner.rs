//! The `learner` role: Algorithm 1 in its own process. For each tick it takes the features
//! and the reward, runs the update and selects the action. Its state (every weight and trace,
//! the random stream, the last state `x(s)`) is saved after every tick, so a restarted learner
//! goes on from its last completed update. In realtime a reward that has not come soon after
//! the features is given up on: the learner acts without updating; EMG that has gone stale
//! makes the arm hold.

use crate::pipeline::results::LearnerResults;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_features::ActiveFeatures;
use acrl_learner::{ArmLearner, CriticReward, HumanCredit, UpdateOutcome};
use acrl_reward::RewardParts;
use acrl_shared::messages::{Action, Features, MAX_JOINTS, Reward};
use acrl_shared::services::Topic;
use acrl_shared::{Config, Mode, world};
use serde::{Deserialize, Serialize};

/// Rewards kept by tick, waiting for their features.
const REWARDS: usize = 64;

/// All the learner must not lose.
#[derive(Serialize, Deserialize)]
pub struct LearnerState {
    learner: ArmLearner,
    /// Ticks the arm was told to hold for stale EMG.
    held_stale: u64,
    /// The newest generation of the reward process heard from.
    reward_generation: u32,
    /// Rewards that were not finite numbers, and the generation that sent the last one.
    non_finite: u64,
    non_finite_from: Option<u32>,
}

/// The learner role, with the rewards received by tick. Once a reward of a newer generation
/// (a restarted or swapped-in reward process) has arrived, those of older ones are ignored:
/// through a swap the two processes overlap for a few ticks, and each tick must take its
/// reward from one source, never going back to the old one.
pub struct LearnerRole {
    /// Algorithm 1 before its first tick.
    initial: ArmLearner,
    /// The configuration: how a tick's rewards become each critic's.
    cfg: Config,
    realtime: bool,
    grace_ns: u64,
    stale_ticks: u32,
    by_tick: [Option<Reward>; REWARDS],
}

impl LearnerRole {
    pub fn new(cfg: &Config) -> Result<Self, RoleError> {
        Ok(Self {
            initial: world::learner(cfg, cfg.run.seed),
            cfg: cfg.clone(),
            realtime: cfg.run.mode == Mode::Realtime,
            grace_ns: world::reward_grace_ns(cfg),
            stale_ticks: (cfg.run.emg_stale_ms * 1e-3 * cfg.run.rate_hz).ceil() as u32,
            by_tick: [None; REWARDS],
        })
    }

    /// The reward of tick `k`, if one of the newest generation has come.
    fn reward_of(&self, k: u64, newest_generation: u32) -> Option<Reward> {
        self.by_tick[(k % REWARDS as u64) as usize]
            .filter(|r| r.header.seq == k && r.generation >= newest_generation)
    }
}

impl TickRole for LearnerRole {
    type Ticks = Features;
    type Reads = Reward;
    type Out = Action;
    type State = LearnerState;
    type Results = LearnerResults;
    const OUT: Topic = Topic::Action;

    fn wiring(&self) -> Wiring {
        Wiring { newest_only: true, ..Wiring::on_the_path(Topic::Features, Topic::Reward) }
    }

    fn fresh(&self) -> LearnerState {
        LearnerState {
            learner: self.initial.clone(),
            held_stale: 0,
            reward_generation: 0,
            non_finite: 0,
            non_finite_from: None,
        }
    }

    fn take(&mut self, st: &mut LearnerState, next_tick: u64, r: &Reward) {
        if r.generation < st.reward_generation {
            return;
        }
        st.reward_generation = r.generation;
        if r.header.seq < next_tick {
            return;
        }
        let slot = &mut self.by_tick[(r.header.seq % REWARDS as u64) as usize];
        let newer = match slot {
            Some(old) if old.header.seq == r.header.seq => r.generation >= old.generation,
            _ => true,
        };
        if newer {
            *slot = Some(*r);
        }
    }

    /// Lockstep waits for the reward as long as it takes; realtime for a grace period.
    fn ready(&self, st: &LearnerState, tick: &Tick<Features>) -> Ready {
        if self.reward_of(tick.k, st.reward_generation).is_some() {
            Ready::Now
        } else if self.realtime {
            Ready::Wait(Some(tick.arrived_ns + self.grace_ns))
        } else {
            Ready::Wait(None)
        }
    }

    fn step(
        &mut self,
        st: &mut LearnerState,
        tick: &Tick<Features>,
        out: &mut Emit<'_, Action>,
    ) -> Result<(), RoleError> {
        let (k, f) = (tick.k, &tick.sample);
        if tick.after_gap {
            // Ticks were missed (realtime, after an outage): no update spans the gap.
            st.learner.interrupt();
        }
        let reward = self.reward_of(k, st.reward_generation);
        // What each critic's update takes (the total, or with window credit the environment's
        // part) and the presses to credit over the window (none with the trace).
        let critics = st.learner.critics();
        let mut rewards = [CriticReward { r: None, r_h: 0.0 }; MAX_JOINTS];
        if let Some(r) = &reward {
            let n = (r.joints as usize).clamp(1, MAX_JOINTS);
            let parts: [RewardParts; MAX_JOINTS] =
                std::array::from_fn(|j| RewardParts { total: r.total[j], env: r.env[j], human: r.human[j] });
            world::critic_rewards(&self.cfg, critics, &parts[..n], r.presses, &mut rewards);
            // A NaN or infinite reward would poison every weight: the update is skipped, as for
            // a missing reward (the learner credits no such presses), and the process that sent
            // it is named once.
            let skipped = rewards[..critics].iter().any(|c| c.r.is_none());
            let credits = self.cfg.learner.human_credit != HumanCredit::Trace;
            let uncredited = credits && r.human[..n].iter().any(|h| !h.is_finite());
            if skipped || uncredited {
                st.non_finite += 1;
                if st.non_finite_from != Some(r.generation) {
                    st.non_finite_from = Some(r.generation);
                    let skipped = if skipped {
                        "updates on such rewards are skipped"
                    } else {
                        "the human parts of such rewards are not credited"
                    };
                    let shown = match &r.total[..n] {
                        [one] => one.to_string(),
                        several => format!("{several:?}"),
                    };
                    tracing::warn!(
                        "tick {k}: the reward process of generation {} ({}) sent a reward of {shown}; {skipped}",
                        r.generation,
                        crate::pipeline::control::reward_source_name(r.source),
                    );
                }
            }
        }
        let blocks = (f.blocks as usize).clamp(1, MAX_JOINTS);
        let mut x = [ActiveFeatures::EMPTY; MAX_JOINTS];
        for (b, block) in x.iter_mut().enumerate().take(blocks) {
            *block = ActiveFeatures::from_slice(f.block(b))
                .ok_or_else(|| bad(k, "too many active indices".into()))?;
            if block.end() > st.learner.num_features() {
                let n = st.learner.num_features();
                return Err(bad(k, format!("block {b} names feature {} of {n}", block.end() - 1)));
            }
        }
        let (acts, outcomes) = st.learner.step(&rewards[..critics], &x[..blocks]);
        let hold = u32::from(self.realtime && f.emg_age > self.stale_ticks);
        st.held_stale += u64::from(hold);
        let mut action = Action {
            header: tick.header(),
            update: match outcomes[0] {
                UpdateOutcome::FirstTick => Action::FIRST_TICK,
                UpdateOutcome::Updated { .. } => Action::UPDATED,
                UpdateOutcome::SkippedNoReward => Action::SKIPPED,
            },
            hold,
            reward_source: reward.map_or(u32::MAX, |r| r.source),
            reward_generation: reward.map_or(u32::MAX, |r| r.generation),
            joints: acts.len() as u32,
            critics: outcomes.len() as u32,
            ..Action::default()
        };
        for (j, act) in acts.iter().enumerate().take(MAX_JOINTS) {
            (action.a[j], action.mu[j], action.sigma[j]) = (act.a, act.mu, act.sigma);
        }
        for (c, outcome) in outcomes.iter().enumerate().take(MAX_JOINTS) {
            if let UpdateOutcome::Updated { delta } = outcome {
                action.delta[c] = *delta;
            }
        }
        for j in 0..(action.joints as usize).min(MAX_JOINTS) {
            if let Some(m) = st.learner.model_view(j) {
                (action.h[j], action.h_known[j]) = (m.h, m.known);
            }
        }
        out.send(action)
    }

    fn finish(&mut self, st: &LearnerState) -> LearnerResults {
        LearnerResults {
            learner_digest: st.learner.digest(),
            updates: st.learner.updates(),
            skipped_updates: st.learner.skipped_updates(),
            held_for_stale_emg: st.held_stale,
            non_finite_rewards: st.non_finite,
        }
    }
}

/// A features sample the learner cannot take.
fn bad(tick: u64, detail: String) -> RoleError {
    RoleError::BadSample { topic: "features", tick, detail }
}
