//! A simulated BLED112 dongle with a Myo armband in range, on a pty, for testing the `myo`
//! backend without hardware. It answers the BGAPI commands the backend sends (scan, connect,
//! disconnect, attribute read and write) as the dongle does, with the Myo's firmware version
//! and GATT handles, and once raw EMG is on and the EMG characteristics are subscribed it
//! streams a notification of two samples every 10 ms, cycling over the four characteristics:
//! 200 samples a second. The samples are the simulated person of `acrl_emg::EmgSimulator`
//! following each joint's target trajectory with that joint's channel group (from the moment
//! EMG is switched on), so that a run on the simulated armband learns; they are sent at
//! [`COUNTS_PER_UNIT`] counts per unit of the simulator, saturating at the int8 range as a real
//! armband does.

use super::bgapi::{self, Address, Command, Message, cmd, myo, result};
use super::pty::{Ending, Output, PtyError, SimControl, SimDevice, SimPty, serve_device};
use acrl_arm::{JointVec, TrajectoryParams};
use acrl_emg::{ChannelGroup, EmgParams, EmgSimulator, Intent};
use std::path::Path;
use std::time::{Duration, Instant};

/// Counts per unit of the simulated person's EMG: the simulated armband reports the person at
/// half scale (a value of 1 arrives as 64/128 = 0.5), so its strongest reach saturates rarely.
pub const COUNTS_PER_UNIT: f64 = 64.0;

/// Notifications come this often, each with two samples.
pub const NOTIFICATION_PERIOD: Duration = Duration::from_millis(10);

/// How often the armband's advertisement is seen while scanning.
const ADVERTISING_PERIOD: Duration = Duration::from_millis(100);

/// A late notification older than this is dropped, as a radio link drops it.
const MAX_LAG: Duration = Duration::from_millis(200);

/// The handles of the armband's attribute table (writes elsewhere are to no attribute).
const ATTRIBUTE_HANDLES: std::ops::RangeInclusive<u16> = 0x01..=0x40;

/// The connection handle the dongle gives.
const HANDLE: u8 = 0;

/// How the simulated dongle and armband are set up.
#[derive(Debug, Clone, PartialEq)]
pub struct SimDongleOptions {
    /// The armband's address, least significant byte first (as BGAPI carries it).
    pub address: Address,
    /// Its firmware version: major, minor, patch, hardware revision.
    pub firmware: [u16; 4],
    /// Another device (not a Myo) that advertises too.
    pub other_device: bool,
    /// The simulated person's EMG.
    pub emg: EmgParams,
    /// The channels of each joint's control signal.
    pub groups: Vec<ChannelGroup>,
    /// What the person follows with each joint.
    pub targets: Vec<TrajectoryParams>,
    /// The seed of the person's EMG noise.
    pub seed: u64,
    /// After this many notifications the armband goes out of range: the dongle reports the
    /// connection lost (link supervision timeout).
    pub disconnect_after: Option<u64>,
}

impl SimDongleOptions {
    /// The paper's simulated person on an armband with a made-up address and firmware 1.5.1970.
    pub fn paper() -> Self {
        let c = acrl_shared::Config::paper();
        Self {
            address: bgapi::address_from_printed([0xd4, 0xf5, 0x13, 0x7a, 0x2b, 0x01]),
            firmware: [1, 5, 1970, 2],
            other_device: true,
            groups: vec![c.emg.group()],
            emg: c.emg,
            targets: vec![c.target],
            seed: acrl_shared::seeds::stream_seed(c.run.seed, acrl_shared::seeds::Stream::Emg),
            disconnect_after: None,
        }
    }
}

/// The simulated person's EMG, sample by sample.
#[derive(Debug, Clone)]
struct Person {
    sim: EmgSimulator,
    /// One a joint.
    intents: Vec<Intent>,
    taken: u64,
}

impl Person {
    fn next(&mut self) -> [i8; myo::CHANNELS] {
        let mut reaches = JointVec::zeros();
        for (r, intent) in reaches.iter_mut().zip(&mut self.intents) {
            *r = intent.reach(self.taken);
        }
        let raw = self.sim.next_joints(&reaches);
        self.taken += 1;
        raw.map(|v| (v * COUNTS_PER_UNIT).round().clamp(f64::from(i8::MIN), f64::from(i8::MAX)) as i8)
    }
}

