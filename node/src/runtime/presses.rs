//! A person's live presses on the feedback topic: each due on the next tick, stamped with the
//! moment it was made, numbered by a sequence that outlives the process. The keyboard sends
//! them, and the bridge for a teacher on ROS 2; one of the two at a time, as they continue one
//! sequence.

use super::error::RoleError;
use super::sequence::Sequence;
use super::session::Session;
use crate::ipc::Outbox;
use acrl_shared::clock::now_ns;
use acrl_shared::messages::{Header, HumanFeedback};
use acrl_shared::services::Topic;

/// The sequence of a person's presses in the run's state folder (`state/keyboard.state`),
/// above what the simulated teacher sent before and what an earlier process of the person's
/// sent: the reward process and the recorder take every press of a person who left and came
/// back.
pub const SEQUENCE: &str = "keyboard";

/// Sends a person's presses.
pub struct Presses {
    out: Outbox<HumanFeedback>,
    seq: Sequence,
    generation: u32,
    /// Who presses: [`HumanFeedback::KEYBOARD`] or [`HumanFeedback::REMOTE`].
    source: u32,
    last_sent_ns: Option<u64>,
}

impl Presses {
    /// Opens the feedback topic for presses of `generation`, numbered from the saved sequence or
    /// from `at_least`, whichever is higher: the receivers take a message only above the last
    /// `seq` they saw of its generation.
    pub fn open(session: &Session, generation: u32, at_least: u64, source: u32) -> Result<Self, RoleError> {
        let seq = Sequence::open(session, SEQUENCE, at_least)?;
        let out = session.ipc.outbox::<HumanFeedback>(Topic::Feedback)?;
        Ok(Self { out, seq, generation, source, last_sent_ns: None })
    }

    /// Sends a live press of `value` for `joint` (or every joint) made at `t_press_ns`, and wakes
    /// the reward process.
    pub fn press(&mut self, value: f64, joint: u32, t_press_ns: u64) -> Result<(), RoleError> {
        let header = Header::new(self.seq.take()?, t_press_ns, now_ns());
        self.last_sent_ns = Some(header.t_pub_ns);
        self.out.send(HumanFeedback {
            header,
            due_tick: HumanFeedback::NEXT_TICK,
            value,
            kind: HumanFeedback::PRESS,
            source: self.source,
            generation: self.generation,
            joint,
        })?;
        Ok(())
    }

    /// When the last press was sent.
    pub fn last_sent_ns(&self) -> Option<u64> {
        self.last_sent_ns
    }

    /// Sends the next presses in `generation`: the one the supervisor announces for the run's
    /// feedback after a swap.
    pub fn set_generation(&mut self, generation: u32) {
        self.generation = generation;
    }
}
