//! Joints that ROS 2 moves: a ros2_control arm's forward position controller on Zenoh
//! ([`acrl_bridge::arm`]), behind the interface the arm role drives every device by. Each
//! tick reads the newest angles the controller's `/joint_states` brought and sends the goals
//! of every joint in one message; neither waits for the network. A link that is lost holds
//! the ticks (their angles are too old) until joint states come again: the run goes on.

use super::{DeviceError, FaultKind};
use acrl_arm::{Joint, JointVec};
use acrl_bridge::arm::{Ros2Arm, Ros2ArmError};
use acrl_node::device_report::Ros2ArmReport;
use acrl_shared::devices::Ros2ArmParams;
use acrl_shared::joints::JointSpec;

/// The controller's joints, in the run's joint order (the controller's `joints` order).
pub struct Ros2Joints {
    arm: Ros2Arm,
    joints: Vec<Joint>,
    theta: JointVec,
}

impl From<Ros2ArmError> for DeviceError {
    fn from(e: Ros2ArmError) -> Self {
        let kind = match e {
            Ros2ArmError::Zenoh(_) | Ros2ArmError::NoJointStates { .. } => FaultKind::Unavailable,
            Ros2ArmError::Stale { .. } => FaultKind::NoAnswer,
            Ros2ArmError::Send { .. } => FaultKind::Gone,
        };
        let message = e.to_string();
        if kind == FaultKind::NoAnswer {
            DeviceError::new(kind, message)
        } else {
            DeviceError::lost(kind, message)
        }
    }
}

impl Ros2Joints {
    /// Reaches `controller` as `p` says and waits for the first angles of `joints`.
    ///
    /// The session is opened on a thread of the kernel's ordinary scheduling, so that Zenoh's
    /// threads do not inherit the arm's real-time priority.
    pub fn open(controller: &str, p: &Ros2ArmParams, joints: &[JointSpec]) -> Result<Self, DeviceError> {
        let names: Vec<String> = joints.iter().map(|j| j.name.clone()).collect();
        let (controller_name, params) = (controller.to_string(), p.clone());
        let arm = std::thread::spawn(move || {
            acrl_node::rt::leave();
            Ros2Arm::open(&controller_name, &names, &params)
        })
        .join()
        .map_err(|_| {
            DeviceError::lost(FaultKind::Unavailable, format!("{controller}: the Zenoh thread panicked"))
        })??;
        let mut me = Self {
            arm,
            joints: joints.iter().map(|j| Joint::new(&j.arm)).collect(),
            theta: JointVec::zeros(),
        };
        me.sense()?;
        Ok(me)
    }

    /// The last sensed angles.
    pub fn theta(&self) -> JointVec {
        self.theta
    }

    /// The newest angles, unless one is too old.
    pub fn sense(&mut self) -> Result<JointVec, DeviceError> {
        let n = self.joints.len();
        let mut theta = self.theta;
        self.arm.sense(&mut theta.as_mut_slice()[..n])?;
        self.theta = theta;
        Ok(theta)
    }

    /// Sends each joint toward its last sensed angle plus its increment in `a`, clipped as the
    /// simulated joint clips it. A tick whose angles were too old sends nothing (its sense
    /// failed, and the arm holds).
    pub fn apply(&mut self, a: &JointVec) -> Result<JointVec, DeviceError> {
        let mut goals = JointVec::zeros();
        for (i, j) in self.joints.iter().enumerate() {
            goals[i] = j.command(self.theta[i], a[i]);
        }
        self.arm.command(&goals.as_slice()[..self.joints.len()])?;
        Ok(goals)
    }

    /// What became of the goals and the joint states, the ticks held (`errors`) with them.
    pub fn close(self, errors: u64) -> Ros2ArmReport {
        let report = Ros2ArmReport { errors, ..self.arm.report() };
        self.arm.close();
        report
    }
}
