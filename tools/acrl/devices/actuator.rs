//! What moves the arm's joint: the simulated one (its model kept in the arm's saved state) or
//! a Dynamixel servo, behind one interface the arm role drives the same way.

use super::dynamixel::DynamixelArm;
use super::report::{DeviceFault, ServoReport};
use super::{DeviceError, HOME_TOLERANCE, seconds};
use acrl_arm::ArmModel;
use acrl_shared::Config;
use acrl_shared::devices::ArmBackend;

/// The joint's backend.
pub enum Actuator {
    /// The simulated joint.
    Sim,
    /// A servo.
    Servo(Box<Servo>),
}

/// A servo and what went wrong with it.
pub struct Servo {
    arm: DynamixelArm,
    /// Transfers that failed (each one a held tick or a stale angle).
    errors: u64,
    /// Why and at which tick the servo was given up.
    lost: Option<(String, u64)>,
}

impl Actuator {
    /// The joint of `cfg`: for a servo, opened, torqued and (on a first start, with
    /// `devices.dynamixel.home`) moved to `arm.theta_0`; a restarted arm takes the servo
    /// where it stands.
    pub fn open(cfg: &Config, resumed: bool) -> Result<Self, String> {
        let ArmBackend::Dynamixel { path } = &cfg.devices.arm else { return Ok(Self::Sim) };
        let p = &cfg.devices.dynamixel;
        let mut arm = DynamixelArm::open(path, p, &cfg.arm).map_err(|e| e.to_string())?;
        let info = arm.info();
        let (lo, hi) = info.tick_range;
        eprintln!(
            "acrl arm: {} (model {}, firmware {}) id {} on {}, goals within ticks {lo}..={hi}",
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
            eprintln!("acrl arm: homed to {at:.4} rad");
        }
        Ok(Self::Servo(Box::new(Servo { arm, errors: 0, lost: None })))
    }

    /// The angle of tick `k`: the simulated joint's, or the servo's present position (its last
    /// one if this read fails).
    pub fn sense(&mut self, sim: &ArmModel, k: u64) -> f64 {
        match self {
            Self::Sim => sim.theta(),
            Self::Servo(s) => match s.arm.sense() {
                Ok(theta) => theta,
                Err(e) => {
                    s.trouble(&e, k);
                    s.arm.theta()
                }
            },
        }
    }

    /// Applies the increment `a`; false if the servo did not take it (the joint holds).
    pub fn apply(&mut self, sim: &mut ArmModel, a: f64, k: u64) -> bool {
        match self {
            Self::Sim => {
                sim.apply(a);
                true
            }
            Self::Servo(s) => s.arm.apply(a).map_err(|e| s.trouble(&e, k)).is_ok(),
        }
    }

    /// Holds the joint where it was sensed.
    pub fn hold(&mut self, k: u64) {
        if let Self::Servo(s) = self
            && let Err(e) = s.arm.hold()
        {
            s.trouble(&e, k);
        }
    }

    /// The angle the joint has got to after the last tick: a servo is read once more (its
    /// last angle if it is lost or the read fails).
    pub fn final_theta(&mut self, sim: &ArmModel) -> f64 {
        match self {
            Self::Sim => sim.theta(),
            Self::Servo(s) if s.lost.is_some() => s.arm.theta(),
            Self::Servo(s) => s.arm.sense().unwrap_or_else(|_| s.arm.theta()),
        }
    }

    /// True once the servo is given up.
    pub fn lost(&self) -> bool {
        matches!(self, Self::Servo(s) if s.lost.is_some())
    }

    /// Lets the servo go (torque off) and says what became of it.
    pub fn close(self) -> (Option<ServoReport>, DeviceFault) {
        let Self::Servo(s) = self else { return (None, DeviceFault::default()) };
        let Servo { arm, errors, lost } = *s;
        let info = arm.info().clone();
        let torque_off = match arm.close() {
            Ok(()) => true,
            Err(_) if lost.is_some() => {
                eprintln!("acrl arm: the servo is lost: its torque could not be turned off");
                false
            }
            Err(e) => {
                eprintln!("acrl arm: {e}");
                false
            }
        };
        let servo = ServoReport {
            model: info.model_name.to_string(),
            model_number: info.model,
            firmware: info.firmware,
            tick_range: [info.tick_range.0, info.tick_range.1],
            errors,
            torque_off,
        };
        let fault = match lost {
            Some((message, tick)) => {
                DeviceFault { device_fault: Some(message), device_lost_at_tick: Some(tick) }
            }
            None => DeviceFault::default(),
        };
        (Some(servo), fault)
    }
}

impl Servo {
    /// Counts a failed transfer at tick `k`; the first one that gives the servo up is said once.
    fn trouble(&mut self, e: &DeviceError, k: u64) {
        self.errors += 1;
        if !e.is_lost() {
            eprintln!("acrl arm: tick {k}: {e} (holding)");
        } else if self.lost.is_none() {
            eprintln!("acrl arm: {e}: holding, the run ends at tick {k}");
            self.lost = Some((e.message.clone(), k));
        }
    }
}
