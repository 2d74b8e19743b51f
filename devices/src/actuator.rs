//! What moves the arm's joints: the simulated arm (its model kept in the arm's saved state), a
//! chain of Dynamixel servos, a Nao's arm or a ros2_control arm, behind one interface the arm
//! role drives the same way, every joint at once.

use super::dynamixel::DynamixelChain;
use super::nao::NaoArm;
use super::report::{ChainServoReport, DeviceFault, NaoReport, Ros2ArmReport, ServoReport};
use super::ros2::Ros2Joints;
use super::{DeviceError, HOME_TOLERANCE, seconds};
use acrl_arm::{JointVec, SimArm};
use acrl_shared::Config;
use acrl_shared::devices::ArmBackend;

/// The joints' backend.
pub enum Actuator {
    /// The simulated joints.
    Sim,
    /// A device: servos or a robot's joints.
    Device(Box<Device>),
}

/// The hardware that moves the joints.
enum Joint {
    Dynamixel(DynamixelChain),
    Nao(NaoArm),
    Ros2(Box<Ros2Joints>),
}

/// The hardware and what went wrong with it.
pub struct Device {
    joint: Joint,
    /// Transfers that failed (each one a held tick or a stale angle).
    errors: u64,
    /// Why and at which tick the device was given up.
    lost: Option<(String, u64)>,
    /// Transfers failed in a row: the first of a streak is said, and its end.
    streak: u64,
    /// The tick whose angles could not be read.
    stale_at: Option<u64>,
}

/// What the arm reports of its device.
#[derive(Default)]
pub struct ActuatorReport {
    pub servo: Option<ServoReport>,
    pub nao: Option<NaoReport>,
    pub ros2: Option<Ros2ArmReport>,
}

impl Actuator {
    /// The joints of `cfg`: the servo of each joint opened, torqued and (on a first start,
    /// with `devices.dynamixel.home`) moved to its `theta_0`; a restarted arm takes the servos
    /// where they stand. A Nao's joints are made stiff where they stand.
    pub fn open(cfg: &Config, resumed: bool) -> Result<Self, DeviceError> {
        let joints = cfg.joints();
        let joint = match &cfg.devices.arm {
            ArmBackend::Sim | ArmBackend::ThreeLink => return Ok(Self::Sim),
            ArmBackend::Dynamixel { path } => {
                let p = &cfg.devices.dynamixel;
                let mut chain = DynamixelChain::open(path, p, &joints)?;
                for info in chain.info() {
                    let (lo, hi) = info.tick_range;
                    tracing::info!(
                        "{} (model {}, firmware {}) id {} on {}: joint {}, goals within ticks {lo}..={hi}",
                        info.model_name,
                        info.model,
                        info.firmware,
                        info.id,
                        path.display(),
                        info.joint
                    );
                }
                if p.home && !resumed {
                    let mut theta_0 = JointVec::zeros();
                    for (t, j) in theta_0.iter_mut().zip(&joints) {
                        *t = j.arm.theta_0;
                    }
                    let at = chain.home(&theta_0, HOME_TOLERANCE, seconds(p.home_timeout_s))?;
                    tracing::info!("homed to {} rad", angles(&at, joints.len()));
                }
                Joint::Dynamixel(chain)
            }
            ArmBackend::Nao { url } => {
                let nao = NaoArm::open(url, &cfg.devices.nao, &joints)?;
                tracing::info!(
                    "Nao {} through NAOqi at {url}, stiff at theta {} rad",
                    nao.info().joints.join(", "),
                    angles(&nao.theta(), joints.len())
                );
                Joint::Nao(nao)
            }
            ArmBackend::Ros2 { controller } => {
                let arm = Ros2Joints::open(controller, &cfg.devices.ros2, &joints)?;
                tracing::info!(
                    "ROS 2 controller {controller} on Zenoh, its joints at theta {} rad",
                    angles(&arm.theta(), joints.len())
                );
                Joint::Ros2(Box::new(arm))
            }
        };
        Ok(Self::Device(Box::new(Device { joint, errors: 0, lost: None, streak: 0, stale_at: None })))
    }

    /// The angles of tick `k`: the simulated arm's, or the device's sensed ones (its last ones
    /// if this read fails).
    pub fn sense(&mut self, sim: &SimArm, k: u64) -> JointVec {
        match self {
            Self::Sim => sim.theta(),
            Self::Device(d) => match d.joint.sense() {
                Ok(theta) => {
                    d.answered(k);
                    theta
                }
                Err(e) => {
                    d.trouble(&e, k);
                    d.stale_at = Some(k);
                    d.joint.theta()
                }
            },
        }
    }

    /// Applies each joint's increment `a`; false if the device did not take them (the joints
    /// hold).
    pub fn apply(&mut self, sim: &mut SimArm, a: &JointVec, k: u64) -> bool {
        match self {
            Self::Sim => {
                sim.apply(a);
                true
            }
            // A goal from an angle too old would move a joint from where it no longer is.
            Self::Device(d) if d.stale_at == Some(k) && matches!(d.joint, Joint::Ros2(_)) => false,
            Self::Device(d) => d.joint.apply(a).map_err(|e| d.trouble(&e, k)).is_ok(),
        }
    }

