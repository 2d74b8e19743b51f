//! The `arm` role's hardware backend: a chain of Dynamixel X-series servos on one bus, one
//! servo per joint, in position control, through the `dynamixel2` crate (the paper's one joint
//! is a chain of one, id 1). At start it pings every servo and checks its model, sets
//! Operating Mode 3 with the torque off, reads its position limits, sets the motion profile and
//! the goal to where it stands, and enables the torque. Each tick is one Sync Read of every
//! Present Position (the joint angles) and one Sync Write of every Goal Position (the learner's
//! increments, applied to those angles and clipped like the simulated joints); holding writes
//! the sensed angles back as the goals; closing turns the torque off on every servo.
//!
//! Every failure becomes a [`DeviceError`] that names the servo by its id (or the bus) and
//! says what happened. A servo that fails `max_failures` Sync Reads in a row or whose motor
//! has shut down, `max_failures` Sync Writes that cannot be sent, or the adapter vanishing
//! give the chain up: nothing more is sent, and a powered servo keeps its last goal, which is
//! the safe hold.

use super::dynamixel_protocol::{self as dxl, BROADCAST_ID, Field, table};
use super::{DeviceError, FaultKind, io_says_gone, seconds, why_not_open};
use acrl_arm::{ArmParams, Joint, JointVec};
use acrl_shared::devices::DynamixelParams;
use acrl_shared::joints::{JointSpec, Servo};
use dynamixel2::instructions::SyncWriteData;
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

/// What a servo told the backend at start.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoInfo {
    /// Its id on the bus.
    pub id: u8,
    /// The joint it moves.
    pub joint: String,
    /// The model number.
    pub model: u16,
    /// The model's name.
    pub model_name: &'static str,
    /// The firmware version.
    pub firmware: u8,
    /// The goal range in ticks.
    pub tick_range: (u32, u32),
}

/// One servo of the chain: its joint and what was last sensed of it.
#[derive(Debug)]
struct ChainServo {
    info: ServoInfo,
    map: AngleMap,
    /// Clips an increment as the simulated joint clips it.
    joint: Joint,
    /// The last sensed angle (the base of the next increment and of a hold).
    theta: f64,
    /// Sync Reads in a row it did not answer well.
    failures: u32,
    torque_on: bool,
}

/// The servos of the joints on one bus, opened and torqued.
#[derive(Debug)]
pub struct DynamixelChain {
    bus: Bus<Vec<u8>, Vec<u8>>,
    path: PathBuf,
    servos: Vec<ChainServo>,
    /// How long a servo may take to answer: an instruction's status, or its turn in a Sync Read.
    timeout: Duration,
    max_failures: u32,
    /// Sync Writes in a row that could not be sent.
    send_failures: u32,
    /// Set once the chain is given up.
    lost: Option<DeviceError>,
    sync_writes: u64,
    sync_reads: u64,
}

/// How often homing looks where the servos have got to.
const HOME_POLL: Duration = Duration::from_millis(5);

/// How a servo is named in messages.
fn describe(path: &Path, id: u8) -> String {
    format!("Dynamixel servo id {id} on {}", path.display())
}

impl DynamixelChain {
    /// Opens the bus and starts the servo of every joint of `joints` in turn: pings it and
    /// checks it is an X-series model, sets position control (torque off), the motion profile
    /// and the goal to where it stands, then enables its torque. The first angles are read. If
    /// one servo fails, the torque of those started goes off again.
    pub fn open(path: &Path, p: &DynamixelParams, joints: &[JointSpec]) -> Result<Self, DeviceError> {
        let bus = Bus::open(path, p.baud).map_err(|e| {
            let why = why_not_open(&e, "adapter");
            DeviceError::lost(
                FaultKind::Unavailable,
                format!("cannot open {} at {} baud: {why}", path.display(), p.baud),
            )
        })?;
        let servos = joints
            .iter()
            .map(|j| ChainServo {
                info: ServoInfo {
                    id: j.servo.id,
                    joint: j.name.clone(),
                    model: 0,
                    model_name: "",
                    firmware: 0,
                    tick_range: (0, 0),
                },
                map: AngleMap::new(p, j.servo, &j.arm),
                joint: Joint::new(&j.arm),
                theta: j.arm.theta_0,
                failures: 0,
                torque_on: false,
            })
            .collect();
        let mut me = Self {
            bus,
            path: path.to_path_buf(),
            servos,
            timeout: seconds(p.timeout_ms / 1e3),
            max_failures: p.max_failures,
            send_failures: 0,
            lost: None,
            sync_writes: 0,
            sync_reads: 0,
        };
        for i in 0..me.servos.len() {
            // Dropping `me` on an error lets go of the servos already torqued.
            me.start(i, p).map_err(|e| DeviceError::lost(e.kind, format!("cannot start: {}", e.message)))?;
        }
        Ok(me)
    }

