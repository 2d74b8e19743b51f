//! A simulated chain of Dynamixel X-series servos on one pty, for testing the `dynamixel`
//! backend without hardware. Each servo keeps its control table, answers PING, READ and WRITE
//! in Protocol 2.0 with status packets (errors included: CRC, unknown instruction, access,
//! range and limit), takes its part of a SYNC WRITE (no status) and answers a SYNC READ in its
//! turn, honours Torque Enable and Operating Mode, and moves its position toward the goal by at
//! most `speed` ticks each time Present Position is read (per read rather than per second, so a
//! test or a lockstep run sees the same motion however fast it goes). The bus counts the sync
//! instructions it received. Faults can be injected: a servo that never answers, one that
//! falls silent after some reads (or when unplugged), one that refuses a field, one whose motor
//! has shut down.
//!
//! A Sync Read is answered in the order of its ids, each servo after the one before it; a
//! silent servo silences every later one (ours: the worst case of a chain where each servo
//! waits for the status of the one before it).

use super::dynamixel_protocol::{
    self as dxl, BROADCAST_ID, Field, Packet, Parsed, Parser, Sync, error, instruction, table,
};
use super::pty::{Ending, Output, PtyError, SimControl, SimDevice, SimPty, serve_device};
use std::path::Path;
use std::time::{Duration, Instant};

/// A fault to inject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fault {
    /// None: a healthy servo.
    #[default]
    None,
    /// Never answers (wrong id, no power, broken cable).
    Mute,
    /// Refuses writes to the field at `address` with `error`, after `after` accepted writes.
    Refuse {
        /// The field's address.
        address: u16,
        /// The error number to answer with.
        error: u8,
        /// Writes accepted before the refusals start.
        after: u32,
    },
    /// The motor has shut down with these Hardware Error Status bits: every status carries the
    /// alert bit and nothing moves.
    Alert(u8),
    /// Answers as a healthy servo until it has answered this many reads of Present Position,
    /// then never again (its cable pulled, its power lost).
    SilentAfter(u64),
}

/// How the simulated servo is set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimServoOptions {
    /// Its id.
    pub id: u8,
    /// Its model number.
    pub model: u16,
    /// Its firmware version.
    pub firmware: u8,
    /// Its position at power-up, ticks.
    pub position: u32,
    /// The most ticks it moves toward the goal per read of Present Position.
    pub speed: u32,
    /// An injected fault.
    pub fault: Fault,
}

impl Default for SimServoOptions {
    /// A healthy XM430-W350, id 1, at the centre, fast enough to close any step of 0.05 rad
    /// (33 ticks) within one read.
    fn default() -> Self {
        Self { id: 1, model: dxl::XM430_W350, firmware: 45, position: 2048, speed: 40, fault: Fault::None }
    }
}

/// The servo: its control table and what it has done.
#[derive(Debug, Clone, PartialEq)]
pub struct SimServo {
    table: Vec<u8>,
    options: SimServoOptions,
    refused_after: u32,
    /// Unplugged: it hears and says nothing.
    gone: bool,
    /// Instructions answered.
    pub answered: u64,
    /// Reads of Present Position (each one a step of motion).
    pub position_reads: u64,
    /// Goal Positions taken (by WRITE or SYNC WRITE), and the lowest and highest of them.
    pub goals: u64,
    pub goal_min: u32,
    pub goal_max: u32,
}

/// Fields a WRITE may not touch.
const READ_ONLY: [Field; 5] = [
    table::MODEL_NUMBER,
    table::FIRMWARE_VERSION,
    table::HARDWARE_ERROR_STATUS,
    table::MOVING,
    table::PRESENT_POSITION,
];

/// The operating modes an X-series servo knows.
const OPERATING_MODES: [u8; 6] = [0, 1, 3, 4, 5, 16];

/// The factory Max Position Limit: one revolution.
const FACTORY_MAX_POSITION: u32 = 4095;

