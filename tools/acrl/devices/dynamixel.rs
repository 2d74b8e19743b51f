//! The `arm` role's hardware backend: one joint of a Dynamixel X-series servo in position
//! control, through the `dynamixel2` crate. At start it pings the servo and checks the model,
//! sets Operating Mode 3 with the torque off, and enables the torque; each tick it reads Present
//! Position as the joint angle and writes the learner's increment, applied to that angle and
//! clipped like the simulated joint, as Goal Position. Holding writes the sensed angle back as the
//! goal; closing turns the torque off.
//!
//! Every failure becomes a [`DeviceError`] that names the device and what happened; after
//! `max_failures` failed transfers in a row, an error status that shut the motor down, or the
//! device vanishing, the servo is given up and no more I/O is done: a powered servo keeps its
//! last goal, which is the safe hold.

use super::dynamixel_protocol::{self as dxl, Field, table};
use super::{DeviceError, FaultKind, io_says_gone, seconds, why_not_open};
use acrl_arm::{ArmParams, Joint};
use acrl_shared::devices::DynamixelParams;
use acrl_shared::joints::Servo;
use dynamixel2::{Bus, ReadError, TransferError, WriteError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Joint angle <-> servo position ticks, within the joint limits and the servo's own.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleMap {
    ticks_per_rad: f64,
    zero_tick: f64,
    direction: f64,
    /// The lowest and highest tick a goal may have: the joint limits mapped, intersected with
    /// the servo's position limits.
    tick_min: u32,
    tick_max: u32,
}

impl AngleMap {
    /// The mapping of `servo` on a bus of `p`, goals limited to the joint range of `arm` (and
    /// `0..ticks_per_rev`).
    pub fn new(p: &DynamixelParams, servo: Servo, arm: &ArmParams) -> Self {
        let (a, b) = (p.tick_of(servo, arm.theta_min), p.tick_of(servo, arm.theta_max));
        let top = f64::from(p.ticks_per_rev - 1);
        // Rounded inwards, so that a goal never lies outside the joint range.
        let tick_min = a.min(b).ceil().clamp(0.0, top) as u32;
        let tick_max = a.max(b).floor().clamp(0.0, top) as u32;
        Self {
            ticks_per_rad: f64::from(p.ticks_per_rev) / std::f64::consts::TAU,
            zero_tick: f64::from(servo.zero_tick),
            direction: f64::from(servo.direction),
            tick_min,
            tick_max: tick_max.max(tick_min),
        }
    }

    /// Narrows the goal range to the servo's configured position limits.
    pub fn within(mut self, servo_min: u32, servo_max: u32) -> Self {
        self.tick_min = self.tick_min.max(servo_min);
        self.tick_max = self.tick_max.min(servo_max).max(self.tick_min);
        self
    }

    /// The joint angle of a position (which may lie outside the joint range).
    pub fn angle(&self, tick: i32) -> f64 {
        (f64::from(tick) - self.zero_tick) * self.direction / self.ticks_per_rad
    }

    /// The goal tick of angle `theta`, rounded and clamped to the goal range.
    pub fn tick(&self, theta: f64) -> u32 {
        let t = self.zero_tick + self.direction * theta * self.ticks_per_rad;
        let t = if t.is_finite() { t.round() } else { self.zero_tick };
        t.clamp(f64::from(self.tick_min), f64::from(self.tick_max)) as u32
    }

    /// The goal range in ticks.
    pub fn tick_range(&self) -> (u32, u32) {
        (self.tick_min, self.tick_max)
    }
}

/// What the servo told the backend at start.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoInfo {
    /// The model number.
    pub model: u16,
    /// The model's name.
    pub model_name: &'static str,
    /// The firmware version.
    pub firmware: u8,
    /// The goal range in ticks.
    pub tick_range: (u32, u32),
}

/// One servo joint, opened and torqued.
#[derive(Debug)]
pub struct DynamixelArm {
    bus: Bus<Vec<u8>, Vec<u8>>,
    path: PathBuf,
    id: u8,
    timeout: Duration,
    max_failures: u32,
    /// Failed transfers in a row, of reads (and pings) and of writes apart: a servo that answers
    /// reads but refuses every goal is as lost as a silent one.
    failures: [u32; 2],
    map: AngleMap,
    joint: Joint,
    info: ServoInfo,
    /// The last sensed angle (the base of the next increment and of a hold).
    theta: f64,
    /// Set once the servo is given up.
    lost: Option<DeviceError>,
    torque_on: bool,
}

