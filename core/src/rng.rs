//! A seeded, portable random source: xoshiro256++ and a Gaussian sampler.
//!
//! The generator is xoshiro256++ (Blackman and Vigna), seeded by SplitMix64 exactly as
//! `rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64` does; a test checks the stream bit for bit
//! against `rand_xoshiro`. It is written out here (ten lines) rather than used from that crate
//! because a learner's snapshot must contain the generator's state, which `rand_xoshiro` keeps
//! private, and its `serde` feature pulls `std` into the core.
//!
//! Gaussian deviates are computed in `f64` by the Box–Muller transform with `libm` and then
//! converted, so the same seed gives the same sequence on the host and on the board, at either
//! precision. Each call consumes exactly two 64-bit words (no cached second deviate), which keeps
//! the stream position a simple function of the number of draws.

use crate::Real;

/// Seeded random number generator used by the learners and the simulations.
///
/// It is `serde`-serialisable (its whole 256-bit state), so a learner's snapshot includes the
/// stream position and a restored learner continues with the same numbers.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator seeded from one `u64` (SplitMix64 expansion, as `SeedableRng::seed_from_u64`).
    pub fn new(seed: u64) -> Self {
        let mut z = seed;
        let mut s = [0u64; 4];
        for w in &mut s {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            *w = x ^ (x >> 31);
        }
        Self { s }
    }

    /// A uniformly distributed `u64`.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// A uniform deviate in `[0, 1)` with 53 random bits.
    pub fn uniform_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform deviate in `[lo, hi)`.
    pub fn uniform<T: Real>(&mut self, lo: T, hi: T) -> T {
        let u = self.uniform_f64();
        T::from_f64(lo.to_f64() + (hi.to_f64() - lo.to_f64()) * u)
    }

    /// A uniform index in `0..n` (`n > 0`; returns 0 for `n == 0`).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            return 0;
        }
        ((self.uniform_f64() * n as f64) as usize).min(n - 1)
    }

    /// A standard normal deviate N(0, 1) (Box–Muller, computed in f64).
    pub fn gaussian<T: Real>(&mut self) -> T {
        T::from_f64(self.gaussian_f64())
    }

    /// A standard normal deviate N(0, 1) as `f64`.
    pub fn gaussian_f64(&mut self) -> f64 {
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.uniform_f64();
        let u2 = self.uniform_f64();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(core::f64::consts::TAU * u2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_state_round_trip() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..10 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        let mut c = a.clone();
        for _ in 0..10 {
            assert_eq!(a.gaussian_f64().to_bits(), c.gaussian_f64().to_bits());
        }
    }

    #[test]
    fn matches_rand_xoshiro() {
        use rand_core::{Rng as _, SeedableRng};
        for seed in [0u64, 1, 42, u64::MAX] {
            let mut ours = Rng::new(seed);
            let mut theirs = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            for _ in 0..1000 {
                assert_eq!(ours.next_u64(), theirs.next_u64());
            }
        }
    }

    #[test]
    fn gaussian_moments() {
        let mut r = Rng::new(1);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let g = r.gaussian_f64();
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "var {var}");
    }
}
