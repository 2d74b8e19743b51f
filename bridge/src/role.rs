//! The `bridge` role: carries the run's joint states to Zenoh as ROS 2's `/joint_states`
//! (`sensor_msgs/msg/JointState`, CDR), announced in the ROS 2 graph by rmw_zenoh's liveliness
//! tokens, so that `ros2 topic echo /joint_states` on another host shows the run.
//!
//! It reads the lossy copy of the joint states that `acrl watch` reads: the arm overwrites
//! what the bridge has not taken, so a slow or absent network never holds the loop up. Zenoh
//! drops what its link cannot carry (congestion control `drop`) rather than block the bridge.
//! Woken by each joint state, it publishes at once; a sample it missed is counted.
//!
//! It publishes each role's health on `/diagnostics` too ([`crate::diagnostics`]) and the
//! run's log lines on `/rosout` ([`crate::rosout`]). With
//! `bridge.feedback` it also takes a teacher's presses from ROS 2's `/feedback`
//! ([`crate::teacher`]), judged and counted on each turn.

use crate::diagnostics::{self, DIAGNOSTICS, Diagnostics};
use crate::inbound::TopicCounts;
use crate::ros2::{self, DIAGNOSTIC_ARRAY, JOINT_STATE, LOG, NodeTokenParts};
use crate::rosout::{self, ROSOUT, RosOut};
use crate::teacher::RemoteTeacher;
use acrl_node::ipc::Reader;
use acrl_node::runtime::reader::{Ending, Next, ReaderRole, Turn};
use acrl_node::runtime::{RoleError, Session};
use acrl_shared::bridge::{BridgeParams, BridgedTopic};
use acrl_shared::clock::{now_ns, wall_time_of};
use acrl_shared::latency::LatencyHistogram;
use acrl_shared::messages::JointState;
use acrl_shared::ros2::standard::encode_joint_state;
use acrl_shared::services::Topic;
use serde::{Deserialize, Serialize};
use std::time::{Duration, UNIX_EPOCH};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;

/// The ROS 2 topic of the joints.
pub const JOINT_STATES: &str = "/joint_states";
/// The topic of the run's joints where a ROS 2 controller's `joint_state_broadcaster` has
/// `/joint_states` already (`--arm ros2:`): the run's own angles must not mix with it.
pub const RUN_JOINT_STATES: &str = "/acrl/joint_states";

/// The topic the bridge publishes the run's joint states on.
pub fn joint_states_topic(cfg: &acrl_shared::Config) -> &'static str {
    match cfg.devices.arm {
        acrl_shared::devices::ArmBackend::Ros2 { .. } => RUN_JOINT_STATES,
        _ => JOINT_STATES,
    }
}
/// The ROS 2 node the bridge announces: its name, in the root namespace.
pub const NODE_NAME: &str = "acrl_bridge";

/// What a restarted bridge goes on from: how many samples it published and missed before.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct BridgeState {
    /// Joint states published on Zenoh.
    pub published: u64,
    /// Joint states overwritten before the bridge took them.
    pub missed: u64,
    /// What became of the samples received on `/feedback`.
    pub feedback: TopicCounts,
    /// Log lines published on `/rosout`, and how far each log file has been.
    pub rosout: u64,
    pub log_offsets: std::collections::BTreeMap<String, u64>,
}

/// What the bridge reports at the end.
#[derive(Debug, Serialize)]
pub struct BridgeResults {
    /// The topic's key expression.
    pub joint_states_key: String,
    /// The key expression of `/diagnostics`.
    pub diagnostics_key: String,
    /// The key expression of `/rosout`, and the log lines published there.
    pub rosout_key: String,
    pub rosout: u64,
    /// Joint states published on Zenoh.
    pub published: u64,
    /// Joint states overwritten before the bridge took them (counted by their ticks).
    pub missed: u64,
    /// The Zenoh session's id, as `ros2` tools show it.
    pub zid: String,
    /// With `bridge.feedback`: the key expression of `/feedback` and what became of its samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback_key: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedback: Option<TopicCounts>,
}

