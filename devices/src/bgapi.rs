//! BGAPI, the binary protocol of the Bluegiga BLED112 USB dongle, pure: packets
//! `[type | length high bits, length, class, command, payload]`, a stream parser, the commands,
//! responses and events a Myo connection needs (with their payload layouts), what the result
//! codes mean, and the Myo armband's GATT facts: its service UUID, the handles of its command
//! and EMG characteristics, its commands, and the EMG notification (two samples of eight int8
//! channels).
//!
//! The handles are the ones every Myo with firmware 1.x exposes (as the open drivers myo-raw
//! and pyomyo use them), not found by discovery: the backend reads the firmware version at a
//! known handle to check it is talking to such a Myo.

/// The message type of a command (host to dongle) and of its response.
pub const TYPE_COMMAND: u8 = 0x00;
/// The message type of an event (dongle to host, unasked).
pub const TYPE_EVENT: u8 = 0x80;
/// The technology bits of the first byte (Bluetooth Smart is 0).
const TECHNOLOGY_MASK: u8 = 0x78;
/// The payload length's high bits in the first byte.
const LENGTH_HIGH_MASK: u8 = 0x07;
/// The largest payload the 11-bit length can say.
pub const MAX_PAYLOAD: usize = 0x7FF;

/// Message classes.
pub mod class {
    /// System.
    pub const SYSTEM: u8 = 0;
    /// Connection management.
    pub const CONNECTION: u8 = 3;
    /// The attribute (GATT) client.
    pub const ATTCLIENT: u8 = 4;
    /// The generic access profile: scanning and connecting.
    pub const GAP: u8 = 6;
}

/// A message's class and id (commands, responses and events are numbered separately).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MessageId {
    /// The class.
    pub class: u8,
    /// The id within the class.
    pub id: u8,
}

const fn mid(class: u8, id: u8) -> MessageId {
    MessageId { class, id }
}

/// Commands (and their responses, which carry the same ids).
pub mod cmd {
    use super::{MessageId, class, mid};
    /// Closes a connection.
    pub const CONNECTION_DISCONNECT: MessageId = mid(class::CONNECTION, 0);
    /// Reads an attribute by handle.
    pub const ATTCLIENT_READ_BY_HANDLE: MessageId = mid(class::ATTCLIENT, 4);
    /// Writes an attribute (with a response from the peer).
    pub const ATTCLIENT_ATTRIBUTE_WRITE: MessageId = mid(class::ATTCLIENT, 5);
    /// Starts scanning for advertising devices.
    pub const GAP_DISCOVER: MessageId = mid(class::GAP, 2);
    /// Connects to a device by address.
    pub const GAP_CONNECT_DIRECT: MessageId = mid(class::GAP, 3);
    /// Ends the scan or connection attempt in progress.
    pub const GAP_END_PROCEDURE: MessageId = mid(class::GAP, 4);
}

/// Events.
pub mod evt {
    use super::{MessageId, class, mid};
    /// A connection's state.
    pub const CONNECTION_STATUS: MessageId = mid(class::CONNECTION, 0);
    /// A connection closed.
    pub const CONNECTION_DISCONNECTED: MessageId = mid(class::CONNECTION, 4);
    /// An attribute procedure (a write, a failed read) completed.
    pub const ATTCLIENT_PROCEDURE_COMPLETED: MessageId = mid(class::ATTCLIENT, 1);
    /// An attribute's value: read, notified or indicated.
    pub const ATTCLIENT_ATTRIBUTE_VALUE: MessageId = mid(class::ATTCLIENT, 5);
    /// An advertising packet seen while scanning.
    pub const GAP_SCAN_RESPONSE: MessageId = mid(class::GAP, 0);
}

/// One BGAPI packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// [`TYPE_COMMAND`] (a command or its response) or [`TYPE_EVENT`].
    pub kind: u8,
    /// The class and id.
    pub id: MessageId,
    /// The payload.
    pub payload: Vec<u8>,
}

impl Packet {
    /// A command (host to dongle) or a response (dongle to host).
    pub fn command(id: MessageId, payload: Vec<u8>) -> Self {
        Self { kind: TYPE_COMMAND, id, payload }
    }

