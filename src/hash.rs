//! FNV-1a 64-bit: a small, stable hash of parameters, a leaf module that every other module
//! may use (the table cache keys table files by it: [`crate::precompute::parameter_hash`],
//! [`crate::atmosphere::BandAtmosphere::hash_into`]).

/// FNV-1a 64-bit hasher. Stable across platforms and releases (unlike `std`'s `DefaultHasher`).
#[derive(Clone, Copy, Debug)]
pub struct Fnv64(u64);

impl Default for Fnv64 {
    fn default() -> Self {
        Fnv64(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv64 {
    pub fn bytes(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }
    /// Hashes the bit pattern (so 0.0 and −0.0 differ, and every NaN payload is kept).
    pub fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    pub fn finish(&self) -> u64 {
        self.0
    }
}