/// Why the bridge could not start.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The Zenoh configuration file does not load (`key` is the setting that names it).
    #[error("{key} {}: {detail}", path.display())]
    ConfigFile { key: &'static str, path: std::path::PathBuf, detail: String },
    /// A setting Zenoh does not take (`path` is Zenoh's key; `listen` and `connect` come
    /// from the `[bridge]` keys of the same names).
    #[error("Zenoh's {path} = {value}: {detail}")]
    Setting { path: &'static str, value: String, detail: String },
    /// The Zenoh session did not open (an endpoint in use, an unreachable peer).
    #[error("cannot open the Zenoh session: {0}")]
    Open(String),
    /// A publisher or a liveliness token could not be declared.
    #[error("cannot declare {what} {key}: {detail}")]
    Declare { what: &'static str, key: String, detail: String },
    /// A sample could not be handed to Zenoh: the session is closed.
    #[error("Zenoh: cannot publish on {key}: {detail}")]
    Publish { key: String, detail: String },
}

impl From<BridgeError> for RoleError {
    fn from(e: BridgeError) -> Self {
        RoleError::Other(Box::new(e))
    }
}

/// The bridge at work.
pub struct Bridge {
    joints: Reader<JointState>,
    publisher: Publisher<'static>,
    /// Kept for the bridge's life: dropping a token takes its entity out of the ROS 2 graph.
    _tokens: Vec<LivelinessToken>,
    diagnostics: Diagnostics,
    rosout: RosOut,
    /// Which of its ROS 2 topics it publishes (`bridge.topics`).
    publishes: Publishes,
    mirror: crate::mirror::Mirror,
    /// With `bridge.feedback`, the teacher on ROS 2.
    teacher: Option<RemoteTeacher>,
    session: zenoh::Session,
    key: String,
    names: Vec<String>,
    gid: [u8; 16],
    /// The tick of the last joint state published.
    last_tick: Option<u64>,
    /// From the arm's sending a joint state to the bridge's taking it (`joint_state-bridge`).
    hop: LatencyHistogram,
    ended: bool,
    buf: Vec<u8>,
}

/// Which of the bridge's own ROS 2 topics it publishes (the `acrl_msgs` ones are the mirror's).
#[derive(Debug, Clone, Copy)]
struct Publishes {
    joint_states: bool,
    diagnostics: bool,
    rosout: bool,
}

/// The Zenoh configuration of the run's `[bridge]` section.
pub fn zenoh_config(p: &BridgeParams) -> Result<zenoh::Config, BridgeError> {
    peer_config("bridge.zenoh_config", &p.listen, &p.connect, p.zenoh_config.as_deref())
}

/// A Zenoh configuration: the file of the user's that setting `key` names, as it is, or a
/// peer on the endpoints given, without multicast scouting (peers are named, not found).
pub fn peer_config(
    key: &'static str,
    listen: &[String],
    connect: &[String],
    file: Option<&std::path::Path>,
) -> Result<zenoh::Config, BridgeError> {
    if let Some(path) = file {
        return zenoh::Config::from_file(path).map_err(|e| BridgeError::ConfigFile {
            key,
            path: path.to_path_buf(),
            detail: e.to_string(),
        });
    }
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, path: &'static str, value: String| {
        c.insert_json5(path, &value).map_err(|e| BridgeError::Setting { path, value, detail: e.to_string() })
    };
    set(&mut c, "mode", "\"peer\"".into())?;
    set(&mut c, "listen/endpoints", json_list(listen))?;
    set(&mut c, "connect/endpoints", json_list(connect))?;
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    Ok(c)
}

/// The variable naming a Zenoh configuration file for the clients of another host (`acrl
/// feedback`, `status`, `list`, `watch` with `--connect`): for TLS or any other setting.
pub const CLIENT_CONFIG_VAR: &str = "ZENOH_CONFIG";

/// The Zenoh configuration of a client that joins a run's network at `endpoint`: the file
/// [`CLIENT_CONFIG_VAR`] names, with `endpoint` as its one connect endpoint, or a plain peer.
pub fn client_config(endpoint: &str) -> Result<zenoh::Config, BridgeError> {
    let endpoints = [endpoint.to_string()];
    let Some(file) = std::env::var_os(CLIENT_CONFIG_VAR) else {
        return peer_config("--connect", &[], &endpoints, None);
    };
    let path = std::path::PathBuf::from(file);
    let mut c = zenoh::Config::from_file(&path).map_err(|e| BridgeError::ConfigFile {
        key: CLIENT_CONFIG_VAR,
        path: path.clone(),
        detail: e.to_string(),
    })?;
    let value = json_list(&endpoints);
    c.insert_json5("connect/endpoints", &value).map_err(|e| BridgeError::Setting {
        path: "connect/endpoints",
        value,
        detail: e.to_string(),
    })?;
    Ok(c)
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("{s:?}")).collect();
    format!("[{}]", quoted.join(","))
}