    /// An event.
    pub fn event(id: MessageId, payload: Vec<u8>) -> Self {
        Self { kind: TYPE_EVENT, id, payload }
    }

    /// True for an event.
    pub fn is_event(&self) -> bool {
        self.kind == TYPE_EVENT
    }

    /// The bytes on the wire. The payload must fit [`MAX_PAYLOAD`] (everything built here does).
    pub fn encode(&self) -> Vec<u8> {
        let len = self.payload.len().min(MAX_PAYLOAD);
        let mut out = Vec::with_capacity(4 + len);
        out.push(self.kind | ((len >> 8) as u8 & LENGTH_HIGH_MASK));
        out.push(len as u8);
        out.push(self.id.class);
        out.push(self.id.id);
        out.extend_from_slice(&self.payload[..len]);
        out
    }
}

/// Splits a byte stream into packets; a byte that cannot start a Bluetooth Smart packet is
/// skipped (BGAPI has no checksum, so that is all the resynchronization there is).
#[derive(Debug, Default)]
pub struct Parser {
    buf: Vec<u8>,
    skipped: u64,
}

impl Parser {
    /// A parser with nothing buffered.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes skipped as garbage so far.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// Takes bytes from the stream and returns every complete packet in them.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Packet> {
        self.buf.extend_from_slice(bytes);
        let mut found = Vec::new();
        let mut at = 0;
        while at < self.buf.len() {
            let first = self.buf[at];
            if first & TECHNOLOGY_MASK != 0 {
                at += 1;
                self.skipped += 1;
                continue;
            }
            if self.buf.len() - at < 4 {
                break;
            }
            let len = usize::from(first & LENGTH_HIGH_MASK) << 8 | usize::from(self.buf[at + 1]);
            if self.buf.len() - at < 4 + len {
                break;
            }
            let p = &self.buf[at..at + 4 + len];
            found.push(Packet { kind: first & TYPE_EVENT, id: mid(p[2], p[3]), payload: p[4..].to_vec() });
            at += 4 + len;
        }
        self.buf.drain(..at);
        found
    }
}

/// A Bluetooth device address, least significant byte first, as BGAPI carries it.
pub type Address = [u8; 6];

/// An address as printed (`d4:f5:13:7a:2b:01`, most significant byte first).
pub fn format_address(a: &Address) -> String {
    let b: Vec<String> = a.iter().rev().map(|b| format!("{b:02x}")).collect();
    b.join(":")
}

/// The address BGAPI carries for an address as printed (most significant byte first).
pub fn address_from_printed(printed: [u8; 6]) -> Address {
    let mut a = printed;
    a.reverse();
    a
}

/// Discovery mode of [`gap_discover`]: every advertising device.
pub const DISCOVER_GENERIC: u8 = 1;
/// A public (not random) device address.
pub const ADDRESS_PUBLIC: u8 = 0;
/// The connection-status flag of an existing connection.
pub const FLAG_CONNECTED: u8 = 0x01;
/// The connection-status flag of a connection that has just been set up.
pub const FLAG_COMPLETED: u8 = 0x04;
/// The attribute-value type of a notification.
pub const VALUE_NOTIFY: u8 = 1;
/// The attribute-value type of a read.
pub const VALUE_READ: u8 = 0;

/// Connection parameters of [`gap_connect_direct`]: 7.5 ms intervals (in 1.25 ms units), a
/// 640 ms supervision timeout (in 10 ms units), no slave latency: fast enough for 100 EMG
/// notifications a second.
pub const CONNECTION_INTERVAL: u16 = 6;
/// See [`CONNECTION_INTERVAL`].
pub const SUPERVISION_TIMEOUT: u16 = 64;

/// `gap_end_procedure`.
pub fn gap_end_procedure() -> Packet {
    Packet::command(cmd::GAP_END_PROCEDURE, Vec::new())
}

/// `connection_disconnect(connection)`.
pub fn connection_disconnect(connection: u8) -> Packet {
    Packet::command(cmd::CONNECTION_DISCONNECT, vec![connection])
}

/// `gap_discover(mode)`.
pub fn gap_discover(mode: u8) -> Packet {
    Packet::command(cmd::GAP_DISCOVER, vec![mode])
}