    fn start(&mut self, i: usize, p: &DynamixelParams) -> Result<(), DeviceError> {
        let reply = self.transfer(i, "PING", dxl::instruction::PING, &[], 3)?;
        let model = u16::from_le_bytes([reply[0], reply[1]]);
        let Some(model_name) = dxl::x_series_name(model) else {
            return Err(DeviceError::new(
                FaultKind::Unavailable,
                format!(
                    "{}: model number {model} is not an X-series servo (this backend drives X-series only)",
                    self.who(i)
                ),
            ));
        };
        let info = &mut self.servos[i].info;
        (info.model, info.model_name, info.firmware) = (model, model_name, reply[2]);
        // The EEPROM (operating mode, limits) is writable only with the torque off.
        self.write(i, table::TORQUE_ENABLE, 0)?;
        if self.read(i, table::OPERATING_MODE)? != u32::from(dxl::POSITION_CONTROL) {
            self.write(i, table::OPERATING_MODE, u32::from(dxl::POSITION_CONTROL))?;
        }
        let (lo, hi) = (self.read(i, table::MIN_POSITION_LIMIT)?, self.read(i, table::MAX_POSITION_LIMIT)?);
        let s = &mut self.servos[i];
        s.map = s.map.clone().within(lo, hi);
        s.info.tick_range = s.map.tick_range();
        self.write(i, table::PROFILE_ACCELERATION, p.profile_acceleration)?;
        self.write(i, table::PROFILE_VELOCITY, p.profile_velocity)?;
        // Enabling the torque must not jump to a goal left over from before.
        let here = self.read(i, table::PRESENT_POSITION)? as i32;
        let s = &mut self.servos[i];
        s.theta = s.map.angle(here);
        let (lo, hi) = s.map.tick_range();
        self.write(i, table::GOAL_POSITION, here.clamp(lo as i32, hi as i32) as u32)?;
        self.write(i, table::TORQUE_ENABLE, 1)?;
        self.servos[i].torque_on = true;
        Ok(())
    }

    /// What each servo is, in the joints' order.
    pub fn info(&self) -> Vec<ServoInfo> {
        self.servos.iter().map(|s| s.info.clone()).collect()
    }

    /// The angle mapping of joint `j`'s servo.
    pub fn map(&self, j: usize) -> &AngleMap {
        &self.servos[j].map
    }

    /// The last sensed angles.
    pub fn theta(&self) -> JointVec {
        let mut theta = JointVec::zeros();
        for (t, s) in theta.iter_mut().zip(&self.servos) {
            *t = s.theta;
        }
        theta
    }

    /// Why the chain was given up, if it was.
    pub fn fault(&self) -> Option<&DeviceError> {
        self.lost.as_ref()
    }

    /// The Sync Writes and Sync Reads sent so far.
    pub fn syncs(&self) -> (u64, u64) {
        (self.sync_writes, self.sync_reads)
    }

    /// One Sync Read of Present Position: the joint angles of this tick. A servo that does not
    /// answer keeps its last angle and the error names it.
    pub fn sense(&mut self) -> Result<JointVec, DeviceError> {
        if let Some(e) = &self.lost {
            return Err(e.clone());
        }
        let what = format!("SYNC READ {}", table::PRESENT_POSITION);
        let answers = match self.sync_read(table::PRESENT_POSITION) {
            Ok(answers) => answers,
            Err(trouble) => return Err(self.send_failed(&what, trouble)),
        };
        let mut failed = Vec::new();
        for (i, answer) in answers.into_iter().enumerate() {
            match answer {
                Ok(tick) => {
                    let s = &mut self.servos[i];
                    s.theta = s.map.angle(tick as i32);
                    s.failures = 0;
                }
                Err(trouble) => {
                    self.servos[i].failures += 1;
                    failed.push((i, self.classify(Some(i), &what, trouble)));
                }
            }
        }
        let Some(first) = failed.first() else { return Ok(self.theta()) };
        // The chain is given up for the first servo that is lost or has failed too often.
        let given_up = failed.iter().find(|(i, e)| e.lost || self.servos[*i].failures >= self.max_failures);
        let (named, e) = given_up.unwrap_or(first);
        let others: Vec<String> = failed
            .iter()
            .filter(|(i, _)| i != named)
            .map(|(i, _)| self.servos[*i].info.id.to_string())
            .collect();
        let also = if others.is_empty() || e.kind == FaultKind::Gone {
            String::new()
        } else {
            format!("; ids {} failed too", others.join(", "))
        };
        if given_up.is_none() {
            return Err(DeviceError::new(e.kind, format!("{}{also}", e.message)));
        }
        let note = if e.lost {
            String::new()
        } else {
            format!(" ({} failures in a row: giving {} up)", self.servos[*named].failures, self.whole())
        };
        let lost = DeviceError::lost(e.kind, format!("{}{note}{also}", e.message));
        self.lost = Some(lost.clone());
        Err(lost)
    }

