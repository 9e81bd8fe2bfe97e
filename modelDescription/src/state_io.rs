//! Little-endian byte writer and reader for a model's state (FMU state serialisation).
//!
//! A model writes its fields in a fixed order with [`StateWriter`] and reads them back in the
//! same order with [`StateReader`]; every read is bounds-checked and a short or malformed
//! buffer gives a [`StateError`] naming what was being read, never a panic.

use std::fmt;

/// A truncated or malformed state buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct StateError(pub String);

impl fmt::Display for StateError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "state bytes: {}", self.0)
    }
}

impl std::error::Error for StateError {}

/// Appends little-endian values to a byte buffer.
#[derive(Debug, Default, Clone)]
pub struct StateWriter {
    bytes: Vec<u8>,
}

impl StateWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes an f64 (8 bytes, IEEE 754 bits, little-endian).
    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    /// Writes a u64.
    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    /// Writes a u32.
    pub fn u32(&mut self, x: u32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    /// Writes an i32.
    pub fn i32(&mut self, x: i32) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }

    /// Writes a bool (one byte, 0 or 1).
    pub fn bool(&mut self, x: bool) {
        self.bytes.push(u8::from(x));
    }

    /// Writes a slice of f64: its length (u64) then the values.
    pub fn f64_slice(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f64(x);
        }
    }

    /// Writes a byte string: its length (u64) then the bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.bytes.extend_from_slice(b);
    }

    /// Writes a UTF-8 string (as [`StateWriter::bytes`]).
    pub fn str(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }

    /// Writes raw bytes without a length prefix.
    pub fn raw(&mut self, b: &[u8]) {
        self.bytes.extend_from_slice(b);
    }

    /// Number of bytes written.
    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    /// Whether nothing has been written.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reads little-endian values from a byte slice, in the order they were written.
#[derive(Debug, Clone)]
pub struct StateReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> StateReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        StateReader { bytes, pos: 0 }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], StateError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(e) => {
                let s = &self.bytes[self.pos..e];
                self.pos = e;
                Ok(s)
            }
            None => Err(StateError(format!(
                "truncated reading {what}: need {n} bytes at offset {}, have {}",
                self.pos,
                self.bytes.len() - self.pos
            ))),
        }
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], StateError> {
        let s = self.take(N, what)?;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }

    /// Reads an f64.
    pub fn f64(&mut self, what: &str) -> Result<f64, StateError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// Reads a u64.
    pub fn u64(&mut self, what: &str) -> Result<u64, StateError> {
        Ok(u64::from_le_bytes(self.array(what)?))
    }

    /// Reads a u32.
    pub fn u32(&mut self, what: &str) -> Result<u32, StateError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    /// Reads an i32.
    pub fn i32(&mut self, what: &str) -> Result<i32, StateError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    /// Reads a bool (a byte that must be 0 or 1).
    pub fn bool(&mut self, what: &str) -> Result<bool, StateError> {
        match self.array::<1>(what)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(StateError(format!("{what}: byte {b} is not a bool"))),
        }
    }

    /// Reads a length-prefixed f64 slice into `out`, whose length must match.
    pub fn f64_into(&mut self, out: &mut [f64], what: &str) -> Result<(), StateError> {
        let n = self.u64(what)?;
        if n != out.len() as u64 {
            return Err(StateError(format!(
                "{what}: stored length {n}, expected {}",
                out.len()
            )));
        }
        for x in out.iter_mut() {
            *x = self.f64(what)?;
        }
        Ok(())
    }

    /// Reads a length-prefixed f64 vector of any length (bounded by the remaining bytes).
    pub fn f64_vec(&mut self, what: &str) -> Result<Vec<f64>, StateError> {
        let n = self.u64(what)?;
        if n > (self.remaining() / 8) as u64 {
            return Err(StateError(format!(
                "{what}: stored length {n} exceeds the remaining {} bytes",
                self.remaining()
            )));
        }
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// Reads a length-prefixed byte string.
    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8], StateError> {
        let n = self.u64(what)?;
        let n =
            usize::try_from(n).map_err(|_| StateError(format!("{what}: length {n} too large")))?;
        self.take(n, what)
    }

    /// Reads a length-prefixed UTF-8 string.
    pub fn string(&mut self, what: &str) -> Result<String, StateError> {
        let b = self.bytes(what)?;
        String::from_utf8(b.to_vec()).map_err(|_| StateError(format!("{what}: not UTF-8")))
    }

    /// Reads `n` raw bytes.
    pub fn raw(&mut self, n: usize, what: &str) -> Result<&'a [u8], StateError> {
        self.take(n, what)
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// Errors unless every byte was read.
    pub fn finish(&self) -> Result<(), StateError> {
        if self.remaining() == 0 {
            Ok(())
        } else {
            Err(StateError(format!("{} trailing bytes", self.remaining())))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_truncation() {
        let mut w = StateWriter::new();
        w.f64(-1.5e-300);
        w.u64(u64::MAX);
        w.i32(-7);
        w.bool(true);
        w.f64_slice(&[1.0, f64::MIN_POSITIVE, 3.25]);
        w.str("sc.q[1]");
        let b = w.into_bytes();
        assert_eq!(b.len(), 8 + 8 + 4 + 1 + 8 + 24 + 8 + 7);
        let mut r = StateReader::new(&b);
        assert_eq!(r.f64("a").unwrap(), -1.5e-300);
        assert_eq!(r.u64("b").unwrap(), u64::MAX);
        assert_eq!(r.i32("c").unwrap(), -7);
        assert!(r.bool("d").unwrap());
        let mut v = [0.0; 3];
        r.f64_into(&mut v, "e").unwrap();
        assert_eq!(v, [1.0, f64::MIN_POSITIVE, 3.25]);
        assert_eq!(r.string("f").unwrap(), "sc.q[1]");
        r.finish().unwrap();
        // Every truncation is an error naming the field, never a panic.
        for cut in 0..b.len() {
            let mut r = StateReader::new(&b[..cut]);
            let res = (|| -> Result<(), StateError> {
                r.f64("a")?;
                r.u64("b")?;
                r.i32("c")?;
                r.bool("d")?;
                r.f64_vec("e")?;
                r.string("f")?;
                Ok(())
            })();
            assert!(res.is_err(), "cut {cut}");
        }
        // A huge stored length does not allocate or panic.
        let mut w = StateWriter::new();
        w.u64(u64::MAX);
        let b = w.into_bytes();
        assert!(StateReader::new(&b)
            .f64_vec("x")
            .unwrap_err()
            .0
            .contains("exceeds"));
        assert!(StateReader::new(&b).bytes("x").is_err());
    }
}