/// `gap_connect_direct(address, address_type, interval_min, interval_max, timeout, latency)`.
pub fn gap_connect_direct(address: &Address, address_type: u8) -> Packet {
    let mut p = address.to_vec();
    p.push(address_type);
    for v in [CONNECTION_INTERVAL, CONNECTION_INTERVAL, SUPERVISION_TIMEOUT, 0] {
        p.extend_from_slice(&v.to_le_bytes());
    }
    Packet::command(cmd::GAP_CONNECT_DIRECT, p)
}

/// `attclient_read_by_handle(connection, handle)`.
pub fn attclient_read_by_handle(connection: u8, handle: u16) -> Packet {
    let mut p = vec![connection];
    p.extend_from_slice(&handle.to_le_bytes());
    Packet::command(cmd::ATTCLIENT_READ_BY_HANDLE, p)
}

/// `attclient_attribute_write(connection, handle, data)`.
pub fn attclient_attribute_write(connection: u8, handle: u16, data: &[u8]) -> Packet {
    let mut p = vec![connection];
    p.extend_from_slice(&handle.to_le_bytes());
    p.push(data.len() as u8);
    p.extend_from_slice(data);
    Packet::command(cmd::ATTCLIENT_ATTRIBUTE_WRITE, p)
}

/// A little cursor over a payload that says which field is missing.
/// A BGAPI packet or an armband's notification that does not decode: which, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// A packet too short for one of its fields.
    #[error("{what}: {missing} bytes too short for `{field}`")]
    Short {
        /// The packet.
        what: &'static str,
        /// The field it lacks.
        field: &'static str,
        /// How many bytes are missing.
        missing: usize,
    },
    /// An EMG notification of another size than two samples of every channel.
    #[error("an EMG notification of {len} bytes (expected {expected})")]
    EmgSize {
        /// Its size.
        len: usize,
        /// The size of two samples.
        expected: usize,
    },
}

struct Fields<'a> {
    what: &'static str,
    rest: &'a [u8],
}

impl<'a> Fields<'a> {
    fn new(what: &'static str, payload: &'a [u8]) -> Self {
        Self { what, rest: payload }
    }

    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], DecodeError> {
        if self.rest.len() < n {
            return Err(DecodeError::Short { what: self.what, field, missing: n - self.rest.len() });
        }
        let (a, b) = self.rest.split_at(n);
        self.rest = b;
        Ok(a)
    }

    fn u8(&mut self, field: &'static str) -> Result<u8, DecodeError> {
        Ok(self.take(1, field)?[0])
    }

    fn u16(&mut self, field: &'static str) -> Result<u16, DecodeError> {
        let b = self.take(2, field)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn address(&mut self, field: &'static str) -> Result<Address, DecodeError> {
        let mut a = [0u8; 6];
        a.copy_from_slice(self.take(6, field)?);
        Ok(a)
    }

    /// A `uint8array`: a length byte and that many bytes.
    fn array(&mut self, field: &'static str) -> Result<&'a [u8], DecodeError> {
        let n = usize::from(self.u8(field)?);
        self.take(n, field)
    }
}

/// The commands a simulated dongle understands, decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// `gap_end_procedure`.
    EndProcedure,
    /// `connection_disconnect`.
    Disconnect {
        /// The connection handle.
        connection: u8,
    },
    /// `gap_discover`.
    Discover {
        /// The discovery mode.
        mode: u8,
    },
    /// `gap_connect_direct`.
    ConnectDirect {
        /// The peer.
        address: Address,
        /// Public or random.
        address_type: u8,
    },
    /// `attclient_read_by_handle`.
    ReadByHandle {
        /// The connection handle.
        connection: u8,
        /// The attribute.
        handle: u16,
    },
    /// `attclient_attribute_write`.
    AttributeWrite {
        /// The connection handle.
        connection: u8,
        /// The attribute.
        handle: u16,
        /// The value.
        data: Vec<u8>,
    },
}