impl SimServo {
    /// A servo at power-up.
    pub fn new(options: SimServoOptions) -> Self {
        let mut s = Self {
            table: vec![0; table::SIZE],
            options,
            refused_after: 0,
            gone: false,
            answered: 0,
            position_reads: 0,
            goals: 0,
            goal_min: u32::MAX,
            goal_max: 0,
        };
        s.set(table::MODEL_NUMBER, u32::from(options.model));
        s.set(table::FIRMWARE_VERSION, u32::from(options.firmware));
        s.set(table::ID, u32::from(options.id));
        s.set(table::OPERATING_MODE, u32::from(dxl::POSITION_CONTROL));
        s.set(table::MAX_POSITION_LIMIT, FACTORY_MAX_POSITION);
        s.set(table::MIN_POSITION_LIMIT, 0);
        s.set(table::PRESENT_POSITION, options.position);
        s.set(table::GOAL_POSITION, options.position);
        if let Fault::Alert(bits) = options.fault {
            s.set(table::HARDWARE_ERROR_STATUS, u32::from(bits));
        }
        s
    }

    /// The value of a field.
    pub fn get(&self, field: Field) -> u32 {
        let mut b = [0u8; 4];
        b[..usize::from(field.size)].copy_from_slice(&self.table[field.range()]);
        u32::from_le_bytes(b)
    }

    fn set(&mut self, field: Field, value: u32) {
        let r = field.range();
        let n = r.len();
        self.table[r].copy_from_slice(&value.to_le_bytes()[..n]);
    }

    /// True while the motor is powered.
    pub fn torque(&self) -> bool {
        self.get(table::TORQUE_ENABLE) == 1
    }

    /// The present position, ticks.
    pub fn position(&self) -> i32 {
        self.get(table::PRESENT_POSITION) as i32
    }

    /// The goal position, ticks.
    pub fn goal(&self) -> i32 {
        self.get(table::GOAL_POSITION) as i32
    }

    /// Its id.
    pub fn id(&self) -> u8 {
        self.get(table::ID) as u8
    }

    /// Pulls its plug: from now on it hears and says nothing.
    pub fn unplug(&mut self) {
        self.gone = true;
    }

    /// True while it answers.
    pub fn answering(&self) -> bool {
        let silent = match self.options.fault {
            Fault::Mute => true,
            Fault::SilentAfter(n) => self.position_reads >= n,
            _ => false,
        };
        !(self.gone || silent)
    }

    fn alert(&self) -> u8 {
        if self.get(table::HARDWARE_ERROR_STATUS) != 0 { dxl::ALERT } else { 0 }
    }

    /// One step of motion toward the goal, if the motor is powered in position control.
    fn step(&mut self) {
        self.position_reads += 1;
        let powered = self.torque() && self.alert() == 0;
        if !powered || self.get(table::OPERATING_MODE) != u32::from(dxl::POSITION_CONTROL) {
            self.set(table::MOVING, 0);
            return;
        }
        let (here, goal) = (self.position(), self.goal());
        let speed = self.options.speed as i32;
        let next = here + (goal - here).clamp(-speed, speed);
        self.set(table::PRESENT_POSITION, next as u32);
        self.set(table::MOVING, u32::from(next != goal));
    }

    /// Answers what the parser found: the status packet to send, if any.
    pub fn handle(&mut self, parsed: &Parsed) -> Option<Vec<u8>> {
        if !self.answering() {
            return None;
        }
        let p = match parsed {
            Parsed::BadCrc { id } if *id == self.id() => return Some(self.status(error::CRC, &[])),
            Parsed::BadCrc { .. } => return None,
            Parsed::Packet(p) => p,
        };
        let broadcast = p.id == BROADCAST_ID;
        if p.id != self.id() && !broadcast {
            return None;
        }
        let reply = match p.instruction {
            instruction::PING => {
                let mut params = self.options.model.to_le_bytes().to_vec();
                params.push(self.options.firmware);
                return Some(self.status(0, &params));
            }
            instruction::READ => self.read(p),
            instruction::WRITE => self.write(p),
            _ => Err(error::INSTRUCTION),
        };
        if broadcast {
            return None;
        }
        Some(match reply {
            Ok(params) => self.status(0, &params),
            Err(e) => self.status(e, &[]),
        })
    }