/// How often homing looks where the servo has got to.
const HOME_POLL: Duration = Duration::from_millis(5);

/// How the servo is named in messages.
fn describe(path: &Path, id: u8) -> String {
    format!("Dynamixel servo id {id} on {}", path.display())
}

impl DynamixelArm {
    /// Opens the bus, pings `servo` and checks it is an X-series model, sets position control
    /// (torque off), the motion profile and the goal to where it stands, then enables the
    /// torque. The first angle is read.
    pub fn open(
        path: &Path,
        p: &DynamixelParams,
        servo: Servo,
        arm: &ArmParams,
    ) -> Result<Self, DeviceError> {
        let who = describe(path, servo.id);
        let bus = Bus::open(path, p.baud).map_err(|e| {
            let why = why_not_open(&e, "adapter");
            DeviceError::lost(
                FaultKind::Unavailable,
                format!("cannot open {} at {} baud: {why}", path.display(), p.baud),
            )
        })?;
        let mut me = Self {
            bus,
            path: path.to_path_buf(),
            id: servo.id,
            timeout: seconds(p.timeout_ms / 1e3),
            max_failures: p.max_failures,
            failures: [0; 2],
            map: AngleMap::new(p, servo, arm),
            joint: Joint::new(arm),
            info: ServoInfo { model: 0, model_name: "", firmware: 0, tick_range: (0, 0) },
            theta: arm.theta_0,
            lost: None,
            torque_on: false,
        };
        me.start(p).map_err(|e| {
            let e = DeviceError::lost(e.kind, format!("{who}: cannot start: {}", e.message));
            me.lost = Some(e.clone());
            e
        })?;
        Ok(me)
    }

    fn start(&mut self, p: &DynamixelParams) -> Result<(), DeviceError> {
        let reply = self.transfer("PING", dxl::instruction::PING, &[], 3)?;
        let model = u16::from_le_bytes([reply[0], reply[1]]);
        let Some(model_name) = dxl::x_series_name(model) else {
            return Err(DeviceError::new(
                FaultKind::Unavailable,
                format!("model number {model} is not an X-series servo (this backend drives X-series only)"),
            ));
        };
        self.info.model = model;
        self.info.model_name = model_name;
        self.info.firmware = reply[2];
        // The EEPROM (operating mode, limits) is writable only with the torque off.
        self.write(table::TORQUE_ENABLE, 0)?;
        if self.read(table::OPERATING_MODE)? != u32::from(dxl::POSITION_CONTROL) {
            self.write(table::OPERATING_MODE, u32::from(dxl::POSITION_CONTROL))?;
        }
        let (lo, hi) = (self.read(table::MIN_POSITION_LIMIT)?, self.read(table::MAX_POSITION_LIMIT)?);
        self.map = self.map.clone().within(lo, hi);
        self.info.tick_range = self.map.tick_range();
        self.write(table::PROFILE_ACCELERATION, p.profile_acceleration)?;
        self.write(table::PROFILE_VELOCITY, p.profile_velocity)?;
        // Enabling the torque must not jump to a goal left over from before.
        let here = self.read(table::PRESENT_POSITION)?;
        self.theta = self.map.angle(here as i32);
        let (lo, hi) = self.map.tick_range();
        self.write(table::GOAL_POSITION, (here as i32).clamp(lo as i32, hi as i32) as u32)?;
        self.write(table::TORQUE_ENABLE, 1)?;
        self.torque_on = true;
        Ok(())
    }

    /// What the servo is.
    pub fn info(&self) -> &ServoInfo {
        &self.info
    }

    /// The angle mapping in use.
    pub fn map(&self) -> &AngleMap {
        &self.map
    }

    /// The last sensed angle.
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// Why the servo was given up, if it was.
    pub fn fault(&self) -> Option<&DeviceError> {
        self.lost.as_ref()
    }

    /// Reads Present Position: the joint angle of this tick.
    pub fn sense(&mut self) -> Result<f64, DeviceError> {
        let tick = self.read(table::PRESENT_POSITION)? as i32;
        self.theta = self.map.angle(tick);
        Ok(self.theta)
    }

