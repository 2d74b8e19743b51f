//! A role's state across crashes: serialized after every completed tick into the role's
//! crash-consistent state file (`state/<role>.g<generation>.state`), restored when the role
//! starts. A restarted or swapped-in process (a higher generation) takes over from the newest
//! state of the generations before it.

use super::error::RoleError;
use super::session::Session;
use crate::ipc::IpcError;
use crate::ipc::Outbox;
use acrl_shared::state_file::{StateFile, config_hash};
use iceoryx2::prelude::ZeroCopySend;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::fmt::Debug;
use std::path::{Path, PathBuf};

/// Room for the state to grow beyond its size at the start (live trace lists, pending presses).
const HEADROOM: usize = 64 * 1024;

/// A role's state file.
pub struct Persist {
    file: StateFile,
}

/// The state folder of a run.
pub fn state_dir(run_dir: &Path) -> PathBuf {
    run_dir.join("state")
}

fn file_of(dir: &Path, role: &str, generation: u32) -> PathBuf {
    state_dir(dir).join(format!("{role}.g{generation}.state"))
}

/// Removes the half-made state files (`<role>.g<N>.creating`) of the generations of `role`
/// before `generation`: each was left by a process killed while it created its state file,
/// which never became a state to restore.
fn remove_half_made(dir: &Path, role: &str, generation: u32) {
    let prefix = format!("{role}.g");
    let Ok(entries) = std::fs::read_dir(state_dir(dir)) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let older = name
            .strip_prefix(&prefix)
            .and_then(|n| n.strip_suffix(".creating"))
            .and_then(|g| g.parse::<u32>().ok())
            .is_some_and(|g| g < generation);
        if older {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The generations that have a state file for `role`, newest first.
pub fn generations(dir: &Path, role: &str) -> Vec<u32> {
    let prefix = format!("{role}.g");
    let mut gens: Vec<u32> = std::fs::read_dir(state_dir(dir))
        .map(|d| {
            d.flatten()
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().to_string();
                    name.strip_prefix(&prefix)?.strip_suffix(".state")?.parse().ok()
                })
                .collect()
        })
        .unwrap_or_default();
    gens.sort_unstable_by(|a, b| b.cmp(a));
    gens
}

/// The newest state that a process of this session's role saved in the run and that decodes
/// as `S`, with its generation: what another program on the same role (the simulated teacher
/// before a keyboard) left. `None` if there is none, or none that this build reads.
pub fn newest_saved<S: DeserializeOwned>(session: &Session) -> Option<(u32, S)> {
    let role = session.role;
    let hash = config_hash(&session.cfg.to_toml());
    generations(&session.dir, role.name()).into_iter().find_map(|g| {
        let restored = StateFile::read(&file_of(&session.dir, role.name(), g), role.code(), hash).ok()??;
        Some((g, postcard::from_bytes(&restored.payload).ok()?))
    })
}

impl Persist {
    /// Opens this process's state file and restores the newest state of this generation or,
    /// for a new generation, of the newest earlier one. `initial` sizes the file.
    pub fn open<S: Serialize + DeserializeOwned>(
        ctx: &Session,
        initial: &S,
    ) -> Result<(Self, Option<(u64, S)>), RoleError> {
        let role = ctx.role.name();
        let hash = config_hash(&ctx.cfg.to_toml());
        let mine = file_of(&ctx.dir, role, ctx.generation);
        let codec = |detail: String| RoleError::StateCodec { path: mine.clone(), detail };
        let size =
            postcard::to_stdvec(initial).map_err(|e| codec(format!("cannot encode the state: {e}")))?.len();
        let capacity = 2 * size + HEADROOM;
        remove_half_made(&ctx.dir, role, ctx.generation);
        let (file, restored) = StateFile::open(&mine, ctx.role.code(), hash, capacity, crate::rt::leave)?;
        if let Some(r) = restored {
            let state: S = postcard::from_bytes(&r.payload).map_err(|e| {
                codec(format!("refused: the state does not decode ({e}); delete it, or run with --fresh"))
            })?;
            tracing::info!("resumed from tick {} of {}", r.tick, mine.display());
            return Ok((Self { file }, Some((r.tick, state))));
        }
        // A new generation: take over from the newest earlier one that has a state. That may
        // be another program's (a swap to or from a source of the user's): a state that does
        // not decode as this one's is not taken over, and this process starts fresh.
        for g in generations(&ctx.dir, role).into_iter().filter(|g| *g < ctx.generation) {
            let path = file_of(&ctx.dir, role, g);
            let Some(r) = StateFile::read(&path, ctx.role.code(), hash)? else { continue };
            return match postcard::from_bytes::<S>(&r.payload) {
                Ok(state) => {
                    tracing::info!("resumed from tick {} of {}", r.tick, path.display());
                    Ok((Self { file }, Some((r.tick, state))))
                }
                Err(e) => {
                    tracing::warn!("{}: not this program's state ({e}); starting afresh", path.display());
                    Ok((Self { file }, None))
                }
            };
        }
        Ok((Self { file }, None))
    }

