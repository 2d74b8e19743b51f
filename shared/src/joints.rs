//! The joints of a run. Without a `[[joints]]` table a run has the paper's one joint, the
//! elbow of `[arm]`, `[target]` and `[emg]`. With one, each entry is a joint in order; a key it
//! does not give is taken from those sections, so a joint names only what is its own: its
//! name, its limits and start, its target trajectory, the EMG channels that drive it and, on a
//! servo chain, its servo.

use acrl_arm::{ArmParams, TrajectoryParams};
use acrl_emg::ChannelGroup;
use serde::{Deserialize, Serialize};

/// The most joints a run may have.
pub use acrl_arm::MAX_JOINTS;

/// The name of the paper's one joint, unless a device names it.
pub const PAPER_JOINT: &str = "elbow";

/// One `[[joints]]` entry as written: every key but the name may be left to the sections.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointEntry {
    /// The joint's name (in `/joint_states`; on a Nao, NAOqi's name of the joint).
    pub name: String,
    /// Lower limit, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_min: Option<f64>,
    /// Upper limit, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_max: Option<f64>,
    /// The angle at tick 0, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_0: Option<f64>,
    /// The largest increment per tick, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// The joint's target trajectory; keys left out come from `[target]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetEntry>,
    /// The flexor channels of the joint's EMG control signal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flexors: Option<Vec<usize>>,
    /// The extensor channels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extensors: Option<Vec<usize>>,
    /// The joint's Dynamixel servo on a chain; keys left out come from `[devices.dynamixel]`
    /// (the id: the joint's place in the chain, from 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub servo: Option<ServoEntry>,
}

/// A joint's target trajectory as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetEntry {
    /// The retracted angle, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low: Option<f64>,
    /// The reached angle, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub high: Option<f64>,
    /// One reach and retract, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period_s: Option<f64>,
    /// Each move, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transition_s: Option<f64>,
    /// How much later than the run's clock the trajectory runs, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase_s: Option<f64>,
}

/// A joint's servo on a Dynamixel chain as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoEntry {
    /// The servo's id on the bus.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u8>,
    /// 1 if the angle grows with the tick count, -1 if the servo is mounted the other way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<i8>,
    /// The tick at 0 rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zero_tick: Option<u32>,
}

/// A joint as a run uses it, every key resolved.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// Its name.
    pub name: String,
    /// Its limits, start and step (and the arm's other settings).
    pub arm: ArmParams,
    /// Its target trajectory.
    pub target: TrajectoryParams,
    /// The channels of its EMG control signal.
    pub channels: ChannelGroup,
    /// Its servo on a Dynamixel bus.
    pub servo: Servo,
}

/// A joint's Dynamixel servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Servo {
    /// Its id on the bus.
    pub id: u8,
    /// 1 or -1.
    pub direction: i8,
    /// The tick at 0 rad.
    pub zero_tick: u32,
}

impl JointEntry {
    /// The joint resolved against the sections' values; `place` is its index among the joints.
    pub fn resolve(
        &self,
        place: usize,
        arm: &ArmParams,
        target: &TrajectoryParams,
        channels: &ChannelGroup,
        servo: &Servo,
    ) -> JointSpec {
        let t = self.target.clone().unwrap_or_default();
        let s = self.servo.clone().unwrap_or_default();
        JointSpec {
            name: self.name.clone(),
            arm: ArmParams {
                theta_min: self.theta_min.unwrap_or(arm.theta_min),
                theta_max: self.theta_max.unwrap_or(arm.theta_max),
                theta_0: self.theta_0.unwrap_or(arm.theta_0),
                max_step: self.max_step.unwrap_or(arm.max_step),
                ..arm.clone()
            },
            target: TrajectoryParams {
                low: t.low.unwrap_or(target.low),
                high: t.high.unwrap_or(target.high),
                period_s: t.period_s.unwrap_or(target.period_s),
                transition_s: t.transition_s.unwrap_or(target.transition_s),
                phase_s: t.phase_s.unwrap_or(target.phase_s),
            },
            channels: ChannelGroup {
                flexors: self.flexors.clone().unwrap_or_else(|| channels.flexors.clone()),
                extensors: self.extensors.clone().unwrap_or_else(|| channels.extensors.clone()),
            },
            servo: Servo {
                id: s.id.unwrap_or(u8::try_from(place + 1).unwrap_or(u8::MAX)),
                direction: s.direction.unwrap_or(servo.direction),
                zero_tick: s.zero_tick.unwrap_or(servo.zero_tick),
            },
        }
    }
}

/// Each joint's values, as one vector per quantity.
pub trait JointTable {
    /// Every joint's arm parameters.
    fn arms(&self) -> Vec<ArmParams>;
    /// Every joint's target trajectory.
    fn trajectories(&self) -> Vec<TrajectoryParams>;
    /// Every joint's channels.
    fn channel_groups(&self) -> Vec<ChannelGroup>;
    /// Every joint's name.
    fn names(&self) -> Vec<String>;
}

impl JointTable for [JointSpec] {
    fn arms(&self) -> Vec<ArmParams> {
        self.iter().map(|j| j.arm.clone()).collect()
    }
    fn trajectories(&self) -> Vec<TrajectoryParams> {
        self.iter().map(|j| j.target.clone()).collect()
    }
    fn channel_groups(&self) -> Vec<ChannelGroup> {
        self.iter().map(|j| j.channels.clone()).collect()
    }
    fn names(&self) -> Vec<String> {
        self.iter().map(|j| j.name.clone()).collect()
    }
}
