//! The feedback topic's message sequence, continued from one feedback process to the next: a
//! person at the keyboard after the simulated teacher, the teacher after a person. The reward
//! process and the recorder skip a message whose `seq` they have seen, so each source numbers
//! its messages above the last one's.

use crate::pipeline::runtime::state::state_dir;
use crate::pipeline::runtime::{RoleError, Session};
use acrl_shared::services::Role;
use acrl_shared::state_file::{StateFile, config_hash};

/// Where the keyboard's message sequence is kept, in the run's state folder.
const SEQUENCE_FILE: &str = "keyboard.state";

/// The feedback topic's message sequence as this keyboard continues it: above what the
/// simulated teacher sent before it and what an earlier keyboard process of the run sent
/// (kept in `state/keyboard.state`), so that the reward process and the recorder, which skip
/// a message whose `seq` they have seen, take every press of a person who left and came back.
pub(super) struct Sequence {
    file: StateFile,
    next: u64,
}

impl Sequence {
    /// The sequence of the run, going on at `at_least` or above.
    pub(super) fn open(ctx: &Session, at_least: u64) -> Result<Self, RoleError> {
        let path = state_dir(&ctx.dir).join(SEQUENCE_FILE);
        let hash = config_hash(&ctx.cfg.to_toml());
        let (file, restored) =
            StateFile::open(&path, Role::Feedback.code(), hash, 8, crate::pipeline::rt::leave)?;
        // The slot's tick is the next number itself, which rises with every write.
        let next = restored.map_or(0, |r| r.tick).max(at_least);
        Ok(Self { file, next })
    }

    /// Takes the next number. It is saved before the message goes out: a crash right after
    /// can leave a gap, never hand a number out twice.
    pub(super) fn take(&mut self) -> Result<u64, RoleError> {
        let seq = self.next;
        self.next += 1;
        self.file.write(self.next, &self.next.to_le_bytes())?;
        Ok(seq)
    }
}

/// The next sequence number of the run's keyboard processes (0 if none has pressed): a
/// simulated teacher that takes over from a keyboard continues above it.
pub(super) fn keyboard_sequence(ctx: &Session) -> u64 {
    let path = state_dir(&ctx.dir).join(SEQUENCE_FILE);
    let hash = config_hash(&ctx.cfg.to_toml());
    StateFile::read(&path, Role::Feedback.code(), hash).ok().flatten().map_or(0, |r| r.tick)
}
