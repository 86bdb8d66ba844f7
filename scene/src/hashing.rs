//! The two hashes the engine uses: [`FastMap`], a hash map for integer keys (vertex ids, grid
//! cells, corner triples) whose hasher costs a few cycles, and [`Checksum`], the checksum of
//! layout and pipeline-cache files and the identity of a mesh's geometry.
//!
//! ```
//! use shadel_scene::hashing::{checksum, Checksum, FastMap};
//! let mut m: FastMap<[u32; 3], u32> = FastMap::default();
//! m.insert([1, 2, 3], 7);
//! assert_eq!(m[&[1, 2, 3]], 7);
//! let mut c = Checksum::default();
//! c.update(b"hello ");
//! c.update(b"world");
//! assert_eq!(c.finish(), checksum(b"hello world"));
//! assert_ne!(checksum(b"hello world"), checksum(b"hello worle"));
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

/// A 64-bit checksum of a byte stream, fed in pieces of any size: four independent lanes over
/// 8-byte little-endian words (each step `(lane ^ word) · K`, rotated, a bijection of the lane,
/// so any change to one word changes the result), mixed with the length at the end. It takes
/// 8 bytes per multiply where FNV-1a took one: FNV-1a's serial chain was 9 % of a 2 M-triangle
/// bake's CPU time (118 MB of layout, 36 MB of geometry hashed).
#[derive(Clone, Copy, Debug)]
pub struct Checksum {
    lanes: [u64; 4],
    pending: [u8; 32],
    pending_len: usize,
    len: u64,
}

const CHECKSUM_K: u64 = 0x9e37_79b9_7f4a_7c15;

impl Default for Checksum {
    fn default() -> Self {
        Checksum {
            lanes: [
                0x243f_6a88_85a3_08d3,
                0x1319_8a2e_0370_7344,
                0xa409_3822_299f_31d0,
                0x082e_fa98_ec4e_6c89,
            ],
            pending: [0; 32],
            pending_len: 0,
            len: 0,
        }
    }
}

impl Checksum {
    fn block(&mut self, block: &[u8]) {
        for (lane, word) in self.lanes.iter_mut().zip(block.chunks_exact(8)) {
            let w = u64::from_le_bytes(word.try_into().unwrap());
            *lane = ((*lane ^ w).wrapping_mul(CHECKSUM_K)).rotate_left(29);
        }
    }

    /// Feeds `bytes` (the result depends only on the concatenation of everything fed).
    pub fn update(&mut self, mut bytes: &[u8]) {
        self.len += bytes.len() as u64;
        if self.pending_len > 0 {
            let take = (32 - self.pending_len).min(bytes.len());
            self.pending[self.pending_len..self.pending_len + take].copy_from_slice(&bytes[..take]);
            self.pending_len += take;
            bytes = &bytes[take..];
            if self.pending_len < 32 {
                return;
            }
            let pending = self.pending;
            self.block(&pending);
            self.pending_len = 0;
        }
        let mut blocks = bytes.chunks_exact(32);
        for block in &mut blocks {
            self.block(block);
        }
        let rest = blocks.remainder();
        self.pending[..rest.len()].copy_from_slice(rest);
        self.pending_len = rest.len();
    }

    /// The checksum of everything fed so far.
    pub fn finish(&self) -> u64 {
        let mut c = *self;
        // The tail, zero-padded; the length tells "ab" from "ab\0".
        c.pending[c.pending_len..].fill(0);
        let pending = c.pending;
        if c.pending_len > 0 {
            c.block(&pending);
        }
        let mut h = c.len;
        for lane in c.lanes {
            h = ((h ^ lane).wrapping_mul(CHECKSUM_K)).rotate_left(31);
        }
        // A final avalanche (MurmurHash3's fmix64).
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        h ^ (h >> 33)
    }
}

/// The [`Checksum`] of `bytes`.
pub fn checksum(bytes: &[u8]) -> u64 {
    let mut c = Checksum::default();
    c.update(bytes);
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fed in random pieces, the checksum is the one-shot value; flipping any one bit, dropping
    /// or appending a byte changes it.
    #[test]
    fn checksum_streams_and_detects_changes() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for len in [0usize, 1, 7, 31, 32, 33, 64, 100, 1000] {
            let bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
            let whole = checksum(&bytes);
            for _ in 0..20 {
                let mut c = Checksum::default();
                let mut rest = &bytes[..];
                while !rest.is_empty() {
                    let n = (next() as usize % 40).min(rest.len());
                    c.update(&rest[..n]);
                    rest = &rest[n..];
                }
                assert_eq!(c.finish(), whole, "len {len}");
            }
            for bit in 0..8 * len.min(100) {
                let mut flipped = bytes.clone();
                flipped[bit / 8] ^= 1 << (bit % 8);
                assert_ne!(checksum(&flipped), whole, "len {len} bit {bit}");
            }
            let mut longer = bytes.clone();
            longer.push(0);
            assert_ne!(checksum(&longer), whole, "len {len} + a zero byte");
            if len > 0 {
                assert_ne!(checksum(&bytes[..len - 1]), whole, "len {len} - a byte");
            }
        }
    }
}