    /// Writes `state` as the state after tick `tick`, encoded straight into the file's slot:
    /// no allocation, no copy.
    pub fn save<S: Serialize>(&mut self, tick: u64, state: &S) -> Result<(), RoleError> {
        self.file
            .write_with(tick, |slot| postcard::to_slice(state, slot).map(|used| used.len()))
            .map_err(RoleError::from)
    }

    /// Takes a checkpoint of the state saved last, which the state file's thread syncs while
    /// the role goes on; returns the tick of the newest checkpoint on the disk: the tick the
    /// role may report as done. Called when the role reports progress, at most every 100 ms.
    pub fn checkpoint(&mut self) -> Option<u64> {
        self.file.checkpoint()
    }

    /// Waits until the state saved last is on the disk: at the role's end.
    pub fn sync(&mut self) -> Result<(), RoleError> {
        self.file.sync().map_err(RoleError::from)
    }
}

/// How many of its last samples a role on the tick's path (features, reward, learner) keeps to
/// send again. A restarted consumer resumes from its state's newest whole slot, which may be a
/// tick older than the last tick it completed (it died while saving that one), while its
/// producer may already be a tick further: three ticks cover the ticks it may need again.
pub const TICK_PATH_RESEND: usize = 3;

/// The last samples a role sent, kept in its state so that a restarted process sends them
/// again. A sample whose consumer was restarting too when it was sent reached nobody, and the
/// publisher's history died with the old process: without this, the loop would wait for it
/// forever. Consumers ignore what they have already processed, so a second copy is harmless.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Sent<T> {
    samples: VecDeque<T>,
    keep: usize,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sent<T> {
    /// Keeps the last `keep` samples.
    pub fn new(keep: usize) -> Self {
        Self { samples: VecDeque::with_capacity(keep + 1), keep }
    }

    /// Sends `sample` on `out` without waking anyone (see [`Outbox::send_quietly`]) and keeps it.
    pub fn send_quietly(&mut self, out: &Outbox<T>, sample: T) -> Result<(), IpcError> {
        if self.samples.len() == self.keep {
            self.samples.pop_front();
        }
        self.samples.push_back(sample);
        out.send_quietly(sample)
    }

    /// Sends `sample` on `out`, wakes its receivers and keeps it.
    pub fn send(&mut self, out: &Outbox<T>, sample: T) -> Result<(), IpcError> {
        self.send_quietly(out, sample)?;
        out.wake();
        Ok(())
    }

    /// Sends the kept samples again, oldest first (a restarted process, once it is ready).
    /// Samples of a group (equal `group`) belong together, and the oldest one may have lost
    /// its first samples to the window, where resending a group in part would be worse than
    /// not at all: with groups, the oldest is left out. `group` gives `None` for ungrouped
    /// samples: all are sent.
    pub fn resend(&self, out: &Outbox<T>, group: impl Fn(&T) -> Option<u64>) -> Result<(), IpcError> {
        let first = self.samples.front().and_then(&group);
        let skip = match first {
            None => 0,
            Some(_) => self.samples.iter().take_while(|s| group(s) == first).count(),
        };
        self.resend_from(out, skip)
    }

    fn resend_from(&self, out: &Outbox<T>, skip: usize) -> Result<(), IpcError> {
        for s in self.samples.iter().skip(skip) {
            out.send_quietly(*s)?;
        }
        out.wake();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_half_made_files_of_older_generations_go_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("acrl-persist-{}", std::process::id()));
        let state = state_dir(&dir);
        std::fs::create_dir_all(&state).unwrap();
        let names = [
            "reward.g0.creating",
            "reward.g1.creating",
            "reward.g2.creating",
            "reward.g1.state",
            "learner.g0.creating",
        ];
        for n in names {
            std::fs::write(state.join(n), b"x").unwrap();
        }
        remove_half_made(&dir, "reward", 2);
        let mut left: Vec<String> = std::fs::read_dir(&state)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .collect();
        left.sort();
        assert_eq!(left, ["learner.g0.creating", "reward.g1.state", "reward.g2.creating"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