impl Command {
    /// Decodes a command packet; `None` for one this module does not know.
    pub fn decode(p: &Packet) -> Option<Result<Self, DecodeError>> {
        if p.is_event() {
            return None;
        }
        let f = |what| Fields::new(what, &p.payload);
        let decoded = match p.id {
            cmd::GAP_END_PROCEDURE => Ok(Self::EndProcedure),
            cmd::CONNECTION_DISCONNECT => {
                let mut f = f("connection_disconnect");
                f.u8("connection").map(|connection| Self::Disconnect { connection })
            }
            cmd::GAP_DISCOVER => {
                let mut f = f("gap_discover");
                f.u8("mode").map(|mode| Self::Discover { mode })
            }
            cmd::GAP_CONNECT_DIRECT => {
                let mut f = f("gap_connect_direct");
                (|| {
                    let address = f.address("address")?;
                    let address_type = f.u8("addr_type")?;
                    for field in ["conn_interval_min", "conn_interval_max", "timeout", "latency"] {
                        f.u16(field)?;
                    }
                    Ok(Self::ConnectDirect { address, address_type })
                })()
            }
            cmd::ATTCLIENT_READ_BY_HANDLE => {
                let mut f = f("attclient_read_by_handle");
                (|| Ok(Self::ReadByHandle { connection: f.u8("connection")?, handle: f.u16("chrhandle")? }))()
            }
            cmd::ATTCLIENT_ATTRIBUTE_WRITE => {
                let mut f = f("attclient_attribute_write");
                (|| {
                    let connection = f.u8("connection")?;
                    let handle = f.u16("atthandle")?;
                    let data = f.array("data")?.to_vec();
                    Ok(Self::AttributeWrite { connection, handle, data })
                })()
            }
            _ => return None,
        };
        Some(decoded)
    }
}

/// What the dongle sends that the backend acts on, decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Message {
    /// The response to a command: its id and result code (0 is success), and for
    /// `gap_connect_direct` the new connection's handle.
    Response {
        /// The command answered.
        id: MessageId,
        /// 0 on success, else see [`result_meaning`].
        result: u16,
        /// The connection handle, for `gap_connect_direct`.
        connection: Option<u8>,
    },
    /// `connection_status`.
    Status {
        /// The connection handle.
        connection: u8,
        /// [`FLAG_CONNECTED`], [`FLAG_COMPLETED`], ...
        flags: u8,
        /// The peer.
        address: Address,
    },
    /// `connection_disconnected`.
    Disconnected {
        /// The connection handle.
        connection: u8,
        /// Why, see [`result_meaning`].
        reason: u16,
    },
    /// `attclient_procedure_completed`.
    ProcedureCompleted {
        /// The connection handle.
        connection: u8,
        /// 0 on success.
        result: u16,
        /// The attribute.
        handle: u16,
    },
    /// `attclient_attribute_value`.
    Value {
        /// The connection handle.
        connection: u8,
        /// The attribute.
        handle: u16,
        /// [`VALUE_NOTIFY`], [`VALUE_READ`], ...
        kind: u8,
        /// The value.
        value: Vec<u8>,
    },
    /// `gap_scan_response`.
    ScanResponse {
        /// The advertiser.
        address: Address,
        /// Public or random.
        address_type: u8,
        /// The advertising data.
        data: Vec<u8>,
    },
    /// Anything else.
    Other(Packet),
}

