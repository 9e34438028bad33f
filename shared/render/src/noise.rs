//! Cheap deterministic hash noise: integer hashes for per-pixel grain and
//! sensor noise, smooth value noise for the precomputed world fields.

/// A 32-bit integer hash of a lattice point and a seed (a few multiplies and
/// xor-shifts; good enough for texture and noise, not cryptographic).
#[inline(always)]
pub fn hash2(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x9E37_79B1)
        ^ (y as u32).wrapping_mul(0x85EB_CA77)
        ^ seed.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    h
}

/// A cheaper lattice hash for per-pixel texture grain (three multiplies);
/// its low and high bytes are both usable.
#[inline(always)]
pub fn hash2_fast(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32)
        .wrapping_mul(0x9E37_79B1)
        .wrapping_add((y as u32).wrapping_mul(0x85EB_CA77))
        ^ seed;
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^ (h >> 13)
}

/// SplitMix64 step: a well-mixed 64-bit hash of `x`.
#[inline(always)]
pub fn mix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A tiny seeded generator for placing shadows and the like.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

#[inline]
fn lattice(x: i32, y: i32, seed: u32) -> f64 {
    hash2(x, y, seed) as f64 / u32::MAX as f64 * 2.0 - 1.0
}

/// Smooth value noise in `[-1, 1]` with features of about `scale` (same units
/// as `x`, `y`).
pub fn value_noise(x: f64, y: f64, scale: f64, seed: u32) -> f64 {
    let (fx, fy) = (x / scale, y / scale);
    let (ix, iy) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - ix, fy - iy);
    let (ix, iy) = (ix as i32, iy as i32);
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let a = lattice(ix, iy, seed);
    let b = lattice(ix + 1, iy, seed);
    let c = lattice(ix, iy + 1, seed);
    let d = lattice(ix + 1, iy + 1, seed);
    let top = a + (b - a) * sx;
    let bot = c + (d - c) * sx;
    top + (bot - top) * sy
}

/// Smoothstep from 0 at `e0` to 1 at `e1`.
pub fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_bounded_continuous_and_seeded() {
        let mut max_step: f64 = 0.0;
        let mut prev = value_noise(0.0, 0.3, 1.0, 7);
        for i in 1..10_000 {
            let x = i as f64 * 0.001;
            let v = value_noise(x, 0.3, 1.0, 7);
            assert!((-1.0..=1.0).contains(&v));
            max_step = max_step.max((v - prev).abs());
            prev = v;
        }
        // Continuous: a 1/1000 step moves by far less than the range.
        assert!(max_step < 0.01, "{max_step}");
        assert_ne!(value_noise(0.5, 0.5, 1.0, 1), value_noise(0.5, 0.5, 1.0, 2));
    }

    #[test]
    fn hash_bits_are_balanced() {
        let mut ones = [0u32; 32];
        let n = 20_000;
        for i in 0..n {
            let h = hash2(i % 200, i / 200, 3);
            for (b, o) in ones.iter_mut().enumerate() {
                *o += (h >> b) & 1;
            }
        }
        for o in ones {
            let f = o as f64 / n as f64;
            assert!((0.46..0.54).contains(&f), "{f}");
        }
    }
}