/// The dongle and the armband: what is connected, subscribed and switched on.
#[derive(Debug, Clone)]
pub struct SimDongle {
    options: SimDongleOptions,
    person: Person,
    scanning: Option<Instant>,
    /// Connect attempt pending toward the Myo (answered on the next poll).
    connecting: bool,
    connected: bool,
    subscribed: [bool; 4],
    emg_mode: u8,
    never_sleep: bool,
    /// When the next notification is due, while streaming.
    next_notification: Option<Instant>,
    /// Notifications sent.
    pub notifications: u64,
    /// Notifications dropped (the backend too slow, or the process stalled).
    pub dropped: u64,
    /// Commands answered.
    pub commands: u64,
}

impl SimDongle {
    /// A dongle with the armband in range, nothing connected.
    pub fn new(options: SimDongleOptions) -> Self {
        let delay = options.emg.sim.delay_s;
        let person = Person {
            sim: EmgSimulator::with_groups(&options.emg, &options.groups, options.seed),
            intents: options.targets.iter().map(|t| Intent::new(t, myo::SAMPLE_RATE_HZ, delay)).collect(),
            taken: 0,
        };
        Self {
            options,
            person,
            scanning: None,
            connecting: false,
            connected: false,
            subscribed: [false; 4],
            emg_mode: myo::EMG_NONE,
            never_sleep: false,
            next_notification: None,
            notifications: 0,
            dropped: 0,
            commands: 0,
        }
    }

    /// True while a connection is up.
    pub fn connected(&self) -> bool {
        self.connected
    }

    /// True while EMG streams (raw mode on and at least one characteristic subscribed).
    pub fn streaming(&self) -> bool {
        self.connected && self.emg_mode == myo::EMG_RAW && self.subscribed.iter().any(|&s| s)
    }

    /// True once the backend asked the armband never to sleep.
    pub fn never_sleep(&self) -> bool {
        self.never_sleep
    }

    /// The answers to one command (a response, then any events).
    pub fn handle(&mut self, command: &Command, now: Instant) -> Vec<Message> {
        self.commands += 1;
        let response = |id, result| Message::Response { id, result, connection: None };
        match *command {
            Command::EndProcedure => {
                let was = self.scanning.take().is_some() || std::mem::take(&mut self.connecting);
                vec![response(cmd::GAP_END_PROCEDURE, if was { 0 } else { result::WRONG_STATE })]
            }
            Command::Disconnect { connection } => {
                let id = cmd::CONNECTION_DISCONNECT;
                if connection == HANDLE && self.connected {
                    self.drop_connection();
                    vec![
                        Message::Response { id, result: 0, connection: Some(connection) },
                        Message::Disconnected { connection, reason: result::LOCAL_TERMINATED },
                    ]
                } else {
                    vec![Message::Response {
                        id,
                        result: result::NOT_CONNECTED,
                        connection: Some(connection),
                    }]
                }
            }
            Command::Discover { .. } => {
                self.scanning = Some(now);
                vec![response(cmd::GAP_DISCOVER, 0)]
            }
            Command::ConnectDirect { address, .. } => {
                // Accepted whatever the address; only the armband's address ever connects.
                self.connecting = address == self.options.address;
                vec![Message::Response { id: cmd::GAP_CONNECT_DIRECT, result: 0, connection: Some(HANDLE) }]
            }
            Command::ReadByHandle { connection, handle } => {
                let id = cmd::ATTCLIENT_READ_BY_HANDLE;
                if !self.connected || connection != HANDLE {
                    return vec![Message::Response {
                        id,
                        result: result::NOT_CONNECTED,
                        connection: Some(connection),
                    }];
                }
                let ok = Message::Response { id, result: 0, connection: Some(connection) };
                if handle == myo::FIRMWARE_HANDLE {
                    let value = self.options.firmware.iter().flat_map(|v| v.to_le_bytes()).collect();
                    vec![ok, Message::Value { connection, handle, kind: bgapi::VALUE_READ, value }]
                } else {
                    vec![
                        ok,
                        Message::ProcedureCompleted { connection, result: result::INVALID_HANDLE, handle },
                    ]
                }
            }
            Command::AttributeWrite { connection, handle, ref data } => {
                let id = cmd::ATTCLIENT_ATTRIBUTE_WRITE;
                if !self.connected || connection != HANDLE {
                    return vec![Message::Response {
                        id,
                        result: result::NOT_CONNECTED,
                        connection: Some(connection),
                    }];
                }
                let result = self.write(handle, data, now);
                vec![
                    Message::Response { id, result: 0, connection: Some(connection) },
                    Message::ProcedureCompleted { connection, result, handle },
                ]
            }
        }
    }