    /// Sends every joint toward its last sensed angle plus its increment in `a` (clipped to the
    /// step and the joint limits like the simulated joint), in one Sync Write; returns the goal
    /// angles.
    pub fn apply(&mut self, a: &JointVec) -> Result<JointVec, DeviceError> {
        let mut goals = JointVec::zeros();
        for (j, s) in self.servos.iter().enumerate() {
            goals[j] = s.joint.command(s.theta, a[j]);
        }
        let ticks: Vec<u32> = self.servos.iter().enumerate().map(|(j, s)| s.map.tick(goals[j])).collect();
        self.write_goals(&ticks)?;
        Ok(goals)
    }

    /// Holds: the last sensed angles become the goals, so the joints stop where they were sensed.
    pub fn hold(&mut self) -> Result<(), DeviceError> {
        let ticks: Vec<u32> = self.servos.iter().map(|s| s.map.tick(s.theta)).collect();
        self.write_goals(&ticks)
    }

    /// Moves each joint to its angle in `theta` (within its limits) and waits until every
    /// servo is within `tolerance` rad of it, or `timeout` has passed (an error naming a servo
    /// that is not there yet).
    pub fn home(
        &mut self,
        theta: &JointVec,
        tolerance: f64,
        timeout: Duration,
    ) -> Result<JointVec, DeviceError> {
        let ticks: Vec<u32> = self.servos.iter().enumerate().map(|(j, s)| s.map.tick(theta[j])).collect();
        self.write_goals(&ticks)?;
        let targets: Vec<f64> = self.servos.iter().zip(&ticks).map(|(s, &t)| s.map.angle(t as i32)).collect();
        let until = Instant::now() + timeout;
        loop {
            let now = self.sense()?;
            let Some(j) = (0..targets.len()).find(|&j| (now[j] - targets[j]).abs() > tolerance) else {
                return Ok(now);
            };
            if Instant::now() >= until {
                return Err(DeviceError::new(
                    FaultKind::NoAnswer,
                    format!(
                        "{}: did not reach {:.4} rad within {timeout:?} (stuck at {:.4} rad)",
                        self.who(j),
                        targets[j],
                        now[j]
                    ),
                ));
            }
            std::thread::sleep(HOME_POLL);
        }
    }

    /// Turns the torque off on every servo (the joints go limp) and gives the bus up: for each
    /// servo, whether that worked. A servo of a chain given up is still let go if the bus is
    /// there; on a bus that is gone nothing can be.
    pub fn close(mut self) -> Vec<Result<(), DeviceError>> {
        let released = self.torque_off();
        // Once is enough: dropping the chain tries no servo again.
        for s in &mut self.servos {
            s.torque_on = false;
        }
        released
    }

    fn torque_off(&mut self) -> Vec<Result<(), DeviceError>> {
        let gone = self.lost.as_ref().filter(|e| e.kind == FaultKind::Gone).cloned();
        (0..self.servos.len())
            .map(|i| {
                if !self.servos[i].torque_on {
                    return Ok(());
                }
                if let Some(e) = &gone {
                    return Err(DeviceError::lost(
                        e.kind,
                        format!("cannot turn the torque off: {}", e.message),
                    ));
                }
                let f = table::TORQUE_ENABLE;
                let what = format!("WRITE {f} = 0");
                // A motor that has shut down says so in every status; the torque goes off all the same.
                match self.exchange(self.servos[i].info.id, dxl::instruction::WRITE, &write_params(f, 0), 0) {
                    Ok(_) => {
                        self.servos[i].torque_on = false;
                        Ok(())
                    }
                    Err(t) => {
                        let e = self.classify(Some(i), &what, t);
                        Err(DeviceError::new(e.kind, format!("cannot turn the torque off: {}", e.message)))
                    }
                }
            })
            .collect()
    }