    /// Holds the joints where they were sensed (a Nao gets no command on a held tick).
    pub fn hold(&mut self, k: u64) {
        if let Self::Device(d) = self
            && let Joint::Dynamixel(chain) = &mut d.joint
            && let Err(e) = chain.hold()
        {
            d.trouble(&e, k);
        }
    }

    /// The angles the joints have got to after the last tick: a device is read once more (its
    /// last angles if it is lost or the read fails).
    pub fn final_theta(&mut self, sim: &SimArm) -> JointVec {
        match self {
            Self::Sim => sim.theta(),
            Self::Device(d) if d.lost.is_some() => d.joint.theta(),
            Self::Device(d) => d.joint.sense().unwrap_or_else(|_| d.joint.theta()),
        }
    }

    /// True once the device is given up.
    pub fn lost(&self) -> bool {
        matches!(self, Self::Device(d) if d.lost.is_some())
    }

    /// Lets the device go (torque or stiffness off) and says what became of it.
    pub fn close(self) -> (ActuatorReport, DeviceFault) {
        let Self::Device(d) = self else { return (ActuatorReport::default(), DeviceFault::default()) };
        let Device { joint, errors, lost, .. } = *d;
        let released = |outcome: Result<(), DeviceError>, what: &str| match outcome {
            Ok(()) => true,
            Err(_) if lost.is_some() => {
                tracing::warn!("the device is lost: {what} could not be turned off");
                false
            }
            Err(e) => {
                tracing::error!("{e}");
                false
            }
        };
        let report = match joint {
            Joint::Dynamixel(chain) => {
                let (infos, (sync_writes, sync_reads)) = (chain.info(), chain.syncs());
                let servos: Vec<ChainServoReport> = infos
                    .into_iter()
                    .zip(chain.close())
                    .map(|(info, outcome)| ChainServoReport {
                        torque_off: released(outcome, &format!("the torque of servo id {}", info.id)),
                        joint: info.joint,
                        id: info.id,
                        model: info.model_name.to_string(),
                        model_number: info.model,
                        firmware: info.firmware,
                        tick_range: [info.tick_range.0, info.tick_range.1],
                    })
                    .collect();
                let torque_off = servos.iter().all(|s| s.torque_off);
                let servo = ServoReport { servos, errors, torque_off, sync_writes, sync_reads };
                ActuatorReport { servo: Some(servo), ..ActuatorReport::default() }
            }
            Joint::Nao(nao) => {
                let info = nao.info().clone();
                let stiffness_off = released(nao.close(), "its stiffness");
                let nao = NaoReport { url: info.url, joints: info.joints, errors, stiffness_off };
                ActuatorReport { nao: Some(nao), ..ActuatorReport::default() }
            }
            Joint::Ros2(arm) => ActuatorReport { ros2: Some(arm.close(errors)), ..ActuatorReport::default() },
        };
        let fault = match lost {
            Some((message, tick)) => {
                DeviceFault { device_fault: Some(message), device_lost_at_tick: Some(tick) }
            }
            None => DeviceFault::default(),
        };
        (report, fault)
    }
}

/// The first `n` angles of `theta`, for the log.
fn angles(theta: &JointVec, n: usize) -> String {
    theta.iter().take(n).map(|t| format!("{t:.4}")).collect::<Vec<_>>().join(", ")
}

impl Joint {
    fn sense(&mut self) -> Result<JointVec, DeviceError> {
        match self {
            Self::Dynamixel(chain) => chain.sense(),
            Self::Nao(nao) => nao.sense(),
            Self::Ros2(arm) => arm.sense(),
        }
    }

    fn apply(&mut self, a: &JointVec) -> Result<JointVec, DeviceError> {
        match self {
            Self::Dynamixel(chain) => chain.apply(a),
            Self::Nao(nao) => nao.apply(a),
            Self::Ros2(arm) => arm.apply(a),
        }
    }

    fn theta(&self) -> JointVec {
        match self {
            Self::Dynamixel(chain) => chain.theta(),
            Self::Nao(nao) => nao.theta(),
            Self::Ros2(arm) => arm.theta(),
        }
    }
}

impl Device {
    /// A transfer at tick `k` went through: the end of a streak of failures is said.
    fn answered(&mut self, k: u64) {
        if self.streak > 0 && self.lost.is_none() {
            tracing::info!("tick {k}: the device answers again after {} failed transfers", self.streak);
        }
        self.streak = 0;
    }

    /// Counts a failed transfer at tick `k`; the first of a streak is said (a lost link fails
    /// every tick until it is back), and the first one that gives the device up, once.
    fn trouble(&mut self, e: &DeviceError, k: u64) {
        self.errors += 1;
        self.streak += 1;
        if !e.is_lost() {
            if self.streak == 1 {
                tracing::warn!("tick {k}: {e} (holding)");
            }
        } else if self.lost.is_none() {
            tracing::error!("{e}: holding, the run ends at tick {k}");
            self.lost = Some((e.message.clone(), k));
        }
    }
}