impl Message {
    /// Decodes what the dongle sent.
    pub fn decode(p: &Packet) -> Result<Self, DecodeError> {
        let mut f = Fields::new("BGAPI message", &p.payload);
        if !p.is_event() {
            return match p.id {
                cmd::CONNECTION_DISCONNECT
                | cmd::ATTCLIENT_READ_BY_HANDLE
                | cmd::ATTCLIENT_ATTRIBUTE_WRITE => {
                    f.u8("connection")?;
                    Ok(Self::Response { id: p.id, result: f.u16("result")?, connection: None })
                }
                cmd::GAP_CONNECT_DIRECT => {
                    let result = f.u16("result")?;
                    Ok(Self::Response { id: p.id, result, connection: Some(f.u8("connection_handle")?) })
                }
                cmd::GAP_DISCOVER | cmd::GAP_END_PROCEDURE => {
                    Ok(Self::Response { id: p.id, result: f.u16("result")?, connection: None })
                }
                _ => Ok(Self::Other(p.clone())),
            };
        }
        match p.id {
            evt::CONNECTION_STATUS => {
                let connection = f.u8("connection")?;
                let flags = f.u8("flags")?;
                Ok(Self::Status { connection, flags, address: f.address("address")? })
            }
            evt::CONNECTION_DISCONNECTED => {
                let connection = f.u8("connection")?;
                Ok(Self::Disconnected { connection, reason: f.u16("reason")? })
            }
            evt::ATTCLIENT_PROCEDURE_COMPLETED => {
                let connection = f.u8("connection")?;
                let result = f.u16("result")?;
                Ok(Self::ProcedureCompleted { connection, result, handle: f.u16("chrhandle")? })
            }
            evt::ATTCLIENT_ATTRIBUTE_VALUE => {
                let connection = f.u8("connection")?;
                let handle = f.u16("atthandle")?;
                let kind = f.u8("type")?;
                Ok(Self::Value { connection, handle, kind, value: f.array("value")?.to_vec() })
            }
            evt::GAP_SCAN_RESPONSE => {
                f.u8("rssi")?;
                f.u8("packet_type")?;
                let address = f.address("sender")?;
                let address_type = f.u8("address_type")?;
                f.u8("bond")?;
                Ok(Self::ScanResponse { address, address_type, data: f.array("data")?.to_vec() })
            }
            _ => Ok(Self::Other(p.clone())),
        }
    }

    /// Encodes a message as the dongle sends it (the simulated dongle's side).
    pub fn encode(&self) -> Packet {
        match self {
            Self::Response { id, result, connection } => {
                let mut p = Vec::new();
                match *id {
                    cmd::GAP_CONNECT_DIRECT => {
                        p.extend_from_slice(&result.to_le_bytes());
                        p.push(connection.unwrap_or(0));
                    }
                    cmd::GAP_DISCOVER | cmd::GAP_END_PROCEDURE => p.extend_from_slice(&result.to_le_bytes()),
                    _ => {
                        p.push(connection.unwrap_or(0));
                        p.extend_from_slice(&result.to_le_bytes());
                    }
                }
                Packet::command(*id, p)
            }
            Self::Status { connection, flags, address } => {
                let mut p = vec![*connection, *flags];
                p.extend_from_slice(address);
                p.push(ADDRESS_PUBLIC);
                for v in [CONNECTION_INTERVAL, SUPERVISION_TIMEOUT, 0] {
                    p.extend_from_slice(&v.to_le_bytes());
                }
                p.push(0xFF); // bonding: none
                Packet::event(evt::CONNECTION_STATUS, p)
            }
            Self::Disconnected { connection, reason } => {
                let mut p = vec![*connection];
                p.extend_from_slice(&reason.to_le_bytes());
                Packet::event(evt::CONNECTION_DISCONNECTED, p)
            }
            Self::ProcedureCompleted { connection, result, handle } => {
                let mut p = vec![*connection];
                p.extend_from_slice(&result.to_le_bytes());
                p.extend_from_slice(&handle.to_le_bytes());
                Packet::event(evt::ATTCLIENT_PROCEDURE_COMPLETED, p)
            }
            Self::Value { connection, handle, kind, value } => {
                let mut p = vec![*connection];
                p.extend_from_slice(&handle.to_le_bytes());
                p.push(*kind);
                p.push(value.len() as u8);
                p.extend_from_slice(value);
                Packet::event(evt::ATTCLIENT_ATTRIBUTE_VALUE, p)
            }
            Self::ScanResponse { address, address_type, data } => {
                const RSSI: i8 = -60;
                const ADV_IND: u8 = 0;
                const NO_BOND: u8 = 0xFF;
                let mut p = vec![RSSI as u8, ADV_IND];
                p.extend_from_slice(address);
                p.push(*address_type);
                p.push(NO_BOND);
                p.push(data.len() as u8);
                p.extend_from_slice(data);
                Packet::event(evt::GAP_SCAN_RESPONSE, p)
            }
            Self::Other(p) => p.clone(),
        }
    }
}

