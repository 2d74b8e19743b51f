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

/// Reads one CDR message, little or big endian as its encapsulation header says: each
/// primitive aligned as [`CdrWriter`] writes it. Every read is `None` past the end, so a
/// short or garbled message from a peer is refused, never a panic.
pub struct CdrReader<'a> {
    body: &'a [u8],
    at: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader of `message` after its encapsulation header (plain CDR, either endianness).
    pub fn begin(message: &'a [u8]) -> Option<Self> {
        let little = match message.get(..2)? {
            [0, 1] => true,
            [0, 0] => false,
            _ => return None,
        };
        Some(Self { body: message.get(4..)?, at: 0, little })
    }

    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.at += (N - self.at % N) % N;
        let bytes = self.body.get(self.at..self.at + N)?.try_into().ok()?;
        self.at += N;
        Some(bytes)
    }

    /// An `uint32`.
    pub fn uint32(&mut self) -> Option<u32> {
        let b = self.take::<4>()?;
        Some(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    /// An `uint64`.
    pub fn uint64(&mut self) -> Option<u64> {
        let b = self.take::<8>()?;
        Some(if self.little { u64::from_le_bytes(b) } else { u64::from_be_bytes(b) })
    }

    /// An `int32`.
    pub fn int32(&mut self) -> Option<i32> {
        self.uint32().map(|v| v as i32)
    }

    /// A `float64`.
    pub fn float64(&mut self) -> Option<f64> {
        let b = self.take::<8>()?;
        Some(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    /// The length of a sequence, refused where the message could not hold that many elements
    /// of `min_size` bytes (so that a forged length never makes a large allocation).
    pub fn sequence_len(&mut self, min_size: usize) -> Option<usize> {
        let n = self.uint32()? as usize;
        (n.saturating_mul(min_size) <= self.body.len().saturating_sub(self.at)).then_some(n)
    }

    /// A `string`: its length with the NUL, the bytes, the NUL; `None` unless UTF-8.
    pub fn string(&mut self) -> Option<String> {
        let n = self.uint32()? as usize;
        let bytes = self.body.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        let text = bytes.strip_suffix(&[0])?;
        String::from_utf8(text.to_vec()).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_the_writer_writes_the_reader_reads() {
        let mut out = Vec::new();
        let mut w = CdrWriter::begin(&mut out);
        w.int32(-3);
        w.string("elbow");
        w.float64(0.25);
        w.sequence_len(2);
        w.uint32(7);
        let mut r = CdrReader::begin(&out).unwrap();
        assert_eq!(r.int32(), Some(-3));
        assert_eq!(r.string().as_deref(), Some("elbow"));
        assert_eq!(r.float64(), Some(0.25));
        assert_eq!(r.sequence_len(4), None, "two 4-byte elements do not fit in the 4 bytes left");
        assert_eq!(r.uint32(), Some(7));
        assert_eq!(r.uint32(), None, "past the end");
        assert!(CdrReader::begin(&[0, 9, 0, 0]).is_none(), "not plain CDR");
    }
}