    /// Applies an attribute write; the ATT result.
    fn write(&mut self, handle: u16, data: &[u8], now: Instant) -> u16 {
        if let Some(i) = myo::EMG_CCCD_HANDLES.iter().position(|&h| h == handle) {
            self.subscribed[i] = data == myo::NOTIFY_ON;
        } else if handle == myo::COMMAND_HANDLE {
            match data {
                [myo::CMD_SET_MODE, 3, emg, _imu, _classifier] => self.emg_mode = *emg,
                [myo::CMD_SET_SLEEP_MODE, 1, mode] => self.never_sleep = *mode == myo::SLEEP_NEVER,
                _ => {}
            }
        } else if !ATTRIBUTE_HANDLES.contains(&handle) {
            return result::INVALID_HANDLE;
        }
        // The stream starts the moment raw mode and a subscription are both on.
        match (self.streaming(), self.next_notification) {
            (true, None) => self.next_notification = Some(now),
            (false, Some(_)) => self.next_notification = None,
            _ => {}
        }
        0
    }

    fn drop_connection(&mut self) {
        self.connected = false;
        self.subscribed = [false; 4];
        self.emg_mode = myo::EMG_NONE;
        self.next_notification = None;
    }

    /// What the dongle sends by itself by `now` (advertisements, the connection coming up,
    /// EMG), and when it next will.
    pub fn poll(&mut self, now: Instant) -> (Vec<Message>, Option<Instant>) {
        let mut out = Vec::new();
        if self.connecting {
            self.connecting = false;
            self.connected = true;
            let flags = bgapi::FLAG_CONNECTED | bgapi::FLAG_COMPLETED;
            out.push(Message::Status { connection: HANDLE, flags, address: self.options.address });
        }
        if let Some(due) = self.scanning
            && now >= due
        {
            if self.options.other_device {
                let data = vec![0x02, 0x01, 0x06, 0x05, 0x09, b'l', b'a', b'm', b'p'];
                out.push(Message::ScanResponse { address: [9, 9, 9, 9, 9, 9], address_type: 0, data });
            }
            let data = myo::advertising_data();
            out.push(Message::ScanResponse { address: self.options.address, address_type: 0, data });
            self.scanning = Some(now + ADVERTISING_PERIOD);
        }
        while let Some(due) = self.next_notification
            && now >= due
        {
            if now - due > MAX_LAG {
                self.dropped += 1;
                self.person.next();
                self.person.next();
            } else {
                let k = (self.notifications % 4) as usize;
                let samples = [self.person.next(), self.person.next()];
                if self.subscribed[k] {
                    out.push(Message::Value {
                        connection: HANDLE,
                        handle: myo::EMG_HANDLES[k],
                        kind: bgapi::VALUE_NOTIFY,
                        value: myo::encode_emg(&samples),
                    });
                }
                self.notifications += 1;
                if self.options.disconnect_after.is_some_and(|n| self.notifications >= n) {
                    self.drop_connection();
                    out.push(Message::Disconnected {
                        connection: HANDLE,
                        reason: result::CONNECTION_TIMEOUT,
                    });
                    break;
                }
            }
            self.next_notification = Some(due + NOTIFICATION_PERIOD);
        }
        let next = [self.scanning, self.next_notification].into_iter().flatten().min();
        (out, next)
    }
}

/// The dongle on the wire: a BGAPI parser in front of it.
struct Wire {
    parser: bgapi::Parser,
    dongle: SimDongle,
}

impl SimDevice for Wire {
    fn receive(&mut self, bytes: &[u8], now: Instant, out: &mut Output) {
        for p in self.parser.push(bytes) {
            // Commands the dongle does not know get no answer: the backend's timeout says so.
            if let Some(Ok(c)) = Command::decode(&p) {
                for m in self.dongle.handle(&c, now) {
                    out.reply(&m.encode().encode());
                }
            }
        }
    }

