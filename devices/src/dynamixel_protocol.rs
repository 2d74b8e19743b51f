//! Dynamixel Protocol 2.0, pure: the packet layout (header `FF FF FD 00`, id, length, instruction,
//! parameters, CRC-16), byte stuffing, a stream parser, the X-series control table fields this
//! project uses, the X-series model numbers and what the error codes mean.
//!
//! The backend talks to the servo through the `dynamixel2` crate; this module is the simulated
//! servo's side of the wire and the vocabulary both sides share.

/// Every packet starts with this.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];

/// The id every servo answers to a PING on (and none answers a WRITE on).
pub const BROADCAST_ID: u8 = 0xFE;

/// Instruction codes.
pub mod instruction {
    /// Asks for the model number and firmware version.
    pub const PING: u8 = 0x01;
    /// Reads bytes of the control table.
    pub const READ: u8 = 0x02;
    /// Writes bytes of the control table.
    pub const WRITE: u8 = 0x03;
    /// Reads one field of several servos: each answers with a status, in the order asked.
    pub const SYNC_READ: u8 = 0x82;
    /// Writes one field of several servos, each its own value; none answers.
    pub const SYNC_WRITE: u8 = 0x83;
    /// A servo's answer.
    pub const STATUS: u8 = 0x55;
}

/// One field of the control table: its address and size in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// The name, as the e-manual spells it.
    pub name: &'static str,
    /// The address.
    pub address: u16,
    /// The size in bytes.
    pub size: u16,
}

impl Field {
    const fn new(name: &'static str, address: u16, size: u16) -> Self {
        Self { name, address, size }
    }

    /// The addresses the field covers.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.address as usize..(self.address + self.size) as usize
    }
}

impl std::fmt::Display for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.name, self.address)
    }
}

/// The X-series control table fields used here (the same on every X-series model).
pub mod table {
    use super::Field;

    /// The model number (read only).
    pub const MODEL_NUMBER: Field = Field::new("Model Number", 0, 2);
    /// The firmware version (read only).
    pub const FIRMWARE_VERSION: Field = Field::new("Firmware Version", 6, 1);
    /// The servo's id.
    pub const ID: Field = Field::new("ID", 7, 1);
    /// The operating mode; [`super::POSITION_CONTROL`] is the one used here (EEPROM).
    pub const OPERATING_MODE: Field = Field::new("Operating Mode", 11, 1);
    /// The highest goal position accepted (EEPROM).
    pub const MAX_POSITION_LIMIT: Field = Field::new("Max Position Limit", 48, 4);
    /// The lowest goal position accepted (EEPROM).
    pub const MIN_POSITION_LIMIT: Field = Field::new("Min Position Limit", 52, 4);
    /// The first address of the RAM area; EEPROM below it is writable only with torque off.
    pub const RAM_START: u16 = 64;
    /// 1 powers the motor (and locks the EEPROM), 0 lets it go limp.
    pub const TORQUE_ENABLE: Field = Field::new("Torque Enable", 64, 1);
    /// What shut the servo down, bit by bit (read only).
    pub const HARDWARE_ERROR_STATUS: Field = Field::new("Hardware Error Status", 70, 1);
    /// The acceleration limit of a move.
    pub const PROFILE_ACCELERATION: Field = Field::new("Profile Acceleration", 108, 4);
    /// The speed limit of a move.
    pub const PROFILE_VELOCITY: Field = Field::new("Profile Velocity", 112, 4);
    /// Where the servo is sent.
    pub const GOAL_POSITION: Field = Field::new("Goal Position", 116, 4);
    /// 1 while the servo moves (read only).
    pub const MOVING: Field = Field::new("Moving", 122, 1);
    /// Where the servo is (read only).
    pub const PRESENT_POSITION: Field = Field::new("Present Position", 132, 4);
    /// The size of the control table the simulated servo keeps.
    pub const SIZE: usize = 256;
}

/// Operating Mode 3: position control within the position limits.
pub const POSITION_CONTROL: u8 = 3;