impl Bridge {
    /// Opens the Zenoh session of the run's `[bridge]` section and announces the node and its
    /// publisher of `/joint_states`.
    pub fn open(session: &Session, st: &BridgeState) -> Result<Self, RoleError> {
        let p = &session.cfg.bridge;
        let z = zenoh::open(zenoh_config(p)?).wait().map_err(|e| BridgeError::Open(e.to_string()))?;
        let zid = z.zid();
        let node = NodeTokenParts::of_session(p.domain_id, &z, NODE_NAME);
        let topic = joint_states_topic(&session.cfg);
        let key = ros2::topic_keyexpr(p.domain_id, topic, &JOINT_STATE);
        let publisher = ros2::lossy_publisher(&z, &key)?;
        let diagnostics = Diagnostics::open(session, &z)?;
        let rosout = RosOut::open(&z, p.domain_id, &session.dir.join("logs"), &st.log_offsets)?;
        let mirror = crate::mirror::Mirror::open(session, &z, p.publishes(BridgedTopic::AcrlMsgs))?;
        let mut announced = vec![node.node_token()];
        let publishes = Publishes {
            joint_states: p.publishes(BridgedTopic::JointStates),
            diagnostics: p.publishes(BridgedTopic::Diagnostics),
            rosout: p.publishes(BridgedTopic::Rosout),
        };
        if publishes.joint_states {
            announced.push(node.publisher_token(1, topic, &JOINT_STATE));
        }
        if publishes.diagnostics {
            announced.push(node.publisher_token(diagnostics::ENTITY, DIAGNOSTICS, &DIAGNOSTIC_ARRAY));
        }
        if publishes.rosout {
            announced.push(node.publisher_token(rosout::ENTITY, ROSOUT, &LOG));
        }
        if p.publishes(BridgedTopic::AcrlMsgs) {
            announced.extend(crate::mirror::Mirror::tokens(&node));
        }
        let teacher = if p.feedback {
            let (teacher, token) = RemoteTeacher::open(session, &z, &node)?;
            announced.push(token);
            tracing::info!("presses from {}", teacher.key);
            Some(teacher)
        } else {
            None
        };
        let tokens = ros2::announce(&z, announced)?;
        tracing::info!("on Zenoh as {zid}: {key}");
        Ok(Self {
            joints: session.ipc.watch_reader(Topic::JointState)?,
            publisher,
            _tokens: tokens,
            diagnostics,
            rosout,
            publishes,
            mirror,
            teacher,
            session: z,
            key,
            names: session.cfg.joints().iter().map(|j| j.name.clone()).collect(),
            gid: ros2::gid_of(zid.to_le_bytes(), 1),
            last_tick: None,
            hop: LatencyHistogram::new(&format!("{}-bridge", Topic::JointState.name())),
            ended: false,
            buf: Vec::with_capacity(512),
        })
    }

