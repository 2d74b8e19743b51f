//! A person's keyboard on another host (`acrl feedback --keyboard --connect ENDPOINT`): a ROS 2
//! teacher of the run, as [`crate::teacher`] takes one. It joins the run's Zenoh network at
//! the bridge's endpoint, finds the bridge's subscription to `/feedback` in the ROS 2 graph,
//! publishes each press there as `std_msgs/msg/Float64` with rmw_zenoh's attachment, and keeps
//! the newest `/joint_states` for the person to see. Nothing here touches a terminal.

use crate::arm::decode_joint_state;
use crate::role::{BridgeError, client_config};
use crate::ros2::{self, FLOAT64, JOINT_STATE, NodeTokenParts};
use crate::teacher::FEEDBACK;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

/// The ROS 2 node a remote keyboard announces.
pub const NODE_NAME: &str = "acrl_keyboard";

/// The newest joint state seen: the joints' names and angles, and when it came.
#[derive(Debug, Clone)]
pub struct JointsSeen {
    pub names: Vec<String>,
    pub theta: Vec<f64>,
    pub at: Instant,
}

/// A keyboard's presses onto a run's `/feedback`, over Zenoh.
pub struct RemoteKeyboard {
    session: zenoh::Session,
    publisher: Publisher<'static>,
    _joint_states: Subscriber<()>,
    _tokens: Vec<LivelinessToken>,
    seen: Arc<Mutex<Option<JointsSeen>>>,
    domain: u32,
    gid: [u8; 16],
    sent: u64,
    /// The key expression the presses go on.
    pub key: String,
}

fn lock(s: &Mutex<Option<JointsSeen>>) -> MutexGuard<'_, Option<JointsSeen>> {
    s.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl RemoteKeyboard {
    /// Joins the Zenoh network at `endpoint` (a peer, as the bridge is) in ROS 2 domain
    /// `domain`, and announces the node and its publisher of `/feedback`.
    pub fn open(endpoint: &str, domain: u32) -> Result<Self, BridgeError> {
        let z = zenoh::open(client_config(endpoint)?).wait().map_err(|e| BridgeError::Open(e.to_string()))?;
        let zid = z.zid();
        let declare = |what: &'static str, key: &str, e: zenoh::Error| BridgeError::Declare {
            what,
            key: key.to_string(),
            detail: e.to_string(),
        };
        let key = ros2::topic_keyexpr(domain, FEEDBACK, &FLOAT64);
        let publisher =
            z.declare_publisher(key.clone()).wait().map_err(|e| declare("the publisher", &key, e))?;
        let seen = Arc::new(Mutex::new(None));
        let into = Arc::clone(&seen);
        let states = ros2::topic_keyexpr(domain, crate::arm::JOINT_STATES, &JOINT_STATE);
        let joint_states = z
            .declare_subscriber(states.clone())
            .callback(move |sample| {
                if let Some((names, theta)) = decode_joint_state(&sample.payload().to_bytes()) {
                    *lock(&into) = Some(JointsSeen { names, theta, at: Instant::now() });
                }
            })
            .wait()
            .map_err(|e| declare("the subscriber", &states, e))?;
        let node = NodeTokenParts::of_session(domain, &z, NODE_NAME);
        let tokens = ros2::announce(
            &z,
            [
                node.node_token(),
                node.publisher_token(1, FEEDBACK, &FLOAT64),
                node.subscriber_token(2, crate::arm::JOINT_STATES, &JOINT_STATE),
            ],
        )?;
        Ok(Self {
            session: z,
            publisher,
            _joint_states: joint_states,
            _tokens: tokens,
            seen,
            domain,
            gid: ros2::gid_of(zid.to_le_bytes(), 1),
            sent: 0,
            key,
        })
    }

    /// Whether a subscription to `/feedback` of the presses' type is in the ROS 2 graph now
    /// (a run's bridge with `bridge.feedback`), asking for at most `timeout`.
    pub fn taker_present(&self, timeout: Duration) -> bool {
        let graph = format!("@ros2_lv/{}/**", self.domain);
        let Ok(replies) = self.session.liveliness().get(graph).timeout(timeout).wait() else { return false };
        let wanted = ros2::mangle(FEEDBACK);
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.result() else { continue };
            let parts: Vec<&str> = sample.key_expr().as_str().split('/').collect();
            if parts.len() == 13
                && parts[5] == "MS"
                && parts[9] == wanted
                && parts[10] == ros2::mangle(FLOAT64.dds_name)
                && parts[11] == FLOAT64.hash
            {
                return true;
            }
        }
        false
    }

    /// Publishes a press of value `r_h`, stamped now.
    pub fn press(&mut self, r_h: f64) -> Result<(), BridgeError> {
        let mut payload = Vec::with_capacity(12);
        let mut w = acrl_shared::ros2::cdr::CdrWriter::begin(&mut payload);
        w.float64(r_h);
        self.publisher
            .put(payload)
            .attachment(ros2::attachment(self.sent as i64 + 1, ros2::source_time_ns(), &self.gid))
            .wait()
            .map_err(|e| BridgeError::Publish { key: self.key.clone(), detail: e.to_string() })?;
        self.sent += 1;
        Ok(())
    }

    /// The newest joint state seen, if any.
    pub fn joints(&self) -> Option<JointsSeen> {
        lock(&self.seen).clone()
    }

    /// Leaves the graph and closes the session (what was published is delivered first).
    pub fn close(self) {
        drop(self._tokens);
        let _ = self.session.close().wait();
    }
}
