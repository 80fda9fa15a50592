//! CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320): the checksum of model files and log
//! records. No allocation, usable in the loop.
//!
//! The arithmetic is `crc32fast`'s (slice-by-16, or the CPU's carry-less multiply when it
//! has one): the same checksum at 10-20× the speed of a byte-wise table, which matters for
//! the thesis-scale model, whose 330 MB are checked on every load (a byte-wise CRC took
//! about a second of each `vpg rig run`).

pub fn crc32(data: &[u8]) -> u32 {
    let mut c = Crc32::new();
    c.update(data);
    c.finish()
}

#[derive(Clone, Debug)]
pub struct Crc32(crc32fast::Hasher);

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc32 {
    pub fn new() -> Self {
        Self(crc32fast::Hasher::new())
    }
    pub fn update(&mut self, data: &[u8]) {
        self.0.update(data);
    }
    /// Feeds `values` as their little-endian bytes, in order, a block at a time (one
    /// `update` per value would cost more than the checksum itself).
    pub fn update_f64s(&mut self, values: &[f64]) {
        let mut buf = [0u8; 4096];
        for chunk in values.chunks(buf.len() / 8) {
            for (b, v) in buf.chunks_exact_mut(8).zip(chunk) {
                b.copy_from_slice(&v.to_le_bytes());
            }
            self.0.update(&buf[..chunk.len() * 8]);
        }
    }
    /// As [`Crc32::update_f64s`], for `f32`.
    pub fn update_f32s(&mut self, values: &[f32]) {
        let mut buf = [0u8; 4096];
        for chunk in values.chunks(buf.len() / 4) {
            for (b, v) in buf.chunks_exact_mut(4).zip(chunk) {
                b.copy_from_slice(&v.to_le_bytes());
            }
            self.0.update(&buf[..chunk.len() * 4]);
        }
    }
    pub fn finish(&self) -> u32 {
        self.0.clone().finalize()
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn check_value() {
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(super::crc32(b""), 0);
        let mut c = super::Crc32::new();
        c.update(b"1234");
        c.update(b"56789");
        assert_eq!(c.finish(), 0xCBF4_3926);
    }

    /// The bit-wise definition (reflected, poly 0xEDB88320), as an independent reference.
    fn bitwise(data: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in data {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn blocks_of_values_are_their_bytes_in_order() {
        // 1,001 values cross the 4 KiB block of `update_le` (512 f64s) twice.
        let v: alloc::vec::Vec<f64> = (0..1001).map(|i| (i as f64).sin() * 1e3).collect();
        let bytes: alloc::vec::Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        let mut c = super::Crc32::new();
        c.update_f64s(&v);
        assert_eq!(c.finish(), bitwise(&bytes));
        assert_eq!(super::crc32(&bytes), bitwise(&bytes));
        let w: alloc::vec::Vec<f32> = v.iter().map(|&x| x as f32).collect();
        let bytes: alloc::vec::Vec<u8> = w.iter().flat_map(|x| x.to_le_bytes()).collect();
        let mut c = super::Crc32::new();
        c.update_f32s(&w);
        assert_eq!(c.finish(), bitwise(&bytes));
    }
}
