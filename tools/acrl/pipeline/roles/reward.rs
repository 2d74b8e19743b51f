//! The `reward` role: each tick's reward of every joint from the joint state and, for the human
//! conditions, the presses due on that tick (each for one joint or for all), smeared by each
//! joint's decayed human trace (or as they are, for the learner's window credit). In lockstep with the simulated teacher it waits until the teacher
//! has closed the tick, so every press lands on the same tick as in the in-process experiment.
//! A process of a newer generation (a restart, or a hot swap to another source) takes over its
//! state.

use crate::pipeline::results::RewardResults;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Tick, TickRole, Wiring};
use acrl_arm::JointVec;
use acrl_reward::{HumanTrace, RewardParams, RewardSource};
use acrl_shared::messages::{ALL_JOINTS, HumanFeedback, JointState, MAX_JOINTS, Reward, Sources};
use acrl_shared::services::Topic;
use acrl_shared::{Config, HumanSource, Mode};
use serde::{Deserialize, Serialize};

/// A press received and not yet due.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct Pending {
    due: u64,
    value: f64,
    /// The joint it is about, or [`ALL_JOINTS`].
    joint: u32,
}

/// The human traces and the presses not yet due: all the reward source must not lose.
#[derive(Serialize, Deserialize)]
pub struct RewardState {
    /// One trace per joint.
    traces: Vec<HumanTrace>,
    /// Presses received and not yet due.
    presses: Vec<Pending>,
    /// Every press due at or before this tick has arrived (the teacher's marks).
    closed_through: Option<u64>,
    /// What the feedback process before the newest had closed: a newer process (a teacher of
    /// the user's that steps recent ticks again) sends again presses due up to there, and those
    /// of ticks already rewarded are not counted twice.
    closed_before: Option<u64>,
    /// The newest feedback message taken: `(generation, seq)`.
    feedback_seen: Option<(u32, u64)>,
    presses_used: u64,
}

impl RewardState {
    /// Takes one feedback message; `next_tick` is the next tick to reward. Messages of an
    /// older generation than one already seen are ignored; when a newer generation (a
    /// restarted or swapped-in feedback process) starts, the presses it will send again are
    /// dropped from the older one, and those it sends again for ticks already rewarded are
    /// not taken.
    fn take(&mut self, f: &HumanFeedback, next_tick: u64) {
        match self.feedback_seen {
            Some((g, s)) if f.generation < g || (f.generation == g && f.header.seq <= s) => return,
            Some((g, _)) if f.generation > g => {
                self.presses.retain(|p| p.due < f.due_tick || p.due == HumanFeedback::NEXT_TICK);
                self.closed_before = self.closed_through.take().max(self.closed_before);
            }
            _ => {}
        }
        let rewarded = f.due_tick < next_tick && self.closed_before.is_some_and(|c| f.due_tick <= c);
        if f.kind == HumanFeedback::PRESS && f.due_tick != HumanFeedback::NEXT_TICK && rewarded {
            self.feedback_seen = Some((f.generation, f.header.seq));
            return;
        }
        self.feedback_seen = Some((f.generation, f.header.seq));
        match f.kind {
            HumanFeedback::PRESS => {
                self.presses.push(Pending { due: f.due_tick, value: f.value, joint: f.joint })
            }
            HumanFeedback::CLOSED => self.closed_through = self.closed_through.max(Some(f.due_tick)),
            _ => {}
        }
    }

    /// Removes the presses due at or before tick `k` (a live press is due on the next tick)
    /// and sums them per joint, a press for every joint in each; returns the sums and how many
    /// presses there were.
    fn take_due(&mut self, k: u64, joints: usize) -> (JointVec, u32) {
        let mut r_h = JointVec::zeros();
        let mut n = 0u32;
        self.presses.retain(|p| {
            let now = p.due == HumanFeedback::NEXT_TICK || p.due <= k;
            if now {
                for (j, r) in r_h.iter_mut().enumerate().take(joints) {
                    if p.joint == ALL_JOINTS || p.joint as usize == j {
                        *r += p.value;
                    }
                }
                n += 1;
            }
            !now
        });
        (r_h, n)
    }
}

/// The reward role: its source, the one it was started for (a swap) or the config's.
pub struct RewardRole {
    source: RewardSource,
    params: RewardParams,
    lockstep: bool,
    /// Who gives the human feedback now (the supervisor announces swaps).
    human: HumanSource,
    generation: u32,
    /// The decay of the human trace: the paper's, or 0 (the raw presses) for window credit.
    human_decay: f64,
    joints: usize,
}

impl RewardRole {
    pub fn new(cfg: &Config, source: Option<RewardSource>, generation: u32) -> Self {
        Self {
            source: source.unwrap_or(cfg.run.reward),
            params: cfg.reward.clone(),
            lockstep: cfg.run.mode == Mode::Lockstep,
            human: cfg.run.human,
            generation,
            human_decay: acrl_shared::world::human_decay(cfg),
            joints: cfg.joint_count(),
        }
    }
}

impl TickRole for RewardRole {
    type Ticks = JointState;
    type Reads = HumanFeedback;
    type Out = Reward;
    type State = RewardState;
    type Results = RewardResults;
    const OUT: Topic = Topic::Reward;

    fn wiring(&self) -> Wiring {
        Wiring { sources: true, ..Wiring::on_the_path(Topic::JointState, Topic::Feedback) }
    }

    fn fresh(&self) -> RewardState {
        RewardState {
            traces: vec![HumanTrace::default(); self.joints],
            presses: Vec::with_capacity(64),
            closed_through: None,
            closed_before: None,
            feedback_seen: None,
            presses_used: 0,
        }
    }

    fn take(&mut self, st: &mut RewardState, next_tick: u64, f: &HumanFeedback) {
        st.take(f, next_tick);
    }

    fn on_sources(&mut self, s: &Sources) {
        self.human = HumanSource::from_code(s.human_source).unwrap_or(self.human);
    }

    /// In lockstep with the simulated teacher a tick waits for the teacher's mark closing it.
    fn ready(&self, st: &RewardState, tick: &Tick<JointState>) -> Ready {
        let marks_due = self.lockstep && self.human == HumanSource::Teacher;
        if marks_due && st.closed_through.is_none_or(|c| c < tick.k) { Ready::Wait(None) } else { Ready::Now }
    }

    fn step(
        &mut self,
        st: &mut RewardState,
        tick: &Tick<JointState>,
        out: &mut Emit<'_, Reward>,
    ) -> Result<(), RoleError> {
        let js = &tick.sample;
        let (r_h, n) = st.take_due(tick.k, self.joints);
        st.presses_used += u64::from(n);
        let mut r = Reward {
            header: tick.header(),
            presses: n,
            source: u32::from(self.source.code()),
            generation: self.generation,
            joints: self.joints as u32,
            ..Reward::default()
        };
        for j in 0..self.joints.min(MAX_JOINTS) {
            let h = st.traces[j].tick(self.human_decay, r_h[j]);
            let parts = self.source.reward(&self.params, js.theta[j], js.target[j], h);
            (r.total[j], r.env[j], r.human[j]) = (parts.total, parts.env, parts.human);
        }
        out.send(r)
    }

    fn finish(&mut self, st: &RewardState) -> RewardResults {
        RewardResults { presses: st.presses_used, source: self.source.name().to_string() }
    }
}
