//! The `emg` role's hardware backend: raw EMG from a Myo armband through the BLED112 USB dongle,
//! speaking BGAPI over the dongle's serial port. Connecting: end any scan, close connections a
//! crashed run left open, scan for the first advertiser of the Myo service (or take the
//! configured address), connect, check the firmware version, keep the armband awake, enable the
//! notifications of the four EMG characteristics and set raw EMG mode. Then every notification
//! brings two samples of eight int8 channels, 200 samples a second; [`MyoEmg::next_sample`]
//! hands them out one at a time as `value / 128`.
//!
//! Every read has a timeout; the dongle vanishing, the armband disconnecting or going quiet
//! becomes a [`DeviceError`] naming the device, and the armband is then given up.

use super::bgapi::{self, Address, Message, Packet, myo};
use super::{DeviceError, FaultKind, io_says_gone, seconds, why_not_open};
use acrl_shared::devices::{MyoParams, parse_bluetooth_address};
use serial2::SerialPort;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The connection handles a BLED112 can have; a crashed run may have left any of them open.
const CONNECTION_HANDLES: std::ops::RangeInclusive<u8> = 0..=2;

/// A raw EMG sample: each channel as `value / 128`.
pub type Sample = [f64; myo::CHANNELS];

/// A connected armband streaming raw EMG.
#[derive(Debug)]
pub struct MyoEmg {
    port: SerialPort,
    path: PathBuf,
    parser: bgapi::Parser,
    /// Messages read while waiting for another, oldest first.
    pending: VecDeque<Message>,
    samples: VecDeque<Sample>,
    connection: Option<u8>,
    address: Address,
    firmware: [u16; 4],
    response_timeout: Duration,
    data_timeout: Duration,
    lost: Option<DeviceError>,
    notifications: u64,
}

impl MyoEmg {
    /// Opens the dongle at `path`, connects to the armband and starts raw EMG.
    pub fn connect(path: &Path, p: &MyoParams) -> Result<Self, DeviceError> {
        let port = SerialPort::open(path, p.baud).map_err(|e| {
            let why = why_not_open(&e, "dongle");
            DeviceError::lost(
                FaultKind::Unavailable,
                format!("cannot open the BLED112 dongle {}: {why}", path.display()),
            )
        })?;
        // What an earlier session left in the line is no answer to anything of ours.
        let _ = port.discard_input_buffer();
        let mut me = Self {
            port,
            path: path.to_path_buf(),
            parser: bgapi::Parser::new(),
            pending: VecDeque::new(),
            samples: VecDeque::new(),
            connection: None,
            address: [0; 6],
            firmware: [0; 4],
            response_timeout: seconds(p.response_timeout_ms / 1e3),
            data_timeout: seconds(p.data_timeout_ms / 1e3),
            lost: None,
            notifications: 0,
        };
        if let Err(e) = me.start(p) {
            let e = DeviceError::lost(e.kind, format!("{}: cannot start the Myo: {}", me.who(), e.message));
            me.lost = Some(e.clone());
            return Err(e);
        }
        Ok(me)
    }

    fn who(&self) -> String {
        format!("BLED112 dongle {}", self.path.display())
    }