    fn status(&mut self, error: u8, params: &[u8]) -> Vec<u8> {
        self.answered += 1;
        dxl::status_packet(self.id(), error | self.alert(), params)
    }

    fn read(&mut self, p: &Packet) -> Result<Vec<u8>, u8> {
        let [a0, a1, n0, n1] = p.params[..] else { return Err(error::DATA_LENGTH) };
        self.read_at(u16::from_le_bytes([a0, a1]), u16::from_le_bytes([n0, n1]))
    }

    /// Reads `count` bytes from `address` (a read of Present Position is a step of motion).
    fn read_at(&mut self, address: u16, count: u16) -> Result<Vec<u8>, u8> {
        let range = usize::from(address)..usize::from(address) + usize::from(count);
        if count == 0 || range.end > table::SIZE {
            return Err(error::DATA_RANGE);
        }
        if overlaps(&range, &table::PRESENT_POSITION.range()) {
            self.step();
        }
        Ok(self.table[range].to_vec())
    }

    fn write(&mut self, p: &Packet) -> Result<Vec<u8>, u8> {
        if p.params.len() < 3 {
            return Err(error::DATA_LENGTH);
        }
        let address = u16::from_le_bytes([p.params[0], p.params[1]]);
        self.write_at(address, &p.params[2..]).map(|()| Vec::new())
    }

    /// Writes `data` at `address`, or refuses it with an error number and changes nothing.
    fn write_at(&mut self, address: u16, data: &[u8]) -> Result<(), u8> {
        let range = usize::from(address)..usize::from(address) + data.len();
        if range.end > table::SIZE {
            return Err(error::DATA_RANGE);
        }
        if READ_ONLY.iter().any(|f| overlaps(&range, &f.range())) {
            return Err(error::ACCESS);
        }
        if self.torque() && range.start < usize::from(table::RAM_START) {
            return Err(error::ACCESS);
        }
        if let Fault::Refuse { address: a, error: e, after } = self.options.fault
            && a == address
        {
            if self.refused_after >= after {
                return Err(e);
            }
            self.refused_after += 1;
        }
        // Check the values the written fields would take before taking any.
        let mut next = self.table.clone();
        next[range.clone()].copy_from_slice(data);
        let field = |f: Field| {
            let mut b = [0u8; 4];
            b[..usize::from(f.size)].copy_from_slice(&next[f.range()]);
            u32::from_le_bytes(b)
        };
        if !OPERATING_MODES.contains(&(field(table::OPERATING_MODE) as u8)) {
            return Err(error::DATA_RANGE);
        }
        if field(table::TORQUE_ENABLE) > 1 {
            return Err(error::DATA_RANGE);
        }
        let goal = field(table::GOAL_POSITION);
        if field(table::OPERATING_MODE) == u32::from(dxl::POSITION_CONTROL)
            && !(field(table::MIN_POSITION_LIMIT)..=field(table::MAX_POSITION_LIMIT)).contains(&goal)
        {
            return Err(error::DATA_LIMIT);
        }
        self.table = next;
        if overlaps(&range, &table::GOAL_POSITION.range()) {
            self.goals += 1;
            self.goal_min = self.goal_min.min(goal);
            self.goal_max = self.goal_max.max(goal);
        }
        Ok(())
    }

    /// Takes its part of a Sync Write; a refused one is lost, as there is no status to say so.
    fn sync_write(&mut self, address: u16, data: &[u8]) {
        if self.answering() {
            let _ = self.write_at(address, data);
        }
    }