    /// One Sync Write of Goal Position, `ticks` in the joints' order.
    fn write_goals(&mut self, ticks: &[u32]) -> Result<(), DeviceError> {
        if let Some(e) = &self.lost {
            return Err(e.clone());
        }
        let goals: Vec<SyncWriteData<u32>> = self
            .servos
            .iter()
            .zip(ticks)
            .map(|(s, &data)| SyncWriteData { motor_id: s.info.id, data })
            .collect();
        match self.bus.sync_write_u32(table::GOAL_POSITION.address, goals.iter()) {
            Ok(()) => {
                self.sync_writes += 1;
                self.send_failures = 0;
                Ok(())
            }
            Err(e) => Err(self.send_failed(
                &format!("SYNC WRITE {}", table::GOAL_POSITION),
                Trouble::Bus(TransferError::WriteError(e)),
            )),
        }
    }

    /// Counts a sync instruction that could not be sent; too many in a row, or a bus that is
    /// gone, give the chain up.
    fn send_failed(&mut self, what: &str, trouble: Trouble) -> DeviceError {
        let e = self.classify(None, what, trouble);
        self.send_failures += 1;
        if e.lost || self.send_failures >= self.max_failures {
            let note = if e.lost {
                String::new()
            } else {
                format!(" ({} failures in a row: giving {} up)", self.send_failures, self.whole())
            };
            let lost = DeviceError::lost(e.kind, format!("{}{note}", e.message));
            self.lost = Some(lost.clone());
            return lost;
        }
        e
    }

    /// One Sync Read of `field` from every servo: each one's value or what went wrong with it,
    /// or what kept the instruction from being sent. The servos answer in the order asked, each
    /// within the timeout of the one before it (dynamixel2's own Sync Read gives each answer a
    /// fixed 34 ms and takes them by place, so a silent servo would be blamed on the next).
    fn sync_read(&mut self, field: Field) -> Result<Vec<Result<u32, Trouble>>, Trouble> {
        let ids: Vec<u8> = self.servos.iter().map(|s| s.info.id).collect();
        let params = dxl::sync_read_params(field, &ids);
        self.bus
            .write_instruction(BROADCAST_ID, dxl::instruction::SYNC_READ, params.len(), |b| {
                b.copy_from_slice(&params)
            })
            .map_err(|e| Trouble::Bus(TransferError::WriteError(e)))?;
        self.sync_reads += 1;
        let mut answers: Vec<Result<u32, Trouble>> = Vec::with_capacity(ids.len());
        let mut alerted = Vec::new();
        while answers.len() < ids.len() {
            let next = answers.len();
            let status = self.bus.read_status_response_deadline(Instant::now() + self.timeout);
            let (id, alert, data) = match status {
                Ok(s) => (s.packet_id(), s.alert(), s.parameters().to_vec()),
                Err(e) => {
                    answers.push(Err(Trouble::Bus(TransferError::ReadError(e))));
                    continue;
                }
            };
            let Some(at) = ids[next..].iter().position(|&i| i == id) else {
                answers.push(Err(Trouble::Reply(format!("a status from id {id} instead"))));
                continue;
            };
            // Those asked before it that it answered after are silent.
            for _ in 0..at {
                answers.push(Err(Trouble::Skipped(id)));
            }
            answers.push(if alert {
                alerted.push(next + at);
                Err(Trouble::Alert(0))
            } else if data.len() == usize::from(field.size) {
                let mut bytes = [0u8; 4];
                bytes[..data.len()].copy_from_slice(&data);
                Ok(u32::from_le_bytes(bytes))
            } else {
                Err(Trouble::Reply(format!("{} parameter bytes instead of {}", data.len(), field.size)))
            });
        }
        // What shut a motor down is asked once the answers are all in.
        for i in alerted {
            answers[i] = Err(Trouble::Alert(self.hardware_error(self.servos[i].info.id)));
        }
        Ok(answers)
    }

    fn read(&mut self, i: usize, field: Field) -> Result<u32, DeviceError> {
        let mut params = field.address.to_le_bytes().to_vec();
        params.extend_from_slice(&field.size.to_le_bytes());
        let what = format!("READ {field}");
        let data = self.transfer(i, &what, dxl::instruction::READ, &params, usize::from(field.size))?;
        let mut bytes = [0u8; 4];
        bytes[..data.len()].copy_from_slice(&data);
        Ok(u32::from_le_bytes(bytes))
    }

    fn write(&mut self, i: usize, field: Field, value: u32) -> Result<(), DeviceError> {
        let what = format!("WRITE {field} = {value}");
        self.transfer(i, &what, dxl::instruction::WRITE, &write_params(field, value), 0).map(|_| ())
    }