/// The X-series models (all share the control table of [`table`]), by model number.
pub const X_SERIES: &[(u16, &str)] = &[
    (1000, "XH430-W350"),
    (1001, "XD430-T350"),
    (1010, "XH430-W210"),
    (1011, "XD430-T210"),
    (1020, "XM430-W350"),
    (1030, "XM430-W210"),
    (1040, "XH430-V350"),
    (1050, "XH430-V210"),
    (1060, "XL430-W250"),
    (1070, "XC430-W150"),
    (1080, "XC430-W240"),
    (1090, "2XL430-W250"),
    (1100, "XH540-W270"),
    (1101, "XD540-T270"),
    (1110, "XH540-W150"),
    (1111, "XD540-T150"),
    (1120, "XM540-W270"),
    (1130, "XM540-W150"),
    (1140, "XH540-V270"),
    (1150, "XH540-V150"),
    (1160, "2XC430-W250"),
    (1170, "XW540-T260"),
    (1180, "XW540-T140"),
    (1190, "XL330-M077"),
    (1200, "XL330-M288"),
    (1210, "XC330-T181"),
    (1220, "XC330-T288"),
    (1230, "XC330-M181"),
    (1240, "XC330-M288"),
    (1270, "XW430-T333"),
    (1280, "XW430-T200"),
];

/// The model number of an XM430-W350, the simulated servo's default.
pub const XM430_W350: u16 = 1020;

/// The name of an X-series model, `None` for any other model number.
pub fn x_series_name(model: u16) -> Option<&'static str> {
    X_SERIES.iter().find(|(m, _)| *m == model).map(|(_, n)| *n)
}

/// The error numbers of a status packet (its error byte without the alert bit).
pub mod error {
    /// The instruction failed.
    pub const RESULT_FAIL: u8 = 0x01;
    /// Unknown instruction, or an ACTION without a REG_WRITE.
    pub const INSTRUCTION: u8 = 0x02;
    /// The packet's CRC does not match.
    pub const CRC: u8 = 0x03;
    /// The value is out of the field's range.
    pub const DATA_RANGE: u8 = 0x04;
    /// The data is shorter than the field.
    pub const DATA_LENGTH: u8 = 0x05;
    /// The value is beyond a configured limit.
    pub const DATA_LIMIT: u8 = 0x06;
    /// A read-only field, or an EEPROM field while the torque is on.
    pub const ACCESS: u8 = 0x07;
}

/// The alert bit of a status packet's error byte: a hardware error (see
/// [`table::HARDWARE_ERROR_STATUS`]) has shut the motor down.
pub const ALERT: u8 = 0x80;

/// What an error number means, as the e-manual says it.
pub fn error_meaning(number: u8) -> &'static str {
    match number {
        error::RESULT_FAIL => "Result Fail (the instruction failed)",
        error::INSTRUCTION => "Instruction Error (unknown instruction)",
        error::CRC => "CRC Error (the packet was corrupted on the line)",
        error::DATA_RANGE => "Data Range Error (the value is outside the field's range)",
        error::DATA_LENGTH => "Data Length Error (the data is shorter than the field)",
        error::DATA_LIMIT => "Data Limit Error (the value is beyond a configured limit)",
        error::ACCESS => "Access Error (a read-only field, or an EEPROM field while the torque is on)",
        _ => "an unknown error",
    }
}

/// What the bits of Hardware Error Status mean.
pub fn hardware_error_meaning(bits: u8) -> String {
    const BITS: [(u8, &str); 5] = [
        (0, "input voltage out of range"),
        (2, "overheating"),
        (3, "motor encoder fault"),
        (4, "electrical shock"),
        (5, "overload"),
    ];
    let named: Vec<&str> = BITS.iter().filter(|(b, _)| bits & (1 << b) != 0).map(|(_, n)| *n).collect();
    if named.is_empty() { format!("hardware error 0x{bits:02X}") } else { named.join(", ") }
}