/// Result codes, as the dongle's API reference names them.
pub mod result {
    /// The device is in the wrong state for the command (e.g. ending a scan that is not running).
    pub const WRONG_STATE: u16 = 0x0181;
    /// The connection handle is not a connection.
    pub const NOT_CONNECTED: u16 = 0x0186;
    /// The link supervision timeout expired (the peer went out of range or off).
    pub const CONNECTION_TIMEOUT: u16 = 0x0208;
    /// The peer closed the connection.
    pub const REMOTE_TERMINATED: u16 = 0x0213;
    /// This side closed the connection.
    pub const LOCAL_TERMINATED: u16 = 0x0216;
    /// No attribute has the handle.
    pub const INVALID_HANDLE: u16 = 0x0401;
}

/// What a result or disconnection-reason code means.
pub fn result_meaning(code: u16) -> &'static str {
    match code {
        0 => "success",
        0x0180 => "invalid parameter",
        result::WRONG_STATE => "device in wrong state",
        0x0182 => "out of memory",
        0x0183 => "feature not implemented",
        0x0184 => "command not recognized",
        0x0185 => "timeout",
        result::NOT_CONNECTED => "not connected",
        0x0187 => "flow (underflow or overflow)",
        result::CONNECTION_TIMEOUT => {
            "connection timeout (the link supervision timeout expired: out of range or off)"
        }
        0x0209 => "connection limit exceeded",
        result::REMOTE_TERMINATED => "the armband closed the connection",
        result::LOCAL_TERMINATED => "connection terminated by the local host",
        0x0222 => "link-layer response timeout",
        0x023E => "connection failed to be established",
        result::INVALID_HANDLE => "invalid attribute handle",
        0x0402 => "attribute not readable",
        0x0403 => "attribute not writable",
        0x0405 => "insufficient authentication",
        0x040A => "attribute not found",
        0x040D => "invalid attribute value length",
        _ => "unknown code",
    }
}

/// The Myo armband's GATT facts (firmware 1.x).
pub mod myo {
    /// The Myo control service d5060001-a904-deb9-4748-2c7f4a124842 as it appears in the
    /// advertising data (least significant byte first).
    pub const SERVICE_UUID: [u8; 16] =
        [0x42, 0x48, 0x12, 0x4A, 0x7F, 0x2C, 0x48, 0x47, 0xB9, 0xDE, 0x04, 0xA9, 0x01, 0x00, 0x06, 0xD5];
    /// The advertising-data type of an incomplete list of 128-bit service UUIDs.
    pub const AD_SERVICES_128_INCOMPLETE: u8 = 0x06;
    /// The firmware version characteristic (four u16: major, minor, patch, hardware revision).
    pub const FIRMWARE_HANDLE: u16 = 0x17;
    /// The command characteristic.
    pub const COMMAND_HANDLE: u16 = 0x19;
    /// The value handles of the four EMG data characteristics d5060105..d5060405.
    pub const EMG_HANDLES: [u16; 4] = [0x2B, 0x2E, 0x31, 0x34];
    /// Their client characteristic configuration descriptors (the value handle + 1).
    pub const EMG_CCCD_HANDLES: [u16; 4] = [0x2C, 0x2F, 0x32, 0x35];
    /// A CCCD value that enables notifications.
    pub const NOTIFY_ON: [u8; 2] = [0x01, 0x00];
    /// The set-mode command.
    pub const CMD_SET_MODE: u8 = 0x01;
    /// The set-sleep-mode command.
    pub const CMD_SET_SLEEP_MODE: u8 = 0x09;
    /// EMG off.
    pub const EMG_NONE: u8 = 0x00;
    /// Raw (unfiltered) EMG at 200 Hz.
    pub const EMG_RAW: u8 = 0x03;
    /// IMU off.
    pub const IMU_NONE: u8 = 0x00;
    /// Pose classifier off.
    pub const CLASSIFIER_DISABLED: u8 = 0x00;
    /// Never go to sleep.
    pub const SLEEP_NEVER: u8 = 0x01;
    /// The EMG channels.
    pub const CHANNELS: usize = 8;
    /// The samples in one EMG notification.
    pub const SAMPLES_PER_NOTIFICATION: usize = 2;
    /// The EMG sample rate.
    pub const SAMPLE_RATE_HZ: f64 = 200.0;
    /// The full scale of an int8 sample: samples are reported as `value / FULL_SCALE`.
    pub const FULL_SCALE: f64 = 128.0;