    /// Its status in a Sync Read, `None` if it is silent.
    fn sync_read(&mut self, address: u16, count: u16) -> Option<Vec<u8>> {
        if !self.answering() {
            return None;
        }
        Some(match self.read_at(address, count) {
            Ok(params) => self.status(0, &params),
            Err(e) => self.status(e, &[]),
        })
    }
}

/// The servos on one line, and the sync instructions the line carried.
#[derive(Debug, Clone, PartialEq)]
pub struct SimBus {
    servos: Vec<SimServo>,
    /// Sync Writes received.
    pub sync_writes: u64,
    /// Sync Reads received.
    pub sync_reads: u64,
}

impl SimBus {
    /// Servos at power-up, in the order given (which is not the order of their ids).
    pub fn new(servos: &[SimServoOptions]) -> Self {
        Self { servos: servos.iter().map(|&o| SimServo::new(o)).collect(), sync_writes: 0, sync_reads: 0 }
    }

    /// The servos.
    pub fn servos(&self) -> &[SimServo] {
        &self.servos
    }

    /// The servo with `id`.
    pub fn servo(&self, id: u8) -> Option<&SimServo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// Unplugs the servo with `id`; false if there is none.
    pub fn unplug(&mut self, id: u8) -> bool {
        self.servos.iter_mut().find(|s| s.id() == id).map(SimServo::unplug).is_some()
    }

    /// Answers what the parser found: the status packets the servos send, in order.
    pub fn handle(&mut self, parsed: &Parsed) -> Vec<u8> {
        if let Parsed::Packet(p) = parsed
            && matches!(p.instruction, instruction::SYNC_READ | instruction::SYNC_WRITE)
        {
            let Some(sync) = Sync::parse(p) else { return Vec::new() };
            return if p.instruction == instruction::SYNC_WRITE {
                self.sync_writes += 1;
                for (id, data) in &sync.servos {
                    if let Some(s) = self.servos.iter_mut().find(|s| s.id() == *id) {
                        s.sync_write(sync.address, data);
                    }
                }
                Vec::new()
            } else {
                self.sync_reads += 1;
                let mut replies = Vec::new();
                for (id, _) in &sync.servos {
                    let status = self.servos.iter_mut().find(|s| s.id() == *id);
                    match status.and_then(|s| s.sync_read(sync.address, sync.size)) {
                        Some(status) => replies.extend(status),
                        None => break,
                    }
                }
                replies
            };
        }
        self.servos.iter_mut().filter_map(|s| s.handle(parsed)).flatten().collect()
    }
}

fn overlaps(a: &std::ops::Range<usize>, b: &std::ops::Range<usize>) -> bool {
    a.start < b.end && b.start < a.end
}

/// How the simulated chain is set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimBusOptions {
    /// Its servos.
    pub servos: Vec<SimServoOptions>,
    /// The servo of this id is unplugged this long after the chain's first goals (a Sync
    /// Write: the run's first tick), mid-run however long the run took to start.
    pub unplug: Option<(u8, Duration)>,
}

impl SimBusOptions {
    /// Healthy servos of `servo`'s make with these ids.
    pub fn chain(ids: &[u8], servo: SimServoOptions) -> Self {
        Self { servos: ids.iter().map(|&id| SimServoOptions { id, ..servo }).collect(), unplug: None }
    }
}

impl From<SimServoOptions> for SimBusOptions {
    /// One servo alone on the line.
    fn from(servo: SimServoOptions) -> Self {
        Self { servos: vec![servo], unplug: None }
    }
}

/// The chain on the wire: a parser in front of it, and when to pull a servo's plug.
struct Wire {
    parser: Parser,
    bus: SimBus,
    /// The servo to unplug, how long after the first goals, and when (once they came).
    unplug: Option<(u8, Duration, Option<Instant>)>,
}