/// CRC-16 with polynomial 0x8005, initial value 0, no reflection: the checksum Robotis defines
/// for Protocol 2.0, over every byte from the header to the last parameter.
pub fn crc16(data: &[u8]) -> u16 {
    const POLY: u16 = 0x8005;
    let mut crc = 0u16;
    for &byte in data {
        crc ^= u16::from(byte) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ POLY } else { crc << 1 };
        }
    }
    crc
}

/// Byte stuffing: a `FD` is inserted after every `FF FF FD` in the parameters, so that the
/// header never appears inside a packet.
pub fn stuff(params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(params.len() + 2);
    for &b in params {
        out.push(b);
        if out.ends_with(&[0xFF, 0xFF, 0xFD]) {
            out.push(0xFD);
        }
    }
    out
}

/// Undoes [`stuff`].
pub fn unstuff(stuffed: &[u8]) -> Vec<u8> {
    let mut out: Vec<u8> = Vec::with_capacity(stuffed.len());
    let mut skip_next_fd = false;
    for &b in stuffed {
        if skip_next_fd && b == 0xFD {
            skip_next_fd = false;
            continue;
        }
        out.push(b);
        skip_next_fd = out.ends_with(&[0xFF, 0xFF, 0xFD]);
    }
    out
}

/// A packet as it travels: an instruction from the controller or a status from a servo.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Packet {
    /// The servo the instruction is for, or the servo that answers.
    pub id: u8,
    /// The instruction code ([`instruction::STATUS`] for a status).
    pub instruction: u8,
    /// The error byte of a status; 0 for an instruction.
    pub error: u8,
    /// The parameters, unstuffed.
    pub params: Vec<u8>,
}

/// Encodes a packet: header, id, length, instruction, (error,) stuffed parameters, CRC.
pub fn encode(packet: &Packet) -> Vec<u8> {
    let mut body = Vec::with_capacity(packet.params.len() + 1);
    if packet.instruction == instruction::STATUS {
        body.push(packet.error);
    }
    // Only the parameters are stuffed, as `dynamixel2` does: the instruction and error bytes
    // can never complete an `FF FF FD`.
    body.extend(stuff(&packet.params));
    let length = (body.len() + 3) as u16; // instruction + body + CRC
    let mut out = Vec::with_capacity(HEADER.len() + 5 + body.len());
    out.extend_from_slice(&HEADER);
    out.push(packet.id);
    out.extend_from_slice(&length.to_le_bytes());
    out.push(packet.instruction);
    out.extend(body);
    let crc = crc16(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// An instruction packet.
pub fn instruction_packet(id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
    encode(&Packet { id, instruction, error: 0, params: params.to_vec() })
}

/// A status packet.
pub fn status_packet(id: u8, error: u8, params: &[u8]) -> Vec<u8> {
    encode(&Packet { id, instruction: instruction::STATUS, error, params: params.to_vec() })
}

/// The parameters of a Sync Read of `field` from `ids`: the address, the size, then the ids
/// in the order they are to answer.
pub fn sync_read_params(field: Field, ids: &[u8]) -> Vec<u8> {
    let mut params = field.address.to_le_bytes().to_vec();
    params.extend_from_slice(&field.size.to_le_bytes());
    params.extend_from_slice(ids);
    params
}

/// The parameters of a Sync Write of `field`: the address, the size, then for each servo its
/// id and its value in `field.size` little-endian bytes.
pub fn sync_write_params(field: Field, values: &[(u8, u32)]) -> Vec<u8> {
    let mut params = field.address.to_le_bytes().to_vec();
    params.extend_from_slice(&field.size.to_le_bytes());
    for (id, value) in values {
        params.push(*id);
        params.extend_from_slice(&value.to_le_bytes()[..usize::from(field.size)]);
    }
    params
}

/// A Sync Read or Sync Write as a servo takes it in: the address and size of the field, and the
/// servos it names (with their data, for a write).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Sync {
    /// The first address.
    pub address: u16,
    /// The bytes per servo.
    pub size: u16,
    /// The servos in the packet's order, each with its bytes (none for a read).
    pub servos: Vec<(u8, Vec<u8>)>,
}

impl Sync {
    /// The Sync Read or Sync Write in `packet`, `None` if it is neither or its parameters do not
    /// add up (a servo ignores such a packet: neither instruction has a reply to refuse it in).
    pub fn parse(packet: &Packet) -> Option<Self> {
        let (head, rest) = packet.params.split_at_checked(4)?;
        let address = u16::from_le_bytes([head[0], head[1]]);
        let size = u16::from_le_bytes([head[2], head[3]]);
        if size == 0 || packet.id != BROADCAST_ID {
            return None;
        }
        let servos = match packet.instruction {
            instruction::SYNC_READ => rest.iter().map(|&id| (id, Vec::new())).collect(),
            instruction::SYNC_WRITE => {
                let stride = 1 + usize::from(size);
                if rest.len() % stride != 0 {
                    return None;
                }
                rest.chunks_exact(stride).map(|c| (c[0], c[1..].to_vec())).collect()
            }
            _ => return None,
        };
        Some(Self { address, size, servos })
    }
}

/// What the parser found in the byte stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Parsed {
    /// A packet whose CRC matches.
    Packet(Packet),
    /// A packet whose CRC does not match (a servo answers it with [`error::CRC`]).
    BadCrc {
        /// The id it was for.
        id: u8,
    },
}

