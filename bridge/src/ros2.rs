//! rmw_zenoh's conventions, so that ROS 2 on another host (`RMW_IMPLEMENTATION=rmw_zenoh_cpp`)
//! sees what the bridge publishes: a topic's key expression, the liveliness tokens that put its
//! node and publishers in the ROS 2 graph, and the attachment every sample carries. The formats
//! are those of rmw_zenoh for ROS 2 Jazzy and later (its design document and liveliness code).

use crate::role::BridgeError;
use acrl_shared::ros2::acrl_msgs::Recordable;
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;

/// A ROS 2 message type as rmw_zenoh names it: its DDS name and its type hash (REP 2011).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageType {
    /// The DDS type name, e.g. `sensor_msgs::msg::dds_::JointState_`.
    pub dds_name: &'static str,
    /// The type description hash, `RIHS01_<sha256 hex>`, the same on every distribution that
    /// has type hashes (Jazzy and later) for an unchanged message.
    pub hash: &'static str,
}

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: MessageType = MessageType {
    dds_name: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};

/// `diagnostic_msgs/msg/DiagnosticArray`: each role's health on `/diagnostics`.
pub const DIAGNOSTIC_ARRAY: MessageType = MessageType {
    dds_name: "diagnostic_msgs::msg::dds_::DiagnosticArray_",
    hash: "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
};

/// `std_msgs/msg/Float64`: a teacher's press on `/feedback`, its value `r_h`.
pub const FLOAT64: MessageType = MessageType {
    dds_name: "std_msgs::msg::dds_::Float64_",
    hash: "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a",
};

/// `rcl_interfaces/msg/Log`: the run's log lines on `/rosout`.
pub const LOG: MessageType = MessageType {
    dds_name: "rcl_interfaces::msg::dds_::Log_",
    hash: "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
};

/// `std_msgs/msg/Float64MultiArray`: the goals of a forward position controller.
pub const FLOAT64_MULTI_ARRAY: MessageType = MessageType {
    dds_name: "std_msgs::msg::dds_::Float64MultiArray_",
    hash: "RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f",
};

/// The `acrl_msgs` type of payload `T` (the recording's message types, `ros2/acrl_msgs`).
pub const fn acrl_msgs_type<T: Recordable>() -> MessageType {
    MessageType { dds_name: T::DDS_NAME, hash: T::TYPE_HASH }
}

/// The publisher QoS in a liveliness token: reliable, volatile, keep last 10, as ROS 2's
/// default publisher (each field empty where it is rmw_zenoh's default).
pub const DEFAULT_QOS: &str = "::,10:,:,:,,";

/// A name with each `/` written as `%`: a part of a liveliness token holds no `/`.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// The key expression of topic `topic` (`/joint_states`) of type `ty` in domain `domain`:
/// `<domain>/<topic without its slashes>/<type>/<hash>`.
pub fn topic_keyexpr(domain: u32, topic: &str, ty: &MessageType) -> String {
    format!("{domain}/{}/{}/{}", topic.trim_matches('/'), ty.dds_name, ty.hash)
}

/// Who is announcing: the Zenoh session, the node's id within it, and the node.
#[derive(Debug, Clone)]
pub struct NodeTokenParts {
    /// The ROS 2 domain.
    pub domain: u32,
    /// The Zenoh session's id, as Zenoh prints it.
    pub zid: String,
    /// The node's number within the session.
    pub nid: u32,
    /// The node's namespace (`/` for none).
    pub namespace: String,
    /// The node's name.
    pub name: String,
}

impl NodeTokenParts {
    /// Node `name` in the root namespace of domain `domain`, the only node of session `z`.
    pub fn of_session(domain: u32, z: &zenoh::Session, name: &str) -> Self {
        Self { domain, zid: z.zid().to_string(), nid: 0, namespace: "/".into(), name: name.into() }
    }

