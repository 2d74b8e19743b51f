//! What the devices report at the end of a run, for the roles' results and `summary.json`.

use serde::{Deserialize, Serialize};

/// What became of the Dynamixel servos of the joints, on one bus.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServoReport {
    /// Each servo, in the joints' order.
    pub servos: Vec<ChainServoReport>,
    /// Transfers that failed (each one a held tick or stale angles).
    pub errors: u64,
    /// Whether the torque went off on every servo at the end.
    pub torque_off: bool,
    /// Sync Writes of the goals sent (one a tick, applied or held, and one to home).
    pub sync_writes: u64,
    /// Sync Reads of the positions sent (one a tick, and those of homing).
    pub sync_reads: u64,
}

/// What became of one servo of the bus.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChainServoReport {
    /// The joint it moves.
    pub joint: String,
    pub id: u8,
    pub model: String,
    pub model_number: u16,
    pub firmware: u8,
    /// The goals it may be given, ticks: its joint's limits within its own.
    pub tick_range: [u32; 2],
    pub torque_off: bool,
}

/// What became of a Nao's joints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NaoReport {
    /// NAOqi's URL.
    pub url: String,
    /// NAOqi's names of the joints moved, in the joints' order.
    pub joints: Vec<String>,
    /// Calls that failed (each one a held tick or a stale angle).
    pub errors: u64,
    /// Whether the stiffness was turned off at the end.
    pub stiffness_off: bool,
}

/// What became of an arm that ROS 2 drives: the goals sent to its controller and the joint
/// states received from it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Ros2ArmReport {
    /// The forward position controller's name.
    pub controller: String,
    /// The key expressions of its goals and of `/joint_states`.
    pub commands_key: String,
    pub joint_states_key: String,
    /// Goals sent (one an applied tick).
    pub commands: u64,
    /// Joint states taken.
    pub joint_states: u64,
    /// Joint states dropped: of another type or type hash, malformed, delivered twice, or
    /// naming none of the run's joints.
    pub refused: u64,
    pub malformed: u64,
    pub duplicate: u64,
    pub without_joints: u64,
    /// Ticks held because the newest angle was too old (a lost link) or a goal could not go.
    pub errors: u64,
}

/// What became of the EMG taken from another host (`--emg zenoh:TOPIC`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RemoteEmgReport {
    /// The topic and its key expression.
    pub topic: String,
    pub key: String,
    /// Samples (of the 8 channels) taken.
    pub samples: u64,
    /// Messages dropped: of another type or type hash, malformed (not 8 finite numbers a
    /// sample, or no rmw_zenoh attachment), delivered twice, or lost to a full queue.
    pub refused: u64,
    pub malformed: u64,
    pub duplicate: u64,
    pub overflow: u64,
}

/// A device given up during the run: its message (naming it) and the tick it was lost at.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DeviceFault {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_fault: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_lost_at_tick: Option<u64>,
}

/// What a Myo armband streamed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MyoReport {
    pub address: String,
    pub firmware: String,
    pub notifications: u64,
}

/// What a replay played.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplayReport {
    pub source: String,
    pub recorded_samples: u64,
    pub laps: u64,
    pub pace: String,
    pub ended_at_tick: Option<u64>,
}