/// Splits a byte stream into packets, skipping anything before a header.
#[derive(Debug, Default)]
pub struct Parser {
    buf: Vec<u8>,
}

/// The bytes before the length field says how long the rest is.
const PREFIX: usize = 7;

/// The largest length field accepted; a corrupted one larger than this is skipped.
const MAX_LENGTH: usize = 1024;

impl Parser {
    /// A parser with nothing buffered.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes bytes from the stream and returns every complete packet in them.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Parsed> {
        self.buf.extend_from_slice(bytes);
        let mut found = Vec::new();
        loop {
            let Some(start) = find_header(&self.buf) else {
                // Keep a possible partial header at the end.
                let keep = (0..HEADER.len()).rev().find(|&k| self.buf.ends_with(&HEADER[..k])).unwrap_or(0);
                self.buf.drain(..self.buf.len() - keep);
                return found;
            };
            self.buf.drain(..start);
            if self.buf.len() < PREFIX {
                return found;
            }
            let length = usize::from(u16::from_le_bytes([self.buf[5], self.buf[6]]));
            if !(3..=MAX_LENGTH).contains(&length) {
                self.buf.drain(..1);
                continue;
            }
            let total = PREFIX + length;
            if self.buf.len() < total {
                return found;
            }
            let packet: Vec<u8> = self.buf.drain(..total).collect();
            let crc = u16::from_le_bytes([packet[total - 2], packet[total - 1]]);
            let id = packet[4];
            if crc != crc16(&packet[..total - 2]) {
                found.push(Parsed::BadCrc { id });
                continue;
            }
            let instruction = packet[7];
            let body = &packet[8..total - 2];
            let (error, params) = match (instruction, body.split_first()) {
                (instruction::STATUS, Some((&e, rest))) => (e, rest),
                (instruction::STATUS, None) => {
                    found.push(Parsed::BadCrc { id });
                    continue;
                }
                _ => (0, body),
            };
            found.push(Parsed::Packet(Packet { id, instruction, error, params: unstuff(params) }));
        }
    }
}

