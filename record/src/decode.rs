//! Decoding recorded messages back into named values, driven only by the `ros2msg` definition
//! stored in the file: the reader side of [`Recordable`](super::Recordable), written
//! independently of the encoders so that a round trip proves definition and encoding agree.
//!
//! Supported is the subset a flat message uses: the primitive types (`bool`, `byte`, `char`,
//! `int8` .. `uint64`, `float32`, `float64`), `string`, fixed arrays of primitives
//! (`float64[8] raw`, flattened into the fields `raw[0]` .. `raw[7]`, the path Foxglove uses)
//! and unbounded sequences of them (`float64[] theta`, one value per joint: `theta[0]` ..,
//! as many as the message holds). Comments, blank lines and constants are skipped; nested
//! types and bounded sequences are refused.

use super::error::{DecodeError, DefinitionError};

/// A primitive ros2msg type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Prim {
    Bool,
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
    Str,
}

impl Prim {
    fn parse(name: &str) -> Option<Self> {
        Some(match name {
            "bool" => Self::Bool,
            "byte" | "uint8" | "char" => Self::U8,
            "int8" => Self::I8,
            "uint16" => Self::U16,
            "int16" => Self::I16,
            "uint32" => Self::U32,
            "int32" => Self::I32,
            "uint64" => Self::U64,
            "int64" => Self::I64,
            "float32" => Self::F32,
            "float64" => Self::F64,
            "string" => Self::Str,
            _ => return None,
        })
    }

    /// The size (and CDR alignment) of the type; a string's is its length prefix's.
    fn size(self) -> usize {
        match self {
            Self::Bool | Self::U8 | Self::I8 => 1,
            Self::U16 | Self::I16 => 2,
            Self::U32 | Self::I32 | Self::F32 | Self::Str => 4,
            Self::U64 | Self::I64 | Self::F64 => 8,
        }
    }
}

/// One decoded field value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An unsigned integer (`byte`, `char`, `uint8` .. `uint64`), exact.
    Uint(u64),
    /// A signed integer (`int8` .. `int64`), exact.
    Int(i64),
    /// A floating-point number (`float32`, `float64`).
    Float(f64),
    /// A `bool`.
    Bool(bool),
    /// A `string`.
    Text(String),
}

impl Value {
    /// The value as a number (a bool is 0 or 1); `None` for text. Integers above 2^53 round.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Self::Uint(v) => Some(v as f64),
            Self::Int(v) => Some(v as f64),
            Self::Float(v) => Some(v),
            Self::Bool(v) => Some(f64::from(u8::from(v))),
            Self::Text(_) => None,
        }
    }

    /// The value as an exact unsigned integer; `None` for other kinds and negative integers.
    pub fn as_u64(&self) -> Option<u64> {
        match *self {
            Self::Uint(v) => Some(v),
            Self::Int(v) => u64::try_from(v).ok(),
            _ => None,
        }
    }

    /// The text of a `string` field.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Self::Text(s) => Some(s),
            _ => None,
        }
    }
}

/// How many values a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// One.
    Scalar,
    /// A fixed array of this length.
    Array(usize),
    /// A sequence: its length is encoded before it.
    Sequence,
}

/// One field of a definition.
#[derive(Debug, Clone, PartialEq)]
struct Field {
    name: String,
    prim: Prim,
    shape: Shape,
}

/// A parsed flat ros2msg definition that decodes CDR messages into [`Value`]s.
///
/// A message decodes into its values in encoding order, arrays and sequences flattened; where
/// the definition has sequences, their lengths (one per sequence, in order) say where each
/// value is ([`MessageDefinition::position`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MessageDefinition {
    fields: Vec<Field>,
}

/// One decoded message: its flattened values and the length of each of its sequences.
#[derive(Debug, Clone, PartialEq)]
pub struct Decoded {
    /// The values in encoding order.
    pub values: Vec<Value>,
    /// The length of each sequence field, in order (empty without sequences).
    pub lens: Vec<u32>,
}

