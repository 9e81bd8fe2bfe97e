//! Byte encoding of the plant's state for FMU state serialisation: little-endian numbers,
//! appended in a fixed order by the writer and read back in the same order by the reader,
//! which refuses truncated input with a reason instead of panicking.

use nalgebra::Vector3;

/// Appends numbers to a byte buffer.
#[derive(Debug, Default, Clone)]
pub struct StateWriter {
    /// The bytes written so far.
    pub bytes: Vec<u8>,
}

impl StateWriter {
    /// An f64, bit-exact.
    pub fn f64(&mut self, x: f64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// A u64.
    pub fn u64(&mut self, x: u64) {
        self.bytes.extend_from_slice(&x.to_le_bytes());
    }
    /// A 3-vector.
    pub fn vec3(&mut self, v: &Vector3<f64>) {
        for x in v.iter() {
            self.f64(*x);
        }
    }
    /// A length-prefixed f64 slice.
    pub fn f64s(&mut self, xs: &[f64]) {
        self.u64(xs.len() as u64);
        for &x in xs {
            self.f64(x);
        }
    }
}

/// Reads numbers back from a byte slice in the order they were written.
#[derive(Debug, Clone)]
pub struct StateReader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> StateReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }
    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
    fn take8(&mut self, what: &str) -> Result<[u8; 8], String> {
        if self.remaining() < 8 {
            return Err(format!(
                "FMU state truncated while reading {what} at byte {}",
                self.pos
            ));
        }
        let mut b = [0u8; 8];
        b.copy_from_slice(&self.bytes[self.pos..self.pos + 8]);
        self.pos += 8;
        Ok(b)
    }
    /// An f64 (`what` names it in the error).
    pub fn f64(&mut self, what: &str) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take8(what)?))
    }
    /// A u64.
    pub fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take8(what)?))
    }
    /// A 3-vector.
    pub fn vec3(&mut self, what: &str) -> Result<Vector3<f64>, String> {
        Ok(Vector3::new(
            self.f64(what)?,
            self.f64(what)?,
            self.f64(what)?,
        ))
    }
    /// A length-prefixed f64 slice, at most `max_len` long.
    pub fn f64s(&mut self, what: &str, max_len: usize) -> Result<Vec<f64>, String> {
        let n = self.u64(what)? as usize;
        if n > max_len || n.saturating_mul(8) > self.remaining() {
            return Err(format!("FMU state: {what} claims {n} numbers, more than the {max_len} allowed or the bytes left"));
        }
        (0..n).map(|_| self.f64(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_bit_exact_and_truncation_is_an_error() {
        let mut w = StateWriter::default();
        w.f64(-0.1);
        w.u64(u64::MAX - 3);
        w.vec3(&Vector3::new(1e-300, f64::MIN_POSITIVE, 3.0));
        w.f64s(&[1.5, 2.5]);
        let mut r = StateReader::new(&w.bytes);
        assert_eq!(r.f64("a").unwrap().to_bits(), (-0.1f64).to_bits());
        assert_eq!(r.u64("b").unwrap(), u64::MAX - 3);
        assert_eq!(
            r.vec3("c").unwrap(),
            Vector3::new(1e-300, f64::MIN_POSITIVE, 3.0)
        );
        assert_eq!(r.f64s("d", 10).unwrap(), vec![1.5, 2.5]);
        assert_eq!(r.remaining(), 0);
        let err = StateReader::new(&w.bytes[..12]).f64s("x", 10);
        assert!(err.is_err());
        let mut r = StateReader::new(&w.bytes[..20]);
        r.f64("a").unwrap();
        r.u64("b").unwrap();
        assert!(r
            .f64("the torque history")
            .unwrap_err()
            .contains("torque history"));
    }
}