    /// The part every token of the node starts with, up to its entity number and kind.
    fn prefix(&self, entity: u32, kind: &str) -> String {
        format!(
            "@ros2_lv/{}/{}/{}/{entity}/{kind}/%/{}/{}",
            self.domain,
            self.zid,
            self.nid,
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }

    /// The token of the node itself (`NN`); a node's own entity number is its node number.
    pub fn node_token(&self) -> String {
        self.prefix(self.nid, "NN")
    }

    /// The token of the node's publisher number `entity` on `topic`, of type `ty` (`MP`).
    pub fn publisher_token(&self, entity: u32, topic: &str, ty: &MessageType) -> String {
        format!(
            "{}/{}/{}/{}/{DEFAULT_QOS}",
            self.prefix(entity, "MP"),
            mangle(topic),
            mangle(ty.dds_name),
            mangle(ty.hash)
        )
    }

    /// The token of the node's subscription number `entity` to `topic`, of type `ty` (`MS`),
    /// with the QoS of ROS 2's default subscription.
    pub fn subscriber_token(&self, entity: u32, topic: &str, ty: &MessageType) -> String {
        format!(
            "{}/{}/{}/{}/{DEFAULT_QOS}",
            self.prefix(entity, "MS"),
            mangle(topic),
            mangle(ty.dds_name),
            mangle(ty.hash)
        )
    }
}

/// A publisher on `key` that drops a sample rather than wait on a congested link: what the
/// bridge sends is the newest state, and a slow network must never hold the loop's roles up.
pub fn lossy_publisher(z: &zenoh::Session, key: &str) -> Result<Publisher<'static>, BridgeError> {
    z.declare_publisher(key.to_string()).congestion_control(CongestionControl::Drop).wait().map_err(|e| {
        BridgeError::Declare { what: "the publisher", key: key.to_string(), detail: e.to_string() }
    })
}

/// Subscribes to `topic` in `domain` whatever its type, so that a sample of another type or
/// type hash reaches `take` too, to be refused and counted by name; `take` gets each sample's
/// key expression, payload and rmw_zenoh attachment, on Zenoh's thread.
pub fn subscribe_every_type(
    z: &zenoh::Session,
    domain: u32,
    topic: &str,
    take: impl Fn(&str, &[u8], Option<&[u8]>) + Send + Sync + 'static,
) -> Result<Subscriber<()>, BridgeError> {
    let every_type = format!("{domain}/{}/**", topic.trim_matches('/'));
    z.declare_subscriber(every_type.clone())
        .callback(move |sample| {
            let attachment = sample.attachment().map(|a| a.to_bytes().to_vec());
            take(sample.key_expr().as_str(), &sample.payload().to_bytes(), attachment.as_deref());
        })
        .wait()
        .map_err(|e| BridgeError::Declare { what: "the subscriber", key: every_type, detail: e.to_string() })
}

/// Declares each of `tokens` in the ROS 2 graph; each stays for as long as its handle.
pub fn announce(
    z: &zenoh::Session,
    tokens: impl IntoIterator<Item = String>,
) -> Result<Vec<LivelinessToken>, BridgeError> {
    tokens
        .into_iter()
        .map(|token| {
            z.liveliness().declare_token(token.clone()).wait().map_err(|e| BridgeError::Declare {
                what: "the liveliness token",
                key: token,
                detail: e.to_string(),
            })
        })
        .collect()
}

/// The attachment of a sample, as rmw_zenoh reads it: the publisher's sequence number, the
/// source time (ns since the epoch) and the publisher's 16-byte id, in Zenoh's serialization.
pub fn attachment(seq: i64, source_ns: i64, gid: &[u8; 16]) -> ZBytes {
    zenoh_ext::z_serialize(&(seq, source_ns, *gid))
}

/// The wall clock now, in ns since the epoch: the source time rmw_zenoh's attachment carries.
pub fn source_time_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
}