    fn poll(&mut self, now: Instant, out: &mut Output) -> Option<Instant> {
        let (messages, next) = self.dongle.poll(now);
        for m in messages {
            let bytes = m.encode().encode();
            if matches!(m, Message::Value { kind: bgapi::VALUE_NOTIFY, .. }) {
                out.stream(bytes);
            } else {
                out.reply(&bytes);
            }
        }
        next
    }

    fn dropped(&mut self, packets: u64) {
        self.dongle.dropped += packets;
    }
}

/// How the simulated dongle's serving ended, and its final state.
#[derive(Debug, Clone)]
pub struct SimDongleReport {
    /// Stopped or unplugged.
    pub ending: Ending,
    /// The dongle as it was at the end.
    pub dongle: SimDongle,
}

/// Serves a simulated dongle on a new pty linked at `link` until `control` stops or unplugs it.
pub fn serve(
    link: &Path,
    options: SimDongleOptions,
    control: &SimControl,
) -> Result<SimDongleReport, PtyError> {
    serve_pty(SimPty::create(link)?, options, control)
}

/// Serves a simulated dongle on `pty`; the link goes when serving ends.
pub fn serve_pty(
    mut pty: SimPty,
    options: SimDongleOptions,
    control: &SimControl,
) -> Result<SimDongleReport, PtyError> {
    let mut wire = Wire { parser: bgapi::Parser::new(), dongle: SimDongle::new(options) };
    let ending = serve_device(&mut pty, &mut wire, control)?;
    drop(pty);
    Ok(SimDongleReport { ending, dongle: wire.dongle })
}

#[cfg(test)]
mod tests {
    use super::*;
    use acrl_emg::Conditioner;

    fn connect(d: &mut SimDongle, now: Instant) {
        let addr = d.options.address;
        d.handle(&Command::ConnectDirect { address: addr, address_type: 0 }, now);
        let (m, _) = d.poll(now);
        assert!(matches!(m[0], Message::Status { connection: 0, flags: 5, .. }), "{m:?}");
    }

    fn write(d: &mut SimDongle, handle: u16, data: &[u8], now: Instant) -> Vec<Message> {
        d.handle(&Command::AttributeWrite { connection: 0, handle, data: data.to_vec() }, now)
    }

    #[test]
    fn scanning_finds_the_myo_among_other_devices() {
        let mut d = SimDongle::new(SimDongleOptions::paper());
        let t = Instant::now();
        let r = d.handle(&Command::EndProcedure, t);
        assert_eq!(
            r,
            vec![Message::Response {
                id: cmd::GAP_END_PROCEDURE,
                result: result::WRONG_STATE,
                connection: None
            }]
        );
        d.handle(&Command::Discover { mode: 1 }, t);
        let (m, next) = d.poll(t);
        assert_eq!(m.len(), 2);
        let myos: Vec<_> = m
            .iter()
            .filter(|m| matches!(m, Message::ScanResponse { data, .. } if myo::advertises_myo(data)))
            .collect();
        assert_eq!(myos.len(), 1);
        assert_eq!(next, Some(t + ADVERTISING_PERIOD));
        assert_eq!(
            d.handle(&Command::EndProcedure, t)[0],
            Message::Response { id: cmd::GAP_END_PROCEDURE, result: 0, connection: None }
        );
    }