impl SimDevice for Wire {
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Output) {
        self.poll(now, out);
        for parsed in self.parser.push(bytes) {
            if let (Parsed::Packet(p), Some((_, after, at @ None))) = (&parsed, &mut self.unplug)
                && p.instruction == instruction::SYNC_WRITE
            {
                *at = Some(now + *after);
            }
            let reply = self.bus.handle(&parsed);
            if !reply.is_empty() {
                out.reply(&reply);
            }
        }
    }

    fn poll(&mut self, now: Instant, _out: &mut Output) -> Option<Instant> {
        let (id, _, at) = self.unplug?;
        let at = at?;
        if now < at {
            return Some(at);
        }
        self.bus.unplug(id);
        self.unplug = None;
        None
    }
}

/// How the simulated chain's serving ended, and its final state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimBusReport {
    /// Stopped or unplugged.
    pub ending: Ending,
    /// The chain as it was at the end.
    pub bus: SimBus,
}

impl SimBusReport {
    /// The first servo (the only one of a chain of one).
    pub fn servo(&self) -> &SimServo {
        &self.bus.servos[0]
    }
}

/// Serves a simulated chain on a new pty linked at `link` until `control` stops or unplugs it.
pub fn serve(
    link: &Path,
    options: impl Into<SimBusOptions>,
    control: &SimControl,
) -> Result<SimBusReport, PtyError> {
    serve_pty(SimPty::create(link)?, options, control)
}