    /// Publishes every joint state pending; returns how many.
    fn publish_pending(&mut self, st: &mut BridgeState) -> Result<u64, RoleError> {
        let mut n = 0;
        while let Some(js) = self.joints.receive()? {
            self.mirror.joint_state(&js)?;
            let h = js.header;
            if h.is_warmup() {
                continue;
            }
            if h.is_end() {
                self.ended = true;
                continue;
            }
            if self.last_tick.is_some_and(|t| h.seq <= t) {
                continue;
            }
            self.hop.record(now_ns().saturating_sub(h.t_pub_ns));
            st.missed += self.last_tick.map_or(0, |t| h.seq - t - 1);
            self.last_tick = Some(h.seq);
            if !self.publishes.joint_states {
                continue;
            }
            let wall_ns =
                wall_time_of(h.t_origin_ns).duration_since(UNIX_EPOCH).unwrap_or_default().as_nanos();
            let joints = (js.joints as usize).min(self.names.len());
            self.buf.clear();
            encode_joint_state(
                &mut self.buf,
                wall_ns as u64,
                &self.names[..joints],
                &js.theta[..joints],
                &js.velocity[..joints],
            );
            let attachment = ros2::attachment(st.published as i64 + 1, wall_ns as i64, &self.gid);
            // With congestion control `drop` a put never waits for the network; an error is a
            // closed session, which ends the bridge.
            self.publisher
                .put(self.buf.as_slice())
                .attachment(attachment)
                .wait()
                .map_err(|e| BridgeError::Publish { key: self.key.clone(), detail: e.to_string() })?;
            st.published += 1;
            n += 1;
        }
        Ok(n)
    }
}

impl ReaderRole for Bridge {
    type State = BridgeState;
    type Results = BridgeResults;

    const WOKEN_BY: Topic = Topic::JointState;
    const EVERY: Duration = Duration::from_millis(100);

    fn woken(&mut self, st: &mut BridgeState, stop: bool) -> Result<Turn, RoleError> {
        let n = self.publish_pending(st)?;
        if self.publishes.diagnostics {
            self.diagnostics.publish()?;
        }
        self.mirror.publish()?;
        let lines = st.rosout;
        if self.publishes.rosout {
            self.rosout.publish(&mut st.rosout, &mut st.log_offsets, false)?;
        }
        let before = st.feedback;
        if let Some(teacher) = &mut self.teacher {
            teacher.take(&mut st.feedback)?;
        }
        let changed = n > 0 || st.feedback != before || st.rosout != lines;
        let next = if self.ended || stop { Next::Close } else { Next::Wait };
        Ok(Turn { save: changed.then(|| self.last_tick.unwrap_or(0)), progressed: n > 0, next })
    }

    fn closing(&mut self, st: &mut BridgeState, _wait: &mut dyn FnMut(Duration)) -> Result<(), RoleError> {
        self.publish_pending(st)?;
        if self.publishes.rosout {
            self.rosout.publish(&mut st.rosout, &mut st.log_offsets, true)?;
        }
        Ok(())
    }

    fn finish(self, st: &mut BridgeState) -> Result<Ending<BridgeResults>, RoleError> {
        let zid = self.session.zid().to_string();
        let results = BridgeResults {
            joint_states_key: self.key.clone(),
            diagnostics_key: self.diagnostics.key.clone(),
            rosout_key: self.rosout.key.clone(),
            rosout: st.rosout,
            published: st.published,
            missed: st.missed,
            zid,
            feedback_key: self.teacher.as_ref().map(|t| t.key.clone()),
            feedback: self.teacher.as_ref().map(|_| st.feedback),
        };
        drop(self.teacher);
        let _ = self.session.close().wait();
        Ok(Ending {
            count: st.published,
            save: self.last_tick.unwrap_or(0),
            results,
            hops: vec![self.hop],
            then: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_bridge_is_a_peer_on_loopback_without_scouting() {
        let c = zenoh_config(&BridgeParams::default()).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(c.get_json("listen/endpoints").unwrap().replace(' ', ""), "[\"tcp/127.0.0.1:7447\"]");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
    }

    #[test]
    fn an_endpoint_zenoh_cannot_read_is_refused_naming_it() {
        let p = BridgeParams { listen: vec!["nowhere".into()], ..BridgeParams::default() };
        let e = zenoh_config(&p).unwrap_err().to_string();
        assert!(e.contains("listen/endpoints") && e.contains("nowhere"), "{e}");
        let missing =
            BridgeParams { zenoh_config: Some("/no/such/zenoh.json5".into()), ..BridgeParams::default() };
        let e = zenoh_config(&missing).unwrap_err().to_string();
        assert!(e.starts_with("bridge.zenoh_config /no/such/zenoh.json5"), "{e}");
    }
}