    /// `[0x01, 3, emg_mode, imu_mode, classifier_mode]`.
    pub fn set_mode(emg: u8, imu: u8, classifier: u8) -> [u8; 5] {
        [CMD_SET_MODE, 3, emg, imu, classifier]
    }

    /// `[0x09, 1, sleep_mode]`.
    pub fn set_sleep_mode(mode: u8) -> [u8; 3] {
        [CMD_SET_SLEEP_MODE, 1, mode]
    }

    /// True if advertising data names the Myo control service.
    pub fn advertises_myo(data: &[u8]) -> bool {
        data.windows(SERVICE_UUID.len()).any(|w| w == SERVICE_UUID)
    }

    /// Advertising data as a Myo sends it: flags, then the control service's UUID.
    pub fn advertising_data() -> Vec<u8> {
        let mut d = vec![0x02, 0x01, 0x06, 1 + SERVICE_UUID.len() as u8, AD_SERVICES_128_INCOMPLETE];
        d.extend_from_slice(&SERVICE_UUID);
        d
    }

    /// The two samples of an EMG notification, channel by channel.
    pub fn decode_emg(
        value: &[u8],
    ) -> Result<[[i8; CHANNELS]; SAMPLES_PER_NOTIFICATION], super::DecodeError> {
        if value.len() != CHANNELS * SAMPLES_PER_NOTIFICATION {
            return Err(super::DecodeError::EmgSize {
                len: value.len(),
                expected: CHANNELS * SAMPLES_PER_NOTIFICATION,
            });
        }
        let mut out = [[0i8; CHANNELS]; SAMPLES_PER_NOTIFICATION];
        for (s, chunk) in out.iter_mut().zip(value.chunks_exact(CHANNELS)) {
            for (o, &b) in s.iter_mut().zip(chunk) {
                *o = b as i8;
            }
        }
        Ok(out)
    }

    /// The notification of two samples.
    pub fn encode_emg(samples: &[[i8; CHANNELS]; SAMPLES_PER_NOTIFICATION]) -> Vec<u8> {
        samples.iter().flatten().map(|&v| v as u8).collect()
    }