/// A publisher's 16-byte id: its session's id (16 bytes, of which Zenoh's random ids use the
/// first ones) with the publisher's number in the last four, unique per publisher and stable
/// for its life, which is all a subscriber relies on.
pub fn gid_of(zid: [u8; 16], entity: u32) -> [u8; 16] {
    let mut gid = zid;
    gid[12..].copy_from_slice(&entity.to_le_bytes());
    gid
}

#[cfg(test)]
mod tests {
    use super::*;
    use hiroz_schema::{
        FieldDescription, FieldTypeDescription, TypeDescription, TypeDescriptionMsg, calculate_hash,
    };

    #[test]
    fn joint_states_has_rmw_zenohs_key_expression() {
        assert_eq!(
            topic_keyexpr(0, "/joint_states", &JOINT_STATE),
            "0/joint_states/sensor_msgs::msg::dds_::JointState_/\
             RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert_eq!(
            topic_keyexpr(3, "/arm/joint_states", &JOINT_STATE).split('/').nth(2),
            Some("joint_states")
        );
    }

    /// A field of a type description: its name, REP 2011's type id, a nested type's name.
    fn field(name: &str, type_id: u8, nested: &str) -> FieldDescription {
        FieldDescription {
            name: name.into(),
            field_type: FieldTypeDescription::nested(type_id, nested),
            default_value: String::new(),
        }
    }

    fn rihs01(name: &str, fields: Vec<FieldDescription>, refs: Vec<TypeDescription>) -> String {
        let type_description = TypeDescription { type_name: name.into(), fields };
        calculate_hash(&TypeDescriptionMsg { type_description, referenced_type_descriptions: refs })
            .to_rihs_string()
    }

    #[test]
    fn the_type_hashes_are_rep_2011s_of_the_message_definitions() {
        use hiroz_schema::TypeId;
        let time = TypeDescription {
            type_name: "builtin_interfaces/msg/Time".into(),
            fields: vec![field("sec", TypeId::INT32, ""), field("nanosec", TypeId::UINT32, "")],
        };
        let header = TypeDescription {
            type_name: "std_msgs/msg/Header".into(),
            fields: vec![
                field("stamp", TypeId::NESTED_TYPE, "builtin_interfaces/msg/Time"),
                field("frame_id", TypeId::STRING, ""),
            ],
        };
        // Referenced types in the order of their names, as REP 2011 has them.
        let joint_state = rihs01(
            "sensor_msgs/msg/JointState",
            vec![
                field("header", TypeId::NESTED_TYPE, "std_msgs/msg/Header"),
                field("name", TypeId::STRING_UNBOUNDED_SEQUENCE, ""),
                field("position", TypeId::FLOAT64_UNBOUNDED_SEQUENCE, ""),
                field("velocity", TypeId::FLOAT64_UNBOUNDED_SEQUENCE, ""),
                field("effort", TypeId::FLOAT64_UNBOUNDED_SEQUENCE, ""),
            ],
            vec![time.clone(), header.clone()],
        );
        assert_eq!(joint_state, JOINT_STATE.hash);
        let key_value = TypeDescription {
            type_name: "diagnostic_msgs/msg/KeyValue".into(),
            fields: vec![field("key", TypeId::STRING, ""), field("value", TypeId::STRING, "")],
        };
        let status = TypeDescription {
            type_name: "diagnostic_msgs/msg/DiagnosticStatus".into(),
            fields: vec![
                field("level", TypeId::BYTE, ""),
                field("name", TypeId::STRING, ""),
                field("message", TypeId::STRING, ""),
                field("hardware_id", TypeId::STRING, ""),
                field("values", TypeId::NESTED_TYPE_UNBOUNDED_SEQUENCE, "diagnostic_msgs/msg/KeyValue"),
            ],
        };
        let diagnostics = rihs01(
            "diagnostic_msgs/msg/DiagnosticArray",
            vec![
                field("header", TypeId::NESTED_TYPE, "std_msgs/msg/Header"),
                field(
                    "status",
                    TypeId::NESTED_TYPE_UNBOUNDED_SEQUENCE,
                    "diagnostic_msgs/msg/DiagnosticStatus",
                ),
            ],
            vec![time.clone(), status, key_value, header.clone()],
        );
        assert_eq!(diagnostics, DIAGNOSTIC_ARRAY.hash);
        assert_eq!(
            rihs01("std_msgs/msg/Float64", vec![field("data", TypeId::FLOAT64, "")], vec![]),
            FLOAT64.hash
        );
        let dimension = TypeDescription {
            type_name: "std_msgs/msg/MultiArrayDimension".into(),
            fields: vec![
                field("label", TypeId::STRING, ""),
                field("size", TypeId::UINT32, ""),
                field("stride", TypeId::UINT32, ""),
            ],
        };
        let layout = TypeDescription {
            type_name: "std_msgs/msg/MultiArrayLayout".into(),
            fields: vec![
                field("dim", TypeId::NESTED_TYPE_UNBOUNDED_SEQUENCE, "std_msgs/msg/MultiArrayDimension"),
                field("data_offset", TypeId::UINT32, ""),
            ],
        };
        let multi_array = rihs01(
            "std_msgs/msg/Float64MultiArray",
            vec![
                field("layout", TypeId::NESTED_TYPE, "std_msgs/msg/MultiArrayLayout"),
                field("data", TypeId::FLOAT64_UNBOUNDED_SEQUENCE, ""),
            ],
            vec![dimension, layout],
        );
        assert_eq!(multi_array, FLOAT64_MULTI_ARRAY.hash);
        let log = rihs01(
            "rcl_interfaces/msg/Log",
            vec![
                field("stamp", TypeId::NESTED_TYPE, "builtin_interfaces/msg/Time"),
                field("level", TypeId::UINT8, ""),
                field("name", TypeId::STRING, ""),
                field("msg", TypeId::STRING, ""),
                field("file", TypeId::STRING, ""),
                field("function", TypeId::STRING, ""),
                field("line", TypeId::UINT32, ""),
            ],
            vec![time.clone()],
        );
        assert_eq!(log, LOG.hash);
    }