    /// Sends the joint toward the last sensed angle plus the increment `a` (clipped to the step
    /// and the joint limits like the simulated joint); returns the goal angle.
    pub fn apply(&mut self, a: f64) -> Result<f64, DeviceError> {
        let goal = self.joint.command(self.theta, a);
        self.write(table::GOAL_POSITION, self.map.tick(goal))?;
        Ok(goal)
    }

    /// Holds: the last sensed angle becomes the goal, so the joint stops where it was sensed.
    pub fn hold(&mut self) -> Result<(), DeviceError> {
        self.write(table::GOAL_POSITION, self.map.tick(self.theta))
    }

    /// Moves to `theta` (within the joint limits) and waits until the servo is within
    /// `tolerance` rad of it, or `timeout` has passed (an error then).
    pub fn home(&mut self, theta: f64, tolerance: f64, timeout: Duration) -> Result<f64, DeviceError> {
        let goal = self.map.tick(theta);
        self.write(table::GOAL_POSITION, goal)?;
        let target = self.map.angle(goal as i32);
        let until = Instant::now() + timeout;
        loop {
            let now = self.sense()?;
            if (now - target).abs() <= tolerance {
                return Ok(now);
            }
            if Instant::now() >= until {
                return Err(DeviceError::new(
                    FaultKind::NoAnswer,
                    format!(
                        "{}: did not reach {target:.4} rad within {timeout:?} (stuck at {now:.4} rad)",
                        describe(&self.path, self.id)
                    ),
                ));
            }
            std::thread::sleep(HOME_POLL);
        }
    }

    /// Turns the torque off (the joint goes limp) and gives the bus up.
    pub fn close(mut self) -> Result<(), DeviceError> {
        self.torque_off()
    }

    fn torque_off(&mut self) -> Result<(), DeviceError> {
        if !self.torque_on {
            return Ok(());
        }
        if let Some(e) = &self.lost {
            return Err(DeviceError::lost(e.kind, format!("cannot turn the torque off: {}", e.message)));
        }
        self.write(table::TORQUE_ENABLE, 0)?;
        self.torque_on = false;
        Ok(())
    }

    fn read(&mut self, field: Field) -> Result<u32, DeviceError> {
        let mut params = field.address.to_le_bytes().to_vec();
        params.extend_from_slice(&field.size.to_le_bytes());
        let what = format!("READ {field}");
        let data = self.transfer(&what, dxl::instruction::READ, &params, usize::from(field.size))?;
        let mut bytes = [0u8; 4];
        bytes[..data.len()].copy_from_slice(&data);
        Ok(u32::from_le_bytes(bytes))
    }

    fn write(&mut self, field: Field, value: u32) -> Result<(), DeviceError> {
        let mut params = field.address.to_le_bytes().to_vec();
        params.extend_from_slice(&value.to_le_bytes()[..usize::from(field.size)]);
        let what = format!("WRITE {field} = {value}");
        self.transfer(&what, dxl::instruction::WRITE, &params, 0).map(|_| ())
    }

    /// One instruction and its status, within the configured timeout; returns the status's
    /// parameters. Failures are counted; too many in a row (of reads, or of writes), or a fatal
    /// one, give the servo up.
    fn transfer(
        &mut self,
        what: &str,
        instruction: u8,
        params: &[u8],
        expect: usize,
    ) -> Result<Vec<u8>, DeviceError> {
        if let Some(e) = &self.lost {
            return Err(e.clone());
        }
        let kind = usize::from(instruction == dxl::instruction::WRITE);
        let result = match self.exchange(instruction, params, expect) {
            Ok((_, true)) => Err(Trouble::Alert(self.hardware_error())),
            Ok((data, false)) => Ok(data),
            Err(e) => Err(e),
        };
        match result {
            Ok(data) => {
                self.failures[kind] = 0;
                Ok(data)
            }
            Err(e) => {
                let e = self.classify(what, e);
                self.failures[kind] += 1;
                let failures = self.failures[kind];
                if e.lost || failures >= self.max_failures {
                    let note = if e.lost {
                        String::new()
                    } else {
                        format!(" ({failures} failures in a row: giving the servo up)")
                    };
                    let lost = DeviceError::lost(e.kind, format!("{}{note}", e.message));
                    self.lost = Some(lost.clone());
                    return Err(lost);
                }
                Err(e)
            }
        }
    }

