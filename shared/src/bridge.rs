//! The `[bridge]` section: whether a run carries its topics to Zenoh (`acrl run --zenoh`), on
//! which endpoints, under which ROS 2 domain, and whether it takes a teacher's presses from
//! ROS 2's `/feedback`.

use crate::Mode;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where the bridge listens unless told otherwise: Zenoh's default port, on the loopback
/// interface only, so that opening a run to a network is always an explicit setting.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// A ROS 2 topic the bridge can publish.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BridgedTopic {
    /// The joints as `sensor_msgs/msg/JointState` on `/joint_states`.
    JointStates,
    /// Each role's health as `diagnostic_msgs/msg/DiagnosticArray` on `/diagnostics`.
    Diagnostics,
    /// The roles' log lines as `rcl_interfaces/msg/Log` on `/rosout`.
    Rosout,
    /// The joint states, actions and rewards as the recording's `acrl_msgs` messages on
    /// `/acrl/joint_state`, `/acrl/action` and `/acrl/reward`.
    AcrlMsgs,
}

fn default_topics() -> Vec<BridgedTopic> {
    vec![BridgedTopic::JointStates, BridgedTopic::Diagnostics, BridgedTopic::Rosout, BridgedTopic::AcrlMsgs]
}

/// The `[bridge]` section.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeParams {
    /// Whether the run has a bridge role.
    #[serde(default)]
    pub enabled: bool,
    /// The Zenoh endpoints it listens on.
    #[serde(default = "default_listen")]
    pub listen: Vec<String>,
    /// The Zenoh endpoints it connects to (a router, another host's peer).
    #[serde(default)]
    pub connect: Vec<String>,
    /// The ROS 2 domain its topics are in (`ROS_DOMAIN_ID`).
    #[serde(default)]
    pub domain_id: u32,
    /// A Zenoh configuration file (JSON5) to use instead of `listen` and `connect`: for TLS,
    /// access control or any other setting of Zenoh's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zenoh_config: Option<PathBuf>,
    /// The ROS 2 topics it publishes (each announced in the ROS 2 graph): every one by default.
    #[serde(default = "default_topics")]
    pub topics: Vec<BridgedTopic>,
    /// Whether a person's presses come from ROS 2 (`std_msgs/msg/Float64` on `/feedback`, the
    /// value `r_h`), taken as the keyboard's are while the run's feedback is a person's.
    #[serde(default)]
    pub feedback: bool,
    /// A press older than this by its source time is dropped: it was meant for a moment that
    /// has passed (a link that came back after an outage delivers such presses late).
    #[serde(default = "default_max_age_ms")]
    pub feedback_max_age_ms: u64,
}

fn default_max_age_ms() -> u64 {
    2000
}

fn default_listen() -> Vec<String> {
    vec![DEFAULT_LISTEN.to_string()]
}

impl Default for BridgeParams {
    fn default() -> Self {
        Self {
            enabled: false,
            listen: default_listen(),
            connect: Vec::new(),
            domain_id: 0,
            zenoh_config: None,
            topics: default_topics(),
            feedback: false,
            feedback_max_age_ms: default_max_age_ms(),
        }
    }
}

impl BridgeParams {
    /// Whether the section says nothing but the defaults (it is then left out of a resolved
    /// configuration, which stays as it was before the bridge existed).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether it publishes `topic`.
    pub fn publishes(&self, topic: BridgedTopic) -> bool {
        self.topics.contains(&topic)
    }

    /// Whether a person's presses come from ROS 2 through the bridge (no keyboard process then).
    pub fn takes_presses(&self) -> bool {
        self.enabled && self.feedback
    }

    /// Checks the section for a run in `mode`; the error names the key.
    pub fn validate(&self, mode: Mode) -> Result<(), (&'static str, String)> {
        if self.feedback && !self.enabled {
            return Err((
                "feedback",
                "the presses come through the bridge: add --zenoh (bridge.enabled = true)".into(),
            ));
        }
        if self.feedback && mode == Mode::Lockstep {
            return Err((
                "feedback",
                "presses from ROS 2 are a person's, live, which a lockstep run cannot wait for: \
                 use --mode realtime"
                    .into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_topics_are_named_as_the_docs_name_them_and_every_one_by_default() {
        let p: BridgeParams = toml::from_str("topics = [\"joint_states\", \"acrl_msgs\"]").unwrap();
        assert!(p.publishes(BridgedTopic::AcrlMsgs) && !p.publishes(BridgedTopic::Rosout));
        let all = BridgeParams::default();
        assert!(all.publishes(BridgedTopic::Diagnostics) && all.publishes(BridgedTopic::Rosout));
        let e = toml::from_str::<BridgeParams>("topics = [\"tf\"]").unwrap_err().to_string();
        assert!(e.contains("unknown variant `tf`") && e.contains("acrl_msgs"), "{e}");
    }

    #[test]
    fn presses_from_ros2_need_the_bridge_and_a_realtime_run() {
        let p = BridgeParams { feedback: true, ..BridgeParams::default() };
        let (key, problem) = p.validate(Mode::Realtime).unwrap_err();
        assert!(key == "feedback" && problem.contains("--zenoh"), "{problem}");
        let p = BridgeParams { enabled: true, ..p };
        assert!(p.validate(Mode::Lockstep).unwrap_err().1.contains("--mode realtime"));
        assert!(p.validate(Mode::Realtime).is_ok() && p.takes_presses());
        assert!(!BridgeParams { enabled: true, ..BridgeParams::default() }.takes_presses());
    }
}