fn find_header(buf: &[u8]) -> Option<usize> {
    buf.windows(HEADER.len()).position(|w| w == HEADER)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace().map(|b| u8::from_str_radix(b, 16).unwrap()).collect()
    }

    /// The example packets of the Robotis e-manual (Protocol 2.0), byte for byte.
    #[test]
    fn packets_match_the_e_manual_examples() {
        assert_eq!(instruction_packet(1, instruction::PING, &[]), hex("FF FF FD 00 01 03 00 01 19 4E"));
        assert_eq!(
            status_packet(1, 0, &[0x06, 0x04, 0x26]),
            hex("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D"),
            "PING status: model 1030, firmware 38"
        );
        assert_eq!(
            instruction_packet(1, instruction::READ, &[0x84, 0x00, 0x04, 0x00]),
            hex("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15"),
            "READ Present Position (132), 4 bytes"
        );
        assert_eq!(
            status_packet(1, 0, &[0xA6, 0x00, 0x00, 0x00]),
            hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0"),
            "READ status: 166"
        );
        assert_eq!(
            instruction_packet(1, instruction::WRITE, &[0x74, 0x00, 0x00, 0x02, 0x00, 0x00]),
            hex("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89"),
            "WRITE Goal Position (116) = 512"
        );
        assert_eq!(status_packet(1, 0, &[]), hex("FF FF FD 00 01 04 00 55 00 A1 0C"), "WRITE status");
    }

    /// The e-manual's Sync Read of Present Position from ids 1 and 2 and their answers, and its
    /// Sync Write of Goal Position (150 to id 1, 170 to id 2): header, broadcast id 0xFE, the
    /// length (parameters + 3), the instruction, address and size little-endian, then per servo
    /// its id (and value), then the CRC low byte first.
    #[test]
    fn sync_packets_match_the_e_manual_examples() {
        let read = instruction_packet(
            BROADCAST_ID,
            instruction::SYNC_READ,
            &sync_read_params(table::PRESENT_POSITION, &[1, 2]),
        );
        assert_eq!(read, hex("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA"));
        assert_eq!(
            status_packet(1, 0, &166u32.to_le_bytes()),
            hex("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0")
        );
        assert_eq!(
            status_packet(2, 0, &2079u32.to_le_bytes()),
            hex("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE")
        );
        let write = instruction_packet(
            BROADCAST_ID,
            instruction::SYNC_WRITE,
            &sync_write_params(table::GOAL_POSITION, &[(1, 150), (2, 170)]),
        );
        assert_eq!(write, hex("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87"));
        // What a servo takes from them.
        let parsed = |bytes: &[u8]| match Parser::new().push(bytes).pop() {
            Some(Parsed::Packet(p)) => Sync::parse(&p),
            other => panic!("{other:?}"),
        };
        assert_eq!(
            parsed(&read),
            Some(Sync { address: 132, size: 4, servos: vec![(1, vec![]), (2, vec![])] })
        );
        assert_eq!(
            parsed(&write),
            Some(Sync {
                address: 116,
                size: 4,
                servos: vec![(1, vec![0x96, 0, 0, 0]), (2, vec![0xAA, 0, 0, 0])]
            })
        );
    }

    #[test]
    fn a_sync_packet_that_does_not_add_up_is_ignored() {
        let sync = |id, instruction, params: &[u8]| {
            Sync::parse(&Packet { id, instruction, error: 0, params: params.to_vec() })
        };
        let mut params = sync_write_params(table::GOAL_POSITION, &[(1, 150), (2, 170)]);
        assert!(sync(BROADCAST_ID, instruction::SYNC_WRITE, &params).is_some());
        assert_eq!(sync(1, instruction::SYNC_WRITE, &params), None, "not broadcast");
        params.pop();
        assert_eq!(sync(BROADCAST_ID, instruction::SYNC_WRITE, &params), None, "a value cut short");
        assert_eq!(sync(BROADCAST_ID, instruction::SYNC_READ, &[0x84, 0]), None, "no size");
        assert_eq!(sync(BROADCAST_ID, instruction::SYNC_READ, &[0x84, 0, 0, 0, 1]), None, "size 0");
        assert_eq!(sync(BROADCAST_ID, instruction::WRITE, &params), None);
        // A value that spells the header is stuffed on the wire and comes back whole.
        let values = [(3, 0xFDFF_FF00), (4, 7)];
        let bytes = instruction_packet(
            BROADCAST_ID,
            instruction::SYNC_WRITE,
            &sync_write_params(table::GOAL_POSITION, &values),
        );
        assert_eq!(bytes[8 + 6..8 + 10], [0xFF, 0xFF, 0xFD, 0xFD], "{bytes:02X?}");
        let Some(Parsed::Packet(p)) = Parser::new().push(&bytes).pop() else { panic!("{bytes:02X?}") };
        let servos = Sync::parse(&p).unwrap().servos;
        assert_eq!(servos[0], (3, vec![0x00, 0xFF, 0xFF, 0xFD]));
        assert_eq!(servos[1], (4, vec![7, 0, 0, 0]));
    }

    #[test]
    fn crc_agrees_with_dynamixel2() {
        let mut state = 12345u32;
        for len in 0..64 {
            let data: Vec<u8> = (0..len)
                .map(|_| {
                    state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    (state >> 16) as u8
                })
                .collect();
            assert_eq!(crc16(&data), dynamixel2::checksum::calculate_checksum(0, &data), "{data:02X?}");
        }
    }

    #[test]
    fn stuffing_hides_the_header_and_round_trips() {
        assert_eq!(stuff(&[0xFF, 0xFF, 0xFD]), vec![0xFF, 0xFF, 0xFD, 0xFD]);
        assert_eq!(stuff(&[1, 0xFF, 0xFF, 0xFF, 0xFD, 2]), vec![1, 0xFF, 0xFF, 0xFF, 0xFD, 0xFD, 2]);
        for data in
            [vec![], vec![0xFF, 0xFF, 0xFD, 0xFD], vec![0xFF, 0xFF, 0xFD, 0xFF, 0xFF, 0xFD], vec![0xFD; 5]]
        {
            assert_eq!(unstuff(&stuff(&data)), data, "{data:02X?}");
        }
        let p =
            Packet { id: 1, instruction: instruction::WRITE, error: 0, params: vec![0xFF, 0xFF, 0xFD, 7] };
        let bytes = encode(&p);
        assert_eq!(find_header(&bytes[1..]), None, "no second header inside: {bytes:02X?}");
        assert_eq!(Parser::new().push(&bytes), vec![Parsed::Packet(p)]);
    }

    #[test]
    fn the_parser_skips_garbage_and_joins_split_packets() {
        let ping = instruction_packet(1, instruction::PING, &[]);
        let read = instruction_packet(2, instruction::READ, &[0x84, 0, 4, 0]);
        let mut stream = vec![0x00, 0xFF, 0xFF, 0x12];
        stream.extend(&ping);
        stream.extend(&read);
        let mut p = Parser::new();
        let mut found = Vec::new();
        for chunk in stream.chunks(3) {
            found.extend(p.push(chunk));
        }
        let ids: Vec<u8> = found
            .iter()
            .map(|f| match f {
                Parsed::Packet(p) => p.id,
                Parsed::BadCrc { .. } => panic!("{f:?}"),
            })
            .collect();
        assert_eq!(ids, vec![1, 2]);
        let mut bad = ping.clone();
        *bad.last_mut().unwrap() ^= 1;
        assert_eq!(p.push(&bad), vec![Parsed::BadCrc { id: 1 }]);
        assert_eq!(p.push(&ping).len(), 1, "the parser recovers after a bad packet");
    }

    #[test]
    fn status_packets_parse_with_their_error_byte() {
        let s = status_packet(3, ALERT | error::ACCESS, &[1, 2]);
        assert_eq!(
            Parser::new().push(&s),
            vec![Parsed::Packet(Packet {
                id: 3,
                instruction: instruction::STATUS,
                error: 0x87,
                params: vec![1, 2]
            })]
        );
    }

    #[test]
    fn models_and_errors_have_names() {
        assert_eq!(x_series_name(XM430_W350), Some("XM430-W350"));
        assert_eq!(x_series_name(1060), Some("XL430-W250"));
        assert_eq!(x_series_name(350), None, "XL-320 has another control table");
        assert!(error_meaning(error::ACCESS).contains("Access"));
        assert_eq!(hardware_error_meaning(0b10_0100), "overheating, overload");
        assert_eq!(table::PRESENT_POSITION.range(), 132..136);
    }
}
