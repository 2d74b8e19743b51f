//! A topic's message sequence continued from one kind of process to another on the same
//! topic (the feedback topic: a person at the keyboard after the simulated teacher, the
//! teacher after a person). Receivers skip a message whose `seq` they have seen, so each
//! process numbers its messages above the last one's; a process whose own state file does not
//! hold the number (the keyboard keeps no tick state) keeps it here, in `state/<name>.state`.

use super::error::RoleError;
use super::session::Session;
use super::state::state_dir;
use acrl_shared::state_file::{StateFile, config_hash};
use std::path::PathBuf;

/// A message sequence kept in the run's state folder.
pub struct Sequence {
    file: StateFile,
    next: u64,
}

fn path_of(session: &Session, name: &str) -> PathBuf {
    state_dir(&session.dir).join(format!("{name}.state"))
}

impl Sequence {
    /// The sequence `name` of this role in the run, going on at `at_least` or above.
    pub fn open(session: &Session, name: &str, at_least: u64) -> Result<Self, RoleError> {
        let hash = config_hash(&session.cfg.to_toml());
        let (file, restored) =
            StateFile::open(&path_of(session, name), session.role.code(), hash, 8, crate::rt::leave)?;
        // The slot's tick is the next number itself, which rises with every write.
        let next = restored.map_or(0, |r| r.tick).max(at_least);
        Ok(Self { file, next })
    }

    /// The next number of sequence `name` of this role in the run (0 if nothing was taken):
    /// another kind of process that takes over the topic continues above it.
    pub fn saved(session: &Session, name: &str) -> u64 {
        let hash = config_hash(&session.cfg.to_toml());
        StateFile::read(&path_of(session, name), session.role.code(), hash)
            .ok()
            .flatten()
            .map_or(0, |r| r.tick)
    }

    /// Takes the next number. It is saved before the message goes out: a crash right after
    /// can leave a gap, never hand a number out twice.
    pub fn take(&mut self) -> Result<u64, RoleError> {
        let seq = self.next;
        self.next += 1;
        self.file.write(self.next, &self.next.to_le_bytes())?;
        Ok(seq)
    }
}