    /// A sample as the backend reports it: each channel's int8 over [`FULL_SCALE`].
    pub fn scale(sample: &[i8; CHANNELS]) -> [f64; CHANNELS] {
        sample.map(|v| f64::from(v) / FULL_SCALE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_encode_as_the_open_drivers_send_them() {
        assert_eq!(gap_end_procedure().encode(), [0x00, 0x00, 0x06, 0x04]);
        assert_eq!(gap_discover(DISCOVER_GENERIC).encode(), [0x00, 0x01, 0x06, 0x02, 0x01]);
        assert_eq!(connection_disconnect(2).encode(), [0x00, 0x01, 0x03, 0x00, 0x02]);
        let addr = [1, 2, 3, 4, 5, 6];
        assert_eq!(
            gap_connect_direct(&addr, ADDRESS_PUBLIC).encode(),
            [0x00, 0x0F, 0x06, 0x03, 1, 2, 3, 4, 5, 6, 0, 6, 0, 6, 0, 64, 0, 0, 0]
        );
        assert_eq!(
            attclient_attribute_write(0, myo::COMMAND_HANDLE, &myo::set_mode(myo::EMG_RAW, 0, 0)).encode(),
            [0x00, 0x09, 0x04, 0x05, 0x00, 0x19, 0x00, 0x05, 0x01, 0x03, 0x03, 0x00, 0x00]
        );
        assert_eq!(attclient_read_by_handle(0, 0x17).encode(), [0x00, 0x03, 0x04, 0x04, 0x00, 0x17, 0x00]);
    }

    #[test]
    fn commands_decode_back() {
        let addr = [9, 8, 7, 6, 5, 4];
        for (p, c) in [
            (gap_end_procedure(), Command::EndProcedure),
            (connection_disconnect(1), Command::Disconnect { connection: 1 }),
            (gap_discover(1), Command::Discover { mode: 1 }),
            (gap_connect_direct(&addr, 0), Command::ConnectDirect { address: addr, address_type: 0 }),
            (attclient_read_by_handle(0, 0x17), Command::ReadByHandle { connection: 0, handle: 0x17 }),
            (
                attclient_attribute_write(0, 0x2C, &myo::NOTIFY_ON),
                Command::AttributeWrite { connection: 0, handle: 0x2C, data: myo::NOTIFY_ON.to_vec() },
            ),
        ] {
            let parsed = Parser::new().push(&p.encode());
            assert_eq!(Command::decode(&parsed[0]), Some(Ok(c)));
        }
        let short = Packet::command(cmd::ATTCLIENT_READ_BY_HANDLE, vec![0, 0x17]);
        let e = Command::decode(&short).unwrap().unwrap_err().to_string();
        assert!(e.contains("chrhandle"), "{e}");
    }

    #[test]
    fn messages_round_trip() {
        let addr = [1, 2, 3, 4, 5, 6];
        for m in [
            Message::Response { id: cmd::GAP_CONNECT_DIRECT, result: 0, connection: Some(3) },
            Message::Response { id: cmd::GAP_END_PROCEDURE, result: result::WRONG_STATE, connection: None },
            Message::Response { id: cmd::ATTCLIENT_ATTRIBUTE_WRITE, result: 0, connection: None },
            Message::Status { connection: 0, flags: FLAG_CONNECTED | FLAG_COMPLETED, address: addr },
            Message::Disconnected { connection: 0, reason: result::CONNECTION_TIMEOUT },
            Message::ProcedureCompleted { connection: 0, result: 0, handle: 0x19 },
            Message::Value { connection: 0, handle: 0x2B, kind: VALUE_NOTIFY, value: vec![1; 16] },
            Message::ScanResponse { address: addr, address_type: 0, data: myo::advertising_data() },
        ] {
            let bytes = m.encode().encode();
            let parsed = Parser::new().push(&bytes);
            assert_eq!(parsed.len(), 1);
            assert_eq!(Message::decode(&parsed[0]).unwrap(), m, "{bytes:02X?}");
        }
    }

    #[test]
    fn the_parser_joins_splits_and_skips_garbage() {
        let a = gap_discover(1).encode();
        let b = Message::Value { connection: 0, handle: 0x2E, kind: 1, value: vec![7; 16] }.encode().encode();
        let mut stream = vec![0xFF, 0x42];
        stream.extend(&a);
        stream.extend(&b);
        let mut p = Parser::new();
        let mut got = Vec::new();
        for chunk in stream.chunks(5) {
            got.extend(p.push(chunk));
        }
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].id, cmd::GAP_DISCOVER);
        assert!(got[1].is_event());
        assert_eq!(p.skipped(), 2);
        let long = Packet::event(evt::ATTCLIENT_ATTRIBUTE_VALUE, vec![0; 300]);
        assert_eq!(long.encode()[..2], [0x81, 0x2C], "the length's high bits ride in the first byte");
        assert_eq!(Parser::new().push(&long.encode()), vec![long]);
    }

    #[test]
    fn emg_notifications_are_two_samples_of_eight_channels() {
        let s = [[1, -2, 3, -4, 5, -6, 7, -128], [127, 0, -1, 0, 0, 0, 0, 0]];
        let v = myo::encode_emg(&s);
        assert_eq!(v.len(), 16);
        assert_eq!(v[7], 0x80);
        assert_eq!(myo::decode_emg(&v).unwrap(), s);
        assert_eq!(myo::scale(&s[0])[7], -1.0);
        assert_eq!(myo::decode_emg(&v[..15]).unwrap_err(), DecodeError::EmgSize { len: 15, expected: 16 });
        assert!(myo::advertises_myo(&myo::advertising_data()));
        assert!(!myo::advertises_myo(&[0x02, 0x01, 0x06]));
    }

    #[test]
    fn addresses_print_most_significant_first() {
        let a = address_from_printed([0xd4, 0xf5, 0x13, 0x7a, 0x2b, 0x01]);
        assert_eq!(a, [0x01, 0x2b, 0x7a, 0x13, 0xf5, 0xd4]);
        assert_eq!(format_address(&a), "d4:f5:13:7a:2b:01");
        assert_eq!(result_meaning(result::CONNECTION_TIMEOUT).split(' ').next(), Some("connection"));
    }
}
