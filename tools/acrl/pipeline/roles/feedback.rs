//! The `feedback` role with the simulated teacher: it watches each tick's error and sends the
//! presses due on a later tick, then a mark that closes that tick's presses, so the reward of
//! every tick carries exactly the presses due on it, in realtime and in lockstep. No press is
//! due sooner than the teacher's shortest reaction delay (its `lead`, 7 ticks with the paper's
//! parameters) after the tick it saw, so having seen tick `k` it closes tick `k + lead`: the
//! reward of a tick never waits for the teacher's view of the tick before. A restarted
//! teacher presses the same keys.
//!
//! With several joints the teacher watches the first and presses for every joint, or a
//! teacher per joint watches its own and presses for it (`feedback.scope`).
//!
//! A teacher that judges the policy, or asks only where `H` is uncertain, also reads the
//! learner's actions: tick `k` is judged with the action of tick `k - 1`, which moved the arm
//! there and was sent before the arm sensed tick `k`. In lockstep it waits for that action, so
//! it sees what the in-process teacher sees; in realtime it waits at most a tick's period.

use crate::pipeline::results::TeacherResults;
use crate::pipeline::runtime::presses::SEQUENCE;
use crate::pipeline::runtime::sequence::Sequence;
use crate::pipeline::runtime::state::newest_saved;
use crate::pipeline::runtime::tick::Saved;
use crate::pipeline::runtime::{Emit, Ready, RoleError, Session, Tick, TickRole, Wiring};
use acrl_feedback::{ArmTeacher, Ask, SeenAction, Sight};
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{ALL_JOINTS, Action, Header, HumanFeedback, JointState, MAX_JOINTS};
use acrl_shared::services::Topic;
use acrl_shared::{Config, Mode, world};
use serde::{Deserialize, Serialize};

/// How many of its last messages a restarted teacher keeps to send again (whole ticks only):
/// the marks of more ticks than it runs ahead of the loop, and more presses than a person
/// gives in them.
const RESEND: usize = 16;

/// The learner's actions kept for the ticks the teacher has yet to judge: as many as a topic's
/// history, which a teacher swapped in or restarted after a while receives of the joint states
/// and of the actions alike, and steps through before the newest.
const ACTIONS: usize = crate::pipeline::ipc::HISTORY;

/// All the teacher process must not lose.
#[derive(Serialize, Deserialize)]
pub struct FeedbackState {
    teacher: ArmTeacher,
    /// The newest tick closed.
    closed_through: u64,
    /// The next message's sequence number.
    pub(super) seq: u64,
    presses: u64,
    /// The learner's recent actions of every joint as the teacher sees them, by tick, oldest
    /// first.
    actions: Vec<(u64, [SeenAction; MAX_JOINTS])>,
}

impl FeedbackState {
    /// The learner's actions of tick `k`, if they have come.
    fn action(&self, k: u64) -> Option<[SeenAction; MAX_JOINTS]> {
        self.actions.iter().find(|(t, _)| *t == k).map(|(_, a)| *a)
    }
}

/// The simulated teacher.
pub struct TeacherRole {
    cfg: Config,
    generation: u32,
    /// The teacher's messages number from here at least: above a person's presses at the
    /// keyboard earlier in the run (see `sequence`).
    seq_floor: u64,
    lead: u64,
    /// Whether it judges with the learner's actions.
    reads_actions: bool,
    /// In realtime, how long a tick waits for the action of the tick before, ns.
    action_grace_ns: Option<u64>,
}

impl TeacherRole {
    pub fn new(session: &Session) -> Self {
        let cfg = session.cfg.clone();
        let lead = world::teacher(&cfg, 0).lead();
        let reads_actions = cfg.feedback.teacher.judge.needs_action() || cfg.feedback.ask == Ask::Uncertain;
        let action_grace_ns = (cfg.run.mode == Mode::Realtime).then(|| (1e9 / cfg.run.rate_hz) as u64);
        Self {
            cfg,
            generation: session.generation,
            seq_floor: Sequence::saved(session, SEQUENCE),
            lead,
            reads_actions,
            action_grace_ns,
        }
    }

    /// Sends the presses due at `tick`, then the mark that closes it.
    fn close(
        &self,
        st: &mut FeedbackState,
        out: &mut Emit<'_, HumanFeedback>,
        tick: u64,
    ) -> Result<(), RoleError> {
        while let Some(p) = st.teacher.next_due(tick) {
            let joint = p.joint.map_or(ALL_JOINTS, |j| j as u32);
            self.send(st, out, tick, p.press.value, HumanFeedback::PRESS, joint)?;
            st.presses += 1;
        }
        self.send(st, out, tick, 0.0, HumanFeedback::CLOSED, ALL_JOINTS)?;
        st.closed_through = tick;
        Ok(())
    }