    fn start(&mut self, p: &MyoParams) -> Result<(), DeviceError> {
        self.command(bgapi::gap_end_procedure(), "gap_end_procedure").map_err(|e| {
            if e.kind == FaultKind::NoAnswer {
                DeviceError::new(e.kind, format!("{} (is it a BLED112 dongle?)", e.message))
            } else {
                e
            }
        })?;
        for h in CONNECTION_HANDLES {
            let result = self.command(bgapi::connection_disconnect(h), "connection_disconnect")?;
            if result == 0 {
                // It was open: let its disconnection pass before a new connection takes the handle.
                let until = Instant::now() + self.response_timeout;
                self.wait_for(
                    until,
                    |m| matches!(m, Message::Disconnected { connection, .. } if *connection == h),
                )?;
            }
        }
        let (address, address_type) = match &p.address {
            Some(text) => {
                let printed = parse_bluetooth_address(text)
                    .map_err(|e| DeviceError::lost(FaultKind::Unavailable, e.to_string()))?;
                (bgapi::address_from_printed(printed), bgapi::ADDRESS_PUBLIC)
            }
            None => self.scan(seconds(p.scan_timeout_s))?,
        };
        self.address = address;
        self.open_connection(address, address_type, seconds(p.connect_timeout_s))?;
        self.read_firmware()?;
        if p.never_sleep {
            self.write_attribute(
                myo::COMMAND_HANDLE,
                &myo::set_sleep_mode(myo::SLEEP_NEVER),
                "set sleep mode",
            )?;
        }
        for handle in myo::EMG_CCCD_HANDLES {
            self.write_attribute(handle, &myo::NOTIFY_ON, "enable EMG notifications")?;
        }
        let raw = myo::set_mode(myo::EMG_RAW, myo::IMU_NONE, myo::CLASSIFIER_DISABLED);
        self.write_attribute(myo::COMMAND_HANDLE, &raw, "set raw EMG mode")
    }

    fn scan(&mut self, timeout: Duration) -> Result<(Address, u8), DeviceError> {
        let result = self.command(bgapi::gap_discover(bgapi::DISCOVER_GENERIC), "gap_discover")?;
        if result != 0 {
            return Err(refused("gap_discover", result));
        }
        let until = Instant::now() + timeout;
        let found = self.wait_for(
            until,
            |m| matches!(m, Message::ScanResponse { data, .. } if myo::advertises_myo(data)),
        );
        let _ = self.command(bgapi::gap_end_procedure(), "gap_end_procedure");
        match found? {
            Some(Message::ScanResponse { address, address_type, .. }) => Ok((address, address_type)),
            _ => Err(DeviceError::new(
                FaultKind::NoAnswer,
                format!(
                    "no Myo armband found within {timeout:?} of scanning (is it charged and awake? \
                     devices.myo.address picks one)"
                ),
            )),
        }
    }

    fn open_connection(
        &mut self,
        address: Address,
        address_type: u8,
        timeout: Duration,
    ) -> Result<(), DeviceError> {
        let printed = bgapi::format_address(&address);
        let (result, handle) =
            self.request(bgapi::gap_connect_direct(&address, address_type), "gap_connect_direct")?;
        if result != 0 {
            return Err(refused("gap_connect_direct", result));
        }
        let Some(h) = handle else {
            return Err(DeviceError::new(
                FaultKind::Protocol,
                "gap_connect_direct: the response has no connection handle",
            ));
        };
        let until = Instant::now() + timeout;
        let up = self.wait_for(until, |m| match m {
            Message::Status { connection, flags, .. } => {
                *connection == h && flags & bgapi::FLAG_CONNECTED != 0
            }
            Message::Disconnected { connection, .. } => *connection == h,
            _ => false,
        })?;
        match up {
            Some(Message::Status { .. }) => {
                self.connection = Some(h);
                Ok(())
            }
            Some(Message::Disconnected { reason, .. }) => Err(DeviceError::new(
                FaultKind::Gone,
                format!("the armband {printed} dropped the connection: {}", bgapi::result_meaning(reason)),
            )),
            _ => {
                let _ = self.command(bgapi::gap_end_procedure(), "gap_end_procedure");
                Err(DeviceError::new(
                    FaultKind::NoAnswer,
                    format!("no Myo at {printed} answered within {timeout:?}"),
                ))
            }
        }
    }

