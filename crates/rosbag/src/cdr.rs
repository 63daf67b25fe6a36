//! OMG CDR as ROS 2 serializes messages (XCDR1, "plain" CDR): a four-byte encapsulation header
//! (`00 01` little-endian, `00 00` big-endian, two option bytes), then the fields in order, each
//! primitive aligned to its own size counted from the end of the header; a string is a `u32`
//! length (with its NUL) and its bytes; a sequence is a `u32` count and its elements.
//!
//! ```
//! use sensor_models_rosbag::cdr::{CdrReader, CdrWriter};
//! let mut w = CdrWriter::new();
//! w.u8(7);
//! w.f64(2.5); // aligned to 8: seven bytes of padding after the u8
//! w.string("laser");
//! let bytes = w.finish();
//! let mut r = CdrReader::new(&bytes).unwrap();
//! assert_eq!(r.u8().unwrap(), 7);
//! assert_eq!(r.f64().unwrap(), 2.5);
//! assert_eq!(r.string().unwrap(), "laser");
//! ```

/// What went wrong decoding a message: a message too short for its fields, a length that runs
/// past its end, text that is not UTF-8, an encapsulation this reader does not know.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct CdrError(pub String);

/// Reads one CDR-encoded message.
#[derive(Clone, Debug)]
pub struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> CdrReader<'a> {
    /// A reader over a whole serialized message, its encapsulation header first.
    ///
    /// # Errors
    /// Fewer than four bytes, or an encapsulation other than plain CDR (big or little endian).
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        let Some((header, data)) = bytes.split_first_chunk::<4>() else {
            return Err(CdrError(format!(
                "{} bytes: too short for a CDR message (4 bytes of header)",
                bytes.len()
            )));
        };
        let little = match (header[0], header[1]) {
            (0, 1) => true,
            (0, 0) => false,
            (a, b) => {
                return Err(CdrError(format!(
                    "encapsulation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"
                )));
            }
        };
        Ok(Self {
            data,
            pos: 0,
            little,
        })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], CdrError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(end) => {
                let out = &self.data[self.pos..end];
                self.pos = end;
                Ok(out)
            }
            None => Err(CdrError(format!(
                "the message ends at byte {} where {n} more were expected",
                self.data.len() + 4
            ))),
        }
    }

    fn align(&mut self, n: usize) -> Result<(), CdrError> {
        let pad = (n - self.pos % n) % n;
        self.take(pad).map(|_| ())
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], CdrError> {
        self.align(N)?;
        let bytes = self.take(N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if self.little == cfg!(target_endian = "big") {
            out.reverse();
        }
        Ok(out)
    }

    /// A `uint8`.
    ///
    /// # Errors
    /// The message ends.
    pub fn u8(&mut self) -> Result<u8, CdrError> {
        Ok(self.take(1)?[0])
    }

    /// A `uint32`.
    ///
    /// # Errors
    /// The message ends.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        self.array::<4>().map(u32::from_ne_bytes)
    }

    /// An `int32`.
    ///
    /// # Errors
    /// The message ends.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        self.array::<4>().map(i32::from_ne_bytes)
    }

    /// A `float32`.
    ///
    /// # Errors
    /// The message ends.
    pub fn f32(&mut self) -> Result<f32, CdrError> {
        self.array::<4>().map(f32::from_ne_bytes)
    }

    /// A `float64`.
    ///
    /// # Errors
    /// The message ends.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        self.array::<8>().map(f64::from_ne_bytes)
    }

    /// A `string`: its length counts a closing NUL, which is dropped.
    ///
    /// # Errors
    /// The length runs past the message, or the text is not UTF-8.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let len = self.u32()? as usize;
        let bytes = self.take(len)?;
        let text = bytes.strip_suffix(&[0]).unwrap_or(bytes);
        String::from_utf8(text.to_vec()).map_err(|_| CdrError("a string is not UTF-8 text".into()))
    }

    /// A sequence's element count, checked against the bytes left for elements of `size` bytes,
    /// so that a corrupt count cannot ask for more memory than the message holds.
    ///
    /// # Errors
    /// The count needs more bytes than the message has left.
    pub fn count(&mut self, size: usize) -> Result<usize, CdrError> {
        let n = self.u32()? as usize;
        let left = self.data.len() - self.pos;
        if n.saturating_mul(size.max(1)) > left {
            return Err(CdrError(format!(
                "a sequence of {n} elements runs past the message's end ({left} bytes left)"
            )));
        }
        Ok(n)
    }

    /// A `float32[]`.
    ///
    /// # Errors
    /// The count runs past the message.
    pub fn f32_sequence(&mut self) -> Result<Vec<f32>, CdrError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.f32()).collect()
    }

    /// `n` `float64`s (a fixed array, like a covariance's 36).
    ///
    /// # Errors
    /// The message ends.
    pub fn skip_f64s(&mut self, n: usize) -> Result<(), CdrError> {
        for _ in 0..n {
            self.f64()?;
        }
        Ok(())
    }
}

/// Writes one CDR-encoded message, little-endian (what ROS 2 writes on every common machine).
#[derive(Clone, Debug)]
pub struct CdrWriter {
    bytes: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// A message with its little-endian encapsulation header.
    pub fn new() -> Self {
        Self {
            bytes: vec![0, 1, 0, 0],
        }
    }

    fn align(&mut self, n: usize) {
        while !(self.bytes.len() - 4).is_multiple_of(n) {
            self.bytes.push(0);
        }
    }

    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.bytes.push(v);
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float32`.
    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.bytes.extend_from_slice(&v.to_le_bytes());
    }

    /// A `string` (its length with the closing NUL).
    ///
    /// # Panics
    /// A string of 4 GiB or more.
    pub fn string(&mut self, v: &str) {
        self.u32(u32::try_from(v.len() + 1).expect("a CDR string under 4 GiB"));
        self.bytes.extend_from_slice(v.as_bytes());
        self.bytes.push(0);
    }

    /// A `float32[]`.
    ///
    /// # Panics
    /// More than `u32::MAX` elements.
    pub fn f32_sequence(&mut self, v: &[f32]) {
        self.u32(u32::try_from(v.len()).expect("a CDR sequence under 2^32 elements"));
        for &x in v {
            self.f32(x);
        }
    }

    /// The message's bytes.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }
}
