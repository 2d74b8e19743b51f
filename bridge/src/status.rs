//! `acrl status --connect` and `acrl list --connect`: a run's status for another host. The
//! bridge answers a Zenoh query on `acrl/<run>/status` with the roles' newest announcements
//! (as `/diagnostics` has them) and the run's sources, as JSON; a query on `acrl/*/status`
//! finds every bridged run the Zenoh network reaches. Answering only reads: a query can change
//! nothing of the run.

use crate::role::{BridgeError, client_config};
use acrl_shared::status_table::{StatusRow, status_table};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::query::Queryable;

/// The schema of [`RemoteStatus`]'s JSON.
pub const STATUS_SCHEMA: u32 = 1;

/// The key expression a run's bridge answers its status on.
pub fn status_key(run: &str) -> String {
    format!("acrl/{run}/status")
}

/// One role of a run, as its bridge last heard it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RemoteRole {
    pub role: String,
    pub pid: u32,
    pub generation: u32,
    pub restarts: u32,
    pub state: String,
    pub tick: u64,
}

/// A run's status as its bridge answers it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RemoteStatus {
    pub schema_version: u32,
    pub run: String,
    pub mode: String,
    pub steps: u64,
    /// The reward source and the human feedback now (after any swap).
    pub reward: String,
    pub human_feedback: String,
    pub roles: Vec<RemoteRole>,
}

impl RemoteStatus {
    /// The newest tick a role completed (the arm's, the clock of the loop, when it has one).
    pub fn tick(&self) -> u64 {
        self.roles.iter().find(|r| r.role == "arm").or(self.roles.first()).map_or(0, |r| r.tick)
    }

    /// The status as `acrl status` prints a local run's.
    pub fn format(&self, via: &str) -> String {
        let heading = format!(
            "run {} (via {via}): {}, tick {}/{}, reward {}, human feedback {}",
            self.run,
            self.mode,
            self.tick(),
            self.steps,
            self.reward,
            self.human_feedback
        );
        status_table(
            &heading,
            self.roles.iter().map(|r| StatusRow {
                role: &r.role,
                pid: Some(r.pid),
                generation: r.generation,
                restarts: r.restarts,
                state: &r.state,
                tick: r.tick,
            }),
        )
    }
}

/// The bridge's answer to status queries: the newest status, set on each of its turns.
pub struct StatusServer {
    _queryable: Queryable<()>,
    snapshot: Arc<Mutex<Vec<u8>>>,
}

impl StatusServer {
    /// Answers queries on `acrl/<run>/status` from now on.
    pub fn open(z: &zenoh::Session, run: &str) -> Result<Self, BridgeError> {
        let key = status_key(run);
        let snapshot = Arc::new(Mutex::new(Vec::new()));
        let (from, reply_key) = (Arc::clone(&snapshot), key.clone());
        let queryable = z
            .declare_queryable(key.clone())
            .callback(move |query| {
                let bytes = from.lock().unwrap_or_else(|p| p.into_inner()).clone();
                if !bytes.is_empty() {
                    let _ = query.reply(reply_key.clone(), bytes).wait();
                }
            })
            .wait()
            .map_err(|e| BridgeError::Declare { what: "the queryable", key, detail: e.to_string() })?;
        Ok(Self { _queryable: queryable, snapshot })
    }

    /// The status queries are answered with from now on.
    pub fn set(&self, status: &RemoteStatus) {
        if let Ok(json) = serde_json::to_vec(status) {
            *self.snapshot.lock().unwrap_or_else(|p| p.into_inner()) = json;
        }
    }
}

/// The status of run `run` (every run's with `None`) that the bridges reached through
/// `endpoint` answer, asking until one answers or `patience` has passed.
pub fn ask(endpoint: &str, run: Option<&str>, patience: Duration) -> Result<Vec<RemoteStatus>, BridgeError> {
    let z = zenoh::open(client_config(endpoint)?).wait().map_err(|e| BridgeError::Open(e.to_string()))?;
    let selector = status_key(run.unwrap_or("*"));
    let until = Instant::now() + patience;
    let mut found = Vec::new();
    while found.is_empty() && Instant::now() < until {
        let asked = Instant::now();
        let replies = z
            .get(selector.clone())
            .timeout(Duration::from_millis(500))
            .wait()
            .map_err(|e| BridgeError::Publish { key: selector.clone(), detail: e.to_string() })?;
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.result() else { continue };
            if let Ok(status) = serde_json::from_slice::<RemoteStatus>(&sample.payload().to_bytes())
                && status.schema_version == STATUS_SCHEMA
            {
                found.push(status);
            }
        }
        // Not connected yet, or no bridge answered: ask again, at most twice a second.
        if found.is_empty() {
            std::thread::sleep(Duration::from_millis(500).saturating_sub(asked.elapsed()));
        }
    }
    let _ = z.close().wait();
    found.sort_by(|a, b| a.run.cmp(&b.run));
    Ok(found)
}
