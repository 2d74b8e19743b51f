//! The `learner` role: Algorithm 1 in its own process. For each tick it takes the features
//! and the reward, runs the update and selects the action. Its state (every weight and trace,
//! the random stream, the last state `x(s)`) is saved after every tick, so a restarted learner
//! goes on from its last completed update. In realtime a reward that has not come soon after
//! the features is given up on: the learner acts without updating; EMG that has gone stale
//! makes the arm hold.

use crate::pipeline::results::LearnerResults;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_features::ActiveFeatures;
use acrl_learner::{ActorCritic, HumanCredit, UpdateOutcome};
use acrl_shared::messages::{Action, Features, Reward};
use acrl_shared::services::Topic;
use acrl_shared::{Config, Mode, world};
use serde::{Deserialize, Serialize};

/// Rewards kept by tick, waiting for their features.
const REWARDS: usize = 64;
/// In realtime, how much of the deadline the learner waits for a late reward.
const REWARD_GRACE_SHARE: f64 = 0.25;

/// All the learner must not lose.
#[derive(Serialize, Deserialize)]
pub struct LearnerState {
    learner: ActorCritic,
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
    initial: ActorCritic,
    /// Which parts of a reward the TD update takes and which it credits over the window.
    credit: HumanCredit,
    realtime: bool,
    grace_ns: u64,
    stale_ticks: u32,
    by_tick: [Option<Reward>; REWARDS],
}

impl LearnerRole {
    pub fn new(cfg: &Config) -> Result<Self, RoleError> {
        Ok(Self {
            initial: world::learner(cfg, cfg.run.seed),
            credit: cfg.learner.human_credit,
            realtime: cfg.run.mode == Mode::Realtime,
            grace_ns: (cfg.run.deadline_ms * 1e6 * REWARD_GRACE_SHARE) as u64,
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
        // What the TD update takes (the total, or with window credit the environment's part)
        // and the presses to credit over the window (none with the trace).
        let (td, r_h) = reward.map_or((None, 0.0), |r| {
            let (td, r_h) = self.credit.split(r.total, r.env, r.human, r.presses);
            (Some(td), r_h)
        });
        // A NaN or infinite reward would poison every weight: the update is skipped, as for a
        // missing reward (the learner ignores such an `r_h`), and the process that sent it is
        // named once.
        let usable = td.filter(|r| r.is_finite());
        if let Some(r) = reward.filter(|_| usable.is_none() || !r_h.is_finite()) {
            st.non_finite += 1;
            if st.non_finite_from != Some(r.generation) {
                st.non_finite_from = Some(r.generation);
                let skipped = if usable.is_none() {
                    "updates on such rewards are skipped"
                } else {
                    "the human parts of such rewards are not credited"
                };
                tracing::warn!(
                    "tick {k}: the reward process of generation {} ({}) sent a reward of {}; {skipped}",
                    r.generation,
                    crate::pipeline::control::reward_source_name(r.source),
                    r.total
                );
            }
        }
        let x = ActiveFeatures::from_slice(&f.active[..(f.n_active as usize).min(f.active.len())])
            .ok_or_else(|| bad(k, "too many active indices".to_string()))?;
        if x.end() > st.learner.num_features() {
            let n = st.learner.num_features();
            return Err(bad(k, format!("names feature {} of {n}", x.end() - 1)));
        }
        let (acts, outcome) = st.learner.step_human(usable, r_h, &x);
        let act = acts[0];
        let model = st.learner.model_view();
        let (update, delta) = match outcome {
            UpdateOutcome::FirstTick => (Action::FIRST_TICK, 0.0),
            UpdateOutcome::Updated { delta } => (Action::UPDATED, delta),
            UpdateOutcome::SkippedNoReward => (Action::SKIPPED, 0.0),
        };
        let hold = u32::from(self.realtime && f.emg_age > self.stale_ticks);
        st.held_stale += u64::from(hold);
        out.send(Action {
            header: tick.header(),
            a: act.a,
            mu: act.mu,
            sigma: act.sigma,
            delta,
            update,
            hold,
            reward_source: reward.map_or(u32::MAX, |r| r.source),
            reward_generation: reward.map_or(u32::MAX, |r| r.generation),
            h: model.map_or(0.0, |m| m.h),
            h_known: model.map_or(0.0, |m| m.known),
        })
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