    fn read_firmware(&mut self) -> Result<(), DeviceError> {
        let h = self.connection.unwrap_or(0);
        let result = self
            .command(bgapi::attclient_read_by_handle(h, myo::FIRMWARE_HANDLE), "read the firmware version")?;
        if result != 0 {
            return Err(refused("read the firmware version", result));
        }
        let until = Instant::now() + self.response_timeout;
        let got = self.wait_for(until, |m| match m {
            Message::Value { handle, .. } | Message::ProcedureCompleted { handle, .. } => {
                *handle == myo::FIRMWARE_HANDLE
            }
            _ => false,
        })?;
        match got {
            Some(Message::Value { value, .. }) if value.len() == 8 => {
                for (f, b) in self.firmware.iter_mut().zip(value.chunks_exact(2)) {
                    *f = u16::from_le_bytes([b[0], b[1]]);
                }
                if self.firmware[0] == 0 {
                    return Err(DeviceError::new(
                        FaultKind::Unavailable,
                        format!(
                            "firmware {} is too old for raw EMG (1.x is needed)",
                            self.firmware_version()
                        ),
                    ));
                }
                Ok(())
            }
            Some(Message::Value { value, .. }) => Err(DeviceError::new(
                FaultKind::Protocol,
                format!("a firmware version of {} bytes (expected 8): is it a Myo?", value.len()),
            )),
            Some(Message::ProcedureCompleted { result, .. }) => {
                Err(refused("read the firmware version", result))
            }
            _ => Err(DeviceError::new(
                FaultKind::NoAnswer,
                format!("the armband did not send its firmware version within {:?}", self.response_timeout),
            )),
        }
    }

    /// Writes an attribute and waits until the armband confirms it.
    fn write_attribute(&mut self, handle: u16, data: &[u8], what: &str) -> Result<(), DeviceError> {
        let h = self.connection.unwrap_or(0);
        let result = self.command(bgapi::attclient_attribute_write(h, handle, data), what)?;
        if result != 0 {
            return Err(refused(what, result));
        }
        let until = Instant::now() + self.response_timeout;
        match self
            .wait_for(until, |m| matches!(m, Message::ProcedureCompleted { handle: x, .. } if *x == handle))?
        {
            Some(Message::ProcedureCompleted { result: 0, .. }) => Ok(()),
            Some(Message::ProcedureCompleted { result, .. }) => Err(refused(what, result)),
            _ => Err(DeviceError::new(
                FaultKind::NoAnswer,
                format!(
                    "the armband did not confirm `{what}` (handle 0x{handle:04X}) within {:?}",
                    self.response_timeout
                ),
            )),
        }
    }

    /// Sends a command and returns its response's result code.
    fn command(&mut self, packet: Packet, what: &str) -> Result<u16, DeviceError> {
        self.request(packet, what).map(|(result, _)| result)
    }

    /// Sends a command and returns its response's result code and connection handle.
    fn request(&mut self, packet: Packet, what: &str) -> Result<(u16, Option<u8>), DeviceError> {
        let id = packet.id;
        self.send(&packet, what)?;
        let until = Instant::now() + self.response_timeout;
        match self.wait_for(until, |m| matches!(m, Message::Response { id: r, .. } if *r == id))? {
            Some(Message::Response { result, connection, .. }) => Ok((result, connection)),
            _ => Err(DeviceError::new(
                FaultKind::NoAnswer,
                format!("no response to {what} within {} ms", self.response_timeout.as_millis()),
            )),
        }
    }

    fn send(&mut self, packet: &Packet, what: &str) -> Result<(), DeviceError> {
        self.port.write_all(&packet.encode()).map_err(|e| self.io_error(&format!("sending {what}"), &e))
    }

