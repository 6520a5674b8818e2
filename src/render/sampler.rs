//! Deterministic per-sample random numbers: every sample's stream is a pure
//! function of (seed, pixel, sample index), so rayon's scheduling cannot
//! change an image.

use crate::math::Vec2;

/// A PCG32 generator (O'Neill 2014), seeded per sample.
#[derive(Clone, Debug)]
pub struct Sampler {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser: a good 64-bit mix (Steele et al. 2014).
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Sampler {
    /// A placeholder (state and increment zero) for buffers that are
    /// overwritten before use.
    pub const ZERO: Sampler = Sampler { state: 0, inc: 0 };

    /// The stream for sample `index` of pixel (`x`, `y`).
    pub fn new(seed: u64, x: u32, y: u32, index: u32) -> Self {
        let pixel = ((y as u64) << 32) | x as u64;
        let s = mix64(seed ^ mix64(pixel ^ mix64(index as u64 + 0x9e37_79b9_7f4a_7c15)));
        let stream = mix64(s ^ 0xda94_2042_e4dd_58b5);
        let mut r = Sampler { state: 0, inc: (stream << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(s);
        r.next_u32();
        r
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1).
    pub fn next_1d(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    pub fn next_2d(&mut self) -> Vec2 {
        let a = self.next_1d();
        Vec2::new(a, self.next_1d())
    }
}

/// Eight [`Sampler`]s side by side, advanced lane-wise with the same
/// integer arithmetic (so each lane's numbers are those its sampler would
/// draw), in loops the compiler vectorises.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sampler8 {
    state: [u64; 8],
    inc: [u64; 8],
}

impl Sampler8 {
    /// [`Sampler::new`] of sample `index` of pixel (`x[i]`, `y[i]`) in
    /// every lane `i`.
    #[inline(always)]
    pub fn new(seed: u64, x: &[u32; 8], y: &[u32; 8], index: u32) -> Self {
        let mut r = Sampler8::default();
        let mut s = [0u64; 8];
        for i in 0..8 {
            let pixel = ((y[i] as u64) << 32) | x[i] as u64;
            s[i] = mix64(seed ^ mix64(pixel ^ mix64(index as u64 + 0x9e37_79b9_7f4a_7c15)));
            let stream = mix64(s[i] ^ 0xda94_2042_e4dd_58b5);
            r.inc[i] = (stream << 1) | 1;
            // The first `next_u32` from state 0, then `state += s`.
            r.state[i] =
                0u64.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(r.inc[i]).wrapping_add(s[i]);
        }
        r.next_1d();
        r
    }

    /// Puts `s` in lane `i`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, s: &Sampler) {
        self.state[i] = s.state;
        self.inc[i] = s.inc;
    }

    /// Lane `i`'s sampler.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Sampler {
        Sampler { state: self.state[i], inc: self.inc[i] }
    }

    /// [`Sampler::next_1d`] of every lane.
    #[inline(always)]
    pub fn next_1d(&mut self) -> [f32; 8] {
        let mut u = [0.0f32; 8];
        for (i, u) in u.iter_mut().enumerate() {
            let old = self.state[i];
            self.state[i] = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc[i]);
            let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
            let rot = (old >> 59) as u32;
            *u = (xorshifted.rotate_right(rot) >> 8) as f32 * (1.0 / (1u32 << 24) as f32);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u32> = {
            let mut s = Sampler::new(1, 2, 3, 4);
            (0..8).map(|_| s.next_u32()).collect()
        };
        let b: Vec<u32> = {
            let mut s = Sampler::new(1, 2, 3, 4);
            (0..8).map(|_| s.next_u32()).collect()
        };
        let c: Vec<u32> = {
            let mut s = Sampler::new(1, 2, 3, 5);
            (0..8).map(|_| s.next_u32()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mut s = Sampler::new(0, 0, 0, 0);
        let mean: f32 = (0..100_000).map(|_| s.next_1d()).sum::<f32>() / 100_000.0;
        assert!((mean - 0.5).abs() < 0.01);
    }

    /// Each lane of a `Sampler8` draws what its own sampler draws.
    #[test]
    fn lanes_match_one_sampler() {
        let mut one: Vec<Sampler> = (0..8).map(|i| Sampler::new(7, i, 3 * i, 11)).collect();
        let mut lanes = Sampler8::default();
        for (i, s) in one.iter().enumerate() {
            lanes.set(i, s);
        }
        for _ in 0..50 {
            let u = lanes.next_1d();
            for (i, s) in one.iter_mut().enumerate() {
                assert_eq!(u[i].to_bits(), s.next_1d().to_bits());
            }
        }
        for (i, s) in one.iter_mut().enumerate() {
            assert_eq!(lanes.get(i).next_u32(), s.next_u32());
        }
        let (x, y) = (std::array::from_fn(|i| 3 * i as u32), std::array::from_fn(|i| 100 - i as u32));
        let lanes = Sampler8::new(42, &x, &y, 9);
        for i in 0..8 {
            let (mut a, mut b) = (lanes.get(i), Sampler::new(42, x[i], y[i], 9));
            assert_eq!((a.next_u32(), a.next_u32()), (b.next_u32(), b.next_u32()));
        }
    }
}