    #[test]
    fn streams_two_samples_per_notification_at_200_hz_once_raw_emg_is_on() {
        let mut d = SimDongle::new(SimDongleOptions::paper());
        let t = Instant::now();
        connect(&mut d, t);
        let r = d.handle(&Command::ReadByHandle { connection: 0, handle: myo::FIRMWARE_HANDLE }, t);
        assert!(matches!(&r[1], Message::Value { value, .. } if value[..2] == [1, 0]), "{r:?}");
        for h in myo::EMG_CCCD_HANDLES {
            let r = write(&mut d, h, &myo::NOTIFY_ON, t);
            assert!(matches!(r[1], Message::ProcedureCompleted { result: 0, .. }), "{r:?}");
        }
        assert!(!d.streaming(), "not before raw mode");
        write(&mut d, myo::COMMAND_HANDLE, &myo::set_mode(myo::EMG_RAW, 0, 0), t);
        assert!(d.streaming());
        let (m, _) = d.poll(t + Duration::from_millis(95));
        assert_eq!(m.len(), 10, "one notification every 10 ms");
        let handles: Vec<u16> = m
            .iter()
            .map(|m| match m {
                Message::Value { handle, value, .. } => {
                    assert_eq!(value.len(), 16);
                    *handle
                }
                _ => panic!(),
            })
            .collect();
        assert_eq!(handles[..5], [0x2B, 0x2E, 0x31, 0x34, 0x2B]);
        let r = write(&mut d, 0x99, &[1], t);
        assert!(matches!(r[1], Message::ProcedureCompleted { result: result::INVALID_HANDLE, .. }), "{r:?}");
        write(&mut d, myo::COMMAND_HANDLE, &myo::set_mode(myo::EMG_NONE, 0, 0), t);
        assert!(d.poll(t + Duration::from_millis(200)).0.is_empty(), "EMG off stops the stream");
    }

    #[test]
    fn the_simulated_person_makes_a_two_phase_signal_in_int8() {
        let o = SimDongleOptions::paper();
        let mut d = SimDongle::new(o.clone());
        let mut c = Conditioner::new(&o.emg);
        let half = (o.targets[0].period_s / 2.0 * myo::SAMPLE_RATE_HZ) as usize;
        let (mut reach, mut retract) = (0.0, 0.0);
        // Samples 2 s into each half, when the person holds still at the level.
        for n in 0..2 * half {
            let s = c.push(&myo::scale(&d.person.next()));
            let phase = n % (2 * half);
            if (400..half).contains(&phase) {
                reach += s;
            } else if (half + 400..2 * half).contains(&phase) {
                retract += s;
            }
        }
        let (reach, retract) = (reach / (half - 400) as f64, retract / (half - 400) as f64);
        assert!(reach > 2.5 * retract, "reach {reach}, retract {retract}");
        assert!(reach > 0.25 && reach < 0.5, "half scale: {reach}");
    }

    #[test]
    fn going_out_of_range_is_reported_as_a_lost_connection() {
        let mut o = SimDongleOptions::paper();
        o.disconnect_after = Some(3);
        let mut d = SimDongle::new(o);
        let t = Instant::now();
        connect(&mut d, t);
        write(&mut d, myo::EMG_CCCD_HANDLES[0], &myo::NOTIFY_ON, t);
        write(&mut d, myo::COMMAND_HANDLE, &myo::set_mode(myo::EMG_RAW, 0, 0), t);
        let (m, next) = d.poll(t + Duration::from_millis(100));
        assert_eq!(
            m.last(),
            Some(&Message::Disconnected { connection: 0, reason: result::CONNECTION_TIMEOUT })
        );
        assert_eq!(next, None);
        assert!(!d.connected());
    }

    #[test]
    fn each_joint_of_the_simulated_person_drives_its_own_channels() {
        let mut o = SimDongleOptions::paper();
        let (elbow, wrist) = (
            ChannelGroup { flexors: vec![0], extensors: vec![4] },
            ChannelGroup { flexors: vec![1], extensors: vec![5] },
        );
        o.groups = vec![elbow.clone(), wrist.clone()];
        // The wrist reaches half a period after the elbow: while one reaches, the other is back.
        let mut late = o.targets[0].clone();
        late.phase_s = late.period_s / 2.0;
        o.targets.push(late);
        let mut d = SimDongle::new(o.clone());
        let mut c = [&elbow, &wrist].map(|g| Conditioner::of_group(g, o.emg.tau));
        let half = (o.targets[0].period_s / 2.0 * myo::SAMPLE_RATE_HZ) as usize;
        let mut level = [[0.0; 2]; 2];
        for n in 0..2 * half {
            let raw = myo::scale(&d.person.next());
            let s = c.each_mut().map(|c| c.push(&raw));
            for (j, s) in s.iter().enumerate() {
                if (400..half).contains(&n) {
                    level[j][0] += s;
                } else if (half + 400..2 * half).contains(&n) {
                    level[j][1] += s;
                }
            }
        }
        assert!(level[0][0] > 2.5 * level[0][1], "the elbow reaches first: {level:?}");
        assert!(level[1][1] > 2.5 * level[1][0], "then the wrist: {level:?}");
    }
}
