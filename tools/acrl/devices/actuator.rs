//! What moves the arm's joints: the simulated arm (its model kept in the arm's saved state), a
//! Dynamixel servo or a Nao's joint, behind one interface the arm role drives the same way,
//! every joint at once.

use super::dynamixel::DynamixelArm;
use super::nao::NaoArm;
use super::report::{DeviceFault, NaoReport, ServoReport};
use super::{DeviceError, HOME_TOLERANCE, seconds};
use acrl_arm::{JointVec, SimArm};
use acrl_shared::Config;
use acrl_shared::devices::ArmBackend;

/// The joint's backend.
pub enum Actuator {
    /// The simulated joint.
    Sim,
    /// A device: a servo or a robot's joint.
    Device(Box<Device>),
}

/// A hardware joint.
enum Joint {
    Dynamixel(DynamixelArm),
    Nao(NaoArm),
}

/// A hardware joint and what went wrong with it.
pub struct Device {
    joint: Joint,
    /// Transfers that failed (each one a held tick or a stale angle).
    errors: u64,
    /// Why and at which tick the device was given up.
    lost: Option<(String, u64)>,
}

/// What the arm reports of its device.
#[derive(Default)]
pub struct ActuatorReport {
    pub servo: Option<ServoReport>,
    pub nao: Option<NaoReport>,
}

impl Actuator {
    /// The joint of `cfg`: a servo opened, torqued and (on a first start, with
    /// `devices.dynamixel.home`) moved to `arm.theta_0`; a restarted arm takes the servo where
    /// it stands. A Nao's joint is made stiff where it stands.
    pub fn open(cfg: &Config, resumed: bool) -> Result<Self, String> {
        let joint = match &cfg.devices.arm {
            ArmBackend::Sim | ArmBackend::ThreeLink => return Ok(Self::Sim),
            ArmBackend::Dynamixel { path } => {
                let p = &cfg.devices.dynamixel;
                let mut arm = DynamixelArm::open(path, p, p.servo(), &cfg.arm).map_err(|e| e.to_string())?;
                let info = arm.info();
                let (lo, hi) = info.tick_range;
                tracing::info!(
                    "{} (model {}, firmware {}) id {} on {}, goals within ticks {lo}..={hi}",
                    info.model_name,
                    info.model,
                    info.firmware,
                    p.id,
                    path.display()
                );
                if p.home && !resumed {
                    let at = arm
                        .home(cfg.arm.theta_0, HOME_TOLERANCE, seconds(p.home_timeout_s))
                        .map_err(|e| e.to_string())?;
                    tracing::info!("homed to {at:.4} rad");
                }
                Joint::Dynamixel(arm)
            }
            ArmBackend::Nao { url } => {
                let nao = NaoArm::open(url, &cfg.devices.nao, &cfg.arm).map_err(|e| e.to_string())?;
                tracing::info!(
                    "Nao {} through NAOqi at {url}, stiff at theta {:.4} rad",
                    nao.info().joint,
                    nao.theta()
                );
                Joint::Nao(nao)
            }
        };
        Ok(Self::Device(Box::new(Device { joint, errors: 0, lost: None })))
    }

    /// The angles of tick `k`: the simulated arm's, or the device's sensed ones (its last ones
    /// if this read fails).
    pub fn sense(&mut self, sim: &SimArm, k: u64) -> JointVec {
        match self {
            Self::Sim => sim.theta(),
            Self::Device(d) => match d.joint.sense() {
                Ok(theta) => theta,
                Err(e) => {
                    d.trouble(&e, k);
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
            Self::Device(d) => d.joint.apply(a).map_err(|e| d.trouble(&e, k)).is_ok(),
        }
    }

    /// Holds the joint where it was sensed (a Nao gets no command on a held tick).
    pub fn hold(&mut self, k: u64) {
        if let Self::Device(d) = self
            && let Joint::Dynamixel(arm) = &mut d.joint
            && let Err(e) = arm.hold()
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
        let Device { joint, errors, lost } = *d;
        let released = |outcome: Result<(), DeviceError>, what: &str| match outcome {
            Ok(()) => true,
            Err(_) if lost.is_some() => {
                tracing::warn!("the device is lost: its {what} could not be turned off");
                false
            }
            Err(e) => {
                tracing::error!("{e}");
                false
            }
        };
        let report = match joint {
            Joint::Dynamixel(arm) => {
                let info = arm.info().clone();
                let torque_off = released(arm.close(), "torque");
                let servo = ServoReport {
                    model: info.model_name.to_string(),
                    model_number: info.model,
                    firmware: info.firmware,
                    tick_range: [info.tick_range.0, info.tick_range.1],
                    errors,
                    torque_off,
                };
                ActuatorReport { servo: Some(servo), nao: None }
            }
            Joint::Nao(nao) => {
                let info = nao.info().clone();
                let stiffness_off = released(nao.close(), "stiffness");
                let nao = NaoReport { url: info.url, joint: info.joint, errors, stiffness_off };
                ActuatorReport { servo: None, nao: Some(nao) }
            }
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

/// One joint's value as the first lane of a joint vector.
fn first(v: f64) -> JointVec {
    let mut out = JointVec::zeros();
    out[0] = v;
    out
}

impl Joint {
    fn sense(&mut self) -> Result<JointVec, DeviceError> {
        match self {
            Self::Dynamixel(arm) => arm.sense().map(first),
            Self::Nao(nao) => nao.sense().map(first),
        }
    }

    fn apply(&mut self, a: &JointVec) -> Result<JointVec, DeviceError> {
        match self {
            Self::Dynamixel(arm) => arm.apply(a[0]).map(first),
            Self::Nao(nao) => nao.apply(a[0]).map(first),
        }
    }

    fn theta(&self) -> JointVec {
        match self {
            Self::Dynamixel(arm) => first(arm.theta()),
            Self::Nao(nao) => first(nao.theta()),
        }
    }
}

impl Device {
    /// Counts a failed transfer at tick `k`; the first one that gives the device up is said once.
    fn trouble(&mut self, e: &DeviceError, k: u64) {
        self.errors += 1;
        if !e.is_lost() {
            tracing::warn!("tick {k}: {e} (holding)");
        } else if self.lost.is_none() {
            tracing::error!("{e}: holding, the run ends at tick {k}");
            self.lost = Some((e.message.clone(), k));
        }
    }
}