    /// One instruction to servo `i` and its status, within the timeout; returns the status's
    /// parameters. A status with the alert bit is a motor that has shut down.
    fn transfer(
        &mut self,
        i: usize,
        what: &str,
        instruction: u8,
        params: &[u8],
        expect: usize,
    ) -> Result<Vec<u8>, DeviceError> {
        let id = self.servos[i].info.id;
        let result = match self.exchange(id, instruction, params, expect) {
            Ok((_, true)) => Err(Trouble::Alert(self.hardware_error(id))),
            Ok((data, false)) => Ok(data),
            Err(e) => Err(e),
        };
        result.map_err(|t| self.classify(Some(i), what, t))
    }

    /// The raw exchange with servo `id`: the status's parameters and its alert bit, or what
    /// went wrong.
    fn exchange(
        &mut self,
        id: u8,
        instruction: u8,
        params: &[u8],
        expect: usize,
    ) -> Result<(Vec<u8>, bool), Trouble> {
        self.bus
            .write_instruction(id, instruction, params.len(), |buf| buf.copy_from_slice(params))
            .map_err(|e| Trouble::Bus(TransferError::WriteError(e)))?;
        let status = self
            .bus
            .read_status_response_deadline(Instant::now() + self.timeout)
            .map_err(|e| Trouble::Bus(TransferError::ReadError(e)))?;
        let (from, alert, data) = (status.packet_id(), status.alert(), status.parameters().to_vec());
        if from != id {
            return Err(Trouble::Reply(format!("a status from id {from} instead")));
        }
        if data.len() != expect {
            return Err(Trouble::Reply(format!("{} parameter bytes instead of {expect}", data.len())));
        }
        Ok((data, alert))
    }

    /// Reads Hardware Error Status of servo `id` after an alert (0 if that fails too).
    fn hardware_error(&mut self, id: u8) -> u8 {
        let f = table::HARDWARE_ERROR_STATUS;
        let mut params = f.address.to_le_bytes().to_vec();
        params.extend_from_slice(&f.size.to_le_bytes());
        match self.exchange(id, dxl::instruction::READ, &params, 1) {
            Ok((data, _)) => data[0],
            Err(_) => 0,
        }
    }

    /// Servo `i` as messages name it.
    fn who(&self, i: usize) -> String {
        describe(&self.path, self.servos[i].info.id)
    }

    /// The bus as messages name it: its one servo, or the chain with its ids.
    fn bus_who(&self) -> String {
        match &self.servos[..] {
            [_] => self.who(0),
            servos => {
                let ids: Vec<String> = servos.iter().map(|s| s.info.id.to_string()).collect();
                format!("Dynamixel chain of ids {} on {}", ids.join(", "), self.path.display())
            }
        }
    }