    /// The raw exchange: the status's parameters and its alert bit, or what went wrong.
    fn exchange(
        &mut self,
        instruction: u8,
        params: &[u8],
        expect: usize,
    ) -> Result<(Vec<u8>, bool), Trouble> {
        self.bus
            .write_instruction(self.id, instruction, params.len(), |buf| buf.copy_from_slice(params))
            .map_err(|e| Trouble::Bus(TransferError::WriteError(e)))?;
        let status = self
            .bus
            .read_status_response_deadline(Instant::now() + self.timeout)
            .map_err(|e| Trouble::Bus(TransferError::ReadError(e)))?;
        let (id, alert, data) = (status.packet_id(), status.alert(), status.parameters().to_vec());
        if id != self.id {
            return Err(Trouble::Reply(format!("a status from id {id} instead")));
        }
        if data.len() != expect {
            return Err(Trouble::Reply(format!("{} parameter bytes instead of {expect}", data.len())));
        }
        Ok((data, alert))
    }

    /// Reads Hardware Error Status after an alert (0 if that fails too).
    fn hardware_error(&mut self) -> u8 {
        let f = table::HARDWARE_ERROR_STATUS;
        let mut params = f.address.to_le_bytes().to_vec();
        params.extend_from_slice(&f.size.to_le_bytes());
        match self.exchange(dxl::instruction::READ, &params, 1) {
            Ok((data, _)) => data[0],
            Err(_) => 0,
        }
    }

    fn classify(&self, what: &str, trouble: Trouble) -> DeviceError {
        let who = describe(&self.path, self.id);
        let gone = || {
            DeviceError::lost(
                FaultKind::Gone,
                format!("{who}: the device is gone during {what} (unplugged, or the adapter lost power)"),
            )
        };
        let path_gone = std::fs::metadata(&self.path).is_err();
        match trouble {
            Trouble::Alert(bits) => DeviceError::lost(
                FaultKind::ErrorStatus,
                format!(
                    "{who}: the servo shut its motor down ({}) during {what}; it must be rebooted",
                    dxl::hardware_error_meaning(bits)
                ),
            ),
            Trouble::Reply(why) => {
                DeviceError::new(FaultKind::Protocol, format!("{who}: {what}: unexpected reply: {why}"))
            }
            Trouble::Bus(TransferError::WriteError(e)) => match e {
                WriteError::Write(io) | WriteError::DiscardBuffer(io) if path_gone || io_says_gone(&io) => {
                    gone()
                }
                WriteError::Write(io) | WriteError::DiscardBuffer(io) => {
                    DeviceError::new(FaultKind::NoAnswer, format!("{who}: cannot send {what}: {io}"))
                }
                WriteError::BufferTooSmall(b) => DeviceError::new(
                    FaultKind::Protocol,
                    format!("{who}: {what} is too long to send ({} bytes)", b.required_size),
                ),
            },
            Trouble::Bus(TransferError::ReadError(e)) => match e {
                ReadError::Io(io) if path_gone || io_says_gone(&io) => gone(),
                ReadError::Io(io) if io.kind() == std::io::ErrorKind::TimedOut => DeviceError::new(
                    FaultKind::NoAnswer,
                    format!(
                        "{who}: no answer to {what} within {} ms (check the power, the id and the baud rate)",
                        self.timeout.as_millis()
                    ),
                ),
                ReadError::Io(io) => DeviceError::new(FaultKind::NoAnswer, format!("{who}: {what}: {io}")),
                ReadError::MotorError(m) => {
                    let message = format!(
                        "{who}: the servo refused {what}: {} (error 0x{:02X})",
                        dxl::error_meaning(m.error_number()),
                        m.raw
                    );
                    if m.alert() {
                        let message = format!("{message}, and has shut its motor down; it must be rebooted");
                        DeviceError::lost(FaultKind::ErrorStatus, message)
                    } else {
                        DeviceError::new(FaultKind::ErrorStatus, message)
                    }
                }
                ReadError::InvalidMessage(m) => {
                    DeviceError::new(FaultKind::Protocol, format!("{who}: garbled answer to {what}: {m}"))
                }
                ReadError::BufferFull(b) => DeviceError::new(
                    FaultKind::Protocol,
                    format!("{who}: oversized answer to {what} ({} bytes)", b.required_size),
                ),
            },
        }
    }
}

/// What went wrong in one exchange, before it is described.
enum Trouble {
    Bus(TransferError),
    Reply(String),
    Alert(u8),
}