/// Serves a simulated chain on `pty` (so a caller can create the link before starting the
/// thread that serves it); the link goes when serving ends.
pub fn serve_pty(
    mut pty: SimPty,
    options: impl Into<SimBusOptions>,
    control: &SimControl,
) -> Result<SimBusReport, PtyError> {
    let options = options.into();
    let unplug = options.unplug.map(|(id, after)| (id, after, None));
    let mut wire = Wire { parser: Parser::new(), bus: SimBus::new(&options.servos), unplug };
    let ending = serve_device(&mut pty, &mut wire, control)?;
    drop(pty);
    Ok(SimBusReport { ending, bus: wire.bus })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamixel_protocol::{instruction_packet, status_packet};

    fn ask(servo: &mut SimServo, instruction: u8, params: &[u8]) -> Option<Packet> {
        let bytes = instruction_packet(1, instruction, params);
        let parsed = Parser::new().push(&bytes);
        let reply = servo.handle(&parsed[0])?;
        match Parser::new().push(&reply).pop() {
            Some(Parsed::Packet(p)) => Some(p),
            other => panic!("{other:?}"),
        }
    }

    fn write(servo: &mut SimServo, field: Field, value: u32) -> u8 {
        let mut params = field.address.to_le_bytes().to_vec();
        params.extend_from_slice(&value.to_le_bytes()[..usize::from(field.size)]);
        ask(servo, instruction::WRITE, &params).unwrap().error
    }

    fn read(servo: &mut SimServo, field: Field) -> u32 {
        let mut params = field.address.to_le_bytes().to_vec();
        params.extend_from_slice(&field.size.to_le_bytes());
        let p = ask(servo, instruction::READ, &params).unwrap();
        assert_eq!(p.error, 0);
        let mut b = [0u8; 4];
        b[..p.params.len()].copy_from_slice(&p.params);
        u32::from_le_bytes(b)
    }

    #[test]
    fn answers_a_ping_with_its_model_as_the_e_manual_shows() {
        let mut s = SimServo::new(SimServoOptions { model: 1030, firmware: 38, ..Default::default() });
        let bytes = instruction_packet(1, instruction::PING, &[]);
        let reply = s.handle(&Parser::new().push(&bytes)[0]).unwrap();
        assert_eq!(reply, status_packet(1, 0, &[0x06, 0x04, 0x26]));
        let other = instruction_packet(2, instruction::PING, &[]);
        assert_eq!(s.handle(&Parser::new().push(&other)[0]), None, "not its id");
    }

    #[test]
    fn moves_toward_the_goal_at_a_limited_speed_only_with_torque() {
        let mut s = SimServo::new(SimServoOptions { speed: 10, ..Default::default() });
        assert_eq!(write(&mut s, table::GOAL_POSITION, 2073), 0);
        assert_eq!(read(&mut s, table::PRESENT_POSITION), 2048, "no torque: no motion");
        assert_eq!(write(&mut s, table::TORQUE_ENABLE, 1), 0);
        assert_eq!(read(&mut s, table::PRESENT_POSITION), 2058);
        assert_eq!(read(&mut s, table::MOVING), 1);
        assert_eq!(read(&mut s, table::PRESENT_POSITION), 2068);
        assert_eq!(read(&mut s, table::PRESENT_POSITION), 2073, "stops at the goal");
        assert_eq!(read(&mut s, table::MOVING), 0);
        assert_eq!(write(&mut s, table::GOAL_POSITION, 2000), 0);
        assert_eq!(read(&mut s, table::PRESENT_POSITION), 2063);
    }

    #[test]
    fn refuses_what_a_real_servo_refuses() {
        let mut s = SimServo::new(SimServoOptions::default());
        assert_eq!(write(&mut s, table::PRESENT_POSITION, 0), error::ACCESS, "read only");
        assert_eq!(write(&mut s, table::OPERATING_MODE, 2), error::DATA_RANGE);
        assert_eq!(write(&mut s, table::TORQUE_ENABLE, 1), 0);
        assert_eq!(write(&mut s, table::OPERATING_MODE, 3), error::ACCESS, "EEPROM with the torque on");
        assert_eq!(write(&mut s, table::GOAL_POSITION, 5000), error::DATA_LIMIT);
        assert_eq!(s.goal(), 2048, "a refused write changes nothing");
        assert_eq!(ask(&mut s, 0x42, &[]).unwrap().error, error::INSTRUCTION);
        let mut bad = instruction_packet(1, instruction::PING, &[]);
        *bad.last_mut().unwrap() ^= 0xFF;
        let reply = s.handle(&Parser::new().push(&bad)[0]).unwrap();
        assert_eq!(reply, status_packet(1, error::CRC, &[]));
    }

    #[test]
    fn injected_faults() {
        let mut mute = SimServo::new(SimServoOptions { fault: Fault::Mute, ..Default::default() });
        assert!(ask(&mut mute, instruction::PING, &[]).is_none());
        let refuse =
            Fault::Refuse { address: table::GOAL_POSITION.address, error: error::RESULT_FAIL, after: 1 };
        let mut s = SimServo::new(SimServoOptions { fault: refuse, ..Default::default() });
        assert_eq!(write(&mut s, table::GOAL_POSITION, 2050), 0);
        assert_eq!(write(&mut s, table::GOAL_POSITION, 2051), error::RESULT_FAIL);
        let mut down = SimServo::new(SimServoOptions { fault: Fault::Alert(0x20), ..Default::default() });
        assert_eq!(ask(&mut down, instruction::PING, &[]).unwrap().error, dxl::ALERT);
        let status = ask(&mut down, instruction::READ, &[70, 0, 1, 0]).unwrap();
        assert_eq!((status.error, status.params), (dxl::ALERT, vec![0x20]));
    }

    fn statuses(bytes: &[u8]) -> Vec<Packet> {
        Parser::new()
            .push(bytes)
            .into_iter()
            .map(|p| match p {
                Parsed::Packet(p) => p,
                other => panic!("{other:?}"),
            })
            .collect()
    }

    fn on_bus(bus: &mut SimBus, id: u8, instruction: u8, params: &[u8]) -> Vec<Packet> {
        let bytes = instruction_packet(id, instruction, params);
        statuses(&bus.handle(&Parser::new().push(&bytes)[0]))
    }

    #[test]
    fn a_chain_takes_one_sync_write_and_answers_a_sync_read_in_the_order_asked() {
        let mut bus = SimBus::new(&SimBusOptions::chain(&[1, 2, 3], SimServoOptions::default()).servos);
        let goals = dxl::sync_write_params(table::GOAL_POSITION, &[(3, 2100), (1, 2000)]);
        assert!(on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_WRITE, &goals).is_empty(), "no status");
        assert_eq!(
            (bus.sync_writes, bus.servo(1).unwrap().goal(), bus.servo(2).unwrap().goal()),
            (1, 2000, 2048)
        );
        assert_eq!(bus.servo(3).unwrap().goal(), 2100);
        let torque = dxl::sync_write_params(table::TORQUE_ENABLE, &[(1, 1), (2, 1), (3, 1)]);
        on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_WRITE, &torque);
        let read = dxl::sync_read_params(table::PRESENT_POSITION, &[3, 1, 2]);
        let answers = on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_READ, &read);
        let got: Vec<(u8, u32)> =
            answers.iter().map(|p| (p.id, u32::from_le_bytes(p.params[..].try_into().unwrap()))).collect();
        assert_eq!(got, [(3, 2088), (1, 2008), (2, 2048)], "each stepped once toward its goal");
        assert_eq!(bus.sync_reads, 1);
        let s1 = bus.servo(1).unwrap();
        assert_eq!((s1.goals, s1.goal_min, s1.goal_max, s1.position_reads), (1, 2000, 2000, 1));
        // A goal beyond a servo's limits is refused without a word; the others take theirs.
        let beyond = dxl::sync_write_params(table::GOAL_POSITION, &[(1, 5000), (2, 2050)]);
        on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_WRITE, &beyond);
        assert_eq!((bus.servo(1).unwrap().goal(), bus.servo(2).unwrap().goal()), (2000, 2050));
        // One that does not add up is ignored by all.
        let mut cut = dxl::sync_write_params(table::GOAL_POSITION, &[(1, 2010)]);
        cut.pop();
        on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_WRITE, &cut);
        assert_eq!((bus.sync_writes, bus.servo(1).unwrap().goal()), (3, 2000));
    }

    #[test]
    fn a_silent_servo_silences_the_ones_after_it_in_a_sync_read() {
        let mut options = SimBusOptions::chain(&[1, 2, 3], SimServoOptions::default());
        options.servos[1].fault = Fault::SilentAfter(2);
        let mut bus = SimBus::new(&options.servos);
        let read = dxl::sync_read_params(table::PRESENT_POSITION, &[1, 2, 3]);
        for _ in 0..2 {
            assert_eq!(on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_READ, &read).len(), 3);
        }
        let ids: Vec<u8> =
            on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_READ, &read).iter().map(|p| p.id).collect();
        assert_eq!(ids, [1], "2 fell silent, and 3 waits for it");
        let ids: Vec<u8> = on_bus(
            &mut bus,
            BROADCAST_ID,
            instruction::SYNC_READ,
            &dxl::sync_read_params(table::PRESENT_POSITION, &[3, 2]),
        )
        .iter()
        .map(|p| p.id)
        .collect();
        assert_eq!(ids, [3], "asked first, 3 answers");
        assert!(on_bus(&mut bus, 2, instruction::PING, &[]).is_empty());
        assert!(bus.unplug(3) && !bus.unplug(9));
        assert!(on_bus(&mut bus, 3, instruction::PING, &[]).is_empty(), "unplugged");
        let pings: Vec<u8> =
            on_bus(&mut bus, BROADCAST_ID, instruction::PING, &[]).iter().map(|p| p.id).collect();
        assert_eq!(pings, [1], "a broadcast ping finds the one left");
        // An unplugged servo takes no goal either.
        let goals = dxl::sync_write_params(table::GOAL_POSITION, &[(1, 2000), (3, 2000)]);
        on_bus(&mut bus, BROADCAST_ID, instruction::SYNC_WRITE, &goals);
        assert_eq!((bus.servo(1).unwrap().goal(), bus.servo(3).unwrap().goal()), (2000, 2048));
    }
}