    #[test]
    fn tokens_have_every_part_and_no_empty_one() {
        let node = NodeTokenParts {
            domain: 0,
            zid: "a1b2".into(),
            nid: 0,
            namespace: "/".into(),
            name: "acrl_bridge".into(),
        };
        assert_eq!(node.node_token(), "@ros2_lv/0/a1b2/0/0/NN/%/%/acrl_bridge");
        let token = node.publisher_token(1, "/joint_states", &JOINT_STATE);
        let parts: Vec<&str> = token.split('/').collect();
        // Admin space, domain, zid, nid, id, kind, enclave, namespace, node, topic, type, hash, QoS.
        assert_eq!(parts.len(), 13, "{token}");
        assert!(parts.iter().all(|p| !p.is_empty()), "{token}");
        assert_eq!((parts[5], parts[9], parts[12]), ("MP", "%joint_states", DEFAULT_QOS));
        let sub = node.subscriber_token(2, "/feedback", &FLOAT64);
        assert_eq!(sub.split('/').nth(5), Some("MS"), "{sub}");
        assert!(sub.contains("/%feedback/std_msgs::msg::dds_::Float64_/RIHS01_705b"), "{sub}");
    }

    #[test]
    fn the_attachment_is_two_integers_and_a_sized_id() {
        let bytes = attachment(7, -1, &[9; 16]).to_bytes().to_vec();
        assert_eq!(&bytes[..8], &7i64.to_le_bytes());
        assert_eq!(&bytes[8..16], &(-1i64).to_le_bytes());
        // The id as a sequence: its length (16, one byte in LEB128), then the bytes.
        assert_eq!(bytes[16], 16);
        assert_eq!(&bytes[17..], &[9; 16]);
    }
}