impl Drop for DynamixelArm {
    fn drop(&mut self) {
        // A servo left torqued after the process ends holds on forever: let it go.
        if self.lost.is_none() {
            let _ = self.torque_off();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::dynamixel_protocol::error;
    use crate::devices::pty::{Ending, SimThread};
    use crate::devices::sim_servo::{self, Fault, SimServoOptions, SimServoReport};
    use acrl_shared::Config;

    fn params() -> (DynamixelParams, ArmParams) {
        let c = Config::paper();
        let mut p = c.devices.dynamixel.clone();
        p.timeout_ms = 30.0;
        (p, c.arm)
    }

    /// A simulated servo served by a thread, behind a fresh link.
    type Sim = SimThread<SimServoReport>;

    fn serve(name: &str, options: SimServoOptions) -> Sim {
        SimThread::start("dxl", name, move |pty, c| sim_servo::serve_pty(pty, options, c))
    }

    #[test]
    fn the_angle_map_puts_zero_at_the_centre_and_clamps_to_the_joint() {
        let (mut p, arm) = params();
        let m = AngleMap::new(&p, p.servo(), &arm);
        assert_eq!(m.angle(2048), 0.0);
        assert!((m.angle(3072) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(m.tick(0.5), 2374, "0.5 rad = 325.9 ticks past the centre");
        assert_eq!(m.tick_range(), (2071, 3054), "0.0349 and 1.5446 rad, rounded inwards");
        assert_eq!(m.tick(-1.0), 2071);
        assert_eq!(m.tick(9.0), 3054);
        assert_eq!(m.tick(f64::NAN), 2071, "a NaN goes nowhere outside the joint");
        assert!(m.angle(2071) >= arm.theta_min && m.angle(3054) <= arm.theta_max);
        p.direction = -1;
        let m = AngleMap::new(&p, p.servo(), &arm);
        assert_eq!(m.tick(0.5), 2048 - 326);
        assert!((m.angle(m.tick(1.0) as i32) - 1.0).abs() < 1e-3);
        assert_eq!(m.clone().within(0, 1500).tick_range(), (1042, 1500), "narrowed to the servo's limits");
    }

    #[test]
    fn drives_the_simulated_servo_and_lets_it_go_on_close() {
        let sim = serve("drive", SimServoOptions::default());
        let (p, arm) = params();
        let mut servo = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap();
        assert_eq!(servo.info().model_name, "XM430-W350");
        assert!(servo.theta().abs() < 1e-9, "it stood at the centre");
        let home = servo.home(arm.theta_0, 0.002, Duration::from_secs(2)).unwrap();
        assert!((home - 0.5).abs() < 0.002, "{home}");
        let step = std::f64::consts::TAU / 4096.0;
        for _ in 0..10 {
            let before = servo.sense().unwrap();
            let goal = servo.apply(0.03).unwrap();
            assert!((goal - before - 0.03).abs() < 1e-12);
            let after = servo.sense().unwrap();
            assert!((after - goal).abs() <= step / 2.0 + 1e-9, "{after} vs {goal}");
        }
        let theta = servo.sense().unwrap();
        assert!((theta - 0.8).abs() < 0.01, "{theta}");
        // A step larger than max_step is clipped like the simulated joint clips it.
        let goal = servo.apply(1.0).unwrap();
        assert!((goal - theta - arm.max_step).abs() < 1e-12);
        // Holding stops it where it was sensed.
        servo.hold().unwrap();
        assert!((servo.sense().unwrap() - theta).abs() <= step);
        for _ in 0..100 {
            servo.sense().unwrap();
            servo.apply(arm.max_step).unwrap();
        }
        let top = servo.sense().unwrap();
        assert_eq!(servo.map().tick(top), 3054, "held at the upper joint limit");
        servo.close().unwrap();
        let report = sim.stop();
        assert!(!report.servo.torque(), "the torque is off after close");
        assert_eq!(report.servo.get(table::OPERATING_MODE), 3);
        assert_eq!(report.servo.get(table::PROFILE_VELOCITY), p.profile_velocity);
        assert_eq!(report.servo.goal(), 3054);
    }

    #[test]
    fn dropping_the_backend_turns_the_torque_off() {
        let sim = serve("drop", SimServoOptions::default());
        let (p, arm) = params();
        let servo = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap();
        drop(servo);
        assert!(!sim.stop().servo.torque());
    }

    #[test]
    fn a_servo_that_does_not_answer_is_a_clear_error_not_a_hang() {
        let sim = serve("mute", SimServoOptions { fault: Fault::Mute, ..Default::default() });
        let (p, arm) = params();
        let start = Instant::now();
        let e = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap_err();
        assert!(start.elapsed() < Duration::from_secs(1), "{:?}", start.elapsed());
        assert_eq!(e.kind, FaultKind::NoAnswer);
        assert!(e.message.contains("no answer to PING within 30 ms"), "{e}");
        assert!(e.message.contains("servo id 1 on"), "{e}");
        // A wrong id is the same silence.
        drop(sim);
        let sim = serve("wrong-id", SimServoOptions { id: 7, ..Default::default() });
        let e = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap_err();
        assert_eq!(e.kind, FaultKind::NoAnswer, "{e}");
    }

    #[test]
    fn a_missing_device_and_a_wrong_model_are_refused() {
        let (p, arm) = params();
        let e = DynamixelArm::open(Path::new("/dev/nonexistent-ttyUSB9"), &p, p.servo(), &arm).unwrap_err();
        assert_eq!(e.kind, FaultKind::Unavailable);
        assert!(e.message.contains("no such device"), "{e}");
        let sim = serve("xl320", SimServoOptions { model: 350, ..Default::default() });
        let e = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap_err();
        assert!(e.message.contains("model number 350 is not an X-series servo"), "{e}");
        assert!(!sim.stop().servo.torque(), "nothing was enabled");
    }

    #[test]
    fn error_statuses_carry_their_meaning_and_repeated_ones_give_the_servo_up() {
        let refuse =
            Fault::Refuse { address: table::GOAL_POSITION.address, error: error::RESULT_FAIL, after: 1 };
        let sim = serve("refuse", SimServoOptions { fault: refuse, ..Default::default() });
        let (p, arm) = params();
        let mut servo = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap();
        servo.sense().unwrap();
        let e = servo.apply(0.01).unwrap_err();
        assert_eq!(e.kind, FaultKind::ErrorStatus);
        assert!(e.message.contains("refused WRITE Goal Position (116)"), "{e}");
        assert!(e.message.contains("Result Fail"), "{e}");
        assert!(!e.is_lost());
        servo.sense().unwrap();
        assert!(servo.apply(0.01).is_err());
        let e = servo.hold().unwrap_err();
        assert!(e.is_lost(), "{e}");
        assert!(e.message.contains("giving the servo up"), "{e}");
        assert_eq!(servo.fault(), Some(&e));
        let e2 = servo.sense().unwrap_err();
        assert_eq!(e2, e, "no more I/O once given up");
    }

    #[test]
    fn a_shut_down_motor_is_reported_with_its_hardware_error() {
        let sim = serve("alert", SimServoOptions { fault: Fault::Alert(0x24), ..Default::default() });
        let (p, arm) = params();
        let e = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap_err();
        assert_eq!(e.kind, FaultKind::ErrorStatus);
        assert!(e.message.contains("shut its motor down (overheating, overload)"), "{e}");
    }

    #[test]
    fn unplugging_mid_run_gives_up_the_servo_with_a_clear_message() {
        let mut sim = serve("unplug", SimServoOptions::default());
        let (p, arm) = params();
        let mut servo = DynamixelArm::open(&sim.link, &p, p.servo(), &arm).unwrap();
        for _ in 0..5 {
            servo.sense().unwrap();
            servo.apply(0.01).unwrap();
        }
        assert_eq!(sim.unplug().ending, Ending::Unplugged);
        let start = Instant::now();
        let e = loop {
            match servo.sense() {
                Err(e) if e.is_lost() => break e,
                Err(_) => {}
                Ok(_) => panic!("an unplugged servo answered"),
            }
            assert!(start.elapsed() < Duration::from_secs(2), "no hang");
        };
        assert!(start.elapsed() < Duration::from_millis(500), "{:?}", start.elapsed());
        assert_eq!(e.kind, FaultKind::Gone, "{e}");
        assert!(e.message.contains("the device is gone"), "{e}");
        assert!(e.message.contains(&sim.link.display().to_string()), "{e}");
        let t = Instant::now();
        assert!(servo.apply(0.01).unwrap_err().is_lost());
        assert!(servo.hold().is_err());
        assert!(t.elapsed() < Duration::from_millis(5), "no I/O on a lost servo");
        let e = servo.close().unwrap_err();
        assert!(e.message.contains("cannot turn the torque off"), "{e}");
    }
}