    /// What is given up when it fails: the servo or the chain.
    fn whole(&self) -> &'static str {
        if self.servos.len() == 1 { "the servo" } else { "the chain" }
    }

    /// Describes what went wrong in `what`, naming servo `i` (or, for `None` and for a bus
    /// that is gone, the bus).
    fn classify(&self, i: Option<usize>, what: &str, trouble: Trouble) -> DeviceError {
        let who = i.map_or_else(|| self.bus_who(), |i| self.who(i));
        let gone = || {
            DeviceError::lost(
                FaultKind::Gone,
                format!(
                    "{}: the device is gone during {what} (unplugged, or the adapter lost power)",
                    self.bus_who()
                ),
            )
        };
        let path_gone = std::fs::metadata(&self.path).is_err();
        let no_answer = || {
            DeviceError::new(
                FaultKind::NoAnswer,
                format!(
                    "{who}: no answer to {what} within {} ms (check the power, the id and the baud rate)",
                    self.timeout.as_millis()
                ),
            )
        };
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
            Trouble::Skipped(_) if path_gone => gone(),
            Trouble::Skipped(by) => DeviceError::new(
                FaultKind::NoAnswer,
                format!("{who}: no answer to {what} (id {by}, asked after it, answered instead)"),
            ),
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
                ReadError::Io(io) if io.kind() == std::io::ErrorKind::TimedOut => no_answer(),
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

/// The parameters of a WRITE of `value` to `field`.
fn write_params(field: Field, value: u32) -> Vec<u8> {
    let mut params = field.address.to_le_bytes().to_vec();
    params.extend_from_slice(&value.to_le_bytes()[..usize::from(field.size)]);
    params
}

/// What went wrong in one exchange, before it is described.
enum Trouble {
    Bus(TransferError),
    Reply(String),
    Alert(u8),
    /// A servo asked after this one answered in its place.
    Skipped(u8),
}

impl Drop for DynamixelChain {
    fn drop(&mut self) {
        // A servo left torqued after the process ends holds on forever: let it go (all but
        // those of a bus that is gone, which cannot be reached).
        let _ = self.torque_off();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamixel_protocol::error;
    use crate::pty::{Ending, SimThread};
    use crate::sim_servo::{self, Fault, SimBusOptions, SimBusReport, SimServoOptions};
    use acrl_shared::Config;

    fn params() -> (DynamixelParams, ArmParams) {
        let c = Config::paper();
        let mut p = c.devices.dynamixel.clone();
        p.timeout_ms = 30.0;
        (p, c.arm)
    }

    /// The paper's one joint, on servo id 1.
    fn one_joint() -> Vec<JointSpec> {
        Config::paper().joints()
    }

    /// The five joints of the shipped chain, ids 1 to 5.
    fn chain_joints() -> Vec<JointSpec> {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/dynamixel_chain.toml");
        Config::load(Some(&file), &[]).unwrap().joints()
    }

    fn lanes(values: &[f64]) -> JointVec {
        let mut v = JointVec::zeros();
        for (lane, value) in v.iter_mut().zip(values) {
            *lane = *value;
        }
        v
    }

    /// A simulated chain served by a thread, behind a fresh link.
    type Sim = SimThread<SimBusReport>;

    fn serve(name: &str, options: impl Into<SimBusOptions>) -> Sim {
        let options = options.into();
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
        let mut servo = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap();
        assert_eq!((servo.info()[0].model_name, servo.info()[0].id), ("XM430-W350", 1));
        assert!(servo.theta()[0].abs() < 1e-9, "it stood at the centre");
        let home = servo.home(&lanes(&[arm.theta_0]), 0.002, Duration::from_secs(2)).unwrap();
        assert!((home[0] - 0.5).abs() < 0.002, "{home}");
        let (_, homing_reads) = servo.syncs();
        let step = std::f64::consts::TAU / 4096.0;
        for _ in 0..10 {
            let before = servo.sense().unwrap()[0];
            let goal = servo.apply(&lanes(&[0.03])).unwrap()[0];
            assert!((goal - before - 0.03).abs() < 1e-12);
            let after = servo.sense().unwrap()[0];
            assert!((after - goal).abs() <= step / 2.0 + 1e-9, "{after} vs {goal}");
        }
        let theta = servo.sense().unwrap()[0];
        assert!((theta - 0.8).abs() < 0.01, "{theta}");
        // A step larger than max_step is clipped like the simulated joint clips it.
        let goal = servo.apply(&lanes(&[1.0])).unwrap()[0];
        assert!((goal - theta - arm.max_step).abs() < 1e-12);
        // Holding stops it where it was sensed.
        servo.hold().unwrap();
        assert!((servo.sense().unwrap()[0] - theta).abs() <= step);
        for _ in 0..100 {
            servo.sense().unwrap();
            servo.apply(&lanes(&[arm.max_step])).unwrap();
        }
        let top = servo.sense().unwrap()[0];
        assert_eq!(servo.map(0).tick(top), 3054, "held at the upper joint limit");
        // Each tick, whatever the joints, is one Sync Write and one Sync Read.
        let (writes, reads) = servo.syncs();
        assert_eq!(writes, 1 + 10 + 1 + 1 + 100, "home, ten steps, the clipped one, the hold, a hundred");
        assert_eq!(reads, homing_reads + 10 * 2 + 2 + 100 + 1, "one a sense");
        assert!(servo.close().iter().all(Result::is_ok));
        let report = sim.stop();
        assert_eq!(
            (report.bus.sync_writes, report.bus.sync_reads),
            (writes, reads),
            "as the line carried them"
        );
        let s = report.servo();
        assert!(!s.torque(), "the torque is off after close");
        assert_eq!(s.get(table::OPERATING_MODE), 3);
        assert_eq!(s.get(table::PROFILE_VELOCITY), p.profile_velocity);
        assert_eq!(s.goal(), 3054);
        assert!((2071..=3054).contains(&s.goal_min) && s.goal_max == 3054, "{s:?}");
    }

    #[test]
    fn a_chain_moves_every_joint_with_one_sync_write_and_one_sync_read_a_tick() {
        let joints = chain_joints();
        let ids: Vec<u8> = joints.iter().map(|j| j.servo.id).collect();
        assert_eq!(ids, [1, 2, 3, 4, 5]);
        // The servos are on the line in another order than the joints'.
        let sim = serve("chain", SimBusOptions::chain(&[5, 3, 1, 2, 4], SimServoOptions::default()));
        let (p, _) = params();
        let mut chain = DynamixelChain::open(&sim.link, &p, &joints).unwrap();
        let info = chain.info();
        assert_eq!(info.iter().map(|i| i.id).collect::<Vec<_>>(), ids, "in the joints' order");
        assert_eq!(info[4].joint, "hand");
        assert_eq!(info[4].tick_range, (1024, 1675), "the hand's limits on its own zero tick");
        assert_eq!(info[3].tick_range, (1527, 2569), "the wrist's limits, mounted the other way");
        let theta_0: Vec<f64> = joints.iter().map(|j| j.arm.theta_0).collect();
        let home = chain.home(&lanes(&theta_0), 0.002, Duration::from_secs(5)).unwrap();
        for (j, t) in theta_0.iter().enumerate() {
            assert!((home[j] - t).abs() < 0.002, "joint {j}: {} vs {t}", home[j]);
        }
        let (writes, reads) = chain.syncs();
        let steps = [0.05, -0.05, 0.02, 0.04, 0.03];
        for _ in 0..20 {
            let before = chain.sense().unwrap();
            let goals = chain.apply(&lanes(&steps)).unwrap();
            for (j, spec) in joints.iter().enumerate() {
                let want = (before[j] + steps[j]).clamp(spec.arm.theta_min, spec.arm.theta_max);
                assert!((goals[j] - want).abs() < 1e-12, "joint {j}");
            }
        }
        let after = chain.sense().unwrap();
        // The wrist flexion's servo turns the other way; its angle still grows by its steps.
        // (Each goal is rounded to a tick: 20 of them are within 20 half ticks.)
        let ticks_off = 20.0 * std::f64::consts::PI / 4096.0;
        assert!((after[3] - (theta_0[3] + 0.8)).abs() < ticks_off, "{}", after[3]);
        assert!((after[4] - 0.8).abs() < ticks_off, "the hand opened by 20 x 0.03: {}", after[4]);
        assert_eq!(chain.map(1).tick(after[1]), info[1].tick_range.0, "the elbow stopped at its lower limit");
        assert_eq!(chain.syncs(), (writes + 20, reads + 21), "one of each a tick for all five servos");
        assert!(chain.close().iter().all(Result::is_ok));
        let report = sim.stop();
        assert_eq!(report.bus.sync_writes, writes + 20);
        for (j, spec) in joints.iter().enumerate() {
            let s = report.bus.servo(spec.servo.id).unwrap();
            assert!(!s.torque(), "{} is let go", spec.name);
            let (lo, hi) = info[j].tick_range;
            assert!(
                lo <= s.goal_min && s.goal_max <= hi,
                "{}: goals {}..{} within {lo}..{hi}",
                spec.name,
                s.goal_min,
                s.goal_max
            );
            assert_eq!(
                s.position_reads,
                1 + reads + 21,
                "{}: its start's read, then every Sync Read",
                spec.name
            );
        }
    }

    #[test]
    fn a_servo_that_falls_silent_is_named_by_its_id_and_the_others_are_let_go() {
        let joints = chain_joints();
        let mut options = SimBusOptions::chain(&[1, 2, 3, 4, 5], SimServoOptions::default());
        options.servos[2].fault = Fault::SilentAfter(60);
        let sim = serve("silent", options);
        let (p, _) = params();
        let mut chain = DynamixelChain::open(&sim.link, &p, &joints).unwrap();
        let (mut ok, mut failed) = (0, 0);
        let e = loop {
            match chain.sense() {
                Ok(_) => ok += 1,
                Err(e) if e.is_lost() => break e,
                Err(e) => {
                    failed += 1;
                    assert!(e.message.contains("servo id 3 on"), "{e}");
                    assert!(e.message.contains("; ids 4, 5 failed too"), "they wait for 3: {e}");
                }
            }
            chain.hold().unwrap();
            assert!(ok < 100, "the silent servo was never found");
        };
        assert_eq!((ok, failed), (60 - 1, p.max_failures - 1), "one read of its start, then {ok} ticks");
        assert_eq!(e.kind, FaultKind::NoAnswer);
        let want = format!(
            "Dynamixel servo id 3 on {}: no answer to SYNC READ Present Position (132) within 30 ms",
            sim.link.display()
        );
        assert!(e.message.starts_with(&want), "{e}");
        assert!(e.message.contains("3 failures in a row: giving the chain up"), "{e}");
        assert_eq!(chain.fault(), Some(&e));
        assert_eq!(chain.hold().unwrap_err(), e, "nothing more is sent");
        // At the end every servo that answers is let go; the silent one cannot be.
        let released = chain.close();
        assert_eq!(released.iter().map(Result::is_ok).collect::<Vec<_>>(), [true, true, false, true, true]);
        let report = sim.stop();
        let torque: Vec<bool> = (1..=5).map(|id| report.bus.servo(id).unwrap().torque()).collect();
        assert_eq!(torque, [false, false, true, false, false]);
    }

    #[test]
    fn dropping_the_backend_turns_the_torque_off() {
        let sim = serve("drop", SimBusOptions::chain(&[1, 2, 3, 4, 5], SimServoOptions::default()));
        let (p, _) = params();
        let chain = DynamixelChain::open(&sim.link, &p, &chain_joints()).unwrap();
        drop(chain);
        assert!(sim.stop().bus.servos().iter().all(|s| !s.torque()));
    }

    #[test]
    fn a_servo_that_does_not_answer_is_a_clear_error_not_a_hang() {
        let sim = serve("mute", SimServoOptions { fault: Fault::Mute, ..Default::default() });
        let (p, _) = params();
        let start = Instant::now();
        let e = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap_err();
        assert!(start.elapsed() < Duration::from_secs(1), "{:?}", start.elapsed());
        assert_eq!(e.kind, FaultKind::NoAnswer);
        assert!(e.message.contains("no answer to PING within 30 ms"), "{e}");
        assert!(e.message.contains("servo id 1 on"), "{e}");
        // A wrong id is the same silence.
        drop(sim);
        let sim = serve("wrong-id", SimServoOptions { id: 7, ..Default::default() });
        let e = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap_err();
        assert_eq!(e.kind, FaultKind::NoAnswer, "{e}");
        // A chain with a servo missing names the one missing, and lets the others go.
        drop(sim);
        let sim = serve("missing-id", SimBusOptions::chain(&[1, 2, 4, 5], SimServoOptions::default()));
        let e = DynamixelChain::open(&sim.link, &p, &chain_joints()).unwrap_err();
        assert!(e.message.starts_with("cannot start: Dynamixel servo id 3 on"), "{e}");
        let report = sim.stop();
        assert!(report.bus.servos().iter().all(|s| !s.torque()), "ids 1 and 2 were let go again");
    }

    #[test]
    fn a_missing_device_and_a_wrong_model_are_refused() {
        let (p, _) = params();
        let e = DynamixelChain::open(Path::new("/dev/nonexistent-ttyUSB9"), &p, &one_joint()).unwrap_err();
        assert_eq!(e.kind, FaultKind::Unavailable);
        assert!(e.message.contains("no such device"), "{e}");
        let sim = serve("xl320", SimServoOptions { model: 350, ..Default::default() });
        let e = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap_err();
        assert!(e.message.contains("model number 350 is not an X-series servo"), "{e}");
        assert!(!sim.stop().servo().torque(), "nothing was enabled");
    }

    #[test]
    fn a_refused_setting_at_start_carries_its_meaning() {
        let refuse =
            Fault::Refuse { address: table::PROFILE_VELOCITY.address, error: error::RESULT_FAIL, after: 0 };
        let sim = serve("refuse", SimServoOptions { fault: refuse, ..Default::default() });
        let (p, _) = params();
        let e = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap_err();
        assert_eq!(e.kind, FaultKind::ErrorStatus);
        assert!(e.message.contains("refused WRITE Profile Velocity (112) = 100"), "{e}");
        assert!(e.message.contains("Result Fail"), "{e}");
        assert!(e.is_lost());
    }

    #[test]
    fn a_shut_down_motor_is_reported_with_its_hardware_error() {
        let sim = serve("alert", SimServoOptions { fault: Fault::Alert(0x24), ..Default::default() });
        let (p, _) = params();
        let e = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap_err();
        assert_eq!(e.kind, FaultKind::ErrorStatus);
        assert!(e.message.contains("shut its motor down (overheating, overload)"), "{e}");
    }

    #[test]
    fn unplugging_mid_run_gives_up_the_servo_with_a_clear_message() {
        let mut sim = serve("unplug", SimServoOptions::default());
        let (p, _) = params();
        let mut servo = DynamixelChain::open(&sim.link, &p, &one_joint()).unwrap();
        for _ in 0..5 {
            servo.sense().unwrap();
            servo.apply(&lanes(&[0.01])).unwrap();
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
        assert!(e.message.contains(&format!("servo id 1 on {}", sim.link.display())), "{e}");
        let t = Instant::now();
        assert!(servo.apply(&lanes(&[0.01])).unwrap_err().is_lost());
        assert!(servo.hold().is_err());
        assert!(t.elapsed() < Duration::from_millis(5), "no I/O on a lost servo");
        let released = servo.close();
        let e = released[0].as_ref().unwrap_err();
        assert!(e.message.contains("cannot turn the torque off"), "{e}");
    }
}