    /// Reads until a message satisfies `want` (returned) or `until` passes (`None`). EMG met on
    /// the way is kept; a disconnection of the armband's connection is an error.
    fn wait_for(
        &mut self,
        until: Instant,
        want: impl Fn(&Message) -> bool,
    ) -> Result<Option<Message>, DeviceError> {
        loop {
            while let Some(m) = self.pending.pop_front() {
                if want(&m) {
                    return Ok(Some(m));
                }
                self.absorb(m)?;
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.read_more(left)?;
        }
    }

    /// Takes what arrived unasked: EMG samples, and the connection closing.
    fn absorb(&mut self, m: Message) -> Result<(), DeviceError> {
        match m {
            Message::Value { connection, handle, value, .. }
                if Some(connection) == self.connection && myo::EMG_HANDLES.contains(&handle) =>
            {
                let pair = myo::decode_emg(&value)
                    .map_err(|e| DeviceError::new(FaultKind::Protocol, format!("{}: {e}", self.who())))?;
                self.notifications += 1;
                self.samples.extend(pair.iter().map(myo::scale));
                Ok(())
            }
            Message::Disconnected { connection, reason } if Some(connection) == self.connection => {
                self.connection = None;
                Err(DeviceError::lost(
                    FaultKind::Gone,
                    format!(
                        "{}: the armband {} disconnected: {} (0x{reason:04X})",
                        self.who(),
                        bgapi::format_address(&self.address),
                        bgapi::result_meaning(reason)
                    ),
                ))
            }
            _ => Ok(()),
        }
    }

    /// Reads what the dongle sent within `timeout` into [`Self::pending`]; the bytes read.
    fn read_more(&mut self, timeout: Duration) -> Result<usize, DeviceError> {
        let mut buf = [0u8; 1024];
        self.port.set_read_timeout(timeout).map_err(|e| self.io_error("setting the read timeout", &e))?;
        match self.port.read(&mut buf) {
            // Readable yet empty: the line hung up.
            Ok(0) => Err(self.gone()),
            Ok(n) => {
                for p in self.parser.push(&buf[..n]) {
                    let m = Message::decode(&p)
                        .map_err(|e| DeviceError::new(FaultKind::Protocol, format!("{}: {e}", self.who())))?;
                    self.pending.push_back(m);
                }
                Ok(n)
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted) => {
                Ok(0)
            }
            Err(e) => Err(self.io_error("reading", &e)),
        }
    }

    /// Reads until a sample is there or `until` passes.
    fn wait_for_samples(&mut self, until: Instant) -> Result<(), DeviceError> {
        loop {
            while let Some(m) = self.pending.pop_front() {
                self.absorb(m)?;
            }
            let left = until.saturating_duration_since(Instant::now());
            if !self.samples.is_empty() || left.is_zero() {
                return Ok(());
            }
            self.read_more(left)?;
        }
    }

    /// Takes in whatever the dongle has sent, without waiting.
    fn take_in(&mut self) -> Result<usize, DeviceError> {
        while self.read_more(Duration::ZERO)? > 0 {}
        while let Some(m) = self.pending.pop_front() {
            self.absorb(m)?;
        }
        Ok(self.samples.len())
    }

    fn gone(&self) -> DeviceError {
        DeviceError::lost(FaultKind::Gone, format!("{}: the dongle is gone (unplugged?)", self.who()))
    }

    fn io_error(&self, what: &str, e: &std::io::Error) -> DeviceError {
        if io_says_gone(e) || std::fs::metadata(&self.path).is_err() {
            self.gone()
        } else {
            DeviceError::lost(FaultKind::Gone, format!("{}: {what}: {e}", self.who()))
        }
    }

    /// The next raw sample, waiting for the armband at most `devices.myo.data_timeout_ms`.
    pub fn next_sample(&mut self) -> Result<Sample, DeviceError> {
        if let Some(e) = &self.lost {
            return Err(e.clone());
        }
        if let Some(s) = self.samples.pop_front() {
            return Ok(s);
        }
        let e = match self.wait_for_samples(Instant::now() + self.data_timeout) {
            Ok(()) => match self.samples.pop_front() {
                Some(s) => return Ok(s),
                None => DeviceError::lost(
                    FaultKind::NoAnswer,
                    format!(
                        "{}: no EMG from the armband {} for {} ms (out of range, or asleep)",
                        self.who(),
                        bgapi::format_address(&self.address),
                        self.data_timeout.as_millis()
                    ),
                ),
            },
            Err(e) => DeviceError::lost(e.kind, e.message),
        };
        self.lost = Some(e.clone());
        Err(e)
    }

    /// Takes in whatever has arrived, without waiting; the samples [`MyoEmg::next_sample`] can
    /// now hand out at once.
    pub fn available(&mut self) -> Result<usize, DeviceError> {
        if let Some(e) = &self.lost {
            return Err(e.clone());
        }
        self.take_in().inspect_err(|e| self.lost = Some(DeviceError::lost(e.kind, e.message.clone())))
    }

    /// Takes in what has arrived and forgets every sample not yet handed out (those from
    /// before the run's first tick, say); how many were forgotten.
    pub fn discard_pending(&mut self) -> Result<usize, DeviceError> {
        let n = self.available()?;
        self.samples.clear();
        Ok(n)
    }

    /// The armband's address, as printed.
    pub fn address(&self) -> String {
        bgapi::format_address(&self.address)
    }

    /// The armband's firmware version, `major.minor.patch (hardware revision)`.
    pub fn firmware_version(&self) -> String {
        let [a, b, c, d] = self.firmware;
        format!("{a}.{b}.{c} (hardware revision {d})")
    }

    /// EMG notifications received.
    pub fn notifications(&self) -> u64 {
        self.notifications
    }

    /// Why the armband was given up, if it was.
    pub fn fault(&self) -> Option<&DeviceError> {
        self.lost.as_ref()
    }

    /// Stops the EMG and closes the connection (best effort: a lost armband is left as it is).
    pub fn close(mut self) {
        self.shut_down();
    }

    fn shut_down(&mut self) {
        if self.lost.is_some() {
            return;
        }
        let Some(h) = self.connection else { return };
        // Short waits: whatever does not answer now is going away anyway.
        self.response_timeout = self.response_timeout.min(Duration::from_millis(200));
        let off = myo::set_mode(myo::EMG_NONE, myo::IMU_NONE, myo::CLASSIFIER_DISABLED);
        let _ = self.write_attribute(myo::COMMAND_HANDLE, &off, "stop EMG");
        // Our own disconnection is no loss of the armband.
        self.connection = None;
        let _ = self.command(bgapi::connection_disconnect(h), "connection_disconnect");
    }
}

impl Drop for MyoEmg {
    fn drop(&mut self) {
        self.shut_down();
    }
}

fn refused(what: &str, result: u16) -> DeviceError {
    DeviceError::new(
        FaultKind::ErrorStatus,
        format!("`{what}` failed: {} (0x{result:04X})", bgapi::result_meaning(result)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pty::SimThread;
    use crate::sim_dongle::{self, SimDongleOptions, SimDongleReport};
    use crate::sim_servo;

    fn params() -> MyoParams {
        let mut p = acrl_shared::Config::paper().devices.myo;
        p.response_timeout_ms = 300.0;
        p.connect_timeout_s = 0.3;
        p.scan_timeout_s = 1.0;
        p
    }

    /// A simulated dongle served by a thread, behind a fresh link.
    type Sim = SimThread<SimDongleReport>;

    fn serve(name: &str, options: SimDongleOptions) -> Sim {
        SimThread::start("myo", name, move |pty, c| sim_dongle::serve_pty(pty, options, c))
    }

    #[test]
    fn connects_by_scanning_and_streams_raw_emg_at_200_hz() {
        let sim = serve("scan", SimDongleOptions::paper());
        let mut m = MyoEmg::connect(&sim.link, &params()).unwrap();
        assert_eq!(m.address(), "d4:f5:13:7a:2b:01");
        assert_eq!(m.firmware_version(), "1.5.1970 (hardware revision 2)");
        m.next_sample().unwrap();
        let start = Instant::now();
        let (mut energy, mut longest) = (0.0, Duration::ZERO);
        for _ in 0..100 {
            let t = Instant::now();
            let s = m.next_sample().unwrap();
            longest = longest.max(t.elapsed());
            assert!(s.iter().all(|v| (-1.0..1.0).contains(v)), "{s:?}");
            energy += s.iter().map(|v| v * v).sum::<f64>();
        }
        let took = start.elapsed().as_secs_f64();
        assert!((0.4..0.8).contains(&took), "100 samples at 200 Hz took {took} s");
        assert!(longest < Duration::from_millis(100), "a sample is handed out as it comes: {longest:?}");
        std::thread::sleep(Duration::from_millis(50));
        let ready = m.available().unwrap();
        assert!((5..=30).contains(&ready), "50 ms bring about 10 samples: {ready}");
        assert!(m.discard_pending().unwrap() >= ready);
        assert!(m.available().unwrap() <= 2, "at most a notification came since");
        assert!(energy > 0.0, "the person's EMG is there");
        assert!(m.notifications() >= 50);
        m.close();
        let report = sim.stop();
        assert!(report.dongle.never_sleep());
        assert!(!report.dongle.connected(), "closing disconnects");
        assert!(!report.dongle.streaming());
    }

    #[test]
    fn connects_to_a_configured_address_and_not_to_an_absent_one() {
        let sim = serve("address", SimDongleOptions::paper());
        let mut p = params();
        p.address = Some("d4:f5:13:7a:2b:01".into());
        let mut m = MyoEmg::connect(&sim.link, &p).unwrap();
        m.next_sample().unwrap();
        drop(m);
        p.address = Some("00:11:22:33:44:55".into());
        let e = MyoEmg::connect(&sim.link, &p).unwrap_err();
        assert_eq!(e.kind, FaultKind::NoAnswer);
        assert!(e.message.contains("no Myo at 00:11:22:33:44:55 answered within 300ms"), "{e}");
        assert!(e.message.contains(&sim.link.display().to_string()), "{e}");
    }

    #[test]
    fn a_line_that_does_not_speak_bgapi_is_a_clear_error() {
        let servo = SimThread::start("myo", "servo", |pty, c| {
            sim_servo::serve_pty(pty, sim_servo::SimServoOptions::default(), c)
        });
        let start = Instant::now();
        let e = MyoEmg::connect(&servo.link, &params()).unwrap_err();
        assert!(start.elapsed() < Duration::from_secs(1));
        assert!(
            e.message.contains("no response to gap_end_procedure within 300 ms (is it a BLED112 dongle?)"),
            "{e}"
        );
        servo.stop();
        let e = MyoEmg::connect(Path::new("/dev/nonexistent-ttyACM9"), &params()).unwrap_err();
        assert!(e.message.contains("no such device"), "{e}");
    }

    #[test]
    fn unplugging_the_dongle_mid_stream_is_a_clear_error_not_a_hang() {
        let mut sim = serve("unplug", SimDongleOptions::paper());
        let mut m = MyoEmg::connect(&sim.link, &params()).unwrap();
        for _ in 0..10 {
            m.next_sample().unwrap();
        }
        sim.unplug();
        let start = Instant::now();
        let e = loop {
            if let Err(e) = m.next_sample() {
                break e;
            }
            assert!(start.elapsed() < Duration::from_secs(1), "no hang");
        };
        assert!(start.elapsed() < Duration::from_millis(300), "{:?}", start.elapsed());
        assert_eq!(e.kind, FaultKind::Gone, "{e}");
        assert!(e.message.contains("the dongle is gone"), "{e}");
        assert!(e.is_lost());
        assert_eq!(m.next_sample().unwrap_err(), e, "given up");
    }

    #[test]
    fn the_armband_going_out_of_range_is_reported_with_the_reason() {
        let mut o = SimDongleOptions::paper();
        o.disconnect_after = Some(5);
        let _sim = serve("range", o.clone());
        let mut m = MyoEmg::connect(&_sim.link, &params()).unwrap();
        let e = (0..100).find_map(|_| m.next_sample().err()).unwrap();
        assert_eq!(e.kind, FaultKind::Gone);
        assert!(e.message.contains("disconnected: connection timeout"), "{e}");
        assert!(e.message.contains("d4:f5:13:7a:2b:01"), "{e}");
    }
}