    fn send(
        &self,
        st: &mut FeedbackState,
        out: &mut Emit<'_, HumanFeedback>,
        due_tick: u64,
        value: f64,
        kind: u32,
        joint: u32,
    ) -> Result<(), RoleError> {
        let now = now_ns();
        st.seq = st.seq.max(self.seq_floor);
        let header = Header::new(st.seq, now, now);
        st.seq += 1;
        let source = HumanFeedback::TEACHER;
        out.send(HumanFeedback { header, due_tick, value, kind, source, generation: self.generation, joint })
    }
}

impl TickRole for TeacherRole {
    type Ticks = JointState;
    type Reads = Action;
    type Out = HumanFeedback;
    type State = FeedbackState;
    type Results = TeacherResults;
    const OUT: Topic = Topic::Feedback;

    fn wiring(&self) -> Wiring {
        Wiring { reads: self.reads_actions.then_some(Topic::Action), ..Wiring::ahead(RESEND) }
    }

    fn fresh(&self) -> FeedbackState {
        let teacher = world::teacher(&self.cfg, self.cfg.run.seed);
        let actions = Vec::with_capacity(ACTIONS);
        FeedbackState { teacher, closed_through: 0, seq: 0, presses: 0, actions }
    }

    /// Keeps the actions of the ticks from the one before the next to judge on.
    fn take(&mut self, st: &mut FeedbackState, next_tick: u64, a: &Action) {
        let k = a.header.seq;
        if k + 1 < next_tick || st.action(k).is_some() {
            return;
        }
        if st.actions.len() == ACTIONS {
            st.actions.remove(0);
        }
        let seen = std::array::from_fn(|j| world::seen_action(&self.cfg, a.a[j], a.mu[j], a.h_known[j]));
        st.actions.push((k, seen));
    }

    /// With the learner's actions, tick `k` waits for the action of tick `k - 1`.
    fn ready(&self, st: &FeedbackState, tick: &Tick<JointState>) -> Ready {
        if !self.reads_actions || tick.k == 0 || st.action(tick.k - 1).is_some() {
            return Ready::Now;
        }
        Ready::Wait(self.action_grace_ns.map(|g| tick.arrived_ns + g))
    }

    /// Nothing is due before the teacher's first reaction, but those ticks must be closed.
    fn prime(&mut self, st: &mut FeedbackState, out: &mut Emit<'_, HumanFeedback>) -> Result<(), RoleError> {
        for t in 0..self.lead.min(self.cfg.run.steps + 1) {
            self.close(st, out, t)?;
        }
        Ok(())
    }

    fn step(
        &mut self,
        st: &mut FeedbackState,
        tick: &Tick<JointState>,
        out: &mut Emit<'_, HumanFeedback>,
    ) -> Result<(), RoleError> {
        let (k, js) = (tick.k, &tick.sample);
        let action = if self.reads_actions { k.checked_sub(1).and_then(|p| st.action(p)) } else { None };
        let n = (js.joints as usize).clamp(1, MAX_JOINTS);
        let sights: [Sight; MAX_JOINTS] = std::array::from_fn(|j| Sight {
            tick: k,
            theta: js.theta[j],
            target: js.target[j],
            action: action.map(|a| a[j]),
        });
        st.teacher.observe(&sights[..n]);
        st.actions.retain(|(t, _)| *t >= k);
        // Up to the tick after the last, which the reward's end of run waits for; one tick a
        // tick, but never a past one (a teacher started in the middle of a run closes from the
        // tick after the one it sees first).
        for t in (st.closed_through + 1).max(k + 1)..=(k + self.lead).min(self.cfg.run.steps) {
            self.close(st, out, t)?;
        }
        Ok(())
    }

    /// The reward process drops what it holds of the old generation from the first tick it
    /// is sent again on: every message of that tick must come.
    fn resend_group(m: &HumanFeedback) -> Option<u64> {
        Some(m.due_tick)
    }

    fn finish(&mut self, st: &FeedbackState) -> TeacherResults {
        TeacherResults { presses: st.presses, spared: st.teacher.spared() }
    }
}

/// The generation of the newest simulated teacher of the run that saved a state, and the
/// sequence number it would have sent next: a keyboard process that follows it on the feedback
/// topic takes that generation and continues from that number, so the reward process and the
/// recorder, which skip a message whose `seq` they have seen, take its presses. `None` if no
/// teacher has saved a state in this run (or none that this build reads).
pub(super) fn teacher_sequence(session: &Session) -> Option<(u32, u64)> {
    let (g, st) = newest_saved::<Saved<FeedbackState, HumanFeedback>>(session)?;
    Some((g, st.role.seq))
}
