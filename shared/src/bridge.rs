//! The `[bridge]` section: whether a run carries its topics to Zenoh (`acrl run --zenoh`), on
//! which endpoints, and under which ROS 2 domain.

use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Where the bridge listens unless told otherwise: Zenoh's default port, on the loopback
/// interface only, so that opening a run to a network is always an explicit setting.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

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
        }
    }
}

impl BridgeParams {
    /// Whether the section says nothing but the defaults (it is then left out of a resolved
    /// configuration, which stays as it was before the bridge existed).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}
