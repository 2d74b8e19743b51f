//! The standard ROS 2 messages a recording carries beside the project's own, so that standard
//! panels and tools read it without the `acrl_msgs` definitions: the joint as
//! `sensor_msgs/msg/JointState` on `/joint_states`, each role's health as
//! `diagnostic_msgs/msg/DiagnosticArray` on `/diagnostics`, and the roles' log lines as
//! `rcl_interfaces/msg/Log` on `/rosout`. Each definition is the message's full `ros2msg` text
//! with its dependencies, as ROS 2 writes it into an MCAP file.

use super::cdr::CdrWriter;

/// The separator between a definition and each of its dependencies.
macro_rules! dependency {
    ($name:literal) => {
        concat!(
            "================================================================================\nMSG: ",
            $name,
            "\n"
        )
    };
}

/// `std_msgs/Header` and `builtin_interfaces/Time`, which the messages below depend on.
macro_rules! header_dependencies {
    () => {
        concat!(
            dependency!("std_msgs/Header"),
            "builtin_interfaces/Time stamp\nstring frame_id\n",
            time_dependency!()
        )
    };
}

macro_rules! time_dependency {
    () => {
        concat!(dependency!("builtin_interfaces/Time"), "int32 sec\nuint32 nanosec\n")
    };
}

/// The topic of the joint in the standard message (without the slash).
pub const JOINT_STATES_TOPIC: &str = "joint_states";
/// The topic of the roles' health (without the slash).
pub const DIAGNOSTICS_TOPIC: &str = "diagnostics";
/// The topic of the roles' log lines (without the slash).
pub const ROSOUT_TOPIC: &str = "rosout";

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE_SCHEMA: &str = "sensor_msgs/msg/JointState";
/// Its definition.
pub const JOINT_STATE_ROS2MSG: &str = concat!(
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
    header_dependencies!()
);

/// `diagnostic_msgs/msg/DiagnosticArray`.
pub const DIAGNOSTIC_ARRAY_SCHEMA: &str = "diagnostic_msgs/msg/DiagnosticArray";
/// Its definition.
pub const DIAGNOSTIC_ARRAY_ROS2MSG: &str = concat!(
    "std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n",
    header_dependencies!(),
    dependency!("diagnostic_msgs/DiagnosticStatus"),
    "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n",
    "byte level\nstring name\nstring message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n",
    dependency!("diagnostic_msgs/KeyValue"),
    "string key\nstring value\n"
);

/// `rcl_interfaces/msg/Log`.
pub const LOG_SCHEMA: &str = "rcl_interfaces/msg/Log";
/// Its definition.
pub const LOG_ROS2MSG: &str = concat!(
    "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\n",
    "builtin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line\n",
    time_dependency!()
);

/// A `builtin_interfaces/Time` from nanoseconds.
fn time(w: &mut CdrWriter<'_>, stamp_ns: u64) {
    w.int32((stamp_ns / 1_000_000_000) as i32);
    w.uint32((stamp_ns % 1_000_000_000) as u32);
}

fn header(w: &mut CdrWriter<'_>, stamp_ns: u64, frame_id: &str) {
    time(w, stamp_ns);
    w.string(frame_id);
}

/// Appends a `sensor_msgs/msg/JointState` of joints `names` at `positions` (rad), without
/// velocities or efforts (the pipeline measures neither).
pub fn encode_joint_state(
    out: &mut Vec<u8>,
    stamp_ns: u64,
    names: &[String],
    positions: &[f64],
    velocities: &[f64],
) {
    let mut w = CdrWriter::begin(out);
    header(&mut w, stamp_ns, "");
    w.sequence_len(names.len());
    for name in names {
        w.string(name);
    }
    for values in [positions, velocities] {
        w.sequence_len(values.len());
        for &v in values {
            w.float64(v);
        }
    }
    w.sequence_len(0);
}

/// A `diagnostic_msgs/DiagnosticStatus` level.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum DiagnosticLevel {
    Ok = 0,
    Warn = 1,
    Error = 2,
    Stale = 3,
}

/// One `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnosticStatus {
    pub level: DiagnosticLevel,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    /// `diagnostic_msgs/KeyValue`s.
    pub values: Vec<(String, String)>,
}

/// Appends a `diagnostic_msgs/msg/DiagnosticArray` of `status`.
pub fn encode_diagnostics(out: &mut Vec<u8>, stamp_ns: u64, status: &[DiagnosticStatus]) {
    let mut w = CdrWriter::begin(out);
    header(&mut w, stamp_ns, "");
    w.sequence_len(status.len());
    for s in status {
        w.uint8(s.level as u8);
        w.string(&s.name);
        w.string(&s.message);
        w.string(&s.hardware_id);
        w.sequence_len(s.values.len());
        for (key, value) in &s.values {
            w.string(key);
            w.string(value);
        }
    }
}

/// One `rcl_interfaces/msg/Log`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage<'a> {
    /// Wall-clock time, ns since the Unix epoch.
    pub stamp_ns: u64,
    /// DEBUG 10, INFO 20, WARN 30, ERROR 40, FATAL 50 (the definition's constants).
    pub level: u8,
    /// The logger: the role.
    pub name: &'a str,
    pub msg: &'a str,
    pub file: &'a str,
    pub function: &'a str,
    pub line: u32,
}

/// Appends an `rcl_interfaces/msg/Log`.
pub fn encode_log(out: &mut Vec<u8>, log: &LogMessage<'_>) {
    let mut w = CdrWriter::begin(out);
    time(&mut w, log.stamp_ns);
    w.uint8(log.level);
    w.string(log.name);
    w.string(log.msg);
    w.string(log.file);
    w.string(log.function);
    w.uint32(log.line);
}
