//! Little-endian plain CDR, as ROS 2 messages are encoded on the wire and in MCAP recordings:
//! the 4-byte encapsulation header, then each primitive aligned to its own size relative to
//! the end of the header.

/// The encapsulation header of little-endian plain CDR (`CDR_LE`, no options).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Appends one CDR message to a buffer: the encapsulation header, then primitives aligned to
/// their size relative to the end of the header. The method names are the ros2msg type names,
/// so the generated encoders read like the definitions.
pub struct CdrWriter<'a> {
    out: &'a mut Vec<u8>,
    /// Where the body starts in `out` (alignment is relative to it).
    origin: usize,
}

impl<'a> CdrWriter<'a> {
    /// Writes the encapsulation header at the end of `out` and starts the body after it.
    pub fn begin(out: &'a mut Vec<u8>) -> Self {
        out.extend_from_slice(&CDR_LE_HEADER);
        let origin = out.len();
        Self { out, origin }
    }

    fn align(&mut self, size: usize) {
        let pad = (size - (self.out.len() - self.origin) % size) % size;
        self.out.resize(self.out.len() + pad, 0);
    }

    /// An `uint32`.
    pub fn uint32(&mut self, v: u32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// An `int32`.
    pub fn int32(&mut self, v: i32) {
        self.align(4);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// An `uint8` (or `byte`).
    pub fn uint8(&mut self, v: u8) {
        self.out.push(v);
    }

    /// The length of a sequence (`T[]`), before its elements.
    pub fn sequence_len(&mut self, n: usize) {
        self.uint32(n as u32);
    }

    /// An `uint64`.
    pub fn uint64(&mut self, v: u64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn float64(&mut self, v: f64) {
        self.align(8);
        self.out.extend_from_slice(&v.to_le_bytes());
    }

    /// A `string`: its length including the terminating NUL as an `uint32`, the bytes, the NUL.
    pub fn string(&mut self, v: &str) {
        self.uint32(v.len() as u32 + 1);
        self.out.extend_from_slice(v.as_bytes());
        self.out.push(0);
    }
}