impl MessageDefinition {
    /// Parses a definition text; errors name the offending line.
    pub fn parse(text: &str) -> Result<Self, DefinitionError> {
        let mut fields = Vec::new();
        for (number, raw_line) in text.lines().enumerate() {
            let line = raw_line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |why| DefinitionError::Line { line: number + 1, text: raw_line.to_string(), why };
            let mut words = line.split_whitespace();
            let (Some(kind), Some(name)) = (words.next(), words.next()) else {
                return Err(bad("expected `type name`"));
            };
            // A constant (`uint32 END=1` or `uint32 END = 1`) has no place in the encoding.
            if name.contains('=') || words.next().is_some_and(|w| w.starts_with('=')) {
                continue;
            }
            let (base, shape) = match kind.split_once('[') {
                None => (kind, Shape::Scalar),
                Some((base, rest)) => {
                    let digits = rest.strip_suffix(']').ok_or_else(|| bad("unclosed array bracket"))?;
                    if digits.starts_with("<=") {
                        return Err(bad("bounded sequences are not supported"));
                    }
                    if digits.is_empty() {
                        (base, Shape::Sequence)
                    } else {
                        (base, Shape::Array(digits.parse().map_err(|_| bad("bad array length"))?))
                    }
                }
            };
            let prim = Prim::parse(base).ok_or_else(|| bad("only primitive field types are supported"))?;
            if prim == Prim::Str && shape != Shape::Scalar {
                return Err(bad("arrays of strings are not supported"));
            }
            fields.push(Field { name: name.to_string(), prim, shape });
        }
        if fields.is_empty() {
            return Err(DefinitionError::NoFields);
        }
        Ok(Self { fields })
    }

    /// Whether a message's values sit at fixed places (no sequences).
    pub fn is_fixed(&self) -> bool {
        self.fields.iter().all(|f| f.shape != Shape::Sequence)
    }

    /// The flattened field names in encoding order (arrays and sequences as `name[i]`) of a
    /// message whose sequences have the lengths `lens`.
    pub fn field_names(&self, lens: &[u32]) -> Vec<String> {
        let mut lens = lens.iter();
        let mut names = Vec::new();
        for f in &self.fields {
            match f.shape {
                Shape::Scalar => names.push(f.name.clone()),
                Shape::Array(n) => names.extend((0..n).map(|i| format!("{}[{i}]", f.name))),
                Shape::Sequence => {
                    let n = lens.next().copied().unwrap_or(0);
                    names.extend((0..n).map(|i| format!("{}[{i}]", f.name)));
                }
            }
        }
        names
    }

    /// The place among a message's values of the flattened field `field` (`theta`, `raw[3]`),
    /// for a message whose sequences have the lengths `lens`.
    pub fn position(&self, field: &str, lens: &[u32]) -> Option<usize> {
        let (name, index) = match field.strip_suffix(']').and_then(|f| f.split_once('[')) {
            Some((name, i)) => (name, Some(i.parse::<usize>().ok()?)),
            None => (field, None),
        };
        let mut lens = lens.iter();
        let mut at = 0;
        for f in &self.fields {
            let n = match f.shape {
                Shape::Scalar => 1,
                Shape::Array(n) => n,
                Shape::Sequence => *lens.next()? as usize,
            };
            if f.name == name {
                return match (f.shape, index) {
                    (Shape::Scalar, None) => Some(at),
                    (Shape::Array(_) | Shape::Sequence, Some(i)) if i < n => Some(at + i),
                    _ => None,
                };
            }
            at += n;
        }
        None
    }

