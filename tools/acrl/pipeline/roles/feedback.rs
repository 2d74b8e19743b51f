//! The `feedback` role with the simulated teacher: it watches each tick's error and sends the
//! presses due on a later tick, then a mark that closes that tick's presses, so the reward of
//! every tick carries exactly the presses due on it, in realtime and in lockstep. No press is
//! due sooner than the teacher's shortest reaction delay (its `lead`, 7 ticks with the paper's
//! parameters) after the tick it saw, so having seen tick `k` it closes tick `k + lead`: the
//! reward of a tick never waits for the teacher's view of the tick before. A restarted
//! teacher presses the same keys.

use super::sequence::keyboard_sequence;
use crate::pipeline::results::TeacherResults;
use crate::pipeline::runtime::{Emit, RoleError, Session, Tick, TickRole, Wiring};
use acrl_feedback::Teacher;
use acrl_shared::Config;
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{Header, HumanFeedback, JointState};
use acrl_shared::seeds::{Stream, stream_seed};
use acrl_shared::services::Topic;
use serde::{Deserialize, Serialize};

/// How many of its last messages a restarted teacher keeps to send again (whole ticks only):
/// the marks of more ticks than it runs ahead of the loop, and more presses than a person
/// gives in them.
const RESEND: usize = 16;

/// All the teacher process must not lose.
#[derive(Serialize, Deserialize)]
pub struct FeedbackState {
    teacher: Teacher,
    /// The newest tick closed.
    closed_through: u64,
    /// The next message's sequence number.
    pub(super) seq: u64,
    presses: u64,
}

/// The simulated teacher.
pub struct TeacherRole {
    cfg: Config,
    generation: u32,
    /// The teacher's messages number from here at least: above a person's presses at the
    /// keyboard earlier in the run (see `sequence`).
    seq_floor: u64,
    lead: u64,
}

impl TeacherRole {
    pub fn new(session: &Session) -> Self {
        let cfg = session.cfg.clone();
        let lead = Teacher::new(&cfg.feedback, cfg.run.rate_hz, 0).lead();
        Self { cfg, generation: session.generation, seq_floor: keyboard_sequence(session), lead }
    }

    /// Sends the presses due at `tick`, then the mark that closes it.
    fn close(
        &self,
        st: &mut FeedbackState,
        out: &mut Emit<'_, HumanFeedback>,
        tick: u64,
    ) -> Result<(), RoleError> {
        while let Some(p) = st.teacher.next_due(tick) {
            self.send(st, out, tick, p.value, HumanFeedback::PRESS)?;
            st.presses += 1;
        }
        self.send(st, out, tick, 0.0, HumanFeedback::CLOSED)?;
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
    ) -> Result<(), RoleError> {
        let now = now_ns();
        st.seq = st.seq.max(self.seq_floor);
        let header = Header::new(st.seq, now, now);
        st.seq += 1;
        let source = HumanFeedback::TEACHER;
        out.send(HumanFeedback {
            header,
            due_tick,
            value,
            kind,
            source,
            generation: self.generation,
            joint: acrl_shared::messages::ALL_JOINTS,
        })
    }
}

impl TickRole for TeacherRole {
    type Ticks = JointState;
    type Reads = JointState;
    type Out = HumanFeedback;
    type State = FeedbackState;
    type Results = TeacherResults;
    const OUT: Topic = Topic::Feedback;

    fn wiring(&self) -> Wiring {
        Wiring::ahead(RESEND)
    }

    fn fresh(&self) -> FeedbackState {
        let teacher = Teacher::new(
            &self.cfg.feedback,
            self.cfg.run.rate_hz,
            stream_seed(self.cfg.run.seed, Stream::Teacher),
        );
        FeedbackState { teacher, closed_through: 0, seq: 0, presses: 0 }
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
        st.teacher.observe(k, js.theta[0] - js.target[0]);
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
        TeacherResults { presses: st.presses }
    }
}
