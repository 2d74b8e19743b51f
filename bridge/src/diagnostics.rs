//! Each role's health on ROS 2's `/diagnostics` (`diagnostic_msgs/msg/DiagnosticArray`), as the
//! recording has it: one status per role from the roles' announcements, published when a
//! role's state or process changes and once a second otherwise, as ROS 2's diagnostic
//! aggregators expect. The same, with the run's sources, answers `acrl status --connect`
//! ([`crate::status`]).

use crate::role::BridgeError;
use crate::ros2::{self, DIAGNOSTIC_ARRAY};
use crate::status::{RemoteRole, RemoteStatus, STATUS_SCHEMA, StatusServer};
use acrl_node::ipc::Reader;
use acrl_node::runtime::{RoleError, Session};
use acrl_shared::HumanSource;
use acrl_shared::clock::{now_ns, wall_time_of};
use acrl_shared::messages::RoleStatus;
use acrl_shared::messages::{Sources, reward_source_name};
use acrl_shared::ros2::health::Health;
use acrl_shared::ros2::standard::encode_diagnostics;
use acrl_shared::services::Topic;
use std::time::UNIX_EPOCH;
use zenoh::Wait;
use zenoh::pubsub::Publisher;

/// The ROS 2 topic of the roles' health.
pub const DIAGNOSTICS: &str = "/diagnostics";
/// The publisher's entity number within the bridge's node.
pub const ENTITY: u32 = 3;
/// How often the statuses are published when nothing changes.
const EVERY_NS: u64 = 1_000_000_000;
/// The roles' announcements held between two turns (the status topic is lossy: more are
/// overwritten, never waited for).
const BUFFER: usize = 256;

/// The bridge's publisher of `/diagnostics`.
pub struct Diagnostics {
    statuses: Reader<RoleStatus>,
    health: Health,
    publisher: Publisher<'static>,
    pub key: String,
    gid: [u8; 16],
    buf: Vec<u8>,
    status: StatusServer,
    sources: Reader<Sources>,
    /// The run's status without its roles: its name, mode, steps and sources.
    run: RemoteStatus,
}

impl Diagnostics {
    /// Declares the publisher (the caller announces it in the graph, entity [`ENTITY`]).
    pub fn open(session: &Session, z: &zenoh::Session) -> Result<Self, RoleError> {
        let key = ros2::topic_keyexpr(session.cfg.bridge.domain_id, DIAGNOSTICS, &DIAGNOSTIC_ARRAY);
        let publisher = ros2::lossy_publisher(z, &key)?;
        let cfg = &session.cfg;
        let run = RemoteStatus {
            schema_version: STATUS_SCHEMA,
            run: session.ipc.run().to_string(),
            mode: cfg.run.mode.name().to_string(),
            steps: cfg.run.steps,
            reward: cfg.run.reward.name().to_string(),
            human_feedback: cfg.run.human.name().to_string(),
            roles: Vec::new(),
        };
        Ok(Self {
            statuses: session.ipc.reader(Topic::Status, BUFFER)?,
            health: Health::default(),
            publisher,
            key,
            gid: ros2::gid_of(z.zid().to_le_bytes(), ENTITY),
            buf: Vec::with_capacity(1024),
            status: StatusServer::open(z, session.ipc.run())?,
            sources: session.ipc.reader(Topic::Sources, 4)?,
            run,
        })
    }

    /// Takes the announcements since the last turn and publishes the statuses if a role changed
    /// or a second has passed; returns whether it published.
    pub fn publish(&mut self) -> Result<bool, RoleError> {
        let mut changed = false;
        while let Some(s) = self.statuses.receive()? {
            changed |= self.health.update(&s);
        }
        while let Some(s) = self.sources.receive()? {
            self.run.reward = reward_source_name(s.reward_source).to_string();
            self.run.human_feedback =
                HumanSource::from_code(s.human_source).map_or("?", HumanSource::name).into();
            changed = true;
        }
        let now = now_ns();
        let due = now.saturating_sub(self.health.published_ns) >= EVERY_NS;
        if !(changed || due) {
            return Ok(false);
        }
        // The answer to `acrl status --connect`, as fresh as the statuses.
        self.run.roles = self
            .health
            .roles()
            .map(|(role, s, restarts)| RemoteRole {
                role: role.name().to_string(),
                pid: s.pid,
                generation: s.generation,
                restarts,
                state: Health::state_name(s.state).to_string(),
                tick: s.tick,
            })
            .collect();
        self.status.set(&self.run);
        let statuses = self.health.statuses();
        if statuses.is_empty() {
            return Ok(false);
        }
        self.health.published_ns = now;
        self.health.published += 1;
        let wall_ns = wall_time_of(now).duration_since(UNIX_EPOCH).unwrap_or_default().as_nanos() as u64;
        self.buf.clear();
        encode_diagnostics(&mut self.buf, wall_ns, &statuses);
        let attachment = ros2::attachment(i64::from(self.health.published), wall_ns as i64, &self.gid);
        self.publisher
            .put(self.buf.as_slice())
            .attachment(attachment)
            .wait()
            .map_err(|e| BridgeError::Publish { key: self.key.clone(), detail: e.to_string() })?;
        Ok(true)
    }
}