    /// Decodes one CDR message (encapsulation header included).
    ///
    /// Only little-endian CDR is accepted. Bytes left after the last field are an error unless
    /// they are fewer than 8 zeros (end padding some encoders add).
    pub fn decode(&self, data: &[u8]) -> Result<Decoded, DecodeError> {
        let header: [u8; 4] = le(data.get(..4).ok_or(DecodeError::NoHeader(data.len()))?);
        if header[..2] != acrl_shared::ros2::cdr::CDR_LE_HEADER[..2] {
            return Err(DecodeError::NotLittleEndian(header));
        }
        let body = &data[4..];
        let mut pos = 0usize;
        let mut values = Vec::new();
        let mut lens = Vec::new();
        for f in &self.fields {
            let count = match f.shape {
                Shape::Scalar => 1,
                Shape::Array(n) => n,
                Shape::Sequence => {
                    let n = primitive(body, &mut pos, Prim::U32, &f.name)?;
                    let n = n.as_u64().unwrap_or(0) as usize;
                    // A length past what the message holds is a damaged message, not a reason
                    // to reserve memory for it.
                    if n > body.len() {
                        return Err(DecodeError::Short { field: f.name.clone(), body: body.len() });
                    }
                    lens.push(n as u32);
                    n
                }
            };
            for i in 0..count {
                let name =
                    || if f.shape == Shape::Scalar { f.name.clone() } else { format!("{}[{i}]", f.name) };
                values.push(primitive_named(body, &mut pos, f.prim, name)?);
            }
        }
        let rest = &body[pos..];
        if rest.len() >= 8 || rest.iter().any(|&b| b != 0) {
            return Err(DecodeError::Trailing(rest.len()));
        }
        Ok(Decoded { values, lens })
    }
}

/// Decodes one primitive at `pos` (aligned to its size first), moving `pos` past it.
fn primitive(body: &[u8], pos: &mut usize, prim: Prim, name: &str) -> Result<Value, DecodeError> {
    primitive_named(body, pos, prim, || name.to_string())
}

/// [`primitive`], the field's name made only for an error.
fn primitive_named(
    body: &[u8],
    pos: &mut usize,
    prim: Prim,
    name: impl Fn() -> String,
) -> Result<Value, DecodeError> {
    let size = prim.size();
    *pos = pos.div_ceil(size) * size;
    let short = || DecodeError::Short { field: name(), body: body.len() };
    let bytes = body.get(*pos..*pos + size).ok_or_else(short)?;
    *pos += size;
    Ok(match prim {
        Prim::Bool => Value::Bool(bytes[0] != 0),
        Prim::U8 => Value::Uint(u64::from(bytes[0])),
        Prim::I8 => Value::Int(i64::from(bytes[0] as i8)),
        Prim::U16 => Value::Uint(u64::from(u16::from_le_bytes(le(bytes)))),
        Prim::I16 => Value::Int(i64::from(i16::from_le_bytes(le(bytes)))),
        Prim::U32 => Value::Uint(u64::from(u32::from_le_bytes(le(bytes)))),
        Prim::I32 => Value::Int(i64::from(i32::from_le_bytes(le(bytes)))),
        Prim::U64 => Value::Uint(u64::from_le_bytes(le(bytes))),
        Prim::I64 => Value::Int(i64::from_le_bytes(le(bytes))),
        Prim::F32 => Value::Float(f64::from(f32::from_le_bytes(le(bytes)))),
        Prim::F64 => Value::Float(f64::from_le_bytes(le(bytes))),
        Prim::Str => {
            let len = u32::from_le_bytes(le(bytes)) as usize;
            let text = body.get(*pos..*pos + len).ok_or_else(short)?;
            *pos += len;
            // The length counts the terminating NUL.
            let text = text.strip_suffix(&[0]).unwrap_or(text);
            let text =
                std::str::from_utf8(text).map_err(|source| DecodeError::Text { field: name(), source })?;
            Value::Text(text.to_string())
        }
    })
}

/// The first `N` bytes of a slice that has exactly `N` (the decoder slices by the type's size).
fn le<const N: usize>(bytes: &[u8]) -> [u8; N] {
    let mut out = [0u8; N];
    out.copy_from_slice(&bytes[..N]);
    out
}
