//! What the devices report at the end of a run, for the roles' results and `summary.json`.

use serde::{Deserialize, Serialize};

/// What became of a Dynamixel servo.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServoReport {
    pub model: String,
    pub model_number: u16,
    pub firmware: u8,
    pub tick_range: [u32; 2],
    pub errors: u64,
    pub torque_off: bool,
}

/// What became of a Nao's joint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct NaoReport {
    /// NAOqi's URL.
    pub url: String,
    pub joint: String,
    /// Calls that failed (each one a held tick or a stale angle).
    pub errors: u64,
    /// Whether the stiffness was turned off at the end.
    pub stiffness_off: bool,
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
