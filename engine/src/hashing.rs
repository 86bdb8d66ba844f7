//! The two hashes the engine uses: [`FastMap`], a hash map for integer keys (vertex ids, grid
//! cells, corner triples) whose hasher costs a few cycles, and [`fnv1a`], the checksum of layout
//! and pipeline-cache files.
//!
//! ```
//! use shadel_engine::hashing::{fnv1a, FastMap};
//! let mut m: FastMap<[u32; 3], u32> = FastMap::default();
//! m.insert([1, 2, 3], 7);
//! assert_eq!(m[&[1, 2, 3]], 7);
//! assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
//! ```

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiply-rotate hasher (as in rustc's FxHash) with a final mix: the keys it sees are
/// vertex ids and grid cells, not attacker-controlled, and SipHash would dominate a mesh build.
#[derive(Default, Clone, Copy)]
pub struct FastHasher(u64);

impl Hasher for FastHasher {
    fn finish(&self) -> u64 {
        // The table indexes by the low bits, and a product's low bits see only the key's low
        // bits: without mixing the high bits down, the packed cell keys of a flat (z = const)
        // grid all land in one bucket and welding turns quadratic.
        let x = (self.0 ^ (self.0 >> 33)).wrapping_mul(0xff51_afd7_ed55_8ccd);
        x ^ (x >> 33)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u32(&mut self, v: u32) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i32(&mut self, v: i32) {
        self.write_u64(v as u32 as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

/// A `HashMap` with the [`FastHasher`].
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

/// 64-bit FNV-1a.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_extend(0xcbf2_9ce4_8422_2325, bytes)
}

/// FNV-1a continued from the hash `h` of earlier bytes.
pub fn fnv1a_extend(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}
